"""Controller public API, configuration validation and the bad-input catalogue."""

import math

import numpy as np
import pytest
from paper_law import PAPER

from controller_fmu import ControllerConfig, ControllerError, SwingFailureController

Q0 = np.radians([0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0])
FS1 = (False, False, False, True, False, True, False)  # joints 4 and 6 passive
FS2 = (False, False, False, False, True, False, False)  # joint 5 passive

TGT = tuple(Q0 + np.radians(20.0) * np.array(FS1))
REST = (np.zeros(7), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))


def make(**kw):
    base = dict(PAPER, mode="TSMC", task=1, free_swinging=FS1, target=TGT)
    base.update(kw)
    return SwingFailureController(ControllerConfig(**base))


def step_rest(ctrl, t=0.0, q=Q0):
    qd, quat, w, v = REST
    return ctrl.step(t, q, qd, quat, w, v)


def test_public_names():
    import controller_fmu

    for name in ("SwingFailureController", "ControllerConfig", "ControllerError"):
        assert name in controller_fmu.__all__
    assert issubclass(ControllerError, ValueError)


@pytest.mark.parametrize("mode,code", [("TSMC", 0), ("AFTSMC", 1), ("baseline", 2)])
def test_mode_codes(mode, code):
    assert ControllerConfig(**PAPER, mode=code, free_swinging=FS1).mode == mode
    assert ControllerConfig(**PAPER, mode=mode.lower(), free_swinging=FS1).mode_code == code


def test_m_and_outputs_shapes():
    c1 = make()
    assert c1.m == 2
    c2 = make(task=2, free_swinging=FS2)
    assert c2.m == 4
    for c in (c1, c2):
        out = c.outputs()
        assert out["saturated"] == 0 and out["tau"].shape == (7,)
        tau = step_rest(c)
        out = c.outputs()
        assert tau.shape == (7,)
        for key in ("s", "sd", "d_hat", "e"):
            assert out[key].shape == (c.m,)
        assert isinstance(out["saturated"], int)
        assert math.isfinite(out["sigma_min"]) and out["sigma_min"] > 0
        # zero torque at the passive joints
        assert np.all(tau[np.array(c.config.free_swinging)] == 0.0)
        assert np.all(np.isfinite(tau))


def test_first_step_latches_and_reset():
    c = make(task=2, free_swinging=FS2, mode="AFTSMC")
    quat = np.array([math.cos(0.2), math.sin(0.2), 0.0, 0.0])
    c.step(0.5, Q0, np.zeros(7), quat, np.zeros(3), np.zeros(3))
    assert np.allclose(c.q_b0, quat)
    out = c.outputs()
    assert np.allclose(out["e"], 0.0, atol=1e-14)  # quintic starts at the measured angle, attitude at q_b0
    c.reset()
    assert not c.started
    assert np.all(c.outputs()["tau"] == 0)


def test_returned_arrays_are_copies():
    c = make()
    tau = step_rest(c)
    out = c.outputs()
    tau[:] = 1e9
    out["s"][:] = 1e9
    assert np.all(c.outputs()["tau"] != 1e9)
    assert np.all(c.outputs()["s"] != 1e9)


def test_tau_max_clip_counted():
    c = make(tau_max=100.0)
    tau = step_rest(c)
    assert np.max(np.abs(tau)) <= 100.0 + 1e-12
    assert c.outputs()["saturated"] >= 1
    big = make(tau_max=1e9)
    step_rest(big)
    assert big.outputs()["saturated"] == 0


def test_target_lengths_equivalent():
    a = make(target=TGT)
    b = make(target=(TGT[3], TGT[5]))
    assert np.array_equal(step_rest(a), step_rest(b))


def test_target_none_holds_start():
    c = make(target=None)
    step_rest(c)
    assert np.allclose(c.outputs()["e"], 0.0)


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(mode="LQG"), "mode"),
        (dict(mode=7), "mode"),
        (dict(task=3), "task"),
        (dict(task="1"), "task"),
        (dict(free_swinging=(False,) * 7), "free_swinging"),
        (dict(free_swinging=None), "free_swinging"),
        (dict(eta=0.0), "eta"),
        (dict(eta=-1.5), "eta"),
        (dict(eta=(1.5, -0.1)), "eta"),
        (dict(k=0.0), "k"),
        (dict(alpha=-0.1), "alpha"),
        (dict(b=0.0), "b"),
        (dict(gamma=0.0), "gamma"),
        (dict(control_step=0.0), "control_step"),
        (dict(control_step=float("nan")), "control_step"),
        (dict(P=5, Q=3), "P"),
        (dict(P=5, Q=5), "P"),
        (dict(P=2, Q=5), "P"),
        (dict(P=3, Q=6), "Q"),
        (dict(P=1.5, Q=5), "P"),
        (dict(target=(0.0, float("nan"))), "target"),
        (dict(target=(0.0, float("inf"), 0, 0, 0, 0, 0)), "target"),
        (dict(K_n=-1.0), "K_n"),
        (dict(theta_init="random"), "theta_init"),
        (dict(tau_max=0.0), "tau_max"),
        (dict(e_min=0.0), "e_min"),
        (dict(move_time=0.0), "move_time"),
    ],
)
def test_bad_config(kw, field):
    with pytest.raises(ControllerError) as exc:
        make(**kw)
    msg = str(exc.value)
    assert field in msg and "\n" not in msg


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(free_swinging=(True, False)), "free_swinging"),  # model has 7 joints
        (dict(free_swinging=(False,) * 8 + (True,)), "free_swinging"),
        (dict(free_swinging=(True, True, True, True, False, False, False)), "free_swinging"),  # task1: 4 > 3
        (dict(task=2, free_swinging=(True, True, False, True, False, False, False)), "free_swinging"),  # 6 > 4
        (dict(eta=(1.0, 2.0, 3.0)), "eta"),
        (dict(target=(0.1, 0.2, 0.3)), "target"),
        (dict(tau_max=(1.0, 2.0)), "tau_max"),
        (dict(model_file="/nonexistent/arm.xml"), "model_file"),
    ],
)
def test_bad_config_against_model(kw, field):
    with pytest.raises(ControllerError) as exc:
        make(**kw)
    assert field in str(exc.value) and "\n" not in str(exc.value)


def test_task2_eta_pair_expands():
    c = make(task=2, free_swinging=FS2, eta=(1.0, 0.05))
    assert np.allclose(c.eta, [1.0, 0.05, 0.05, 0.05])


@pytest.mark.parametrize("name,idx", [("q", 0), ("qd", 1), ("base_quat", 2), ("base_omega", 3), ("base_vel", 4)])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_measurement(name, idx, bad):
    c = make(mode="AFTSMC")
    args = [Q0.copy(), np.zeros(7), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)]
    args[idx] = args[idx].copy()
    args[idx][0] = bad
    with pytest.raises(ControllerError, match=f"measurement {name} has a non-finite value"):
        c.step(0.0, *args)


def test_wrong_measurement_size():
    c = make()
    with pytest.raises(ControllerError, match="measurement q"):
        c.step(0.0, Q0[:3], np.zeros(7), [1, 0, 0, 0], np.zeros(3), np.zeros(3))


def test_nominal_model_is_plant_copy():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    assert (root / "controller_fmu/models/ssrms7.xml").read_bytes() == (root / "plant/models/ssrms7.xml").read_bytes()


def test_controller_never_imports_plant():
    import subprocess
    import sys

    code = (
        "import sys, controller_fmu, controller_fmu.baseline, controller_fmu.coupling; "
        "sys.exit(1 if any(m == 'plant' or m.startswith('plant.') for m in sys.modules) else 0)"
    )
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    assert subprocess.run([sys.executable, "-c", code], cwd=root).returncode == 0


def test_step_without_advance_does_not_change_internal_state():
    a = make(mode="AFTSMC")
    b = make(mode="AFTSMC")
    rng = np.random.default_rng(5)
    states = [(Q0 + rng.normal(0, 0.01, 7), rng.normal(0, 0.01, 7)) for _ in range(20)]
    zero = np.zeros(3)
    for i, (q, qd) in enumerate(states):
        ta = a.step(i * 1e-3, q, qd, [1, 0, 0, 0], zero, zero)
        if i == 7:  # extra non-advancing evaluations on b only
            for _ in range(3):
                b.step(i * 1e-3, q + 0.01, qd, [1, 0, 0, 0], zero, zero, advance=False)
        tb = b.step(i * 1e-3, q, qd, [1, 0, 0, 0], zero, zero)
        assert np.array_equal(ta, tb)
    assert np.array_equal(a.fuzzy.theta, b.fuzzy.theta)
    # a non-advancing call does report its own outputs
    out_before = b.outputs()["e"].copy()
    b.step(0.05, Q0 + 0.02, np.zeros(7), [1, 0, 0, 0], zero, zero, advance=False)
    assert not np.allclose(b.outputs()["e"], out_before)


def test_bad_time_and_shape_messages():
    c = make()
    with pytest.raises(ControllerError, match="measurement t"):
        c.step("soon", Q0, np.zeros(7), [1, 0, 0, 0], np.zeros(3), np.zeros(3))
    with pytest.raises(ControllerError, match="measurement t"):
        c.step(float("nan"), Q0, np.zeros(7), [1, 0, 0, 0], np.zeros(3), np.zeros(3))
    with pytest.raises(ControllerError, match="measurement base_quat"):
        c.step(0.0, Q0, np.zeros(7), [0, 0, 0, 0], np.zeros(3), np.zeros(3))
    with pytest.raises(ControllerError, match="measurement qd"):
        c.step(0.0, Q0, np.zeros((7, 1)), [1, 0, 0, 0], np.zeros(3), np.zeros(3))


def test_quaternion_scale_does_not_matter():
    a = make(task=2, free_swinging=FS2)
    b = make(task=2, free_swinging=FS2)
    quat = np.array([0.9, 0.1, -0.3, 0.2])
    zero = np.zeros(3)
    for i in range(3):
        qd = np.full(7, 0.01 * i)
        ta = a.step(i * 1e-3, Q0, qd, quat / np.linalg.norm(quat), [0.01, 0, 0], zero)
        tb = b.step(i * 1e-3, Q0, qd, 3.0 * quat, [0.01, 0, 0], zero)
        # not bit-identical: a 1e-16 attitude error moves sig(e)^(3/5) by ~1e-10 (the terminal
        # manifold's infinite slope at e = 0), ~1e-6 N.m through the 800 kg.m^2 base
        assert np.allclose(ta, tb, rtol=1e-7, atol=1e-4)


def test_observer_outputs_and_layout():
    """The observer's outputs: shapes, zero before the first step and with the gain 0, and their
    place at the end of the observer output map (the default map is unchanged)."""
    off, on = make(observer_gain=0.0), make(observer_gain=50.0)
    assert on.config.observer_gain == 50.0 and on.config.as_dict()["observer_gain"] == 50.0
    assert off.config.observer_gain == 0.0
    # the default is the flight configuration's gain (its bandwidth rule: 10 Hz corner)
    from controller_fmu.observer import FLIGHT_GAIN

    assert make().config.observer_gain == FLIGHT_GAIN == pytest.approx(2 * np.pi * 10.0)
    for c in (off, on):
        o = c.outputs()
        assert o["tau_dist_hat"].shape == (7,) and o["base_wrench_hat"].shape == (6,)
        assert not o["tau_dist_hat"].any() and not o["base_wrench_hat"].any()
    assert np.array_equal(off.output_map(4), on.output_map(4)) and off.output_map(4).size == 7 + 20 + 3
    qd = np.r_[0.0, 0.02, np.zeros(5)]
    for k in range(3):
        for c in (off, on):
            c.step(k * 1e-3, Q0, qd * k, *REST[1:])
    o_off, o_on = off.outputs(), on.outputs()
    assert not o_off["tau_dist_hat"].any() and abs(o_on["tau_dist_hat"][1]) > 1e-3
    dst = np.empty(7 + 20 + 3 + 13)
    on.outputs_into(dst, 4, observer=True)
    assert np.array_equal(dst[-13:], np.concatenate([o_on["tau_dist_hat"], o_on["base_wrench_hat"]]))
    assert dst[:30].tolist() == on.outputs_list(4)


@pytest.mark.parametrize("slots,observer", [(None, False), (4, False), (None, True), (4, True)])
def test_output_slices_locate_every_signal_of_the_output_map(slots, observer):
    c = make(observer_gain=50.0)
    qd = np.r_[0.0, 0.02, np.zeros(5)]
    for k in range(3):
        c.step(k * 1e-3, Q0, qd * k, *REST[1:])
    sl = c.output_slices(slots, observer)
    dst = np.empty(sl.pop("size"))
    assert dst.size == c.output_map(slots, observer).size
    c.outputs_into(dst, slots, observer)
    o = c.outputs()
    assert (set(sl) == set(o)) if observer else (set(sl) == set(o) - {"tau_dist_hat", "base_wrench_hat"})
    for name, s in sl.items():
        want = np.atleast_1d(np.asarray(o[name], dtype=float))
        assert np.array_equal(dst[s][: want.size], want), name
        assert not dst[s][want.size :].any(), name  # unused slots read 0
