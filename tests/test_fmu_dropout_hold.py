"""A short dropout at the controller FMU's inputs, through fmpy (FMU2Slave via FmuInstance).

A tiny Gauss-Seidel master couples the plant FMU and the controller FMU. A NaN on one measured
rate for one step is bridged with that channel's last valid value: one Warning naming the channel
and the time, a finite torque within ``tau_max`` that equals the torque computed from the held value
(a second run sets that value explicitly), normal steps after it. A NaN run longer than the hold
(``hold_steps``: 10 steps at 1 ms), or a NaN at the first step, is a Discard.
"""

import ctypes
import math

import numpy as np
import pytest
from fmu_fixtures import built

from verification.cosim.fmi import FmiStatusError, FmuInstance

pytestmark = pytest.mark.req("FMU-CMP-001")

H = 1e-3
MEAS = (
    [f"q[{i}]" for i in range(1, 8)]
    + [f"qd[{i}]" for i in range(1, 8)]
    + [f"base_quat[{i}]" for i in range(1, 5)]
    + [f"base_omega[{i}]" for i in range(1, 4)]
    + [f"base_vel[{i}]" for i in range(1, 4)]
)
TAU = [f"tau[{i}]" for i in range(1, 8)]
PLANT = {"free_swinging[4]": True, "free_swinging[6]": True, "dist_amplitude[1]": 50.0, "dist_frequency[1]": 1.0}
#: the hold at a 1 ms step: 10 ms
N_HOLD = 10


def _set(inst, names, values):
    n = len(names)
    vr = (ctypes.c_uint * n)(*[inst.vr(x) for x in names])
    inst.call("fmi2SetReal", inst.fmu.fmi2SetReal, inst.c, vr, n, (ctypes.c_double * n)(*values))


def _get(inst, names):
    return np.array(inst.fmu.getReal([inst.vr(x) for x in names]))


def _run(built, n_steps, edit=None):
    """Couple the FMUs for ``n_steps`` steps; ``edit(k, meas)`` may change the controller's inputs
    of step k (a dict name -> value). Returns (torques per step, controller warnings, the error)."""
    p, c = FmuInstance(built.plant, "plant"), FmuInstance(built.controller, "controller")
    taus, err = [], None
    try:
        p.initialize(PLANT)
        c.initialize({})
        for k in range(n_steps):
            meas = dict(zip(MEAS, _get(p, MEAS)))
            if edit is not None:
                edit(k, meas)
            _set(c, MEAS, [meas[x] for x in MEAS])
            try:
                c.call("fmi2DoStep", c.fmu.fmi2DoStep, c.c, k * H, H, 1)
            except FmiStatusError as exc:
                err = exc
                break
            tau = _get(c, TAU)
            taus.append(tau)
            _set(p, TAU, tau)
            p.call("fmi2DoStep", p.fmu.fmi2DoStep, p.c, k * H, H, 1)
        tau_max = _get(c, [f"tau_max[{i}]" for i in range(1, 8)])
        return np.array(taus), c.warnings(), err, tau_max
    finally:
        c.close()
        p.close()


def test_one_step_nan_on_a_rate_is_held_with_a_warning(built):
    k_nan, n = 5, 12
    ref, ref_warn, ref_err, _ = _run(built, n)
    assert ref_err is None and ref_warn == []
    prev = {}

    def record(k, meas):
        prev[k] = meas["qd[2]"]

    _run(built, k_nan, record)  # the value of qd[2] at the step before the dropout

    def nan_once(k, meas):
        if k == k_nan:
            meas["qd[2]"] = math.nan

    def held_by_hand(k, meas):
        if k == k_nan:
            meas["qd[2]"] = prev[k_nan - 1]

    taus, warns, err, tau_max = _run(built, n, nan_once)
    assert err is None
    assert len(warns) == 1, warns
    assert "qd[2]" in warns[0] and f"t={k_nan * H!r}" in warns[0] and "held" in warns[0]
    assert np.isfinite(taus).all()
    assert (np.abs(taus[k_nan]) <= tau_max).all()
    by_hand, warns2, err2, _ = _run(built, n, held_by_hand)
    assert err2 is None and warns2 == []
    np.testing.assert_array_equal(taus, by_hand)  # the torque is the one of the held value
    np.testing.assert_array_equal(taus[:k_nan], ref[:k_nan])
    assert not np.array_equal(taus[k_nan], ref[k_nan])  # (the held rate is not the new one)


def test_a_dropout_longer_than_the_hold_is_a_discard(built):
    k0 = 3

    def nan_run(k, meas):
        if k >= k0:
            meas["qd[2]"] = math.nan

    taus, warns, err, tau_max = _run(built, k0 + N_HOLD + 5, nan_run)
    assert len(taus) == k0 + N_HOLD  # steps k0 .. k0 + N_HOLD - 1 held, the next one discarded
    assert np.isfinite(taus).all() and (np.abs(taus) <= tau_max).all()
    assert len(warns) == 1 and "qd[2]" in warns[0]
    assert err is not None and err.status == 2  # fmi2Discard
    assert "qd[2]" in err.message and f"{N_HOLD + 1} consecutive steps" in err.message
    assert "non-finite torque" not in err.message  # (the instance is not marked unusable)


def test_a_dropout_ended_within_the_hold_resets_its_count(built):
    """Two dropouts of N_HOLD steps each, one valid step between them: both held, two Warnings."""

    def two_runs(k, meas):
        if 2 <= k < 2 + N_HOLD or 3 + N_HOLD <= k < 3 + 2 * N_HOLD:
            meas["base_omega[3]"] = math.inf

    taus, warns, err, _ = _run(built, 4 + 2 * N_HOLD, two_runs)
    assert err is None and np.isfinite(taus).all()
    assert len(warns) == 2 and all("base_omega[3]" in w for w in warns)


def test_nan_at_the_first_step_is_a_discard(built):
    def nan_first(k, meas):
        if k == 0:
            meas["qd[2]"] = math.nan

    taus, warns, err, _ = _run(built, 3, nan_first)
    assert len(taus) == 0 and warns == []
    assert err is not None and err.status == 2 and "non-finite input qd[2]" in err.message
