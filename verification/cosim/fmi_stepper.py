"""The compiled stepping loop of the FMU master (numba): Gauss-Seidel or Jacobi, two FMUs.

:func:`run_steps` makes the FMI calls of each macro step (plant ``fmi2GetReal`` /
``fmi2GetBoolean``, controller ``fmi2SetBoolean`` / ``fmi2SetReal`` / ``fmi2DoStep`` /
``fmi2GetReal`` / ``fmi2GetInteger``, plant ``fmi2SetReal`` / ``fmi2DoStep``) straight through the
FMUs' C function pointers, on value buffers that are rows of the trace arrays. The plant's
``failed`` flags are read every step and written to the controller's ``free_swinging`` inputs at
step 0 and whenever they differ from the previous step's (the controller reacts only to a change).
Nothing is converted or allocated per step, and no Python bytecode runs between the calls: the
master's own cost per macro step is a few nanoseconds, so what the co-simulation
costs on top of the models is the FMUs' own FMI layer.

:data:`FmiWiring` holds what the loop calls and reads besides the trace rows
(:data:`verification.cosim.master.FmiRows`).

The loop returns to Python at the end of its range or at the first call whose status is not OK
(``fmi2OK`` = 0), with the step, the call (``PHASES``), the status and the log mark before that
call; :mod:`verification.cosim.master` then records a Warning and resumes at the next call, or turns
Discard/Error/Fatal into its usual error handling. It is the same sequence of calls, on the same
buffers, as the profiled Python loop in :mod:`verification.cosim.fmi_profiled` (a test compares the
traces).

Function pointers are passed as ctypes prototypes whose pointer arguments are declared
``size_t`` (the same width and calling convention as a pointer on every 64-bit platform FMUs are
built for), so numba can pass buffer addresses as integers.
"""

from __future__ import annotations

import ctypes
from collections import namedtuple

from numba import njit

__all__ = [
    "PHASES",
    "DONE",
    "PLANT_PHASES",
    "PLANT_SET",
    "EXCHANGE",
    "STEP",
    "FmiWiring",
    "fmi_c_function",
    "run_steps",
]

#: the calls of one macro step, in order (index = phase)
PHASES = (
    "plant fmi2GetReal",
    "plant fmi2GetBoolean",
    "controller fmi2SetBoolean",
    "controller fmi2SetReal",
    "controller fmi2DoStep",
    "controller fmi2GetReal",
    "controller fmi2GetInteger",
    "plant fmi2SetReal",
    "plant fmi2DoStep",
)
DONE = len(PHASES)
#: the phases that call the plant
PLANT_PHASES = tuple(i for i, p in enumerate(PHASES) if p.startswith("plant "))
#: the plant's fmi2SetReal (the first call a step does not make at the last sample)
PLANT_SET = PHASES.index("plant fmi2SetReal")

#: ``status fmi2Get/Set Real/Integer/Boolean(component, vr*, nvr, value*)`` with pointers as size_t
EXCHANGE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_size_t)
#: ``status fmi2DoStep(component, t, h, noSetFMUStatePriorToCurrentPoint)``
STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_size_t, ctypes.c_double, ctypes.c_double, ctypes.c_int)

#: What :func:`run_steps` calls and reads besides the trace rows.
#:
#: ``functions``: 9 ctypes functions in ``PHASES`` order (see :func:`fmi_c_function`);
#: ``n_plant_out``: plant outputs read per step (the first ``n_plant_out`` columns of a plant row,
#: the length of the plant-output value-reference array);
#: ``components``: int64 (2,), the fmi2Component addresses of the plant and the controller;
#: ``value_refs``: int64 (7,), addresses of the value-reference arrays: plant outputs
#: (``n_plant_out``), controller inputs (``inputs.size``), controller outputs (a controller row's
#: length), ``saturated`` (1), plant tau (``n_tau``, the first ``n_tau`` controller outputs), the plant's
#: ``failed`` and the controller's ``free_swinging`` (a flags row's length each); ``n_tau``: number
#: of torque values passed from the controller to the plant; ``meas_idx``: int64, the columns of a
#: plant row that are the controller's inputs, in its order; ``inputs``: float64, the
#: controller-input buffer; ``plant_logs``, ``controller_logs``: int64 (1,), messages logged so far
#: by each FMU (their instances' ``log_count``, advanced by their log callbacks).
FmiWiring = namedtuple(
    "FmiWiring", "functions n_plant_out components value_refs n_tau meas_idx inputs plant_logs controller_logs"
)


def fmi_c_function(fmu, name: str):
    """The FMU's fmi2 C function ``name`` (an fmpy ``FMU2Slave``) as a ctypes prototype (pointers as
    ``size_t``) that numba can call."""
    fn = fmu._functions[name]
    proto = STEP if name == "fmi2DoStep" else EXCHANGE
    addr = ctypes.cast(fn, ctypes.c_void_p).value
    assert addr is not None  # a loaded FMU's function is never NULL
    return proto(addr)


@njit(cache=True)
def run_steps(wiring, rows, n_steps, h, jacobi, k0, phase0, k1):
    """Macro steps ``k0 .. k1 - 1`` (starting at call ``phase0`` of step k0).

    Parameters
    ----------
    wiring : FmiWiring
        The functions, components, value references and buffers the calls use.
    rows : verification.cosim.master.FmiRows
        The trace rows the calls read and write: ``plant``, ``controller`` (float64 (n_steps + 1, .),
        tau first in a controller row), ``saturated`` (int32 (n_steps + 1,)), ``tau0`` (the
        controller outputs before its first step, Jacobi) and ``flags`` (int32 (n_steps + 1, n_f):
        the plant's ``failed``, fmi2Boolean; n_f = 0: no flags exchanged).
    n_steps : int
        Number of macro steps of the run: at step ``n_steps`` only the outputs are read.
    h : float
        Communication step, s.
    jacobi : bool
        False: Gauss-Seidel (the plant gets the torque computed at this step); True: Jacobi (the
        torque of the previous step; ``tau0`` at step 0).
    k0, phase0, k1 : int
        First step, its first call (0 = from the start), end of the range (<= n_steps + 1).

    Returns
    -------
    k, phase, status, mark : int
        ``phase == DONE`` and ``k == k1``: the range is done. Else call ``phase`` of step ``k``
        returned ``status`` (non-zero); ``mark`` is the instance's log count before that call.
    """
    p_get, p_getb, c_setb, c_set, c_step, c_get, c_geti, p_set, p_step = wiring.functions
    comps, vrs = wiring.components, wiring.value_refs
    pc, cc = comps[0], comps[1]
    p_vr, c_in_vr, c_out_vr, sat_vr, p_tau_vr = vrs[0], vrs[1], vrs[2], vrs[3], vrs[4]
    p_fail_vr, c_fs_vr = vrs[5], vrs[6]
    frows = rows.flags
    n_f = frows.shape[1]
    f0, fs = frows.ctypes.data, frows.strides[0]
    n_tau, meas_idx, inbuf = wiring.n_tau, wiring.meas_idx, wiring.inputs
    p_logs, c_logs = wiring.plant_logs, wiring.controller_logs
    prows, crows, srows, tau0 = rows.plant, rows.controller, rows.saturated, rows.tau0
    n_pout, n_cout, n_in = wiring.n_plant_out, crows.shape[1], inbuf.size
    p0, c0, s0 = prows.ctypes.data, crows.ctypes.data, srows.ctypes.data
    ps, cs, ss = prows.strides[0], crows.strides[0], srows.strides[0]
    a_in, a_tau0 = inbuf.ctypes.data, tau0.ctypes.data
    phase = phase0
    for k in range(k0, k1):
        t = k * h
        if phase <= 0:
            mk = p_logs[0]
            st = p_get(pc, p_vr, n_pout, p0 + k * ps)
            if st != 0:
                return k, 0, st, mk
            for i in range(n_in):
                inbuf[i] = prows[k, meas_idx[i]]
        if phase <= 1 and n_f > 0:
            mk = p_logs[0]
            st = p_getb(pc, p_fail_vr, n_f, f0 + k * fs)
            if st != 0:
                return k, 1, st, mk
        if phase <= 2 and n_f > 0:
            changed = k == 0
            for i in range(n_f):
                if k > 0 and frows[k, i] != frows[k - 1, i]:
                    changed = True
            if changed:
                mk = c_logs[0]
                st = c_setb(cc, c_fs_vr, n_f, f0 + k * fs)
                if st != 0:
                    return k, 2, st, mk
        if phase <= 3:
            mk = c_logs[0]
            st = c_set(cc, c_in_vr, n_in, a_in)
            if st != 0:
                return k, 3, st, mk
        if phase <= 4:
            mk = c_logs[0]
            st = c_step(cc, t, h, 1)
            if st != 0:
                return k, 4, st, mk
        if phase <= 5:
            mk = c_logs[0]
            st = c_get(cc, c_out_vr, n_cout, c0 + k * cs)
            if st != 0:
                return k, 5, st, mk
        if phase <= 6:
            mk = c_logs[0]
            st = c_geti(cc, sat_vr, 1, s0 + k * ss)
            if st != 0:
                return k, 6, st, mk
        if k == n_steps:
            phase = 0
            continue
        if phase <= 7:
            if jacobi:
                tau = a_tau0 if k == 0 else c0 + (k - 1) * cs
            else:
                tau = c0 + k * cs
            mk = p_logs[0]
            st = p_set(pc, p_tau_vr, n_tau, tau)
            if st != 0:
                return k, 7, st, mk
        mk = p_logs[0]
        st = p_step(pc, t, h, 1)
        if st != 0:
            return k, 8, st, mk
        phase = 0
    return k1, DONE, 0, 0
