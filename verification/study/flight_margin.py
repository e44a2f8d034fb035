"""CTL-ROB-003 without a robustness map: the flight configuration's 64 cells run at alpha = 1 and
alpha = 2 (128 runs), decided exactly as the map's bracket would decide "alpha* >= 2".

The cells are the map's (:func:`flight_grid`: the keys of
:data:`verification.harness.map_verdicts.FLIGHT_KEYS` at the controller's flight observer gain, every
frequency, shape and base of the map's grid), and every run is the map's own run of that cell
(:func:`verification.study.robustness_map.cell_evaluator`: the cell scenario, the disturbance scaled
by alpha, CTL-CONV-001 judged with the early stop, in process on the compiled loop, cached per run in
the map's cache format).

The decision (:func:`decide`). The bracket rule (:func:`verification.harness.alpha.bracket_alpha`)
evaluates alpha = 1 first and then doubles, so for a threshold ``2**k`` <= ALPHA_MAX it evaluates the
ladder 1, 2, ..., 2**k in that order until a run is violated. Under the rule, alpha* >= 2 holds iff
the run at 1 holds and the run at 2 holds:

- both hold: the bracket's lower end is >= 2 (or the cell holds at the top), and alpha* lies in
  [lo, hi] (the interpolation stays in the bracket when the holding end's robustness is >= 0 or
  None, which ``holds`` implies), so alpha* >= 2;
- the run at 1 is violated: the bracket is [0, 1], alpha* < 1, whatever happens at 2 (the rule never
  runs it; under its monotonicity assumption the run at 2 is violated as well);
- the run at 1 holds, the run at 2 is violated: the bracket lies in [1, 2], alpha* < 2.

The last two steps need alpha* < hi, which the interpolation gives when the violated end's
robustness is negative or None (the early stop reports None, the monitor a negative value at a run
that reaches its end). A violated run with a finite robustness >= 0 (a run cut short by a plant or a
controller error) can push the interpolation past its end: when one of the two runs is such a run,
:func:`decide` brackets that cell in full instead (:func:`~verification.study.robustness_map.cell_bracket`,
its two runs taken from the cache) and reads alpha* off it.

:func:`flight_margin_runs` runs the 64 cells on a campaign executor and keeps the result in
``<cache_dir>/flight_margin.json`` (:data:`CACHE_FILE`), keyed by the content hash of the FMU sources
(as ``map.json`` is), the criterion and the cells: a second call with the same key reads it and runs
nothing. :func:`verification.harness.map_verdicts.flight_runs_claim` turns it into the verdict.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import time
from pathlib import Path

from .. import atomic
from ..harness.alpha import ALPHA_MAX
from ..harness.map_verdicts import FLIGHT_KEYS, FLIGHT_MIN_ALPHA
from . import robustness_map as M

__all__ = ["CACHE_FILE", "FORMAT", "flight_grid", "ladder", "decide", "run_flight_cell", "flight_margin_runs"]

#: the result's file name inside the cache folder
CACHE_FILE = "flight_margin.json"
#: bump when the meaning of the cached result changes
FORMAT = 1


def flight_grid() -> M.MapGrid:
    """The 64 cells CTL-ROB-003 judges: :data:`FLIGHT_KEYS` at the flight observer gain (1/s), on the
    map's default frequencies, shapes and bases."""
    from controller_fmu.observer import FLIGHT_GAIN

    return M.MapGrid(controllers=FLIGHT_KEYS, observer_gains=(float(FLIGHT_GAIN),)).checked()


def ladder(min_alpha: float = FLIGHT_MIN_ALPHA) -> tuple:
    """The scales the bracket rule evaluates first when every run holds: 1, 2, ..., ``min_alpha``.

    Raises
    ------
    ValueError
        ``min_alpha`` is not a power of two in [1, ALPHA_MAX] (the rule's doubling does not visit it).
    """
    k = math.log2(min_alpha) if min_alpha > 0 else -1.0
    if k < 0 or k != int(k) or min_alpha > ALPHA_MAX:
        raise ValueError(f"min_alpha {min_alpha!r}: allowed: a power of two from 1 to {ALPHA_MAX:g}")
    return tuple(2.0**i for i in range(int(k) + 1))


def _unclean(r: dict) -> bool:
    """A violated run whose finite robustness is >= 0 (the interpolation could pass its end)."""
    rob = r.get("robustness")
    return not r["holds"] and rob is not None and math.isfinite(rob) and rob >= 0.0


def decide(evaluate, min_alpha: float = FLIGHT_MIN_ALPHA) -> dict:
    """Whether alpha* >= ``min_alpha`` under the bracket rule, from the runs on :func:`ladder` (the
    equivalence in the module docstring).

    Parameters
    ----------
    evaluate : callable(float) -> dict
        Runs the cell at scale alpha; the dict has ``holds`` (bool) and ``robustness`` (deg or None).
    min_alpha : float
        A power of two in [1, ALPHA_MAX].

    Returns
    -------
    dict
        ``holds`` (alpha* >= min_alpha), ``below`` (the first violated scale of the ladder: alpha* is
        below it; None when every run holds), ``runs`` (alpha -> result, ladder order), ``bracket``
        (None, or the full bracket's ``alpha_star``, ``alpha_bracket``, ``at_top`` when a run forced it).
    """
    runs = {a: evaluate(a) for a in ladder(min_alpha)}
    below = next((a for a, r in runs.items() if not r["holds"]), None)
    if not any(_unclean(r) for r in runs.values()):
        return {"holds": below is None, "below": below, "runs": runs, "bracket": None}
    b = M.cell_bracket(evaluate)
    ok = bool(b["at_top"] or (b["alpha_star"] is not None and b["alpha_star"] >= min_alpha))
    keep = {k: b[k] for k in ("alpha_star", "alpha_bracket", "at_top")}
    return {"holds": ok, "below": below, "runs": runs, "bracket": keep}


def run_flight_cell(cell: dict, settings: dict) -> dict:
    """Worker: :func:`decide` on one cell with the map's runs (picklable I/O).

    Parameters
    ----------
    cell : dict
        One of :func:`flight_grid`'s cells.
    settings : dict
        ``rule``, ``cache_dir`` (the per-run cache), ``code`` (source hash), ``min_alpha``.
    """
    stats = {"computed": 0, "cached": 0, "run_wall_s": 0.0}
    t0 = time.perf_counter()
    _, at = M.cell_evaluator(cell, settings, stats)
    d = decide(at, settings["min_alpha"])
    return {
        **cell,
        "holds": d["holds"],
        "below": d["below"],
        "bracket": d["bracket"],
        "runs": [
            {"alpha": a, "holds": r["holds"], "stop": r["stop"], "t_end_s": r["t_end_s"]} for a, r in d["runs"].items()
        ],
        "simulations": stats["computed"],
        "cached": stats["cached"],
        "run_wall_s": stats["run_wall_s"],
        "wall_s": time.perf_counter() - t0,
    }


def _key(rule: dict, code: str, cells: list, min_alpha: float) -> dict:
    crit = {k: v for k, v in rule.items() if k != "requirements_dir"}
    return {"format": FORMAT, "code_hash": code, "criterion": crit, "min_alpha": float(min_alpha), "cells": cells}


def _read(path: Path, key: dict):
    """The cached document when it parses and was made with this key, else None."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or any(doc.get(k) != v for k, v in json.loads(json.dumps(key)).items()):
        return None
    res = doc.get("results")
    if not isinstance(res, list) or len(res) != len(key["cells"]) or not all(isinstance(r, dict) for r in res):
        return None
    return doc if all(isinstance(r.get("holds"), bool) for r in res) else None


def flight_margin_runs(
    cache_dir, *, executor=None, requirements_dir=None, duration=None, grid=None, code=None, progress=None
) -> dict:
    """The 64 flight cells decided at alpha = 1 and 2, from ``<cache_dir>/flight_margin.json`` when
    it holds this key, else run on ``executor`` (default serial) and written there.

    Parameters
    ----------
    cache_dir : path-like
        The map's cache folder (``<map>/map_cache``): the per-run entries and :data:`CACHE_FILE`.
    executor : Executor, optional
        :func:`verification.harness.executors.make_executor`'s; one work item per cell.
    requirements_dir : path, optional
        Where CTL-CONV-001's criterion is read from (default: the bundled requirements).
    duration, grid, code : optional
        Tests only: a shorter run (s), other cells (:class:`MapGrid`), another source hash.
    progress : callable(str), optional
        Called with one line when the runs start.

    Returns
    -------
    dict
        The key (``format``, ``code_hash``, ``criterion``, ``min_alpha``, ``cells``), ``results``
        (one :func:`run_flight_cell` dict per cell, in ``cells`` order), ``simulations`` (runs made
        by this call), ``wall_s`` (s, this call), ``workers``, ``cached`` (read from the file),
        ``path``.
    """
    from ..harness.executors import SerialExecutor

    t0 = time.perf_counter()
    cache_dir = Path(cache_dir)
    rule = M.convergence_rule(requirements_dir)
    rule["requirements_dir"] = None if requirements_dir is None else str(requirements_dir)
    if duration is not None:
        rule["duration_s"] = float(duration)
    code = M._code_hash() if code is None else str(code)
    cells = (grid or flight_grid()).cells()
    key = _key(rule, code, cells, FLIGHT_MIN_ALPHA)
    path = cache_dir / CACHE_FILE
    doc = _read(path, key)
    if doc is not None:
        return dict(doc, cached=True, simulations=0, wall_s=time.perf_counter() - t0, path=str(path))
    settings = {"rule": rule, "cache_dir": str(cache_dir), "code": code, "min_alpha": FLIGHT_MIN_ALPHA, "flight": True}
    ex = executor or SerialExecutor()
    if progress:
        progress(
            f"{len(cells)} flight cells x {len(ladder())} runs (alpha = 1, 2) on {getattr(ex, 'workers', 1)} worker(s)"
        )
    results: list = [None] * len(cells)
    for i, res in ex.map_unordered(run_flight_cell, cells, settings):
        results[i] = res
    doc = dict(
        key,
        results=results,
        simulations=sum(r["simulations"] for r in results),
        run_wall_s=sum(r["run_wall_s"] for r in results),
        wall_s=time.perf_counter() - t0,
        workers=getattr(ex, "workers", 1),
        generated_at=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    )
    cache_dir.mkdir(parents=True, exist_ok=True)
    atomic.write_text(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return dict(doc, cached=False, path=str(path))
