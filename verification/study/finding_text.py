"""The wording of compare.md's findings: one template per finding id of :mod:`.findings`, the
numbers formatted from the finding's data and nothing else.
"""

from __future__ import annotations

from collections.abc import Callable

from .findings import Finding, map_finding_data, study_finding_data
from .map_file import fmt_alpha

__all__ = ["TEMPLATES", "render", "study_findings", "map_findings"]

_RATIO = "rms(τ + τ_dist)/rms(τ_dist)"
_WHERE = "({shape} disturbance, {base} base, observer gain {g:.3g} 1/s)"


def _rng(span, fmt="{:.2f}") -> str:
    """A span ``(lo, hi)`` as text: one number when both print alike, "–" for None."""
    if span is None:
        return "–"
    lo, hi = fmt.format(span[0]), fmt.format(span[1])
    return lo if lo == hi else f"{lo}–{hi}"


def _count(n: int, m: int, what: str) -> str:
    if n == 0:
        return f"none of the {m} {what}"
    if n == m:
        return f"all {m} {what}" if m > 1 else f"the {what[:-1] if what.endswith('s') else what}"
    return f"{n} of {m} {what}"


def _fmt_f(fs) -> str:
    return ", ".join(f"{f:.3g}" for f in fs) + " Hz"


def _cell(w) -> str:
    return f"{w['label']}, {w['shape']}, {w['base']}, {w['frequency_Hz']:.3g} Hz"


def _alpha_text(value_exact) -> str:
    v, exact = value_exact
    return fmt_alpha({"at_top": not exact, "alpha_bracket": [v], "alpha_star": v})


# =============================================================================== the study
def _task1_outcome(f: Finding) -> str:
    n = f["n_diverged"]
    return (
        f"**Task 1**: {_count(f['n_converged'], f['n_runs'], 'runs')} (incl. the baseline) converge"
        + (f"; {n} diverge, at {_rng(f['diverged_at_s'])} s" if n else "; none diverges")
        + "."
    )


def _reach_agrees(f: Finding) -> str:
    return (
        f"The sliding-mode runs reach the boundary layer in {_rng(f['t_r_s'], '{:.3f}')} s, as the reaching-time "
        "formula predicts (§6)."
    )


def _reach_off(f: Finding) -> str:
    return (
        f"The sliding-mode runs reach the boundary layer in {_rng(f['t_r_s'], '{:.3f}')} s, up to "
        f"{f['max_deviation']:.0%} off the reaching-time formula ({f['n_slower']} of {f['n_channels']} channels "
        "slower than predicted, §6)."
    )


def _wind_up(f: Finding) -> str:
    return (
        f"Before diverging, the redundant active joints wind up: excursions of {_rng(f['excursion_deg'], '{:.0f}')}°, "
        f"rates up to {f['max_rate_rad_s']:.2f} rad/s, {f['rate_over_limit']:.0f}× the SSRMS joint-rate limit of "
        f"{f['limit_rad_s']:g} rad/s, while the base, which task 1 does not control, turns by up to "
        f"{_rng(f['base_turn_deg'], '{:.0f}')}°."
    )


def _below_rate_limit(f: Finding) -> str:
    return (
        f"Before diverging, the active joints stay below the SSRMS joint-rate limit ({f['max_rate_rad_s']:.3f} ≤ "
        f"{f['limit_rad_s']:g} rad/s; excursions up to {_rng(f['excursion_deg'], '{:.0f}')}°): the divergence is not "
        "a windup of the redundant joints."
    )


def _near_singular(f: Finding) -> str:
    return (
        f"The coupling becomes near-singular before the divergence: σ_min falls to {f['sigma_min']:.3g}, "
        f"{f['ratio']:.0%} of its largest value in the run (below {f['threshold']:.0%})."
    )


def _not_singular(f: Finding) -> str:
    return (
        f"The coupling is not singular before the divergence: σ_min stays ≥ {f['sigma_min']:.3g}, at least "
        f"{f['ratio']:.0%} of its largest value in the run."
    )


def _cancels(f: Finding) -> str:
    head = "The base-attitude channels anchor the internal motion and the" if f["anchor"] else "The"
    return (
        f"{head} controllers cancel the joint disturbance at its source: {_RATIO} = {_rng(f['residual'])} "
        f"(≤ {f['threshold']:g}; 0 = exactly, 1 = not at all)."
    )


def _does_not_cancel(f: Finding) -> str:
    tail = (
        ", so the disturbance drives the internal motion (arm against base) that neither TSMC nor AFTSMC regulates."
        if f["diverged"]
        else "."
    )
    return (
        f"The controllers do not cancel the joint disturbance at its source: {_RATIO} = {_rng(f['residual'])} "
        "(0 = exactly, 1 = not at all; above 1 the command is larger than the disturbance)" + tail
    )


def _cancels_some(f: Finding) -> str:
    return (
        f"Only some runs cancel the joint disturbance at its source ({_RATIO} ≤ {f['threshold']:g}): "
        + ", ".join(f"{lab} ({v:.2f})" for lab, v in f["cancel"])
        + "; the others do not: "
        + ", ".join(f"{lab} ({v:.2f})" for lab, v in f["do_not"])
        + "."
    )


def _disturbance_drives(f: Finding) -> str:
    return (
        f"With the disturbance removed (uncertainty only, §7) all {f['n_runs']} runs converge, with active-joint "
        f"excursions of {_rng(f['excursion_deg'], '{:.0f}')}°: the divergence is driven by the disturbance, not by "
        "the model error."
    )


def _model_error_fails(f: Finding) -> str:
    return (
        f"With the disturbance removed (uncertainty only, §7) {_count(f['n_converged'], f['n_runs'], 'runs')} "
        f"converge (converged: {', '.join(f['converged']) or 'none'}): the model error alone already defeats the "
        "others, so the disturbance is not the only cause."
    )


def _task2_outcome(f: Finding) -> str:
    n = f["n_diverged"]
    return (
        f"**Task 2**: {_count(f['n_complete'], f['n_runs'], 'runs')} complete (converge with the base within its "
        "bound)" + (f"; {n} diverge, at {_rng(f['diverged_at_s'])} s" if n else "") + "."
    )


def _peaks(f: Finding, tail: str) -> str:
    return (
        f"Their torque peaks ({_rng(f['peak_Nm'], '{:.1f}')} N·m over η = {_rng(f['eta'], '{:g}')}) differ by "
        f"{f['spread']:.0%}{tail}"
    )


def _task2_excursions(f: Finding) -> str:
    return (
        f"Active-joint excursions reach {_rng(f['excursion_deg'], '{:.0f}')}° and the base attitude error "
        f"{_rng(f['base_att_err_deg'], '{:.3f}')}°."
    )


# =============================================================================== the map
def _ratio_text(r: dict) -> str:
    kind, x = r["kind"], r["ratio"]
    return {
        "ref-no-margin": lambda: "∞ (the reference has no margin)",
        "no-margin": lambda: "– (neither has a margin)",
        "at-least": lambda: f"≥ {x:.3g}",
        "at-most": lambda: f"≤ {x:.3g}",
        "both-top": lambda: "– (both hold at the top)",
        "exact": lambda: f"{x:.3g}",
    }[kind]()


def _pair(f: Finding) -> str:
    b, r = f["better_label"], f["reference_label"]
    where = _WHERE.format(shape=f["shape"], base=f["base"], g=f["observer_gain"])
    yes, no, unk = f["holds_Hz"], f["reversed_Hz"], f["undecided_Hz"]
    n = len(yes) + len(no) + len(unk)
    if f.id == "pair-ordering-holds":
        head = f"{b} tolerates at least the disturbance of {r} at every one of the {n} frequencies {where}"
    elif f.id == "pair-ordering-reversed":
        head = (
            f"{b} tolerates less disturbance than {r} at every one of the {n} frequencies {where}: the paper's "
            "ordering is reversed there"
        )
    else:
        parts = []
        if yes:
            parts.append(f"at least as much at {_fmt_f(yes)}")
        if no:
            parts.append(f"less at {_fmt_f(no)}")
        if unk:
            parts.append(f"undecided (both hold at the top) at {_fmt_f(unk)}")
        head = f"{b} tolerates, against {r} {where}, " + "; ".join(parts)
    rtxt = "; ".join(f"{x['frequency_Hz']:.3g} Hz: {_ratio_text(x)}" for x in f["ratios"])
    return f"{head} (α* ratio {rtxt})."


def _study_level(f: Finding) -> str:
    z = f["n_no_margin"]
    return (
        f"On the {f['base']} base the study's disturbance level (α = 1) is met in "
        f"{_count(f['n_met'], f['n_cells'], 'cells')}"
        + (f"; {z} have no margin at all (they fail without any disturbance)" if z else "")
        + "."
    )


def _non_interval(f: Finding) -> str:
    return (
        f"In {_count(len(f['cells']), f['n_cells'], 'cells')} the run at 0.5 α* does not meet the criterion "
        "either: there the set of scales that hold is not an interval and α* is the edge the bisection found ("
        + "; ".join(_cell(w) for w in f["cells"])
        + ")."
    )


def _observer(f: Finding) -> str:
    down = f["lowered"]
    named = ""
    if 0 < len(down) <= 8:
        named = (
            " ("
            + "; ".join(f"{_cell(w)}: {_alpha_text(w['alpha_off'])} → {_alpha_text(w['alpha_on'])}" for w in down)
            + ")"
        )
    spread = ""
    if f["ratio"] is not None:
        lo, hi = f["ratio"]
        spread = f" (where both α* are numbers, by {lo:.3g}–{hi:.3g}×, median {f['ratio_median']:.3g}×)"
    return (
        f"The disturbance observer (gain {f['observer_gain']:.3g} 1/s) raises α* in {f['n_raised']}, lowers it in "
        f"{f['n_lowered']}{named} and leaves it unchanged in {f['n_unchanged']} of the cells it was run in{spread}."
    )


def _clip(f: Finding) -> str:
    parts = [
        f"{_count(p['n_at_clip'], p['n_cells'], 'cells')} with the observer gain {p['observer_gain']:.3g} 1/s ("
        + ", ".join(f"{k} at {fr:.3g} Hz" for fr, k in p["per_frequency"])
        + ")"
        for p in f["per_gain"]
    ]
    return (
        "The torque clip, not the control law, bounds α* where it reaches the scale τ_max / max|A_i| at which "
        "the disturbance on its largest active joint alone needs the whole clip (α = "
        f"{', '.join(f'{x:g}' for x in f['clip_alpha'])}): α* is within {1 - f['near']:.0%} of it in "
        + "; ".join(parts)
        + "."
    )


#: finding id -> its sentence
TEMPLATES: dict[str, Callable[[Finding], str]] = {
    "task1-outcome": _task1_outcome,
    "reach-none": lambda f: "No sliding-mode run reaches the boundary layer from outside it.",
    "reach-agrees": _reach_agrees,
    "reach-off": _reach_off,
    "joints-wind-up": _wind_up,
    "joints-below-rate-limit": _below_rate_limit,
    "coupling-near-singular": _near_singular,
    "coupling-not-singular": _not_singular,
    "cancels-disturbance": _cancels,
    "does-not-cancel": _does_not_cancel,
    "cancels-in-some-runs": _cancels_some,
    "disturbance-drives-divergence": _disturbance_drives,
    "disturbance-free-converge-too": lambda f: (
        f"With the disturbance removed (uncertainty only, §7) all {f['n_runs']} runs converge, as they do with it."
    ),
    "model-error-alone-fails": _model_error_fails,
    "task2-outcome": _task2_outcome,
    "peaks-set-by-cancellation": lambda f: _peaks(f, " only: they are set by that cancellation rather than by η."),
    "peaks-set-by-eta": lambda f: _peaks(f, ": η, not the cancellation alone, sets them."),
    "task2-excursions": _task2_excursions,
    "pair-ordering-holds": _pair,
    "pair-ordering-reversed": _pair,
    "pair-ordering-mixed": _pair,
    "study-level-met": _study_level,
    "non-interval-cells": _non_interval,
    "half-alpha-holds-everywhere": lambda f: (
        f"In every one of the {f['n_cells']} cells the run at 0.5 α* meets the criterion too"
        + (
            f" ({f['n_no_margin']} {'cell' if f['n_no_margin'] == 1 else 'cells'} with α* = 0 left out: "
            "the run at 0 is the one that fails)."
            if f.numbers.get("n_no_margin")
            else "."
        )
    ),
    "observer-effect": _observer,
    "torque-clip-bounds-alpha": _clip,
}


def render(f: Finding) -> str:
    """The sentence of one finding."""
    return TEMPLATES[f.id](f)


def study_findings(runs, H) -> str:
    """The 'what our model does' paragraph of the headline runs ``H`` (``runs``: every run): one
    bullet per task, its findings' sentences joined by spaces (Markdown text)."""
    F = study_finding_data(runs, H)
    L = ["### What our model does (headline runs)\n"]
    for task in (1, 2):
        S = [render(f) for f in F if f["task"] == task]
        if S:
            L.append("- " + " ".join(S))
    return "\n".join(L) + "\n"


def map_findings(doc: dict) -> list[str]:
    """The sentences of map.json's findings, in order."""
    return [render(f) for f in map_finding_data(doc)]
