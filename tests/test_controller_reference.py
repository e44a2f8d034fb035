"""Reference trajectories and the computed-torque PD baseline gains."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from paper_law import PAPER

from controller_fmu import ControllerConfig, SwingFailureController
from controller_fmu.baseline import lqr_pd_gains, pd_command, pd_gains_closed_form
from controller_fmu.reference import quintic, quintic_profile


@given(y0=st.floats(-3, 3), yf=st.floats(-3, 3), T=st.floats(0.5, 60))
def test_quintic_boundary_conditions(y0, yf, T):
    for t, y_exp in ((0.0, y0), (T, yf), (-1.0, y0), (T + 5, yf)):
        y, yd, ydd = quintic(y0, yf, T, t)
        assert y == pytest.approx(y_exp, abs=1e-12)
        assert yd == pytest.approx(0.0, abs=1e-12) and ydd == pytest.approx(0.0, abs=1e-12)
    y, yd, _ = quintic(y0, yf, T, T / 2)
    assert y == pytest.approx(0.5 * (y0 + yf), abs=1e-12)
    assert yd == pytest.approx(1.875 * (yf - y0) / T, abs=1e-12)  # peak speed 15/8 dy/T


def test_quintic_derivatives_consistent():
    y0, yf, T = 0.2, 0.55, 20.0
    h = 1e-5
    for t in np.linspace(0.01, 19.99, 13):
        y_m, yd_m, _ = quintic(y0, yf, T, t - h)
        y_p, yd_p, _ = quintic(y0, yf, T, t + h)
        _, yd, ydd = quintic(y0, yf, T, t)
        assert yd == pytest.approx((y_p - y_m) / (2 * h), rel=1e-6, abs=1e-10)
        assert ydd == pytest.approx((yd_p - yd_m) / (2 * h), rel=1e-6, abs=1e-10)


def test_quintic_vectorised_and_profile():
    y, yd, ydd = quintic(np.array([0.0, 1.0]), np.array([1.0, -1.0]), 10.0, 5.0)
    assert np.allclose(y, [0.5, 0.0])
    p, dp, ddp = quintic_profile(0.5)
    assert (p, dp, ddp) == pytest.approx((0.5, 1.875, 0.0))


def test_task2_controller_tracks_quintic_reference():
    q0 = np.radians([0, 30, 30, -60, 30, 30, 0])
    fs = (False,) * 4 + (True, False, False)
    tgt = q0 + np.radians(20) * np.array(fs)
    ctrl = SwingFailureController(
        ControllerConfig(**PAPER, mode="TSMC", task=2, free_swinging=fs, target=tuple(tgt), move_time=20.0)
    )
    z = np.zeros(3)
    ctrl.step(2.0, q0, np.zeros(7), [1, 0, 0, 0], z, z)  # latches t0 = 2 s
    ctrl.step(12.0, q0, np.zeros(7), [1, 0, 0, 0], z, z)
    y, yd, _ = quintic(q0[4], tgt[4], 20.0, 10.0)
    assert ctrl.outputs()["e"][0] == pytest.approx(q0[4] - y, abs=1e-14)
    assert ctrl.outputs()["e_dot"][0] == pytest.approx(-yd, abs=1e-14)
    assert np.allclose(ctrl.outputs()["e"][1:], 0.0)
    ref = ctrl.reference(12.0)
    assert ref[0][0] == pytest.approx(y)


@pytest.mark.parametrize("q_e,q_v,r", [(1.0, 1.0, 1.0), (4.0, 0.0, 0.5), (0.1, 2.0, 3.0)])
def test_lqr_gains_match_closed_form_and_are_stable(q_e, q_v, r):
    kp, kd = lqr_pd_gains(q_e, q_v, r)
    kp2, kd2 = pd_gains_closed_form(q_e, q_v, r)
    assert kp == pytest.approx(kp2, rel=1e-8) and kd == pytest.approx(kd2, rel=1e-8)
    poles = np.roots([1.0, kd, kp])
    assert np.all(poles.real < 0)


def test_baseline_controller_uses_pd_law():
    q0 = np.radians([0, 30, 30, -60, 30, 30, 0])
    fs = (False, False, False, True, False, True, False)
    tgt = q0 + np.radians(20) * np.array(fs)
    ctrl = SwingFailureController(
        ControllerConfig(**PAPER, mode="baseline", free_swinging=fs, target=tuple(tgt), lqr_q=(4.0, 1.0), lqr_r=1.0)
    )
    kp, kd = pd_gains_closed_form(4.0, 1.0, 1.0)
    assert np.allclose(ctrl.kp, kp) and np.allclose(ctrl.kd, kd)
    qd = np.zeros(7)
    qd[3] = 0.01
    ctrl.step(0.0, q0, qd, [1, 0, 0, 0], np.zeros(3), np.zeros(3))
    e = q0[[3, 5]] - tgt[[3, 5]]
    assert np.allclose(ctrl.commanded_acceleration, pd_command(e, qd[[3, 5]], 0.0, kp, kd))
    assert math.isclose(ctrl.outputs()["d_hat"].sum(), 0.0)
