"""Requirements for another arm: the SSRMS's requirement files at that arm's numbers (docs/arms.md).

The requirement files state the SSRMS's numbers and, in their rationales and headers, where each
number comes from. :func:`derive_requirements` recomputes every arm-specific number by that same
rule at another arm's numbers (:class:`ArmNumbers`): nothing is loosened, the rule is the one the
file states, evaluated on the other arm. At the SSRMS's own numbers (:func:`ssrms_numbers`) every
table comes out exactly as committed, fingerprint included (tests/test_arm_requirements.py).

The rules, SSRMS value first (``R_i`` the joint's torque rating, ``w_i`` its joint-rate limit,
``w_lim`` the controller's joint-rate limit, the slowest joint's; ``I_eff`` the arm's effective
inertias on its truth model at the start pose, :func:`verification.arm.inertia.arm_i_eff`):

=================================  ===========================  =====================================
number                             SSRMS                        rule
=================================  ===========================  =====================================
CTL-TRQ-001 ``rating``             2332 N.m                     ``R_i`` of each active joint
CTL-SMOOTH-001 ``hf_max``          23.32 N.m                    ``R_i / 100`` (1 % of the rating)
CTL-JNT-001 ``rate_max``           0.0698 rad/s                 ``w_i`` of each active joint
CTL-CONV-001 ``T``                 20 s                         ``4 x 20 deg / w_lim`` down to 0.1 s
task duration, horizons of 25 s    25 s                         ``T + dwell`` (dwell 5 s)
uniform disturbance amplitude      0-10 N.m                     0 to ``10/2332`` of ``R_i``
friction of ``friction_fraction``  f x 2332 N.m, / 0.0698 rad/s f x ``R_i``, / ``w_i`` (per joint)
disturbance profile                I_EFF_KGM2                   the arm's ``I_eff`` (4 digits)
CTL-OBS-001 ``tol``                26.3 N.m                     the file's bound at ``A = 0.28 max
                                                                I_eff``, up to 3 significant digits
CTL-OBS-002 ``tol``                52.6 N.m                     twice CTL-OBS-001's
=================================  ===========================  =====================================

A per-joint bound (``R_i``, ``R_i / 100``, ``w_i``) that is the same for every active joint keeps
the file's ``[*]`` formula; otherwise the formula is spelled out per active joint (``active[k]``,
robustness the least margin, as ``[*]`` gives). The base becomes the arm's model (``model_file``:
the drives of its ``[arm]`` table, the flight arm of that arm) at its start pose. Requirements
that state no rule for another arm are left out, each with its reason (:data:`NOT_DERIVED`).
Claims (``[req.claim]``) are the SSRMS's statistical campaigns and are not derived (another
arm is verified by the fixed-sample campaign).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

from .requirements import I_EFF_KGM2, RequirementSet, parse_tables

__all__ = [
    "ArmNumbers",
    "NOT_DERIVED",
    "SSRMS_RATING_NM",
    "TARGET_DEG",
    "arm_numbers",
    "derive_requirements",
    "derived_set",
    "file_point",
    "obs_bound",
    "ssrms_numbers",
]

#: the SSRMS's torque rating (N.m) and joint-rate limit (rad/s) the files' numbers are fractions of
SSRMS_RATING_NM = 2332.0
SSRMS_RATE_RAD_S = 0.0698
#: each failed joint's commanded motion, deg (the scenario default, the paper's task 1)
TARGET_DEG = 20.0
#: the deadline in units of the passive motion over the joint-rate limit (verification.arm.feasibility)
_DEADLINE_FACTOR = 4.0
#: the SSRMS's task duration and CTL-CONV-001's horizon, s (T + dwell)
_SSRMS_DURATION_S = 25.0
#: the communication step of CTL-OBS-001's sampling allowance, s
_STEP_S = 1e-3
#: requirement -> why another arm does not get it
NOT_DERIVED = {
    "CTL-ROB-001": "the paper's comparison (runs 11-12) on the paper's arm: no rule for another arm",
    "MIS-003": "the paper's claim, verified through CTL-ROB-001..003 on the SSRMS",
    "CTL-ROB-002": "judges the SSRMS's robustness map",
    "CTL-ROB-003": "judges the SSRMS's robustness map",
    "PLT-MOM-001": "its momentum scales (10 N.s, 50 N.m.s) are the SSRMS's estimates, not a stated formula",
}


@dataclass(frozen=True)
class ArmNumbers:
    """The numbers of one arm the requirements are recomputed at.

    Attributes
    ----------
    name : str
    model_file : str or None
        What the scenarios name (an MJCF or a ``freeswing build --model`` folder); None: the bundled SSRMS.
    joint_names : tuple of str, shape (n,)
    q0_deg : tuple of float, shape (n,)
        Start pose, deg.
    i_eff_kgm2 : tuple of float, shape (n,)
        Effective inertias on the truth model at the start pose, kg.m^2.
    torque_rating_Nm, rate_limit_rad_s : tuple of float, shape (n,)
        Per-joint ratings (N.m, rad/s).
    """

    name: str
    model_file: str | None
    joint_names: tuple
    q0_deg: tuple
    i_eff_kgm2: tuple
    torque_rating_Nm: tuple
    rate_limit_rad_s: tuple

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def controller_rate_limit(self) -> float:
        """The controller's joint-rate limit, rad/s: the slowest joint's (docs/arms.md)."""
        return min(self.rate_limit_rad_s)


def ssrms_numbers() -> ArmNumbers:
    """The bundled SSRMS at the study's pose: the numbers the requirement files state."""
    from plant._vendor.arm import SSRMS_Q0_DEG

    from ..scenario_arm import bundled_joint_names

    n = len(I_EFF_KGM2)
    return ArmNumbers(
        "ssrms7",
        None,
        bundled_joint_names(),
        tuple(float(x) for x in SSRMS_Q0_DEG),
        tuple(I_EFF_KGM2),
        (SSRMS_RATING_NM,) * n,
        (SSRMS_RATE_RAD_S,) * n,
    )


def _sig(x: float, digits: int = 4) -> float:
    return float(f"{x:.{digits - 1}e}")


def arm_numbers(model_file: str, where: str = "--model") -> ArmNumbers:
    """An arm's numbers from its model (an MJCF, a URDF or a build folder): the drives of its
    ``[arm]`` table (else the file's ratings, else the stated defaults), I_eff on its truth model
    at its home pose (4 significant digits). Raises FreeswingInputError (one line)."""
    from ..arm.inertia import arm_i_eff
    from ..fmu.arm_build import arm_build
    from ..scenario_arm import scenario_arm

    arm = scenario_arm(model_file, where)
    if arm is None:
        raise ValueError("model_file: empty")
    build = arm_build(arm.model_file)
    q0 = tuple(float(x) for x in arm.home_deg)
    ieff = arm_i_eff(arm.model_file, "truth", q0=[math.radians(x) for x in q0])
    d = build.drives
    return ArmNumbers(
        name=Path(model_file).stem if Path(model_file).is_file() else Path(arm.model_file).stem,
        model_file=str(model_file),
        joint_names=tuple(arm.joint_names),
        q0_deg=q0,
        i_eff_kgm2=tuple(_sig(float(v)) for v in ieff),
        torque_rating_Nm=tuple(float(v) for v in d.torque_rating_Nm),
        rate_limit_rad_s=tuple(float(v) for v in d.rate_limit_rad_s),
    )


def obs_bound(a_max: float, i_eff_max: float, f_max: float, t_s: float, bias_max: float) -> float:
    """CTL-OBS-001's bound (its rationale), N.m, before rounding: the first-order lag's steady
    error at the top frequency, the sampling allowance ``A omega h`` and the settling residue
    ``(A + |B|) exp(-K_O t_s)``, at the flight gain ``K_O = 20 pi``."""
    from controller_fmu.observer import FLIGHT_GAIN

    a = a_max * i_eff_max
    b = bias_max * i_eff_max
    r = 2.0 * math.pi * f_max / FLIGHT_GAIN
    return a * r / math.sqrt(1.0 + r * r) + a * 2.0 * math.pi * f_max * _STEP_S + (a + b) * math.exp(-FLIGHT_GAIN * t_s)


def _ceil_sig(x: float, digits: int = 3) -> float:
    """``x`` rounded up to ``digits`` significant digits (the file's 26.25 -> 26.3)."""
    e = math.floor(math.log10(abs(x))) - digits + 1
    return float(f"{math.ceil(round(x / 10.0**e, 9)) * 10.0**e:.{max(0, -e)}f}")


def _deadline(arm: ArmNumbers) -> float:
    """CTL-CONV-001's T, s: 4 x the passive motion over the joint-rate limit, down to 0.1 s."""
    t = _DEADLINE_FACTOR * math.radians(TARGET_DEG) / arm.controller_rate_limit
    return math.floor(round(t * 10.0, 6)) / 10.0


def _per_joint(acc: dict, param: str, values: dict) -> None:
    """Set ``param`` of an ``always(X <= {param})`` criterion on ``active[*]`` to the joints'
    ``values`` (active joint number -> bound): one number if they agree, else spelled per joint."""
    vals = list(values.values())
    if len(set(vals)) == 1:
        acc["params"][param] = vals[0]
        return
    ((var, sig),) = acc["signals"].items()
    field = sig.split(".", 1)[1]
    terms, signals = [], {}
    for k, (joint, v) in enumerate(sorted(values.items()), start=1):
        acc["params"][f"{param}_{joint}"] = v
        signals[f"{var}_{joint}"] = f"active[{k}].{field}"
        terms.append(f"({var}_{joint} <= {{{param}_{joint}}})")
    del acc["params"][param]
    acc["signals"] = signals
    acc["formula"] = f"always({' and '.join(terms)})"
    acc.pop("bound", None)


def _active(arm: ArmNumbers, failed) -> list:
    if failed is None:
        return list(range(1, arm.n + 1))
    return [j for j in range(1, arm.n + 1) if j not in failed]


def _rescale_amplitude(t: dict, arm: ArmNumbers) -> None:
    """The uniform disturbance amplitude, 0-10 N.m = 0 to 10/2332 of the rating, at the arm's ratings."""
    env = t.get("envelope", {})
    if "dist_amplitude_Nm" not in env:
        return
    ratings = set(arm.torque_rating_Nm)
    sc = t.setdefault("scenarios", {})
    points = [sc.get("nominal", {}), *sc.get("pinned", []), *sc.get("reported", [])]
    if len(ratings) == 1:
        scale = ratings.pop() / SSRMS_RATING_NM
        env["dist_amplitude_Nm"] = [v * scale for v in env["dist_amplitude_Nm"]]
        for p in points:
            if "dist_amplitude_Nm" in p:
                p["dist_amplitude_Nm"] = p["dist_amplitude_Nm"] * scale
        return
    env["dist_rating_fraction"] = [v / SSRMS_RATING_NM for v in env.pop("dist_amplitude_Nm")]
    for p in points:
        if "dist_amplitude_Nm" in p:
            p["dist_rating_fraction"] = p.pop("dist_amplitude_Nm") / SSRMS_RATING_NM
    sc.setdefault("profile", {})["rating_Nm"] = list(arm.torque_rating_Nm)


def file_point(point: dict, arm: ArmNumbers) -> dict:
    """An envelope point of a requirement derived for ``arm`` in the units of the requirement file
    (the SSRMS's): the inverse of the amplitude rescaling (:func:`_rescale_amplitude`), so a
    ``pinned`` line written with it derives back to ``point`` on ``arm``. Every other dimension
    (accelerations, fractions, percentages, Hz) is the same number in both.

    Parameters
    ----------
    point : dict
        Envelope dimension -> value, at the arm's numbers.
    arm : ArmNumbers

    Returns
    -------
    dict
        ``dist_rating_fraction`` f -> ``dist_amplitude_Nm`` = f x 2332 N.m; a ``dist_amplitude_Nm``
        of an arm with one rating R -> x 2332 / R; the rest unchanged.
    """
    out = dict(point)
    if "dist_rating_fraction" in out:
        out["dist_amplitude_Nm"] = out.pop("dist_rating_fraction") * SSRMS_RATING_NM
    elif "dist_amplitude_Nm" in out and len(set(arm.torque_rating_Nm)) == 1:
        out["dist_amplitude_Nm"] = out["dist_amplitude_Nm"] * SSRMS_RATING_NM / arm.torque_rating_Nm[0]
    return out


def _derive_table(t: dict, arm: ArmNumbers, failed) -> None:
    uid = t["uid"]
    acc = t.get("acceptance")
    sc = t.get("scenarios")
    active = _active(arm, failed)
    T = _deadline(arm)
    dwell = 5.0
    if acc and "params" in acc:
        p = acc["params"]
        if uid == "CTL-TRQ-001":
            _per_joint(acc, "rating", {j: arm.torque_rating_Nm[j - 1] for j in active})
        elif uid == "CTL-SMOOTH-001":
            _per_joint(acc, "hf_max", {j: arm.torque_rating_Nm[j - 1] / 100.0 for j in active})
        elif uid == "CTL-JNT-001":
            _per_joint(acc, "rate_max", {j: arm.rate_limit_rad_s[j - 1] for j in active})
        elif uid == "CTL-CONV-001":
            dwell = float(p["dwell"])
            p["T"] = T
        elif uid in ("CTL-OBS-001", "CTL-OBS-002"):
            env = t["envelope"]
            tol = _ceil_sig(
                obs_bound(
                    env["dist_accel_radps2"][1],
                    max(arm.i_eff_kgm2),
                    env["dist_frequency_Hz"][1],
                    float(p["t_s"]),
                    max(abs(x) for x in env["dist_bias_accel_radps2"]),
                )
            )
            p["tol"] = tol if uid == "CTL-OBS-001" else 2.0 * tol
        if p.get("T") == _SSRMS_DURATION_S:
            p["T"] = T + dwell
        if acc.get("horizon_min_s") == _SSRMS_DURATION_S:
            acc["horizon_min_s"] = T + dwell
    if sc:
        if sc.get("duration_s") == _SSRMS_DURATION_S:
            sc["duration_s"] = max(T + dwell, float(acc.get("horizon_min_s", 0.0)) if acc else 0.0)
        _rescale_amplitude(t, arm)
        if tuple(arm.i_eff_kgm2) != tuple(I_EFF_KGM2) and any(
            k in t.get("envelope", {}) for k in ("dist_accel_radps2", "dist_bias_accel_radps2")
        ):
            sc.setdefault("profile", {})["i_eff_kgm2"] = list(arm.i_eff_kgm2)
        if arm.model_file is not None:
            prof = sc.setdefault("profile", {})
            prof["rating_Nm"] = list(arm.torque_rating_Nm)
            prof["rate_limit_rad_s"] = list(arm.rate_limit_rad_s)
            base = sc.setdefault("base", {})
            base.pop("arm", None)  # the arm's own [arm] table is its flight arm
            base["model_file"] = arm.model_file
            base["q0_deg"] = list(arm.q0_deg)
        if failed is not None:
            sc.setdefault("base", {})["failed_joints"] = list(failed)


def derive_requirements(
    reqs: RequirementSet, arm: ArmNumbers, *, task: int | None = None, failed=None, suffix: str = ""
) -> tuple:
    """The requirements of ``reqs`` recomputed for ``arm`` (module docstring).

    Parameters
    ----------
    reqs : RequirementSet
        The SSRMS's (the committed files).
    arm : ArmNumbers
    task : int, optional
        Keep only this task's runs (with ``failed``).
    failed : sequence of int, optional
        The failed joints (1-based): the base's ``failed_joints``, and the active joints a
        per-joint bound is spelled over. None: every joint's bound (the SSRMS's own form).
    suffix : str
        Appended to every uid with runs (one failure set among several in one report).

    Returns
    -------
    (list of dict, dict)
        The derived raw tables (not yet validated: :func:`verification.harness.requirements.parse_tables`)
        and uid -> reason for each requirement left out.
    """
    from .requirements import _TASK_BY_NAME

    other = arm.model_file is not None
    excluded = {u: why for u, why in NOT_DERIVED.items() if other and u in reqs}
    tables = []
    for r in reqs:
        if r.uid in excluded:
            continue
        t = copy.deepcopy(r.raw)
        if other:
            t.pop("claim", None)
            t["parents"] = [p for p in t.get("parents", []) if p not in excluded]
        sc = t.get("scenarios")
        if sc and task is not None:
            tasks = [x for x in sc.get("tasks", []) if _TASK_BY_NAME.get(x) == task]
            if not tasks:
                excluded[r.uid] = f"no task-{task} run"
                continue
            sc["tasks"] = tasks
        _derive_table(t, arm, failed)
        if other and (rule := _RULE_NOTES.get(r.uid)):
            t["notes"] = f"Derived for the arm {arm.name}: {rule} (verification/harness/arm_requirements.py)."
        if suffix and sc is not None:
            t["uid"] = f"{t['uid']}{suffix}"
        tables.append(t)
    return tables, excluded


_RULE_NOTES = {
    "CTL-TRQ-001": "the rating is each active joint's own torque rating ([arm] table, else the file's)",
    "CTL-SMOOTH-001": "1 % of each active joint's torque rating",
    "CTL-JNT-001": "each active joint's own joint-rate limit",
    "CTL-CONV-001": "T = 4 x 20 deg over the controller's joint-rate limit (the slowest joint's), down to 0.1 s",
    "CTL-OBS-001": "the bound of the rationale at A = 0.28 rad/s^2 x the arm's largest I_eff, up to 3 digits",
    "CTL-OBS-002": "twice CTL-OBS-001's bound at the arm's I_eff",
}


def derived_set(reqs: RequirementSet, arm: ArmNumbers, file: str | None = None) -> RequirementSet:
    """:func:`derive_requirements` without a failure set, validated (the identity at the SSRMS)."""
    tables, _ = derive_requirements(reqs, arm)
    return parse_tables(tables, file or reqs.directory)
