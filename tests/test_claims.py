"""The claim schema: parsing with every problem collected, reproducible samples by index, the
distributions against scipy.stats, and the fingerprint."""

import math
import tomllib

import numpy as np
import pytest
from scipy import stats

from verification.harness import claims as K
from verification.harness import statistics as S
from verification.harness.campaign import uid_key

ENV = {
    "link_mass_pct": (-20.0, 20.0),
    "dist_frequency_Hz": (0.05, 5.0),
    "dist_phase_rad": (0.0, 6.283185307179586),
    "params.n_sub": (1.0, 4.0),
}
WHERE = "fake_claims.toml: requirement FAKE-001"
GOOD = """
[claim]
p_max = 1e-3
confidence = 0.95
test = "clopper-pearson"
seed = 12345
[claim.distribution]
link_mass_pct = { kind = "uniform", reason = "manufacturing spread, no preferred value" }
dist_frequency_Hz = { kind = "log-uniform", reason = "every decade of frequency alike" }
dist_phase_rad = { kind = "fixed", value = 0.0, reason = "the worst phase of the map" }
[claim.distribution.params]
n_sub = { kind = "integer-uniform", reason = "each sub-step count alike" }
"""


def good_table():
    return tomllib.loads(GOOD)["claim"]


def test_a_good_claim_parses():
    claim, problems = K.parse_claim(good_table(), WHERE, ENV)
    assert problems == [] and claim is not None
    assert claim.dims == tuple(sorted(ENV))
    assert claim.dist("dist_frequency_Hz") == K.Distribution(
        "log-uniform", "every decade of frequency alike", 0.05, 5.0, None
    )
    assert claim.dist("dist_phase_rad").value == 0.0
    t = claim.make_test()
    assert isinstance(t, S.ClopperPearsonTest) and t.n == 2995
    assert K.claim_seed(claim, "FAKE-001") == 12345


def test_sprt_claim_and_derived_seed():
    t = good_table()
    del t["seed"]
    t.update(test="sprt", p0=2e-4, alpha=0.1)
    claim, problems = K.parse_claim(t, WHERE, ENV)
    assert problems == []
    test = claim.make_test()
    assert isinstance(test, S.SprtTest) and (test.p0, test.alpha, test.p1) == (2e-4, 0.1, 1e-3)
    assert claim.seed is None and K.claim_seed(claim, "FAKE-001") == uid_key("FAKE-001")


def test_all_problems_are_collected():
    bad = {
        "p_max": 1.5,
        "confidence": 0.4,
        "test": "wald",
        "seed": -3,
        "alpha": 0.1,
        "colour": "red",
        "distribution": {
            "link_mass_pct": {"kind": "normal", "reason": "x"},
            "dist_frequency_Hz": {"kind": "uniform"},
            "target_offset_deg": {"kind": "uniform", "reason": "x"},
            "dist_phase_rad": {"kind": "fixed", "value": 9.0, "reason": "x", "sigma": 1},
            "params": {"n_sub": {"kind": "log-uniform", "reason": "x", "value": 2}},
        },
    }
    claim, problems = K.parse_claim(bad, WHERE, ENV)
    assert claim is None
    fields = [p.field for p in problems]
    expected = {
        "claim.colour",
        "claim.p_max",
        "claim.confidence",
        "claim.test",
        "claim.seed",
        "claim.alpha",
        "claim.distribution.link_mass_pct.kind",
        "claim.distribution.dist_frequency_Hz.reason",
        "claim.distribution.target_offset_deg",
        "claim.distribution.dist_phase_rad.value",
        "claim.distribution.dist_phase_rad.sigma",
        "claim.distribution.params.n_sub.value",
    }
    assert expected <= set(fields), set(expected) - set(fields)
    for p in problems:
        s = str(p)
        assert s.startswith(f"{WHERE}: field '{p.field}': ") and "\n" not in s


def test_missing_and_impossible_distributions():
    t = good_table()
    del t["distribution"]["dist_phase_rad"]
    t["distribution"]["link_mass_pct"]["kind"] = "log-uniform"  # over [-20, 20]
    t["distribution"]["params"]["n_sub"] = {"kind": "integer-uniform", "reason": "x"}
    env = dict(ENV, **{"params.n_sub": (1.0, 4.5)})
    _, problems = K.parse_claim(t, WHERE, env)
    by_field = {p.field: p.message for p in problems}
    assert "missing" in by_field["claim.distribution.dist_phase_rad"]
    assert "positive range" in by_field["claim.distribution.link_mass_pct.kind"]
    assert "integer bounds" in by_field["claim.distribution.params.n_sub.kind"]
    assert len(problems) == 3


def test_missing_required_numbers_and_test_parameters():
    _, problems = K.parse_claim({"distribution": good_table()["distribution"]}, WHERE, ENV)
    assert {p.field for p in problems} == {"claim.p_max", "claim.confidence"}
    t = good_table()
    t.update(p_max=0.0)
    _, problems = K.parse_claim(t, WHERE, ENV)
    assert [p.field for p in problems] == ["claim.p_max"]
    t = good_table()
    t.update(max_runs=1000)
    _, problems = K.parse_claim(t, WHERE, ENV)
    assert [p.field for p in problems] == ["claim.max_runs"] and "2995" in problems[0].message
    t = good_table()
    t.update(test="sprt", p0=2e-3)  # an indifference region above p_max
    _, problems = K.parse_claim(t, WHERE, ENV)
    assert [p.field for p in problems] == ["claim.p0"]
    _, problems = K.parse_claim("x", WHERE, ENV)
    assert [p.field for p in problems] == ["claim"]


# ============================================================================ samples
def claim():
    c, problems = K.parse_claim(good_table(), WHERE, ENV)
    assert not problems
    return c


def test_sample_by_index_is_reproducible_and_independent_of_order():
    c = claim()
    forward = [K.sample(c, ENV, 7, i) for i in range(20)]
    backward = [K.sample(c, ENV, 7, i) for i in reversed(range(20))][::-1]
    assert forward == backward
    assert K.sample(c, ENV, 7, 13) == forward[13] != forward[12]
    assert K.sample(c, ENV, 8, 13) != forward[13]
    assert K.sample(c, ENV, 7, 13, stream=(2,)) != forward[13]
    u = np.random.default_rng(np.random.SeedSequence([7, 13])).random(4)  # sorted dims
    p = forward[13]
    assert p["dist_frequency_Hz"] == pytest.approx(0.05 * 100.0 ** u[0], rel=1e-12)
    assert p["dist_phase_rad"] == 0.0
    assert p["link_mass_pct"] == pytest.approx(-20 + 40 * u[2], rel=1e-12)
    assert p["params.n_sub"] == 1 + int(4 * u[3]) and isinstance(p["params.n_sub"], int)


def test_log_uniform_sample_log_is_uniform():
    c = claim()
    x = np.array([K.sample(c, ENV, 2024, i)["dist_frequency_Hz"] for i in range(3000)])
    assert x.min() >= 0.05 and x.max() <= 5.0
    lo, hi = math.log(0.05), math.log(5.0)
    assert stats.kstest(np.log(x), stats.uniform(loc=lo, scale=hi - lo).cdf).pvalue > 1e-3
    assert stats.kstest(x, stats.loguniform(0.05, 5.0).cdf).pvalue > 1e-3
    # the test has power: plain uniform samples on the same box are rejected
    y = np.array([K.sample(c, ENV, 2024, i)["link_mass_pct"] for i in range(3000)])
    y = 0.05 + (y + 20) / 40 * (5.0 - 0.05)
    assert stats.kstest(np.log(y), stats.uniform(loc=lo, scale=hi - lo).cdf).pvalue < 1e-6


def test_uniform_and_integer_uniform_samples():
    c = claim()
    pts = [K.sample(c, ENV, 99, i) for i in range(2000)]
    y = np.array([p["link_mass_pct"] for p in pts])
    assert stats.kstest(y, stats.uniform(loc=-20, scale=40).cdf).pvalue > 1e-3
    counts = np.bincount([p["params.n_sub"] for p in pts], minlength=5)[1:]
    assert counts.sum() == 2000 and len(counts) == 4
    assert stats.chisquare(counts).pvalue > 1e-3


def test_sample_refuses_another_box_and_bad_keys():
    c = claim()
    with pytest.raises(ValueError, match="box"):
        K.sample(c, dict(ENV, link_mass_pct=(-10.0, 10.0)), 1, 0)
    with pytest.raises(ValueError, match=">= 0"):
        K.sample(c, ENV, 1, -1)


# ============================================================================ fingerprint
def test_fingerprint_changes_with_every_part_of_the_claim():
    base = K.claim_fingerprint(claim())
    assert base == K.claim_fingerprint(claim()) and len(base) == 64
    variants = []
    for path, value in [
        (("p_max",), 2e-3),
        (("confidence",), 0.99),
        (("seed",), 1),
        (("distribution", "link_mass_pct", "reason"), "another reason"),
        (("distribution", "dist_phase_rad", "value"), 1.0),
        (("distribution", "dist_frequency_Hz", "kind"), "uniform"),
    ]:
        t = good_table()
        d = t
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
        c, problems = K.parse_claim(t, WHERE, ENV)
        assert not problems
        variants.append(K.claim_fingerprint(c))
    c, _ = K.parse_claim(good_table(), WHERE, dict(ENV, link_mass_pct=(-30.0, 20.0)))
    variants.append(K.claim_fingerprint(c))
    assert base not in variants and len(set(variants)) == len(variants)
