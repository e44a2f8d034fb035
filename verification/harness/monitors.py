"""STL monitors: acceptance formulas evaluated on traces with rtamt, cross-checked by numpy.

The formula is evaluated by rtamt's **discrete-time offline** monitor (never its dense-time or
online modes, which have open semantic bugs) on the trace resampled to the criterion's monitor
period ``sample_s``. Robustness > 0 means satisfied; its size is the margin in the formula's unit.

Every operator a requirement may use has a short numpy twin here (:func:`numpy_robustness`,
walking the same parsed formula) with rtamt's exact semantics, including how windows are
truncated at the end of a finite trace (``always`` over an empty window is +inf, ``eventually``
-inf). Both run on every evaluation; a disagreement makes the verdict INCONCLUSIVE.

Beside robustness the monitor reports, for a formula ``eventually[a:T](psi)``, the **settling
time** (first time psi holds) and the **time margin** T - settling time; for ``always`` formulas
the time of the first violation. A trace shorter than ``horizon_min_s`` is INCONCLUSIVE, never
PASS (vacuity guard).

Supported operators: ``always``, ``eventually`` (bounded and unbounded), ``until`` (bounded and
unbounded), ``and``, ``or``, ``not``, ``implies``, ``iff``, ``xor``, comparisons, ``abs``,
``+ - * /``, ``sqrt``, ``exp``, ``pow``. Past-time and next operators are rejected.
"""

from __future__ import annotations

import logging
import math
import re
import sys
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import FreeswingInputError
from ..trace import Trace
from .signals import compute_signal, parse_signal, signal_unit

__all__ = [
    "CriterionError",
    "Criterion",
    "MonitorResult",
    "compile_criterion",
    "substitute",
    "parse_formula",
    "rtamt_robustness",
    "numpy_robustness",
    "evaluate",
    "evaluate_arrays",
    "PASS",
    "FAIL",
    "INCONCLUSIVE",
    "NOT_RUN",
    "VERDICTS",
]

PASS, FAIL, INCONCLUSIVE, NOT_RUN = "PASS", "FAIL", "INCONCLUSIVE", "NOT-RUN"
VERDICTS = (PASS, FAIL, INCONCLUSIVE, NOT_RUN)

_PLACEHOLDER = re.compile(r"\{([^{}]*)\}")
_SUPPORTED = {
    "Variable",
    "Constant",
    "Predicate",
    "Abs",
    "Addition",
    "Subtraction",
    "Multiplication",
    "Division",
    "Sqrt",
    "Exp",
    "Pow",
    "Neg",
    "Conjunction",
    "Disjunction",
    "Implies",
    "Iff",
    "Xor",
    "Always",
    "Eventually",
    "Until",
    "TimedAlways",
    "TimedEventually",
    "TimedUntil",
}
_BOOLEAN = {"Conjunction", "Disjunction", "Implies", "Iff", "Xor", "Until", "TimedUntil"}
_UNARY_LOGIC = {"Neg", "Always", "Eventually", "TimedAlways", "TimedEventually"}
#: relative agreement demanded between rtamt and the numpy twin
_TWIN_RTOL = 1e-9


class CriterionError(FreeswingInputError):
    """A malformed acceptance criterion; ``field`` names the acceptance field at fault."""

    def __init__(self, field_name: str, message: str):
        super().__init__(message)
        self.field = field_name


# ============================================================================ compile
def _fmt_number(v) -> str:
    """A number as rtamt literal text (exact decimal, no exponent surprises)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(v)
    if isinstance(v, int):
        return str(v)
    return np.format_float_positional(float(v), unique=True, trim="-")


def substitute(formula: str, params: dict) -> str:
    """Replace ``{name}`` placeholders by parameter values.

    Raises
    ------
    CriterionError
        Field ``formula`` for an unknown placeholder, ``params.<name>`` for a non-number.
    """

    def rep(m):
        name = m.group(1).strip()
        if name not in params:
            allowed = ", ".join(sorted(params)) or "none defined"
            raise CriterionError("formula", f"unknown parameter placeholder {{{name}}}; params: {allowed}")
        try:
            return _fmt_number(params[name])
        except TypeError:
            raise CriterionError(f"params.{name}", f"must be a number, got {params[name]!r}") from None

    return _PLACEHOLDER.sub(rep, formula)


class _QuietRtamt(logging.Filter):
    def filter(self, record):  # rtamt warns on the root logger about undeclared variables
        return "explicitely declared" not in record.getMessage()


_quiet = _QuietRtamt()


def _import_rtamt():
    """Import rtamt; on Python >= 3.13 first provide the ``typing.io`` alias its parsers import.

    rtamt 0.4.10's ANTLR parsers do ``from typing.io import TextIO``; ``typing.io`` was deprecated
    in 3.8 and removed in 3.13. The alias maps it onto ``typing.TextIO`` (the same class).
    """
    import types
    import typing

    if "typing.io" not in sys.modules and not hasattr(typing, "io"):
        sys.modules["typing.io"] = types.SimpleNamespace(TextIO=typing.TextIO)
    import rtamt

    return rtamt


def _new_spec(text: str, variables, sample_ns: int):
    rtamt = _import_rtamt()
    spec = rtamt.StlDiscreteTimeSpecification()
    for v in sorted(variables):
        spec.declare_var(v, "float")
    spec.set_sampling_period(int(sample_ns), "ns")
    spec.spec = text
    root = logging.getLogger()
    root.addFilter(_quiet)
    try:
        spec.parse()
    finally:
        root.removeFilter(_quiet)
    return spec


def _walk(node):
    yield node
    for c in getattr(node, "children", []):
        yield from _walk(c)


def _kind(node) -> str:
    return type(node).__name__


def parse_formula(text: str, variables=()):
    """Parse ``text`` with rtamt; return the spec object.

    Raises
    ------
    CriterionError
        Field ``formula``: a syntax error, an undeclared variable, an unsupported operator.
    """
    rtamt = _import_rtamt()
    try:
        spec = _new_spec(text, variables, 10**9)
    except rtamt.RTAMTException as exc:
        msg = str(exc).replace("RTAMT Exception:", "").strip()
        raise CriterionError("formula", f"does not parse in rtamt: {msg}") from None
    except KeyError as exc:  # rtamt's parser looks an undeclared variable up and fails
        allowed = ", ".join(sorted(variables)) or "none"
        raise CriterionError(
            "formula", f"uses variable {exc.args[0]!r} not listed in acceptance.signals ({allowed})"
        ) from None
    except Exception as exc:  # rtamt raises bare errors on some malformed inputs
        raise CriterionError("formula", f"does not parse in rtamt: {type(exc).__name__}: {exc}") from None
    root = spec.ast.specs[-1]
    declared = set(variables)
    for node in _walk(root):
        k = _kind(node)
        if k not in _SUPPORTED:
            raise CriterionError("formula", f"operator {k} is not supported; allowed: {', '.join(sorted(_SUPPORTED))}")
        if k == "Variable" and node.var not in declared:
            allowed = ", ".join(sorted(declared)) or "none"
            raise CriterionError("formula", f"uses variable {node.var!r} not listed in acceptance.signals ({allowed})")
        if k.startswith("Timed") and node.begin > node.end:
            raise CriterionError("formula", f"interval [{node.begin}, {node.end}] of {k} has begin > end")
    return spec


def _interval_s(node) -> tuple:
    """(begin, end) of a timed node in seconds, as Fractions."""
    scale = {
        "": Fraction(1),
        "s": Fraction(1),
        "ms": Fraction(1, 1000),
        "us": Fraction(1, 10**6),
        "ns": Fraction(1, 10**9),
    }
    bu = node.begin_unit or node.end_unit or ""
    eu = node.end_unit or node.begin_unit or ""
    return Fraction(node.begin) * scale[bu], Fraction(node.end) * scale[eu]


def _horizon(node) -> Fraction:
    """Bounded look-ahead of a formula, s (unbounded operators add nothing: they run to the end)."""
    k = _kind(node)
    sub = [_horizon(c) for c in getattr(node, "children", [])]
    h = max(sub) if sub else Fraction(0)
    if k in ("TimedAlways", "TimedEventually", "TimedUntil"):
        h += _interval_s(node)[1]
    return h


def _units(node, var_units: dict):
    """Unit of a (sub)formula: None for constants; raises CriterionError when units clash."""
    k = _kind(node)
    ch = [_units(c, var_units) for c in getattr(node, "children", [])]
    if k == "Variable":
        return var_units[node.var]
    if k == "Constant":
        return None
    if k in ("Abs",) or k in _UNARY_LOGIC:
        return ch[0]
    if k in ("Addition", "Subtraction", "Predicate") or k in _BOOLEAN:
        a, b = ch
        if a is not None and b is not None and a != b:
            what = "compares" if k == "Predicate" else ("adds" if k in ("Addition", "Subtraction") else "combines")
            raise CriterionError(
                "formula",
                f"{what} quantities of different units ({a} and {b}); normalise each by its bound "
                "first (e.g. x / {bound})",
            )
        return a if a is not None else b
    if k == "Multiplication":
        a, b = ch
        if a is None or b is None:
            return a if a is not None else b
        return f"{a}*{b}"
    if k == "Division":
        a, b = ch
        if b is None:
            return "1" if a is not None else None
        if a is None:
            return f"1/{b}"
        return "1" if a == b else f"{a}/{b}"
    if k == "Sqrt":
        return None if ch[0] is None else ("1" if ch[0] == "1" else f"sqrt({ch[0]})")
    return "1" if any(c is not None for c in ch) else None  # Exp, Pow


def _predicate_bounds(root) -> list:
    out = []
    for node in _walk(root):
        if _kind(node) == "Predicate":
            kinds = [_kind(c) for c in node.children]
            for c, kk in zip(node.children, kinds):
                if kk == "Constant" and kinds.count("Constant") == 1:
                    out.append(float(c.val))
    return out


@dataclass(frozen=True)
class Criterion:
    """A compiled acceptance criterion (formula with parameters substituted).

    Attributes
    ----------
    formula : str
        rtamt text, numbers substituted.
    signals : tuple of (str, SignalRef)
        Formula variable -> signal.
    horizon_min_s : float
        Shortest trace that can give a verdict, s.
    sample_s : float or None
        Monitor period, s (None: the trace's own step).
    tolerance : float
        |robustness| at or below this is INCONCLUSIVE (numerical tolerance), formula units.
    unit : str
        Unit of the robustness.
    bound : float or None
        The bound the robustness is measured against (for "% of the bound").
    horizon_s : float
        Bounded look-ahead of the formula itself, s.
    """

    formula: str
    signals: tuple
    horizon_min_s: float
    sample_s: float | None = None
    tolerance: float = 0.0
    unit: str = "1"
    bound: float | None = None
    horizon_s: float = 0.0

    @property
    def variables(self) -> tuple:
        return tuple(v for v, _ in self.signals)


def _fraction(x: float) -> Fraction:
    try:
        return Fraction(Decimal(repr(float(x))))
    except (InvalidOperation, ValueError):
        return Fraction(float(x))


def compile_criterion(formula, params, signals, horizon_min_s, sample_s=None, bound=None, tolerance=None) -> Criterion:
    """Check and compile an acceptance criterion.

    Parameters
    ----------
    formula : str
        rtamt STL with ``{param}`` placeholders; time bounds in seconds.
    params : dict of str to float
    signals : dict of str to str
        Formula variable -> signal path (:mod:`verification.harness.signals`).
    horizon_min_s : float
        Vacuity guard, s; must be at least the formula's own bounded horizon.
    sample_s : float, optional
        Monitor period, s; every time bound must be a multiple of it.
    bound : str, optional
        Name of the parameter that is the bound (default: inferred from the predicates).
    tolerance : float, optional
        Numerical band around 0 judged INCONCLUSIVE (default 1e-9 x max(1, |bound|)).

    Raises
    ------
    CriterionError
        Naming the acceptance field at fault.
    """
    if not isinstance(formula, str) or not formula.strip():
        raise CriterionError("formula", "must be a non-empty string (rtamt STL)")
    if not isinstance(params, dict):
        raise CriterionError("params", "must be a table of numbers")
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise CriterionError(f"params.{k}", f"must be a finite number, got {v!r}")
    if not isinstance(signals, dict) or not signals:
        raise CriterionError("signals", 'must be a non-empty table: formula variable = "signal path"')
    refs = []
    for var, path in signals.items():
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", var) or var in (
            "always",
            "eventually",
            "until",
            "and",
            "or",
            "not",
        ):
            raise CriterionError(f"signals.{var}", "is not a valid formula variable name")
        try:
            refs.append((var, parse_signal(path)))
        except FreeswingInputError as exc:
            raise CriterionError(f"signals.{var}", str(exc)) from None
    text = substitute(formula, params)
    spec = parse_formula(text, [v for v, _ in refs])
    root = spec.ast.specs[-1]
    used = {n.var for n in _walk(root) if _kind(n) == "Variable"}
    unused = sorted(set(signals) - used)
    if unused:
        raise CriterionError(f"signals.{unused[0]}", "is not used by the formula")
    unit = _units(root, {v: signal_unit(r) for v, r in refs})
    unit = unit or "1"
    if isinstance(horizon_min_s, bool) or not isinstance(horizon_min_s, (int, float)) or not horizon_min_s > 0:
        raise CriterionError("horizon_min_s", f"must be a number > 0 (s), got {horizon_min_s!r}")
    h = _horizon(root)
    if _fraction(horizon_min_s) < h:
        raise CriterionError(
            "horizon_min_s", f"is {horizon_min_s} s, shorter than the formula's own horizon {float(h):g} s"
        )
    if sample_s is not None:
        if isinstance(sample_s, bool) or not isinstance(sample_s, (int, float)) or not sample_s > 0:
            raise CriterionError("sample_s", f"must be a number > 0 (s), got {sample_s!r}")
        sp = _fraction(sample_s)
        for node in _walk(root):
            if _kind(node).startswith("Timed"):
                for b in _interval_s(node):
                    if (b / sp).denominator != 1:
                        raise CriterionError(
                            "formula", f"time bound {float(b):g} s is not a multiple of sample_s = {sample_s} s"
                        )
    bval: float | None
    if bound is not None:
        if bound not in params:
            raise CriterionError("bound", f"names {bound!r}, not one of params ({', '.join(sorted(params))})")
        bval = float(params[bound])
    else:
        consts = sorted(set(abs(c) for c in _predicate_bounds(root)))
        bval = consts[0] if len(consts) == 1 and consts[0] != 0 else (1.0 if unit == "1" else None)
    if tolerance is None:
        tol = 1e-9 * max(1.0, abs(bval) if bval else 1.0)
    elif isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or tolerance < 0:
        raise CriterionError("tolerance", f"must be a number >= 0, got {tolerance!r}")
    else:
        tol = float(tolerance)
    return Criterion(
        text,
        tuple(refs),
        float(horizon_min_s),
        None if sample_s is None else float(sample_s),
        tol,
        unit,
        bval,
        float(h),
    )


# ============================================================================ evaluation
def rtamt_robustness(spec_text: str, data: dict, sample_s: float):
    """Robustness signal of a formula by rtamt's discrete-time offline monitor.

    Parameters
    ----------
    spec_text : str
        Formula (numbers substituted).
    data : dict of str to ndarray (N,)
        One sampled value per monitor step for every variable.
    sample_s : float
        Monitor period, s.

    Returns
    -------
    rob : ndarray (N,)
        Robustness at every sample of the root formula.
    spec : rtamt specification
        Parsed specification; ``spec.ast.offline_results[node]`` holds every sub-formula's signal.
    """
    n = len(next(iter(data.values())))
    if n < 2:
        # rtamt 0.4.10's offline evaluate crashes on a one-sample trace (UnboundLocalError in
        # its sampling-period check); a one-sample trace is no evidence anyway
        raise ValueError("rtamt needs at least 2 samples")
    spec = _new_spec(spec_text, data.keys(), int(round(sample_s * 1e9)))
    # fresh lists: rtamt pads its inputs in place when a window runs past the end
    dataset = {"time": [float(i * sample_s) for i in range(n)]}
    for k, v in data.items():
        dataset[k] = [float(x) for x in np.asarray(v, dtype=float)]
    out = spec.evaluate(dataset)
    rob = np.array([float(r[1]) for r in out], dtype=float)
    return rob, spec


def _fwd_min(x: np.ndarray, a: int, b: int) -> np.ndarray:
    """out[i] = min(x[i+a .. i+b]) over the part inside the trace; +inf when empty."""
    from scipy.ndimage import minimum_filter1d

    n = len(x)
    w = b - a + 1
    y = minimum_filter1d(x, size=w, origin=-(w // 2), mode="constant", cval=np.inf)
    out = np.full(n, np.inf)
    if a < n:
        out[: n - a] = y[a:]
    return out


def numpy_robustness(root, data: dict, sample_s: float, results: dict | None = None) -> np.ndarray:
    """Robustness signal of a parsed formula, computed with numpy (the twin of rtamt's monitor).

    Parameters
    ----------
    root : rtamt AST node
        ``spec.ast.specs[-1]`` of a parsed specification.
    data : dict of str to ndarray (N,)
    sample_s : float
        Monitor period, s (time bounds are converted to whole samples).
    results : dict, optional
        Filled with node -> robustness signal for every sub-formula.
    """
    n = len(next(iter(data.values())))
    sp = _fraction(sample_s)

    def steps(node):
        b, e = _interval_s(node)
        return int(b / sp), int(e / sp)

    def ev(node):
        k = _kind(node)
        c = [ev(ch) for ch in getattr(node, "children", [])]
        if k == "Variable":
            r = np.asarray(data[node.var], dtype=float)
        elif k == "Constant":
            r = np.full(n, float(node.val))
        elif k == "Predicate":
            op = node.operator.name
            left, right = c
            if op in ("LEQ", "LESS"):
                r = right - left
            elif op in ("GEQ", "GREATER"):
                r = left - right
            elif op == "EQ":
                r = -np.abs(left - right)
            else:
                r = np.abs(left - right)
        elif k == "Abs":
            r = np.abs(c[0])
        elif k == "Addition":
            r = c[0] + c[1]
        elif k == "Subtraction":
            r = c[0] - c[1]
        elif k == "Multiplication":
            r = c[0] * c[1]
        elif k == "Division":
            r = c[0] / c[1]
        elif k == "Sqrt":
            r = np.sqrt(c[0])
        elif k == "Exp":
            r = np.exp(c[0])
        elif k == "Pow":
            r = np.power(c[0], c[1])
        elif k == "Neg":
            r = -c[0]
        elif k == "Conjunction":
            r = np.minimum(c[0], c[1])
        elif k == "Disjunction":
            r = np.maximum(c[0], c[1])
        elif k == "Implies":
            r = np.maximum(-c[0], c[1])
        elif k == "Iff":
            r = -np.abs(c[0] - c[1])
        elif k == "Xor":
            r = np.abs(c[0] - c[1])
        elif k == "Always":
            r = np.minimum.accumulate(c[0][::-1])[::-1]
        elif k == "Eventually":
            r = np.maximum.accumulate(c[0][::-1])[::-1]
        elif k == "TimedAlways":
            a, b = steps(node)
            r = _fwd_min(c[0], a, b)
        elif k == "TimedEventually":
            a, b = steps(node)
            r = -_fwd_min(-c[0], a, b)
        elif k == "Until":
            left, right = c
            r = np.empty(n)
            nxt = -np.inf
            for i in range(n - 1, -1, -1):
                nxt = max(right[i], min(left[i], nxt))
                r[i] = nxt
        elif k == "TimedUntil":
            a, b = steps(node)
            left, right = c
            lp = np.concatenate([left, np.full(b + 1, np.inf)])
            rp = np.concatenate([right, np.full(b + 1, -np.inf)])
            run = np.full(n, np.inf)  # min of left over [i, i+d)
            r = np.full(n, -np.inf)
            for d in range(b + 1):
                if d >= a:
                    r = np.maximum(r, np.minimum(rp[d : d + n], run))
                run = np.minimum(run, lp[d : d + n])
        else:  # pragma: no cover - rejected by parse_formula
            raise CriterionError("formula", f"operator {k} is not supported")
        if results is not None:
            results[node] = r
        return r

    return ev(root)


@dataclass
class MonitorResult:
    """Outcome of one criterion on one run.

    Attributes
    ----------
    verdict : str
        PASS, FAIL or INCONCLUSIVE.
    robustness : float or None
        Minimum over indices of the robustness at t = 0, in ``unit``.
    per_index : list of float
        Robustness per ``[*]`` index (one value for scalar criteria).
    worst_index : int
        0-based index with the minimum robustness.
    settle_time_s : float or None
        For ``eventually[a:T](psi)``: the latest (over indices) first time psi holds.
    time_margin_s : float or None
        T - settle_time_s (negative: settled late; None: never settled or not that formula).
    first_violation_s : float or None
        For ``always`` formulas: the earliest time the body is violated.
    timing : str
        ``"deadline"`` (root ``eventually[a:T]``: settling time and time margin apply),
        ``"invariant"`` (root ``always``: first violation applies) or ``""``.
    twin_robustness : float or None
        The numpy twin's value.
    reason : str
        Why INCONCLUSIVE, or a short note.
    """

    verdict: str
    robustness: float | None = None
    per_index: list = field(default_factory=list)
    worst_index: int = 0
    settle_time_s: float | None = None
    time_margin_s: float | None = None
    first_violation_s: float | None = None
    twin_robustness: float | None = None
    unit: str = "1"
    bound: float | None = None
    duration_s: float = 0.0
    reason: str = ""
    timing: str = ""

    def to_dict(self) -> dict:
        def f(x):
            if x is None:
                return None
            x = float(x)
            return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")

        return {
            "verdict": self.verdict,
            "robustness": f(self.robustness),
            "per_index": [f(x) for x in self.per_index],
            "worst_index": int(self.worst_index),
            "settle_time_s": f(self.settle_time_s),
            "time_margin_s": f(self.time_margin_s),
            "first_violation_s": f(self.first_violation_s),
            "twin_robustness": f(self.twin_robustness),
            "unit": self.unit,
            "bound": f(self.bound),
            "duration_s": f(self.duration_s),
            "reason": self.reason,
            "timing": self.timing,
        }


def _timing(root, results: dict, sample_s: float):
    """(settle_time, time_margin, first_violation) from sub-formula signals (seconds)."""
    k = _kind(root)
    if k == "TimedEventually":
        a, b = _interval_s(root)
        psi = np.asarray(results[root.children[0]], dtype=float)
        ia = int(round(float(a) / sample_s))
        ok = np.flatnonzero(psi[ia:] >= 0)
        if ok.size == 0:
            return None, None, None
        ts = round((ia + int(ok[0])) * sample_s, 12)
        return ts, round(float(b) - ts, 12), None
    if k in ("Always", "TimedAlways"):
        body = np.asarray(results[root.children[0]], dtype=float)
        ia, ib = 0, len(body) - 1
        if k == "TimedAlways":
            a, b = _interval_s(root)
            ia = int(round(float(a) / sample_s))
            ib = min(ib, int(round(float(b) / sample_s)))
        bad = np.flatnonzero(body[ia : ib + 1] < 0)
        return None, None, (None if bad.size == 0 else round((ia + int(bad[0])) * sample_s, 12))
    return None, None, None


def evaluate_arrays(
    crit: Criterion, data: dict, sample_s: float, duration_s: float | None = None, status: str = "ok"
) -> MonitorResult:
    """Evaluate a compiled criterion on already-sampled variables.

    Parameters
    ----------
    crit : Criterion
    data : dict of str to ndarray, shape (N,) or (N, k)
        Formula variable -> samples on the monitor grid; ``[*]`` variables have k columns
        (all of the same k), the others one.
    sample_s : float
        Monitor period of ``data``, s.
    duration_s : float, optional
        Length of the underlying trace (default (N - 1) sample_s).
    status : str
        The run's status; anything but ``"ok"`` makes the result INCONCLUSIVE.
    """
    cols = {v: np.asarray(x, dtype=float).reshape(len(x), -1) for v, x in data.items()}
    n = len(next(iter(cols.values())))
    duration = (n - 1) * sample_s if duration_s is None else float(duration_s)
    base: dict[str, Any] = dict(unit=crit.unit, bound=crit.bound, duration_s=duration)
    if n < 2:
        return MonitorResult(INCONCLUSIVE, reason=f"{n} sample(s): too short to monitor", **base)
    ks = {x.shape[1] for x in cols.values() if x.shape[1] != 1}
    if len(ks) > 1:
        return MonitorResult(INCONCLUSIVE, reason=f"[*] signals of different sizes {sorted(ks)}", **base)
    k = ks.pop() if ks else 1
    if not all(np.all(np.isfinite(x)) for x in cols.values()):
        return MonitorResult(INCONCLUSIVE, reason="non-finite signal values", **base)
    per, twin, settle, margin, viol = [], [], [], [], []
    root_kind = ""
    for j in range(k):
        d = {v: (x[:, j] if x.shape[1] > 1 else x[:, 0]) for v, x in cols.items()}
        rob, spec = rtamt_robustness(crit.formula, d, sample_s)
        root = spec.ast.specs[-1]
        root_kind = _kind(root)
        res: dict = {}
        tw = numpy_robustness(root, d, sample_s, res)
        per.append(float(rob[0]))
        twin.append(float(tw[0]))
        ts, tm, fv = _timing(root, spec.ast.offline_results, sample_s)
        settle.append(ts)
        margin.append(tm)
        viol.append(fv)
    worst = int(np.argmin(per))
    r, tr = min(per), min(twin)
    out = MonitorResult(PASS, r, per, worst, twin_robustness=tr, **base)
    judge(out, crit, root_kind, settle, margin, viol, status, duration)
    scale = max(1.0, abs(r) if math.isfinite(r) else 1.0)
    if not (r == tr or abs(r - tr) <= _TWIN_RTOL * scale):  # before every other rule
        out.verdict, out.reason = INCONCLUSIVE, f"rtamt ({r:.12g}) and the numpy twin ({tr:.12g}) disagree"
    return out


def judge(out: MonitorResult, crit: Criterion, root_kind, settle, margin, viol, status: str, duration: float):
    """The timing fields and the verdict rules of a result whose ``robustness`` is set (the rtamt
    monitor's and the numpy twin's alike): INCONCLUSIVE for a run that did not complete, a trace
    shorter than the horizon or a robustness within the tolerance; FAIL below 0 (or NaN); else the
    PASS it holds. ``settle``, ``margin``, ``viol``: per ``[*]`` index, from :func:`_timing`."""
    r = math.nan if out.robustness is None else float(out.robustness)
    out.timing = {"TimedEventually": "deadline", "Always": "invariant", "TimedAlways": "invariant"}.get(root_kind, "")
    if root_kind == "TimedEventually" and all(s is not None for s in settle):
        out.settle_time_s, out.time_margin_s = max(settle), min(margin)
    fvs = [v for v in viol if v is not None]
    out.first_violation_s = min(fvs) if fvs else None
    if status != "ok":
        out.verdict, out.reason = INCONCLUSIVE, f"run did not complete: {status}"
    elif duration + 1e-9 < crit.horizon_min_s:
        out.verdict = INCONCLUSIVE
        out.reason = f"vacuous: trace of {duration:g} s is shorter than the horizon {crit.horizon_min_s:g} s"
    elif not math.isnan(r) and abs(r) <= crit.tolerance:
        out.verdict = INCONCLUSIVE
        out.reason = f"robustness {r:.3g} within the numerical tolerance {crit.tolerance:.3g}"
    elif not r >= 0:
        out.verdict = FAIL
    return out


def _stride(trace: Trace, sample_s: float | None) -> tuple:
    t = np.asarray(trace.t, dtype=float)
    if len(t) < 2:
        return 1, (sample_s or 1.0)
    dt = float(t[1] - t[0])
    if sample_s is None:
        return 1, dt
    ratio = sample_s / dt
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-6 * ratio:
        raise ValueError(f"monitor period {sample_s} s is not a multiple of the trace step {dt} s")
    return k, k * dt


def evaluate(crit: Criterion, traces) -> MonitorResult:
    """Evaluate a criterion on the run(s) of one scenario.

    Parameters
    ----------
    crit : Criterion
    traces : Trace or dict of (str or None) to Trace
        The main run under key None and one run per variant the signals name.
    """
    if isinstance(traces, Trace):
        traces = {None: traces}
    main = traces[None]
    base = dict(unit=crit.unit, bound=crit.bound, duration_s=main.duration())
    try:
        stride, sp = _stride(main, crit.sample_s)
    except ValueError as exc:
        return MonitorResult(INCONCLUSIVE, reason=str(exc), **base)
    status = str(main.meta.get("status", "ok"))
    n = len(main.t)
    data = {}
    for var, ref in crit.signals:
        tr = traces.get(ref.variant)
        if tr is None:
            return MonitorResult(INCONCLUSIVE, reason=f"no run for variant {ref.variant!r}", **base)
        vstatus = str(tr.meta.get("status", "ok"))
        if vstatus != "ok" and status == "ok":
            status = f"variant {ref.variant}: {vstatus}"
        n = min(n, len(tr.t))
        try:
            data[var] = compute_signal(ref, tr)
        except KeyError as exc:
            return MonitorResult(INCONCLUSIVE, reason=f"signal {ref}: {exc}", **base)
    data = {v: x[:n:stride] for v, x in data.items()}
    duration = float(main.t[n - 1] - main.t[0]) if n else 0.0
    return evaluate_arrays(crit, data, sp, duration, status)
