"""Requirement files: loading with ``tomllib`` and a schema check that names file, uid and field.

A requirement file holds an array of ``[[req]]`` tables (docs/verification.md §2.1)::

    [[req]]
    uid       = "CTL-CONV-001"
    title     = "Passive-joint convergence"
    statement = "..."
    rationale = "..."
    parents   = ["MIS-001"]
    method    = ["T", "A"]            # T test, A analysis, R review of design, I inspection
    level     = "subsystem"           # mission, system, subsystem, component
    status    = "approved"            # draft, proposed, approved, deprecated
      [req.acceptance]
      formula = "eventually[0:{T}](always[0:{dwell}](abs(e_deg) <= {tol}))"
      params  = { T = 20.0, dwell = 5.0, tol = 0.5 }
      signals = { e_deg = "passive[*].err_deg" }
      horizon_min_s = 25.0
      sample_s = 0.01                 # optional monitor period (default: the trace step)
      bound = "tol"                   # optional: the parameter robustness is measured against
      tolerance = 1e-9                # optional: |robustness| <= tolerance is INCONCLUSIVE
      checks = ["fmu-validate"]       # optional non-trace checks (KNOWN_CHECKS)
      [req.envelope]                  # box the campaign draws from: name = [min, max]
      link_mass_pct = [-20.0, 20.0]
      dist_accel_radps2 = [0.0, 0.28] # per-joint amplitude a x I_eff,i (PROFILE_DIMS, rad/s^2)
      params = { eta = [0.05, 0.3] }  # controller parameters (optional)
      [req.scenarios]
      tasks = ["regulate-two-passive"]
      controllers = ["AFTSMC"]
      duration_s = 30.0               # default: horizon_min_s rounded up
      params = { eta = 0.1 }          # controller parameters for every run
      task_params = { track-passive-hold-base = { eta = 0.05 } }   # per task, on top of params
      base = { failed_joints = [4, 6] }   # more scenario fields (verification.scenario layout)
      nominal = { link_mass_pct = 0.0 }   # the nominal point (default: 0 if inside, else min)
      samples = 8                     # i.i.d. draws of the envelope (default run)
      quick_samples = 1               # draws in --quick
      pinned = [ { link_mass_pct = 20.0, dist_amplitude_Nm = 18.0 } ]   # counterexamples kept
      [req.scenarios.variants.tsmc]   # a second run of every scenario with fields changed,
      controller = "TSMC"             # referenced by signals as "tsmc:passive[*].err_deg"

A requirement without ``acceptance`` is verified through its children (a parent requirement); one
whose ``acceptance`` holds only ``checks = [...]`` is judged by those checks alone (the robustness
map's requirements: ``map-same-eta-margin``, ``map-flight-margin``). An optional ``[req.claim]``
is the statistical claim of ``freeswing verify --full`` (schema: :mod:`.claims`; the campaigns
claims share: :mod:`.claim_groups`). All problems are collected;
the error raised names the first one in one line
``FILE: requirement UID: field 'FIELD': what is wrong; allowed: ...``.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from plant.hardware import PROFILE_NAMES

from ..errors import FreeswingInputError
from ..scenario import CONTROLLERS, TASK_NAMES, scenario_from_dict
from .checks import CHECKS
from .claims import Claim, parse_claim
from .fingerprints import canonical_sha256
from .hardware_dims import HARDWARE_DIMS, hardware_fields
from .monitors import Criterion, CriterionError, compile_criterion

__all__ = [
    "Requirement",
    "ScenarioPlan",
    "RequirementSet",
    "RequirementsError",
    "Problem",
    "load_requirements",
    "load_requirement_file",
    "parse_requirements",
    "fingerprint",
    "ENVELOPE_DIMS",
    "KNOWN_CHECKS",
    "METHODS",
    "LEVELS",
    "STATUSES",
    "DEFAULT_REQUIREMENTS_DIR",
    "point_to_scenario_dict",
    "PROFILE_DIMS",
    "RATING_DIMS",
    "PROFILE_KEYS",
    "I_EFF_KGM2",
    "parse_tables",
]


def _default_requirements_dir() -> Path:
    """The requirement files: ``requirements/`` of a source checkout, or the copy a wheel carries
    inside the package (``verification/harness/requirement_files/``)."""
    packaged = Path(__file__).resolve().parent / "requirement_files"
    source = Path(__file__).resolve().parents[2] / "requirements"
    return source if source.is_dir() or not packaged.is_dir() else packaged


DEFAULT_REQUIREMENTS_DIR = _default_requirements_dir()
METHODS = {"T": "test", "A": "analysis", "R": "review of design", "I": "inspection"}
LEVELS = ("mission", "system", "subsystem", "component")
STATUSES = ("draft", "proposed", "approved", "deprecated")
#: envelope dimension -> (scenario table or None, scenario field, unit)
ENVELOPE_DIMS = {
    "link_mass_pct": ("uncertainty", "link_mass_pct", "%"),
    "link_inertia_pct": ("uncertainty", "link_inertia_pct", "%"),
    "armature_pct": ("uncertainty", "armature_pct", "%"),
    "dist_amplitude_Nm": ("disturbance", "amplitude_Nm", "N.m"),
    "dist_frequency_Hz": ("disturbance", "frequency_Hz", "Hz"),
    "dist_phase_rad": ("disturbance", "phase_rad", "rad"),
    "dist_bias_Nm": ("disturbance", "bias_Nm", "N.m"),
    "target_offset_deg": (None, "target_offset_deg", "deg"),
    "passive_damping": (None, "passive_damping", "N.m.s/rad"),
    "failure_time_s": (None, "failure_time_s", "s"),
    "dist_accel_radps2": ("disturbance", "amplitude_Nm", "rad/s^2"),
    "dist_bias_accel_radps2": ("disturbance", "bias_Nm", "rad/s^2"),
    "dist_rating_fraction": ("disturbance", "amplitude_Nm", "1"),
    **{k: ("hardware", k, unit) for k, unit in HARDWARE_DIMS.items()},
}
#: effective joint inertias I_eff,i = 1/[M^-1]_ii of joints 1..7, kg.m^2: the study's truth model at
#: q0 = (0, 30, 30, -60, 30, 30, 0) deg with every other DOF free (verification/study/delta.py; the
#: table of study_task1.toml). The profile of the study's equal-acceleration disturbance rule.
I_EFF_KGM2 = (164.8, 668.0, 354.5, 885.8, 16.59, 11.50, 0.069)
#: envelope dimensions in rad/s^2 that set a per-joint torque a x I_eff,i (N.m), added to the
#: uniform N.m dimension of the same scenario field (amplitude or bias)
PROFILE_DIMS = ("dist_accel_radps2", "dist_bias_accel_radps2")
#: envelope dimensions that are a fraction f of each joint's torque rating: the per-joint torque
#: f x rating_i (N.m, ``[req.scenarios] profile.rating_Nm``), added like :data:`PROFILE_DIMS`
RATING_DIMS = ("dist_rating_fraction",)
#: ``[req.scenarios] profile`` keys: the per-joint vectors the profiled dimensions multiply
#: (``i_eff_kgm2``: default :data:`I_EFF_KGM2`; ``rating_Nm``: required by :data:`RATING_DIMS`;
#: ``rating_Nm`` and ``rate_limit_rad_s`` also set the friction of ``friction_fraction`` per joint)
PROFILE_KEYS = ("i_eff_kgm2", "rating_Nm", "rate_limit_rad_s")
#: non-trace checks a requirement may ask for: name -> what it checks (the registry is
#: :data:`verification.harness.checks.CHECKS`)
KNOWN_CHECKS = {name: c.text for name, c in CHECKS.items()}
VARIANT_RUNNERS = ("cosim", "inprocess")

_TOP = {
    "uid",
    "title",
    "statement",
    "rationale",
    "parents",
    "method",
    "level",
    "status",
    "acceptance",
    "envelope",
    "scenarios",
    "claim",
    "notes",
}
_REQUIRED = ("uid", "title", "statement", "rationale", "method", "level", "status")
_ACC = {"formula", "params", "signals", "horizon_min_s", "sample_s", "bound", "tolerance", "checks"}
_ACC_REQUIRED = ("formula", "params", "signals", "horizon_min_s")
_SCN = {
    "tasks",
    "controllers",
    "duration_s",
    "params",
    "task_params",
    "base",
    "nominal",
    "samples",
    "quick_samples",
    "pinned",
    "reported",
    "variants",
    "profile",
}
_VARIANT = {"controller", "params", "runner"}
_UID_RE = re.compile(r"^[A-Z][A-Z0-9]*(-[A-Z0-9]+)+$")
_TASK_BY_NAME = {v: k for k, v in TASK_NAMES.items()}
#: scenario fields the plan sets itself (not allowed in ``base``)
_PLAN_OWNED = {"task", "controller", "duration_s", "params", "name", "seed"}


@dataclass(frozen=True)
class Problem:
    """One schema problem."""

    file: str
    uid: str
    field: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}: requirement {self.uid}: field '{self.field}': {self.message}"


class RequirementsError(FreeswingInputError):
    """Bad requirement files. ``str()`` is one line (the first problem); ``problems`` has all."""

    def __init__(self, problems):
        self.problems = list(problems)
        first = str(self.problems[0])
        more = len(self.problems) - 1
        super().__init__(first + (f" (and {more} more problem{'s' if more > 1 else ''})" if more else ""))

    def __reduce__(self):
        # rebuilt from the problems (a worker process's error reaches the parent whole, not as the
        # characters of its message)
        return (type(self), (self.problems,))


@dataclass(frozen=True)
class ScenarioPlan:
    """Which runs verify a requirement.

    Attributes
    ----------
    tasks : tuple of int
        Task numbers (1, 2).
    controllers : tuple of str
    duration_s : float
    params : dict
        Controller parameters for every run.
    task_params : dict
        task number -> controller parameters for that task (on top of ``params``).
    base : dict
        Further scenario fields (scenario TOML layout, degrees at that edge).
    nominal : dict
        Envelope point of the nominal scenarios (dimension -> value).
    samples, quick_samples : int
        i.i.d. draws of the envelope in the default and the quick campaign.
    pinned : tuple of dict
        Envelope points always run (pinned counterexamples).
    reported : tuple of dict
        At most one run shown in the report and not counted in the verdict (a case beyond the
        envelope, such as the "pessimistic" hardware profile: ``hardware_profile`` names it; the
        point's hardware dimensions are then the profile's).
    variants : dict
        name -> {controller, params, runner}: second runs of every scenario.
    profile : dict
        :data:`PROFILE_KEYS` -> per-joint tuple: the arm's I_eff (kg.m^2) and torque ratings (N.m)
        the profiled dimensions multiply (empty: the SSRMS's :data:`I_EFF_KGM2`; docs/arms.md).
    """

    tasks: tuple
    controllers: tuple
    duration_s: float
    params: dict = field(default_factory=dict)
    task_params: dict = field(default_factory=dict)
    base: dict = field(default_factory=dict)
    nominal: dict = field(default_factory=dict)
    samples: int = 8
    quick_samples: int = 1
    pinned: tuple = ()
    reported: tuple = ()
    variants: dict = field(default_factory=dict)
    profile: dict = field(default_factory=dict)

    @property
    def pairs(self) -> list:
        """(task, controller) combinations, in file order."""
        return [(t, c) for t in self.tasks for c in self.controllers]


@dataclass(frozen=True)
class Requirement:
    """One requirement, validated.

    ``criterion`` is None for a parent requirement verified through its children; ``plan`` is
    None when no scenario is given (then the requirement is NOT-RUN and listed as such);
    ``claim`` is its statistical claim (:mod:`.claims`), None when the file states none.
    """

    uid: str
    title: str
    statement: str
    rationale: str
    parents: tuple
    method: tuple
    level: str
    status: str
    file: str
    criterion: Criterion | None
    checks: tuple
    envelope: dict
    plan: ScenarioPlan | None
    fingerprint: str
    raw: dict = field(repr=False, default_factory=dict)
    claim: Claim | None = None

    @property
    def acceptance(self) -> dict:
        return self.raw.get("acceptance", {})

    @property
    def params(self) -> dict:
        return dict(self.acceptance.get("params", {}))

    def envelope_box(self) -> tuple:
        """(names, lower, upper) of the envelope, names sorted (the sampling order)."""
        names = sorted(self.envelope)
        return names, [self.envelope[n][0] for n in names], [self.envelope[n][1] for n in names]


@dataclass
class RequirementSet:
    """All requirements of a directory, by uid (file order kept), with the parent/child links."""

    items: dict
    directory: str = ""

    def __iter__(self):
        return iter(self.items.values())

    def __len__(self):
        return len(self.items)

    def __getitem__(self, uid):
        return self.items[uid]

    def __contains__(self, uid):
        return uid in self.items

    @property
    def uids(self) -> list:
        return list(self.items)

    def children(self, uid: str) -> list:
        return [r.uid for r in self if uid in r.parents]

    def ancestors(self, uid: str) -> list:
        out, todo = [], list(self.items[uid].parents)
        while todo:
            p = todo.pop(0)
            if p not in out and p in self.items:
                out.append(p)
                todo.extend(self.items[p].parents)
        return out


# ---------------------------------------------------------------------------- helpers
def fingerprint(raw: dict) -> str:
    """sha256 of the canonical content of one requirement table (hex)."""
    return canonical_sha256(raw)


def _isnum(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def point_to_scenario_dict(
    plan: ScenarioPlan,
    task: int,
    controller: str,
    point: dict,
    *,
    name: str = "scenario",
    seed: int = 0,
    variant: dict | None = None,
) -> dict:
    """The scenario TOML dict of one envelope point under one task and controller.

    Parameters
    ----------
    plan : ScenarioPlan
    task : int
    controller : str
    point : dict
        Envelope dimension -> value; ``params.X`` dimensions set controller parameter X. A
        :data:`PROFILE_DIMS` dimension a (rad/s^2) sets the per-joint torque ``a I_EFF_KGM2[i]``
        (N.m, the study's equal-acceleration rule) on top of the uniform N.m value of the same
        field (``dist_amplitude_Nm`` / ``dist_bias_Nm``, or the plan's base).
    variant : dict, optional
        A variant's {controller, params} applied on top.
    """
    d = json.loads(json.dumps(plan.base))  # deep copy of plain data
    d.update(task=task, controller=controller, duration_s=plan.duration_s, name=name, seed=seed)
    params = dict(plan.params)
    params.update(plan.task_params.get(task, {}))
    profiled: dict[str, list] = {}
    hw = {}
    for dim, value in sorted(point.items()):
        if dim.startswith("params."):
            params[dim[len("params.") :]] = float(value)
            continue
        if dim in HARDWARE_DIMS:
            hw[dim] = float(value)
            continue
        if dim == "hardware_profile":  # a reported point's profile (ScenarioPlan.reported)
            d.setdefault("hardware", {})["hardware_profile"] = str(value)
            continue
        table, key, _ = ENVELOPE_DIMS[dim]
        if dim in PROFILE_DIMS or dim in RATING_DIMS:
            vec = plan.profile.get("rating_Nm" if dim in RATING_DIMS else "i_eff_kgm2", I_EFF_KGM2)
            profiled.setdefault(key, []).append((float(value), vec))
            continue
        if table is None:
            if key == "target_offset_deg":
                failed = d.get("failed_joints", [4, 6] if task == 1 else [5])
                d.pop("target_deg", None)
                d[key] = [float(value)] * len(failed)
            else:
                d[key] = float(value)
        else:
            d.setdefault(table, {})[key] = float(value)
    for key, terms in sorted(profiled.items()):
        dist = d.setdefault("disturbance", {})
        uniform = dist.get(key, 0.0)
        n = len(terms[0][1])
        if isinstance(uniform, list):
            uniform = [float(x) for x in uniform]
        else:
            uniform = [float(uniform)] * n
        if len(uniform) != n:
            raise FreeswingInputError(
                f"scenario: field 'disturbance.{key}': {len(uniform)} values; allowed: "
                f"{n} (one per joint, the a x I_eff profile is added to them)"
            )
        for value, vec in terms:
            uniform = [u + value * i for u, i in zip(uniform, vec)]
        dist[key] = uniform
    if hw:
        step = float(d.get("plant_step_s", 1e-3))
        ratings, limits = plan.profile.get("rating_Nm"), plan.profile.get("rate_limit_rad_s")
        d.setdefault("hardware", {}).update(hardware_fields(hw, step, ratings, limits))
    if "hardware" in d and "noise_seed" not in d["hardware"]:
        # each run its own noise realisation, from the run's seed (the plant's seeds are 31-bit)
        d["hardware"]["noise_seed"] = int(seed) % 2**31
    if variant:
        if "controller" in variant:
            d["controller"] = variant["controller"]
        params.update(variant.get("params", {}))
    if params:
        d["params"] = params
    return d


# ---------------------------------------------------------------------------- checks
class _Checker:
    def __init__(self, file: str):
        self.file = file
        self.problems: list = []

    def add(self, uid, fld, msg):
        self.problems.append(Problem(self.file, uid or "(no uid)", fld, msg))

    # ---------------------------------------------------------------- one requirement
    def requirement(self, t, idx: int):
        if not isinstance(t, dict):
            self.add(f"#{idx + 1}", "req", "each [[req]] entry must be a table")
            return None
        uid = t.get("uid") if isinstance(t.get("uid"), str) else None
        label = uid or f"#{idx + 1}"
        n0 = len(self.problems)
        for k in sorted(set(t) - _TOP):
            self.add(label, k, f"unknown field; allowed: {', '.join(sorted(_TOP))}")
        for k in _REQUIRED:
            if k not in t:
                self.add(label, k, "missing (required)")
        if "uid" in t and (not isinstance(t["uid"], str) or not _UID_RE.match(t["uid"])):
            self.add(label, "uid", f"is {t['uid']!r}; allowed: upper-case groups joined by '-', e.g. CTL-CONV-001")
        for k in ("title", "statement", "rationale", "notes"):
            if k in t and (not isinstance(t[k], str) or (k != "notes" and not t[k].strip())):
                self.add(label, k, "must be a non-empty string")
        parents = t.get("parents", [])
        if not isinstance(parents, list) or not all(isinstance(p, str) for p in parents):
            self.add(label, "parents", "must be a list of requirement uids")
            parents = []
        method = t.get("method", [])
        if isinstance(method, str):
            method = [method]
        if "method" in t and (
            not isinstance(method, list) or not method or not all(isinstance(m, str) and m in METHODS for m in method)
        ):
            self.add(
                label,
                "method",
                f"is {t['method']!r}; allowed: a list of letters from {', '.join(METHODS)} "
                f"({', '.join(f'{k} {v}' for k, v in METHODS.items())})",
            )
        if "level" in t and t["level"] not in LEVELS:
            self.add(label, "level", f"is {t['level']!r}; allowed: {', '.join(LEVELS)}")
        if "status" in t and t["status"] not in STATUSES:
            self.add(label, "status", f"is {t['status']!r}; allowed: {', '.join(STATUSES)}")

        crit, checks = None, ()
        acc = t.get("acceptance")
        if acc is not None:
            crit, checks = self.acceptance(label, acc)
        envelope = self.envelope(label, t.get("envelope", {}))
        plan = None
        if "scenarios" in t:
            plan = self.scenarios(label, t["scenarios"], envelope, crit, acc is not None)
        claim = None
        if "claim" in t:
            claim, cproblems = parse_claim(t["claim"], f"{self.file}: requirement {label}", envelope)
            for cp in cproblems:
                self.add(label, cp.field, cp.message)
        if len(self.problems) > n0:
            return None
        assert uid is not None  # a missing or non-string uid is a problem above
        return Requirement(
            uid=uid,
            title=t["title"],
            statement=t["statement"].strip(),
            rationale=t["rationale"].strip(),
            parents=tuple(parents),
            method=tuple(method),
            level=t["level"],
            status=t["status"],
            file=self.file,
            criterion=crit,
            checks=tuple(checks),
            envelope=envelope,
            plan=plan,
            fingerprint=fingerprint(t),
            raw=t,
            claim=claim,
        )

    def acceptance(self, uid, acc):
        if not isinstance(acc, dict):
            self.add(uid, "acceptance", "must be a table")
            return None, ()
        bad = False
        for k in sorted(set(acc) - _ACC):
            self.add(uid, f"acceptance.{k}", f"unknown field; allowed: {', '.join(sorted(_ACC))}")
            bad = True
        checks_only = set(acc) == {"checks"}  # judged by its checks alone: no trace criterion
        for k in () if checks_only else _ACC_REQUIRED:
            if k not in acc:
                self.add(uid, f"acceptance.{k}", "missing (required)")
                bad = True
        checks = acc.get("checks", [])
        if checks_only and not checks:
            self.add(
                uid,
                "acceptance.checks",
                f"is empty; allowed: a criterion (formula, params, signals, "
                f"horizon_min_s) or at least one check of {', '.join(KNOWN_CHECKS)}",
            )
            bad = True
        if not isinstance(checks, list) or not all(isinstance(c, str) for c in checks):
            self.add(uid, "acceptance.checks", f"must be a list of check names; allowed: {', '.join(KNOWN_CHECKS)}")
            checks, bad = [], True
        for c in checks:
            if c not in KNOWN_CHECKS:
                self.add(uid, "acceptance.checks", f"unknown check {c!r}; allowed: {', '.join(KNOWN_CHECKS)}")
                bad = True
        if bad or checks_only:
            return None, checks
        try:
            crit = compile_criterion(
                acc["formula"],
                acc["params"],
                acc["signals"],
                acc["horizon_min_s"],
                acc.get("sample_s"),
                acc.get("bound"),
                acc.get("tolerance"),
            )
        except CriterionError as exc:
            self.add(uid, f"acceptance.{exc.field}", str(exc))
            return None, checks
        return crit, checks

    def _range(self, uid, fld, v):
        if not (isinstance(v, list) and len(v) == 2 and all(_isnum(x) for x in v)):
            self.add(uid, fld, f"is {v!r}; allowed: [min, max] (two finite numbers)")
            return None
        lo, hi = float(v[0]), float(v[1])
        if lo > hi:
            self.add(uid, fld, f"has min {lo:g} > max {hi:g}")
            return None
        return lo, hi

    def envelope(self, uid, env) -> dict:
        out: dict[str, tuple[float, float]] = {}
        if not isinstance(env, dict):
            self.add(uid, "envelope", "must be a table of name = [min, max]")
            return out
        allowed = ", ".join(sorted(ENVELOPE_DIMS) + ["params"])
        for k, v in env.items():
            if k == "params":
                if not isinstance(v, dict):
                    self.add(uid, "envelope.params", "must be a table of controller parameter = [min, max]")
                    continue
                for pk, pv in v.items():
                    r = self._range(uid, f"envelope.params.{pk}", pv)
                    if r:
                        out[f"params.{pk}"] = r
                continue
            if k not in ENVELOPE_DIMS:
                self.add(uid, f"envelope.{k}", f"unknown dimension; allowed: {allowed}")
                continue
            r = self._range(uid, f"envelope.{k}", v)
            if r:
                out[k] = r
        for k, (lo, _hi) in out.items():
            if k in ("link_mass_pct", "link_inertia_pct", "armature_pct") and lo <= -100:
                self.add(uid, f"envelope.{k}", f"min {lo:g} gives a non-positive mass/inertia; allowed: > -100")
            nonneg = ("dist_frequency_Hz", "passive_damping", "failure_time_s", "dist_accel_radps2")
            if k in nonneg and lo < 0:
                self.add(uid, f"envelope.{k}", f"min {lo:g} is negative; allowed: >= 0")
        return out

    def _point(self, uid, fld, p, envelope, *, inside=True):
        if not isinstance(p, dict):
            self.add(uid, fld, "must be a table of envelope dimension = value")
            return None
        out = {}
        for k, v in p.items():
            key = k
            if k == "params" and isinstance(v, dict):
                for pk, pv in v.items():
                    if not _isnum(pv):
                        self.add(uid, f"{fld}.params.{pk}", f"must be a number, got {pv!r}")
                        return None
                    out[f"params.{pk}"] = float(pv)
                continue
            if key not in envelope:
                allowed = ", ".join(sorted(envelope)) or "no envelope dimensions defined"
                self.add(uid, f"{fld}.{k}", f"is not an envelope dimension; allowed: {allowed}")
                return None
            if not _isnum(v):
                self.add(uid, f"{fld}.{k}", f"must be a number, got {v!r}")
                return None
            out[key] = float(v)
        for k, v in out.items():
            if k in envelope and inside:
                lo, hi = envelope[k]
                if not lo <= v <= hi:
                    self.add(uid, f"{fld}.{k}", f"value {v:g} is outside the envelope [{lo:g}, {hi:g}]")
                    return None
        return out

    def _profile(self, uid, p, envelope) -> dict:
        """``[req.scenarios] profile``: per-joint vectors of positive numbers, one length."""
        out: dict = {}
        if not isinstance(p, dict):
            self.add(uid, "scenarios.profile", f"must be a table; allowed keys: {', '.join(PROFILE_KEYS)}")
            return out
        for k, v in sorted(p.items()):
            if k not in PROFILE_KEYS:
                self.add(uid, f"scenarios.profile.{k}", f"unknown field; allowed: {', '.join(PROFILE_KEYS)}")
            elif not isinstance(v, list) or not v or not all(_isnum(x) and x > 0 for x in v):
                self.add(uid, f"scenarios.profile.{k}", "must be a list of numbers > 0 (one per joint)")
            else:
                out[k] = tuple(float(x) for x in v)
        if len({len(v) for v in out.values()}) > 1:
            self.add(uid, "scenarios.profile", "its vectors must have one length (the arm's joints)")
        for dim in RATING_DIMS:
            if dim in envelope and "rating_Nm" not in out:
                self.add(uid, f"envelope.{dim}", "needs scenarios.profile.rating_Nm (the torque ratings it scales)")
        return out

    def scenarios(self, uid, s, envelope, crit, has_acc):
        if not isinstance(s, dict):
            self.add(uid, "scenarios", "must be a table")
            return None
        n0 = len(self.problems)
        if not has_acc:
            self.add(uid, "scenarios", "given without acceptance: nothing would be evaluated on the runs")
        for k in sorted(set(s) - _SCN):
            self.add(uid, f"scenarios.{k}", f"unknown field; allowed: {', '.join(sorted(_SCN))}")
        tasks = s.get("tasks", [])
        if not isinstance(tasks, list) or not all(isinstance(x, str) for x in tasks):
            self.add(uid, "scenarios.tasks", f"must be a list of task names; allowed: {', '.join(_TASK_BY_NAME)}")
            tasks = []
        for x in tasks:
            if x not in _TASK_BY_NAME:
                self.add(uid, "scenarios.tasks", f"unknown task {x!r}; allowed: {', '.join(_TASK_BY_NAME)}")
        ctrls = s.get("controllers", [])
        if not isinstance(ctrls, list) or not all(isinstance(x, str) for x in ctrls):
            self.add(uid, "scenarios.controllers", f"must be a list; allowed: {', '.join(CONTROLLERS)}")
            ctrls = []
        for x in ctrls:
            if x not in CONTROLLERS:
                self.add(uid, "scenarios.controllers", f"unknown controller {x!r}; allowed: {', '.join(CONTROLLERS)}")
        horizon = crit.horizon_min_s if crit else 0.0
        dur = s.get("duration_s", float(math.ceil(horizon)) if horizon else 30.0)
        if not _isnum(dur) or dur <= 0:
            self.add(uid, "scenarios.duration_s", f"must be a number > 0 (s), got {dur!r}")
            dur = 30.0
        elif crit and dur + 1e-9 < horizon:
            self.add(
                uid,
                "scenarios.duration_s",
                f"is {dur:g} s, shorter than acceptance.horizon_min_s = {horizon:g} s: every run would be INCONCLUSIVE",
            )
        params = s.get("params", {})
        if not isinstance(params, dict):
            self.add(uid, "scenarios.params", "must be a table of controller parameters")
            params = {}
        task_params = {}
        tp = s.get("task_params", {})
        if not isinstance(tp, dict):
            self.add(uid, "scenarios.task_params", "must be a table: task name = { parameter = value }")
            tp = {}
        for tname, tv in tp.items():
            if tname not in _TASK_BY_NAME:
                self.add(uid, f"scenarios.task_params.{tname}", f"unknown task; allowed: {', '.join(_TASK_BY_NAME)}")
            elif not isinstance(tv, dict):
                self.add(uid, f"scenarios.task_params.{tname}", "must be a table of controller parameters")
            else:
                task_params[_TASK_BY_NAME[tname]] = dict(tv)
        base = s.get("base", {})
        if not isinstance(base, dict):
            self.add(uid, "scenarios.base", "must be a table of scenario fields")
            base = {}
        for k in sorted(set(base) & _PLAN_OWNED):
            self.add(uid, f"scenarios.base.{k}", "is set by the plan itself (tasks, controllers, duration_s, params)")
        counts = {}
        for k, default in (("samples", 8), ("quick_samples", 1)):
            v = s.get(k, default)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                self.add(uid, f"scenarios.{k}", f"must be an integer >= 0, got {v!r}")
                v = default
            counts[k] = v
        nominal = {}
        for dim, (lo, hi) in envelope.items():
            nominal[dim] = 0.0 if lo <= 0.0 <= hi else lo
        if "nominal" in s:
            p = self._point(uid, "scenarios.nominal", s["nominal"], envelope)
            if p is not None:
                nominal.update(p)
        pinned = []
        pl = s.get("pinned", [])
        if not isinstance(pl, list):
            self.add(uid, "scenarios.pinned", "must be a list of envelope points")
            pl = []
        for i, p in enumerate(pl):
            q = self._point(uid, f"scenarios.pinned[{i}]", p, envelope)
            if q is not None:
                full = dict(nominal)
                full.update(q)
                pinned.append(full)
        reported = []
        rl = s.get("reported", [])
        if not isinstance(rl, list) or len(rl) > 1:
            self.add(uid, "scenarios.reported", "must be a list of at most one point (a run shown, not counted)")
            rl = []
        for i, p in enumerate(rl):
            where = f"scenarios.reported[{i}]"
            if not isinstance(p, dict):
                self.add(uid, where, "must be a table of envelope dimensions (and hardware_profile)")
                continue
            p = dict(p)
            prof = p.pop("hardware_profile", None)
            if prof is not None and prof not in PROFILE_NAMES:
                self.add(uid, f"{where}.hardware_profile", f"is {prof!r}; allowed: {', '.join(PROFILE_NAMES)}")
                continue
            q = self._point(uid, where, p, {k: (-math.inf, math.inf) for k in envelope}) if p else {}
            if q is not None:
                full = {k: v for k, v in nominal.items() if not (prof and k in HARDWARE_DIMS)}
                full.update(q)
                if prof:
                    full["hardware_profile"] = prof
                reported.append(full)
        variants = {}
        vt = s.get("variants", {})
        if not isinstance(vt, dict):
            self.add(uid, "scenarios.variants", "must be a table of name = {controller, params, runner}")
            vt = {}
        for name, v in vt.items():
            if not isinstance(v, dict):
                self.add(uid, f"scenarios.variants.{name}", "must be a table")
                continue
            for k in sorted(set(v) - _VARIANT):
                self.add(
                    uid, f"scenarios.variants.{name}.{k}", f"unknown field; allowed: {', '.join(sorted(_VARIANT))}"
                )
            if "controller" in v and v["controller"] not in CONTROLLERS:
                self.add(
                    uid,
                    f"scenarios.variants.{name}.controller",
                    f"unknown controller {v['controller']!r}; allowed: {', '.join(CONTROLLERS)}",
                )
            if "runner" in v and v["runner"] not in VARIANT_RUNNERS:
                self.add(
                    uid,
                    f"scenarios.variants.{name}.runner",
                    f"is {v['runner']!r}; allowed: {', '.join(VARIANT_RUNNERS)}",
                )
            if "params" in v and not isinstance(v["params"], dict):
                self.add(uid, f"scenarios.variants.{name}.params", "must be a table")
            variants[name] = dict(v)
        if crit is not None:
            used = {ref.variant for _, ref in crit.signals if ref.variant}
            for var, ref in crit.signals:
                if ref.variant and ref.variant not in variants:
                    self.add(
                        uid,
                        f"acceptance.signals.{var}",
                        f"names variant {ref.variant!r}, not defined in scenarios.variants "
                        f"({', '.join(sorted(variants)) or 'none'})",
                    )
            for name in sorted(set(variants) - used):
                self.add(uid, f"scenarios.variants.{name}", "is not used by any acceptance signal")
        profile = self._profile(uid, s.get("profile", {}), envelope)
        if len(self.problems) > n0:
            return None
        plan = ScenarioPlan(
            tasks=tuple(_TASK_BY_NAME[x] for x in tasks),
            controllers=tuple(ctrls),
            duration_s=float(dur),
            params=dict(params),
            task_params=task_params,
            base=dict(base),
            nominal=nominal,
            samples=counts["samples"],
            quick_samples=counts["quick_samples"],
            pinned=tuple(pinned),
            reported=tuple(reported),
            variants=variants,
            profile=profile,
        )
        # every combination must make a valid scenario (nominal point), and every variant too
        for task, ctrl in plan.pairs:
            for vname, v in [(None, None)] + sorted(variants.items()):
                try:
                    d = point_to_scenario_dict(plan, task, ctrl, nominal, name=f"{uid}-nominal", variant=v)
                    scenario_from_dict(d, where="scenario")
                except FreeswingInputError as exc:
                    fld = "scenarios.base" if vname is None else f"scenarios.variants.{vname}"
                    msg = str(exc).removeprefix("scenario: ")
                    self.add(uid, fld, f"gives an invalid scenario for {TASK_NAMES[task]}/{ctrl}: {msg}")
                    return None
        return plan


def _toml_error(file: str, text: str, exc: tomllib.TOMLDecodeError) -> Problem:
    m = re.search(r"line (\d+)", str(exc))
    uid, key = "(unknown)", "(file)"
    if m:
        line_no = int(m.group(1))
        lines = text.splitlines()
        for ln in lines[:line_no]:
            u = re.match(r'\s*uid\s*=\s*"([^"]*)"', ln)
            if u:
                uid = u.group(1)
            if re.match(r"\s*\[\[req\]\]", ln):
                uid = "(unknown)"
        if 0 < line_no <= len(lines):
            k = re.match(r"\s*([A-Za-z0-9_.\-\"]+)\s*=", lines[line_no - 1])
            if k:
                key = k.group(1).strip('"')
    return Problem(file, uid, key, f"not valid TOML: {exc}")


def _parse_text(text: str, file: str, checker: _Checker) -> list:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        checker.problems.append(_toml_error(file, text, exc))
        return []
    extra = sorted(set(doc) - {"req"})
    for k in extra:
        checker.add("(file)", k, "unknown top-level table; allowed: [[req]]")
    reqs = doc.get("req", [])
    if not isinstance(reqs, list):
        checker.add("(file)", "req", "must be an array of tables: write [[req]], not [req]")
        return []
    if not reqs:
        checker.add("(file)", "req", "no [[req]] entries in the file")
    out = []
    for i, t in enumerate(reqs):
        r = checker.requirement(t, i)
        if r is not None:
            out.append(r)
    return out


def _link(reqs: list, problems: list) -> dict:
    items: dict[str, Requirement] = {}
    for r in reqs:
        if r.uid in items:
            problems.append(Problem(r.file, r.uid, "uid", f"duplicate uid (also in {items[r.uid].file})"))
            continue
        items[r.uid] = r
    for r in items.values():
        for p in r.parents:
            if p not in items:
                problems.append(Problem(r.file, r.uid, "parents", f"unknown parent {p!r}"))
            elif p == r.uid:
                problems.append(Problem(r.file, r.uid, "parents", "a requirement cannot be its own parent"))
    # cycles
    state: dict = {}

    def visit(u, path):
        state[u] = 1
        for p in items[u].parents:
            if p in items:
                if state.get(p) == 1:
                    problems.append(Problem(items[u].file, u, "parents", f"cycle: {' -> '.join(path + [p])}"))
                elif p not in state:
                    visit(p, path + [p])
        state[u] = 2

    for u in items:
        if u not in state:
            visit(u, [u])
    if not problems:
        from .claim_groups import check_claim_groups

        problems += [Problem(*p) for p in check_claim_groups(RequirementSet(items))]
    return items


def parse_requirements(text: str, file: str = "<string>") -> RequirementSet:
    """Validate requirements from TOML text (tests, tools). Raises RequirementsError."""
    ch = _Checker(file)
    reqs = _parse_text(text, file, ch)
    problems = ch.problems
    items = _link(reqs, problems) if not problems else {}
    if problems:
        raise RequirementsError(problems)
    return RequirementSet(items, file)


def parse_tables(tables: list, file: str) -> RequirementSet:
    """Validate and link requirement tables given as dicts (a derived set, e.g. for another arm:
    :mod:`.arm_requirements`). Raises RequirementsError."""
    ch = _Checker(file)
    reqs = [r for i, t in enumerate(tables) if (r := ch.requirement(t, i)) is not None]
    problems = ch.problems
    items = _link(reqs, problems) if not problems else {}
    if problems:
        raise RequirementsError(problems)
    return RequirementSet(items, file)


def load_requirement_file(path) -> list:
    """Requirements of one file (not linked). Raises RequirementsError."""
    p = Path(path)
    ch = _Checker(_display(p))
    try:
        text = p.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RequirementsError([Problem(_display(p), "(unknown)", "(file)", f"cannot read: {exc}")]) from None
    reqs = _parse_text(text, _display(p), ch)
    if ch.problems:
        raise RequirementsError(ch.problems)
    return reqs


def load_requirements(directory=None) -> RequirementSet:
    """Load and validate every ``*.toml`` requirement file of a directory (sorted by name).

    Raises
    ------
    RequirementsError
        One line naming file, requirement uid and field of the first problem; ``.problems``
        lists them all.
    """
    d = Path(directory) if directory else DEFAULT_REQUIREMENTS_DIR
    if not d.is_dir():
        shown = str(directory) if directory else str(d)  # the path as the user gave it
        raise RequirementsError([Problem(shown, "(none)", "--requirements", "is not a directory")])
    files = sorted(d.glob("*.toml"))
    if not files:
        raise RequirementsError([Problem(_display(d), "(none)", "--requirements", "holds no *.toml requirement files")])
    problems, reqs = [], []
    for f in files:
        ch = _Checker(_display(f))
        try:
            text = f.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            problems.append(Problem(_display(f), "(unknown)", "(file)", f"cannot read: {exc}"))
            continue
        reqs += _parse_text(text, _display(f), ch)
        problems += ch.problems
    items = _link(reqs, problems)
    if problems:
        raise RequirementsError(problems)
    return RequirementSet(items, _display(d))
