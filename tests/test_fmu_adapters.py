"""The two FMU adapters share one life cycle (``fmu_common/adapter.py``) and keep only their tables.

In process, no build: the slave classes pythonfmu runs inside the FMUs, driven as its C++ layer
drives them. Checked: one naming rule for the slave classes (the modelIdentifiers, i.e. the FMU
file names, unchanged); the configs derived from the tables (the start values are the objects'
defaults); one version source; the shared doStep rules (not initialised, round-off, non-finite
input); the exit guard importable, and imported, before anything needs MuJoCo; a host without
MuJoCo gets an Error and Discards, not a crash; get/set through a remembered value-reference list.
"""

import dataclasses
import importlib.metadata
import inspect
import math
import subprocess
import sys
from pathlib import Path

import pytest
from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

import controller_fmu.freeswing_controller as ctrl_entry
import plant.freeswing_plant as plant_entry
from controller_fmu import ControllerConfig
from plant import PlantConfig
from verification import __version__
from verification.fmu.build import FMU_SPECS

pytestmark = pytest.mark.req("FMU-CMP-001")
REPO = Path(__file__).resolve().parents[1]
ENTRIES = {"plant": plant_entry, "controller": ctrl_entry}


def _slave_class(mod):
    """The class pythonfmu takes from an entry module: the Fmi2Slave subclass of longest MRO."""
    classes = [c for _, c in inspect.getmembers(mod, inspect.isclass) if Fmi2Slave in c.__mro__]
    longest = max(len(c.__mro__) for c in classes)
    (cls,) = [c for c in classes if len(c.__mro__) == longest]
    return cls


def _slave(kind: str):
    return _slave_class(ENTRIES[kind])(instance_name=f"adapter-{kind}", resources=None)


def _messages(s, status):
    return [m.msg for m in s.log_queue if m.status == status]


@pytest.mark.parametrize("kind", ENTRIES)
def test_slave_classes_follow_one_naming_rule(kind):
    mod = ENTRIES[kind]
    cls = _slave_class(mod)
    spec = next(s for s in FMU_SPECS if s.kind == kind)
    assert cls.__name__ == f"{mod.MODEL_NAME}Slave" and cls.__name__ in mod.__all__
    assert cls.model_name == mod.MODEL_NAME == mod.model_info()["modelName"] == spec.model
    assert spec.filename == {"plant": "FreeFloatingManipulator.fmu", "controller": "SwingFailureController.fmu"}[kind]
    assert _slave(kind).modelName == spec.model  # pythonfmu's modelIdentifier


def test_configs_are_derived_from_the_tables():
    p = _slave("plant")
    cfg = p._table_config()
    assert set(cfg) == {r["base"] for r in plant_entry.variables() if r["causality"] == "parameter"}
    assert set(cfg) == {f.name for f in dataclasses.fields(PlantConfig)}  # every field is a parameter
    assert cfg["model_file"] is None  # empty, no FMU resources: the package's default model
    n, b = plant_entry.N_JOINTS, plant_entry.N_BODIES  # every start value is the PlantConfig default:
    assert PlantConfig(**cfg).resolved(n, b) == PlantConfig().resolved(n, b)
    # a profile's fields left at their start values come from the profile; one set explicitly wins
    p._other[p._slices["hardware_profile"].start] = "nominal"
    p._other[p._slices["resolver_bits"].start] = 16
    got = PlantConfig(**p._table_config()).resolved(n, b)
    want = PlantConfig(hardware_profile="nominal", resolver_bits=16).resolved(n, b)
    assert got == want and got.resolver_bits == 16 and got.latency_steps == 2 and got.torque_bandwidth_hz == 100.0
    c = _slave("controller")
    kw = c._table_config()
    # every ControllerConfig field: the parameters and the initial passive set (the free_swinging inputs)
    assert "free_swinging" not in ctrl_entry.PARAMETER_FIELDS
    assert (
        set(kw)
        == set(ctrl_entry.PARAMETER_FIELDS) | {"free_swinging"}
        == {f.name for f in dataclasses.fields(ControllerConfig)}
    )
    assert isinstance(kw["free_swinging"], tuple) and isinstance(kw["mode"], int) and isinstance(kw["P"], int)
    assert isinstance(kw["control_step"], float) and len(kw["alpha"]) == ctrl_entry.J_MAX


@pytest.mark.parametrize("kind", ENTRIES)
def test_one_version_source(kind):
    cls = _slave_class(ENTRIES[kind])
    assert cls.version == importlib.metadata.version("freeswing") == __version__
    xml = _slave(kind).to_xml()  # what pythonfmu writes into the modelDescription it builds
    assert xml.get("version") == __version__


@pytest.mark.parametrize("kind", ENTRIES)
def test_shared_do_step_rules(kind):
    s = _slave(kind)
    assert s.do_step(0.0, 1e-3) is False
    assert any("not initialised" in m for m in _messages(s, Fmi2Status.discard))
    s.exit_initialization_mode()
    assert s._model is not None, _messages(s, Fmi2Status.error)
    s.log_queue.clear()
    outputs = s.get_real(list(range(s._out_block.start, s._out_block.stop)))
    assert s.do_step(0.0, 2.2e-13) is True  # the master's round-off: a no-op
    assert s.get_real(list(range(s._out_block.start, s._out_block.stop))) == outputs
    assert any("round-off" in m and "no-op" in m for m in _messages(s, Fmi2Status.ok))
    first_input = s._in_block.start
    s.set_real([first_input], [math.nan])
    assert s.do_step(0.0, 1e-3) is False
    name = next(r["name"] for r in s._vars if r["vr"] == first_input)
    assert any(f"non-finite input {name};" in m for m in _messages(s, Fmi2Status.discard))


def test_get_and_set_through_the_remembered_list():
    s = _slave("controller")
    vrs = list(range(s._in_block.start, s._in_block.stop))
    s.set_real(vrs, [0.5] * len(vrs))
    s.set_real(list(vrs), [0.25] * len(vrs))  # an equal list: the remembered index
    assert s.get_real(list(vrs)) == [0.25] * len(vrs)
    mixed = [vrs[3], s._slices["tau"].start, vrs[0]]  # not one block: a gather
    assert s.get_real(mixed) == [0.25, 0.0, 0.25] and s.get_real(list(mixed)) == [0.25, 0.0, 0.25]
    sat = [s._slices["saturated"].start]
    assert s.get_integer(sat) == [0] and s.get_integer(list(sat)) == [0]
    assert s.get_real(sat) == [math.nan] and s.get_integer([vrs[0]]) == [0]  # wrong kinds: logged
    assert len(_messages(s, Fmi2Status.error)) == 2


_IMPORT_ORDER = """
import importlib, sys
order = []
class Recorder:
    def find_spec(self, name, path=None, target=None):
        order.append(name)
        return None
sys.meta_path.insert(0, Recorder())
import plant, controller_fmu
print([m for m in ("mujoco", "numba", "numpy") if m in sys.modules])
importlib.import_module(sys.argv[1])
guard = order.index(sys.argv[1].split(".")[0] + "._vendor.fmuguard")
print([m for m in ("mujoco", "numba", "numpy") if order.index(m) < guard])
"""


@pytest.mark.parametrize("kind", ENTRIES)
def test_the_exit_guard_comes_before_anything_that_needs_mujoco(kind):
    """``import plant`` / ``controller_fmu`` loads neither MuJoCo nor numba nor numpy; the entry
    module imports its exit guard before any of them."""
    mod = ENTRIES[kind].__name__
    p = subprocess.run([sys.executable, "-c", _IMPORT_ORDER, mod], capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.splitlines() == ["[]", "[]"], p.stdout


_NO_MUJOCO = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "mujoco" or name.startswith("mujoco."):
            raise ModuleNotFoundError("No module named 'mujoco'", name="mujoco")
sys.meta_path.insert(0, Block())
import inspect
from pythonfmu import Fmi2Slave
import importlib
mod = importlib.import_module(sys.argv[1])
classes = [c for _, c in inspect.getmembers(mod, inspect.isclass) if Fmi2Slave in c.__mro__]
cls = max(classes, key=lambda c: len(c.__mro__))
s = cls(instance_name="x", resources=None)
print(cls.__name__, type(s).__mro__[1].__name__)
s.exit_initialization_mode()
print(s.do_step(0.0, 1e-3), s.get_real([0, 1]))
for m in s.log_queue:
    print(int(m.status), m.msg)
"""


@pytest.mark.parametrize("kind", ENTRIES)
def test_a_host_without_mujoco_gets_an_error_and_discards(kind):
    mod = ENTRIES[kind]
    p = subprocess.run(
        [sys.executable, "-c", _NO_MUJOCO, mod.__name__], capture_output=True, text=True, cwd=REPO, timeout=120
    )
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.splitlines()
    assert lines[0] == f"{mod.MODEL_NAME}Slave MissingDependencySlave"
    assert lines[1] == "False [nan, nan]"
    errors = [ln for ln in lines[2:] if ln.startswith(f"{int(Fmi2Status.error)} ")]
    discards = [ln for ln in lines[2:] if ln.startswith(f"{int(Fmi2Status.discard)} ")]
    assert errors and all("'mujoco'" in ln and "cannot run" in ln for ln in errors), lines
    assert len(discards) == 1 and "'mujoco'" in discards[0], lines


def test_the_controller_fmu_starts_are_the_controller_defaults():
    """The FMU's defaults are the flight configuration: every parameter row's start value is
    ControllerConfig's default (0 where the config's default is inf: the FMU's "off")."""
    import dataclasses
    import math

    import controller_fmu.freeswing_controller as F
    from controller_fmu import ControllerConfig

    defaults = {f.name: f.default for f in dataclasses.fields(ControllerConfig)}
    owned = {"mode", "model_file", "free_swinging", "target"}  # set by the FMU's own rows (the task)
    for row in F._TABLE:
        name, causality, start = row[0], row[3], row[8]
        if causality != "parameter" or start is F._CFG or name in owned or name not in defaults:
            continue
        want = defaults[name]
        want = 0.0 if isinstance(want, float) and math.isinf(want) else want
        assert start == want, (name, start, want)
