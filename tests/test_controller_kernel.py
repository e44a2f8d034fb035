"""The compiled control-law kernel against independent numpy computations.

Each step of :class:`SwingFailureController` is recomputed here from the numpy reference
functions (``coupling_matrices``, ``torque_inverse``, ``attitude_kinematics``, ``sliding``,
``fuzzy.basis``, the momentum observer's literal sum form ``observer.MomentumObserver``) and
numpy's LAPACK-backed linear algebra, on a closed loop with a MuJoCo truth
model so that the states are realistic (moving arm, growing errors, adapting fuzzy parameters).
"""

import math

import mujoco
import numpy as np
import pytest
from paper_law import PAPER

from controller_fmu import ControllerConfig, ControllerError, SwingFailureController
from controller_fmu import kernel as K
from controller_fmu.attitude import attitude_kinematics
from controller_fmu.coupling import coupling_matrices, torque_inverse
from controller_fmu.fuzzy import basis
from controller_fmu.nominal import DEFAULT_MODEL, NominalModel, Partition
from controller_fmu.observer import MomentumObserver
from controller_fmu.sliding import equivalent_term, manifold, sat

Q0 = np.radians([0.0, 30.0, 30.0, -60.0, 30.0, 30.0, 0.0])


def _spd(rng, k, cond=1e3):
    U, _ = np.linalg.qr(rng.normal(size=(k, k)))
    return U @ np.diag(np.geomspace(1.0, cond, k)) @ U.T


@pytest.mark.parametrize("seed", range(6))
def test_linear_algebra_helpers_match_numpy(seed):
    rng = np.random.default_rng(seed)
    k = 2 + seed % 5
    S = _spd(rng, k)
    B = rng.normal(size=(k, 3))
    L, X = S.copy(), B.copy()
    assert K.chol_solve(L, X)
    assert np.allclose(X, np.linalg.solve(S, B), rtol=0, atol=1e-10 * np.abs(X).max())
    G = rng.normal(size=(k, k))
    X = B.copy()
    assert K.lu_solve(G.copy(), X)
    assert np.allclose(G @ X, B, atol=1e-9)
    w, V = K.sym_eig(S)
    assert np.allclose(np.sort(w), np.linalg.eigvalsh(S), rtol=1e-12, atol=1e-12 * w.max())
    assert np.allclose(V @ np.diag(w) @ V.T, S, atol=1e-11 * w.max())
    assert np.allclose(V.T @ V, np.eye(k), atol=1e-12)


def test_cholesky_rejects_indefinite_and_lu_rejects_singular():
    assert not K.chol_solve(np.diag([1.0, -1.0]), np.ones((2, 1)))
    assert not K.chol_solve(np.zeros((2, 2)), np.ones((2, 1)))
    assert not K.lu_solve(np.array([[1.0, 2.0], [2.0, 4.0]]), np.ones((2, 1)))


@pytest.mark.parametrize("seed", range(4))
def test_damped_pinv_step_matches_formula(seed):
    rng = np.random.default_rng(10 + seed)
    m, na = 1 + seed % 3, 5
    A = rng.normal(size=(m, na))
    b, cmd, z = rng.normal(size=m), rng.normal(size=m), rng.normal(size=na)
    sig_true = np.linalg.svd(A, compute_uv=False)[-1]
    for sigma_0 in (0.0, 10.0):  # undamped / damped
        lam2 = 0.0 if sig_true >= sigma_0 else 0.09 * (1 - sig_true**2 / sigma_0**2)
        ref = z + A.T @ np.linalg.solve(A @ A.T + lam2 * np.eye(m), cmd - b - A @ z)
        th, sig, lam = K.damped_pinv_step(A, b, cmd, z, sigma_0, 0.09)
        assert sig == pytest.approx(sig_true, rel=1e-10)
        assert lam == pytest.approx(math.sqrt(lam2), rel=1e-10, abs=1e-15)
        assert np.allclose(th, ref, rtol=1e-10, atol=1e-12)


def test_damped_pinv_step_singular_undamped_is_lstsq():
    A = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0]])  # rank 1
    b, cmd, z = np.zeros(2), np.array([1.0, 3.0]), np.array([0.1, 0.0, -0.2])
    th, sig, lam = K.damped_pinv_step(A, b, cmd, z, 0.5, 0.0)
    x = np.linalg.lstsq(A @ A.T, cmd - b - A @ z, rcond=None)[0]
    assert sig == pytest.approx(0.0, abs=1e-7) and lam == 0.0
    assert np.allclose(th, z + A.T @ x, atol=1e-12)


@pytest.mark.parametrize("n_p", [1, 2, 3])
def test_coupling_solve_matches_reference(n_p):
    rng = np.random.default_rng(n_p)
    nom = NominalModel()
    mask = np.zeros(7, dtype=bool)
    mask[rng.choice(7, n_p, replace=False)] = True
    part = Partition.from_mask(mask)
    M, c = nom.update(
        rng.normal(0, 1, 7), rng.normal(0, 0.3, 7), [1.0, 0, 0, 0], rng.normal(0, 0.05, 3), rng.normal(0, 0.05, 3)
    )
    ip = np.zeros(K.I_HDR + 13 + part.n_a + n_p, dtype=np.int64)
    ip[: K.I_HDR] = (7, 13, part.n_u, part.n_a, n_p, n_p, 1, 0)
    ip[K.I_HDR : K.I_HDR + 13] = np.concatenate([part.u, part.a])
    P, cp, Jc, gc = K.coupling_solve(nom._Mc, ip)
    Jr, gr = coupling_matrices(M, c, part)
    perm = np.concatenate([part.u, part.a])
    assert np.array_equal(P, M[np.ix_(perm, perm)]) and np.array_equal(cp, c[perm])
    assert np.allclose(Jc, Jr, rtol=1e-10, atol=1e-12) and np.allclose(gc, gr, rtol=1e-10, atol=1e-12)


class _Truth:
    """A small MuJoCo truth loop (links +20 %, a 0.2 Hz disturbance on joints 1-3)."""

    def __init__(self, passive):
        self.m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
        self.m.body_mass[2:] *= 1.2
        self.m.body_inertia[2:] *= 1.2
        self.d = mujoco.MjData(self.m)
        self.d.qpos[3] = 1.0
        self.d.qpos[7:] = Q0
        self.passive = list(passive)
        self.bias = np.zeros(7)

    def meas(self):
        d = self.d
        return (d.qpos[7:].copy(), d.qvel[6:].copy(), d.qpos[3:7].copy(), d.qvel[3:6].copy(), d.qvel[0:3].copy())

    def step(self, tau, t):
        tau = tau + np.r_[20.0, 20.0, 20.0, 0, 0, 0, 0] * math.sin(2 * math.pi * 0.2 * t) + self.bias
        tau[self.passive] = 0.0
        self.d.qfrc_applied[6:] = tau
        mujoco.mj_step(self.m, self.d)


def _reference_step(ctrl, ref_nom, meas, t, mem, obs=None):
    """tau, s, d_hat, the adapted theta and the observer residual r (nv,) of one step, from numpy
    reference functions (``obs``: a reference :class:`MomentumObserver`, or None when off)."""
    cfg, part = ctrl.config, ctrl.partition
    q, qd, quat, w, v = meas
    quat = quat / np.linalg.norm(quat)
    M, c = ref_nom.update(q, qd, quat, w, v)
    Jc, gc = coupling_matrices(M, c, part)
    n_p = part.n_p
    A = Jc[6 : 6 + n_p]
    b = gc[6 : 6 + n_p]
    y, yd = q[part.passive], qd[part.passive]
    yr, ydr, yddr = ctrl.reference(t)
    if ctrl.task == 2:
        ya, yda, G, h = attitude_kinematics(mem["q_b0"], quat, w)
        A = np.vstack([A, G @ Jc[3:6]])
        b = np.concatenate([b, G @ gc[3:6] + h])
        y, yd = np.concatenate([y, ya]), np.concatenate([yd, yda])
        yr, ydr, yddr = (np.concatenate([x, np.zeros(3)]) for x in (yr, ydr, yddr))
    e, ed = y - yr, yd - ydr
    s = manifold(e, ed, ctrl.alpha, cfg.P, cfg.Q)
    a = ctrl._float_params[K.F_SDA]
    sd = np.zeros_like(s) if mem["s"] is None else mem["sd"] + a * ((s - mem["s"]) / cfg.control_step - mem["sd"])
    if ctrl.mode == "baseline":
        cmd = yddr - ctrl.kp * e - ctrl.kd * ed
    else:
        cmd = (
            yddr - equivalent_term(e, ed, ctrl.alpha, cfg.P, cfg.Q, cfg.e_min) - ctrl.eta * sat(s, ctrl.b) - ctrl.k * s
        )
    d_hat = np.zeros_like(s)
    theta = None
    if ctrl.fuzzy is not None:
        fz = ctrl.fuzzy
        xi = basis(s, sd, 1 / fz.inv_s, 1 / fz.inv_sd)
        d_hat = (mem["theta"] * xi).sum(axis=1)
        cmd = cmd - d_hat
        theta = np.clip(
            mem["theta"] + (fz.gamma * fz.dt * s)[:, None] * xi, -fz.theta_max[:, None], fz.theta_max[:, None]
        )
    z = -cfg.K_n * qd[part.active]
    sig = np.linalg.svd(A, compute_uv=False)[-1]
    lam2 = 0.0 if sig >= cfg.sigma_0 else cfg.lambda_max**2 * (1 - sig**2 / cfg.sigma_0**2)
    x = np.linalg.solve(A @ A.T + lam2 * np.eye(len(s)), cmd - b - A @ z)
    thdd = z + A.T @ x
    tau_a = torque_inverse(M, c, part, thdd)
    r = np.zeros(13)
    if obs is not None:
        r = obs.update(M, c, np.concatenate([v, w, qd]))
        tau_a = tau_a - r[part.a]
    tau_a = np.clip(tau_a, -ctrl._float_params[K.N_F :], ctrl._float_params[K.N_F :])
    tau = np.zeros(7)
    tau[part.active] = tau_a
    if obs is not None:
        obs.applied(np.concatenate([np.zeros(6), tau]))
    mem["s"], mem["sd"] = s, sd
    return tau, s, d_hat, theta, r


@pytest.mark.parametrize(
    "mode,task,ko",
    [
        ("AFTSMC", 1, 0.0),
        ("TSMC", 1, 0.0),
        ("AFTSMC", 2, 0.0),
        ("TSMC", 2, 0.0),
        ("baseline", 1, 0.0),
        ("AFTSMC", 1, 60.0),
        ("TSMC", 1, 200.0),
        ("AFTSMC", 2, 60.0),
        ("TSMC", 2, 20.0),
        ("baseline", 1, 60.0),
    ],
)
def test_kernel_step_equals_numpy_reference_on_a_closed_loop(mode, task, ko):
    passive = (3, 5) if task == 1 else (4,)
    fs = tuple(i in passive for i in range(7))
    eta = 0.1 if task == 1 else 0.05
    ctrl = SwingFailureController(
        ControllerConfig(
            **PAPER,
            mode=mode,
            task=task,
            free_swinging=fs,
            eta=eta,
            tau_max=400.0,
            target=tuple(Q0 + np.where(fs, 0.3, 0.0)),
            observer_gain=ko,
        )
    )
    truth, ref_nom = _Truth(passive), NominalModel()
    truth.bias[:] = 30.0 if ko else 0.0  # a bias the observer must pick up
    obs = MomentumObserver(13, ko, 1e-3) if ko else None
    mem = {"s": None, "sd": None, "theta": None, "q_b0": None}
    worst = worst_r = 0.0
    for k in range(1500):
        t = k * 1e-3
        meas = truth.meas()
        theta_prev = None if ctrl.fuzzy is None else ctrl.fuzzy.theta.copy()
        tau = ctrl.step(t, *meas)
        if k == 0:
            mem["q_b0"] = ctrl.q_b0
        mem["theta"] = theta_prev
        tau_r, s_r, dh_r, theta_r, r_r = _reference_step(ctrl, ref_nom, meas, t, mem, obs)
        out = ctrl.outputs()
        scale = 1.0 + np.abs(tau_r).max()
        worst = max(worst, np.abs(tau - tau_r).max() / scale)
        r = np.concatenate([out["base_wrench_hat"], out["tau_dist_hat"]])
        worst_r = max(worst_r, np.abs(r - r_r).max() / (1.0 + np.abs(r_r).max()))
        assert np.allclose(out["s"], s_r, rtol=1e-9, atol=1e-12)
        assert np.allclose(out["d_hat"], dh_r, rtol=1e-9, atol=1e-12)
        if theta_r is not None:
            assert np.allclose(ctrl.fuzzy.theta, theta_r, rtol=1e-9, atol=1e-12)
        truth.step(tau, t)
    assert worst < 1e-8 and worst_r < 1e-8
    # the loop did real work: the arm moved and (AFTSMC) the estimate adapted
    assert np.abs(truth.d.qpos[7:] - Q0).max() > 0.01
    if ctrl.fuzzy is not None:
        assert np.abs(ctrl.fuzzy.theta).max() > 1e-4
    if ko:  # the observer saw the disturbance (model error included): r of the order of 30 N.m
        assert np.abs(r_r[6:][~np.array(fs)]).max() > 10.0
    else:
        assert np.all(r == 0.0)


@pytest.mark.parametrize(
    "mode,task,ko", [("AFTSMC", 1, 0.0), ("TSMC", 2, 0.0), ("baseline", 1, 0.0), ("AFTSMC", 1, 60.0), ("TSMC", 2, 60.0)]
)
def test_step_into_equals_step_and_outputs_bit_for_bit(mode, task, ko):
    """The one-call path (FMU, in-process loop) against step + outputs_into, on a closed loop,
    with the measurements in a shuffled block and padded output slots (and, with the observer
    on, its n + 6 outputs appended)."""
    passive = (3, 5) if task == 1 else (4,)
    fs = tuple(i in passive for i in range(7))
    cfg = ControllerConfig(**PAPER, mode=mode, task=task, free_swinging=fs, tau_max=400.0, observer_gain=ko)
    a, b = SwingFailureController(cfg), SwingFailureController(cfg)
    truth = _Truth(passive)
    rng = np.random.default_rng(4)
    perm = rng.permutation(24 + 6)  # the 24 measurements among 6 other values
    gather = b.gather_map(perm[:24])
    obs = ko > 0
    omap = b.output_map(4, observer=obs)
    width = 7 + 5 * 4 + 3 + (13 if obs else 0)
    for k in range(400):
        meas = truth.meas()
        block = rng.normal(size=30)
        block[perm[:24]] = np.concatenate(meas)
        tau = a.step(k * 1e-3, *meas)
        ref = np.empty(width)
        a.outputs_into(ref, 4, observer=obs)
        assert ref.tolist() == a.outputs_list(4, observer=obs)
        out = np.full(width, np.nan)
        assert b.step_into(k * 1e-3, block, gather, out, omap)
        assert np.array_equal(out, ref) and np.array_equal(out[:7], tau)
        assert out[7 + a.m : 7 + 4].tolist() == [0.0] * (4 - a.m)  # padded slots
        truth.step(tau, k * 1e-3)
    if obs:
        o = a.outputs()
        assert np.array_equal(out[-13:], np.concatenate([o["tau_dist_hat"], o["base_wrench_hat"]]))
        assert np.abs(o["tau_dist_hat"][:3]).max() > 1.0  # the 20 N.m wave is seen
    bad = block.copy()
    bad[perm[3]] = np.nan
    with pytest.raises(ControllerError, match="measurement q has a non-finite value"):
        b.step_into(1.0, bad, gather, out, omap)
    with pytest.raises(ControllerError, match="gather index"):
        b.gather_map(np.arange(5))
