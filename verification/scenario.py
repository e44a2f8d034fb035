"""Scenarios: one frozen, serialisable description of a closed-loop run.

A scenario fixes the task, the controller and its parameters, the failed joints and their
targets, the truth-model uncertainty, the joint-torque disturbance, the duration and the steps.
It is read from TOML (angles in degrees at this edge, SI radians inside) and maps onto the
plant's and the controller's configuration objects.

TOML layout (every table and field optional except ``task`` and ``controller``)::

    name        = "task1-aftsmc"
    task        = 1                      # 1 regulate passive joints, 2 track one + hold base attitude
    controller  = "AFTSMC"               # "TSMC", "AFTSMC" or "baseline"
    model_file  = ""                     # the arm: an MJCF, a URDF or a `freeswing build --model` folder
                                         # ("" = the bundled ssrms7.xml; truth and nominal model)
    duration_s  = 30.0
    comm_step_s = 0.001                  # controller sample time = communication step
    plant_step_s = 0.001                 # RK4 step inside the plant; divides comm_step_s
    seed        = 0
    q0_deg      = [0, 30, 30, -60, 30, 30, 0]   # n values; default: this, the study's pose, on a
                                         # 7-joint arm, else the model's home pose
    failed_joints = [4, 6]               # 1-based joint numbers or joint names ("joint4"); default
                                         # with a model_file: the build's rule (n - 3 and n - 1)
    failure_time_s = 0.0                 # when they fail
    target_deg  = [-40.0, 50.0]          # absolute target angle of each failed joint (deg)
    # or: target_offset_deg = [20, 20]   # target relative to q0 of each failed joint
    passive_damping = 0.0                # N.m.s/rad left in a failed joint

    [uncertainty]                        # truth = nominal * (1 + pct/100)
    link_mass_pct    = 20.0              # one value for every body, or a list over bodies incl. base
    link_inertia_pct = 20.0
    armature_pct     = 0.0               # truth armature = the arm's x (1 + pct/100)

    [disturbance]                        # on active joints: bias + amp sin(2 pi f t + phase)
    amplitude_Nm = 5.0                   # scalar or list over joints
    frequency_Hz = 0.2
    phase_rad    = 0.0
    bias_Nm      = 0.0

    [arm]                                # the arm's drives (truth and the controller's nominal model)
    preset        = "flight"             # "paper" (no drive inertia, N = 1) | "flight" (docs/design.md §13.2)
    armature_kgm2 = 100.0                # reflected rotor inertia J_m N^2, one or n values; wins over the preset
    gear_ratio    = 1000.0               # motor turns per joint turn, one or n values

    [hardware]                           # plant sensing and drive (plant.PlantConfig's fields, SI units)
    hardware_profile = "nominal"         # "ideal" | "optimistic" | "nominal" | "pessimistic"
    resolver_bits    = 14                # an explicit value wins over the profile
    # also: rate_filter_hz, encoder_resolution, encoder_noise, rate_resolution, rate_noise,
    # base_att_noise, gyro_noise, gyro_bias (3), latency_steps, dropout_channel ("qd[3]"),
    # dropout_start, dropout_end, detection_latency, noise_seed; the drive: torque_bandwidth_hz,
    # friction_coulomb, friction_static, friction_viscous (one or n), ripple_fraction,
    # ripple_periods_per_rev

    [params]                             # controller parameters, passed to ControllerConfig
    eta = 1.5
    K_n = 0.2
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from plant._vendor.arm import FLIGHT_ARMATURE_KGM2, FLIGHT_GEAR_RATIO, default_passive
from plant._vendor.arm import SSRMS_Q0_DEG as DEFAULT_Q0_DEG

from .errors import FreeswingInputError
from .scenario_arm import bundled_joint_names, joint_numbers, scenario_arm
from .scenario_check import HARDWARE_FIELDS, MAX_TRACE_BYTES, check_scenario

__all__ = [
    "Scenario",
    "load_scenario",
    "scenario_from_dict",
    "check_scenario",
    "MAX_TRACE_BYTES",
    "bundled_scenario",
    "BUNDLED_SCENARIO_DIR",
    "CONTROLLERS",
    "ARM_PRESETS",
    "TASK_NAMES",
]

BUNDLED_SCENARIO_DIR = Path(__file__).parent / "study" / "scenarios"
CONTROLLERS = ("TSMC", "AFTSMC", "baseline")
#: task number -> the name used in requirement files
TASK_NAMES = {1: "regulate-two-passive", 2: "track-passive-hold-base"}
#: joints of the bundled SSRMS (the length of its study pose)
N_DEFAULT = len(DEFAULT_Q0_DEG)

_TOP_FIELDS = {
    "name",
    "task",
    "controller",
    "model_file",
    "duration_s",
    "comm_step_s",
    "plant_step_s",
    "seed",
    "q0_deg",
    "qd0_deg_s",
    "failed_joints",
    "failure_time_s",
    "target_deg",
    "target_offset_deg",
    "passive_damping",
    "uncertainty",
    "disturbance",
    "params",
    "hardware",
    "arm",
    "description",
}
_UNC_FIELDS = {"link_mass_pct", "link_inertia_pct", "armature_pct"}
#: the [arm] table's keys
_ARM_FIELDS = {"preset", "armature_kgm2", "gear_ratio"}
#: arm preset -> (armature kg.m^2, gear ratio) of every joint: the paper's arm has no drive inertia
ARM_PRESETS = {"paper": (0.0, 1.0), "flight": (FLIGHT_ARMATURE_KGM2, FLIGHT_GEAR_RATIO)}
_DIST_FIELDS = {"amplitude_Nm", "frequency_Hz", "phase_rad", "bias_Nm"}
#: the [hardware] table's keys: plant.PlantConfig's sensing and drive fields of the same names
_HW_FIELDS = set(HARDWARE_FIELDS)
#: [hardware] keys that take one value or one per joint
_HW_PER_JOINT = ("friction_coulomb", "friction_static", "friction_viscous")


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run, SI units.

    Attributes
    ----------
    task : int
        1 (passive-joint regulation) or 2 (passive-joint tracking, base attitude held at zero).
    controller : str
        ``"TSMC"``, ``"AFTSMC"`` or ``"baseline"``.
    failed_joints : tuple of int
        1-based numbers of the free-swinging joints.
    target : tuple of float
        Target angle of each failed joint, rad (same order as ``failed_joints``).
    q0, qd0 : tuple of float
        Initial joint angles (rad) and rates (rad/s), length n.
    link_mass_pct, link_inertia_pct : float or tuple of float
        Truth-model scaling, percent; one value for all bodies or one per body incl. the base.
    dist_amplitude, dist_frequency, dist_phase, dist_bias : float or tuple of float
        Joint-torque disturbance on active joints: N.m, Hz, rad, N.m.
    params : tuple of (str, value)
        Controller parameters (sorted items; see ``controller_fmu.ControllerConfig``).
    hardware : tuple of (str, value)
        Plant sensing and drive fields (sorted items of the ``[hardware]`` table;
        ``plant.PlantConfig``'s fields of the same names, SI units); empty = the ideal plant.
    armature : float or tuple of float
        The arm's reflected rotor inertia per joint, kg·m² (``[arm]``): the controller's nominal
        model carries it, the truth carries it scaled by ``1 + armature_pct/100``.
    gear_ratio : float or tuple of float
        Motor turns per joint turn (``[arm]``), > 0.
    armature_pct : float
        Truth-model armature error, percent.
    """

    task: int = 1
    controller: str = "AFTSMC"
    name: str = "scenario"
    model_file: str = ""
    duration: float = 30.0
    comm_step: float = 1e-3
    plant_step: float = 1e-3
    seed: int = 0
    q0: tuple = tuple(math.radians(v) for v in DEFAULT_Q0_DEG)
    qd0: tuple = (0.0,) * N_DEFAULT
    failed_joints: tuple = (4, 6)
    failure_time: float = 0.0
    target: tuple = ()
    passive_damping: float = 0.0
    link_mass_pct: Any = 0.0
    link_inertia_pct: Any = 0.0
    dist_amplitude: Any = 0.0
    dist_frequency: Any = 0.0
    dist_phase: Any = 0.0
    dist_bias: Any = 0.0
    params: tuple = field(default_factory=tuple)
    hardware: tuple = field(default_factory=tuple)
    armature: Any = 0.0
    gear_ratio: Any = 1.0
    armature_pct: float = 0.0

    # ------------------------------------------------------------------ derived
    @property
    def n(self) -> int:
        """Number of arm joints."""
        return len(self.q0)

    @property
    def passive_index(self) -> np.ndarray:
        """0-based indices of the failed joints, shape (n_p,)."""
        return np.asarray(self.failed_joints, dtype=int) - 1

    @property
    def task_name(self) -> str:
        return TASK_NAMES[self.task]

    @property
    def n_steps(self) -> int:
        """Number of communication steps (integer, never from accumulated float time)."""
        return int(round(self.duration / self.comm_step))

    def param_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.params}

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (``params`` may be given as a dict and is merged)."""
        if "params" in changes and isinstance(changes["params"], dict):
            merged = self.param_dict()
            merged.update(changes["params"])
            changes["params"] = _freeze_params(merged)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """JSON/TOML-friendly dict in the file's own units (degrees for angles)."""
        d: dict[str, Any] = {
            "name": self.name,
            "task": self.task,
            "controller": self.controller,
            "model_file": self.model_file,
            "duration_s": self.duration,
            "comm_step_s": self.comm_step,
            "plant_step_s": self.plant_step,
            "seed": self.seed,
            "q0_deg": [math.degrees(v) for v in self.q0],
            "qd0_deg_s": [math.degrees(v) for v in self.qd0],
            "failed_joints": list(self.failed_joints),
            "failure_time_s": self.failure_time,
            "target_deg": [math.degrees(v) for v in self.target],
            "passive_damping": self.passive_damping,
            "uncertainty": {
                "link_mass_pct": _plain(self.link_mass_pct),
                "link_inertia_pct": _plain(self.link_inertia_pct),
            },
            "disturbance": {
                "amplitude_Nm": _plain(self.dist_amplitude),
                "frequency_Hz": _plain(self.dist_frequency),
                "phase_rad": _plain(self.dist_phase),
                "bias_Nm": _plain(self.dist_bias),
            },
            "params": self.param_dict(),
        }
        if self.hardware:
            d["hardware"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.hardware}
        if self.armature_pct:
            d["uncertainty"]["armature_pct"] = self.armature_pct
        if not self.is_paper_arm:
            d["arm"] = {"armature_kgm2": _plain(self.armature), "gear_ratio": _plain(self.gear_ratio)}
        return d

    @property
    def is_paper_arm(self) -> bool:
        """True if the arm has no drive inertia and unit gear ratios (the paper's arm)."""
        return bool(np.all(np.asarray(self.armature) == 0.0) and np.all(np.asarray(self.gear_ratio) == 1.0))

    # ------------------------------------------------------------ config maps
    def _per_joint(self, value, what: str, where: str | None = None) -> tuple:
        where = where or f"scenario {self.name!r}"
        v = (
            np.broadcast_to(np.asarray(value, dtype=float), (self.n,))
            if np.ndim(value) == 0
            else np.asarray(value, dtype=float)
        )
        if v.shape != (self.n,):
            raise FreeswingInputError(
                f"{where}: field {what!r} has {v.size} values; allowed: one value or {self.n} (one per joint)"
            )
        return tuple(float(x) for x in v)

    def _per_body(self, pct, n_bodies: int, what: str, where: str | None = None) -> tuple:
        where = where or f"scenario {self.name!r}"
        v = np.asarray(pct, dtype=float)
        if v.ndim == 0:
            v = np.full(n_bodies, float(v))
        if v.shape != (n_bodies,):
            raise FreeswingInputError(
                f"{where}: field {what!r} has {v.size} values; allowed: one value or {n_bodies} "
                f"(one per body incl. base)"
            )
        scale = 1.0 + v / 100.0
        if np.any(scale <= 0):
            raise FreeswingInputError(f"{where}: field {what!r} gives a non-positive scale; allowed: pct > -100")
        return tuple(float(x) for x in scale)

    def free_swinging(self) -> tuple:
        fs = [False] * self.n
        for j in self.failed_joints:
            fs[j - 1] = True
        return tuple(fs)

    def target_vector(self) -> tuple:
        """Target angle per joint (rad), length n; q0 at non-failed joints."""
        tgt = list(self.q0)
        for j, v in zip(self.failed_joints, self.target):
            tgt[j - 1] = float(v)
        return tuple(tgt)

    def plant_kwargs(self, n_bodies: int, where: str | None = None) -> dict:
        """Keyword arguments of ``plant.PlantConfig`` (n_bodies counts the base, not the world).

        ``where`` names the scenario in messages (default ``scenario 'name'``).
        """
        w = where or f"scenario {self.name!r}"
        return dict(
            model_file=self.model_file or None,
            free_swinging=self.free_swinging(),
            failure_time=tuple(self.failure_time if f else 0.0 for f in self.free_swinging()),
            passive_damping=self._per_joint(self.passive_damping, "passive_damping", w),
            link_mass_scale=self._per_body(self.link_mass_pct, n_bodies, "uncertainty.link_mass_pct", w),
            link_inertia_scale=self._per_body(self.link_inertia_pct, n_bodies, "uncertainty.link_inertia_pct", w),
            dist_amplitude=self._per_joint(self.dist_amplitude, "disturbance.amplitude_Nm", w),
            dist_frequency=self._per_joint(self.dist_frequency, "disturbance.frequency_Hz", w),
            dist_phase=self._per_joint(self.dist_phase, "disturbance.phase_rad", w),
            dist_bias=self._per_joint(self.dist_bias, "disturbance.bias_Nm", w),
            q0=tuple(self.q0),
            qd0=tuple(self.qd0),
            step_size=self.plant_step,
            **self._arm_kwargs(w),
            **self._hardware_kwargs(w),
        )

    def _arm_kwargs(self, where: str) -> dict:
        """``plant.PlantConfig`` keywords of the arm's drives (none for the paper's arm on the bundled
        model: its defaults; another model's FMU defaults to that arm's drives, so its values are
        always given)."""
        if self.is_paper_arm and not self.armature_pct and not self.model_file:
            return {}
        scale = 1.0 + self.armature_pct / 100.0
        arm = self._per_joint(self.armature, "arm.armature_kgm2", where)
        return dict(
            armature=tuple(a * scale for a in arm),
            gear_ratio=self._per_joint(self.gear_ratio, "arm.gear_ratio", where),
        )

    def _hardware_kwargs(self, where: str) -> dict:
        """``plant.PlantConfig`` keywords of the ``[hardware]`` table (``gear_ratio``: one or n values)."""
        kw = {k: (tuple(v) if isinstance(v, (list, tuple)) else v) for k, v in self.hardware}
        for k in _HW_PER_JOINT:
            if k in kw:
                kw[k] = self._per_joint(kw[k], f"hardware.{k}", where)
        return kw

    def controller_kwargs(self) -> dict:
        """Keyword arguments of ``controller_fmu.ControllerConfig``."""
        kw = dict(
            mode=self.controller,
            task=self.task,
            model_file=self.model_file or None,
            free_swinging=self.free_swinging(),
            target=self.target_vector(),
            control_step=self.comm_step,
            armature=self._per_joint(self.armature, "arm.armature_kgm2"),
        )
        kw.update(self.param_dict())
        return kw


# ---------------------------------------------------------------------- loading
def _plain(v):
    return list(v) if isinstance(v, (tuple, list, np.ndarray)) else v


def _freeze_params(d: dict) -> tuple:
    return tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in d.items()))


def _num(d: dict, key: str, where: str, default, *, positive=False, allow_list=False, integer=False):
    if key not in d:
        return default
    v = d[key]
    ok_scalar = isinstance(v, (int, float)) and not isinstance(v, bool)
    if allow_list and isinstance(v, list):
        if not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise FreeswingInputError(f"{where}: field {key!r} must be a number or a list of numbers")
        if not all(math.isfinite(x) for x in v):
            raise FreeswingInputError(f"{where}: field {key!r} has a non-finite value; allowed: finite numbers")
        return tuple(float(x) for x in v)
    if not ok_scalar:
        raise FreeswingInputError(f"{where}: field {key!r} must be a number, got {v!r}")
    if not math.isfinite(v):
        raise FreeswingInputError(f"{where}: field {key!r} must be finite, got {v!r}")
    if positive and v <= 0:
        raise FreeswingInputError(f"{where}: field {key!r} must be > 0, got {v!r}")
    if integer:
        if int(v) != v:
            raise FreeswingInputError(f"{where}: field {key!r} must be an integer, got {v!r}")
        return int(v)
    return float(v)


def _arm_fields(arm: dict, where: str, base=None) -> tuple:
    """(armature, gear_ratio) of the ``[arm]`` table: the preset's values, explicit fields winning.

    ``base`` is the model's own ``[arm]`` table beside its file ((armature, gear_ratio) per joint,
    :func:`_model_drives`), used where the scenario gives neither a preset nor the field
    (precedence: the scenario > the model's table > the paper's arm)."""
    preset = arm.get("preset", "paper")
    if preset not in ARM_PRESETS:
        raise FreeswingInputError(f"{where}: field 'arm.preset' is {preset!r}; allowed: {', '.join(ARM_PRESETS)}")
    armature, gear_ratio = base if base is not None and "preset" not in arm else ARM_PRESETS[preset]
    armature = _num(arm, "armature_kgm2", where, armature, allow_list=True)
    gear_ratio = _num(arm, "gear_ratio", where, gear_ratio, allow_list=True)
    if np.any(np.asarray(armature) < 0):
        raise FreeswingInputError(f"{where}: field 'arm.armature_kgm2' is {armature}; allowed: >= 0 kg.m^2")
    if np.any(np.asarray(gear_ratio) <= 0):
        raise FreeswingInputError(f"{where}: field 'arm.gear_ratio' is {gear_ratio}; allowed: > 0")
    return armature, gear_ratio


def scenario_from_dict(d: dict, where: str = "scenario") -> Scenario:
    """Build and validate a scenario from a TOML-style dict (degrees at this edge).

    Besides the fields' own form, the scenario is checked against the plant's and the
    controller's configuration objects and the trace size limit
    (:func:`verification.scenario_check.check_scenario`), so a scenario returned here is one
    both FMUs accept; no FMU is built or instantiated.

    Raises
    ------
    FreeswingInputError
        One line naming ``where`` (the file), the field and what is allowed.
    """
    if not isinstance(d, dict):
        raise FreeswingInputError(f"{where}: a scenario must be a table")
    unknown = sorted(set(d) - _TOP_FIELDS)
    if unknown:
        raise FreeswingInputError(f"{where}: unknown field {unknown[0]!r}; allowed: {', '.join(sorted(_TOP_FIELDS))}")
    for sub, allowed in (
        ("uncertainty", _UNC_FIELDS),
        ("disturbance", _DIST_FIELDS),
        ("hardware", _HW_FIELDS),
        ("arm", _ARM_FIELDS),
    ):
        if sub in d:
            if not isinstance(d[sub], dict):
                raise FreeswingInputError(f"{where}: field {sub!r} must be a table")
            bad = sorted(set(d[sub]) - allowed)
            if bad:
                raise FreeswingInputError(
                    f"{where}: unknown field '{sub}.{bad[0]}'; allowed: {', '.join(sorted(allowed))}"
                )
    if "params" in d and not isinstance(d["params"], dict):
        raise FreeswingInputError(f"{where}: field 'params' must be a table")

    task = d.get("task", 1)
    if task not in TASK_NAMES or isinstance(task, bool):
        raise FreeswingInputError(f"{where}: field 'task' is {task!r}; allowed: 1 or 2")
    controller = d.get("controller", "AFTSMC")
    if controller not in CONTROLLERS:
        raise FreeswingInputError(f"{where}: field 'controller' is {controller!r}; allowed: {', '.join(CONTROLLERS)}")
    name = str(d.get("name", Path(where).stem))
    model_file = d.get("model_file", "")
    if not isinstance(model_file, str):
        raise FreeswingInputError(f"{where}: field 'model_file' must be a string path")
    arm = scenario_arm(model_file, where)  # the MJCF of an MJCF, a URDF or a build folder
    if arm is not None:
        model_file = arm.model_file

    # the study's pose on a 7-joint arm (the SSRMS's), else the model's home pose
    home = DEFAULT_Q0_DEG if arm is None or arm.n == len(DEFAULT_Q0_DEG) else arm.home_deg
    q0_deg = d.get("q0_deg", list(home))
    if (
        not isinstance(q0_deg, list)
        or not q0_deg
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in q0_deg)
    ):
        raise FreeswingInputError(f"{where}: field 'q0_deg' must be a list of finite numbers (deg), one per joint")
    n = len(q0_deg)
    if arm is not None and n != arm.n:
        raise FreeswingInputError(
            f"{where}: field 'q0_deg' has {n} values; allowed: {arm.n}, one per joint of {arm.source!r} "
            f"({', '.join(arm.joint_names)})"
        )
    qd0_deg = d.get("qd0_deg_s", [0.0] * n)
    if not isinstance(qd0_deg, list) or len(qd0_deg) != n:
        raise FreeswingInputError(f"{where}: field 'qd0_deg_s' must be a list of {n} numbers (deg/s)")

    if arm is None:
        failed = d.get("failed_joints", [4, 6] if task == 1 else [5])
    else:  # the build's rule for the arm's task-1 case (its SSP); task 2: the last of them
        passive = [int(j) for j in default_passive(arm.n)]
        failed = d.get("failed_joints", passive if task == 1 else passive[-1:])
    if isinstance(failed, list) and any(isinstance(j, str) for j in failed):
        names = arm.joint_names if arm is not None else bundled_joint_names()
        failed = joint_numbers(failed, names, where)
    if (
        not isinstance(failed, list)
        or not failed
        or not all(isinstance(j, int) and not isinstance(j, bool) for j in failed)
    ):
        raise FreeswingInputError(
            f"{where}: field 'failed_joints' must be a non-empty list of joint numbers 1..{n} or joint names"
        )
    for j in failed:
        if not 1 <= j <= n:
            raise FreeswingInputError(f"{where}: field 'failed_joints' has joint {j}; allowed: 1..{n}")
    if len(set(failed)) != len(failed):
        raise FreeswingInputError(f"{where}: field 'failed_joints' lists a joint twice")
    if task == 2 and len(failed) != 1:
        raise FreeswingInputError(f"{where}: field 'failed_joints' must name exactly one joint for task 2")

    q0 = tuple(math.radians(x) for x in q0_deg)
    if "target_deg" in d and "target_offset_deg" in d:
        raise FreeswingInputError(f"{where}: give 'target_deg' or 'target_offset_deg', not both")
    if "target_deg" in d:
        tv = d["target_deg"]
        base = [0.0] * len(failed)
        key = "target_deg"
    else:
        tv = d.get("target_offset_deg", [20.0] * len(failed))
        base = [q0_deg[j - 1] for j in failed]
        key = "target_offset_deg"
    if (
        not isinstance(tv, list)
        or len(tv) != len(failed)
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in tv)
    ):
        raise FreeswingInputError(
            f"{where}: field {key!r} must be a list of {len(failed)} finite numbers (deg), one per failed joint"
        )
    target = tuple(math.radians(b + x) for b, x in zip(base, tv))

    unc = d.get("uncertainty", {})
    dist = d.get("disturbance", {})
    mass_pct = _num(unc, "link_mass_pct", f"{where}: [uncertainty]", 0.0, allow_list=True)
    inertia_pct = _num(unc, "link_inertia_pct", f"{where}: [uncertainty]", 0.0, allow_list=True)
    for key, v in (("link_mass_pct", mass_pct), ("link_inertia_pct", inertia_pct)):
        if np.any(np.asarray(v) <= -100.0):
            raise FreeswingInputError(
                f"{where}: field 'uncertainty.{key}' is {v}; allowed: > -100 (a positive mass/inertia)"
            )

    drives = _model_drives(arm, where)
    arm_base = None if drives is None else (tuple(drives.armature_kgm2), tuple(drives.gear_ratio))
    armature, gear_ratio = _arm_fields(d.get("arm", {}), f"{where}: [arm]", arm_base)
    hardware = dict(d.get("hardware", {}))
    if drives is not None and isinstance(hardware.get("hardware_profile"), str):
        hardware = _profile_friction(hardware, drives, where)
    armature_pct = _num(unc, "armature_pct", f"{where}: [uncertainty]", 0.0)
    if armature_pct <= -100.0:
        raise FreeswingInputError(
            f"{where}: field 'uncertainty.armature_pct' is {armature_pct}; allowed: > -100 (a non-negative armature)"
        )

    sc = Scenario(
        task=task,
        controller=controller,
        name=name,
        model_file=model_file,
        duration=_num(d, "duration_s", where, 30.0, positive=True),
        comm_step=_num(d, "comm_step_s", where, 1e-3, positive=True),
        plant_step=_num(d, "plant_step_s", where, 1e-3, positive=True),
        seed=_num(d, "seed", where, 0, integer=True),
        q0=q0,
        qd0=tuple(math.radians(float(x)) for x in qd0_deg),
        failed_joints=tuple(failed),
        failure_time=_num(d, "failure_time_s", where, 0.0),
        target=target,
        passive_damping=_num(d, "passive_damping", where, 0.0, allow_list=True),
        link_mass_pct=mass_pct,
        link_inertia_pct=inertia_pct,
        dist_amplitude=_num(dist, "amplitude_Nm", f"{where}: [disturbance]", 0.0, allow_list=True),
        dist_frequency=_num(dist, "frequency_Hz", f"{where}: [disturbance]", 0.0, allow_list=True),
        dist_phase=_num(dist, "phase_rad", f"{where}: [disturbance]", 0.0, allow_list=True),
        dist_bias=_num(dist, "bias_Nm", f"{where}: [disturbance]", 0.0, allow_list=True),
        params=_freeze_params(_arm_params(d.get("params", {}), drives)),
        hardware=_freeze_params(hardware),
        armature=armature,
        gear_ratio=gear_ratio,
        armature_pct=armature_pct,
    )
    ratio = sc.comm_step / sc.plant_step
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise FreeswingInputError(
            f"{where}: field 'plant_step_s' ({sc.plant_step}) does not divide 'comm_step_s' "
            f"({sc.comm_step}); allowed: comm_step_s = N * plant_step_s"
        )
    if sc.failure_time < 0:
        raise FreeswingInputError(f"{where}: field 'failure_time_s' must be >= 0")
    return check_scenario(sc, where)


def _model_drives(arm, where: str):
    """The ``[arm]`` table beside a scenario's arm (``ARM.arm.toml`` beside its MJCF, docs/arms.md;
    :mod:`verification.arm.drives`), or None (no model file or no table: the paper's arm)."""
    if arm is None:
        return None
    from .arm.drives import read_drives, table_path

    if not table_path(arm.model_file).is_file():
        return None
    drives, problems = read_drives(arm.model_file, list(arm.joint_names))
    if problems:
        raise FreeswingInputError(" ".join(problems))
    return drives


def _arm_params(params: dict, drives) -> dict:
    """``params`` with the controller defaults of the model's drives where the scenario sets none
    (:func:`controller_fmu.flight.arm_controller_defaults`: joint_rate_limit, tau_max,
    observer_rate_limit, observer_startup_rate_limit; the armature is the scenario's ``[arm]`` field)."""
    if drives is None or not isinstance(params, dict):
        return params
    from controller_fmu.flight import arm_controller_defaults

    out = dict(params)
    for key, v in arm_controller_defaults(drives.as_dict()).items():
        if key != "armature" and key not in out:
            out[key] = list(v) if isinstance(v, tuple) else v
    return out


def _profile_friction(hardware: dict, drives, where: str) -> dict:
    """``hardware`` with the profile's friction at the arm's ratings where the scenario sets none
    (precedence: the scenario > the profile > the arm's defaults; plant/hardware.py)."""
    from plant.hardware import PROFILE_NAMES, profile_fields

    name = hardware["hardware_profile"]
    if name not in PROFILE_NAMES:
        return hardware  # the plant names the bad profile
    n = len(drives.torque_rating_Nm)
    prof = profile_fields(name, n, 1e-3, drives.torque_rating_Nm, drives.rate_limit_rad_s)
    out = dict(hardware)
    for key in ("friction_coulomb", "friction_static", "friction_viscous"):
        if key not in out and key in prof:
            out[key] = list(prof[key])
    return out


def load_scenario(path) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises
    ------
    FreeswingInputError
        If the file is missing, is not valid TOML, a field is malformed, or the plant or the
        controller would reject a value (see :func:`scenario_from_dict`).
    """
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise FreeswingInputError(f"{p}: scenario file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FreeswingInputError(f"{p}: cannot read scenario file ({exc})") from None
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FreeswingInputError(f"{p}: not valid TOML ({exc})") from None
    return scenario_from_dict(d, where=str(p))


def bundled_scenario(name: str) -> Scenario:
    """A scenario shipped with freeswing, by file stem (e.g. ``"study_task1"``)."""
    return load_scenario(BUNDLED_SCENARIO_DIR / f"{name}.toml")
