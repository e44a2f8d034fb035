"""The FMUs let every kind of host exit cleanly, and a host without their dependencies learns why.

pythonfmu 0.7.0's export library releases its interpreter state twice at process exit, which
corrupts malloc's free lists and aborts the host in a later ``free()`` (fmu_common/fmuguard.py).
These tests run the real FMUs in fresh processes, :data:`N_RUNS` per host kind (:data:`RUNS` where
fewer suffice), two at a time, and require every one to exit with status 0 (no abort, no other failure):

* fmpy with the plant FMU alone, ``freeswing simulate`` with both, the C host
  ``tests/hosts/host.c`` with both (1 s), libcosim with the SSP;
* the C host with a PYTHONPATH that lacks mujoco: both FMUs instantiate, log the missing module
  with status Error under a category, discard the first step; the host ends with status 3.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmu_fixtures import built

sys.path.insert(0, str(Path(__file__).resolve().parent / "hosts"))
from exit_runs import KINDS, compile_host, prepare, run_kind, summary

from verification.hostenv import REQUIRED_MODULES, host_env

pytestmark = pytest.mark.req("FMU-CMP-001")
N_RUNS = 20
#: fewer runs where the repetitions add nothing to catching a guard that stops working. Measured
#: without the guard (``FREESWING_NO_EXIT_GUARD=1 benchmarks/exit_aborts.py --n 50``):
#:
#: * the C host aborted in 50 of 50 runs (docs/fmi.md; 10 of 10 again when re-measured), so 3 runs
#:   see a broken guard with probability >= 1 - 0.06^3 = 0.9998 (0.06: one minus the 95 % lower
#:   Clopper-Pearson bound of 50/50);
#: * fmpy with the plant alone aborted in 21 of 50 (7 of 50 in docs/fmi.md's older measurement):
#:   the 95 % lower bound 0.30 gives N_RUNS = 20 runs a probability >= 1 - 0.70^20 = 0.999; it
#:   keeps N_RUNS;
#: * ``freeswing simulate`` with both FMUs and libcosim with the SSP aborted in 0 of 50 runs each:
#:   their repetitions do not measurably catch a broken guard (the C host and fmpy-plant above do,
#:   and test_plant_fmu_keeps_its_module_dict_and_guards_its_library checks the guard is armed), so
#:   they need only enough runs for a host that fails to exit cleanly every time (one), kept at 3
RUNS = {"c-host": 3, "simulate-pair": 3, "libcosim-ssp": 3}


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    d = tmp_path_factory.mktemp("host-exit")
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(scope="module")
def commands(built, work):
    return prepare(built, work)


@pytest.mark.parametrize("kind", KINDS)
def test_fresh_processes_exit_cleanly(commands, work, kind):
    cmd = commands[kind]
    if isinstance(cmd, str):
        pytest.skip(f"{kind}: {cmd}")
    n = RUNS.get(kind, N_RUNS)
    r = run_kind(*cmd, n=n, work=work / f"runs-{kind}", parallel=2)
    assert r["aborts"] == 0 and r["failures"] == 0, f"{summary(kind, r, n)}; first bad: {r['first_bad']}"


def test_c_host_logs_every_message_with_a_category(commands):
    cmd = commands["c-host"]
    if isinstance(cmd, str):
        pytest.skip(f"c-host: {cmd}")
    p = subprocess.run(cmd[0], env=cmd[1], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout[-1000:] + p.stderr[-1000:]
    assert "END t=1.000000" in p.stdout and "EXIT worst=0" in p.stdout
    assert "[<NULL>]" not in p.stdout


def _site_without(module: str, dest: Path) -> Path:
    """A folder of links to every entry of the environment's site-packages but ``module``."""
    site = Path(host_env()["PYTHONPATH"].split(os.pathsep)[0])
    dest.mkdir()
    for entry in site.iterdir():
        if not entry.name.startswith(module):
            (dest / entry.name).symlink_to(entry)
    return dest


def test_missing_mujoco_reaches_the_host_log(commands, work):
    cmd = commands["c-host"]
    if isinstance(cmd, str):
        pytest.skip(f"c-host: {cmd}")
    env = dict(cmd[1], PYTHONPATH=str(_site_without("mujoco", work / "site-no-mujoco")))
    p = subprocess.run(cmd[0], env=env, capture_output=True, text=True)
    logs = [ln for ln in p.stdout.splitlines() if ln.startswith("LOG ")]
    assert p.returncode == 3, p.stdout[-2000:] + p.stderr[-1000:]  # Discard, no crash
    errors = [ln for ln in logs if ln.startswith(("LOG C 3 [logStatusError]", "LOG P 3 [logStatusError]"))]
    assert {ln.split()[1] for ln in errors} == {"C", "P"}, logs
    assert all("'mujoco'" in ln and "No module named 'mujoco'" in ln for ln in errors), errors
    assert "STATUS C fmi2DoStep 2 t=0.000000" in p.stdout
    assert not any("[<NULL>]" in ln or " 4 [" in ln for ln in logs), logs  # no Fatal, no NULL


def test_host_env_points_at_this_interpreter():
    env = host_env()
    assert (
        {"LD_PRELOAD", "PYTHONHOME", "PYTHONPATH"}
        <= set(env)
        <= {"LD_PRELOAD", "PYTHONHOME", "PYTHONPATH", "LD_LIBRARY_PATH"}
    )
    if "LD_LIBRARY_PATH" in env:
        assert env["LD_LIBRARY_PATH"].split(os.pathsep)[0] == str(Path(sys.prefix) / "lib")
    assert Path(env["LD_PRELOAD"]).is_file() and "libpython" in Path(env["LD_PRELOAD"]).name
    assert env["PYTHONHOME"].split(os.pathsep)[0] == sys.base_prefix
    dirs = env["PYTHONPATH"].split(os.pathsep)
    for m in REQUIRED_MODULES:
        assert any((Path(d) / m).is_dir() for d in dirs), m
    p = subprocess.run(
        [sys.executable, "-m", "verification.cli", "host-env"],
        capture_output=True,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert p.returncode == 0
    assert p.stdout.splitlines() == [f"export {k}={v}" for k, v in env.items()]


_REFCOUNT = """
import gc, shutil, sys, tempfile
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
d = extract(fmu, unzipdir=tempfile.mkdtemp())
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="x")
name = md.coSimulation.modelIdentifier
for k in range(3):
    s.instantiate()
    mod = sys.modules["freeswing_plant"]
    guard = sys.modules["plant._vendor.fmuguard"]
    gc.collect()
    print(sys.getrefcount(mod.__dict__) - 1 - len(gc.get_referrers(mod.__dict__)), len(guard._GUARDED))
    s.freeInstance()
shutil.rmtree(d)
"""


def test_plant_fmu_keeps_its_module_dict_and_guards_its_library(built):
    """Each instantiation leaves the entry module's dict reference count balanced (pythonfmu's
    findClass drops one; the adapter gives it back) and the library's exit guard armed."""
    p = subprocess.run(
        [sys.executable, "-c", _REFCOUNT, str(built.plant)],
        capture_output=True,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [tuple(map(int, ln.split())) for ln in p.stdout.split("\n") if ln.strip()]
    assert len(rows) == 3
    assert len({r[0] for r in rows}) == 1 and rows[0][0] >= 0, rows  # no reference lost per call
    assert all(r[1] == 1 for r in rows), rows  # the .so's pyState found


def test_compile_host_reports_a_missing_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    assert compile_host(tmp_path) is None
