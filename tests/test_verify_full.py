"""``freeswing verify --full``: statistical campaigns on known fake runs (milliseconds per run), the
decision on the run-index prefix whatever the rounds, counterexamples, crashes, bad input, the runs
file and the ledger; and one reduced campaign on the real compiled loop.

The fake runner's peak active torque is 300 (1 + mass/100) + amplitude N.m (tests/verify_fakes.py),
so each claim below has a known violation probability.
"""

import json
import math

import numpy as np
import pytest

from tests.verify_fakes import crashing_runner, fake_runner
from verification.harness import statistics as S
from verification.harness.claim_groups import claim_campaigns
from verification.harness.claim_records import read_runs
from verification.harness.executors import SerialExecutor
from verification.harness.full import build_tests, run_full, write_full
from verification.harness.monitors import evaluate
from verification.harness.requirements import parse_requirements
from verification.harness.twin import twin_evaluate
from verification.harness.verify import cli_main
from verification.scenario import scenario_from_dict

TRQ = """
[[req]]
uid = "{uid}"
title = "Torque bound"
statement = "Active torques within {rating} N.m."
rationale = "The fake peak is 300 (1 + mass/100) + amplitude N.m."
parents = ["TST-MIS-001"]
method = ["T"]
level = "subsystem"
status = "approved"
  [req.acceptance]
  formula = "always(tau <= {{rating}})"
  params = {{ rating = {rating} }}
  signals = {{ tau = "active[*].tau_abs" }}
  horizon_min_s = 2.0
  [req.envelope]
  link_mass_pct = [-20.0, 20.0]
  dist_amplitude_Nm = [0.0, 10.0]
  [req.scenarios]
  tasks = ["regulate-two-passive"]
  controllers = ["AFTSMC"]
  duration_s = 2.0
  base = {{ comm_step_s = 0.05, plant_step_s = 0.05 }}
  params = {{ observer_gain = 10.0 }}
  pinned = [{pinned}]
  [req.claim]
  p_max = 0.1
  confidence = 0.9
  test = "{test}"
  campaign = "{campaign}"
  [req.claim.distribution]
  link_mass_pct = {{ kind = "uniform", reason = "no preferred value" }}
  dist_amplitude_Nm = {amp}
"""
PARENT = """
[[req]]
uid = "TST-MIS-001"
title = "Parent"
statement = "Everything below holds."
rationale = "Roll-up."
method = ["R"]
level = "mission"
status = "approved"
  [req.claim]
  p_max = 0.2
  confidence = 0.9
  shares = {shares}
"""
UNIFORM = '{ kind = "uniform", reason = "no preferred value" }'
ZERO = '{ kind = "fixed", value = 0.0, reason = "no disturbance in this claim" }'


def trq(uid, rating, *, test="clopper-pearson", campaign=None, amp=UNIFORM, pinned=""):
    return TRQ.format(uid=uid, rating=rating, test=test, campaign=campaign or uid, amp=amp, pinned=pinned)


def reqset(*kids, shares=None):
    names = shares or {k.split('campaign = "')[1].split('"')[0]: None for k in kids}
    share = 1.0 / len(names)
    table = "{ " + ", ".join(f'"{n}" = {share!r}' for n in names) + " }"
    return parse_requirements(PARENT.format(shares=table) + "".join(kids), "full.toml")


def full(reqs, runner=fake_runner, **kw):
    return run_full(reqs, runner, SerialExecutor(), **kw)


def test_a_claim_that_holds_passes_after_the_zero_failure_minimum_and_the_parent_at_its_share():
    reqs = reqset(trq("TST-A-001", 380.0))  # peak <= 370 N.m: never violated
    res = full(reqs)
    ev = res.verdicts["TST-A-001"]["tasks"]["regulate-two-passive"]["statistics"]["claim"]
    need = S.zero_failure_runs(0.1, 0.9)
    assert (ev["decision"], ev["n"], ev["failures"], ev["test"]) == ("PASS", need, 0, "clopper-pearson")
    assert ev["upper"] <= 0.1 and ev["lower"] == 0.0 and ev["requirement_claim"] is True
    par = res.verdicts["TST-MIS-001"]
    sub = par["tasks"]["regulate-two-passive"]["statistics"]["campaigns"]["TST-A-001/task1/AFTSMC"]
    assert sub["p_max"] == pytest.approx(0.2) and sub["share"] == 1.0 and sub["n"] == S.zero_failure_runs(0.2, 0.9)
    assert par["verdict"] == "PASS"
    assert res.verdicts["TST-A-001"]["tasks"]["regulate-two-passive"]["deterministic"][0]["kind"] == "nominal"


def test_a_violated_claim_fails_and_the_sprt_stops_early_the_same_whatever_the_rounds():
    reqs = reqset(trq("TST-B-001", 250.0, test="sprt"))  # peak >= 240 + amplitude: nearly always violated
    a = full(reqs, round_runs=3)
    b = full(reqs, round_runs=50)
    ea, eb = (r.verdicts["TST-B-001"]["tasks"]["regulate-two-passive"]["statistics"]["claim"] for r in (a, b))
    assert ea == eb and ea["decision"] == "FAIL" and ea["lower"] > 0.1
    assert ea["n"] < ea["max_runs"] and ea["test"] == "sprt" and ea["p1"] == 0.1

    def kept(r):
        return [(x["kind"], x["index"], x["point"], x["results"]) for x in r.runs]

    assert kept(a) == kept(b)  # the same prefix, judged the same
    assert a.campaigns[0]["runs_discarded"] < 3 <= b.campaigns[0]["runs_discarded"]  # runs past the stop
    assert a.verdicts["TST-MIS-001"]["verdict"] == "FAIL"


def test_the_decision_is_the_tests_own_on_the_runs_in_index_order():
    # rating 362: a run fails when 3 mass + amplitude > 62 N.m, about 3 % of the box
    reqs = reqset(trq("TST-C-001", 362.0))
    res = full(reqs, max_runs=200)
    runs = [r for r in res.runs if r["kind"] == "sample"]
    assert [r["index"] for r in runs] == list(range(200))
    fails = [r["results"]["TST-C-001"]["verdict"] != "PASS" for r in runs]
    for r, f in zip(runs, fails):
        p = r["point"]
        assert f == (300 * (1 + p["link_mass_pct"] / 100) + p["dist_amplitude_Nm"] > 362.0)
    test = S.clopper_pearson_test(0.1, 0.9, 200)
    d = S.decide(fails, test)
    ev = res.verdicts["TST-C-001"]["tasks"]["regulate-two-passive"]["statistics"]["claim"]
    assert (ev["decision"], ev["n"], ev["failures"]) == (d.decision, 200, sum(fails)) and 0 < sum(fails) < 20
    assert ev["note"] == "not the requirement's claim: --max-runs 200" and ev["requirement_claim"] is False


def test_a_failing_pin_is_a_deterministic_fail_whatever_the_statistics():
    # the claim's amplitude is fixed at 0 (peak <= 360 N.m < 365); the pin at 20 %, 10 N.m reaches 370
    pin = "{ link_mass_pct = 20.0, dist_amplitude_Nm = 10.0 }"
    reqs = reqset(trq("TST-D-001", 365.0, amp=ZERO, pinned=pin))
    v = full(reqs).verdicts["TST-D-001"]
    assert v["statistical_decision"] == "PASS" and v["verdict"] == "FAIL"
    assert "pinned0" in v["reason"] and "deterministic" in v["reason"]
    assert full(reqs).verdicts["TST-MIS-001"]["verdict"] == "FAIL"  # the child's counterexample is the parent's


def test_crashed_runs_are_counted_failures_not_dropped():
    reqs = reqset(trq("TST-E-001", 380.0))
    v = full(reqs, runner=crashing_runner).verdicts["TST-E-001"]
    ev = v["tasks"]["regulate-two-passive"]["statistics"]["claim"]
    assert ev["decision"] == "FAIL" and ev["failures"] == ev["n"] == S.zero_failure_runs(0.1, 0.9)


def test_children_of_one_campaign_share_the_runs_and_the_parent_judges_their_conjunction():
    kids = (trq("TST-F-001", 380.0, campaign="TST-F-001"), trq("TST-G-001", 250.0, campaign="TST-F-001"))
    reqs = reqset(*kids)
    (camp,) = claim_campaigns(reqs)
    assert camp.members == ("TST-F-001", "TST-G-001")
    res = full(reqs)
    assert len([r for r in res.runs if r["kind"] == "sample"]) == S.zero_failure_runs(0.1, 0.9)
    assert res.verdicts["TST-F-001"]["verdict"] == "PASS" and res.verdicts["TST-G-001"]["verdict"] == "FAIL"
    assert res.verdicts["TST-MIS-001"]["verdict"] == "FAIL"
    tests = build_tests(reqs, [camp])[camp.key]
    assert [(t.uid, t.members) for t in tests][-1] == ("TST-MIS-001", ("TST-F-001", "TST-G-001"))


def test_written_outputs_runs_file_and_a_ledger_line_per_campaign(tmp_path):
    reqs = reqset(trq("TST-A-001", 380.0))
    for _ in range(2):
        res = full(reqs)
        paths = write_full(
            tmp_path / "full", res, provenance={"git_commit": "x"}, command="freeswing verify --full", reqs=reqs
        )
    rows = read_runs(paths["runs"])
    assert len(rows) == res.n_runs and {"p.link_mass_pct", "rob.TST-A-001", "verdict.TST-A-001"} <= set(rows[0])
    samples = [r for r in rows if r["kind"] == "sample"]
    assert [r["index"] for r in samples] == list(range(len(samples)))
    assert all(
        r["peak_tau_Nm"] == pytest.approx(300 * (1 + r["p.link_mass_pct"] / 100) + r["p.dist_amplitude_Nm"])
        for r in samples
    )
    (ledger,) = {p for p in paths["ledger"]}
    lines = [json.loads(x) for x in ledger.read_text().splitlines()]
    assert len(lines) == 2 and lines[0]["fingerprint"] == lines[1]["fingerprint"] == ledger.stem
    ev = json.loads((tmp_path / "full" / "evidence" / "TST-A-001.json").read_text())
    assert ev["statistics"]["tasks"]["regulate-two-passive"]["statistics"]["claim"]["decision"] == "PASS"
    import xml.etree.ElementTree as ET

    suite = ET.parse(tmp_path / "full" / "junit.xml").getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures")) == ("2", "0")
    props = {p.get("name"): p.get("value") for p in suite.find("testcase[@name='TST-A-001: Torque bound']/properties")}
    key = "regulate-two-passive.TST-A-001/task1/AFTSMC"
    assert props[f"{key}.decision"] == "'PASS'" and props[f"{key}.n"] == str(S.zero_failure_runs(0.1, 0.9))


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--p-max", "1.5"], "--p-max 1.5: allowed: a number with 0 <= p_max < 1"),
        (["--p-max", "0"], "no finite number of runs"),
        (["--confidence", "0.5"], "--confidence 0.5: allowed"),
        (["--max-runs", "5"], f"below the {S.zero_failure_runs(0.1, 0.9)} runs"),
        (["--seed", "3"], "--seed: not with --full"),
    ],
)
def test_bad_full_options_are_one_line_exit_2_and_nothing_written(argv, words, tmp_path, capsys):
    from verification.cli import main

    d = tmp_path / "reqs"
    d.mkdir()
    (d / "r.toml").write_text(PARENT.format(shares='{ "TST-A-001" = 1.0 }') + trq("TST-A-001", 380.0))
    rc = main(["verify", "--full", "--requirements", str(d), "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and words in err, err
    assert not (tmp_path / "o").exists()


def test_full_options_without_full_are_refused(tmp_path):
    from verification.errors import FreeswingInputError

    with pytest.raises(FreeswingInputError, match="only with --full"):
        cli_main(["--p-max", "0.1", "--out", str(tmp_path / "o")], runner=fake_runner)


def test_the_twin_judges_as_the_rtamt_monitor_does():
    reqs = reqset(trq("TST-A-001", 330.0))
    req = reqs["TST-A-001"]
    from verification.harness.campaign import scenario_for

    for point in ({"link_mass_pct": 5.0, "dist_amplitude_Nm": 3.0}, {"link_mass_pct": 15.0, "dist_amplitude_Nm": 9.0}):
        tr = fake_runner(scenario_for(req, 1, "AFTSMC", point))
        a, b = evaluate(req.criterion, tr), twin_evaluate(req.criterion, tr)
        assert a.verdict == b.verdict and math.isclose(a.robustness, b.robustness, rel_tol=1e-12)
        assert a.first_violation_s == b.first_violation_s


@pytest.mark.slow
def test_reduced_full_campaign_on_the_compiled_loop(tmp_path):
    """CTL-TRQ-001 alone (MIS-001's campaign, the flight arm at the "nominal" profile) at p_max 0.5,
    C 0.6: 2 runs a task and the nominal, judged by the twin, cross-checked by rtamt and re-run
    through the FMUs (the build cache's, or built first)."""
    argv = ["--full", "--only", "CTL-TRQ-001", "--p-max", "0.5", "--confidence", "0.6", "--workers", "1"]
    assert cli_main(argv + ["--out", str(tmp_path / "full")]) == 0
    doc = json.loads((tmp_path / "full" / "claims.json").read_text())
    v = doc["requirements"]["CTL-TRQ-001"]
    assert set(doc["requirements"]) == {"CTL-TRQ-001"}  # MIS-001 is judged only on all its campaigns
    assert [c["campaign"] for c in doc["campaigns"]] == ["MIS-001/task1/AFTSMC", "MIS-001/task2/AFTSMC"]
    for slot in v["tasks"].values():
        ev = slot["statistics"]["claim"]
        assert ev["n"] == 2 and ev["requirement_claim"] is False and ev["decision"] in ("PASS", "FAIL")
        assert slot["deterministic"][0]["kind"] == "nominal"
    assert v["rtamt_check"] == {"runs": 6, "disagreements": []}
    assert v["fmu_check"] == {"runs": 4, "differ": []}  # every kept sample re-run through the FMUs, matching
    rows = read_runs(tmp_path / "full" / doc["runs_file"])
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    assert all(0 < r["peak_tau_Nm"] < 1e4 for r in rows) and np.isfinite([r["rob.CTL-TRQ-001"] for r in rows]).all()


def test_rtamt_cross_checks_the_subset_and_a_disagreement_is_inconclusive(monkeypatch):
    import verification.harness.full as F

    reqs = reqset(trq("TST-A-001", 380.0))
    v = full(reqs).verdicts["TST-A-001"]
    n = v["tasks"]["regulate-two-passive"]["statistics"]["claim"]["n"]
    assert v["rtamt_check"] == {"runs": n + 1, "disagreements": []}  # every run below 100, and the nominal
    later = [F.cross_selected(7, 1, i) for i in range(100, 20100)]
    assert all(F.cross_selected(7, 1, i) for i in range(100)) and 0.04 < np.mean(later) < 0.06

    real = F.twin_evaluate

    def off(crit, trace):  # a twin that drifts from rtamt by 1e-3 N.m
        mr = real(crit, trace)
        mr.robustness += 1e-3
        return mr

    monkeypatch.setattr(F, "twin_evaluate", off)
    v = full(reqs).verdicts["TST-A-001"]
    assert v["verdict"] == "INCONCLUSIVE" and v["statistical_decision"] == "PASS"
    assert "rtamt and the numpy twin disagree on TST-A-001 nominal0" in v["reason"]


CHECKED = """
[[req]]
uid = "TST-ROB-003"
title = "A deterministic check of the parent"
statement = "The map holds."
rationale = "Judged on the map, not on runs."
parents = ["TST-MIS-001"]
method = ["A"]
level = "subsystem"
status = "approved"
  [req.acceptance]
  checks = ["map-flight-margin"]
"""


@pytest.mark.parametrize("check, verdict", [("PASS", "PASS"), ("FAIL", "FAIL"), ("INCONCLUSIVE", "INCONCLUSIVE")])
def test_a_parents_deterministic_check_joins_its_verdict(check, verdict):
    reqs = reqset(trq("TST-A-001", 380.0), CHECKED, shares={"TST-A-001": None})
    v = full(reqs, checks={"map-flight-margin": lambda d: (check, "synthetic")}).verdicts["TST-MIS-001"]
    assert v["statistical_decision"] == "PASS" and v["verdict"] == verdict
    assert v["checks"]["TST-ROB-003"][0]["verdict"] == check
    assert "TST-ROB-003" in full(reqs).verdicts["TST-MIS-001"]["not_judged_here"]


_CALLS = {"n": 0, "limit": 10**9}


def interrupted_runner(scenario):
    """The fake runner, until a bug of ours stops the campaign after ``limit`` runs."""
    _CALLS["n"] += 1
    if _CALLS["n"] > _CALLS["limit"]:
        raise KeyError("interrupted (synthetic)")
    return fake_runner(scenario)


def _reqdir(tmp_path, seed=""):
    d = tmp_path / "reqs"
    d.mkdir(exist_ok=True)
    body = trq("TST-C-001", 362.0).replace('  test = "clopper-pearson"', f'  test = "clopper-pearson"{seed}')
    (d / "r.toml").write_text(PARENT.format(shares='{ "TST-C-001" = 1.0 }') + body)
    return d


def test_an_interrupted_campaign_resumes_to_the_same_results_and_refuses_other_ones(tmp_path, monkeypatch, capsys):
    from verification.cli import main
    from verification.errors import InternalError

    d = _reqdir(tmp_path)
    argv = ["--full", "--requirements", str(d), "--max-runs", "100", "--workers", "1"]
    assert cli_main(argv + ["--out", str(tmp_path / "fresh")], runner=fake_runner) == 0
    _CALLS.update(n=0, limit=40)  # the deterministic run and a round of 32, then the bug
    with pytest.raises(InternalError, match="interrupted"):
        cli_main(argv + ["--out", str(tmp_path / "cut")], runner=interrupted_runner)
    assert (tmp_path / "cut" / "partial.jsonl").is_file() and not (tmp_path / "cut" / "claims.json").exists()
    _CALLS.update(n=0, limit=10**9)
    assert cli_main(argv + ["--out", str(tmp_path / "cut"), "--resume"], runner=interrupted_runner) == 0
    assert _CALLS["n"] == 100 + 1 - 33  # the missing runs only (rtamt judged the worst run already: index < 100)
    assert not (tmp_path / "cut" / "partial.jsonl").exists()

    def doc(name):
        x = json.loads((tmp_path / name / "claims.json").read_text())
        return x["requirements"], [
            {k: v for k, v in r.items() if k != "wall_s"} for r in read_runs(tmp_path / name / x["runs_file"])
        ]

    assert doc("cut") == doc("fresh")

    # refused: other options, another seed (a changed claim), other sources; one line, exit 2
    _CALLS.update(n=0, limit=33)
    with pytest.raises(InternalError):
        cli_main(argv + ["--out", str(tmp_path / "cut")], runner=interrupted_runner)
    capsys.readouterr()
    for extra, words in ((["--max-runs", "200"], "other options"),):
        rc = main(["verify", *argv[:-4], "--workers", "1", *extra, "--out", str(tmp_path / "cut"), "--resume"])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and words in err and "\n" not in err, err
    _reqdir(tmp_path, seed="\n  seed = 5")
    rc = main(["verify", *argv, "--out", str(tmp_path / "cut"), "--resume"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "fingerprint" in err and "TST-C-001/task1/AFTSMC" in err, err
    _reqdir(tmp_path)
    monkeypatch.setattr("verification.fmu.build.content_hash", lambda *a, **k: "0" * 64)
    rc = main(["verify", *argv, "--out", str(tmp_path / "cut"), "--resume"])
    assert rc == 2 and "FMU sources changed" in capsys.readouterr().err
    assert main(["verify", *argv, "--out", str(tmp_path / "nothing"), "--resume"]) == 2
    assert "no interrupted campaign" in capsys.readouterr().err


def shifted_runner(scenario):
    """The fake runner with the joint angles off by 1e-6 rad: an FMU that does not match the loop."""
    tr = fake_runner(scenario)
    tr.signals["q"] = tr.signals["q"] + 1e-6
    return tr


@pytest.mark.parametrize("fmu, verdict", [(fake_runner, "PASS"), (shifted_runner, "INCONCLUSIVE")])
def test_the_fmu_reruns_check_the_loop(fmu, verdict):
    reqs = reqset(trq("TST-C-001", 362.0))
    res = full(reqs, max_runs=200, fmu_runner=fmu)
    v = res.verdicts["TST-C-001"]
    kept = [r for r in res.runs if r["kind"] == "sample"]
    rerun = [r for r in kept if "fmu_check" in r]
    fails = [r for r in kept if r["results"]["TST-C-001"]["verdict"] != "PASS"]
    assert {r["index"] for r in fails} <= {r["index"] for r in rerun}  # every failure
    assert len(rerun) >= len(fails) + 3 - 1 and v["fmu_check"]["runs"] == len(rerun)
    assert all(r["runner"] == "inprocess" for r in kept)
    assert v["verdict"] == verdict and v["statistical_decision"] == "PASS"
    if verdict == "INCONCLUSIVE":
        assert "the FMU rerun differs" in v["reason"] and all(not r["fmu_check"]["ok"] for r in rerun)
        assert rerun[0]["fmu_check"]["max_abs_diff"] == pytest.approx(1e-6)
    else:
        assert v["fmu_check"]["differ"] == [] and all(r["fmu_check"]["max_abs_diff"] == 0.0 for r in rerun)
    assert full(reqs, max_runs=200).verdicts["TST-C-001"]["fmu_check"] == "not run (no FMU runner)"


def test_max_runs_too_small_names_the_largest_need():
    from verification.errors import FreeswingInputError

    reqs = reqset(trq("TST-A-001", 380.0, test="sprt"), trq("TST-B-001", 380.0))
    camps = claim_campaigns(reqs)
    with pytest.raises(FreeswingInputError, match=r"below the 42 runs") as ei:  # the SPRT's (the fixed-n: 22)
        build_tests(reqs, camps, max_runs=10)
    assert "of TST-A-001 on TST-A-001/task1/AFTSMC needs (the most of the 4 tests" in str(ei.value)
    with pytest.raises(FreeswingInputError, match=r"--max-runs 41: below the 42 runs .* of the 1 test it"):
        build_tests(reqs, camps, max_runs=41)
    build_tests(reqs, camps, max_runs=42)  # enough for every test


def test_the_evidence_names_the_code_that_ran_not_the_checkout_at_the_end(tmp_path, monkeypatch):
    """A long campaign's checkout may move on while it runs: the provenance (git commit) in
    claims.json and the ledger is read before the first run."""
    import verification.harness.verify as V

    state = {"commit": "start", "runs": 0}
    real = V.provenance

    def prov(*a, **k):
        return {**real(*a, **k), "git_commit": state["commit"]}

    def moving_runner(scenario):
        state["runs"] += 1
        state["commit"] = "moved"  # a commit lands in the checkout during the campaign
        return fake_runner(scenario)

    monkeypatch.setattr(V, "provenance", prov)
    d = _reqdir(tmp_path)
    argv = ["--full", "--requirements", str(d), "--max-runs", "100", "--workers", "1"]
    assert cli_main(argv + ["--out", str(tmp_path / "full")], runner=moving_runner) == 0
    assert state["runs"] > 0
    doc = json.loads((tmp_path / "full" / "claims.json").read_text())
    assert doc["provenance"]["git_commit"] == "start"
    lines = [json.loads(x) for f in (tmp_path / "claims_ledger").glob("*.jsonl") for x in f.read_text().splitlines()]
    assert lines and all(x["git_commit"] == "start" for x in lines)
