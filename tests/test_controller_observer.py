"""The generalized-momentum disturbance observer on in-process closed loops.

The truth is computed here from the scenario's disturbance parameters and the plant's time only:
the plant holds ``bias + A sin(2 pi f t_i + phi)`` over each internal step from ``t_i`` (here
plant step = control step), so over the control step [t_{k-1}, t_k] the generalized disturbance
on an active joint is ``d_k = bias + A sin(2 pi f t_{k-1} + phi)``; the ideal discrete residual is
that sequence through the lag ``f_k = (1 - K_O h) f_{k-1} + K_O h d_k``, f_0 = 0. Plant and
controller use the same MJCF (no model uncertainty) so that model error does not enter r, except
where a test says otherwise.
"""

import math

import numpy as np
import pytest
from paper_law import PAPER

from controller_fmu import ControllerConfig, ControllerError, SwingFailureController
from controller_fmu import kernel as K
from controller_fmu.flight import PAPER_LAW
from controller_fmu.observer import GAIN_STEP_MAX, MomentumObserver, check_gain
from verification.cosim.inprocess import build_pair, run_inprocess
from verification.scenario import scenario_from_dict

KO = 60.0  # a decade above a 1 Hz disturbance, K_O h = 0.06
AMP = [40.0, 150.0, 80.0, 0.0, 4.0, 0.0, 0.0]  # N.m (joint 7: 0.07 kg.m^2, left out)
BIAS = [10.0, -20.0, 15.0, 5.0, 2.0, 3.0, 0.0]  # N.m (joints 4 and 6 fail: the plant drops it)
FREQ, PHASE = 0.5, 0.3


class _Recorder:
    """The controller behind the loop's generic path, keeping the observer outputs of each step."""

    def __init__(self, ctrl):
        self.ctrl, self.r, self.base, self.sat = ctrl, [], [], []

    def step(self, *meas):
        return self.ctrl.step(*meas)

    def outputs(self):
        o = self.ctrl.outputs()
        self.r.append(o["tau_dist_hat"])
        self.base.append(o["base_wrench_hat"])
        self.sat.append(o["saturated"])
        return o


def _scenario(**kw):
    d = dict(
        task=1,
        controller="TSMC",
        duration_s=4.0,
        failed_joints=[4, 6],
        target_offset_deg=[10, 10],
        disturbance=dict(amplitude_Nm=AMP, frequency_Hz=FREQ, phase_rad=PHASE, bias_Nm=BIAS),
        params=dict(PAPER_LAW, eta=1.5, observer_gain=KO),
    )
    d.update(kw)
    return scenario_from_dict(d)


def _run(sc):
    plant, ctrl = build_pair(sc)
    rec = _Recorder(ctrl)
    tr = run_inprocess(sc, pair=(plant, rec))
    assert tr.meta["status"] == "ok"
    return tr, np.array(rec.r), np.array(rec.base), np.array(rec.sat)


def _truth(sc, t, amp, bias, ko):
    """Applied disturbance over each control step and its ideal lag, shapes (len(t), n)."""
    h = sc.comm_step
    d = np.asarray(bias) + np.asarray(amp) * np.sin(2 * math.pi * FREQ * (t - h)[:, None] + PHASE)
    d[0] = 0.0
    f = np.zeros_like(d)
    for k in range(1, len(t)):
        f[k] = (1.0 - ko * h) * f[k - 1] + ko * h * d[k]
    return d, f


@pytest.mark.parametrize(
    "mode,task,failed", [("TSMC", 1, [4, 6]), ("AFTSMC", 1, [2, 4, 6]), ("baseline", 1, [5]), ("AFTSMC", 2, [5])]
)
def test_estimate_converges_to_the_applied_disturbance(mode, task, failed):
    sc = _scenario(
        controller=mode,
        task=task,
        failed_joints=failed,
        duration_s=2.5,
        target_offset_deg=[10.0] * (len(failed) if task == 1 else 1),
        params=dict(PAPER_LAW, eta=1.5 if task == 1 else 0.3, observer_gain=KO),
    )
    tr, r, base, _ = _run(sc)
    act = ~np.array(sc.free_swinging())
    _, f = _truth(sc, tr.t, AMP, BIAS, KO)
    after = tr.t >= 5.0 / KO
    # the residual is the applied disturbance through the observer's lag, to 0.1 N.m (of 150;
    # measured 2e-6 .. 0.06 N.m, the largest with joint 2 passive and the arm at 1.6 rad/s)
    assert np.abs(r[after][:, act] - f[after][:, act]).max() < 0.1
    # and the disturbance itself within the lag's steady error A omega / K_O (+ 0.2 N.m)
    dnow = np.asarray(BIAS) + np.asarray(AMP) * np.sin(2 * math.pi * FREQ * tr.t[:, None] + PHASE)
    bound = np.asarray(AMP) * 2 * math.pi * FREQ / KO + 0.2
    assert np.all(np.abs(r[after] - dnow[after])[:, act] <= bound[act])
    # before 1/K_O it had not got there yet (the test sees the lag, not a copy of the truth)
    early = (tr.t > 0) & (tr.t < 0.5 / KO)
    assert np.abs(r[early][:, 1] - dnow[early][:, 1]).max() > 5.0
    # passive joints (failed from t = 0: no torque at all) and the base: nothing acts, r ~ 0
    # (measured up to 0.24 N.m / N, the fast 3-passive case)
    assert np.abs(r[after][:, ~act]).max() < 0.4 and np.abs(base[after]).max() < 0.4


def test_bias_step_response_is_first_order_with_time_constant_one_over_gain():
    ko = 20.0
    sc = _scenario(
        duration_s=0.5,
        disturbance=dict(amplitude_Nm=0.0, bias_Nm=BIAS),
        params=dict(PAPER_LAW, eta=1.5, observer_gain=ko),
    )
    tr, r, _, _ = _run(sc)
    act = ~np.array(sc.free_swinging()) & (np.asarray(BIAS) != 0.0)
    bias = np.asarray(BIAS)[act]
    expect = bias * (1.0 - np.exp(-ko * tr.t))[:, None]
    # discrete pole 1 - K_O h against exp(-K_O h): within 1 % of the bias (+ 0.02 N.m) all along
    err = np.abs(r[:, act] - expect)
    assert np.all(err <= 0.01 * np.abs(bias) + 0.02)
    # one time constant: 63.2 % of the bias
    k = int(round(1.0 / ko / sc.comm_step))
    assert r[k, act] / bias == pytest.approx(1 - math.exp(-1), abs=0.01)


def _poison_observer_memory(ctrl):
    o = K.obs_offset(ctrl.m, ctrl.partition.n_a)
    ctrl._state[o:] = np.nan


@pytest.mark.parametrize("mode,task", [("TSMC", 1), ("AFTSMC", 1), ("baseline", 1), ("TSMC", 2), ("AFTSMC", 2)])
def test_gain_zero_is_the_law_bit_for_bit(mode, task):
    """observer_gain = 0 never touches the observer: with its memory poisoned (NaN) the closed
    loop (the fast in-process path) gives the same torque, bit for bit, as a fresh controller at
    gain 0 (whose torque was checked bit for bit against the law before the observer existed)."""
    failed = [4, 6] if task == 1 else [5]
    kw = dict(controller=mode, task=task, failed_joints=failed, duration_s=2.0, target_offset_deg=[10.0] * len(failed))
    base = _scenario(params=dict(PAPER_LAW, eta=1.5 if task == 1 else 0.3, observer_gain=0.0), **kw)
    off = _scenario(params=dict(PAPER_LAW, eta=1.5 if task == 1 else 0.3, observer_gain=0.0), **kw)
    on = _scenario(params=dict(PAPER_LAW, eta=1.5 if task == 1 else 0.3, observer_gain=KO), **kw)
    ref = run_inprocess(base)
    plant, ctrl = build_pair(off)
    _poison_observer_memory(ctrl)
    tr = run_inprocess(off, pair=(plant, ctrl))
    assert tr.meta["status"] == "ok" and np.array_equal(tr.signals["tau"], ref.signals["tau"])
    assert np.all(ctrl.outputs()["tau_dist_hat"] == 0.0) and np.all(ctrl.outputs()["base_wrench_hat"] == 0.0)
    # the observer on does change the torque (the comparison above can fail)
    assert np.abs(run_inprocess(on).signals["tau"] - ref.signals["tau"]).max() > 1.0


def test_mid_run_failure_no_torque_spike():
    """Joints 4 and 6 fail at 2 s. The controller treats them as passive from the start (its
    free_swinging is the scenario's), so before the failure they carry only the disturbance and
    the observer sees it there; at the failure that part of r decays (never applied). The command
    stays below the rating around the failure and its step change there is small (measured
    10 N.m with the observer, 6 N.m without: the law's s_dot sees the passive joints'
    acceleration change)."""
    tf, rating = 2.0, 2332.0
    sc = _scenario(
        failure_time_s=tf,
        duration_s=3.5,
        controller="AFTSMC",
        params=dict(PAPER_LAW, eta=0.3, observer_gain=KO, tau_max=rating),
    )
    tr, r, _, sat = _run(sc)
    t = tr.t
    win = (t >= tf - 0.05) & (t <= tf + 1.0)
    assert np.abs(tr.signals["tau"][win]).max() < rating and not sat[win].any()
    # the step change of the command at the failure: under 1 % of the rating
    dtau = np.abs(np.diff(tr.signals["tau"], axis=0)).max(axis=1)
    at = (t[1:] >= tf - 0.01) & (t[1:] <= tf + 0.1)
    assert dtau[at].max() < 0.01 * rating
    # the failure is real: joint 4's disturbance (bias 5 N.m) is in r before, gone after
    j4 = 3
    assert r[(t > tf - 0.2) & (t < tf), j4].mean() == pytest.approx(5.0, abs=0.3)
    assert abs(r[t > tf + 10.0 / KO, j4]).max() < 0.3


def test_low_tau_max_observer_sees_the_clipped_torque_and_the_loop_stays_bounded():
    """tau_max = 200 N.m: above the disturbance (<= 170 N.m) but far below the law's transient
    (~2700 N.m): the command is clipped most of the first second."""
    tau_max = 200.0
    sc = _scenario(duration_s=8.0, params=dict(PAPER_LAW, eta=1.5, observer_gain=KO, tau_max=tau_max))
    tr, r, _, sat = _run(sc)
    act = ~np.array(sc.free_swinging())
    assert np.abs(tr.signals["tau"]).max() <= tau_max
    assert np.mean(sat[:1000] > 0) > 0.5  # measured 0.94
    _, f = _truth(sc, tr.t, AMP, BIAS, KO)
    after = tr.t >= 5.0 / KO
    # the residual matches the applied disturbance while clipped: the observer used the clipped
    # torque (with the unclipped command it would be off by the clipped excess, up to ~2500 N.m)
    assert np.abs(r[after][:, act] - f[after][:, act]).max() < 0.1
    # bounded and converging: rates settle, the passive joints reach their targets
    assert np.all(np.isfinite(tr.signals["qd"])) and np.abs(tr.signals["qd"]).max() < 1.0
    assert np.abs(tr.signals["qd"][-2000:]).max() < 0.1
    assert np.degrees(np.abs(tr.signals["e"][-1])).max() < 2.0  # from 10 deg; measured 0.81


ARM5 = """<mujoco model="arm5">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 0">
    <flag contact="disable" constraint="disable" gravity="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" mass="0"/>
    <joint type="hinge" axis="0 0 1" armature="0" damping="0" stiffness="0" limited="false"/></default>
  <worldbody>
    <body name="base"><freejoint name="base_free"/>
      <inertial pos="0 0 0" mass="500" diaginertia="300 300 300"/>
      <body name="link1" pos="0 0 1"><joint name="joint1"/>
        <inertial pos="0 0.25 0" mass="40" diaginertia="0.9 0.05 0.9"/>
        <body name="link2" pos="0 0.5 0" quat="0.5 -0.5 -0.5 -0.5"><joint name="joint2"/>
          <inertial pos="2 0 0" mass="60" diaginertia="0.08 80 80"/>
          <body name="link3" pos="4 0 0"><joint name="joint3"/>
            <inertial pos="2 0 0" mass="60" diaginertia="0.08 80 80"/>
            <body name="link4" pos="4 0 0"><joint name="joint4"/>
              <inertial pos="0 0 0.25" mass="40" diaginertia="0.9 0.9 0.05"/>
              <body name="link5" pos="0 0 0.5" quat="0.7071067811865476 0.7071067811865476 0 0">
                <joint name="joint5"/>
                <inertial pos="0 0 0.3" mass="30" diaginertia="0.9 0.9 0.05"/>
                <site name="eef" pos="0 0 0.6"/>
              </body></body></body></body></body></body>
  </worldbody>
</mujoco>
"""


def test_five_joint_model_n_from_the_model(tmp_path):
    path = tmp_path / "arm5.xml"
    path.write_text(ARM5)
    amp, bias = [20.0, 60.0, 0.0, 5.0, 2.0], [5.0, -10.0, 0.0, 2.0, 1.0]
    sc = _scenario(
        model_file=str(path),
        q0_deg=[0, 30, -60, 30, 0],
        failed_joints=[3],
        target_offset_deg=[10.0],
        disturbance=dict(amplitude_Nm=amp, frequency_Hz=FREQ, phase_rad=PHASE, bias_Nm=bias),
    )
    tr, r, base, _ = _run(sc)
    assert r.shape[1] == 5 and base.shape[1] == 6
    act = ~np.array(sc.free_swinging())
    _, f = _truth(sc, tr.t, amp, bias, KO)
    after = tr.t >= 5.0 / KO
    assert np.abs(r[after][:, act] - f[after][:, act]).max() < 0.2
    assert np.abs(f[after][:, act]).max() > 30.0


def test_model_error_appears_in_the_base_part():
    """With the truth's links 20 % heavier (not the base: a uniform scale leaves the base rows of
    the model error zero), nothing acts on the base yet r's base part is not zero (it reports
    model error); without model error it is ~0 (previous tests)."""
    pct = [0.0] + [20.0] * 7
    sc = _scenario(duration_s=2.0, uncertainty=dict(link_mass_pct=pct, link_inertia_pct=pct))
    _, _, base, _ = _run(sc)
    assert np.abs(base[int(5.0 / KO / 1e-3) :]).max() > 1.0


def test_reset_clears_the_observer_and_repeats_the_run():
    sc = _scenario(duration_s=0.5)
    plant, ctrl = build_pair(sc)
    first = run_inprocess(sc, pair=(plant, ctrl))
    assert np.abs(ctrl.outputs()["tau_dist_hat"]).max() > 1.0
    ctrl.reset()
    assert np.all(ctrl.outputs()["tau_dist_hat"] == 0.0)
    plant.reset()
    again = run_inprocess(sc, pair=(plant, ctrl))
    assert np.array_equal(first.signals["tau"], again.signals["tau"])


def test_non_advancing_step_uses_the_held_estimate():
    fs = (False, False, False, True, False, True, False)
    ctrl = SwingFailureController(ControllerConfig(**PAPER, mode="TSMC", free_swinging=fs, observer_gain=KO))
    q = np.radians([0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0])
    rest = (np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))
    ctrl.step(0.0, q, np.zeros(7), *rest)
    ctrl.step(1e-3, q, np.r_[0.01, np.zeros(6)], *rest)  # a joint-1 rate nobody commanded
    r1 = ctrl.outputs()["tau_dist_hat"].copy()
    assert abs(r1[0]) > 1e-3
    tau = ctrl.step(2e-3, q, np.r_[0.02, np.zeros(6)], *rest, advance=False)
    assert np.array_equal(ctrl.outputs()["tau_dist_hat"], r1)
    assert np.array_equal(ctrl.step(2e-3, q, np.r_[0.02, np.zeros(6)], *rest, advance=False), tau)


@pytest.mark.parametrize("value", [-1.0, -1e-9, math.nan, math.inf, 1000.0001, "20", True, None, [20.0]])
def test_bad_observer_gain_is_rejected_naming_the_field(value):
    fs = (False, False, False, True, False, True, False)
    with pytest.raises(ControllerError, match=r"^observer_gain must be a finite number in \[0, 1000\] 1/s"):
        ControllerConfig(**PAPER, free_swinging=fs, observer_gain=value, control_step=1e-3)


def test_gain_bound_follows_the_control_step():
    fs = (False, False, False, True, False, True, False)
    assert ControllerConfig(**PAPER, free_swinging=fs, observer_gain=1000.0).observer_gain == 1000.0
    assert ControllerConfig(**PAPER, free_swinging=fs, observer_gain=100, control_step=0.01).observer_gain == 100.0
    with pytest.raises(ControllerError, match=r"observer_gain .* \[0, 100\] 1/s"):
        ControllerConfig(**PAPER, free_swinging=fs, observer_gain=100.5, control_step=0.01)
    assert check_gain(0, 1e-3) == 0.0 and GAIN_STEP_MAX == 1.0


def test_reference_observer_recovers_a_constant_force_exactly_through_its_lag():
    """The reference on an exactly simulated system (M constant, c = 0): r is d through the lag."""
    rng = np.random.default_rng(2)
    Mroot = rng.normal(size=(4, 4))
    M = Mroot @ Mroot.T + 4 * np.eye(4)
    h, ko = 1e-3, 50.0
    d = np.array([1.0, -2.0, 0.5, 3.0])
    obs = MomentumObserver(4, ko, h)
    nu = np.zeros(4)
    for _k in range(200):
        r = obs.update(M, np.zeros(4), nu)
        tau = rng.normal(size=4)
        obs.applied(tau)
        nu = nu + h * np.linalg.solve(M, tau + d)
    assert np.allclose(r, d * (1 - (1 - ko * h) ** 199), rtol=1e-9, atol=1e-12)
