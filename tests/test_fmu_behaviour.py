"""FMU behaviour through FMI: bad input, FMU state rollback, several instances, many cycles.

Every case drives the FMUs with fmpy's FMU2Slave through verification.cosim.fmi.FmuInstance (status
checks, captured log messages). pythonfmu 0.7.0 turns any Python exception into fmi2Fatal, so a
rejected parameter comes back as Fatal from exitInitializationMode with the reason logged at
status Error; numerical trouble in doStep is fmi2Discard with the reason logged.
"""

import ctypes
import math
import sys

import numpy as np
import pytest
from fmu_fixtures import built

from verification.cosim.fmi import CosimInitError, FmiStatusError, FmuInstance

pytestmark = pytest.mark.req("FMU-CMP-001")


def _set_reals(inst, values: dict):
    names = list(values)
    n = len(names)
    vr = (ctypes.c_uint * n)(*[inst.vr(x) for x in names])
    inst.call("fmi2SetReal", inst.fmu.fmi2SetReal, inst.c, vr, n, (ctypes.c_double * n)(*[values[x] for x in names]))


def _get_reals(inst, names):
    return np.array(inst.fmu.getReal([inst.vr(x) for x in names]))


def _step(inst, t, h=1e-3):
    inst.call("fmi2DoStep", inst.fmu.fmi2DoStep, inst.c, t, h, 1)


def _plant(built, params=None, name="plant"):
    p = FmuInstance(built.plant, name)
    p.initialize(params or {})
    return p


def _controller(built, params=None, name="controller"):
    c = FmuInstance(built.controller, name)
    c.initialize(params or {})
    return c


Q = [f"q[{i}]" for i in range(1, 8)]
TAU = [f"tau[{i}]" for i in range(1, 8)]


# ----------------------------------------------------------------------------- bad input
def test_nan_torque_is_discarded_with_a_reason_and_the_state_is_kept(built):
    p = _plant(built)
    try:
        _set_reals(p, {"tau[2]": 100.0})
        _step(p, 0.0)
        q1 = _get_reals(p, Q)
        _set_reals(p, {"tau[3]": math.nan})
        with pytest.raises(FmiStatusError) as ei:
            _step(p, 1e-3)
        assert ei.value.status == 2  # fmi2Discard, not an exception
        assert "tau[3]" in ei.value.message and "non-finite" in ei.value.message
        assert np.array_equal(_get_reals(p, Q), q1)  # the step was not taken
        _set_reals(p, {"tau[3]": 0.0})
        _step(p, 1e-3)  # and the instance still steps
        assert not np.array_equal(_get_reals(p, Q), q1)
    finally:
        p.close()


def test_inf_measurement_is_discarded_by_the_controller(built):
    c = _controller(built)
    try:
        _set_reals(c, {"qd[5]": math.inf})
        with pytest.raises(FmiStatusError) as ei:
            _step(c, 0.0)
        assert ei.value.status == 2 and "qd[5]" in ei.value.message
        assert _get_reals(c, TAU).tolist() == [0.0] * 7
    finally:
        c.close()


def test_zero_quaternion_is_discarded_not_raised(built):
    c = _controller(built)
    try:
        _set_reals(c, {f"base_quat[{i}]": 0.0 for i in range(1, 5)})
        with pytest.raises(FmiStatusError) as ei:
            _step(c, 0.0)
        assert ei.value.status == 2 and "base_quat" in ei.value.message
    finally:
        c.close()


def test_wrong_step_sizes_are_discarded(built):
    p = _plant(built, {"step_size": 1e-3})
    c = _controller(built)
    try:
        with pytest.raises(FmiStatusError) as ei:
            _step(p, 0.0, h=1.5e-3)  # not a whole number of RK4 steps
        assert ei.value.status == 2 and "whole number" in ei.value.message
        with pytest.raises(FmiStatusError) as ei:
            _step(p, 0.5, h=1e-3)  # a time the plant is not at
        assert ei.value.status == 2 and "does not match" in ei.value.message
        _step(p, 0.0, h=2e-3)  # two internal steps: fine
        with pytest.raises(FmiStatusError) as ei:
            _step(c, 0.0, h=2e-3)  # a sampled controller: h = control_step
        assert ei.value.status == 2 and "control_step" in ei.value.message
    finally:
        p.close()
        c.close()


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"passive_damping[2]": -1.0}, "passive_damping[2]"),
        ({"link_mass_scale[1]": 0.0}, "link_mass_scale[1]"),
        ({"step_size": 0.0}, "step_size"),
        ({"q0[3]": math.nan}, "q0[3]"),
        ({"model_file": "/nonexistent/arm.xml"}, "/nonexistent/arm.xml"),
    ],
)
def test_bad_plant_parameters_fail_initialisation_with_the_reason(built, params, needle):
    p = FmuInstance(built.plant, "bad-plant")
    try:
        with pytest.raises(CosimInitError) as ei:
            p.initialize(params)
        assert needle in str(ei.value)
        assert any(s == 3 and needle in m for s, _c, m in p.logs)  # logged at status Error
        assert not p.fatal  # never fmi2Fatal (unsafe to free with pythonfmu)
        # a master that ignores the log is stopped at the first step, with the same reason
        with pytest.raises(FmiStatusError) as ei:
            _step(p, 0.0)
        assert ei.value.status == 2 and needle in ei.value.message
    finally:
        p.close()
    # the host is fine: a new instance in the same process works
    q = _plant(built, name="after-bad")
    try:
        _step(q, 0.0)
    finally:
        q.close()


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"mode": 7}, "mode"),
        ({"task": 2, "free_swinging[4]": True, "free_swinging[6]": True}, "slots"),
        ({"eta[1]": -0.5}, "eta[1]"),
        ({"P": 4}, "P"),
        ({"free_swinging[4]": False, "free_swinging[6]": False}, "free_swinging"),
        ({"model_file": "missing_nominal.xml"}, "missing_nominal.xml"),
    ],
)
def test_bad_controller_parameters_fail_initialisation_with_the_reason(built, params, needle):
    c = FmuInstance(built.controller, "bad-controller")
    try:
        with pytest.raises(CosimInitError) as ei:
            c.initialize(params)
        assert needle in str(ei.value)
    finally:
        c.close()
    ok = _controller(built, name="after-bad")
    try:
        _step(ok, 0.0)
    finally:
        ok.close()


# ----------------------------------------------------------------------------- state
def test_plant_state_rollback_round_trip(built):
    """get state at t_k, run m steps, set state, run the same m steps: identical outputs."""
    p = _plant(
        built,
        {"free_swinging[4]": True, "dist_amplitude[1]": 20.0, "dist_frequency[1]": 1.0, "passive_damping[4]": 3.0},
    )
    f = p.fmu
    out = (
        Q + [f"qd[{i}]" for i in range(1, 8)] + ["base_omega[2]", "momentum_ang[3]", "tau_applied[1]", "tau_applied[4]"]
    )
    try:
        for k in range(20):
            _set_reals(p, {"tau[2]": 50.0 * math.sin(k / 3)})
            _step(p, k * 1e-3)
        state = f.getFMUstate()
        tau_plan = [30.0 * math.cos(k / 5) for k in range(15)]

        def run():
            rows = []
            for j, u in enumerate(tau_plan):
                _set_reals(p, {"tau[2]": u})
                _step(p, (20 + j) * 1e-3)
                rows.append(_get_reals(p, out))
            return np.array(rows)

        first = run()
        f.setFMUstate(state)
        second = run()
        f.freeFMUstate(state)
        assert np.array_equal(first, second)
        assert np.ptp(first[:, 3]) > 0  # it moved
    finally:
        p.close()


def test_controller_offers_no_fmu_state(built):
    from fmpy import read_model_description

    md = read_model_description(str(built.controller))
    assert md.coSimulation.canGetAndSetFMUstate is False
    assert read_model_description(str(built.plant)).coSimulation.canGetAndSetFMUstate is True


# ----------------------------------------------------------------------------- instances
def test_two_plant_instances_and_a_controller_are_independent(built):
    """Two plants with different parameters and a controller in one process: each plant's
    trajectory equals the one it has when run alone."""

    def run(p, steps, torque):
        rows = []
        for k in range(steps):
            _set_reals(p, {"tau[3]": torque})
            _step(p, k * 1e-3)
            rows.append(_get_reals(p, Q))
        return np.array(rows)

    def alone(params, name, torque):
        p = _plant(built, params, name)
        try:
            return run(p, 50, torque)
        finally:
            p.close()

    alone_a = alone({}, "a0", 80.0)
    alone_b = alone({"link_mass_scale[4]": 2.0, "free_swinging[2]": True}, "b0", -40.0)
    a = _plant(built, {}, "a")
    b = _plant(built, {"link_mass_scale[4]": 2.0, "free_swinging[2]": True}, "b")
    c = _controller(built)
    try:
        rows_a, rows_b = [], []
        for k in range(50):
            _set_reals(a, {"tau[3]": 80.0})
            _set_reals(b, {"tau[3]": -40.0})
            _set_reals(c, dict(zip(Q, _get_reals(a, Q))))
            _step(c, k * 1e-3)
            _step(a, k * 1e-3)
            _step(b, k * 1e-3)
            rows_a.append(_get_reals(a, Q))
            rows_b.append(_get_reals(b, Q))
        assert np.array_equal(np.array(rows_a), alone_a)
        assert np.array_equal(np.array(rows_b), alone_b)
        assert not np.array_equal(alone_a, alone_b)
    finally:
        for x in (a, b, c):
            x.close()


def test_hundred_instantiate_terminate_cycles(built):
    """100 cycles of instantiate / initialise / coupled steps / terminate / free of plant and
    controller: no crash, the same result in every cycle of the same configuration (no state
    leaks between runs: the controller latches its references again), sys.path does not grow."""
    results = {}
    path_len = None
    qd = [f"qd[{i}]" for i in range(1, 8)]
    for cycle in range(100):
        cfg = cycle % 2
        p = FmuInstance(built.plant, f"p{cycle}")
        c = FmuInstance(built.controller, f"c{cycle}")
        try:
            p.initialize({"q0[2]": 0.6} if cfg else {})
            c.initialize({"eta[1]": 0.5} if cfg else {})
            for k in range(3):
                _set_reals(c, dict(zip(Q + qd, np.concatenate([_get_reals(p, Q), _get_reals(p, qd)]))))
                _step(c, k * 1e-3)
                _set_reals(p, dict(zip(TAU, _get_reals(c, TAU))))
                _step(p, k * 1e-3)
            got = np.concatenate([_get_reals(p, Q), _get_reals(c, TAU)])
        finally:
            c.close()
            p.close()
        if cfg in results:
            assert np.array_equal(got, results[cfg]), cycle
        else:
            results[cfg] = got
        if cycle == 5:
            path_len = len(sys.path)
    assert len(sys.path) == path_len
    assert not np.array_equal(results[0], results[1])


def test_wrong_type_access_is_logged_not_fatal(built):
    p = _plant(built)
    try:
        vr_bool = p.vr("free_swinging[1]")
        arr = (ctypes.c_uint * 1)(vr_bool)
        st = p.fmu.fmi2SetReal(p.c, arr, 1, (ctypes.c_double * 1)(1.0))
        assert st == 0 and not p.fatal
        assert any(s == 3 and "not all Real" in m for s, _c, m in p.logs)
        out = (ctypes.c_double * 1)()
        p.fmu.fmi2GetReal(p.c, arr, 1, out)
        assert math.isnan(out[0])
        _step(p, 0.0)  # still usable
    finally:
        p.close()


def test_tunable_target_changes_between_steps(built):
    """target[i] is tunable: a new value set between steps is the passive joint's new target
    (the paper's step reference: the error output moves by exactly the change; the rate-limited
    path, the default, carries the change along its progress p(t), about 0 three steps in)."""
    c = _controller(built)
    try:
        for k in range(3):
            _step(c, k * 1e-3)
        e_before = _get_reals(c, ["e[1]", "e[2]"])
        t4 = float(_get_reals(c, ["target[4]"])[0])
        _set_reals(c, {"target[4]": t4 + 0.1})
        _step(c, 3e-3)
        e_after = _get_reals(c, ["e[1]", "e[2]"])
        assert abs(e_after[0] - e_before[0]) < 1e-6  # p(3 ms) of a 2 s cycloidal start: ~1e-9
    finally:
        c.close()
    c = _controller(built, {"reference_profile": "step"})
    try:
        for k in range(3):
            _step(c, k * 1e-3)
        e_before = _get_reals(c, ["e[1]", "e[2]"])
        t4 = float(_get_reals(c, ["target[4]"])[0])
        _set_reals(c, {"target[4]": t4 + 0.1})
        _step(c, 3e-3)
        e_after = _get_reals(c, ["e[1]", "e[2]"])
        assert e_after[0] - e_before[0] == pytest.approx(-0.1, abs=1e-12)
        assert e_after[1] == pytest.approx(e_before[1], abs=1e-12)
    finally:
        c.close()
