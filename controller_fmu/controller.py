"""The free-swinging-joint controller: TSMC, AFTSMC and a computed-torque PD baseline.

A digital sampled controller. :meth:`SwingFailureController.step` is called once per control step
with the measurements at t and returns the active-joint torques held over the step (zero at the
passive joints). Per step (docs/design.md §4-§9):

1. nominal ``M(q)``, ``c(q, nu)`` from the controller's own MJCF at the measured state;
2. coupling ``nu_dot_u = J_c theta_dd_A + g_c``;
3. controlled variables y, their map ``y_dd = A theta_dd_A + b`` (``A = S_y J_c``,
   ``b = S_y g_c + h_y``), errors to the reference;
4. commanded ``y_dd_cmd``:
   TSMC ``y_dd_d - alpha (P/Q) max(|e|, e_min)^(P/Q-1) e_dot - eta sat(s) - k s``,
   AFTSMC the same ``- d_hat``, baseline ``y_dd_d - K_p e - K_d e_dot``;
5. ``theta_dd_A = A+ (y_dd_cmd - b) + (I - A+ A)(-K_n theta_dot_A)`` with the damped
   pseudo-inverse ``A+ = A^T (A A^T + lambda^2 I)^-1``, ``lambda = 0`` while
   ``sigma_min(A) >= sigma_0`` and ``lambda^2 = lambda_max^2 (1 - (sigma_min/sigma_0)^2)`` below;
6. ``tau_A = M_aa theta_dd_A + M_au (J_c theta_dd_A + g_c) + c_a``, minus the active-joint part
   of the momentum observer's disturbance estimate (``observer_gain > 0``; :mod:`.observer`),
   clipped to ``+-tau_max``.

Tasks: 1, y = passive joint angles, constant targets. 2, y = [passive joint angle(s) (quintic from
the latched start to the target over ``move_time``), base attitude ``2 vec(q_b0^-1 (x) q_b)``
(3, reference 0)].
"""

from __future__ import annotations

import math

import numpy as np

from . import kernel as K
from ._vendor.mjcapi import ADDRESSES as _MJC
from .config import BASE_TWISTS, MODES, RATE_ESTIMATES, REFERENCE_PROFILES, TASKS, ControllerConfig, _is_num
from .errors import ControllerError
from .estimate import filter_coefficient, fusion_gain
from .fuzzy import FuzzyEstimator
from .nominal import NominalModel, Partition
from .reference import quintic_profile

__all__ = ["ControllerConfig", "SwingFailureController", "MODES", "TASKS", "REFERENCE_PROFILES", "RATE_ESTIMATES"]


def _per_channel(cfg: ControllerConfig, name: str, m: int, n_p: int) -> np.ndarray:
    v = getattr(cfg, name)
    if isinstance(v, float):
        return np.full(m, v)
    if len(v) == m:
        return np.array(v, dtype=float)
    if cfg.task == 2 and len(v) == 2:
        return np.array([v[0]] * n_p + [v[1]] * 3, dtype=float)
    allowed = f"1 or {m}" + (" or 2 (passive, attitude)" if cfg.task == 2 else "")
    raise ControllerError(f"{name} has {len(v)} values; allowed: {allowed} (one per controlled variable)")


def _joint_list(mask) -> str:
    """``"(3, 4, 6)"``: the 1-based numbers of the joints set in ``mask``."""
    return "(" + ", ".join(str(i + 1) for i, f in enumerate(mask) if f) + ")"


class SwingFailureController:
    """TSMC / AFTSMC / computed-torque PD controller of a free-floating arm with passive joints.

    Parameters
    ----------
    config : ControllerConfig

    Attributes
    ----------
    n : int
        Number of arm joints.
    m : int
        Number of controlled variables (task 1: n_p; task 2: n_p + 3).
    partition : Partition
        Passive/active index sets.
    nominal : NominalModel
        The controller's own model (private MjData).
    kp, kd : ndarray (m,) or None
        Baseline PD gains (baseline mode only).

    Raises
    ------
    ControllerError
        On a configuration the nominal model cannot run (message names the field).

    Notes
    -----
    Joint-rate limit (``joint_rate_limit > 0``): an inner joint-rate servo under the outer law.
    The law's active accelerations ``theta_dd_A`` (step 5) are bounded per joint to
    ``[(-w - theta_dot_i) / h, (w - theta_dot_i) / h]`` (w the limit, h the control step), so the
    rate each joint is commanded to reach one step ahead, ``theta_dot_i + h theta_dd_i``, is within
    ``[-w, w]``; the torque is then the coupled inverse of the bounded accelerations (step 6), so
    the base and the passive joints follow the motion actually commanded. Why this form: (i) it
    is a bound, not a second loop: while the law asks for rates within the limit it changes
    nothing (the law and its stability argument stand); (ii) a joint pushed beyond the limit (a
    disturbance the observer has not yet cancelled) is commanded back within one control step,
    which is the fastest correction a sampled controller can make (the one-step argument of
    docs/design.md); (iii) it needs no extra state, so FMU state save/restore and the compiled
    loops carry it as they are. The law sees the bound as a disturbance of its own channels; the
    rate-limited path keeps the law's demand at ``rate_margin`` of the limit, so the bound acts
    only on transients. Like the clip of ``tau_max``, it is the classical saturation of an inner
    rate loop of a space arm's joint (the outer law plans within it).
    """

    def __init__(self, config: ControllerConfig):
        if not isinstance(config, ControllerConfig):
            raise ControllerError(f"config must be a ControllerConfig (got {type(config).__name__})")
        cfg = self.config = config
        self.nominal = NominalModel(cfg.model_file)
        n = self.n = self.nominal.n
        if len(cfg.free_swinging) != n:
            raise ControllerError(f"free_swinging has {len(cfg.free_swinging)} values; the model has {n} joints")
        part = self.partition = Partition.from_mask(cfg.free_swinging)
        n_p, n_a = part.n_p, part.n_a
        self.task = cfg.task
        self.mode = cfg.mode
        m = self.m = n_p if cfg.task == 1 else n_p + 3
        if m > n_a:
            raise ControllerError(
                f"free_swinging leaves {n_a} active joints for {m} controlled variables; "
                f"allowed: at most {n_a} controlled variables (task {cfg.task})"
            )
        # targets of the passive joints
        if cfg.target is None:
            self._target_fixed = None
        elif len(cfg.target) == n:
            self._target_fixed = np.array(cfg.target, dtype=float)[part.passive]
        elif len(cfg.target) == n_p:
            self._target_fixed = np.array(cfg.target, dtype=float)
        else:
            raise ControllerError(
                f"target has {len(cfg.target)} values; allowed: {n} (one per joint) or {n_p} (one per passive joint)"
            )
        # per-channel parameters
        self.alpha = _per_channel(cfg, "alpha", m, n_p)
        self.k = _per_channel(cfg, "k", m, n_p)
        self.eta = _per_channel(cfg, "eta", m, n_p)
        self.b = _per_channel(cfg, "b", m, n_p)
        tm = cfg.tau_max
        if isinstance(tm, float):
            tau_max = np.full(n, tm)
        elif len(tm) == n:
            tau_max = np.array(tm, dtype=float)
        else:
            raise ControllerError(f"tau_max has {len(tm)} values; allowed: 1 or {n} (one per joint)")
        self._tau_max = tau_max
        self._tau_max_a = tau_max[part.active].copy()
        arm = cfg.armature
        if isinstance(arm, float):
            self._armature = np.full(n, arm)
        elif len(arm) == n:
            self._armature = np.array(arm, dtype=float)
        else:
            raise ControllerError(f"armature has {len(arm)} values; allowed: 1 or {n} (one per joint)")
        self._set_armature(part)
        og = cfg.observer_gain
        self._ko_rows = None  # per-row observer gains (nv,), or None: one gain
        if not isinstance(og, float):
            if len(og) != n:
                raise ControllerError(f"observer_gain has {len(og)} values; allowed: 1 or {n} (one per joint)")
            kj = np.array(og, dtype=float)
            self._ko_rows = np.concatenate([np.full(6, kj.max()), kj])
        self._r = cfg.P / cfg.Q
        self._dt = cfg.control_step
        self._sd_a = 1.0 if cfg.sd_filter_steps == 0 else 1.0 - math.exp(-1.0 / cfg.sd_filter_steps)
        self._lam2_max = cfg.lambda_max**2
        self.fuzzy = None
        if cfg.mode == "AFTSMC":
            d_range = _per_channel(cfg, "d_range", m, n_p)
            tmax = 2.0 * d_range if cfg.theta_max is None else _per_channel(cfg, "theta_max", m, n_p)
            self.fuzzy = FuzzyEstimator(
                m,
                _per_channel(cfg, "s_range", m, n_p),
                _per_channel(cfg, "sd_range", m, n_p),
                d_range,
                _per_channel(cfg, "gamma", m, n_p),
                tmax,
                cfg.control_step,
                cfg.theta_init,
            )
        else:  # still validate the lengths
            for name in ("gamma", "s_range", "sd_range", "d_range"):
                _per_channel(cfg, name, m, n_p)
        self.kp = self.kd = None
        if cfg.mode == "baseline":
            from .baseline import lqr_pd_gains

            kp, kd = lqr_pd_gains(cfg.lqr_q[0], cfg.lqr_q[1], cfg.lqr_r)
            self.kp = np.full(m, kp)
            self.kd = np.full(m, kd)
        # per-channel values by channel key (passive joint index; -1..-3 the attitude rows) for a
        # passive set reported at run time
        self._mask = tuple(bool(x) for x in cfg.free_swinging)
        self._keys = self._channel_keys(part)
        self._chan_cfg = {"alpha": self.alpha, "k": self.k, "eta": self.eta, "b": self.b}
        if self.fuzzy is not None:
            fz = self.fuzzy
            self._chan_cfg.update(
                inv_s=fz.inv_s, inv_sd=fz.inv_sd, d_range=fz.d_range, gamma=fz.gamma, theta_max=fz.theta_max
            )
        self._chan_cfg = {name: dict(zip(self._keys, v.tolist(), strict=True)) for name, v in self._chan_cfg.items()}
        self._target_cfg = self._target_fixed
        self._cfg_first = self._keys[0]
        self._pending = None
        self.warnings = []
        self.last_warning = None
        self._alloc()
        self.reset()

    # ------------------------------------------------------- run-time failures
    def _channel_keys(self, part) -> list:
        keys = [int(j) for j in part.passive]
        return keys + [-1, -2, -3] if self.task == 2 else keys

    def _set_armature(self, part) -> None:
        """The nominal model's drive inertia: the configured armature at the active joints, 0 at the
        passive ones (decoupled from their gears)."""
        arm = self._armature.copy()
        arm[part.passive] = 0.0
        self.nominal.model.dof_armature[6:] = arm

    @property
    def failed(self) -> tuple:
        """The passive (free-swinging) set in use, one bool per joint (a change reported with
        :meth:`set_failed` counts from the step that applies it)."""
        return self._mask

    def set_failed(self, mask) -> None:
        """Report the failed (free-swinging) joints at run time: one bool per joint.

        The next :meth:`step` (or :meth:`step_into`) reconfigures before it computes the torque:
        the passive set and its coupling switch (a newly failed joint's command is 0 from that step
        on, its armature leaves the nominal model), a newly passive joint's target is its measured
        angle at that step, the other targets stay, the sliding memory, the fuzzy parameters and
        the observer's memory carry over channel by channel (a new channel starts at rest:
        s_dot = 0, fuzzy parameters at their initial values, per-channel gains those of the first
        passive channel), and the rate-limited path is re-timed from the measured passive angles
        with the coupling of the new set. If ``sigma_min(A)`` of the new set is below
        ``sigma_feasible`` at that step, the controller holds instead: the active joints are brought
        to rest (within ``joint_rate_limit``) and held at the pose of that step, and a warning naming
        the set is appended to :attr:`warnings` (and kept in :attr:`last_warning`). The same mask
        again changes nothing.

        Raises
        ------
        ControllerError
            On a mask that is not n bools with at least one True, or that leaves fewer active joints
            than controlled variables.
        """
        n = self.n
        vals = list(np.asarray(mask).ravel()) if isinstance(mask, np.ndarray) else mask
        if isinstance(vals, (str, bytes)) or not hasattr(vals, "__len__") or len(vals) != n:
            raise ControllerError(f"failed set must be {n} bools, one per joint (got {mask!r})")
        if not all(isinstance(x, (bool, np.bool_)) or (_is_num(x) and x in (0, 1)) for x in vals):
            raise ControllerError(f"failed set must hold bools (got {mask!r})")
        new = tuple(bool(x) for x in vals)
        n_p = sum(new)
        m = n_p if self.task == 1 else n_p + 3
        if n_p == 0 or m > n - n_p:
            raise ControllerError(
                f"failed set {_joint_list(new)} leaves {n - n_p} active joints for {m} controlled variables; "
                f"allowed: 1 to {n - n_p} controlled variables (task {self.task})"
            )
        self._pending = None if new == self._mask else new

    def _reconfigure(self, mask, q, qd, transfer=True) -> None:
        """Switch to the passive set ``mask`` at the measured ``q``, ``qd`` (n,) (see
        :meth:`set_failed`); ``transfer=False``: a fresh set (for :meth:`reset`)."""
        cfg = self.config
        old_keys, old_m, old_part = self._keys, self.m, self.partition
        old_st, old_ch, old_theta = self._state.copy(), self._channel_params.copy(), self._theta.copy()
        part = self.partition = Partition.from_mask(mask)
        n_p, n_a = part.n_p, part.n_a
        m = self.m = n_p if self.task == 1 else n_p + 3
        keys = self._keys = self._channel_keys(part)
        self._mask = tuple(bool(x) for x in mask)
        first_key = self._cfg_first

        def chan(name):
            src = self._chan_cfg[name]
            return np.array([src.get(k, src[first_key]) if k >= 0 else src[k] for k in keys], dtype=float)

        self.alpha, self.k, self.eta, self.b = chan("alpha"), chan("k"), chan("eta"), chan("b")
        if self.fuzzy is not None:
            self.fuzzy = FuzzyEstimator(
                m,
                1.0 / chan("inv_s"),
                1.0 / chan("inv_sd"),
                chan("d_range"),
                chan("gamma"),
                chan("theta_max"),
                cfg.control_step,
                cfg.theta_init,
            )
        if self.kp is not None:
            self.kp, self.kd = np.full(m, self.kp[0]), np.full(m, self.kd[0])
        self._tau_max_a = self._tau_max[part.active].copy()
        self._set_armature(part)
        maps = self._out_maps
        self._alloc()
        self._out_maps = maps
        for (slots, observer), idx in maps.items():
            idx[:] = self._make_map(slots, observer)  # the callers' maps, in place
        st, ch = self._state, self._channel_params
        st[K.S_QB0] = 1.0
        if not transfer:
            self._target_fixed = self._target_cfg
            return
        st[: K.S_PT0] = old_st[: K.S_PT0]  # t0, q_b0
        st[K.S_CHECK] = 1.0
        rate_limited = self.task == 1 and cfg.reference_profile == "rate-limited"
        tgt = np.empty(n_p)
        for jn, key in enumerate(keys):
            jo = old_keys.index(key) if key in old_keys else -1
            if jo >= 0:
                st[K.S_HDR + jn] = old_st[K.S_HDR + jo]
                st[K.S_HDR + m + jn] = old_st[K.S_HDR + old_m + jo]
                if self.fuzzy is not None:
                    self._theta[jn] = old_theta[jo]
            elif key >= 0:
                st[K.S_HDR + jn] = qd[key]  # e = 0: s = e_dot, so s_dot starts at 0
            if key >= 0:
                tgt[jn] = old_ch[K.C_TARGET, jo] if jo >= 0 else q[key]
                ch[K.C_TARGET, jn] = tgt[jn]
                ch[K.C_Y0, jn] = q[key] if (rate_limited or jo < 0) else old_ch[K.C_Y0, jo]
        o_new, o_old = K.S_HDR + 2 * m, K.S_HDR + 2 * old_m
        old_act = [int(j) for j in old_part.active]
        for c, ja in enumerate(part.active):
            st[o_new + c] = old_st[o_old + old_act.index(ja)] if ja in old_act else q[ja]
        st[K.obs_offset(m, n_a) :] = old_st[K.obs_offset(old_m, old_part.n_a) :]
        self._target_fixed = tgt

    def _apply_pending(self, meas) -> None:
        """Apply a pending :meth:`set_failed` at the measurement ``meas`` (MuJoCo order)."""
        mask, self._pending = self._pending, None
        n = self.n
        meas = np.array(meas, dtype=float)
        self._reconfigure(mask, meas[4 : 4 + n], meas[4 + n + 6 :])
        self._meas[:] = meas

    def _record_feasibility(self, t) -> None:
        """After the step that checked a new passive set: a warning if it holds."""
        if self._state[K.S_HOLD] > 0:
            sig = float(self._o("sigma_min")[0])
            msg = (
                f"passive set {_joint_list(self._mask)} is infeasible at t={t:.6g} s: sigma_min(A) = {sig:.4g} "
                f"< sigma_feasible = {self.config.sigma_feasible:g}; the active joints are brought to rest and held"
            )
            self.warnings.append(msg)
            self.last_warning = msg

    # ---------------------------------------------------------------- buffers
    def _alloc(self):
        """The kernel's arrays (layout in :mod:`controller_fmu.kernel`) and their named views."""
        cfg, n, m, part = self.config, self.n, self.m, self.partition
        n_p, n_a, n_u = part.n_p, part.n_a, part.n_u
        nv = 6 + n
        # measurement buffer laid out as MuJoCo's [quat, q | v, omega, qd]
        self._meas = np.empty(4 + n + nv)
        int_params = np.empty(K.I_HDR + nv + n_a + n_p, dtype=np.int64)
        int_params[: K.I_HDR] = (n, nv, n_u, n_a, n_p, m, self.task, MODES.index(self.mode))
        int_params[K.I_HDR : K.I_HDR + nv] = np.concatenate([part.u, part.a])
        int_params[K.I_HDR + nv : K.I_HDR + nv + n_a] = part.active
        int_params[K.I_HDR + nv + n_a :] = part.passive
        per_row = self._ko_rows is not None
        float_params = np.zeros(K.N_F + n_a + (nv if per_row else 0))
        float_params[K.F_R] = self._r
        float_params[K.F_EMIN] = cfg.e_min
        float_params[K.F_SDA] = self._sd_a
        float_params[K.F_INVDT] = 1.0 / self._dt
        float_params[K.F_KN] = cfg.K_n
        float_params[K.F_KNP] = cfg.K_np
        float_params[K.F_SIG0] = cfg.sigma_0
        float_params[K.F_LAM2MAX] = self._lam2_max
        float_params[K.F_T] = cfg.move_time
        float_params[K.F_KO] = self._ko_rows.max() if per_row else cfg.observer_gain
        if per_row:
            float_params[K.F_KOJ] = 1.0
            float_params[K.N_F + n_a :] = self._ko_rows
        float_params[K.F_RLIM] = cfg.observer_rate_limit
        float_params[K.F_RLIM0] = cfg.observer_startup_rate_limit
        float_params[K.F_BA] = filter_coefficient(cfg.observer_filter_hz, self._dt)
        float_params[K.F_MOMB] = BASE_TWISTS.index(cfg.observer_base_twist)
        float_params[K.F_RATE] = RATE_ESTIMATES.index(cfg.rate_estimate)
        float_params[K.F_BR] = filter_coefficient(cfg.rate_filter_hz, self._dt)
        float_params[K.F_LQ] = fusion_gain(cfg.angle_filter_hz, self._dt) if cfg.angle_estimate == "fused" else 0.0
        float_params[K.F_H] = self._dt
        float_params[K.F_PROF] = REFERENCE_PROFILES.index(cfg.reference_profile)
        float_params[K.F_WLIM] = cfg.joint_rate_limit
        float_params[K.F_WGAIN] = cfg.rate_servo_gain
        float_params[K.F_WRES] = cfg.rate_servo_reserve
        float_params[K.F_VMARG] = cfg.rate_margin
        float_params[K.F_TACC] = cfg.path_accel_s
        float_params[K.F_SIGF] = cfg.sigma_feasible
        float_params[K.N_F : K.N_F + n_a] = self._tau_max_a
        channel_params = np.zeros((K.N_CH, m))
        channel_params[K.C_ALPHA] = self.alpha
        channel_params[K.C_ALPHAR] = self.alpha * self._r
        channel_params[K.C_K] = self.k
        channel_params[K.C_ETA] = self.eta
        channel_params[K.C_INVB] = 1.0 / self.b
        if self.kp is not None:
            channel_params[K.C_KP] = self.kp
            channel_params[K.C_KD] = self.kd
        fz = self.fuzzy
        if fz is not None:
            channel_params[K.C_INVS] = fz.inv_s
            channel_params[K.C_INVSD] = fz.inv_sd
            channel_params[K.C_GDT] = fz.gamma * fz.dt
            channel_params[K.C_TMAX] = fz.theta_max
            self._theta, self._xi = fz.theta, fz.xi  # the estimator's own arrays
        else:
            self._theta = self._xi = np.zeros((m, 49))
        self._int_params, self._float_params, self._channel_params = int_params, float_params, channel_params
        self._state = np.zeros(K.state_size(nv, m, n_a))
        lay = self._layout = K.out_layout(n, m, n_a)
        self._out_buf = np.zeros(lay["size"] + 1)  # + one cell that stays 0 (padding)
        self._out = self._out_buf[: lay["size"]]
        self._out_maps = {}
        self._out_head = self._out[: lay["damping"].stop]  # tau .. damping (outputs_list)
        self._tau = self._out[lay["tau"]]
        self._A = np.zeros((m, n_a))
        self._bvec = np.zeros(m)
        # MuJoCo's C functions for the one-call step (None: through the bindings)
        self._cfns = _MJC
        self._m_addr, self._d_addr = self.nominal.model._address, self.nominal.data._address

    def reset(self):
        """Back to the state before the first step (references unlatched, fuzzy re-initialised,
        the momentum observer's residual and memory zeroed)."""
        self._pending = None
        if self._mask != self.config.free_swinging:
            self._reconfigure(self.config.free_swinging, None, None, transfer=False)
        self._started = False
        self._steps = 0
        self._state[...] = 0.0
        self._state[K.S_QB0] = 1.0
        self._out[...] = 0.0
        self._A[...] = 0.0
        self._bvec[...] = 0.0
        self._channel_params[K.C_Y0] = 0.0
        self._target_latched = self._target_fixed is not None
        self._channel_params[K.C_TARGET, : self._n_p] = 0.0 if self._target_fixed is None else self._target_fixed
        if self.fuzzy is not None:
            self.fuzzy.reset()

    @property
    def _n_p(self) -> int:
        return self.partition.n_p

    def set_target(self, target):
        """Change the passive-joint targets (rad; n values or n_p values) between steps.

        Task 2: the running quintic keeps its start point and timing and ends at the new target."""
        tgt = np.asarray(target, dtype=float).ravel()
        if tgt.size == self.n:
            tgt = tgt[self.partition.passive]
        elif tgt.size != self.partition.n_p:
            raise ControllerError(f"target has {tgt.size} values; allowed: {self.n} or {self.partition.n_p}")
        if not np.all(np.isfinite(tgt)):
            raise ControllerError("target has a non-finite value; allowed: finite angles in rad")
        self._target_fixed = tgt.copy()
        self._channel_params[K.C_TARGET, : self._n_p] = tgt
        self._target_latched = True

    # ------------------------------------------------------------------ step
    def _measurement_error(self, t, q, qd, base_quat, base_omega, base_vel, code=None):
        """The ControllerError naming what is wrong with a rejected measurement."""
        n = self.n
        if code is None:  # the buffer could not be filled: a shape or type problem
            for name, v, k in (
                ("q", q, n),
                ("qd", qd, n),
                ("base_quat", base_quat, 4),
                ("base_omega", base_omega, 3),
                ("base_vel", base_vel, 3),
            ):
                if np.size(v) != k or np.ndim(v) != 1:
                    return ControllerError(
                        f"measurement {name} has shape {np.shape(v)}; allowed: a flat array of {k} values"
                    )
            return ControllerError("measurements must be numeric arrays")
        if not math.isfinite(t):
            return ControllerError("measurement t has a non-finite value")
        for name, v in (
            ("q", q),
            ("qd", qd),
            ("base_quat", base_quat),
            ("base_omega", base_omega),
            ("base_vel", base_vel),
        ):
            if not np.isfinite(np.asarray(v, dtype=float)).all():
                return ControllerError(f"measurement {name} has a non-finite value")
        return ControllerError("measurement base_quat has zero norm")

    def step(self, t, q, qd, base_quat, base_omega, base_vel, advance=True):
        """One control step.

        Parameters
        ----------
        t : float
            Time of the measurement, s.
        q, qd : array_like, shape (n,)
            Joint angles, rad, and rates, rad/s.
        base_quat : array_like, shape (4,)
            Base attitude, scalar first (normalised here).
        base_omega : array_like, shape (3,)
            Base angular velocity, base body frame, rad/s.
        base_vel : array_like, shape (3,)
            Base linear velocity, inertial frame, m/s.
        advance : bool, optional
            True (default): this call is one control step: the s_dot filter and the fuzzy
            adaptation advance by ``control_step``. False: compute torque and outputs at this
            measurement without advancing that internal state (e.g. an FMU's initial outputs);
            the first call latches the references either way.

        Returns
        -------
        tau : ndarray, shape (n,)
            Commanded torques, N.m (0 at passive joints), a fresh array.

        Raises
        ------
        ControllerError
            ``"measurement <name> has a non-finite value"`` (or a wrong size).

        Notes
        -----
        MuJoCo computes the nominal M and c at the measured state; everything after that (steps
        2-6 and the adaptation) is one call of the compiled :func:`controller_fmu.kernel.control_law`.
        It is the same law as the numpy reference functions of :mod:`controller_fmu.coupling`,
        :mod:`controller_fmu.sliding`, :mod:`controller_fmu.fuzzy` and the reference observer
        :class:`controller_fmu.observer.MomentumObserver` (tests check that).
        """
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ControllerError(f"measurement t must be a number (got {t!r})") from None
        buf = self._meas
        try:
            np.concatenate((base_quat, q, base_vel, base_omega, qd), out=buf)
        except (ValueError, TypeError):
            raise self._measurement_error(t, q, qd, base_quat, base_omega, base_vel) from None
        if self._pending is not None and math.isfinite(t) and np.isfinite(buf).all():
            self._apply_pending(buf)
            buf = self._meas
        checking = self._state[K.S_CHECK] > 0
        nom = self.nominal
        adv = advance is True or bool(advance)
        first = self._steps == 0
        do_latch = not self._started
        if not math.isfinite(t):
            code = 1
        elif self._cfns is not None:  # one call: MuJoCo through its C functions
            code = K.full_step(
                self._cfns,
                self._m_addr,
                self._d_addr,
                t,
                first,
                adv,
                do_latch,
                not self._target_latched,
                nom._qpos,
                nom._qvel,
                nom._Mc,
                buf,
                self._int_params,
                self._float_params,
                self._channel_params,
                self._state,
                self._theta,
                self._xi,
                self._out,
                self._A,
                self._bvec,
            )
        else:  # MuJoCo through its Python bindings
            code = K.prepare(buf, nom._qpos, nom._qvel)
            if not code:
                K.rate_filter(first, adv, buf, nom._qpos, nom._qvel, self._int_params, self._float_params, self._state)
                if do_latch:
                    K.latch(t, buf, self._int_params, self._channel_params, self._state, not self._target_latched)
                nom.compute()
                K.control_law(
                    t,
                    first,
                    adv,
                    nom._Mc,
                    buf,
                    self._int_params,
                    self._float_params,
                    self._channel_params,
                    self._state,
                    self._theta,
                    self._xi,
                    self._out,
                    self._A,
                    self._bvec,
                )
        if code:
            raise self._measurement_error(t, q, qd, base_quat, base_omega, base_vel, code)
        if do_latch:
            self._started = self._target_latched = True
        if adv:
            self._steps += 1
        if checking and adv:
            self._record_feasibility(t)
        return self._tau.copy()

    # --------------------------------------------------------------- outputs
    def _o(self, name: str) -> np.ndarray:
        return self._out[self._layout[name]]

    def outputs(self) -> dict:
        """Signals of the last step (copies; zeros and sigma_min = 0 before the first step).

        Returns
        -------
        dict
            ``tau`` (n,) N.m; ``s`` (m,) sliding variables; ``sd`` (m,) their filtered rates;
            ``d_hat`` (m,) fuzzy estimates (0 unless AFTSMC); ``e`` (m,) errors y - y_d;
            ``e_dot`` (m,) error rates; ``saturated`` int, clipped torque components;
            ``sigma_min`` float, sigma_min(A); ``damping`` float, lambda of the pseudo-inverse;
            ``tau_dist_hat`` (n,) N.m, the momentum observer's joint-torque disturbance estimate
            (every joint; applied at the active ones only); ``base_wrench_hat`` (6,), its base
            part: force N (inertial frame) then torque N.m about the base body origin (base
            body frame), reported only. Both 0 with ``observer_gain = 0``.
        """
        o = self._o
        return {
            "tau": self._tau.copy(),
            "s": o("s").copy(),
            "sd": o("sd").copy(),
            "d_hat": o("d_hat").copy(),
            "e": o("e").copy(),
            "e_dot": o("e_dot").copy(),
            "saturated": int(o("saturated")[0]),
            "sigma_min": float(o("sigma_min")[0]),
            "damping": float(o("damping")[0]),
            "tau_dist_hat": o("tau_dist_hat").copy(),
            "base_wrench_hat": o("base_wrench_hat").copy(),
        }

    def outputs_list(self, slots=None, observer=False) -> list:
        """The signals of :meth:`outputs` as one flat list of floats (an FMU's output block).

        Parameters
        ----------
        slots : int, optional
            Length of each per-channel block (>= m; the missing channels are 0.0); default m.
        observer : bool, optional
            Also append ``tau_dist_hat`` (n) and ``base_wrench_hat`` (6). Default False.

        Returns
        -------
        list of float
            ``tau`` (n), then ``s``, ``sd``, ``d_hat``, ``e``, ``e_dot`` (``slots`` each), then
            ``saturated``, ``sigma_min``, ``damping`` (then the observer's n + 6 values): the
            values of :meth:`outputs`.
        """
        vals = self._out_head.tolist()
        if slots is not None and slots > self.m:
            n, m = self.n, self.m
            pad = [0.0] * (slots - m)
            out = vals[:n]
            for j in range(5):
                out += vals[n + j * m : n + (j + 1) * m] + pad
            vals = out + vals[n + 5 * m :]
        if observer:
            vals += self._o("tau_dist_hat").tolist() + self._o("base_wrench_hat").tolist()
        return vals

    def output_map(self, slots=None, observer=False) -> np.ndarray:
        """Gather index (int64) from the internal output buffer to the layout of
        :meth:`outputs_list` with ``slots`` per channel (missing channels read a cell that is 0)
        and, with ``observer``, the observer's ``tau_dist_hat`` (n), ``base_wrench_hat`` (6)."""
        slots = self.m if slots is None or slots < self.m else int(slots)
        key = (slots, bool(observer))
        idx = self._out_maps.get(key)
        if idx is None:
            idx = self._out_maps[key] = self._make_map(slots, observer)
        return idx

    def _make_map(self, slots, observer) -> np.ndarray:
        """The gather index of :meth:`output_map` for the current channels (the first ``slots`` of
        them when a run-time passive set has more channels than the map has slots)."""
        n, m, lay = self.n, self.m, self._layout
        k = min(m, slots)
        zero = lay["size"]
        parts = [np.arange(n)]
        for j in range(5):
            parts += [n + j * m + np.arange(k), np.full(slots - k, zero)]
        parts.append(n + 5 * m + np.arange(3))
        if observer:
            parts.append(np.arange(lay["tau_dist_hat"].start, lay["base_wrench_hat"].stop))
        return np.concatenate(parts).astype(np.int64)

    def output_slices(self, slots=None, observer=False) -> dict:
        """Where each signal of :meth:`outputs` sits in the layout of :meth:`output_map`.

        Returns
        -------
        dict
            Name -> slice: ``tau`` (n), ``s``, ``sd``, ``d_hat``, ``e``, ``e_dot`` (``slots``
            each), ``saturated``, ``sigma_min``, ``damping`` (1 each) and, with ``observer``,
            ``tau_dist_hat`` (n), ``base_wrench_hat`` (6); ``"size"`` -> the total length.
        """
        slots = self.m if slots is None or slots < self.m else int(slots)
        sizes = [("tau", self.n)] + [(name, slots) for name in ("s", "sd", "d_hat", "e", "e_dot")]
        sizes += [("saturated", 1), ("sigma_min", 1), ("damping", 1)]
        if observer:
            sizes += [("tau_dist_hat", self.n), ("base_wrench_hat", 6)]
        return K.slices(sizes)

    def outputs_into(self, dst, slots=None, observer=False) -> None:
        """Write the values of :meth:`outputs_list` into ``dst`` (float64 array of length
        ``n + 5 slots + 3``, + n + 6 with ``observer``) with one gather, no list."""
        self._out_buf.take(self.output_map(slots, observer), out=dst)

    def gather_map(self, index) -> np.ndarray:
        """For :meth:`step_into`: where the measurement buffer's entries (MuJoCo order) are in a
        caller's block, given ``index`` (2n + 10 ints): the block positions of q (n), qd (n),
        base_quat (4), base_omega (3), base_vel (3), in that order."""
        n = self.n
        ix = np.asarray(index, dtype=np.int64).ravel()
        if ix.size != 2 * n + 10:
            raise ControllerError(
                f"gather index has {ix.size} entries; allowed: {2 * n + 10} (q, qd, base_quat, base_omega, base_vel)"
            )
        q, qd, quat, w, v = ix[:n], ix[n : 2 * n], ix[2 * n : 2 * n + 4], ix[2 * n + 4 : 2 * n + 7], ix[2 * n + 7 :]
        return np.concatenate([quat, q, v, w, qd])  # the order of the buffer

    def step_into(self, t, block, gather, dst, omap) -> bool:
        """:meth:`step` then :meth:`outputs_into` in one compiled call (the FMU's and the
        in-process loop's path): the measurements are ``block[gather]`` (``gather`` from
        :meth:`gather_map`), the outputs go to ``dst`` through ``omap`` (from :meth:`output_map`).

        Returns
        -------
        bool
            False if an output came out non-finite (the step was taken).

        Raises
        ------
        ControllerError
            As :meth:`step`, on a bad measurement (nothing changed then).
        """
        t = float(t)
        if self._cfns is None or not math.isfinite(t):
            g = self._split_block(block, gather)
            self.step(t, *g)
            self._out_buf.take(omap, out=dst)
            return bool(np.isfinite(dst).all())
        if self._pending is not None:
            meas = np.asarray(block, dtype=float)[gather]
            if np.isfinite(meas).all():
                self._apply_pending(meas)
        checking = self._state[K.S_CHECK] > 0
        nom = self.nominal
        first, do_latch = self._steps == 0, not self._started
        code = K.full_step_into(
            self._cfns,
            self._m_addr,
            self._d_addr,
            t,
            first,
            do_latch,
            not self._target_latched,
            block,
            gather,
            nom._qpos,
            nom._qvel,
            nom._Mc,
            self._meas,
            self._int_params,
            self._float_params,
            self._channel_params,
            self._state,
            self._theta,
            self._xi,
            self._out_buf,
            self._A,
            self._bvec,
            dst,
            omap,
        )
        if code == 1 or code == 2:
            raise self._measurement_error(t, *self._split_block(block, gather), code)
        if do_latch:
            self._started = self._target_latched = True
        self._steps += 1
        if checking:
            self._record_feasibility(t)
        return code == 0

    def compiled_pack(self):
        """The arrays of :func:`controller_fmu.kernel.full_step_into` that stay fixed from one step to
        the next, for a compiled closed loop that steps with :func:`controller_fmu.kernel.arrays_step_into`.

        Returns
        -------
        controller_fmu.kernel.ControllerArrays or None
            None when the controller steps through the bindings or has not taken its first step
            (which latches the references: take it with :meth:`step_into`). The loop must call
            :meth:`compiled_commit` with the number of steps it took.
        """
        if self._cfns is None or self._steps == 0 or not (self._started and self._target_latched):
            return None
        nom = self.nominal
        return K.ControllerArrays(
            self._cfns,
            self._m_addr,
            self._d_addr,
            nom._qpos,
            nom._qvel,
            nom._Mc,
            self._meas,
            self._int_params,
            self._float_params,
            self._channel_params,
            self._state,
            self._theta,
            self._xi,
            self._out_buf,
            self._A,
            self._bvec,
        )

    def compiled_commit(self, steps: int) -> None:
        """Count ``steps`` control steps a compiled loop took (see :meth:`compiled_pack`)."""
        self._steps += int(steps)

    def _split_block(self, block, gather):
        """The measurements ``(q, qd, base_quat, base_omega, base_vel)`` (copies) that
        :meth:`step_into` reads from ``block``."""
        n = self.n
        b = np.asarray(block, dtype=float)[gather]  # MuJoCo order [quat, q, v, w, qd]
        return b[4 : 4 + n], b[4 + n + 6 :], b[:4], b[4 + n + 3 : 4 + n + 6], b[4 + n : 4 + n + 3]

    @property
    def commanded_acceleration(self) -> np.ndarray:
        """``y_dd_cmd`` (m,) of the last step (units of y per s^2), a copy."""
        return self._o("ydd_cmd").copy()

    def task_map(self):
        """``(A, b)`` of the last step: ``y_dd = A theta_dd_A + b``, shapes (m, n_a), (m,); copies."""
        return self._A.copy(), self._bvec.copy()

    def active_acceleration(self) -> np.ndarray:
        """``theta_dd_A`` (n_a,) chosen at the last step, rad/s^2, a copy."""
        return self._o("thdd").copy()

    @property
    def compiled(self) -> bool:
        """True when the control step calls MuJoCo through its C functions (then, after the first
        step, :meth:`compiled_pack` hands its arrays to a compiled loop); False through the bindings."""
        return self._cfns is not None

    @property
    def started(self) -> bool:
        """True once the first step latched the references."""
        return self._started

    @property
    def q_b0(self) -> np.ndarray:
        """Latched reference attitude (4,), a copy."""
        return self._state[K.S_QB0 : K.S_QB0 + 4].copy()

    def reference(self, t):
        """Passive-joint reference (y_d, y_d_dot, y_d_ddot), each (n_p,), at time t (after the
        first step)."""
        n_p = self.partition.n_p
        tgt = self._channel_params[K.C_TARGET, :n_p].copy()
        if self.task == 1:
            return tgt, np.zeros(n_p), np.zeros(n_p)
        T = self.config.move_time
        p, dp, ddp = quintic_profile((float(t) - self._state[K.S_T0]) / T)
        y0 = self._channel_params[K.C_Y0, :n_p].copy()
        dy = tgt - y0
        return y0 + p * dy, dp / T * dy, ddp / (T * T) * dy
