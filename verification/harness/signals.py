"""Derived signals: what acceptance formulas talk about, computed from a :class:`Trace`.

A requirement names its signals with a small path language::

    [variant:]name[index][.field]

- ``name`` is a raw trace signal (``q``, ``tau``, ``s``, ``base_att_err`` ... as recorded by the
  runners, SI units) or a derived family (``passive``, ``active``, ``sliding``) or a derived
  scalar (``tau_active_abs``, ``base_att_err_deg``, ``momentum_ang_drift`` ...). The derived
  signals judge the truth: joint angles and rates come from ``q_true`` / ``qd_true`` where the
  trace has them (:meth:`verification.trace.Trace.truth`), the base attitude from
  ``base_att_err`` (the truth's); the raw ``q``, ``qd`` are the measured values the controller saw.
- ``index`` is ``[*]`` (every index: the formula is evaluated per index and the **minimum**
  robustness counts) or ``[i]`` (one index, 1-based, as in FMI variable names). Vector signals
  need an index; scalar signals take none.
- ``field`` selects the quantity of a family member (``passive[*].err_deg``).
- ``variant:`` takes the signal from a second run of the same scenario with some fields changed
  (``[req.scenarios.variants]``, e.g. the same scenario under TSMC, or on the in-process loop).

Every derived signal has a unit. Degrees appear only here, at the edge of the reports; signals of
different units must be normalised (divided by their bounds) before a formula combines them
(:mod:`verification.harness.monitors` checks it).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import FreeswingInputError
from ..trace import CONTROLLER_SIGNALS, PLANT_SIGNALS, Trace

__all__ = [
    "SignalRef",
    "SignalDef",
    "parse_signal",
    "signal_catalogue",
    "compute_signal",
    "signal_unit",
    "DEFAULT_BOUNDARY_LAYER",
    "RAW_UNITS",
    "HF_WINDOW_S",
]

#: units of the raw trace signals (SI)
RAW_UNITS = {
    "q": "rad",
    "qd": "rad/s",
    "base_pos": "m",
    "base_vel": "m/s",
    "base_quat": "1",
    "base_omega": "rad/s",
    "base_att_err": "rad",
    "eef_pos": "m",
    "tau_applied": "N.m",
    "momentum_lin": "N.s",
    "momentum_ang": "N.m.s",
    "tau": "N.m",
    "s": "rad/s",
    "sd": "rad/s^2",
    "d_hat": "rad/s^2",
    "e": "rad",
    "saturated": "1",
    "tau_dist": "N.m",
    "tau_dist_hat": "N.m",
    "q_true": "rad",
    "qd_true": "rad/s",
    "base_quat_true": "1",
    "base_omega_true": "rad/s",
}
#: raw signals that are one column (take no index)
_RAW_SCALARS = {"saturated"}

#: boundary-layer width b of the controller's reaching law when a scenario does not set it
#: (the controller's own default, docs/design.md §6.7: b = 0.03)
DEFAULT_BOUNDARY_LAYER = 0.03

_REF_RE = re.compile(
    r"^(?:(?P<variant>[A-Za-z_][A-Za-z0-9_]*):)?"
    r"(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"(?:\[(?P<index>\*|[0-9]+)\])?"
    r"(?:\.(?P<field>[A-Za-z_][A-Za-z0-9_]*))?$"
)


@dataclass(frozen=True)
class SignalRef:
    """A parsed signal path.

    Attributes
    ----------
    variant : str or None
        Name of the scenario variant the signal comes from (None: the main run).
    name : str
        Raw signal or derived family/scalar name.
    index : str or None
        ``"*"``, a 1-based index as a string, or None (scalar).
    field : str or None
        Family field (``err_deg``), or None.
    """

    variant: str | None
    name: str
    index: str | None
    field: str | None

    @property
    def key(self) -> str:
        """The catalogue key (``passive.err_deg``, ``q``, ``tau_active_abs``)."""
        return f"{self.name}.{self.field}" if self.field else self.name

    @property
    def every(self) -> bool:
        return self.index == "*"

    def __str__(self) -> str:
        s = f"{self.variant}:" if self.variant else ""
        s += self.name
        if self.index is not None:
            s += f"[{self.index}]"
        if self.field:
            s += f".{self.field}"
        return s


@dataclass(frozen=True)
class SignalDef:
    """One catalogue entry: how to compute a derived signal, its unit, and whether it is a vector."""

    unit: str
    vector: bool
    func: Callable[[Trace], np.ndarray]
    doc: str


# --------------------------------------------------------------------------- helpers
def _passive_index(tr: Trace) -> np.ndarray:
    return tr.passive_index


def _active_index(tr: Trace) -> np.ndarray:
    n = tr.signals["q"].shape[1]
    mask = np.ones(n, dtype=bool)
    mask[_passive_index(tr)] = False
    return np.flatnonzero(mask)


def _rate(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Backward-difference rate, same shape as x (first row: 0)."""
    out = np.zeros_like(x, dtype=float)
    if len(t) > 1:
        dt = np.diff(t)[:, None]
        out[1:] = np.abs(np.diff(x, axis=0)) / dt
    return out


#: window of the moving average that :func:`_high_frequency` removes, s
HF_WINDOW_S = 0.05


def _high_frequency(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """|x - centred moving average of x over HF_WINDOW_S| (edges: nearest value repeated)."""
    from scipy.ndimage import uniform_filter1d

    if len(t) < 2:
        return np.zeros_like(x, dtype=float)
    dt = float(t[1] - t[0])
    w = max(1, int(round(HF_WINDOW_S / dt)))
    w += (w + 1) % 2  # odd: centred
    return np.abs(x - uniform_filter1d(np.asarray(x, dtype=float), size=w, axis=0, mode="nearest"))


def _boundary_layer(tr: Trace) -> np.ndarray:
    """Boundary-layer width b per controlled variable (scenario parameter or the default)."""
    m = tr.signals["s"].shape[1]
    params = (tr.meta.get("scenario") or {}).get("params") or {}
    b = params.get("b", DEFAULT_BOUNDARY_LAYER)
    return np.broadcast_to(np.asarray(b, dtype=float), (m,)).astype(float)


def _dist_err(tr: Trace) -> np.ndarray:
    """|tau_dist_hat - tau_dist| per joint, N.m, shape (N, n): the observer's estimate (controller
    output at sample k) against the disturbance the plant applied over the step before it."""
    hat = np.asarray(tr.signals["tau_dist_hat"], dtype=float)
    return np.abs(hat - np.asarray(tr.signals["tau_dist"], dtype=float))


#: the window after a reversal of a joint's true rate that CTL-OBS-002 leaves out, s
REVERSAL_WINDOW_S = 0.2


def _dist_err_outside_reversals(tr: Trace) -> np.ndarray:
    """:func:`_dist_err` with 0 in the :data:`REVERSAL_WINDOW_S` after every sign change of the joint's
    true rate (a friction reversal: a step of 2 F_c in tau_dist that no causal estimator follows
    within one step), per joint, N.m, shape (N, n)."""
    err = _dist_err(tr)
    qd = tr.truth("qd")
    t = np.asarray(tr.t, dtype=float)
    sgn = np.sign(qd)
    for i in range(qd.shape[1]):
        s = sgn[:, i]
        nz = np.flatnonzero(s != 0)
        if nz.size < 2:
            continue
        # a reversal: two successive nonzero signs differ (a rest at exactly 0 in between included)
        flips = nz[1:][s[nz[1:]] != s[nz[:-1]]]
        for k in flips:
            err[(t >= t[k]) & (t < t[k] + REVERSAL_WINDOW_S), i] = 0.0
    return err


def _drift(x: np.ndarray) -> np.ndarray:
    return np.linalg.norm(x - x[:1], axis=1, keepdims=True)


def _col(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float).reshape(len(v), -1)


_CATALOGUE = {
    "passive.err_deg": SignalDef(
        "deg", True, lambda tr: np.degrees(tr.passive_error()), "angle of each free-swinging joint minus its target"
    ),
    "passive.err": SignalDef(
        "rad", True, lambda tr: tr.passive_error(), "angle of each free-swinging joint minus its target"
    ),
    "passive.q_deg": SignalDef(
        "deg", True, lambda tr: np.degrees(tr.truth("q")[:, _passive_index(tr)]), "angle of each free-swinging joint"
    ),
    "passive.rate_deg_s": SignalDef(
        "deg/s",
        True,
        lambda tr: np.degrees(tr.truth("qd")[:, _passive_index(tr)]),
        "rate of each free-swinging joint",
    ),
    "passive_err_deg_max": SignalDef(
        "deg",
        False,
        lambda tr: _col(np.max(np.abs(np.degrees(tr.passive_error())), axis=1)),
        "largest passive-joint error magnitude over the free-swinging joints",
    ),
    "active.tau": SignalDef(
        "N.m", True, lambda tr: tr.signals["tau"][:, _active_index(tr)], "commanded torque of each active joint"
    ),
    "active.tau_abs": SignalDef(
        "N.m",
        True,
        lambda tr: np.abs(tr.signals["tau"][:, _active_index(tr)]),
        "magnitude of the commanded torque of each active joint",
    ),
    "active.tau_rate": SignalDef(
        "N.m/s",
        True,
        lambda tr: _rate(tr.signals["tau"][:, _active_index(tr)], tr.t),
        "magnitude of the commanded-torque rate of each active joint",
    ),
    "active.tau_hf": SignalDef(
        "N.m",
        True,
        lambda tr: _high_frequency(tr.signals["tau"][:, _active_index(tr)], tr.t),
        "high-frequency content of each active joint torque: |tau - its 50 ms centred moving average|",
    ),
    "active.rate_abs": SignalDef(
        "rad/s", True, lambda tr: np.abs(tr.truth("qd")[:, _active_index(tr)]), "rate magnitude of each active joint"
    ),
    "active.dist_err": SignalDef(
        "N.m",
        True,
        lambda tr: _dist_err(tr)[:, _active_index(tr)],
        "observer error of each active joint: |tau_dist_hat - tau_dist|",
    ),
    "active.dist_err_outside_reversals": SignalDef(
        "N.m",
        True,
        lambda tr: _dist_err_outside_reversals(tr)[:, _active_index(tr)],
        "observer error of each active joint outside 0.2 s after each reversal of its true rate",
    ),
    "tau_active_abs": SignalDef(
        "N.m",
        False,
        lambda tr: _col(np.max(np.abs(tr.signals["tau"][:, _active_index(tr)]), axis=1)),
        "largest commanded-torque magnitude over the active joints",
    ),
    "tau_rate_max": SignalDef(
        "N.m/s",
        False,
        lambda tr: _col(np.max(_rate(tr.signals["tau"][:, _active_index(tr)], tr.t), axis=1)),
        "largest commanded-torque rate over the active joints",
    ),
    "sliding.s": SignalDef("rad/s", True, lambda tr: tr.signals["s"], "sliding variable"),
    "sliding.s_over_b": SignalDef(
        "1",
        True,
        lambda tr: tr.signals["s"] / _boundary_layer(tr),
        "sliding variable normalised by the boundary-layer width b",
    ),
    "base_att_err_deg": SignalDef(
        "deg",
        False,
        lambda tr: _col(np.degrees(np.linalg.norm(tr.signals["base_att_err"], axis=1))),
        "base attitude deviation from its initial attitude (rotation angle)",
    ),
    "momentum_lin_drift": SignalDef(
        "N.s",
        False,
        lambda tr: _drift(tr.signals["momentum_lin"]),
        "norm of the change of total linear momentum since t=0",
    ),
    "momentum_ang_drift": SignalDef(
        "N.m.s",
        False,
        lambda tr: _drift(tr.signals["momentum_ang"]),
        "norm of the change of total angular momentum since t=0",
    ),
}


def signal_catalogue() -> dict:
    """All signal keys with unit and description, raw and derived (for docs and error messages)."""
    out = {k: (v.unit, v.doc) for k, v in _CATALOGUE.items()}
    for name in PLANT_SIGNALS + CONTROLLER_SIGNALS:
        out[name] = (RAW_UNITS.get(name, "?"), "raw trace signal")
    return out


def _allowed_text() -> str:
    fam = sorted(k.replace(".", "[*].") for k in _CATALOGUE if "." in k)
    scal = sorted(k for k in _CATALOGUE if "." not in k)
    raw = sorted(f"{n}[*]" for n in PLANT_SIGNALS + CONTROLLER_SIGNALS if n not in _RAW_SCALARS)
    return ", ".join(fam + scal + raw + sorted(_RAW_SCALARS))


def parse_signal(text: str) -> SignalRef:
    """Parse and check a signal path against the catalogue.

    Raises
    ------
    FreeswingInputError
        If the path is malformed or names no known signal (message lists what is allowed).
    """
    if not isinstance(text, str):
        raise FreeswingInputError(f"signal must be a string path, got {text!r}")
    m = _REF_RE.match(text.strip())
    if not m:
        raise FreeswingInputError(f"malformed signal path {text!r}; form: [variant:]name[index][.field]")
    ref = SignalRef(m["variant"], m["name"], m["index"], m["field"])
    key = ref.key
    if ref.index is not None and ref.index != "*" and int(ref.index) < 1:
        raise FreeswingInputError(f"signal {text!r}: indices are 1-based")
    if key in _CATALOGUE:
        d = _CATALOGUE[key]
        if d.vector and ref.index is None:
            raise FreeswingInputError(f"signal {text!r} is a vector; give an index: {ref.name}[*].{ref.field} or [i]")
        if not d.vector and ref.index is not None:
            raise FreeswingInputError(f"signal {text!r} is a scalar; it takes no index")
        return ref
    if ref.field is None and ref.name in RAW_UNITS:
        if ref.name in _RAW_SCALARS:
            if ref.index is not None:
                raise FreeswingInputError(f"signal {text!r} is a scalar; it takes no index")
        elif ref.index is None:
            raise FreeswingInputError(f"signal {text!r} is a vector; give an index: {ref.name}[*] or {ref.name}[i]")
        return ref
    raise FreeswingInputError(f"unknown signal {text!r}; allowed: {_allowed_text()}")


def signal_unit(ref: SignalRef) -> str:
    """Unit of a parsed signal."""
    if ref.key in _CATALOGUE:
        return _CATALOGUE[ref.key].unit
    return RAW_UNITS[ref.name]


def compute_signal(ref: SignalRef, trace: Trace) -> np.ndarray:
    """Values of ``ref`` on ``trace`` (the variant is the caller's business), shape (N, k).

    ``[*]`` gives all k columns, ``[i]`` column i (1-based) as shape (N, 1), a scalar (N, 1).

    Raises
    ------
    KeyError
        If the trace lacks the raw signal, or the index is out of range (a runner problem, not
        an input error: the campaign records it as INCONCLUSIVE).
    """
    if ref.key in _CATALOGUE:
        x = (
            _col(_CATALOGUE[ref.key].func(trace))
            if not _CATALOGUE[ref.key].vector
            else np.asarray(_CATALOGUE[ref.key].func(trace), dtype=float)
        )
    else:
        x = np.asarray(trace.signals[ref.name], dtype=float)
        x = x.reshape(len(x), -1)
    if ref.index is None or ref.index == "*":
        return x
    i = int(ref.index) - 1
    if not 0 <= i < x.shape[1]:
        raise KeyError(f"signal {ref}: index {i + 1} out of range 1..{x.shape[1]}")
    return x[:, i : i + 1]
