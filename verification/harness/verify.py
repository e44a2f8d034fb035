"""``freeswing verify``: every requirement, its campaigns, the report.

::

    freeswing verify [--quick] [--workers N] [--requirements DIR] [--out DIR] [--strict] [--seed S]
                     [--reqif FILE]
    freeswing verify --full [--p-max P] [--confidence C] [--max-runs N] [--workers N] [--out DIR]
                     [--reqif FILE]

``--full`` runs the statistical campaign of every requirement's claim instead
(:mod:`verification.harness.full`); the default campaign stays fixed-sample.

1. load and validate every requirement file (bad input: one line, exit 2, nothing written);
2. build the FMUs, or reuse them from the content-hash cache (``verification.fmu.build``);
3. run per requirement the nominal scenarios, its pinned counterexamples and a seeded i.i.d.
   sample of its envelope on the FMU co-simulation, on a local process pool with a progress bar;
4. write the report (``index.html``, ``evidence/``, ``junit.xml``, ``matrix.csv``) atomically;
5. with ``--reqif FILE``: the requirements, verdicts and evidence links as ReqIF 1.2
   (:mod:`verification.harness.reqif`); its folder is checked before the campaign, and a failure
   to write it (exit 2) leaves the report in place.

Exit code 0 when it ran, whatever the verdicts; 1 when a requirement FAILs and ``--strict`` is
given; 2 on bad input (raised as :class:`FreeswingInputError`, mapped by ``verification.cli``).

Counterexamples are replayed with::

    freeswing replay UID path/to/counterexample.toml [--requirements DIR] [--inprocess]
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path

from ..errors import FreeswingInputError
from ..scenario import check_scenario, load_scenario
from .arm_options import add_arm_arguments, check_out_dir
from .campaign import Evaluation, Unit, run_campaign, run_unit
from .evidence import load_falsification, provenance
from .executors import make_executor
from .monitors import FAIL, INCONCLUSIVE, NOT_RUN, PASS, MonitorResult
from .report import write_report
from .requirements import load_requirements
from .runners import CosimRunner, InprocessRunner

__all__ = [
    "replay_requirement",
    "cli_main",
    "run_verify",
    "replay",
    "add_arguments",
    "add_replay_arguments",
    "replay_cli_main",
    "main",
]


def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The verify options (the same as ``verification.cli`` declares)."""
    p.add_argument("--quick", action="store_true", help="reduced campaign (about a minute on 2 cores)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT")
    p.add_argument("--requirements", default=None, help="requirements directory")
    p.add_argument("--out", default=None, help="report directory (default: out/verify; with --full: out/verify-full)")
    p.add_argument("--seed", type=int, default=None, help="campaign seed (default: 0; --full: the claims' own)")
    p.add_argument(
        "--full",
        action="store_true",
        help="the statistical campaign of every claim ([req.claim]): runs until each test decides",
    )
    p.add_argument("--p-max", dest="p_max", type=float, default=None, help="--full: override every claim's p_max")
    p.add_argument(
        "--confidence", type=float, default=None, help="--full: override every claim's confidence, 0.5 < C < 1"
    )
    p.add_argument(
        "--max-runs", dest="max_runs", type=int, default=None, help="--full: override every test's n / truncation"
    )
    p.add_argument(
        "--resume", action="store_true", help="--full: continue the interrupted campaign of --out (its partial.jsonl)"
    )
    p.add_argument("--strict", action="store_true", help="exit 1 when a requirement FAILs")
    p.add_argument(
        "--only", action="append", default=None, metavar="UID", help="verify only this requirement (repeatable)"
    )
    p.add_argument(
        "--reqif", default=None, metavar="FILE", help="also write the requirements and verdicts as ReqIF 1.2 to FILE"
    )
    p.add_argument(
        "--map",
        action="append",
        default=None,
        metavar="DIR",
        help="folder of a robustness map (map.json of `freeswing compare --map` or `--map --flight`); "
        "each map requirement is judged on the map of its configuration (repeatable; default: "
        "compare/ and compare-flight/ beside the report folder)",
    )
    add_arm_arguments(p, "verify")
    return p


def _options(args):
    if args is None or isinstance(args, (list, tuple)):
        return add_arguments(argparse.ArgumentParser(prog="freeswing verify")).parse_args(args or [])
    return args


class _Bar:
    """A rich progress bar on stderr (a plain line per unit when stderr is not a terminal)."""

    def __init__(self, total: int, enabled: bool = True):
        self.total = total
        self.enabled = enabled and total > 0
        self._p = None
        self._t0 = time.perf_counter()
        if not self.enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            SpinnerColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        console = Console(stderr=True)
        self._tty = console.is_terminal
        if self._tty:
            self._p = Progress(
                SpinnerColumn(),
                TextColumn("[bold]verify[/]"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[last]}", style="dim"),
                TimeElapsedColumn(),
                TextColumn("eta"),
                TimeRemainingColumn(),
                console=console,
            )
            self._task = self._p.add_task("runs", total=total, last="")
            self._p.start()

    def __call__(self, done, total, unit):
        if not self.enabled:
            return
        if self._p is not None:
            self._p.update(self._task, completed=done, last=unit.scenario.name[:48])
        else:
            print(
                f"freeswing verify: {done}/{total} {unit.scenario.name} ({time.perf_counter() - self._t0:.0f} s)",
                file=sys.stderr,
                flush=True,
            )

    def close(self):
        if self._p is not None:
            self._p.stop()


def run_verify(
    reqs,
    out,
    runner,
    *,
    seed=0,
    quick=False,
    workers=1,
    scheduler=None,
    only=None,
    fmu_dir=None,
    progress=False,
    command="",
    requirements_dir=None,
    extra_runners=None,
    checks=None,
    runner_name="cosim",
    map_dirs=None,
):
    """Run a campaign and write its report; returns the Campaign (tests call this directly).

    ``map_dirs``: the folders of robustness maps (a path or a sequence of paths; default
    :func:`_map_folders`' ``compare/`` and ``compare-flight/`` beside ``out``); the checks
    ``map-same-eta-margin`` / ``map-flight-margin`` each read the map of their configuration among
    them and the report's map panels show them. Without a map that decides it, ``map-flight-margin``
    runs the flight cells at alpha = 1 and 2 on the campaign's executor, in process, cached in the
    map cache of :func:`_flight_cache_folder` (:func:`_flight_runs`); ``checks`` (name ->
    function(fmu_dir)) overrides any check, these included.
    """
    from .campaign import plan_campaign
    from .checks import bind_checks

    map_dirs = _map_folders(map_dirs, out)
    t0 = time.perf_counter()
    n_units = len(plan_campaign(reqs, seed=seed, quick=quick, only=only))
    bar = _Bar(n_units, enabled=progress)
    try:
        with make_executor(workers, scheduler) as ex:
            cache = _flight_cache_folder(map_dirs, out)
            flight = _flight_runs(cache, ex, requirements_dir, progress) if "CTL-CONV-001" in reqs else None
            bound = {**bind_checks(map_dirs, flight_runs=flight), **(checks or {})}
            camp = run_campaign(
                reqs,
                runner,
                seed=seed,
                quick=quick,
                executor=ex,
                fmu_dir=fmu_dir,
                only=only,
                progress=bar,
                checks=bound,
                extra_runners=extra_runners,
            )
    finally:
        bar.close()
    prov = provenance(fmu_dir, seed, quick, runner_name)
    out = Path(out)
    fals = load_falsification(out.parent / "falsify", reqs)
    t1 = time.perf_counter()
    write_report(
        out,
        reqs,
        camp,
        prov,
        command=command,
        falsification=fals,
        requirements_dir=requirements_dir,
        map_dirs=map_dirs,
        wall_info={"wall_s": t1 - t0, "workers": getattr(ex, "workers", workers), **camp.timing},
    )
    camp.timing["report_s"] = time.perf_counter() - t1
    return camp


def _map_folders(map_dirs, out) -> tuple:
    """The map folders a report beside ``out`` reads: ``map_dirs`` (a path or a sequence of paths) as
    given, or, for None, ``compare/`` and ``compare-flight/`` beside ``out`` (where ``freeswing
    compare --map`` and ``--map --flight`` write by default; :data:`.map_verdicts.MAP_FOLDERS`)."""
    from .map_verdicts import default_map_dirs

    if map_dirs is None:
        return default_map_dirs(out)
    if isinstance(map_dirs, (str, os.PathLike)):
        return (Path(map_dirs),)
    return tuple(Path(d) for d in map_dirs)


def _check_map_options(map_dirs) -> None:
    """Every ``--map`` folder exists (else bad input, one line naming it)."""
    for d in map_dirs or []:
        if not Path(d).is_dir():
            raise FreeswingInputError(
                f"--map {d}: not a folder; allowed: the --out folder of `freeswing compare --map` or "
                "`freeswing compare --map --flight` (holding map.json)"
            )


def _flight_cache_folder(map_dirs: tuple, out) -> Path:
    """Where CTL-ROB-003's own runs are cached (in its ``map_cache``): the folder of ``map_dirs``
    that holds a map of the flight configuration, else the folder named ``compare-flight`` among
    them (the default), else the first, else ``compare-flight/`` beside ``out`` (``freeswing compare
    --map --flight`` there reuses the runs)."""
    from ..study.map_file import load_map
    from .map_verdicts import MAP_FOLDERS, map_configuration

    for d in map_dirs:
        doc = load_map(d)
        if doc is not None and map_configuration(doc) == "flight":
            return d
    default = map_dirs[0] if map_dirs else Path(out).parent / MAP_FOLDERS["flight"]
    return next((d for d in map_dirs if d.name == MAP_FOLDERS["flight"]), default)


def _flight_runs(cache_dir: Path, executor, requirements_dir, progress: bool):
    """CTL-ROB-003's runs at alpha = 1 and 2 without a map (a callable for
    :class:`~verification.harness.checks.CheckEnv`): :func:`verification.study.flight_margin.flight_margin_runs`
    on ``executor``, cached in ``cache_dir/map_cache`` (a map's own cache: ``freeswing compare --map
    --flight`` there reuses the runs)."""

    def say(line):
        if progress:
            print(f"CTL-ROB-003: {line}", file=sys.stderr, flush=True)

    def compute():
        from ..study.flight_margin import flight_margin_runs

        return flight_margin_runs(
            cache_dir / "map_cache", executor=executor, requirements_dir=requirements_dir, progress=say
        )

    return compute


def _summary(reqs, camp, out, wall) -> None:
    from rich.console import Console
    from rich.table import Table

    from .report import fmt_robustness

    style = {PASS: "green", FAIL: "bold red", INCONCLUSIVE: "yellow", NOT_RUN: "dim"}
    t = Table(
        title=f"freeswing verify — {len(reqs)} requirements, {camp.n_units} scenarios, {wall:.0f} s",
        title_justify="left",
    )
    cols = ("uid", "verdict", "runs", "worst robustness", "% bound", "p bound (95 %)")
    for col in cols:
        t.add_column(col, justify="left" if col in ("uid", "verdict") else "right")
    for req in reqs:
        o = camp.outcomes[req.uid]
        c = req.criterion
        rob, pct = fmt_robustness(o.worst.robustness if o.worst else None, c.unit if c else "1", c.bound if c else None)
        t.add_row(req.uid, f"[{style[o.verdict]}]{o.verdict}[/]", str(len(o.runs)), rob, pct, _sample_bound(o))
    con = Console()
    con.print(t)
    con.print(
        "p bound: the one-sided 95 % Clopper-Pearson upper bound on the violation probability that the "
        "i.i.d. samples support (fixed sample); a requirement's claim (its req.claim table) is judged by --full",
        markup=False,
    )
    tm = camp.timing
    con.print(
        f"runs {tm.get('runs_s', 0):.0f} s, checks {tm.get('checks_s', 0):.0f} s, "
        f"report {tm.get('report_s', 0):.0f} s; simulated {camp.sim_seconds:.0f} s of closed loop"
    )
    con.print(f"report: {out / 'index.html'}")


def _sample_bound(outcome) -> str:
    """The 95 % upper bound on the violation probability of a requirement's sampled runs ("" if none)."""
    from .campaign import violation_upper_bound

    sampled = [r for r in outcome.runs if r.kind == "sample"]
    if not sampled:
        return ""
    ub = violation_upper_bound(len(sampled), sum(r.verdict == FAIL for r in sampled))  # as the evidence counts
    return f"{ub:.2g}" if ub is not None else ""


def _command_line(o) -> list:
    """The verify command that reproduces these options (from the parsed values, not sys.argv)."""
    argv = ["freeswing", "verify"]
    if getattr(o, "quick", False):
        argv.append("--quick")
    for flag, attr, default in (
        ("--workers", "workers", None),
        ("--scheduler", "scheduler", None),
        ("--requirements", "requirements", None),
        ("--out", "out", None),
        ("--seed", "seed", 0),
    ):
        v = getattr(o, attr, default)
        if v is not None and v != default:
            argv += [flag, str(v)]
    for uid in getattr(o, "only", None) or []:
        argv += ["--only", uid]
    if getattr(o, "reqif", None):
        argv += ["--reqif", str(o.reqif)]
    if getattr(o, "strict", False):
        argv.append("--strict")
    return argv


def cli_main(args=None, *, runner=None, extra_runners=None, checks=None) -> int:
    """``freeswing verify``; returns the exit code (0 ran, 1 FAIL with --strict).

    Parameters
    ----------
    args : argparse.Namespace or list of str
    runner : callable(Scenario) -> Trace, optional
        Replace the FMU co-simulation (tests); then no FMU is built.

    Raises
    ------
    FreeswingInputError
        Bad input (requirements, options): the CLI maps it to exit code 2.
    """
    o = _options(args)
    if getattr(o, "model", None) or getattr(o, "fmu_dir", None):
        raise FreeswingInputError(
            "--model/--fmu-dir: run through `freeswing verify` (verification.harness.arm_verify.arm_cli_main)"
        )
    if getattr(o, "end_effector", None):
        raise FreeswingInputError("--end-effector: only with --model ARM")
    t0 = time.perf_counter()
    workers = getattr(o, "workers", None)
    if workers is not None and workers < 1:
        raise FreeswingInputError(f"--workers {workers}: allowed: an integer >= 1")
    if getattr(o, "full", False):
        return _full_main(o, runner, checks, (extra_runners or {}).get("fmu"))
    for flag, attr in (("--p-max", "p_max"), ("--confidence", "confidence"), ("--max-runs", "max_runs")):
        if getattr(o, attr, None) is not None:
            raise FreeswingInputError(f"{flag}: allowed only with --full (the statistical campaign)")
    if getattr(o, "resume", False):
        raise FreeswingInputError("--resume: allowed only with --full (the statistical campaign)")
    seed = int(getattr(o, "seed", 0) or 0)
    if seed < 0:
        raise FreeswingInputError(f"--seed {seed}: allowed: an integer >= 0")
    out = Path(getattr(o, "out", None) or "out/verify")
    check_out_dir(out)
    reqif = getattr(o, "reqif", None)
    if reqif:
        from .reqif import check_reqif_path

        check_reqif_path(reqif)
    map_dirs = getattr(o, "map", None)
    _check_map_options(map_dirs)
    req_dir, reqs, only = _selected_requirements(o)
    fmu_dir, runner_name = None, "custom"
    if runner is None:
        from ..fmu.build import build_fmus

        build = build_fmus(progress=sys.stderr.isatty())
        fmu_dir = build.directory
        runner, runner_name = CosimRunner(fmu_dir), "cosim"
    argv = _command_line(o)
    camp = run_verify(
        reqs,
        out,
        runner,
        seed=seed,
        quick=bool(getattr(o, "quick", False)),
        workers=workers,
        scheduler=getattr(o, "scheduler", None),
        only=only,
        fmu_dir=fmu_dir,
        progress=True,
        command=shlex.join(argv),
        requirements_dir=req_dir,
        extra_runners=extra_runners,
        checks=checks,
        runner_name=runner_name,
        map_dirs=map_dirs,
    )
    _summary(reqs, camp, out, time.perf_counter() - t0)
    if reqif:
        from .reqif import write_reqif

        print(f"reqif: {write_reqif(reqif, reqs, camp.outcomes, evidence_dir=out / 'evidence')}")
    failed = any(oc.verdict == FAIL for oc in camp.outcomes.values())
    return 1 if (failed and getattr(o, "strict", False)) else 0


def _selected_requirements(o) -> tuple:
    """``(requirements dir, RequirementSet, --only uids)`` of the options; an unknown ``--only`` uid
    is bad input."""
    req_dir = getattr(o, "requirements", None)
    reqs = load_requirements(req_dir)
    only = getattr(o, "only", None)
    for uid in only or []:
        if uid not in reqs:
            raise FreeswingInputError(f"--only {uid}: unknown requirement; allowed: {', '.join(reqs.uids)}")
    return req_dir, reqs, only


def _full_main(o, runner=None, checks=None, fmu_runner=None) -> int:
    """``freeswing verify --full``: the statistical campaigns (:mod:`.full`); bad input exit 2 before any run.

    ``runner`` None: the compiled in-process loop, checked against the FMU co-simulation (built or
    taken from the cache); a custom ``runner`` (tests) is checked against ``fmu_runner`` if given.
    """
    from .full import check_overrides, print_summary, run_full, write_full

    if getattr(o, "quick", False):
        raise FreeswingInputError("--quick: not with --full (the statistical campaign judges the claims only)")
    if getattr(o, "seed", None) is not None:
        raise FreeswingInputError(
            "--seed: not with --full; a claim's seed is fixed in its file (or derived from the uid)"
        )
    p_max, conf, max_runs = getattr(o, "p_max", None), getattr(o, "confidence", None), getattr(o, "max_runs", None)
    check_overrides(p_max, conf, max_runs)
    out = Path(getattr(o, "out", None) or "out/verify-full")
    check_out_dir(out)
    reqif = getattr(o, "reqif", None)
    if reqif:
        from .reqif import check_reqif_path

        check_reqif_path(reqif)
    req_dir, reqs, only = _selected_requirements(o)
    runner_name = "inprocess" if runner is None else "custom"
    runner = InprocessRunner() if runner is None else runner
    argv = ["freeswing", "verify", "--full"]
    for flag, v in (("--p-max", p_max), ("--confidence", conf), ("--max-runs", max_runs)):
        if v is not None:
            argv += [flag, f"{v:g}" if isinstance(v, float) else str(v)]
    for flag, attr in (("--workers", "workers"), ("--requirements", "requirements"), ("--out", "out")):
        if getattr(o, attr, None) is not None:
            argv += [flag, str(getattr(o, attr))]
    for uid in only or []:
        argv += ["--only", uid]
    if reqif:
        argv += ["--reqif", str(reqif)]

    def say(line):
        print(f"freeswing verify --full: {line}", file=sys.stderr, flush=True)

    _check_map_options(getattr(o, "map", None))
    map_dirs = _map_folders(getattr(o, "map", None), out)
    from ..fmu.build import content_hash
    from .claim_groups import claim_campaigns
    from .claim_records import PARTIAL, PartialLog, check_resume, load_partial
    from .full import build_tests, checkpoint_header

    camps = claim_campaigns(reqs, only)
    if not camps:
        raise FreeswingInputError("--full: no requirement in scope states a claim ([req.claim])")
    build_tests(reqs, camps, p_max=p_max, confidence=conf, max_runs=max_runs, only=only)  # bad input: before any write
    options = {"p_max": p_max, "confidence": conf, "max_runs": max_runs, "only": sorted(only or [])}
    header = checkpoint_header(reqs, only, options, content_hash())
    keep = None
    if getattr(o, "resume", False):
        if not (out / PARTIAL).is_file():
            raise FreeswingInputError(
                f"--resume: no interrupted campaign in {out} (no {PARTIAL}); allowed: without --resume"
            )
        old, keep = load_partial(out / PARTIAL)
        check_resume(old, header)
        say(f"resuming: {len(keep)} runs of the interrupted campaign kept")
    if runner_name == "inprocess" and fmu_runner is None:
        from ..fmu.build import build_fmus

        fmu_runner = CosimRunner(build_fmus(progress=sys.stderr.isatty()).directory)
    # the code that runs: read now (the checkout may move on while a long campaign runs)
    prov = provenance(None, 0, False, runner_name)
    prov["mode"] = "full"
    out.mkdir(parents=True, exist_ok=True)
    log = PartialLog(out / PARTIAL, header, keep)
    with make_executor(getattr(o, "workers", None), getattr(o, "scheduler", None)) as ex:
        from .checks import bind_checks

        # a parent's deterministic checks (CTL-ROB-003 on the map, or its flight runs in process)
        flight = _flight_runs(_flight_cache_folder(map_dirs, out), ex, req_dir, True)
        bound = {**bind_checks(map_dirs, flight_runs=flight), **(checks or {})}
        res = run_full(
            reqs,
            runner,
            ex,
            p_max=p_max,
            confidence=conf,
            max_runs=max_runs,
            only=only,
            progress=say,
            checks=bound,
            resume=keep,
            on_results=log,
            fmu_runner=fmu_runner,
        )
    fals = load_falsification(out.parent / "falsify", reqs)
    paths = write_full(out, res, provenance=prov, command=shlex.join(argv), reqs=reqs, falsification=fals)
    log.close()
    print_summary(res)
    print(f"report: {paths['html']}; claims: {paths['claims']}; runs: {paths['runs']}")
    if reqif:
        from .reqif import write_reqif

        print(f"reqif: {write_reqif(reqif, reqs, {}, evidence_dir=out / 'evidence', statistics=res.verdicts)}")
    failed = any(v["verdict"] == FAIL for v in res.verdicts.values())
    return 1 if (failed and getattr(o, "strict", False)) else 0


# ============================================================================ replay
def replay(uid: str, scenario_path, requirements_dir=None, runner=None, extra_runners=None) -> MonitorResult:
    """Re-run a (counterexample) scenario file and evaluate requirement ``uid`` on it."""
    reqs = load_requirements(requirements_dir)
    if uid not in reqs:
        raise FreeswingInputError(f"replay: unknown requirement {uid!r}; allowed: {', '.join(reqs.uids)}")
    return replay_requirement(reqs[uid], scenario_path, runner, extra_runners)


def replay_requirement(req, scenario_path, runner=None, extra_runners=None) -> MonitorResult:
    """Re-run a scenario file and evaluate the (validated) requirement ``req`` on it: :func:`replay`
    for a requirement given as such (one derived for another arm: :mod:`.arm_falsify`)."""
    uid = req.uid
    if req.criterion is None:
        raise FreeswingInputError(f"replay: requirement {uid} has no acceptance criterion of its own")
    sc = load_scenario(scenario_path)
    variants = []
    for vn, v in sorted((req.plan.variants if req.plan else {}).items()):
        vs = sc.replace(
            name=f"{sc.name}-{vn}",
            **({"controller": v["controller"]} if "controller" in v else {}),
            **({"params": dict(v["params"])} if "params" in v else {}),
        )
        vs = check_scenario(vs, f"{scenario_path} (variant {vn} of {uid})")
        variants.append((vn, vs, v.get("runner", "main")))
    if runner is None:
        from ..fmu.build import build_fmus

        runner = CosimRunner(build_fmus().directory)
    runners = {"main": runner, "inprocess": InprocessRunner()}
    runners.update(extra_runners or {})
    unit = Unit("replay", sc, tuple(variants), [Evaluation(uid, "replay", 0, sc.task, sc.controller, (), sc.seed)])
    res = run_unit(unit, runners, {uid: req.criterion})["results"][0]
    mr = MonitorResult(res["verdict"])
    for k, v in res.items():
        setattr(mr, k, float(v) if v in ("inf", "-inf") else v)
    return mr


def add_replay_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Options of ``freeswing replay`` (declared once, also used by ``python -m``)."""
    p.add_argument("uid", help="requirement uid, e.g. CTL-CONV-001")
    p.add_argument("scenario", help="counterexample (scenario) TOML file")
    p.add_argument("--requirements", default=None, help="requirements folder (default: the bundled one)")
    p.add_argument("--inprocess", action="store_true", help="run on the in-process loop instead of the FMUs")
    add_arm_arguments(p, "replay UID derived for")  # docs/arms.md
    return p


def replay_cli_main(a) -> int:
    """``freeswing replay UID FILE``: prints the verdict and robustness of one run."""
    if getattr(a, "model", None) or getattr(a, "fmu_dir", None):
        raise FreeswingInputError(
            "--model/--fmu-dir: run through `freeswing replay` (verification.harness.arm_falsify.arm_replay_main)"
        )
    if getattr(a, "end_effector", None):
        raise FreeswingInputError("--end-effector: only with --model ARM")
    mr = replay(a.uid, a.scenario, a.requirements, runner=InprocessRunner() if a.inprocess else None)
    print(f"{a.uid}: {mr.verdict} robustness {mr.robustness!r} {mr.unit}" + (f" ({mr.reason})" if mr.reason else ""))
    return 0


def main(argv=None) -> int:
    """``python -m verification.harness.verify [replay UID FILE | verify options]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "replay":
            p = add_replay_arguments(argparse.ArgumentParser(prog="freeswing replay"))
            return replay_cli_main(p.parse_args(argv[1:]))
        return cli_main(argv)
    except FreeswingInputError as exc:
        print(f"freeswing verify: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
