"""The compiled closed loop (verification/cosim/inprocess_compiled.py) against the Python fast path it replaces:
the same trace bit for bit, the same status on every way a run ends, the same state left in the
plant and the controller, and the same early-stop decisions as the watch around the Python loop."""

import dataclasses

import numpy as np
import pytest
from fmu_fixtures import built

from controller_fmu.flight import PAPER_LAW
from plant import FreeFloatingPlant, PlantConfig
from plant.hardware import profile_fields
from verification.cosim.inprocess import build_pair, run_inprocess
from verification.study import robustness_map as M
from verification.study.plan import study_scenario

pytestmark = pytest.mark.skipif(
    FreeFloatingPlant().compiled_pack(1e-3) is None,
    reason="MuJoCo's C functions are not reachable: no compiled loop to test",
)


_PLANT_FIELDS = {f.name for f in dataclasses.fields(PlantConfig)}


def _both(sc, plant_change=None, watch=None):
    out = []
    for compiled in (False, True):
        plant, ctrl = build_pair(sc)
        if plant_change:
            plant = FreeFloatingPlant(dataclasses.replace(plant.config, **plant_change))
        w = watch(sc, plant) if watch else None
        tr = run_inprocess(sc, pair=(plant, ctrl), watch=w, compiled=compiled)
        out.append((tr, plant, ctrl, w))
    return out


def _same_trace(a, b):
    assert a.meta["status"] == b.meta["status"]
    assert len(a.t) == len(b.t)
    assert set(a.signals) == set(b.signals)
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=name)


CASES = {
    "task 1 AFTSMC, observer on": (
        study_scenario(1).replace(controller="AFTSMC", duration=2.0, params={"eta": 0.3, "observer_gain": 62.8}),
        None,
    ),
    "task 2 TSMC, observer off": (
        study_scenario(2).replace(duration=2.0, params={"eta": 1.0, "observer_gain": 0.0}),
        None,
    ),
    "failure at 0.7 s (a step through do_step)": (study_scenario(1).replace(duration=1.5, failure_time=0.7005), None),
    "encoder noise and quantisation": (
        study_scenario(1).replace(duration=1.0),
        {"encoder_resolution": 1.7e-4, "encoder_noise": 1e-4, "rate_noise": 1e-4, "noise_seed": 3},
    ),
    "plant step 0.25 ms (4 internal steps)": (study_scenario(2).replace(duration=1.0, plant_step=2.5e-4), None),
    "nominal sensing: resolver, filter, base noise, latency, dropout, failure flags": (
        study_scenario(1).replace(duration=1.0),
        {
            **{k: v for k, v in profile_fields("nominal", 7, 1e-3).items() if k in _PLANT_FIELDS},
            "gear_ratio": (1000.0,) * 7,
            "dropout_channel": "qd[2]",
            "dropout_start": 0.3,
            "dropout_end": 0.35,
            "detection_latency": 0.05,
            "noise_seed": 8,
        },
    ),
    "drive: damping, friction, torque loop, ripple, armature": (
        study_scenario(1).replace(duration=1.0, passive_damping=500.0),
        {
            "friction_coulomb": (30.0,) * 7,
            "friction_static": (40.0,) * 7,
            "friction_viscous": (200.0,) * 7,
            "torque_bandwidth_hz": 100.0,
            "ripple_fraction": 0.01,
            "gear_ratio": (1000.0,) * 7,
            "armature": (100.0,) * 7,
        },
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_loop_is_the_python_loop_bit_for_bit(case):
    sc, change = CASES[case]
    (a, pa, ca, _), (b, pb, cb, _) = _both(sc, change)
    assert a.meta["status"] == "ok"
    _same_trace(a, b)
    # the objects are left in the same state: the next steps agree too
    assert pa.step_count == pb.step_count and pa.t == pb.t and pa.data.time == pb.data.time
    sa, sb = pa.get_state(), pb.get_state()
    for key in sa:
        np.testing.assert_array_equal(sa[key], sb[key], err_msg=key)
    np.testing.assert_array_equal(pa.outputs_vector(), pb.outputs_vector())
    assert ca._steps == cb._steps == sc.n_steps + 1
    ya, yb = pa.outputs(), pb.outputs()
    t = (sc.n_steps + 1) * sc.comm_step
    ta = ca.step(t, ya["q"], ya["qd"], ya["base_quat"], ya["base_omega"], ya["base_vel"])
    tb = cb.step(t, yb["q"], yb["qd"], yb["base_quat"], yb["base_omega"], yb["base_vel"])
    np.testing.assert_array_equal(ta, tb)


def test_a_diverging_run_ends_with_the_same_status_and_trace():
    # a clip far above the rating and a disturbance x40: the state runs away
    sc = study_scenario(1).replace(
        duration=20.0, params={"eta": 1.5, "tau_max": 1e12, "observer_gain": 0.0, **PAPER_LAW}
    )
    sc = sc.replace(dist_amplitude=tuple(40.0 * a for a in sc.dist_amplitude))
    (a, *_), (b, *_) = _both(sc)
    assert a.meta["status"] != "ok"
    _same_trace(a, b)


def _map_watch(verdict):
    rule = M.convergence_rule()

    def make(sc, plant):
        return M.watch_for(sc, rule, verdict, plant.output_slices["q"])

    return make


@pytest.mark.parametrize(
    "key,base,alpha,expect",
    [
        ("t1-aftsmc-0.3", "free-flyer", 1.0, "diverged"),
        ("t1-aftsmc-0.3", "free-flyer", 0.5, "holds"),
        ("t1-tsmc-0.1", "station", 0.7, "cannot hold"),
    ],
)
def test_watch_decides_the_same_inside_the_compiled_loop(key, base, alpha, expect):
    from verification.harness.falsify import scale_disturbance

    rule = M.convergence_rule()
    cell = {"key": key, "observer_gain": 0.0, "shape": "equal", "base": base, "frequency_Hz": 0.2}
    sc1, ref = M.cell_scenario(cell, rule["duration_s"])
    sc = scale_disturbance(sc1, alpha, ref)
    (a, _, _, wa), (b, _, _, wb) = _both(sc, watch=_map_watch(True))
    assert wa.stop == wb.stop == expect
    assert wa.detail == wb.detail and wa.peak_abs_torque_Nm == wb.peak_abs_torque_Nm
    assert a.meta["status"].endswith(f"watch: {expect}: {wa.detail}")
    _same_trace(a, b)
    assert len(a.t) < sc.n_steps + 1  # stopped early


def test_watch_off_the_verdict_stops_on_divergence_only():
    from verification.harness.falsify import scale_disturbance

    rule = M.convergence_rule()
    cell = {"key": "t1-aftsmc-0.3", "observer_gain": 0.0, "shape": "equal", "base": "free-flyer", "frequency_Hz": 0.2}
    sc1, ref = M.cell_scenario(cell, rule["duration_s"])
    (a, _, _, wa), (b, _, _, wb) = _both(scale_disturbance(sc1, 0.5, ref), watch=_map_watch(False))
    assert wa.stop is wb.stop is None and a.meta["status"] == "ok" and len(a.t) == sc1.n_steps + 1
    _same_trace(a, b)
    assert wa.peak_abs_torque_Nm == wb.peak_abs_torque_Nm == np.abs(a["tau"][:-1]).max()


# ------------------------------------------------------------------ numba's caches
_STEPS = """
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from numba.core.registry import CPUDispatcher
import controller_fmu.kernel as CK, plant.kernel as PK
from controller_fmu import ControllerConfig, SwingFailureController
from controller_fmu.flight import PAPER_LAW
PAPER = dict(PAPER_LAW, armature=0.0)
from plant import FreeFloatingPlant, PlantConfig
from plant.hardware import profile_fields
assert CK.__file__.startswith(sys.argv[1]) and PK.__file__.startswith(sys.argv[1]), (CK.__file__, PK.__file__)
CK.warm_up(); PK.warm_up()
# the adapters' per-step kernel calls: the plant's do_step / outputs_vector, the controller's step_into
plant = FreeFloatingPlant()
ctrl = SwingFailureController(ControllerConfig(free_swinging=(True, False, False, False, False, False, False), **PAPER))
sl = plant.output_slices
gather = ctrl.gather_map(np.concatenate([np.arange(sl[b].start, sl[b].stop)
                                          for b in ("q", "qd", "base_quat", "base_omega", "base_vel")]))
omap = ctrl.output_map(observer=True)
row, crow = np.empty(plant.n_outputs), np.empty(omap.size)
for k in range(3):
    ctrl.step_into(k * 1e-3, plant.outputs_vector(row), gather, crow, omap)
    plant.do_step(crow[: ctrl.n], 1e-3)
out = {}
for mod in (CK, PK):
    for name, d in vars(mod).items():
        if isinstance(d, CPUDispatcher) and d.signatures:
            out[f"{mod.__name__}.{name}"] = [len(d.stats.cache_hits), len(d.stats.cache_misses)]
print(json.dumps(out))
"""


def test_a_fresh_process_loads_the_fmu_kernels_from_numba_cache(tmp_path, built):
    """The packages as the FMUs carry them (extracted from the built FMUs, with the numba cache the
    build wrote with ``warm_up``; extraction gives every file a new time, as a host's does): a fresh
    process that warms up and takes the adapters' per-step kernel calls loads every kernel from the
    cache and compiles none."""
    import json
    import subprocess
    import sys
    import zipfile

    for fmu, pkg in ((built.plant, "plant"), (built.controller, "controller_fmu")):
        with zipfile.ZipFile(fmu) as z:
            members = [n for n in z.namelist() if n.startswith(f"resources/{pkg}/")]
            assert any(n.endswith(".nbi") for n in members), f"{fmu} ships no numba cache"
            for n in members:
                target = tmp_path / n[len("resources/") :]
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(z.read(n))
    runs = [
        json.loads(
            subprocess.run(
                [sys.executable, "-c", _STEPS, str(tmp_path)], capture_output=True, text=True, check=True, cwd=tmp_path
            ).stdout
        )
        for _ in range(2)
    ]
    for stats in runs:
        assert "controller_fmu.kernel.full_step_into" in stats and "plant.kernel.publish" in stats, sorted(stats)
        compiled = {name for name, (_hits, misses) in stats.items() if misses}
        assert not compiled, f"compiled instead of loaded from the cache: {sorted(compiled)}"
        assert all(hits for hits, _ in stats.values())


def test_the_early_stop_reads_its_settling_form_off_the_parsed_criterion():
    from verification.cosim.early_stop import settling_form
    from verification.harness.monitors import parse_formula
    from verification.harness.requirements import load_requirements

    crit = load_requirements()[M.CONV_REQ].criterion

    def form(text, signals=None):
        sig = dict(crit.signals) if signals is None else signals
        return settling_form(parse_formula(text, list(sig)).ast.specs[-1], sig)

    got = form(crit.formula)
    assert got is not None and tuple(got) == (20.0, 5.0, 0.5)
    rule = M.convergence_rule()
    assert rule["exact_stop"] and (rule["T_s"], rule["dwell_s"], rule["tol_deg"]) == tuple(got)
    # any other form: no verdict stop
    assert form("eventually[0:20](always[0:5](abs(e_deg) < 0.5))") is None
    assert form("always[0:20](abs(e_deg) <= 0.5)") is None
    assert form("eventually[1:20](always[0:5](abs(e_deg) <= 0.5))") is None
    assert form("eventually[0:20](always[0:5](e_deg <= 0.5))") is None
    assert form(crit.formula, {"e_deg": "passive[*].err"}) is None
