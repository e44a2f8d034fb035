"""The ``freeswing`` command line.

Each subcommand lives in its own module as ``cli_main(args) -> int``; this file only parses
arguments and turns exceptions into exit codes through :func:`verification.errors.exit_code`
(one line on stderr; bad input exit 2, an internal error 3, a diverged simulation 4: the README's
table of exit codes).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .errors import EXIT_DIVERGED, EXIT_INTERNAL, exit_code

__all__ = ["main", "build_parser"]

#: subcommand -> (module, function)
_COMMANDS = {
    "build": ("verification.fmu.build", "build_cli_main"),
    "simulate": ("verification.cosim.simulate", "cli_main"),
    "compare": ("verification.study.compare", "cli_main"),
    "verify": ("verification.harness.verify", "cli_main"),
    "falsify": ("verification.harness.falsify", "cli_main"),
    "replay": ("verification.harness.verify", "replay_cli_main"),
    "host-env": ("verification.hostenv", "cli_main"),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="freeswing",
        description="Free-floating space manipulator with free-swinging joint failure: "
        "FMUs, co-simulation, TSMC/AFTSMC study and requirement verification.",
    )
    p.add_argument("--version", action="version", version=f"freeswing {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    b = sub.add_parser("build", help="build and validate both FMUs and the SSP")
    b.add_argument("--out", default=None, help="output directory (default: build; build/ARM with --model)")
    b.add_argument("--model", default=None, help="build for this arm: ARM.xml (MJCF) or ARM.urdf (docs/arms.md)")
    b.add_argument("--end-effector", dest="end_effector", default=None, help="--model: end-effector link or body")
    b.add_argument("--force", action="store_true", help="rebuild even if the content hash is unchanged")

    s = sub.add_parser("simulate", help="one co-simulation of a scenario file")
    s.add_argument("scenario", help="scenario TOML file")
    s.add_argument("--out", default="out/simulate", help="output directory (default: out/simulate)")
    s.add_argument("--fmu-dir", default=None, help="directory with built FMUs (default: build cache)")

    c = sub.add_parser("compare", help="the paper's TSMC vs AFTSMC study, in process")
    c.add_argument("--out", default="out/compare", help="output directory (default: out/compare)")
    c.add_argument("--quick", action="store_true", help="headline runs only, no K_n sweep (with --map: a small grid)")
    c.add_argument(
        "--map",
        action="store_true",
        help="the robustness map: critical disturbance scale alpha* per controller, observer gain, "
        "frequency, shape and base (map.json)",
    )
    c.add_argument("--controllers", default=None, help="--map: comma-separated controller keys (default: all)")
    c.add_argument(
        "--frequencies", default=None, help="--map: comma-separated frequencies, Hz (default: 8 over 0.02-2)"
    )
    c.add_argument("--shapes", default=None, help="--map: comma-separated shapes: equal, shoulder (default: both)")
    c.add_argument("--bases", default=None, help="--map: comma-separated bases: free-flyer, station (default: both)")
    c.add_argument(
        "--observer-gains",
        dest="observer_gains",
        default=None,
        help="--map: comma-separated observer gains, 1/s (default: off, and on at the controller's flight gain)",
    )
    c.add_argument(
        "--flight",
        action="store_true",
        help="--map: every cell in the flight configuration (the controller's defaults at the cell's eta and "
        'observer gain) on the flight arm with the plant at the "nominal" hardware profile, instead of the '
        "paper's laws on the paper's arm (default --out out/compare-flight)",
    )
    c.add_argument("--workers", type=int, default=None, help="--map: worker processes (default: 2)")
    c.add_argument("--scheduler", default=None, help="--map: Dask scheduler address tcp://HOST:PORT")

    # verify and falsify declare their own options (one declaration, also used by `python -m`)
    from .harness import falsify, verify

    verify.add_arguments(sub.add_parser("verify", help="the main job: every requirement, its campaigns, the report"))
    falsify.add_arguments(
        sub.add_parser("falsify", help="worst-case search for one requirement and its critical disturbance scale")
    )
    verify.add_replay_arguments(
        sub.add_parser("replay", help="run one counterexample file against its requirement's criterion")
    )
    from . import hostenv

    hostenv.add_arguments(
        sub.add_parser("host-env", help="shell lines a non-Python FMI host needs (LD_PRELOAD, PYTHONPATH)")
    )
    return p


def main(argv=None) -> int:
    """Entry point of the ``freeswing`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    module, func = _COMMANDS[args.command]
    if args.command == "verify" and (getattr(args, "model", None) or getattr(args, "fmu_dir", None)):
        module, func = "verification.harness.arm_verify", "arm_cli_main"  # another arm (docs/arms.md)
    if args.command in ("falsify", "replay") and (getattr(args, "model", None) or getattr(args, "fmu_dir", None)):
        module = "verification.harness.arm_falsify"  # another arm (docs/arms.md)
        func = "arm_falsify_main" if args.command == "falsify" else "arm_replay_main"
    try:
        fn = getattr(importlib.import_module(module), func)
        rc = fn(args)
    except BaseException as exc:
        code = exit_code(exc)
        if code is None:
            raise
        text = {
            130: "interrupted",
            EXIT_INTERNAL: f"internal error (a bug in freeswing): {exc}",
            EXIT_DIVERGED: f"the simulated system diverged: {exc}",
        }.get(code, f"error: {exc}")
        print(f"freeswing {args.command}: {text}", file=sys.stderr)
        return code
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
