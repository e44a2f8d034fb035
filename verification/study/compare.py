"""``freeswing compare``: the study of the paper (Jia et al. 2021), TSMC vs AFTSMC, run again on our model.

This module runs the jobs of :mod:`.plan` on the harness's executor and writes the outputs; the metrics
(:mod:`.metrics`), the lumped effect (:mod:`.delta`), the claims (:mod:`.claims`), the report text
(:mod:`.markdown`) and the figures (:mod:`.figures`) live in their own modules.

The study is the six runs of the paper (Jia et al. 2021; docs/design.md) (P = 3, Q = 5, alpha = 0.1, k = 0.1,
b = 0.03 per controlled variable), each with the null-space damping sweep
``K_n in {0, 0.2, 0.5}`` plus the headline K_n (the controller's default unless the scenario sets
it), plus the baseline controller of each task. The full study (not ``--quick``) adds a clearly
separated supplementary sensitivity: the task-1 runs with the disturbance scaled by 0, 0.25, 0.5.
Every run of a task uses the same scenario file (``verification/study/scenarios/study_task1.toml``
and ``study_task2.toml``: the uncertainty and the disturbance are fixed there); only the controller,
eta and K_n change. Runs go in process (:func:`verification.cosim.inprocess.run_inprocess`) on the
harness's executor (:func:`verification.harness.executors.make_executor`: in this process for one
worker, else a local pool of spawned processes with one BLAS thread each).

Outputs in ``--out DIR``:

- ``compare.json``: a list of runs (:data:`~verification.study.plan.RUN_FIELDS`), each with the
  scenario it ran, its ``hardware_profile`` ("ideal" for the study's runs) and, under ``paper``, the
  paper's values of that run (figure, peak, reduction, reference run, outcome); then the profile
  table's runs (``part`` = ``"profiles"``, :data:`~verification.study.plan.PROFILE_RUN_FIELDS`): the
  flight configuration and the paper's law on the flight arm under each hardware profile, tasks 1
  and 2 (``--quick``: task 1, "ideal" and "nominal"), through the compiled in-process loop;
- ``compare.md``: the table against the paper's numbers, the qualitative-claims checklist, the
  K_n sweep, the bound analysis of the lumped effect delta, reaching/sliding times;
- PNG figures (:mod:`verification.study.figures`).

Definitions (stated again in compare.md):

- *converged*: the run reached its full duration and ``max_j |theta_P,j - target_j| <= 0.5 deg``
  holds from some time ``<= 25 s`` to the end (task 2: the final target of the quintic);
  ``settle_time_s`` is the first time from which it holds to the end;
- *completes* (task 2): converged and the base attitude error stays below 1 deg;
- *diverged at*: the first sample with a torque clip (``|tau| = tau_max``) or a passive error
  above 45 deg; metrics marked "before divergence" use the samples before it;
- *overshoot*: the largest excursion of a passive joint past its target in the direction of
  motion, deg;
- ``max_abs_s_steady``: max ``|s|`` over every controlled variable for ``t >= 25 s``;
- lumped effect ``delta = y_dd(truth model, applied torque) - y_dd(nominal model, commanded
  torque)`` at the same state, rad/s^2 (model error + disturbance, the ``delta`` of
  ``s_dot = -eta sat(s) - k s + delta``); ``delta_dist`` is the disturbance part
  ``S_y M_truth^-1 [0; tau_dist]``.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from ..errors import FreeswingInputError
from ..harness.executors import make_executor
from ..scenario import Scenario
from ..trace import Trace
from .delta import _delta_summary, _disturbance, design_analysis, lumped_delta
from .map_file import MAP_FIGURES, load_map
from .markdown import _headline_claims, markdown_report
from .metrics import run_metrics
from .plan import FIG_DT, SLIDE_EPS, ProfileSpec, headline_k_n, plan_jobs, profile_jobs, study_scenario
from .profile_table import execute_profile, split_runs

__all__ = ["run_study", "prepare_out", "cli_main", "map_cli_main", "write_markdown", "rewrite_markdown"]


# --------------------------------------------------------------------------- one run
class _Recorder:
    """Forwards to a controller and records ``sigma_min`` after every step."""

    def __init__(self, ctrl):
        self._ctrl = ctrl
        self.sigma = []

    def step(self, *args):
        tau = self._ctrl.step(*args)
        self.sigma.append(float(self._ctrl.outputs().get("sigma_min", np.nan)))
        return tau

    def outputs(self):
        return self._ctrl.outputs()


def _decimate(trace: Trace, stride: int) -> Trace:
    idx = np.arange(0, len(trace.t), stride)
    if idx[-1] != len(trace.t) - 1:
        idx = np.append(idx, len(trace.t) - 1)
    keep = ("q", "s", "e", "tau", "base_att_err", "d_hat")
    return Trace(trace.t[idx], {k: v[idx] for k, v in trace.signals.items() if k in keep}, dict(trace.meta))


def _execute(job) -> dict:
    """Worker: run one scenario, return its metrics, delta and a decimated trace (picklable)."""
    spec, K_n, headline, sc, dist_scale = job
    from ..cosim.inprocess import build_pair, run_inprocess

    t0 = time.perf_counter()
    plant, ctrl = build_pair(sc)
    rec = _Recorder(ctrl)
    trace = run_inprocess(sc, pair=(plant, rec))
    wall = time.perf_counter() - t0
    b = float(sc.param_dict().get("b", 0.03))
    res = {
        "key": spec.key,
        "label": spec.label,
        "task": spec.task,
        "controller": spec.controller,
        "eta": spec.eta,
        "observer_gain": float(spec.observer_gain),
        "K_n": float(K_n),
        "dist_scale": float(dist_scale),
        "headline": bool(headline),
        "part": "study",
        "hardware_profile": _profile_of(sc),
    }
    res.update(run_metrics(trace, b=b, duration=sc.duration))
    sig = np.asarray(rec.sigma, dtype=float)[: len(trace.t)]
    t_div = res["diverged_at_s"]
    healthy = trace.t < t_div if t_div is not None else np.ones(len(trace.t), bool)
    fin = np.isfinite(sig)
    res["sigma_min_range"] = [float(sig[fin].min()), float(sig[fin].max())] if fin.any() else [None, None]
    sh = sig[fin & healthy]
    res["sigma_min_before_divergence"] = float(sh.min()) if (t_div is not None and sh.size) else None
    # how much of the command is cancelling the joint disturbance: rms(tau + tau_dist) / rms(tau_dist)
    act = np.array([i for i in range(sc.n) if i not in set(sc.passive_index.tolist())], dtype=int)
    td = _disturbance(sc, trace.t[healthy])[:, act]
    rd = float(np.sqrt(np.mean(td**2)))
    res["residual_after_cancel"] = (
        float(np.sqrt(np.mean((trace["tau"][healthy][:, act] + td) ** 2))) / rd if rd > 0 else None
    )
    stride = max(1, int(round(FIG_DT / sc.comm_step)))
    # delta only before divergence: afterwards the states are meaningless (and MuJoCo warns)
    n_eval = len(trace.t) if t_div is None else max(1, int(np.searchsorted(trace.t, t_div)))
    head = Trace(trace.t[:n_eval], {k: v[:n_eval] for k, v in trace.signals.items()}, trace.meta)
    dl = lumped_delta(head, sc, stride=stride, models=(plant.model, _nominal_model(sc)))
    res["delta"] = _delta_summary(dl, spec.eta)
    res["delta"]["window_s"] = [0.0, float(dl["t"][-1])]
    res["paper"] = {
        "fig": spec.paper_fig,
        "peak_Nm": spec.paper_peak,
        "reduction_pct": spec.paper_reduction_pct,
        "reference": spec.reference,
        "outcome": spec.paper_outcome,
    }
    res["wall_time_s"] = float(wall)
    res["scenario"] = sc.to_dict()
    small = _decimate(trace, stride)
    return {"run": res, "trace": small, "delta_series": dl}


def _profile_of(sc: Scenario) -> str:
    """The scenario's hardware profile (``"ideal"`` when its ``[hardware]`` table names none)."""
    return str(dict(sc.hardware).get("hardware_profile", "ideal"))


def _execute_any(job) -> dict:
    """Worker: a study job or a profile-table job (:func:`.profile_table.execute_profile`)."""
    return execute_profile(job) if isinstance(job[0], ProfileSpec) else _execute(job)


def _nominal_model(sc: Scenario):
    from controller_fmu.nominal import DEFAULT_MODEL as NOMINAL_FILE

    return mujoco.MjModel.from_xml_path(str(sc.model_file or NOMINAL_FILE))


# --------------------------------------------------------------------------- figures
def _make_figures(results: list, out: Path, headline: dict) -> list:
    from . import figures as F

    names = []
    H = {r["run"]["key"]: r for r in results if r["run"]["headline"]}
    for res in results:
        r = res["run"]
        ds = r.get("dist_scale", 1.0)
        fn = f"run_{r['key']}_Kn{r['K_n']:g}" + ("" if ds == 1.0 else f"_dist{ds:g}") + ".png"
        b = float(r["scenario"]["params"].get("b", 0.03))
        F.plot_run(
            res["trace"],
            out / fn,
            b=b,
            t_diverged=r["diverged_at_s"],
            title=f"{r['label']}, K_n = {r['K_n']:g}"
            + ("" if ds == 1.0 else f", disturbance × {ds:g}")
            + f": {'converged' if r['converged'] else 'NOT converged'}, "
            f"peak {r['peak_torque_Nm']:.1f} N·m",
        )
        names.append(fn)
    pairs = [
        ("sbs_task1.png", ["t1-tsmc-1.5", "t1-tsmc-0.1", "t1-aftsmc-0.1", "t1-aftsmc-0.3"], "task 1: TSMC vs AFTSMC"),
        ("sbs_task2.png", ["t2-tsmc-1.0", "t2-aftsmc-0.05"], "task 2: TSMC vs AFTSMC"),
    ]
    for fn, keys, title in pairs:
        keys = [k for k in keys if k in H]
        if keys:
            F.plot_side_by_side(
                [H[k]["trace"] for k in keys],
                [H[k]["run"]["label"] for k in keys],
                out / fn,
                title=f"{title} (headline K_n)",
                t_diverged=[H[k]["run"]["diverged_at_s"] for k in keys],
            )
            names.append(fn)
    # analysis figures
    p1: dict = next((r["run"]["scenario"]["params"] for r in results if r["run"]["task"] == 1), {})
    k, b = float(p1.get("k", 0.1)), float(p1.get("b", 0.03))
    alpha, P, Q = float(p1.get("alpha", 0.1)), int(p1.get("P", 3)), int(p1.get("Q", 5))
    from controller_fmu.sliding import reaching_time, sliding_time

    pts_r, pts_s = [], []
    for res in H.values():
        r = res["run"]
        if r["eta"] is None:
            continue
        for c in r["reaching"]:
            lab = f"{r['label']} ch{c['channel'] + 1}"
            if c["t_r"] is not None and c["s0"] > b:
                pts_r.append({"eta": r["eta"], "s0": c["s0"], "t_r": max(c["t_r"], 1e-3), "label": lab})
            if c["t_eps"] is not None and r["task"] == 1:
                pts_s.append({"e0": c["e_r"], "t_s": c["t_eps"], "label": lab})
    F.plot_reaching_surface(
        out / "fig2_reaching_time.png", lambda e, s, kk, bb: reaching_time(e, kk, s, bb), k=k, b=b, points=pts_r
    )
    F.plot_sliding_curves(
        out / "fig3_sliding_time.png",
        lambda e0, a, PP, QQ: sliding_time(e0, a, PP, QQ),
        alpha=alpha,
        P=P,
        Q=Q,
        points=pts_s,
        eps=SLIDE_EPS,
    )
    names += ["fig2_reaching_time.png", "fig3_sliding_time.png"]
    ser = []
    for key in ("t1-tsmc-1.5", "t1-tsmc-0.1", "t1-aftsmc-0.1", "t2-tsmc-1.0", "t2-aftsmc-0.05"):
        if key in H:
            r = H[key]["run"]
            ser.append(
                {
                    "label": f"{r['label']} (K_n = {r['K_n']:g})",
                    "t": H[key]["delta_series"]["t"],
                    "delta": H[key]["delta_series"]["delta"],
                    "eta": r["eta"],
                    "t_diverged": r["diverged_at_s"],
                    "channels": F.channel_labels(r["task"], r["scenario"]["failed_joints"]),
                }
            )
    if ser:
        F.plot_delta(ser, out / "delta_envelope.png", title="lumped effect δ = ÿ(truth) − ÿ(nominal) against ±η")
        names.append("delta_envelope.png")
    sweep = [
        res["run"]
        for res in results
        if res["run"]["controller"] != "baseline" and res["run"].get("dist_scale", 1.0) == 1.0
    ]
    if len({r["K_n"] for r in sweep}) > 1:
        F.plot_kn_sweep(
            [
                {
                    "label": r["label"],
                    "K_n": r["K_n"],
                    "peak_abs_torque_Nm": r["peak_abs_torque_Nm"],
                    "final_abs_err_deg": max(r["final_abs_err_deg"], 1e-4),
                    "converged": r["converged"],
                }
                for r in sweep
            ],
            out / "kn_sweep.png",
        )
        names.append("kn_sweep.png")
    return names


# --------------------------------------------------------------------------- runner
def prepare_out(out) -> Path:
    """Create the output directory and check it is writable.

    Raises
    ------
    FreeswingInputError
        If ``out`` cannot be created or written (message names ``--out`` and the reason).
    """
    p = Path(out)
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / ".freeswing_write_probe"
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise FreeswingInputError(
            f"--out {str(p)!r}: cannot write there ({exc.strerror or exc}); allowed: a writable directory"
        ) from None
    return p


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def run_study(
    out,
    *,
    quick: bool = False,
    workers: int | None = None,
    duration: float | None = None,
    keys=None,
    progress=None,
    figures: bool = True,
    profiles: bool = True,
) -> dict:
    """Run the study and write compare.json, compare.md and the figures into ``out``.

    Parameters
    ----------
    out : path-like
        Output directory (created).
    quick : bool
        Headline K_n only.
    workers : int, optional
        Processes of the local pool (default ``min(2, cpu count)``); 1 runs in this process
        (:func:`verification.harness.executors.make_executor`).
    duration : float, optional
        Shorten every run (s); for tests. The study itself uses the scenario files' duration.
    keys : iterable of str, optional
        Only these runs (for tests).
    progress : callable, optional
        Called with one line per finished run.
    figures : bool
        Draw the PNG figures (tests of the numbers alone may skip them).
    profiles : bool
        Also run the profile table (:func:`~verification.study.plan.profile_jobs`: the flight
        configuration and the paper's law on the flight arm under each hardware profile; ``--quick``:
        task 1, "ideal" and "nominal"); ``keys`` selects among its runs too.

    Returns
    -------
    dict
        ``runs`` (the study's rows), ``profile_runs`` (the profile table's rows; compare.json holds
        both lists, in that order), ``json``, ``markdown``, ``figures`` (paths).

    Raises
    ------
    FreeswingInputError
        Unwritable ``out`` (checked before any run).
    """
    out = prepare_out(out)
    jobs = plan_jobs(quick, duration=duration, keys=keys)
    pjobs = profile_jobs(quick, duration=duration, keys=keys) if profiles else []
    workers = workers or min(2, os.cpu_count() or 1)
    done: list = [None] * (len(jobs) + len(pjobs))
    with make_executor(workers) as ex:
        for i, res in ex.map_unordered(_execute_any, jobs + pjobs):
            done[i] = res
            if progress:
                progress(_line(res["run"]))
    results = list(done[: len(jobs)])
    prof_runs = [r["run"] for r in done[len(jobs) :]]
    runs = [r["run"] for r in results]
    headline = {t: headline_k_n(study_scenario(t)) for t in (1, 2)}
    design = {}
    for t in (1, 2):
        if any(r["task"] == t for r in runs):
            design[t] = design_analysis(study_scenario(t))
    jpath = out / "compare.json"
    jpath.write_text(json.dumps(runs + prof_runs, indent=1, default=_json_default, allow_nan=False))
    figs = _make_figures(results, out, headline) if figures else []
    mpath = write_markdown(
        out, runs, design=design, quick=quick, headline=headline, figures=figs, profile_runs=prof_runs
    )
    return {
        "runs": runs,
        "profile_runs": prof_runs,
        "json": jpath,
        "markdown": mpath,
        "figures": [out / f for f in figs],
        "design": design,
    }


def write_markdown(out, runs, *, design, quick, headline, figures, profile_runs=()) -> Path:
    """compare.md in ``out``, with the profile table when ``profile_runs`` has rows, and the robustness
    map's section and figures when map.json is there."""
    out = Path(out)
    doc = load_map(out)
    mfigs = [f for f in MAP_FIGURES if (out / f).is_file()] if doc else []
    md = markdown_report(
        runs,
        design=design,
        quick=quick,
        headline=headline,
        figures=figures,
        map_doc=doc,
        map_figures=mfigs,
        profile_runs=list(profile_runs),
    )
    mpath = out / "compare.md"
    mpath.write_text(md)
    return mpath


def rewrite_markdown(out) -> Path | None:
    """compare.md again from an existing compare.json in ``out`` (after a map ran there); None without one."""
    out = Path(out)
    try:
        runs, prof_runs = split_runs(json.loads((out / "compare.json").read_text(encoding="utf-8")))
    except (OSError, ValueError):
        return None
    tasks = sorted({r["task"] for r in runs})
    headline = {t: headline_k_n(study_scenario(t)) for t in (1, 2)}
    design = {t: design_analysis(study_scenario(t)) for t in tasks}
    quick = not any(not r["headline"] for r in runs)
    figs = sorted(p.name for p in out.glob("*.png") if p.name not in MAP_FIGURES)
    return write_markdown(
        out, runs, design=design, quick=quick, headline=headline, figures=figs, profile_runs=prof_runs
    )


def _line(r: dict) -> str:
    ds = r.get("dist_scale", 1.0)
    lab = r["label"] + ("" if ds == 1.0 else f" dist×{ds:g}")
    return (
        f"  {lab:<32} K_n={r['K_n']:<4g} {'converged' if r['converged'] else 'NOT converged':<14}"
        f" final {r['final_abs_err_deg']:8.3f} deg  peak {r['peak_torque_Nm']:9.2f} N.m  "
        f"({r['wall_time_s']:.1f} s wall)"
    )


def cli_main(args) -> int:
    """``freeswing compare [--out DIR] [--quick] [--map ...]``; returns 0 (the study reports, it does not judge).

    With ``--map`` it runs the robustness map instead of the study (:func:`map_cli_main`); compare.md,
    when it is written, picks the map up from the same folder.
    """
    if getattr(args, "map", False):
        return map_cli_main(args)
    out = prepare_out(getattr(args, "out", "out/compare"))
    quick = bool(getattr(args, "quick", False))
    n, n_p = len(plan_jobs(quick)), len(profile_jobs(quick))
    print(
        f"freeswing compare: {n} runs ({'quick, headline K_n only' if quick else 'with the K_n sweep'}) "
        f"+ {n_p} of the profile table{' (quick: task 1, ideal and nominal)' if quick else ''} "
        f"on {min(2, os.cpu_count() or 1)} processes -> {out}",
        flush=True,
    )
    t0 = time.perf_counter()
    res = run_study(out, quick=quick, progress=lambda s: print(s, flush=True))
    cl = _headline_claims(res["runs"], {t: headline_k_n(study_scenario(t)) for t in (1, 2)})
    print("claims (headline K_n):")
    for c in cl:
        print(
            f"  {c['id']:<4} {'holds' if c['holds'] else ('n/a' if c['holds'] is None else 'DOES NOT HOLD'):<14}"
            f" {c['claim']}"
        )
    print(
        f"wrote {res['json']}, {res['markdown']} and {len(res['figures'])} figures in {time.perf_counter() - t0:.0f} s",
        file=sys.stdout,
    )
    return 0


def map_cli_main(args) -> int:
    """``freeswing compare --map [--quick] [--controllers K,..] [--frequencies F,..] ...``: the
    robustness map (:func:`verification.study.robustness_map.run_map`), its figures, and compare.md
    again when a study ran in the same folder; returns 0."""
    from .map_figures import map_figures
    from .robustness_map import grid_from_options, run_map

    grid = grid_from_options(args)
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise FreeswingInputError(f"--workers {workers}: allowed: an integer >= 1")
    flight = bool(getattr(args, "flight", False))
    out = prepare_out(getattr(args, "out", None) or ("out/compare-flight" if flight else "out/compare"))
    n = len(grid.cells())
    w = workers or min(2, os.cpu_count() or 1)
    quick = bool(getattr(args, "quick", False))
    how = " (quick)" if quick else ""
    how += ", flight configuration" if flight else ""
    print(f"freeswing compare --map: {n} cells{how} on {w} workers -> {out}", flush=True)
    doc = run_map(
        out,
        grid,
        workers=w,
        scheduler=getattr(args, "scheduler", None),
        progress=lambda s: print(s, flush=True),
        flight=flight,
    )
    figs = map_figures(doc, out)
    md = rewrite_markdown(out)
    print(
        f"wrote {doc['path']} ({doc['simulations']} simulations, {doc['cached_runs']} from the cache) and "
        f"{len(figs)} figures in {doc['wall_time_s']:.0f} s" + (f"; updated {md}" if md else ""),
        flush=True,
    )
    return 0
