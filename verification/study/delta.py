"""The lumped effect delta on the sliding dynamics, recomputed from a trace against the truth and
nominal models, and the design analysis that sizes the study's disturbance against eta.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controller_fmu.flight import PAPER_LAW

from ..scenario import Scenario
from ..trace import Trace

__all__ = ["lumped_delta", "design_analysis", "DELTA_EARLY_S"]


# --------------------------------------------------------------------------- delta
def _quat_err(q0, q):
    """q0^-1 (x) q with a non-negative scalar part (w, x, y, z)."""
    inv = np.empty(4)
    mujoco.mju_negQuat(inv, np.asarray(q0, dtype=float))
    r = np.empty(4)
    mujoco.mju_mulQuat(r, inv, np.asarray(q, dtype=float))
    return r if r[0] >= 0 else -r


def _G(qe):
    w, ex, ey, ez = qe
    return np.array([[w, -ez, ey], [ez, w, -ex], [-ey, ex, w]])


def _disturbance(scenario: Scenario, t: np.ndarray) -> np.ndarray:
    """Joint-torque disturbance of the scenario at times t (T,), N.m, shape (T, n); 0 at failed joints."""
    a, f, p, bias = (
        np.asarray(scenario._per_joint(v, w))
        for v, w in (
            (scenario.dist_amplitude, "amplitude"),
            (scenario.dist_frequency, "frequency"),
            (scenario.dist_phase, "phase"),
            (scenario.dist_bias, "bias"),
        )
    )
    d = bias + a * np.sin(2.0 * np.pi * f * np.asarray(t, dtype=float)[:, None] + p)
    d[:, scenario.passive_index] = 0.0
    return d


def _models(scenario: Scenario):
    """(truth, nominal) MuJoCo models of a scenario: the plant's scaled truth, the controller's file."""
    from controller_fmu.nominal import DEFAULT_MODEL as NOMINAL_FILE
    from plant import FreeFloatingPlant, PlantConfig, describe_model

    info = describe_model(scenario.model_file or None)
    truth = FreeFloatingPlant(PlantConfig(**scenario.plant_kwargs(len(info.body_names)))).model
    nominal = mujoco.MjModel.from_xml_path(str(scenario.model_file or NOMINAL_FILE))
    return truth, nominal


def lumped_delta(trace: Trace, scenario: Scenario, *, stride: int = 10, models=None) -> dict:
    """The lumped effect delta along a run, per controlled variable.

    ``delta = S_y (nu_dot_truth - nu_dot_nominal)`` at each sampled state, with ``nu_dot_truth``
    from the truth model under the applied torque (command + disturbance at active joints,
    ``-d theta_dot`` at failed ones) and ``nu_dot_nominal`` from the controller's nominal model
    under the commanded torque (zero at failed joints). For the base-attitude channels of task 2,
    ``S_y`` maps ``omega_dot_b`` through ``G(q_e)`` (``y_dd = G omega_dot + G_dot omega``; the
    second term is kinematic and cancels). Also returns ``delta_dist = S_y M_truth^-1 [0; tau_dist]``.

    Parameters
    ----------
    trace : Trace
        A run of ``scenario``.
    stride : int
        Evaluate every ``stride``-th sample.
    models : (MjModel, MjModel), optional
        (truth, nominal); built from the scenario when omitted.

    Returns
    -------
    dict
        ``t`` (T,), ``delta`` (T, m), ``delta_dist`` (T, m), rad/s^2.
    """
    truth, nominal = models if models is not None else _models(scenario)
    dt, dn = mujoco.MjData(truth), mujoco.MjData(nominal)
    idx = np.arange(0, len(trace.t), max(1, int(stride)))
    pas = scenario.passive_index
    n = scenario.n
    tau_d = _disturbance(scenario, trace.t[idx])
    damp = np.asarray(scenario._per_joint(scenario.passive_damping, "passive_damping"))
    qb0 = trace["base_quat"][0]
    m = len(pas) + (3 if scenario.task == 2 else 0)
    delta = np.zeros((idx.size, m))
    ddist = np.zeros((idx.size, m))
    y = np.zeros(truth.nv)
    x = np.zeros(truth.nv)
    for r, k in enumerate(idx):
        qpos = np.concatenate([trace["base_pos"][k], trace["base_quat"][k], trace["q"][k]])
        qvel = np.concatenate([trace["base_vel"][k], trace["base_omega"][k], trace["qd"][k]])
        cmd = trace["tau"][k].copy()
        cmd[pas] = 0.0
        applied = cmd + tau_d[r]
        applied[pas] = -damp[pas] * trace["qd"][k, pas]
        for mod, dat, tau in ((truth, dt, applied), (nominal, dn, cmd)):
            dat.qpos[:] = qpos
            dat.qvel[:] = qvel
            dat.qfrc_applied[:] = 0.0
            dat.qfrc_applied[6 : 6 + n] = tau
            mujoco.mj_forward(mod, dat)
        y[:] = 0.0
        y[6 : 6 + n] = tau_d[r]
        mujoco.mj_solveM(truth, dt, x.reshape(1, -1), y.reshape(1, -1))
        for out, acc in ((delta, dt.qacc - dn.qacc), (ddist, x)):
            out[r, : len(pas)] = acc[6 + pas]
            if scenario.task == 2:
                out[r, len(pas) :] = _G(_quat_err(qb0, trace["base_quat"][k])) @ acc[3:6]
    return {"t": trace.t[idx], "delta": delta, "delta_dist": ddist}


#: early window of the delta statistics (configuration still near q0), s
DELTA_EARLY_S = 10.0


def _delta_summary(d: dict, eta) -> dict:
    dl, dd = d["delta"], d["delta_dist"]
    dm = dl - dd
    early = d["t"] < DELTA_EARLY_S
    res = {
        "max_abs_early": [float(v) for v in np.max(np.abs(dl[early]), axis=0)],
        "max_abs": [float(v) for v in np.max(np.abs(dl), axis=0)],
        "max_abs_dist": [float(v) for v in np.max(np.abs(dd), axis=0)],
        "max_abs_model": [float(v) for v in np.max(np.abs(dm), axis=0)],
        "rms": [float(v) for v in np.sqrt(np.mean(dl**2, axis=0))],
    }
    if eta is not None:
        res["fraction_above_eta"] = [float(v) for v in np.mean(np.abs(dl) > eta, axis=0)]
    return res


def design_analysis(scenario: Scenario, etas=(0.1, 1.5), n_phase: int = 400) -> dict:
    """The static bound analysis behind the study scenario, at the initial configuration.

    At q0 (at rest) with the truth model: the effective joint inertias ``I_eff,i = 1/[M^-1]_ii``
    (kg.m^2), the gain ``G_d = S_y M_truth^-1`` from active-joint torques to controlled
    accelerations (rad/s^2 per N.m), its value per unit open-loop joint acceleration
    ``G_d I_eff`` (the scenario rule ``A_i = a_d I_eff,i``), the disturbance part of delta over one
    period of the scenario's sinusoids (max |.| per channel) and the worst-phase bound
    ``sum_i |G_d,ji| A_i``; the model part at t = 0 for each eta: the controller's first torque
    (TSMC, fresh controller) applied to truth vs nominal.

    Returns
    -------
    dict
        ``gain`` (m, n) list, ``I_eff`` (n,), ``gain_per_ad`` (m,), ``a_d`` (n, amplitude / I_eff,
        0 at failed joints), ``amplitude_Nm`` (n), ``dist_envelope`` (m,), ``dist_worst_phase`` (m,), ``model_t0``
        {eta: (m,)}, ``channels``.
    """
    from ..cosim.inprocess import build_pair

    truth, nominal = _models(scenario)
    n = scenario.n
    pas = scenario.passive_index
    d = mujoco.MjData(truth)
    d.qpos[:] = 0.0
    d.qpos[3] = 1.0
    d.qpos[7 : 7 + n] = scenario.q0
    mujoco.mj_forward(truth, d)
    Minv = np.zeros((truth.nv, truth.nv))
    eye = np.eye(truth.nv)
    mujoco.mj_solveM(truth, d, Minv, eye)
    rows = [6 + i for i in pas]
    S = Minv[rows, 6 : 6 + n]
    if scenario.task == 2:
        S = np.vstack([S, Minv[3:6, 6 : 6 + n]])  # G = I at q_e = identity
    S[:, pas] = 0.0
    f = np.asarray(scenario._per_joint(scenario.dist_frequency, "f"))
    fmin = f[f > 0].min() if np.any(f > 0) else 1.0
    tt = np.linspace(0.0, 1.0 / fmin, n_phase)
    td = _disturbance(scenario, tt)
    env = np.max(np.abs(td @ S.T), axis=0)
    amp = np.abs(np.asarray(scenario._per_joint(scenario.dist_amplitude, "a")))
    amp[pas] = 0.0
    worst = np.abs(S) @ amp + np.abs(S) @ np.abs(np.asarray(scenario._per_joint(scenario.dist_bias, "b")))
    model_t0: dict[float | str, list[float] | float] = {}
    for eta in etas:
        # the paper's law (Jia et al. 2021): the flight features and the observer off
        params = {"eta": float(eta), "observer_gain": 0.0, **PAPER_LAW}
        sc = scenario.replace(controller="TSMC", params=params, duration=scenario.comm_step)
        plant, ctrl = build_pair(sc)
        y0 = plant.outputs()
        tau = ctrl.step(0.0, y0["q"], y0["qd"], y0["base_quat"], y0["base_omega"], y0["base_vel"])
        tr = Trace(
            np.zeros(1),
            {
                "base_pos": y0["base_pos"][None],
                "base_quat": y0["base_quat"][None],
                "q": y0["q"][None],
                "base_vel": y0["base_vel"][None],
                "base_omega": y0["base_omega"][None],
                "qd": y0["qd"][None],
                "tau": np.asarray(tau)[None],
            },
            {},
        )
        dl = lumped_delta(tr, sc.replace(dist_amplitude=0.0, dist_bias=0.0), stride=1, models=(truth, nominal))
        model_t0[float(eta)] = [float(v) for v in np.abs(dl["delta"][0])]
        model_t0[f"tau_peak_{eta:g}"] = float(np.max(np.abs(tau)))
    from .figures import channel_labels

    i_eff = 1.0 / np.diag(Minv)[6 : 6 + n]
    act = np.ones(n, bool)
    act[pas] = False
    gain_ad = S[:, act] @ i_eff[act]
    a_ratio = np.where(act, amp / i_eff, 0.0)
    return {
        "gain": S.tolist(),
        "I_eff": i_eff.tolist(),
        "gain_per_ad": gain_ad.tolist(),
        "a_d": a_ratio.tolist(),
        "amplitude_Nm": amp.tolist(),
        "dist_envelope": env.tolist(),
        "dist_worst_phase": worst.tolist(),
        "model_t0": model_t0,
        "channels": channel_labels(scenario.task, scenario.failed_joints),
    }
