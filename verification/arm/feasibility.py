"""Is a task feasible for an arm and a set of failed joints? The pre-run check of docs/arms.md.

Two bounds, both on the controller's own nominal model (its armature at the active joints) along
the planned passive path:

* **coupling**: sigma_min of the task map ``A`` (the passive rows of the coupling ``J_c``, and in
  task 2 the base-attitude rows; docs/design.md §3.4, §9.1) at least the controller's
  ``sigma_feasible`` (default 0.05: the run-time reconfiguration's threshold, design §13.7), at
  every point of the path;
* **joint-rate limit** (when the controller has one): the *rate ratio* ``rho = min ||x||_inf``
  over ``A x = d / ||d||_inf`` (the least active-joint rate per unit passive rate any allocation
  needs, a linear programme), at its worst along the path, times the passive motion over the
  limit is the time the limit allows. Task 1 (a path at a constant passive rate): ``rho ||d||_inf
  / w_lim``; task 2 (the passive joint's quintic of ``move_time``, peak rate ``1.875 d / T``):
  ``1.875 rho ||d||_inf / w_lim``. Task 1's deadline is ``DEADLINE_FACTOR ||d||_inf / w_lim``,
  the passive motion at a quarter of the limit: 20.0 s for the SSRMS's 20 deg at 0.0698 rad/s,
  CTL-CONV-001's deadline; task 2's is its ``move_time``.

On the SSRMS at the study's pose, +20 deg each, the rate ratio at the start gives {4, 6} 9.0 s,
{2, 3} 20.0 s, {2, 6} 25.3 s, {2, 4} 28.4 s, {2, 5} 31.0 s and {1, 3} 35.7 s with sigma_min 0.10-0.29
there: sigma_min alone would admit them all. Along the path the allocation carries the arm where the
coupling weakens: {4, 6} stays at 1.80 (9.0 s, feasible); {2, 3} reaches a ratio of 25.3 and sigma_min
0.031 (infeasible), and so does every other set above.

The path: the passive joints move linearly from their start to their targets; the active joints
follow the law's own allocation (the pseudo-inverse ``x = A^+ d``), integrated with the midpoint
rule over :data:`PATH_POINTS` - 1 steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["DEADLINE_FACTOR", "PATH_POINTS", "Feasibility", "rate_ratio", "planned_path_s", "task_feasibility"]

#: task 1's deadline in units of the passive motion over the joint-rate limit: 4, so that the
#: SSRMS's 20 deg at 0.0698 rad/s gets CTL-CONV-001's 20 s (20 s x 0.0698 rad/s / 0.349 rad)
DEADLINE_FACTOR = 4.0
#: points of the planned path at which both bounds are evaluated (start and end included)
PATH_POINTS = 11
#: peak rate of a quintic over its mean rate
_QUINTIC_PEAK = 1.875


@dataclass(frozen=True)
class Feasibility:
    """The check's result. Times in s, rates in rad/s; ``sigma_min`` and ``rate_ratio`` (1) per
    path point, start first."""

    failed_joints: tuple
    task: int
    sigma_threshold: float
    sigma_min: tuple
    rate_ratio: tuple = field(default=())
    needed_s: float = math.nan
    deadline_s: float = math.nan
    rate_limit: float = 0.0
    path_s: float = math.nan

    @property
    def ok(self) -> bool:
        """True if both bounds hold."""
        return not self.problems()

    def problems(self) -> list:
        """The failing bounds as sentences (empty: feasible)."""
        out = []
        low = min(self.sigma_min)
        if low < self.sigma_threshold:
            k = int(np.argmin(self.sigma_min))
            out.append(
                f"sigma_min of the coupling falls to {low:.3g} (at {k / (len(self.sigma_min) - 1):.0%} of the "
                f"path) below sigma_feasible {self.sigma_threshold:g}"
            )
        if self.rate_limit > 0.0 and self.needed_s > self.deadline_s * (1.0 + 1e-9):
            what = "its move_time" if self.task == 2 else f"{DEADLINE_FACTOR:g} x the passive motion over the limit"
            out.append(
                f"the joint-rate limit {self.rate_limit:g} rad/s needs {self.needed_s:.1f} s (rate ratio "
                f"{max(self.rate_ratio):.2f}), over the deadline {self.deadline_s:.1f} s ({what})"
            )
        return out

    def notes(self) -> list:
        """What the bounds admit but the controller's own path does not reach, as sentences (not a
        failing bound): task 1's rate-limited path ending after the deadline."""
        if self.task == 1 and self.path_s > self.deadline_s * (1.0 + 1e-9):
            return [
                f"the controller's rate-limited path takes {self.path_s:.1f} s, past the deadline "
                f"{self.deadline_s:.1f} s: CTL-CONV-001 can hold only if the last of the path is within its tolerance"
            ]
        return []

    def summary(self) -> dict:
        """JSON-ready fields (the run's summary reports them)."""
        return {
            "failed_joints": list(self.failed_joints),
            "sigma_threshold": self.sigma_threshold,
            "sigma_min_along_path": [round(float(s), 6) for s in self.sigma_min],
            "rate_ratio_along_path": [round(float(r), 6) for r in self.rate_ratio],
            "needed_s": None if math.isnan(self.needed_s) else self.needed_s,
            "deadline_s": None if math.isnan(self.deadline_s) else self.deadline_s,
            "path_s": None if math.isnan(self.path_s) else self.path_s,
            "feasible": self.ok,
            "problems": self.problems(),
            "notes": self.notes(),
        }


def rate_ratio(A, d) -> float:
    """``min ||x||_inf`` subject to ``A x = d`` (A (m, k), d (m,)): a linear programme (HiGHS).

    Returns inf when no x solves it (A rank-deficient along d)."""
    from scipy.optimize import linprog

    A = np.asarray(A, dtype=float)
    m, k = A.shape
    c = np.r_[np.zeros(k), 1.0]
    eye = np.eye(k)
    a_ub = np.block([[eye, -np.ones((k, 1))], [-eye, -np.ones((k, 1))]])
    res = linprog(
        c,
        A_ub=a_ub,
        b_ub=np.zeros(2 * k),
        A_eq=np.c_[A, np.zeros((m, 1))],
        b_eq=np.asarray(d, dtype=float),
        bounds=[(None, None)] * k + [(0, None)],
        method="highs",
    )
    return float(res.x[k]) if res.status == 0 else math.inf


def _task_map(ctrl, q):
    """The task map A at joint angles q (rest, base at identity): the passive rows of J_c, and in
    task 2 the base's angular rows (the attitude variable's map is the identity at zero error)."""
    from controller_fmu.coupling import coupling_matrices

    z = np.zeros(3)
    part = ctrl.partition
    M, c = ctrl.nominal.update(np.asarray(q, float), np.zeros(part.n), (1.0, 0.0, 0.0, 0.0), z, z)
    Jc, _ = coupling_matrices(M.copy(), c.copy(), part)
    rows = list(part.passive_rows())
    if ctrl.task == 2:
        rows = rows[:1] + [3, 4, 5]
    return Jc[rows, :]


def planned_path_s(A0, d, limit: float, margin: float, accel_s: float) -> float:
    """Duration of task 1's rate-limited path as the controller plans it at its first step, s: the
    law's allocation ``x = A0^+ d`` of the passive motion ``d`` (rad; the undamped pseudo-inverse of
    the task map at the start pose), cruise rate ``v = margin limit / ||x||_inf`` of the path
    parameter, duration ``1 / v + accel_s`` and at least ``2 accel_s`` (controller_fmu/kernel.py).
    The joint-rate servo can only make the real motion slower, where the coupling asks more rate
    further along."""
    x = np.linalg.pinv(np.asarray(A0, dtype=float)) @ np.asarray(d, dtype=float)
    peak = float(np.abs(x).max())
    if peak == 0.0:
        return 0.0
    return max(peak / (margin * limit) + accel_s, 2.0 * accel_s)


def task_feasibility(scenario, points: int = PATH_POINTS) -> Feasibility:
    """Both bounds along ``scenario``'s planned path (a :class:`verification.scenario.Scenario`)."""
    from controller_fmu import ControllerConfig, SwingFailureController
    from controller_fmu.coupling import sigma_min

    cfg = ControllerConfig(**scenario.controller_kwargs())
    ctrl = SwingFailureController(cfg)
    part = ctrl.partition
    q = np.asarray(scenario.q0, dtype=float).copy()
    fs = np.asarray(scenario.free_swinging(), dtype=bool)
    target = np.asarray(scenario.target_vector(), dtype=float)
    dp = (target - q)[fs]
    if ctrl.task == 2:
        dp = dp[:1]
    m = _task_map(ctrl, q).shape[0]
    d = np.zeros(m)
    d[: dp.size] = dp
    span = float(np.abs(dp).max()) if dp.size else 0.0
    unit = d / span if span > 0.0 else d
    sig, rho = [], []
    act = part.active
    pas = np.flatnonzero(fs)
    steps = max(1, points - 1)
    for i in range(steps + 1):
        A = _task_map(ctrl, q)
        sig.append(float(sigma_min(A)))
        rho.append(rate_ratio(A, unit) if span > 0.0 else 0.0)
        if i == steps:
            break
        # midpoint rule for the active joints along the law's allocation; the passive ones linear
        qm = q.copy()
        qm[act] += 0.5 / steps * (np.linalg.pinv(A) @ d)
        qm[pas[: dp.size]] += 0.5 / steps * dp
        q[act] += 1.0 / steps * (np.linalg.pinv(_task_map(ctrl, qm)) @ d)
        q[pas[: dp.size]] += dp / steps
    lim = float(cfg.joint_rate_limit)
    needed = deadline = path = math.nan
    if lim > 0.0 and span > 0.0 and ctrl.task == 1 and cfg.reference_profile == "rate-limited":
        path = planned_path_s(_task_map(ctrl, scenario.q0), d, lim, cfg.rate_margin, cfg.path_accel_s)
    if lim > 0.0 and span > 0.0:
        peak = _QUINTIC_PEAK if ctrl.task == 2 else 1.0
        needed = peak * max(rho) * span / lim
        deadline = float(cfg.move_time) if ctrl.task == 2 else DEADLINE_FACTOR * span / lim
    return Feasibility(
        failed_joints=tuple(int(j) for j in scenario.failed_joints),
        task=int(ctrl.task),
        sigma_threshold=float(cfg.sigma_feasible),
        sigma_min=tuple(sig),
        rate_ratio=tuple(rho),
        needed_s=needed,
        deadline_s=deadline,
        rate_limit=lim,
        path_s=path,
    )
