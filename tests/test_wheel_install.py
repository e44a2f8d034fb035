"""The main job works from an installed wheel (not only from this checkout): the requirement files,
scenarios, templates and models travel inside the package."""

import glob
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmu_fixtures import built

ROOT = Path(__file__).resolve().parents[1]
FULL = bool(os.environ.get("FREESWING_FULL"))
#: numba's cache files and fmu_common/jitcache.py's dependency record
_JIT_FILES = ("*.nbi", "*.nbc", "*.deps.nbd")


def _seed_jit_cache(site: Path) -> int:
    """Copy this checkout's numba cache (what the suite's in-process runs compiled) into the
    installed packages' ``__pycache__``; returns the number of files copied.

    numba 0.68 keys a cache by a hash of its source file's content (not its path or time), and
    :func:`fmu_common.jitcache.drop_stale_cache` deletes it when the modules it calls differ, so a
    seeded entry is used only where the wheel's sources are byte for byte the checkout's; anything
    else compiles as on a cold install. This spares the wheel run compiling the kernels and the
    closed loop a second time (~40 s) and changes nothing the test asserts: the wheel's own code
    still runs (checked below) and a file missing from the wheel still fails its import.
    """
    n = 0
    for pkg in ("plant", "controller_fmu", "verification", "fmu_common"):
        for f in (f for pattern in _JIT_FILES for f in (ROOT / pkg).glob(f"**/__pycache__/{pattern}")):
            dest = site / f.relative_to(ROOT)
            if dest.parent.parent.is_dir():  # the package directory is in the wheel
                dest.parent.mkdir(exist_ok=True)
                shutil.copy2(f, dest)
                n += 1
    return n


@pytest.fixture(scope="module")
def wheel_site(tmp_path_factory):
    d = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(d / "dist"), str(ROOT)],
        check=True,
        capture_output=True,
    )
    whl = glob.glob(str(d / "dist" / "freeswing-*.whl"))
    assert len(whl) == 1, whl
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(d / "site"), whl[0]],
        check=True,
        capture_output=True,
    )
    return d / "site"


def _run(site, cwd, *args):
    env = dict(os.environ, PYTHONPATH=str(site))
    return subprocess.run(
        [sys.executable, "-m", "verification.cli", *args],
        capture_output=True,
        text=True,
        cwd=str(cwd),
        env=env,
        timeout=900,
    )


def test_the_wheel_carries_its_data(wheel_site):
    for rel in (
        "verification/harness/requirement_files/control.toml",  # path: ok (the wheel's layout)
        "verification/harness/templates/index.html.j2",
        "verification/harness/templates/style.html.j2",  # included by both reports
        "verification/harness/templates/full.html.j2",
        "verification/study/scenarios/study_task1.toml",
        "plant/models/ssrms7.xml",
        "controller_fmu/models/ssrms7_station.xml",
        "plant/_vendor/mjcapi.py",
        "controller_fmu/_vendor/slave.py",
    ):
        assert (wheel_site / rel).is_file(), rel


@pytest.mark.slow
def test_verify_quick_runs_from_the_wheel_in_another_folder(wheel_site, tmp_path, built):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = "import verification, sys; print(verification.__file__)"
    where = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=str(elsewhere),
        env=dict(os.environ, PYTHONPATH=str(wheel_site)),
        check=True,
    ).stdout.strip()
    assert where.startswith(str(wheel_site)), where  # the wheel's code, not this checkout's
    _seed_jit_cache(wheel_site)
    only = [] if FULL else ["--only", "CTL-TRQ-001", "--only", "PLT-MOM-001"]
    r = _run(wheel_site, elsewhere, "verify", "--quick", "--out", "report", *only)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (elsewhere / "report" / "index.html").is_file()
    assert (elsewhere / "report" / "evidence" / "CTL-TRQ-001.json").is_file()


def test_a_missing_requirements_folder_is_named_as_given(wheel_site, tmp_path):
    r = _run(wheel_site, tmp_path, "verify", "--quick", "--requirements", "no/such/dir")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "no/such/dir" in lines[0] and "Traceback" not in r.stderr
