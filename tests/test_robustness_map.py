"""The robustness map (verification/study/robustness_map.py): the early verdict agrees with the
monitor, the bisection is falsify's, the cache is resumable and never trusts a corrupt entry, bad
input is one line and exit 2, and (slow) one real cell end to end against the study's numbers.

``FREESWING_FULL=1`` runs the slow cell on both bases; CI runs it on the free-flyer only.
"""

import json
import os

import numpy as np
import pytest

from verification.cli import main as cli
from verification.cosim.early_stop import WatchedPlant
from verification.harness.alpha import ALPHA_MAX, ALPHA_RTOL, bracket_alpha
from verification.harness.executors import SerialExecutor
from verification.harness.monitors import FAIL, PASS, evaluate_arrays
from verification.harness.requirements import load_requirements
from verification.study import robustness_map as M

FULL = os.environ.get("FREESWING_FULL") == "1"


# --------------------------------------------------------------------------- the early verdict
class _FakePlant:
    """Replays passive-joint angles (rad) on the 1 ms grid through the plant interface."""

    def __init__(self, q):
        self.q = q
        self.output_slices = {"q": slice(0, q.shape[1])}
        self.n_outputs = q.shape[1]
        self.k = 0

    def outputs_vector(self, row):
        row[:] = self.q[self.k]
        return row

    def do_step(self, tau, h):
        self.k += 1


def _replay(err_deg, sc, rule):
    """Drive the map's watch over a 10 ms error series of the two passive joints; returns its stop."""
    stride = int(round(rule["sample_s"] / sc.comm_step))
    n = (err_deg.shape[0] - 1) * stride + 1
    q = np.zeros((n, sc.n))
    e = np.repeat(err_deg, stride, axis=0)[:n]
    q[:, sc.passive_index] = np.asarray(sc.target) + np.radians(e)
    watch = M.watch_for(sc, rule, True, slice(0, sc.n))
    w = WatchedPlant(_FakePlant(q), watch)
    row = np.empty(sc.n)
    try:
        for _k in range(n - 1):
            w.outputs_vector(row)
            w.do_step(np.zeros(sc.n), sc.comm_step)
    except Exception as exc:  # the watch stops with the plant's own error
        assert "watch:" in str(exc)
    return watch.stop


def _series(rng, kind):
    t = np.arange(0, 25.0 + 1e-9, 0.01)
    e = np.empty((len(t), 2))
    for j in range(2):
        t_in = rng.uniform(5, 24)
        e[:, j] = np.where(t < t_in, 20.0 * np.exp(-t / 4.0) + 0.6, rng.uniform(0, 0.49, len(t)))
        if kind == "blip":  # one excursion after entering the tolerance
            tb = rng.uniform(t_in, 25.0)
            e[np.abs(t - tb) < 0.02, j] = 0.8
    return e


@pytest.mark.parametrize("seed", range(12))
def test_early_verdict_matches_the_monitor(seed):
    rule = M.convergence_rule()
    assert rule["exact_stop"]
    crit = load_requirements()[M.CONV_REQ].criterion
    sc = M.cell_scenario(
        {"key": "t1-tsmc-1.5", "observer_gain": 0.0, "shape": "equal", "base": "free-flyer", "frequency_Hz": 0.2},
        rule["duration_s"],
    )[0]
    rng = np.random.default_rng(seed)
    e = _series(rng, "blip" if seed % 2 else "clean")
    mon = evaluate_arrays(crit, {"e_deg": e}, rule["sample_s"])
    assert mon.verdict in (PASS, FAIL)
    stop = _replay(e, sc, rule)
    # every series runs past T + dwell, so the verdict is decided inside it: the watch must decide too
    assert stop in ("holds", "cannot hold"), (stop, mon.verdict, mon.robustness)
    assert (stop == "holds") == (mon.verdict == PASS), (stop, mon.verdict, mon.robustness)


# --------------------------------------------------------------------------- the bisection
def _threshold(a_crit):
    calls = []

    def ev(a):
        calls.append(a)
        return {"holds": a <= a_crit, "robustness": None}

    return ev, calls


def _shared(ev, **kw):
    return bracket_alpha(ev, violated=lambda r: not r["holds"], robustness=lambda r: r["robustness"], **kw)


@pytest.mark.parametrize("a_crit", [0.37, 0.999, 3.3, 40.0])
def test_bracket_is_falsifys_rule(a_crit):
    """The shared bracket (harness.alpha, which falsify calls) and the map's cells built from it."""
    ev, calls = _threshold(a_crit)
    b = _shared(ev)
    lo, hi = b["lo"], b["hi"]
    assert lo <= a_crit < hi and hi - lo <= ALPHA_RTOL * hi and b["outcome"] == "converged"
    assert calls[0] == 1.0 and (calls[1] == 0.0 if a_crit < 1 else calls[1] == 2.0)
    assert b["alpha_star"] == pytest.approx(0.5 * (lo + hi)) and b["evaluations"] == len(calls)
    assert list(b["runs"]) == calls
    ev2, calls2 = _threshold(a_crit)
    c = M.cell_bracket(ev2)
    assert calls2 == calls and c["alpha_bracket"] == [lo, hi] and c["alpha_star"] == b["alpha_star"]
    assert not c["at_top"] and c["note"] == "bracket converged"


def test_bracket_top_and_no_margin():
    ev, calls = _threshold(1e9)
    b = M.cell_bracket(ev)
    assert b["at_top"] and b["alpha_star"] is None and b["alpha_bracket"] == [ALPHA_MAX, None]
    assert max(calls) == ALPHA_MAX and _shared(_threshold(1e9)[0])["outcome"] == "top"
    b = M.cell_bracket(_threshold(-1.0)[0])
    assert b["alpha_star"] == 0.0 and b["alpha_bracket"] == [0.0, 0.0] and not b["at_top"]
    assert _shared(_threshold(-1.0)[0])["outcome"] == "no-margin"
    assert M.fmt_alpha(dict(b, at_top=True, alpha_bracket=[64.0, None])) == ">= 64"


def test_bracket_budget_and_a_known_first_run():
    """falsify's use: a result at alpha = 1 already known, a budget for the doubling and the halving."""
    ev, calls = _threshold(40.0)
    b = _shared(ev, budget=3, at_one={"holds": True, "robustness": None})
    assert calls == [2.0, 4.0, 8.0] and b["outcome"] == "budget" and b["lo"] == 8.0 and b["hi"] is None
    assert b["evaluations"] == 3 and list(b["runs"]) == [1.0, 2.0, 4.0, 8.0]
    ev, calls = _threshold(3.3)
    b = _shared(ev, budget=4)
    assert b["outcome"] == "bisection-budget" and b["evaluations"] == 4 and b["lo"] < 3.3 < b["hi"]


def test_bracket_interpolates_finite_robustness():
    b = M.cell_bracket(lambda a: {"holds": a <= 0.5, "robustness": 0.5 - a})
    assert b["alpha_star"] == pytest.approx(0.5, abs=1e-9)


# --------------------------------------------------------------------------- cache and resume
def test_cache_resumes_and_recomputes_a_corrupt_entry(tmp_path, monkeypatch):
    calls = []

    def fake(sc, rule, verdict_stop):
        calls.append(sc.dist_amplitude)
        return {
            "holds": float(np.max(sc.dist_amplitude)) <= 100.0,
            "robustness": None,
            "stop": "fake",
            "t_end_s": 1.0,
            "peak_abs_torque_Nm": float(np.max(sc.dist_amplitude)),
            "wall_s": 0.5,
        }

    monkeypatch.setattr(M, "_simulate", fake)
    grid = M.MapGrid(controllers=("t1-aftsmc-0.1",), frequencies=(0.2,), shapes=("equal",), bases=("station",))
    d1 = M.run_map(tmp_path, grid, executor=SerialExecutor())
    n = len(calls)
    c = d1["cells"][0]
    assert c["simulations"] == n and c["cached"] == 0 and not c["at_top"]
    # the study's largest amplitude is 248 N.m: holds up to alpha = 100/248
    assert c["alpha_bracket"][0] <= 100 / 248 < c["alpha_bracket"][1]
    d2 = M.run_map(tmp_path, grid, executor=SerialExecutor())
    assert len(calls) == n and d2["cells"][0]["cached"] == n  # everything from the cache
    assert d1["run_wall_s"] == d2["run_wall_s"] == 0.5 * n  # the runs' cost survives the cache
    assert d2["code_hash"] == d1["code_hash"] and len(d1["code_hash"]) >= 16
    files = sorted((tmp_path / "map_cache").glob("*.json"))
    assert len(files) == n
    files[0].write_text("{not json")  # corrupt one entry
    d = json.loads(files[1].read_text())
    d["result"]["holds"] = "yes"  # and make another invalid
    files[1].write_text(json.dumps(d))
    d3 = M.run_map(tmp_path, grid, executor=SerialExecutor())
    assert len(calls) == n + 2 and d3["cells"][0]["simulations"] == 2
    assert d3["cells"][0]["alpha_bracket"] == c["alpha_bracket"]
    doc = json.loads((tmp_path / "map.json").read_text())
    assert doc["schema"] == M.MAP_SCHEMA and doc["complete"]
    for k in (
        "task",
        "controller",
        "eta",
        "observer_gain",
        "shape",
        "base",
        "frequency_Hz",
        "alpha_star",
        "alpha_bracket",
        "at_top",
        "peak_at_half_alpha_Nm",
        "clip_alpha",
    ):
        assert k in doc["cells"][0]


def test_shoulder_shape_and_bases():
    rule = M.convergence_rule()
    sc, (amp, bias) = M.cell_scenario(
        {"key": "t2-aftsmc-0.3", "observer_gain": 0.0, "shape": "shoulder", "base": "station", "frequency_Hz": 0.5},
        rule["duration_s"],
    )
    ref = M.study_scenario(2)
    assert amp[:3] == tuple(ref.dist_amplitude[:3]) and not any(amp[3:])
    assert sc.model_file.endswith("ssrms7_station.xml") and sc.dist_frequency == 0.5
    assert sc.param_dict()["eta"] == 0.3 and sc.controller == "AFTSMC" and sc.duration == rule["duration_s"]


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "argv, word",
    [
        (["--controllers", "t1-nope"], "unknown"),
        (["--frequencies", "0.2,0"], "> 0"),
        (["--frequencies", "-1"], "> 0"),
        (["--frequencies", ","], "empty"),
        (["--bases", "moon"], "unknown"),
        (["--shapes", ""], "empty"),
        (["--frequencies", "abc"], "numbers"),
    ],
)
def test_bad_map_input_is_one_line_exit_2(tmp_path, capsys, argv, word):
    rc = cli(["compare", "--map", "--out", str(tmp_path)] + argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and word in err and "Traceback" not in err
    assert not (tmp_path / "map.json").exists()


# --------------------------------------------------------------------------- one real cell
def test_real_runs_early_verdict_equals_the_full_run():
    rule = M.convergence_rule()
    sc, ref = M.cell_scenario(
        {"key": "t1-aftsmc-0.3", "observer_gain": 0.0, "shape": "equal", "base": "free-flyer", "frequency_Hz": 0.2},
        rule["duration_s"],
    )
    from verification.harness.falsify import scale_disturbance

    early = {}
    for alpha in (0.25, 1.0):
        s = scale_disturbance(sc, alpha, ref)
        early[alpha] = M._simulate(s, rule, verdict_stop=True)
        full = M._simulate(s, rule, verdict_stop=False)
        assert early[alpha]["holds"] == full["holds"], alpha
        assert early[alpha]["t_end_s"] <= full["t_end_s"]
    # the study: at x0.25 AFTSMC eta=0.3 converges, at x1 it does not (the early runs above: a
    # deterministic simulation gives the same result when run again)
    assert early[0.25]["holds"]
    assert not early[1.0]["holds"]


def test_flight_map_runs_the_flight_configuration_and_says_so(tmp_path, monkeypatch):
    from verification.scenario import ARM_PRESETS

    seen = []

    def fake(sc, rule, verdict_stop):
        seen.append(sc)
        return {"holds": True, "robustness": None, "stop": "fake", "t_end_s": 1.0, "peak_abs_torque_Nm": 1.0}

    monkeypatch.setattr(M, "_simulate", fake)
    grid = M.MapGrid(controllers=("t1-aftsmc-0.3",), frequencies=(0.2,), shapes=("equal",), bases=("station",))
    paper = M.run_map(tmp_path / "paper", grid, executor=SerialExecutor())
    n = len(seen)
    flight = M.run_map(tmp_path / "flight", grid, executor=SerialExecutor(), flight=True)
    assert paper["configuration"] == "paper" and flight["configuration"] == "flight"
    assert json.loads((tmp_path / "flight" / "map.json").read_text())["configuration"] == "flight"
    p_sc, f_sc = seen[0], seen[n]
    assert dict(p_sc.hardware).get("hardware_profile", "ideal") == "ideal" and p_sc.armature == ARM_PRESETS["paper"][0]
    assert dict(f_sc.hardware)["hardware_profile"] == "nominal"
    assert (f_sc.armature, f_sc.gear_ratio) == tuple(ARM_PRESETS["flight"][:2])
    assert dict(p_sc.params)["reference_profile"] == "step" and "reference_profile" not in dict(f_sc.params)


@pytest.mark.slow
@pytest.mark.parametrize("base", ["free-flyer", "station"] if FULL else ["free-flyer"])
def test_one_cell_end_to_end(tmp_path, base):
    grid = M.MapGrid(controllers=("t1-aftsmc-0.3",), frequencies=(0.2,), shapes=("equal",), bases=(base,))
    doc = M.run_map(tmp_path, grid, executor=SerialExecutor())
    c = doc["cells"][0]
    if base == "free-flyer":  # the study: x0.25 converges, x1 diverges
        assert 0.25 < c["alpha_star"] < 1.0
    assert c["holds_at_half_alpha"] and c["peak_at_half_alpha_Nm"] > 0
    from verification.study.map_figures import map_figures

    assert map_figures(doc, tmp_path) == ["map_alpha_star.png", "map_peak_vs_scale.png"]


# --------------------------------------------------------------------------- CTL-ROB-002 and the report
def _claim_doc(
    alpha_aftsmc, alpha_tsmc, *, freqs=M.FREQUENCIES_HZ, complete=True, top=(), flight=None, configuration=None
):
    """A map document; ``configuration`` defaults to "flight" when ``flight`` cells are given, else "paper"."""
    cells = []
    keyed = [
        (key, a, 0.0)
        for key, a in (
            ("t1-aftsmc-0.1", alpha_aftsmc),
            ("t1-tsmc-0.1", alpha_tsmc),
            ("t1-tsmc-1.5", alpha_tsmc),
            ("t2-aftsmc-0.05", alpha_aftsmc),
            ("t2-tsmc-1.0", alpha_tsmc),
        )
    ]
    if flight is not None:  # the flight configuration's cells, at the flight observer gain
        from controller_fmu.observer import FLIGHT_GAIN

        keyed += [("t1-aftsmc-0.3", flight, FLIGHT_GAIN), ("t2-aftsmc-0.3", flight, FLIGHT_GAIN)]
    for key, a, g in keyed:
        task, law, eta = M.MAP_CONTROLLERS[key]
        for s in M.SHAPES:
            for b in M.BASES:
                for f in freqs:
                    at_top = key in top
                    cells.append(
                        {
                            "key": key,
                            "task": task,
                            "controller": law,
                            "eta": eta,
                            "observer_gain": g,
                            "shape": s,
                            "base": b,
                            "frequency_Hz": f,
                            "at_top": at_top,
                            "alpha_star": None if at_top else a(f),
                            "alpha_bracket": [64.0, None] if at_top else [a(f), a(f) * 1.001],
                            "peak_at_half_alpha_Nm": 10.0,
                            "peak_alpha": 1.0,
                            "runs": [],
                        }
                    )
    cfg = configuration or ("flight" if flight is not None else "paper")
    return {"schema": M.MAP_SCHEMA, "configuration": cfg, "complete": complete, "cells": cells}


@pytest.mark.req("CTL-ROB-002")
def test_map_claim_verdicts():
    from verification.harness.map_verdicts import map_claim

    assert map_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4))["verdict"] == PASS
    bad = map_claim(_claim_doc(lambda f: 0.8 if f < 1 else 0.1, lambda f: 0.4))
    assert bad["verdict"] == FAIL and "8 do not" in bad["detail"] and "1.04 Hz" in bad["detail"]
    from verification.harness.map_verdicts import ORDERING_PAIRS

    assert map_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4), ORDERING_PAIRS)["uid"] is None
    assert map_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4, complete=False))["verdict"] == "INCONCLUSIVE"
    few = _claim_doc(lambda f: 0.8, lambda f: 0.4, freqs=(0.02, 0.2, 2.0))
    assert map_claim(few)["verdict"] == "INCONCLUSIVE"
    # TSMC holds at the top: the AFTSMC value below the top contradicts the statement
    assert map_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4, top=("t1-tsmc-0.1",)))["verdict"] == FAIL
    both = map_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4, top=("t1-tsmc-0.1", "t1-aftsmc-0.1")))
    assert both["verdict"] == "INCONCLUSIVE" and "no decided pair" in both["detail"]


@pytest.mark.req("CTL-ROB-003")
def test_flight_margin_claim_verdicts():
    from verification.harness.map_verdicts import flight_margin_claim

    ok = flight_margin_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 4.0 if f > 1.5 else 30.0))
    assert ok["uid"] == "CTL-ROB-003" and ok["verdict"] == PASS and "64 of 64 cells" in ok["detail"]
    assert "lowest: t1-aftsmc-0.3 4 at 2 Hz" in ok["detail"]
    low = flight_margin_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 1.9 if f > 1.5 else 30.0))
    assert low["verdict"] == FAIL and "56 of 64" in low["detail"] and "1.9 at 2 Hz" in low["detail"]
    top = flight_margin_claim(
        _claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 1.0, top=("t1-aftsmc-0.3", "t2-aftsmc-0.3"))
    )
    assert top["verdict"] == PASS and ">= 64" in top["detail"]  # holding at the top holds
    assert flight_margin_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4))["verdict"] == "INCONCLUSIVE"
    part = flight_margin_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 4.0, complete=False))
    assert part["verdict"] == "INCONCLUSIVE" and "incomplete" in part["detail"]
    # the same cells in a map of the paper's laws are not the flight configuration's
    paper = flight_margin_claim(_claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 4.0, configuration="paper"))
    assert paper["verdict"] == "INCONCLUSIVE" and "ran the paper configuration" in paper["detail"]


def test_map_claim_needs_a_map_of_the_papers_laws():
    from verification.harness.map_verdicts import map_claim, map_configuration

    flight = _claim_doc(lambda f: 0.8, lambda f: 0.4, configuration="flight")
    r = map_claim(flight)
    assert r["verdict"] == "INCONCLUSIVE" and "ran the flight configuration" in r["detail"]
    old = _claim_doc(lambda f: 0.8, lambda f: 0.4)
    del old["configuration"]  # a map.json written before the field: the paper's laws
    assert map_configuration(old) == "paper" and map_claim(old)["verdict"] == PASS


def test_verify_takes_the_map_requirements_verdicts_from_the_map(tmp_path, capsys, monkeypatch):
    import verify_fakes as F

    from verification.cli import main as cli_main
    from verification.fmu.build import content_hash
    from verification.harness.verify import cli_main as verify_main

    kw = dict(runner=F.fake_runner, extra_runners={"inprocess": F.fake_runner}, checks=F.fake_checks())
    args = ["--only", "CTL-ROB-002", "--only", "CTL-ROB-003", "--workers", "1"]

    def verdicts(out):
        ev = {u: json.loads((out / "evidence" / f"{u}.json").read_text()) for u in ("CTL-ROB-002", "CTL-ROB-003")}
        junit = (out / "junit.xml").read_text()
        return {u: (e["verdict"], e["checks"][0]["detail"]) for u, e in ev.items()}, junit

    def fake(sc, rule, verdict_stop):  # CTL-ROB-003's own runs without a map: every one holds
        return {"holds": True, "robustness": None, "stop": "fake", "t_end_s": 1.0, "peak_abs_torque_Nm": 1.0}

    monkeypatch.setattr(M, "_simulate", fake)
    # no map: CTL-ROB-002 INCONCLUSIVE, saying how to make one; CTL-ROB-003 from its own runs
    assert verify_main(["--out", str(tmp_path / "verify")] + args, **kw) == 0
    v, _ = verdicts(tmp_path / "verify")
    assert v["CTL-ROB-002"][0] == "INCONCLUSIVE" and "freeswing compare --map" in v["CTL-ROB-002"][1]
    assert v["CTL-ROB-003"][0] == PASS and "from the 128-run check" in v["CTL-ROB-003"][1]
    # a map of the current sources: the verdicts are the map's, in the evidence and the JUnit file;
    # CTL-ROB-002 from a map of the paper's laws, CTL-ROB-003 from a map of the flight configuration
    m = tmp_path / "mymap"
    m.mkdir()
    doc = _claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 1.5 if f > 1.5 else 30.0)
    (m / "map.json").write_text(json.dumps(dict(doc, configuration="paper", code_hash=content_hash())))
    assert verify_main(["--out", str(tmp_path / "verify"), "--map", str(m)] + args, **kw) == 0
    v, _ = verdicts(tmp_path / "verify")
    assert v["CTL-ROB-002"][0] == PASS and "32 of 32 cell pairs hold" in v["CTL-ROB-002"][1]
    assert str(m / "map.json") in v["CTL-ROB-002"][1]
    assert v["CTL-ROB-003"][0] == PASS and "from the 128-run check" in v["CTL-ROB-003"][1]
    assert "ran the paper configuration" in v["CTL-ROB-003"][1]
    (m / "map.json").write_text(json.dumps(dict(doc, code_hash=content_hash())))
    assert verify_main(["--out", str(tmp_path / "verify"), "--map", str(m)] + args, **kw) == 0
    v, junit = verdicts(tmp_path / "verify")
    assert v["CTL-ROB-002"][0] == "INCONCLUSIVE" and "ran the flight configuration" in v["CTL-ROB-002"][1]
    assert v["CTL-ROB-003"][0] == FAIL and "1.5 at 2 Hz" in v["CTL-ROB-003"][1]
    assert v["CTL-ROB-003"][1].startswith("from the robustness map")  # the map takes precedence
    assert 'name="CTL-ROB-003' in junit and "<failure" in junit
    html = (tmp_path / "verify" / "index.html").read_text()
    sec = html.split('id="CTL-ROB-003"')[1].split("</section>")[0]
    assert "judged by its checks" in sec and "verified through its children" not in sec
    assert "<b>stale</b>" not in sec  # the map of the current sources
    # a map of other sources is not evidence for these
    (m / "map.json").write_text(json.dumps(dict(doc, code_hash="0" * 16)))
    assert verify_main(["--out", str(tmp_path / "verify"), "--map", str(m)] + args, **kw) == 0
    v, _ = verdicts(tmp_path / "verify")
    assert v["CTL-ROB-002"][0] == "INCONCLUSIVE" and "other FMU sources" in v["CTL-ROB-002"][1]
    assert v["CTL-ROB-003"][0] == PASS and "other FMU sources" in v["CTL-ROB-003"][1]  # its own runs
    # a --map that is not a folder: one line, exit 2
    capsys.readouterr()
    assert cli_main(["verify", "--map", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--map" in err[0] and "not a folder" in err[0]


def test_verify_finds_both_maps_in_their_default_folders(tmp_path, monkeypatch):
    """Without --map, verify reads compare/ and compare-flight/ beside the report (where `freeswing
    compare --map` and `--map --flight` write): each map requirement on the map of its configuration,
    each panel showing that map; --map given twice picks by configuration whatever the order."""
    import verify_fakes as F

    from verification.fmu.build import content_hash
    from verification.harness.verify import cli_main as verify_main

    def fake(sc, rule, verdict_stop):  # CTL-ROB-003's own runs: must not be needed
        raise AssertionError("CTL-ROB-003 ran its own cells although a flight map decides it")

    monkeypatch.setattr(M, "_simulate", fake)
    kw = dict(runner=F.fake_runner, extra_runners={"inprocess": F.fake_runner}, checks=F.fake_checks())
    args = ["--only", "CTL-ROB-002", "--only", "CTL-ROB-003", "--only", "MIS-003", "--workers", "1"]
    paper = _claim_doc(lambda f: 0.8, lambda f: 1.2)  # AFTSMC below TSMC: CTL-ROB-002 FAILs
    flight = _claim_doc(lambda f: 0.8, lambda f: 0.4, flight=lambda f: 4.0)
    for name, doc, config in (("compare", paper, "paper"), ("compare-flight", flight, "flight")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "map.json").write_text(json.dumps(dict(doc, configuration=config, code_hash=content_hash())))
        (tmp_path / name / "map_alpha_star.png").write_bytes(b"\x89PNG\r\n\x1a\n" + name.encode())

    def verdicts(out):
        ev = {u: json.loads((out / "evidence" / f"{u}.json").read_text()) for u in ("CTL-ROB-002", "CTL-ROB-003")}
        return {u: (e["verdict"], e["checks"][0]["detail"]) for u, e in ev.items()}

    runs = [[], ["--map", str(tmp_path / "compare-flight"), "--map", str(tmp_path / "compare")]]
    for extra in runs:
        out = tmp_path / "verify"
        assert verify_main(["--out", str(out)] + extra + args, **kw) == 0
        v = verdicts(out)
        assert v["CTL-ROB-002"][0] == FAIL and str(tmp_path / "compare" / "map.json") in v["CTL-ROB-002"][1]
        assert v["CTL-ROB-003"][0] == PASS and v["CTL-ROB-003"][1].startswith("from the robustness map")
        assert str(tmp_path / "compare-flight" / "map.json") in v["CTL-ROB-003"][1]
        html = (out / "index.html").read_text()
        mis, rob3 = (html.split(f'id="{u}"')[1].split("</section>")[0] for u in ("MIS-003", "CTL-ROB-003"))
        assert "Robustness map of the paper" in mis and "CTL-ROB-002 computed from it" in mis
        assert "CTL-ROB-003 computed from it" not in mis
        assert "map of the flight configuration" in rob3 and "CTL-ROB-003 computed from it" in rob3
        order = "ordering, AFTSMC at a small"  # the paper's laws' ordering: on their map only
        assert order in mis and order not in rob3
        assert 'src="map-flight/map_alpha_star.png"' in rob3 and 'src="map/map_alpha_star.png"' in mis
        assert (out / "map-flight" / "map_alpha_star.png").read_bytes().endswith(b"compare-flight")
        assert (out / "map" / "map_alpha_star.png").read_bytes().endswith(b"compare")


def test_verify_binding_the_map_checks_keeps_the_other_checks(tmp_path):
    """Binding the map's checks to --map must not drop fmu-validate / ssp-second-master: with no
    override they run their real implementation (INCONCLUSIVE here: no FMUs), never 'no implementation'."""
    import verify_fakes as F

    from verification.harness.verify import cli_main as verify_main

    kw = dict(runner=F.fake_runner, extra_runners={"inprocess": F.fake_runner})
    assert verify_main(["--out", str(tmp_path / "verify"), "--only", "FMU-CMP-001", "--workers", "1"], **kw) == 0
    ev = json.loads((tmp_path / "verify" / "evidence" / "FMU-CMP-001.json").read_text())
    details = {c["name"]: c["detail"] for c in ev["checks"]}
    assert set(details) == {"fmu-validate", "ssp-second-master"}
    assert not any("no implementation" in d for d in details.values()), details


def test_report_panel_shows_the_map(tmp_path):
    import verify_fakes as F

    from verification.harness.verify import cli_main as verify_main

    (tmp_path / "compare").mkdir()
    (tmp_path / "compare" / "map.json").write_text(json.dumps(_claim_doc(lambda f: 0.8, lambda f: 0.4)))
    (tmp_path / "compare" / "map_alpha_star.png").write_bytes(b"\x89PNG\r\n\x1a\nfake")
    args = ["--only", "FMU-CMP-001", "--workers", "1"]
    kw = dict(runner=F.fake_runner, extra_runners={"inprocess": F.fake_runner}, checks=F.fake_checks())
    assert verify_main(["--out", str(tmp_path / "verify")] + args, **kw) == 0
    html = (tmp_path / "verify" / "index.html").read_text()
    sec = html.split('id="MIS-003"')[1].split("</section>")[0]
    assert "Robustness map" in sec and "CTL-ROB-002 computed from it" in sec and "PASS" in sec
    assert "<b>stale</b>" in sec  # the synthetic map records no code hash
    assert 'src="map/map_alpha_star.png"' in sec
    assert (tmp_path / "verify" / "map" / "map_alpha_star.png").is_file()
    other = html.split('id="CTL-CONV-001"')[1].split("</section>")[0]
    assert "Robustness map" not in other
    (tmp_path / "compare" / "map.json").unlink()
    assert verify_main(["--out", str(tmp_path / "verify")] + args, **kw) == 0
    assert "Robustness map" not in (tmp_path / "verify" / "index.html").read_text()


def test_observer_axis_defaults_to_off_and_on():
    gains = M.default_observer_gains()
    assert gains[0] == 0.0 and len(gains) == 2 and gains[1] > 0  # the controller has observer_gain now
    rule = M.convergence_rule()
    cell = {"key": "t1-aftsmc-0.1", "observer_gain": gains[1], "shape": "equal", "base": "station", "frequency_Hz": 0.2}
    sc, _ = M.cell_scenario(cell, rule["duration_s"])
    assert sc.param_dict()["observer_gain"] == gains[1]
    from verification.cosim.inprocess import build_pair

    build_pair(sc)  # the controller accepts the gain
    assert len(M.MapGrid(observer_gains=gains).checked().cells()) == 2 * 7 * 8 * 2 * 2
