"""``freeswing build`` and ``freeswing simulate`` through the CLI entry point."""

import json

import pytest
from fmu_fixtures import built

from verification.cli import main
from verification.errors import EXIT_DIVERGED

pytestmark = pytest.mark.req("FMU-CMP-001")

SCENARIO = """
name = "cli-short"
task = 1
controller = "AFTSMC"
duration_s = 0.3
failed_joints = [4, 6]
target_offset_deg = [20.0, 20.0]
[params]
eta = 0.3
"""


def test_build_writes_the_fmus_and_the_ssp(built, tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path / "b")]) == 0
    for name in ("FreeFloatingManipulator.fmu", "SwingFailureController.fmu", "freeswing.ssp"):
        assert (tmp_path / "b" / name).read_bytes() == built.files[name].read_bytes()
    assert "no problems" in capsys.readouterr().out


def test_simulate_writes_trace_summary_and_plots(built, tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    out = tmp_path / "run"
    assert main(["simulate", str(sc), "--out", str(out), "--fmu-dir", str(built.directory)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["samples"] == 301
    assert summary["peak_abs_torque_Nm"] > 0
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "q[4]" in header and "tau[1]" in header
    for png in ("passive_joints.png", "torques.png", "sliding.png", "base_attitude.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_simulate_of_a_diverging_system_is_exit_4_with_its_outputs(built, tmp_path, capsys):
    """A stiff, unclipped setting diverges in the first steps: the plant FMU discards the step, the
    run ends there, the outputs are written and the exit code is the divergence code (not 2)."""
    sc = tmp_path / "s.toml"
    sc.write_text(
        SCENARIO.replace(
            "eta = 0.3",
            'eta = 0.3\ntau_max = 1e300\nk = 1e12\nreference_profile = "step"\njoint_rate_limit = 0.0\n'
            'observer_rate_limit = 0.0\nobserver_filter_hz = 0.0\nangle_estimate = "measured"',
        ).replace("0.3\nfailed", "0.05\nfailed")
    )
    out = tmp_path / "run"
    assert main(["simulate", str(sc), "--out", str(out), "--fmu-dir", str(built.directory)]) == EXIT_DIVERGED == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"].startswith("discard: plant fmi2DoStep") and "diverged" in summary["status"]
    assert 0 < summary["samples"] < 51
    assert "status discard" in capsys.readouterr().out


def test_simulate_bad_input_is_exit_2(built, tmp_path, capsys):
    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["simulate", str(sc), "--fmu-dir", str(empty), "--out", str(tmp_path / "o")]) == 2
    assert "FreeFloatingManipulator.fmu not found" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.replace("eta = 0.3", "eta = 0.3\nnot_a_gain = 1.0"))
    assert main(["simulate", str(bad), "--fmu-dir", str(built.directory), "--out", str(tmp_path / "o")]) == 2
    assert "not_a_gain" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # nothing half-written
