"""``freeswing simulate``: one co-simulation of a scenario file, written as trace, summary and plots."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from ..atomic import atomic_directory
from ..errors import EXIT_DIVERGED
from ..scenario import Scenario, load_scenario
from ..trace import Trace
from .fmi import resolve_fmus
from .master import run_cosim

__all__ = ["arm_fmus", "cli_main", "summarize"]


def cli_main(args) -> int:
    """``freeswing simulate SCENARIO.toml [--out DIR] [--fmu-dir DIR]``.

    Before the run the task is checked for feasibility (:func:`check_feasible`: an infeasible one is
    a bad-input line, exit 2, nothing written); the summary reports the check (sigma_min and the
    rate ratio along the planned path).

    Writes ``DIR/trace.csv`` (every signal, FMI names), ``DIR/summary.json`` and plots
    (``passive_joints.png``, ``torques.png``, ``sliding.png``, ``base_attitude.png``); the
    directory is written whole or not at all.

    Returns
    -------
    int
        0 when the run reached its end; :data:`~verification.errors.EXIT_DIVERGED` (4) when an
        FMU stopped it in a step (fmi2Discard: the simulated system diverged, a non-finite state,
        torque or measurement). The outputs are written either way; the printed status line
        names the FMU, the time and the reason.
    """
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .sspcheck import reject_ssp

    reject_ssp(args.scenario, "simulate")  # an SSP is not a scenario: say so in one line
    sc = load_scenario(args.scenario)
    feas = check_feasible(sc, args.scenario)
    out = Path(getattr(args, "out", None) or "out/simulate")
    fmu_dir = getattr(args, "fmu_dir", None)
    fmus = resolve_fmus(fmu_dir) if fmu_dir or not sc.model_file else arm_fmus(args.scenario, sc)
    console = Console(stderr=True)
    # on a terminal only, and cleared when it stops: no partial line before an error message
    with Progress(
        TextColumn(f"[bold]{sc.name}"),
        BarColumn(),
        TextColumn("{task.fields[t]}"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not sys.stderr.isatty(),
    ) as bar:
        task = bar.add_task("run", total=sc.n_steps, t="")
        trace = run_cosim(
            sc,
            fmus=fmus,
            progress=lambda k, n: bar.update(task, completed=k, t=f"t = {k * sc.comm_step:.2f} / {sc.duration:g} s"),
        )
    with atomic_directory(out) as tmp:
        trace.to_csv(tmp / "trace.csv")
        summary = summarize(trace, sc)
        summary["feasibility"] = feas
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2))
        _plots(trace, sc, tmp)
    print(
        f"freeswing simulate: {sc.name}: status {trace.meta['status']}; "
        f"final passive error {summary['final_abs_err_deg']:.3g} deg; peak torque "
        f"{summary['peak_abs_torque_Nm']:.4g} N.m; wall {trace.meta['wall_s']:.1f} s -> {out}"
    )
    return 0 if trace.meta["status"] == "ok" else EXIT_DIVERGED


def arm_fmus(path, sc: Scenario) -> tuple:
    """The FMUs of the arm a scenario's ``model_file`` names, when no ``--fmu-dir`` is given: the
    default build for a bundled model, the folder's own for a ``freeswing build --model`` folder,
    else those ``freeswing build --model`` builds for the file as written (taken from the build
    cache when built before; docs/arms.md).

    Parameters
    ----------
    path : str or Path
        The scenario file (its ``model_file`` as written: a URDF resolves to a cached MJCF).
    sc : Scenario
        The scenario loaded from it.

    Returns
    -------
    (Path, Path)
        The plant and controller FMUs.
    """
    import tomllib

    from plant._vendor.arm import MODELS_DIR

    from ..fmu.arm_build import arm_build
    from ..fmu.build import PLANT_FMU, build_fmus

    folder = Path(sc.model_file).parent
    if folder.resolve() == Path(MODELS_DIR).resolve():  # a bundled model: the default build's
        return resolve_fmus(None)
    if (folder / PLANT_FMU).is_file():
        return resolve_fmus(folder)
    with open(path, "rb") as f:
        source = tomllib.load(f).get("model_file") or sc.model_file
    res = build_fmus(progress=sys.stderr.isatty(), arm=arm_build(source))
    return res.plant, res.controller


def check_feasible(sc: Scenario, where) -> dict:
    """The pre-run check (:func:`verification.arm.feasibility.task_feasibility`): its summary, or
    :class:`~verification.errors.FreeswingInputError` naming the failed joints and the failing bound."""
    from ..arm.feasibility import task_feasibility
    from ..errors import FreeswingInputError

    f = task_feasibility(sc)
    if not f.ok:
        joints = ", ".join(str(j) for j in f.failed_joints)
        raise FreeswingInputError(
            f"{where}: task {f.task} with joints {joints} failed is infeasible: {'; '.join(f.problems())}"
        )
    return f.summary()


def summarize(trace: Trace, sc: Scenario) -> dict:
    """Headline numbers of one run (degrees at this edge)."""
    err = np.degrees(np.abs(trace.passive_error())) if len(trace.t) else np.zeros((0, 1))
    tau = trace["tau"]
    active = [i for i in range(tau.shape[1]) if i not in set(trace.passive_index.tolist())]
    peak = float(np.max(np.abs(tau[:, active]))) if len(trace.t) and active else 0.0
    return {
        "scenario": sc.name,
        "status": trace.meta["status"],
        "runner": trace.meta.get("runner"),
        "scheme": trace.meta.get("scheme"),
        "duration_s": trace.duration(),
        "samples": int(len(trace.t)),
        "final_abs_err_deg": float(np.max(err[-1])) if len(err) else math.nan,
        "peak_abs_torque_Nm": peak,
        "max_base_att_err_deg": float(np.degrees(np.max(np.linalg.norm(trace["base_att_err"], axis=1))))
        if len(trace.t)
        else math.nan,
        "saturated_steps": int(np.count_nonzero(trace["saturated"][:, 0])) if len(trace.t) else 0,
        "wall_s": trace.meta.get("wall_s"),
        "fmu_sha256": trace.meta.get("fmu_sha256"),
        "fmu_warnings": trace.meta.get("fmu_warnings", []),
        "scenario_dict": trace.meta.get("scenario"),
    }


def _plots(trace: Trace, sc: Scenario, d: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace.t
    pi = trace.passive_index

    def fig(name, title, ylabel, series):
        f, ax = plt.subplots(figsize=(8, 4))
        for label, y, style in series:
            ax.plot(t, y, style, label=label, lw=1.2)
        ax.set(title=f"{sc.name}: {title}", xlabel="t [s]", ylabel=ylabel)
        ax.grid(alpha=0.3)
        if series:
            ax.legend(fontsize=8, ncol=2)
        f.tight_layout()
        f.savefig(d / name, dpi=110)
        plt.close(f)

    q = np.degrees(trace["q"])
    s_ = []
    for j, i in enumerate(pi):
        s_.append((f"q{i + 1}", q[:, i], "-"))
        s_.append((f"target q{i + 1}", np.full_like(t, math.degrees(sc.target[j])), "--"))
    fig("passive_joints.png", "passive joint angles", "deg", s_)
    tau = trace["tau"]
    fig(
        "torques.png",
        "commanded torques (active joints)",
        "N.m",
        [(f"tau{i + 1}", tau[:, i], "-") for i in range(tau.shape[1]) if i not in set(pi.tolist())],
    )
    s = trace["s"]
    fig("sliding.png", "sliding variables", "rad/s", [(f"s{j + 1}", s[:, j], "-") for j in range(s.shape[1])])
    att = np.degrees(trace["base_att_err"])
    fig(
        "base_attitude.png",
        "base attitude error (rotation vector)",
        "deg",
        [(ax, att[:, i], "-") for i, ax in enumerate("xyz")],
    )
