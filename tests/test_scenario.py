"""Scenario files: parsing, units at the edge, validation of bad input (one line naming the field)."""

import dataclasses
import math

import pytest

from verification.errors import FreeswingInputError
from verification.scenario import Scenario, load_scenario, scenario_from_dict


def test_defaults_and_degree_edge():
    sc = scenario_from_dict({"task": 1, "controller": "TSMC", "target_offset_deg": [20, 20]})
    assert sc.failed_joints == (4, 6)
    assert sc.q0[3] == pytest.approx(math.radians(-60))
    # targets are absolute radians inside: q0 + 20 deg
    assert sc.target == pytest.approx((math.radians(-40), math.radians(50)))
    tv = sc.target_vector()
    assert tv[3] == pytest.approx(math.radians(-40)) and tv[0] == sc.q0[0]
    assert sc.n_steps == 30000


def test_plant_kwargs_map_percent_to_scale_and_broadcast():
    sc = scenario_from_dict(
        {
            "task": 1,
            "controller": "AFTSMC",
            "uncertainty": {"link_mass_pct": 20, "link_inertia_pct": [-10] * 8},
            "disturbance": {"amplitude_Nm": 5, "frequency_Hz": 0.2},
        }
    )
    kw = sc.plant_kwargs(8)
    assert kw["link_mass_scale"] == (1.2,) * 8
    assert kw["link_inertia_scale"] == pytest.approx((0.9,) * 8)
    assert kw["dist_amplitude"] == (5.0,) * 7
    assert kw["free_swinging"] == (False, False, False, True, False, True, False)
    with pytest.raises(FreeswingInputError, match="link_inertia_pct.*8 values"):
        sc.plant_kwargs(9)


def test_round_trip_to_dict():
    sc = scenario_from_dict(
        {
            "task": 2,
            "controller": "TSMC",
            "failed_joints": [5],
            "params": {"eta": [1.0, 1.0, 1.0, 1.0], "K_n": 0.5},
            "seed": 3,
        }
    )
    again = scenario_from_dict(sc.to_dict())
    assert again == sc
    assert sc.replace(params={"K_n": 0.2}).param_dict()["K_n"] == 0.2
    assert sc.replace(params={"K_n": 0.2}).param_dict()["eta"] == [1.0] * 4


@pytest.mark.parametrize(
    "d, field",
    [
        ({"task": 3}, "task"),
        ({"controller": "PID"}, "controller"),
        ({"failed_joints": [8]}, "failed_joints"),
        ({"failed_joints": [4, 4]}, "failed_joints"),
        ({"failed_joints": []}, "failed_joints"),
        ({"task": 2, "failed_joints": [4, 6]}, "failed_joints"),
        ({"target_offset_deg": [20]}, "target_offset_deg"),
        ({"target_deg": [1, 2], "target_offset_deg": [1, 2]}, "target_deg"),
        ({"duration_s": -1}, "duration_s"),
        ({"duration_s": "long"}, "duration_s"),
        ({"comm_step_s": 0.001, "plant_step_s": 0.0003}, "plant_step_s"),
        ({"uncertainty": {"link_mass_pct": -100}}, "link_mass_pct"),
        ({"uncertainty": {"mass": 1}}, "uncertainty.mass"),
        ({"disturbance": {"amplitude_Nm": float("nan")}}, "amplitude_Nm"),
        ({"q0_deg": "zero"}, "q0_deg"),
        ({"colour": "red"}, "colour"),
        ({"params": 3}, "params"),
    ],
)
def test_bad_input_names_the_field(d, field):
    with pytest.raises(FreeswingInputError) as ei:
        scenario_from_dict(d, where="x.toml")
    msg = str(ei.value)
    assert "x.toml" in msg and field in msg and "\n" not in msg


def test_file_errors(tmp_path):
    with pytest.raises(FreeswingInputError, match="not found"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("task = = 1\n")
    with pytest.raises(FreeswingInputError, match="not valid TOML"):
        load_scenario(bad)
    good = tmp_path / "good.toml"
    good.write_text('task = 1\ncontroller = "TSMC"\nduration_s = 2.0\n')
    assert load_scenario(good) == Scenario(
        task=1, controller="TSMC", name="good", duration=2.0, target=scenario_from_dict({}).target
    )


# ------------------------------------------------------------------ checked against the objects
@pytest.mark.parametrize(
    "d, field, allowed",
    [
        ({"params": {"eta": -1}}, "params.eta", "> 0"),
        ({"params": {"eta": 0}}, "params.eta", "> 0"),
        ({"params": {"P": 5, "Q": 3}}, "params.P", "must be < Q (got P=5, Q=3)"),
        ({"params": {"Q": 3}}, "params.Q", "P must be < Q"),
        ({"params": {"P": 4}}, "params.P", "odd"),
        ({"params": {"theta_init": "x"}}, "params.theta_init", "zero, prior"),
        ({"params": {"eta": [1.0, 2.0, 3.0]}}, "params.eta", "allowed: 1 or 2"),
        ({"params": {"nope": 1}}, "params.nope", "allowed: K_n"),
        ({"params": {"task": 2}}, "params.task", "set by the scenario's field 'task'"),
        ({"params": {"free_swinging": [True] * 7}}, "params.free_swinging", "'failed_joints'"),
        ({"failed_joints": [1, 2, 3, 4, 5, 6]}, "failed_joints", "at most 1 controlled variables"),
        ({"failed_joints": [1, 2, 4, 6]}, "failed_joints", "leaves 3 active joints for 4"),
        ({"q0_deg": [0.0] * 6}, "q0_deg", "allowed: 7"),
        ({"qd0_deg_s": [0.0] * 6}, "qd0_deg_s", None),
        ({"comm_step_s": 2.0, "plant_step_s": 2.0}, "plant_step_s", "(0, 1]"),
        ({"model_file": "/nonexistent/arm.xml"}, "model_file", "does not exist"),
        ({"disturbance": {"amplitude_Nm": [1.0, 2.0]}}, "disturbance.amplitude_Nm", "one value or 7"),
        ({"uncertainty": {"link_mass_pct": [1.0] * 7}}, "uncertainty.link_mass_pct", "one value or 8"),
    ],
)
def test_values_the_plant_or_controller_reject_name_the_scenario_field(d, field, allowed):
    with pytest.raises(FreeswingInputError) as ei:
        scenario_from_dict(dict({"task": 1}, **d), where="x.toml")
    msg = str(ei.value)
    assert msg.startswith("x.toml: ") and f"'{field}'" in msg and "\n" not in msg
    if allowed is not None:
        assert allowed in msg


def test_every_controller_config_field_is_a_params_key_at_its_default():
    """The allowed [params] keys come from ControllerConfig itself (no hand-kept list)."""
    from controller_fmu import ControllerConfig

    owned = {"mode", "task", "model_file", "free_swinging", "target", "control_step", "armature"}
    fields = [f for f in dataclasses.fields(ControllerConfig) if f.name not in owned]
    assert len(fields) >= 20
    for f in fields:
        v = list(f.default) if isinstance(f.default, tuple) else f.default
        sc = scenario_from_dict({"task": 1, "params": {f.name: v}}, where="x.toml")
        assert sc.param_dict()[f.name] == v


def test_a_field_added_to_controller_config_is_accepted_without_an_edit(monkeypatch):
    import controller_fmu
    from controller_fmu import ControllerError

    @dataclasses.dataclass(frozen=True)
    class Extended(controller_fmu.ControllerConfig):
        future_gain: float = 1.0

        def __post_init__(self):
            super().__post_init__()
            if not self.future_gain > 0:
                raise ControllerError(f"future_gain must be > 0 (got {self.future_gain!r})")

    with pytest.raises(FreeswingInputError, match="unknown field 'params.future_gain'"):
        scenario_from_dict({"params": {"future_gain": 2.0}}, where="x.toml")
    monkeypatch.setattr(controller_fmu, "ControllerConfig", Extended)
    assert scenario_from_dict({"params": {"future_gain": 2.0}}).param_dict() == {"future_gain": 2.0}
    with pytest.raises(FreeswingInputError, match=r"'params.future_gain': must be > 0 \(got -1"):
        scenario_from_dict({"params": {"future_gain": -1.0}}, where="x.toml")


def test_trace_size_limit():
    from verification.scenario import MAX_TRACE_BYTES
    from verification.scenario_check import trace_bytes, trace_signal_count

    cols = trace_signal_count(7, 2)
    # the columns of a recorded trace: time + every signal's columns
    tr = _short_inprocess_trace()
    assert cols == 1 + sum(a.shape[1] for a in tr.signals.values())
    longest = (MAX_TRACE_BYTES / (cols * 8) - 1) * 1e-3  # s at a 1 ms step
    ok = scenario_from_dict({"duration_s": math.floor(longest)}, where="x.toml")
    assert trace_bytes(ok) <= MAX_TRACE_BYTES
    with pytest.raises(FreeswingInputError) as ei:
        scenario_from_dict({"duration_s": math.ceil(longest)}, where="x.toml")
    msg = str(ei.value)
    assert "'duration_s'" in msg and "allowed: at most 2 GiB" in msg and f"<= {longest:.6g} s" in msg
    with pytest.raises(FreeswingInputError, match="'duration_s'.*GiB"):
        scenario_from_dict({"duration_s": 1e9}, where="x.toml")
    # a task-2 run records more columns per sample, so its limit is shorter
    assert trace_signal_count(7, 4) > cols


def test_plant_kwargs_name_the_origin():
    sc = scenario_from_dict({"disturbance": {"amplitude_Nm": 1.0}})
    with pytest.raises(FreeswingInputError, match=r"^f\.toml: field 'uncertainty\.link_mass_pct' has 8 values"):
        dataclasses.replace(sc, link_mass_pct=(1.0,) * 8).plant_kwargs(9, where="f.toml")


def _short_inprocess_trace():
    from verification.cosim.inprocess import run_inprocess

    return run_inprocess(scenario_from_dict({"duration_s": 0.002}, where="x.toml"))


def test_hardware_table_maps_to_the_plant_with_explicit_values_over_the_profile():
    from plant import PlantConfig
    from verification.scenario import scenario_from_dict

    sc = scenario_from_dict(
        {
            "task": 1,
            "controller": "AFTSMC",
            "hardware": {"hardware_profile": "nominal", "resolver_bits": 16, "friction_coulomb": 50.0},
            "arm": {"gear_ratio": 1000},
        }
    )
    cfg = PlantConfig(**sc.plant_kwargs(8)).resolved(7, 8)
    assert cfg.resolver_bits == 16 and cfg.latency_steps == 2 and cfg.gear_ratio == (1000.0,) * 7
    # explicit friction wins over the profile's 5 % of 2332 N.m; the profile's torque loop stays
    assert cfg.friction_coulomb == (50.0,) * 7 and cfg.torque_bandwidth_hz == 100.0
    assert sc.to_dict()["hardware"]["hardware_profile"] == "nominal"
    assert "hardware" not in scenario_from_dict({"task": 1, "controller": "AFTSMC"}).to_dict()


@pytest.mark.parametrize(
    "table, msg",
    [
        ({"resolver_bits": 40}, "field 'hardware.resolver_bits': must be an integer in 1..32"),
        ({"hardware_profile": "flight"}, "field 'hardware.hardware_profile': must be one of ideal, optimistic"),
        ({"rate_filter_hz": -1.0}, "field 'hardware.rate_filter_hz': must be a number > 0 Hz"),
        ({"latency_steps": 1.5}, "field 'hardware.latency_steps': must be a whole number of plant steps"),
        ({"torque_bandwidth_hz": -5.0}, "field 'hardware.torque_bandwidth_hz'"),
        ({"friction_coulomb": [1.0, 2.0]}, "field 'hardware.friction_coulomb' has 2 values; allowed: one value or 7"),
        ({"dropout_channel": "qd[9]"}, "field 'hardware.dropout_channel': index of qd must be in 1..7"),
        ({"bits": 3}, "unknown field 'hardware.bits'"),
    ],
)
def test_bad_hardware_values_are_one_line_input_errors(table, msg):
    from verification.errors import FreeswingInputError
    from verification.scenario import scenario_from_dict

    with pytest.raises(FreeswingInputError) as e:
        scenario_from_dict({"task": 1, "controller": "AFTSMC", "hardware": table})
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_arm_table_sets_truth_and_nominal_armature_with_its_own_uncertainty():
    from controller_fmu import ControllerConfig
    from plant import PlantConfig
    from verification.scenario import scenario_from_dict

    sc = scenario_from_dict(
        {"task": 1, "controller": "AFTSMC", "arm": {"preset": "flight"}, "uncertainty": {"armature_pct": -20.0}}
    )
    cfg = PlantConfig(**sc.plant_kwargs(8)).resolved(7, 8)
    assert cfg.armature == pytest.approx((80.0,) * 7, abs=1e-12) and cfg.gear_ratio == (1000.0,) * 7
    ctrl = ControllerConfig(**sc.controller_kwargs())
    assert ctrl.armature == (100.0,) * 7  # the nominal model: the arm's value, without the truth's error
    back = scenario_from_dict(sc.to_dict())
    assert back.armature == sc.armature and back.armature_pct == -20.0 and back.gear_ratio == sc.gear_ratio
    # explicit fields win over the preset; the paper's arm adds nothing to the dict
    sc2 = scenario_from_dict({"task": 1, "arm": {"preset": "flight", "armature_kgm2": [1.0] * 7}})
    assert sc2.armature == (1.0,) * 7 and sc2.gear_ratio == 1000.0
    assert "arm" not in scenario_from_dict({"task": 1}).to_dict()


@pytest.mark.parametrize(
    "arm, msg",
    [
        ({"preset": "ssrms"}, "field 'arm.preset' is 'ssrms'; allowed: paper, flight"),
        ({"gear_ratio": 0.0}, "field 'arm.gear_ratio' is 0.0; allowed: > 0"),
        ({"armature_kgm2": -1.0}, "field 'arm.armature_kgm2' is -1.0; allowed: >= 0 kg.m^2"),
        ({"armature_kgm2": [1.0, 2.0]}, "field 'arm.armature_kgm2' has 2 values; allowed: one value or 7"),
        ({"rotor": 1.0}, "unknown field 'arm.rotor'"),
    ],
)
def test_bad_arm_values_are_one_line_input_errors(arm, msg):
    from verification.errors import FreeswingInputError
    from verification.scenario import scenario_from_dict

    with pytest.raises(FreeswingInputError) as ei:
        sc = scenario_from_dict({"task": 1, "arm": arm}, where="a.toml")
        sc.plant_kwargs(8, where="a.toml")
    assert msg in str(ei.value) and "\n" not in str(ei.value)
