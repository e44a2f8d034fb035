"""CTL-ROB-003 without a map (verification/study/flight_margin.py): deciding "alpha* >= 2" from the
runs at alpha = 1 and 2 gives the full bracket's verdict, the result is cached by the FMU sources'
hash, a map that decides the requirement takes precedence, and one real cell's two runs are the
map's own runs of that cell."""

import json

import numpy as np
import pytest

from verification.harness.map_verdicts import FLIGHT_MIN_ALPHA, flight_margin_check, flight_runs_claim
from verification.study import flight_margin as FM
from verification.study import robustness_map as M

pytestmark = pytest.mark.req("CTL-ROB-003")


# --------------------------------------------------------------------------- the decision rule
def _monotone(a_star, kind):
    """An evaluator that holds for alpha <= a_star; robustness a_star - alpha (deg) or None."""
    calls = []

    def ev(alpha):
        calls.append(alpha)
        rob = None if kind == "none" else a_star - alpha
        return {"holds": alpha <= a_star, "robustness": rob}

    return ev, calls


def _bracket_says(ev) -> bool:
    b = M.cell_bracket(ev)
    return bool(b["at_top"] or b["alpha_star"] >= FLIGHT_MIN_ALPHA)


@pytest.mark.parametrize("kind", ["finite", "none"])
@pytest.mark.parametrize("a_star", [0.3, 0.999, 1.0, 1.4, 1.999, 2.0, 2.001, 3.7, 63.0, 100.0])
def test_two_runs_decide_as_the_full_bracket(a_star, kind):
    ev, calls = _monotone(a_star, kind)
    d = FM.decide(ev)
    assert calls == [1.0, 2.0] and d["bracket"] is None  # two runs, nothing else
    full, _ = _monotone(a_star, kind)
    assert d["holds"] == _bracket_says(full) == (a_star >= 2.0)
    assert d["below"] == (None if a_star >= 2.0 else (1.0 if a_star < 1.0 else 2.0))


def test_a_violated_run_with_a_nonnegative_robustness_takes_the_full_bracket():
    """A run cut short (violated, robustness >= 0) can move the interpolation past its end: the
    decision then brackets the cell in full and agrees with it."""
    for a_star, holds in ((0.5, False), (1.5, False), (1.9995, True), (2.5, True)):

        def ev(alpha, a_star=a_star):
            return {"holds": alpha <= a_star, "robustness": 0.0 if alpha > a_star else a_star - alpha + 1.0}

        d = FM.decide(ev)
        assert d["holds"] == _bracket_says(ev) == holds, a_star
        assert (d["bracket"] is None) == (a_star >= 2.0)  # both runs hold: nothing to interpolate
    # 1.9995: violated at 2, yet the bracket's last interval is [1.998, 2] and its interpolation gives 2
    assert FM.decide(lambda a: {"holds": a <= 1.9995, "robustness": 0.0 if a > 1.9995 else 1.0})["below"] == 2.0


def test_the_ladder_is_the_rules_doubling():
    assert FM.ladder() == (1.0, 2.0) and FM.ladder(4.0) == (1.0, 2.0, 4.0) and FM.ladder(1.0) == (1.0,)
    for bad in (3.0, 0.5, 128.0, 0.0):
        with pytest.raises(ValueError, match="power of two"):
            FM.ladder(bad)


# --------------------------------------------------------------------------- cache and verdict
def _small_grid():
    g = FM.flight_grid()
    assert len(g.cells()) == 64 and set(g.controllers) == {"t1-aftsmc-0.3", "t2-aftsmc-0.3"}
    return M.MapGrid(g.controllers, g.observer_gains, (0.02, 2.0), ("equal",), ("station",))


def _fake_simulate(limit, calls):
    """Holds while the scale (against the cell's first run, its alpha = 1) is <= ``limit``."""
    first = {}

    def fake(sc, rule, verdict_stop):
        amp = float(np.max(sc.dist_amplitude))
        calls.append(amp)
        ref = first.setdefault(sc.name, amp)
        return {
            "holds": amp <= limit * ref,
            "robustness": None,
            "stop": "fake",
            "t_end_s": 12.5,
            "peak_abs_torque_Nm": 1.0,
            "wall_s": 0.25,
        }

    return fake


def test_runs_are_cached_by_the_code_hash(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(M, "_simulate", _fake_simulate(1e9, calls))
    grid = _small_grid()
    d1 = FM.flight_margin_runs(tmp_path, grid=grid, code="a" * 64)
    assert not d1["cached"] and d1["simulations"] == len(calls) == 2 * 4
    assert (tmp_path / FM.CACHE_FILE).is_file() and d1["code_hash"] == "a" * 64
    d2 = FM.flight_margin_runs(tmp_path, grid=grid, code="a" * 64)
    assert d2["cached"] and len(calls) == 8 and d2["results"] == d1["results"]  # nothing rerun
    d3 = FM.flight_margin_runs(tmp_path, grid=grid, code="b" * 64)  # other sources: run again
    assert not d3["cached"] and len(calls) == 16 and d3["code_hash"] == "b" * 64
    (tmp_path / FM.CACHE_FILE).write_text("{not json")  # a corrupt result is recomputed, the runs are cached
    d4 = FM.flight_margin_runs(tmp_path, grid=grid, code="b" * 64)
    assert not d4["cached"] and len(calls) == 16 and all(r["cached"] == 2 for r in d4["results"])
    r = flight_runs_claim(d4)
    assert r["verdict"] == "PASS" and "4 of 4 cells" in r["detail"] and "decided at 12.50 s" in r["detail"]


def test_verdict_names_its_source_and_a_map_takes_precedence(tmp_path, monkeypatch):
    from test_robustness_map import _claim_doc

    from verification.fmu.build import content_hash

    calls = []
    monkeypatch.setattr(M, "_simulate", _fake_simulate(1.5, calls))  # holds at alpha = 1, not at 2
    grid = _small_grid()
    asked = []

    def runs():
        asked.append(1)
        return FM.flight_margin_runs(tmp_path / "cache", grid=grid)

    v, detail = flight_margin_check(tmp_path / "nomap", runs)
    assert v == "FAIL" and "from the 8-run check" in detail and "0 of 4 cells" in detail
    assert "alpha* < 2" in detail and "no robustness map at" in detail
    v, detail = flight_margin_check(tmp_path / "nomap", runs)
    assert v == "FAIL" and "read from" in detail and len(calls) == 8
    m = tmp_path / "map"
    m.mkdir()
    doc = _claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 4.0)
    (m / "map.json").write_text(json.dumps(dict(doc, code_hash=content_hash())))
    n = len(asked)
    v, detail = flight_margin_check(m, runs)
    assert v == "PASS" and detail.startswith("from the robustness map") and len(asked) == n  # not computed
    (m / "map.json").write_text(json.dumps(dict(doc, code_hash="0" * 16)))  # stale: the runs decide
    v, detail = flight_margin_check(m, runs)
    assert v == "FAIL" and "other FMU sources" in detail and len(asked) == n + 1
    assert flight_margin_check(tmp_path / "nomap", None)[0] == "INCONCLUSIVE"  # nothing to compute with


def test_verify_judges_ctl_rob_003_on_a_fresh_clone(tmp_path, monkeypatch):
    import verify_fakes as F

    from verification.harness.verify import cli_main as verify_main

    calls = []
    monkeypatch.setattr(M, "_simulate", _fake_simulate(1e9, calls))
    kw = dict(runner=F.fake_runner, extra_runners={"inprocess": F.fake_runner}, checks=F.fake_checks())
    args = ["--out", str(tmp_path / "verify"), "--only", "CTL-ROB-003", "--workers", "1"]
    for n in (128, 128):  # the second verify reads the cache
        assert verify_main(args, **kw) == 0
        ev = json.loads((tmp_path / "verify" / "evidence" / "CTL-ROB-003.json").read_text())
        assert ev["verdict"] == "PASS" and "from the 128-run check: 64 of 64 cells" in ev["checks"][0]["detail"]
        assert len(calls) == n
    # cached beside the flight map's default folder, so `freeswing compare --map --flight` reuses them
    assert (tmp_path / "compare-flight" / "map_cache" / FM.CACHE_FILE).is_file()
    assert not (tmp_path / "compare").exists()


# --------------------------------------------------------------------------- one real cell
def test_one_real_cell_at_alpha_1_and_2_is_the_maps_run(tmp_path):
    """Short runs (2 s: none can meet the 20 s criterion): the two runs are made, decided as the
    full bracket decides, and the map's bracket of the same cell takes them from the cache."""
    rule = M.convergence_rule()
    rule["duration_s"] = 2.0
    settings = {"rule": rule, "cache_dir": str(tmp_path), "code": M._code_hash(), "min_alpha": FLIGHT_MIN_ALPHA}
    cell = FM.flight_grid().cells()[0]
    r = FM.run_flight_cell(cell, settings)
    assert [x["alpha"] for x in r["runs"]] == [1.0, 2.0] and r["simulations"] == 2
    assert r["holds"] is False and r["below"] == 1.0
    full = M.run_cell(cell, settings)
    assert full["cached"] >= 1  # the run at alpha = 1 is the map's own run of this cell
    assert r["holds"] == bool(full["at_top"] or full["alpha_star"] >= FLIGHT_MIN_ALPHA)


def test_the_bracket_ends_when_only_alpha_zero_holds():
    """Every scale above 0 violated, 0 holds: the bracket [0, hi] narrows to the floor and stops
    (the relative width alone would never end it)."""
    from verification.harness.alpha import ALPHA_FLOOR, bracket_alpha

    out = bracket_alpha(lambda a: a, violated=lambda a: a > 0.0, robustness=lambda a: None)
    assert out["outcome"] == "converged" and out["lo"] == 0.0 and 0.0 < out["hi"] <= ALPHA_FLOOR
    assert out["evaluations"] < 40
