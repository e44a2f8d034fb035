"""Closed-loop behaviour of the controller on a hand-written MuJoCo loop (no plant package).

The loop is the simplest truth we can write independently of ``plant``: the nominal MJCF with the
link masses and inertias scaled, MuJoCo RK4 at 1 ms with the torque held over each step (zero-order
hold, digital controller sampled at the start of the step), zero torque at the passive joints and
a sinusoidal joint-torque disturbance on the active ones.

Scenario of the qualitative tests (chosen by the lumped-effect bound, see
``test_lumped_effect_between_the_two_eta``): link masses and inertias +20 % (base nominal),
20 N.m at 0.2 Hz on joints 1-3. At q0 the disturbance alone moves passive joint 6 by
~0.0095 rad/s^2 per N.m, ~0.2-0.35 rad/s^2 with the model error: above eta = 0.1, below 1.5.
"""

import math

import mujoco
import numpy as np
import pytest
from paper_law import PAPER
from scipy.integrate import solve_ivp

from controller_fmu import ControllerConfig, SwingFailureController
from controller_fmu.nominal import DEFAULT_MODEL
from controller_fmu.sliding import equivalent_term, manifold, sat

Q0 = np.radians([0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0])
TASK1 = (3, 5)  # joints 4 and 6 (0-based)
TASK2 = (4,)  # joint 5
DIST_T1 = np.array([20.0, 20.0, 20.0, 0.0, 0.0, 0.0, 0.0])
DIST_T2 = np.array([20.0, 20.0, 20.0, 20.0, 0.0, 0.0, 0.0])

TARGET_OFFSET = math.radians(20.0)


def run_loop(
    mode,
    eta,
    task=1,
    passive=TASK1,
    T=30.0,
    h=1e-3,
    scale=1.2,
    amp=DIST_T1,
    freq=0.2,
    record_delta=False,
    target_offset=TARGET_OFFSET,
    **params,
):
    """Closed loop; returns dict of time histories (sampled every step)."""
    fs = np.zeros(7, bool)
    fs[list(passive)] = True
    target = Q0 + target_offset * fs
    params.setdefault("observer_gain", 0.0)  # the paper's law (the observer has its own tests)
    ctrl = SwingFailureController(
        ControllerConfig(
            **PAPER,
            mode=mode,
            task=task,
            eta=eta,
            free_swinging=tuple(bool(x) for x in fs),
            target=tuple(target),
            control_step=h,
            **params,
        )
    )
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    m.body_mass[2:] *= scale  # links only (body 1 is the base)
    m.body_inertia[2:] *= scale
    m.opt.timestep = h
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0
    d.qpos[7:] = Q0
    n_steps = int(round(T / h))
    act = ~fs
    amp = np.where(act, amp, 0.0)
    e = np.empty((n_steps + 1, ctrl.m))
    tau = np.empty((n_steps + 1, 7))
    s = np.empty((n_steps + 1, ctrl.m))
    sig = np.empty(n_steps + 1)
    delta = np.empty((n_steps, len(passive))) if record_delta else None
    for k in range(n_steps + 1):
        t = k * h
        u = ctrl.step(t, d.qpos[7:], d.qvel[6:], d.qpos[3:7], d.qvel[3:6], d.qvel[0:3])
        out = ctrl.outputs()
        e[k], tau[k], s[k], sig[k] = out["e"], u, out["s"], out["sigma_min"]
        if k == n_steps:
            break
        qd_p = d.qvel[6 + np.array(passive)].copy()
        cmd = ctrl.commanded_acceleration[: len(passive)]
        d.qfrc_applied[6:] = np.where(act, u + amp * math.sin(2 * math.pi * freq * t), 0.0)
        mujoco.mj_step(m, d)
        if record_delta:
            delta[k] = (d.qvel[6 + np.array(passive)] - qd_p) / h - cmd
    return dict(t=np.arange(n_steps + 1) * h, e=e, tau=tau, s=s, sigma=sig, delta=delta, ctrl=ctrl)


def late_err_deg(r, window=2.0, cols=None):
    sel = r["t"] >= r["t"][-1] - window
    e = r["e"][sel] if cols is None else r["e"][sel][:, cols]
    return float(np.degrees(np.abs(e).max()))


# ------------------------------------------------------------------ fast
def test_nominal_loop_follows_ideal_sliding_dynamics():
    """No uncertainty, no disturbance: each passive error follows the scalar closed loop
    e_dd = -alpha(P/Q)|e|^(P/Q-1) e_dot - eta sat(s) - k s (solve_ivp), up to the sampling."""
    r = run_loop("TSMC", 1.5, T=5.0, scale=1.0, amp=np.zeros(7))

    def f(t, x):
        ee, ed = x
        sv = manifold(ee, ed, 0.1, 3, 5)
        return [ed, -equivalent_term(ee, ed, 0.1, 3, 5, 1e-4) - 1.5 * sat(sv, 0.03) - 0.1 * sv]

    sol = solve_ivp(f, [0, 5], [-math.radians(20), 0.0], rtol=1e-9, atol=1e-12, dense_output=True)
    for tk in (0.5, 1.0, 2.0, 5.0):
        i = int(round(tk / 1e-3))
        ideal = sol.sol(tk)[0]
        assert np.allclose(r["e"][i], ideal, atol=2e-5, rtol=0), (tk, r["e"][i], ideal)
    # the first-step torque is the over-compensation the paper reports (eta sat(s0) = eta)
    assert np.abs(r["tau"][0]).max() > 1000.0


def test_near_singular_coupling_in_closed_loop_stays_finite():
    """Joint 1 alone failed in task 2 gives sigma_min(A) = 0: damped, finite, reported."""
    r = run_loop("AFTSMC", 0.05, task=2, passive=(0,), T=0.5, scale=1.0, amp=np.zeros(7))
    assert np.all(np.isfinite(r["tau"])) and np.all(np.isfinite(r["e"]))
    assert r["sigma"].max() < 1e-6
    assert np.abs(r["tau"]).max() <= 1e4


# ------------------------------------------------------------------ slow: the paper's pattern
@pytest.fixture(scope="module")
def task1_runs():
    return {
        ("TSMC", 1.5): run_loop("TSMC", 1.5, record_delta=True),
        ("TSMC", 0.1): run_loop("TSMC", 0.1),
        ("AFTSMC", 0.1): run_loop("AFTSMC", 0.1),
        ("AFTSMC", 0.3): run_loop("AFTSMC", 0.3),
    }


@pytest.mark.slow
def test_lumped_effect_between_the_two_eta(task1_runs):
    """The premise of the comparison: the lumped effect delta (true minus commanded passive
    acceleration) exceeds eta = 0.1 and stays below eta = 1.5."""
    delta = task1_runs[("TSMC", 1.5)]["delta"]
    peak = np.abs(delta).max()
    assert 0.1 < peak < 1.5
    t = task1_runs[("TSMC", 1.5)]["t"][:-1]
    # persistently above 0.1 (not a single spike): more than 10 % of the time after 1 s
    assert np.mean(np.abs(delta[t > 1.0]).max(axis=1) > 0.1) > 0.1


@pytest.mark.slow
def test_tsmc_large_eta_converges(task1_runs):
    r = task1_runs[("TSMC", 1.5)]
    assert late_err_deg(r) < 0.1
    assert np.abs(r["s"][-2000:]).max() < 0.03


@pytest.mark.slow
def test_tsmc_small_eta_fails(task1_runs):
    r = task1_runs[("TSMC", 0.1)]
    assert late_err_deg(r) > 2.0


@pytest.mark.slow
@pytest.mark.parametrize("eta", [0.1, 0.3])
def test_aftsmc_small_eta_converges_with_less_torque(task1_runs, eta):
    r = task1_runs[("AFTSMC", eta)]
    assert late_err_deg(r) < 0.5
    peak = np.abs(r["tau"]).max()
    peak_tsmc = np.abs(task1_runs[("TSMC", 1.5)]["tau"]).max()
    assert peak <= 0.6 * peak_tsmc  # at least 40 % below TSMC eta = 1.5
    assert np.abs(r["ctrl"].outputs()["d_hat"]).max() <= 2 * 0.5 + 1e-12  # projection bound


@pytest.mark.slow
@pytest.mark.parametrize("mode,eta", [("TSMC", 1.0), ("AFTSMC", 0.05)])
def test_task2_completes_with_bounded_base_attitude(mode, eta):
    r = run_loop(mode, eta, task=2, passive=TASK2, T=25.0, amp=DIST_T2, target_offset=math.radians(20.0))
    assert late_err_deg(r, cols=[0]) < 0.3  # passive joint reached the quintic's end
    assert np.degrees(np.abs(r["e"][:, 1:]).max()) < 0.5  # base attitude held (2 vec(q_e) ~ rad)
    assert np.all(np.isfinite(r["tau"])) and np.abs(r["tau"]).max() < 200.0
