"""Bad scenario input through ``freeswing simulate``: one clear line, exit 2, no traceback.

Every case must fail in the scenario check, before any FMU is built or instantiated: the
in-process runs replace the build and the co-simulation by functions that fail the test; the
subprocess runs point the FMU cache at a regular file, so a build would crash instead of exit 2.
No output folder is left behind: a new ``--out`` does not appear, an existing one is untouched.
The other codes of the exit-code map sit beside them: an internal error is 3, a diverged plant 4.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from verification import cli

ROOT = Path(__file__).resolve().parents[1]

#: case -> (scenario file text, or None for a missing file; what the message must name)
CASES = {
    "unknown-joint-9": ("task = 1\nfailed_joints = [9]\n", "'failed_joints'"),
    "mass-minus-150-pct": ("task = 1\n[uncertainty]\nlink_mass_pct = -150.0\n", "'uncertainty.link_mass_pct'"),
    "broken-toml": ("task = = 1\n", "not valid TOML"),
    "task-3": ("task = 3\n", "'task'"),
    "missing-file": (None, "not found"),
    "comm-step-not-multiple": ("task = 1\ncomm_step_s = 0.001\nplant_step_s = 0.0003\n", "'plant_step_s'"),
    "eta-negative": ("task = 1\n[params]\neta = -1\n", "'params.eta'"),
    "eta-zero": ("task = 1\n[params]\neta = 0\n", "'params.eta'"),
    "P5-Q3": ("task = 1\n[params]\nP = 5\nQ = 3\n", "'params.P'"),
    "Q-below-default-P": ("task = 1\n[params]\nQ = 3\n", "'params.Q'"),
    "six-failed-joints": ("task = 1\nfailed_joints = [1, 2, 3, 4, 5, 6]\n", "'failed_joints'"),
    "infeasible-set": ("task = 1\nfailed_joints = [2, 3]\n", "task 1 with joints 2, 3 failed is infeasible"),
    "duration-1e9": ("task = 1\nduration_s = 1e9\n", "'duration_s'"),
    "comm-step-tiny": ("task = 1\ncomm_step_s = 1e-9\nplant_step_s = 1e-9\n", "'duration_s'"),
    "unknown-param": ("task = 1\n[params]\nfoo = 1.0\n", "'params.foo'"),
    "param-set-by-scenario": ("task = 1\n[params]\ncontrol_step = 0.002\n", "'params.control_step'"),
    "wrong-type-param": ('task = 1\n[params]\neta = "fast"\n', "'params.eta'"),
    "wrong-type-field": ('task = 1\nduration_s = "ten"\n', "'duration_s'"),
    "eta-three-values": ("task = 1\n[params]\neta = [1.0, 2.0, 3.0]\n", "'params.eta'"),
    "q0-six-values": ("task = 1\nq0_deg = [0, 30, 30, -60, 30, 30]\n", "'q0_deg'"),
    "plant-step-above-1s": ("task = 1\ncomm_step_s = 2.0\nplant_step_s = 2.0\n", "'plant_step_s'"),
}
#: the cases also run as a real subprocess of ``python -m verification.cli``
SUBPROCESS_CASES = (
    "broken-toml",
    "missing-file",
    "eta-negative",
    "eta-zero",
    "six-failed-joints",
    "duration-1e9",
    "unknown-param",
)


def _scenario(tmp_path: Path, case: str) -> Path:
    text, _ = CASES[case]
    path = tmp_path / f"{case}.toml"
    if text is not None:
        path.write_text(text)
    return path


def _output_dirs(tmp_path: Path):
    """A new output folder (must stay absent) and an existing one with a file (must stay as is)."""
    fresh = tmp_path / "out" / "new"
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "trace.csv").write_text("time\n0.0\n")
    return fresh, kept


def _assert_untouched(tmp_path: Path, fresh: Path, kept: Path):
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in kept.iterdir()) == ["trace.csv"]
    assert (kept / "trace.csv").read_text() == "time\n0.0\n"
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())


def _assert_one_clear_line(err: str, case: str, path: Path):
    lines = err.splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert "Traceback" not in err
    assert line.startswith("freeswing simulate: error: ")
    assert str(path) in line
    assert CASES[case][1] in line
    # no FMU internals in the message
    assert ".fmu" not in line and "fmi2" not in line and "[1]" not in line


@pytest.fixture
def no_fmus(monkeypatch):
    """Building, resolving or running FMUs fails the test."""
    from verification.cosim import simulate as cosim
    from verification.fmu import build as fmu_build

    def forbidden(*a, **k):
        raise AssertionError("an FMU was built or run for a scenario that should have been rejected")

    monkeypatch.setattr(fmu_build, "build_fmus", forbidden)
    monkeypatch.setattr(cosim, "resolve_fmus", forbidden)
    monkeypatch.setattr(cosim, "run_cosim", forbidden)


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_in_process(case, tmp_path, capsys, no_fmus):
    path = _scenario(tmp_path, case)
    fresh, kept = _output_dirs(tmp_path)
    for out in (fresh, kept):
        rc = cli.main(["simulate", str(path), "--out", str(out)])
        cap = capsys.readouterr()
        assert rc == 2
        assert cap.out == ""
        _assert_one_clear_line(cap.err, case, path)
    _assert_untouched(tmp_path, fresh, kept)


@pytest.mark.parametrize("case", SUBPROCESS_CASES)
def test_bad_scenario_subprocess(case, tmp_path):
    path = _scenario(tmp_path, case)
    fresh, kept = _output_dirs(tmp_path)
    not_a_dir = tmp_path / "cache-is-a-file"
    not_a_dir.write_text("")
    env = dict(os.environ, FREESWING_CACHE_DIR=str(not_a_dir))
    for out in (fresh, kept):
        cmd = [sys.executable, "-m", "verification.cli", "simulate", str(path), "--out", str(out)]
        r = subprocess.run(cmd, check=False, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, r.stderr
        assert r.stdout == ""
        _assert_one_clear_line(r.stderr, case, path)
    assert not_a_dir.read_text() == ""
    _assert_untouched(tmp_path, fresh, kept)


def test_catalogue_covers_the_required_cases():
    required = {
        "unknown-joint-9",
        "mass-minus-150-pct",
        "broken-toml",
        "task-3",
        "missing-file",
        "comm-step-not-multiple",
        "eta-negative",
        "eta-zero",
        "P5-Q3",
        "six-failed-joints",
        "duration-1e9",
        "unknown-param",
        "wrong-type-param",
        "wrong-type-field",
    }
    assert required <= set(CASES)
    assert set(SUBPROCESS_CASES) <= set(CASES)


# ----------------------------------------------------------------------------- the other exit codes
def _simulate_raising(monkeypatch, exc):
    """``freeswing simulate`` whose run raises ``exc`` once the scenario has been read."""
    from verification.cosim import simulate as cosim

    def run(*a, **k):
        raise exc

    monkeypatch.setattr(cosim, "resolve_fmus", lambda *a, **k: None)
    monkeypatch.setattr(cosim, "run_cosim", run)


def test_an_internal_error_is_exit_3_with_one_line(tmp_path, capsys, monkeypatch):
    from verification.errors import EXIT_INTERNAL, InternalError

    path = tmp_path / "ok.toml"
    path.write_text("task = 1\n")
    _simulate_raising(monkeypatch, InternalError("check CTL-X-001 raised ZeroDivisionError: division by zero"))
    rc = cli.main(["simulate", str(path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == EXIT_INTERNAL == 3
    assert err.splitlines() == [
        "freeswing simulate: internal error (a bug in freeswing): check CTL-X-001 raised ZeroDivisionError: "
        "division by zero"
    ]
    assert not (tmp_path / "o").exists()


def test_a_diverged_plant_is_exit_4_not_bad_input(tmp_path, capsys, monkeypatch):
    from plant.errors import PlantDivergedError, PlantError
    from verification.errors import EXIT_DIVERGED

    path = tmp_path / "ok.toml"
    path.write_text("task = 1\n")
    _simulate_raising(monkeypatch, PlantDivergedError("state: simulation diverged (non-finite state) before t = 1 s"))
    rc = cli.main(["simulate", str(path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == EXIT_DIVERGED == 4
    assert err.splitlines() == [
        "freeswing simulate: the simulated system diverged: "
        "state: simulation diverged (non-finite state) before t = 1 s"
    ]
    # any other plant error is still bad input
    _simulate_raising(monkeypatch, PlantError("step_size: must be a finite number in (0, 1] s, got 2"))
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("freeswing simulate: error: step_size:")


def test_the_exit_code_map():
    from controller_fmu.errors import ControllerError
    from plant.errors import PlantDivergedError, PlantError
    from verification.cosim.fmi import CosimError, CosimInitError, FmiStatusError
    from verification.errors import FreeswingError, FreeswingInputError, InternalError, exit_code

    assert exit_code(FreeswingInputError("x")) == 2
    assert exit_code(CosimInitError("x")) == 2
    assert exit_code(PlantError("x")) == 2
    assert exit_code(ControllerError("x")) == 2
    assert exit_code(PlantDivergedError("x")) == 4
    assert exit_code(InternalError("x")) == 3
    assert exit_code(KeyboardInterrupt()) == 130
    assert exit_code(ZeroDivisionError()) is None  # a bug outside our classes: re-raised with its traceback
    # the root is the root: the co-simulation's errors derive from it too
    for cls in (FreeswingInputError, InternalError, CosimError, CosimInitError, FmiStatusError):
        assert issubclass(cls, FreeswingError), cls
    assert exit_code(CosimError("x")) is None and exit_code(FmiStatusError("p", "fmi2DoStep", 3, "m")) is None
