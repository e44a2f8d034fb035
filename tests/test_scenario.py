"""Scenario files: parsing, units at the edge, validation of bad input (one line naming the field)."""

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
    sc = scenario_from_dict({"task": 1, "controller": "AFTSMC",
                             "uncertainty": {"link_mass_pct": 20, "link_inertia_pct": [-10] * 8},
                             "disturbance": {"amplitude_Nm": 5, "frequency_Hz": 0.2}})
    kw = sc.plant_kwargs(8)
    assert kw["link_mass_scale"] == (1.2,) * 8
    assert kw["link_inertia_scale"] == pytest.approx((0.9,) * 8)
    assert kw["dist_amplitude"] == (5.0,) * 7
    assert kw["free_swinging"] == (False, False, False, True, False, True, False)
    with pytest.raises(FreeswingInputError, match="link_inertia_pct.*8 values"):
        sc.plant_kwargs(9)


def test_round_trip_to_dict():
    sc = scenario_from_dict({"task": 2, "controller": "TSMC", "failed_joints": [5],
                             "params": {"eta": [1.0, 1.0, 1.0, 1.0], "K_n": 0.5}, "seed": 3})
    again = scenario_from_dict(sc.to_dict())
    assert again == sc
    assert sc.replace(params={"K_n": 0.2}).param_dict()["K_n"] == 0.2
    assert sc.replace(params={"K_n": 0.2}).param_dict()["eta"] == [1.0] * 4


@pytest.mark.parametrize("d, field", [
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
])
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
    assert load_scenario(good) == Scenario(task=1, controller="TSMC", name="good", duration=2.0,
                                           target=scenario_from_dict({}).target)
