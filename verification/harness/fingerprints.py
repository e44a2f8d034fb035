"""Content fingerprints: sha256 of canonical JSON (a requirement table, a statistical claim).

Floats are written by ``repr`` (exact), keys sorted, tuples as lists, anything else as its ``str``,
so two tables with the same content have the same fingerprint whatever their order or types.
"""

from __future__ import annotations

import hashlib
import json

__all__ = ["canonical", "canonical_sha256"]


def canonical(obj):
    """The canonical, JSON-ready form of ``obj`` (dicts sorted by key, floats as ``repr``)."""
    if isinstance(obj, dict):
        return {str(k): canonical(v) for k, v in sorted(obj.items())}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if isinstance(obj, float):
        return repr(obj)
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    return str(obj)


def canonical_sha256(obj) -> str:
    """sha256 (hex) of the canonical JSON of ``obj``."""
    text = json.dumps(canonical(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()
