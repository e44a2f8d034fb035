"""Dynamic coupling, torque inverse, task maps and the end-effector map against MuJoCo directly.

Independent computations: MuJoCo's forward dynamics (``mj_forward`` -> ``qacc``), inverse dynamics
(``mj_inverse``) and finite differences of simulated velocities/positions.
"""

import math

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper_law import PAPER

from controller_fmu import ControllerConfig, NominalModel, Partition, SwingFailureController
from controller_fmu import kernel as K
from controller_fmu.attitude import attitude_kinematics
from controller_fmu.coupling import coupling_matrices, eef_acceleration_map, sigma_min, torque_inverse
from controller_fmu.nominal import DEFAULT_MODEL

N = 7


def random_state(rng, scale=1.0):
    q = rng.uniform(-math.pi, math.pi, N)
    qd = rng.normal(0, 0.3 * scale, N)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    w = rng.normal(0, 0.05 * scale, 3)
    v = rng.normal(0, 0.1 * scale, 3)
    return q, qd, quat, w, v


def random_mask(rng, n_p):
    mask = np.zeros(N, bool)
    mask[rng.choice(N, n_p, replace=False)] = True
    return mask


class Truth:
    """MuJoCo on the same nominal MJCF (an independent MjModel/MjData)."""

    def __init__(self, h=1e-3):
        self.m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
        self.m.opt.timestep = h
        self.d = mujoco.MjData(self.m)

    def set(self, q, qd, quat, w, v):
        d = self.d
        d.qpos[:3] = 0.0
        d.qpos[3:7] = quat
        d.qpos[7:] = q
        d.qvel[:3] = v
        d.qvel[3:6] = w
        d.qvel[6:] = qd
        d.qfrc_applied[:] = 0.0
        d.time = 0.0

    def qacc(self, tau_full):
        self.d.qfrc_applied[:6] = 0.0
        self.d.qfrc_applied[6:] = tau_full
        mujoco.mj_forward(self.m, self.d)
        return self.d.qacc.copy()


@pytest.fixture(scope="module")
def nominal():
    return NominalModel()


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("n_p", [1, 2, 3])
def test_torque_inverse_realises_commanded_accelerations(nominal, seed, n_p):
    rng = np.random.default_rng(100 * n_p + seed)
    q, qd, quat, w, v = random_state(rng)
    mask = random_mask(rng, n_p)
    part = Partition.from_mask(mask)
    M, c = nominal.update(q, qd, quat, w, v)
    Jc, gc = coupling_matrices(M, c, part)
    thdd = rng.normal(0, 0.5, part.n_a)
    nud_u = Jc @ thdd + gc
    tau_a = torque_inverse(M, c, part, thdd)
    # forward dynamics with zero base wrench and zero passive torque
    truth = Truth()
    truth.set(q, qd, quat, w, v)
    tau_full = np.zeros(N)
    tau_full[part.active] = tau_a
    qacc = truth.qacc(tau_full)
    scale = 1.0 + np.abs(qacc).max()
    assert np.allclose(qacc[part.a], thdd, rtol=0, atol=1e-8 * scale)
    assert np.allclose(qacc[part.u], nud_u, rtol=0, atol=1e-8 * scale)
    # inverse dynamics of the chosen accelerations: zero base wrench, zero passive torque
    d = truth.d
    d.qacc[part.a] = thdd
    d.qacc[part.u] = nud_u
    mujoco.mj_inverse(truth.m, d)
    f = d.qfrc_inverse
    tscale = 1.0 + np.abs(tau_a).max()
    assert np.abs(f[:6]).max() <= 1e-8 * tscale
    assert np.abs(f[6 + part.passive]).max() <= 1e-8 * tscale
    assert np.allclose(f[part.a], tau_a, atol=1e-8 * tscale)
    # the compiled kernel's coupling solve agrees with the reference forms
    ip = np.zeros(K.I_HDR + 13 + part.n_a + part.n_p, dtype=np.int64)
    ip[: K.I_HDR] = (N, 13, part.n_u, part.n_a, part.n_p, part.n_p, 1, 0)
    ip[K.I_HDR : K.I_HDR + 13] = np.concatenate([part.u, part.a])
    _, _, Jk, gk = K.coupling_solve(nominal._Mc, ip)
    assert np.allclose(Jc, Jk, atol=1e-10) and np.allclose(gc, gk, atol=1e-10)


@pytest.mark.parametrize("seed", range(4))
def test_coupling_equals_inverse_inertia_form_and_block_elimination(nominal, seed):
    """J_c, g_c against two independent derivations (docs/design.md §4):
    W = M^-1 (nu_dd = W (S_a^T tau - c)) and the base-first block elimination."""
    rng = np.random.default_rng(seed)
    q, qd, quat, w, v = random_state(rng)
    mask = random_mask(rng, 2)
    part = Partition.from_mask(mask)
    M, c = nominal.update(q, qd, quat, w, v)
    M, c = M.copy(), c.copy()
    Jc, gc = coupling_matrices(M, c, part)
    # Schur complement Ms_aa and W form: nu_u_dd = W_ua tau - (W c)_u, tau = Ms th_dd + cs
    W = np.linalg.inv(M)
    a, u = part.a, part.u
    Ms = M[np.ix_(a, a)] + M[np.ix_(a, u)] @ Jc
    cs = c[a] + M[np.ix_(a, u)] @ gc
    for _ in range(3):
        thdd = rng.normal(size=part.n_a)
        tau = Ms @ thdd + cs
        assert np.allclose(W[np.ix_(u, a)] @ tau - (W @ c)[u], Jc @ thdd + gc, atol=1e-9)
        assert np.allclose(W[np.ix_(a, a)] @ tau - (W @ c)[a], thdd, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(0.5 * (Ms + Ms.T)) > 0)
    # base-first block elimination
    b6 = np.arange(6)
    pp = 6 + part.passive
    Mbb_inv = np.linalg.inv(M[np.ix_(b6, b6)])
    Mt_pp = M[np.ix_(pp, pp)] - M[np.ix_(pp, b6)] @ Mbb_inv @ M[np.ix_(b6, pp)]
    Mt_pa = M[np.ix_(pp, a)] - M[np.ix_(pp, b6)] @ Mbb_inv @ M[np.ix_(b6, a)]
    ct_p = c[pp] - M[np.ix_(pp, b6)] @ Mbb_inv @ c[b6]
    J_pa = -np.linalg.solve(Mt_pp, Mt_pa)
    h_p = -np.linalg.solve(Mt_pp, ct_p)
    J_ba = -Mbb_inv @ (M[np.ix_(b6, a)] + M[np.ix_(b6, pp)] @ J_pa)
    h_b = -Mbb_inv @ (c[b6] + M[np.ix_(b6, pp)] @ h_p)
    assert np.allclose(Jc[6:], J_pa, atol=1e-9) and np.allclose(gc[6:], h_p, atol=1e-9)
    assert np.allclose(Jc[:6], J_ba, atol=1e-9) and np.allclose(gc[:6], h_b, atol=1e-9)


def test_nominal_M_symmetric_positive_and_base_position_free(nominal):
    rng = np.random.default_rng(3)
    q, qd, quat, w, v = random_state(rng)
    M = nominal.mass_matrix(q, quat)
    assert np.allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0
    # total mass in the translational block (world-frame linear velocity)
    assert np.allclose(M[:3, :3], np.eye(3) * nominal.model.body_mass.sum(), atol=1e-9)
    # bias c agrees with MuJoCo's full mj_forward (which includes the base position)
    truth = Truth()
    truth.set(q, qd, quat, w, v)
    truth.d.qpos[:3] = [3.0, -2.0, 5.0]
    mujoco.mj_forward(truth.m, truth.d)
    assert np.allclose(nominal.bias(q, qd, quat, w, v), truth.d.qfrc_bias, atol=1e-10)


@settings(max_examples=15)
@given(
    seed=st.integers(0, 2**31 - 1), task=st.sampled_from([1, 2]), mode=st.sampled_from(["TSMC", "AFTSMC", "baseline"])
)
def test_controller_torque_realises_y_dd_cmd(seed, task, mode):
    """Whole controller on a nominal truth: M(q) nu_dd + c = [0; tau] gives y_dd = y_dd_cmd."""
    rng = np.random.default_rng(seed)
    q, qd, quat, w, v = random_state(rng, scale=0.3)
    mask = random_mask(rng, 1 if task == 2 else int(rng.integers(1, 3)))
    target = q + rng.normal(0, 0.3, N)
    ctrl = SwingFailureController(
        ControllerConfig(
            **PAPER,
            mode=mode,
            task=task,
            free_swinging=tuple(bool(x) for x in mask),
            target=tuple(target),
            sigma_0=1e-6,
            tau_max=1e12,
            observer_gain=0.0,
        )
    )
    # latch with a different attitude so that the attitude error is not zero
    q_b0 = quat + rng.normal(0, 0.05, 4)
    ctrl.step(0.0, q, qd, q_b0 / np.linalg.norm(q_b0), w, v)
    tau = ctrl.step(0.7, q, qd, quat, w, v)
    assert np.all(tau[mask] == 0.0)
    # exactly realisable only away from a coupling singularity (e.g. joint 1 alone in task 2)
    assume(ctrl.outputs()["sigma_min"] > 1e-3)
    truth = Truth()
    truth.set(q, qd, quat, w, v)
    qacc = truth.qacc(tau)
    passive = np.flatnonzero(mask)
    ydd = list(qacc[6 + passive])
    if task == 2:
        _, _, G, h = attitude_kinematics(ctrl.q_b0, quat, w)
        ydd += list(G @ qacc[3:6] + h)
    ydd = np.array(ydd)
    cmd = ctrl.commanded_acceleration
    assert np.allclose(ydd, cmd, rtol=0, atol=1e-8 * (1 + np.abs(cmd).max()))
    # the task map predicts the same with the controller's chosen active accelerations
    A, b = ctrl.task_map()
    assert np.allclose(A @ qacc[6 + ctrl.partition.active] + b, ydd, atol=1e-8 * (1 + np.abs(ydd).max()))
    assert np.allclose(
        qacc[6 + ctrl.partition.active], ctrl.active_acceleration(), atol=1e-8 * (1 + np.abs(qacc).max())
    )


def _simulate(truth, state, tau_full, h, steps):
    """RK4 with torques held; returns list of (qpos, qvel) at 0, h, ..., steps*h."""
    truth.m.opt.timestep = h
    truth.set(*state)
    truth.d.qfrc_applied[6:] = tau_full
    out = [(truth.d.qpos.copy(), truth.d.qvel.copy())]
    for _ in range(steps):
        mujoco.mj_step(truth.m, truth.d)
        out.append((truth.d.qpos.copy(), truth.d.qvel.copy()))
    return out


def _fd1(x0, x1, x2, h):
    """Second-order one-sided derivative at the first point."""
    return (-3.0 * x0 + 4.0 * x1 - x2) / (2.0 * h)


@pytest.mark.parametrize("task", [1, 2])
@pytest.mark.parametrize("seed", range(3))
def test_task_map_matches_finite_differences(task, seed):
    """A and b from the controller against finite differences of simulated y_dot."""
    rng = np.random.default_rng(50 + seed)
    state = random_state(rng, scale=0.5)
    q, qd, quat, w, v = state
    mask = random_mask(rng, 1 if task == 2 else 2)
    ctrl = SwingFailureController(
        ControllerConfig(**PAPER, mode="TSMC", task=task, free_swinging=tuple(bool(x) for x in mask), target=tuple(q))
    )
    qb0 = quat + rng.normal(0, 0.1, 4)
    qb0 /= np.linalg.norm(qb0)
    ctrl.step(0.0, q, qd, qb0, w, v)
    ctrl.step(0.001, q, qd, quat, w, v)
    A, b = ctrl.task_map()
    part = ctrl.partition
    nom = ctrl.nominal
    M, c = (x.copy() for x in nom.update(q, qd, quat, w, v))
    truth = Truth()
    h = 1e-5

    def y_and_ydot(qpos, qvel):
        y = list(qpos[7 + part.passive])
        yd = list(qvel[6 + part.passive])
        if task == 2:
            ya, yda, _, _ = attitude_kinematics(qb0, qpos[3:7], qvel[3:6])
            y += list(ya)
            yd += list(yda)
        return np.array(y), np.array(yd)

    def measured_ydd(thdd):
        tau = np.zeros(N)
        tau[part.active] = torque_inverse(M, c, part, thdd)
        traj = _simulate(truth, state, tau, h, 2)
        ys = [y_and_ydot(*s) for s in traj]
        ydot_fd = _fd1(ys[0][0], ys[1][0], ys[2][0], h)
        assert np.allclose(ydot_fd, ys[0][1], atol=1e-6)  # y_dot = G omega (exact kinematics)
        return _fd1(ys[0][1], ys[1][1], ys[2][1], h)

    b_fd = measured_ydd(np.zeros(part.n_a))
    assert np.allclose(b, b_fd, atol=2e-6 * (1 + np.abs(b).max()))
    for j in range(part.n_a):
        e = np.zeros(part.n_a)
        e[j] = 1.0
        col = measured_ydd(e) - b_fd
        assert np.allclose(A[:, j], col, atol=2e-5 * (1 + np.abs(A).max()))


@pytest.mark.parametrize("seed", range(3))
def test_eef_acceleration_map_matches_finite_differences(nominal, seed):
    rng = np.random.default_rng(70 + seed)
    state = random_state(rng, scale=0.5)
    mask = random_mask(rng, 2)
    part = Partition.from_mask(mask)
    M, c = (x.copy() for x in nominal.update(*state))
    J_star, h_e = eef_acceleration_map(nominal, part)
    truth = Truth()
    sid = mujoco.mj_name2id(truth.m, mujoco.mjtObj.mjOBJ_SITE, "eef")
    h = 1e-5
    jacp = np.zeros((3, 13))
    jacr = np.zeros((3, 13))

    def site_vel(qpos, qvel):
        truth.d.qpos[:] = qpos
        truth.d.qvel[:] = qvel
        mujoco.mj_kinematics(truth.m, truth.d)
        mujoco.mj_comPos(truth.m, truth.d)
        mujoco.mj_jacSite(truth.m, truth.d, jacp, jacr, sid)
        return np.concatenate([jacp @ qvel, jacr @ qvel]), truth.d.site_xpos[sid].copy()

    for trial in range(3):
        thdd = np.zeros(part.n_a) if trial == 0 else rng.normal(0, 0.5, part.n_a)
        tau = np.zeros(N)
        tau[part.active] = torque_inverse(M, c, part, thdd)
        traj = _simulate(truth, state, tau, h, 2)
        vel = [site_vel(*s) for s in traj]
        acc_fd = _fd1(vel[0][0], vel[1][0], vel[2][0], h)
        pos_rate = _fd1(vel[0][1], vel[1][1], vel[2][1], h)
        assert np.allclose(pos_rate, vel[0][0][:3], atol=1e-6)  # the Jacobian is the site's velocity map
        pred = J_star @ thdd + h_e
        assert np.allclose(pred, acc_fd, atol=2e-5 * (1 + np.abs(pred).max()))


def test_sigma_min_of_default_study_configurations():
    """Dynamic coupling degree at q0 (docs/design.md §3.4: 0.292 and 0.169)."""
    q0 = np.radians([0, 30, 30, -60, 30, 30, 0])
    zero = np.zeros(3)
    c1 = SwingFailureController(ControllerConfig(**PAPER, mode="TSMC", free_swinging=(0, 0, 0, 1, 0, 1, 0)))
    c1.step(0.0, q0, np.zeros(7), [1, 0, 0, 0], zero, zero)
    c2 = SwingFailureController(ControllerConfig(**PAPER, mode="TSMC", task=2, free_swinging=(0, 0, 0, 0, 1, 0, 0)))
    c2.step(0.0, q0, np.zeros(7), [1, 0, 0, 0], zero, zero)
    s1, s2 = c1.outputs()["sigma_min"], c2.outputs()["sigma_min"]
    assert s1 == pytest.approx(sigma_min(c1.task_map()[0]), rel=1e-9)
    assert s2 == pytest.approx(sigma_min(c2.task_map()[0]), rel=1e-9)
    assert 0.25 < s1 < 0.33 and 0.14 < s2 < 0.20


def test_near_singular_coupling_is_damped_and_finite():
    """Joint 1 alone failed in task 2 gives sigma_min(A) = 0 (§8): damped, finite, reported."""
    q0 = np.radians([0, 30, 30, -60, 30, 30, 0])
    zero = np.zeros(3)
    ctrl = SwingFailureController(
        ControllerConfig(
            **PAPER,
            mode="AFTSMC",
            task=2,
            free_swinging=(1, 0, 0, 0, 0, 0, 0),
            target=tuple(q0 + 0.3),
            observer_gain=0.0,
        )
    )
    for k in range(5):
        tau = ctrl.step(k * 1e-3, q0, np.zeros(7), [1, 0, 0, 0], zero, zero)
        assert np.all(np.isfinite(tau))
    out = ctrl.outputs()
    assert out["sigma_min"] < 1e-6
    assert out["damping"] == pytest.approx(ctrl.config.lambda_max, rel=1e-6)
    assert np.abs(tau).max() < 1e4
    # sweeping the base attitude error through an approach to the singularity: torques stay bounded
    ctrl2 = SwingFailureController(
        ControllerConfig(
            **PAPER, mode="TSMC", task=2, free_swinging=(0, 0, 0, 1, 0, 0, 0), target=tuple(q0), observer_gain=0.0
        )
    )
    peaks = []
    for qe in np.radians(np.linspace(-60, -1, 12)):
        q = q0.copy()
        q[3] = qe  # elbow straightening reduces the coupling degree (§8: joint 4 falls to ~0.004)
        ctrl2.reset()
        ctrl2.step(0.0, q, np.zeros(7), [1, 0, 0, 0], zero, zero)
        tau = ctrl2.step(0.001, q, np.full(7, 0.01), [1, 0, 0, 0], [0.01, 0, 0], zero)
        assert np.all(np.isfinite(tau))
        peaks.append(np.abs(tau).max())
    assert max(peaks) < 1e4
