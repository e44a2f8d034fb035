"""Metrics of one study run from its trace: convergence, settle time, peak torque, divergence,
overshoot, base attitude, joint rates, the disturbance estimate's error, reaching and sliding times.

Angles and rates are the truth (``trace.truth``: the plant's ``q_true``/``qd_true`` where the trace
has them); the controller saw the measured values.
"""

from __future__ import annotations

import numpy as np

from ..trace import Trace
from .plan import _DEG, BASE_BOUND_DEG, CONV_TOL_DEG, DEADLINE_S, DIST_EST_FROM_S, DIVERGED_ERR_DEG, SLIDE_EPS

__all__ = ["run_metrics", "reaching_and_sliding"]


# --------------------------------------------------------------------------- metrics
def _first_settled_index(ok: np.ndarray):
    """Index i with ok[i:] all True and ok[i-1] False (None if ok[-1] is False)."""
    if ok.size == 0 or not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1] + 1)


def run_metrics(
    trace: Trace,
    *,
    b: float,
    duration: float,
    tol_deg: float = CONV_TOL_DEG,
    deadline: float = DEADLINE_S,
    base_bound_deg: float = BASE_BOUND_DEG,
) -> dict:
    """Study metrics of one run (see the module docstring for the definitions).

    Parameters
    ----------
    trace : Trace
        Needs ``q``, ``tau``, ``s``, ``e``, ``base_att_err``; ``meta`` with ``target``,
        ``passive_index``, ``status`` and ``scenario`` (``task``, ``q0_deg``).
    b : float
        Boundary layer of the sliding variables (rad/s), for the reaching times.
    duration : float
        Scheduled run length, s (a shorter trace means the run stopped early).

    Returns
    -------
    dict
        The metric fields of :data:`RUN_FIELDS`.
    """
    t = trace.t
    sc = trace.meta.get("scenario", {})
    task = int(sc.get("task", 1))
    pas = trace.passive_index
    err = np.abs(trace.passive_error()) * _DEG  # (N, n_p) deg
    emax = err.max(axis=1)
    h = float(t[1] - t[0]) if len(t) > 1 else 0.0
    full = len(t) > 0 and t[-1] >= duration - 0.5 * max(h, 1e-12)
    ok_run = trace.meta.get("status", "ok") == "ok" and full and trace.finite()
    i_set = _first_settled_index(emax <= tol_deg)
    settle = None if i_set is None else float(t[i_set])
    converged = bool(ok_run and settle is not None and settle <= deadline)

    q_true = trace.truth("q")
    tgt = np.asarray(trace.meta["target"], dtype=float)
    q0 = np.radians(np.asarray(sc.get("q0_deg"), dtype=float))[pas] if "q0_deg" in sc else q_true[0, pas]
    direction = np.sign(tgt - q0)
    past = (q_true[:, pas] - tgt) * direction * _DEG
    overshoot = float(max(0.0, np.max(past))) if past.size else 0.0

    n = trace["tau"].shape[1]
    act = np.array([i for i in range(n) if i not in set(pas.tolist())], dtype=int)
    ta = trace["tau"][:, act]
    k, c = np.unravel_index(int(np.argmax(np.abs(ta))), ta.shape)
    att = np.linalg.norm(trace["base_att_err"], axis=1) * _DEG
    max_att = float(np.max(att)) if att.size else 0.0

    first_in = np.flatnonzero(emax <= tol_deg)
    sat = trace["saturated"][:, 0] if "saturated" in trace.signals else np.zeros(len(t))
    bad = np.flatnonzero((sat > 0) | (emax > DIVERGED_ERR_DEG))
    diverged_at = float(t[bad[0]]) if bad.size else (None if ok_run else float(t[-1]))

    pre = t < diverged_at if diverged_at is not None else np.ones(len(t), bool)
    pre[0] = True
    qa = q_true[:, act][pre]
    rate = float(np.max(np.abs(trace.truth("qd")[:, act][pre]))) if "qd" in trace.signals else 0.0
    late = pre & (t >= DIST_EST_FROM_S)
    dist_err = (
        float(np.max(np.abs(trace["tau_dist"][late][:, act] - trace["tau_dist_hat"][late][:, act])))
        if np.any(late) and "tau_dist" in trace.signals and "tau_dist_hat" in trace.signals
        else None
    )
    excursion = float(np.max(np.abs(qa - qa[0])) * _DEG)
    att_pre = float(np.max(att[pre])) if att.size else 0.0

    steady = t >= deadline
    s = trace["s"]
    s_steady = float(np.max(np.abs(s[steady]))) if ok_run and np.any(steady) else None

    # tracking error of task 2 (e of the passive channel, against the moving reference)
    track = float(np.max(np.abs(trace["e"][:, : len(pas)])) * _DEG) if "e" in trace.signals else 0.0

    return {
        "status": str(trace.meta.get("status", "ok"))
        if full
        else f"{trace.meta.get('status', 'ok')} (trace ends at {t[-1]:.3f} s of {duration:g} s)",
        "converged": converged,
        "completes": bool(converged and max_att <= base_bound_deg),
        "settle_time_s": settle,
        "first_in_tol_s": float(t[first_in[0]]) if first_in.size else None,
        "diverged_at_s": diverged_at,
        "final_abs_err_deg": float(emax[-1]),
        "max_track_err_deg": track,
        "peak_abs_torque_Nm": float(abs(ta[k, c])),
        "peak_torque_Nm": float(ta[k, c]),
        "peak_torque_joint": int(act[c] + 1),
        "peak_torque_time_s": float(t[k]),
        "max_base_att_err_deg": max_att,
        "overshoot_deg": overshoot,
        "max_abs_s_steady": s_steady,
        "saturated_steps": int(np.count_nonzero(sat > 0)),
        "max_active_rate_rad_s": rate,
        "max_active_excursion_deg": excursion,
        "max_dist_est_err_Nm": dist_err,
        "max_base_att_before_divergence_deg": att_pre,
        "reaching": reaching_and_sliding(trace, b=b, task=task),
        "criteria": {
            "tol_deg": tol_deg,
            "deadline_s": deadline,
            "base_bound_deg": base_bound_deg,
            "steady_window_s": [deadline, duration],
            "slide_eps_deg": SLIDE_EPS * _DEG,
        },
    }


def reaching_and_sliding(trace: Trace, *, b: float, task: int, eps: float = SLIDE_EPS) -> list:
    """Measured reaching and sliding times per controlled variable.

    Reaching: first time ``|s_j| <= b`` (channels that start outside the layer). Sliding: from
    there to the first time ``|e_j| <= eps``. Task 2's tracking channels start inside the layer
    and are reported with ``t_r = 0``.

    Returns
    -------
    list of dict
        ``channel`` (0-based), ``s0`` (abs, rad/s), ``t_r`` (s or None), ``e_r`` (|e| at t_r,
        rad), ``t_eps`` (s from t_r to |e| <= eps, or None).
    """
    t, s, e = trace.t, trace["s"], trace["e"]
    out = []
    for j in range(s.shape[1]):
        s0 = abs(float(s[0, j]))
        inside = np.flatnonzero(np.abs(s[:, j]) <= b)
        if inside.size == 0:
            out.append({"channel": j, "s0": s0, "t_r": None, "e_r": None, "t_eps": None})
            continue
        i_r = int(inside[0])
        e_r = abs(float(e[i_r, j]))
        small = np.flatnonzero(np.abs(e[i_r:, j]) <= eps)
        t_eps = float(t[i_r + small[0]] - t[i_r]) if small.size else None
        out.append({"channel": j, "s0": s0, "t_r": float(t[i_r]), "e_r": e_r, "t_eps": t_eps})
    return out
