"""µs per controller step (TSMC, AFTSMC, baseline; tasks 1 and 2) and the 20 s closed loop.

Run from the repository root: ``python benchmarks/controller_step.py [n_steps]``.

Prints
* the cost of one ``SwingFailureController.step`` (best of 3 repetitions of n_steps calls, along a
  recorded closed-loop trajectory so the inputs change every call) and of ``outputs()``;
* the same for AFTSMC task 1 with the momentum disturbance observer off (``observer_gain = 0``) and
  on (60 1/s), through ``step`` and through the one-call ``step_into`` (the loops' path);
* the per-call cost of a compiled step called from Python with its arrays one by one
  (``controller_fmu.kernel.full_step_into``, the adapters' path) and with them in one namedtuple
  (``arrays_step_into`` on a ``ControllerArrays``, the compiled loops' call), as a median of 5;
* the wall time of a 20 s in-process closed loop at 1 ms (plant.outputs, controller.step,
  controller.outputs, plant.do_step: what ``verification.cosim.inprocess.run_inprocess`` does, without the
  trace bookkeeping) against the plant-only loop (plant.outputs + do_step with a fixed torque),
  as the ratio closed/plant-only and the real-time factor 20 s / wall.

* the state estimate and the observer on against off (AFTSMC task 1): "on" is :data:`CHAIN_ON`
  (the flight defaults: the angle fusion, the observer at K_O on the momentum's base twist, its
  rate-limited applied estimate), "off" is :data:`CHAIN_OFF` (no observer, the measured angles);
  the rest of the flight configuration (the path, the joint-rate servo) runs in both. µs per
  ``step_into`` call (the FMU's and the loops' path) and per ``step``, the median of interleaved
  repetitions, and the ratio on / off. ``--chain`` prints only this.

The closed loop uses ``plant.FreeFloatingPlant`` (a benchmark script may import both packages);
if the plant package is not importable it falls back to a bare MuJoCo RK4 loop on the same MJCF.
"""

import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import mujoco
import numpy as np

from controller_fmu import ControllerConfig, SwingFailureController
from controller_fmu.nominal import DEFAULT_MODEL

Q0 = np.radians([0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0])
FS = {1: (False, False, False, True, False, True, False), 2: (False, False, False, False, True, False, False)}
H = 1e-3


#: the state estimate and the observer on: the flight configuration's defaults (the angle fusion,
#: the observer at K_O on the momentum's base twist, its applied estimate rate-limited with the
#: start-up ramp; controller_fmu/flight.py)
CHAIN_ON: dict = {}
#: both off: no observer, the measured angles and base twist, no applied-estimate slew limits
CHAIN_OFF = dict(
    observer_gain=0.0,
    angle_estimate="measured",
    observer_base_twist="measured",
    observer_rate_limit=0.0,
    observer_startup_rate_limit=0.0,
)


def make_ctrl(mode, task, observer_gain=0.0, **extra):
    fs = FS[task]
    target = Q0 + math.radians(20.0) * np.array(fs)
    kw = dict(mode=mode, task=task, free_swinging=fs, target=tuple(target), control_step=H, observer_gain=observer_gain)
    kw.update(extra)
    return SwingFailureController(ControllerConfig(**kw))


def time_chain(states, reps=7):
    """Median µs per call of ``step_into`` and of ``step``, chain on (:data:`CHAIN_ON`, the default
    observer gain) and off (:data:`CHAIN_OFF`), AFTSMC task 1; the four timings interleaved in each
    of ``reps`` repetitions along the same recorded trajectory."""
    from controller_fmu.observer import FLIGHT_GAIN

    blocks = [np.concatenate(meas) for meas in states]
    configs = {"on": dict(CHAIN_ON, observer_gain=FLIGHT_GAIN), "off": CHAIN_OFF}  # K_O: the FMU default
    out = {(c, path): [] for c in configs for path in ("step_into", "step")}
    for _ in range(reps):
        for c, extra in configs.items():
            ctrl = make_ctrl("AFTSMC", 1, **extra)
            gather = ctrl.gather_map(np.arange(blocks[0].size))
            omap = ctrl.output_map()
            dst = np.empty(omap.size)
            t0 = time.perf_counter()
            for k, blk in enumerate(blocks):
                ctrl.step_into(k * H, blk, gather, dst, omap)
            out[(c, "step_into")].append(time.perf_counter() - t0)
            ctrl = make_ctrl("AFTSMC", 1, **extra)
            t0 = time.perf_counter()
            for k, meas in enumerate(states):
                ctrl.step(k * H, *meas)
            out[(c, "step")].append(time.perf_counter() - t0)
    return {key: float(np.median(v)) / len(states) * 1e6 for key, v in out.items()}


def print_chain(states, reps=7):
    from controller_fmu.observer import FLIGHT_GAIN

    us = time_chain(states, reps)
    print(f"\nestimate chain + observer on vs off (AFTSMC task 1, median of {reps} interleaved x {len(states)} calls)")
    print(f"  on  = the flight defaults (K_O = {FLIGHT_GAIN:.4g} 1/s);  off = {CHAIN_OFF}")
    for path in ("step_into", "step"):
        on, off = us[("on", path)], us[("off", path)]
        print(f"  {path:9s}: on {on:7.2f} us   off {off:7.2f} us   ratio on/off {on / off:5.2f}   (+{on - off:.2f} us)")


def record_states(task, n):
    """n measurement tuples along a closed loop (TSMC, nominal truth, small disturbance)."""
    ctrl = make_ctrl("TSMC", task)
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0
    d.qpos[7:] = Q0
    act = ~np.array(FS[task])
    states = []
    for k in range(n):
        meas = (d.qpos[7:].copy(), d.qvel[6:].copy(), d.qpos[3:7].copy(), d.qvel[3:6].copy(), d.qvel[:3].copy())
        states.append(meas)
        tau = ctrl.step(k * H, *meas)
        d.qfrc_applied[6:] = np.where(act, tau + 5.0 * math.sin(2 * math.pi * 0.2 * k * H), 0.0)
        mujoco.mj_step(m, d)
    return states


def time_steps(mode, task, states, reps=3, observer_gain=0.0):
    """Best wall time and best CPU time (process_time: robust when other jobs share the cores)."""
    best = best_cpu = math.inf
    for _ in range(reps):
        ctrl = make_ctrl(mode, task, observer_gain)
        t0, c0 = time.perf_counter(), time.process_time()
        for k, meas in enumerate(states):
            ctrl.step(k * H, *meas)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    t0 = time.perf_counter()
    for _ in states:
        ctrl.outputs()
    outs = (time.perf_counter() - t0) / len(states) * 1e6
    return best / len(states) * 1e6, best_cpu / len(states) * 1e6, outs


def time_step_into(mode, task, states, reps=3, observer_gain=0.0):
    """Best CPU time per ``step_into`` call (measurements gathered from a block, outputs scattered
    through the loop's output map), us."""
    blocks = [np.concatenate(meas) for meas in states]
    best = math.inf
    for _ in range(reps):
        ctrl = make_ctrl(mode, task, observer_gain)
        gather = ctrl.gather_map(np.arange(blocks[0].size))
        omap = ctrl.output_map()
        dst = np.empty(omap.size)
        c0 = time.process_time()
        for k, blk in enumerate(blocks):
            ctrl.step_into(k * H, blk, gather, dst, omap)
        best = min(best, time.process_time() - c0)
    return best / len(blocks) * 1e6


def time_dispatch(states, reps=5):
    """Median wall time per call, us, of one AFTSMC task-1 step from Python: ``full_step_into`` with the
    arrays one by one, ``arrays_step_into`` with them in a ``ControllerArrays`` namedtuple (same step)."""
    from controller_fmu import kernel as K

    blocks = [np.concatenate(meas) for meas in states]
    ctrl = make_ctrl("AFTSMC", 1)
    if not ctrl.compiled:
        return None
    gather = ctrl.gather_map(np.arange(blocks[0].size))
    omap = ctrl.output_map()
    dst = np.empty(omap.size)
    ctrl.step_into(0.0, blocks[0], gather, dst, omap)  # latches the references
    c = ctrl.compiled_pack()
    fa, m, d, qpos, qvel, Mc, meas, int_params, float_params, channel_params, state, theta, xi, o, A, b = c
    step, packed = K.full_step_into, K.arrays_step_into
    packed(c, H, blocks[0], gather, dst, omap)  # compile / load both first
    out = {"positional": [], "namedtuple": []}
    for _ in range(reps):
        t0 = time.perf_counter()
        for k, blk in enumerate(blocks):
            step(
                fa,
                m,
                d,
                k * H,
                False,
                False,
                False,
                blk,
                gather,
                qpos,
                qvel,
                Mc,
                meas,
                int_params,
                float_params,
                channel_params,
                state,
                theta,
                xi,
                o,
                A,
                b,
                dst,
                omap,
            )
        out["positional"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for k, blk in enumerate(blocks):
            packed(c, k * H, blk, gather, dst, omap)
        out["namedtuple"].append(time.perf_counter() - t0)
    return {key: float(np.median(v)) / len(blocks) * 1e6 for key, v in out.items()}


def closed_loop_plant(mode, task, duration=20.0, observer_gain=0.0):
    from plant import FreeFloatingPlant, PlantConfig

    fs = FS[task]
    cfg = PlantConfig(
        free_swinging=fs,
        link_mass_scale=(1.0,) + (1.2,) * 7,
        link_inertia_scale=(1.0,) + (1.2,) * 7,
        dist_amplitude=(20.0, 20.0, 20.0, 0.0, 0.0, 0.0, 0.0),
        dist_frequency=(0.2,) * 7,
        q0=tuple(Q0),
        step_size=H,
    )
    n = int(round(duration / H))
    plant = FreeFloatingPlant(cfg)
    tau0 = np.zeros(7)
    t0 = time.perf_counter()
    for _ in range(n):
        plant.outputs()
        plant.do_step(tau0, H)
    plant_only = time.perf_counter() - t0
    plant = FreeFloatingPlant(cfg)
    ctrl = make_ctrl(mode, task, observer_gain)
    t0 = time.perf_counter()
    for k in range(n):
        y = plant.outputs()
        tau = ctrl.step(k * H, y["q"], y["qd"], y["base_quat"], y["base_omega"], y["base_vel"])
        ctrl.outputs()
        plant.do_step(tau, H)
    closed = time.perf_counter() - t0
    err = float(np.degrees(np.abs(ctrl.outputs()["e"]).max()))
    return plant_only, closed, err


def closed_loop_mujoco(mode, task, duration=20.0):
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    m.body_mass[2:] *= 1.2
    m.body_inertia[2:] *= 1.2
    act = ~np.array(FS[task])
    n = int(round(duration / H))

    def loop(ctrl):
        d = mujoco.MjData(m)
        d.qpos[3] = 1.0
        d.qpos[7:] = Q0
        tau = np.zeros(7)
        t0 = time.perf_counter()
        for k in range(n):
            if ctrl is not None:
                tau = ctrl.step(k * H, d.qpos[7:], d.qvel[6:], d.qpos[3:7], d.qvel[3:6], d.qvel[:3])
                ctrl.outputs()
            d.qfrc_applied[6:] = np.where(act, tau, 0.0)
            mujoco.mj_step(m, d)
        return time.perf_counter() - t0, ctrl

    plant_only, _ = loop(None)
    closed, ctrl = loop(make_ctrl(mode, task))
    return plant_only, closed, float(np.degrees(np.abs(ctrl.outputs()["e"]).max()))


def main(n=5000, chain_only=False):
    load = Path("/proc/loadavg").read_text().split()[0] if Path("/proc/loadavg").exists() else "?"
    if chain_only:
        print(f"load average (1 min) at start: {load}")
        print_chain(record_states(1, n))
        return
    print(f"load average (1 min) at start: {load}  (wall times inflate when other jobs share the cores)")
    print(f"controller step, best of 3 x {n} calls along a recorded trajectory (1 ms control step)")
    for task in (1, 2):
        states = record_states(task, n)
        for mode in ("TSMC", "AFTSMC", "baseline"):
            us, cpu, outs = time_steps(mode, task, states)
            print(
                f"  task {task} {mode:8s}: step {us:6.1f} us wall, {cpu:6.1f} us CPU   outputs() {outs:5.2f} us   "
                f"(1 ms budget used: {us / 10:4.1f} %)"
            )
    print("\nmomentum observer, AFTSMC task 1 (best of 3, CPU time per control step)")
    states = record_states(1, n)
    for ko in (0.0, 60.0):
        _, cpu, _ = time_steps("AFTSMC", 1, states, observer_gain=ko)
        cpu_into = time_step_into("AFTSMC", 1, states, observer_gain=ko)
        print(
            f"  observer_gain {ko:4.0f} 1/s ({'on' if ko else 'off'}): step {cpu:6.2f} us, step_into {cpu_into:6.2f} us"
        )
    print_chain(states)
    disp = time_dispatch(states)
    if disp is not None:
        print(
            "\none compiled controller step called from Python (AFTSMC task 1, median of 5 wall):\n"
            f"  arrays one by one (full_step_into)   {disp['positional']:6.2f} us per call\n"
            f"  one namedtuple (arrays_step_into)   {disp['namedtuple']:6.2f} us per call   "
            f"(+{disp['namedtuple'] - disp['positional']:.2f} us dispatch)"
        )
    try:
        import plant  # noqa: F401

        runner, label = closed_loop_plant, "plant.FreeFloatingPlant"
    except ImportError:
        runner, label = closed_loop_mujoco, "bare MuJoCo RK4 loop (plant not importable)"
    print(f"\n20 s closed loop at 1 ms, in process, truth = {label}")
    for task, mode, ko in ((1, "TSMC", 0.0), (1, "AFTSMC", 0.0), (1, "AFTSMC", 60.0), (2, "AFTSMC", 0.0)):
        if runner is closed_loop_plant:
            plant_only, closed, err = runner(mode, task, observer_gain=ko)
        elif ko:
            continue
        else:
            plant_only, closed, err = runner(mode, task)
        tag = f"{mode} K_O={ko:g}" if ko else mode
        print(
            f"  task {task} {tag:14s}: plant-only {plant_only:5.2f} s ({20 / plant_only:5.1f}x real time)   "
            f"closed loop {closed:5.2f} s ({20 / closed:5.1f}x real time)   ratio closed/plant-only "
            f"{closed / plant_only:4.2f}   final max|e| {err:.3f} deg"
        )


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--chain"]
    main(int(args[0]) if args else 5000, chain_only="--chain" in sys.argv[1:])
