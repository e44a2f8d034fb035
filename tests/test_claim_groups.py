"""Claims in requirement files: loading validates them, campaigns shared by children, a parent's shares."""

import pytest

from verification.cli import main as cli
from verification.harness.claim_groups import claim_campaigns, members_of
from verification.harness.claims import derived_seed
from verification.harness.requirements import RequirementsError, load_requirements, parse_requirements

CHILD = """
[[req]]
uid = "{uid}"
title = "t"
statement = "s"
rationale = "r"
parents = ["MIS-X"]
method = ["T"]
level = "subsystem"
status = "approved"
  [req.acceptance]
  formula = "always(tau <= {{rating}})"
  params = {{ rating = 2332.0 }}
  signals = {{ tau = "active[*].tau_abs" }}
  horizon_min_s = 5.0
  [req.envelope]
  link_mass_pct = [-20.0, 20.0]
  dist_frequency_Hz = [{flo}, 1.0]
  [req.scenarios]
  tasks = [{tasks}]
  controllers = ["AFTSMC"]
  duration_s = 5.0
  params = {{ eta = {eta} }}
  [req.claim]
  p_max = 0.1
  confidence = 0.9
  campaign = "{campaign}"
  [req.claim.distribution]
  link_mass_pct = {{ kind = "uniform", reason = "no preferred value" }}
  dist_frequency_Hz = {{ kind = "log-uniform", reason = "octaves alike" }}
"""
PARENT = """
[[req]]
uid = "MIS-X"
title = "t"
statement = "s"
rationale = "r"
method = ["T"]
level = "mission"
status = "approved"
  [req.claim]
  p_max = 0.1
  confidence = 0.9
  shares = {shares}
"""
T12 = '"regulate-two-passive", "track-passive-hold-base"'


def child(uid, campaign="MIS-X", flo=0.05, tasks=T12, eta=0.3):
    return CHILD.format(uid=uid, campaign=campaign, flo=flo, tasks=tasks, eta=eta)


def text(shares='{ "MIS-X" = 1.0 }', *children):
    kids = children or (child("CTL-A-001"), child("CTL-B-001", tasks='"track-passive-hold-base"'))
    return PARENT.format(shares=shares) + "".join(kids)


def test_children_share_one_campaign_per_task_and_the_seed_comes_from_its_name():
    reqs = parse_requirements(text(), "g.toml")
    assert [r.uid for r in members_of(reqs)["MIS-X"]] == ["CTL-A-001", "CTL-B-001"]
    camps = claim_campaigns(reqs)
    assert [(c.key, c.members) for c in camps] == [
        ("MIS-X/task1/AFTSMC", ("CTL-A-001",)),
        ("MIS-X/task2/AFTSMC", ("CTL-A-001", "CTL-B-001")),
    ]
    assert {c.seed for c in camps} == {derived_seed("MIS-X")}
    assert reqs["MIS-X"].claim.shares == (("MIS-X", 1.0),)


@pytest.mark.parametrize(
    "body, field, words",
    [
        (text(None, child("CTL-A-001"), child("CTL-B-001", flo=0.1)), "claim.distribution", "frozen distribution"),
        (text(None, child("CTL-A-001"), child("CTL-B-001", eta=0.1)), "scenarios", "one scenario per sample"),
        (
            text('{ "MIS-X" = 0.5, "CTL-B-001" = 0.4 }', child("CTL-A-001"), child("CTL-B-001", "CTL-B-001")),
            "claim.shares",
            "summing to 1",
        ),
        (text('{ "MIS-X" = 1.0 }', child("CTL-A-001"), child("CTL-B-001", "CTL-B-001")), "claim.shares", "no share"),
        (text('{ "MIS-X" = 0.5, "NOPE" = 0.5 }'), "claim.shares.NOPE", "no child's claim names it"),
    ],
)
def test_bad_groups_are_problems_naming_the_field(body, field, words):
    body = body.replace("shares = None", 'shares = { "MIS-X" = 1.0 }')
    with pytest.raises(RequirementsError) as ei:
        parse_requirements(body, "g.toml")
    hit = [p for p in ei.value.problems if p.field == field]
    assert hit and words in hit[0].message, [str(p) for p in ei.value.problems]


def test_a_child_on_runs_without_a_claim_is_a_problem_of_the_parent():
    bare = child("CTL-B-001").split("  [req.claim]")[0]
    with pytest.raises(RequirementsError, match="child CTL-B-001 is judged on runs and states no claim"):
        parse_requirements(text('{ "MIS-X" = 1.0 }', child("CTL-A-001"), bare), "g.toml")


def test_a_bad_claim_in_a_file_is_one_line_and_exit_2(tmp_path, capsys):
    old = "p_max = 0.1\n  confidence = 0.9\n  campaign"
    body = text().replace(old, old.replace("0.1", "1.5"), 1)
    (tmp_path / "r.toml").write_text(body)
    rc = cli(["verify", "--requirements", str(tmp_path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "Traceback" not in err
    assert "requirement CTL-A-001: field 'claim.p_max'" in err and "0 < p_max < 1" in err
    assert not (tmp_path / "out").exists()


def test_the_shipped_claims_state_the_flight_configuration_claim():
    reqs = load_requirements()
    mis = reqs["MIS-001"].claim
    assert (mis.p_max, mis.confidence) == (1e-3, 0.95)
    assert sum(s for _, s in mis.shares) == pytest.approx(1.0, abs=1e-12)
    kids = [reqs[k] for k in reqs.children("MIS-001")]
    on_runs = [k for k in kids if k.criterion is not None]
    assert {k.uid for k in on_runs} >= {"CTL-CONV-001", "CTL-OBS-001", "CTL-OBS-002", "CTL-JNT-001"}
    for k in on_runs:
        assert (k.claim.p_max, k.claim.confidence) == (1e-3, 0.95), k.uid
        assert k.claim.dims == tuple(sorted(k.envelope)), k.uid  # every envelope dimension stated
        assert all(d.reason for _, d in k.claim.distribution)
    groups = {n: [r.uid for r in g] for n, g in members_of(reqs).items()}
    assert set(groups["MIS-001"]) == {"CTL-CONV-001", "CTL-TRQ-001", "CTL-BASE-001", "CTL-JNT-001"}
    assert groups["CTL-OBS-001"] == ["CTL-OBS-001"]  # truth = nominal: a box of its own
    assert {n for n, _ in mis.shares} == set(groups)
