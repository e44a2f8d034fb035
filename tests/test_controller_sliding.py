"""Sliding manifold, boundary-layer saturation, reaching/sliding-time formulas vs simulation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from paper_law import PAPER
from scipy.integrate import solve_ivp

from controller_fmu import ControllerConfig, SwingFailureController
from controller_fmu.sliding import (
    equivalent_term,
    manifold,
    reaching_law,
    reaching_time,
    sat,
    sig,
    sliding_error,
    sliding_time,
)

P, Q, ALPHA, K, B = 3, 5, 0.1, 0.1, 0.03
finite = st.floats(-1e3, 1e3, allow_nan=False)


# ------------------------------------------------------------------ saturation


@given(s=finite, b=st.floats(1e-3, 1.0))
def test_sat_odd_bounded_and_sign_outside(s, b):
    assert sat(-s, b) == -sat(s, b)
    assert abs(sat(s, b)) <= 1.0
    if abs(s) > b:
        assert sat(s, b) == math.copysign(1.0, s)
    else:
        assert sat(s, b) == pytest.approx(math.sin(math.pi * s / (2 * b)), abs=1e-15)


@given(s1=finite, s2=finite)
def test_sat_monotone(s1, s2):
    lo, hi = sorted((s1, s2))
    assert sat(lo, B) <= sat(hi, B)


def test_sat_continuous_and_c1_at_layer_edge():
    for edge in (B, -B):
        assert sat(edge, B) == pytest.approx(math.copysign(1.0, edge), abs=1e-15)
        for h in (1e-4, 1e-5, 1e-6):
            # values on both sides converge to +-1
            assert abs(sat(edge + h, B) - sat(edge - h, B)) < 1e-12 + (math.pi / (2 * B) * h) ** 2
            # one-sided slopes both tend to 0 (slope inside: (pi/2b) cos(pi s/2b) -> 0)
            outward = math.copysign(h, edge)
            slope_out = (sat(edge + outward, B) - sat(edge, B)) / h  # outside: exactly flat
            slope_in = (sat(edge, B) - sat(edge - outward, B)) / h  # inside: (pi/2b) cos -> 0
            assert slope_out == 0.0
            assert abs(slope_in) < (math.pi / (2 * B)) ** 2 * h
    # slope at 0 is pi/(2b)
    h = 1e-7
    assert (sat(h, B) - sat(-h, B)) / (2 * h) == pytest.approx(math.pi / (2 * B), rel=1e-8)


def test_sat_vectorised_per_channel_b():
    s = np.array([0.01, -0.5, 0.02])
    b = np.array([0.03, 0.03, 0.01])
    assert np.allclose(sat(s, b), [math.sin(math.pi * 0.01 / 0.06), -1.0, 1.0])


# ----------------------------------------------------------- manifold and sig
@given(x=finite)
def test_sig_is_real_odd_root(x):
    v = sig(x, P / Q)
    assert v == pytest.approx(math.copysign(abs(x) ** 0.6, x), rel=1e-12, abs=0)
    assert sig(-x, P / Q) == -v


def test_no_nan_at_zero_error_or_rate():
    for e, ed in [(0.0, 0.0), (0.0, 1.0), (0.0, -3.0), (1.0, 0.0), (-1e-300, 0.0), (1e-300, 5.0)]:
        for f in (manifold(e, ed, ALPHA, P, Q), equivalent_term(e, ed, ALPHA, P, Q, 1e-4)):
            assert np.isfinite(f)
    assert manifold(0.0, 0.0, ALPHA, P, Q) == 0.0
    assert equivalent_term(0.0, 0.0, ALPHA, P, Q) == 0.0
    # the e_min floor bounds the singular gain
    assert equivalent_term(0.0, 1.0, ALPHA, P, Q, 1e-4) == pytest.approx(ALPHA * 0.6 * 1e-4**-0.4)


def test_equivalent_term_is_time_derivative_of_sig_part():
    """d/dt [alpha sig(e)^(P/Q)] = alpha (P/Q) |e|^(P/Q-1) e_dot where |e| > e_min."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        e0, ed = rng.uniform(-1, 1), rng.uniform(-2, 2)
        h = 1e-7
        fd = (ALPHA * sig(e0 + ed * h, 0.6) - ALPHA * sig(e0 - ed * h, 0.6)) / (2 * h)
        assert equivalent_term(e0, ed, ALPHA, P, Q) == pytest.approx(fd, rel=1e-6)


def test_controller_law_matches_reference_functions():
    """The controller's scalar fast path equals the vectorised functions of sliding.py."""
    q0 = np.radians([0, 30, 30, -60, 30, 30, 0])
    fs = (False, False, False, True, False, True, False)
    target = q0 + np.radians([0, 0, 0, 20, 0, -7, 0])
    ctrl = SwingFailureController(
        ControllerConfig(
            **PAPER, mode="TSMC", free_swinging=fs, target=tuple(target), eta=(1.5, 0.7), k=(0.1, 0.2), b=(0.03, 0.05)
        )
    )
    rng = np.random.default_rng(1)
    for trial in range(5):
        q = q0 + rng.normal(0, 0.2, 7)
        qd = rng.normal(0, 0.05, 7)
        if trial == 0:
            q[3], qd[3] = target[3], 0.0  # e = 0 and e_dot = 0 on one channel
        ctrl.step(0.01 * trial, q, qd, [1, 0, 0, 0], np.zeros(3), np.zeros(3))
        e = q[[3, 5]] - target[[3, 5]]
        ed = qd[[3, 5]]
        s = manifold(e, ed, ALPHA, P, Q)
        out = ctrl.outputs()
        assert np.allclose(out["e"], e, atol=1e-15) and np.allclose(out["s"], s, atol=1e-15)
        expect = -equivalent_term(e, ed, ALPHA, P, Q, 1e-4) + reaching_law(s, ctrl.eta, ctrl.k, ctrl.b)
        assert np.allclose(ctrl.commanded_acceleration, expect, rtol=1e-12, atol=1e-15)


# --------------------------------------------------------- reaching time
def _closed_loop_rhs(eta, k, b, delta=0.0, e_min=1e-4):
    """Scalar error dynamics e_dd = y_dd_cmd + delta under the TSMC law."""

    def f(t, x):
        e, ed = x
        s = manifold(e, ed, ALPHA, P, Q)
        edd = -equivalent_term(e, ed, ALPHA, P, Q, e_min) - eta * sat(s, b) - k * s + delta
        return [ed, edd]

    return f


@pytest.mark.parametrize("eta,k,s0", [(1.5, 0.1, 0.5), (0.1, 0.1, 0.2), (0.3, 0.5, 1.0), (1.0, 2.0, -0.7)])
def test_reaching_time_formula_against_reaching_law(eta, k, s0):
    def f(t, s):
        return [reaching_law(s[0], eta, k, B)]

    def edge(t, s):
        return abs(s[0]) - B

    edge.terminal = True
    sol = solve_ivp(f, [0, 100], [s0], events=edge, rtol=1e-9, atol=1e-12)
    t_hit = sol.t_events[0][0]
    assert t_hit == pytest.approx(float(reaching_time(eta, k, s0, B)), rel=1e-6)


@pytest.mark.parametrize("eta,e0,ed0", [(1.5, -0.35, 0.8), (0.3, -0.2, -0.6), (1.0, 0.5, 0.4)])
def test_reaching_time_in_the_error_dynamics(eta, e0, ed0):
    """Same time from the full scalar closed loop e_dd = y_dd_cmd (the manifold obeys the law as
    long as |e| > e_min on the way: these starts do not cross e = 0 before the layer)."""
    s0 = float(manifold(e0, ed0, ALPHA, P, Q))
    assert abs(s0) > B

    def edge(t, x):
        return abs(float(manifold(x[0], x[1], ALPHA, P, Q))) - B

    edge.terminal = True
    sol = solve_ivp(_closed_loop_rhs(eta, K, B), [0, 100], [e0, ed0], events=edge, rtol=1e-9, atol=1e-12)
    assert sol.t_events[0][0] == pytest.approx(float(reaching_time(eta, K, s0, B)), rel=1e-5)


def test_reaching_time_zero_inside_layer_and_sgn_limit():
    assert reaching_time(1.5, 0.1, 0.01, B) == 0.0
    # b -> 0 gives the sgn-law time (1/k) ln(1 + k|s0|/eta)
    assert reaching_time(1.5, 0.1, 0.4, 1e-12) == pytest.approx(10 * math.log(1 + 0.1 * 0.4 / 1.5), rel=1e-9)


# ----------------------------------------------------------- sliding time
@pytest.mark.parametrize("e0", [math.radians(20), -0.5, 0.05])
def test_sliding_time_formula_against_manifold_ode(e0):
    def f(t, e):
        return [-ALPHA * sig(e[0], P / Q)]

    e1 = 1e-7  # the right-hand side is not Lipschitz at 0: stop just before

    def near_zero(t, e):
        return abs(e[0]) - e1

    near_zero.terminal = True
    sol = solve_ivp(f, [0, 200], [e0], events=near_zero, rtol=1e-9, atol=1e-14)
    t_end = sol.t_events[0][0]
    assert t_end == pytest.approx(float(sliding_time(e0, ALPHA, P, Q, e1)), rel=1e-6)
    # the remaining time to e = 0 is negligible: the finite sliding time
    assert abs(t_end - float(sliding_time(e0, ALPHA, P, Q))) < 25 * e1**0.4 + 1e-9
    # closed-form trajectory on the way
    t_mid = 0.5 * float(sliding_time(e0, ALPHA, P, Q))
    sol2 = solve_ivp(f, [0, t_mid], [e0], rtol=1e-10, atol=1e-14)
    assert sol2.y[0, -1] == pytest.approx(float(sliding_error(t_mid, e0, ALPHA, P, Q)), rel=1e-6)


def test_sliding_time_of_twenty_degrees():
    """docs/design.md §6.4: 20 deg needs ~16 s with alpha = 0.1 (25 |e|^0.4 s)."""
    ts = float(sliding_time(math.radians(20), ALPHA, P, Q))
    assert ts == pytest.approx(25 * math.radians(20) ** 0.4, rel=1e-12)
    assert 16.0 < ts < 16.8


@pytest.mark.parametrize("e0", [math.radians(20), -0.3])
def test_closed_loop_starting_on_manifold_stays_and_slides(e0):
    """Start on s = 0: s stays ~0 and |e| reaches 1e-3 rad at the predicted time."""
    ed0 = -ALPHA * float(sig(e0, P / Q))
    e1 = 1e-3

    def reach(t, x):
        return abs(x[0]) - e1

    reach.terminal = True
    sol = solve_ivp(
        _closed_loop_rhs(1.5, K, B), [0, 100], [e0, ed0], events=reach, rtol=1e-9, atol=1e-13, dense_output=True
    )
    t_pred = float(sliding_time(e0, ALPHA, P, Q, e1))
    assert sol.t_events[0][0] == pytest.approx(t_pred, rel=1e-4)
    ts = np.linspace(0, sol.t[-1], 50)
    xs = sol.sol(ts)
    assert np.max(np.abs(manifold(xs[0], xs[1], ALPHA, P, Q))) < 1e-7


# ------------------------------------------------------- the eta > |delta| condition
@pytest.mark.parametrize("eta,delta,reaches", [(1.5, 0.43, True), (0.1, 0.43, False), (0.3, 0.25, True)])
def test_boundary_layer_reached_iff_eta_exceeds_delta(eta, delta, reaches):
    """s_dot = -eta sat(s) - k s + delta settles at the root of eta sat(s) + k s = delta."""
    sol = solve_ivp(lambda t, s: [reaching_law(s[0], eta, K, B) + delta], [0, 200], [0.0], rtol=1e-9, atol=1e-12)
    s_end = sol.y[0, -1]
    assert (abs(s_end) < B) == reaches
    if not reaches:
        assert s_end == pytest.approx((delta - eta) / K, rel=1e-6)
    else:
        assert eta * sat(s_end, B) + K * s_end == pytest.approx(delta, rel=1e-6)


@settings(max_examples=25)
@given(e=st.floats(-3, 3), ed=st.floats(-3, 3))
def test_equivalent_term_finite_everywhere(e, ed):
    v = equivalent_term(e, ed, ALPHA, P, Q, 1e-4)
    assert np.isfinite(v)
    assert abs(v) <= ALPHA * 0.6 * 1e-4**-0.4 * abs(ed) + 1e-300
