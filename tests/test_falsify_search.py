"""``freeswing falsify``: the search finds a planted weakness, α* brackets its known threshold.

Most tests use the closed-form runner of ``falsify_fakes`` (milliseconds per run): they check the
search and bisection logic against thresholds known analytically, over many runs, which the
co-simulation (about 9 s per 25 s task) could not do in a test's time. One test runs the real
in-process closed loop (MuJoCo plant + controller, a 0.3 s horizon) to show the same machinery on
physics, checked by an independent computation on independently run traces.
"""

from __future__ import annotations

import json
import math
import tomllib

import falsify_fakes as ff
import numpy as np
import pytest

from verification import cli as fcli
from verification.errors import FreeswingInputError
from verification.harness.campaign import evaluate_point
from verification.harness.evidence import load_falsification
from verification.harness.executors import LocalPoolExecutor, SerialExecutor
from verification.harness.falsify import (
    ALPHA_RTOL,
    MIN_BISECTION,
    MIN_POPULATION,
    cli_main,
    falsify,
    minimum_budget,
    plan_budget,
    write_falsification,
)
from verification.harness.requirements import load_requirements, parse_requirements
from verification.harness.verify import replay


@pytest.fixture()
def req_dir(tmp_path):
    d = tmp_path / "req"
    d.mkdir()
    (d / "planted.toml").write_text(ff.PLANTED)
    return d


@pytest.fixture()
def reqs(req_dir):
    return load_requirements(req_dir)


def _strip(ev: dict) -> dict:
    ev = dict(ev)
    ev.pop("generated_at")
    ev["provenance"] = {
        k: v for k, v in ev["provenance"].items() if k not in ("git_commit", "git_dirty")
    }  # others commit while the suite runs
    return ev


# ----------------------------------------------------------------------------- the planted weakness
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_planted_violation_found_within_budget_and_alpha_brackets_threshold(reqs, seed):
    req = reqs["TST-FALS-001"]
    res = falsify(req, ff.fake_runner, budget=40, seed=seed)
    assert res.sims <= 40
    assert res.sims == sum(r.runs for r in res.runs)
    assert res.violation_found
    w = res.worst
    m, a = w.point["link_mass_pct"], w.point["dist_amplitude_Nm"]
    # the monitor's robustness is the planted bound minus the fake's peak torque, computed here
    assert w.robustness == pytest.approx(ff.RATING_NM - ff.peak_torque(m, a), abs=1e-9)
    assert w.robustness < 0
    # worst case is on the envelope box
    for dim, (lo, hi) in req.envelope.items():
        assert lo <= w.point[dim] <= hi
    al = res.alpha
    truth = ff.critical_alpha(m, a)  # (10 - 3 m) / A: known in closed form
    assert 0.0 <= al["alpha_lo"] <= truth <= al["alpha_hi"] <= 1.0
    assert al["robustness_lo"] >= 0 > al["robustness_hi"]
    assert al["alpha_star"] == pytest.approx(truth, rel=1e-6)  # linear in alpha: interpolation is exact
    # the bracket in physical units: the threshold amplitude 10 - 3 m lies inside it
    assert al["alpha_lo"] * a <= 10.0 - 3.0 * m <= al["alpha_hi"] * a
    assert al["alpha_hi"] - al["alpha_lo"] <= max(ALPHA_RTOL * al["alpha_hi"], 1.0 / 2 ** (al["evaluations"] - 1))


def test_holding_requirement_gets_margin_above_one(reqs, tmp_path):
    """The worst case holds: alpha doubles until it fails, then bisects; alpha* = (10 - 3 m) / A > 1."""
    req = reqs["TST-FALS-002"]
    res = falsify(req, ff.fake_runner, budget=60, seed=0)
    assert not res.violation_found
    w = res.worst
    m, a = w.point["link_mass_pct"], w.point["dist_amplitude_Nm"]
    truth = ff.critical_alpha(m, a)
    assert truth > 1.0
    assert 1.0 <= res.alpha["alpha_lo"] <= truth <= res.alpha["alpha_hi"]
    assert res.alpha["alpha_star"] == pytest.approx(truth, rel=1e-6)
    # two (task, controller) pairs: every search point ran under both, the bisection on one
    search = [r for r in res.runs if r.phase == "search"]
    assert {(r.task, r.controller) for r in search} == {(1, "AFTSMC"), (2, "AFTSMC")}
    assert len(search) % 2 == 0
    assert {(r.task, r.controller) for r in res.runs if r.phase == "bisect"} == {(w.task, w.controller)}


def test_zero_disturbance_worst_case_scales_the_envelope_amplitude(reqs):
    """A worst case without disturbance: alpha multiplies the envelope's largest amplitude (4 N.m)."""
    from verification.harness.executors import SerialExecutor
    from verification.harness.falsify import FalsifyRun, _bisect, _Evaluator

    req = reqs["TST-FALS-002"]
    ev = _Evaluator(req, {"main": ff.fake_runner}, SerialExecutor(), seed=0)
    worst = FalsifyRun(
        "search",
        0,
        0,
        {"link_mass_pct": -2.0, "dist_amplitude_Nm": 0.0},
        1,
        "AFTSMC",
        None,
        {"verdict": "PASS", "robustness": 16.0},
        "ok",
        1,
    )
    al = _bisect(req, worst, ev, 20)
    assert al["reference"] == {"amplitude_Nm": 4.0, "bias_Nm": 0.0}
    truth = (10.0 + 3 * 2.0) / 4.0  # 316 - 300 (1 - 0.02) ... = (10 - 3 m) / 4
    assert al["alpha_lo"] <= truth <= al["alpha_hi"]
    assert ev.runs[0].alpha == 1.0  # alpha = 1 is not the worst case here: it was run
    # an envelope that allows no disturbance: nothing to scale
    text = ff.PLANTED.replace("dist_amplitude_Nm = [0.0, 4.0]", "dist_amplitude_Nm = [0.0, 0.0]")
    req0 = parse_requirements(text, "planted.toml")["TST-FALS-002"]
    res = falsify(req0, ff.fake_runner, budget=40, seed=0)
    assert res.alpha["reference"] is None
    assert res.alpha["alpha_star"] is None and "no disturbance" in res.alpha["note"]


# ----------------------------------------------------------------------------- budget
def test_budget_plan_and_accounting(reqs):
    req = reqs["TST-FALS-002"]  # 2 pairs, 2 free dimensions
    need = minimum_budget(req)
    assert need == MIN_POPULATION * 2 + MIN_BISECTION
    with pytest.raises(FreeswingInputError) as ei:
        plan_budget(req, need - 1)
    msg = str(ei.value)
    assert "\n" not in msg and "--budget" in msg and str(need) in msg
    for b in (need, 50, 120):
        p = plan_budget(req, b)
        assert p.population >= MIN_POPULATION and p.bisection >= MIN_BISECTION
        assert p.search_runs + p.bisection * p.runs_per_eval <= b
        res = falsify(req, ff.fake_runner, budget=b, seed=3)
        assert res.sims <= b
        search = [r for r in res.runs if r.phase == "search"]
        assert len(search) <= p.search_points * 2
        keys = [(tuple(sorted(r.point.items())), r.task) for r in search]
        assert len(keys) == len(set(keys))  # no point ran twice


def test_bad_input_exit_2_one_line(req_dir, capsys, tmp_path):
    out = str(tmp_path / "out")
    cases = [
        (["falsify", "TST-FALS-001", "--budget", "5"], "--budget 5"),
        (["falsify", "NO-SUCH-001"], "NO-SUCH-001"),
        (["falsify", "TST-FALS-PARENT"], "acceptance"),
        (["falsify", "TST-FALS-001", "--seed", "-1"], "--seed"),
    ]
    for argv, needle in cases:
        rc = fcli.main(argv + ["--requirements", str(req_dir), "--out", out])
        err = capsys.readouterr().err.strip()
        assert rc == 2, argv
        assert len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "out").exists()  # nothing written on bad input


# ----------------------------------------------------------------------------- evidence
def test_evidence_replay_pin_and_verify_matrix(req_dir, reqs, tmp_path):
    out = tmp_path / "falsify"
    rc = cli_main(
        [
            "TST-FALS-001",
            "--budget",
            "40",
            "--seed",
            "0",
            "--requirements",
            str(req_dir),
            "--out",
            str(out),
            "--workers",
            "1",
        ],
        runner=ff.fake_runner,
    )
    assert rc == 0
    ev = json.loads((out / "TST-FALS-001.json").read_text())
    assert ev["budget"] == 40 and ev["runs"] <= 40 and ev["runs"] == sum(r["runs"] for r in ev["log"])
    assert ev["worst_robustness"] < 0 and ev["violation_found"]
    assert ev["alpha_lo"] <= ev["alpha_star"] <= ev["alpha_hi"]
    assert ev["fingerprint"] == reqs["TST-FALS-001"].fingerprint
    assert ev["provenance"]["seed"] == 0 and "git_commit" in ev["provenance"]
    assert "freeswing falsify TST-FALS-001 --budget 40 --seed 0" in ev["reproduce"]["falsify"]
    # the worst scenario file replays to the same robustness through verify's replay
    mr = replay("TST-FALS-001", out / "TST-FALS-001-worst.toml", req_dir, runner=ff.fake_runner)
    assert mr.robustness == pytest.approx(ev["worst_robustness"], abs=1e-12)
    assert mr.verdict == "FAIL"
    # the critical scenario (alpha_hi) fails, barely
    mc = replay("TST-FALS-001", out / "TST-FALS-001-critical.toml", req_dir, runner=ff.fake_runner)
    assert mc.robustness == pytest.approx(ev["alpha"]["robustness_hi"], abs=1e-12) and mc.robustness < 0
    # the pin line goes into the requirement file and verify's plan runs that point
    pin = ev["pin"]
    assert tomllib.loads(pin["toml"])["pinned"][0] == pytest.approx(ev["worst"]["point"])
    assert pin["example"].startswith("@example(point=") and "# TST-FALS-001:" in pin["example"]
    # the pin line is a valid decorator expression: its arguments are the worst point and pair
    kwargs = eval(pin["example"].split("  #")[0][1:], {"example": lambda **kw: kw})
    assert kwargs == {"point": ev["worst"]["point"], "pair": (1, "AFTSMC")}
    text = ff.PLANTED.replace(
        "  samples = 2\n  quick_samples = 1\n", f"  samples = 2\n  quick_samples = 1\n  {pin['toml']}\n", 1
    )
    pinned = parse_requirements(text, "planted.toml")["TST-FALS-001"]
    assert pinned.plan.pinned[0] == pytest.approx(ev["worst"]["point"])
    rob = evaluate_point(pinned, pinned.plan.pinned[0], ff.fake_runner).robustness
    assert rob == pytest.approx(ev["worst_robustness"])
    # verify picks the evidence up beside its report: fields of the matrix, fresh fingerprint
    fz = load_falsification(out, reqs)
    assert set(fz) == {"TST-FALS-001"} and fz["TST-FALS-001"]["stale"] is False
    for k in ("budget", "runs", "worst_robustness", "alpha_star"):
        assert fz["TST-FALS-001"][k] == ev[k]
    changed = load_requirements_with(tmp_path, ff.PLANTED.replace("planted weakness", "planted weakness, edited"))
    assert load_falsification(out, changed)["TST-FALS-001"]["stale"] is True


def load_requirements_with(tmp_path, text):
    d = tmp_path / "req-changed"
    d.mkdir(exist_ok=True)
    (d / "planted.toml").write_text(text)
    return load_requirements(d)


def test_verify_report_shows_falsification(req_dir, tmp_path):
    from verification.harness.verify import run_verify

    reqs = load_requirements(req_dir)
    res = falsify(reqs["TST-FALS-001"], ff.fake_runner, budget=20, seed=0)
    write_falsification(res, tmp_path / "falsify", requirements_dir=req_dir, runner_name="fake")
    run_verify(
        reqs,
        tmp_path / "verify",
        ff.fake_runner,
        seed=0,
        quick=True,
        workers=1,
        runner_name="fake",
        requirements_dir=str(req_dir),
        only=["TST-FALS-001"],
    )
    html = (tmp_path / "verify" / "index.html").read_text()
    assert "α*" in html and "budget 20" in html


def test_same_seed_same_evidence_serial_and_pool(req_dir, tmp_path):
    """Identical evidence (but the timestamp) with 1 worker and a 2-process pool."""
    a, b = tmp_path / "a", tmp_path / "b"
    cli_main(
        [
            "TST-FALS-002",
            "--budget",
            "30",
            "--seed",
            "7",
            "--requirements",
            str(req_dir),
            "--out",
            str(a),
            "--workers",
            "1",
        ],
        runner=ff.fake_runner,
    )
    with LocalPoolExecutor(2) as ex:
        cli_main(
            ["TST-FALS-002", "--budget", "30", "--seed", "7", "--requirements", str(req_dir), "--out", str(b)],
            runner=ff.fake_runner,
            executor=ex,
        )
    ja = json.loads((a / "TST-FALS-002.json").read_text())
    jb = json.loads((b / "TST-FALS-002.json").read_text())
    ja["reproduce"] = jb["reproduce"] = None  # names the --out directory
    assert _strip(ja) == _strip(jb)
    # a different seed explores different points
    c = tmp_path / "c"
    cli_main(
        [
            "TST-FALS-002",
            "--budget",
            "30",
            "--seed",
            "8",
            "--requirements",
            str(req_dir),
            "--out",
            str(c),
            "--workers",
            "1",
        ],
        runner=ff.fake_runner,
    )
    jc = json.loads((c / "TST-FALS-002.json").read_text())
    assert [r["point"] for r in jc["log"]] != [r["point"] for r in ja["log"]]


def test_crashing_runs_are_inconclusive_not_worst(reqs):
    """Runs that raise (amplitude > 30 N.m) give no robustness: never the worst case; in the bisection
    they count as not holding, so alpha_hi may be a crash but alpha_lo never is."""
    text = ff.PLANTED.replace("dist_amplitude_Nm = [0.0, 4.0]", "dist_amplitude_Nm = [0.0, 8.0]")
    req = parse_requirements(text, "p.toml")["TST-FALS-002"]
    res = falsify(req, ff.nan_runner, budget=40, seed=0)
    assert res.worst.robustness is not None
    lo = res.alpha["alpha_lo"]
    assert lo * res.worst.point["dist_amplitude_Nm"] <= 30.0
    crashed = [r for r in res.runs if r.robustness is None]
    assert all(r.phase == "bisect" and r.verdict == "INCONCLUSIVE" for r in crashed)


# ----------------------------------------------------------------------------- real physics
INPROCESS_REQ = """
[[req]]
uid = "TST-FALS-BASE-001"
title = "Free-base attitude excursion (planted: too tight for large disturbances)"
statement = "In the first 0.3 s of task 1 the base turns by at most 1.9 deg."
rationale = "Measured: 1.62 deg without disturbance, 2.17 deg with 60 N.m constant torque on every active joint."
method = ["T"]
level = "subsystem"
status = "approved"
  [req.acceptance]
  formula = "always(att <= {max_deg})"
  params = { max_deg = 1.9 }
  signals = { att = "base_att_err_deg" }
  horizon_min_s = 0.3
  [req.envelope]
  dist_amplitude_Nm = [0.0, 60.0]
  link_mass_pct = [-10.0, 10.0]
  [req.scenarios]
  tasks = ["regulate-two-passive"]
  controllers = ["AFTSMC"]
  duration_s = 0.3
  base = { disturbance = { frequency_Hz = 0.0, phase_rad = 1.5707963267948966 } }
  samples = 1
  quick_samples = 1
    # the paper's law (observer and flight features off): the flight observer rejects the constant torque
    [req.scenarios.params]
    eta = 0.3
    observer_gain = 0.0
    reference_profile = "step"
    joint_rate_limit = 0.0
    observer_rate_limit = 0.0
    observer_filter_hz = 0.0
    angle_estimate = "measured"
"""


def test_inprocess_loop_planted_base_attitude(tmp_path):
    """On the real closed loop (in process: 0.12 s per 0.3 s run, the FMU path is tested by verify):
    the search finds the excursion, and independently run traces at alpha_lo and alpha_hi straddle the bound."""
    from verification.cosim.inprocess import run_inprocess
    from verification.harness.campaign import scenario_for
    from verification.harness.falsify import scale_disturbance
    from verification.harness.runners import InprocessRunner

    req = parse_requirements(INPROCESS_REQ, "inprocess.toml")["TST-FALS-BASE-001"]
    res = falsify(req, InprocessRunner(), budget=16, seed=0)
    assert res.sims <= 16 and res.violation_found
    w, al = res.worst, res.alpha
    assert al["alpha_lo"] < al["alpha_hi"] <= 1.0
    base = scenario_for(req, 1, "AFTSMC", w.point)
    peaks = []
    for alpha in (al["alpha_lo"], al["alpha_hi"]):
        tr = run_inprocess(scale_disturbance(base, alpha, (base.dist_amplitude, base.dist_bias)))
        peaks.append(float(np.max(np.degrees(np.linalg.norm(tr["base_att_err"], axis=1)))))
    assert peaks[0] <= 1.9 < peaks[1]
    assert w.robustness == pytest.approx(
        1.9 - float(np.max(np.degrees(np.linalg.norm(run_inprocess(base)["base_att_err"], axis=1)))), abs=1e-9
    )
    assert math.isfinite(al["alpha_star"])


# ----------------------------------------------------------------------------- --param
def test_param_override_reaches_every_run_and_marks_the_evidence(req_dir, reqs, tmp_path):
    """``--param NAME=VALUE``: every run's scenario carries the parameter; the evidence records it,
    reproduces it and has its own fingerprint (verify lists it as stale for the requirement)."""
    seen = []

    def runner(sc):
        seen.append(sc.param_dict().get("observer_gain"))
        return ff.fake_runner(sc)

    out = tmp_path / "falsify"
    rc = cli_main(
        [
            "TST-FALS-001",
            "--budget",
            "20",
            "--requirements",
            str(req_dir),
            "--out",
            str(out),
            "--param",
            "observer_gain=0",
            "--param",
            "eta=0.25",
        ],
        runner=runner,
        executor=SerialExecutor(),
    )
    assert rc == 0
    ev = json.loads((out / "TST-FALS-001.json").read_text())
    assert seen and all(v == 0.0 for v in seen), seen
    assert ev["params_override"] == {"observer_gain": 0.0, "eta": 0.25}
    assert "--param eta=0.25 --param observer_gain=0.0" in ev["reproduce"]["falsify"]
    assert ev["worst"]["scenario"]["params"]["observer_gain"] == 0.0
    assert ev["fingerprint"] != reqs["TST-FALS-001"].fingerprint
    assert load_falsification(out, reqs)["TST-FALS-001"]["stale"] is True
    # without --param: the requirement as written, an empty override
    seen.clear()
    cli_main(
        ["TST-FALS-001", "--budget", "20", "--requirements", str(req_dir), "--out", str(out)],
        runner=runner,
        executor=SerialExecutor(),
    )
    ev = json.loads((out / "TST-FALS-001.json").read_text())
    assert ev["params_override"] == {} and set(seen) == {10.0}  # the requirement's own (falsify_fakes)
    assert ev["fingerprint"] == reqs["TST-FALS-001"].fingerprint


@pytest.mark.parametrize(
    "bad,needle",
    [
        ("observer_gain", "NAME=VALUE"),
        ("observer_gain=fast", "NAME=VALUE"),
        ("=1", "NAME=VALUE"),
        ("observer_gain=nan", "NAME=VALUE"),
    ],
)
def test_param_override_bad_input_exit_2_one_line(req_dir, capsys, tmp_path, bad, needle):
    out = tmp_path / "out"
    rc = fcli.main(["falsify", "TST-FALS-001", "--param", bad, "--requirements", str(req_dir), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and needle in err, err
    rc = fcli.main(
        [
            "falsify",
            "TST-FALS-001",
            "--param",
            "eta=1",
            "--param",
            "eta=2",
            "--requirements",
            str(req_dir),
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "given twice" in err, err
    assert not out.exists()
