"""Requirement files: the shipped set loads, the schema rejects bad input with one clear line.

The bad-input catalogue runs the real command line (``freeswing verify``): exit code 2, one line
on stderr naming file, requirement uid and field, no traceback, and an existing report
directory left untouched.
"""

import json
from pathlib import Path

import pytest

from verification.harness.requirements import (
    DEFAULT_REQUIREMENTS_DIR,
    I_EFF_KGM2,
    RequirementsError,
    fingerprint,
    load_requirements,
    parse_requirements,
    point_to_scenario_dict,
)
from verification.scenario import scenario_from_dict

INITIAL_SET = {
    "CTL-CONV-001",
    "CTL-CONV-002",
    "CTL-TRQ-001",
    "CTL-BASE-001",
    "CTL-ROB-001",
    "CTL-SMOOTH-001",
    "PLT-MOM-001",
    "FMU-CMP-001",
}


def test_shipped_requirements_load_with_the_initial_set_and_parents():
    reqs = load_requirements()
    assert INITIAL_SET <= set(reqs.uids)
    for r in reqs:
        assert r.statement and r.rationale and r.method
        for p in r.parents:
            assert p in reqs
        if r.uid in INITIAL_SET:
            assert r.criterion is not None and r.plan is not None and r.plan.pairs, r.uid
            assert r.criterion.horizon_min_s <= r.plan.duration_s
            assert r.parents, f"{r.uid} traces to no mission requirement"
    # every mission requirement is verified through children
    for r in reqs:
        if r.level == "mission":
            assert reqs.children(r.uid), r.uid


def test_fingerprint_is_content_based():
    a = {"uid": "X-1", "title": "t", "acceptance": {"params": {"T": 1.0, "a": 2}}}
    b = {"acceptance": {"params": {"a": 2, "T": 1.0}}, "title": "t", "uid": "X-1"}
    assert fingerprint(a) == fingerprint(b)
    c = json.loads(json.dumps(a))
    c["acceptance"]["params"]["T"] = 1.5
    assert fingerprint(c) != fingerprint(a)


# ----------------------------------------------------------------- the catalogue
BASE = """
[[req]]
uid = "TOP-001"
title = "Parent"
statement = "The whole works."
rationale = "Roll-up."
method = ["R"]
level = "mission"
status = "approved"

[[req]]
uid = "CTL-X-001"
title = "Converges"
statement = "Passive joints converge."
rationale = "Because."
parents = ["TOP-001"]
method = ["T", "A"]
level = "subsystem"
status = "approved"
  [req.acceptance]
  formula = "eventually[0:{T}](always[0:{dwell}](abs(e) <= {tol}))"
  params = { T = 4.0, dwell = 1.0, tol = 0.5 }
  signals = { e = "passive[*].err_deg" }
  horizon_min_s = 5.0
  sample_s = 0.05
  [req.envelope]
  link_mass_pct = [-20.0, 20.0]
  dist_amplitude_Nm = [0.0, 10.0]
  [req.scenarios]
  tasks = ["regulate-two-passive"]
  controllers = ["AFTSMC"]
  duration_s = 5.0
  base = { comm_step_s = 0.05, plant_step_s = 0.05 }
  params = { observer_gain = 10.0 }       # (the flight gain needs a control step <= 15.9 ms)
  samples = 1
"""


#: the trace criterion of BASE's CTL-X-001 (a checks-only acceptance replaces it)
_CRIT = (
    '  formula = "eventually[0:{T}](always[0:{dwell}](abs(e) <= {tol}))"\n'
    "  params = { T = 4.0, dwell = 1.0, tol = 0.5 }\n"
    '  signals = { e = "passive[*].err_deg" }\n'
    "  horizon_min_s = 5.0\n"
    "  sample_s = 0.05\n"
)


def _sub(old, new):
    def f(text):
        assert old in text, old
        return text.replace(old, new, 1)

    return f


def _chain(*fs):
    def f(text):
        for g in fs:
            text = g(text)
        return text

    return f


# name -> (mutation, uid expected in the message, field expected in the message)
CASES = {
    "bad-toml": (_sub('title = "Converges"', 'title = "Converges'), "CTL-X-001", "title"),
    "missing-statement": (_sub('statement = "Passive joints converge."\n', ""), "CTL-X-001", "statement"),
    "unknown-field": (_sub('level = "subsystem"', 'level = "subsystem"\ncolour = "red"'), "CTL-X-001", "colour"),
    "unknown-signal": (_sub('"passive[*].err_deg"', '"passive[*].err_dg"'), "CTL-X-001", "acceptance.signals.e"),
    "vector-signal-without-index": (_sub('"passive[*].err_deg"', '"q"'), "CTL-X-001", "acceptance.signals.e"),
    "formula-does-not-parse": (_sub("abs(e) <= {tol}))", "abs(e) <= {tol})"), "CTL-X-001", "acceptance.formula"),
    "unknown-placeholder": (_sub("<= {tol}", "<= {tolerance_deg}"), "CTL-X-001", "acceptance.formula"),
    "formula-variable-not-a-signal": (_sub("abs(e) <=", "abs(err) <="), "CTL-X-001", "acceptance.formula"),
    "unsupported-operator": (_sub("eventually[0:{T}]", "once[0:{T}]"), "CTL-X-001", "acceptance.formula"),
    "mixed-units": (
        _chain(
            _sub(
                'signals = { e = "passive[*].err_deg" }',
                'signals = { e = "passive[*].err_deg", tau = "tau_active_abs" }',
            ),
            _sub("abs(e) <= {tol}", "(abs(e) <= {tol}) and (tau <= 2332)"),
        ),
        "CTL-X-001",
        "acceptance.formula",
    ),
    "horizon-shorter-than-formula": (
        _sub("horizon_min_s = 5.0", "horizon_min_s = 3.0"),
        "CTL-X-001",
        "acceptance.horizon_min_s",
    ),
    "bound-not-multiple-of-sample": (_sub("dwell = 1.0", "dwell = 0.97"), "CTL-X-001", "acceptance.formula"),
    "missing-acceptance-formula": (
        _sub('formula = "eventually[0:{T}](always[0:{dwell}](abs(e) <= {tol}))"\n', ""),
        "CTL-X-001",
        "acceptance.formula",
    ),
    "envelope-min-greater-than-max": (
        _sub("link_mass_pct = [-20.0, 20.0]", "link_mass_pct = [20.0, -20.0]"),
        "CTL-X-001",
        "envelope.link_mass_pct",
    ),
    "unknown-envelope-dimension": (
        _sub("dist_amplitude_Nm = [0.0, 10.0]", "dist_amp = [0.0, 10.0]"),
        "CTL-X-001",
        "envelope.dist_amp",
    ),
    "duplicate-uid": (
        _chain(_sub('uid = "TOP-001"', 'uid = "CTL-X-001"'), _sub('parents = ["TOP-001"]', "parents = []")),
        "CTL-X-001",
        "uid",
    ),
    "unknown-parent": (_sub('parents = ["TOP-001"]', 'parents = ["TOP-002"]'), "CTL-X-001", "parents"),
    "parent-cycle": (_sub('method = ["R"]', 'method = ["R"]\nparents = ["CTL-X-001"]'), "", "parents"),
    "bad-method-letter": (_sub('method = ["T", "A"]', 'method = ["T", "X"]'), "CTL-X-001", "method"),
    "bad-level": (_sub('level = "subsystem"', 'level = "subsytem"'), "CTL-X-001", "level"),
    "bad-status": (
        _sub('status = "approved"\n  [req.acceptance]', 'status = "done"\n  [req.acceptance]'),
        "CTL-X-001",
        "status",
    ),
    "bad-uid": (_sub('uid = "CTL-X-001"', 'uid = "ctl x 1"'), "ctl x 1", "uid"),
    "unknown-task": (_sub('tasks = ["regulate-two-passive"]', 'tasks = ["regulate"]'), "CTL-X-001", "scenarios.tasks"),
    "unknown-controller": (
        _sub('controllers = ["AFTSMC"]', 'controllers = ["PID"]'),
        "CTL-X-001",
        "scenarios.controllers",
    ),
    "duration-shorter-than-horizon": (
        _sub("duration_s = 5.0", "duration_s = 2.0"),
        "CTL-X-001",
        "scenarios.duration_s",
    ),
    "invalid-scenario-field": (
        _sub(
            "base = { comm_step_s = 0.05, plant_step_s = 0.05 }",
            "base = { comm_step_s = 0.05, plant_step_s = 0.05, failed_joints = [9] }",
        ),
        "CTL-X-001",
        "scenarios.base",
    ),
    "unknown-variant": (_sub('"passive[*].err_deg"', '"tsmc:passive[*].err_deg"'), "CTL-X-001", "acceptance.signals.e"),
    "unknown-check": (
        _sub("sample_s = 0.05", 'sample_s = 0.05\n  checks = ["lint"]'),
        "CTL-X-001",
        "acceptance.checks",
    ),
    "pinned-outside-envelope": (
        _sub("samples = 1", "samples = 1\n  pinned = [ { link_mass_pct = 50.0 } ]"),
        "CTL-X-001",
        "scenarios.pinned[0].link_mass_pct",
    ),
    "profile-amplitude-negative": (
        _sub("dist_amplitude_Nm = [0.0, 10.0]", "dist_amplitude_Nm = [0.0, 10.0]\n  dist_accel_radps2 = [-0.1, 0.28]"),
        "CTL-X-001",
        "envelope.dist_accel_radps2",
    ),
    "profile-on-a-short-joint-list": (
        _chain(
            _sub("dist_amplitude_Nm = [0.0, 10.0]", "dist_accel_radps2 = [0.0, 0.28]"),
            _sub("plant_step_s = 0.05 }", "plant_step_s = 0.05, disturbance = { amplitude_Nm = [1.0, 2.0] } }"),
        ),
        "CTL-X-001",
        "scenarios.base",
    ),
    "checks-only-acceptance-empty": (_sub(_CRIT, "  checks = []\n"), "CTL-X-001", "acceptance.checks"),
    "checks-only-acceptance-unknown-check": (
        _sub(_CRIT, '  checks = ["map-margin"]\n'),
        "CTL-X-001",
        "acceptance.checks",
    ),
    "req-is-a-table-not-an-array": (lambda t: t.replace("[[req]]", "[req]", 1).split("[[req]]")[0], "", "req"),
}


def test_catalogue_is_big_enough():
    assert len(CASES) >= 15


def test_base_text_is_valid():
    reqs = parse_requirements(BASE, "base.toml")
    assert reqs.children("TOP-001") == ["CTL-X-001"]


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_exit_2_one_line_naming_file_uid_field(case, tmp_path, capsys):
    from verification.cli import main

    mutate, uid, fld = CASES[case]
    d = tmp_path / "reqs"
    d.mkdir()
    (d / "group.toml").write_text(mutate(BASE))
    out = tmp_path / "report"
    out.mkdir()
    (out / "index.html").write_text("previous report")
    (out / "evidence").mkdir()
    (out / "evidence" / "OLD-1.json").write_text("{}")
    before = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))

    rc = main(["verify", "--requirements", str(d), "--out", str(out), "--workers", "1"])

    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    line = lines[0]
    assert "Traceback" not in err
    assert "group.toml" in line
    assert uid in line
    assert f"field '{fld}'" in line, line
    # nothing written, nothing half-overwritten
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == before
    assert (out / "index.html").read_text() == "previous report"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".report")]


def test_all_problems_are_collected_first_one_reported():
    text = _sub('level = "subsystem"', 'level = "subsytem"')(_sub('method = ["T", "A"]', 'method = ["X"]')(BASE))
    with pytest.raises(RequirementsError) as ei:
        parse_requirements(text, "two.toml")
    assert len(ei.value.problems) == 2
    assert "\n" not in str(ei.value) and "(and 1 more problem)" in str(ei.value)
    # across a process boundary (a campaign worker) the error stays whole
    import pickle

    back = pickle.loads(pickle.dumps(ei.value))
    assert str(back) == str(ei.value) and back.problems == ei.value.problems


def test_missing_directory_and_empty_directory(tmp_path, capsys):
    from verification.cli import main

    rc = main(["verify", "--requirements", str(tmp_path / "nope"), "--out", str(tmp_path / "o")])
    assert rc == 2 and "is not a directory" in capsys.readouterr().err
    rc = main(["verify", "--requirements", str(tmp_path), "--out", str(tmp_path / "o")])
    assert rc == 2 and "no *.toml" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_out_is_a_file_is_bad_input(tmp_path, capsys):
    from verification.cli import main

    f = tmp_path / "report.txt"
    f.write_text("x")
    rc = main(["verify", "--requirements", str(DEFAULT_REQUIREMENTS_DIR), "--out", str(f)])
    assert rc == 2 and "--out" in capsys.readouterr().err
    assert f.read_text() == "x"


def test_duplicate_uid_across_files(tmp_path):
    (tmp_path / "a.toml").write_text(BASE)
    (tmp_path / "b.toml").write_text(BASE.split("[[req]]")[0] + "[[req]]" + BASE.split("[[req]]")[2])
    with pytest.raises(
        RequirementsError, match=r"b\.toml: requirement CTL-X-001: field 'uid': duplicate uid \(also in .*a\.toml\)"
    ):
        load_requirements(tmp_path)


def test_example_in_docstring_is_valid(tmp_path):
    """The requirements.py module docstring example parses (docs do not rot)."""
    import verification.harness.requirements as R

    doc = R.__doc__
    block = doc[doc.index("    [[req]]") : doc.index("A requirement without")]
    text = "\n".join(ln[4:] if ln.startswith("    ") else ln for ln in block.splitlines())
    text = text.replace('"..."', '"x"').replace('parents   = ["MIS-001"]', "parents = []")
    text = text.replace('checks = ["fmu-validate"]       # optional non-trace checks (KNOWN_CHECKS)', "")
    text = text.replace(
        "pinned = [ { link_mass_pct = 20.0, dist_amplitude_Nm = 18.0 } ]", "pinned = [ { link_mass_pct = 20.0 } ]"
    )
    text = text.replace(
        'formula = "eventually[0:{T}](always[0:{dwell}](abs(e_deg) <= {tol}))"',
        'formula = "(eventually[0:{T}](always[0:{dwell}](abs(e_deg) <= {tol}))) and not '
        '(eventually[0:{T}](always[0:{dwell}](abs(e_t) <= {tol})))"',
    )
    text = text.replace(
        'signals = { e_deg = "passive[*].err_deg" }',
        'signals = { e_deg = "passive[*].err_deg", e_t = "tsmc:passive[*].err_deg" }',
    )
    reqs = parse_requirements(text, "doc.toml")
    r = reqs["CTL-CONV-001"]
    assert r.plan.task_params == {2: {"eta": 0.05}}
    assert "params.eta" in r.envelope and r.plan.variants["tsmc"]["controller"] == "TSMC"


# ----------------------------------------------------------------- the study's disturbance profile
PROFILED = BASE.replace(
    "dist_amplitude_Nm = [0.0, 10.0]",
    "dist_amplitude_Nm = [0.0, 10.0]\n  dist_accel_radps2 = [0.0, 0.28]\n  dist_bias_accel_radps2 = [-0.28, 0.28]",
)


def test_profile_dimensions_set_per_joint_torques_a_times_i_eff_on_top_of_the_uniform_part():
    req = parse_requirements(PROFILED, "p.toml")["CTL-X-001"]
    assert req.plan.nominal["dist_accel_radps2"] == 0.0 and req.plan.nominal["dist_bias_accel_radps2"] == 0.0
    point = {"dist_amplitude_Nm": 2.0, "dist_accel_radps2": 0.28, "dist_bias_accel_radps2": -0.1}
    sc = scenario_from_dict(point_to_scenario_dict(req.plan, 1, "AFTSMC", point))
    assert sc.dist_amplitude == pytest.approx([2.0 + 0.28 * i for i in I_EFF_KGM2])
    assert sc.dist_bias == pytest.approx([-0.1 * i for i in I_EFF_KGM2])
    assert sc.dist_amplitude[3] == pytest.approx(250.0, abs=0.1)  # joint 4: 2 + 248.0 N.m
    # a = 0 is the earlier envelope: the uniform amplitude alone, on every joint
    sc0 = scenario_from_dict(
        point_to_scenario_dict(req.plan, 1, "AFTSMC", dict(point, dist_accel_radps2=0.0, dist_bias_accel_radps2=0.0))
    )
    assert sc0.dist_amplitude == pytest.approx([2.0] * 7) and sc0.dist_bias == pytest.approx([0.0] * 7)


def test_profile_matches_the_study_scenarios_and_their_truth_model_inertias():
    """I_EFF_KGM2 is the study's table: 0.28 x I_eff gives study_task1's amplitudes (0.1 N.m
    rounding), and 1/[M^-1]_ii of study_task1's truth model at q0 gives I_eff (the rounding of the
    table: 4 significant digits)."""
    import mujoco
    import numpy as np

    from verification.scenario import load_scenario
    from verification.study.delta import _models
    from verification.study.scenarios import __file__ as scen_init

    sc = load_scenario(Path(scen_init).parent / "study_task1.toml")
    amp = np.asarray(sc.dist_amplitude)
    act = np.ones(7, bool)
    act[list(sc.passive_index)] = False
    np.testing.assert_allclose(amp[act], 0.28 * np.asarray(I_EFF_KGM2)[act], atol=0.06, rtol=2e-3)
    truth, _ = _models(sc)
    d = mujoco.MjData(truth)
    d.qpos[3] = 1.0
    d.qpos[7:14] = sc.q0
    mujoco.mj_forward(truth, d)
    minv = np.zeros((truth.nv, truth.nv))
    mujoco.mj_solveM(truth, d, minv, np.eye(truth.nv))
    i_eff = 1.0 / np.diag(minv)[6:13]
    np.testing.assert_allclose(i_eff, I_EFF_KGM2, rtol=5e-3)


def test_checks_only_acceptance_is_judged_by_its_checks(tmp_path):
    text = _sub(_CRIT, '  checks = ["map-flight-margin"]\n')(BASE)
    reqs = parse_requirements(text, "base.toml")
    r = reqs["CTL-X-001"]
    assert r.criterion is None and r.checks == ("map-flight-margin",)


def test_shipped_map_requirements_are_checks_on_the_map():
    reqs = load_requirements()
    assert reqs["CTL-ROB-002"].checks == ("map-same-eta-margin",) and reqs["CTL-ROB-002"].criterion is None
    assert reqs["CTL-ROB-003"].checks == ("map-flight-margin",) and reqs["CTL-ROB-003"].parents == ("MIS-001",)
