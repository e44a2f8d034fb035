"""The robustness map (``freeswing compare --map``): the critical disturbance scale alpha* of the
convergence criterion over controllers, observer gains, disturbance frequencies, shapes and bases.

The paper (Jia et al. 2021) shows one point per controller; the map measures the region around it.
A *cell* is one combination of

- a controller of the study (:data:`MAP_CONTROLLERS`: task, law, eta; K_n at the study's headline),
- an observer gain ``observer_gain`` (1/s; 0 = off; default off and :func:`default_observer_gains`),
- a disturbance frequency f (Hz, the same on every joint),
- a disturbance shape (:data:`SHAPES`): ``equal`` is the study scenario's amplitudes (the same
  open-loop acceleration on every active joint, ``study_task{1,2}.toml``); ``shoulder`` is the same
  amplitudes on joints 1-3 and zero on joints 4-7. Phase 0 and bias 0 (the study's) in both,
- a base (:data:`BASES`): the 1000 kg free-flyer (``ssrms7.xml``) or the station-mounted arm
  (``ssrms7_station.xml``); the plant's truth model and the controller's nominal model are built
  from the same file (the scenario's ``model_file``), the study's uncertainty on top.

In each cell the disturbance (amplitude and bias) is multiplied by a scale alpha
(:func:`verification.harness.alpha.scale_disturbance`) and the largest alpha at which the run
still meets CTL-CONV-001's criterion (``requirements/control.toml``: every free-swinging joint
within ``tol`` of its target for ``dwell`` s from some time <= ``T``) is bracketed with the rule
``freeswing falsify`` uses (:func:`verification.harness.alpha.bracket_alpha`, in the map's fields
by :func:`cell_bracket`: alpha = 1 first; if it holds, doubling up to
:data:`~verification.harness.alpha.ALPHA_MAX` until it fails, else alpha = 0 and [0, 1]; then
halving until the bracket is narrower than :data:`~verification.harness.alpha.ALPHA_RTOL` x
alpha_hi; alpha* interpolates the robustness linearly between the ends when both are finite, else
it is the bracket's midpoint). A cell that still holds at ALPHA_MAX is ``at_top``: alpha* is
reported as ">= ALPHA_MAX", never as a number.

Every run is in process (:func:`verification.cosim.inprocess.run_inprocess`) and stops as soon as
its verdict is decided (:func:`watch_for`, a :class:`verification.cosim.early_stop.Watch`, compiled
into the loop): when a joint has been inside the tolerance for
``dwell`` s from a start <= T on the monitor grid (holds), when a joint is outside it after T
(cannot hold any more), or on the study's divergence (a torque clip or a passive error above
:data:`~verification.study.plan.DIVERGED_ERR_DEG`); a run that reaches its end is judged by the
monitor itself (:func:`verification.harness.monitors.evaluate`). The peak torque of a cell is
measured on one more run at 0.5 alpha* (0.5 x ALPHA_MAX for an ``at_top`` cell), run to its end.

Cells run on the campaign executor (:func:`verification.harness.executors.make_executor`: serial,
local pool or Dask; with Dask the output folder must be on a file system every worker shares, since
each worker reads and writes the cache itself). Each run's result is cached in ``<out>/map_cache/<fingerprint>.json``
(written atomically; the fingerprint covers the scenario, the model file's content, the stop rule
and the content hash of the FMU sources), so a killed map goes on where it stopped; an entry that
does not parse or does not match its fingerprint is recomputed, never trusted.

Output: ``<out>/map.json`` (:data:`MAP_SCHEMA`), one entry per cell in ``cells``: ``task``,
``controller``, ``eta``, ``key``, ``observer_gain`` (1/s), ``shape``, ``base``, ``frequency_Hz``,
``alpha_star`` (null when not bracketed), ``alpha_bracket`` [lo, hi] (hi null at the top),
``at_top``, ``note``, ``clip_alpha`` (the scale at which the disturbance on its largest active
joint alone equals the torque clip: no law holds beyond it), ``peak_alpha`` and
``peak_at_half_alpha_Nm`` (N.m; the run at 0.5 alpha*), ``holds_at_half_alpha``, ``runs`` (every
bisection run: alpha, holds, stop, t_end_s, peak_abs_torque_Nm), ``simulations``, ``cached``,
``wall_s`` (this invocation) and ``run_wall_s`` (the wall time its runs took when they were computed,
cached ones included; the document sums it: the cost of the map from scratch, in worker seconds).
The document also records ``code_hash``: the content hash of the FMU sources the runs were made with
(``freeswing verify`` judges the map's requirements only on a map of the current sources).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from controller_fmu.flight import PAPER_LAW

from .. import atomic
from ..errors import FreeswingInputError
from ..harness.alpha import ALPHA_MAX, ALPHA_RTOL, bracket_alpha, scale_disturbance
from ..scenario import ARM_PRESETS
from .map_file import MAP_FILE, MAP_SCHEMA, fmt_alpha
from .plan import DIVERGED_ERR_DEG, headline_k_n, study_scenario

__all__ = [
    "MAP_SCHEMA",
    "MAP_CONTROLLERS",
    "SHAPES",
    "BASES",
    "FREQUENCIES_HZ",
    "QUICK_GRID",
    "OBSERVER_ON_GAIN",
    "CACHE_FORMAT",
    "MapGrid",
    "convergence_rule",
    "default_observer_gains",
    "cell_scenario",
    "cell_bracket",
    "cell_evaluator",
    "watch_for",
    "run_cell",
    "run_map",
    "grid_from_options",
]

#: bump when the meaning of a cached run changes
CACHE_FORMAT = 1
#: controller key -> (task, law, eta 1/s^2)
MAP_CONTROLLERS = {
    "t1-tsmc-1.5": (1, "TSMC", 1.5),
    "t1-tsmc-0.1": (1, "TSMC", 0.1),
    "t1-aftsmc-0.1": (1, "AFTSMC", 0.1),
    "t1-aftsmc-0.3": (1, "AFTSMC", 0.3),
    "t2-tsmc-1.0": (2, "TSMC", 1.0),
    "t2-aftsmc-0.05": (2, "AFTSMC", 0.05),
    "t2-aftsmc-0.3": (2, "AFTSMC", 0.3),
}
#: shape -> 0-based joints that keep the study amplitude (None: every joint)
SHAPES = {"equal": None, "shoulder": (0, 1, 2)}
#: base -> MJCF file name (the same file in plant/models and controller_fmu/models)
BASES = {"free-flyer": "ssrms7.xml", "station": "ssrms7_station.xml"}
#: 8 log-spaced frequencies over 0.02-2 Hz (ratio 100^(1/7) = 1.93; the study's 0.2 Hz lies between
#: 0.144 and 0.278), Hz
FREQUENCIES_HZ = tuple(float(f) for f in np.geomspace(0.02, 2.0, 8))
#: the --quick grid: the two headline comparisons at the study frequency, one shape, both bases
QUICK_GRID = {
    "controllers": ("t1-tsmc-1.5", "t1-aftsmc-0.1", "t2-tsmc-1.0", "t2-aftsmc-0.05"),
    "frequencies": (0.2,),
    "shapes": ("equal",),
    "bases": ("free-flyer", "station"),
}
#: the requirement whose criterion the map bisects
CONV_REQ = "CTL-CONV-001"


# =============================================================================== grid
#: observer gain of the map's "on" setting when the controller's flight default is 0 (off), 1/s: the
#: controller's own bandwidth rule (``ControllerConfig.observer_gain``: a decade above the disturbance
#: band, well below the control rate; its example 60 1/s at 1 ms, K_O h = 0.06), the value its
#: benchmark times
OBSERVER_ON_GAIN = 60.0


def default_observer_gains() -> tuple:
    """(0.0, K_O), 1/s: the observer off, and on at the controller's flight gain (the default of
    ``ControllerConfig.observer_gain``), or at :data:`OBSERVER_ON_GAIN` when that default is 0 (off)."""
    from controller_fmu import ControllerConfig

    fld = next(x for x in dataclasses.fields(ControllerConfig) if x.name == "observer_gain")
    assert fld.default is not dataclasses.MISSING  # observer_gain has a default
    k = float(fld.default)
    return (0.0, k if k > 0.0 else OBSERVER_ON_GAIN)


@dataclasses.dataclass(frozen=True)
class MapGrid:
    """The axes of a map; :meth:`cells` is their product.

    Raises
    ------
    FreeswingInputError
        (from :meth:`checked`) an unknown key, a frequency <= 0, a negative gain or an empty axis.
    """

    controllers: tuple = tuple(MAP_CONTROLLERS)
    observer_gains: tuple = (0.0,)
    frequencies: tuple = FREQUENCIES_HZ
    shapes: tuple = tuple(SHAPES)
    bases: tuple = tuple(BASES)

    def checked(self) -> MapGrid:
        def axis(name, vals, allowed=None):
            vals = tuple(vals)
            if not vals:
                raise FreeswingInputError(f"--{name}: empty; allowed: at least one value (the map has no cells)")
            if allowed is not None:
                bad = [v for v in vals if v not in allowed]
                if bad:
                    raise FreeswingInputError(f"--{name} {bad[0]!r}: unknown; allowed: {', '.join(allowed)}")
            return vals

        ctl = axis("controllers", self.controllers, tuple(MAP_CONTROLLERS))
        fr = axis("frequencies", self.frequencies)
        for f in fr:
            if not isinstance(f, (int, float)) or not math.isfinite(f) or f <= 0:
                raise FreeswingInputError(f"--frequencies {f!r}: allowed: finite frequencies > 0 Hz")
        og = axis("observer-gains", self.observer_gains)
        for g in og:
            if not isinstance(g, (int, float)) or not math.isfinite(g) or g < 0:
                raise FreeswingInputError(f"--observer-gains {g!r}: allowed: finite gains >= 0 (1/s; 0 = off)")
        return MapGrid(
            ctl,
            tuple(float(g) for g in og),
            tuple(float(f) for f in fr),
            axis("shapes", self.shapes, tuple(SHAPES)),
            axis("bases", self.bases, tuple(BASES)),
        )

    def cells(self) -> list:
        """Every cell; frequencies outermost in coverage order (ends first, then midpoints), so that a
        partial map already spans the band for every controller, shape and base."""
        return [
            {"key": k, "observer_gain": g, "shape": s, "base": b, "frequency_Hz": self.frequencies[i]}
            for i in _spread_order(len(self.frequencies))
            for g in self.observer_gains
            for s in self.shapes
            for b in self.bases
            for k in self.controllers
        ]


def _spread_order(n: int) -> list:
    """0, n-1, then the midpoints of the widest gaps: [0, 7, 3, 5, 1, 2, 4, 6] for n = 8."""
    if n <= 2:
        return list(range(n))
    order, gaps = [0, n - 1], [(0, n - 1)]
    while len(order) < n:
        gaps.sort(key=lambda g: (-(g[1] - g[0]), g[0]))
        a, b = gaps.pop(0)
        if b - a < 2:
            continue
        m = (a + b) // 2
        order.append(m)
        gaps += [(a, m), (m, b)]
    return order


def convergence_rule(requirements_dir=None) -> dict:
    """CTL-CONV-001's criterion as the map applies it: T, dwell, tol, monitor period, duration.

    ``exact_stop`` is True when the parsed criterion has the settling form the early stop decides
    (:func:`verification.cosim.early_stop.settling_form`; T, dwell and tol are then read off it);
    False otherwise: the runs then go to their end and the monitor alone judges them.
    """
    from ..cosim.early_stop import settling_form
    from ..harness.monitors import parse_formula
    from ..harness.requirements import load_requirements

    req = load_requirements(requirements_dir)[CONV_REQ]
    acc, crit = req.acceptance, req.criterion
    p = dict(acc.get("params", {}))
    form = settling_form(parse_formula(crit.formula, crit.variables).ast.specs[-1], dict(crit.signals))
    dur = float(max(acc.get("horizon_min_s", 25.0), getattr(req.plan, "duration_s", 0.0) or 0.0))
    return {
        "uid": CONV_REQ,
        "formula": acc.get("formula"),
        "T_s": float(p.get("T", 20.0)) if form is None else form.T_s,
        "dwell_s": float(p.get("dwell", 5.0)) if form is None else form.dwell_s,
        "tol_deg": float(p.get("tol", 0.5)) if form is None else form.tol,
        "sample_s": float(acc.get("sample_s", 0.01)),
        "duration_s": dur,
        "exact_stop": form is not None,
        "diverged_deg": DIVERGED_ERR_DEG,
    }


def _model_path(base: str) -> Path:
    import plant

    return Path(plant.__file__).resolve().parent / "models" / BASES[base]


def cell_scenario(cell: dict, duration: float, *, flight: bool = False):
    """The scenario of a cell at disturbance scale 1, and the (amplitude, bias) alpha multiplies.

    The map's cells run the paper's laws (:data:`controller_fmu.flight.PAPER_LAW`, the paper's arm,
    exact sensing) at the cell's observer gain; with ``flight`` the cell runs the flight
    configuration instead (the controller's defaults at the cell's eta and observer gain) on the
    flight arm with the plant at the "nominal" hardware profile (CTL-ROB-003)."""
    task, law, eta = MAP_CONTROLLERS[cell["key"]]
    base = study_scenario(task)
    amp = np.broadcast_to(np.asarray(base.dist_amplitude, float), (base.n,)).copy()
    keep = SHAPES[cell["shape"]]
    if keep is not None:
        mask = np.zeros(base.n, bool)
        mask[list(keep)] = True
        amp[~mask] = 0.0
    params: dict = {"K_n": headline_k_n(base), "eta": float(eta), "observer_gain": float(cell["observer_gain"])}
    extra: dict = {}
    if flight:
        extra = dict(
            armature=ARM_PRESETS["flight"][0],
            gear_ratio=ARM_PRESETS["flight"][1],
            hardware=(("hardware_profile", "nominal"), ("noise_seed", 1)),
        )
    else:
        params.update(PAPER_LAW)
    sc = base.replace(
        **extra,
        controller=law,
        duration=float(duration),
        params=params,
        model_file=str(_model_path(cell["base"])),
        dist_frequency=float(cell["frequency_Hz"]),
        dist_amplitude=tuple(float(a) for a in amp),
        name=f"map-{cell['key']}-K{cell['observer_gain']:g}-{cell['shape']}-{cell['base']}-"
        f"{cell['frequency_Hz']:.4g}Hz",
    )
    return sc, (sc.dist_amplitude, sc.dist_bias)


# =============================================================================== bisection
def cell_bracket(evaluate) -> dict:
    """A cell's alpha* by the shared rule (:func:`verification.harness.alpha.bracket_alpha`), in the
    map's fields.

    Parameters
    ----------
    evaluate : callable(float) -> dict
        Runs the cell at scale alpha; the dict has ``holds`` (bool) and ``robustness`` (deg or None).

    Returns
    -------
    dict
        ``alpha_star`` (None when not bracketed), ``alpha_bracket`` [lo, hi] (hi None when the run
        holds at the top), ``at_top``, ``note``, ``runs`` (alpha -> result, in evaluation order).
    """
    b = bracket_alpha(evaluate, violated=lambda r: not r["holds"], robustness=lambda r: r["robustness"])
    lo, hi, known = b["lo"], b["hi"], b["runs"]
    if b["outcome"] == "no-margin":
        return {
            "alpha_star": 0.0,
            "alpha_bracket": [0.0, 0.0],
            "at_top": False,
            "runs": known,
            "note": "violated without any disturbance (alpha = 0): no disturbance margin",
        }
    if hi is None:
        return {
            "alpha_star": None,
            "alpha_bracket": [lo, None],
            "at_top": True,
            "runs": known,
            "note": f"holds up to alpha = {lo:g} (the top): alpha* >= {lo:g}",
        }
    return {
        "alpha_star": b["alpha_star"],
        "alpha_bracket": [lo, hi],
        "at_top": False,
        "runs": known,
        "note": "bracket converged",
    }


# =============================================================================== one run
def _tau_max(scenario) -> float:
    from controller_fmu import ControllerConfig

    p = scenario.param_dict()
    if "tau_max" in p:
        return float(np.min(p["tau_max"]))
    f = {x.name: x for x in dataclasses.fields(ControllerConfig)}
    default = f["tau_max"].default
    assert default is not dataclasses.MISSING  # tau_max has a default
    return float(np.min(default))


def watch_for(sc, rule: dict, verdict_stop: bool, q_slice: slice):
    """The early stop of one map run (:class:`verification.cosim.early_stop.Watch`): CTL-CONV-001's
    verdict as soon as it is decided (``verdict_stop`` and the rule's ``exact_stop``), and the
    study's divergence (a torque at the clip, a passive error above ``rule["diverged_deg"]``);
    ``q_slice``: where the plant's output vector holds the joint angles."""
    from ..cosim.early_stop import Watch

    return Watch(
        sc,
        q_slice,
        sample_s=rule["sample_s"],
        T_s=rule["T_s"],
        dwell_s=rule["dwell_s"],
        tol_deg=rule["tol_deg"],
        diverged_deg=rule["diverged_deg"],
        tau_max=_tau_max(sc),
        verdict=bool(verdict_stop and rule["exact_stop"]),
    )


def _simulate(sc, rule: dict, verdict_stop: bool) -> dict:
    """One run; ``holds`` from the decided stop or, at the run's end, from the monitor."""
    from ..cosim.inprocess import build_pair, run_inprocess
    from ..harness.monitors import evaluate
    from ..harness.requirements import load_requirements

    t0 = time.perf_counter()
    plant, ctrl = build_pair(sc)
    w = watch_for(sc, rule, verdict_stop, plant.output_slices["q"])
    tr = run_inprocess(sc, pair=(plant, ctrl), watch=w)
    rob = None
    if w.stop is None:
        res = evaluate(load_requirements(rule.get("requirements_dir"))[CONV_REQ].criterion, tr)
        rob = None if res.robustness is None else float(res.robustness)
        holds = rob is not None and math.isfinite(rob) and rob >= 0.0 and tr.meta.get("status") == "ok"
        stop = "end" if tr.meta.get("status") == "ok" else str(tr.meta.get("status"))
    else:
        holds, stop = w.stop == "holds", w.stop
    return {
        "holds": bool(holds),
        "robustness": rob,
        "stop": stop,
        "t_end_s": float(tr.t[-1]) if len(tr.t) else 0.0,
        "peak_abs_torque_Nm": float(w.peak_abs_torque_Nm),
        "wall_s": time.perf_counter() - t0,
    }


# =============================================================================== cache
def _fingerprint(sc, rule: dict, mode: str, code: str) -> str:
    d = sc.to_dict()
    d.pop("name", None)
    dist = d["disturbance"]
    if not np.any(np.asarray(dist["amplitude_Nm"], float)) and not np.any(np.asarray(dist["bias_Nm"], float)):
        d["disturbance"] = {"none": True}  # no disturbance: its frequency, phase and shape do not matter
    mf = Path(d["model_file"])
    d["model_file"] = {"name": mf.name, "sha256": hashlib.sha256(mf.read_bytes()).hexdigest()}
    keep = {k: rule[k] for k in ("formula", "T_s", "dwell_s", "tol_deg", "sample_s", "exact_stop", "diverged_deg")}
    blob = json.dumps(
        {"format": CACHE_FORMAT, "mode": mode, "scenario": d, "rule": keep, "code": code}, sort_keys=True, default=float
    )
    return hashlib.sha256(blob.encode()).hexdigest()


_RESULT_KEYS = {"holds": bool, "stop": str, "t_end_s": float, "peak_abs_torque_Nm": float}


def _read_cache(path: Path, fp: str):
    """The cached result, or None when missing, unreadable or not this fingerprint's."""
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        res = d["result"]
        ok = (
            d.get("fingerprint") == fp
            and d.get("format") == CACHE_FORMAT
            and all(isinstance(res.get(k), t) for k, t in _RESULT_KEYS.items())
            and (res.get("robustness") is None or isinstance(res["robustness"], float))
        )
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return res if ok else None


def _write_cache(path: Path, fp: str, res: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic.write_text(path, json.dumps({"format": CACHE_FORMAT, "fingerprint": fp, "result": res}))


def _cached_run(sc, rule, mode, settings, stats) -> dict:
    fp = _fingerprint(sc, rule, mode, settings["code"])
    path = Path(settings["cache_dir"]) / f"{fp}.json"
    res = _read_cache(path, fp)
    if res is None:
        res = _simulate(sc, rule, verdict_stop=(mode == "verdict"))
        _write_cache(path, fp, res)
        stats["computed"] += 1
    else:
        stats["cached"] += 1
    stats["run_wall_s"] += float(res.get("wall_s", 0.0))
    return res


# =============================================================================== cells
def cell_evaluator(cell: dict, settings: dict, stats: dict) -> tuple:
    """The runs of one cell: its scenario at scale 1 and ``at(alpha, mode="verdict")``, one cached
    run at disturbance scale alpha (what :func:`run_cell` brackets and
    :mod:`verification.study.flight_margin` decides on).

    Parameters
    ----------
    cell : dict
        One of :meth:`MapGrid.cells`.
    settings : dict
        ``rule`` (:func:`convergence_rule`), ``cache_dir``, ``code`` (source hash).
    stats : dict
        ``computed``, ``cached`` (counts) and ``run_wall_s`` (s), added to by every call of ``at``.

    Returns
    -------
    (Scenario, callable(float, str) -> dict)
        ``at`` returns ``holds``, ``robustness`` (deg or None), ``stop``, ``t_end_s``,
        ``peak_abs_torque_Nm``, ``wall_s``; ``mode`` "verdict" stops on the decided verdict,
        "full" runs to the end.
    """
    rule = settings["rule"]
    sc1, ref = cell_scenario(cell, rule["duration_s"], flight=bool(settings.get("flight", False)))

    def at(alpha, mode="verdict"):
        return _cached_run(scale_disturbance(sc1, alpha, ref), rule, mode, settings, stats)

    return sc1, at


def run_cell(cell: dict, settings: dict) -> dict:
    """Worker: bracket alpha* of one cell and measure its peak torque at 0.5 alpha* (picklable I/O).

    Parameters
    ----------
    cell : dict
        One of :meth:`MapGrid.cells`.
    settings : dict
        ``rule`` (:func:`convergence_rule`), ``cache_dir``, ``code`` (source hash).
    """
    stats = {"computed": 0, "cached": 0, "run_wall_s": 0.0}
    t0 = time.perf_counter()
    sc1, at = cell_evaluator(cell, settings, stats)
    b = cell_bracket(at)
    task, law, eta = MAP_CONTROLLERS[cell["key"]]
    half = 0.5 * (ALPHA_MAX if b["at_top"] else b["alpha_star"])
    pk = at(half, "full")
    runs = [
        {
            "alpha": a,
            "holds": r["holds"],
            "stop": r["stop"],
            "t_end_s": r["t_end_s"],
            "peak_abs_torque_Nm": r["peak_abs_torque_Nm"],
        }
        for a, r in b["runs"].items()
    ]
    return {
        "task": task,
        "controller": law,
        "eta": eta,
        "key": cell["key"],
        "clip_alpha": _clip_alpha(sc1),
        "observer_gain": cell["observer_gain"],
        "shape": cell["shape"],
        "base": cell["base"],
        "frequency_Hz": cell["frequency_Hz"],
        "alpha_star": b["alpha_star"],
        "alpha_bracket": b["alpha_bracket"],
        "at_top": b["at_top"],
        "note": b["note"],
        "peak_alpha": half,
        "peak_at_half_alpha_Nm": pk["peak_abs_torque_Nm"],
        "holds_at_half_alpha": pk["holds"],
        "runs": runs,
        "simulations": stats["computed"],
        "cached": stats["cached"],
        "run_wall_s": stats["run_wall_s"],
        "wall_s": time.perf_counter() - t0,
    }


def _clip_alpha(sc) -> float | None:
    """The scale alpha at which the disturbance (amplitude + |bias|) on its largest active joint alone
    equals the controller's torque clip: beyond it no law can cancel it (None: no disturbance)."""
    pas = set(int(i) for i in sc.passive_index)
    amp = np.broadcast_to(np.abs(np.asarray(sc.dist_amplitude, float)), (sc.n,))
    bias = np.broadcast_to(np.abs(np.asarray(sc.dist_bias, float)), (sc.n,))
    d = max((amp[i] + bias[i] for i in range(sc.n) if i not in pas), default=0.0)
    return float(_tau_max(sc) / d) if d > 0 else None


def _code_hash() -> str:
    from ..fmu.build import content_hash

    return content_hash()


def run_map(
    out,
    grid: MapGrid | None = None,
    *,
    workers=None,
    scheduler=None,
    duration=None,
    requirements_dir=None,
    progress=None,
    executor=None,
    flight: bool = False,
) -> dict:
    """Run the map and write ``map.json`` into ``out``.

    Parameters
    ----------
    out : path-like
        Output folder (created); the cache is ``out/map_cache``.
    grid : MapGrid, optional
        Default: the full grid with :func:`default_observer_gains`.
    workers, scheduler : optional
        The executor (:func:`verification.harness.executors.make_executor`).
    duration : float, optional
        Override the run length (s; tests only: a run shorter than the criterion's horizon is
        judged by the early stop or counts as not holding).
    executor : Executor, optional
        Use this one (tests).
    flight : bool
        Every cell in the flight configuration on the flight arm at the "nominal" hardware profile
        (:func:`cell_scenario`); map.json's ``configuration`` is then ``"flight"``, else ``"paper"``.

    Returns
    -------
    dict
        The map.json content, with ``path``.
    """
    from ..harness.executors import make_executor

    grid = (grid or MapGrid(observer_gains=default_observer_gains())).checked()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rule = convergence_rule(requirements_dir)
    rule["requirements_dir"] = None if requirements_dir is None else str(requirements_dir)
    if duration is not None:
        rule["duration_s"] = float(duration)
    settings = {"rule": rule, "cache_dir": str(out / "map_cache"), "code": _code_hash(), "flight": bool(flight)}
    cells = grid.cells()
    t0 = time.perf_counter()
    done = [None] * len(cells)
    ex = executor or make_executor(workers, scheduler)
    try:
        for i, res in ex.map_unordered(run_cell, cells, settings):
            done[i] = res
            n = sum(d is not None for d in done)
            if progress:
                progress(_line(res, n, len(cells)))
            if n < len(cells):  # a partial map.json after every cell (complete: false)
                _write_map(out, _document(grid, rule, [d for d in done if d is not None], t0, ex, False, settings))
    finally:
        if executor is None:
            ex.close()
    doc = _document(grid, rule, done, t0, ex, True, settings)
    doc["path"] = _write_map(out, doc)
    return doc


def _document(grid, rule, done, t0, ex, complete, settings) -> dict:
    wall = time.perf_counter() - t0
    code = settings["code"]
    return {
        "schema": MAP_SCHEMA,
        "configuration": "flight" if settings.get("flight") else "paper",
        "criterion": {k: v for k, v in rule.items() if k != "requirements_dir"},
        "alpha_rule": {
            "source": "verification.harness.alpha",
            "ALPHA_MAX": ALPHA_MAX,
            "ALPHA_RTOL": ALPHA_RTOL,
            "start": 1.0,
        },
        "shapes": {
            "equal": "the study scenario's amplitudes on every active joint",
            "shoulder": "the study scenario's amplitudes on joints 1-3, zero on joints 4-7",
        },
        "bases": dict(BASES),
        "grid": dataclasses.asdict(grid),
        "cells": done,
        "simulations": sum(d["simulations"] for d in done),
        "cached_runs": sum(d["cached"] for d in done),
        "run_wall_s": sum(d.get("run_wall_s", 0.0) for d in done),
        "wall_time_s": wall,
        "workers": getattr(ex, "workers", 1),
        "complete": bool(complete),
        "code_hash": code,
        "generated_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def _write_map(out: Path, doc: dict) -> Path:
    body = json.dumps({k: v for k, v in doc.items() if k != "path"}, indent=1, allow_nan=False)
    return atomic.write_text(out / MAP_FILE, body + "\n")


def _line(c: dict, n: int, total: int) -> str:
    return (
        f"  [{n}/{total}] {c['key']:<15} K_o={c['observer_gain']:<4g} {c['shape']:<8} {c['base']:<10} "
        f"{c['frequency_Hz']:7.4f} Hz  alpha* {fmt_alpha(c):>8}  peak@alpha*/2 "
        f"{c['peak_at_half_alpha_Nm']:9.1f} N.m  ({c['simulations']} runs, {c['cached']} cached, "
        f"{c['wall_s']:.0f} s)"
    )


# =============================================================================== options
def _csv(text, conv, name):
    if text is None:
        return None
    vals = [v.strip() for v in str(text).split(",") if v.strip()]
    try:
        return tuple(conv(v) for v in vals)
    except ValueError:
        raise FreeswingInputError(f"--{name} {text!r}: allowed: a comma-separated list of numbers") from None


def grid_from_options(args) -> MapGrid:
    """The grid of ``freeswing compare --map [--quick] [--controllers K,..] [--frequencies F,..]
    [--shapes ..] [--bases ..] [--observer-gains ..]`` (comma-separated lists; ``--quick``:
    :data:`QUICK_GRID` for the axes not given).

    Raises
    ------
    FreeswingInputError
        A list that does not parse or a value outside its axis (:meth:`MapGrid.checked`).
    """
    q = QUICK_GRID if bool(getattr(args, "quick", False)) else {}
    pick = {
        "controllers": _csv(getattr(args, "controllers", None), str, "controllers"),
        "frequencies": _csv(getattr(args, "frequencies", None), float, "frequencies"),
        "shapes": _csv(getattr(args, "shapes", None), str, "shapes"),
        "bases": _csv(getattr(args, "bases", None), str, "bases"),
        "observer_gains": _csv(getattr(args, "observer_gains", None), float, "observer-gains"),
    }
    kw: dict[str, Any] = {k: (v if v is not None else q.get(k)) for k, v in pick.items()}
    kw = {k: v for k, v in kw.items() if v is not None}
    return dataclasses.replace(MapGrid(observer_gains=default_observer_gains()), **kw).checked()
