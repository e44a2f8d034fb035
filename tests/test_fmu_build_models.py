"""The arms in models/ as FMUs: ``freeswing build --model`` builds each once per session (the build
cache reuses the compiled numba code: seconds after the default build), both FMUs pass ``fmpy
validate``, and ``freeswing simulate`` flies task 1 of the flight configuration on each (the
controller's defaults: AFTSMC, eta = 0.3, the observer at its flight gain, the rate-limited path
at the arm's own joint-rate limit) on the arm's drives (its ``[arm]`` table beside the model, read
back from the build's output by the scenario), from the home pose, the build's default failed
joints to +20 deg, 20 s. Task 2 is rejected before
any run by the feasibility check (tests/test_arm_models.py holds its bound).

Each simulation runs in a fresh process: a process runs the FMUs of one arm build (docs/arms.md).
"""

import json
import math
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import mujoco
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from verification import cli
from verification.arm import read_arm
from verification.arm.drives import read_drives
from verification.fmu.build import ARM_DOC, ARM_PNG, CONTROLLER_FMU, PLANT_FMU
from verification.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
#: arm file, joints, failed joints of the build's task 1, bodies incl. the base
ARMS = {
    "shuttle_rms6": (ROOT / "models" / "shuttle_rms6.urdf", 6, (3, 5), 7),
    "freeflyer7": (ROOT / "models" / "freeflyer7.xml", 7, (4, 6), 8),
}


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """Each arm built once with the command line; name -> (output directory, printed report)."""
    out = {}
    for name, (path, *_) in ARMS.items():
        d = tmp_path_factory.mktemp(name) / "fmus"
        res = subprocess.run(
            [sys.executable, "-c", "import sys; from verification import cli; sys.exit(cli.main(sys.argv[1:]))"]
            + ["build", "--model", str(path), "--out", str(d)],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        assert res.returncode == 0, res.stderr[-2000:]
        out[name] = (d, res.stdout)
    return out


def _count(md, base):
    return sum(v.name.startswith(f"{base}[") for v in md.modelVariables)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ARMS))
def test_each_arm_builds_and_both_fmus_validate(builds, name):
    path, n, failed, bodies = ARMS[name]
    d, report = builds[name]
    assert re.search(r"freeswing build: (built|from the cache) in [\d.]+ s", report)
    assert report.count("fmpy validate: no problems") == 2
    for fmu in (d / PLANT_FMU, d / CONTROLLER_FMU):
        assert validate_fmu(str(fmu)) == []
    p = read_model_description(str(d / PLANT_FMU))
    c = read_model_description(str(d / CONTROLLER_FMU))
    assert (_count(p, "q"), _count(p, "tau"), _count(p, "link_mass_scale")) == (n, n, bodies)
    assert (_count(c, "q"), _count(c, "free_swinging")) == (n, n) and _count(c, "s") == 4  # J_MAX(6) = J_MAX(7)
    start = {v.name: v.start for v in c.modelVariables if v.name.startswith("free_swinging[")}
    assert [k for k, v in start.items() if v in ("true", True)] == [f"free_swinging[{j}]" for j in failed]
    mjcf = read_arm(path).mjcf
    assert (d / f"{name}.xml").read_text() == mjcf
    with zipfile.ZipFile(d / PLANT_FMU) as z:
        assert z.read(f"resources/plant/models/{name}.xml").decode() == mjcf
    page = (d / ARM_DOC).read_text()
    assert all(j.name in page for j in read_arm(path).table.joints)
    assert (d / ARM_PNG).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the arm's [arm] table: no warning (every value given by the table or the file), its numbers
    # the FMUs' defaults, on the page and in the manifest
    drives = _drives(path)
    assert "warning" not in report and "Drives and ratings" in page and "Warning" not in page
    ps = {v.name: float(v.start) for v in p.modelVariables if v.start is not None and v.type == "Real"}
    cs = {v.name: float(v.start) for v in c.modelVariables if v.start is not None and v.type == "Real"}
    for j in range(n):
        assert ps[f"armature[{j + 1}]"] == cs[f"armature[{j + 1}]"] == drives.armature_kgm2[j]
        assert ps[f"gear_ratio[{j + 1}]"] == drives.gear_ratio[j]
        assert cs[f"tau_max[{j + 1}]"] == pytest.approx(drives.torque_rating_Nm[j] * 1e4 / 2332.0, rel=1e-3)
    assert cs["joint_rate_limit"] == min(drives.rate_limit_rad_s)
    assert cs["observer_rate_limit"] == pytest.approx(0.8 * min(drives.torque_rating_Nm), abs=0.05)
    with zipfile.ZipFile(d / PLANT_FMU) as z:
        manifest = json.loads(z.read("resources/plant/models/default.json"))
    assert manifest["drives"]["gear_ratio"] == list(drives.gear_ratio) and manifest["drives"]["warnings"] == []


def _drives(path):
    joints = read_arm(path).table.joints
    drives, problems = read_drives(path, [j.name for j in joints], [(j.effort, j.velocity) for j in joints])
    assert problems == []
    return drives


def _scenario(tmp_path, name, builds, task=1, failed=None):
    _, n, default_failed, _ = ARMS[name]
    failed = failed or default_failed
    zeros = ", ".join(["0.0"] * n)
    toml = tmp_path / f"{name}-task{task}.toml"
    toml.write_text(
        f'name = "{name}-task{task}"\ntask = {task}\ncontroller = "AFTSMC"\n'
        f'model_file = "{(builds[name][0] / f"{name}.xml").as_posix()}"\nduration_s = 20.0\n'
        f"q0_deg = [{zeros}]\nqd0_deg_s = [{zeros}]\nfailed_joints = {list(failed)}\n"
        f"target_offset_deg = {[20.0] * len(failed)}\n\n[params]\neta = 0.3\nobserver_gain = 62.8\n"
    )
    return toml


def _trace(path):
    head = path.open().readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {h: data[:, i] for i, h in enumerate(head)}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ARMS))
def test_task_1_of_the_flight_configuration_flies_on_each_arm(builds, name, tmp_path):
    """Feasible before the run (needed time well inside the deadline at the arm's rate limit), then:
    both failed joints at +20 deg (final error below 1e-5 deg after 20 s), every active joint torque
    within the arm's own effort rating and every active joint rate within its own rate limit."""
    path, n, failed, _ = ARMS[name]
    out = tmp_path / "sim"
    res = subprocess.run(
        [sys.executable, "-c", "import sys; from verification import cli; sys.exit(cli.main(sys.argv[1:]))"]
        + ["simulate", str(_scenario(tmp_path, name, builds)), "--out", str(out), "--fmu-dir", str(builds[name][0])],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["feasibility"]["feasible"] is True
    assert s["feasibility"]["needed_s"] < 0.5 * s["feasibility"]["deadline_s"]
    assert s["final_abs_err_deg"] < 1e-5
    tr = _trace(out / "trace.csv")
    for j in failed:
        assert math.degrees(tr[f"q[{j}]"][-1] - tr[f"q[{j}]"][0]) == pytest.approx(20.0, abs=1e-5)
    drives = _drives(path)
    # the deadline is the rule's at the arm's own (slowest) rate limit: 4 x 20 deg / limit
    assert s["feasibility"]["deadline_s"] == pytest.approx(4 * math.radians(20.0) / min(drives.rate_limit_rad_s))
    active = [j for j in range(1, n + 1) if j not in failed]
    for j in active:
        assert np.abs(tr[f"tau[{j}]"]).max() <= drives.torque_rating_Nm[j - 1]
        assert np.abs(tr[f"qd[{j}]"]).max() <= min(drives.rate_limit_rad_s)
    assert s["peak_abs_torque_Nm"] == pytest.approx(max(np.abs(tr[f"tau[{j}]"]).max() for j in active))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ARMS))
def test_task_2_is_rejected_before_any_run(builds, name, tmp_path, capsys):
    out = tmp_path / "sim2"
    rc = cli.main(
        ["simulate", str(_scenario(tmp_path, name, builds, task=2, failed=(5,))), "--out", str(out)]
        + ["--fmu-dir", str(builds[name][0])]
    )
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists() and len(err.strip().splitlines()) == 1
    assert "task 2 with joints 5 failed is infeasible" in err and "sigma_min" in err


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ARMS))
def test_a_scenario_names_the_build_folder_and_the_joints(builds, name):
    """`model_file` = the build's folder runs on the MJCF in it with its resolved [arm] table; the
    failed joints by the arm's names are the build's numbered ones; the URDF or MJCF itself gives
    the same model text and drives."""
    path, n, failed, _ = ARMS[name]
    folder = builds[name][0]
    names = [j.name for j in read_arm(path).table.joints]
    d = {"task": 1, "q0_deg": [0.0] * n, "failed_joints": [names[j - 1] for j in failed]}
    sc = scenario_from_dict(dict(d, model_file=str(folder)), where="b.toml")
    assert sc.model_file == str(folder / f"{name}.xml") and sc.failed_joints == failed
    direct = scenario_from_dict(dict(d, model_file=str(path)), where="b.toml")
    a, b = (mujoco.MjModel.from_xml_path(s.model_file) for s in (direct, sc))
    for field in ("body_mass", "body_inertia", "body_pos", "jnt_axis", "qpos0"):
        assert np.allclose(getattr(a, field), getattr(b, field), rtol=1e-12, atol=1e-12), field
    assert (direct.armature, direct.gear_ratio) == (sc.armature, sc.gear_ratio)


@pytest.mark.slow
def test_simulate_without_fmu_dir_runs_on_the_fmus_built_for_the_scenarios_urdf(builds, tmp_path):
    """`model_file` = the URDF itself and no --fmu-dir: simulate runs the FMUs `freeswing build
    --model` builds for that URDF (here from the build cache the fixture filled), not the SSRMS's."""
    import hashlib

    path, n, failed, _ = ARMS["shuttle_rms6"]
    toml = tmp_path / "urdf.toml"
    toml.write_text(
        f'name = "urdf"\ntask = 1\ncontroller = "AFTSMC"\nmodel_file = "{path.as_posix()}"\nduration_s = 1.0\n'
    )
    out = tmp_path / "sim"
    res = subprocess.run(
        [sys.executable, "-c", "import sys; from verification import cli; sys.exit(cli.main(sys.argv[1:]))"]
        + ["simulate", str(toml), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["scenario_dict"]["failed_joints"] == list(failed)
    built = builds["shuttle_rms6"][0]
    for key, fmu in (("plant", PLANT_FMU), ("controller", CONTROLLER_FMU)):
        assert s["fmu_sha256"][key] == hashlib.sha256((built / fmu).read_bytes()).hexdigest()
    assert len(_trace(out / "trace.csv")["q[6]"]) > 1 and "q[7]" not in _trace(out / "trace.csv")
