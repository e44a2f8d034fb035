"""The FMUs sized from their default model: the controlled-variable rule, the staged manifest, and
the default (SSRMS) build's interface unchanged against the committed reference."""

import itertools
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmu_fixtures import built
from fmu_interface import MODELS, REFERENCE, interface

from fmu_common.arm import default_passive, j_max
from verification.arm import load_arm

ROOT = Path(__file__).resolve().parents[1]
ARMS = ROOT / "tests" / "data" / "arms"


@pytest.mark.parametrize("n", range(3, 11))
def test_j_max_is_the_largest_redundant_m_of_either_task(n):
    best = 0
    for n_p in range(1, n):
        for passive in itertools.combinations(range(n), n_p):
            n_a = n - len(passive)
            for m in (n_p, n_p + 3):  # task 1, task 2
                if m < n_a:
                    best = max(best, m)
    assert j_max(n) == max(best, 1)
    passive = default_passive(n)
    assert all(1 <= i <= n for i in passive) and len(passive) < n - len(passive)
    assert len(passive) <= j_max(n)


def test_the_ssrms_sizes_are_the_papers():
    assert j_max(7) == 4 and default_passive(7) == (4, 6)


def test_default_build_interface_is_the_committed_reference(built):
    ref = json.loads(REFERENCE.read_text())
    for model in MODELS:
        got = interface(built.files[f"{model}.fmu"])
        assert got["variables"] == ref[model]["variables"], model
        assert got["description"] == ref[model]["description"], model
        assert got["sha256"] == ref[model]["sha256"], model


_PROBE = """
import json, sys
sys.path[:0] = [sys.argv[1] + "/plant", sys.argv[1] + "/controller_fmu", sys.argv[1]]
import freeswing_plant as p, freeswing_controller as c
rows = c.variables()
print(json.dumps(dict(
    n=p.N_JOINTS, b=p.N_BODIES, nc=c.N_JOINTS, j=c.J_MAX, plant_model=p.DEFAULT_MODEL_FILE,
    q0=[r["start"] for r in p.variables() if r["base"] == "q0"],
    fs=[r["start"] for r in rows if r["base"] == "free_swinging"],
    alpha=sum(r["base"] == "alpha" for r in rows),
    desc=p.model_info()["description"],
    scale=[r["description"] for r in p.variables() if r["base"] == "link_mass_scale"][0],
)))
"""


def test_a_staged_manifest_sizes_both_adapters(tmp_path):
    arm = load_arm(ARMS / "srms6.urdf", end_effector="tool0")
    for pkg, entry in (("plant", "freeswing_plant"), ("controller_fmu", "freeswing_controller")):
        dst = tmp_path / pkg
        shutil.copytree(ROOT / pkg, dst / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.nb*"))
        shutil.copy2(ROOT / pkg / f"{entry}.py", dst / f"{entry}.py")
        (dst / pkg / "models" / "srms6.xml").write_text(arm.mjcf)
        manifest = {"model": "srms6.xml", "q0_deg": [0.0, 10.0, -20.0, 30.0, 0.0, 0.0], "description": "a 6-joint arm"}
        (dst / pkg / "models" / "default.json").write_text(json.dumps(manifest))
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, str(tmp_path)], capture_output=True, text=True, cwd=tmp_path, check=True
    )
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert (got["n"], got["b"], got["nc"], got["j"]) == (6, 7, 6, 4)
    assert got["plant_model"] == "srms6.xml"
    assert got["q0"] == pytest.approx([0.0, 0.17453292519943295, -0.3490658503988659, 0.5235987755982988, 0.0, 0.0])
    assert got["fs"] == [False, False, True, False, True, False]  # joints 3 and 5
    assert got["alpha"] == 4
    assert "a 6-joint arm" in got["desc"]
    assert "then shoulder_yaw_link..wrist_roll_link)" in got["scale"]
