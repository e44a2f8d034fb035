"""A communication step too long for the default observer gain, through ``freeswing simulate``.

The message names the scenario field at fault (``comm_step_s``, not a ``[params]`` entry the
scenario may or may not set) and the longest step the default gain allows, from the stability
bound ``K_O h <= 1`` of the discrete observer: 1 / (20 pi 1/s) = 15.9 ms. One line, exit 2, no
FMU built or run.
"""

import math

import pytest

from verification import cli

#: the flight gain K_O = 2 pi 10 Hz (the observer's corner a decade above 1 Hz), 1/s
K_O = 2.0 * math.pi * 10.0
H_MAX_MS = 1e3 / K_O  # the bound K_O h <= 1, ms


@pytest.fixture
def no_fmus(monkeypatch):
    from verification.cosim import simulate as cosim
    from verification.fmu import build as fmu_build

    def forbidden(*a, **k):
        raise AssertionError("an FMU was built or run for a scenario that should have been rejected")

    monkeypatch.setattr(fmu_build, "build_fmus", forbidden)
    monkeypatch.setattr(cosim, "resolve_fmus", forbidden)
    monkeypatch.setattr(cosim, "run_cosim", forbidden)


def _simulate(tmp_path, capsys, text):
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    rc = cli.main(["simulate", str(path), "--out", str(tmp_path / "out")])
    cap = capsys.readouterr()
    return rc, cap, path


@pytest.mark.parametrize("extra", ["", "[params]\nP = 7\nQ = 9\n", "[params]\neta = 0.3\n"])
def test_comm_step_too_long_for_the_default_gain(extra, tmp_path, capsys, no_fmus):
    text = 'name = "slow"\ntask = 1\ncontroller = "AFTSMC"\ncomm_step_s = 0.02\nplant_step_s = 0.001\n' + extra
    rc, cap, path = _simulate(tmp_path, capsys, text)
    assert rc == 2
    assert cap.out == ""
    lines = cap.err.splitlines()
    assert len(lines) == 1, cap.err
    line = lines[0]
    assert "Traceback" not in cap.err
    assert line.startswith(f"freeswing simulate: error: {path}: field 'comm_step_s'")
    assert "params." not in line.split("allowed:")[0]  # no [params] entry blamed
    assert f"K_O = {K_O:.4g} 1/s" in line
    assert f"comm_step_s <= {H_MAX_MS:.3g} ms" in line
    assert "15.9 ms" in line  # the known answer
    assert "(K_O h <= 1)" in line
    assert not (tmp_path / "out").exists()


def test_an_explicit_gain_is_its_own_field(tmp_path, capsys, no_fmus):
    text = "task = 1\ncomm_step_s = 0.02\nplant_step_s = 0.001\n[params]\nobserver_gain = 60.0\n"
    rc, cap, _ = _simulate(tmp_path, capsys, text)
    assert rc == 2
    assert "field 'params.observer_gain'" in cap.err


@pytest.mark.parametrize("step", [0.005, 0.01, 0.015])
def test_steps_within_the_bound_pass_the_check(step):
    from verification.scenario import Scenario
    from verification.scenario_check import check_scenario

    assert step * K_O <= 1.0
    check_scenario(Scenario(task=1, controller="AFTSMC", comm_step=step, plant_step=0.001, duration=1.0), "scenario")
