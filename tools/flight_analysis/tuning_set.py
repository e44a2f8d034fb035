"""The tuning set of the flight configuration: MIS-001's trace children on the flight arm.

Runs task 1 and task 2 at points drawn from CTL-CONV-001's envelope with the TUNING seed (not the
committed verification seed), plus the children's pinned points, on the flight arm (``[arm]
preset = "flight"``) with the plant at the "nominal" hardware profile, and judges every run by
every child's criterion (the requirement files' own monitors). A candidate controller
configuration is given as ``[params]`` overrides. Prints one row per run and the worst robustness
per requirement, so configurations can be compared on the same runs.

Usage (from the repository root)::

    .venv/bin/python tools/flight_analysis/tuning_set.py [--samples 4] [--profile nominal] \
        [--set observer_rate_limit=1866] [--duration 25] [--workers 2]

None of this is verification evidence: the verification seed and its verdicts come only from
``freeswing verify``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from verification.harness.campaign import sample_points  # noqa: E402
from verification.harness.monitors import evaluate  # noqa: E402
from verification.harness.requirements import load_requirements, point_to_scenario_dict  # noqa: E402
from verification.scenario import scenario_from_dict  # noqa: E402

#: the tuning seed (the verification seed of `freeswing verify` is 0)
TUNING_SEED = 11
CHILDREN = ("CTL-CONV-001", "CTL-CONV-002", "CTL-TRQ-001", "CTL-BASE-001", "CTL-SMOOTH-001", "CTL-JNT-001")
TASKS = {1: "regulate-two-passive", 2: "track-passive-hold-base"}


def _value(text):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def plan_runs(samples: int, profile: str, params: dict, duration: float, arm: str, pinned: bool):
    reqs = load_requirements(ROOT / "requirements")
    conv = reqs.items["CTL-CONV-001"]
    runs = []
    points = [("sample", j, p, s) for j, (p, s) in enumerate(sample_points(conv, TUNING_SEED, samples))]
    if pinned:
        for uid in CHILDREN:
            for j, p in enumerate(reqs.items[uid].plan.pinned):
                points.append((f"pin:{uid}", j, dict(p), 1000 + j))
    for kind, j, point, seed in points:
        for task in (1, 2):
            d = point_to_scenario_dict(conv.plan, task, "AFTSMC", point, name=f"{kind}-{j}-t{task}", seed=seed)
            d["duration_s"] = duration
            d["arm"] = {"preset": arm}
            d.setdefault("hardware", {}).update(hardware_profile=profile, noise_seed=int(seed) % 2**31)
            d.setdefault("params", {}).update(params)
            runs.append((kind, j, task, d))
    return runs


def run_one(item):
    from verification.cosim.inprocess import run_inprocess

    kind, j, task, d = item
    reqs = load_requirements(ROOT / "requirements")
    sc = scenario_from_dict(d, where=d["name"])
    t0 = time.perf_counter()
    tr = run_inprocess(sc)
    wall = time.perf_counter() - t0
    row = {"kind": kind, "j": j, "task": task, "wall": wall, "status": tr.meta.get("status", "ok")}
    for uid in CHILDREN:
        req = reqs.items[uid]
        if task not in {p[0] for p in req.plan.pairs}:
            continue
        mr = evaluate(req.criterion, {None: tr})
        row[uid] = mr.robustness
    t = tr.t
    act = ~np.asarray(sc.free_swinging())
    row["peak_tau"] = float(np.abs(tr["tau"][:, act]).max())
    row["max_rate"] = float(np.abs(tr.truth("qd")[:, act]).max())
    row["t_end"] = float(t[-1])
    return row


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--profile", default="nominal")
    ap.add_argument("--arm", default="flight")
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-pinned", action="store_true")
    ap.add_argument("--only-task", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], help="controller param=value (JSON value)")
    a = ap.parse_args(argv)
    params = {}
    for s in a.set:
        k, v = s.split("=", 1)
        params[k] = _value(v)
    runs = plan_runs(a.samples, a.profile, params, a.duration, a.arm, not a.no_pinned)
    if a.only_task:
        runs = [r for r in runs if r[2] == a.only_task]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers) as ex:
        rows = list(ex.map(run_one, runs))
    worst = {}
    for r in rows:
        cells = [f"{r['kind']:>18}#{r['j']} t{r['task']} {r['status']:>8}"]
        for uid in CHILDREN:
            if uid in r:
                v = r[uid]
                cells.append(f"{uid[4:]}={v:+.3g}")
                if v is not None and not math.isnan(v):
                    worst[uid] = min(worst.get(uid, math.inf), v)
        cells.append(f"peak={r.get('peak_tau', float('nan')):.0f} rate={r['max_rate']:.4f}")
        print(" ".join(cells))
    print("worst:", {k[4:]: round(v, 4) for k, v in worst.items()}, f"({time.perf_counter() - t0:.0f} s)")
    return rows


if __name__ == "__main__":
    main()
