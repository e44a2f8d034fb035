"""Requirements at another arm's numbers (verification/harness/arm_requirements.py): the SSRMS's
own numbers give back every committed table and fingerprint; another arm's numbers give the same
rules at its ratings, rate limits and I_eff; the failure-set rule; bad input of
``freeswing verify --model/--fmu-dir``."""

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

from verification.arm.inertia import arm_i_eff
from verification.harness.arm_requirements import (
    NOT_DERIVED,
    SSRMS_RATING_NM,
    arm_numbers,
    derive_requirements,
    derived_set,
    obs_bound,
    ssrms_numbers,
)
from verification.harness.arm_verify import candidate_sets
from verification.harness.requirements import (
    I_EFF_KGM2,
    RequirementsError,
    load_requirements,
    parse_tables,
    point_to_scenario_dict,
)
from verification.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
FREEFLYER = ROOT / "models" / "freeflyer7.xml"


@pytest.fixture(scope="module")
def reqs():
    return load_requirements()


def test_the_ssrms_numbers_give_back_every_committed_table_and_fingerprint(reqs):
    derived = derived_set(reqs, ssrms_numbers())
    assert derived.uids == reqs.uids
    for r in reqs:
        assert derived[r.uid].raw == r.raw, r.uid
        assert derived[r.uid].fingerprint == r.fingerprint, r.uid
    # the numbers are computed, not copied: the formulas give the files' values at the SSRMS's numbers
    ssrms = ssrms_numbers()
    tol = obs_bound(0.28, max(I_EFF_KGM2), 1.0, 0.2, 0.28)
    assert 26.2 < tol < 26.3 and reqs["CTL-OBS-001"].params["tol"] == 26.3
    assert min(ssrms.rate_limit_rad_s) == 0.0698 and 4 * math.radians(20.0) / 0.0698 == pytest.approx(20.0, abs=0.01)


def _scaled(arm, rating=1.0, rate=1.0, ieff=1.0):
    return dataclasses.replace(
        arm,
        torque_rating_Nm=tuple(r * rating for r in arm.torque_rating_Nm),
        rate_limit_rad_s=tuple(w * rate for w in arm.rate_limit_rad_s),
        i_eff_kgm2=tuple(i * ieff for i in arm.i_eff_kgm2),
    )


def _tables(reqs, arm, **kw):
    tables, _ = derive_requirements(reqs, arm, **kw)
    return {t["uid"]: t for t in tables}


def test_every_bound_follows_the_arm_by_its_rule_never_kept_at_the_ssrms_value(reqs):
    """Half the ratings halve the torque bounds and the disturbance, twice the rate limit doubles the
    rate bound and halves the deadline (down to 0.1 s), a tenth of the I_eff scales CTL-OBS-001/002."""
    s = ssrms_numbers()
    t = _tables(reqs, _scaled(s, rating=0.5, rate=2.0, ieff=0.1))
    assert t["CTL-TRQ-001"]["acceptance"]["params"]["rating"] == 1166.0
    assert t["CTL-SMOOTH-001"]["acceptance"]["params"]["hf_max"] == 11.66
    assert t["CTL-JNT-001"]["acceptance"]["params"]["rate_max"] == 0.1396
    assert t["CTL-CONV-001"]["acceptance"]["params"]["T"] == 10.0  # 4 x 20 deg / 0.1396 = 10.002 s
    assert t["CTL-CONV-001"]["scenarios"]["duration_s"] == 15.0 == t["CTL-CONV-001"]["acceptance"]["horizon_min_s"]
    assert t["CTL-TRQ-001"]["envelope"]["dist_amplitude_Nm"] == [0.0, 5.0]
    tol = t["CTL-OBS-001"]["acceptance"]["params"]["tol"]
    assert tol == 2.63 and t["CTL-OBS-002"]["acceptance"]["params"]["tol"] == 5.26
    assert t["CTL-TRQ-001"]["scenarios"]["profile"]["i_eff_kgm2"] == pytest.approx([0.1 * i for i in I_EFF_KGM2])


def test_per_joint_ratings_are_spelled_over_the_active_joints(reqs):
    arm = arm_numbers(str(FREEFLYER))
    assert arm.torque_rating_Nm == (40.0,) * 4 + (15.0,) * 3 and arm.controller_rate_limit == 0.0873
    # I_eff: the truth model at the home pose, 4 significant digits
    truth = arm_i_eff(FREEFLYER, "truth", q0=[0.0] * 7)
    assert arm.i_eff_kgm2 == tuple(float(f"{v:.3e}") for v in truth) and arm.i_eff_kgm2[1] == 6.5
    t = _tables(reqs, arm, task=1, failed=(4, 6))
    acc = t["CTL-TRQ-001"]["acceptance"]
    assert acc["params"] == {"rating_1": 40.0, "rating_2": 40.0, "rating_3": 40.0, "rating_5": 15.0, "rating_7": 15.0}
    assert acc["signals"]["tau_5"] == "active[4].tau_abs" and acc["signals"]["tau_7"] == "active[5].tau_abs"
    assert t["CTL-JNT-001"]["acceptance"]["params"] == {"rate_max": 0.0873}  # one limit: the file's form
    assert t["CTL-CONV-001"]["acceptance"]["params"]["T"] == 15.9
    assert t["CTL-OBS-001"]["acceptance"]["params"]["tol"] == 0.193  # 0.28 x 6.5 kg.m^2 (joint 2)
    env = t["CTL-CONV-001"]["envelope"]
    assert "dist_amplitude_Nm" not in env and env["dist_rating_fraction"] == [0.0, 10.0 / SSRMS_RATING_NM]
    base = t["CTL-CONV-001"]["scenarios"]["base"]
    assert base["model_file"] == str(FREEFLYER) and "arm" not in base and base["failed_joints"] == [4, 6]
    assert set(NOT_DERIVED) <= set(reqs.uids) and not set(NOT_DERIVED) & set(t)
    derived = parse_tables(list(t.values()), "freeflyer7")
    assert "claim" not in derived["CTL-CONV-001"].raw


def test_a_rating_fraction_and_the_friction_are_per_joint_on_the_scenario(reqs):
    arm = arm_numbers(str(FREEFLYER))
    derived = parse_tables(list(_tables(reqs, arm, task=1, failed=(4, 6)).values()), "freeflyer7")
    req = derived["CTL-CONV-001"]
    point = dict(req.plan.nominal, dist_rating_fraction=0.004, dist_accel_radps2=0.1, friction_fraction=0.05)
    sc = scenario_from_dict(point_to_scenario_dict(req.plan, 1, "AFTSMC", point))
    want = [0.004 * r + 0.1 * i for r, i in zip(arm.torque_rating_Nm, arm.i_eff_kgm2)]
    assert sc.dist_amplitude == pytest.approx(want, rel=1e-12)
    d = point_to_scenario_dict(req.plan, 1, "AFTSMC", point)
    assert d["hardware"]["friction_coulomb"] == pytest.approx([0.05 * r for r in arm.torque_rating_Nm])
    assert d["hardware"]["friction_viscous"] == pytest.approx([0.05 * r / 0.0873 for r in arm.torque_rating_Nm])


def test_a_rating_fraction_without_the_ratings_is_a_problem(reqs):
    t = dict(reqs["CTL-CONV-002"].raw)
    env = dict(t["envelope"])
    env["dist_rating_fraction"] = [0.0, 0.004]
    t.update(envelope=env, parents=[])
    with pytest.raises(RequirementsError, match="needs scenarios.profile.rating_Nm"):
        parse_tables([t], "x")


def test_the_failure_set_rule():
    """Task 1: every set of one and two failed joints within J_MAX(n) leaving more active joints
    than controlled variables; task 2: every single joint on an arm of 6 joints or more."""
    six = candidate_sets(6)
    assert sum(t == 1 for t, _ in six) == 6 + 15 and [f for t, f in six if t == 2] == [(j,) for j in range(1, 7)]
    assert len(candidate_sets(7)) == 7 + 21 + 7
    three = candidate_sets(3)  # J_MAX(3) = 1: one failed joint, no task 2
    assert three == [(1, (1,)), (1, (2,)), (1, (3,))]


def _verify(tmp_path, *args):
    return subprocess.run(
        [sys.executable, "-c", "import sys; from verification import cli; sys.exit(cli.main(sys.argv[1:]))"]
        + ["verify", "--out", str(tmp_path / "out"), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (["--model", "nothere.urdf"], "nothere.urdf"),
        (["--model", str(FREEFLYER), "--fmu-dir", "build"], "give one"),
        (["--fmu-dir", "tests"], "no FreeFloatingManipulator.fmu"),
        (["--end-effector", "tool0"], "only with --model"),
        (["--model", str(FREEFLYER), "--full"], "--full: not with --model"),
        (["--model", str(FREEFLYER), "--only", "PLT-MOM-001"], "not a requirement derived for another arm"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, message):
    res = _verify(tmp_path, *args)
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and message in res.stderr
    assert not (tmp_path / "out").exists()
