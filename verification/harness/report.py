"""The verification report: index.html, evidence/<uid>.json, junit.xml, matrix.csv, plots.

Layout of the report directory (docs/verification.md §10)::

    index.html                 summary, verification matrix, one section per requirement
    evidence/<uid>.json        the evidence record: verdict, worst case, runs, provenance
    counterexamples/<uid>-<k>.toml   failing scenarios, runnable with `freeswing simulate`
    plots/<uid>.png            the worst run of each requirement
    junit.xml                  one testcase per requirement (properties uid, verdict, robustness)
    matrix.csv                 the matrix as a table

The directory is written atomically: everything goes to a temporary sibling directory first,
which then replaces the old report in two renames, so an existing report is never left
half-overwritten. Requirement text is HTML-escaped (Jinja2 autoescape). Evidence files hold
nothing that depends on the executor or the worker count (no wall times); ``generated_at`` is
the only timestamp.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import math
import shutil
from pathlib import Path
from xml.etree import ElementTree as ET

from ..atomic import atomic_directory
from ..scenario import TASK_NAMES
from .evidence import _stats, evidence_record, toml_dumps
from .monitors import FAIL, INCONCLUSIVE, NOT_RUN, VERDICTS
from .requirements import METHODS, RequirementSet

__all__ = ["write_report", "atomic_directory", "fmt_robustness", "tree_order", "worst_timing", "MAP_PANEL_UIDS"]


_TEMPLATES = Path(__file__).parent / "templates"


def _num(x):
    if x is None:
        return None
    if isinstance(x, str):
        return float(x)
    return float(x)


def _g(x, digits=3) -> str:
    x = _num(x)
    if x is None:
        return "—"
    if not math.isfinite(x):
        return "∞" if x > 0 else "−∞"
    if x == 0:
        return "0"
    a = abs(x)
    if 1e-3 <= a < 1e5:
        import numpy as np

        s = np.format_float_positional(x, precision=digits, unique=False, fractional=False, trim="-")
    else:
        s = f"{x:.{digits - 1}e}"
    return s.replace("-", "−")


def fmt_robustness(rob, unit, bound) -> tuple:
    """(value text, % of bound text)."""
    r = _num(rob)
    if r is None:
        return "—", "—"
    u = "" if unit in ("1", None) else f" {unit}"
    val = _g(r) + u
    b = _num(bound)
    if b is None or b == 0 or not math.isfinite(r):
        return val, "—"
    return val, f"{_g(100.0 * r / abs(b), 4 if abs(r / b) > 0.999 else 3)} %"


def worst_timing(o) -> dict:
    """Worst timing over the runs of an outcome: the smallest time margin of deadline criteria
    (and how many runs never settled), the earliest first violation of invariants."""
    res = [r.result for r in o.runs if r.result.get("robustness") is not None]
    dl = [x for x in res if x.get("timing") == "deadline"]
    out = {"time_margin_s": None, "never_settled": 0, "first_violation_s": None}
    if dl:
        margins = [_num(x["time_margin_s"]) for x in dl if x.get("time_margin_s") is not None]
        out["never_settled"] = sum(1 for x in dl if x.get("settle_time_s") is None)
        out["time_margin_s"] = min(margins) if margins else None
    fv = [_num(x["first_violation_s"]) for x in res if x.get("first_violation_s") is not None]
    out["first_violation_s"] = min(fv) if fv else None
    return out


def _fmt_margin(o) -> str:
    w = worst_timing(o)
    if w["never_settled"]:
        n = w["never_settled"]
        return f"never settled ({n} run{'s' if n > 1 else ''})"
    if w["time_margin_s"] is not None:
        v = w["time_margin_s"]
        return ("+" if v >= 0 else "") + _g(v) + " s"
    if w["first_violation_s"] is not None:
        return f"violated at {_g(w['first_violation_s'])} s"
    return "—"


def _point_value(v) -> str:
    """One envelope point's value as text (a number to 4 digits; a name, such as a reported
    point's ``hardware_profile``, as it is)."""
    return v if isinstance(v, str) else _g(v, 4)


def _point_text(point: dict) -> str:
    parts = []
    for k, v in sorted(point.items()):
        parts.append(f"{k}={_point_value(v)}")
    return ", ".join(parts) or "nominal"


# ============================================================================ TOML writer
def _seconds(x) -> str:
    """A time for the report table: ``"1.23 s"``, or an em dash when there is none."""
    return "—" if x is None else _g(x) + " s"


def _plot(req, o, path: Path) -> bool:
    """PNG of the worst run: passive angles and their error to target, sliding variables,
    active torques, base attitude, and a summary of the run (matplotlib Agg)."""
    data = o.worst_plot
    if not data or "t" not in data:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    c = req.criterion
    w = o.worst
    t = np.asarray(data["t"])
    fig, axs = plt.subplots(3, 2, figsize=(11, 8.6), dpi=100)
    fig.patch.set_facecolor("white")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    joints = data.get("passive_joints", [])
    targets = data.get("target_deg", [])
    variants = sorted((data.get("variants") or {}).items())
    dotted = (0, (1, 1.5))

    ax = axs[0, 0]
    if "passive_q_deg" in data:
        q = np.asarray(data["passive_q_deg"])
        for i, j in enumerate(joints):
            ax.plot(t, q[:, i], color=colors[i % len(colors)], lw=1.4, label=f"joint {j}")
            if i < len(targets):
                ax.axhline(targets[i], color=colors[i % len(colors)], ls="--", lw=0.9, alpha=0.8)
        for vname, vd in variants:
            if "passive_q_deg" in vd:
                vq = np.asarray(vd["passive_q_deg"])
                for i, j in enumerate(joints):
                    ax.plot(
                        vd["t"],
                        vq[:, i],
                        color=colors[i % len(colors)],
                        lw=1.0,
                        ls=dotted,
                        label=f"joint {j} ({vname})",
                    )
        ax.legend(fontsize=8, loc="best", frameon=False)
    ax.set_title(
        "passive joint angles (deg; dashed: target" + ("; dotted: variant run)" if variants else ")"), fontsize=10
    )

    ax = axs[0, 1]
    if "passive_q_deg" in data and targets:
        q = np.asarray(data["passive_q_deg"])
        for i, j in enumerate(joints):
            ax.plot(
                t,
                np.maximum(np.abs(q[:, i] - targets[i]), 1e-6),
                color=colors[i % len(colors)],
                lw=1.3,
                label=f"joint {j}",
            )
        for vname, vd in variants:
            if "passive_q_deg" in vd:
                vq = np.asarray(vd["passive_q_deg"])
                for i, j in enumerate(joints):
                    ax.plot(
                        vd["t"],
                        np.maximum(np.abs(vq[:, i] - targets[i]), 1e-6),
                        color=colors[i % len(colors)],
                        lw=1.0,
                        ls=dotted,
                        label=f"joint {j} ({vname})",
                    )
        ax.set_yscale("log")
        if c is not None and c.unit == "deg" and c.bound and "passive" in " ".join(str(r) for _, r in c.signals):
            ax.axhline(c.bound, color="#cf222e", ls=":", lw=1.2, label=f"tolerance {_g(c.bound)} deg")
        ax.legend(fontsize=8, loc="best", frameon=False)
    ax.set_title("passive joint error |θ − θ_target| (deg, log)", fontsize=10)

    ax = axs[1, 0]
    if "s" in data:
        sv = np.asarray(data["s"])
        for i in range(sv.shape[1]):
            ax.plot(t, sv[:, i], lw=1.1, label=f"s{i + 1}")
        ax.legend(fontsize=8, loc="best", frameon=False, ncol=2)
        a = np.abs(sv[np.isfinite(sv)])
        if a.size and a.max() > 1e3 * max(np.median(a), 1e-12):
            ax.set_yscale("symlog", linthresh=max(1e-9, float(np.median(a))))
    ax.set_title("sliding variables s (rad/s)", fontsize=10)

    ax = axs[1, 1]
    if "tau_active" in data:
        tau = np.asarray(data["tau_active"])
        for i, j in enumerate(data.get("active_joints", [])):
            ax.plot(t, tau[:, i], lw=1.0, label=f"joint {j}")
        named = " ".join(str(r) for _, r in c.signals) if c is not None else ""
        if c is not None and c.unit == "N.m" and c.bound and tau.size and "tau_abs" in named:
            for sgn in (1, -1):
                if np.max(sgn * tau) > 0.3 * c.bound:  # the rating on the side(s) the torque goes
                    ax.axhline(sgn * c.bound, color="#cf222e", ls=":", lw=1.2)
        ax.legend(fontsize=7, loc="best", frameon=False, ncol=3)
        if tau.size and np.max(np.abs(tau)) > 50 * max(1e-9, np.percentile(np.abs(tau), 95)):
            ax.set_yscale("symlog", linthresh=max(1e-6, float(np.percentile(np.abs(tau), 95))))
    ax.set_title("active joint torques (N·m)", fontsize=10)

    ax = axs[2, 0]
    if "base_att_err_deg" in data:
        b = np.asarray(data["base_att_err_deg"])
        for i, lab in enumerate("xyz"):
            ax.plot(t, b[:, i], lw=1.1, label=lab)
        ax.plot(t, np.linalg.norm(b, axis=1), color="k", lw=1.4, label="angle")
        ax.legend(fontsize=8, loc="best", frameon=False, ncol=4)
    ax.set_title("base attitude deviation (deg)", fontsize=10)
    ax.set_xlabel("time (s)")
    axs[1, 0].set_xlabel("")
    for a in list(axs.flat)[:5]:
        a.grid(True, alpha=0.3)
        a.tick_params(labelsize=8)
        a.margins(x=0)
    axs[1, 1].set_xlabel("time (s)")

    ax = axs[2, 1]
    ax.axis("off")
    rob, pct = fmt_robustness(w.robustness if w else None, c.unit if c else "1", c.bound if c else None)
    res = w.result if w else {}
    lines = [
        ("requirement", req.uid),
        ("run", f"{w.kind} {w.index}: {TASK_NAMES.get(w.task, w.task)}, {w.controller}"),
        ("verdict", str(w.verdict)),
        ("robustness", f"{rob}  ({pct} of the bound)"),
    ]
    if res.get("settle_time_s") is not None:
        lines.append(("settled at", f"{_g(res['settle_time_s'])} s (time margin {_g(res.get('time_margin_s'))} s)"))
    if res.get("first_violation_s") is not None:
        lines.append(("first violation", f"{_g(res['first_violation_s'])} s"))
    for k, v in sorted(w.point.items()):
        lines.append((k, _point_value(v)))
    ax.text(
        0.0,
        1.0,
        "\n".join(f"{k}" for k, _ in lines),
        va="top",
        ha="left",
        fontsize=9,
        color="#59636e",
        transform=ax.transAxes,
        family="monospace",
    )
    ax.text(
        0.36,
        1.0,
        "\n".join(f"{v}" for _, v in lines),
        va="top",
        ha="left",
        fontsize=9,
        transform=ax.transAxes,
        family="monospace",
    )
    fig.suptitle(
        f"{req.uid} — worst run: {w.kind} {w.index}, {TASK_NAMES.get(w.task, w.task)}, {w.controller}"
        f" — robustness {rob}",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, format="png")
    plt.close(fig)
    return True


# ============================================================================ junit, csv
def _junit(reqs, outcomes, walls: dict) -> bytes:
    counts = {v: 0 for v in VERDICTS}
    for o in outcomes.values():
        counts[o.verdict] += 1
    suite = ET.Element(
        "testsuite",
        name="freeswing-verify",
        tests=str(len(outcomes)),
        failures=str(counts[FAIL]),
        errors=str(counts[INCONCLUSIVE]),
        skipped=str(counts[NOT_RUN]),
    )
    for req in reqs:
        o = outcomes[req.uid]
        tc = ET.SubElement(
            suite,
            "testcase",
            classname=f"requirements.{Path(req.file).stem}",
            name=f"{req.uid}: {req.title}",
            time=f"{walls.get(req.uid, 0.0):.3f}",
        )
        props = ET.SubElement(tc, "properties")
        rob = o.worst.robustness if o.worst else None
        for k, v in (
            ("uid", req.uid),
            ("verdict", o.verdict),
            ("robustness", "" if rob is None else repr(float(rob))),
            ("unit", req.criterion.unit if req.criterion else ""),
            ("runs", str(len(o.runs))),
            ("fingerprint", req.fingerprint),
        ):
            ET.SubElement(props, "property", name=k, value=v)
        if o.verdict == FAIL:
            ET.SubElement(tc, "failure", message=o.reason, type="FAIL").text = o.reason
        elif o.verdict == INCONCLUSIVE:
            ET.SubElement(tc, "error", message=o.reason, type="INCONCLUSIVE").text = o.reason
        elif o.verdict == NOT_RUN:
            ET.SubElement(tc, "skipped", message=f"NOT-RUN: {o.reason}")
    root = ET.Element("testsuites")
    root.append(suite)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


_CSV_COLS = [
    "uid",
    "title",
    "level",
    "method",
    "parents",
    "verdict",
    "own_verdict",
    "runs",
    "pass",
    "fail",
    "inconclusive",
    "worst_robustness",
    "unit",
    "pct_of_bound",
    "settle_time_s",
    "time_margin_s",
    "first_violation_s",
    "violation_upper_95",
    "evidence",
    "fingerprint",
]


def _matrix_rows(reqs, outcomes) -> list:
    rows = []
    for req in reqs:
        o = outcomes[req.uid]
        st = _stats(o)
        w = o.worst
        wt = worst_timing(o)
        rob = w.robustness if w else None
        b = req.criterion.bound if req.criterion else None
        pct = (100.0 * rob / abs(b)) if (rob is not None and b and math.isfinite(rob)) else None
        rows.append(
            {
                "uid": req.uid,
                "title": req.title,
                "level": req.level,
                "method": "".join(req.method),
                "parents": " ".join(req.parents),
                "verdict": o.verdict,
                "own_verdict": o.own_verdict,
                "runs": st["runs"],
                "pass": st["pass"],
                "fail": st["fail"],
                "inconclusive": st["inconclusive"],
                "worst_robustness": "" if rob is None else repr(float(rob)),
                "unit": req.criterion.unit if req.criterion else "",
                "pct_of_bound": "" if pct is None else f"{pct:.6g}",
                "settle_time_s": (
                    "" if not w or w.result.get("settle_time_s") is None else repr(_num(w.result["settle_time_s"]))
                ),
                "time_margin_s": "" if wt["time_margin_s"] is None else repr(wt["time_margin_s"]),
                "first_violation_s": "" if wt["first_violation_s"] is None else repr(wt["first_violation_s"]),
                "violation_upper_95": "" if st["violation_upper_95"] is None else f"{st['violation_upper_95']:.4g}",
                "evidence": f"evidence/{req.uid}.json",
                "fingerprint": req.fingerprint,
            }
        )
    return rows


def _csv(rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_CSV_COLS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


# ============================================================================ HTML
def _env():
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
        autoescape=jinja2.select_autoescape(["html", "j2", "html.j2"], default=True),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["g"] = _g
    return env


def _previous_evidence(out_dir: Path) -> dict:
    prev = {}
    d = out_dir / "evidence"
    if d.is_dir():
        for f in d.glob("*.json"):
            try:
                ev = json.loads(f.read_text())
                prev[ev.get("uid", f.stem)] = ev
            except (OSError, ValueError):
                pass
    return prev


#: requirement -> the configuration of the robustness map its panel shows (map.json of ``freeswing
#: compare --map``: "paper", ``--map --flight``: "flight"; :func:`.map_verdicts.map_configuration`)
MAP_PANEL_UIDS = {"MIS-003": "paper", "CTL-ROB-002": "paper", "CTL-ROB-003": "flight"}


def _map_panels(map_dirs, tmp: Path) -> dict:
    """configuration -> the panel of the map of that configuration among ``map_dirs`` (the first
    folder holding one): its figures copied into ``tmp/map/`` (the paper's laws) or
    ``tmp/map-flight/``, the claim of its configuration computed from map.json (CTL-ROB-002 or
    CTL-ROB-003, :mod:`.map_verdicts`; the matrix's verdicts of those requirements come from the
    same functions, run as checks) and, on the paper's map, the paper's ordering. A configuration
    without a map has no panel."""
    from ..fmu.build import content_hash
    from ..study.map_file import MAP_FIGURES, MAP_FILE, load_map
    from .map_verdicts import ORDERING_PAIRS, flight_margin_claim, map_claim, map_configuration

    panels: dict = {}
    for d in map_dirs:
        doc = load_map(d)
        if doc is None or map_configuration(doc) in panels:
            continue
        config = map_configuration(doc)
        sub = "map" if config == "paper" else f"map-{config}"
        figs = []
        for name in MAP_FIGURES:
            src = Path(d) / name
            if src.is_file():
                (tmp / sub).mkdir(exist_ok=True)
                shutil.copyfile(src, tmp / sub / name)
                figs.append(f"{sub}/{name}")
        cells = [c for c in doc.get("cells", []) if c is not None]
        panels[config] = {
            "path": str(Path(d) / MAP_FILE),
            "configuration": config,
            "complete": bool(doc.get("complete")),
            "n_cells": len(cells),
            "stale": doc.get("code_hash") != content_hash(),
            "simulations": doc.get("simulations"),
            "generated_at": doc.get("generated_at"),
            "claims": [map_claim(doc) if config == "paper" else flight_margin_claim(doc)],
            "ordering": map_claim(doc, ORDERING_PAIRS) if config == "paper" else None,
            "figures": figs,
        }
    return panels


def write_report(
    out_dir,
    reqs: RequirementSet,
    campaign,
    prov: dict,
    *,
    command: str = "",
    falsification: dict | None = None,
    requirements_dir: str | None = None,
    wall_info: dict | None = None,
    map_dirs=None,
) -> Path:
    """Write the whole report to ``out_dir`` atomically; returns the directory.

    Parameters
    ----------
    out_dir : path
    reqs : RequirementSet
    campaign : verification.harness.campaign.Campaign
    prov : dict
        From :func:`provenance`.
    command : str
        The command line that produced it (shown in the report).
    falsification : dict, optional
        uid -> falsification evidence (from :func:`load_falsification`).
    requirements_dir : str, optional
        For the reproduce commands.
    wall_info : dict, optional
        Timing shown in the HTML only (never in evidence).
    map_dirs : sequence of paths, optional
        Folders of robustness maps (``map.json`` and its figures from ``freeswing compare --map`` or
        ``--map --flight``); default: ``compare/`` and ``compare-flight/`` beside the report
        (``out/compare`` for a report in ``out/report``). The panels of :data:`MAP_PANEL_UIDS` show
        the figures of the map of their configuration and the claim computed from it (the verdicts
        themselves come from the map checks of the campaign).
    """
    out_dir = Path(out_dir)
    outcomes = campaign.outcomes
    previous = _previous_evidence(out_dir)
    generated_at = _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()
    falsification = falsification or {}
    rq = f" --requirements {requirements_dir}" if requirements_dir else ""
    with atomic_directory(out_dir) as tmp:
        (tmp / "evidence").mkdir()
        (tmp / "plots").mkdir()
        if map_dirs is None:
            from .map_verdicts import default_map_dirs

            map_dirs = default_map_dirs(out_dir)
        map_panels = _map_panels(map_dirs, tmp)
        cex_files, reproduce, per_req = {}, {}, []
        for req in reqs:
            o = outcomes[req.uid]
            cexs = []
            for k, r in enumerate(o.counterexamples, start=1):
                rel = f"counterexamples/{req.uid}-{k}.toml"
                (tmp / "counterexamples").mkdir(exist_ok=True)
                header = (
                    f"counterexample {k} of {req.uid} ({req.title})\n"
                    f"{r.kind} {r.index}, {TASK_NAMES.get(r.task, r.task)}, {r.controller}; "
                    f"robustness {r.robustness!r} {req.criterion.unit}\n"
                    f"envelope point: {_point_text(r.point)}"
                )
                (tmp / rel).write_text(toml_dumps(r.scenario, header))
                final = out_dir / rel
                cex_files[id(r)] = rel
                reproduce[id(r)] = {
                    "simulate": f"freeswing simulate {final}",
                    "replay": f"freeswing replay {req.uid} {final}{rq}",
                }
                cexs.append((k, r, rel, reproduce[id(r)]))
            plot_rel = None
            if o.worst is not None and _plot(req, o, tmp / "plots" / f"{req.uid}.png"):
                plot_rel = f"plots/{req.uid}.png"
            rec = evidence_record(req, o, reqs, prov, cex_files, generated_at, reproduce, previous.get(req.uid))
            (tmp / "evidence" / f"{req.uid}.json").write_text(json.dumps(rec, indent=1, sort_keys=False) + "\n")
            per_req.append((req, o, cexs, plot_rel, rec))
        rows = _matrix_rows(reqs, outcomes)
        (tmp / "matrix.csv").write_text(_csv(rows))
        walls = {}
        for req in reqs:
            o = outcomes[req.uid]
            walls[req.uid] = sum(campaign.unit_walls.get(k, 0.0) for k in {r.unit_key for r in o.runs})
        (tmp / "junit.xml").write_bytes(_junit(reqs, outcomes, walls))
        html_text = _render_html(
            reqs, campaign, per_req, rows, prov, generated_at, command, falsification, wall_info or {}, map_panels
        )
        (tmp / "index.html").write_text(html_text)
    return out_dir


def tree_order(reqs: RequirementSet) -> list:
    """Requirements in traceability order: roots (file order), each followed by its children."""
    out, seen = [], set()

    def visit(uid, depth):
        if uid in seen:
            return
        seen.add(uid)
        out.append((reqs[uid], depth))
        for c in reqs.children(uid):
            visit(c, depth + 1)

    for r in reqs:
        if not any(p in reqs for p in r.parents):
            visit(r.uid, 0)
    for r in reqs:  # anything left (cycles are rejected at load; belt and braces)
        visit(r.uid, 0)
    return out


def _render_html(
    reqs, campaign, per_req, rows, prov, generated_at, command, falsification, wall_info, map_panels=None
) -> str:
    outcomes = campaign.outcomes
    order = tree_order(reqs)
    by_uid_row = {r["uid"]: r for r in rows}
    rows = [by_uid_row[r.uid] for r, _ in order]
    depth = {r.uid: d for r, d in order}
    by_uid_sec = {x[0].uid: x for x in per_req}
    per_req = [by_uid_sec[r.uid] for r, _ in order]
    reqs_in_order = [r for r, _ in order]
    counts = {v: 0 for v in VERDICTS}
    for o in outcomes.values():
        counts[o.verdict] += 1
    n = len(outcomes)
    with_evidence = sum(1 for o in outcomes.values() if o.verdict != NOT_RUN)
    leaves = [r for r in reqs if r.criterion is not None or r.checks]
    leaves_run = sum(1 for r in leaves if outcomes[r.uid].runs or outcomes[r.uid].checks)
    total_runs = sum(len(o.runs) for o in outcomes.values())
    matrix = []
    for req, _row in zip(reqs_in_order, rows):
        o = outcomes[req.uid]
        w = o.worst
        rob, pct = fmt_robustness(
            w.robustness if w else None,
            req.criterion.unit if req.criterion else "1",
            req.criterion.bound if req.criterion else None,
        )
        st = _stats(o)
        ev_parts = []
        if o.runs:
            kinds: dict[str, int] = {}
            for r in o.runs:
                kinds[r.kind] = kinds.get(r.kind, 0) + 1
            ev_parts.append(", ".join(f"{v} {k}" for k, v in kinds.items()))
        if o.checks:
            ev_parts.append(", ".join(c["name"] for c in o.checks))
        if req.criterion is None and not o.checks:
            kids = reqs.children(req.uid)
            ev_parts.append(("children: " + ", ".join(kids)) if kids else "none")
        fz = falsification.get(req.uid)
        matrix.append(
            {
                "uid": req.uid,
                "title": req.title,
                "method": list(req.method),
                "method_title": ", ".join(METHODS[m] for m in req.method),
                "level": req.level,
                "evidence": "; ".join(ev_parts) or "—",
                "runs": st["runs"],
                "fails": st["fail"],
                "inconclusive": st["inconclusive"],
                "robustness": rob,
                "pct": pct,
                "margin": _fmt_margin(o),
                "verdict": o.verdict,
                "own_verdict": o.own_verdict,
                "marked": bool(o.marked_by),
                "reason": o.reason,
                "depth": depth[req.uid],
                "falsification": fz,
            }
        )
    sections = []
    for req, o, cexs, plot_rel, rec in per_req:
        c = req.criterion
        runs = []
        for r in o.runs:
            rr, rp = fmt_robustness(r.robustness, c.unit if c else "1", c.bound if c else None)
            res = r.result
            runs.append(
                {
                    "kind": r.kind,
                    "index": r.index,
                    "task": TASK_NAMES.get(r.task, r.task),
                    "controller": r.controller,
                    "point": _point_text(r.point),
                    "rob": rr,
                    "pct": rp,
                    "settle": _seconds(res.get("settle_time_s")),
                    "margin": _seconds(res.get("time_margin_s")),
                    "viol": _seconds(res.get("first_violation_s")),
                    "verdict": r.verdict,
                    "reason": res.get("reason", ""),
                    "worst": r is o.worst,
                }
            )
        sections.append(
            {
                "req": req,
                "o": o,
                "runs": runs,
                "plot": plot_rel,
                "stats": rec["statistics"],
                "criterion": rec["criterion"],
                "children": reqs.children(req.uid),
                "envelope": [(k, v[0], v[1]) for k, v in sorted(req.envelope.items())],
                "nominal": _point_text(req.plan.nominal) if req.plan else "",
                "plan": req.plan,
                "tasks": [TASK_NAMES[t] for t in req.plan.tasks] if req.plan else [],
                "cexs": [
                    {
                        "k": k,
                        "rob": fmt_robustness(r.robustness, c.unit, c.bound)[0],
                        "file": rel,
                        "cmd": cmd,
                        "point": _point_text(r.point),
                        "task": TASK_NAMES.get(r.task, r.task),
                        "controller": r.controller,
                        "kind": r.kind,
                        "index": r.index,
                    }
                    for k, r, rel, cmd in cexs
                ],
                "falsification": falsification.get(req.uid),
                "previous": rec.get("previous"),
                "map": (map_panels or {}).get(MAP_PANEL_UIDS.get(req.uid, "")),
            }
        )
    tmpl = _env().get_template("index.html.j2")
    return tmpl.render(
        counts=counts,
        n=n,
        with_evidence=with_evidence,
        leaves=len(leaves),
        leaves_run=leaves_run,
        total_runs=total_runs,
        n_units=campaign.n_units,
        matrix=matrix,
        sections=sections,
        prov=prov,
        generated_at=generated_at,
        command=command,
        campaign=campaign,
        wall=wall_info,
        verdicts=VERDICTS,
        methods=METHODS,
        sim_hours=campaign.sim_seconds / 3600.0,
    )
