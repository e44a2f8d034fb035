"""The command-line options that name another arm, and the run options' checks (seed, workers,
the output folder), shared by ``freeswing verify`` and ``freeswing falsify``
(:mod:`verification.harness.arm_verify`, :mod:`verification.harness.arm_falsify`)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..errors import FreeswingInputError

__all__ = ["add_arm_arguments", "check_seed_and_workers", "check_out_dir"]


def add_arm_arguments(p: argparse.ArgumentParser, verb: str) -> None:
    """``--model ARM``, ``--end-effector BODY`` and ``--fmu-dir DIR`` on parser ``p``; ``verb`` is the
    command's ("verify", "falsify") in their help."""
    p.add_argument(
        "--model", default=None, metavar="ARM", help=f"{verb} another arm: ARM.urdf or ARM.xml, built into its FMUs"
    )
    p.add_argument("--end-effector", dest="end_effector", default=None, help="--model: end-effector link or body")
    p.add_argument(
        "--fmu-dir",
        dest="fmu_dir",
        default=None,
        metavar="DIR",
        help=f"{verb} the arm of a `freeswing build --model` folder",
    )


def check_seed_and_workers(o) -> int:
    """The options' ``seed`` (None: 0) and ``workers`` checked; returns the seed.

    Raises
    ------
    FreeswingInputError
        A negative seed, or fewer than 1 worker (one line naming the option).
    """
    seed = int(getattr(o, "seed", 0) or 0)
    if seed < 0:
        raise FreeswingInputError(f"--seed {seed}: allowed: an integer >= 0")
    workers = getattr(o, "workers", None)
    if workers is not None and workers < 1:
        raise FreeswingInputError(f"--workers {workers}: allowed: an integer >= 1")
    return seed


def check_out_dir(out) -> None:
    """``--out`` names a folder that can be made: not a file, and its first existing ancestor
    writable.

    Raises
    ------
    FreeswingInputError
        One line naming the option and what is allowed.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FreeswingInputError(f"--out {out}: is a file; allowed: a directory (created if missing)")
    probe = out.resolve().parent
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK):
        raise FreeswingInputError(f"--out {out}: {probe} is not writable")
