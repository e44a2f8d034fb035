"""The study plan: the paper's runs, the baselines, the K_n sweep and the disturbance scales,
and the criteria every run is judged by (docs/design.md §8).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from controller_fmu.flight import PAPER_LAW
from controller_fmu.observer import FLIGHT_GAIN
from plant.hardware import PROFILE_NAMES

from ..errors import FreeswingInputError
from ..scenario import ARM_PRESETS, Scenario, bundled_scenario

__all__ = [
    "RunSpec",
    "PAPER_RUNS",
    "BASELINE_RUNS",
    "OBSERVER_RUNS",
    "OBSERVER_GAIN",
    "OBSERVER_SUFFIX",
    "K_N_SWEEP",
    "DIST_SCALES",
    "DIST_SCALE_RUNS",
    "RUN_FIELDS",
    "CONV_TOL_DEG",
    "DEADLINE_S",
    "BASE_BOUND_DEG",
    "REDUCTION_REQUIRED_PCT",
    "SLIDE_EPS",
    "DIVERGED_ERR_DEG",
    "study_scenario",
    "headline_k_n",
    "plan_jobs",
    "ProfileSpec",
    "PROFILE_NAMES",
    "PROFILE_CONFIGURATIONS",
    "PROFILE_ETA",
    "PROFILE_NOISE_SEED",
    "PROFILE_QUICK",
    "PROFILE_RUNS",
    "PROFILE_RUN_FIELDS",
    "DIST_EST_FROM_S",
    "profile_scenario",
    "profile_jobs",
]


# --------------------------------------------------------------------------- criteria
#: convergence tolerance on the passive joints, deg
CONV_TOL_DEG = 0.5
#: the tolerance must hold from some time <= this to the end of the run, s
DEADLINE_S = 25.0
#: task 2 "completes": max base attitude error below this, deg
BASE_BOUND_DEG = 1.0
#: the paper's claim: AFTSMC torque peak at least this much below TSMC's, percent
REDUCTION_REQUIRED_PCT = 40.0
#: sliding-time measurement threshold on |e| (rad): time from the layer to |e| <= this
SLIDE_EPS = math.radians(0.1)
#: the null-space damping sweep of docs/design.md (the study), 1/s
K_N_SWEEP = (0.0, 0.2, 0.5)
#: supplementary sensitivity (not the study): these task-1 runs again with the disturbance scaled
DIST_SCALES = (0.0, 0.25, 0.5)
DIST_SCALE_RUNS = ("t1-tsmc-1.5", "t1-tsmc-0.1", "t1-aftsmc-0.1", "t1-aftsmc-0.3")
#: a run has diverged from the first sample with a torque clip or a passive error above this, deg
DIVERGED_ERR_DEG = 45.0
#: decimation of the stored figure traces and of the delta evaluation, s
FIG_DT = 0.01

_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class RunSpec:
    """One run of the study (before the K_n sweep).

    Attributes
    ----------
    key : str
        Short id, e.g. ``"t1-tsmc-1.5"``.
    task : int
        1 or 2.
    controller : str
        ``"TSMC"``, ``"AFTSMC"`` or ``"baseline"``.
    eta : float or None
        Reaching-law gain (1/s^2), the same on every controlled variable; None for the baseline.
    paper_fig : str
        The paper's figure numbers.
    paper_peak : float or None
        The paper's signed torque peak, N.m.
    paper_reduction_pct : float or None
        The paper's reduction vs ``reference`` (recomputed from the paper's peaks).
    reference : str or None
        Key of the TSMC run this AFTSMC run is compared with.
    paper_outcome : str
        The paper's words.
    observer_gain : float
        K_O of the momentum disturbance observer, 1/s; 0 (the paper's law) for the reproduction.
    """

    key: str
    task: int
    controller: str
    eta: float | None
    paper_fig: str = ""
    paper_peak: float | None = None
    paper_reduction_pct: float | None = None
    reference: str | None = None
    paper_outcome: str = ""
    observer_gain: float = 0.0

    @property
    def label(self) -> str:
        eta = "" if self.eta is None else f" η={self.eta:g}"
        obs = "" if not self.observer_gain else " + observer"
        return f"task {self.task} {self.controller}{eta}{obs}"


PAPER_RUNS = (
    RunSpec(
        "t1-tsmc-1.5", 1, "TSMC", 1.5, "7/8", -3671.77, None, None, "converges; peak −3671.77 N·m (over-compensation)"
    ),
    RunSpec(
        "t2-tsmc-1.0", 2, "TSMC", 1.0, "9/10", 29.52, None, None, "completes; peak 29.52 N·m; small base disturbance"
    ),
    RunSpec(
        "t1-tsmc-0.1",
        1,
        "TSMC",
        0.1,
        "11",
        None,
        None,
        None,
        "fails: passive joints do not converge, s does not reach 0",
    ),
    RunSpec(
        "t1-aftsmc-0.1",
        1,
        "AFTSMC",
        0.1,
        "12",
        -1325.19,
        63.91,
        "t1-tsmc-1.5",
        "converges; peak −1325.19 N·m (printed −63.19 %, recomputed 63.91 %); more overshoot",
    ),
    RunSpec(
        "t1-aftsmc-0.3",
        1,
        "AFTSMC",
        0.3,
        "13",
        -1879.21,
        48.82,
        "t1-tsmc-1.5",
        "converges; peak −1879.21 N·m (48.82 %); less overshoot, smaller steady error",
    ),
    RunSpec(
        "t2-aftsmc-0.05",
        2,
        "AFTSMC",
        0.05,
        "14/15",
        11.34,
        61.59,
        "t2-tsmc-1.0",
        "completes; peak 11.34 N·m (61.59 %); steady s error almost gone",
    ),
)
BASELINE_RUNS = (
    RunSpec("t1-baseline", 1, "baseline", None, "–", None, None, None, "(not in the paper)"),
    RunSpec("t2-baseline", 2, "baseline", None, "–", None, None, None, "(not in the paper)"),
)
#: beyond the paper: the six paper runs again with the momentum disturbance observer at the flight
#: configuration's gain, fixed before any run by its bandwidth rule (controller_fmu.observer)
OBSERVER_GAIN = FLIGHT_GAIN
#: suffix of an observer run's key
OBSERVER_SUFFIX = "+obs"
OBSERVER_RUNS = tuple(
    dataclasses.replace(s, key=s.key + OBSERVER_SUFFIX, observer_gain=OBSERVER_GAIN) for s in PAPER_RUNS
)
_SPECS = {s.key: s for s in PAPER_RUNS + BASELINE_RUNS + OBSERVER_RUNS}

#: every field of one run in compare.json, with its JSON type(s); ``paper`` holds the paper's
#: (Jia et al. 2021) values of the run: ``fig``, ``peak_Nm``, ``reduction_pct``, ``reference``, ``outcome``
RUN_FIELDS = {
    "key": str,
    "label": str,
    "task": int,
    "controller": str,
    "eta": (float, type(None)),
    "observer_gain": float,
    "K_n": float,
    "dist_scale": float,
    "headline": bool,
    "status": str,
    "converged": bool,
    "completes": bool,
    "settle_time_s": (float, type(None)),
    "first_in_tol_s": (float, type(None)),
    "diverged_at_s": (float, type(None)),
    "final_abs_err_deg": float,
    "max_track_err_deg": float,
    "peak_abs_torque_Nm": float,
    "peak_torque_Nm": float,
    "peak_torque_joint": int,
    "peak_torque_time_s": float,
    "max_base_att_err_deg": float,
    "overshoot_deg": float,
    "max_abs_s_steady": (float, type(None)),
    "sigma_min_range": list,
    "sigma_min_before_divergence": (float, type(None)),
    "saturated_steps": int,
    "max_active_rate_rad_s": float,
    "max_active_excursion_deg": float,
    "max_dist_est_err_Nm": (float, type(None)),
    "max_base_att_before_divergence_deg": float,
    "residual_after_cancel": (float, type(None)),
    "reaching": list,
    "delta": dict,
    "paper": dict,
    "criteria": dict,
    "wall_time_s": float,
    "scenario": dict,
    "hardware_profile": str,
    "part": str,
}


# --------------------------------------------------------------------------- study plan
def study_scenario(task: int) -> Scenario:
    """The fixed scenario of a task (uncertainty, disturbance, parameters P, Q, alpha, k, b)."""
    return bundled_scenario(f"study_task{int(task)}")


def headline_k_n(scenario: Scenario) -> float:
    """The headline K_n: the scenario's ``[params] K_n`` if set, else the controller's default."""
    p = scenario.param_dict()
    if "K_n" in p:
        return float(p["K_n"])
    from controller_fmu import ControllerConfig

    for f in dataclasses.fields(ControllerConfig):
        if f.name == "K_n":
            assert f.default is not dataclasses.MISSING  # K_n has a default
            return float(f.default)
    raise FreeswingInputError("ControllerConfig has no field 'K_n'; cannot pick the headline K_n")


def _job_scenario(spec: RunSpec, K_n: float, base: Scenario, dist_scale: float = 1.0) -> Scenario:
    # the observer gain and the flight features are always explicit: the paper's runs stay the
    # paper's law whatever the controller's defaults
    params = {"K_n": float(K_n), "observer_gain": float(spec.observer_gain), **PAPER_LAW}
    if spec.eta is not None:
        params["eta"] = float(spec.eta)
    name = f"{spec.key}-Kn{K_n:g}" + ("" if dist_scale == 1.0 else f"-dist{dist_scale:g}")
    sc = base.replace(controller=spec.controller, name=name, params=params)
    if dist_scale != 1.0:
        sc = sc.replace(
            dist_amplitude=_scaled(sc.dist_amplitude, dist_scale), dist_bias=_scaled(sc.dist_bias, dist_scale)
        )
    return sc


def _scaled(v, f):
    return tuple(float(x) * f for x in v) if isinstance(v, tuple) else float(v) * f


def plan_jobs(quick: bool = False, *, duration: float | None = None, keys=None) -> list:
    """The study's runs as ``(spec, K_n, headline, scenario, dist_scale)`` tuples.

    Parameters
    ----------
    quick : bool
        Headline K_n only (no K_n sweep, no disturbance-scale sensitivity).
    duration : float, optional
        Override the scenario duration (s), e.g. for shortened tests.
    keys : iterable of str, optional
        Only these run keys.
    """
    bases = {t: study_scenario(t) for t in (1, 2)}
    if duration is not None:
        bases = {t: b.replace(duration=float(duration)) for t, b in bases.items()}
    jobs = []
    for spec in PAPER_RUNS + BASELINE_RUNS + OBSERVER_RUNS:
        if keys is not None and spec.key not in keys:
            continue
        base = bases[spec.task]
        k0 = headline_k_n(base)
        only_headline = quick or spec.controller == "baseline" or spec.observer_gain
        sweep = [k0] if only_headline else sorted(set(K_N_SWEEP) | {k0})
        for K_n in sweep:
            jobs.append((spec, float(K_n), K_n == k0, _job_scenario(spec, K_n, base), 1.0))
        if not quick and spec.key in DIST_SCALE_RUNS:
            for f in DIST_SCALES:
                jobs.append((spec, float(k0), False, _job_scenario(spec, k0, base, f), float(f)))
    return jobs


# --------------------------------------------------------------------------- the profile table
#: reaching-law gain of both configurations of the profile table: the flight configuration's eta
#: (requirements/control.toml), 1/s^2
PROFILE_ETA = 0.3
#: the two controllers of the profile table: the controller's defaults (the flight configuration)
#: and the paper's law (Jia et al. 2021: PAPER_LAW, observer off)
PROFILE_CONFIGURATIONS = ("flight", "paper")
#: the plant's noise seed of every profile-table run (neither the verification seed 0 nor the
#: tuning seed 11)
PROFILE_NOISE_SEED = 20
#: the (task, profile) cells ``--quick`` runs (both configurations each)
PROFILE_QUICK = ((1, "ideal"), (1, "nominal"))
#: max |tau_dist - tau_dist_hat| is taken from this time on (the observer's start-up excluded), s
DIST_EST_FROM_S = 1.0


@dataclass(frozen=True)
class ProfileSpec:
    """One run of the profile table: a configuration on the flight arm under one hardware profile.

    Attributes
    ----------
    task : int
        1 or 2 (the study's scenario of that task).
    configuration : str
        ``"flight"`` (the controller's defaults at eta = :data:`PROFILE_ETA`) or ``"paper"`` (the
        paper's law: the same eta, :data:`~controller_fmu.flight.PAPER_LAW`, observer gain 0).
    profile : str
        One of :data:`PROFILE_NAMES`.
    """

    task: int
    configuration: str
    profile: str

    @property
    def key(self) -> str:
        return f"prof-t{self.task}-{self.configuration}-{self.profile}"

    @property
    def controller(self) -> str:
        return "AFTSMC"

    @property
    def label(self) -> str:
        cfg = "flight configuration" if self.configuration == "flight" else "paper's law"
        return f"task {self.task} {cfg} ({self.profile})"


PROFILE_RUNS = tuple(ProfileSpec(t, c, p) for t in (1, 2) for p in PROFILE_NAMES for c in PROFILE_CONFIGURATIONS)

#: every field of one profile-table run in compare.json (``part`` = ``"profiles"``), with its JSON
#: type(s); the metric fields mean what they mean in :data:`RUN_FIELDS`
PROFILE_RUN_FIELDS = {
    **{k: RUN_FIELDS[k] for k in ("key", "label", "task", "controller")},
    "configuration": str,
    "arm": str,
    "eta": float,  # always set (RUN_FIELDS allows None: the baseline has no eta)
    **{
        k: RUN_FIELDS[k]
        for k in (
            "observer_gain",
            "K_n",
            "headline",
            "part",
            "hardware_profile",
            "status",
            "converged",
            "completes",
            "settle_time_s",
            "first_in_tol_s",
            "diverged_at_s",
            "final_abs_err_deg",
            "max_track_err_deg",
            "peak_abs_torque_Nm",
            "peak_torque_Nm",
            "peak_torque_joint",
            "peak_torque_time_s",
            "max_base_att_err_deg",
            "overshoot_deg",
            "saturated_steps",
            "max_active_rate_rad_s",
            "max_active_excursion_deg",
            "max_dist_est_err_Nm",
            "criteria",
            "wall_time_s",
            "scenario",
        )
    },
}


def profile_scenario(spec: ProfileSpec, base: Scenario) -> Scenario:
    """The scenario of one profile-table run: the study's task scenario on the flight arm, the plant
    at ``spec.profile`` (seed :data:`PROFILE_NOISE_SEED`), AFTSMC at eta = :data:`PROFILE_ETA`.

    The flight configuration leaves every other controller parameter at its default (observer on,
    rate-limited path, joint-rate servo, estimate); the paper's law adds
    :data:`~controller_fmu.flight.PAPER_LAW` and ``observer_gain = 0`` on the same plant and the
    same nominal model (the flight arm's armature included), so the two differ only in the law.
    """
    if spec.configuration not in PROFILE_CONFIGURATIONS:
        raise FreeswingInputError(
            f"profile table: configuration {spec.configuration!r}; allowed: {', '.join(PROFILE_CONFIGURATIONS)}"
        )
    if spec.profile not in PROFILE_NAMES:
        raise FreeswingInputError(
            f"profile table: hardware_profile {spec.profile!r}; allowed: {', '.join(PROFILE_NAMES)}"
        )
    params: dict = {"eta": PROFILE_ETA}
    if spec.configuration == "paper":
        params.update({"K_n": headline_k_n(base), "observer_gain": 0.0, **PAPER_LAW})
    armature, gear_ratio = ARM_PRESETS["flight"]
    hardware = (("hardware_profile", spec.profile), ("noise_seed", PROFILE_NOISE_SEED))
    return base.replace(
        controller=spec.controller,
        name=spec.key,
        params=params,
        armature=armature,
        gear_ratio=gear_ratio,
        hardware=hardware,
    )


def profile_jobs(quick: bool = False, *, duration: float | None = None, keys=None) -> list:
    """The profile table's runs as ``(spec, scenario)`` tuples.

    Parameters
    ----------
    quick : bool
        Only the cells of :data:`PROFILE_QUICK` (task 1, "ideal" and "nominal"), both configurations.
    duration : float, optional
        Override the scenario duration (s), e.g. for shortened tests.
    keys : iterable of str, optional
        Only these run keys.
    """
    bases = {t: study_scenario(t) for t in (1, 2)}
    if duration is not None:
        bases = {t: b.replace(duration=float(duration)) for t, b in bases.items()}
    jobs = []
    for spec in PROFILE_RUNS:
        if quick and (spec.task, spec.profile) not in PROFILE_QUICK:
            continue
        if keys is not None and spec.key not in keys:
            continue
        jobs.append((spec, profile_scenario(spec, bases[spec.task])))
    return jobs
