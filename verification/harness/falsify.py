"""``freeswing falsify``: search a requirement's envelope for its worst case, then its disturbance margin.

::

    freeswing falsify REQ-ID [--budget N] [--seed S] [--requirements DIR] [--out DIR]
                             [--workers N] [--scheduler tcp://HOST:PORT] [--param NAME=VALUE ...]

Two phases, both counted in simulations against ``--budget`` (one simulation = one run of one
scenario; a requirement with variants costs ``1 + n_variants`` simulations per evaluation):

1. **Global search** for the minimum robustness over the requirement's envelope, normalised to
   the unit box (one coordinate per envelope dimension with max > min). The search is
   ``scipy.optimize.differential_evolution`` with a fixed seed, deferred updating and a
   vectorised objective, so each generation is one batch of independent runs handed to the
   campaign executor (serial, local pool or Dask) and the result does not depend on the executor
   or the worker count. The optimiser's box is the unit box widened by :data:`FACE_MARGIN` on
   each side, and coordinates outside [0, 1] are clipped onto the envelope's faces: worst cases
   often sit on faces and corners (largest disturbance, heaviest truth model), which a search
   strictly inside the box reaches with probability zero; points that clip to the same envelope
   point run once. The initial population is a seeded Latin hypercube whose first member is the
   requirement's nominal point. The objective at a point is the minimum robustness over the
   plan's (task, controller) pairs: the point is run under every pair. Every run goes through
   :func:`verification.harness.campaign.run_unit`, the same runner / monitor path as ``freeswing verify``.
2. **Critical disturbance scale.** With the worst case's task and controller fixed, the
   disturbance (amplitude and bias, on every joint) is scaled by a factor α (α = 1 is the worst
   case itself) and bisected to the scale α* where robustness crosses zero: if the worst case
   violates the requirement, α* lies in [0, 1] (how much smaller the disturbance would have to
   be); if it holds, α is doubled up to :data:`ALPHA_MAX` until it fails, then bisected
   (how much larger the disturbance may grow). The bracket [α_lo, α_hi] has robustness >= 0 at
   α_lo and < 0 (or an inconclusive run) at α_hi; α* is the linear interpolation of the
   robustness between the two. A worst case without any disturbance is scaled from the
   envelope's largest amplitude instead.

Output (``--out``, default ``out/falsify``, the directory ``freeswing verify`` looks for beside its
report): ``<uid>.json`` (evidence: budget, runs, worst robustness and point, the α bracket, every
run, a reproduce command, provenance and the requirement fingerprint), ``<uid>-worst.toml`` (the
worst scenario, replayable with ``freeswing replay UID FILE``) and, when a
finite bracket was found, ``<uid>-critical.toml`` (the scenario at α_hi). The evidence also gives
the worst point as a ``pinned`` line for the requirement file and as a hypothesis ``@example``.
The JSON holds nothing that depends on the executor (no wall times); ``generated_at`` is its
only timestamp.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import atomic
from ..errors import FreeswingInputError
from ..scenario import TASK_NAMES
from .alpha import ALPHA_MAX, ALPHA_RTOL, bracket_alpha, scale_disturbance
from .arm_options import add_arm_arguments, check_out_dir, check_seed_and_workers
from .campaign import Evaluation, Unit, run_unit, scenario_for, uid_key
from .executors import make_executor
from .monitors import INCONCLUSIVE
from .overrides import parse_param_options, with_params
from .requirements import I_EFF_KGM2, Requirement, load_requirements
from .runners import CosimRunner

__all__ = [
    "cli_main",
    "falsify",
    "plan_budget",
    "BudgetPlan",
    "FalsifyResult",
    "FalsifyRun",
    "scale_disturbance",
    "write_falsification",
    "add_arguments",
    "run_cli",
    "FALSIFY_SCHEMA",
    "MIN_POPULATION",
    "MIN_BISECTION",
    "ALPHA_MAX",
    "ALPHA_RTOL",
]

FALSIFY_SCHEMA = "freeswing-falsification/1"
#: smallest search population (differential_evolution needs at least 5 members)
MIN_POPULATION = 5
#: fewest bisection evaluations a budget must leave (α = 0 or 2, then three halvings)
MIN_BISECTION = 4
#: generations aimed at: the population is about a third of the search budget
_TARGET_GENERATIONS = 3
#: the population never exceeds this many members per search dimension
_POP_PER_DIM = 10
#: |energy| cap handed to the optimiser (robustness can be +-inf on empty windows)
_ENERGY_CAP = 1e9
#: the optimiser's box is the unit box widened by this much on each side; coordinates outside it
#: are clipped onto the envelope's faces, so faces and corners (where worst cases often sit) get
#: a positive probability instead of measure zero
FACE_MARGIN = 0.2
#: SeedSequence tags of the two random streams (Latin hypercube, DE)
_TAG_INIT, _TAG_DE = 0x4C48, 0xDE


# =============================================================================== budget
@dataclass(frozen=True)
class BudgetPlan:
    """How a simulation budget is spent.

    Attributes
    ----------
    budget : int
        Simulations allowed.
    runs_per_point : int
        Simulations per search point (pairs x (1 + variants)).
    runs_per_eval : int
        Simulations per bisection evaluation (1 + variants: one pair).
    dims : int
        Search dimensions (envelope dimensions with max > min).
    population, generations : int
        Differential-evolution population and generations after the initial one
        (search points = population x (generations + 1)).
    bisection : int
        Bisection evaluations allowed (whatever the search leaves).
    """

    budget: int
    runs_per_point: int
    runs_per_eval: int
    dims: int
    population: int
    generations: int
    bisection: int

    @property
    def search_points(self) -> int:
        return self.population * (self.generations + 1)

    @property
    def search_runs(self) -> int:
        return self.search_points * self.runs_per_point


def minimum_budget(req: Requirement) -> int:
    """The smallest budget :func:`plan_budget` accepts for ``req`` (simulations)."""
    per_point, per_eval, dims = _costs(req)
    pop = MIN_POPULATION if dims else 1
    return pop * per_point + MIN_BISECTION * per_eval


def _costs(req: Requirement) -> tuple:
    assert req.plan is not None  # _check_requirement ran
    nv = len(req.plan.variants)
    names, lo, hi = req.envelope_box()
    dims = sum(1 for a, b in zip(lo, hi) if b > a)
    return len(req.plan.pairs) * (1 + nv), 1 + nv, dims


def plan_budget(req: Requirement, budget: int) -> BudgetPlan:
    """Split ``budget`` simulations between the search and the bisection.

    The bisection gets a quarter of the budget (at least :data:`MIN_BISECTION` evaluations); the
    search population is about a third of the rest (so about three generations), between
    :data:`MIN_POPULATION` and 10 per dimension; what the generations leave over goes back to
    the bisection.

    Raises
    ------
    FreeswingInputError
        When the budget is below :func:`minimum_budget`.
    """
    per_point, per_eval, dims = _costs(req)
    need = minimum_budget(req)
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < need:
        pop = MIN_POPULATION if dims else 1
        raise FreeswingInputError(
            f"--budget {budget}: too small for {req.uid}; allowed: an integer >= {need} simulations "
            f"(a search population of {pop} point{'s' if pop > 1 else ''} x "
            f"{per_point} run{'s' if per_point > 1 else ''} "
            f"and {MIN_BISECTION} bisection runs x {per_eval})"
        )
    if dims == 0:
        pop, gens = 1, 0
    else:
        reserve = max(MIN_BISECTION * per_eval, budget // 4)
        points = max(MIN_POPULATION, (budget - reserve) // per_point)
        pop = int(min(max(MIN_POPULATION, points // _TARGET_GENERATIONS), _POP_PER_DIM * dims, points))
        pop = max(MIN_POPULATION, pop)
        gens = points // pop - 1
    bis = (budget - pop * (gens + 1) * per_point) // per_eval
    return BudgetPlan(budget, per_point, per_eval, dims, pop, gens, int(bis))


# =============================================================================== runs
@dataclass
class FalsifyRun:
    """One evaluation of the requirement on one scenario (what the evidence lists)."""

    phase: str  # "search" or "bisect"
    index: int  # evaluation order
    generation: int  # search generation (0 = initial population); -1 in the bisection
    point: dict
    task: int
    controller: str
    alpha: float | None  # disturbance scale (None in the search: the point's own disturbance)
    result: dict  # MonitorResult.to_dict()
    status: str
    runs: int  # simulations spent

    @property
    def robustness(self) -> float | None:
        r = self.result.get("robustness")
        if isinstance(r, str):
            return math.inf if r == "inf" else -math.inf
        return None if r is None else float(r)

    @property
    def verdict(self) -> str:
        return self.result.get("verdict", INCONCLUSIVE)

    @property
    def violated(self) -> bool:
        """Robustness < 0, or no robustness at all (a run that proves nothing counts as not holding)."""
        r = self.robustness
        return r is None or r < 0.0

    def to_dict(self) -> dict:
        return {
            "phase": self.phase,
            "index": self.index,
            "generation": self.generation,
            "point": self.point,
            "task": TASK_NAMES.get(self.task, self.task),
            "controller": self.controller,
            "alpha": self.alpha,
            "status": self.status,
            "runs": self.runs,
            **self.result,
        }


def _is_zero(v) -> bool:
    return not np.any(np.asarray(v, dtype=float) != 0.0)


class _Evaluator:
    """Runs batches of (point, task, controller, alpha) on the executor, counting simulations."""

    def __init__(self, req: Requirement, runners: dict, executor, seed: int, reference=None):
        self.req = req
        self.runners = runners
        self.executor = executor
        self.seed = int(seed)
        self.reference = reference
        self.runs: list = []
        self.sims = 0
        assert req.plan is not None  # _check_requirement ran
        self._per_eval = 1 + len(req.plan.variants)

    def scenarios(self, point: dict, task: int, ctrl: str, alpha, name: str):
        req = self.req
        assert req.plan is not None
        full = dict(req.plan.nominal, **point)
        sc = scenario_for(req, task, ctrl, full, name=name, seed=self.seed)
        variants = [
            (
                vn,
                scenario_for(req, task, ctrl, full, name=f"{name}-{vn}", seed=self.seed, variant=v),
                v.get("runner", "main"),
            )
            for vn, v in sorted(req.plan.variants.items())
        ]
        if alpha is not None:
            sc = scale_disturbance(sc, alpha, self.reference)
            variants = [(vn, scale_disturbance(vs, alpha, self.reference), rn) for vn, vs, rn in variants]
        return sc, tuple(variants)

    def run(self, jobs: list, phase: str, generation: int) -> list:
        """Evaluate ``jobs`` = [(point, task, controller, alpha)]; returns FalsifyRuns in job order."""
        units = []
        base = len(self.runs)
        for j, (point, task, ctrl, alpha) in enumerate(jobs):
            k = base + j
            tag = "" if alpha is None else f"-alpha{alpha:.6g}"
            name = f"{self.req.uid}-falsify{k}-task{task}-{ctrl}{tag}"
            sc, variants = self.scenarios(point, task, ctrl, alpha, name)
            ev = Evaluation(self.req.uid, "falsify", k, task, ctrl, tuple(sorted(point.items())), self.seed)
            units.append(Unit(f"falsify-{k:06d}", sc, variants, [ev]))
        results = [None] * len(units)
        crit = {self.req.uid: self.req.criterion}
        for i, res in self.executor.map_unordered(run_unit, units, self.runners, crit):
            if results[i] is not None:  # an executor that delivered twice: keep the first
                continue
            results[i] = res
        out: list[FalsifyRun] = []
        for j, ((point, task, ctrl, alpha), res) in enumerate(zip(jobs, results)):
            if res is None:
                raise RuntimeError(f"falsify: the executor lost evaluation {base + j}")
            r = FalsifyRun(
                phase,
                base + j,
                generation,
                dict(point),
                task,
                ctrl,
                alpha,
                dict(res["results"][0]),
                str(res["status"]),
                self._per_eval,
            )
            out.append(r)
        self.runs.extend(out)
        self.sims += self._per_eval * len(out)
        return out


# =============================================================================== search
class _BudgetExhausted(Exception):
    pass


def _box(req: Requirement):
    names, lo, hi = req.envelope_box()
    free = [i for i in range(len(names)) if hi[i] > lo[i]]
    return names, np.asarray(lo, float), np.asarray(hi, float), free


def _to_point(req, u) -> dict:
    names, lo, hi, free = _box(req)
    point = {n: float(lo[i]) for i, n in enumerate(names)}  # fixed dimensions (min == max)
    for k, i in enumerate(free):
        point[names[i]] = float(lo[i] + float(np.clip(u[k], 0.0, 1.0)) * (hi[i] - lo[i]))
    return point


def _initial_population(req, pop: int, seed: int) -> np.ndarray:
    """Seeded Latin hypercube in the widened box; member 0 is the nominal point."""
    names, lo, hi, free = _box(req)
    d = len(free)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, uid_key(req.uid), _TAG_INIT]))
    u = np.empty((pop, d))
    for j in range(d):
        u[:, j] = (rng.permutation(pop) + rng.random(pop)) / pop
    u = -FACE_MARGIN + (1.0 + 2.0 * FACE_MARGIN) * u
    assert req.plan is not None
    nominal = req.plan.nominal
    u[0] = [(nominal.get(names[i], lo[i]) - lo[i]) / (hi[i] - lo[i]) for i in free]
    return u


def _search(req: Requirement, plan: BudgetPlan, ev: _Evaluator, seed: int, progress=None) -> dict:
    """Differential evolution over the unit box; every evaluation is recorded in ``ev.runs``."""
    from scipy.optimize import differential_evolution

    assert req.plan is not None
    pairs = req.plan.pairs
    gen = [0]
    left = [plan.search_points]
    cache: dict = {}

    def energies(cols: np.ndarray) -> np.ndarray:
        """cols: (d, S) unit-box points -> (S,) minimum robustness over the pairs."""
        cols = np.atleast_2d(cols)
        S = cols.shape[1]
        if S > left[0]:
            raise _BudgetExhausted
        left[0] -= S
        points = [_to_point(req, cols[:, s]) for s in range(S)]
        keys = [tuple(sorted(p.items())) for p in points]
        new = []
        for _p, k in zip(points, keys):  # clipped coordinates repeat: each point runs once
            if k not in cache and k not in new:
                new.append(k)
        jobs = [(dict(k), t, c, None) for k in new for t, c in pairs]
        runs = ev.run(jobs, "search", gen[0])
        for n, k in enumerate(new):
            robs = [r.robustness for r in runs[n * len(pairs) : (n + 1) * len(pairs)]]
            finite = [x for x in robs if x is not None]
            e = min(finite) if finite else _ENERGY_CAP
            cache[k] = float(np.clip(e, -_ENERGY_CAP, _ENERGY_CAP))
        out = np.array([cache[k] for k in keys])
        if progress:
            best = min((r.robustness for r in ev.runs if r.robustness is not None), default=None)
            progress(f"generation {gen[0]}: {S} points, {ev.sims} runs, worst robustness so far {best!r}")
        gen[0] += 1
        return out

    info = {
        "method": "scipy.optimize.differential_evolution",
        "population": plan.population,
        "generations": plan.generations,
        "strategy": "best1bin",
        "mutation": [0.5, 1.0],
        "recombination": 0.7,
        "updating": "deferred",
        "init": "latin hypercube, member 0 nominal",
        "normalisation": "unit box: x = min + u (max - min) per envelope dimension",
    }
    names, lo, hi, free = _box(req)
    info["dimensions"] = [names[i] for i in free]
    if not free:
        energies(np.zeros((0, 1)))
        info["method"] = "nominal point only (the envelope has no free dimension)"
        return info
    init = _initial_population(req, plan.population, seed)
    if plan.generations == 0:
        energies(init.T)
        return info
    de_seed = int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, uid_key(req.uid), _TAG_DE]).generate_state(1)[0])
    try:
        import inspect

        seed_kw = "rng" if "rng" in inspect.signature(differential_evolution).parameters else "seed"  # scipy < 1.15
        differential_evolution(
            energies,
            [(-FACE_MARGIN, 1.0 + FACE_MARGIN)] * len(free),
            init=init,
            maxiter=plan.generations,
            strategy="best1bin",
            mutation=(0.5, 1.0),
            recombination=0.7,
            polish=False,
            tol=0.0,
            atol=0.0,
            updating="deferred",
            vectorized=True,
            **{seed_kw: de_seed},
        )
    except _BudgetExhausted:  # pragma: no cover - the plan never asks for more than it allows
        pass
    return info


# =============================================================================== bisection
def _reference(req: Requirement, worst: FalsifyRun, ev: _Evaluator):
    """(amplitude, bias) the scale α multiplies, and whether α = 1 is the worst case itself."""
    sc, _ = ev.scenarios(worst.point, worst.task, worst.controller, None, "ref")
    if not (_is_zero(sc.dist_amplitude) and _is_zero(sc.dist_bias)):
        return (sc.dist_amplitude, sc.dist_bias), True, "the worst case's disturbance (amplitude and bias)"
    assert req.plan is not None
    profile = req.plan.profile
    if "dist_amplitude_Nm" in req.envelope and req.envelope["dist_amplitude_Nm"][1] > 0:
        a = float(req.envelope["dist_amplitude_Nm"][1])
        return (
            (a, 0.0),
            False,
            (f"the worst case has no disturbance: scaled from the envelope's largest amplitude {a:g} N.m"),
        )
    if req.envelope.get("dist_rating_fraction", (0.0, 0.0))[1] > 0 and "rating_Nm" in profile:
        f = float(req.envelope["dist_rating_fraction"][1])
        amp = tuple(f * r for r in profile["rating_Nm"])
        return (amp, 0.0), False, f"the worst case has no disturbance: scaled from {f:g} x each joint's rating"
    if req.envelope.get("dist_accel_radps2", (0.0, 0.0))[1] > 0:
        a = float(req.envelope["dist_accel_radps2"][1])
        amp = tuple(a * i for i in profile.get("i_eff_kgm2", I_EFF_KGM2))  # the arm's I_eff (docs/arms.md)
        return (amp, 0.0), False, f"the worst case has no disturbance: scaled from a = {a:g} rad/s^2 x I_eff"
    return None, False, "no disturbance to scale (the worst case has none and the envelope allows none)"


def _bisect(req: Requirement, worst: FalsifyRun, ev: _Evaluator, evaluations: int, progress=None) -> dict:
    """Bracket the critical disturbance scale α* of the worst case (see the module docstring)."""
    ref, alpha1_is_worst, note = _reference(req, worst, ev)
    out = {
        "reference": None,
        "reference_note": note,
        "alpha_star": None,
        "alpha_lo": None,
        "alpha_hi": None,
        "robustness_lo": None,
        "robustness_hi": None,
        "evaluations": 0,
        "note": "",
    }
    if ref is None:
        out["note"] = note
        return out
    amp, bias = ref
    out["reference"] = {
        "amplitude_Nm": amp if np.ndim(amp) == 0 else list(amp),
        "bias_Nm": bias if np.ndim(bias) == 0 else list(bias),
    }
    ev.reference = ref

    def r(alpha: float) -> FalsifyRun:
        run = ev.run([(worst.point, worst.task, worst.controller, float(alpha))], "bisect", -1)[0]
        if progress:
            progress(f"alpha {alpha:.6g}: robustness {run.robustness!r}")
        return run

    b = bracket_alpha(
        r,
        violated=lambda run: run.violated,
        robustness=lambda run: run.robustness,
        budget=evaluations,
        at_one=worst if alpha1_is_worst else None,
    )
    known, lo, hi = b["runs"], b["lo"], b["hi"]
    out["evaluations"] = b["evaluations"]
    if b["outcome"] == "no-margin":
        out.update(
            alpha_star=0.0,
            alpha_lo=0.0,
            alpha_hi=0.0,
            robustness_hi=known[0.0].robustness,
            note="violated without any disturbance (alpha = 0): no disturbance margin",
        )
    elif hi is None:
        out.update(
            alpha_lo=lo,
            robustness_lo=known[lo].robustness,
            note=(
                f"no violation up to alpha = {lo:g}"
                if b["outcome"] == "top"
                else f"budget spent before a violation: holds up to alpha = {lo:g}"
            ),
        )
    else:
        out.update(
            alpha_star=b["alpha_star"],
            alpha_lo=lo,
            alpha_hi=hi,
            robustness_lo=known[lo].robustness,
            robustness_hi=known[hi].robustness,
            note="bracket converged" if b["outcome"] == "converged" else "bisection budget spent",
        )
    return out


# =============================================================================== result
@dataclass
class FalsifyResult:
    """A finished falsification (what :func:`write_falsification` records)."""

    req: Requirement
    seed: int
    plan: BudgetPlan
    search: dict
    runs: list
    sims: int
    worst: FalsifyRun | None
    alpha: dict
    worst_scenario: dict | None = None
    critical_scenario: dict | None = None
    wall_s: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def violation_found(self) -> bool:
        return self.worst is not None and self.worst.robustness is not None and self.worst.robustness < 0.0


def falsify(
    req: Requirement, runner, *, budget: int, seed: int = 0, executor=None, extra_runners=None, progress=None
) -> FalsifyResult:
    """Search ``req``'s envelope for its minimum robustness, then bisect the disturbance scale.

    Parameters
    ----------
    req : Requirement
        Must have an acceptance criterion and scenarios.
    runner : callable(Scenario) -> Trace
        The main runner (``CosimRunner`` in production; picklable for process pools).
    budget : int
        Simulations allowed (see :func:`plan_budget`).
    seed : int
        Seeds the initial population and the search; the same seed gives the same result whatever
        the executor.
    executor : verification.harness.campaign.Executor, optional
        Default: serial.
    progress : callable(str), optional

    Raises
    ------
    FreeswingInputError
        A requirement without criterion or scenarios, or a budget that is too small.
    """
    from .executors import SerialExecutor

    _check_requirement(req)
    plan = plan_budget(req, budget)
    t0 = time.perf_counter()
    runners = {"main": runner}
    runners.update(extra_runners or {})
    ev = _Evaluator(req, runners, executor or SerialExecutor(), seed)
    search = _search(req, plan, ev, seed, progress)
    scored = [r for r in ev.runs if r.robustness is not None]
    worst = min(scored, key=lambda r: (r.robustness, r.index)) if scored else None
    alpha = {
        "note": "no run of the search gave a robustness: nothing to scale",
        "alpha_star": None,
        "alpha_lo": None,
        "alpha_hi": None,
        "evaluations": 0,
    }
    if worst is not None:
        spare = (plan.budget - ev.sims) // plan.runs_per_eval
        alpha = _bisect(req, worst, ev, spare, progress)
    res = FalsifyResult(req, int(seed), plan, search, ev.runs, ev.sims, worst, alpha)
    if worst is not None:
        res.worst_scenario = _scenario_dict(ev, worst, None, f"{req.uid}-falsify-worst")
        if alpha.get("alpha_hi") is not None and alpha.get("reference") is not None:
            res.critical_scenario = _scenario_dict(ev, worst, alpha["alpha_hi"], f"{req.uid}-falsify-critical")
    res.wall_s = time.perf_counter() - t0
    return res


def _scenario_dict(ev: _Evaluator, run: FalsifyRun, alpha, name: str) -> dict:
    sc, _ = ev.scenarios(run.point, run.task, run.controller, alpha, name)
    return sc.to_dict()


def _check_requirement(req: Requirement) -> None:
    if req.criterion is None:
        raise FreeswingInputError(
            f"{req.file}: requirement {req.uid}: field 'acceptance': none; allowed: "
            "a requirement with its own acceptance criterion (parents are verified "
            "through their children)"
        )
    if req.plan is None or not req.plan.pairs:
        raise FreeswingInputError(
            f"{req.file}: requirement {req.uid}: field 'scenarios': no tasks and controllers "
            "to run; allowed: a requirement with [req.scenarios] tasks and controllers"
        )


# =============================================================================== evidence
def _json_num(x):
    if x is None:
        return None
    x = float(x)
    if math.isfinite(x):
        return x
    return "inf" if x > 0 else "-inf"


def _pin(req: Requirement, run: FalsifyRun, seed: int) -> dict:
    """The worst case as a ``pinned`` entry of the requirement file and as a hypothesis ``@example``
    in the form of ``tests/test_property_requirements.py`` (``point=``, ``pair=``, uid in a comment)."""
    from .evidence import toml_dumps

    point = dict(sorted(run.point.items()))
    plain = {k: v for k, v in point.items() if not k.startswith("params.")}
    params = {k[len("params.") :]: v for k, v in point.items() if k.startswith("params.")}
    table = dict(plain, **({"params": params} if params else {}))
    line = toml_dumps({"pinned": [table]}).strip()
    rob = run.robustness
    assert req.criterion is not None
    example = (
        f"@example(point={point!r}, pair=({run.task}, {run.controller!r}))  # {req.uid}: worst case of "
        f"freeswing falsify (seed {seed}), robustness {rob:.6g} {req.criterion.unit}"
    )
    return {"point": point, "pair": [run.task, run.controller], "toml": line, "example": example}


def evidence(
    res: FalsifyResult, *, out_dir, requirements_dir=None, fmu_dir=None, runner_name="cosim", generated_at=None
) -> dict:
    """The JSON evidence record of a falsification."""
    from .evidence import provenance

    req = res.req
    crit = req.criterion
    assert crit is not None and req.plan is not None  # _check_requirement ran
    out_dir = Path(out_dir)
    worst_file = f"{req.uid}-worst.toml"
    crit_file = f"{req.uid}-critical.toml" if res.critical_scenario else None
    rq = f" --requirements {shlex.quote(str(requirements_dir))}" if requirements_dir else ""
    over = dict(res.extra.get("params_override") or {})
    pq = "".join(f" --param {k}={v!r}" for k, v in sorted(over.items()))
    cmd = res.extra.get("command") or {}
    reproduce = {
        "falsify": f"freeswing falsify {cmd.get('uid', req.uid)}{cmd.get('args', '')} --budget {res.plan.budget} "
        f"--seed {res.seed}{rq}{pq} --out {shlex.quote(str(out_dir))}",
        "replay_worst": _rerun_line(res, out_dir / worst_file, rq) if res.worst else None,
        "replay_critical": _rerun_line(res, out_dir / crit_file, rq) if crit_file else None,
    }
    prov = provenance(fmu_dir, res.seed, False, runner_name)
    prov["mode"] = "falsify"
    prov["requirement_fingerprint"] = req.fingerprint
    w = res.worst
    a = dict(res.alpha)
    for k in ("alpha_star", "alpha_lo", "alpha_hi", "robustness_lo", "robustness_hi"):
        if k in a:
            a[k] = _json_num(a[k])
    n_search = sum(1 for r in res.runs if r.phase == "search")
    return {
        "schema": FALSIFY_SCHEMA,
        "uid": req.uid,
        "title": req.title,
        "file": req.file,
        "fingerprint": req.fingerprint,
        "seed": res.seed,
        "budget": res.plan.budget,
        "runs": res.sims,
        "params_override": over,
        "evaluations": len(res.runs),
        "search_evaluations": n_search,
        "bisection_evaluations": len(res.runs) - n_search,
        "plan": {
            "runs_per_point": res.plan.runs_per_point,
            "runs_per_evaluation": res.plan.runs_per_eval,
            "population": res.plan.population,
            "generations": res.plan.generations,
            "bisection_allowed": res.plan.bisection,
            "pairs": [[TASK_NAMES[t], c] for t, c in req.plan.pairs],
            "variants": sorted(req.plan.variants),
        },
        "search": res.search,
        "envelope": {k: list(v) for k, v in sorted(req.envelope.items())},
        "criterion": {"formula": crit.formula, "unit": crit.unit, "bound": crit.bound},
        "unit": crit.unit,
        "worst_robustness": _json_num(w.robustness) if w else None,
        "worst_verdict": w.verdict if w else None,
        "violation_found": res.violation_found,
        "worst": (
            {
                "point": w.point,
                "task": TASK_NAMES.get(w.task, w.task),
                "controller": w.controller,
                "robustness": _json_num(w.robustness),
                "verdict": w.verdict,
                "index": w.index,
                "generation": w.generation,
                "result": w.result,
                "scenario": res.worst_scenario,
                "scenario_file": worst_file,
            }
            if w
            else None
        ),
        "alpha_star": a.get("alpha_star"),
        "alpha_lo": a.get("alpha_lo"),
        "alpha_hi": a.get("alpha_hi"),
        "alpha": dict(a, critical_scenario_file=crit_file),
        "pin": (res.extra.get("pin") or _pin(req, w, res.seed)) if w else None,
        "reproduce": reproduce,
        **({"arm": res.extra["arm"]} if res.extra.get("arm") else {}),
        "log": [r.to_dict() for r in res.runs],
        "provenance": prov,
        "generated_at": generated_at or _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def _rerun_line(res: FalsifyResult, path: Path, rq: str) -> str:
    """The command that re-runs one written scenario: ``freeswing replay`` (its verdict) on the
    SSRMS; ``res.extra["rerun"]`` (a format string with ``{file}``) on another arm."""
    fmt = res.extra.get("rerun")
    if fmt:
        return fmt.format(file=shlex.quote(str(path)))
    return f"freeswing replay {res.req.uid} {shlex.quote(str(path))}{rq}"


def write_falsification(
    res: FalsifyResult, out_dir, *, requirements_dir=None, fmu_dir=None, runner_name="cosim"
) -> Path:
    """Write ``<uid>.json`` (and the worst / critical scenario TOMLs) into ``out_dir``; returns the JSON path."""
    from .evidence import toml_dumps

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec = evidence(res, out_dir=out, requirements_dir=requirements_dir, fmu_dir=fmu_dir, runner_name=runner_name)
    uid = res.req.uid
    rq = f" --requirements {requirements_dir}" if requirements_dir else ""
    if res.worst_scenario:
        w = res.worst
        assert w is not None and res.req.criterion is not None  # a worst scenario comes with its run
        head = (
            f"{uid}: worst case of `freeswing falsify` (seed {res.seed}, budget {res.plan.budget}): "
            f"robustness {w.robustness!r} {res.req.criterion.unit}, {w.verdict}\n"
            f"replay: {_rerun_line(res, out / f'{uid}-worst.toml', rq)}"
        )
        atomic.write_text(out / f"{uid}-worst.toml", toml_dumps(res.worst_scenario, header=head))
    if res.critical_scenario:
        a = res.alpha
        head = (
            f"{uid}: the worst case with its disturbance scaled by alpha_hi = {a['alpha_hi']!r} "
            f"(alpha* in [{a['alpha_lo']!r}, {a['alpha_hi']!r}]), robustness {a.get('robustness_hi')!r}\n"
            f"replay: {_rerun_line(res, out / f'{uid}-critical.toml', rq)}"
        )
        atomic.write_text(out / f"{uid}-critical.toml", toml_dumps(res.critical_scenario, header=head))
    path = out / f"{uid}.json"
    atomic.write_text(path, json.dumps(rec, indent=1, sort_keys=False, allow_nan=False) + "\n")
    return path


# =============================================================================== CLI
def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The falsify options (the same as ``verification.cli`` declares)."""
    p.add_argument("req_id", metavar="REQ-ID", help="requirement uid, e.g. CTL-CONV-001")
    p.add_argument("--budget", type=int, default=40, help="simulation budget (default: 40)")
    p.add_argument("--seed", type=int, default=0, help="search seed (default: 0)")
    p.add_argument("--requirements", default=None, help="requirements directory (default: the project's requirements/)")
    p.add_argument(
        "--out", default=None, help="evidence directory (default: out/falsify; out/falsify/ARM for another arm)"
    )
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT (extra 'cluster')")
    p.add_argument(
        "--param",
        action="append",
        default=None,
        metavar="NAME=VALUE",
        help="controller parameter set on every run, e.g. observer_gain=0 (repeatable)",
    )
    add_arm_arguments(p, "falsify on")
    p.add_argument(
        "--failed",
        default=None,
        metavar="J,J",
        help="--model/--fmu-dir: the failed joints of task 1, by number or name (default: the arm's n-3, n-1)",
    )
    return p


def _options(args):
    if args is None or isinstance(args, (list, tuple)):
        return add_arguments(argparse.ArgumentParser(prog="freeswing falsify")).parse_args(list(args or []))
    return args


def _fmt(x) -> str:
    return "—" if x is None else f"{float(x):.6g}"


def cli_main(args=None, *, runner=None, extra_runners=None, executor=None) -> int:
    """``freeswing falsify REQ-ID``; returns 0 when it ran (whatever it found).

    Parameters
    ----------
    args : argparse.Namespace or list of str
    runner : callable(Scenario) -> Trace, optional
        Replace the FMU co-simulation (tests); then no FMU is built.
    executor : Executor, optional
        Replace the one ``--workers`` / ``--scheduler`` select (tests).

    Raises
    ------
    FreeswingInputError
        Unknown REQ-ID, a budget that is too small, bad options: exit code 2 at the CLI.
    """
    o = _options(args)
    if getattr(o, "model", None) or getattr(o, "fmu_dir", None):
        raise FreeswingInputError(
            "--model/--fmu-dir: run through `freeswing falsify` (verification.harness.arm_falsify.arm_falsify_main)"
        )
    for flag, attr in (("--failed", "failed"), ("--end-effector", "end_effector")):
        if getattr(o, attr, None):
            raise FreeswingInputError(f"{flag}: only with --model ARM or --fmu-dir DIR (another arm)")
    uid = o.req_id
    seed = check_seed_and_workers(o)
    workers = getattr(o, "workers", None)
    out = Path(getattr(o, "out", None) or "out/falsify")
    check_out_dir(out)
    req_dir = getattr(o, "requirements", None)
    reqs = load_requirements(req_dir)
    if uid not in reqs:
        ok = [r.uid for r in reqs if r.criterion is not None and r.plan is not None and r.plan.pairs]
        raise FreeswingInputError(f"REQ-ID {uid}: unknown requirement; allowed: {', '.join(ok)}")
    override = parse_param_options(getattr(o, "param", None))
    req = with_params(reqs[uid], override)
    _check_requirement(req)
    budget = getattr(o, "budget", 40)
    plan = plan_budget(req, budget)  # before any FMU is built: bad input fails fast
    fmu_dir, runner_name = None, "custom"
    if runner is None:
        from ..fmu.build import build_fmus

        fmu_dir = build_fmus(progress=sys.stderr.isatty()).directory
        runner, runner_name = CosimRunner(fmu_dir), "cosim"
    return run_cli(
        req,
        plan,
        runner,
        seed=seed,
        out=out,
        workers=workers,
        scheduler=getattr(o, "scheduler", None),
        requirements_dir=req_dir,
        fmu_dir=fmu_dir,
        runner_name=runner_name,
        extra={"params_override": override},
        extra_runners=extra_runners,
        executor=executor,
    )


def run_cli(
    req: Requirement,
    plan: BudgetPlan,
    runner,
    *,
    seed: int,
    out: Path,
    workers=None,
    scheduler=None,
    requirements_dir=None,
    fmu_dir=None,
    runner_name="cosim",
    extra=None,
    extra_runners=None,
    executor=None,
    label: str = "",
    pin=None,
) -> int:
    """Run a checked falsification, write its evidence and print the summary (the SSRMS's
    ``cli_main`` and another arm's, :mod:`.arm_falsify`).

    Parameters
    ----------
    req : Requirement
        Checked (criterion, scenarios); ``plan`` its :func:`plan_budget`.
    extra : dict, optional
        Recorded in the evidence (``params_override``; ``command``: {uid, args} of the reproduce
        line; ``rerun``: the format of the re-run line; ``arm``: the arm and its failure set).
    label : str
        Printed after the uid (the arm and the failure set).
    pin : callable(FalsifyRun) -> dict, optional
        The evidence's ``pin`` of the worst case (default: :func:`_pin`).
    """
    uid = req.uid
    head = f"freeswing falsify {uid}{label}"

    def progress(msg):
        print(f"{head}: {msg}", file=sys.stderr, flush=True)

    print(
        f"{head}: budget {plan.budget} runs: search {plan.population} x {plan.generations + 1} "
        f"points x {plan.runs_per_point} runs, bisection up to {plan.bisection} x {plan.runs_per_eval}",
        file=sys.stderr,
        flush=True,
    )
    budget = plan.budget
    if executor is not None:
        res = falsify(
            req, runner, budget=budget, seed=seed, executor=executor, extra_runners=extra_runners, progress=progress
        )
    else:
        with make_executor(workers, scheduler) as ex:
            res = falsify(
                req, runner, budget=budget, seed=seed, executor=ex, extra_runners=extra_runners, progress=progress
            )
    res.extra.update(extra or {})
    if pin is not None and res.worst is not None:
        res.extra["pin"] = pin(res.worst)
    path = write_falsification(res, out, requirements_dir=requirements_dir, fmu_dir=fmu_dir, runner_name=runner_name)
    a = res.alpha
    w = res.worst
    assert req.criterion is not None  # _check_requirement ran
    unit = req.criterion.unit
    print(f"{uid}{label}: {res.sims} runs of budget {plan.budget} in {res.wall_s:.1f} s")
    if w is not None:
        print(
            f"  worst robustness {_fmt(w.robustness)} {unit} ({w.verdict}) at "
            f"{TASK_NAMES.get(w.task, w.task)}/{w.controller} "
            + ", ".join(f"{k}={v:.6g}" for k, v in sorted(w.point.items()))
        )
    print(
        f"  alpha* {_fmt(a.get('alpha_star'))} in [{_fmt(a.get('alpha_lo'))}, {_fmt(a.get('alpha_hi'))}]"
        + (f" ({a['note']})" if a.get("note") else "")
    )
    print(f"  evidence: {path}")
    return 0


def main(argv=None) -> int:
    """``python -m verification.harness.falsify REQ-ID [options]``."""
    try:
        return cli_main(list(sys.argv[1:] if argv is None else argv))
    except FreeswingInputError as exc:
        print(f"freeswing falsify: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
