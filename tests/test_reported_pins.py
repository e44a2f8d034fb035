"""A "reported" pinned run: shown in the evidence, not counted in the verdict."""

from __future__ import annotations

import pytest

from verification.harness.campaign import RunRecord, _own_verdict, plan_campaign
from verification.harness.requirements import RequirementsError, RequirementSet, load_requirement_file

_REQ = """
[[req]]
uid = "CTL-TST-001"
title = "t"
statement = "s"
rationale = "r"
method = ["T"]
level = "subsystem"
status = "approved"
  [req.acceptance]
  formula = "always(rate <= {{rate_max}})"
  params  = {{ rate_max = 0.0698 }}
  signals = {{ rate = "active[*].rate_abs" }}
  horizon_min_s = 1.0
  [req.envelope]
  friction_fraction = [0.0, 0.05]
  link_mass_pct     = [-20.0, 20.0]
  [req.scenarios]
  tasks = ["regulate-two-passive"]
  controllers = ["AFTSMC"]
  duration_s = 1.0
  base = {{ arm = {{ preset = "flight" }}, hardware = {{ hardware_profile = "nominal" }} }}
  nominal = {{ friction_fraction = 0.05 }}
  samples = 1
  REPORTED
"""


def _load(tmp_path, reported):
    p = tmp_path / "r.toml"
    p.write_text(_REQ.replace("REPORTED", reported).replace("{{", "{").replace("}}", "}"))
    return load_requirement_file(p)


def test_a_reported_point_takes_its_profile_and_is_planned_as_its_own_kind(tmp_path):
    (req,) = _load(tmp_path, 'reported = [ { hardware_profile = "pessimistic", link_mass_pct = 30.0 } ]')
    (point,) = req.plan.reported
    # outside the box is allowed (a case beyond the envelope); the profile's own hardware values apply
    assert point["hardware_profile"] == "pessimistic" and point["link_mass_pct"] == 30.0
    assert "friction_fraction" not in point
    units = plan_campaign(RequirementSet({req.uid: req}))
    kinds = sorted(ev.kind for u in units for ev in u.evaluations)
    assert kinds == ["nominal", "reported", "sample"]
    rep = next(u for u in units if u.evaluations[0].kind == "reported")
    hw = dict(rep.scenario.hardware)
    assert hw["hardware_profile"] == "pessimistic" and "friction_coulomb" not in hw
    nom = next(u for u in units if u.evaluations[0].kind == "nominal")
    assert dict(nom.scenario.hardware)["friction_coulomb"] == pytest.approx(0.05 * 2332.0)


def _rec(kind, verdict):
    return RunRecord("X", kind, 0, 1, "AFTSMC", {}, 0, {}, {"verdict": verdict}, "k", "ok")


def test_a_failing_reported_run_does_not_decide_the_verdict_but_a_failing_pin_does():
    assert _own_verdict([_rec("nominal", "PASS"), _rec("reported", "FAIL")], [])[0] == "PASS"
    assert _own_verdict([_rec("nominal", "PASS"), _rec("pinned", "FAIL")], [])[0] == "FAIL"


@pytest.mark.parametrize(
    "reported, msg",
    [
        ('reported = [ { hardware_profile = "worst" } ]', "scenarios.reported[0].hardware_profile"),
        ("reported = [ {}, {} ]", "must be a list of at most one point"),
        ("reported = [ { bits = 3.0 } ]", "scenarios.reported[0]"),
    ],
)
def test_bad_reported_points_are_named(tmp_path, reported, msg):
    with pytest.raises(RequirementsError) as ei:
        _load(tmp_path, reported)
    assert msg in str(ei.value)


def test_a_reported_point_prints_its_profile_by_name():
    from verification.harness.report import _point_text

    assert _point_text({"hardware_profile": "pessimistic", "link_mass_pct": 1.23456}) == (
        "hardware_profile=pessimistic, link_mass_pct=1.235"
    )
