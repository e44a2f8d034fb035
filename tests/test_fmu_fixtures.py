"""The suite's seeding of the checkout's numba cache from the built FMUs (tests/fmu_fixtures.py):
copied only for a module whose source and dependency record are the FMU's, never over an existing
cache, and never the record itself."""

import zipfile
from types import SimpleNamespace

from fmu_fixtures import seed_kernel_cache

from fmu_common.jitcache import STAMP_SUFFIX


def _fmu(path, pkg, files):
    with zipfile.ZipFile(path, "w") as z:
        for name, data in files.items():
            z.writestr(f"resources/{pkg}/{name}", data)
    return path


def _write(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def test_seed_copies_only_matching_modules_and_never_the_record(tmp_path):
    rec = f"kernel{STAMP_SUFFIX}"
    plant = _fmu(
        tmp_path / "p.fmu",
        "plant",
        {
            "kernel.py": b"A",
            "__pycache__/kernel.f-1.py311.nbi": b"index",
            "__pycache__/kernel.f-1.py311.1.nbc": b"data",
            f"__pycache__/{rec}": b"D",
            "sensing.py": b"S",
            "__pycache__/sensing.g-2.py311.nbi": b"index",
        },
    )
    ctrl = _fmu(
        tmp_path / "c.fmu",
        "controller_fmu",
        {
            "attitude.py": b"B",
            "__pycache__/attitude.h-3.py311.nbi": b"index",
            "kernel.py": b"C",
            "__pycache__/kernel.k-4.py311.nbi": b"index",
            f"__pycache__/{rec}": b"E",
            "kernel_flight.py": b"F",
            "__pycache__/kernel_flight.r-5.py311.nbi": b"index",
            f"__pycache__/kernel_flight{STAMP_SUFFIX}": b"G",
        },
    )
    root = tmp_path / "checkout"
    _write(root / "plant" / "kernel.py", b"A")
    _write(root / "plant" / "__pycache__" / rec, b"D")  # the import's record, equal to the FMU's
    _write(root / "plant" / "sensing.py", b"changed")  # another source than the FMU's
    _write(root / "controller_fmu" / "attitude.py", b"B")  # no record on either side
    _write(root / "controller_fmu" / "kernel.py", b"C")
    _write(root / "controller_fmu" / "__pycache__" / rec, b"X")  # its dependencies changed
    _write(root / "controller_fmu" / "kernel_flight.py", b"F")  # no record: its import wrote none
    built = SimpleNamespace(plant=plant, controller=ctrl)

    assert seed_kernel_cache(built, root) == ["plant/kernel", "controller_fmu/attitude"]
    cache = root / "plant" / "__pycache__"
    assert (cache / "kernel.f-1.py311.nbi").read_bytes() == b"index"
    assert (cache / "kernel.f-1.py311.1.nbc").read_bytes() == b"data"
    assert not (cache / "sensing.g-2.py311.nbi").exists()
    ccache = root / "controller_fmu" / "__pycache__"
    assert (ccache / "attitude.h-3.py311.nbi").is_file()
    assert not (ccache / "kernel.k-4.py311.nbi").exists() and (ccache / rec).read_bytes() == b"X"
    assert not (ccache / "kernel_flight.r-5.py311.nbi").exists()
    assert not (ccache / f"kernel_flight{STAMP_SUFFIX}").exists()  # the record is never copied
    assert not list(cache.glob(".*.tmp")) and not list(ccache.glob(".*.tmp"))

    # an existing cache is never overwritten
    (cache / "kernel.f-1.py311.nbi").write_bytes(b"the checkout's own")
    assert seed_kernel_cache(built, root) == []
    assert (cache / "kernel.f-1.py311.nbi").read_bytes() == b"the checkout's own"
