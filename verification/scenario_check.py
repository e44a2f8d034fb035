"""Up-front check of a scenario against the objects that will run it, and against size limits.

A scenario that parses (:mod:`verification.scenario`) can still be one the plant or the controller
rejects, or one whose trace cannot fit in memory. :func:`check_scenario` finds that before any FMU
is built or instantiated, in milliseconds, and says so in one line naming the scenario file, the
scenario field (``params.eta``, ``failed_joints`` ...) and what is allowed:

* every ``[params]`` key must be a field of ``controller_fmu.ControllerConfig`` (read from the
  dataclass itself, so a field added there is accepted here with no edit) that the scenario does
  not already set from a top-level field (``controller``, ``task``, ``failed_joints`` ...);
* the controller's configuration is built as :class:`controller_fmu.ControllerConfig` and then as a
  :class:`controller_fmu.SwingFailureController` on its nominal model, so every value passes the
  controller's own validation (ranges, P < Q, lengths per controlled variable, enough active
  joints for the controlled variables);
* the plant's configuration is built as :class:`plant.PlantConfig` and resolved against the plant
  model (field lengths per joint and per body);
* the trace the run would record, ``(duration / comm_step + 1) x signals x 8 bytes``, must fit in
  :data:`MAX_TRACE_BYTES`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from pathlib import Path
from typing import cast

from .errors import FreeswingInputError

__all__ = ["MAX_TRACE_BYTES", "check_scenario", "trace_bytes", "trace_signal_count"]

#: Largest trace one run may record, bytes (2 GiB): ``(n_steps + 1)`` samples of
#: :func:`trace_signal_count` float64 columns. The co-simulation master holds about twice this
#: while it copies its FMU buffers into the trace, and writing ``trace.csv`` needs about 3 x this
#: on disk; 2 GiB is 71 min of a 7-joint task-1 run at 1 kHz.
MAX_TRACE_BYTES = 2 * 2**30

#: ControllerConfig fields a scenario sets from its own top-level fields (named in messages)
_CONTROLLER_SOURCE = {
    "mode": "controller",
    "task": "task",
    "model_file": "model_file",
    "free_swinging": "failed_joints",
    "target": "target_deg",
    "control_step": "comm_step_s",
    "armature": "arm.armature_kgm2",
}
#: the scenario's ``[hardware]`` keys: ``plant.PlantConfig``'s sensing and drive fields of the same names
HARDWARE_FIELDS = (
    "hardware_profile",
    "resolver_bits",
    "rate_filter_hz",
    "encoder_resolution",
    "encoder_noise",
    "rate_resolution",
    "rate_noise",
    "base_att_noise",
    "gyro_noise",
    "gyro_bias",
    "latency_steps",
    "dropout_channel",
    "dropout_start",
    "dropout_end",
    "detection_latency",
    "noise_seed",
    "torque_bandwidth_hz",
    "friction_coulomb",
    "friction_static",
    "friction_viscous",
    "ripple_fraction",
    "ripple_periods_per_rev",
)
#: PlantConfig fields -> the scenario field they come from (named in messages)
_PLANT_SOURCE = {
    "model_file": "model_file",
    "free_swinging": "failed_joints",
    "failure_time": "failure_time_s",
    "passive_damping": "passive_damping",
    "link_mass_scale": "uncertainty.link_mass_pct",
    "link_inertia_scale": "uncertainty.link_inertia_pct",
    "dist_amplitude": "disturbance.amplitude_Nm",
    "dist_frequency": "disturbance.frequency_Hz",
    "dist_phase": "disturbance.phase_rad",
    "dist_bias": "disturbance.bias_Nm",
    "q0": "q0_deg",
    "qd0": "qd0_deg_s",
    **{k: f"hardware.{k}" for k in HARDWARE_FIELDS},
    "armature": "arm.armature_kgm2",
    "gear_ratio": "arm.gear_ratio",
    "step_size": "plant_step_s",
}
_LEAD = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(:?\s+|:$)")


def trace_signal_count(n: int, m: int) -> int:
    """Columns of one trace sample: time, the plant outputs, the controller outputs.

    Parameters
    ----------
    n : int
        Arm joints.
    m : int
        Controlled variables (task 1: passive joints; task 2: passive joints + 3).

    Returns
    -------
    int
        ``1`` + the recorded plant outputs (:data:`verification.trace.PLANT_SIGNALS`, sized by
        ``plant.output_sizes(n)``) + ``n`` per per-joint controller signal (``tau`` ...) + ``m``
        per other controller signal (``s, sd, d_hat, e``) + ``1`` (``saturated``).
    """
    from plant.simulator import OUTPUT_NAMES, output_sizes

    from .trace import CONTROLLER_SIGNALS, PER_JOINT_CONTROLLER_SIGNALS, PLANT_SIGNALS

    size = dict(zip(OUTPUT_NAMES, output_sizes(n)))
    plant = sum(int(size[s]) for s in PLANT_SIGNALS)
    ctrl = sum(n if s in PER_JOINT_CONTROLLER_SIGNALS else 1 if s == "saturated" else m for s in CONTROLLER_SIGNALS)
    return 1 + plant + ctrl


def trace_bytes(sc) -> float:
    """Memory of the trace ``sc`` would record, bytes (float: may exceed any integer size).

    Parameters
    ----------
    sc : verification.scenario.Scenario
    """
    samples = sc.duration / sc.comm_step + 1.0
    return samples * trace_signal_count(sc.n, _controlled_variables(sc)) * 8.0


def check_scenario(sc, where: str):
    """Check ``sc`` against the plant, the controller and :data:`MAX_TRACE_BYTES`.

    Parameters
    ----------
    sc : verification.scenario.Scenario
        A parsed scenario.
    where : str
        The scenario's origin for messages (its file, or ``file: requirement``).

    Returns
    -------
    Scenario
        ``sc`` itself.

    Raises
    ------
    FreeswingInputError
        One line: ``where``, the scenario field and what is allowed.
    """
    _check_size(sc, where)
    _check_params_keys(sc, where)
    _check_plant(sc, where)
    _check_controller(sc, where)
    return sc


# ----------------------------------------------------------------------------- size
def _controlled_variables(sc) -> int:
    return len(sc.failed_joints) + (3 if sc.task == 2 else 0)


def _check_size(sc, where: str) -> None:
    need = trace_bytes(sc)
    if not math.isfinite(need) or need > MAX_TRACE_BYTES:
        cols = trace_signal_count(sc.n, _controlled_variables(sc))
        max_s = (MAX_TRACE_BYTES / (cols * 8.0) - 1.0) * sc.comm_step
        raise FreeswingInputError(
            f"{where}: field 'duration_s' is {sc.duration:g} s: at comm_step_s = {sc.comm_step:g} s the "
            f"trace needs {need / 2**30:.3g} GiB ({cols} signals x 8 bytes per sample); allowed: at "
            f"most {MAX_TRACE_BYTES / 2**30:g} GiB, i.e. duration_s <= {max_s:.6g} s at this step"
        )


# ----------------------------------------------------------------------------- controller
def _owned_keys(sc) -> set:
    """ControllerConfig keywords the scenario sets from its top-level fields."""
    return set(dataclasses.replace(sc, params=()).controller_kwargs())


def _check_params_keys(sc, where: str) -> None:
    from controller_fmu import ControllerConfig

    owned = _owned_keys(sc)
    allowed = sorted(f.name for f in dataclasses.fields(ControllerConfig) if f.name not in owned)
    for key, _ in sc.params:
        if key in owned:
            src = _CONTROLLER_SOURCE.get(key, key)
            raise FreeswingInputError(
                f"{where}: field 'params.{key}' is set by the scenario's field {src!r}, not in [params]; "
                f"allowed in [params]: {', '.join(allowed)}"
            )
        if key not in allowed:
            raise FreeswingInputError(f"{where}: unknown field 'params.{key}'; allowed: {', '.join(allowed)}")


def _check_controller(sc, where: str) -> None:
    from controller_fmu import ControllerConfig, ControllerError, SwingFailureController

    kw = sc.controller_kwargs()
    try:
        SwingFailureController(ControllerConfig(**kw))
    except (ControllerError, TypeError, ValueError) as exc:
        raise _controller_error(sc, where, exc, kw) from None


def _controller_error(sc, where: str, exc: Exception, kw: dict) -> FreeswingInputError:
    """The controller's message, attributed to the scenario field that caused it."""
    from controller_fmu import ControllerConfig

    msg = _one_line(exc)
    params = dict(sc.params)
    lead = _LEAD.match(msg)
    name = lead.group(1) if lead else None
    if name in params:
        return _field_error(where, f"params.{name}", msg, name)
    if name in _CONTROLLER_SOURCE:
        return _field_error(where, _CONTROLLER_SOURCE[name], msg, name)
    if name == "observer_gain":  # the default gain, refused at this step: the step is at fault
        return _step_error(where, kw)
    # a message about a field at its default: find the [params] entry that fails on its own
    base = {k: v for k, v in kw.items() if k not in params}
    try:
        ControllerConfig(**base)
    except (TypeError, ValueError):
        return _field_error(where, "params", msg, None)  # (no [params] entry is at fault)
    for key in sorted(params):
        try:
            ControllerConfig(**base, **{key: kw[key]})
        except (TypeError, ValueError):
            return _field_error(where, f"params.{key}", msg, None)
    return _field_error(where, "params", msg, None)


def _step_error(where: str, kw: dict) -> FreeswingInputError:
    """``comm_step_s`` too long for the default observer gain: the longest step it allows
    (``K_O h <= controller_fmu.observer.GAIN_STEP_MAX``)."""
    from controller_fmu import ControllerConfig
    from controller_fmu.observer import GAIN_STEP_MAX

    g = {f.name: f.default for f in dataclasses.fields(ControllerConfig)}["observer_gain"]
    ko = float(max(g)) if isinstance(g, (tuple, list)) else float(cast(float, g))
    h = float(kw["control_step"])
    return FreeswingInputError(
        f"{where}: field 'comm_step_s' is {h * 1e3:g} ms: the default observer gain K_O = {ko:.4g} 1/s needs "
        f"comm_step_s <= {GAIN_STEP_MAX / ko * 1e3:.3g} ms (K_O h <= {GAIN_STEP_MAX:g}); allowed: a shorter step, "
        f"or params.observer_gain <= {GAIN_STEP_MAX / h:.4g} 1/s"
    )


# ----------------------------------------------------------------------------- plant
@functools.lru_cache(maxsize=32)
def _model_info(path: str, stamp: tuple):
    from plant import describe_model

    return describe_model(path)


def _plant_model(model_file: str):
    from plant.mjcf import resolve_model_file

    path = resolve_model_file(model_file or None)
    st = Path(path).stat()
    return _model_info(str(path), (st.st_mtime_ns, st.st_size))


def _check_plant(sc, where: str) -> None:
    from plant import PlantConfig, PlantError

    try:
        info = _plant_model(sc.model_file)
        if sc.n != info.n_joints:
            raise FreeswingInputError(
                f"{where}: field 'q0_deg' has {sc.n} values; allowed: {info.n_joints} (one per joint of the model)"
            )
        n_bodies = len(info.body_names)
        PlantConfig(**sc.plant_kwargs(n_bodies, where=where)).resolved(info.n_joints, n_bodies)
    except PlantError as exc:
        msg = _one_line(exc)
        lead = _LEAD.match(msg)
        name = lead.group(1) if lead else None
        if name in _PLANT_SOURCE:
            raise _field_error(where, _PLANT_SOURCE[name], msg, name) from None
        raise _field_error(where, "plant", msg, None) from None


# ----------------------------------------------------------------------------- messages
def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _field_error(where: str, field: str, msg: str, strip: str | None) -> FreeswingInputError:
    """``where: field 'field': msg``, without the object's own name for the field at its start."""
    if strip is not None:
        lead = _LEAD.match(msg)
        if lead and lead.group(1) == strip:
            msg = msg[lead.end() :]
    return FreeswingInputError(f"{where}: field {field!r}: {msg}")
