"""Evidence records and their provenance: what each verdict was earned on (code commit, FMU
hashes, package versions, seed), the per-requirement evidence JSON, stored falsification results
and the small TOML writer for counterexamples (docs/verification.md §6).
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path

from .monitors import FAIL, INCONCLUSIVE, PASS
from .requirements import RequirementSet

__all__ = [
    "EVIDENCE_SCHEMA",
    "provenance",
    "mujoco_paths",
    "evidence_record",
    "is_stale",
    "load_falsification",
    "toml_dumps",
]


EVIDENCE_SCHEMA = "freeswing-evidence/1"
_PACKAGES = (
    "numpy",
    "scipy",
    "mujoco",
    "rtamt",
    "fmpy",
    "pythonfmu",
    "hypothesis",
    "jinja2",
    "matplotlib",
    "rich",
    "control",
)
_REPO = Path(__file__).resolve().parents[2]


# ============================================================================ provenance
def _git(*args) -> str | None:
    try:
        r = subprocess.run(["git", *args], cwd=_REPO, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def provenance(fmu_dir=None, seed: int = 0, quick: bool = False, runner: str = "cosim") -> dict:
    """Where the evidence comes from: git commit, FMU hashes, package versions, seed, mode."""
    from importlib import metadata

    versions: dict[str, str | None] = {"python": sys.version.split()[0]}
    for p in _PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    fmus = {}
    if fmu_dir and Path(fmu_dir).is_dir():
        for f in sorted(Path(fmu_dir).glob("*.fmu")):
            fmus[f.name] = _sha256(f)
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": bool(status) if status is not None else None,
        "fmu_sha256": fmus,
        "packages": versions,
        "seed": int(seed),
        "mode": "quick" if quick else "default",
        "runner": runner,
        "mujoco_path": mujoco_paths(),
    }


def mujoco_paths() -> dict:
    """How each package's kernels reach MuJoCo in this environment: ``"capi"`` (its C functions)
    or ``"bindings"``; the FMUs run in the same environment, so they take the same path."""
    import importlib

    out = {}
    for pkg in ("plant", "controller_fmu"):
        try:
            out[pkg] = importlib.import_module(f"{pkg}._vendor.mjcapi").PATH
        except ImportError:
            out[pkg] = None
    return out


# ============================================================================ formatting
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    import re

    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def toml_dumps(d: dict, header: str = "") -> str:
    """A small TOML writer for scenario dicts (scalars and arrays first, then tables)."""
    lines = [f"# {ln}" for ln in header.splitlines()] if header else []
    tables = {k: v for k, v in d.items() if isinstance(v, dict)}
    for k, v in d.items():
        if not isinstance(v, dict):
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in tables.items():
        lines.append("")
        lines.append(f"[{_toml_key(k)}]")
        for kk, vv in v.items():
            lines.append(f"{_toml_key(kk)} = {_toml_value(vv)}")
    return "\n".join(lines) + "\n"


# ============================================================================ evidence
def is_stale(evidence: dict, req) -> bool:
    """True when the evidence was produced for a different version of the requirement."""
    return evidence.get("fingerprint") != req.fingerprint


def load_falsification(directory, reqs: RequirementSet) -> dict:
    """Falsification evidence (``<directory>/<uid>.json``, written by ``freeswing falsify``) by uid,
    with a ``stale`` flag."""
    out: dict[str, dict] = {}
    d = Path(directory) if directory else None
    if not d or not d.is_dir():
        return out
    for req in reqs:
        f = d / f"{req.uid}.json"
        if f.is_file():
            try:
                ev = json.loads(f.read_text())
            except (OSError, ValueError):
                continue
            ev["stale"] = is_stale(ev, req)
            out[req.uid] = ev
    return out


def _criterion_dict(req) -> dict | None:
    c = req.criterion
    if c is None:
        return None
    acc = req.acceptance
    return {
        "formula": acc.get("formula"),
        "formula_substituted": c.formula,
        "params": acc.get("params", {}),
        "signals": {v: str(r) for v, r in c.signals},
        "horizon_min_s": c.horizon_min_s,
        "sample_s": c.sample_s,
        "unit": c.unit,
        "bound": c.bound,
        "tolerance": c.tolerance,
    }


def _stats(o) -> dict:
    c = o.counts
    sampled = [r for r in o.runs if r.kind == "sample"]
    sf = sum(r.verdict == FAIL for r in sampled)
    from .campaign import violation_upper_bound

    return {
        "runs": len(o.runs),
        "reported": sum(r.kind == "reported" for r in o.runs),
        "pass": c.get(PASS, 0),
        "fail": c.get(FAIL, 0),
        "inconclusive": c.get(INCONCLUSIVE, 0),
        "sampled": len(sampled),
        "sampled_failures": sf,
        "violation_upper_95": violation_upper_bound(len(sampled), sf),
    }


def evidence_record(
    req, o, reqs, prov: dict, cex_files: dict, generated_at: str, reproduce: dict, previous: dict | None = None
) -> dict:
    """The JSON evidence record of one requirement."""
    rec = {
        "schema": EVIDENCE_SCHEMA,
        "uid": req.uid,
        "title": req.title,
        "file": req.file,
        "level": req.level,
        "method": list(req.method),
        "status": req.status,
        "parents": list(req.parents),
        "children": reqs.children(req.uid),
        "fingerprint": req.fingerprint,
        "verdict": o.verdict,
        "own_verdict": o.own_verdict,
        "reason": o.reason,
        "marked_by": list(o.marked_by),
        "criterion": _criterion_dict(req),
        "envelope": {k: list(v) for k, v in req.envelope.items()},
        "statistics": _stats(o),
        "worst": o.worst.to_dict() if o.worst else None,
        "counterexamples": [
            dict(r.to_dict(), scenario_file=cex_files.get(id(r)), reproduce=reproduce.get(id(r)))
            for r in o.counterexamples
        ],
        "checks": o.checks,
        "runs": [r.to_dict() for r in o.runs],
        "provenance": dict(prov, requirement_fingerprint=req.fingerprint),
        "generated_at": generated_at,
    }
    if previous is not None:
        rec["previous"] = {
            "fingerprint": previous.get("fingerprint"),
            "verdict": previous.get("verdict"),
            "generated_at": previous.get("generated_at"),
            "stale": previous.get("fingerprint") != req.fingerprint,
        }
    return rec


# ============================================================================ plots
