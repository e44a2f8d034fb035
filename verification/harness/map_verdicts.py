"""The verdicts of the robustness map's requirements (requirements/robustness.toml), computed from a
map (map.json of ``freeswing compare --map``, read through :mod:`verification.study.map_file`).

CTL-ROB-002 (:func:`map_claim`) is CTL-ROB-001's claim as a margin over a region: with the observer
off, AFTSMC at eta = 0.1 tolerates at least the disturbance scale of TSMC at the same eta = 0.1
(task 1) in every cell of the band, for both disturbance shapes and both bases:
alpha*(AFTSMC 0.1) >= alpha*(TSMC 0.1). (CTL-ROB-001 asks that TSMC fail where AFTSMC converges,
which small disturbances defeat; the margin comparison does not depend on where in the envelope one
looks.) A pair where both hold at the bracket's top (alpha* >= ALPHA_MAX for both) does not
contradict the statement and is counted apart. :func:`map_claim` takes other pairs too (the
report's map panel uses it for the paper's small-against-large ordering, :data:`ORDERING_PAIRS`,
which is not a requirement).

CTL-ROB-003 (:func:`flight_margin_claim`) is the flight configuration's margin: AFTSMC at eta = 0.3
with the observer at its flight gain keeps alpha* >= :data:`FLIGHT_MIN_ALPHA` in every cell of both
tasks (a cell that holds at the top counts as holding).

Each is judged only on a map of its configuration (:func:`map_configuration`): CTL-ROB-002 on the
paper's laws (``freeswing compare --map``), CTL-ROB-003 on the flight configuration (``freeswing
compare --map --flight``); a map of the other configuration is INCONCLUSIVE for it.

Each verdict is PASS when every pair / cell holds, FAIL when one does not (the worst is named),
INCONCLUSIVE when the map does not cover the requirement's grid (incomplete map, a missing cell,
fewer than 8 frequencies spanning 0.02-2 Hz, a shape or a base missing). :func:`check_from_map` is
the form ``freeswing verify`` runs them in (the checks ``map-same-eta-margin`` and
``map-flight-margin`` of :data:`verification.harness.checks.CHECKS`): it also refuses a map
computed on other FMU sources than the current ones.

CTL-ROB-003 needs alpha* only against 2, which the bracket rule decides from its runs at alpha = 1
and 2 (:mod:`verification.study.flight_margin`). :func:`flight_margin_check` judges it from the map
when the map decides it (complete, current sources, covering the cells), else from those 128 runs
(:func:`flight_runs_claim`): a fresh clone without a map still gets a PASS or a FAIL.
"""

from __future__ import annotations

__all__ = [
    "MAP_REQ",
    "MAP_REQ_PAIRS",
    "ORDERING_PAIRS",
    "MIN_FREQUENCIES",
    "BAND_HZ",
    "map_claim",
    "map_configuration",
    "FLIGHT_REQ",
    "FLIGHT_KEYS",
    "FLIGHT_MIN_ALPHA",
    "flight_margin_claim",
    "flight_runs_claim",
    "check_from_map",
    "flight_margin_check",
    "MAP_FOLDERS",
    "default_map_dirs",
    "find_map",
]

MAP_REQ = "CTL-ROB-002"
MAP_REQ_PAIRS = (("t1-aftsmc-0.1", "t1-tsmc-0.1"),)
#: the paper's ordering, small eta against large eta (reported, not required)
ORDERING_PAIRS = (("t1-aftsmc-0.1", "t1-tsmc-1.5"), ("t2-aftsmc-0.05", "t2-tsmc-1.0"))
MIN_FREQUENCIES = 8
BAND_HZ = (0.02, 2.0)
FLIGHT_REQ = "CTL-ROB-003"
#: the flight configuration's cells: AFTSMC eta = 0.3 on each task
FLIGHT_KEYS = ("t1-aftsmc-0.3", "t2-aftsmc-0.3")
#: the margin CTL-ROB-003 asks of the flight configuration: twice the study's disturbance (6 dB)
FLIGHT_MIN_ALPHA = 2.0
#: configuration -> the folder ``freeswing compare --map`` writes it to by default, beside ``out/``
#: (``out/compare``, ``out/compare-flight``): where ``freeswing verify`` looks without ``--map``
MAP_FOLDERS = {"paper": "compare", "flight": "compare-flight"}


def _alpha(c):
    return (float(c["alpha_bracket"][0]), False) if c["at_top"] else (float(c["alpha_star"]), True)


def map_claim(doc: dict, pairs=MAP_REQ_PAIRS) -> dict:
    """CTL-ROB-002 on a map: ``verdict`` (PASS / FAIL / INCONCLUSIVE), ``detail`` (one line), ``pairs``."""
    cells = [c for c in (doc or {}).get("cells", []) if c is not None and c["observer_gain"] == 0.0]
    idx = {(c["key"], c["shape"], c["base"], c["frequency_Hz"]): c for c in cells}
    fs = sorted({c["frequency_Hz"] for c in cells})
    shapes = sorted({c["shape"] for c in cells})
    bases = sorted({c["base"] for c in cells})
    which, pairs, missing = pairs, [], 0
    for better, ref in which:
        for s in shapes:
            for b in bases:
                for f in fs:
                    cb, cr = idx.get((better, s, b, f)), idx.get((ref, s, b, f))
                    if cb is None or cr is None:
                        missing += 1
                        continue
                    (a, ea), (r, er) = _alpha(cb), _alpha(cr)
                    if not ea and not er:
                        ok = None  # both hold at the top
                    elif ea and not er:
                        ok = False if a < r else None
                    else:
                        ok = a >= r
                    pairs.append(
                        {
                            "better": better,
                            "reference": ref,
                            "shape": s,
                            "base": b,
                            "frequency_Hz": f,
                            "alpha_better": a,
                            "alpha_reference": r,
                            "holds": ok,
                        }
                    )
    bad = [p for p in pairs if p["holds"] is False]
    good = [p for p in pairs if p["holds"] is True]
    top = [p for p in pairs if p["holds"] is None]
    gaps = _coverage_gaps(doc, fs, shapes, bases, "paper")
    if missing:
        gaps.append(f"{missing} cells of a pair missing")
    head = f"{len(good)} of {len(pairs)} cell pairs hold, {len(bad)} do not, {len(top)} hold to the top for both"
    if _wrong_configuration(doc, "paper"):
        verdict, detail = "INCONCLUSIVE", head + "; " + "; ".join(gaps)
    elif bad:
        worst = min(bad, key=lambda p: p["alpha_better"] / max(p["alpha_reference"], 1e-12))
        verdict = "FAIL"
        detail = (
            f"{head}; worst: {worst['better']} alpha* {worst['alpha_better']:.3g} < "
            f"{worst['reference']} "
            f"{worst['alpha_reference']:.3g} at {worst['frequency_Hz']:.3g} Hz, {worst['shape']}, "
            f"{worst['base']}"
        )
    elif gaps or not good:
        verdict, detail = "INCONCLUSIVE", head + "; " + "; ".join(gaps or ["no decided pair"])
    else:
        verdict, detail = "PASS", head
    uid = MAP_REQ if tuple(which) == MAP_REQ_PAIRS else None
    return {"uid": uid, "verdict": verdict, "detail": detail, "pairs": pairs}


def map_configuration(doc: dict) -> str:
    """The configuration a map's cells ran in: ``"flight"`` (``freeswing compare --map --flight``) or
    ``"paper"`` (the paper's laws on the paper's arm; also a map.json that does not record it)."""
    return str((doc or {}).get("configuration", "paper"))


def default_map_dirs(out) -> tuple:
    """The map folders beside the report folder ``out`` (:data:`MAP_FOLDERS`: ``compare/``,
    ``compare-flight/``), where ``freeswing verify`` looks without ``--map``."""
    from pathlib import Path

    return tuple(Path(out).parent / name for name in MAP_FOLDERS.values())


def find_map(map_dirs, configuration: str):
    """The folder of ``map_dirs`` (paths, in order) whose map.json is of ``configuration``
    (:func:`map_configuration`); without one, the first folder that holds a map (its check then says
    which configuration it ran), else the first folder (its check says there is no map there);
    None when ``map_dirs`` is empty."""
    from pathlib import Path

    from ..study.map_file import load_map

    dirs = [Path(d) for d in map_dirs]
    docs = [load_map(d) for d in dirs]
    for d, doc in zip(dirs, docs, strict=True):
        if doc is not None and map_configuration(doc) == configuration:
            return d
    return next((d for d, doc in zip(dirs, docs, strict=True) if doc is not None), dirs[0] if dirs else None)


def _wrong_configuration(doc, configuration) -> bool:
    return bool(doc) and map_configuration(doc) != configuration


def _coverage_gaps(doc, fs, shapes, bases, configuration) -> list:
    """What keeps the map from covering a requirement's grid in ``configuration`` (empty: it does)."""
    in_band = [f for f in fs if BAND_HZ[0] <= f <= BAND_HZ[1]]
    gaps = []
    if not doc or not doc.get("complete", False):
        gaps.append("the map is incomplete")
    if _wrong_configuration(doc, configuration):
        have = map_configuration(doc)
        gaps.append(f"the map ran the {have} configuration (this requirement is judged on the {configuration} one)")
    spans = bool(in_band) and min(in_band) <= BAND_HZ[0] and max(in_band) >= BAND_HZ[1]
    if len(in_band) < MIN_FREQUENCIES or not spans:
        gaps.append(
            f"{len(in_band)} frequencies in {BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz "
            f"(need >= {MIN_FREQUENCIES} spanning the band)"
        )
    if set(shapes) != {"equal", "shoulder"} or set(bases) != {"free-flyer", "station"}:
        gaps.append(f"shapes {shapes}, bases {bases} (need both of each)")
    return gaps


def _flight_gain() -> float:
    from controller_fmu.observer import FLIGHT_GAIN

    return float(FLIGHT_GAIN)


def flight_margin_claim(
    doc: dict, keys=FLIGHT_KEYS, min_alpha: float = FLIGHT_MIN_ALPHA, gain: float | None = None
) -> dict:
    """CTL-ROB-003 on a map: alpha* >= ``min_alpha`` in every cell of ``keys`` at observer ``gain``
    (1/s; default the controller's flight gain). Returns ``uid``, ``verdict``, ``detail``, ``cells``."""
    g = _flight_gain() if gain is None else float(gain)
    every = [c for c in (doc or {}).get("cells", []) if c is not None]
    cells = [c for c in every if c["key"] in keys and abs(c["observer_gain"] - g) <= 1e-9 * max(1.0, g)]
    fs = sorted({c["frequency_Hz"] for c in every})
    shapes = sorted({c["shape"] for c in every})
    bases = sorted({c["base"] for c in every})
    have = {(c["key"], c["shape"], c["base"], c["frequency_Hz"]) for c in cells}
    missing = sum(1 for k in keys for s in shapes for b in bases for f in fs if (k, s, b, f) not in have)
    judged = []
    for c in cells:
        a, exact = _alpha(c)
        judged.append(
            {
                "key": c["key"],
                "shape": c["shape"],
                "base": c["base"],
                "frequency_Hz": c["frequency_Hz"],
                "alpha": a,
                "at_top": not exact,
                "holds": a >= min_alpha,
            }
        )
    gaps = _coverage_gaps(doc, fs, shapes, bases, "flight")
    if missing:
        gaps.append(f"{missing} cells of {', '.join(keys)} at observer gain {g:.3g} 1/s missing")
    bad = [c for c in judged if not c["holds"]]
    head = f"{len(judged) - len(bad)} of {len(judged)} cells have alpha* >= {min_alpha:g}"
    if judged:
        low = min(judged, key=lambda c: c["alpha"])
        head += (
            f" (lowest: {low['key']} {'>= ' if low['at_top'] else ''}{low['alpha']:.3g} at "
            f"{low['frequency_Hz']:.3g} Hz, {low['shape']}, {low['base']})"
        )
    if _wrong_configuration(doc, "flight"):  # its cells are not the flight configuration's: no verdict
        verdict, head = "INCONCLUSIVE", head + "; " + "; ".join(gaps)
    elif bad:
        verdict = "FAIL"
    elif gaps or not judged:
        verdict, head = "INCONCLUSIVE", head + "; " + "; ".join(gaps or ["no cell"])
    else:
        verdict = "PASS"
    uid = FLIGHT_REQ if (tuple(keys) == FLIGHT_KEYS and min_alpha == FLIGHT_MIN_ALPHA and gain is None) else None
    return {"uid": uid, "verdict": verdict, "detail": head, "cells": judged}


def check_from_map(claim, map_dir) -> tuple:
    """A map verdict as a check: ``claim`` (:func:`map_claim` or :func:`flight_margin_claim`) on the
    map in ``map_dir``; returns (verdict, detail).

    INCONCLUSIVE when there is no map there, or when it was computed on FMU sources other than the
    current ones (its ``code_hash`` is not :func:`verification.fmu.build.content_hash`); the detail
    names the map file, its sha256 and when it was generated.
    """
    import hashlib
    from pathlib import Path

    from ..fmu.build import content_hash
    from ..study.map_file import MAP_FILE, load_map

    path = Path(map_dir) / MAP_FILE if map_dir is not None else None
    doc = load_map(map_dir) if map_dir is not None else None
    if doc is None:
        where = f"no robustness map at {path}" if path else "no robustness map given"
        return "INCONCLUSIVE", (
            f"{where}: run `freeswing compare --map` (the paper's laws) or `freeswing compare --map "
            f"--flight` (the flight configuration) with --out DIR and give `freeswing verify --map DIR` "
            f"(default: compare/ and compare-flight/ beside the report folder)"
        )
    assert path is not None  # a map was loaded from it
    sha = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    src = f"map {path} (sha256 {sha}, generated {doc.get('generated_at', '?')})"
    code = content_hash()
    if doc.get("code_hash") != code:
        return "INCONCLUSIVE", (
            f"{src} was computed on other FMU sources (code hash "
            f"{doc.get('code_hash') or 'not recorded'}, now {code}): run the map again"
        )
    r = claim(doc)
    return r["verdict"], f"{r['detail']}; {src}"


def _cell_name(c) -> str:
    return f"{c['key']} at {c['frequency_Hz']:.3g} Hz, {c['shape']}, {c['base']}"


def flight_runs_claim(doc: dict) -> dict:
    """CTL-ROB-003 from the runs at alpha = 1 and 2 (:func:`verification.study.flight_margin.flight_margin_runs`'
    document): PASS when every one of its cells has alpha* >= 2, FAIL when one has not, INCONCLUSIVE
    when a cell has no result. Returns ``uid``, ``verdict``, ``detail``."""
    res = [r for r in doc.get("results", []) if r is not None]
    n = len(doc.get("cells", []))
    bad = [r for r in res if not r["holds"]]
    head = (
        f"{len(res) - len(bad)} of {n} cells hold at alpha = 1 and 2 (the bracket rule's first runs): "
        f"alpha* >= {doc['min_alpha']:g}"
    )
    if bad:
        low = min(bad, key=lambda r: (r["below"] is not None, r["below"] or 0.0))
        if low["bracket"] is not None:
            b = low["bracket"]
            how = "alpha* >= 64 (top)" if b["at_top"] else f"alpha* {b['alpha_star']:.3g} (full bracket)"
        else:
            how = f"alpha* < {low['below']:g}"
        head += f"; lowest: {how}, {_cell_name(low)}"
    else:
        held = [(x["t_end_s"], r) for r in res for x in r["runs"] if x["alpha"] == doc["min_alpha"]]
        if held:
            t, r = max(held, key=lambda p: p[0])
            head += f"; latest to hold at alpha = {doc['min_alpha']:g}: {_cell_name(r)}, decided at {t:.2f} s"
    if bad:
        verdict = "FAIL"
    elif len(res) < n or not n:
        verdict, head = "INCONCLUSIVE", f"{head}; {n - len(res)} cells without a result"
    else:
        verdict = "PASS"
    return {"uid": FLIGHT_REQ, "verdict": verdict, "detail": head}


def flight_margin_check(map_dir, flight_runs=None) -> tuple:
    """CTL-ROB-003 as a check: from the map in ``map_dir`` when it decides it (:func:`check_from_map`
    with :func:`flight_margin_claim` gives PASS or FAIL), else from ``flight_runs()`` (the 128-run
    document, :func:`flight_runs_claim`; None: INCONCLUSIVE, the map's reason). Returns (verdict, detail);
    the detail names the source it used."""
    verdict, detail = check_from_map(flight_margin_claim, map_dir)
    if verdict != "INCONCLUSIVE" or flight_runs is None:
        return verdict, (f"from the robustness map: {detail}" if verdict != "INCONCLUSIVE" else detail)
    doc = flight_runs()
    r = flight_runs_claim(doc)
    runs = sum(len(c["runs"]) for c in doc.get("results", []) if c is not None)
    if doc.get("cached"):
        how = f"read from {doc.get('path')}"
    else:
        how = f"{doc.get('simulations', 0)} simulated in {doc.get('wall_s', 0.0):.0f} s, kept in {doc.get('path')}"
    why = detail.split(": run")[0]
    return r["verdict"], f"from the {runs}-run check: {r['detail']}; {how}; not from the map ({why})"
