"""FMU entry module of the controller FMU ``SwingFailureController`` (pythonfmu 0.7.0, FMI 2.0 CS).

A thin adapter: it maps FMI variables onto one :class:`controller_fmu.SwingFailureController`
and nothing else. The control law lives in the ``controller_fmu`` package, bundled in the FMU's
``resources/controller_fmu/`` (with its nominal ``models/ssrms7.xml``), so the FMU runs outside
this repository. The module name is unique (``freeswing_controller``): every pythonfmu FMU in a
process shares one interpreter and one ``sys.modules``.

Interface (architecture.md section 4). Fixed sizes, set when the FMU is built:

* ``N_JOINTS`` = 7 arm joints (index i);
* ``J_MAX`` = 4 controlled-variable slots (index j): the largest m of the seed's two tasks
  (task 1: one per passive joint, up to 3 on a 7-joint arm; task 2: 1 passive joint + 3 base
  attitude components). Slots j > m are unused: parameters there are ignored, outputs stay 0.
  A configuration with m > 4 (task 2 with two passive joints) is rejected at initialisation.

Task 2 channel order: j = 1 the passive joint, j = 2..4 the base attitude components x, y, z.

Timing: a sampled (digital) controller. ``doStep(t_k, h)`` samples the inputs (the plant outputs
at t_k), computes the torque and holds it: after the step the outputs are the torque to apply
over [t_k, t_k + h]. Outputs therefore have no direct feedthrough (``dependencies=""``): a
Gauss-Seidel master steps the controller first, then the plant; a Jacobi master (libcosim) gives
the plant the previous step's torque, i.e. one communication step of delay.

Errors: bad parameters or a missing model file are logged with status Error at
exitInitializationMode, and every later ``doStep`` returns ``fmi2Discard`` with that reason.
(pythonfmu 0.7.0 cannot return ``fmi2Error`` from Python: an exception becomes ``fmi2Fatal``,
after which ``fmi2FreeInstance`` double-frees Python objects and crashes the host; so no callback
here raises.) Non-finite inputs, a communication step other than ``control_step`` and any
numerical trouble in ``doStep`` are logged and returned as ``fmi2Discard``.
No FMU state get/set: the controller object offers no full-state snapshot.
"""

from __future__ import annotations

import dataclasses
import math
import traceback

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

import importlib
import pkgutil
from pathlib import Path

import controller_fmu as _ctrl_pkg
from controller_fmu import ControllerConfig, ControllerError, SwingFailureController

# Import every submodule now (some are imported lazily, e.g. the baseline design): all FMUs of a
# process share sys.modules, and the folder the package was first imported from (possibly
# another FMU's extraction folder) can be gone later.
for _m in pkgutil.walk_packages(_ctrl_pkg.__path__, "controller_fmu."):
    importlib.import_module(_m.name)

__all__ = ["SwingFailureController_FMU", "N_JOINTS", "J_MAX", "MODEL_NAME", "variables",
           "model_info", "PARAMETER_FIELDS"]

MODEL_NAME = "SwingFailureController"
N_JOINTS = 7
J_MAX = 4
_Q0_DEG = (0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0)
_FAILED = (False, False, False, True, False, True, False)     # the seed's task 1: joints 4, 6
_INF = math.inf
#: start value = the ControllerConfig default of the field of the same name (one source of truth)
_CFG = object()
_CONFIG_DEFAULTS = {f.name: f.default for f in dataclasses.fields(ControllerConfig)}

# ----------------------------------------------------------------------------- variable table
# (name, type, size, causality, variability, unit, min, max, start, text);
# size "n" (joints), "j" (controlled-variable slots), an int, or None (scalar)
_TABLE = (
    ("mode", "Integer", None, "parameter", "fixed", None, 0, 2, 1,
     "control law: 0 TSMC, 1 AFTSMC, 2 baseline (computed-torque PD on the same coupling)"),
    ("task", "Integer", None, "parameter", "fixed", None, 1, 2, 1,
     "1 regulate the passive joints to target; 2 track a quintic to target on the passive joint "
     "while holding the base attitude at its initial value"),
    ("model_file", "String", None, "parameter", "fixed", None, None, None, "",
     "nominal MJCF of the controller; empty = the bundled nominal ssrms7.xml (controller_fmu/models)"),
    ("free_swinging", "Boolean", "n", "parameter", "fixed", None, None, None, _FAILED,
     "joint the controller treats as passive (failed free-swinging)"),
    ("target", "Real", "n", "parameter", "tunable", "rad", -_INF, _INF,
     tuple(math.radians(q + (20.0 if f else 0.0)) for q, f in zip(_Q0_DEG, _FAILED)),
     "desired angle of passive joint i (used at passive joints only; tunable between steps)"),
    ("move_time", "Real", None, "parameter", "fixed", 's', 0.0, _INF, _CFG,
     'duration of the task-2 quintic reference (> 0)'),
    ("control_step", "Real", None, "parameter", "fixed", 's', 0.0, 1.0, _CFG,
     'controller sample time; every communication step must equal it'),
    ("P", "Integer", None, "parameter", "fixed", None, 1, 99, _CFG,
     'numerator of the terminal-sliding power P/Q (odd, P < Q)'),
    ("Q", "Integer", None, "parameter", "fixed", None, 1, 99, _CFG,
     'denominator of the terminal-sliding power P/Q (odd)'),
    ("alpha", "Real", 'j', "parameter", "fixed", '1/s', 0.0, _INF, _CFG,
     'manifold gain, s = e_dot + alpha sig(e)^(P/Q) (rad^(1-P/Q)/s; > 0)'),
    ("k", "Real", 'j', "parameter", "fixed", '1/s', 0.0, _INF, _CFG,
     'linear gain of the reaching law s_dot = -eta sat(s) - k s (> 0)'),
    ("eta", "Real", 'j', "parameter", "fixed", 'rad/s2', 0.0, _INF, _CFG,
     'switching gain of the reaching law (> 0)'),
    ("b", "Real", 'j', "parameter", "fixed", 'rad/s', 0.0, _INF, _CFG,
     'boundary-layer half width of the sinusoidal saturation sat(s) (> 0)'),
    ("e_min", "Real", None, "parameter", "fixed", 'rad', 0.0, _INF, _CFG,
     'floor of |e| in |e|^(P/Q-1) (> 0)'),
    ("gamma", "Real", 'j', "parameter", "fixed", '1/s2', 0.0, _INF, _CFG,
     'adaptation rate of the fuzzy parameters, theta_dot = gamma s xi (> 0)'),
    ("s_range", "Real", 'j', "parameter", "fixed", 'rad/s', 0.0, _INF, _CFG,
     'universe of the fuzzy input s (normalisation; > 0)'),
    ("sd_range", "Real", 'j', "parameter", "fixed", 'rad/s2', 0.0, _INF, _CFG,
     'universe of the fuzzy input s_dot (normalisation; > 0)'),
    ("d_range", "Real", 'j', "parameter", "fixed", 'rad/s2', 0.0, _INF, _CFG,
     'expected disturbance scale: prior rule centres and default projection bound (> 0)'),
    ("theta_max", "Real", 'j', "parameter", "fixed", 'rad/s2', 0.0, _INF, _CFG,
     'projection bound |theta_l| <= theta_max; 0 = default 2 d_range'),
    ("theta_init", "String", None, "parameter", "fixed", None, None, None, _CFG,
     "initial fuzzy parameters: 'zero' (pure adaptation) or 'prior' (rule table d_range c_h)"),
    ("sd_filter_steps", "Real", None, "parameter", "fixed", '1', 0.0, _INF, _CFG,
     'low-pass time constant of the s_dot estimate in control steps (0 = no filter)'),
    ("tau_max", "Real", 'n', "parameter", "fixed", 'N.m', 0.0, _INF, _CFG,
     'actuator saturation of the active joint: commanded torque is clipped (and counted) (> 0)'),
    ("K_n", "Real", None, "parameter", "fixed", '1/s', 0.0, _INF, _CFG,
     'null-space damping of the redundant active-joint motion (>= 0; 0 = minimum norm)'),
    ("K_np", "Real", None, "parameter", "fixed", '1/s2', 0.0, _INF, _CFG,
     'null-space stiffness toward the initial active-joint angles, '
     'z = -K_n theta_dot_A - K_np (theta_A - theta_A0) (>= 0)'),
    ("sigma_0", "Real", None, "parameter", "fixed", '1', 0.0, _INF, _CFG,
     'damped pseudo-inverse: damping starts when sigma_min(A) falls below sigma_0'),
    ("lambda_max", "Real", None, "parameter", "fixed", '1', 0.0, _INF, _CFG,
     'damped pseudo-inverse: damping reached at sigma_min(A) = 0'),
    ("lqr_q", "Real", 2, "parameter", "fixed", '1', 0.0, _INF, _CFG,
     'baseline LQR state weights on (e, e_dot) (q_e > 0)'),
    ("lqr_r", "Real", None, "parameter", "fixed", '1', 0.0, _INF, _CFG,
     'baseline LQR weight on the commanded acceleration (> 0)'),
    ("q", "Real", "n", "input", "continuous", "rad", -_INF, _INF,
     tuple(math.radians(v) for v in _Q0_DEG), "measured joint angle"),
    ("qd", "Real", "n", "input", "continuous", "rad/s", -_INF, _INF, 0.0, "measured joint rate"),
    ("base_quat", "Real", 4, "input", "continuous", "1", -1.0, 1.0, (1.0, 0.0, 0.0, 0.0),
     "measured base attitude quaternion, scalar first (w, x, y, z), base to inertial"),
    ("base_omega", "Real", 3, "input", "continuous", "rad/s", -_INF, _INF, 0.0,
     "measured base angular velocity, base body frame"),
    ("base_vel", "Real", 3, "input", "continuous", "m/s", -_INF, _INF, 0.0,
     "measured base origin velocity, inertial frame"),
    ("tau", "Real", "n", "output", "discrete", "N.m", None, None, 0.0,
     "commanded joint torque, held over the coming step (0 at passive joints)"),
    ("s", "Real", "j", "output", "discrete", "rad/s", None, None, 0.0,
     "sliding variable of controlled variable j"),
    ("sd", "Real", "j", "output", "discrete", "rad/s2", None, None, 0.0,
     "filtered rate of the sliding variable"),
    ("d_hat", "Real", "j", "output", "discrete", "rad/s2", None, None, 0.0,
     "fuzzy estimate of the lumped disturbance (0 unless AFTSMC)"),
    ("e", "Real", "j", "output", "discrete", "rad", None, None, 0.0,
     "tracking error y - y_d of controlled variable j"),
    ("e_dot", "Real", "j", "output", "discrete", "rad/s", None, None, 0.0,
     "tracking error rate"),
    ("saturated", "Integer", None, "output", "discrete", None, 0, N_JOINTS, 0,
     "number of torque components clipped at tau_max in the last step"),
    ("sigma_min", "Real", None, "output", "discrete", "1", 0.0, None, 0.0,
     "dynamic coupling degree sigma_min(A) of the last step"),
    ("damping", "Real", None, "output", "discrete", "1", 0.0, None, 0.0,
     "damping lambda of the pseudo-inverse in the last step"),
)
#: FMU parameter base names -> ControllerConfig fields (same names)
PARAMETER_FIELDS = tuple(r[0] for r in _TABLE if r[3] == "parameter")
_PER_CHANNEL = tuple(r[0] for r in _TABLE if r[3] == "parameter" and r[2] == "j")
_OUTPUTS = tuple(r[0] for r in _TABLE if r[3] == "output")


def _size(size) -> int | None:
    return {"n": N_JOINTS, "j": J_MAX}.get(size, size)


def variables() -> list[dict]:
    """The FMU's scalar variables in value-reference order (pure data, for the build patcher).

    Returns
    -------
    list of dict
        Keys as in ``freeswing_plant.variables``. Outputs are ``initial="exact"`` (their start
        value 0 holds until the first step): no InitialUnknowns, ``output_depends`` empty.
    """
    out = []
    for (name, typ, size, caus, var, unit, lo, hi, start, text) in _TABLE:
        k = _size(size)
        if start is _CFG:
            start = _CONFIG_DEFAULTS[name]
            if name == "theta_max" and start is None:
                start = 0.0            # the FMU's code for "default: 2 d_range"
            if isinstance(start, list):
                start = tuple(start)
        for i in (range(k) if k is not None else [None]):
            st = start[i] if isinstance(start, tuple) else start
            row = dict(name=name if i is None else f"{name}[{i + 1}]", base=name, index=i,
                       type=typ, causality=caus, variability=var,
                       initial={"parameter": "exact", "output": "exact"}.get(caus),
                       unit=unit, min=lo, max=hi, start=st,
                       description=text if i is None else f"{text} ({_element(size, name, i)})",
                       vr=len(out))
            if caus == "output":
                row["initial_depends"] = None
                row["output_depends"] = ()
            out.append(row)
    return out


def _element(size, name: str, i: int) -> str:
    if size == "j":
        return f"controlled variable {i + 1}"
    if name == "base_quat":
        return "wxyz"[i]
    if name in ("base_omega", "base_vel"):
        return "xyz"[i]
    if name == "lqr_q":
        return ("e", "e_dot")[i]
    return f"joint {i + 1}"


def model_info() -> dict:
    """Model-level metadata for the modelDescription (pure data)."""
    return dict(
        modelName=MODEL_NAME,
        description=("Swing-failure controller of a free-floating manipulator with free-swinging "
                     "joints: dynamic coupling, terminal sliding mode (TSMC), adaptive fuzzy TSMC "
                     "(AFTSMC) and a computed-torque PD baseline, on its own nominal MuJoCo model"),
        canHandleVariableCommunicationStepSize=False,   # the step must equal control_step
        canGetAndSetFMUstate=False,
        canSerializeFMUstate=False,
        default_experiment=dict(startTime=0.0, stopTime=2.0, stepSize=1e-3),
        n_joints=N_JOINTS, j_max=J_MAX,
    )


_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CAUS = {c.name: c for c in Fmi2Causality}
_VARI = {v.name: v for v in Fmi2Variability}
_INIT = {i.name: i for i in Fmi2Initial}


class SwingFailureController_FMU(Fmi2Slave):
    """FMI 2.0 co-simulation slave around :class:`controller_fmu.SwingFailureController`."""

    author = "freeswing developers"
    license = "MIT"
    version = "0.1.0"
    copyright = "Copyright (c) freeswing developers, MIT License"
    description = model_info()["description"]

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = MODEL_NAME
        _dedupe_sys_path(self.resources)
        self._vars = variables()
        nv = len(self._vars)
        self._real = np.zeros(nv)
        self._other = [None] * nv
        self._is_real = np.zeros(nv, dtype=bool)
        slices = {}
        for row in self._vars:
            vr = row["vr"]
            sl = slices.setdefault(row["base"], [vr, vr + 1])
            sl[1] = vr + 1
            if row["type"] == "Real":
                self._is_real[vr] = True
                self._real[vr] = row["start"]
            else:
                self._other[vr] = row["start"]
            self._register(row)
        self._slices = {k: slice(a, b) for k, (a, b) in slices.items()}
        self._in_block = slice(self._slices["q"].start, self._slices["base_vel"].stop)
        # persistent views of the hot blocks: the inputs (q, qd, base_quat, base_omega,
        # base_vel), the tunable target and the outputs tau .. damping (one block of vrs; the
        # Integer saturated inside it has an unused slot in the Real array)
        self._real_in = self._real[self._in_block]
        self._real_target = self._real[self._slices["target"]]
        self._out_block = slice(self._slices["tau"].start, self._slices["damping"].stop)
        self._real_out = self._real[self._out_block]
        self._sat_vr = self._slices["saturated"].start
        self._sat_pos = self._sat_vr - self._out_block.start
        assert self._sat_vr - self._out_block.start == N_JOINTS + 5 * J_MAX
        self._idx_cache = {}
        self._ctrl = None
        self._gather = self._omap = None
        self._failed = None
        self._m = 0
        self._h = 1e-3
        self._target_applied = None

    # ------------------------------------------------------------------ registration
    def _register(self, row: dict) -> None:
        vr, typ = row["vr"], row["type"]
        if typ == "Real":
            getter = lambda vr=vr: float(self._real[vr])  # noqa: E731
            setter = lambda v, vr=vr: self._real.__setitem__(vr, v)  # noqa: E731
        else:
            getter = lambda vr=vr: self._other[vr]  # noqa: E731
            setter = lambda v, vr=vr: self._other.__setitem__(vr, v)  # noqa: E731
        kw = dict(causality=_CAUS[row["causality"]], variability=_VARI[row["variability"]],
                  description=row["description"], getter=getter, setter=setter)
        if row["initial"] is not None:
            kw["initial"] = _INIT[row["initial"]]
        self.register_variable(_KINDS[typ](row["name"], **kw))

    def _vec(self, base: str) -> np.ndarray:
        return self._real[self._slices[base]]

    def _list(self, base: str) -> list:
        return self._other[self._slices[base]]

    # Every FMI callback below is exception-safe: with pythonfmu 0.7.0 a Python exception
    # becomes fmi2Fatal, after which fmi2FreeInstance double-frees Python objects (a host crash).
    def _index(self, vrs):
        """Validated index of a list of Real value references (cached per list): a slice when
        the references are consecutive (a master reading a block), else an index array."""
        key = tuple(vrs)
        idx = self._idx_cache.get(key)
        if idx is None:
            idx = np.asarray(key, dtype=np.intp)
            if not (idx.size and idx.min() >= 0 and idx.max() < self._is_real.size
                    and self._is_real[idx].all()):
                return None
            if idx.size > 1 and np.all(np.diff(idx) == 1):
                idx = slice(int(idx[0]), int(idx[-1]) + 1)
            if len(self._idx_cache) >= 64:      # (e.g. many single-parameter sets)
                self._idx_cache.clear()
            self._idx_cache[key] = idx
        return idx

    def get_real(self, vrs):
        try:
            idx = self._index(vrs)
            if idx is not None:
                return self._real[idx].tolist()
        except Exception:  # noqa: BLE001
            pass
        self.log(f"fmi2GetReal: value references {list(vrs)} are not all Real variables "
                 "(NaN returned)", Fmi2Status.error)
        return [math.nan] * len(vrs)

    def set_real(self, vrs, values):
        try:
            idx = self._index(vrs)
            if idx is not None:
                self._real[idx] = values
                return
        except Exception:  # noqa: BLE001
            pass
        self.log(f"fmi2SetReal: value references {list(vrs)} are not all Real variables "
                 "(ignored)", Fmi2Status.error)

    def _other_get(self, vrs, typ, default):
        out = []
        for vr in vrs:
            try:
                row = self._vars[vr]
                ok = row["type"] == typ
            except Exception:  # noqa: BLE001
                ok = False
            if not ok:
                self.log(f"fmi2Get{typ}: value reference {vr} is not a {typ} variable",
                         Fmi2Status.error)
            out.append(self._other[vr] if ok else default)
        return out

    def _other_set(self, vrs, values, typ, cast):
        for vr, v in zip(vrs, values):
            try:
                ok = self._vars[vr]["type"] == typ
            except Exception:  # noqa: BLE001
                ok = False
            if ok:
                self._other[vr] = cast(v)
            else:
                self.log(f"fmi2Set{typ}: value reference {vr} is not a {typ} variable (ignored)",
                         Fmi2Status.error)

    def get_integer(self, vrs):
        return [int(x) for x in self._other_get(vrs, "Integer", 0)]

    def get_boolean(self, vrs):
        return [bool(x) for x in self._other_get(vrs, "Boolean", False)]

    def get_string(self, vrs):
        return [str(x) for x in self._other_get(vrs, "String", "")]

    def set_integer(self, vrs, values):
        self._other_set(vrs, values, "Integer", int)

    def set_boolean(self, vrs, values):
        self._other_set(vrs, values, "Boolean", bool)

    def set_string(self, vrs, values):
        self._other_set(vrs, values, "String", str)

    # ------------------------------------------------------------------ life cycle
    def exit_initialization_mode(self):
        try:
            cfg = self._config()
            self._ctrl = SwingFailureController(cfg)
            if self._ctrl.n != N_JOINTS:
                raise ValueError(f"model_file has {self._ctrl.n} joints; this FMU was built for "
                                 f"{N_JOINTS} (rebuild the FMU for that model)")
            self._h = cfg.control_step
            self._gather = self._ctrl.gather_map(np.arange(self._in_block.start, self._in_block.stop))
            self._omap = self._ctrl.output_map(J_MAX)
            self._target_applied = self._vec("target").tolist()
            self._failed = None
        except Exception as exc:  # noqa: BLE001 - the reason is logged; never raised (see top)
            self._ctrl = None
            self._failed = f"invalid parameters: {_one_line(exc)}"
            self.log(f"exitInitializationMode: {self._failed}", Fmi2Status.error)

    def _config(self) -> ControllerConfig:
        bad = _range_problem(self._vars, self._real, self._other)
        if bad:
            raise ValueError(bad)
        fs = tuple(bool(x) for x in self._list("free_swinging"))
        task = int(self._list("task")[0])
        m = sum(fs) + (3 if task == 2 else 0)
        if m > J_MAX:
            raise ValueError(f"free_swinging/task give {m} controlled variables; this FMU has "
                             f"{J_MAX} slots (j = 1..{J_MAX})")
        kw = {}
        for name in PARAMETER_FIELDS:
            sl = self._slices[name]
            if name in _PER_CHANNEL:
                kw[name] = tuple(self._real[sl][:max(m, 1)].tolist())
            elif self._vars[sl.start]["type"] == "Real":
                v = self._real[sl].tolist()
                kw[name] = tuple(v) if len(v) > 1 else v[0]
            else:
                v = self._other[sl]
                kw[name] = tuple(v) if len(v) > 1 else v[0]
        kw["free_swinging"] = fs
        kw["model_file"] = str(kw["model_file"] or "") or self._bundled_model()
        kw["mode"] = int(kw["mode"])
        kw["task"] = task
        if all(x == 0.0 for x in kw["theta_max"]):
            kw["theta_max"] = None
        elif any(x == 0.0 for x in kw["theta_max"]):
            raise ValueError("theta_max: give 0 (default) in every used slot or > 0 in every one")
        return ControllerConfig(**kw)

    def _bundled_model(self) -> str | None:
        """This FMU's own copy of the nominal MJCF (not the path of whichever ``controller_fmu``
        package the process imported first)."""
        if self.resources:
            p = Path(self.resources) / "controller_fmu" / "models" / "ssrms7.xml"
            if p.is_file():
                return str(p)
        return None

    def do_step(self, current_time, step_size):
        try:
            return self._do_step(float(current_time), float(step_size))
        except Exception as exc:  # noqa: BLE001 - numerical trouble: log + Discard, never raise
            self.log(f"doStep at t={current_time!r}: {_one_line(exc)}\n{traceback.format_exc()}",
                     Fmi2Status.discard)
            return False

    def _do_step(self, t: float, h: float) -> bool:
        ctrl = self._ctrl
        if ctrl is None or self._failed:
            return self._discard(t, self._failed or "the FMU is not initialised "
                                 "(exitInitializationMode did not succeed)")
        if abs(h - self._h) > 1e-9 * self._h:
            return self._discard(t, f"communication step {h!r} s differs from control_step = "
                                 f"{self._h!r} s (a sampled controller); the step was not taken")
        target = self._real_target.tolist()
        if target != self._target_applied:       # (a NaN never compares equal)
            if not all(math.isfinite(v) for v in target):
                return self._discard(t, "non-finite target; the step was not taken")
            ctrl.set_target(np.array(target))
            self._target_applied = target
        # one compiled call: the controller gathers the inputs from the variable array, rejects
        # a non-finite one before touching any state, and writes tau .. damping into the block
        out = self._real_out
        try:
            ok = ctrl.step_into(t, self._real, self._gather, out, self._omap)
        except ControllerError:
            if _all_finite(self._real_in):
                raise
            bad = [r["name"] for r in self._vars if r["causality"] == "input"
                   and not math.isfinite(self._real[r["vr"]])]
            return self._discard(t, f"non-finite input {', '.join(bad)}; the step was not taken")
        if not ok:
            self._failed = f"non-finite torque computed at t={t!r} s; the instance is unusable"
            return self._discard(t, self._failed)
        self._other[self._sat_vr] = int(out[self._sat_pos])
        return True

    def _discard(self, t: float, reason: str) -> bool:
        self.log(f"doStep at t={t!r} s discarded: {reason}", Fmi2Status.discard)
        return False

    def terminate(self):
        self._ctrl = None


# ----------------------------------------------------------------------------- helpers
def _all_finite(v) -> bool:
    """True if every element of the float vector v is finite. ``v.dot(v)`` is finite unless an
    element is NaN/inf (or squares overflow): only then the elementwise test decides."""
    return math.isfinite(v.dot(v)) or bool(np.isfinite(v).all())


def _range_problem(rows, real, other) -> str | None:
    """First parameter outside its declared range (or of the wrong kind), as one line."""
    for r in rows:
        if r["causality"] != "parameter":
            continue
        lo = -_INF if r["min"] is None else r["min"]
        hi = _INF if r["max"] is None else r["max"]
        if r["type"] == "Real":
            v = float(real[r["vr"]])
            if not math.isfinite(v) or not lo <= v <= hi:
                return (f"parameter {r['name']} = {v!r} [{r['unit']}] is outside the allowed "
                        f"range [{lo!r}, {hi!r}] (finite)")
        elif r["type"] == "Integer":
            v = other[r["vr"]]
            if not lo <= v <= hi:
                return f"parameter {r['name']} = {v!r} is outside the allowed range [{lo}, {hi}]"
        elif r["type"] == "String" and not isinstance(other[r["vr"]], str):
            return f"parameter {r['name']} must be a string"
    return None


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


def _dedupe_sys_path(resources) -> None:
    """pythonfmu inserts the resources folder into sys.path at every instantiation: keep one."""
    import sys
    if not resources:
        return
    seen = False
    keep = []
    for p in sys.path:
        if p == resources:
            if seen:
                continue
            seen = True
        keep.append(p)
    sys.path[:] = keep
