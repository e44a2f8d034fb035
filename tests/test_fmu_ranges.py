"""Declared parameter ranges of both FMUs equal what the plant and controller objects accept.

Every numeric parameter of both FMU slave classes (the classes pythonfmu runs inside the FMUs, used
here in process, no build) is walked: a value at each finite declared bound is accepted (the
FMU's exitInitializationMode builds its object and logs no Error), the value just outside it
(the next double, or the next integer) is rejected with a logged Error, and an infinite bound
means "any finite value": +-inf and NaN are rejected. Each rejection is checked twice: by the
FMU, and by the object alone (the FMU's own range check switched off, every controlled-variable
slot in use), so a declared range narrower than what the object accepts fails too. FMI 2.0
bounds are inclusive, so a "> 0" of the objects is declared as the smallest positive double.
"""

import math

import pytest
from pythonfmu.enums import Fmi2Status

from controller_fmu.freeswing_controller import J_MAX, SwingFailureControllerSlave
from controller_fmu.freeswing_controller import variables as controller_variables
from plant.freeswing_plant import FreeFloatingManipulatorSlave
from plant.freeswing_plant import variables as plant_variables

pytestmark = pytest.mark.req("FMU-CMP-001")

SLAVES = {
    "plant": (FreeFloatingManipulatorSlave, plant_variables),
    "controller": (SwingFailureControllerSlave, controller_variables),
}


def _declared(kind: str, name: str):
    row = next(r for r in SLAVES[kind][1]() if r["name"] == name)
    return row["min"], row["max"]


_INT32 = (-(2**31), 2**31 - 1)
_ALL_SLOTS = {"task": 2, "free_swinging[6]": False}  # task 2, one passive joint: m = 4 = J_MAX


def _context(kind: str, name: str, value) -> dict:
    """Other parameters a value needs to be valid at all (cross-field rules of the objects)."""
    if kind != "controller":
        return {}
    base = name.split("[")[0]
    if name == "task" or sum(r["base"] == base for r in controller_variables()) == J_MAX:
        return dict(_ALL_SLOTS)  # every slot j = 1..J_MAX is used by the controller
    if name == "P":  # P < Q: the largest P needs the largest Q
        return {"Q": _declared(kind, "Q")[1]}
    if name == "Q":  # P < Q: the smallest Q needs the smallest P
        return {"P": _declared(kind, "P")[0]}
    if name == "joint_rate_limit" and value == 0.0:  # the rate-limited path needs a limit (0 = off)
        return {"reference_profile": "step"}
    return {}


def _initialise(kind: str, values: dict, *, range_check: bool = True):
    """exitInitializationMode with ``values`` set: (object built, Error messages logged).
    ``range_check=False``: without the FMU's declared-range check (the object alone decides)."""
    cls, variables = SLAVES[kind]
    s = cls(instance_name=f"ranges-{kind}", resources=None)
    if not range_check:
        s._range_problem = lambda: None
    rows = {r["name"]: r for r in variables()}
    for name, v in values.items():
        r = rows[name]
        if r["type"] == "Real":
            s._real[r["vr"]] = v
        else:
            s._other[r["vr"]] = v
    s.exit_initialization_mode()
    built = s._model is not None
    errors = [m.msg for m in s.log_queue if m.status == Fmi2Status.error]
    return built, errors


def _cases():
    out = []
    for kind, (_cls, variables) in SLAVES.items():
        for r in variables():
            if r["causality"] != "parameter" or r["type"] not in ("Real", "Integer"):
                continue
            lo, hi = r["min"], r["max"]
            integer = r["type"] == "Integer"
            for side, bound, outward in (("min", lo, -math.inf), ("max", hi, math.inf)):
                assert bound is not None, f"{kind} {r['name']}: no declared {side}"
                if math.isinf(bound):
                    continue
                out.append(pytest.param(kind, r["name"], bound, True, id=f"{kind}-{r['name']}-{side}"))
                past = bound + (1 if outward > 0 else -1) if integer else math.nextafter(bound, outward)
                out.append(pytest.param(kind, r["name"], past, False, id=f"{kind}-{r['name']}-past-{side}"))
            if not integer:
                for bad in (math.inf, -math.inf, math.nan):
                    out.append(pytest.param(kind, r["name"], bad, False, id=f"{kind}-{r['name']}-{bad}"))
    return out


@pytest.mark.parametrize("kind, name, value, accepted", _cases())
def test_declared_bound_is_what_the_object_accepts(kind, name, value, accepted):
    built, errors = _initialise(kind, dict(_context(kind, name, value), **{name: value}))
    if accepted:
        assert built and not errors, f"{name} = {value!r} is inside the declared range: {errors}"
        return
    assert not built and errors, f"{name} = {value!r} is outside the declared range, but accepted"
    assert any(name.split("[")[0] in m for m in errors), errors
    if isinstance(value, int) and not _INT32[0] <= value <= _INT32[1]:
        return  # not an FMI Integer: cannot reach the object
    built, errors = _initialise(kind, dict(_context(kind, name, value), **{name: value}), range_check=False)
    assert not built and errors, f"{name} = {value!r}: the object accepts it, the FMU declares it outside"
    assert any(name.split("[")[0] in m for m in errors), errors


def test_defaults_initialise():
    for kind in SLAVES:
        assert _initialise(kind, {}) == (True, [])


def test_every_numeric_parameter_is_walked():
    names = {p.values[1] for p in _cases()}
    for _cls, variables in SLAVES.values():
        numeric = {r["name"] for r in variables() if r["causality"] == "parameter" and r["type"] in ("Real", "Integer")}
        assert numeric <= names
    assert {"eta[1]", "k[4]", "alpha[2]", "b[3]", "gamma[1]", "P", "Q", "step_size", "link_mass_scale[8]"} <= names


def test_observer_gain_bound_follows_control_step():
    """K_O * control_step <= 1 is a rule between two parameters, so observer_gain declares no
    fixed max: at a 0.5 ms step 2000 1/s is accepted (a fixed max of 1/1 ms = 1000 would refuse
    it), the next double is not."""
    ok = {"control_step": 5e-4, "observer_gain": 2000.0}
    assert _initialise("controller", ok) == (True, [])
    built, errors = _initialise("controller", dict(ok, observer_gain=math.nextafter(2000.0, math.inf)))
    assert not built and any("observer_gain" in m for m in errors)
