"""Co-simulation overhead: the 20 s task-1 AFTSMC scenario at 1 kHz, FMUs vs in process.

Run: ``cd /work/main && python benchmarks/cosim_overhead.py [duration_s]``. One run of each, in
one process (the FMUs are built or taken from the content-hash cache first, not timed):

* in process: ``verification.loop.run_inprocess`` (wall time), and a timed copy of its loop that
  splits µs per step into plant (``do_step`` + ``outputs``) and controller (``step`` +
  ``outputs``);
* co-simulated: ``verification.cosim.run_cosim`` (Gauss-Seidel) with its profile: µs per macro
  step in FMI get/set calls and in each FMU's ``fmi2DoStep``; the part of a doStep that is not the
  Python object's own work (the in-process figure) is the FMI + pythonfmu wrapper overhead.

The last line is ``realtime_factor=<simulated s per wall s, co-sim> overhead_ratio=<co-sim wall /
in-process wall>``.
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from verification.cosim import run_cosim  # noqa: E402
from verification.fmu_build import build_fmus  # noqa: E402
from verification.loop import build_pair, run_inprocess  # noqa: E402
from verification.ssp import default_scenario  # noqa: E402


def _split_inprocess(sc):
    """µs per step of plant and controller in the in-process loop order."""
    plant, ctrl = build_pair(sc)
    h, n = sc.comm_step, sc.n_steps
    tp = tc = 0.0
    clock = time.perf_counter
    for k in range(n + 1):
        a = clock()
        y = plant.outputs()
        b = clock()
        tau = ctrl.step(k * h, y["q"], y["qd"], y["base_quat"], y["base_omega"], y["base_vel"])
        ctrl.outputs()
        c = clock()
        tp += b - a
        tc += c - b
        if k < n:
            plant.do_step(tau, h)
            tp += clock() - c
    return tp / (n + 1) * 1e6, tc / (n + 1) * 1e6


def main(duration=20.0):
    sc = default_scenario().replace(duration=float(duration))
    fmus = build_fmus()
    pair = (fmus.plant, fmus.controller)
    run_cosim(sc.replace(duration=0.01), fmus=pair)            # warm-up: extraction, imports
    steps = sc.n_steps

    t0 = time.perf_counter()
    ref = run_inprocess(sc)
    wall_in = time.perf_counter() - t0

    prof = {}
    t0 = time.perf_counter()
    co = run_cosim(sc, fmus=pair, profile=prof)
    wall_co = time.perf_counter() - t0

    plant_us, ctrl_us = _split_inprocess(sc)
    diff = max(co.max_abs_diff(ref).values())
    per = {k: prof[k] / prof["steps"] * 1e6 for k in ("get", "set", "plant_step", "controller_step")}
    loop_us = sum(per.values())
    fmi_calls = per["get"] + per["set"]
    wrap_p = per["plant_step"] - plant_us
    wrap_c = per["controller_step"] - ctrl_us
    print(f"scenario {sc.name}: task {sc.task} {sc.controller}, {sc.duration:g} s at "
          f"{1 / sc.comm_step:g} Hz ({steps} macro steps), status co-sim {co.meta['status']}, "
          f"in-process {ref.meta['status']}")
    print(f"wall in process      {wall_in:8.2f} s   ({wall_in / steps * 1e6:7.1f} us/step)")
    print(f"wall co-simulated    {wall_co:8.2f} s   ({wall_co / steps * 1e6:7.1f} us/step, "
          f"incl. instantiate/init)")
    print(f"co-sim / in-process  {wall_co / wall_in:8.2f}")
    print(f"max |co-sim - in-process| over every signal: {diff:.3g}")
    print("us per macro step, co-simulated:")
    print(f"  FMI get/set calls (fmpy + pythonfmu, 5 calls)    {fmi_calls:7.1f}")
    print(f"  plant fmi2DoStep                                 {per['plant_step']:7.1f}"
          f"   = plant object {plant_us:6.1f} + FMI/wrapper {wrap_p:6.1f}")
    print(f"  controller fmi2DoStep                            {per['controller_step']:7.1f}"
          f"   = controller object {ctrl_us:6.1f} + FMI/wrapper {wrap_c:6.1f}")
    print(f"  total in the loop                                {loop_us:7.1f}"
          f"   (FMI overhead {fmi_calls + wrap_p + wrap_c:6.1f} = "
          f"{(fmi_calls + wrap_p + wrap_c) / loop_us * 100:4.1f} %)")
    print(f"realtime_factor={sc.duration / wall_co:.3g} overhead_ratio={wall_co / wall_in:.3g}")
    return 0 if np.isfinite(diff) else 1


if __name__ == "__main__":
    sys.exit(main(*(float(a) for a in sys.argv[1:])))
