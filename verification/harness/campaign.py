"""Campaigns: which runs verify each requirement, running them, and the verdicts.

Per requirement and per (task, controller) pair of its plan, a campaign runs

- the **nominal** scenario (the plan's nominal envelope point),
- the **pinned** counterexamples (envelope points kept in the requirement file; ``--quick``: the
  first one), and
- an i.i.d. uniform **sample** of the envelope box: point j of requirement ``uid`` is drawn from
  ``numpy.random.SeedSequence([seed, uid_key(uid), j])``, so it depends on nothing but
  (seed, uid, j): not on the executor, the number of workers, the order runs finish in, or the
  other requirements. ``--quick`` takes the first ``quick_samples`` points of the same sequence.

Identical scenarios (e.g. the nominal task-1 run shared by several requirements) run once. A
*unit* of work is one scenario with its variants; the worker runs it and evaluates every
criterion that uses it, so only small results travel back (plus a decimated copy of the signals
for plots).

Runs go through a runner (:mod:`.runners`) on a pluggable executor (:mod:`.executors`, and
:mod:`.dask_executor` for a cluster). Results are gathered by unit key and sorted, so the outcome is
identical whatever the executor and the worker count.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

from ..errors import FreeswingInputError, InternalError
from ..scenario import TASK_NAMES, Scenario, scenario_from_dict
from ..trace import Trace
from .checks import run_check
from .executors import Executor, SerialExecutor
from .monitors import FAIL, INCONCLUSIVE, NOT_RUN, PASS, MonitorResult, evaluate
from .requirements import Requirement, RequirementSet, point_to_scenario_dict
from .runners import InprocessRunner

__all__ = [
    "Unit",
    "RunRecord",
    "Outcome",
    "Campaign",
    "Evaluation",
    "plan_campaign",
    "run_campaign",
    "run_unit",
    "sample_points",
    "uid_key",
    "scenario_for",
    "evaluate_point",
    "violation_upper_bound",
    "aggregate",
    "run_failure_types",
]


# =============================================================================== sampling
def uid_key(uid: str) -> int:
    """A stable 32-bit integer of a uid (sha256; Python's hash() is salted per process)."""
    return int.from_bytes(hashlib.sha256(uid.encode()).digest()[:4], "big")


def sample_points(req: Requirement, seed: int, count: int) -> list:
    """The first ``count`` i.i.d. uniform points of the requirement's envelope.

    Returns
    -------
    list of (point dict, run seed int)
        Point j depends only on (seed, uid, j).
    """
    names, lo, hi = req.envelope_box()
    out = []
    for j in range(count):
        ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, uid_key(req.uid), j])
        rng = np.random.default_rng(ss)
        u = rng.random(len(names))
        point = {n: float(a + (b - a) * x) for n, a, b, x in zip(names, lo, hi, u)}
        point = dict(req.plan.nominal, **point) if req.plan else point
        out.append((point, int(ss.generate_state(1)[0])))
    return out


def scenario_for(
    req: Requirement, task: int, controller: str, point: dict, *, name="scenario", seed=0, variant=None
) -> Scenario:
    """The validated Scenario of one envelope point (also the objective's input in falsification)."""
    assert req.plan is not None  # only requirements with scenarios are run
    d = point_to_scenario_dict(req.plan, task, controller, point, name=name, seed=seed, variant=variant)
    return scenario_from_dict(d, where=f"{req.file}: {req.uid}")


# =============================================================================== plan
@dataclass(frozen=True)
class Evaluation:
    """One requirement evaluation on one unit."""

    uid: str
    kind: str  # "nominal", "pinned", "sample"
    index: int
    task: int
    controller: str
    point: tuple  # sorted (dim, value) pairs
    seed: int


@dataclass
class Unit:
    """One scenario (with its variants) and the evaluations that use its runs."""

    key: str
    scenario: Scenario
    variants: tuple  # ((name, Scenario, runner name), ...)
    evaluations: list = field(default_factory=list)


def _unit_key(sc: Scenario, variants) -> str:
    d = sc.to_dict()
    d.pop("name", None)
    d.pop("seed", None)
    vd = []
    for name, vs, runner in variants:
        x = vs.to_dict()
        x.pop("name", None)
        x.pop("seed", None)
        vd.append([name, runner, x])
    text = json.dumps([d, vd], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def plan_campaign(reqs: RequirementSet, *, seed: int = 0, quick: bool = False, only=None) -> list:
    """The units of a campaign, sorted by key (deterministic).

    Parameters
    ----------
    reqs : RequirementSet
    seed : int
    quick : bool
        Use ``quick_samples`` draws instead of ``samples``.
    only : iterable of str, optional
        Restrict to these uids.
    """
    units: dict = {}
    for req in reqs:
        if only and req.uid not in only:
            continue
        if req.criterion is None or req.plan is None or not req.plan.pairs:
            continue
        plan = req.plan
        count = plan.quick_samples if quick else plan.samples
        points = [("nominal", 0, plan.nominal, int(seed))]
        pinned = plan.pinned[:1] if quick else plan.pinned  # --quick: the first pinned point only
        points += [("pinned", i, p, int(seed)) for i, p in enumerate(pinned)]
        points += [("reported", i, p, int(seed)) for i, p in enumerate(plan.reported)]
        points += [("sample", j, p, s) for j, (p, s) in enumerate(sample_points(req, seed, count))]
        for kind, idx, point, run_seed in points:
            for task, ctrl in plan.pairs:
                name = f"{req.uid}-{kind}{idx}-task{task}-{ctrl}"
                sc = scenario_for(req, task, ctrl, point, name=name, seed=run_seed)
                variants = tuple(
                    (
                        vn,
                        scenario_for(req, task, ctrl, point, name=f"{name}-{vn}", seed=run_seed, variant=v),
                        v.get("runner", "main"),
                    )
                    for vn, v in sorted(plan.variants.items())
                )
                key = _unit_key(sc, variants)
                u = units.setdefault(key, Unit(key, sc, variants))
                u.evaluations.append(Evaluation(req.uid, kind, idx, task, ctrl, tuple(sorted(point.items())), run_seed))
    return [units[k] for k in sorted(units)]


# =============================================================================== worker
_PLOT_POINTS = 1500


def _minmax(x: np.ndarray, step: int) -> np.ndarray:
    """Min-max decimation along axis 0: per bucket of ``step`` rows, its min then its max
    (keeps the envelope of fast content instead of aliasing it)."""
    n = (len(x) // step) * step
    if step <= 1 or n == 0:
        return x
    b = x[:n].reshape(n // step, step, *x.shape[1:])
    out = np.empty((2 * b.shape[0],) + x.shape[1:])
    out[0::2] = b.min(axis=1)
    out[1::2] = b.max(axis=1)
    return out


def _plot_data(tr: Trace) -> dict:
    """A decimated copy of the signals the report plots (degrees at this edge)."""
    n = len(tr.t)
    step = max(1, int(math.ceil(2 * n / _PLOT_POINTS)))
    t = np.asarray(tr.t, dtype=float)
    if step > 1:
        m = (n // step) * step
        tb = t[:m].reshape(-1, step)
        tt = np.empty(2 * tb.shape[0])
        tt[0::2] = tb[:, 0]
        tt[1::2] = tb[:, step // 2]
    else:
        tt = t
    out = {"t": tt.tolist()}
    pidx = tr.passive_index
    sig = tr.signals

    def dec(x):
        return _minmax(np.asarray(x, dtype=float), step).tolist()

    mask = None
    if "q" in sig:
        out["passive_q_deg"] = dec(np.degrees(sig["q"][:, pidx]))
        out["passive_joints"] = [int(i) + 1 for i in pidx]
        out["target_deg"] = np.degrees(np.asarray(tr.meta.get("target", []), dtype=float)).tolist()
    if "s" in sig:
        out["s"] = dec(sig["s"])
    if "tau" in sig:
        mask = np.ones(sig["tau"].shape[1], dtype=bool)
        mask[pidx] = False
        out["tau_active"] = dec(sig["tau"][:, mask])
        out["active_joints"] = [int(i) + 1 for i in np.flatnonzero(mask)]
    if "base_att_err" in sig:
        out["base_att_err_deg"] = dec(np.degrees(sig["base_att_err"]))
    return out


def run_failure_types() -> tuple:
    """The exceptions by which a simulated run fails (evidence about the system, never a bug of the
    harness): an FMI call that failed (:mod:`verification.cosim.fmi`), the models' own errors
    (``PlantError``, ``ControllerError``), MuJoCo's fatal error and a floating-point error of the
    solver. Only the classes of modules already loaded are named (a run that raised one of them
    loaded its module)."""
    import sys

    found = [FloatingPointError]
    for mod, names in (
        ("verification.cosim.fmi", ("CosimError", "FmiStatusError")),
        ("plant", ("PlantError",)),
        ("controller_fmu", ("ControllerError",)),
        ("mujoco", ("FatalError",)),
    ):
        m = sys.modules.get(mod)
        found += [getattr(m, n) for n in names if m is not None and isinstance(getattr(m, n, None), type)]
    return tuple(found)


def _resolve_runner(runners, name):
    if name in ("main", None):
        return runners["main"]
    if name in runners:
        return runners[name]
    if name == "inprocess":
        return InprocessRunner()
    return runners["main"]


def run_unit(unit: Unit, runners: dict, criteria: dict) -> dict:
    """Run one unit and evaluate its criteria (executes in a worker process).

    Parameters
    ----------
    unit : Unit
    runners : dict
        ``"main"`` -> callable(Scenario) -> Trace; optionally ``"inprocess"``, ``"cosim"``.
    criteria : dict of uid -> Criterion

    Returns
    -------
    dict
        ``key``, ``status``, ``wall_s``, ``results`` (per evaluation: MonitorResult dict),
        ``plot`` (decimated signals of the main run).
    """
    t0 = time.perf_counter()
    traces: dict[str | None, Trace] = {}
    status, error = "ok", ""
    try:
        traces[None] = _resolve_runner(runners, "main")(unit.scenario)
        for vname, vsc, rname in unit.variants:
            traces[vname] = _resolve_runner(runners, rname)(vsc)
    except FreeswingInputError as exc:
        status, error = "input-error", str(exc)
    except Exception as exc:
        if not isinstance(exc, run_failure_types()):
            raise InternalError(
                f"the run of unit {unit.key} ({unit.scenario.name}) raised {type(exc).__name__}: {exc}"
            ) from exc
        # the simulated system failed (an FMI call, the models, the solver): evidence, INCONCLUSIVE
        status = "crashed"
        error = f"{type(exc).__name__}: {exc}\n" + "".join(traceback.format_exc(limit=6))
    results = []
    for ev in unit.evaluations:
        crit = criteria[ev.uid]
        if status != "ok":
            mr = MonitorResult(
                INCONCLUSIVE,
                unit=crit.unit,
                bound=crit.bound,
                reason=f"run {status}: {error.splitlines()[0] if error else ''}",
            )
        else:
            try:
                mr = evaluate(crit, traces)
            except Exception as exc:
                raise InternalError(
                    f"the monitor of {ev.uid} on unit {unit.key} ({unit.scenario.name}) raised "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
        results.append(mr.to_dict())
    plot = _plot_data(traces[None]) if None in traces else {}
    if plot:
        plot["variants"] = {}
        for vname, _, _ in unit.variants:
            if vname in traces:
                vd = _plot_data(traces[vname])
                plot["variants"][vname] = {k: vd[k] for k in ("t", "passive_q_deg") if k in vd}
    if None in traces:
        status = str(traces[None].meta.get("status", "ok")) if status == "ok" else status
    return {
        "key": unit.key,
        "status": status,
        "error": error,
        "wall_s": time.perf_counter() - t0,
        "results": results,
        "plot": plot,
        "sim_s": float(traces[None].duration()) if None in traces else 0.0,
    }


# =============================================================================== outcomes
@dataclass
class RunRecord:
    """One requirement evaluation on one run (what the evidence lists)."""

    uid: str
    kind: str
    index: int
    task: int
    controller: str
    point: dict
    seed: int
    scenario: dict
    result: dict
    unit_key: str
    status: str

    @property
    def verdict(self) -> str:
        return self.result["verdict"]

    @property
    def robustness(self):
        r = self.result.get("robustness")
        if isinstance(r, str):
            return math.inf if r == "inf" else -math.inf
        return r

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "index": self.index,
            "task": TASK_NAMES.get(self.task, self.task),
            "controller": self.controller,
            "point": self.point,
            "seed": self.seed,
            "scenario": self.scenario,
            "unit": self.unit_key,
            "status": self.status,
            **self.result,
        }


@dataclass
class Outcome:
    """The verdict of one requirement and what it rests on."""

    uid: str
    verdict: str
    reason: str = ""
    own_verdict: str = NOT_RUN
    runs: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    worst: RunRecord | None = None
    worst_plot: dict | None = None
    marked_by: list = field(default_factory=list)

    @property
    def counts(self) -> dict:
        """Verdict -> number of counted runs (a "reported" run is shown, not counted)."""
        c = {PASS: 0, FAIL: 0, INCONCLUSIVE: 0}
        for r in self.runs:
            if r.kind != "reported":
                c[r.verdict] = c.get(r.verdict, 0) + 1
        return c

    @property
    def counterexamples(self) -> list:
        return sorted(
            (r for r in self.runs if r.verdict == FAIL and r.kind != "reported"),
            key=lambda r: (r.robustness, r.kind, r.index, r.task),
        )


@dataclass
class Campaign:
    """A finished campaign: outcomes by uid (requirement order), plus bookkeeping."""

    outcomes: dict
    seed: int
    quick: bool
    n_units: int
    sim_seconds: float
    wall_seconds: float
    unit_walls: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)


def violation_upper_bound(n: int, failures: int, confidence: float = 0.95) -> float | None:
    """One-sided Clopper-Pearson upper bound on the violation probability (0 of n: ~3/n)."""
    if n <= 0:
        return None
    if failures >= n:
        return 1.0
    from scipy.stats import beta

    return float(beta.ppf(confidence, failures + 1, n - failures))


#: the order of run kinds in a requirement's evidence
_KIND_ORDER = {"nominal": 0, "pinned": 1, "sample": 2, "reported": 3}


def _own_verdict(runs: list, checks: list) -> tuple:
    # a "reported" run is shown in the report and not counted (ScenarioPlan.reported)
    vs = [r.verdict for r in runs if r.kind != "reported"] + [c["verdict"] for c in checks]
    if not vs:
        return NOT_RUN, "no runs"
    if FAIL in vs:
        nf = sum(v == FAIL for v in vs)
        return FAIL, f"{nf} of {len(vs)} runs/checks fail"
    if INCONCLUSIVE in vs:
        bad = [r for r in runs if r.verdict == INCONCLUSIVE]
        why = (
            bad[0].result.get("reason", "")
            if bad
            else next(c["detail"] for c in checks if c["verdict"] == INCONCLUSIVE)
        )
        return INCONCLUSIVE, f"{sum(v == INCONCLUSIVE for v in vs)} of {len(vs)} inconclusive: {why}"
    return PASS, f"all {len(vs)} runs/checks pass"


def aggregate(reqs: RequirementSet, runs_by_uid: dict, checks_by_uid: dict, plots: dict) -> dict:
    """Verdict per requirement: own evidence, then children; a failure marks every ancestor."""
    out = {}
    for req in reqs:
        runs = sorted(
            runs_by_uid.get(req.uid, []),
            key=lambda r: (
                {"nominal": 0, "pinned": 1, "sample": 2, "reported": 3}[r.kind],
                r.index,
                r.task,
                r.controller,
            ),
        )
        checks = checks_by_uid.get(req.uid, [])
        if req.criterion is None and not checks:
            own, why = NOT_RUN, "verified through its children"
        elif req.criterion is not None and (req.plan is None or not req.plan.pairs) and not checks:
            own, why = NOT_RUN, "no scenarios: nothing ran (add [req.scenarios] tasks and controllers)"
        else:
            own, why = _own_verdict(runs, checks)
        with_rob = [r for r in runs if r.robustness is not None and r.kind != "reported"]
        worst = min(with_rob, key=lambda r: (r.robustness, r.kind, r.index, r.task)) if with_rob else None
        out[req.uid] = Outcome(
            req.uid, own, why, own, runs, checks, worst, plots.get(worst.unit_key) if worst else None
        )

    # parents: derive from children (leaves first), then mark ancestors of failures
    def derive(uid, seen=()):
        o = out[uid]
        kids = reqs.children(uid)
        if not kids or uid in seen:
            return o.verdict
        kv = {k: derive(k, seen + (uid,)) for k in kids}
        if reqs[uid].criterion is None and not o.checks:
            vals = list(kv.values())
            if FAIL in vals:
                o.verdict, o.reason = FAIL, "child fails: " + ", ".join(k for k, v in kv.items() if v == FAIL)
            elif all(v == PASS for v in vals):
                o.verdict, o.reason = PASS, "all children pass: " + ", ".join(kv)
            elif all(v == NOT_RUN for v in vals):
                o.verdict, o.reason = NOT_RUN, "no child has evidence"
            else:
                o.verdict = INCONCLUSIVE
                o.reason = "children not all verified: " + ", ".join(f"{k} {v}" for k, v in kv.items() if v != PASS)
        return o.verdict

    for uid in out:
        derive(uid)
    for uid, o in out.items():
        if o.verdict == FAIL:
            for anc in reqs.ancestors(uid):
                a = out[anc]
                if uid not in a.marked_by:
                    a.marked_by.append(uid)
                if a.verdict != FAIL:
                    a.verdict = FAIL
                    own = f" (own evidence: {a.own_verdict})" if a.own_verdict != NOT_RUN else ""
                    a.reason = f"descendant fails: {uid}" + own
    return out


def _criteria(reqs: RequirementSet) -> dict:
    return {r.uid: r.criterion for r in reqs if r.criterion is not None}


def run_campaign(
    reqs: RequirementSet,
    runner,
    *,
    seed: int = 0,
    quick: bool = False,
    executor: Executor | None = None,
    fmu_dir=None,
    only=None,
    progress=None,
    checks: dict | None = None,
    extra_runners: dict | None = None,
) -> Campaign:
    """Plan, run and judge a campaign.

    Parameters
    ----------
    reqs : RequirementSet
    runner : callable(Scenario) -> Trace
        The main runner (picklable for process pools): :class:`CosimRunner` in production, a fake
        in tests.
    seed : int
    quick : bool
    executor : Executor, optional
        Default: :class:`SerialExecutor`.
    fmu_dir : path, optional
        Given to the non-trace checks.
    only : iterable of str, optional
        Restrict to these uids (and their ancestors are still judged from them).
    progress : callable(done, total, unit), optional
        Called after each unit finishes.
    checks : dict, optional
        Check name -> function(fmu_dir) -> (verdict, detail) (default: every check of
        :data:`verification.harness.checks.CHECKS`, without a robustness map).
    extra_runners : dict, optional
        Runner name -> callable, e.g. ``{"inprocess": ...}`` for variants.
    """
    t0 = time.perf_counter()
    units = plan_campaign(reqs, seed=seed, quick=quick, only=only)
    runners = {"main": runner}
    runners.update(extra_runners or {})
    crit = _criteria(reqs)
    results: dict = {}
    ex = executor or SerialExecutor()
    done = 0
    # longest first (shorter makespan on a pool); results are keyed, so the order is irrelevant
    order = sorted(
        range(len(units)), key=lambda i: (-units[i].scenario.duration * (1 + len(units[i].variants)), units[i].key)
    )
    todo = [units[i] for i in order]
    for i, res in ex.map_unordered(run_unit, todo, runners, crit):
        results[todo[i].key] = res
        done += 1
        if progress:
            progress(done, len(todo), todo[i])
    t_runs = time.perf_counter() - t0
    runs_by_uid: dict = {}
    plots = {}
    unit_walls = {}
    sim = 0.0
    for u in units:
        res = results[u.key]
        plots[u.key] = res["plot"]
        unit_walls[u.key] = res["wall_s"]
        sim += res["sim_s"] * (1 + len(u.variants))
        sc_dict = u.scenario.to_dict()
        for ev, mr in zip(u.evaluations, res["results"]):
            d = dict(sc_dict)
            d["name"] = f"{ev.uid}-{ev.kind}{ev.index}-task{ev.task}-{ev.controller}"
            d["seed"] = ev.seed
            runs_by_uid.setdefault(ev.uid, []).append(
                RunRecord(
                    ev.uid,
                    ev.kind,
                    ev.index,
                    ev.task,
                    ev.controller,
                    dict(ev.point),
                    ev.seed,
                    d,
                    mr,
                    u.key,
                    res["status"],
                )
            )
    checks_by_uid = {}
    for req in reqs:
        if only and req.uid not in only:
            continue
        if req.checks:
            checks_by_uid[req.uid] = [run_check(c, fmu_dir, checks) for c in req.checks]
    t_checks = time.perf_counter() - t0 - t_runs
    outcomes = aggregate(reqs, runs_by_uid, checks_by_uid, plots)
    return Campaign(
        outcomes,
        seed,
        quick,
        len(units),
        sim,
        time.perf_counter() - t0,
        unit_walls,
        {"runs_s": t_runs, "checks_s": t_checks},
    )


def evaluate_point(
    req: Requirement, point: dict, runner, *, task=None, controller=None, extra_runners=None
) -> MonitorResult:
    """Robustness of one requirement at one envelope point (the falsification objective).

    Runs the point under the given (or the plan's first) task and controller, with the
    requirement's variants, and evaluates its criterion.
    """
    if req.plan is None or not req.plan.pairs or req.criterion is None:
        raise FreeswingInputError(f"{req.file}: requirement {req.uid}: field 'scenarios': nothing to evaluate")
    t0, c0 = req.plan.pairs[0]
    task, controller = task or t0, controller or c0
    full = dict(req.plan.nominal, **point)
    sc = scenario_for(req, task, controller, full, name=f"{req.uid}-point")
    variants = tuple(
        (
            vn,
            scenario_for(req, task, controller, full, name=f"{req.uid}-point-{vn}", variant=v),
            v.get("runner", "main"),
        )
        for vn, v in sorted(req.plan.variants.items())
    )
    unit = Unit("point", sc, variants, [Evaluation(req.uid, "point", 0, task, controller, (), 0)])
    runners = {"main": runner}
    runners.update(extra_runners or {})
    res = run_unit(unit, runners, {req.uid: req.criterion})
    r = res["results"][0]
    mr = MonitorResult(r["verdict"])
    for k, v in r.items():
        if isinstance(v, str) and v in ("inf", "-inf"):
            v = float(v)
        setattr(mr, k, v)
    return mr
