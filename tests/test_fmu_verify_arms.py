"""CI's reduced form of ``freeswing verify`` per arm, gated on a committed expected-verdict table
(tests/data/arms/<arm>.verdicts.toml), not on PASS: a verdict or a failure set's feasibility that
differs fails until the table is changed in a commit that says why.

The reduced form (.ci/run names it): CTL-CONV-001, CTL-TRQ-001 and CTL-JNT-001 derived for the arm
(verification/harness/arm_requirements.py) on the arm's default failure set of task 1 (n - 3 and
n - 1) and one infeasible set (listed with its failing bound, never run), each feasible set's
requirements on their nominal point only (one shared co-simulation run per arm, the flight
configuration at the "nominal" hardware profile on the arm's [arm] drives), plus the feasibility
of every failure set of the rule. Each arm runs in its own process (one arm build per process:
docs/arms.md); the build comes from the cache tests/test_fmu_build_models.py filled.
"""

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TABLES = ROOT / "tests" / "data" / "arms"
ARMS = ["ssrms7", "shuttle_rms6", "freeflyer7"]


@pytest.mark.slow
@pytest.mark.parametrize("arm", ARMS)
def test_reduced_form_gives_the_committed_verdicts(tmp_path, arm):
    table = TABLES / f"{arm}.verdicts.toml"
    expected = tomllib.loads(table.read_text())
    res = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "arm_ci.py"), str(table), str(tmp_path / "report")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["feasibility"] == expected["feasibility"]
    assert got["verdicts"] == expected["verdicts"]
    # the report lists every failure set: the verified ones with their verdicts, the others with their bound
    sets = json.loads((tmp_path / "report" / "failure_sets.json").read_text())
    rows = {r["key"]: r for r in sets["failure_sets"]}
    assert list(rows) == expected["sets"]
    for key in expected["sets"]:
        if expected["feasibility"][key] == "feasible":
            assert rows[key]["problems"] == []
            assert set(rows[key]["verdicts"]) == {f"{u}-{key}" for u in expected["requirements"]}
        else:  # listed with its failing bound, never run
            assert rows[key]["verdicts"] == {} and rows[key]["problems"]
            assert all("sigma_min" in p or "joint-rate limit" in p for p in rows[key]["problems"])
    assert any(v == "infeasible" for k, v in expected["feasibility"].items() if k in expected["sets"])
    assert (tmp_path / "report" / "index.html").is_file()
