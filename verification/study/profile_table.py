"""One run of the profile table: the flight configuration or the paper's law (Jia et al. 2021) on
the flight arm under one hardware profile, and its row of compare.json.

The run goes through the compiled in-process loop (:func:`verification.cosim.inprocess.run_inprocess`);
its metrics are :func:`~verification.study.metrics.run_metrics` (angles and rates of the truth,
torques commanded), without the study's lumped-effect analysis (the study's truth model has no
armature).
"""

from __future__ import annotations

import dataclasses
import time

from ..cosim.inprocess import run_inprocess
from .metrics import run_metrics
from .plan import ProfileSpec, headline_k_n

__all__ = ["execute_profile", "is_profile_run", "split_runs"]


def execute_profile(job) -> dict:
    """Worker: run one profile-table job ``(spec, scenario)``; return ``{"run": row}`` (picklable).

    The row has the fields of :data:`~verification.study.plan.PROFILE_RUN_FIELDS`.
    """
    spec, sc = job
    assert isinstance(spec, ProfileSpec)
    t0 = time.perf_counter()
    trace = run_inprocess(sc)
    wall = time.perf_counter() - t0
    p = sc.param_dict()
    res = {
        "key": spec.key,
        "label": spec.label,
        "task": spec.task,
        "controller": spec.controller,
        "configuration": spec.configuration,
        "arm": "flight",
        "eta": float(p["eta"]),
        "observer_gain": float(p["observer_gain"]) if "observer_gain" in p else _default_observer_gain(),
        "K_n": float(p["K_n"]) if "K_n" in p else headline_k_n(sc),
        "headline": False,
        "part": "profiles",
        "hardware_profile": spec.profile,
    }
    m = run_metrics(trace, b=float(p.get("b", 0.03)), duration=sc.duration)
    m.pop("reaching")
    m.pop("max_abs_s_steady")
    m.pop("max_base_att_before_divergence_deg")
    res.update(m)
    res["wall_time_s"] = float(wall)
    res["scenario"] = sc.to_dict()
    return {"run": res}


def _default_observer_gain() -> float:
    """The controller's default observer gain K_O, 1/s."""
    from controller_fmu import ControllerConfig

    (f,) = [f for f in dataclasses.fields(ControllerConfig) if f.name == "observer_gain"]
    assert f.default is not dataclasses.MISSING  # the observer gain has a default
    return float(f.default)


def is_profile_run(run: dict) -> bool:
    """Whether a compare.json row belongs to the profile table (``part`` = ``"profiles"``)."""
    return run.get("part") == "profiles"


def split_runs(runs) -> tuple:
    """``(study_runs, profile_runs)`` of compare.json's rows, each in its order."""
    runs = list(runs)
    return [r for r in runs if not is_profile_run(r)], [r for r in runs if is_profile_run(r)]
