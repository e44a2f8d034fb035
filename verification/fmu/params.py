"""Scenario -> FMU parameter values (one mapping for the fmpy master and the SSP writer).

``Scenario.plant_kwargs`` / ``Scenario.controller_kwargs`` give the keyword arguments of the
plant's and the controller's configuration objects; this module turns them into values of the
FMUs' scalar variables (``q0[1]`` ...), typed by the FMU's modelDescription:

* a tuple over joints or bodies -> ``name[1..k]`` (its length must match the FMU's array);
* a per-controlled-variable value (``alpha, k, eta, b, gamma, s_range, sd_range, d_range,
  theta_max``) -> ``name[1..J_MAX]``: a scalar fills every slot, m values fill slots 1..m, in
  task 2 a pair (passive, attitude) gives (v_p, v_a, v_a, v_a); unused slots repeat the last value;
* ``mode`` names -> the FMU code (0 TSMC, 1 AFTSMC, 2 baseline); ``None`` model file -> "";
  ``theta_max = None`` -> 0 (the FMU's "default 2 d_range").
"""

from __future__ import annotations

import math

from ..errors import FreeswingInputError

__all__ = ["MODES", "plant_parameters", "controller_parameters", "array_sizes"]

MODES = ("TSMC", "AFTSMC", "baseline")


def array_sizes(model_description) -> dict:
    """base name -> (type, causality, number of elements or None for a scalar)."""
    out: dict[str, tuple] = {}
    for v in model_description.modelVariables:
        base, _, rest = v.name.partition("[")
        typ, caus, k = out.get(base, (v.type, v.causality, None))
        out[base] = (typ, caus, (k or 0) + 1 if rest else None)
    return out


def _cast(typ: str, value, name: str):
    if typ == "Real":
        return float(value)
    if typ == "Integer":
        if isinstance(value, bool) or int(value) != value:
            raise FreeswingInputError(f"field {name!r} must be an integer, got {value!r}")
        return int(value)
    if typ == "Boolean":
        return bool(value)
    return "" if value is None else str(value)


#: inputs a scenario sets once, as their start values (the controller's initial passive set)
_START_INPUTS = ("free_swinging",)


def _assign(out: dict, sizes: dict, name: str, value, where: str, *, slots=None) -> None:
    settable = ("parameter", "input") if name in _START_INPUTS else ("parameter",)
    if name not in sizes or sizes[name][1] not in settable:
        allowed = ", ".join(sorted(b for b, (_, c, _k) in sizes.items() if c == "parameter"))
        raise FreeswingInputError(f"{where}: field {name!r} is not a parameter of the FMU; allowed: {allowed}")
    typ, _c, k = sizes[name]
    if k is None:
        if isinstance(value, (list, tuple)):
            raise FreeswingInputError(f"{where}: field {name!r} takes one value, got {len(value)}")
        out[name] = _cast(typ, value, name)
        return
    vals = list(value) if isinstance(value, (list, tuple)) else [value]
    if slots is not None:
        vals = slots(vals)
    elif len(vals) == 1:
        vals = vals * k
    if len(vals) > k or (slots is None and len(vals) != k):
        raise FreeswingInputError(f"{where}: field {name!r} has {len(vals)} values; the FMU has {k}")
    vals = vals + [vals[-1]] * (k - len(vals))
    for i, v in enumerate(vals):
        out[f"{name}[{i + 1}]"] = _cast(typ, v, name)


#: plant fields whose inf (off) the FMU spells 0
_PLANT_INF_IS_OFF = ("torque_bandwidth_hz", "rate_filter_hz")


def plant_parameters(scenario, model_description) -> dict:
    """FMU variable name -> value for the plant FMU.

    Raises
    ------
    FreeswingInputError
        A scenario field that does not fit the FMU (wrong length, unknown name).
    """
    sizes = array_sizes(model_description)
    n_bodies = sizes.get("link_mass_scale", ("Real", "parameter", 0))[2]
    where = f"scenario {scenario.name!r}"
    out: dict[str, object] = {}
    for key, value in scenario.plant_kwargs(n_bodies).items():
        if key == "model_file":
            value = value or ""
        elif key in _PLANT_INF_IS_OFF and value == math.inf:
            value = 0.0  # the FMU's "off" (its parameters are finite)
        _assign(out, sizes, key, value, where)
    return out


_PER_CHANNEL = ("alpha", "k", "eta", "b", "gamma", "s_range", "sd_range", "d_range", "theta_max")


def controller_parameters(scenario, model_description) -> dict:
    """FMU variable name -> value for the controller FMU.

    Raises
    ------
    FreeswingInputError
        An unknown ``[params]`` key, or a value that does not fit the FMU.
    """
    sizes = array_sizes(model_description)
    where = f"scenario {scenario.name!r}"
    kw = scenario.controller_kwargs()
    n_p = len(scenario.failed_joints)
    m = n_p + (3 if scenario.task == 2 else 0)

    def slots(vals):
        if len(vals) == 1:
            return vals * m
        if scenario.task == 2 and len(vals) == 2 and m != 2:
            return [vals[0]] * n_p + [vals[1]] * 3
        if len(vals) != m:
            raise FreeswingInputError(
                f"{where}: a per-controlled-variable field has {len(vals)} values; allowed: 1 or {m}"
                + (" or 2 (passive, attitude)" if scenario.task == 2 else "")
            )
        return vals

    out: dict[str, object] = {}
    for key, value in kw.items():
        if key == "mode":
            if isinstance(value, str):
                if value not in MODES:
                    raise FreeswingInputError(f"{where}: field 'controller' is {value!r}; allowed: {', '.join(MODES)}")
                value = MODES.index(value)
        elif key == "model_file":
            value = value or ""
        elif key == "theta_max" and value is None:
            value = 0.0
        elif key == "observer_filter_hz" and value == math.inf:
            value = 0.0  # the FMU's "off" (its parameters are finite)
        if key in _PER_CHANNEL:
            _assign(out, sizes, key, value, where, slots=slots)
        else:
            _assign(
                out,
                sizes,
                key,
                value,
                where
                if key in ("mode", "task", "model_file", "free_swinging", "target", "control_step")
                else f"{where}: [params]",
            )
    return out
