"""The run-time failure cases in the flight configuration: task 1 from the study's start pose
(joints 4 and 6 free-swinging, targets +20 deg), one more joint failing at 5 s, on the flight arm
(``[arm] preset = "flight"``) with the plant at a hardware profile and the controller at its
defaults (AFTSMC, eta = 0.3), in process (the compiled loop; the plant reports the new failure
after ``detection_latency``, the controller reconfigures in the step it sees the flag).

The required case is joint 7 (the new set {4, 6, 7} is feasible: sigma_min 0.283); joint 3 makes
the set {3, 4, 6} infeasible, and the controller brings the active joints to rest, holds and warns.
Prints, from the truth: the passive joints' final error and the time from which they stay within
0.5 deg, how far the newly failed joint moves from its angle at detection, the largest active-joint
rate (the active set before and after the detection), the peak |tau|, the torque commanded to the
failed joint after detection, and the controller's warnings.

Usage (from the repository root)::

    .venv/bin/python tools/flight_analysis/reconfiguration.py [--profile nominal] [--joint 7]
        [--latency 0.1] [--study-load] [--seed 3]

``--study-load``: the study's task-1 model error and 0.2 Hz disturbance
(verification/study/scenarios/study_task1.toml). Not verification evidence.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from controller_fmu import ControllerConfig, SwingFailureController
from plant import FreeFloatingPlant, PlantConfig, describe_model
from verification.cosim.inprocess import run_inprocess
from verification.scenario import scenario_from_dict
from verification.study.plan import study_scenario

RATE_LIMIT = 0.0698  # rad/s, the SSRMS class
RATING = 2332.0  # N.m


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="nominal", help="hardware profile (nominal)")
    ap.add_argument("--joint", type=int, default=7, help="the joint that fails at 5 s, 1-based (7)")
    ap.add_argument("--latency", type=float, default=0.1, help="the plant's detection_latency, s (0.1)")
    ap.add_argument("--study-load", action="store_true", help="the study's model error and disturbance")
    ap.add_argument("--seed", type=int, default=3, help="the hardware model's noise seed (3)")
    o = ap.parse_args(argv)
    d = {
        "name": "reconfiguration",
        "task": 1,
        "controller": "AFTSMC",
        "duration_s": 30.0,
        "comm_step_s": 0.001,
        "plant_step_s": 0.001,
        "q0_deg": [0, 30, 30, -60, 30, 30, 0],
        "failed_joints": [4, 6],
        "target_offset_deg": [20.0, 20.0],
        "arm": {"preset": "flight"},
        "hardware": {"hardware_profile": o.profile, "noise_seed": o.seed},
        "params": {"eta": 0.3},
    }
    if o.study_load:
        st = study_scenario(1)
        d["uncertainty"] = {"link_mass_pct": list(st.link_mass_pct), "link_inertia_pct": list(st.link_inertia_pct)}
        d["disturbance"] = {"amplitude_Nm": list(st.dist_amplitude), "frequency_Hz": float(st.dist_frequency)}
    sc = scenario_from_dict(d, where="reconfiguration")
    pk = sc.plant_kwargs(len(describe_model(sc.model_file or None).body_names))
    j = o.joint - 1
    fs, ft = list(pk["free_swinging"]), list(pk.get("failure_time") or (0.0,) * sc.n)
    fs[j], ft[j] = True, 5.0
    pk.update(free_swinging=tuple(fs), failure_time=tuple(ft), detection_latency=o.latency)
    plant = FreeFloatingPlant(PlantConfig(**pk))
    ctrl = SwingFailureController(ControllerConfig(**sc.controller_kwargs()))
    tr = run_inprocess(sc, pair=(plant, ctrl))
    t, q, qd, tau = (np.asarray(x) for x in (tr.t, tr["q_true"], tr["qd_true"], tr["tau"]))
    passive = [3, 5]
    goal = np.radians(d["q0_deg"])[passive] + math.radians(20.0)
    err = np.degrees(np.abs(q[:, passive] - goal).max(axis=1))
    out = np.flatnonzero(err > 0.5)
    settle = 0.0 if not out.size else (t[out[-1] + 1] if out[-1] + 1 < len(t) else math.inf)
    kd = int(np.flatnonzero(np.abs(tau[:, j]) > 0)[-1]) + 1  # the first step without a command to it
    before = [i for i in range(sc.n) if i not in passive]
    after = [i for i in before if i != j]
    rate = max(np.abs(qd[:kd][:, before]).max(), np.abs(qd[kd:][:, after]).max())
    moved = np.degrees(np.abs(q[kd:, j] - q[kd, j]))
    print(f"status {tr.meta.get('status')}; warnings {ctrl.warnings}")
    print(
        f"profile {o.profile}, joint {o.joint} fails at 5 s, detected at {t[kd]:.3f} s"
        f"{', the study load' if o.study_load else ''}:\n"
        f"  joints 4, 6: final error {err[-1]:.4f} deg, within 0.5 deg from {settle:.2f} s\n"
        f"  joint {o.joint}: moves up to {moved.max():.3f} deg from its angle at detection (final {moved[-1]:.3f} deg); "
        f"commanded {np.abs(tau[kd:, j]).max():.3g} N.m after detection\n"
        f"  max active-joint rate {rate:.5f} rad/s (limit {RATE_LIMIT}), peak |tau| {np.abs(tau).max():.1f} N.m "
        f"(rating {RATING:g}); active rates at the end <= {np.abs(qd[-1][after]).max():.2e} rad/s"
    )


if __name__ == "__main__":
    main()
