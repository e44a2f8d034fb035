"""Session fixtures of the FMU tests: the FMUs are built once (content-hash cache) per session.

Import the fixtures into a test module with ``from fmu_fixtures import built, short_scenario``.
The cache folder is ``$FREESWING_CACHE_DIR`` (default ``~/.cache/freeswing/fmus``): an unchanged
tree only copies nothing and reads the manifest, a changed one rebuilds (a few seconds).
"""

import math
import os

import pytest

from verification.fmu.build import build_fmus
from verification.scenario import Scenario


@pytest.fixture(scope="session")
def built():
    """BuildResult with ``.plant``, ``.controller``, ``.ssp`` paths."""
    return build_fmus()


def short_scenario(duration=1.0, **changes) -> Scenario:
    """The paper's task 1 (joints 4, 6 failed, +20 deg) with AFTSMC, uncertainty and disturbance,
    over a short horizon."""
    base = Scenario(
        task=1,
        controller="AFTSMC",
        name="short-task1",
        duration=duration,
        failed_joints=(4, 6),
        target=(math.radians(-40.0), math.radians(50.0)),
        link_mass_pct=20.0,
        link_inertia_pct=20.0,
        dist_amplitude=(5.0,) * 6 + (0.0,),
        dist_frequency=0.2,
        params=(("eta", 0.3),),
    )
    return base.replace(**changes) if changes else base


#: numba's cache files (an index and its data)
_NUMBA_SUFFIXES = (".nbi", ".nbc")


def _index_last(name: str) -> tuple:
    return (name.endswith(".nbi"), name)


def seed_kernel_cache(result, root=None) -> list:
    """Give this checkout's packages the numba cache the FMU build compiled for the same sources.

    The build compiles the plant's and the controller's kernels (``warm_up``) into each FMU's
    ``resources/<package>/__pycache__``; the in-process runs of the suite would compile the same
    functions again from byte-identical sources (~40 s). For each module ``<stem>.py`` whose cache
    an FMU ships, the cache files are copied into ``<package>/__pycache__`` of the checkout when

    * the checkout has no cache of that module yet (nothing is overwritten),
    * the module's source is byte for byte the FMU's (numba also keys the index by this content),
    * and its dependency record (:mod:`fmu_common.jitcache`, ``<stem>.deps.nbd``) is already in the
      checkout and equal to the FMU's, or absent from both. The record is never copied: the import
      of a kernel must write it itself (tests/test_jitcache.py), and a module whose record is
      missing or differs compiles as before.

    Parameters
    ----------
    result : BuildResult
        From :func:`verification.fmu.build.build_fmus` (``plant``, ``controller``).
    root : path, optional
        The checkout (default: this repository).

    Returns
    -------
    list of str
        The ``<package>/<stem>`` modules seeded.
    """
    import zipfile
    from pathlib import Path

    from fmu_common.jitcache import STAMP_SUFFIX

    root = Path(root) if root is not None else Path(__file__).resolve().parents[1]
    seeded = []
    for fmu, pkg in ((result.plant, "plant"), (result.controller, "controller_fmu")):
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            prefix = f"resources/{pkg}/__pycache__/"
            cached = [n for n in names if n.startswith(prefix) and n.endswith(_NUMBA_SUFFIXES)]
            for stem in sorted({n[len(prefix) :].split(".", 1)[0] for n in cached}):
                src, cache = root / pkg / f"{stem}.py", root / pkg / "__pycache__"
                packed = f"resources/{pkg}/{stem}.py"
                if not src.is_file() or packed not in names or z.read(packed) != src.read_bytes():
                    continue
                if any(cache.glob(f"{stem}.*.nbi")):
                    continue
                record, local = prefix + f"{stem}{STAMP_SUFFIX}", cache / f"{stem}{STAMP_SUFFIX}"
                if (record in names) != local.is_file():
                    continue
                if record in names and z.read(record) != local.read_bytes():
                    continue
                cache.mkdir(exist_ok=True)
                # the data before the index that names it, each file replaced whole
                for n in sorted((n for n in cached if n[len(prefix) :].startswith(f"{stem}.")), key=_index_last):
                    tmp = cache / f".{n[len(prefix) :]}.{os.getpid()}.tmp"
                    tmp.write_bytes(z.read(n))
                    os.replace(tmp, cache / n[len(prefix) :])
                seeded.append(f"{pkg}/{stem}")
    return seeded
