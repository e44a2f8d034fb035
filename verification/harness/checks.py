"""The non-trace checks a requirement can name (``acceptance.checks``): one registry,
:data:`CHECKS`, of name, text and function, and how a campaign runs one (:func:`run_check`).

- ``fmu-validate``, ``ssp-second-master``: on the built FMUs (the campaign's FMU folder);
- ``map-same-eta-margin``, ``map-flight-margin``: on the robustness maps (map.json of
  ``freeswing compare --map`` and ``--map --flight``; :mod:`.map_verdicts`), each on the map of its
  configuration among the folders ``freeswing verify`` binds them to (:func:`bind_checks`);
  ``map-flight-margin`` without a map that decides it runs the flight cells at alpha = 1 and 2
  itself (:class:`CheckEnv`'s ``flight_runs``: :mod:`verification.study.flight_margin`, on the
  campaign's executor).

A check returns ``(verdict, detail)``. INCONCLUSIVE is for what the check cannot judge (no FMU
folder, no map, a missing optional dependency such as libcosimpy, with its reason); an exception
raised by a check is a bug in freeswing and stops the command (:class:`~verification.errors.InternalError`,
naming the check), never a verdict.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import FreeswingInputError, InternalError
from ..scenario import scenario_from_dict
from .monitors import FAIL, INCONCLUSIVE, PASS

__all__ = ["Check", "CheckEnv", "CHECKS", "bind_checks", "run_check", "SSP_CHECK_DURATION_S", "SSP_CHECK_TOL_RAD"]

#: the packages of freeswing itself: an import of one of them that fails is a bug, not a missing extra
_OWN_PACKAGES = ("verification", "plant", "controller_fmu")


@dataclass(frozen=True)
class Check:
    """One non-trace check.

    Attributes
    ----------
    name : str
        What a requirement's ``acceptance.checks`` names it by.
    text : str
        What it checks (one sentence, shown by the schema errors and the report).
    run : callable(fmu_dir, env) -> (verdict, detail)
        The check; ``fmu_dir`` is None when the campaign has no FMUs, ``env`` a :class:`CheckEnv`.
    """

    name: str
    text: str
    run: Callable


@dataclass(frozen=True)
class CheckEnv:
    """What a campaign gives its checks besides the FMU folder.

    Attributes
    ----------
    map_dirs : tuple of paths
        The folders that may hold a robustness map (empty: no map); each map check reads the first
        that holds a map of its configuration (:func:`.map_verdicts.find_map`).
    flight_runs : callable() -> dict, or None
        Computes CTL-ROB-003's runs at alpha = 1 and 2 when the map does not decide it
        (:func:`verification.study.flight_margin.flight_margin_runs`, bound by ``freeswing verify``;
        None: the map alone judges it).
    """

    map_dirs: tuple = ()
    flight_runs: Callable | None = None


# =============================================================================== the FMU checks
def _check_fmu_validate(fmu_dir, env=None):
    """fmpy's validation of both FMUs' modelDescription.xml (the project's compliance gate)."""
    from pathlib import Path

    from fmpy.validation import validate_fmu

    from ..fmu.build import CONTROLLER_FMU, PLANT_FMU

    if fmu_dir is None:
        return INCONCLUSIVE, "no FMU directory (the campaign did not run on FMUs)"
    problems, seen = [], []
    for name in (PLANT_FMU, CONTROLLER_FMU):
        path = Path(fmu_dir) / name
        if not path.is_file():
            return INCONCLUSIVE, f"{name} not found in {fmu_dir}"
        seen.append(name)
        problems += [f"{name}: {p}" for p in validate_fmu(str(path))]
    if problems:
        return FAIL, "; ".join(problems)[:2000]
    return PASS, f"fmpy validate: no problems in {', '.join(seen)}"


#: simulated time of the second-master cross-check, s
SSP_CHECK_DURATION_S = 2.0
#: agreement demanded between libcosim and fmpy (same Jacobi scheme, same FMUs), rad
SSP_CHECK_TOL_RAD = 1e-9


def _check_ssp_second_master(fmu_dir, env=None):
    """Run the SSP in libcosim and in fmpy with the same (Jacobi) step ordering; compare q."""
    import json as _json
    from pathlib import Path

    from ..cosim.libcosim import libcosim_available, run_ssp_libcosim
    from ..cosim.master import run_cosim
    from ..fmu.build import SSP_FILE

    if fmu_dir is None:
        return INCONCLUSIVE, "no FMU directory (the campaign did not run on FMUs)"
    if not libcosim_available():
        return INCONCLUSIVE, "libcosimpy is not installed (extra 'interop')"
    d = Path(fmu_dir)
    ssp = d / SSP_FILE
    if not ssp.is_file():
        return INCONCLUSIVE, f"{SSP_FILE} not found in {fmu_dir}"
    manifest = d / "manifest.json"
    if not manifest.is_file():
        return INCONCLUSIVE, f"manifest.json (the SSP's parameter set) not found in {fmu_dir}"
    sc = scenario_from_dict(_json.loads(manifest.read_text())["scenario"], where=str(manifest))
    sc = sc.replace(duration=SSP_CHECK_DURATION_S)
    lt = run_ssp_libcosim(ssp, duration=SSP_CHECK_DURATION_S)
    ft = run_cosim(sc, d, scheme="jacobi")
    if lt.meta.get("status", "ok") != "ok" or ft.meta.get("status", "ok") != "ok":
        return FAIL, f"a master stopped early: libcosim {lt.meta.get('status')}, fmpy {ft.meta.get('status')}"
    h = sc.comm_step
    idx = np.rint(np.asarray(lt.t) / h).astype(int)
    ok = (idx >= 0) & (idx < len(ft.t))
    diff = float(np.max(np.abs(lt["q"][ok] - ft["q"][idx[ok]]))) if ok.any() else math.inf
    detail = (
        f"libcosim vs fmpy (Jacobi), {int(ok.sum())} samples over {SSP_CHECK_DURATION_S:g} s: "
        f"max |dq| = {diff:.3g} rad (tolerance {SSP_CHECK_TOL_RAD:g})"
    )
    return (PASS if diff <= SSP_CHECK_TOL_RAD else FAIL), detail


# =============================================================================== the map checks
def _check_map_same_eta(fmu_dir, env):
    from .map_verdicts import check_from_map, find_map, map_claim

    return check_from_map(map_claim, find_map(env.map_dirs, "paper"))


def _check_map_flight(fmu_dir, env):
    from .map_verdicts import find_map, flight_margin_check

    return flight_margin_check(find_map(env.map_dirs, "flight"), env.flight_runs)


# =============================================================================== the registry
#: check name -> :class:`Check`
CHECKS = {
    c.name: c
    for c in (
        Check(
            "fmu-validate",
            "both FMUs pass fmpy's validation of their modelDescription.xml",
            _check_fmu_validate,
        ),
        Check(
            "ssp-second-master",
            "the SSP system runs in a second FMI master (libcosimpy) and matches fmpy",
            _check_ssp_second_master,
        ),
        Check(
            "map-same-eta-margin",
            "the robustness map (map.json of `freeswing compare --map`): alpha* of AFTSMC "
            "eta = 0.1 >= alpha* of TSMC eta = 0.1 in every cell pair, observer off (task 1)",
            _check_map_same_eta,
        ),
        Check(
            "map-flight-margin",
            "the robustness map: alpha* of the flight configuration (AFTSMC eta = 0.3, the "
            "observer at its flight gain) >= 2 in every cell, both tasks (without a map that decides "
            "it: the cells run at alpha = 1 and 2, the bracket rule's first runs)",
            _check_map_flight,
        ),
    )
}


def bind_checks(map_dirs=(), *, flight_runs=None) -> dict:
    """Every check of :data:`CHECKS` bound to the robustness maps in ``map_dirs`` (folders; a single
    path is one folder; None or empty: no map) and ``flight_runs`` (:class:`CheckEnv`), as name ->
    function(fmu_dir) -> (verdict, detail): what a campaign runs."""
    if map_dirs is None:
        map_dirs = ()
    elif isinstance(map_dirs, (str, os.PathLike)):
        map_dirs = (map_dirs,)
    env = CheckEnv(tuple(map_dirs), flight_runs)

    def bound(check):
        return lambda fmu_dir: check.run(fmu_dir, env)

    return {name: bound(c) for name, c in CHECKS.items()}


def _missing_extra(exc: ImportError) -> bool:
    """Whether an ImportError is an optional third-party module that is not installed."""
    name = getattr(exc, "name", None) or ""
    return isinstance(exc, ModuleNotFoundError) and bool(name) and name.split(".")[0] not in _OWN_PACKAGES


def run_check(name: str, fmu_dir, checks: dict | None = None) -> dict:
    """Run the check ``name`` from ``checks`` (name -> function(fmu_dir); default
    :func:`bind_checks` without a map): ``{"name", "verdict", "detail"}``.

    Raises
    ------
    InternalError
        The check raised (a bug in freeswing's own code); the message names the check.
    FreeswingInputError
        The check found bad input (passed on: exit code 2).
    """
    fn = (checks or bind_checks(None)).get(name)
    if fn is None:
        return {"name": name, "verdict": INCONCLUSIVE, "detail": "no implementation"}
    try:
        v, detail = fn(fmu_dir)
    except FreeswingInputError:
        raise
    except ImportError as exc:
        if not _missing_extra(exc):
            raise InternalError(f"check {name!r} raised {type(exc).__name__}: {exc}") from exc
        v, detail = INCONCLUSIVE, f"not available: {exc}"
    except Exception as exc:
        raise InternalError(f"check {name!r} raised {type(exc).__name__}: {exc}") from exc
    return {"name": name, "verdict": v, "detail": detail}
