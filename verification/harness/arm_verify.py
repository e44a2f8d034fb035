"""``freeswing verify --model ARM`` / ``--fmu-dir DIR``: the requirements at another arm's numbers,
over the failure sets a rule fixes before any run (docs/arms.md, docs/verification.md).

1. the arm: ``--model`` (a URDF or an MJCF, built into its FMUs or taken from the build cache) or
   ``--fmu-dir`` (a ``freeswing build --model`` folder); bad input is one line, exit 2, nothing written;
2. its requirements: :func:`verification.harness.arm_requirements.derive_requirements`;
3. the failure sets (:func:`failure_sets`): task 1, every set of one and of two failed joints; task 2,
   every single failed joint (n >= 6); each within the controller's J_MAX(n) and leaving more
   active joints than controlled variables. Each is checked for feasibility on the nominal model
   (:func:`verification.arm.feasibility.task_feasibility`, the scenario of CTL-CONV-001's nominal
   point); the feasible ones are verified, each requirement's uid suffixed ``-T<task>-F<j>...``,
   the infeasible ones listed with their failing bound (``failure_sets.json``, ``failure_sets.txt``);
4. the campaign and the report of ``freeswing verify`` (:func:`verification.harness.verify.run_verify`).

The gains are the controller's defaults at the arm's ``[arm]`` table (docs/arms.md), never tuned
per arm.
"""

from __future__ import annotations

import itertools
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import FreeswingInputError
from .arm_options import check_out_dir, check_seed_and_workers
from .arm_requirements import NOT_DERIVED, ArmNumbers, arm_numbers, derive_requirements
from .requirements import RequirementSet, load_requirements, parse_tables

__all__ = [
    "ArmCampaign",
    "FailureSet",
    "arm_requirement_set",
    "check_arm_options",
    "failure_sets",
    "resolve_arm",
    "run_arm_verify",
    "arm_cli_main",
]


@dataclass(frozen=True)
class FailureSet:
    """One task and failed-joint set, with its feasibility (``problems`` empty: feasible)."""

    task: int
    failed: tuple
    problems: tuple = ()
    summary: dict = field(default_factory=dict, compare=False)

    @property
    def key(self) -> str:
        """``T1-F4-F6``: the suffix of its requirements' uids."""
        return f"T{self.task}-" + "-".join(f"F{j}" for j in self.failed)

    @property
    def feasible(self) -> bool:
        return not self.problems


def candidate_sets(n: int) -> list:
    """The rule's (task, failed) pairs for an n-joint arm, before the feasibility check."""
    from controller_fmu._vendor.arm import j_max

    jm = j_max(n)
    out = []
    for k in (1, 2):
        for c in itertools.combinations(range(1, n + 1), k):
            if k <= jm and k < n - k:
                out.append((1, c))
    if n >= 6 and 4 <= jm:
        out += [(2, (j,)) for j in range(1, n + 1)]
    return out


def _set_tables(reqs: RequirementSet, arm: ArmNumbers, task: int, failed: tuple, suffix: str) -> list:
    tables, _ = derive_requirements(reqs, arm, task=task, failed=failed, suffix=suffix)
    for t in tables:
        t.pop("claim", None)  # claims are the SSRMS's --full campaigns, not per failure set
    return tables


def failure_sets(reqs: RequirementSet, arm: ArmNumbers, candidates=None) -> list:
    """Each candidate (default :func:`candidate_sets`) with its feasibility."""
    from ..arm.feasibility import task_feasibility
    from .campaign import scenario_for

    out = []
    for task, failed in candidates if candidates is not None else candidate_sets(arm.n):
        tables = _set_tables(reqs, arm, task, failed, "")
        conv = parse_tables([t for t in tables if t["uid"] in ("CTL-CONV-001", "MIS-001")], arm.name)["CTL-CONV-001"]
        assert conv.plan is not None
        sc = scenario_for(conv, task, "AFTSMC", conv.plan.nominal, name=f"feasibility-T{task}")
        f = task_feasibility(sc)
        out.append(FailureSet(task, tuple(failed), tuple(f.problems()), f.summary()))
    return out


def arm_requirement_set(reqs: RequirementSet, arm: ArmNumbers, sets, uids=None, reduce: bool = False) -> tuple:
    """The requirements of the feasible ``sets`` in one set, and uid -> reason for those left out.

    ``uids`` keeps only these requirements (and their parents); ``reduce`` runs each on its nominal
    point alone (no pinned points, no samples: CI's reduced form)."""
    tables: list = []
    parents: dict[str, dict] = {}
    excluded: dict[str, str] = {}
    for fs in sets:
        if not fs.feasible:
            continue
        t, ex = derive_requirements(reqs, arm, task=fs.task, failed=fs.failed, suffix=f"-{fs.key}")
        for x in t:
            x.pop("claim", None)
        for uid, why in ex.items():
            excluded.setdefault(uid, why)
        for x in t:
            base = x["uid"].removesuffix(f"-{fs.key}")
            if uids is not None and base not in uids and "scenarios" in x:
                continue
            if "scenarios" not in x:
                parents.setdefault(x["uid"], x)
                continue
            if reduce:
                x["scenarios"].update(samples=0, quick_samples=0, pinned=[], reported=[])
            tables.append(x)
    used = {p for x in tables for p in x.get("parents", [])}
    tables += [p for u, p in parents.items() if u in used]
    for x in tables:
        x["parents"] = [p for p in x.get("parents", []) if p in used or p in parents]
    return parse_tables(tables, f"{arm.name} (derived)"), excluded


@dataclass
class ArmCampaign:
    """What :func:`run_arm_verify` returns: the arm, its failure sets, the derived requirements, the campaign."""

    arm: ArmNumbers
    sets: list
    reqs: RequirementSet
    excluded: dict
    campaign: Any

    def verdicts(self) -> dict:
        """uid -> verdict of every derived requirement."""
        return {u: o.verdict for u, o in self.campaign.outcomes.items()}


def _write_sets(out: Path, arm: ArmNumbers, sets, excluded, verdicts) -> None:
    rows = [
        {
            "key": s.key,
            "task": s.task,
            "failed_joints": list(s.failed),
            "failed_names": [arm.joint_names[j - 1] for j in s.failed],
            "feasible": s.feasible,
            "problems": list(s.problems),
            "feasibility": s.summary,
            "verdicts": {u: v for u, v in verdicts.items() if u.endswith(f"-{s.key}")},
        }
        for s in sets
    ]
    doc = {"arm": arm.name, "model_file": arm.model_file, "failure_sets": rows, "not_derived": excluded}
    (out / "failure_sets.json").write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    lines = [
        f"# Failure sets of {arm.name}",
        "",
        "| set | failed | feasible | verdicts / failing bound |",
        "| --- | --- | --- | --- |",
    ]
    for r in rows:
        what = (
            "; ".join(
                [", ".join(f"{u}: {v}" for u, v in sorted(r["verdicts"].items()))] + r["feasibility"].get("notes", [])
            )
            if r["feasible"]
            else "; ".join(r["problems"])
        )
        lines.append(f"| {r['key']} | {', '.join(r['failed_names'])} | {'yes' if r['feasible'] else 'no'} | {what} |")
    lines += ["", "Not derived for this arm:", ""] + [f"- {u}: {why}" for u, why in sorted(excluded.items())]
    (out / "failure_sets.txt").write_text("\n".join(lines) + "\n")


def run_arm_verify(
    arm: ArmNumbers,
    out,
    runner,
    *,
    fmu_dir=None,
    seed=0,
    quick=False,
    workers=1,
    uids=None,
    sets=None,
    reduce=False,
    requirements_dir=None,
    progress=False,
    command="",
) -> ArmCampaign:
    """Derive, check the failure sets, run the campaign on the feasible ones, write the report."""
    from .verify import run_verify

    reqs = load_requirements(requirements_dir)
    fsets = failure_sets(reqs, arm, sets)
    derived, excluded = arm_requirement_set(reqs, arm, fsets, uids=uids, reduce=reduce)
    out = Path(out)
    camp = run_verify(
        derived,
        out,
        runner,
        seed=seed,
        quick=quick,
        workers=workers,
        fmu_dir=fmu_dir,
        progress=progress,
        command=command,
        map_dirs=(),  # the robustness maps judge the SSRMS only
    )
    out.mkdir(parents=True, exist_ok=True)
    verdicts = {u: o.verdict for u, o in camp.outcomes.items()}
    _write_sets(out, arm, fsets, excluded, verdicts)
    (out / "arm_requirements.json").write_text(
        json.dumps({r.uid: r.raw for r in derived}, indent=1, sort_keys=True, default=str) + "\n"
    )
    return ArmCampaign(arm, fsets, derived, excluded, camp)


def check_arm_options(o) -> int:
    """The arm options' bad input, before anything is built or written (``freeswing verify`` and
    ``freeswing falsify``): ``--model`` with ``--fmu-dir``, a folder without the FMUs,
    ``--end-effector`` with ``--fmu-dir``, a negative ``--seed``, ``--workers`` below 1. Returns the
    seed (:func:`.arm_options.check_seed_and_workers`)."""
    model, fmu_dir = getattr(o, "model", None), getattr(o, "fmu_dir", None)
    if model and fmu_dir:
        raise FreeswingInputError("--model and --fmu-dir: give one (the arm's file, or the folder built for it)")
    if fmu_dir and not (Path(fmu_dir) / "FreeFloatingManipulator.fmu").is_file():
        raise FreeswingInputError(
            f"--fmu-dir {fmu_dir}: no FreeFloatingManipulator.fmu; allowed: a 'freeswing build --model' folder"
        )
    seed = check_seed_and_workers(o)
    if fmu_dir and getattr(o, "end_effector", None):
        raise FreeswingInputError("--end-effector: only with --model ARM (the folder's arm is built)")
    return seed


def resolve_arm(o, build: bool = True) -> tuple:
    """The arm of ``--model`` / ``--fmu-dir`` and the folder of its FMUs (:func:`check_arm_options` ran).

    Parameters
    ----------
    o : argparse.Namespace
    build : bool
        ``--model``: build the arm's FMUs (or take them from the build cache) and read the arm from
        the build folder, as ``freeswing verify --model`` runs it; False: read the arm from the file
        and build nothing (the folder is then None).

    Returns
    -------
    (ArmNumbers, str or None)
    """
    model, fmu_dir = getattr(o, "model", None), getattr(o, "fmu_dir", None)
    if model:
        from ..fmu.arm_build import arm_build

        spec = arm_build(model, getattr(o, "end_effector", None))  # bad input before anything is written
        if not build:
            return arm_numbers(str(model), "--model"), None
        from ..fmu.build import build_fmus

        fmu_dir = str(build_fmus(progress=sys.stderr.isatty(), arm=spec).directory)
        return arm_numbers(fmu_dir, "--model"), fmu_dir
    return arm_numbers(str(fmu_dir), "--fmu-dir"), str(fmu_dir)


def arm_cli_main(o) -> int:
    """``freeswing verify --model ARM`` or ``--fmu-dir DIR`` (options already parsed by verify)."""
    import shlex

    from .runners import CosimRunner

    model = getattr(o, "model", None)
    for flag, attr in (("--full", "full"), ("--resume", "resume"), ("--scheduler", "scheduler"), ("--map", "map")):
        if getattr(o, attr, None):
            raise FreeswingInputError(f"{flag}: not with --model/--fmu-dir (another arm: the fixed-sample campaign)")
    seed = check_arm_options(o)
    workers = getattr(o, "workers", None)
    out = Path(getattr(o, "out", None) or "out/verify-arm")
    check_out_dir(out)
    reqs = load_requirements(getattr(o, "requirements", None))
    for uid in getattr(o, "only", None) or []:
        if uid not in reqs or uid in NOT_DERIVED:
            allowed = ", ".join(u for u in reqs.uids if u not in NOT_DERIVED)
            raise FreeswingInputError(f"--only {uid}: not a requirement derived for another arm; allowed: {allowed}")
    arm, fmu_dir = resolve_arm(o)
    argv = ["freeswing", "verify", "--model" if model else "--fmu-dir", str(model or fmu_dir), "--out", str(out)]
    if seed:
        argv += ["--seed", str(seed)]
    res = run_arm_verify(
        arm,
        out,
        CosimRunner(fmu_dir),
        fmu_dir=fmu_dir,
        seed=seed,
        quick=bool(getattr(o, "quick", False)),
        workers=workers,
        uids=getattr(o, "only", None),
        requirements_dir=getattr(o, "requirements", None),
        progress=True,
        command=shlex.join(argv),
    )
    for s in res.sets:
        state = "verified" if s.feasible else "infeasible: " + "; ".join(s.problems)
        print(f"{res.arm.name} {s.key}: {state}")
    for uid, v in sorted(res.verdicts().items()):
        print(f"  {uid}: {v}")
    print(f"report: {out / 'index.html'}; failure sets: {out / 'failure_sets.txt'}")
    failed = any(v == "FAIL" for v in res.verdicts().values())
    return 1 if (failed and getattr(o, "strict", False)) else 0
