"""Validated controller parameters: :class:`ControllerConfig` and its vocabularies.

The dataclass checks each field's type and range on construction (one-line
:class:`ControllerError` naming the field and what is allowed); :data:`MODES`, :data:`TASKS`,
:data:`REFERENCE_PROFILES` and :data:`RATE_ESTIMATES` list the allowed names, whose positions are
the FMU's and the kernel's integer codes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .errors import ControllerError
from .flight import (
    ANGLE_FILTER_HZ,
    ESTIMATE_RATE_LIMIT,
    ESTIMATE_STARTUP_RATE_LIMIT,
    FLIGHT_ARMATURE_KGM2,
    JOINT_RATE_LIMIT,
    OBSERVER_BASE_TWIST,
    PATH_ACCEL_S,
    RATE_SERVO_GAIN,
    RATE_SERVO_RESERVE,
)
from .observer import FLIGHT_GAIN, check_gain

__all__ = ["ControllerConfig", "MODES", "TASKS", "REFERENCE_PROFILES", "RATE_ESTIMATES", "ANGLE_ESTIMATES"]

#: mode names; FMU integer codes are the positions (0 TSMC, 1 AFTSMC, 2 baseline)
MODES = ("TSMC", "AFTSMC", "baseline")
TASKS = (1, 2)
#: task-1 reference profiles; kernel codes are the positions (``kernel.PROFILE_*``)
REFERENCE_PROFILES = ("step", "rate-limited")
#: joint-rate estimates of the law and the observer; kernel codes are the positions (``fp[F_RATE]``)
RATE_ESTIMATES = ("measured", "filtered")
ANGLE_ESTIMATES = ("measured", "fused")
BASE_TWISTS = ("measured", "momentum")
_PER_CHANNEL_POSITIVE = ("alpha", "k", "eta", "b", "gamma", "s_range", "sd_range", "d_range")


def _is_num(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _as_tuple_or_scalar(name, v):
    """Scalar -> float; sequence -> tuple of float; anything else -> ControllerError."""
    if _is_num(v):
        return float(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        vals = list(np.asarray(v).ravel()) if isinstance(v, np.ndarray) else list(v)
        if not vals or not all(_is_num(x) for x in vals):
            raise ControllerError(f"{name} must be a number or a non-empty list of numbers (got {v!r})")
        return tuple(float(x) for x in vals)
    raise ControllerError(f"{name} must be a number or a list of numbers (got {v!r})")


@dataclass(frozen=True)
class ControllerConfig:
    """Configuration of :class:`SwingFailureController` (SI units; validated on construction).

    Per-channel parameters (``alpha, k, eta, b, gamma, s_range, sd_range, d_range``) take one value
    for every controlled variable or one per controlled variable (m values); in task 2 a pair
    ``(v_passive, v_attitude)`` is also accepted (the paper's eta1, eta2).

    Attributes
    ----------
    mode : {"TSMC", "AFTSMC", "baseline"} or {0, 1, 2}
        Control law (integers are the FMU codes; stored as the name).
    task : {1, 2}
        1 regulate the passive joints to constant targets; 2 track a quintic on the passive
        joint(s) while holding the base attitude at its latched initial value.
    model_file : str or None
        Nominal MJCF; None/"" = bundled ``controller_fmu/models/ssrms7.xml``.
    free_swinging : sequence of bool, length n
        Joints the controller treats as passive (required).
    target : sequence of float or None
        Target angles, rad: n values (used at passive joints only) or n_p values (one per passive
        joint, ascending joint order). None = hold the passive angles latched at the first step.
    move_time : float
        Duration of the task-2 quintic, s (> 0).
    control_step : float
        Sample time, s (> 0): the backward difference of s and the adaptation step.
    P, Q : int
        Odd positive exponents with P < Q (manifold power P/Q). Defaults 3, 5 (seed).
    alpha, k, eta, b : float or sequence
        Manifold gain (rad^(1-P/Q)/s), reaching-law linear gain (1/s), switching gain
        (rad/s^2), boundary layer (rad/s); all > 0. Defaults 0.1, 0.1, 0.3, 0.03: the paper's
        alpha, k and b; eta = 0.3 is the flight configuration's (the paper's run 13).
    e_min : float
        Floor of ``|e|`` in ``|e|^(P/Q-1)`` (rad, > 0), default 1e-4.
    gamma : float or sequence
        Fuzzy adaptation rate (> 0), default 20 (prototype finding, docs/design.md §7.7:
        task-2 AFTSMC needs fast adaptation; on our task-1 test scenario gamma = 5 leaves 0.23 deg
        at eta = 0.1, gamma = 50 tracks better at +30 % torque peak).
    s_range : float or sequence
        Universe of s (rad/s, > 0), default 0.1 (~3 b: s lives mostly in the boundary layer; a
        20 deg error at rest starts at s0 = alpha 0.349^0.6 = 0.053).
    sd_range : float or sequence
        Universe of s_dot (rad/s^2, > 0), default 1.0 (of the order of the TSMC switching gain
        that covers the lumped disturbance).
    d_range : float or sequence
        Expected disturbance scale in y_dd units (rad/s^2, > 0), default 0.5 (prototype finding);
        sets the prior centres and the default projection bound.
    theta_max : float, sequence or None
        Projection bound ``|theta_l| <= theta_max``; None = 2 d_range.
    theta_init : {"zero", "prior"}
        Initial fuzzy parameters: "zero" (pure adaptation, default: the prototype's converging
        choice; the rule-table prior injects a PD-like term ~d_range (s + s_dot) from the first
        step, which on our task-1 test scenario raised the AFTSMC eta=0.1 torque peak from 263
        to 682 N.m for a similar final error) or "prior" (``d_range c_h``).
    sd_filter_steps : float
        Low-pass time constant of the s_dot estimate in control steps (>= 0; 0 = no filter),
        default 5.
    tau_max : float or sequence (n)
        Symmetric clip of commanded torques, N.m (> 0), default 1e4 (so studies see raw peaks).
    K_n : float
        Null-space damping of redundant active-joint motion, 1/s (>= 0). Default 1.0, from our
        own closed-loop sweeps on the nominal arm: (i) the zero dynamics of the passive-joint task
        are damped only in the null space of A, the range part being driven by the Coriolis term
        b(q, nu); with K_n = 0.2 an undisturbed start with 0.5 rad/s on the active joints tumbles
        the arm, with K_n = 1 it settles (tested up to 1 rad/s); (ii) with links +20 % and
        20-30 N.m at 0.2 Hz on joints 1-3, K_n = 0.2 lets the redundant joints drift until TSMC
        eta=0.1 and AFTSMC diverge, K_n = 1 gives the paper's task-1 pattern (TSMC 1.5 and AFTSMC
        0.1/0.3 converge, TSMC 0.1 fails). An earlier prototype (docs/design.md §9.2) saw AFTSMC
        fail at 0.5 on its arm: studies should sweep K_n.
    K_np : float
        Null-space stiffness toward the active-joint angles latched at the first step, 1/s^2
        (>= 0); the null-space target is ``z = -K_n theta_dot_A - K_np (theta_A - theta_A0)``.
        Default 0 (a damping-only null space); an option for disturbances that make the
        redundant joints drift.
    sigma_0, lambda_max : float
        Damped pseudo-inverse: damping starts below sigma_min(A) = sigma_0 and reaches
        lambda_max at sigma_min = 0. Defaults 0.05, 0.05 (the study's configurations stay above
        0.17; 0.05 only engages near a coupling singularity).
    lqr_q, lqr_r : (float, float), float
        Baseline LQR weights on (e, e_dot) and on the acceleration; defaults (1, 1), 1 give
        K_p = 1 1/s^2, K_d = sqrt(3) 1/s (omega_n = 1 rad/s, zeta = 0.87).
    observer_gain : float or sequence (n)
        K_O of the generalized-momentum disturbance observer, 1/s (:mod:`controller_fmu.observer`;
        beyond the paper: it cancels the joint disturbance where it enters, at the active
        joints), ``0 <= K_O <= 1 / control_step`` (the stability bound ``K_O h <= 1`` of the
        discrete observer). Its estimate at the active
        joints is subtracted from the commanded torque; the passive-joint and base parts are
        reported only. Default :data:`controller_fmu.observer.FLIGHT_GAIN` (20 pi = 62.8 1/s: the
        corner a decade above the 0.05-1 Hz disturbance band, K_O h = 0.063 at 1 ms), the flight
        configuration; 0 = off, the paper's law unchanged (torque bit for bit). One value per
        joint (n values, each in that range, not all 0) sets the joint rows' gains (the base rows
        take the largest); :func:`controller_fmu.gains.observer_gain_rule` gives them from the
        nominal model, the rate noise and the step (docs/design.md §13.5 rule 1).
    observer_rate_limit : float
        Rate limit R of the applied estimate, N.m/s per joint (>= 0; 0 = off; default
        :data:`controller_fmu.flight.ESTIMATE_RATE_LIMIT`, 1865.6): the torque
        subtracted at the active joints follows the observer's residual r through
        ``|r_a,k - r_a,(k-1)| <= R h``, starting at 0 (the soft start); ``tau_dist_hat`` stays r.
        ``R = 8 beta HF_max / W`` (beta = 1/2; docs/design.md §13.4).
    observer_startup_rate_limit : float
        Rate limit R_0 of the applied estimate's start-up, N.m/s per joint (>= 0; 0 = R from the
        first step; default :data:`controller_fmu.flight.ESTIMATE_STARTUP_RATE_LIMIT`): a joint's
        applied estimate slews at R_0 until it first reaches the residual, then at R
        (docs/design.md §13.12).
    observer_filter_hz : float
        Corner of a first-order filter on r before the rate limit, Hz (> 0; 0 or inf = off, default),
        sampled exactly (pole ``exp(-2 pi f h)``): with the observer's own lag a second-order
        estimate chain (docs/design.md §13.5 rule 2). :mod:`controller_fmu.estimate`.
    observer_base_twist : {"measured", "momentum"}
        The base twist the observer's residual uses: "measured" (the base's sensors) or (default,
        :data:`controller_fmu.flight.OBSERVER_BASE_TWIST`) the one
        the system's momentum gives with the joint rates the observer uses (``rate_estimate``; no
        external wrench: the
        momentum latched at the first step; :func:`controller_fmu.kernel._momentum_twist`). The
        joint-rate noise then reaches the residual through the arm's reduced (free-floating)
        inertia instead of its fixed-base rows (docs/design.md §13.10).
    rate_estimate : {"measured", "filtered"}
        The joint rates the law and the observer use: "measured" (default) or a first-order filter
        of them of corner ``rate_filter_hz`` (lag ``b h / (1 - b)``, ``b = exp(-2 pi f h)``: 2.71 ms
        at 50 Hz and 1 ms). The base rates stay measured.
    rate_filter_hz : float
        Corner of the rate estimate's filter, Hz (finite, > 0), default 50.
    angle_estimate : {"measured", "fused"}
        The joint angles the law and the observer use: "measured" or (default) the measured
        angles fused with the integrated rates at corner ``angle_filter_hz`` (the steady-state
        Kalman filter of :func:`controller_fmu.estimate.fusion_corner_rule`): an output-side
        sensor's quantum then stays out of the error, the sliding variables and M(q).
    angle_filter_hz : float
        Corner of the angle fusion, Hz (finite, > 0), default
        :data:`controller_fmu.flight.ANGLE_FILTER_HZ` (0.129 Hz: the rule at the "nominal" sensors).
    armature : float or sequence (n)
        Reflected rotor inertia ``J_m N^2`` of each joint's drive in the nominal model, kg.m^2
        (>= 0; MuJoCo's ``dof_armature`` of the arm joints), default the flight arm's 100 kg.m^2
        (docs/design.md §13.2; the paper's arm has 0). A
        free-swinging joint is decoupled from its gear: its armature is 0 in the nominal model
        while it is passive (from the step its failure is reported on).
    reference_profile : {"step", "rate-limited"}
        Task 1's reference. "step": the constant target from the first step (the paper's task 1).
        "rate-limited" (default): a rate-limited path (cycloidal acceleration phases) from the latched passive angles to
        the targets whose cruise keeps the law's own allocation within ``rate_margin`` of
        ``joint_rate_limit`` at the latched pose (:mod:`controller_fmu.kernel`: ``v_P = rate_margin
        joint_rate_limit / rho``, ``rho = ||A^+ d||_inf / ||d||_inf``); needs ``joint_rate_limit >
        0``. Task 2 keeps its quintic over ``move_time`` under either value (a smooth
        reference already; the joint-rate limit still applies).
    joint_rate_limit : float
        Rate limit of every active joint, rad/s (>= 0; 0 = off). Default 0.0698 rad/s (4 deg/s),
        the SSRMS class. On: the active accelerations are bounded so that every active joint's
        rate stays within the limit one control step ahead (see
        :class:`SwingFailureController`).
    rate_servo_gain : float
        Gain k_w of the joint-rate servo, 1/s (>= 0): each active acceleration is bounded to
        ``k_w (+-limit - theta_dot)``; 0 = the one-step bound ``k_w = 1 / h``. Default
        :data:`controller_fmu.flight.RATE_SERVO_GAIN` (19.3 1/s: a tenth of the inverse lag of the
        "nominal" sensing and torque chain).
    rate_servo_reserve : float
        Fraction of ``joint_rate_limit`` the servo keeps in reserve, in [0, 0.5]: it holds the
        measured rate to ``(1 - reserve) limit``. Default
        :data:`controller_fmu.flight.RATE_SERVO_RESERVE` (0.05).
    rate_margin : float
        Fraction of ``joint_rate_limit`` the rate-limited path plans for, in (0, 1], default 0.8
        (the rest is the reserve of the sliding law and the disturbance).
    path_accel_s : float
        Acceleration (and deceleration) time of the rate-limited path, s (> 0), default
        :data:`controller_fmu.flight.PATH_ACCEL_S` (2 s).
    sigma_feasible : float
        A passive set reported at run time (:meth:`SwingFailureController.set_failed`) is
        infeasible when ``sigma_min(A) < sigma_feasible`` at the step it is reported (>= 0),
        default 0.05 (= the damping threshold ``sigma_0``: below it the damped pseudo-inverse
        does not realise the commanded accelerations).
    """

    mode: object = "AFTSMC"
    task: int = 1
    model_file: object = None
    free_swinging: object = None
    target: object = None
    move_time: float = 20.0
    control_step: float = 1e-3
    P: int = 3
    Q: int = 5
    alpha: object = 0.1
    k: object = 0.1
    eta: object = 0.3
    b: object = 0.03
    e_min: float = 1e-4
    gamma: object = 20.0
    s_range: object = 0.1
    sd_range: object = 1.0
    d_range: object = 0.5
    theta_max: object = None
    theta_init: str = "zero"
    sd_filter_steps: float = 5.0
    tau_max: object = 1e4
    K_n: float = 1.0
    K_np: float = 0.0
    sigma_0: float = 0.05
    lambda_max: float = 0.05
    lqr_q: object = (1.0, 1.0)
    lqr_r: float = 1.0
    observer_gain: object = FLIGHT_GAIN
    observer_rate_limit: float = ESTIMATE_RATE_LIMIT
    observer_startup_rate_limit: float = ESTIMATE_STARTUP_RATE_LIMIT
    observer_filter_hz: float = math.inf
    observer_base_twist: str = OBSERVER_BASE_TWIST
    rate_estimate: str = "measured"
    rate_filter_hz: float = 50.0
    angle_estimate: str = "fused"
    angle_filter_hz: float = ANGLE_FILTER_HZ
    armature: object = FLIGHT_ARMATURE_KGM2
    reference_profile: str = "rate-limited"
    joint_rate_limit: float = JOINT_RATE_LIMIT
    rate_servo_gain: float = RATE_SERVO_GAIN
    rate_servo_reserve: float = RATE_SERVO_RESERVE
    rate_margin: float = 0.8
    path_accel_s: float = PATH_ACCEL_S
    sigma_feasible: float = 0.05

    def __post_init__(self):
        put = lambda name, v: object.__setattr__(self, name, v)  # noqa: E731
        # mode
        mode = self.mode
        if _is_num(mode) and float(mode).is_integer() and 0 <= int(mode) < len(MODES):
            mode = MODES[int(mode)]
        elif isinstance(mode, str):
            low = {m.lower(): m for m in MODES}
            mode = low.get(mode.strip().lower(), mode)
        if mode not in MODES:
            raise ControllerError(f"mode is {self.mode!r}; allowed: TSMC, AFTSMC, baseline or 0, 1, 2")
        put("mode", mode)
        if not (_is_num(self.task) and float(self.task).is_integer() and int(self.task) in TASKS):
            raise ControllerError(f"task is {self.task!r}; allowed: 1 or 2")
        put("task", int(self.task))
        if (
            self.model_file is not None
            and not isinstance(self.model_file, (str, bytes))
            and not hasattr(self.model_file, "__fspath__")
        ):
            raise ControllerError(f"model_file must be a path string or None (got {self.model_file!r})")
        # free_swinging
        fs = self.free_swinging
        if fs is None:
            raise ControllerError("free_swinging is required; allowed: one bool per joint")
        if isinstance(fs, (str, bytes)) or not hasattr(fs, "__len__"):
            raise ControllerError(f"free_swinging must be a list of bools, one per joint (got {fs!r})")
        fs_vals = list(np.asarray(fs).ravel()) if isinstance(fs, np.ndarray) else list(fs)
        if not all(isinstance(x, (bool, np.bool_)) or (_is_num(x) and x in (0, 1)) for x in fs_vals):
            raise ControllerError(f"free_swinging must hold bools (got {fs!r})")
        fs_t = tuple(bool(x) for x in fs_vals)
        if not any(fs_t):
            raise ControllerError("free_swinging has no passive joint; allowed: at least one True")
        put("free_swinging", fs_t)
        # target
        if self.target is not None:
            tgt = _as_tuple_or_scalar("target", self.target)
            tgt = (tgt,) if isinstance(tgt, float) else tgt
            if not all(math.isfinite(x) for x in tgt):
                raise ControllerError("target has a non-finite value; allowed: finite angles in rad")
            put("target", tgt)
        # scalars
        for name in ("move_time", "control_step", "e_min", "lqr_r"):
            v = getattr(self, name)
            if not _is_num(v) or not math.isfinite(v) or v <= 0:
                raise ControllerError(f"{name} must be a finite number > 0 (got {v!r})")
            put(name, float(v))
        for name in ("K_n", "K_np", "sigma_0", "lambda_max", "sd_filter_steps"):
            v = getattr(self, name)
            if not _is_num(v) or not math.isfinite(v) or v < 0:
                raise ControllerError(f"{name} must be a finite number >= 0 (got {v!r})")
            put(name, float(v))
        # exponents
        for name in ("P", "Q"):
            v = getattr(self, name)
            if not _is_num(v) or not math.isfinite(v) or not float(v).is_integer() or v <= 0:
                raise ControllerError(f"{name} must be a positive odd integer (got {v!r})")
            if int(v) % 2 == 0:
                raise ControllerError(f"{name} must be odd (got {int(v)})")
            put(name, int(v))
        if self.P >= self.Q:
            raise ControllerError(f"P must be < Q (got P={self.P}, Q={self.Q})")
        # per-channel positives
        for name in _PER_CHANNEL_POSITIVE + ("tau_max",):
            v = _as_tuple_or_scalar(name, getattr(self, name))
            vals = (v,) if isinstance(v, float) else v
            if not all(math.isfinite(x) and x > 0 for x in vals):
                raise ControllerError(f"{name} must be finite and > 0 (got {getattr(self, name)!r})")
            put(name, v)
        if self.theta_max is not None:
            v = _as_tuple_or_scalar("theta_max", self.theta_max)
            vals = (v,) if isinstance(v, float) else v
            if not all(math.isfinite(x) and x > 0 for x in vals):
                raise ControllerError(f"theta_max must be finite and > 0 or None (got {self.theta_max!r})")
            put("theta_max", v)
        if self.theta_init not in ("zero", "prior"):
            raise ControllerError(f"theta_init is {self.theta_init!r}; allowed: zero, prior")
        lq = _as_tuple_or_scalar("lqr_q", self.lqr_q)
        if isinstance(lq, float) or len(lq) != 2 or not all(math.isfinite(x) and x >= 0 for x in lq) or lq[0] <= 0:
            raise ControllerError(f"lqr_q must be two finite weights (q_e > 0, q_v >= 0) (got {self.lqr_q!r})")
        put("lqr_q", lq)
        og = self.observer_gain
        if isinstance(og, (list, tuple, np.ndarray)) and not isinstance(og, (str, bytes)):
            flat = list(np.asarray(og).ravel()) if isinstance(og, np.ndarray) else list(og)
            if len(flat) < 2:  # one gain is a number, not a list
                check_gain(og, self.control_step)
            put("observer_gain", tuple(check_gain(x, self.control_step) for x in flat))
        else:
            put("observer_gain", check_gain(og, self.control_step))
        for name, off in (("observer_rate_limit", "off"), ("observer_startup_rate_limit", "observer_rate_limit")):
            v = getattr(self, name)
            if not _is_num(v) or not math.isfinite(v) or v < 0:
                raise ControllerError(f"{name} must be a finite number >= 0 N.m/s (0 = {off}; got {v!r})")
            put(name, float(v))
        for name in ("observer_filter_hz", "rate_filter_hz", "angle_filter_hz"):
            v = getattr(self, name)
            off_ok = name == "observer_filter_hz"  # 0 or inf: off (0 as the FMU and JSON spell it)
            if off_ok and _is_num(v) and v == 0:
                v = math.inf
            if not _is_num(v) or math.isnan(v) or v <= 0 or (math.isinf(v) and not off_ok):
                rng = "(0, inf] Hz (0 or inf = off)" if off_ok else "(0, inf) Hz"
                raise ControllerError(f"{name} must be a number in {rng} (got {v!r})")
            put(name, float(v))
        if self.observer_base_twist not in BASE_TWISTS:
            raise ControllerError(
                f"observer_base_twist is {self.observer_base_twist!r}; allowed: {', '.join(BASE_TWISTS)}"
            )
        if self.rate_estimate not in RATE_ESTIMATES:
            raise ControllerError(f"rate_estimate is {self.rate_estimate!r}; allowed: measured, filtered")
        if self.angle_estimate not in ANGLE_ESTIMATES:
            raise ControllerError(f"angle_estimate is {self.angle_estimate!r}; allowed: {', '.join(ANGLE_ESTIMATES)}")
        # drives, joint-rate limit, reference profile, feasibility
        arm = self.armature
        vals = None
        if _is_num(arm):
            vals = (float(arm),)
        elif isinstance(arm, (list, tuple, np.ndarray)) and not isinstance(arm, (str, bytes)):
            flat = list(np.asarray(arm).ravel()) if isinstance(arm, np.ndarray) else list(arm)
            if flat and all(_is_num(x) for x in flat):
                vals = tuple(float(x) for x in flat)
        if vals is None or not all(math.isfinite(x) and x >= 0 for x in vals):
            raise ControllerError(f"armature must be finite and >= 0 kg.m^2, one value or one per joint (got {arm!r})")
        put("armature", vals[0] if _is_num(arm) else vals)
        if self.reference_profile not in REFERENCE_PROFILES:
            raise ControllerError(f"reference_profile is {self.reference_profile!r}; allowed: step, rate-limited")
        for name, lo, hi, lo_open in (
            ("joint_rate_limit", 0.0, math.inf, False),
            ("rate_servo_gain", 0.0, math.inf, False),
            ("rate_servo_reserve", 0.0, 0.5, False),
            ("rate_margin", 0.0, 1.0, True),
            ("path_accel_s", 0.0, math.inf, True),
            ("sigma_feasible", 0.0, math.inf, False),
        ):
            v = getattr(self, name)
            ok = _is_num(v) and math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
            if not ok:
                rng = ("(" if lo_open else "[") + f"{lo:g}, " + (f"{hi:g}]" if math.isfinite(hi) else "inf)")
                raise ControllerError(f"{name} must be a finite number in {rng} (got {v!r})")
            put(name, float(v))
        if self.reference_profile == "rate-limited":
            if self.joint_rate_limit <= 0:
                raise ControllerError(
                    "reference_profile 'rate-limited' needs joint_rate_limit > 0 rad/s (got 0: the limit is off)"
                )

    @property
    def mode_code(self) -> int:
        """FMU integer code of the mode (0 TSMC, 1 AFTSMC, 2 baseline)."""
        return MODES.index(self.mode)

    def as_dict(self) -> dict:
        """Field name -> value (tuples as lists)."""
        return {
            f.name: (list(getattr(self, f.name)) if isinstance(getattr(self, f.name), tuple) else getattr(self, f.name))
            for f in fields(self)
        }
