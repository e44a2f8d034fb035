"""A criterion judged by its numpy twin alone: the monitor of a statistical campaign's runs.

:func:`verification.harness.monitors.evaluate` runs rtamt and the numpy twin on every run and
compares them; on one task-1 run rtamt costs about three times the loop. A statistical campaign
judges thousands of runs, so :func:`twin_evaluate` runs the twin only (the same parsed formula, the
same signals resampled to the criterion's ``sample_s``, the same vacuity and tolerance rules). The
twin is tested against rtamt operator by operator (tests/test_monitor_twin.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..trace import Trace
from .monitors import INCONCLUSIVE, PASS, Criterion, MonitorResult, _stride, _timing, judge, numpy_robustness
from .monitors import parse_formula as _parse
from .signals import compute_signal

__all__ = ["twin_evaluate"]

#: formula text -> parsed root node, per process (parsing with rtamt's parser costs ~10 ms)
_ROOTS: dict = {}


def _root(crit: Criterion):
    key = (crit.formula, crit.variables)
    r = _ROOTS.get(key)
    if r is None:
        r = _ROOTS[key] = _parse(crit.formula, crit.variables).ast.specs[-1]
    return r


def twin_evaluate(crit: Criterion, trace: Trace) -> MonitorResult:
    """Judge one run by the numpy twin of the criterion's monitor.

    Parameters
    ----------
    crit : Criterion
        A criterion without variant signals.
    trace : Trace
        The run.

    Returns
    -------
    MonitorResult
        ``robustness`` (and ``twin_robustness``) the twin's, minimum over ``[*]`` indices;
        INCONCLUSIVE for a run that did not complete, a vacuous trace, non-finite signals or a
        robustness within the criterion's tolerance.
    """
    base: dict[str, Any] = dict(unit=crit.unit, bound=crit.bound, duration_s=trace.duration())
    try:
        stride, sp = _stride(trace, crit.sample_s)
    except ValueError as exc:
        return MonitorResult(INCONCLUSIVE, reason=str(exc), **base)
    status = str(trace.meta.get("status", "ok"))
    cols = {}
    for var, ref in crit.signals:
        if ref.variant:
            return MonitorResult(INCONCLUSIVE, reason=f"variant signal {ref}: not judged by the twin alone", **base)
        try:
            x = np.asarray(compute_signal(ref, trace), dtype=float)[::stride]
        except KeyError as exc:
            return MonitorResult(INCONCLUSIVE, reason=f"signal {ref}: {exc}", **base)
        cols[var] = x.reshape(len(x), -1)
    n = len(next(iter(cols.values())))
    if n < 2:
        return MonitorResult(INCONCLUSIVE, reason=f"{n} sample(s): too short to monitor", **base)
    if not all(np.all(np.isfinite(x)) for x in cols.values()):
        return MonitorResult(INCONCLUSIVE, reason="non-finite signal values", **base)
    ks = {x.shape[1] for x in cols.values() if x.shape[1] != 1}
    if len(ks) > 1:
        return MonitorResult(INCONCLUSIVE, reason=f"[*] signals of different sizes {sorted(ks)}", **base)
    k = ks.pop() if ks else 1
    root = _root(crit)
    per, viol, settle, margin = [], [], [], []
    for j in range(k):
        d = {v: (x[:, j] if x.shape[1] > 1 else x[:, 0]) for v, x in cols.items()}
        res: dict = {}
        per.append(float(numpy_robustness(root, d, sp, res)[0]))
        ts, tm, fv = _timing(root, res, sp)
        settle.append(ts)
        margin.append(tm)
        viol.append(fv)
    worst = int(np.argmin(per))
    r = min(per)
    out = MonitorResult(PASS, r, per, worst, twin_robustness=r, **base)
    duration = float(trace.t[-1] - trace.t[0])
    return judge(out, crit, type(root).__name__, settle, margin, viol, status, duration)
