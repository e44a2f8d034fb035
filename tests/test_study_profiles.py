"""The profile table of ``freeswing compare``: the flight configuration and the paper's law (Jia et al.
2021) on the flight arm under each hardware profile.

* the plan: 4 profiles x 2 tasks x 2 controllers, each scenario the study's task scenario on the
  flight arm with only the law, eta and the hardware changed; the study's own runs untouched;
* the metric max |tau_dist - tau_dist_hat| after 1 s on a synthetic trace with a known answer;
* compare.json through ``run_study`` (shortened): ``hardware_profile`` on every run, both schemas;
* the full table at full length (16 runs through the compiled loop): its rows and columns, the
  flight configuration's joint rate within the SSRMS-class limit on the ideal profile, and the
  estimate's error larger under "pessimistic" than under "ideal" for each controller and task.
"""

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from controller_fmu.flight import JOINT_RATE_LIMIT, PAPER_LAW
from verification import study as C
from verification.scenario import ARM_PRESETS, Scenario
from verification.study.markdown import PROFILE_COLUMNS, profile_section
from verification.study.plan import DIST_EST_FROM_S, PROFILE_NAMES, PROFILE_NOISE_SEED
from verification.study.profile_table import execute_profile, split_runs
from verification.trace import Trace

PROFILES = ("ideal", "optimistic", "nominal", "pessimistic")


# --------------------------------------------------------------------------- plan
def test_profile_plan_covers_every_profile_task_and_controller():
    assert PROFILE_NAMES == PROFILES
    cells = {(s.task, s.configuration, s.profile) for s in C.PROFILE_RUNS}
    assert cells == {(t, c, p) for t in (1, 2) for c in ("flight", "paper") for p in PROFILES}
    assert len(C.PROFILE_RUNS) == 16 and len({s.key for s in C.PROFILE_RUNS}) == 16
    # no key collides with a study run
    assert not {s.key for s in C.PROFILE_RUNS} & {j[0].key for j in C.plan_jobs(False)}
    quick = C.profile_jobs(True)
    assert sorted((s.task, s.configuration, s.profile) for s, _ in quick) == sorted(
        (1, c, p) for c in ("flight", "paper") for p in ("ideal", "nominal")
    )
    assert len(C.profile_jobs(False)) == 16


def test_profile_scenarios_differ_only_in_law_eta_and_hardware():
    armature, gear = ARM_PRESETS["flight"]
    assert np.all(np.asarray(armature) > 0)  # the flight arm carries drive inertia
    for spec, sc in C.profile_jobs(False):
        ref = C.study_scenario(spec.task)
        p = sc.param_dict()
        assert sc.controller == "AFTSMC" and p["eta"] == C.PROFILE_ETA == 0.3
        assert sc.armature == armature and sc.gear_ratio == gear
        assert dict(sc.hardware) == {"hardware_profile": spec.profile, "noise_seed": PROFILE_NOISE_SEED}
        if spec.configuration == "paper":
            assert p["observer_gain"] == 0.0 and p["K_n"] == C.headline_k_n(ref)
            for k, v in PAPER_LAW.items():
                assert p[k] == v
        else:  # the controller's defaults: nothing beyond eta and the task's own parameters
            assert set(p) == set(ref.param_dict())
        # the same task: uncertainty, disturbance, pose, failures, duration
        same = dataclasses.replace(
            sc,
            controller=ref.controller,
            name=ref.name,
            params=ref.params,
            armature=ref.armature,
            gear_ratio=ref.gear_ratio,
            hardware=ref.hardware,
        )
        assert same == ref
        # every parameter of the task other than eta is kept
        assert {k: p[k] for k in ref.param_dict() if k != "eta"} == {
            k: v for k, v in ref.param_dict().items() if k != "eta"
        }


def test_study_runs_keep_the_paper_arm_and_exact_sensing():
    for spec, _K_n, _h, sc, _ds in C.plan_jobs(False):
        assert sc.hardware == () and sc.is_paper_arm, spec.key


# --------------------------------------------------------------------------- metric
def test_dist_estimate_error_against_hand_computation():
    h, T = 0.01, 3.0
    t = np.arange(0.0, T + h / 2, h)
    N = t.size
    sc = Scenario(task=1, failed_joints=(4, 6))
    pas = sc.passive_index
    tgt = np.array(sc.q0)[pas]
    td = np.zeros((N, 7))
    th = np.zeros((N, 7))
    td[:, 0] = 50.0 * np.sin(t)
    th[:, 0] = 50.0 * np.sin(t - 0.1)  # a lagging estimate: |error| <= 100 sin(0.05)
    td[np.argmin(np.abs(t - 0.5)), 1] = 900.0  # before 1 s: excluded
    td[np.argmin(np.abs(t - 2.0)), 3] = 5000.0  # a passive joint (4): excluded
    sig = {
        "q": np.tile(sc.q0, (N, 1)),
        "qd": np.zeros((N, 7)),
        "s": np.zeros((N, 2)),
        "e": np.zeros((N, 2)),
        "tau": np.zeros((N, 7)),
        "base_att_err": np.zeros((N, 3)),
        "saturated": np.zeros((N, 1)),
        "tau_dist": td,
        "tau_dist_hat": th,
    }
    meta = {"scenario": sc.to_dict(), "passive_index": [int(i) for i in pas], "target": list(tgt), "status": "ok"}
    m = C.run_metrics(Trace(t, sig, meta), b=0.03, duration=T)
    late = t >= DIST_EST_FROM_S
    expect = float(np.max(np.abs(50.0 * (np.sin(t[late]) - np.sin(t[late] - 0.1)))))
    assert m["max_dist_est_err_Nm"] == pytest.approx(expect, rel=1e-12)
    assert expect <= 100.0 * math.sin(0.05) + 1e-12
    del sig["tau_dist_hat"]
    assert C.run_metrics(Trace(t, sig, meta), b=0.03, duration=T)["max_dist_est_err_Nm"] is None


# --------------------------------------------------------------------------- compare.json
def _check_types(r, fields):
    assert set(fields) <= set(r), sorted(set(fields) - set(r))
    for name, typ in fields.items():
        typ = typ if isinstance(typ, tuple) else (typ,)
        if float in typ:
            typ = typ + (int,)
        assert isinstance(r[name], typ), (r["key"], name, type(r[name]))


def test_compare_json_carries_the_hardware_profile(tmp_path):
    keys = ("t1-aftsmc-0.3", "t2-aftsmc-0.05", "prof-t1-flight-nominal", "prof-t2-paper-pessimistic")
    res = C.run_study(tmp_path, quick=False, workers=2, duration=1.0, keys=keys, figures=False)
    rows = json.loads((tmp_path / "compare.json").read_text())
    assert {r["key"] for r in rows} == set(keys)  # the study runs also with the K_n sweep (not --quick)
    assert all(isinstance(r["hardware_profile"], str) for r in rows)
    study, prof = split_runs(rows)
    assert {r["key"] for r in study} == {"t1-aftsmc-0.3", "t2-aftsmc-0.05"}
    for r in study:
        _check_types(r, C.RUN_FIELDS)
        assert r["hardware_profile"] == "ideal" and r["part"] == "study"
    for r in prof:
        _check_types(r, C.PROFILE_RUN_FIELDS)
        assert r["part"] == "profiles" and r["arm"] == "flight"
        assert r["hardware_profile"] == r["scenario"]["hardware"]["hardware_profile"]
    assert {r["hardware_profile"] for r in prof} == {"nominal", "pessimistic"}
    assert res["profile_runs"] == prof
    md = (tmp_path / "compare.md").read_text()
    assert "## 7c." in md and "## 2. The study against the paper" in md
    # the study's tables hold only the study's runs
    sec2 = md.split("## 2.")[1].split("## 3.")[0]
    assert "paper's law (" not in sec2 and "flight configuration" not in sec2
    # compare.md again from compare.json keeps the profile table
    (tmp_path / "compare.md").unlink()
    from verification.study.compare import rewrite_markdown

    assert "## 7c." in rewrite_markdown(tmp_path).read_text()


# --------------------------------------------------------------------------- the full table
@pytest.fixture(scope="module")
def table():
    return [execute_profile(job)["run"] for job in C.profile_jobs(False)]


def _md_rows(lines):
    rows = [ln for ln in lines if ln.startswith("| ")]
    header = [c.strip() for c in re.split(r"(?<!\\)\|", rows[0])[1:-1]]
    body = [[c.strip() for c in re.split(r"(?<!\\)\|", ln)[1:-1]] for ln in rows[1:]]
    return header, body


def test_profile_table_rows_and_columns(table):
    header, body = _md_rows(profile_section(table, quick=False))
    assert header == ["task", "controller", "hardware profile", *PROFILE_COLUMNS]
    for name in ("converged", "final err", "settle time", "peak", "max active-joint rate", "τ_dist − τ̂_dist"):
        assert any(name in h for h in header), name
    assert len(body) == 16 and all(len(r) == len(header) for r in body)
    assert {(r[0], r[1], r[2]) for r in body} == {
        (str(t), c, p) for t in (1, 2) for c in ("flight configuration", "paper's law") for p in PROFILES
    }
    by = {(r["task"], r["configuration"], r["hardware_profile"]): r for r in table}
    for r in body:
        run = by[(int(r[0]), "flight" if r[1].startswith("flight") else "paper", r[2])]
        assert float(r[4]) == pytest.approx(run["final_abs_err_deg"], abs=5e-4)
        assert float(r[6]) == pytest.approx(run["peak_abs_torque_Nm"], abs=0.5)
        assert float(r[7]) == pytest.approx(run["max_active_rate_rad_s"], abs=5e-5)


def test_flight_configuration_within_the_rate_limit_on_the_ideal_profile(table):
    for r in table:
        if r["configuration"] == "flight" and r["hardware_profile"] == "ideal":
            assert r["status"] == "ok" and r["converged"], r["key"]
            assert 0.0 < r["max_active_rate_rad_s"] <= JOINT_RATE_LIMIT, r["key"]
    # the check can fail: the paper's law on the same plant breaks the limit in task 1
    paper = next(r for r in table if r["key"] == "prof-t1-paper-ideal")
    assert paper["max_active_rate_rad_s"] > JOINT_RATE_LIMIT


def test_disturbance_estimate_worse_under_pessimistic_than_ideal(table):
    by = {(r["task"], r["configuration"], r["hardware_profile"]): r for r in table}
    for task in (1, 2):
        for cfg in ("flight", "paper"):
            ideal, pess = by[(task, cfg, "ideal")], by[(task, cfg, "pessimistic")]
            assert pess["max_dist_est_err_Nm"] > ideal["max_dist_est_err_Nm"], (task, cfg)
    # the paper's law has no observer: its column is the study's disturbance itself, whose peak on
    # an active joint on the ideal profile is the scenario's largest amplitude (joint 2 in task 1)
    amp = C.study_scenario(1).dist_amplitude
    assert by[(1, "paper", "ideal")]["max_dist_est_err_Nm"] == pytest.approx(max(amp[i] for i in (0, 1, 2, 4, 6)))
