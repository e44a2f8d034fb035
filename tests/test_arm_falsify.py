"""``freeswing falsify REQ-ID --model ARM``: the worst-case search on another arm (docs/arms.md).

On the Shuttle RMS arm (models/shuttle_rms6.urdf, 6 joints, its default task-1 set {3, 5}):

* a tiny budget (9 runs, the in-process loop) gives a worst case whose robustness is that of
  re-running its written scenario under the derived criterion (the evidence's own ``freeswing
  replay ... --model`` line), and a violation exactly when it is negative;
* the search draws its disturbances from the derived envelope: a x the arm's I_eff plus f x each
  joint's rating (not the SSRMS's I_eff), on the arm's model with the set's failed joints
  (a recording runner: the search's scenarios, without simulating them);
* bad input is one line, exit 2, nothing written.
"""

import json
import math
import re
import shlex
from pathlib import Path

import pytest
from falsify_fakes import fake_trace

from verification import cli
from verification.harness.arm_falsify import arm_falsify_main, arm_requirement, parse_failed
from verification.harness.arm_requirements import arm_numbers, file_point
from verification.harness.arm_verify import FailureSet
from verification.harness.executors import SerialExecutor
from verification.harness.requirements import I_EFF_KGM2, load_requirements
from verification.harness.runners import InprocessRunner
from verification.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SHUTTLE = ROOT / "models" / "shuttle_rms6.urdf"
KEY = "T1-F3-F5"


@pytest.fixture(scope="module")
def shuttle():
    return arm_numbers(str(SHUTTLE))


def _rob(x):
    return {"inf": math.inf, "-inf": -math.inf}.get(x, x) if isinstance(x, str) else x


def test_a_tiny_budget_on_the_shuttle_arm_agrees_with_a_rerun_of_its_worst_point(tmp_path, shuttle, capsys):
    """CTL-CONV-002 (the sliding variable's reaching bound: a monitor of one short window), 9 runs."""
    out = tmp_path / "f"
    argv = ["CTL-CONV-002", "--model", str(SHUTTLE), "--budget", "9", "--seed", "3", "--out", str(out)]
    assert arm_falsify_main(argv, runner=InprocessRunner(), executor=SerialExecutor()) == 0
    ev = json.loads((out / f"CTL-CONV-002-{KEY}.json").read_text())
    assert ev["uid"] == f"CTL-CONV-002-{KEY}" and ev["runs"] == 9
    assert ev["arm"]["name"] == "shuttle_rms6" and ev["arm"]["failed_joints"] == [3, 5]
    assert ev["arm"]["failed_names"] == ["elbow_pitch", "wrist_yaw"]
    assert f"--model {SHUTTLE} --failed 3,5 --budget 9 --seed 3" in ev["reproduce"]["falsify"]
    # the worst point re-run from its written scenario under the derived criterion, by the evidence's own line
    sc = load_scenario(out / f"CTL-CONV-002-{KEY}-worst.toml")
    assert sc.failed_joints == (3, 5) and sc.n == 6
    line = shlex.split(ev["reproduce"]["replay_worst"])
    assert line[:2] == ["freeswing", "replay"] and "--model" in line
    capsys.readouterr()
    assert cli.main(line[1:] + ["--inprocess"]) == 0
    said = capsys.readouterr().out.strip().splitlines()[-1]
    m = re.fullmatch(rf"CTL-CONV-002-{KEY} on shuttle_rms6: (\w+) robustness (\S+) (.*)", said)
    assert m, said
    worst = _rob(ev["worst_robustness"])
    assert float(m[2]) == worst and m[1] == ev["worst_verdict"]
    assert math.isfinite(worst) and ev["violation_found"] is (worst < 0)
    assert min(_rob(r["robustness"]) for r in ev["log"] if r["phase"] == "search") == worst
    req = arm_requirement(load_requirements(), shuttle, "CTL-CONV-002", FailureSet(1, (3, 5)))
    assert ev["criterion"]["formula"] == req.criterion.formula and ev["fingerprint"] == req.fingerprint
    assert ev["pin"]["point"] == ev["worst"]["point"] and ev["pin"]["failure_set"] == KEY


class _Recorder:
    """Records each scenario of the search (disturbance per joint, model, failed joints); the
    closed-form fake trace stands in for the simulation."""

    def __init__(self):
        self.seen = []

    def __call__(self, sc):
        self.seen.append((sc.name, list(sc.dist_amplitude), list(sc.dist_bias), sc.model_file, sc.failed_joints))
        return fake_trace(sc.replace(comm_step=0.05))  # 20 samples a second: the monitor's cost


def test_the_search_space_is_the_envelope_derived_for_the_arm(tmp_path, shuttle):
    rec = _Recorder()
    out = tmp_path / "f"
    argv = ["CTL-TRQ-001", "--model", str(SHUTTLE), "--failed", "elbow_pitch,wrist_yaw", "--budget", "20"]
    assert arm_falsify_main(argv + ["--out", str(out)], runner=rec, executor=SerialExecutor()) == 0
    ev = json.loads((out / f"CTL-TRQ-001-{KEY}.json").read_text())
    env = ev["envelope"]
    ieff, rating = shuttle.i_eff_kgm2, shuttle.torque_rating_Nm
    assert ev["arm"]["i_eff_kgm2"] == list(ieff) and ieff[0] > 50 * I_EFF_KGM2[0]
    a_max, f_max = env["dist_accel_radps2"][1], env["dist_rating_fraction"][1]
    assert env["dist_rating_fraction"] == [0.0, pytest.approx(10.0 / 2332.0)]
    search = [s for s in rec.seen if "alpha" not in s[0]]
    assert len(search) >= 5
    for _, amp, bias, model, failed in search:
        assert failed == (3, 5) and Path(model).name.startswith("shuttle_rms6")
        assert len(amp) == len(bias) == 6
        for j in range(6):
            assert 0.0 <= amp[j] <= a_max * ieff[j] + f_max * rating[j] + 1e-9
            assert abs(bias[j]) <= env["dist_bias_accel_radps2"][1] * ieff[j] + 1e-9
    # the arm's I_eff, not the SSRMS's: shoulder amplitudes the SSRMS's envelope never reaches
    assert max(amp[0] for _, amp, *_ in search) > a_max * I_EFF_KGM2[0] + f_max * 2332.0
    for r in ev["log"]:  # each logged point is the scenario's per-joint torque a I_eff + f R
        p = r["point"]
        assert env["dist_accel_radps2"][0] <= p["dist_accel_radps2"] <= a_max
    w = ev["worst"]["point"]
    amp = ev["worst"]["scenario"]["disturbance"]["amplitude_Nm"]
    assert amp == pytest.approx(
        [w["dist_accel_radps2"] * i + w["dist_rating_fraction"] * r for i, r in zip(ieff, rating)]
    )
    # the pin in the file's units: the rating fraction as the file's N.m of the SSRMS's 2332 N.m
    assert ev["pin"]["file_point"]["dist_amplitude_Nm"] == pytest.approx(w["dist_rating_fraction"] * 2332.0)
    assert "dist_rating_fraction" not in ev["pin"]["file_point"]


def test_the_pin_in_the_file_units_inverts_the_rescaling(shuttle):
    p = {"dist_rating_fraction": 0.002, "dist_accel_radps2": 0.1}
    assert file_point(p, shuttle) == {"dist_amplitude_Nm": 0.002 * 2332.0, "dist_accel_radps2": 0.1}
    assert parse_failed(None, shuttle) == (3, 5) and parse_failed("wrist_yaw, 3", shuttle) == (3, 5)


@pytest.mark.parametrize(
    "extra, says",
    [
        (["--fmu-dir", "models"], "--model and --fmu-dir: give one"),
        (["--failed", "1"], "the failure set T1-F1 (shoulder_yaw) of shuttle_rms6 is infeasible: "),
        (["--failed", "2,4"], "the failure set T1-F2-F4 (shoulder_pitch, wrist_pitch) of shuttle_rms6 is infeasible"),
        (["--failed", "elbow"], "joint 'elbow' is not on shuttle_rms6; allowed: joint numbers 1..6 or names"),
        (["--failed", "7"], "joint '7' is not on shuttle_rms6"),
        (["--failed", "3,3"], "a joint given twice"),
        (["--failed", "1,2,3"], "3 failed joints on the 6-joint arm shuttle_rms6; allowed: at most"),
        (["--scheduler", "tcp://h:1"], "--scheduler: not with --model/--fmu-dir"),
        (["--budget", "3"], "--budget 3: too small for CTL-TRQ-001-T1-F3-F5"),
        (["--seed", "-1"], "--seed -1: allowed"),
    ],
)
def test_bad_input_is_one_line(tmp_path, capsys, extra, says):
    out = tmp_path / "f"
    rc = cli.main(["falsify", "CTL-TRQ-001", "--model", str(SHUTTLE), "--out", str(out)] + extra)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and says in err, err
    assert not out.exists()


@pytest.mark.parametrize(
    "argv, says",
    [
        (["CTL-ROB-001", "--model", str(SHUTTLE)], "REQ-ID CTL-ROB-001: not derived for shuttle_rms6 (the paper's"),
        (["CTL-BASE-001", "--model", str(SHUTTLE)], "not derived for shuttle_rms6 (no task-1 run)"),
        (["NOPE-1", "--model", str(SHUTTLE)], "REQ-ID NOPE-1: unknown requirement; allowed on another arm: "),
        (["CTL-TRQ-001", "--fmu-dir", str(ROOT / "models")], "no FreeFloatingManipulator.fmu"),
        (["CTL-TRQ-001", "--failed", "3,5"], "--failed: only with --model ARM or --fmu-dir DIR"),
    ],
)
def test_bad_requirement_or_arm_is_one_line(tmp_path, capsys, argv, says):
    out = tmp_path / "f"
    rc = cli.main(["falsify", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and says in err, err
    assert not out.exists()


def test_replay_on_an_arm_rejects_a_scenario_of_another_arm(tmp_path, capsys):
    toml = tmp_path / "ssrms.toml"
    toml.write_text('name = "s"\ntask = 1\ncontroller = "AFTSMC"\nduration_s = 1.0\n')  # the bundled SSRMS
    rc = cli.main(["replay", "CTL-TRQ-001", str(toml), "--model", str(SHUTTLE), "--inprocess"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert "a scenario of 7 joints; allowed: one of the 6-joint arm shuttle_rms6" in err
