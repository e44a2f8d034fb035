"""compare.md's findings as data: which findings the numbers of the runs (and of the robustness
map, when one ran) support, each a :class:`Finding` (an id and its numbers). The wording of every
id lives in one place, :mod:`.finding_text`.

The thresholds that choose a finding are module constants (stated again in compare.md):

- :data:`SINGULAR_RATIO`: the coupling counts as near-singular before a divergence when the
  smallest sigma_min before it is below this fraction of the largest sigma_min of the run;
- :data:`CANCEL_RESIDUAL`: a controller cancels the joint disturbance at its source when
  rms(tau + tau_dist) / rms(tau_dist) is at most this (0 = exactly, 1 = not at all);
- :data:`JOINT_RATE_LIMIT`: the SSRMS joint-rate limit, rad/s; active joints "wind up" when a
  diverging run exceeds it;
- :data:`REACH_AGREE`: measured and predicted reaching times agree within this fraction;
- :data:`PEAK_SPREAD`: torque peaks are "set by the cancellation rather than by eta" when their
  spread over the runs of a task is below this fraction of the largest;
- :data:`CLIP_NEAR`: a map cell is bounded by the torque clip when its alpha* bracket reaches
  this fraction of its clip scale.

A *span* below is ``(min, max)`` of the values that are not None, or None when there are none.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "SINGULAR_RATIO",
    "CANCEL_RESIDUAL",
    "JOINT_RATE_LIMIT",
    "REACH_AGREE",
    "PEAK_SPREAD",
    "CLIP_NEAR",
    "MAP_PAIRS",
    "STUDY_IDS",
    "MAP_IDS",
    "Finding",
    "study_finding_data",
    "map_finding_data",
]

SINGULAR_RATIO = 0.1
CANCEL_RESIDUAL = 0.5
JOINT_RATE_LIMIT = 0.07
REACH_AGREE = 0.25
PEAK_SPREAD = 0.25
#: a cell whose bracket reaches this fraction of its clip scale is limited by the torque clip
CLIP_NEAR = 0.98
#: (better, reference) controller pairs the map compares: the paper's claim is that the first,
#: with a smaller eta, does at least as well as the second
MAP_PAIRS = (
    ("t1-aftsmc-0.1", "t1-tsmc-1.5"),
    ("t1-aftsmc-0.3", "t1-tsmc-1.5"),
    ("t1-aftsmc-0.1", "t1-tsmc-0.1"),
    ("t2-aftsmc-0.05", "t2-tsmc-1.0"),
    ("t2-aftsmc-0.3", "t2-tsmc-1.0"),
)

#: every id :func:`study_finding_data` can return
STUDY_IDS = (
    "task1-outcome",
    "reach-none",
    "reach-agrees",
    "reach-off",
    "joints-wind-up",
    "joints-below-rate-limit",
    "coupling-near-singular",
    "coupling-not-singular",
    "cancels-disturbance",
    "does-not-cancel",
    "cancels-in-some-runs",
    "disturbance-drives-divergence",
    "disturbance-free-converge-too",
    "model-error-alone-fails",
    "task2-outcome",
    "peaks-set-by-cancellation",
    "peaks-set-by-eta",
    "task2-excursions",
)
#: every id :func:`map_finding_data` can return
MAP_IDS = (
    "pair-ordering-holds",
    "pair-ordering-reversed",
    "pair-ordering-mixed",
    "study-level-met",
    "non-interval-cells",
    "half-alpha-holds-everywhere",
    "observer-effect",
    "torque-clip-bounds-alpha",
)


@dataclass(frozen=True)
class Finding:
    """One finding: ``id`` (one of :data:`STUDY_IDS` or :data:`MAP_IDS`) and the numbers it rests on.

    ``numbers`` maps names to plain values (floats, ints, strings, spans, lists of those); study
    findings carry ``task`` (1 or 2), the bullet of compare.md they belong to.
    """

    id: str
    numbers: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Any:
        return self.numbers[name]

    def as_dict(self) -> dict:
        """``{"id": ..., **numbers}``."""
        return {"id": self.id, **self.numbers}


def _span(vals):
    vals = [v for v in vals if v is not None]
    return (min(vals), max(vals)) if vals else None


# =============================================================================== the study
def _reach(t1) -> Finding:
    from controller_fmu.sliding import reaching_time

    pairs = []
    for r in t1:
        if r["eta"] is None:
            continue
        p = r["scenario"]["params"]
        for c in r["reaching"]:
            if c["t_r"] is None or c["s0"] <= float(p.get("b", 0.03)):
                continue
            pr = float(reaching_time(r["eta"], float(p.get("k", 0.1)), c["s0"], float(p.get("b", 0.03))))
            pairs.append((c["t_r"], pr))
    if not pairs:
        return Finding("reach-none", {"task": 1})
    t = _span([m for m, _ in pairs])
    dev = max(abs(m - p) / max(p, 1e-3) for m, p in pairs)
    if dev <= REACH_AGREE:
        return Finding("reach-agrees", {"task": 1, "t_r_s": t, "max_deviation": dev, "agree": REACH_AGREE})
    slow = sum(1 for m, p in pairs if m > p)
    return Finding(
        "reach-off", {"task": 1, "t_r_s": t, "max_deviation": dev, "n_slower": slow, "n_channels": len(pairs)}
    )


def _cancel(runs, task: int, diverged: bool):
    """Whether the runs cancel the joint disturbance at its source (by rms(tau + tau_dist)/rms(tau_dist))."""
    res = [(r, r["residual_after_cancel"]) for r in runs if r["residual_after_cancel"] is not None]
    if not res:
        return None
    vals = [v for _, v in res]
    common = {"task": task, "residual": _span(vals)}
    if max(vals) <= CANCEL_RESIDUAL:
        return Finding("cancels-disturbance", {**common, "threshold": CANCEL_RESIDUAL, "anchor": task == 2})
    if min(vals) > CANCEL_RESIDUAL:
        return Finding("does-not-cancel", {**common, "diverged": diverged})
    return Finding(
        "cancels-in-some-runs",
        {
            **common,
            "threshold": CANCEL_RESIDUAL,
            "cancel": [(r["label"], v) for r, v in res if v <= CANCEL_RESIDUAL],
            "do_not": [(r["label"], v) for r, v in res if v > CANCEL_RESIDUAL],
        },
    )


def _task1(t1, sup0) -> list[Finding]:
    div = [r for r in t1 if r["diverged_at_s"] is not None]
    conv = [r for r in t1 if r["converged"]]
    F = [
        Finding(
            "task1-outcome",
            {
                "task": 1,
                "n_runs": len(t1),
                "n_converged": len(conv),
                "n_diverged": len(div),
                "diverged_at_s": _span([r["diverged_at_s"] for r in div]),
            },
        ),
        _reach(t1),
    ]
    if div:
        rate = max(r["max_active_rate_rad_s"] for r in div)
        exc = _span([r["max_active_excursion_deg"] for r in div])
        if rate > JOINT_RATE_LIMIT:
            F.append(
                Finding(
                    "joints-wind-up",
                    {
                        "task": 1,
                        "excursion_deg": exc,
                        "max_rate_rad_s": rate,
                        "rate_over_limit": rate / JOINT_RATE_LIMIT,
                        "limit_rad_s": JOINT_RATE_LIMIT,
                        "base_turn_deg": _span([r["max_base_att_before_divergence_deg"] for r in div]),
                    },
                )
            )
        else:
            F.append(
                Finding(
                    "joints-below-rate-limit",
                    {"task": 1, "excursion_deg": exc, "max_rate_rad_s": rate, "limit_rad_s": JOINT_RATE_LIMIT},
                )
            )
        sm = [
            (r["sigma_min_before_divergence"], r["sigma_min_range"][1])
            for r in div
            if r["sigma_min_before_divergence"] is not None and r["sigma_min_range"][1]
        ]
        if sm:
            ratio = min(a / b for a, b in sm)
            lo = min(a for a, _ in sm)
            if ratio < SINGULAR_RATIO:
                F.append(
                    Finding(
                        "coupling-near-singular",
                        {"task": 1, "sigma_min": lo, "ratio": ratio, "threshold": SINGULAR_RATIO},
                    )
                )
            else:
                F.append(Finding("coupling-not-singular", {"task": 1, "sigma_min": lo, "ratio": ratio}))
    c = _cancel(t1, 1, bool(div))
    if c:
        F.append(c)
    if sup0:
        c0 = [r for r in sup0 if r["converged"]]
        if len(c0) == len(sup0) and div:
            F.append(
                Finding(
                    "disturbance-drives-divergence",
                    {
                        "task": 1,
                        "n_runs": len(sup0),
                        "excursion_deg": _span([r["max_active_excursion_deg"] for r in sup0]),
                    },
                )
            )
        elif len(c0) == len(sup0):
            F.append(Finding("disturbance-free-converge-too", {"task": 1, "n_runs": len(sup0)}))
        else:
            F.append(
                Finding(
                    "model-error-alone-fails",
                    {
                        "task": 1,
                        "n_runs": len(sup0),
                        "n_converged": len(c0),
                        "converged": [r["label"] for r in c0],
                    },
                )
            )
    return F


def _task2(t2) -> list[Finding]:
    comp = [r for r in t2 if r["completes"]]
    div = [r for r in t2 if r["diverged_at_s"] is not None]
    F = [
        Finding(
            "task2-outcome",
            {
                "task": 2,
                "n_runs": len(t2),
                "n_complete": len(comp),
                "n_diverged": len(div),
                "diverged_at_s": _span([r["diverged_at_s"] for r in div]),
            },
        )
    ]
    sm = [r for r in t2 if r["eta"] is not None]
    res = [r["residual_after_cancel"] for r in sm if r["residual_after_cancel"] is not None]
    c = _cancel(t2, 2, bool(div))
    if c:
        F.append(c)
    if len(sm) > 1:
        pk = [r["peak_abs_torque_Nm"] for r in sm]
        spread = (max(pk) - min(pk)) / max(pk) if max(pk) > 0 else 0.0
        nums = {"task": 2, "peak_Nm": _span(pk), "eta": _span([r["eta"] for r in sm]), "spread": spread}
        if spread < PEAK_SPREAD and res and max(res) <= CANCEL_RESIDUAL:
            F.append(Finding("peaks-set-by-cancellation", nums))
        else:
            F.append(Finding("peaks-set-by-eta", nums))
    F.append(
        Finding(
            "task2-excursions",
            {
                "task": 2,
                "excursion_deg": _span([r["max_active_excursion_deg"] for r in t2]),
                "base_att_err_deg": _span([r["max_base_att_err_deg"] for r in t2]),
            },
        )
    )
    return F


def study_finding_data(runs, H) -> list[Finding]:
    """The findings of the headline runs ``H`` (``runs``: every run, for the disturbance-free ones),
    task 1's first, in the order compare.md states them."""
    t1 = [r for r in H if r["task"] == 1]
    t2 = [r for r in H if r["task"] == 2]
    sup0 = [r for r in runs if r.get("dist_scale", 1.0) == 0.0]
    return (_task1(t1, sup0) if t1 else []) + (_task2(t2) if t2 else [])


# =============================================================================== the map
def _alpha(c):
    """(value, exact): alpha* or the bracket's top for an at_top cell (exact False)."""
    if c is None:
        return None, True
    if c["at_top"]:
        return float(c["alpha_bracket"][0]), False
    return (None if c["alpha_star"] is None else float(c["alpha_star"])), True


def _ratio(a, ea, b, eb) -> dict:
    """alpha*_better / alpha*_ref as data: ``kind`` is "exact", "at-least", "at-most" (a bracket's
    top hides one side), "both-top" (ratio None), "ref-no-margin" or "no-margin" (the reference's
    alpha* is 0, ratio None)."""
    if b == 0.0:
        return {"kind": "ref-no-margin" if a > 0 else "no-margin", "ratio": None}
    r = a / b
    kind = {(True, True): "exact", (False, True): "at-least", (True, False): "at-most", (False, False): "both-top"}
    return {"kind": kind[(ea, eb)], "ratio": None if not (ea or eb) else r}


def _compare(a, ea, b, eb):
    """True if a >= b for sure, False if a < b for sure, None when the top hides it."""
    if ea and eb:
        return a >= b
    if not ea and eb:  # a >= top value
        return True if a >= b else None
    if ea and not eb:  # b >= top value
        return False if a < b else None
    return None


def _where(c, labels) -> dict:
    return {"label": labels[c["key"]], "shape": c["shape"], "base": c["base"], "frequency_Hz": c["frequency_Hz"]}


def map_finding_data(doc: dict) -> list[Finding]:
    """The findings of map.json: where each better/reference pair's ordering holds and by how much,
    the study level per base, the non-interval cells, the observer's effect and the torque clip."""
    cells = [c for c in doc.get("cells", []) if c is not None]
    if not cells:
        return []
    idx = {(c["key"], c["observer_gain"], c["shape"], c["base"], c["frequency_Hz"]): c for c in cells}
    labels = {c["key"]: f"{c['controller']} η={c['eta']:g}" for c in cells}
    F = []
    groups = sorted({(c["observer_gain"], c["shape"], c["base"]) for c in cells})
    for better, ref in MAP_PAIRS:
        if better not in labels or ref not in labels:
            continue
        for g, shape, base in groups:
            fs = sorted(
                {
                    c["frequency_Hz"]
                    for c in cells
                    if c["key"] in (better, ref)
                    and c["observer_gain"] == g
                    and c["shape"] == shape
                    and c["base"] == base
                }
            )
            yes: list = []
            no: list = []
            unk: list = []
            ratios: list = []
            for f in fs:
                cb, cr = idx.get((better, g, shape, base, f)), idx.get((ref, g, shape, base, f))
                (a, ea), (b, eb) = _alpha(cb), _alpha(cr)
                if a is None or b is None:
                    continue
                ok = _compare(a, ea, b, eb)
                (yes if ok else no if ok is False else unk).append(f)
                ratios.append({"frequency_Hz": f, **_ratio(a, ea, b, eb)})
            if not (yes or no or unk):
                continue
            fid = (
                "pair-ordering-holds"
                if yes and not no and not unk
                else "pair-ordering-reversed"
                if no and not yes and not unk
                else "pair-ordering-mixed"
            )
            F.append(
                Finding(
                    fid,
                    {
                        "better": better,
                        "reference": ref,
                        "better_label": labels[better],
                        "reference_label": labels[ref],
                        "shape": shape,
                        "base": base,
                        "observer_gain": g,
                        "holds_Hz": yes,
                        "reversed_Hz": no,
                        "undecided_Hz": unk,
                        "ratios": ratios,
                    },
                )
            )
    for base in sorted({c["base"] for c in cells}):
        sel = [c for c in cells if c["base"] == base]
        held = [c for c in sel if c["at_top"] or (c["alpha_star"] is not None and c["alpha_star"] >= 1.0)]
        zero = [c for c in sel if c["alpha_star"] == 0.0]
        F.append(
            Finding(
                "study-level-met", {"base": base, "n_met": len(held), "n_cells": len(sel), "n_no_margin": len(zero)}
            )
        )
    # a cell with alpha* = 0 fails at alpha = 0: its run at 0.5 alpha* is that run, and it has no
    # margin (counted above), not a set of scales that is not an interval
    margin = [c for c in cells if c["alpha_star"] != 0.0]
    odd = [c for c in margin if c.get("holds_at_half_alpha") is False]
    if odd:
        F.append(Finding("non-interval-cells", {"n_cells": len(cells), "cells": [_where(c, labels) for c in odd]}))
    elif all("holds_at_half_alpha" in c for c in cells):
        n_zero = len(cells) - len(margin)
        F.append(Finding("half-alpha-holds-everywhere", {"n_cells": len(margin), "n_no_margin": n_zero}))
    gains = sorted({c["observer_gain"] for c in cells})
    if len(gains) > 1 and gains[0] == 0.0:
        for g in gains[1:]:
            F.append(_observer(cells, idx, g, labels))
    clip = _clip(cells)
    if clip:
        F.append(clip)
    return F


def _observer(cells, idx, g, labels) -> Finding:
    """The observer at gain ``g`` against the same cell without it: counts, the lowered cells
    (each with alpha* off and on as ``(value, exact)``) and the span and median of the ratios."""
    up = same = 0
    down, ratios = [], []
    for c, o in _observer_pairs(cells, idx, g):
        (o_a, o_e), (c_a, c_e) = _alpha(o), _alpha(c)
        cmp_, back = _compare(o_a, o_e, c_a, c_e), _compare(c_a, c_e, o_a, o_e)
        if cmp_ and back:
            same += 1
        elif cmp_:
            up += 1
        elif cmp_ is False:
            down.append({**_where(c, labels), "alpha_off": _alpha(c), "alpha_on": _alpha(o)})
        if o_e and c_e and o_a is not None and c_a:  # both numbers, the reference > 0
            ratios.append(o_a / c_a)
    return Finding(
        "observer-effect",
        {
            "observer_gain": g,
            "n_raised": up,
            "n_lowered": len(down),
            "n_unchanged": same,
            "lowered": down,
            "ratio": _span(ratios),
            "ratio_median": float(np.median(ratios)) if ratios else None,
        },
    )


def _observer_pairs(cells, idx, g):
    for c in cells:
        if c["observer_gain"] == 0.0:
            o = idx.get((c["key"], g, c["shape"], c["base"], c["frequency_Hz"]))
            if o is not None:
                yield c, o


def _clip(cells):
    """Cells whose alpha* sits at the scale where the disturbance alone needs the whole torque clip."""
    at = [
        c
        for c in cells
        if c.get("clip_alpha")
        and not c["at_top"]
        and c["alpha_star"] is not None
        and c["alpha_bracket"][1] >= CLIP_NEAR * c["clip_alpha"]
    ]
    if not at:
        return None
    per_gain = []
    for g in sorted({c["observer_gain"] for c in at}):
        per_f = Counter(c["frequency_Hz"] for c in at if c["observer_gain"] == g)
        per_gain.append(
            {
                "observer_gain": g,
                "n_at_clip": sum(per_f.values()),
                "n_cells": sum(1 for c in cells if c["observer_gain"] == g),
                "per_frequency": sorted(per_f.items()),
            }
        )
    return Finding(
        "torque-clip-bounds-alpha",
        {"clip_alpha": sorted({round(c["clip_alpha"], 3) for c in at}), "near": CLIP_NEAR, "per_gain": per_gain},
    )
