"""The controller's flight mechanisms: the rate-limited task-1 path, the joint-rate servo, run-time
failures (reconfiguration and the infeasible-set hold) and the drive inertia of the nominal model.

Closed loops run the controller against ``plant.FreeFloatingPlant`` (the truth) at 1 ms, task 1 at
the study's start pose (joints 4 and 6 failed, targets +20 deg), the ideal sensors.
"""

import math

import numpy as np
import pytest
from paper_law import PAPER

from controller_fmu import ControllerConfig, ControllerError, SwingFailureController
from controller_fmu import kernel as K
from controller_fmu.coupling import coupling_matrices
from controller_fmu.nominal import NominalModel, Partition
from plant import FreeFloatingPlant, PlantConfig

Q0 = np.radians([0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0])
D20 = math.radians(20.0)
LIMIT = 0.0698  # rad/s, the SSRMS class
RATING = 2332.0  # N.m
FS46 = (False, False, False, True, False, True, False)
FS467 = (False, False, False, True, False, True, True)
FS346 = (False, False, True, True, False, True, False)
DIST_T1 = (20.0, 20.0, 20.0, 0.0, 0.0, 0.0, 0.0)  # N.m at 0.2 Hz (tests/test_controller_closedloop.py)


def _cfg(**kw):
    """The paper's law on the paper's arm, with the features a test sets on top."""
    for k, v in PAPER.items():
        kw.setdefault(k, v)
    kw.setdefault("free_swinging", FS46)
    kw.setdefault("target", tuple(Q0 + D20 * np.array(FS46)))
    return ControllerConfig(**kw)


def _flight(**kw):
    return _cfg(reference_profile="rate-limited", joint_rate_limit=LIMIT, **kw)


def closed_loop(cfg, T=20.0, plant_kw=None, fail_at=None, new_set=None, h=1e-3):
    """Controller against the plant; returns per-step error (deg), max active rate, peak torque."""
    plant = FreeFloatingPlant(PlantConfig(q0=tuple(Q0), **(plant_kw or {"free_swinging": FS46})))
    ctrl = SwingFailureController(cfg)
    target = np.array(cfg.target)
    n_steps = int(round(T / h))
    err = np.empty(n_steps + 1)
    qa_max = tau_max = 0.0
    for k in range(n_steps + 1):
        t = k * h
        y = plant.outputs()
        if fail_at is not None and abs(t - fail_at) < 0.5 * h:
            ctrl.set_failed(new_set)
        tau = ctrl.step(t, y["q"], y["qd"], y["base_quat"], y["base_omega"], y["base_vel"])
        active = ~np.array(ctrl.failed)
        qa_max = max(qa_max, float(np.abs(y["qd"][active]).max()))
        tau_max = max(tau_max, float(np.abs(tau).max()))
        err[k] = math.degrees(np.abs(y["q"][[3, 5]] - target[[3, 5]]).max())
        if k < n_steps:
            plant.do_step(tau, h)
    bad = np.flatnonzero(err > 0.5)
    settle = (bad[-1] + 1) * h if bad.size else 0.0
    return {"err": err, "qa_max": qa_max, "tau_max": tau_max, "settle": settle, "ctrl": ctrl, "y": y}


# ------------------------------------------------------------------ configuration
@pytest.mark.parametrize(
    "kw, field",
    [
        ({"armature": -1.0}, "armature"),
        ({"armature": (1.0, 2.0)}, "armature"),
        ({"armature": "x"}, "armature"),
        ({"reference_profile": "ramp"}, "reference_profile"),
        ({"joint_rate_limit": -0.1}, "joint_rate_limit"),
        ({"joint_rate_limit": math.inf}, "joint_rate_limit"),
        ({"rate_margin": 0.0}, "rate_margin"),
        ({"rate_margin": 1.5}, "rate_margin"),
        ({"path_accel_s": 0.0}, "path_accel_s"),
        ({"sigma_feasible": -1.0}, "sigma_feasible"),
        ({"reference_profile": "rate-limited"}, "joint_rate_limit"),
    ],
)
def test_bad_flight_parameters_are_one_line_naming_the_field(kw, field):
    with pytest.raises(ControllerError) as exc:
        SwingFailureController(_cfg(**kw))
    msg = str(exc.value)
    assert field in msg and "\n" not in msg


def test_set_failed_rejects_bad_masks():
    ctrl = SwingFailureController(_cfg())
    for bad in ((True,) * 3, ("a",) * 7, (False,) * 7, (True,) * 7):
        with pytest.raises(ControllerError, match="failed set"):
            ctrl.set_failed(bad)


# ------------------------------------------------------------------ the path
def test_cruise_path_closed_form():
    v, ta = 0.08, 0.5
    T = 1.0 / v + ta
    ts = np.linspace(-1.0, T + 1.0, 20001)
    p, dp, ddp = np.array([K.cruise_path(t, v, T, ta) for t in ts]).T
    assert p[0] == 0.0 and p[-1] == 1.0 and dp.max() == pytest.approx(v)
    assert ddp.max() == pytest.approx(2 * v / ta, rel=1e-5)  # the cycloid's peak acceleration
    # p, p_dot and p_ddot continuous (no acceleration step: the jerk is bounded, 2 pi v / ta^2)
    dt = ts[1] - ts[0]
    assert np.abs(np.diff(ddp)).max() <= 2 * np.pi * v / ta**2 * dt * 1.001
    assert np.abs(np.diff(p)).max() < 1e-3 and np.abs(np.diff(dp)).max() < 1e-3
    # the cruise covers the trapezoid's distance: p = v (tau - ta / 2) mid-way
    mid = np.flatnonzero((ts > ta + 0.1) & (ts < T - ta - 0.1))
    assert np.allclose(p[mid], v * (ts[mid] - 0.5 * ta), atol=1e-12)
    # p is the integral of p_dot, p_dot the integral of p_ddot (trapezoid rule)
    assert np.allclose(np.concatenate([[0], np.cumsum(0.5 * (dp[1:] + dp[:-1]) * dt)]), p, atol=1e-6)
    assert np.allclose(np.concatenate([[0], np.cumsum(0.5 * (ddp[1:] + ddp[:-1]) * dt)]), dp, atol=2e-4)


def test_path_timing_at_the_study_start_pose_by_hand():
    ctrl = SwingFailureController(_flight())
    z = np.zeros(3)
    ctrl.step(0.0, Q0, np.zeros(7), (1.0, 0, 0, 0), z, z)
    # independent: rho from numpy's pseudo-inverse of the coupling of the nominal model
    nom = NominalModel()
    M, c = nom.update(Q0, np.zeros(7), (1.0, 0, 0, 0), z, z)
    part = Partition.from_mask(FS46)
    Jc, _ = coupling_matrices(M.copy(), c.copy(), part)
    A = Jc[part.passive_rows()]
    d = np.full(2, D20)
    rho = np.abs(np.linalg.pinv(A) @ d).max() / D20
    assert rho == pytest.approx(1.986, abs=1e-3)
    v_p = 0.8 * LIMIT / rho
    assert v_p == pytest.approx(0.0281, abs=1e-4)
    st = ctrl._state
    assert st[K.S_PV] * D20 == pytest.approx(v_p, rel=1e-9)
    ta = ctrl.config.path_accel_s
    assert st[K.S_PDUR] == pytest.approx(D20 / v_p + ta, rel=1e-9)
    assert st[K.S_PDUR] == pytest.approx(12.4 + ta, abs=0.05)
    assert np.abs(ctrl.outputs()["e"]).max() == 0.0  # the path starts at the latched angles


# ------------------------------------------------------------------ the rate servo
def test_rate_servo_bounds_the_next_step_rate():
    ctrl = SwingFailureController(_cfg(joint_rate_limit=LIMIT))  # the step reference: a large demand
    z = np.zeros(3)
    qd = np.zeros(7)
    qd[[0, 1, 2, 4, 6]] = (LIMIT, LIMIT, -LIMIT, 0.0, 0.0)  # at the limit, the law pushing beyond
    ctrl.step(0.0, Q0, qd, (1.0, 0, 0, 0), z, z)
    nxt = qd[ctrl.partition.active] + 1e-3 * ctrl.active_acceleration()
    assert np.abs(nxt).max() <= LIMIT * (1 + 1e-12)
    free = SwingFailureController(_cfg())
    free.step(0.0, Q0, qd, (1.0, 0, 0, 0), z, z)
    assert np.abs(qd[free.partition.active] + 1e-3 * free.active_acceleration()).max() > LIMIT  # it acted


# ------------------------------------------------------------------ closed loops
def test_rate_limited_task1_converges_within_the_rate_limit():
    r = closed_loop(_flight())
    assert r["err"][-1] < 0.5 and r["settle"] < 20.0
    assert r["qa_max"] <= LIMIT
    assert r["tau_max"] <= RATING


def test_rate_limited_task1_with_the_study_disturbance():
    r = closed_loop(
        _flight(), plant_kw={"free_swinging": FS46, "dist_amplitude": DIST_T1, "dist_frequency": (0.2,) * 7}
    )
    assert r["err"][-1] < 0.5 and r["settle"] < 20.0
    assert r["qa_max"] <= LIMIT


def test_joint7_fails_at_5s_reconfigures_and_completes():
    plant_kw = {"free_swinging": FS467, "failure_time": (0, 0, 0, 0, 0, 0, 5.0)}
    r = closed_loop(_flight(), plant_kw=plant_kw, fail_at=5.0, new_set=FS467)
    ctrl = r["ctrl"]
    assert ctrl.failed == FS467 and ctrl.warnings == []
    assert r["tau_max"] <= RATING and r["qa_max"] <= LIMIT
    assert r["err"][-1] < 0.5 and r["settle"] < 20.0
    assert ctrl.outputs()["tau"][6] == 0.0
    # the newly failed joint's target is its angle at detection (joint 7 is held where it was)
    assert ctrl.partition.n_p == 3 and ctrl.m == 3


def test_infeasible_new_set_rests_holds_and_warns():
    plant_kw = {"free_swinging": FS346, "failure_time": (0, 0, 5.0, 0, 0, 0, 0)}
    r = closed_loop(_flight(), plant_kw=plant_kw, fail_at=5.0, new_set=FS346)
    ctrl = r["ctrl"]
    assert len(ctrl.warnings) == 1 and ctrl.last_warning == ctrl.warnings[0]
    assert "(3, 4, 6)" in ctrl.last_warning and "infeasible" in ctrl.last_warning
    assert ctrl._state[K.S_HOLD] == 1.0
    assert r["qa_max"] <= LIMIT and r["tau_max"] <= RATING
    active = ~np.array(FS346)
    assert np.abs(r["y"]["qd"][active]).max() < 1e-3  # at rest by 20 s


# ------------------------------------------------------------------ armature
def test_armature_in_the_nominal_model_active_joints_only_and_dropped_on_failure():
    arm = 100.0
    plain = SwingFailureController(_cfg())
    ctrl = SwingFailureController(_cfg(armature=arm))
    da = ctrl.nominal.model.dof_armature[6:]
    assert list(da) == [arm, arm, arm, 0.0, arm, 0.0, arm]
    z = np.zeros(3)
    for c in (plain, ctrl):
        c.step(0.0, Q0, np.zeros(7), (1.0, 0, 0, 0), z, z)
    Mp, Ma = plain.nominal.M.copy(), ctrl.nominal.M.copy()
    assert np.allclose(np.diag(Ma - Mp)[6:], da) and np.allclose(Ma - Mp - np.diag(np.diag(Ma - Mp)), 0.0)
    ctrl.set_failed(FS467)
    ctrl.step(1e-3, Q0, np.zeros(7), (1.0, 0, 0, 0), z, z)
    assert ctrl.nominal.model.dof_armature[12] == 0.0
    assert ctrl.outputs()["sigma_min"] == pytest.approx(0.2826, abs=2e-3)  # analysis §G: not 0


def test_reset_restores_the_configured_set():
    ctrl = SwingFailureController(_flight(armature=10.0))
    z = np.zeros(3)
    ctrl.step(0.0, Q0, np.zeros(7), (1.0, 0, 0, 0), z, z)
    first = ctrl.outputs()["tau"]
    ctrl.set_failed(FS467)
    ctrl.step(1e-3, Q0, np.zeros(7), (1.0, 0, 0, 0), z, z)
    assert ctrl.failed == FS467
    ctrl.reset()
    assert ctrl.failed == FS46 and ctrl.nominal.model.dof_armature[12] == 10.0
    ctrl.step(0.0, Q0, np.zeros(7), (1.0, 0, 0, 0), z, z)
    assert np.array_equal(ctrl.outputs()["tau"], first)


# ------------------------------------------------------------------ the compiled loop
class _ToldAt(SwingFailureController):
    """A controller told of a new failed set at its first step at or after ``t_told``."""

    def __init__(self, config, t_told, mask):
        super().__init__(config)
        self._told = (t_told, mask)

    def step_into(self, t, block, gather, dst, omap):
        if self._told is not None and t >= self._told[0]:
            self.set_failed(self._told[1])
            self._told = None
        return super().step_into(t, block, gather, dst, omap)


def test_run_time_failure_in_the_compiled_loop_is_the_python_loop_bit_for_bit():
    from verification.cosim.inprocess import run_inprocess
    from verification.study.plan import study_scenario

    sc = study_scenario(1).replace(duration=1.0)
    # the plant's joint 7 fails in its internal step from 0.501 s: the compiled loop hands that step
    # to plant.do_step and the next controller step (0.502 s) to step_into, where the controller is
    # told (a loop that connects the plant's failed[i] must leave the compiled loop at that sample)
    t_fail, t_told = 0.5005, 0.5015

    def pair():
        kw = sc.plant_kwargs(8)
        kw.update(free_swinging=FS467, failure_time=(0, 0, 0, 0, 0, 0, t_fail))
        ckw = sc.controller_kwargs()
        ckw.update(reference_profile="rate-limited", joint_rate_limit=LIMIT)
        return FreeFloatingPlant(PlantConfig(**kw)), _ToldAt(ControllerConfig(**ckw), t_told, FS467)

    p1, c1 = pair()
    fast = run_inprocess(sc, pair=(p1, c1), compiled=True)
    p2, c2 = pair()
    ref = run_inprocess(sc, pair=(p2, c2), compiled=False)
    assert c1.failed == FS467 and c2.failed == FS467
    assert fast.meta["status"] == ref.meta["status"] == "ok"
    for name in ref.signals:
        assert np.array_equal(fast.signals[name], ref.signals[name], equal_nan=True), name
    tau = ref.signals["tau"]
    k = int(round(t_told / sc.comm_step + 0.5))
    assert np.all(tau[k:, 6] == 0.0) and np.any(tau[:k, 6] != 0.0)
