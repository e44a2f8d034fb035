"""The statistical campaign gives the same verdicts and per-run robustness on one process, a local
pool of 2 and a Dask LocalCluster of 2 (the decision rests on the run-index prefix, not on the order
runs finish in). Fake runs (tests/verify_fakes.py): the comparison is about the executors."""

from __future__ import annotations

import pytest

from tests.test_verify_full import reqset, trq
from tests.verify_fakes import fake_runner
from verification.harness.executors import LocalPoolExecutor, SerialExecutor
from verification.harness.full import run_full


def _kept(res):
    return [(r["campaign"], r["kind"], r["index"], r["point"], r["results"]) for r in res.runs]


def _verdicts(res):
    return {u: (v["verdict"], v["tasks"]) for u, v in res.verdicts.items()}


REQS = (trq("TST-C-001", 362.0, test="sprt"), trq("TST-A-001", 380.0))


@pytest.fixture(scope="module")
def serial():
    """The one-process campaign both executors are compared with (computed once: it is
    deterministic and the tests only read it)."""
    return run_full(reqset(*REQS), fake_runner, SerialExecutor(), max_runs=150)


def test_local_pool_and_one_process_agree(serial):
    reqs = reqset(*REQS)
    with LocalPoolExecutor(2) as ex:
        pool = run_full(reqs, fake_runner, ex, max_runs=150, round_runs=7)
    assert _verdicts(pool) == _verdicts(serial) and _kept(pool) == _kept(serial)


@pytest.mark.cluster
def test_dask_local_cluster_and_one_process_agree(serial):
    pytest.importorskip("distributed")
    from tests.dask_local import local_cluster
    from verification.harness.dask_executor import DaskExecutor

    reqs = reqset(*REQS)
    with local_cluster() as cl:
        with DaskExecutor(cl.scheduler_address) as ex:
            dask = run_full(reqs, fake_runner, ex, max_runs=150)
    assert _verdicts(dask) == _verdicts(serial) and _kept(dask) == _kept(serial)
