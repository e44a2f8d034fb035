"""FMU entry module of the controller FMU ``SwingFailureController`` (pythonfmu 0.7.0, FMI 2.0 CS).

A thin adapter: it maps FMI variables onto one :class:`controller_fmu.SwingFailureController`
and nothing else. The control law lives in the ``controller_fmu`` package, bundled in the FMU's
``resources/controller_fmu/`` (with its nominal model in ``models/``), so the FMU runs outside
this repository. The module name is unique (``freeswing_controller``): every pythonfmu FMU in a
process shares one interpreter and one ``sys.modules``.

Interface (docs/fmi.md section 3). Sizes fixed at build time by the bundled nominal model: ``N_JOINTS`` arm joints
(index i; 7 on the SSRMS), ``J_MAX`` = :func:`controller_fmu._vendor.arm.j_max` controlled-variable slots (index j; 4
on the SSRMS: task 2 with one passive joint). Slots j > m are unused (parameters ignored, outputs 0); m > J_MAX is
rejected at initialisation.

Task 2 channel order: j = 1 the passive joint, j = 2..4 the base attitude components x, y, z.

Timing (docs/fmi.md §3.4): a sampled controller, no direct feedthrough; every communication
step must equal ``control_step`` (to 1e-9 relative), else it is a Discard.

The life cycle (bad parameters logged with status Error at exitInitializationMode, then every ``doStep`` a Discard
with that reason; non-finite inputs (beyond a short dropout, below) and any numerical trouble a Discard; the round-off
no-op; nothing raised into pythonfmu) is :class:`controller_fmu._vendor.adapter.ModelSlave`'s.

Before the first exchange, and a short dropout: the measurements the controller skips or holds
instead of a Discard are docs/fmi.md §4.3's (an all-zero sample before the first valid one; a
non-finite channel held for at most 10 ms, :mod:`controller_fmu.input_hold`).

Failures at run time: ``free_swinging[i]`` are Boolean inputs (what a fault-detection system sends, e.g. the plant's
``failed[i]``); their values at exitInitializationMode are the initial passive set (start: ``default_passive``, on the
SSRMS the paper's task 1, joints 4 and 6). A joint whose input turns true joins the passive set (a free-swinging
failure is permanent: a false input takes no joint out, so a plant that reports a configured failure later changes
nothing); the controller reconfigures in the sampled step that sees a new set
(:meth:`controller_fmu.SwingFailureController.set_failed`); a skipped all-zero sample never reconfigures. A set that
needs more than ``J_MAX`` controlled variables, or that the controller refuses, is a logged Error and a Discard (the
instance unusable). Every new controller warning (e.g. an infeasible set: the active joints brought to rest and held)
is logged as a Warning.

No FMU state get/set: the controller object offers no full-state snapshot.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import pkgutil

from pythonfmu.enums import Fmi2Status

# stdlib + pythonfmu: importable whatever the host's Python lacks ("import controller_fmu" is lazy)
from controller_fmu._vendor import fmuguard as _fmuguard
from controller_fmu._vendor.arm import FLIGHT_ARMATURE_KGM2, default_passive, entry_arm, j_max
from controller_fmu.fmi_variables import CFG as _CFG
from controller_fmu.fmi_variables import variable_table

_fmuguard.balance_find_class(globals(), locals())  # (pythonfmu's findClass drops one)

try:
    import numpy as np

    import controller_fmu as _ctrl_pkg
    from controller_fmu import ControllerConfig, ControllerError, SwingFailureController
    from controller_fmu._vendor.adapter import ModelSlave
    from controller_fmu._vendor.slave import all_finite, expand_table
    from controller_fmu.flight import arm_controller_defaults
    from controller_fmu.input_hold import InputHold
    from controller_fmu.nominal import NominalModel

    # Import every submodule now (some are imported lazily, e.g. the baseline design): all FMUs
    # of a process share sys.modules, and the folder the package was first imported from
    # (another FMU's extraction folder) can be gone later.
    for _m in pkgutil.walk_packages(_ctrl_pkg.__path__, "controller_fmu."):
        importlib.import_module(_m.name)
    _MISSING = None
except ImportError as _exc:  # the host's Python lacks a dependency: say so, do not crash
    _MISSING = _fmuguard.missing_reason(_exc, "controller_fmu")
    ModelSlave = object  # (the slave class is unused then)

__all__ = ["SwingFailureControllerSlave", "N_JOINTS", "J_MAX", "MODEL_NAME", "variables", "model_info"]
__all__ += ["PARAMETER_FIELDS"]

MODEL_NAME = "SwingFailureController"
_ARM = entry_arm(globals(), __file__, "controller_fmu", None if _MISSING else lambda p: {"n": NominalModel(p).n})
DEFAULT_Q0, DEFAULT_Q0_DEG, DEFAULT_MODEL_FILE = _ARM["q0"], _ARM["q0_deg"], _ARM["model_file"]
N_JOINTS = _ARM.get("n", len(DEFAULT_Q0))  # of this FMU's own bundled nominal model (read once: entry_arm)
J_MAX = j_max(N_JOINTS)
_FAILED = tuple(i + 1 in default_passive(N_JOINTS) for i in range(N_JOINTS))  # SSRMS: joints 4, 6
_CONFIG_DEFAULTS = {} if _MISSING else {f.name: f.default for f in dataclasses.fields(ControllerConfig)}


#: start values another arm's drives set (:func:`controller_fmu.flight.arm_controller_defaults`)
_ARM_STARTS = {} if _MISSING else arm_controller_defaults(_ARM.get("drives"))

_TABLE = variable_table(
    n_joints=N_JOINTS,
    default_q0=DEFAULT_Q0,
    default_q0_deg=DEFAULT_Q0_DEG,
    default_model_file=DEFAULT_MODEL_FILE,
    failed=_FAILED,
    armature=FLIGHT_ARMATURE_KGM2,
)
#: FMU parameter base names -> ControllerConfig fields (same names); ``free_swinging`` is an input
#: whose value at exitInitializationMode is the initial passive set
PARAMETER_FIELDS = tuple(r[0] for r in _TABLE if r[3] == "parameter")
_PER_CHANNEL = tuple(r[0] for r in _TABLE if r[3] == "parameter" and r[2] == "j")
_OUTPUTS = tuple(r[0] for r in _TABLE if r[3] == "output")


def _resolved_table() -> tuple:
    """The table with every ``_CFG`` start replaced by its ControllerConfig default (another arm's
    drives first: :func:`controller_fmu.flight.arm_controller_defaults`)."""
    rows = []
    for row in _TABLE:
        name, start = row[0], row[8]
        if name in _ARM_STARTS:
            start = _ARM_STARTS[name]
        elif start is _CFG:
            start = _CONFIG_DEFAULTS[name]
            if name == "theta_max" and start is None:
                start = 0.0  # the FMU's code for "default: 2 d_range"
            if isinstance(start, list):
                start = tuple(start)
        rows.append(row[:8] + (start,) + row[9:])
    return tuple(rows)


def variables() -> list[dict]:
    """The FMU's scalar variables in value-reference order (pure data, for the build patcher).

    Returns
    -------
    list of dict
        As :func:`controller_fmu._vendor.slave.expand_table`. Outputs are ``initial="exact"``
        (their start value 0 holds until the first step): no InitialUnknowns, ``output_depends``
        empty.
    """
    return expand_table(_resolved_table(), {"n": N_JOINTS, "j": J_MAX}, _element, output_initial="exact")


def _element(size, name: str, i: int) -> str:
    if size == "j":
        return f"controlled variable {i + 1}"
    if name == "base_quat":
        return "wxyz"[i]
    if name in ("base_omega", "base_vel", "base_force_hat", "base_torque_hat"):
        return "xyz"[i]
    if name == "lqr_q":
        return ("e", "e_dot")[i]
    return f"joint {i + 1}"


def model_info() -> dict:
    """Model-level metadata for the modelDescription (pure data)."""
    return dict(
        modelName=MODEL_NAME,
        description=(
            "Swing-failure controller of a free-floating manipulator with free-swinging "
            "joints: dynamic coupling, terminal sliding mode (TSMC), adaptive fuzzy TSMC "
            "(AFTSMC) and a computed-torque PD baseline, on its own nominal MuJoCo model"
        ),
        canHandleVariableCommunicationStepSize=False,  # the step must equal control_step
        canGetAndSetFMUstate=False,
        canSerializeFMUstate=False,
        default_experiment=dict(startTime=0.0, stopTime=2.0, stepSize=1e-3),
        n_joints=N_JOINTS,
        j_max=J_MAX,
    )


class SwingFailureControllerSlave(ModelSlave):
    """FMI 2.0 co-simulation slave around :class:`controller_fmu.SwingFailureController`."""

    model_name = MODEL_NAME
    package = "controller_fmu"
    input_error = ControllerError if _MISSING is None else Exception
    bundled_model_file = f"models/{DEFAULT_MODEL_FILE}"
    build = _ARM["build"]
    description = model_info()["description"]
    variables = staticmethod(variables)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # the tunable target, and the Integer saturated inside the output block tau ..
        # base_torque_hat (an unused slot of the Real array)
        self._real_target = self._real[self._slices["target"]]
        self._sat_vr = self._slices["saturated"].start
        self._sat_pos = self._sat_vr - self._out_block.start
        assert self._sat_pos == N_JOINTS + 5 * J_MAX
        self._gather = self._omap = None
        self._h = 1e-3
        self._target_applied = None
        self._measured = False  # a valid measurement has been sampled since initialisation
        self._fs_slice = self._slices["free_swinging"]
        self._fs_applied = None  # the passive set the controller runs with
        self._fs_seen = None  # the free_swinging inputs of the last step
        self._task = 1
        self._n_warnings = 0  # controller warnings logged so far
        self._hold = InputHold(  # the dropout hold of the Real inputs (controller_fmu.input_hold)
            r["name"]
            for r in sorted(self._vars, key=lambda r: r["vr"])
            if r["vr"] in range(self._in_block.start, self._in_block.stop)
        )

    # ------------------------------------------------------------------ life cycle
    def _table_config(self) -> dict:
        """The parameters (:meth:`ModelSlave._table_config`) and the initial passive set: the
        ``free_swinging`` inputs' values at exitInitializationMode."""
        config = super()._table_config()
        config["free_swinging"] = tuple(bool(x) for x in self._list("free_swinging"))
        return config

    def _build(self, config: dict) -> SwingFailureController:
        fs, task = config["free_swinging"], config["task"]
        m = sum(fs) + (3 if task == 2 else 0)
        if m > J_MAX:
            raise ValueError(
                f"free_swinging/task give {m} controlled variables; this FMU has {J_MAX} slots (j = 1..{J_MAX})"
            )
        f = config["observer_filter_hz"]  # FMI carries no inf start: 0 is "off"
        if not math.isfinite(f):
            raise ValueError(f"observer_filter_hz: must be a finite number >= 0 Hz (0 = off), got {f!r}")
        if f == 0.0:
            config["observer_filter_hz"] = math.inf
        self._task = task
        self._fs_applied = list(fs)
        self._fs_seen = list(fs)
        self._n_warnings = 0
        for name in _PER_CHANNEL:
            config[name] = config[name][: max(m, 1)]
        if all(x == 0.0 for x in config["theta_max"]):
            config["theta_max"] = None
        elif any(x == 0.0 for x in config["theta_max"]):
            raise ValueError("theta_max: give 0 (default) in every used slot or > 0 in every one")
        cfg = ControllerConfig(**config)
        ctrl = SwingFailureController(cfg)
        if ctrl.n != N_JOINTS:
            raise ValueError(
                f"model_file has {ctrl.n} joints; this FMU was built for {N_JOINTS} (rebuild the FMU for that model)"
            )
        self._h = cfg.control_step
        self._hold.reset(cfg.control_step)
        self._gather = ctrl.gather_map(np.arange(self._in_block.start, self._in_block.stop))
        self._omap = ctrl.output_map(J_MAX, observer=True)
        self._target_applied = self._real_target.tolist()
        self._measured = False
        return ctrl

    def _advance(self, t: float, h: float) -> bool:
        ctrl = self._model
        # the sample time on the controller's own grid, k h: a master that accumulates its clock
        # (t + h + h ...) and one that multiplies (k h) then give the controller the same time, so
        # a time-dependent reference (the path, task 2's quintic) is bit-identical in every host
        k = round(t / self._h)
        if abs(t - k * self._h) <= 1e-9 * max(self._h, abs(t)):
            t = k * self._h
        if abs(h - self._h) > 1e-9 * self._h:
            return self._discard(
                t,
                f"communication step {h!r} s differs from control_step = "
                f"{self._h!r} s (a sampled controller; canHandleVariable"
                "CommunicationStepSize is false); the step was not taken",
            )
        if not self._measured and not self._real_in.any():
            self.log(
                f"doStep at t={t!r} s: every input is 0 (|base_quat| = 0: no plant output "
                "exchanged yet); sample skipped, outputs held at their start values",
                Fmi2Status.warning,
            )
            return True
        fs = self._other[self._fs_slice]
        if fs != self._fs_seen and not self._set_failed(t, fs):
            return False
        target = self._real_target.tolist()
        if target != self._target_applied:  # (a NaN never compares equal)
            if not all(math.isfinite(v) for v in target):
                return self._discard(t, "non-finite target; the step was not taken")
            ctrl.set_target(np.array(target))
            self._target_applied = target
        # one compiled call: the controller gathers the inputs from the variable array, rejects
        # a non-finite one before touching any state, and writes tau .. base_torque_hat into
        # the output block
        out = self._real_out
        try:
            ok = ctrl.step_into(t, self._real, self._gather, out, self._omap)
        except ControllerError:
            if not self._measured or all_finite(self._real_in):
                raise  # (no valid value to hold, or not a non-finite input: as before)
            held, dropped, reason = self._hold.hold(self._real_in)
            if held is None:
                return self._discard(t, f"{reason}; the step was not taken")
            for i in dropped:
                self.log(f"doStep at t={t!r} s: {self._hold.warning(i, float(self._real_in[i]))}", Fmi2Status.warning)
            block = self._real.copy()
            block[self._in_block] = held
            ok = ctrl.step_into(t, block, self._gather, out, self._omap)
        else:
            self._hold.accept(self._real_in)
        if not ok:
            self._failed = f"non-finite torque computed at t={t!r} s; the instance is unusable"
            return self._discard(t, self._failed)
        self._other[self._sat_vr] = int(out[self._sat_pos])
        self._measured = True
        if len(ctrl.warnings) > self._n_warnings:  # e.g. an infeasible passive set: held
            for msg in ctrl.warnings[self._n_warnings :]:
                self.log(f"doStep at t={t!r} s: {msg}", Fmi2Status.warning)
            self._n_warnings = len(ctrl.warnings)
        return True

    def _set_failed(self, t: float, fs: list) -> bool:
        """Report changed ``free_swinging`` inputs to the controller: its passive set becomes the
        set it runs with together with every joint whose input is true (a free-swinging failure
        is permanent: a false input takes no joint out), and it reconfigures in this step if that
        set is new; False (a Discard, logged as an Error, the instance unusable) for a set this FMU
        or the controller cannot take."""
        self._fs_seen = list(fs)
        mask = tuple(bool(a or b) for a, b in zip(self._fs_applied, fs))
        if list(mask) == self._fs_applied:
            return True
        m = sum(mask) + (3 if self._task == 2 else 0)
        try:
            if m > J_MAX:
                raise ValueError(
                    f"free_swinging {[i + 1 for i, x in enumerate(mask) if x]} gives {m} controlled variables; "
                    f"this FMU has {J_MAX} slots (j = 1..{J_MAX})"
                )
            self._model.set_failed(mask)
        except (ValueError, ControllerError) as exc:
            self._failed = f"free_swinging input at t={t!r} s: {exc}"
            self.log(f"doStep: {self._failed}", Fmi2Status.error)
            return self._discard(t, self._failed)
        self._fs_applied = list(mask)
        return True


if _MISSING is not None:

    class SwingFailureControllerSlave(_fmuguard.MissingDependencySlave):
        """The controller FMU without its package: it logs why it cannot run and discards every
        step."""

        missing = _MISSING
