"""The study: the paper's (Jia et al. 2021) TSMC vs AFTSMC comparison run again on our model.

``freeswing compare`` runs it (:mod:`.compare`). One module per concern: the plan of runs and the
criteria (:mod:`.plan`), per-run metrics (:mod:`.metrics`), the lumped effect delta and the
design analysis (:mod:`.delta`), the paper's claims (:mod:`.claims`), compare.md
(:mod:`.markdown`) and its data-chosen findings (:mod:`.findings`, worded by
:mod:`.finding_text`), the figures (:mod:`.figures`), the profile table's runs (:mod:`.profile_table`);
the robustness map of ``freeswing compare --map`` (:mod:`.robustness_map`), its file
(:mod:`.map_file`: what the harness's map verdicts read) and its figures (:mod:`.map_figures`);
the study scenarios are in ``scenarios/``. Nothing is imported until used.
"""

_WHERE = {
    **{
        n: "plan"
        for n in (
            "RunSpec",
            "PAPER_RUNS",
            "BASELINE_RUNS",
            "OBSERVER_RUNS",
            "OBSERVER_GAIN",
            "OBSERVER_SUFFIX",
            "K_N_SWEEP",
            "DIST_SCALES",
            "DIST_SCALE_RUNS",
            "RUN_FIELDS",
            "CONV_TOL_DEG",
            "DEADLINE_S",
            "BASE_BOUND_DEG",
            "REDUCTION_REQUIRED_PCT",
            "SLIDE_EPS",
            "DIVERGED_ERR_DEG",
            "study_scenario",
            "headline_k_n",
            "plan_jobs",
            "ProfileSpec",
            "PROFILE_RUNS",
            "PROFILE_RUN_FIELDS",
            "PROFILE_QUICK",
            "PROFILE_ETA",
            "profile_jobs",
            "profile_scenario",
        )
    },
    "profile_section": "markdown",
    "DELTA_EARLY_S": "delta",
    "lumped_delta": "delta",
    "design_analysis": "delta",
    "run_metrics": "metrics",
    "reaching_and_sliding": "metrics",
    "evaluate_claims": "claims",
    "reduction_pct": "claims",
    "markdown_report": "markdown",
    "run_study": "compare",
    "prepare_out": "compare",
    "cli_main": "compare",
    "MAP_CONTROLLERS": "robustness_map",
    "MapGrid": "robustness_map",
    "run_map": "robustness_map",
    "load_map": "map_file",
}


#: the public names: every name of the table above, each imported from its module on first use
__all__ = list(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
