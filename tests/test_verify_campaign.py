"""Campaigns and the report, on synthetic runners (tests/verify_fakes.py): verdicts, counterexamples
that reproduce, NOT-RUN listed, determinism across executors, atomic report, escaping, staleness.

The fake runner stands in for the co-simulation because these tests are about the harness (what
it concludes from given traces), not about the physics; the real runs are in
tests/test_property_requirements.py and ``freeswing verify``.
"""

import csv
import json
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
import verify_fakes as F

from verification.harness.campaign import plan_campaign, run_campaign, sample_points, violation_upper_bound
from verification.harness.executors import LocalPoolExecutor, SerialExecutor
from verification.harness.monitors import FAIL, INCONCLUSIVE, NOT_RUN, PASS
from verification.harness.requirements import load_requirements, parse_requirements
from verification.harness.verify import cli_main, replay, run_verify


@pytest.fixture()
def req_dir(tmp_path):
    d = tmp_path / "reqs"
    d.mkdir()
    (d / "fake.toml").write_text(F.GOOD_AND_BAD)
    return d


@pytest.fixture()
def reqs(req_dir):
    return load_requirements(req_dir)


def _report(tmp_path, reqs, runner=F.fake_runner, workers=1, seed=3, name="report", **kw):
    out = tmp_path / name
    camp = run_verify(reqs, out, runner, seed=seed, workers=workers, runner_name="fake", **kw)
    return camp, out


@pytest.fixture(scope="module")
def good_and_bad(tmp_path_factory):
    """The fake campaign of GOOD_AND_BAD at seed 3, run once for the tests that only read it:
    ``(campaign, report folder, requirements folder)``."""
    tmp = tmp_path_factory.mktemp("good-and-bad")
    d = tmp / "reqs"
    d.mkdir()
    (d / "fake.toml").write_text(F.GOOD_AND_BAD)
    camp, out = _report(tmp, load_requirements(d))
    return camp, out, d


def test_known_good_passes_known_bad_fails_parent_marked_norun_listed(good_and_bad):
    camp, out, _ = good_and_bad
    o = camp.outcomes
    assert o["TST-CONV-001"].verdict == PASS
    assert o["TST-CONV-001"].counts == {PASS: 5, FAIL: 0, INCONCLUSIVE: 0}  # nominal + 4 samples
    assert o["TST-TRQ-001"].verdict == FAIL
    nominal = [r for r in o["TST-TRQ-001"].runs if r.kind == "nominal"][0]
    assert nominal.robustness == pytest.approx(250.0 - 300.0)  # fake peak at mass 0, amp 0
    assert o["TST-MIS-001"].verdict == FAIL and o["TST-MIS-001"].marked_by == ["TST-TRQ-001"]
    assert o["TST-NORUN-001"].verdict == NOT_RUN and not o["TST-NORUN-001"].runs
    rows = {r["uid"]: r for r in csv.DictReader((out / "matrix.csv").open())}
    assert rows["TST-NORUN-001"]["verdict"] == NOT_RUN
    # the matrix's time margin is the worst (smallest) over the runs, not the worst-robustness run's
    margins = [r.result["time_margin_s"] for r in o["TST-CONV-001"].runs]
    assert float(rows["TST-CONV-001"]["time_margin_s"]) == min(margins) > 0
    assert float(rows["TST-TRQ-001"]["first_violation_s"]) == 0.0
    html = (out / "index.html").read_text()
    assert 'id="TST-NORUN-001"' in html and "NOT-RUN: no scenarios" in html


def test_counterexample_reproduces(good_and_bad):
    camp, out, req_dir = good_and_bad
    cexs = camp.outcomes["TST-TRQ-001"].counterexamples
    assert cexs and all(c.verdict == FAIL for c in cexs)
    ev = json.loads((out / "evidence" / "TST-TRQ-001.json").read_text())
    first = ev["counterexamples"][0]
    assert first["robustness"] == min(c.robustness for c in cexs)
    path = out / first["scenario_file"]
    assert path.is_file() and "freeswing replay TST-TRQ-001" in first["reproduce"]["replay"]
    again = replay("TST-TRQ-001", path, requirements_dir=req_dir, runner=F.fake_runner)
    assert again.verdict == FAIL
    assert again.robustness == first["robustness"]


def test_short_trace_is_inconclusive_and_crash_is_inconclusive(tmp_path, reqs):
    camp, _ = _report(tmp_path, reqs, runner=F.short_runner, name="short")
    o = camp.outcomes["TST-CONV-001"]
    assert o.verdict == INCONCLUSIVE and all(r.verdict == INCONCLUSIVE for r in o.runs)
    assert "vacuous" in o.runs[0].result["reason"]
    camp, out = _report(tmp_path, reqs, runner=F.crashing_runner, name="crash")
    o = camp.outcomes["TST-CONV-001"]
    assert o.verdict == INCONCLUSIVE and "crashed" in o.runs[0].result["reason"]
    assert "FloatingPointError" in o.runs[0].result["reason"]
    assert camp.outcomes["TST-MIS-001"].verdict == INCONCLUSIVE
    assert (out / "index.html").is_file()


# --------------------------------------------------------------------------- the three kinds of failure
def test_a_failed_simulation_is_evidence_and_the_campaign_goes_on(tmp_path, reqs):
    """Discard (the run stops early with the FMU's status) and a solver error are about the system:
    every unit still runs and every requirement gets a verdict from its runs."""
    for runner, name in ((F.discarding_runner, "discard"), (F.crashing_runner, "solver")):
        camp, out = _report(tmp_path, reqs, runner=runner, name=name)
        o = camp.outcomes["TST-CONV-001"]
        n_units = len(plan_campaign(reqs, seed=3))
        assert camp.n_units == n_units and len(o.runs) == 5  # nominal + 4 samples, none dropped
        assert all(r.verdict == INCONCLUSIVE for r in o.runs), [r.verdict for r in o.runs]
        assert (out / "index.html").is_file()
        reason = o.runs[0].result["reason"]
        assert ("discard" in reason) if name == "discard" else ("crashed" in reason and "FloatingPointError" in reason)


def test_a_crashing_runner_is_an_internal_error_not_a_verdict(tmp_path, reqs):
    from verification.errors import EXIT_INTERNAL, InternalError, exit_code

    with pytest.raises(InternalError, match=r"raised KeyError: .a bug in the runner") as ei:
        _report(tmp_path, reqs, runner=F.buggy_runner, name="bug")
    assert exit_code(ei.value) == EXIT_INTERNAL
    assert not (tmp_path / "bug" / "index.html").exists()


def test_a_crashing_monitor_is_an_internal_error(tmp_path, reqs, monkeypatch):
    from verification.errors import InternalError
    from verification.harness import campaign

    def boom(crit, traces):
        raise ZeroDivisionError("a bug in the monitor (synthetic)")

    monkeypatch.setattr(campaign, "evaluate", boom)
    with pytest.raises(InternalError, match=r"monitor of TST-\S+ on unit .* raised ZeroDivisionError"):
        _report(tmp_path, reqs, name="monitor-bug")


_CHECK_REQ = """
[[req]]
uid = "TST-CHK-001"
title = "FMUs validate"
statement = "Both FMUs pass the validation."
rationale = "Compliance gate."
method = ["A"]
level = "subsystem"
status = "approved"
  [req.acceptance]
  checks = ["fmu-validate"]
"""


def test_a_crashing_check_is_an_internal_error_naming_the_check(tmp_path):
    from verification.errors import InternalError

    d = tmp_path / "reqs"
    d.mkdir()
    (d / "fake.toml").write_text(F.GOOD_AND_BAD + _CHECK_REQ)
    reqs = load_requirements(d)
    camp, _ = _report(tmp_path, reqs, name="check-ok", checks=F.fake_checks())
    assert camp.outcomes["TST-CHK-001"].verdict == PASS

    def boom(fmu_dir):
        raise AttributeError("a bug in the check (synthetic)")

    checks = dict(F.fake_checks(), **{"fmu-validate": boom})
    with pytest.raises(InternalError, match=r"check 'fmu-validate' raised AttributeError: a bug in the check"):
        _report(tmp_path, reqs, name="check-bug", checks=checks)


def test_a_missing_optional_dependency_stays_inconclusive_with_its_reason(tmp_path, monkeypatch):
    from verification.cosim import libcosim
    from verification.errors import InternalError
    from verification.harness.checks import run_check

    monkeypatch.setattr(libcosim, "libcosim_available", lambda: False)
    r = run_check("ssp-second-master", tmp_path)
    assert r["verdict"] == INCONCLUSIVE and "libcosimpy is not installed" in r["detail"]

    def needs_extra(fmu_dir):
        raise ModuleNotFoundError("No module named 'libcosimpy'", name="libcosimpy")

    r = run_check("x", tmp_path, {"x": needs_extra})
    assert r["verdict"] == INCONCLUSIVE and "not available" in r["detail"] and "libcosimpy" in r["detail"]

    def own_module_missing(fmu_dir):  # one of our own modules failing to import is a bug
        raise ModuleNotFoundError("No module named 'verification.nowhere'", name="verification.nowhere")

    with pytest.raises(InternalError, match="check 'y'"):
        run_check("y", tmp_path, {"y": own_module_missing})


def _strip(d):
    """Evidence without its timestamp and the reproduce commands (they name the report directory)."""
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if k not in ("generated_at", "reproduce")}
    if isinstance(d, list):
        return [_strip(x) for x in d]
    return d


def test_same_seed_same_verdicts_and_evidence_with_1_or_2_workers(tmp_path, reqs):
    c1, o1 = _report(tmp_path, reqs, workers=1, name="w1")
    c2, o2 = _report(tmp_path, reqs, workers=2, name="w2")
    assert {u: o.verdict for u, o in c1.outcomes.items()} == {u: o.verdict for u, o in c2.outcomes.items()}
    files = sorted(p.name for p in (o1 / "evidence").iterdir())
    assert files == sorted(p.name for p in (o2 / "evidence").iterdir())
    for f in files:
        a = json.loads((o1 / "evidence" / f).read_text())
        b = json.loads((o2 / "evidence" / f).read_text())
        assert _strip(a) == _strip(b), f
    assert (o1 / "matrix.csv").read_text() == (o2 / "matrix.csv").read_text()
    for f in (o1 / "counterexamples").iterdir():
        assert f.read_text() == (o2 / "counterexamples" / f.name).read_text()


def test_executors_give_identical_unit_results(reqs):
    serial = run_campaign(reqs, F.fake_runner, seed=5, executor=SerialExecutor())
    with LocalPoolExecutor(2) as ex:
        pool = run_campaign(reqs, F.fake_runner, seed=5, executor=ex)
    for uid in reqs.uids:
        a = [r.to_dict() for r in serial.outcomes[uid].runs]
        b = [r.to_dict() for r in pool.outcomes[uid].runs]
        assert a == b


def test_sampling_depends_only_on_seed_uid_index(reqs):
    req = reqs["TST-CONV-001"]
    a = sample_points(req, 7, 6)
    assert sample_points(req, 7, 3) == a[:3]  # quick is a prefix of default
    assert sample_points(req, 8, 3) != a[:3]
    other = parse_requirements(F.GOOD_AND_BAD.replace("TST-CONV-001", "TST-CONV-009"), "x.toml")["TST-CONV-009"]
    assert [p for p, _ in sample_points(other, 7, 3)] != [p for p, _ in a[:3]]
    for p, _ in a:
        for k, (lo, hi) in req.envelope.items():
            assert lo <= p[k] <= hi
    # another requirement in the set does not move this one's points
    more = parse_requirements(
        F.GOOD_AND_BAD
        + F.GOOD_AND_BAD.split("[[req]]")[2].replace("TST-CONV-001", "TST-CONV-002").join(["[[req]]", ""]),
        "y.toml",
    )
    assert sample_points(more["TST-CONV-001"], 7, 6) == a


def test_identical_scenarios_run_once():
    # give TRQ the envelope of CONV: same plan, same nominal point -> one run, two evaluations
    trq_env = "  link_mass_pct = [-20.0, 20.0]\n  dist_amplitude_Nm = [0.0, 10.0]\n  [req.scenarios]"
    head, trq = F.GOOD_AND_BAD.split('uid = "TST-TRQ-001"')
    trq = trq.replace(
        trq_env, trq_env.replace("  [req.scenarios]", "  dist_frequency_Hz = [0.1, 1.0]\n  [req.scenarios]"), 1
    )
    reqs = parse_requirements(head + 'uid = "TST-TRQ-001"' + trq, "shared.toml")
    units = plan_campaign(reqs, seed=0, quick=True)
    nominal = [u for u in units if any(e.kind == "nominal" for e in u.evaluations)]
    assert len(nominal) == 1
    assert sorted(e.uid for e in nominal[0].evaluations) == ["TST-CONV-001", "TST-TRQ-001"]
    assert len(units) == 1 + 2  # the shared nominal + one quick sample of each
    # with different envelopes the nominal points differ (dist_frequency 0.1 vs 0): two runs
    units = plan_campaign(load_requirements_text(F.GOOD_AND_BAD), seed=0, quick=True)
    assert len([u for u in units if any(e.kind == "nominal" for e in u.evaluations)]) == 2


def load_requirements_text(text):
    return parse_requirements(text, "fake.toml")


def test_every_uid_of_the_shipped_requirements_appears_in_matrix_junit_and_html(tmp_path):
    reqs = load_requirements()
    out = tmp_path / "all"
    rc = cli_main(
        ["--out", str(out), "--only", "FMU-CMP-001", "--workers", "1"],
        runner=F.fake_runner,
        extra_runners={"inprocess": F.fake_runner},
        checks=F.fake_checks(),
    )
    assert rc == 0
    rows = list(csv.DictReader((out / "matrix.csv").open()))
    assert [r["uid"] for r in rows] == reqs.uids
    suite = ET.parse(out / "junit.xml").getroot().find("testsuite")
    cases = suite.findall("testcase")
    assert len(cases) == len(reqs)
    for tc in cases:
        props = {p.get("name"): p.get("value") for p in tc.find("properties")}
        assert props["uid"] in reqs and props["verdict"] in (PASS, FAIL, INCONCLUSIVE, NOT_RUN)
    by = {tc.find("properties")[0].get("value"): tc for tc in cases}
    assert by["FMU-CMP-001"].find("properties")[1].get("value") == PASS
    assert float(by["FMU-CMP-001"].find("properties")[2].get("value")) == pytest.approx(1e-9)
    assert by["CTL-CONV-001"].find("skipped") is not None
    html = (out / "index.html").read_text()
    for uid in reqs.uids:
        assert f'href="#{uid}"' in html and f'id="{uid}"' in html
    for uid in reqs.uids:
        assert (out / "evidence" / f"{uid}.json").is_file()


def test_strict_exit_code(tmp_path, req_dir):
    args = ["--requirements", str(req_dir), "--out", str(tmp_path / "s"), "--workers", "1"]
    assert cli_main(args, runner=F.fake_runner) == 0
    assert cli_main(args + ["--strict"], runner=F.fake_runner) == 1


def test_requirement_text_with_html_is_escaped(tmp_path):
    text = F.GOOD_AND_BAD.replace(
        'title = "Converges (known good)"', "title = \"<script>alert('x')</script> & <b>bold</b>\""
    )
    text = text.replace(
        'statement = "Passive joints within 0.5 deg by 6 s and for 2 s after."',
        'statement = "<img src=x onerror=alert(1)> within 0.5 deg"',
    )
    reqs = parse_requirements(text, "<b>file</b>.toml")
    _, out = _report(tmp_path, reqs)
    html = (out / "index.html").read_text()
    assert "<script>alert" not in html and "<img src=x" not in html and "<b>bold</b>" not in html
    assert "&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; &lt;b&gt;bold&lt;/b&gt;" in html
    assert "&lt;img src=x onerror=alert(1)&gt;" in html


def test_existing_report_is_not_half_overwritten_when_writing_fails(tmp_path, reqs, monkeypatch):
    import verification.harness.report as R

    _, out = _report(tmp_path, reqs)
    before = {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    calls = {"n": 0}
    real = R._plot

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError("disk full (synthetic)")
        return real(*a, **k)

    monkeypatch.setattr(R, "_plot", flaky)
    with pytest.raises(OSError, match="disk full"):
        _report(tmp_path, reqs, seed=99)
    after = {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".report")] == []


def test_stale_evidence_and_falsification_flags(tmp_path, req_dir):
    reqs = load_requirements(req_dir)
    _report(tmp_path, reqs)
    fz = tmp_path / "falsify"
    fz.mkdir()
    (fz / "TST-CONV-001.json").write_text(
        json.dumps(
            {
                "uid": "TST-CONV-001",
                "fingerprint": reqs["TST-CONV-001"].fingerprint,
                "budget": 40,
                "runs": 40,
                "worst_robustness": 0.12,
                "alpha_star": 3.5,
            }
        )
    )
    (fz / "TST-TRQ-001.json").write_text(
        json.dumps({"uid": "TST-TRQ-001", "fingerprint": "0" * 64, "budget": 10, "runs": 10, "worst_robustness": -60.0})
    )
    (req_dir / "fake.toml").write_text(F.GOOD_AND_BAD.replace("tol = 0.5 }", "tol = 0.6 }"))
    reqs2 = load_requirements(req_dir)
    _, out = _report(tmp_path, reqs2)
    conv = json.loads((out / "evidence" / "TST-CONV-001.json").read_text())
    trq = json.loads((out / "evidence" / "TST-TRQ-001.json").read_text())
    assert conv["previous"]["stale"] is True and conv["fingerprint"] != conv["previous"]["fingerprint"]
    assert trq["previous"]["stale"] is False
    html = (out / "index.html").read_text()
    assert "changed since last report" in html
    assert "α* 3.5" in html  # falsification shown in the matrix
    assert "stale" in html.split('id="TST-TRQ-001"')[1].split("</section>")[0]


def test_violation_upper_bound_three_over_n():
    assert violation_upper_bound(100, 0) == pytest.approx(3.0 / 100, rel=0.02)
    assert violation_upper_bound(0, 0) is None
    assert violation_upper_bound(10, 10) == 1.0
    assert violation_upper_bound(20, 2) > violation_upper_bound(20, 1)


def test_plot_data_keeps_peaks_through_decimation():
    from verification.harness.campaign import _plot_data
    from verification.scenario import Scenario

    tr = F.fake_trace(
        Scenario(duration=20.0, comm_step=0.001, plant_step=0.001, target=(-0.5, 0.9), failed_joints=(4, 6))
    )
    tr.signals["tau"][12345, 0] = 5000.0  # a one-sample spike
    d = _plot_data(tr)
    assert len(d["t"]) <= 1600
    assert np.max(np.asarray(d["tau_active"])[:, 0]) == 5000.0
