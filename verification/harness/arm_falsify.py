"""``freeswing falsify REQ-ID --model ARM`` / ``--fmu-dir DIR``: the worst-case search on another arm
(docs/arms.md, "Falsify on your arm").

1. the arm: resolved as ``freeswing verify --model`` / ``--fmu-dir`` resolves it
   (:func:`verification.harness.arm_verify.check_arm_options`, :func:`~.arm_verify.resolve_arm`);
   bad input is one line, exit 2, nothing written;
2. the failure set: task 1, the arm's default failed joints (``n - 3`` and ``n - 1``, or ``n - 1``
   below 6 joints: :func:`controller_fmu._vendor.arm.default_passive`, the set CI's reduced form of
   verify runs) or ``--failed`` by joint numbers or names; within the rule of
   :func:`~.arm_verify.candidate_sets` (at most J_MAX(n) failed joints, more active joints than
   failed ones) and feasible by the pre-run check on CTL-CONV-001's nominal scenario
   (:func:`~.arm_verify.failure_sets`): an infeasible set is one line naming it and its failing bound;
3. the requirement: REQ-ID derived for that arm and set
   (:func:`verification.harness.arm_requirements.derive_requirements`), its uid suffixed with the
   set (``CTL-TRQ-001-T1-F3-F5``, as in verify's report); its envelope is the derived one
   (accelerations times the arm's I_eff, fractions of its ratings);
4. the search of :func:`verification.harness.falsify.falsify` on it, the evidence of
   :func:`~.falsify.write_falsification` with the arm and the set named (``arm`` in the JSON, the
   reproduce line with ``--model`` / ``--fmu-dir`` and ``--failed``, the pin in the requirement
   file's units: :func:`~.arm_requirements.file_point`).
"""

from __future__ import annotations

import shlex
from pathlib import Path

from ..errors import FreeswingInputError
from .arm_options import check_out_dir
from .arm_requirements import NOT_DERIVED, ArmNumbers, derive_requirements, file_point
from .arm_verify import FailureSet, candidate_sets, check_arm_options, failure_sets, resolve_arm
from .requirements import Requirement, RequirementSet, load_requirements, parse_tables

__all__ = ["arm_failure_set", "arm_falsify_main", "arm_replay_main", "arm_requirement", "parse_failed"]

#: the task falsified on another arm (task 2 is infeasible on the arms in models/: docs/arms.md)
TASK = 1


def parse_failed(spec: str | None, arm: ArmNumbers) -> tuple:
    """The failed joints (1-based, sorted) of ``--failed J,J`` (numbers or joint names); None: the
    arm's default (n - 3 and n - 1, or n - 1 below 6 joints).

    Raises
    ------
    FreeswingInputError
        An empty list, a joint not on the arm (the allowed ones named), a joint given twice.
    """
    from controller_fmu._vendor.arm import default_passive

    if spec is None:
        return tuple(default_passive(arm.n))
    names = arm.joint_names
    allowed = f"joint numbers 1..{arm.n} or names ({', '.join(names)}), comma-separated"
    items = [x.strip() for x in str(spec).split(",")]
    if not items or any(not x for x in items):
        raise FreeswingInputError(f"--failed {spec!r}: an empty entry; allowed: {allowed}")
    out = []
    for x in items:
        if x.isdigit() and 1 <= int(x) <= arm.n:
            out.append(int(x))
        elif x in names:
            out.append(names.index(x) + 1)
        else:
            raise FreeswingInputError(f"--failed {spec!r}: joint {x!r} is not on {arm.name}; allowed: {allowed}")
    if len(set(out)) != len(out):
        raise FreeswingInputError(f"--failed {spec!r}: a joint given twice; allowed: {allowed}, each once")
    return tuple(sorted(out))


def arm_failure_set(reqs: RequirementSet, arm: ArmNumbers, failed: tuple) -> FailureSet:
    """The task-1 set ``failed`` with its feasibility; bad input unless the rule admits it and it is feasible.

    Raises
    ------
    FreeswingInputError
        A set outside the rule (too many failed joints for the arm), or an infeasible one (one
        line naming the set and its failing bound).
    """
    from controller_fmu._vendor.arm import j_max

    label = ", ".join(arm.joint_names[j - 1] for j in failed)
    if (TASK, tuple(failed)) not in candidate_sets(arm.n) and not (
        len(failed) <= j_max(arm.n) and len(failed) < arm.n - len(failed)
    ):
        raise FreeswingInputError(
            f"--failed {','.join(map(str, failed))} ({label}): {len(failed)} failed joints on the {arm.n}-joint "
            f"arm {arm.name}; allowed: at most {j_max(arm.n)} (J_MAX) and fewer than the active joints"
        )
    (fs,) = failure_sets(reqs, arm, [(TASK, tuple(failed))])
    if not fs.feasible:
        raise FreeswingInputError(
            f"--failed {','.join(map(str, failed))}: the failure set {fs.key} ({label}) of {arm.name} is "
            f"infeasible: {'; '.join(fs.problems)}"
        )
    return fs


def arm_requirement(reqs: RequirementSet, arm: ArmNumbers, uid: str, fs: FailureSet) -> Requirement:
    """Requirement ``uid`` derived for ``arm`` on the failure set ``fs`` (uid suffixed ``-<fs.key>``).

    Raises
    ------
    FreeswingInputError
        A uid that is not a requirement, or one not derived for another arm on task 1 (with the
        reason and the allowed uids).
    """
    tables, excluded = derive_requirements(reqs, arm, task=fs.task, failed=fs.failed, suffix=f"-{fs.key}")
    runnable = [t for t in tables if "scenarios" in t and "acceptance" in t]
    allowed = ", ".join(t["uid"].removesuffix(f"-{fs.key}") for t in runnable)
    if uid not in reqs:
        raise FreeswingInputError(f"REQ-ID {uid}: unknown requirement; allowed on another arm: {allowed}")
    if uid in excluded or uid in NOT_DERIVED:
        why = excluded.get(uid) or NOT_DERIVED[uid]
        raise FreeswingInputError(f"REQ-ID {uid}: not derived for {arm.name} ({why}); allowed: {allowed}")
    mine = f"{uid}-{fs.key}"
    if mine not in {t["uid"] for t in runnable}:
        raise FreeswingInputError(f"REQ-ID {uid}: no runs of its own on another arm; allowed: {allowed}")
    keep = {mine} | {p for t in runnable if t["uid"] == mine for p in t.get("parents", [])}
    chosen = [t for t in tables if t["uid"] in keep]
    for t in chosen:
        t.pop("claim", None)
        t["parents"] = [p for p in t.get("parents", []) if p in keep]
    return parse_tables(chosen, f"{arm.name} (derived)")[mine]


def _arm_record(arm: ArmNumbers, fs: FailureSet, fmu_dir, source: str) -> dict:
    return {
        "name": arm.name,
        "source": source,
        "model_file": arm.model_file,
        "fmu_dir": None if fmu_dir is None else str(fmu_dir),
        "task": fs.task,
        "failure_set": fs.key,
        "failed_joints": list(fs.failed),
        "failed_names": [arm.joint_names[j - 1] for j in fs.failed],
        "feasibility": fs.summary,
        "i_eff_kgm2": list(arm.i_eff_kgm2),
        "torque_rating_Nm": list(arm.torque_rating_Nm),
        "rate_limit_rad_s": list(arm.rate_limit_rad_s),
    }


def _pin_for(uid: str, arm: ArmNumbers, fs: FailureSet, seed: int, unit: str):
    """The evidence's ``pin`` on another arm: the point at the arm's numbers and in the file's units."""
    from .evidence import toml_dumps

    def pin(run) -> dict:
        point = dict(sorted(run.point.items()))
        back = dict(sorted(file_point(point, arm).items()))
        plain = {k: v for k, v in back.items() if not k.startswith("params.")}
        params = {k[len("params.") :]: v for k, v in back.items() if k.startswith("params.")}
        table = dict(plain, **({"params": params} if params else {}))
        return {
            "point": point,
            "file_point": back,
            "pair": [run.task, run.controller],
            "arm": arm.name,
            "failure_set": fs.key,
            "toml": toml_dumps({"pinned": [table]}).strip(),
            "note": (
                f"{uid}'s [req.scenarios] pinned entry in the file's units: it derives back to this point "
                f"on {arm.name} (and runs on the SSRMS and on every arm derived from the file); robustness "
                f"{run.robustness:.6g} {unit} on {fs.key}, seed {seed}"
            ),
        }

    return pin


def arm_falsify_main(o, *, runner=None, executor=None, extra_runners=None) -> int:
    """``freeswing falsify REQ-ID --model ARM | --fmu-dir DIR [--failed J,J]`` (options parsed by falsify).

    Parameters
    ----------
    o : argparse.Namespace or list of str
    runner : callable(Scenario) -> Trace, optional
        Replace the FMU co-simulation (tests); then no FMU is built and the arm is read from its file.
    executor : Executor, optional

    Raises
    ------
    FreeswingInputError
        Bad options or input: exit code 2 at the CLI, nothing written.
    """
    from . import falsify as fz
    from .overrides import parse_param_options, with_params
    from .runners import CosimRunner

    o = fz._options(o)
    if getattr(o, "scheduler", None):
        raise FreeswingInputError("--scheduler: not with --model/--fmu-dir (one arm per process: local workers)")
    seed = check_arm_options(o)
    model, fmu_opt = getattr(o, "model", None), getattr(o, "fmu_dir", None)
    req_dir = getattr(o, "requirements", None)
    reqs = load_requirements(req_dir)
    arm, fmu_dir = resolve_arm(o, build=False)  # the checks below before any build
    fs = arm_failure_set(reqs, arm, parse_failed(getattr(o, "failed", None), arm))
    uid = o.req_id
    override = parse_param_options(getattr(o, "param", None))
    req = with_params(arm_requirement(reqs, arm, uid, fs), override)
    fz._check_requirement(req)
    plan = fz.plan_budget(req, getattr(o, "budget", 40))
    source = str(model or fmu_opt)
    out = Path(getattr(o, "out", None) or Path("out/falsify") / arm.name)
    check_out_dir(out)
    runner_name = "custom"
    if runner is None:
        if model:
            arm, fmu_dir = resolve_arm(o)  # the FMUs built for the arm; the scenarios name their folder
            req = with_params(arm_requirement(reqs, arm, uid, fs), override)
            plan = fz.plan_budget(req, plan.budget)
        runner, runner_name = CosimRunner(fmu_dir), "cosim"
    flag = "--model" if model else "--fmu-dir"
    ee = getattr(o, "end_effector", None)
    arm_args = f" {flag} {shlex.quote(source)}" + (f" --end-effector {shlex.quote(ee)}" if ee else "")
    rq = f" --requirements {shlex.quote(str(req_dir))}" if req_dir else ""
    assert req.criterion is not None
    return fz.run_cli(
        req,
        plan,
        runner,
        seed=seed,
        out=out,
        workers=getattr(o, "workers", None),
        requirements_dir=req_dir,
        fmu_dir=fmu_dir,
        runner_name=runner_name,
        extra={
            "params_override": override,
            "command": {"uid": uid, "args": f"{arm_args} --failed {','.join(map(str, fs.failed))}"},
            "rerun": f"freeswing replay {uid} {{file}}{arm_args}{rq}",
            "arm": _arm_record(arm, fs, fmu_dir, source),
        },
        extra_runners=extra_runners,
        executor=executor,
        label=f" on {arm.name} (failed: {', '.join(arm.joint_names[j - 1] for j in fs.failed)})",
        pin=_pin_for(uid, arm, fs, seed, req.criterion.unit),
    )


def arm_replay_main(a) -> int:
    """``freeswing replay UID FILE --model ARM | --fmu-dir DIR [--inprocess]``: one scenario file
    (falsify's ``-worst.toml`` on that arm) judged by UID derived for the arm on the file's own task
    and failed joints; UID with or without the set's suffix (``CTL-TRQ-001`` or ``CTL-TRQ-001-T1-F3-F5``).

    Raises
    ------
    FreeswingInputError
        Bad options (as verify's), a uid not derived for the arm, a scenario of another arm.
    """
    from ..scenario import load_scenario
    from .runners import CosimRunner, InprocessRunner
    from .verify import replay_requirement

    check_arm_options(a)
    sc = load_scenario(a.scenario)
    reqs = load_requirements(getattr(a, "requirements", None))
    inprocess = bool(getattr(a, "inprocess", False))
    arm, fmu_dir = resolve_arm(a, build=not inprocess)
    if sc.n != arm.n:
        raise FreeswingInputError(
            f"{a.scenario}: a scenario of {sc.n} joints; allowed: one of the {arm.n}-joint arm {arm.name}"
        )
    fs = FailureSet(sc.task, tuple(sc.failed_joints))
    uid = str(a.uid).removesuffix(f"-{fs.key}")
    req = arm_requirement(reqs, arm, uid, fs)
    runner = InprocessRunner() if inprocess else CosimRunner(fmu_dir)
    mr = replay_requirement(req, a.scenario, runner=runner)
    print(
        f"{req.uid} on {arm.name}: {mr.verdict} robustness {mr.robustness!r} {mr.unit}"
        + (f" ({mr.reason})" if mr.reason else "")
    )
    return 0
