"""The estimate chain around the momentum observer (controller_fmu/estimate.py, controller_fmu/gains.py):
the applied estimate's rate limit and filter, per-joint observer gains, the filtered rate estimate,
the momentum's base twist.

Against closed forms (the ramp's slope, a first-order step response), the numpy references
(:class:`MomentumObserver` with per-row gains, :class:`AppliedEstimate`, :class:`RateFilter`) on a
closed loop with a MuJoCo truth model, docs/design.md §13.5's gain numbers, and the compiled loop.
"""

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from paper_law import PAPER

from controller_fmu import ControllerConfig, ControllerError, SwingFailureController
from controller_fmu import kernel as K
from controller_fmu.estimate import (
    AngleFusion,
    AppliedEstimate,
    RateFilter,
    filter_coefficient,
    fusion_corner_rule,
    fusion_gain,
)
from controller_fmu.gains import joint_row_norms, observer_gain_rule
from controller_fmu.nominal import DEFAULT_MODEL, NominalModel
from controller_fmu.observer import MomentumObserver

Q0 = np.radians([0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0])
FS = tuple(i in (3, 5) for i in range(7))  # joints 4 and 6 free-swinging
H = 1e-3


class _Truth:
    """A small MuJoCo truth loop (links +20 %, a 0.2 Hz disturbance and a bias on joints 1-3)."""

    def __init__(self, bias=30.0):
        self.m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
        self.m.body_mass[2:] *= 1.2
        self.m.body_inertia[2:] *= 1.2
        self.d = mujoco.MjData(self.m)
        self.d.qpos[3] = 1.0
        self.d.qpos[7:] = Q0
        self.bias = np.where(np.array(FS), 0.0, bias)

    def meas(self):
        d = self.d
        return (d.qpos[7:].copy(), d.qvel[6:].copy(), d.qpos[3:7].copy(), d.qvel[3:6].copy(), d.qvel[0:3].copy())

    def step(self, tau, t):
        tau = tau + np.r_[20.0, 20.0, 20.0, 0, 0, 0, 0] * math.sin(2 * math.pi * 0.2 * t) + self.bias
        tau[list(np.flatnonzero(FS))] = 0.0
        self.d.qfrc_applied[6:] = tau
        mujoco.mj_step(self.m, self.d)


def _ctrl(**kw):
    base = dict(
        PAPER,
        mode="TSMC",
        task=1,
        free_swinging=FS,
        eta=0.3,
        tau_max=2000.0,
        target=tuple(Q0 + np.where(FS, 0.1, 0)),
    )
    base.update(kw)
    return SwingFailureController(ControllerConfig(**base))


def _applied(ctrl):
    """r_a (nv,) of the last step, read from the controller's state."""
    o = K.shape_offset(13, ctrl.m, ctrl.partition.n_a)
    return ctrl._state[o + 13 : o + 26].copy()


def _kernel_fp(rlim=0.0, f_hz=math.inf, rlim0=0.0, ko=20.0 * math.pi):
    fp = np.zeros(K.N_F + 1)
    fp[K.F_H] = H
    fp[K.F_RLIM] = rlim
    fp[K.F_RLIM0] = rlim0
    fp[K.F_KO] = ko
    fp[K.F_BA] = filter_coefficient(f_hz, H)
    return fp


# ------------------------------------------------------------------ closed forms on the kernel
def test_rate_limit_slope_is_exactly_R_h_per_step_and_then_follows():
    nv, R = 3, 1866.0
    fp, st = _kernel_fp(rlim=R), np.zeros(4 * nv)
    target = np.array([500.0, -20.0, 0.5])
    st[:nv] = target
    ra = []
    for _ in range(400):
        K._applied_update(True, fp, st, 0, nv, 3 * nv, nv)
        ra.append(st[2 * nv : 3 * nv].copy())
    ra = np.array(ra)
    k = np.arange(1, 401)[:, None]
    expect = np.sign(target) * np.minimum(k * R * H, np.abs(target))
    np.testing.assert_allclose(ra, expect, rtol=0, atol=1e-9)
    # the 500 N.m ramp lasts |r|/R = 0.268 s: 267 steps at the full slope, then one of 0.088 N.m
    assert np.all(np.abs(np.diff(ra[:, 0])[:266] - R * H) < 1e-9)
    assert ra[267, 0] - ra[266, 0] == pytest.approx(500.0 - 267 * R * H, abs=1e-9) and ra[268, 0] == 500.0
    # a non-advancing call changes nothing
    before = st.copy()
    K._applied_update(False, fp, st, 0, nv, 3 * nv, nv)
    assert np.array_equal(st, before)


def test_start_up_ramp_slews_at_R0_until_it_closes_then_every_later_slew_at_R():
    """docs/design.md §13.12: R_0 from the first clipped slew to the step that closes the gap; a
    component whose residual never outruns R_0 leaves the start-up after 3 / K_O; the phases are the
    kernel's, and the numpy reference follows them step for step."""
    nv, R, R0, ko = 3, 1866.0, 3732.0, 20.0 * math.pi
    fp, st = _kernel_fp(rlim=R, rlim0=R0, ko=ko), np.zeros(4 * nv)
    ref = AppliedEstimate(nv, H, R, math.inf, R0, ko)
    # two latency steps of r = 0, then a 500 N.m load and a -20 N.m one; a 0.5 N.m one (never clipped)
    steps, ra, ra_ref, phase = 700, [], [], []
    for k in range(steps):
        r = np.zeros(nv) if k < 2 else np.array([500.0, -20.0, 0.5])
        if k >= 400:
            r = r + np.array([-300.0, 300.0, 300.0])  # a later step of the load on every component
        st[:nv] = r
        K._applied_update(True, fp, st, 0, nv, 3 * nv, nv)
        ra.append(st[2 * nv : 3 * nv].copy())
        phase.append(st[3 * nv : 4 * nv].copy())
        ra_ref.append(ref.update(r))
    ra, ra_ref, phase = np.array(ra), np.array(ra_ref), np.array(phase)
    np.testing.assert_array_equal(ra, ra_ref)
    d = np.diff(np.vstack([np.zeros(nv), ra]), axis=0)
    # component 0: 500 N.m at R_0 from step 2: 133 full steps of R_0 h (steps 2-134), the closing one, done
    assert np.allclose(d[2:135, 0], R0 * H, rtol=0, atol=1e-9) and ra[134, 0] < 500.0 == ra[135, 0]
    assert np.all(phase[2:135, 0] == -1.0) and np.all(phase[135:, 0] == -2.0)
    # component 1: 20 N.m closes in 6 steps of R_0
    assert np.allclose(d[2:7, 1], -R0 * H, atol=1e-9) and ra[7, 1] == -20.0 and phase[7, 1] == -2.0
    # component 2: 0.5 N.m never clipped: counting steps, done at 3 / K_O = 47.7 ms (step 47)
    assert ra[2, 2] == 0.5 and phase[46, 2] == 47.0 and phase[47, 2] == -2.0
    # the later 300 N.m steps slew at R on every component, not at R_0
    assert np.allclose(d[400:560, :], np.sign([-1, 1, 1]) * R * H, rtol=0, atol=1e-9)
    # with R_0 = 0 the start-up is R's own ramp (the phases do not move)
    fp0, st0 = _kernel_fp(rlim=R), np.zeros(4 * nv)
    st0[:nv] = [500.0, -20.0, 0.5]
    K._applied_update(True, fp0, st0, 0, nv, 3 * nv, nv)
    assert np.allclose(st0[2 * nv : 3 * nv], [R * H, -R * H, 0.5]) and np.all(st0[3 * nv :] == 0.0)


@pytest.mark.parametrize("f_hz", [2.0, 10.0, 50.0])
def test_estimate_filter_step_response_is_the_closed_form(f_hz):
    nv, S = 2, np.array([100.0, -3.0])
    fp, st = _kernel_fp(f_hz=f_hz), np.zeros(4 * nv)
    st[:nv] = S
    out = []
    for _ in range(500):
        K._applied_update(True, fp, st, 0, nv, 3 * nv, nv)
        out.append(st[2 * nv : 3 * nv].copy())
    t = H * np.arange(1, 501)[:, None]
    # exact sampling of K/(s + K) for a step held from t = 0: S (1 - exp(-2 pi f t)) at the samples
    np.testing.assert_allclose(np.array(out), S * (1 - np.exp(-2 * math.pi * f_hz * t)), rtol=0, atol=1e-10)
    assert np.array_equal(st[nv : 2 * nv], st[2 * nv : 3 * nv])  # no rate limit: r_a = r_2


def test_rate_filter_step_response_and_lag():
    f, h = 50.0, H
    ip = np.zeros(K.I_HDR, dtype=np.int64)
    ip[K.I_N], ip[K.I_NV], ip[K.I_NA], ip[K.I_M] = 2, 8, 1, 1
    fp = np.zeros(K.N_F + 1)
    fp[K.F_RATE], fp[K.F_BR] = 1.0, filter_coefficient(f, h)
    st = np.zeros(K.state_size(8, 1, 1))
    meas, qvel = np.zeros(4 + 2 + 8), np.zeros(8)
    i_qd = 4 + 2 + 6
    K.rate_filter(True, True, meas, np.zeros(7 + 2), qvel, ip, fp, st)  # y_0 = qd_0 = 0
    ys = []
    for _ in range(200):
        meas[i_qd:], qvel[6:] = (1.0, -2.0), (1.0, -2.0)
        K.rate_filter(False, True, meas, np.zeros(7 + 2), qvel, ip, fp, st)
        assert np.array_equal(meas[i_qd:], qvel[6:])
        ys.append(meas[i_qd:].copy())
    t = h * np.arange(1, 201)[:, None]
    np.testing.assert_allclose(np.array(ys), np.array([1.0, -2.0]) * (1 - np.exp(-2 * math.pi * f * t)), atol=1e-12)
    # lag of a ramp: b h / (1 - b) = 2.71 ms at 50 Hz, 1 ms
    b = fp[K.F_BR]
    assert b * h / (1 - b) == pytest.approx(2.709e-3, abs=1e-6)
    ref = RateFilter(f, h)
    ref.update([0.0, 0.0])
    for _ in range(200):
        y = ref.update([1.0, -2.0])
    np.testing.assert_allclose(y, ys[-1], rtol=0, atol=1e-15)


# ------------------------------------------------------------------ the controller on a closed loop
def _closed_loop(ctrl, steps, observer_ref=None, applied_ref=None, rate_ref=None, nom=None):
    truth = _Truth()
    worst = dict(r=0.0, ra=0.0)
    rs, ras, taus = [], [], []
    for k in range(steps):
        t = k * H
        q, qd, quat, w, v = truth.meas()
        tau = ctrl.step(t, q, qd, quat, w, v)
        out = ctrl.outputs()
        r = np.concatenate([out["base_wrench_hat"], out["tau_dist_hat"]])
        ra = _applied(ctrl)
        if observer_ref is not None:
            qd_used = rate_ref.update(qd) if rate_ref is not None else qd
            M, c = nom.update(q, qd_used, quat / np.linalg.norm(quat), w, v)
            r_ref = observer_ref.update(M, c, np.concatenate([v, w, qd_used]))
            observer_ref.applied(np.concatenate([np.zeros(6), tau]))
            ra_ref = applied_ref.update(r_ref)
            # the reported estimate is r; the applied one r_a
            worst["r"] = max(worst["r"], np.abs(r - r_ref).max() / (1 + np.abs(r_ref).max()))
            worst["ra"] = max(worst["ra"], np.abs(ra - ra_ref).max() / (1 + np.abs(ra_ref).max()))
        rs.append(r)
        ras.append(ra)
        taus.append(tau)
        truth.step(tau, t)
    return np.array(rs), np.array(ras), np.array(taus), worst


def test_applied_estimate_is_rate_limited_and_soft_started_while_the_reported_one_is_r():
    R = 200.0
    ctrl = _ctrl(observer_rate_limit=R, observer_startup_rate_limit=0.0)  # R's own start-up ramp
    r, ra, _, _ = _closed_loop(ctrl, 600)
    act = 6 + np.flatnonzero(~np.array(FS))
    dra = np.diff(np.vstack([np.zeros(13), ra]), axis=0)[:, act]
    assert np.all(np.abs(dra) <= R * H * (1 + 1e-12))
    # soft start: the 30 N.m bias (and the model error) is taken up at the full slope, not at once
    j1 = 6  # joint 1: r rises to its bias and model error within a few 1/K_O, r_a ramps at R
    sgn = np.sign(r[30, j1])
    assert np.allclose(ra[1:40, j1], sgn * R * H * np.arange(1, 40), rtol=0, atol=1e-9)
    assert np.abs(r[30, j1]) > 10.0 and np.abs(ra[30, j1]) < 6.5
    # the reported estimate is r: it does not see the limit
    assert np.abs(np.diff(r[:, act], axis=0)).max() > 5 * R * H


def test_kernel_equals_the_numpy_references_with_every_feature_on():
    gains = (30.0, 20.0, 40.0, 62.8, 50.0, 62.8, 10.0)
    ctrl = _ctrl(
        observer_gain=gains,
        observer_rate_limit=1866.0,
        observer_startup_rate_limit=3732.0,
        observer_filter_hz=8.0,
        rate_estimate="filtered",
        rate_filter_hz=50.0,
    )
    nom = NominalModel()
    obs = MomentumObserver(13, np.r_[[max(gains)] * 6, gains], H)
    app = AppliedEstimate(13, H, 1866.0, 8.0, 3732.0, max(gains))
    _, ra, _, worst = _closed_loop(ctrl, 1200, obs, app, RateFilter(50.0, H), nom)
    assert worst["r"] < 1e-8 and worst["ra"] < 1e-9
    assert np.abs(ra[-1, 6:9]).max() > 10.0  # the estimate did real work


def test_per_joint_gains_all_equal_are_the_single_gain_bit_for_bit():
    a, b = _ctrl(observer_gain=62.8), _ctrl(observer_gain=(62.8,) * 7)
    ra_a, _, tau_a, _ = _closed_loop(a, 300)
    ra_b, _, tau_b, _ = _closed_loop(b, 300)
    assert np.array_equal(tau_a, tau_b) and np.array_equal(ra_a, ra_b)


def test_defaults_and_unused_options_are_bit_identical():
    a = _ctrl()
    b = _ctrl(observer_rate_limit=0.0, observer_filter_hz=math.inf, rate_estimate="measured", rate_filter_hz=7.0)
    ra_a, _, tau_a, _ = _closed_loop(a, 400)
    ra_b, _, tau_b, _ = _closed_loop(b, 400)
    assert np.array_equal(tau_a, tau_b) and np.array_equal(ra_a, ra_b)
    cfg = ControllerConfig(free_swinging=FS, **PAPER)
    assert (cfg.observer_rate_limit, cfg.observer_filter_hz, cfg.rate_estimate) == (0.0, math.inf, "measured")


def test_filtered_rates_change_the_law():
    _, _, tau_a, _ = _closed_loop(_ctrl(), 200)
    _, _, tau_b, _ = _closed_loop(_ctrl(rate_estimate="filtered", rate_filter_hz=5.0), 200)
    assert np.abs(tau_a - tau_b).max() > 1.0


@pytest.mark.parametrize(
    "kw,msg",
    [
        (dict(observer_rate_limit=-1.0), "observer_rate_limit must be a finite number >= 0"),
        (dict(observer_startup_rate_limit=math.inf), "observer_startup_rate_limit must be a finite number >= 0"),
        (dict(observer_filter_hz=-1.0), "observer_filter_hz must be a number in (0, inf] Hz (0 or inf = off)"),
        (dict(rate_filter_hz=math.inf), "rate_filter_hz must be a number in (0, inf)"),
        (dict(rate_estimate="kalman"), "rate_estimate is 'kalman'; allowed: measured, filtered"),
        (dict(observer_base_twist="gyro"), "observer_base_twist is 'gyro'; allowed: measured, momentum"),
        (dict(observer_gain=(10.0, 2000.0)), "observer_gain must be a finite number in [0, 1000]"),
        (dict(observer_gain=(10.0, 20.0)), "observer_gain has 2 values; allowed: 1 or 7"),
    ],
)
def test_bad_estimator_settings_are_one_line_errors(kw, msg):
    with pytest.raises(ControllerError) as ei:
        _ctrl(**kw)
    assert msg in str(ei.value) and "\n" not in str(ei.value)


# ------------------------------------------------------------------ gain rule, docs/design.md §13.5
def test_gain_rule_reproduces_the_flight_arm_numbers_at_the_nominal_profile():
    nom = NominalModel()
    nom.model.dof_armature[6:] = 100.0  # the flight arm: 100 kg.m^2 per joint
    M, _ = nom.update(Q0, np.zeros(7), [1.0, 0, 0, 0], np.zeros(3), np.zeros(3))
    rows = joint_row_norms(M)
    # std(r_i) at K_O = 20 pi, sigma = 1.6e-4 rad/s (the closed form with sqrt(2/(1+a))): §13.5's flight arm
    a = 1 - 20 * math.pi * H
    std = 20 * math.pi * math.sqrt(2 / (1 + a)) * rows * 1.6e-4
    np.testing.assert_allclose(std, [104.9, 140.0, 175.3, 85.7, 3.4, 2.4, 1.0], atol=0.051)
    K_i = observer_gain_rule(rows, 5.9e-5, H, 0.01 * 2332.0)
    # §13.5: "the closed form with the nominal chain's 5.9e-5 rad/s gives 1.9, 1.4, 1.2, 2.4, 59, 84, 198",
    # capped at 2 pi 10 f_top = 62.8 1/s
    np.testing.assert_allclose(K_i[:4], [1.9, 1.4, 1.2, 2.4], atol=0.051)
    assert K_i[4] == pytest.approx(59.0, abs=0.5)
    assert K_i[5] == K_i[6] == pytest.approx(20 * math.pi)
    k_noise = 0.25 * 23.32 / (5 * rows * 5.9e-5)
    assert k_noise[5] == pytest.approx(84.0, abs=0.5) and k_noise[6] == pytest.approx(198.0, abs=0.5)
    # the step cap: 0.1 / h
    assert np.all(observer_gain_rule(rows, 1e-9, 0.01, 23.32) == pytest.approx(10.0))
    # the gains are accepted by the controller, one per joint
    _ctrl(observer_gain=tuple(K_i), armature=(100.0,) * 7)


# ------------------------------------------------------------------ the compiled loop
def test_compiled_loop_is_the_python_loop_with_the_estimator_on():
    from plant import FreeFloatingPlant
    from verification.cosim.inprocess import build_pair, run_inprocess
    from verification.study.plan import study_scenario

    if FreeFloatingPlant().compiled_pack(1e-3) is None:
        pytest.skip("MuJoCo's C functions are not reachable: no compiled loop to test")
    sc = study_scenario(1).replace(duration=1.0)
    kw = dict(
        observer_gain=(2.0, 1.5, 1.2, 62.8, 59.0, 62.8, 62.8),
        observer_rate_limit=1866.0,
        observer_filter_hz=10.0,
        rate_estimate="filtered",
    )
    traces = []
    for compiled in (False, True):
        plant, ctrl = build_pair(sc)
        plant = FreeFloatingPlant(dataclasses.replace(plant.config, rate_noise=1e-4, noise_seed=4))
        ctrl = SwingFailureController(dataclasses.replace(ctrl.config, **kw))
        traces.append(run_inprocess(sc, pair=(plant, ctrl), compiled=compiled))
    a, b = traces
    assert a.meta["status"] == b.meta["status"] and len(a.t) == len(b.t)
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=name)
    assert np.abs(a.signals["tau_dist_hat"]).max() > 1.0


# ------------------------------------------------------------------ angle fusion
def _fuse_kernel(f_hz, q_meas, qd_meas):
    n = q_meas.shape[1]
    ip = np.zeros(K.I_HDR, dtype=np.int64)
    ip[K.I_N], ip[K.I_NV], ip[K.I_NA], ip[K.I_M] = n, n + 6, 1, 1
    fp = np.zeros(K.N_F + 1)
    fp[K.F_H], fp[K.F_LQ] = H, fusion_gain(f_hz, H)
    st = np.zeros(K.state_size(n + 6, 1, 1))
    out = []
    for k in range(q_meas.shape[0]):
        meas = np.zeros(4 + n + 6 + n)
        meas[4 : 4 + n], meas[4 + n + 6 :] = q_meas[k], qd_meas[k]
        qpos, qvel = np.zeros(7 + n), np.zeros(6 + n)
        K.rate_filter(k == 0, True, meas, qpos, qvel, ip, fp, st)
        assert np.array_equal(qpos[7:], meas[4 : 4 + n])  # the nominal model sees the fused angle
        out.append(meas[4 : 4 + n].copy())
    return np.array(out)


def test_angle_fusion_kernel_equals_the_numpy_reference_and_removes_the_quantum():
    rng = np.random.default_rng(5)
    t = np.arange(4000) * H
    q_true = np.c_[0.3 * np.sin(0.5 * t), 0.05 * t]  # rad
    qd_true = np.c_[0.15 * np.cos(0.5 * t), np.full_like(t, 0.05)]
    quantum = math.radians(0.01)
    q_meas = np.round((q_true + rng.normal(0, math.radians(0.003), q_true.shape)) / quantum) * quantum
    qd_meas = qd_true + rng.normal(0, 5.9e-5, qd_true.shape)
    f = 0.129
    fused = _fuse_kernel(f, q_meas, qd_meas)
    ref = AngleFusion(f, H)
    expect = np.array([ref(q_meas[k], qd_meas[k]) for k in range(len(t))])
    np.testing.assert_allclose(fused, expect, rtol=0, atol=1e-15)
    settled = t > 2.0
    err_meas = np.abs(q_meas - q_true)[settled].std()
    err_fused = np.abs(fused - q_true)[settled].std()
    assert err_fused < 0.25 * err_meas  # the 0.01 deg quantum (std 5e-5 rad) is filtered out


def test_fusion_corner_rule_is_the_steady_state_kalman_gain():
    sq, sr = 7.27e-5, 5.9e-5
    # the scalar Riccati recursion of x_k = x_(k-1) + w (std h sr), z = x + v (std sq), iterated
    p = sq**2
    for _ in range(200000):
        pm = p + (H * sr) ** 2
        gain = pm / (pm + sq**2)
        p = (1 - gain) * pm
    f = fusion_corner_rule(sq, sr, H)
    assert fusion_gain(f, H) == pytest.approx(gain, rel=1e-6)
    assert f == pytest.approx(0.129, abs=5e-4)  # the flight default at the "nominal" sensors


def test_angle_fusion_changes_the_law_only_when_on():
    _, _, tau_a, _ = _closed_loop(_ctrl(), 200)
    _, _, tau_b, _ = _closed_loop(_ctrl(angle_estimate="measured", angle_filter_hz=3.0), 200)
    _, _, tau_c, _ = _closed_loop(_ctrl(angle_estimate="fused", angle_filter_hz=0.2), 200)
    assert np.array_equal(tau_a, tau_b)
    assert 0.0 < np.abs(tau_a - tau_c).max()


# ------------------------------------------------------------------ the momentum's base twist, design §13.10
def test_momentum_twist_is_the_base_twist_of_the_free_floating_arm():
    """With no external wrench the base twist follows from the momentum latched at the first step and
    the joint rates: on a MuJoCo free-floating arm driven by internal joint torques (zero linear
    momentum, nonzero angular momentum) the kernel's twist is the true one, whatever the base's
    sensors said."""
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    assert np.all(m.opt.gravity == 0.0)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = 1e-4
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0
    d.qpos[7:] = Q0
    rng = np.random.default_rng(5)
    d.qvel[3:6] = rng.normal(0.0, 0.01, 3)
    d.qvel[6:] = rng.normal(0.0, 0.05, 7)
    nv = m.nv

    def mc():
        mujoco.mj_forward(m, d)
        M = np.zeros((nv, nv))
        mujoco.mj_fullM(m, d, M)
        return np.r_[M.ravel(), d.qfrc_bias]

    M = mc()[: nv * nv].reshape(nv, nv)
    # the base's linear velocity that makes the linear momentum zero (the angular one stays nonzero)
    d.qvel[0:3] = np.linalg.solve(M[:3, :3], -M[:3, 3:] @ d.qvel[3:])
    Mc = mc()
    assert np.abs((Mc[: nv * nv].reshape(nv, nv) @ d.qvel)[3:6]).max() > 1.0
    st = np.zeros(6)
    meas = np.r_[d.qpos[3:7], d.qpos[7:], d.qvel]
    K._momentum_twist(True, True, Mc, meas, st, 0, d.qvel.copy(), nv)
    for k in range(3000):  # 0.3 s of internal torques only
        d.qfrc_applied[6:] = 200.0 * np.sin(2 * np.pi * np.arange(1, 8) * k * 1e-4)
        mujoco.mj_step(m, d)
    Mc = mc()
    nu = d.qvel.copy()
    nu[:6] = rng.normal(0.0, 1.0, 6)  # what the base's sensors report does not matter
    meas = np.r_[d.qpos[3:7], d.qpos[7:], nu]
    K._momentum_twist(False, True, Mc, meas, st, 0, nu, nv)
    assert np.abs(d.qvel[3:6]).max() > 1e-3  # the base really turns
    assert np.allclose(nu[:6], d.qvel[:6], rtol=0, atol=1e-9 * max(1.0, np.abs(d.qvel[:6]).max()) + 1e-10)
    assert np.array_equal(nu[6:], d.qvel[6:])


def test_the_kernels_momentum_offset_is_the_layouts():
    """control_law computes the momentum memory's offset inline (numba): it must be the layout's."""
    import inspect

    for nv, m, na in ((13, 2, 5), (12, 4, 4), (16, 1, 9)):
        n = nv - 6
        assert K.momentum_offset(nv, m, na) == K.obs_offset(m, na) + 6 * nv + nv * nv + 3 * n
        assert K.startup_offset(nv, m, na) == K.momentum_offset(nv, m, na) + 6
        assert K.state_size(nv, m, na) == K.startup_offset(nv, m, na) + nv
    assert "o_r + 6 * nv + nv * nv + 3 * n" in inspect.getsource(K.control_law)
    assert "o_r + 6 * nv + nv * nv + 3 * n + 6" in inspect.getsource(K.control_law)


def test_momentum_twist_cuts_the_residuals_rate_noise_at_the_nominal_profile():
    """Through the "nominal" sensors (14-bit resolver behind N = 1000, 100 Hz filter, 2 ms) the
    residual's error std on the active joints 1-3 falls by more than five times (measured 16-18) with the
    momentum's base twist (the reduced inertia's rows against the fixed-base rows: 628-958 against
    13701-22972 kg.m^2)."""
    from verification.cosim.inprocess import run_inprocess
    from verification.scenario import scenario_from_dict

    def err_std(twist):
        sc = scenario_from_dict(
            {
                "name": f"twist-{twist}",
                "task": 1,
                "controller": "AFTSMC",
                "duration_s": 1.5,
                "arm": {"preset": "flight"},
                "hardware": {"hardware_profile": "nominal", "noise_seed": 7},
                "params": {"observer_base_twist": twist},
            },
            where="test",
        )
        tr = run_inprocess(sc)
        k = tr.t > 0.5
        e = np.asarray(tr.signals["tau_dist_hat"]) - np.asarray(tr.signals["tau_dist"])
        return e[k][:, :3].std(axis=0)

    measured, momentum = err_std("measured"), err_std("momentum")
    assert np.all(measured > 5.0 * momentum), (measured, momentum)
