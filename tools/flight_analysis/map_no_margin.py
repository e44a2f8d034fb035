"""What takes the margin of the flight map's observer-off cells (α* = 0 on ``freeswing compare --map
--flight``: they miss CTL-CONV-001's criterion with no disturbance at all).

Runs each named cell of the flight map with the observer off, the disturbance and its bias at 0
(α = 0), through the map's own run (``robustness_map._simulate``: its early stop and the requirement
file's monitor), three times: the plant at the "nominal" profile as the map runs it; the same with
the joint friction set to 0 (Coulomb, static and viscous; every other item of the profile kept); the
"ideal" profile. Prints one line per run: holds, robustness (°, CTL-CONV-001's margin), how it stopped,
peak |τ| (N·m).

Usage (from the repository root)::

    .venv/bin/python tools/flight_analysis/map_no_margin.py [KEY:BASE ...]

(default: t2-aftsmc-0.3:free-flyer t1-tsmc-0.1:station t1-aftsmc-0.3:free-flyer, at 0.2 Hz, the
equal shape). Not verification evidence.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from verification.study import robustness_map as M

DEFAULT = ("t2-aftsmc-0.3:free-flyer", "t1-tsmc-0.1:station", "t1-aftsmc-0.3:free-flyer")
NO_FRICTION = {"friction_coulomb": 0.0, "friction_static": 0.0, "friction_viscous": 0.0}


def main(argv) -> None:
    rule = M.convergence_rule()
    for spec in argv or DEFAULT:
        key, base = spec.split(":")
        cell = {"key": key, "observer_gain": 0.0, "shape": "equal", "base": base, "frequency_Hz": 0.2}
        sc0, _ = M.cell_scenario(cell, rule["duration_s"], flight=True)
        zero = {"dist_amplitude": tuple(0.0 for _ in sc0.dist_amplitude), "dist_bias": 0.0}
        for label, hw in (
            ("nominal", {}),
            ("nominal, friction 0", NO_FRICTION),
            ("ideal", {"hardware_profile": "ideal"}),
        ):
            sc = sc0.replace(**zero, hardware=tuple(dict(dict(sc0.hardware), **hw).items()))
            r = M._simulate(sc, rule, False)
            rob = "–" if r["robustness"] is None else f"{r['robustness']:+.4f}"
            print(
                f"{key:<15} {base:<10} {label:<20} holds={r['holds']!s:<5} robustness {rob:>8} "
                f"stop {r['stop']:<8} at {r['t_end_s']:5.2f} s  peak {r['peak_abs_torque_Nm']:7.1f} N.m"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
