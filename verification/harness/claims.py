"""The statistical claim of a requirement: ``p_max`` at a confidence, over a stated distribution.

A requirement file states its claim beside its envelope::

    [req.claim]
    p_max = 1e-3                  # largest acceptable violation probability, 0 < p_max < 1
    confidence = 0.95             # 0.5 < confidence < 1
    test = "clopper-pearson"      # or "sprt" (then optional p0, alpha, beta)
    seed = 12345                  # optional; default derived from the uid (derived_seed)
    max_runs = 3000               # optional; the fixed-n test's n, or the SPRT's truncation
    campaign = "MIS-001"          # optional; claims naming one campaign share its runs (default: the uid)
    [req.claim.distribution]
    link_mass_pct = { kind = "uniform", reason = "..." }
    dist_frequency_Hz = { kind = "log-uniform", reason = "..." }
    [req.claim.distribution.params]
    kp = { kind = "fixed", value = 2.0, reason = "..." }

A parent requirement without an envelope of its own (MIS-001) states instead how its ``p_max`` is
split over the campaigns of its children: ``shares = { "MIS-001" = 0.7, "CTL-OBS-001" = 0.3 }``
(campaign -> share, each in (0, 1], summing to 1): a run of campaign c violates the parent when it
violates any child of that campaign, and the parent PASSes when every campaign's conjunction PASSes
at ``share x p_max`` (if the parent's probability exceeded ``p_max``, one campaign's would exceed its
share, and that campaign's test PASSes wrongly with probability at most 1 - C).

Every envelope dimension has exactly one distribution: ``uniform`` over its box, ``log-uniform``
(a positive box), ``integer-uniform`` (integer bounds; every integer equally likely) or ``fixed``
at a ``value`` inside the box, each with a ``reason``. :func:`parse_claim` collects every problem
of a claim table; :func:`sample` draws run ``index`` from ``SeedSequence([seed, index])`` alone;
:func:`claim_fingerprint` identifies the claim, so a changed claim is a new claim.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import FreeswingInputError
from .fingerprints import canonical_sha256
from .statistics import TESTS, make_test

__all__ = [
    "KINDS",
    "Distribution",
    "Claim",
    "ClaimProblem",
    "parse_claim",
    "derived_seed",
    "claim_seed",
    "sample",
    "claim_fingerprint",
]

#: the sampling distributions of an envelope dimension
KINDS = ("uniform", "log-uniform", "integer-uniform", "fixed")
_CLAIM_KEYS = (
    "p_max",
    "confidence",
    "test",
    "seed",
    "max_runs",
    "p0",
    "alpha",
    "beta",
    "campaign",
    "shares",
    "distribution",
)
#: how far the shares of a parent's claim may sum away from 1
SHARES_TOL = 1e-9
_SPRT_KEYS = ("p0", "alpha", "beta")
_DIST_KEYS = ("kind", "reason", "value")


@dataclass(frozen=True)
class Distribution:
    """The sampling distribution of one envelope dimension.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    reason : str
        Why this distribution.
    lo, hi : float
        The envelope box of the dimension (units of the dimension).
    value : float or None
        The value of a ``fixed`` dimension (inside [lo, hi]); None otherwise.
    """

    kind: str
    reason: str
    lo: float
    hi: float
    value: float | None = None


@dataclass(frozen=True)
class Claim:
    """A requirement's statistical claim.

    Attributes
    ----------
    p_max, confidence : float
        The claim: P(violation) <= ``p_max`` at ``confidence``.
    test : str
        One of :data:`verification.harness.statistics.TESTS`.
    seed : int or None
        The campaign seed; None: :func:`derived_seed` of the uid.
    max_runs : int or None
        The fixed-n test's n or the SPRT's truncation; None: the test's default.
    p0, alpha, beta : float or None
        The SPRT's parameters; None: its defaults.
    distribution : tuple of (str, Distribution)
        One distribution per envelope dimension, names sorted (the sampling order).
    campaign : str or None
        The campaign whose runs the claim shares (None: a campaign of its own, named by the uid).
    shares : tuple of (str, float)
        A parent's split of ``p_max`` over its children's campaigns (sorted by campaign); empty for
        a requirement judged on runs.
    """

    p_max: float
    confidence: float
    test: str
    seed: int | None
    max_runs: int | None
    p0: float | None
    alpha: float | None
    beta: float | None
    distribution: tuple[tuple[str, Distribution], ...]
    campaign: str | None = None
    shares: tuple[tuple[str, float], ...] = ()

    @property
    def dims(self) -> tuple[str, ...]:
        """The envelope dimensions, sorted."""
        return tuple(n for n, _ in self.distribution)

    def dist(self, name: str) -> Distribution:
        """The distribution of dimension ``name``."""
        return dict(self.distribution)[name]

    def make_test(self):
        """The claim's :mod:`~verification.harness.statistics` test (raises on bad parameters)."""
        sprt = {k: getattr(self, k) for k in _SPRT_KEYS if getattr(self, k) is not None}
        return make_test(self.test, self.p_max, self.confidence, max_runs=self.max_runs, **sprt)


@dataclass(frozen=True)
class ClaimProblem:
    """One problem of a claim table; ``str()`` is one sentence naming where and the field."""

    where: str
    field: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: field '{self.field}': {self.message}"


def _isnum(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _isint(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _flatten(dist: dict) -> dict:
    out = {}
    for k, v in dist.items():
        if k == "params" and isinstance(v, dict) and all(isinstance(x, dict) for x in v.values()):
            out.update({f"params.{pk}": pv for pk, pv in v.items()})
        else:
            out[k] = v
    return out


def _one_dist(name: str, d, box, add) -> Distribution | None:
    fld = f"claim.distribution.{name}"
    if not isinstance(d, dict):
        add(fld, f"is {d!r}; allowed: a table {{ kind = ..., reason = ... }}")
        return None
    ok = True
    for k in sorted(set(d) - set(_DIST_KEYS)):
        add(f"{fld}.{k}", f"unknown field; allowed: {', '.join(_DIST_KEYS)}")
        ok = False
    kind = d.get("kind")
    if kind not in KINDS:
        add(
            f"{fld}.kind", ("missing (required)" if kind is None else f"is {kind!r}") + f"; allowed: {', '.join(KINDS)}"
        )
        ok = False
    reason = d.get("reason")
    if not isinstance(reason, str) or not reason.strip():
        add(f"{fld}.reason", "missing (required): a non-empty string saying why this distribution")
        ok = False
    lo, hi = box
    value = d.get("value")
    if kind == "fixed":
        if value is None:
            add(f"{fld}.value", "missing (required for kind 'fixed')")
            ok = False
        elif not _isnum(value):
            add(f"{fld}.value", f"is {value!r}; allowed: a finite number")
            ok = False
        elif not lo <= value <= hi:
            add(f"{fld}.value", f"is {value:g}, outside the envelope [{lo:g}, {hi:g}]")
            ok = False
    elif value is not None:
        add(f"{fld}.value", f"given for kind {kind!r}; allowed: only with kind 'fixed'")
        ok = False
    if kind == "log-uniform" and lo <= 0:
        add(f"{fld}.kind", f"log-uniform over [{lo:g}, {hi:g}]; allowed: only over a positive range (min > 0)")
        ok = False
    if kind == "integer-uniform" and not (float(lo).is_integer() and float(hi).is_integer()):
        add(f"{fld}.kind", f"integer-uniform over [{lo:g}, {hi:g}]; allowed: only between integer bounds")
        ok = False
    if not ok:
        return None
    assert isinstance(kind, str) and isinstance(reason, str)
    return Distribution(kind, reason.strip(), float(lo), float(hi), None if value is None else float(value))


def parse_claim(table, where: str, envelope_dims: dict) -> tuple[Claim | None, list[ClaimProblem]]:
    """Parse a ``[req.claim]`` table against the requirement's envelope.

    Parameters
    ----------
    table : dict
        The claim table as read from TOML.
    where : str
        Where it is, for the problems (e.g. ``"requirements/mission.toml: requirement MIS-001"``).
    envelope_dims : dict
        Envelope dimension -> (lo, hi), as the requirement's parsed envelope (``params.<name>``
        for controller parameters).

    Returns
    -------
    claim : Claim or None
        None when there is any problem.
    problems : list of ClaimProblem
        Every problem found (unknown keys, out-of-range numbers, a distribution for a dimension
        not in the envelope, a dimension without one, a bad kind, value or reason), one sentence each.
    """
    problems: list[ClaimProblem] = []

    def add(fld: str, msg: str) -> None:
        problems.append(ClaimProblem(where, fld, msg))

    if not isinstance(table, dict):
        add("claim", "must be a table")
        return None, problems
    for k in sorted(set(table) - set(_CLAIM_KEYS)):
        add(f"claim.{k}", f"unknown field; allowed: {', '.join(_CLAIM_KEYS)}")
    nums: dict = {}
    for k, lo_hi in (("p_max", "0 < p_max < 1"), ("confidence", "0.5 < confidence < 1")):
        v = table.get(k)
        if v is None:
            add(f"claim.{k}", f"missing (required); allowed: a number with {lo_hi}")
        elif not _isnum(v):
            add(f"claim.{k}", f"is {v!r}; allowed: a number with {lo_hi}")
        elif (k == "p_max" and not 0 < v < 1) or (k == "confidence" and not 0.5 < v < 1):
            add(f"claim.{k}", f"is {v!r}; allowed: {lo_hi}")
        else:
            nums[k] = float(v)
    test = table.get("test", "clopper-pearson")
    if test not in TESTS:
        add("claim.test", f"is {test!r}; allowed: {', '.join(TESTS)}")
    seed = table.get("seed")
    if seed is not None and not (_isint(seed) and seed >= 0):
        add("claim.seed", f"is {seed!r}; allowed: an integer >= 0 (or absent: derived from the uid)")
    max_runs = table.get("max_runs")
    if max_runs is not None and not (_isint(max_runs) and max_runs >= 1):
        add("claim.max_runs", f"is {max_runs!r}; allowed: an integer >= 1")
    for k in _SPRT_KEYS:
        v = table.get(k)
        if v is None:
            continue
        if test != "sprt":
            add(f"claim.{k}", f"given for test {test!r}; allowed: only with test 'sprt'")
        elif not _isnum(v):
            add(f"claim.{k}", f"is {v!r}; allowed: a number")

    campaign = table.get("campaign")
    if campaign is not None and not (isinstance(campaign, str) and campaign.strip()):
        add("claim.campaign", f"is {campaign!r}; allowed: a campaign name (a uid), or absent (the uid's own)")
    shares: dict[str, float] = {}
    raw_shares = table.get("shares")
    if raw_shares is not None:
        if not isinstance(raw_shares, dict) or not raw_shares:
            add("claim.shares", f"is {raw_shares!r}; allowed: a table campaign = share (each 0 < share <= 1)")
        else:
            for name, v in sorted(raw_shares.items()):
                if not _isnum(v) or not 0 < v <= 1:
                    add(f"claim.shares.{name}", f"is {v!r}; allowed: a number with 0 < share <= 1")
                else:
                    shares[name] = float(v)
            total = math.fsum(shares.values())
            if len(shares) == len(raw_shares) and abs(total - 1.0) > SHARES_TOL:
                add("claim.shares", f"sum to {total:.12g}; allowed: shares summing to 1 (all of p_max, no more)")
        if envelope_dims:
            add("claim.shares", "given with an envelope; allowed: only for a parent judged through its children")

    dists: dict[str, Distribution] = {}
    raw = table.get("distribution", {})
    if not isinstance(raw, dict):
        add("claim.distribution", "must be a table of envelope dimension = { kind = ..., reason = ... }")
        raw = None
    else:
        raw = _flatten(raw)
        allowed = ", ".join(sorted(envelope_dims)) or "no envelope dimensions defined"
        for name in sorted(raw):
            if name not in envelope_dims:
                add(f"claim.distribution.{name}", f"is not an envelope dimension; allowed: {allowed}")
                continue
            d = _one_dist(name, raw[name], envelope_dims[name], add)
            if d is not None:
                dists[name] = d
        for name in sorted(set(envelope_dims) - set(raw)):
            add(
                f"claim.distribution.{name}",
                f"missing: every envelope dimension needs a distribution; allowed kinds: {', '.join(KINDS)}",
            )
    if problems:
        return None, problems
    claim = Claim(
        p_max=nums["p_max"],
        confidence=nums["confidence"],
        test=test,
        seed=seed,
        max_runs=max_runs,
        p0=None if table.get("p0") is None else float(table["p0"]),
        alpha=None if table.get("alpha") is None else float(table["alpha"]),
        beta=None if table.get("beta") is None else float(table["beta"]),
        distribution=tuple(sorted(dists.items())),
        campaign=None if campaign is None else campaign.strip(),
        shares=tuple(sorted(shares.items())),
    )
    try:
        claim.make_test()
    except FreeswingInputError as exc:
        msg = str(exc)
        first = msg.split(" ", 1)[0]
        add(f"claim.{first}" if first in _CLAIM_KEYS else "claim", msg)
        return None, problems
    return claim, problems


# ============================================================================ seeds and samples
def derived_seed(uid: str) -> int:
    """The default seed of a uid's claim: a stable 32-bit integer (sha256 of the uid)."""
    return int.from_bytes(hashlib.sha256(uid.encode()).digest()[:4], "big")


def claim_seed(claim: Claim, uid: str) -> int:
    """The claim's seed: the stated one, else :func:`derived_seed` of ``uid``."""
    return derived_seed(uid) if claim.seed is None else claim.seed


def sample(claim: Claim, envelope: dict, seed: int, index: int, *, stream: tuple = ()) -> dict:
    """Envelope point of run ``index`` of the claim's campaign.

    Parameters
    ----------
    claim : Claim
    envelope : dict
        Envelope dimension -> (lo, hi); must be the box the claim was parsed against.
    seed : int
        The campaign seed (:func:`claim_seed`), >= 0.
    index : int
        Run index, >= 0.
    stream : tuple of int, optional
        Further stream keys (e.g. a task number) between seed and index.

    Returns
    -------
    dict
        Dimension -> value (float; int for ``integer-uniform``). One uniform draw per dimension in
        sorted name order from ``default_rng(SeedSequence([seed, *stream, index]))``: run ``index``
        depends on (seed, stream, index) only, not on the runs drawn before.
    """
    if {n: tuple(map(float, v)) for n, v in envelope.items()} != {n: (d.lo, d.hi) for n, d in claim.distribution}:
        raise ValueError("the envelope is not the box the claim was parsed against")
    keys = [seed, *stream, index]
    if not all(_isint(k) or isinstance(k, np.integer) for k in keys) or min(keys) < 0:
        raise ValueError(f"seed, stream and index must be integers >= 0, got {keys!r}")
    u = np.random.default_rng(np.random.SeedSequence([int(k) for k in keys])).random(len(claim.distribution))
    out: dict = {}
    for (name, d), x in zip(claim.distribution, u):
        x = float(x)
        if d.kind == "uniform":
            out[name] = min(d.hi, d.lo + (d.hi - d.lo) * x)
        elif d.kind == "log-uniform":
            a, b = math.log(d.lo), math.log(d.hi)
            out[name] = min(d.hi, max(d.lo, math.exp(a + (b - a) * x)))
        elif d.kind == "integer-uniform":
            lo, hi = int(d.lo), int(d.hi)
            out[name] = lo + min(int(x * (hi - lo + 1)), hi - lo)
        else:
            out[name] = d.value
    return out


def claim_fingerprint(claim: Claim) -> str:
    """sha256 (hex) of the claim's canonical JSON: every field, every distribution with its box and reason."""
    d = asdict(claim)
    d["distribution"] = {name: asdict(dist) for name, dist in claim.distribution}
    d["shares"] = dict(claim.shares)
    return canonical_sha256(d)
