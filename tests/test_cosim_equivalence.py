"""The co-simulation master against the in-process loop, and its status handling.

Same step ordering (Gauss-Seidel, controller first): the FMU run and run_inprocess must agree to
1e-9 on every trace (in rad for angles; in practice they are bit-identical: the FMUs run the same
objects on the same float64 values).
"""

import math

import numpy as np
import pytest
from fmu_fixtures import built, short_scenario

from controller_fmu.flight import PAPER_LAW
from verification.cosim.inprocess import run_inprocess
from verification.cosim.master import CosimInitError, run_cosim
from verification.errors import FreeswingInputError

pytestmark = pytest.mark.req("FMU-CMP-001")

TOL = 1e-9


def _fmus(built):
    return (built.plant, built.controller)


@pytest.mark.parametrize(
    "scenario",
    [
        short_scenario(1.5),
        short_scenario(
            1.0,
            task=2,
            controller="TSMC",
            failed_joints=(5,),
            target=(math.radians(50.0),),
            params={"eta": [1.0, 1.0]},
            name="short-task2",
        ),
        short_scenario(0.5, controller="baseline", name="short-baseline"),
        short_scenario(0.5, comm_step=2e-3, plant_step=1e-3, name="short-2ms", failure_time=0.2, passive_damping=2.0),
    ],
    ids=["task1-AFTSMC", "task2-TSMC", "baseline", "2ms-delayed-failure"],
)
def test_cosim_equals_inprocess(built, scenario):
    co = run_cosim(scenario, fmus=_fmus(built))
    ref = run_inprocess(scenario)
    assert co.meta["status"] == "ok" and ref.meta["status"] == "ok"
    assert len(co.t) == len(ref.t) == scenario.n_steps + 1
    assert np.array_equal(co.t, ref.t)
    assert set(co.signals) == set(ref.signals)
    for name in ref.signals:
        assert co[name].shape == ref[name].shape, name
        assert float(np.max(np.abs(co[name] - ref[name]))) <= TOL, name
    # the run is not trivial: the passive joints move and torque is commanded
    assert np.ptp(co["q"][:, scenario.passive_index]) > 1e-6
    assert np.max(np.abs(co["tau"])) > 1.0


def test_jacobi_scheme_delays_the_torque_by_one_step(built):
    # the paper's step reference: the first command is not 0 (the rate-limited path starts at rest)
    sc = short_scenario(0.3, params={"eta": 0.3, **PAPER_LAW})
    gs = run_cosim(sc, fmus=_fmus(built))
    ja = run_cosim(sc, fmus=_fmus(built), scheme="jacobi")
    # Jacobi: the plant's first step has zero command (only the disturbance, 0 at t = 0)
    assert np.array_equal(ja["tau_applied"][1], np.zeros(7))
    assert not np.array_equal(gs["tau_applied"][1], np.zeros(7))
    # the torque applied over [t_k, t_k+1] is the command of t_(k-1) (Jacobi) or t_k
    # (Gauss-Seidel), plus the same disturbance at t_k
    active = [0, 1, 2, 4, 5, 6]
    for k in (1, 50, 200):
        dist_ja = ja["tau_applied"][k + 1][active] - ja["tau"][k - 1][active]
        dist_gs = gs["tau_applied"][k + 1][active] - gs["tau"][k][active]
        assert np.allclose(dist_ja, dist_gs, rtol=0, atol=1e-9), k
        assert np.max(np.abs(dist_gs)) > 0.0 or k == 1
    assert np.max(np.abs(ja["q"] - gs["q"])) > 0.0


def test_unknown_scheme_and_missing_fmus(built, tmp_path):
    with pytest.raises(FreeswingInputError):
        run_cosim(short_scenario(0.01), fmus=_fmus(built), scheme="leapfrog")
    with pytest.raises(FreeswingInputError, match="not found"):
        run_cosim(short_scenario(0.01), fmu_dir=tmp_path)


def test_rejected_parameters_stop_with_the_fmu_reason(built):
    sc = short_scenario(0.1, passive_damping=-1.0)  # negative friction: the plant FMU's min
    with pytest.raises(CosimInitError, match="passive_damping"):
        run_cosim(sc, fmus=_fmus(built))
    with pytest.raises(FreeswingInputError, match="params"):
        run_cosim(short_scenario(0.1, params={"no_such_gain": 1.0}), fmus=_fmus(built))


def test_discard_during_stepping_ends_the_trace_with_the_reason(built):
    """A diverging plant (a huge step on a stiff setting) is discarded: the run stops there, the
    trace keeps the good samples and names the FMU, the call, the time and the logged reason."""
    sc = short_scenario(1.0, name="diverge", params={"eta": 0.3, "tau_max": 1e300, "k": 1e12, **PAPER_LAW})
    tr = run_cosim(sc, fmus=_fmus(built))
    assert tr.meta["status"] != "ok"
    assert tr.meta["status"].startswith("discard:")
    assert "fmi2DoStep" in tr.meta["status"]
    assert len(tr.t) < sc.n_steps + 1
    assert tr.finite()


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_compiled_master_equals_the_profiled_python_master(built, scheme):
    """verification.cosim.fmi_stepper runs the same calls on the same buffers as the Python loop."""
    sc = short_scenario(0.6)
    fast = run_cosim(sc, fmus=_fmus(built), scheme=scheme)
    prof = {}
    slow = run_cosim(sc, fmus=_fmus(built), scheme=scheme, profile=prof)
    assert prof["steps"] == sc.n_steps + 1
    assert fast.meta["status"] == slow.meta["status"] == "ok"
    assert np.array_equal(fast.t, slow.t)
    assert max(fast.max_abs_diff(slow).values()) == 0.0


def test_compiled_master_stops_like_the_python_master_on_discard(built):
    sc = short_scenario(1.0, name="diverge", params={"eta": 0.3, "tau_max": 1e300, "k": 1e12, **PAPER_LAW})
    fast = run_cosim(sc, fmus=_fmus(built))
    slow = run_cosim(sc, fmus=_fmus(built), profile={})
    assert fast.meta["status"] == slow.meta["status"] and len(fast.t) == len(slow.t)


def test_compiled_master_records_a_warning_and_resumes(built, monkeypatch):
    """An FMU call returning fmi2Warning (here the controller's doStep at t = 5 ms, through a
    wrapper) is recorded and the run goes on from the next call: the trace is unchanged."""
    import ctypes

    from verification.cosim import fmi_stepper as stepper

    real_function = stepper.fmi_c_function
    hits = []

    def function(fmu, name):
        fn = real_function(fmu, name)
        if name != "fmi2DoStep" or "Controller" not in fmu.modelIdentifier:
            return fn

        def warn_once(c, t, h, flag):
            st = fn(c, t, h, flag)
            if abs(t - 0.005) < 1e-12 and st == 0:
                hits.append(t)
                return 1
            return st

        function.keep.append(stepper.STEP(warn_once))
        return function.keep[-1]

    function.keep = []
    monkeypatch.setattr(stepper, "fmi_c_function", function)
    sc = short_scenario(0.05)
    tr = run_cosim(sc, fmus=_fmus(built))
    monkeypatch.undo()
    ref = run_cosim(sc, fmus=_fmus(built))
    assert hits == [0.005] and tr.meta["status"] == "ok"
    assert max(tr.max_abs_diff(ref).values()) == 0.0
    assert any("fmi2DoStep returned fmi2Warning" in w for w in tr.meta["fmu_warnings"])
    assert ctypes.sizeof(ctypes.c_size_t) == ctypes.sizeof(ctypes.c_void_p)
