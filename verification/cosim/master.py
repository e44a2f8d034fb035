"""The co-simulation master: plant FMU + controller FMU on fmpy's ``FMU2Slave``.

``run_cosim(scenario)`` instantiates both FMUs, applies the scenario's parameters
(:mod:`verification.fmu.params`), and steps them at the fixed communication step
``scenario.comm_step`` over ``scenario.n_steps`` steps:

* Gauss-Seidel (default, the design): at each communication point t_k the controller gets the
  plant outputs at t_k and steps first; the plant then integrates [t_k, t_k+1] with that torque.
  This is the ordering of the in-process loop (:func:`verification.cosim.inprocess.run_inprocess`), and the
  traces agree to round-off.
* Jacobi (``scheme="jacobi"``, what libcosim's fixed-step algorithm does): both step from the
  values exchanged at t_k, so the plant integrates [t_k, t_k+1] with the torque computed at
  t_(k-1) (one communication step of delay; zero torque over the first step).

Every FMI status is checked. Warnings are kept in ``trace.meta["fmu_warnings"]``; Discard,
Error or Fatal stop the run: during initialisation a :class:`CosimInitError` (a bad-input
error, CLI exit 2) carries the FMU's logged reason; during stepping the trace ends at the last
complete sample and ``meta["status"]`` names the FMU, the call, the time and the FMU's log
message. Log messages are captured with a logger callback (logging is always on: pythonfmu 0.7.0
forwards nothing otherwise).

Stepping runs in a compiled loop (:mod:`verification.cosim.fmi_stepper`, numba) that calls the FMUs'
C functions on buffers that are rows of the trace arrays (:data:`FmiRows`); with ``profile=`` the
Python loop of :mod:`verification.cosim.fmi_profiled` makes the same calls and times them per call
class (the benchmarks' breakdown; the traces are identical). Both take the value references as
:data:`FmiPorts`.

Trace layout (verification/trace.py): sample k holds the plant outputs at t_k and the
controller outputs computed from them at t_k; ``n_steps + 1`` samples, like the in-process loop
(the controller also samples t_N; that torque is not applied).

``freeswing simulate SCENARIO.toml [--out DIR] [--fmu-dir DIR]``
(:func:`verification.cosim.simulate.cli_main`) runs this master and writes ``trace.csv``,
``summary.json`` and PNG plots.
"""

from __future__ import annotations

import ctypes
import time
from collections import namedtuple

import numpy as np

from ..errors import FreeswingInputError
from ..fmu.params import controller_parameters, plant_parameters
from ..scenario import Scenario
from ..trace import EXCHANGED_CONTROLLER_SIGNALS, PLANT_SIGNALS, TRUTH_OF, Trace, run_meta, signals_from_rows
from .fmi import (
    CosimError,
    CosimInitError,
    FmiStatusError,
    FmuInstance,
    _on_status,
    _Port,
    _raw_function,
    _stop_reason,
    resolve_fmus,
    truth_is_measured,
)
from .fmi_profiled import run_profiled

__all__ = [
    "run_cosim",
    "CosimError",
    "CosimInitError",
    "FmuInstance",
    "resolve_fmus",
    "SCHEMES",
    "MEASUREMENTS",
    "FmiPorts",
    "FmiRows",
]

SCHEMES = ("gauss-seidel", "jacobi")
#: plant outputs the controller measures (connected to the controller inputs of the same names)
MEASUREMENTS = ("q", "qd", "base_quat", "base_omega", "base_vel")

#: The value references the stepping loops exchange: ctypes ``c_uint`` arrays ``plant_outputs`` (every
#: plant output, in a plant row's order), ``controller_outputs`` (in a controller row's order, tau
#: first), ``saturated`` (1) and ``plant_tau`` (the plant's torque inputs); ``controller_inputs`` the
#: controller's input port (value references, buffer and its numpy view); ``meas_idx`` int64, the
#: columns of a plant row that are the controller's inputs, in its order.
#: ``plant_failed`` / ``controller_failed``: the plant's ``failed`` and the controller's ``free_swinging``
#: (fmi2Boolean; empty when an FMU lacks them).
FmiPorts = namedtuple(
    "FmiPorts",
    "plant_outputs controller_inputs controller_outputs saturated plant_tau meas_idx plant_failed controller_failed",
)
#: The trace rows the FMI calls read and write in place: ``plant`` (n_steps + 1, plant outputs),
#: ``controller`` (n_steps + 1, controller outputs, tau first), ``saturated`` int32 (n_steps + 1,);
#: ``tau0`` the controller's outputs before its first step (the Jacobi scheme's first torque);
#: ``flags`` int32 (n_steps + 1, n_f), the plant's ``failed`` (fmi2Boolean) read at each step.
FmiRows = namedtuple("FmiRows", "plant controller saturated tau0 flags")


# ----------------------------------------------------------------------------- the master
def run_cosim(
    scenario: Scenario,
    fmu_dir=None,
    *,
    scheme: str = "gauss-seidel",
    fmus: tuple | None = None,
    progress=None,
    profile: dict | None = None,
) -> Trace:
    """Co-simulate ``scenario`` with the plant and controller FMUs.

    Parameters
    ----------
    scenario : Scenario
        The run (duration, communication step, every parameter).
    fmu_dir : path, optional
        Directory holding ``FreeFloatingManipulator.fmu`` and ``SwingFailureController.fmu``;
        None builds them or takes them from the content-hash cache.
    scheme : {"gauss-seidel", "jacobi"}
        Step ordering (see the module docstring).
    fmus : (plant path, controller path), optional
        Explicit FMU files (overrides ``fmu_dir``).
    progress : callable(k, n_steps), optional
        Called about 100 times during the run.
    profile : dict, optional
        Filled with cumulative seconds per call kind (``get``, ``set``, ``plant_step``,
        ``controller_step``) and ``steps``.

    Returns
    -------
    Trace
        On the fixed grid t_k = k * comm_step; ``meta["status"]`` is ``"ok"`` or why the run
        stopped early (then the trace ends at the last complete sample).

    Raises
    ------
    CosimInitError
        An FMU rejected its parameters (message: the FMU's logged reason).
    FreeswingInputError
        Missing FMUs or a scenario field that does not fit them.
    """
    if scheme not in SCHEMES:
        raise FreeswingInputError(f"scheme {scheme!r}; allowed: {', '.join(SCHEMES)}")
    plant_path, ctrl_path = fmus if fmus is not None else resolve_fmus(fmu_dir)
    wall0 = time.perf_counter()
    P = FmuInstance(plant_path, "plant")
    try:
        C = FmuInstance(ctrl_path, "controller")
    except BaseException:
        P.close()
        raise
    try:
        p_params = plant_parameters(scenario, P.md)
        P.initialize(p_params)
        C.initialize(controller_parameters(scenario, C.md))
        trace = _loop(scenario, P, C, scheme, progress, profile, truth_is_measured(p_params, P.md))
    finally:
        C.close()
        P.close()
    trace.meta.update(
        {
            "wall_s": time.perf_counter() - wall0,
            "fmu_sha256": {"plant": P.sha256, "controller": C.sha256},
            "fmu_warnings": [f"plant: {m}" for m in P.warnings()] + [f"controller: {m}" for m in C.warnings()],
        }
    )
    return trace


def _flags_can_change(sc: Scenario) -> bool:
    """True when the plant's ``failed`` flags can change during the run: a failure after t = 0 or a
    detection latency (the flags are otherwise the scenario's failed set from t = 0, which the
    controller's ``free_swinging`` start values already hold; a hardware profile sets neither)."""
    return bool(sc.failed_joints) and (
        sc.failure_time > 0.0 or float(dict(sc.hardware).get("detection_latency", 0.0)) > 0.0
    )


def _truth_columns(p_off: dict, n_cols: int) -> list:
    """The truth outputs (``q_true`` ...) when they are the last columns of a plant row and each has
    the size of its measured output, else [] (then they are read like any output)."""
    truth = [TRUTH_OF[m] for m in MEASUREMENTS if m in TRUTH_OF]
    sizes = [p_off[b].stop - p_off[b].start for b in truth]
    same = all(p_off[b].stop - p_off[b].start == p_off[m].stop - p_off[m].start for m, b in TRUTH_OF.items())
    if not all(sizes) or not same or min(p_off[b].start for b in truth) != n_cols - sum(sizes):
        return []
    return truth


def _loop(sc: Scenario, P: FmuInstance, C: FmuInstance, scheme: str, progress, profile, exact=False) -> Trace:
    """The stepping loop.

    One macro step = 6 FMI exchange calls (7 when the plant's failure flags change) and 2 doSteps
    on precomputed value-reference arrays; every value buffer is a row of the trace arrays
    themselves. ``exact`` (:func:`verification.cosim.fmi.truth_is_measured`): the plant's truth
    outputs equal its measured ones, so they are not read (the last columns of a plant row) and
    the trace's truth columns are copies of the measured ones. Without ``profile`` the steps run
    in the compiled loop of :mod:`verification.cosim.fmi_stepper`; with it, in the Python loop of
    :mod:`verification.cosim.fmi_profiled` (bare ctypes calls, timed per call class): the same calls
    on the same buffers.
    """
    h = float(sc.comm_step)
    N = sc.n_steps
    n_p = len(sc.failed_joints)
    m = n_p + (3 if sc.task == 2 else 0)
    p_names = [x for b in PLANT_SIGNALS for x in P.names(b)]
    p_off, o = {}, 0
    for b in PLANT_SIGNALS:
        k = len(P.names(b))
        p_off[b] = slice(o, o + k)
        o += k
    meas_idx = np.concatenate([np.arange(p_off[b].start, p_off[b].stop) for b in MEASUREMENTS])
    c_in = _Port(C, [x for b in MEASUREMENTS for x in C.names(b)])
    if c_in.n != meas_idx.size:
        raise FreeswingInputError("controller FMU inputs do not match the plant FMU outputs")
    c_names = [x for b in EXCHANGED_CONTROLLER_SIGNALS for x in C.names(b)]
    c_off, o = {}, 0
    for b in EXCHANGED_CONTROLLER_SIGNALS:
        k = len(C.names(b))
        c_off[b] = slice(o, o + k)
        o += k
    tau_sl = c_off["tau"]
    p_tau_vr = (ctypes.c_uint * len(P.names("tau")))(*[P.vr(x) for x in P.names("tau")])
    n_tau = len(p_tau_vr)
    if tau_sl.start != 0 or n_tau != tau_sl.stop:
        raise FreeswingInputError("controller FMU tau does not match the plant FMU tau")
    truth = _truth_columns(p_off, len(p_names)) if exact else []
    p_read = p_names[: len(p_names) - sum(p_off[b].stop - p_off[b].start for b in truth)]
    p_vr = (ctypes.c_uint * len(p_read))(*[P.vr(x) for x in p_read])
    c_vr = (ctypes.c_uint * len(c_names))(*[C.vr(x) for x in c_names])
    sat_vr = (ctypes.c_uint * 1)(C.vr("saturated"))
    n_pout, n_cout = len(p_names), len(c_vr)  # (a plant row holds every output)

    # trace buffers; the FMI calls read and write their rows in place
    prows = np.empty((N + 1, n_pout))
    crows = np.empty((N + 1, n_cout))
    srows = np.zeros(N + 1, dtype=np.intc)
    tau0 = np.zeros(n_cout)  # Jacobi: the controller's outputs before its first step
    jacobi = scheme == "jacobi"
    if jacobi:
        st = _raw_function(C, "fmi2GetReal")(
            ctypes.c_void_p(C.c),
            ctypes.c_void_p(ctypes.addressof(c_vr)),
            ctypes.c_size_t(n_cout),
            ctypes.c_void_p(tau0.ctypes.data),
        )
        if st:
            _on_status(C, "fmi2GetReal", st, 0)
    # the plant's failure flags -> the controller's free_swinging inputs (Booleans)
    p_fail, c_fs = P.names("failed"), C.names("free_swinging")
    if len(p_fail) != len(c_fs) or not _flags_can_change(sc):
        # (an FMU without them, or flags that hold their t = 0 values, the controller's start
        # values, for the whole run: nothing to exchange, two FMI calls a step saved)
        p_fail = c_fs = []
    p_fail_vr = (ctypes.c_uint * max(1, len(p_fail)))(*[P.vr(x) for x in p_fail])
    c_fs_vr = (ctypes.c_uint * max(1, len(c_fs)))(*[C.vr(x) for x in c_fs])
    frows = np.zeros((N + 1, len(p_fail)), dtype=np.int32)
    ports = FmiPorts(p_vr, c_in, c_vr, sat_vr, p_tau_vr, meas_idx, p_fail_vr, c_fs_vr)
    rows = FmiRows(prows, crows, srows, tau0, frows)
    if profile is None:
        status, done = _run_compiled(P, C, ports, rows, N, h, jacobi, progress)
    else:
        status, done = run_profiled(P, C, ports, rows, N, h, jacobi, progress, profile)
    if progress is not None:
        progress(N, N)
    for meas, b in TRUTH_OF.items():
        if b in truth:
            prows[:done, p_off[b]] = prows[:done, p_off[meas]]
    sig = signals_from_rows(
        prows[:done],
        [len(P.names(b)) for b in PLANT_SIGNALS],
        crows[:done],
        [len(C.names(b)) for b in EXCHANGED_CONTROLLER_SIGNALS],
        m,
    )
    sig["saturated"] = srows[:done, None].astype(float)
    return Trace(np.arange(done) * h, sig, run_meta(sc, status, "cosim", scheme=scheme))


def _run_compiled(P, C, ports: FmiPorts, rows: FmiRows, N, h, jacobi, progress):
    """Steps 0..N in :func:`verification.cosim.fmi_stepper.run_steps`, in chunks of ~1 % (progress);
    returns ``(status, done)`` as the profiled loop. A Warning is recorded and the loop resumes at
    the next call; Discard or worse at a doStep ends the run with the FMU's reason; at an exchange
    call it raises :class:`FmiStatusError`."""
    from . import fmi_stepper as stepper

    fns = tuple(
        stepper.fmi_c_function(inst.fmu, name)
        for inst, name in (
            (P, "fmi2GetReal"),
            (P, "fmi2GetBoolean"),
            (C, "fmi2SetBoolean"),
            (C, "fmi2SetReal"),
            (C, "fmi2DoStep"),
            (C, "fmi2GetReal"),
            (C, "fmi2GetInteger"),
            (P, "fmi2SetReal"),
            (P, "fmi2DoStep"),
        )
    )
    vr_arrays = (ports.plant_outputs, ports.controller_inputs.vr, ports.controller_outputs, ports.saturated)
    wiring = stepper.FmiWiring(
        functions=fns,
        n_plant_out=len(ports.plant_outputs),
        components=np.array([int(P.c), int(C.c)], dtype=np.int64),
        value_refs=np.array(
            [ctypes.addressof(a) for a in (*vr_arrays, ports.plant_tau, ports.plant_failed, ports.controller_failed)],
            dtype=np.int64,
        ),
        n_tau=len(ports.plant_tau),
        meas_idx=np.ascontiguousarray(ports.meas_idx, dtype=np.int64),
        inputs=ports.controller_inputs.view,
        plant_logs=P.log_count,
        controller_logs=C.log_count,
    )
    every = max(1, N // 100)
    k, phase = 0, 0
    while k <= N:
        end = min(N + 1, k + every)
        k, phase, st, mark = stepper.run_steps(wiring, rows, N, h, jacobi, k, phase, end)
        if phase == stepper.DONE:
            phase = 0
            if progress is not None:
                progress(min(k, N), N)
            continue
        inst = P if phase in stepper.PLANT_PHASES else C
        what = stepper.PHASES[phase].split(" ", 1)[1]
        if st == 1:  # Warning: record, go on with the next call
            inst.logs.append((1, "master", f"{what} returned fmi2Warning"))
            phase += 1
            if phase == stepper.DONE or (k == N and phase == stepper.PLANT_SET):
                k, phase = k + 1, 0
            continue
        try:
            _on_status(inst, what, int(st), int(mark))
        except FmiStatusError as exc:
            if what != "fmi2DoStep":
                raise
            return _stop_reason(exc, k * h), (k + 1 if inst is P else k)
    return "ok", N + 1
