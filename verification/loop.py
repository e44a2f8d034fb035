"""The in-process closed loop: plant and controller objects stepped directly, no FMI.

Same step ordering as the co-simulation master (Gauss-Seidel, controller first): at each
communication point t_k the controller samples the plant outputs, computes a torque, and the
plant integrates [t_k, t_k+1] with that torque held. It is the reference the FMU co-simulation
must reproduce to 1e-9 rad, and the fast path for studies (``freeswing compare``).
"""

from __future__ import annotations

import numpy as np

from .errors import FreeswingInputError
from .scenario import Scenario
from .trace import CONTROLLER_SIGNALS, PLANT_SIGNALS, Trace

__all__ = ["build_pair", "run_inprocess"]


def build_pair(scenario: Scenario):
    """Plant and controller objects configured for ``scenario``.

    Raises
    ------
    FreeswingInputError
        If the plant or the controller rejects the configuration (message names the field).
    """
    from controller_fmu import ControllerConfig, ControllerError, SwingFailureController
    from plant import FreeFloatingPlant, PlantConfig, PlantError, describe_model

    where = f"scenario {scenario.name!r}"
    try:
        info = describe_model(scenario.model_file or None)
        if len(scenario.q0) != info.n_joints:
            raise FreeswingInputError(
                f"{where}: field 'q0_deg' has {len(scenario.q0)} values; the model has {info.n_joints} joints")
        plant = FreeFloatingPlant(PlantConfig(**scenario.plant_kwargs(len(info.body_names))))
    except PlantError as exc:
        raise FreeswingInputError(f"{where}: plant: {exc}") from None
    try:
        ctrl = SwingFailureController(ControllerConfig(**scenario.controller_kwargs()))
    except ControllerError as exc:
        raise FreeswingInputError(f"{where}: controller: {exc}") from None
    except TypeError as exc:  # an unknown [params] key
        raise FreeswingInputError(f"{where}: field 'params': {exc}") from None
    return plant, ctrl


def run_inprocess(scenario: Scenario, *, pair=None) -> Trace:
    """Run ``scenario`` in process and record its trace on the communication grid.

    Parameters
    ----------
    scenario : Scenario
        The run; ``duration`` and ``comm_step`` fix the grid (``n_steps + 1`` samples).
    pair : (plant, controller), optional
        Pre-built objects (e.g. to time the loop without construction).

    Returns
    -------
    Trace
        ``meta["status"]`` is ``"ok"``, or the reason the run stopped early (non-finite state);
        the trace then ends at the last good sample.
    """
    plant, ctrl = pair if pair is not None else build_pair(scenario)
    h = scenario.comm_step
    n_steps = scenario.n_steps
    names = PLANT_SIGNALS + CONTROLLER_SIGNALS
    buf = None
    status = "ok"
    k_end = n_steps + 1
    for k in range(n_steps + 1):
        t = k * h
        y = plant.outputs()
        if not all(np.all(np.isfinite(v)) for v in y.values()):
            status = f"non-finite plant state at t={t:.6g} s"
            k_end = k
            break
        tau = ctrl.step(t, y["q"], y["qd"], y["base_quat"], y["base_omega"], y["base_vel"])
        u = ctrl.outputs()
        if buf is None:  # sizes are known after the first sample
            buf = {name: np.empty((n_steps + 1, np.size((y | u)[name]))) for name in names}
        for name in PLANT_SIGNALS:
            buf[name][k] = y[name]
        for name in CONTROLLER_SIGNALS:
            buf[name][k] = u[name]
        if k < n_steps:
            plant.do_step(tau, h)
    meta = {
        "scenario": scenario.to_dict(),
        "passive_index": [int(i) for i in scenario.passive_index],
        "target": [float(v) for v in scenario.target],
        "status": status,
        "runner": "inprocess",
    }
    times = np.arange(k_end) * h
    signals = {name: arr[:k_end] for name, arr in (buf or {}).items()}
    return Trace(times, signals, meta)
