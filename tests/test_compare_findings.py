"""compare.md's findings are chosen by the numbers: synthetic results that invert each finding
change which findings come out (their ids) and the numbers they carry, checked against values
computed here from the synthetic inputs (verification/study/findings.py). The wording of every
id is tested once, by :func:`test_every_finding_states_its_numbers` (verification/study/finding_text.py).
"""

import re
from collections import Counter

import numpy as np
import pytest

from verification.study.finding_text import TEMPLATES, map_findings, render, study_findings
from verification.study.findings import (
    CANCEL_RESIDUAL,
    CLIP_NEAR,
    JOINT_RATE_LIMIT,
    MAP_IDS,
    REACH_AGREE,
    SINGULAR_RATIO,
    STUDY_IDS,
    map_finding_data,
    study_finding_data,
)
from verification.study.markdown import map_section


def _run(
    key="t1-tsmc-1.5",
    task=1,
    eta=1.5,
    *,
    converged=False,
    diverged=12.0,
    rate=0.5,
    sigma=(0.02, 0.5),
    residual=1.2,
    dist_scale=1.0,
    t_r=0.2,
    s0=0.05,
    peak=3000.0,
    excursion=80.0,
):
    return {
        "key": key,
        "label": f"task {task} X η={eta}",
        "task": task,
        "eta": eta,
        "controller": "TSMC",
        "converged": converged,
        "completes": converged,
        "diverged_at_s": diverged,
        "dist_scale": dist_scale,
        "max_active_rate_rad_s": rate,
        "max_active_excursion_deg": excursion,
        "max_base_att_before_divergence_deg": 30.0,
        "max_base_att_err_deg": 0.01,
        "sigma_min_before_divergence": sigma[0] if diverged is not None else None,
        "sigma_min_range": [sigma[0], sigma[1]],
        "residual_after_cancel": residual,
        "peak_abs_torque_Nm": peak,
        "headline": dist_scale == 1.0,
        "reaching": [{"channel": 0, "s0": s0, "t_r": t_r, "e_r": 0.3, "t_eps": 15.0}],
        "scenario": {"params": {"k": 0.1, "b": 0.03}},
    }


def _data(H, sup=()):
    return study_finding_data(list(H) + list(sup), list(H))


def _ids(F):
    return [f.id for f in F]


def _one(F, fid):
    (f,) = [f for f in F if f.id == fid]
    return f


def test_windup_only_when_the_rates_exceed_the_limit():
    runs = [_run("a", rate=10 * JOINT_RATE_LIMIT, excursion=80.0), _run("b", rate=3 * JOINT_RATE_LIMIT, excursion=95.0)]
    F = _data(runs)
    assert "joints-wind-up" in _ids(F) and "joints-below-rate-limit" not in _ids(F)
    w = _one(F, "joints-wind-up")
    assert w["max_rate_rad_s"] == 10 * JOINT_RATE_LIMIT
    assert w["rate_over_limit"] == pytest.approx(10.0)
    assert w["excursion_deg"] == (80.0, 95.0) and w["base_turn_deg"] == (30.0, 30.0)
    F = _data([_run(rate=0.5 * JOINT_RATE_LIMIT)])
    assert "joints-below-rate-limit" in _ids(F) and "joints-wind-up" not in _ids(F)
    assert _one(F, "joints-below-rate-limit")["max_rate_rad_s"] == 0.5 * JOINT_RATE_LIMIT
    # no divergence: nothing about the joints before one
    F = _data([_run(converged=True, diverged=None, rate=10 * JOINT_RATE_LIMIT)])
    assert not {"joints-wind-up", "joints-below-rate-limit"} & set(_ids(F))


def test_singularity_claim_follows_sigma_min():
    lo = 0.5 * SINGULAR_RATIO * 0.5
    F = _data([_run("a", sigma=(lo, 0.5)), _run("b", sigma=(0.3, 0.4))])
    assert "coupling-near-singular" in _ids(F) and "coupling-not-singular" not in _ids(F)
    f = _one(F, "coupling-near-singular")
    assert f["sigma_min"] == lo and f["ratio"] == pytest.approx(min(lo / 0.5, 0.3 / 0.4))
    F = _data([_run(sigma=(0.4, 0.5))])
    assert "coupling-not-singular" in _ids(F) and "coupling-near-singular" not in _ids(F)
    assert _one(F, "coupling-not-singular")["ratio"] == pytest.approx(0.8)
    # no divergence: no claim about the coupling before one
    F = _data([_run(converged=True, diverged=None)])
    assert not any(i.startswith("coupling") for i in _ids(F))
    o = _one(F, "task1-outcome")
    assert (o["n_runs"], o["n_converged"], o["n_diverged"], o["diverged_at_s"]) == (1, 1, 0, None)


def test_cancellation_claim_follows_the_residual():
    F = _data([_run(residual=2 * CANCEL_RESIDUAL + 0.5)])
    f = _one(F, "does-not-cancel")
    assert f["diverged"] and f["residual"] == (2 * CANCEL_RESIDUAL + 0.5,) * 2
    F = _data([_run("a", residual=0.5 * CANCEL_RESIDUAL), _run("b", residual=0.1)])
    f = _one(F, "cancels-disturbance")
    assert f["residual"] == (0.1, 0.5 * CANCEL_RESIDUAL) and not f["anchor"]
    assert "does-not-cancel" not in _ids(F)
    F = _data([_run("a", residual=0.1), _run("b", residual=1.5)])
    f = _one(F, "cancels-in-some-runs")
    assert f["cancel"] == [("task 1 X η=1.5", 0.1)] and f["do_not"] == [("task 1 X η=1.5", 1.5)]
    assert not {"cancels-disturbance", "does-not-cancel"} & set(_ids(F))
    F = _data([_run(residual=None)])
    assert not any("cancel" in i for i in _ids(F))


def test_disturbance_driven_only_when_the_disturbance_free_runs_converge():
    sup_ok = [_run(converged=True, diverged=None, dist_scale=0.0, excursion=7.0)]
    sup_bad = [_run(converged=False, diverged=5.0, dist_scale=0.0), _run(converged=True, diverged=None, dist_scale=0.0)]
    f = _one(_data([_run()], sup_ok), "disturbance-drives-divergence")
    assert f["n_runs"] == 1 and f["excursion_deg"] == (7.0, 7.0)
    F = _data([_run()], sup_bad)
    f = _one(F, "model-error-alone-fails")
    assert "disturbance-drives-divergence" not in _ids(F)
    assert (f["n_converged"], f["n_runs"], f["converged"]) == (1, 2, ["task 1 X η=1.5"])
    F = _data([_run(converged=True, diverged=None)], sup_ok)
    assert "disturbance-free-converge-too" in _ids(F) and "disturbance-drives-divergence" not in _ids(F)
    assert not any(i.startswith(("disturbance", "model-error")) for i in _ids(_data([_run()])))


def test_reaching_agreement_is_measured():
    from controller_fmu.sliding import reaching_time

    pred = float(reaching_time(1.5, 0.1, 0.05, 0.03))
    f = _one(_data([_run(t_r=pred)]), "reach-agrees")
    assert f["t_r_s"] == (pred, pred) and f["max_deviation"] == pytest.approx(0.0, abs=1e-12)
    f = _one(_data([_run(t_r=(1 + 0.5 * REACH_AGREE) * pred)]), "reach-agrees")
    assert f["max_deviation"] == pytest.approx(0.5 * REACH_AGREE)
    F = _data([_run("a", t_r=3 * pred), _run("b", t_r=0.5 * pred)])
    f = _one(F, "reach-off")
    assert "reach-agrees" not in _ids(F)
    assert f["max_deviation"] == pytest.approx(2.0) and (f["n_slower"], f["n_channels"]) == (1, 2)
    assert f["t_r_s"] == (0.5 * pred, 3 * pred)
    # inside the boundary layer from the start, or never reached: nothing to compare
    assert "reach-none" in _ids(_data([_run(s0=0.01)])) and "reach-none" in _ids(_data([_run(t_r=None)]))


def test_task2_findings_follow_the_numbers():
    a = _run("t2-aftsmc-0.05", 2, 0.05, converged=True, diverged=None, residual=0.1, peak=30.0, excursion=4.0)
    b = _run("t2-tsmc-1.0", 2, 1.0, converged=True, diverged=None, residual=0.1, peak=31.0, excursion=9.0)
    F = _data([a, b])
    assert [f["task"] for f in F] == [2] * len(F)
    assert _one(F, "cancels-disturbance")["anchor"]
    f = _one(F, "peaks-set-by-cancellation")
    assert f["spread"] == pytest.approx(1.0 / 31.0) and f["peak_Nm"] == (30.0, 31.0) and f["eta"] == (0.05, 1.0)
    o = _one(F, "task2-outcome")
    assert (o["n_complete"], o["n_runs"], o["n_diverged"]) == (2, 2, 0)
    assert _one(F, "task2-excursions")["excursion_deg"] == (4.0, 9.0)
    F = _data([a, dict(b, peak_abs_torque_Nm=100.0)])
    assert "peaks-set-by-cancellation" not in _ids(F)
    assert _one(F, "peaks-set-by-eta")["spread"] == pytest.approx(0.7)
    F = _data([dict(a, residual_after_cancel=2.0), dict(b, residual_after_cancel=2.0, completes=False)])
    assert "does-not-cancel" in _ids(F) and "cancels-disturbance" not in _ids(F)
    assert "peaks-set-by-eta" in _ids(F)  # small spread, but no cancellation to set the peaks
    assert _one(F, "task2-outcome")["n_complete"] == 1
    # one sliding-mode run: no statement about the peaks over eta
    assert not any(i.startswith("peaks") for i in _ids(_data([a])))


def test_tasks_come_in_order_and_only_when_run():
    t1, t2 = _run(), _run("t2-tsmc-1.0", 2, 1.0, converged=True, diverged=None)
    F = _data([t2, t1])
    tasks = [f["task"] for f in F]
    assert tasks == sorted(tasks) and set(tasks) == {1, 2}
    assert {f["task"] for f in _data([t2])} == {2}
    assert study_finding_data([], []) == []


# --------------------------------------------------------------------------- the map
def _cell(key, alpha, *, task=1, at_top=False, f=0.2, base="free-flyer", shape="equal", g=0.0):
    law, eta = key.split("-")[1].upper(), float(key.split("-")[2])
    return {
        "key": key,
        "task": task,
        "controller": law,
        "eta": eta,
        "observer_gain": g,
        "shape": shape,
        "base": base,
        "frequency_Hz": f,
        "alpha_star": None if at_top else alpha,
        "alpha_bracket": [64.0, None] if at_top else [alpha, alpha * 1.001],
        "at_top": at_top,
        "peak_at_half_alpha_Nm": 100.0,
        "peak_alpha": 32.0 if at_top else 0.5 * alpha,
        "runs": [],
    }


def _doc(cells):
    return {
        "schema": "freeswing-robustness-map/1",
        "cells": cells,
        "simulations": 1,
        "cached_runs": 0,
        "wall_time_s": 1.0,
        "workers": 1,
        "complete": True,
        "criterion": {"uid": "CTL-CONV-001", "tol_deg": 0.5, "dwell_s": 5.0, "T_s": 20.0, "duration_s": 25.0},
        "alpha_rule": {"ALPHA_MAX": 64.0, "ALPHA_RTOL": 1e-3},
        "shapes": {"equal": "e", "shoulder": "s"},
        "bases": {"free-flyer": "ssrms7.xml"},
    }


def _mdata(cells):
    return map_finding_data(_doc(cells))


def test_map_ordering_follows_alpha_star():
    good = [
        _cell("t1-aftsmc-0.1", 0.6, f=0.1),
        _cell("t1-tsmc-1.5", 0.2, f=0.1),
        _cell("t1-aftsmc-0.1", 0.5, f=1.0),
        _cell("t1-tsmc-1.5", 0.25, f=1.0),
    ]
    F = _mdata(good)
    f = _one(F, "pair-ordering-holds")
    assert not {"pair-ordering-reversed", "pair-ordering-mixed"} & set(_ids(F))
    assert (f["better"], f["reference"], f["better_label"], f["reference_label"]) == (
        "t1-aftsmc-0.1",
        "t1-tsmc-1.5",
        "AFTSMC η=0.1",
        "TSMC η=1.5",
    )
    assert f["holds_Hz"] == [0.1, 1.0] and f["reversed_Hz"] == [] and f["undecided_Hz"] == []
    assert [(r["frequency_Hz"], r["kind"]) for r in f["ratios"]] == [(0.1, "exact"), (1.0, "exact")]
    assert [r["ratio"] for r in f["ratios"]] == pytest.approx([0.6 / 0.2, 0.5 / 0.25])
    bad = [dict(good[0], alpha_star=0.1), good[1], dict(good[2], alpha_star=0.1), good[3]]
    F = _mdata(bad)
    f = _one(F, "pair-ordering-reversed")
    assert "pair-ordering-holds" not in _ids(F) and f["reversed_Hz"] == [0.1, 1.0]
    F = _mdata([good[0], good[1], dict(good[2], alpha_star=0.1), good[3]])
    f = _one(F, "pair-ordering-mixed")
    assert f["holds_Hz"] == [0.1] and f["reversed_Hz"] == [1.0]
    # a pair the map did not run, or a reference with no margin
    assert not any(i.startswith("pair") for i in _ids(_mdata(good[:1])))
    f = _one(_mdata([good[0], dict(good[1], alpha_star=0.0)]), "pair-ordering-holds")
    assert f["ratios"] == [{"frequency_Hz": 0.1, "kind": "ref-no-margin", "ratio": None}]


def test_map_at_top_is_never_a_number():
    F = _mdata([_cell("t1-aftsmc-0.1", None, at_top=True), _cell("t1-tsmc-1.5", 0.5)])
    f = _one(F, "pair-ordering-holds")
    assert f["ratios"] == [{"frequency_Hz": 0.2, "kind": "at-least", "ratio": 64.0 / 0.5}]
    assert "≥ 128" in " ".join(
        map_findings(_doc([_cell("t1-aftsmc-0.1", None, at_top=True), _cell("t1-tsmc-1.5", 0.5)]))
    )
    md = map_section(_doc([_cell("t1-aftsmc-0.1", None, at_top=True), _cell("t1-tsmc-1.5", 0.5)]))
    assert "≥ 64" in md or ">= 64" in md
    f = _one(_mdata([_cell("t1-aftsmc-0.1", 0.5), _cell("t1-tsmc-1.5", None, at_top=True)]), "pair-ordering-reversed")
    assert f["ratios"][0]["kind"] == "at-most"
    F = _mdata([_cell("t1-aftsmc-0.1", None, at_top=True), _cell("t1-tsmc-1.5", None, at_top=True)])
    f = _one(F, "pair-ordering-mixed")
    assert f["undecided_Hz"] == [0.2] and f["holds_Hz"] == []
    assert f["ratios"] == [{"frequency_Hz": 0.2, "kind": "both-top", "ratio": None}]


@pytest.mark.parametrize("alpha, met", [(1.5, 1), (1.0, 1), (0.5, 0), (0.0, 0)])
def test_map_study_level(alpha, met):
    F = _mdata([_cell("t1-tsmc-1.5", alpha), _cell("t1-tsmc-1.5", None, at_top=True, base="station")])
    per_base = {f["base"]: f for f in F if f.id == "study-level-met"}
    assert (per_base["free-flyer"]["n_met"], per_base["free-flyer"]["n_cells"]) == (met, 1)
    assert per_base["free-flyer"]["n_no_margin"] == (1 if alpha == 0.0 else 0)
    assert (per_base["station"]["n_met"], per_base["station"]["n_no_margin"]) == (1, 0)


def test_map_non_interval_cells_are_named():
    c1, c2 = _cell("t1-tsmc-1.5", 0.5), _cell("t1-aftsmc-0.1", 0.6)
    F = _mdata([dict(c1, holds_at_half_alpha=True), dict(c2, holds_at_half_alpha=True)])
    assert _one(F, "half-alpha-holds-everywhere")["n_cells"] == 2 and "non-interval-cells" not in _ids(F)
    F = _mdata([dict(c1, holds_at_half_alpha=False), dict(c2, holds_at_half_alpha=True)])
    f = _one(F, "non-interval-cells")
    assert "half-alpha-holds-everywhere" not in _ids(F) and f["n_cells"] == 2
    assert f["cells"] == [{"label": "TSMC η=1.5", "shape": "equal", "base": "free-flyer", "frequency_Hz": 0.2}]
    # a cell with no margin (alpha* = 0) fails its run at 0.5 alpha* = 0 by definition: not named
    c0 = _cell("t1-tsmc-0.1", 0.0)
    F = _mdata([dict(c0, holds_at_half_alpha=False), dict(c2, holds_at_half_alpha=True)])
    f = _one(F, "half-alpha-holds-everywhere")
    assert "non-interval-cells" not in _ids(F) and (f["n_cells"], f["n_no_margin"]) == (1, 1)
    assert "(1 cell with α* = 0 left out" in render(f)
    # cells without the check: neither finding
    F = _mdata([dict(c1, holds_at_half_alpha=True), c2])
    assert not {"half-alpha-holds-everywhere", "non-interval-cells"} & set(_ids(F))


def test_map_clip_finding_only_where_alpha_star_reaches_the_clip_scale():
    at_clip = dict(_cell("t1-tsmc-1.5", 53.45, g=62.8, f=0.02), clip_alpha=53.5)
    below = dict(_cell("t1-aftsmc-0.1", 5.3, g=62.8, f=1.04), clip_alpha=53.5)
    assert at_clip["alpha_bracket"][1] >= CLIP_NEAR * 53.5 > below["alpha_bracket"][1]
    f = _one(_mdata([at_clip, below]), "torque-clip-bounds-alpha")
    assert f["clip_alpha"] == [53.5] and f["near"] == CLIP_NEAR
    assert f["per_gain"] == [{"observer_gain": 62.8, "n_at_clip": 1, "n_cells": 2, "per_frequency": [(0.02, 1)]}]
    # the same cells with alpha* well below the clip scale: no such finding
    F = _mdata([dict(at_clip, alpha_star=20.0, alpha_bracket=[20.0, 20.02]), below])
    assert "torque-clip-bounds-alpha" not in _ids(F)
    # a cell that holds to the top is never "at the clip"
    F = _mdata([dict(_cell("t2-tsmc-1.0", None, task=2, at_top=True), clip_alpha=60.0)])
    assert "torque-clip-bounds-alpha" not in _ids(F)


def test_map_observer_counts_and_ratios_follow_the_data():
    off = [_cell("t1-tsmc-1.5", 1.0, f=0.1), _cell("t1-tsmc-1.5", 2.0, f=1.0), _cell("t1-tsmc-1.5", 3.0, f=2.0)]
    on = [
        _cell("t1-tsmc-1.5", 30.0, f=0.1, g=62.8),
        _cell("t1-tsmc-1.5", 1.0, f=1.0, g=62.8),
        _cell("t1-tsmc-1.5", 3.0, f=2.0, g=62.8),
    ]
    f = _one(_mdata(off + on), "observer-effect")
    assert (f["observer_gain"], f["n_raised"], f["n_lowered"], f["n_unchanged"]) == (62.8, 1, 1, 1)
    ratios = [o["alpha_star"] / c["alpha_star"] for c, o in zip(off, on, strict=True)]
    assert f["ratio"] == (min(ratios), max(ratios)) and f["ratio_median"] == pytest.approx(np.median(ratios))
    assert f["lowered"] == [
        {
            "label": "TSMC η=1.5",
            "shape": "equal",
            "base": "free-flyer",
            "frequency_Hz": 1.0,
            "alpha_off": (2.0, True),
            "alpha_on": (1.0, True),
        }
    ]
    # a held-to-the-top cell counts as raised but gives no ratio
    f = _one(_mdata(off[:1] + [_cell("t1-tsmc-1.5", None, f=0.1, g=62.8, at_top=True)]), "observer-effect")
    assert (f["n_raised"], f["n_lowered"], f["ratio"], f["ratio_median"]) == (1, 0, None, None)
    # without cells at gain 0 there is nothing to compare against
    assert "observer-effect" not in _ids(_mdata(on))


def test_an_empty_map_has_no_findings():
    assert map_finding_data(_doc([])) == [] and map_findings(_doc([])) == []


# --------------------------------------------------------------------------- the wording, once
def _every_finding():
    """Synthetic inputs that between them give every finding id (with numbers that print distinctly)."""
    from controller_fmu.sliding import reaching_time

    pred = float(reaching_time(1.5, 0.1, 0.05, 0.03))
    sup_ok = [_run("s", converged=True, diverged=None, dist_scale=0.0, excursion=7.0)]
    sup_bad = [
        _run("s", converged=False, diverged=5.0, dist_scale=0.0),
        dict(_run("s", converged=True, diverged=None, dist_scale=0.0), label="run S"),
    ]
    t2 = [
        _run("t2-a", 2, 0.05, converged=True, diverged=None, residual=0.13, peak=30.4, excursion=4.0),
        _run("t2-b", 2, 1.0, converged=False, diverged=17.5, residual=0.21, peak=31.2, excursion=9.0),
    ]
    studies = [
        (
            [_run("a", rate=0.913, diverged=11.5, t_r=pred), _run("b", rate=0.2, diverged=14.25, t_r=1.1 * pred)],
            sup_ok,
        ),
        ([_run(sigma=(0.3, 0.4), rate=0.052)], ()),
        ([_run(rate=0.0371, sigma=(0.013, 0.51), t_r=3 * pred, residual=2.34)], sup_bad),
        ([_run(converged=True, diverged=None, t_r=None, residual=0.17)], sup_ok),
        ([_run("a", residual=0.12), _run("b", residual=1.57)], ()),
        (t2, ()),
        ([dict(t2[0], residual_after_cancel=2.5, peak_abs_torque_Nm=90.0), t2[1]], ()),
    ]
    F = [f for H, sup in studies for f in _data(H, sup)]
    c = _cell
    maps = [
        [c("t1-aftsmc-0.1", 0.6, f=0.1), c("t1-tsmc-1.5", 0.2, f=0.1), c("t1-aftsmc-0.1", 0.5, f=1.0)]
        + [c("t1-tsmc-1.5", 0.25, f=1.0), c("t1-aftsmc-0.3", 0.1, f=1.0), c("t1-tsmc-0.1", 0.3, f=1.0)],
        [
            dict(c("t1-aftsmc-0.1", 0.6, f=0.1), holds_at_half_alpha=True),
            dict(c("t1-tsmc-1.5", 0.0), holds_at_half_alpha=True),
        ],
        [c("t1-aftsmc-0.1", 0.6, f=0.1), c("t1-tsmc-1.5", 0.2, f=0.1), c("t1-aftsmc-0.1", 0.1, f=1.0)]
        + [
            c("t1-tsmc-1.5", 0.25, f=1.0),
            c("t1-aftsmc-0.1", None, f=2.0, at_top=True),
            c("t1-tsmc-1.5", None, f=2.0, at_top=True),
        ]
        + [dict(c("t1-tsmc-1.5", 1.7, f=0.7, base="station"), holds_at_half_alpha=False)]
        + [c("t1-tsmc-1.5", 1.0, f=0.3), c("t1-tsmc-1.5", 2.0, f=1.3), c("t1-tsmc-1.5", 30.0, f=0.3, g=62.8)]
        + [
            c("t1-tsmc-1.5", 1.1, f=1.3, g=62.8),
            c("t1-tsmc-1.5", 4.0, f=2.3),
            c("t1-tsmc-1.5", 4.0, f=2.3, g=62.8),
            dict(c("t1-tsmc-0.1", 53.45, g=62.8, f=0.02), clip_alpha=53.5),
        ],
    ]
    F += [f for cells in maps for f in _mdata(cells)]
    return F


def _numbers(v):
    """Every number and string a finding's data holds (bools, keys and kinds aside)."""
    if isinstance(v, bool) or v is None:
        return []
    if isinstance(v, int | float | str):
        return [v]
    if isinstance(v, tuple) and len(v) == 2 and v[0] == v[1]:  # a span of one value prints once
        return _numbers(v[0])
    if isinstance(v, dict):
        return [x for k, y in v.items() if k not in ("kind",) for x in _numbers(y)]
    return [x for y in v for x in _numbers(y)]


_NUMBER = re.compile(r"\d+(?:\.\d+)?(?:e[-+]\d+)?%?")
#: numerals of the fixed wording, not data: struck out before the numbers are counted
_FIXED = (
    "1/s",
    "(α = 1)",
    "0.5 α*",
    "0 = exactly, 1 = not at all",
    "above 1",
    "§6",
    "§7",
    "Task 1",
    "Task 2",
    "task 1",
)


def _forms(x) -> set:
    return {f"{x:g}", f"{x:.3g}", f"{x:.2f}", f"{x:.3f}", f"{x:.1f}", f"{x:.0f}", f"{x:.0%}"}


#: data that is not printed as it stands: the bullet a finding belongs to, the pair's keys (their
#: labels are printed) and the clip fraction (printed as its complement)
_NOT_PRINTED = {"task", "better", "reference", "near"}
#: (id, name): numbers a finding carries that its sentence does not state
_UNSTATED = {
    ("reach-agrees", "max_deviation"),
    ("reach-agrees", "agree"),
    ("cancels-in-some-runs", "residual"),  # its ends are the listed values
    ("pair-ordering-holds", "holds_Hz"),  # every frequency: the ratios name them
    ("pair-ordering-reversed", "reversed_Hz"),
}


def test_every_finding_states_its_numbers():
    """Every finding id renders to one sentence that holds each of its numbers (each nonzero number
    of the data matched to its own numeral of the sentence) and each of its names."""
    F = _every_finding()
    assert set(TEMPLATES) == set(STUDY_IDS) | set(MAP_IDS)
    assert {f.id for f in F} == set(TEMPLATES), "the synthetic inputs miss a finding id"
    for f in F:
        text = render(f)
        assert text.endswith(".") and (text[0].isupper() or text.startswith("**")), (f.id, text)
        data = [
            x for k, v in f.numbers.items() if k not in _NOT_PRINTED and (f.id, k) not in _UNSTATED for x in _numbers(v)
        ]
        rest = text
        for name in (x for x in data if isinstance(x, str)):
            assert name in rest, (f.id, name, text)
            rest = rest.replace(name, " ", 1)
        for fixed in _FIXED:
            rest = rest.replace(fixed, " ")
        if f.numbers.get("n_runs") == 1 or f.numbers.get("n_cells") == 1:  # "the run", "the cell"
            data = [x for x in data if x != 1]
        numerals = Counter(_NUMBER.findall(rest))
        for x in (x for x in data if not isinstance(x, str) and x != 0):
            hit = next((s for s in sorted(_forms(x), key=len, reverse=True) if numerals[s] > 0), None)
            assert hit is not None, (f.id, x, text)
            numerals[hit] -= 1
        if f.id == "torque-clip-bounds-alpha":
            assert f"{1 - f['near']:.0%}" in text
    # the paragraph and the map's list are these sentences, in order
    H = [_run("a", rate=0.913), _run("t2-a", 2, 0.05, converged=True, diverged=None)]
    text = study_findings(H, H)
    assert text.startswith("### What our model does (headline runs)\n")
    for f in _data(H):
        assert render(f) in text
    d = _doc([_cell("t1-aftsmc-0.1", 0.6), _cell("t1-tsmc-1.5", 0.2)])
    assert map_findings(d) == [render(f) for f in map_finding_data(d)]
