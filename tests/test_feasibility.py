"""The pre-run feasibility check (verification/arm/feasibility.py): the rate ratio's linear programme
against closed forms, the SSRMS's sets against the numbers docs/arms.md states, and the bounds."""

import math

import numpy as np
import pytest

from verification.arm.feasibility import DEADLINE_FACTOR, rate_ratio, task_feasibility
from verification.scenario import scenario_from_dict


@pytest.mark.parametrize(
    "A,d,expected",
    [
        ([[1.0, 1.0]], [1.0], 0.5),  # x1 + x2 = 1: both at 1/2
        ([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]], [1.0, 1.0], 1.0),  # x1 = 1 fixes it
        ([[2.0, 0.0], [0.0, 4.0]], [1.0, -1.0], 0.5),  # x = (1/2, -1/4)
        ([[1.0, -1.0, 1.0]], [3.0], 1.0),  # x = (1, -1, 1)
    ],
)
def test_rate_ratio_is_the_least_infinity_norm(A, d, expected):
    assert rate_ratio(A, d) == pytest.approx(expected, abs=1e-9)


def test_rate_ratio_of_an_unreachable_direction_is_inf():
    assert math.isinf(rate_ratio([[1.0, 1.0], [1.0, 1.0]], [1.0, 0.0]))


def _sc(failed, task=1, **kw):
    d = {"name": "f", "task": task, "controller": "AFTSMC", "failed_joints": list(failed), "arm": {"preset": "flight"}}
    d.update(kw)
    return scenario_from_dict(d, where="test")


@pytest.mark.parametrize(
    "failed,rho0", [((4, 6), 1.80), ((2, 3), 4.00), ((2, 6), 5.05), ((2, 4), 5.67), ((2, 5), 6.20), ((1, 3), 7.14)]
)
def test_the_ssrms_sets_at_the_study_pose(failed, rho0):
    """At the start the rate ratios of docs/arms.md (+20 deg on each failed joint, 0.0698 rad/s):
    9.0, 20.0, 25.3, 28.4, 31.0, 35.7 s; only the study's set stays feasible along its path."""
    f = task_feasibility(_sc(failed))
    assert f.rate_ratio[0] == pytest.approx(rho0, abs=0.006)
    span = math.radians(20.0)
    assert f.deadline_s == pytest.approx(DEADLINE_FACTOR * span / 0.0698) == pytest.approx(20.0, abs=0.01)
    assert f.needed_s == pytest.approx(max(f.rate_ratio) * span / 0.0698)
    assert f.ok == (failed == (4, 6))
    if failed == (4, 6):
        assert f.needed_s == pytest.approx(9.0, abs=0.05) and min(f.sigma_min) > 0.29
    else:
        assert any("joint-rate limit" in p for p in f.problems())


def test_sigma_min_along_the_path_is_reported_and_bounds_the_set():
    f = task_feasibility(_sc((2, 3)))
    assert len(f.sigma_min) == 11 and f.sigma_min[0] == pytest.approx(0.218, abs=0.002)
    assert min(f.sigma_min) < 0.05 and any("sigma_min" in p for p in f.problems())
    s = f.summary()
    assert s["feasible"] is False and len(s["sigma_min_along_path"]) == 11


def test_task_2_is_judged_against_its_move_time():
    ok = task_feasibility(_sc((5,), task=2))
    assert ok.ok and ok.deadline_s == pytest.approx(20.0)
    # the quintic's peak rate 1.875 d / T: a 1 s move needs the ratio x 1.875 x 20 deg / limit, over 1 s
    short = task_feasibility(_sc((5,), task=2, params={"move_time": 1.0}))
    assert short.needed_s == pytest.approx(1.875 * max(short.rate_ratio) * math.radians(20.0) / 0.0698)
    assert short.needed_s > 1.0 and not short.ok and "move_time" in short.problems()[0]


def test_no_rate_limit_no_rate_bound():
    f = task_feasibility(_sc((2, 5), params={"joint_rate_limit": 0.0, "reference_profile": "step"}))
    assert math.isnan(f.needed_s) and f.ok == (min(f.sigma_min) >= 0.05)
    assert np.isfinite(f.rate_ratio).all()


@pytest.mark.parametrize("failed,late", [((4, 6), False), ((1, 4), True), ((4, 5), True), ((1, 7), False)])
def test_the_controllers_planned_path_time_is_reported_beside_the_bounds(failed, late):
    """Task 1's path as the controller plans it (kernel: v = margin limit / ||A0^+ d||_inf, duration
    1 / v + t_a) from the task map at the start pose, against an independent computation; the sets
    whose path ends after the deadline carry a note, not a failing bound (docs/arms.md measures them
    failing CTL-CONV-001)."""
    from controller_fmu import ControllerConfig, SwingFailureController
    from controller_fmu.coupling import coupling_matrices

    sc = _sc(failed)
    f = task_feasibility(sc)
    cfg = ControllerConfig(**sc.controller_kwargs())
    ctrl = SwingFailureController(cfg)
    z = np.zeros(3)
    M, c = ctrl.nominal.update(np.asarray(sc.q0, float), np.zeros(7), (1.0, 0.0, 0.0, 0.0), z, z)
    Jc, _ = coupling_matrices(M.copy(), c.copy(), ctrl.partition)
    A0 = Jc[list(ctrl.partition.passive_rows()), :]
    x = np.linalg.solve(A0 @ A0.T, np.full(2, math.radians(20.0)))  # A0^+ d = A0^T (A0 A0^T)^-1 d
    expect = np.abs(A0.T @ x).max() / (cfg.rate_margin * cfg.joint_rate_limit) + cfg.path_accel_s
    assert f.path_s == pytest.approx(expect, rel=1e-9)
    assert f.ok and bool(f.notes()) == late and f.summary()["notes"] == f.notes()
    if late:
        assert f.path_s > f.deadline_s and "past the deadline" in f.notes()[0]
