"""Reference results in FMI cross-check style (``<model>_in.csv``, ``<model>_ref.csv``,
``<model>_ref.opt``), computed from the plain plant and controller objects (not through the FMU)
over the default experiment; every FMU ships its own (docs/fmi.md §5).
"""

from __future__ import annotations

from pathlib import Path

from .. import __version__

__all__ = ["REFERENCE_SIGNALS", "reference_plant", "reference_controller"]


#: signals stored in each reference result (base names; every element)
REFERENCE_SIGNALS = {
    "plant": ("q", "qd", "base_quat", "base_omega", "eef_pos", "momentum_ang"),
    "controller": ("tau", "s", "e", "d_hat"),
}
_REF_T = 2.0  # s, reference horizon (= DefaultExperiment stopTime)
_REF_H = 1e-3  # s, communication step (= DefaultExperiment stepSize)
_REF_GRID = 0.01  # s, input table spacing


def _fmpy_interp(time_k: float, t, table):
    """fmpy's linear interpolation of an input table (simulation.Input.interpolate, continuous)."""
    import numpy as np

    i0 = int(np.searchsorted(t, time_k))
    if i0 == 0:
        return table[0].copy()
    if i0 == len(t):
        return table[-1].copy()
    i0 -= 1
    t0, t1 = t[i0], t[i0 + 1]
    w0 = (t1 - time_k) / (t1 - t0)
    w1 = 1 - w0
    return w0 * table[i0] + w1 * table[i0 + 1]


def _write_cross_check(ref: Path, model: str, t_in, in_cols, u_in, t_out, out_cols, y_out):
    import numpy as np
    from fmpy.util import write_csv

    def table(names, t, data):
        dt = np.dtype([("time", np.float64)] + [(n, np.float64) for n in names])
        arr = np.zeros(len(t), dtype=dt)
        arr["time"] = t
        for j, n in enumerate(names):
            arr[n] = data[:, j]
        return arr

    write_csv(ref / f"{model}_in.csv", table(in_cols, t_in, u_in))
    write_csv(ref / f"{model}_ref.csv", table(out_cols, t_out, y_out))
    (ref / f"{model}_ref.opt").write_text(
        f"StartTime, 0.0\nStopTime, {_REF_T!r}\nStepSize, {_REF_H!r}\nRelTol, 1e-06\n"
    )
    (ref / "README.txt").write_text(
        f"Reference result of {model} in the FMI cross-check format: {model}_in.csv (inputs, "
        "linearly interpolated), {model}_ref.csv (outputs at every communication point), "
        f"{model}_ref.opt (experiment). Computed by freeswing {__version__} from the plain Python "
        "objects with the FMU's default parameters (not through the FMU), replaying the inputs "
        "the way fmpy.simulate_fmu applies them. Reproduce: "
        f"fmpy simulate {model}.fmu --input-file {model}_in.csv --output-interval {_REF_H!r} "
        f"--stop-time {_REF_T!r}\n".replace("{model}", model)
    )


def _columns(variables, bases) -> list:
    """Output names of ``bases``, in the order of ``bases`` (then of the elements)."""
    return [r["name"] for b in bases for r in variables if r["base"] == b and r["causality"] == "output"]


def reference_plant(ref: Path, model: str, variables) -> None:
    import numpy as np

    from plant import FreeFloatingPlant, PlantConfig

    n = sum(1 for r in variables if r["base"] == "tau")
    t_in = np.round(np.arange(0.0, _REF_T + _REF_GRID / 2, _REF_GRID), 12)
    # the SSRMS's seven (amplitude N.m, frequency Hz), repeated for a longer arm
    amp = np.resize([40.0, 150.0, 150.0, 80.0, 20.0, 15.0, 5.0], n)
    freq = np.resize([0.5, 0.7, 0.4, 0.9, 1.1, 1.3, 1.7], n)
    u_in = amp * np.sin(2 * np.pi * freq * t_in[:, None])
    in_cols = [f"tau[{i + 1}]" for i in range(n)]
    cols = _columns(variables, REFERENCE_SIGNALS["plant"])
    plant = FreeFloatingPlant(PlantConfig())  # the FMU's default parameters
    nsteps = int(round(_REF_T / _REF_H))

    def sample():
        y = plant.outputs()
        return np.concatenate([np.asarray(y[b], dtype=float).ravel() for b in REFERENCE_SIGNALS["plant"]])

    rows, times = [sample()], [0.0]
    for k in range(nsteps):
        time_k = 0.0 + k * _REF_H if k else 0.0
        u = _fmpy_interp(time_k, t_in, u_in)
        plant.do_step(u, _REF_H)
        rows.append(sample())
        times.append(0.0 + (k + 1) * _REF_H)
    _write_cross_check(ref, model, t_in, in_cols, u_in, np.array(times), cols, np.array(rows))


def reference_controller(ref: Path, model: str, variables) -> None:
    import math

    import numpy as np

    from controller_fmu import ControllerConfig, SwingFailureController

    start = {r["name"]: r["start"] for r in variables}
    n = sum(1 for r in variables if r["base"] == "q")
    fs = tuple(bool(start[f"free_swinging[{i + 1}]"]) for i in range(n))
    target = tuple(start[f"target[{i + 1}]"] for i in range(n))
    cfg = ControllerConfig(
        mode=int(start["mode"]), task=int(start["task"]), free_swinging=fs, target=target
    )  # every other field: ControllerConfig default
    ctrl = SwingFailureController(cfg)
    q0 = np.array([start[f"q[{i + 1}]"] for i in range(n)])
    t_in = np.round(np.arange(0.0, _REF_T + _REF_GRID / 2, _REF_GRID), 12)
    w = 2 * np.pi * 0.25
    amp = np.full(n, math.radians(2.0))
    q = q0 + amp * np.sin(w * t_in[:, None])
    qd = amp * w * np.cos(w * t_in[:, None])
    ang = 0.002 * np.sin(w * t_in)
    quat = np.column_stack([np.cos(ang / 2), np.sin(ang / 2), np.zeros_like(ang), np.zeros_like(ang)])
    omega = np.column_stack([0.001 * w * np.cos(w * t_in), np.zeros_like(ang), np.zeros_like(ang)])
    vel = np.zeros((len(t_in), 3))
    u_in = np.hstack([q, qd, quat, omega, vel])
    in_cols = (
        [f"q[{i + 1}]" for i in range(n)]
        + [f"qd[{i + 1}]" for i in range(n)]
        + [f"base_quat[{i + 1}]" for i in range(4)]
        + [f"base_omega[{i + 1}]" for i in range(3)]
        + [f"base_vel[{i + 1}]" for i in range(3)]
    )
    bases = REFERENCE_SIGNALS["controller"]
    cols = [
        c for c in _columns(variables, bases) if not (c.split("[")[0] != "tau" and int(c.split("[")[1][:-1]) > ctrl.m)
    ]
    nsteps = int(round(_REF_T / _REF_H))

    def sample(u):
        return np.concatenate([np.asarray(u[b], dtype=float).ravel()[: (n if b == "tau" else ctrl.m)] for b in bases])

    rows, times = [np.zeros(len(cols))], [0.0]  # outputs before the first step: start = 0
    for k in range(nsteps):
        time_k = 0.0 + k * _REF_H if k else 0.0
        x = _fmpy_interp(time_k, t_in, u_in)
        ctrl.step(time_k, x[:n], x[n : 2 * n], x[2 * n : 2 * n + 4], x[2 * n + 4 : 2 * n + 7], x[2 * n + 7 :])
        rows.append(sample(ctrl.outputs()))
        times.append(0.0 + (k + 1) * _REF_H)
    _write_cross_check(ref, model, t_in, in_cols, u_in, np.array(times), cols, np.array(rows))
