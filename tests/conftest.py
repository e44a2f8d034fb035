"""Shared test configuration: repo root on sys.path, hypothesis profiles, requirement markers."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

pytest_plugins = ["req_plugin"]  # copies @pytest.mark.req uids into the JUnit XML

from hypothesis import HealthCheck, Verbosity, settings  # noqa: E402

settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=10,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "discovery",
    derandomize=False,
    deadline=None,
    max_examples=200,
    print_blob=True,
    verbosity=Verbosity.normal,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session", autouse=True)
def _kernels_compiled_once(request):
    """In a session that builds the FMUs (some test uses ``built``), build them first and give the
    checkout the kernels' numba cache the build compiled (tests/fmu_fixtures.py
    ``seed_kernel_cache``), so the in-process runs load them instead of compiling the same
    sources a second time. An import or a build that fails is left to the tests that need them to report."""
    if not any("built" in getattr(item, "fixturenames", ()) for item in request.session.items):
        return
    from fmu_fixtures import seed_kernel_cache

    try:
        # each kernel's import writes its dependency record, which seed_kernel_cache compares
        import controller_fmu.kernel
        import controller_fmu.kernel_flight
        import plant.kernel
        from verification.fmu.build import build_fmus

        result = build_fmus()
    except Exception:  # the tests that need them report it
        return
    seed_kernel_cache(result)
