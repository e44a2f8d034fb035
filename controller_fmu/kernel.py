"""Compiled per-step kernel of :class:`controller_fmu.SwingFailureController` (numba).

One call of :func:`control_law` does steps 2-6 of the control law (docs/design.md §4-§9)
after MuJoCo has computed the nominal ``M(q)`` and ``c(q, nu)``: the coupling solve, the task map,
the references, the per-channel sliding law, the fuzzy estimate and its adaptation, the damped
pseudo-inverse and the torque inverse with clipping. :func:`prepare` checks and normalises one
measurement and writes it into the nominal model's ``qpos``/``qvel``.

Why compiled: the law works on 2-13 element vectors and an 11x11 solve; as a chain of numpy calls
it cost ~40 us per step (call overhead, not arithmetic), here it is ~2 us. The arithmetic is the
same as the numpy reference functions (``coupling.coupling_matrices``, ``sliding``,
``fuzzy.basis``/``defuzzify``/``adapt_step``, ``attitude.attitude_kinematics``,
``observer.MomentumObserver``); tests compare them.

Data layout (all arrays owned by the controller; built once in its constructor; the field names of
:data:`ControllerArrays`, with the short names the kernels' arithmetic uses in parentheses):

* ``Mc`` (nv*nv + nv,): ``M`` row-major then ``c`` (``NominalModel._Mc``).
* ``meas`` (4 + n + nv,): the measurement in MuJoCo order ``[quat, q | v_b, omega_b, qd]``.
* ``int_params`` (``ip``, int64): header (``I_*``: sizes, task, mode) then the DOF permutation
  ``[u, a]`` (nv), the active joint indices (n_a) and the passive joint indices (n_p).
* ``float_params`` (``fp``): scalar parameters (``F_*``; ``F_KO`` the observer gain K_O, 1/s,
  0 = off; ``F_H`` the control step, s), then tau_max of the active joints (n_a), N.m.
* ``channel_params`` (``ch``, (N_CH, m)): per-channel parameters (``C_*``); rows target/y0 are used
  for j < n_p.
* ``float_params`` also hold the applied estimate's rate limit ``F_RLIM`` (N.m/s, 0 = off), its
  start-up rate limit ``F_RLIM0`` (N.m/s, 0 = ``F_RLIM`` from the first step) and
  filter coefficient ``F_BA`` (``exp(-2 pi f_a h)``, 0 = off), ``F_KOJ`` (1: per-row observer gains
  in ``fp[N_F + n_a : N_F + n_a + nv]``, after tau_max; ``F_KO`` then holds their largest), the
  rate estimate ``F_RATE`` (0 measured, 1 filtered) and its coefficient ``F_BR``
  (``exp(-2 pi f_r h)``), and ``F_MOMB`` (1: the observer on the momentum's base twist,
  :func:`_momentum_twist`).
* ``float_params`` also hold the reference profile (``F_PROF``: ``PROFILE_STEP`` or
  ``PROFILE_RATE_LIMITED``), the joint-rate limit ``F_WLIM`` (rad/s, 0 = off), the path's rate
  margin ``F_VMARG`` and acceleration time ``F_TACC`` (s), and ``F_SIGF`` (sigma_feasible).
* ``state`` (``st``): ``[t0, q_b0 (4), path start t (S_PT0), path rate of p (S_PV, 1/s; 0 = not
  timed yet), path duration (S_PDUR, s), feasibility check pending (S_CHECK), holding (S_HOLD)]``
  then ``s`` memory (m), ``s_dot`` memory (m), ``q_A0`` (n_a), the hold pose (n_a),
  then the momentum observer's memory (``obs_offset``): r, nu, c and tau_app of the last step
  (nv each; tau_app zero at the base and the passive joints), then its M (nv*nv, row-major),
  then the applied estimate's filtered residual r_2 and applied estimate r_a (nv each,
  :func:`shape_offset`), then the filtered joint rates (n, :func:`rate_offset`), the angle
  fusion's fused angles and last rates (2 n, :func:`angle_offset`), the momentum latched at the
  first step (6, :func:`momentum_offset`) and the applied estimate's start-up phases (nv,
  :func:`startup_offset`).

Rate-limited task-1 path (``F_PROF = PROFILE_RATE_LIMITED``): ``y_d = y_0 + p(t - t_p) d`` with
``d = target - y_0`` and the scalar path ``p`` of :func:`cruise_path` (0 to 1, cycloidal
acceleration phases of ``t_a = F_TACC``). It is timed at its first step from the task map A there: the law's own
allocation of the passive rates ``d`` is ``x = A^+ d`` (the damped pseudo-inverse of step 5), so a
cruise rate ``v = margin * limit / ||A^+ d||_inf`` of p keeps every active joint at ``margin`` of the
limit at that pose; the passive joints' cruise rate is ``v_P = margin * limit / rho`` with
``rho = ||A^+ d||_inf / ||d||_inf`` (``= ||A^+ (1, .., 1)||_inf`` when every passive joint moves by
the same angle). The duration is ``1 / v + t_a`` (``2 t_a`` at ``v = 1 / t_a`` if the move is too
short to cruise).

Joint-rate servo (``F_WLIM > 0``): after step 5 each active acceleration is bounded to
``k_w [-w_s - theta_dot_i, w_s - theta_dot_i]`` with ``w_s = limit (1 - F_WRES)`` (the limit less a
reserve for the measured rate's error) and ``k_w = F_WGAIN`` 1/s (or ``1 / h`` when it is 0:
then ``theta_dot_i + h theta_dd_i`` stays within the limit in one step; a smaller k_w approaches the
limit exponentially, so a lagged rate measurement does not carry the joint past it; see
:class:`controller_fmu.SwingFailureController`).

Hold (``st[S_HOLD] = 1``, set at a step with ``st[S_CHECK] = 1`` whose ``sigma_min(A) <
F_SIGF``): the active accelerations are ``-K_n theta_dot_A - (K_n^2 / 4) (theta_A - theta_hold)``
(critically damped about the pose latched then), rate-bounded as above; the fuzzy adaptation is
frozen.
* ``theta``, ``xi`` (m, 49): fuzzy parameters and basis (AFTSMC; other modes pass them unused).
* ``out`` (float): tau (n), s, s_dot, d_hat, e, e_dot (m each), saturated, sigma_min, lambda,
  y_dd_cmd (m), theta_dd_A (n_a), tau_dist_hat (n), base_wrench_hat (6) — see ``out_layout``.

Momentum observer (``controller_fmu.observer`` is its numpy reference and states the discretisation
and its stability bound ``K_O h <= 1``): at each advancing step
``r_k = (1 - K_O h) r_{k-1} + K_O [(M_k + M_{k-1})/2 (nu_k - nu_{k-1}) - h (tau_app,k-1 -
(c_k + c_{k-1})/2)]`` (r_0 = 0);
its active-joint part (the applied estimate: r itself, or r_a of :func:`_applied_update`, filtered
and rate-limited, when ``F_BA > 0`` or ``F_RLIM > 0``) is subtracted from the torque before the
clip; the clipped torque is the next step's tau_app; the reported estimate (``tau_dist_hat``,
``base_wrench_hat``) is r. With ``K_O = 0`` none of it runs (the torque is the law's, bit for bit).
Rate estimate (``F_RATE = 1``, :func:`rate_filter`): the law and the observer see first-order
filtered joint rates (the nominal c(q, nu) too); angle fusion (``F_LQ > 0``): they see the
measured angles fused with the integrated rates (the nominal M(q) too).
* ``A`` (m, n_a), ``b`` (m,): the task map of the step.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from . import attitude as _attitude
from . import kernel_flight as _kernel_flight
from . import layout as _layout
from ._vendor import mjcapi as _mjcapi
from ._vendor.jitcache import drop_stale_cache
from ._vendor.mjcapi import I_COMPOS, I_COMVEL, I_CRB, I_FULLM, I_KINEMATICS, I_RNE, call_full_m, call_md, call_rne
from .attitude import attitude_scalars
from .kernel_flight import _applied_update, _rotate, cruise_path, rate_filter
from .layout import *  # noqa: F403  (the layout's names, re-exported through __all__)
from .layout import (
    C_ALPHA,
    C_ALPHAR,
    C_ETA,
    C_GDT,
    C_INVB,
    C_INVS,
    C_INVSD,
    C_K,
    C_KD,
    C_KP,
    C_TARGET,
    C_TMAX,
    C_Y0,
    F_BA,
    F_EMIN,
    F_H,
    F_INVDT,
    F_KN,
    F_KNP,
    F_KO,
    F_KOJ,
    F_LAM2MAX,
    F_MOMB,
    F_PROF,
    F_R,
    F_RLIM,
    F_SDA,
    F_SIG0,
    F_SIGF,
    F_T,
    F_TACC,
    F_VMARG,
    F_WGAIN,
    F_WLIM,
    F_WRES,
    I_HDR,
    I_M,
    I_MODE,
    I_N,
    I_NA,
    I_NP,
    I_NU,
    I_NV,
    I_TASK,
    MODE_AFTSMC,
    MODE_BASELINE,
    N_CH,
    N_F,
    PROFILE_RATE_LIMITED,
    S_CHECK,
    S_HDR,
    S_HOLD,
    S_PDUR,
    S_PT0,
    S_PV,
    S_QB0,
    S_T0,
    out_layout,
    state_size,
)

# this module's compiled functions call MuJoCo's C functions by index, the attitude and flight kernels,
# and freeze the layout's constants
drop_stale_cache(__file__, [_mjcapi.__file__, _attitude.__file__, _layout.__file__, _kernel_flight.__file__])

__all__ = [
    "control_law",
    "full_step",
    "full_step_into",
    "arrays_step_into",
    "ControllerArrays",
    "latch",
    "coupling_solve",
    "warm_up",
    "damped_pinv_step",
    "prepare",
    "chol_solve",
    "lu_solve",
    "sym_eig",
    "rate_filter",
    "cruise_path",
    *_layout.__all__,  # the array layout's names, re-exported
]

#: The arrays and addresses of one controller that stay fixed from step to step, as the compiled loops
#: hand them to :func:`arrays_step_into`: ``mj_functions`` (``mjcapi.ADDRESSES``), ``model``/``data``
#: (the raw ``mjModel*``/``mjData*`` of the nominal model), its ``qpos``/``qvel``, then the arrays of
#: the module docstring.
ControllerArrays = namedtuple(
    "ControllerArrays",
    "mj_functions model data qpos qvel Mc meas int_params float_params channel_params state theta xi out A b",
)

_N_SETS = 7
_HALF_PI = 0.5 * math.pi
_SIGMA = 1.0 / 6.0
_NEG_INV2S2 = -1.0 / (2.0 * _SIGMA * _SIGMA)


@njit(cache=True)
def chol_solve(A, B):
    """Solve ``A X = B`` in place for symmetric positive definite A (k, k) and B (k, r).

    A is overwritten by its Cholesky factor (lower triangle), B by X. Returns False (A and B
    then partly overwritten) if A is not positive definite (a pivot <= 0), like LAPACK dposv.
    """
    k = A.shape[0]
    r = B.shape[1]
    for j in range(k):
        s = A[j, j]
        for p in range(j):
            s -= A[j, p] * A[j, p]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, k):
            s = A[i, j]
            for p in range(j):
                s -= A[i, p] * A[j, p]
            A[i, j] = s / d
    for c in range(r):
        for i in range(k):  # L y = b
            s = B[i, c]
            for p in range(i):
                s -= A[i, p] * B[p, c]
            B[i, c] = s / A[i, i]
        for i in range(k - 1, -1, -1):  # L^T x = y
            s = B[i, c]
            for p in range(i + 1, k):
                s -= A[p, i] * B[p, c]
            B[i, c] = s / A[i, i]
    return True


@njit(cache=True)
def prepare(buf, qpos, qvel):
    """Check the measurement in ``buf`` (MuJoCo order), normalise its quaternion in place and
    copy it into ``qpos[3:]`` and ``qvel``. Returns 0, or 1 (a non-finite value) or 2 (zero-norm
    quaternion) without touching qpos/qvel."""
    for i in range(buf.size):
        if not math.isfinite(buf[i]):
            return 1
    w, x, y, z = buf[0], buf[1], buf[2], buf[3]
    nrm = math.sqrt(w * w + x * x + y * y + z * z)
    if not nrm > 1e-12:
        return 2
    if nrm != 1.0:
        inv = 1.0 / nrm
        buf[0], buf[1], buf[2], buf[3] = w * inv, x * inv, y * inv, z * inv
    npos = qpos.size - 3
    for i in range(npos):
        qpos[3 + i] = buf[i]
    for i in range(qvel.size):
        qvel[i] = buf[npos + i]
    return 0


@njit(cache=True)
def lu_solve(A, B):
    """Solve ``A X = B`` in place by Gaussian elimination with partial pivoting (A (k, k) and B
    (k, r) overwritten). Returns False if A is singular to working precision."""
    k = A.shape[0]
    r = B.shape[1]
    for j in range(k):
        p = j
        for i in range(j + 1, k):
            if abs(A[i, j]) > abs(A[p, j]):
                p = i
        if A[p, j] == 0.0:
            return False
        if p != j:
            for c in range(k):
                A[j, c], A[p, c] = A[p, c], A[j, c]
            for c in range(r):
                B[j, c], B[p, c] = B[p, c], B[j, c]
        for i in range(j + 1, k):
            f = A[i, j] / A[j, j]
            for c in range(j, k):
                A[i, c] -= f * A[j, c]
            for c in range(r):
                B[i, c] -= f * B[j, c]
    for c in range(r):
        for i in range(k - 1, -1, -1):
            s = B[i, c]
            for p in range(i + 1, k):
                s -= A[i, p] * B[p, c]
            B[i, c] = s / A[i, i]
    return True


@njit(cache=True)
def sym_eig(S):
    """Eigen-decomposition of a small symmetric matrix S (k, k) by cyclic Jacobi rotations.

    Returns ``(w, V)``: eigenvalues (k,, unordered) and orthonormal eigenvectors as columns of
    V (k, k), ``S = V diag(w) V^T`` (to ~1e-15 relative). S is not modified."""
    k = S.shape[0]
    a = S.copy()
    V = np.eye(k)
    for _sweep in range(50):
        off = 0.0
        for p in range(k):
            for q in range(p + 1, k):
                off += a[p, q] * a[p, q]
        tot = 0.0
        for p in range(k):
            tot += a[p, p] * a[p, p]
        if off <= 1e-32 * tot:
            break
        for p in range(k):
            for q in range(p + 1, k):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for i in range(k):  # a = J^T a J
                    aip, aiq = a[i, p], a[i, q]
                    a[i, p] = c * aip - s * aiq
                    a[i, q] = s * aip + c * aiq
                for i in range(k):
                    api, aqi = a[p, i], a[q, i]
                    a[p, i] = c * api - s * aqi
                    a[q, i] = s * api + c * aqi
                for i in range(k):
                    vip, viq = V[i, p], V[i, q]
                    V[i, p] = c * vip - s * viq
                    V[i, q] = s * vip + c * viq
    w = np.empty(k)
    for i in range(k):
        w[i] = a[i, i]
    return w, V


@njit(cache=True)
def latch(t, meas, ip, ch, st, set_target):
    """First step: latch t0, the base attitude, the passive start angles (the task-2 quintic's
    start; also the target when ``set_target``) and the active start angles (K_np)."""
    nv, na, n_p = ip[I_NV], ip[I_NA], ip[I_NP]
    o_act = I_HDR + nv
    o_pas = o_act + na
    st[S_T0] = t
    for i in range(4):
        st[S_QB0 + i] = meas[i]
    for j in range(n_p):
        ch[C_Y0, j] = meas[4 + ip[o_pas + j]]
        if set_target:
            ch[C_TARGET, j] = ch[C_Y0, j]
    o_qa0 = S_HDR + 2 * ip[I_M]
    for c in range(na):
        st[o_qa0 + c] = meas[4 + ip[o_act + c]]


@njit(cache=True)
def _quintic(x):
    x = min(max(x, 0.0), 1.0)
    x2 = x * x
    p = x2 * x * (10.0 + x * (-15.0 + 6.0 * x))
    dp = x2 * (30.0 + x * (-60.0 + 30.0 * x))
    ddp = x * (60.0 + x * (-180.0 + 120.0 * x))
    return p, dp, ddp


@njit(cache=True)
def coupling_solve(Mc, ip):
    """Permuted ``[M | c]`` and the coupling: returns ``(P, cp, J_c, g_c)``.

    ``P`` (nv, nv) is M with rows and columns in the order ``[u, a]``, ``cp`` (nv,) c in that
    order; ``M_uu X = [M_ua | c_u]`` is solved by Cholesky, ``J_c = -X[:, :n_a]`` (n_u, n_a),
    ``g_c = -X[:, n_a]`` (n_u,).
    """
    nv, nu, na = ip[I_NV], ip[I_NU], ip[I_NA]
    nn = nv * nv
    P = np.empty((nv, nv))
    cp = np.empty(nv)
    for r in range(nv):
        pr = ip[I_HDR + r]
        cp[r] = Mc[nn + pr]
        for c in range(nv):
            P[r, c] = Mc[pr * nv + ip[I_HDR + c]]
    L = P[:nu, :nu].copy()
    X = np.empty((nu, na + 1))
    for r in range(nu):
        for c in range(na):
            X[r, c] = P[r, nu + c]
        X[r, na] = cp[r]
    if not chol_solve(L, X):  # cannot happen for an SPD M; a general solve then
        for r in range(nu):
            for c in range(na):
                X[r, c] = P[r, nu + c]
            X[r, na] = cp[r]
        lu_solve(P[:nu, :nu].copy(), X)
    Jc = np.empty((nu, na))
    gc = np.empty(nu)
    for r in range(nu):
        for c in range(na):
            Jc[r, c] = -X[r, c]
        gc[r] = -X[r, na]
    return P, cp, Jc, gc


@njit(cache=True)
def damped_pinv_step(A, b, cmd, z, sigma_0, lam2_max):
    """``theta_dd = z + A^T (A A^T + lambda^2 I)^-1 (cmd - b - A z)`` (n_a,) with the damping
    ``lambda^2 = lam2_max (1 - sigma_min^2 / sigma_0^2)`` while ``sigma_min(A) < sigma_0``, else 0.

    Returns ``(theta_dd, sigma_min, lambda)``. If the undamped ``A A^T`` is exactly singular
    (``lam2_max = 0``) the least-squares minimum-norm solution is used, as numpy's ``lstsq``
    (eigenvalues below ``m eps w_max`` are dropped)."""
    m, na = A.shape
    AAt = np.empty((m, m))
    rr = np.empty((m, 1))
    for i in range(m):
        for k in range(m):
            s = 0.0
            for c in range(na):
                s += A[i, c] * A[k, c]
            AAt[i, k] = s
        az_ = 0.0
        for c in range(na):
            az_ += A[i, c] * z[c]
        rr[i, 0] = (cmd[i] - az_) - b[i]
    ew, EV = sym_eig(AAt)
    lam_min = ew.min()
    if lam_min < 0.0:
        lam_min = 0.0
    sig = math.sqrt(lam_min)
    lam2 = 0.0
    if sig < sigma_0:
        lam2 = lam2_max * (1.0 - lam_min / (sigma_0 * sigma_0))
        for i in range(m):
            AAt[i, i] += lam2
    x = rr.copy()
    if not chol_solve(AAt.copy(), x):
        cut = m * 2.220446049250313e-16 * max(ew.max(), 0.0)
        for i in range(m):
            x[i, 0] = 0.0
        for c in range(m):
            if ew[c] > cut:
                proj = 0.0
                for i in range(m):
                    proj += EV[i, c] * rr[i, 0]
                proj /= ew[c]
                for i in range(m):
                    x[i, 0] += EV[i, c] * proj
    thdd = np.empty(na)
    for c in range(na):
        s = 0.0
        for i in range(m):
            s += A[i, c] * x[i, 0]
        thdd[c] = s + z[c]
    return thdd, sig, math.sqrt(lam2)


@njit(cache=True)
def _momentum_twist(first, advance, Mc, meas, st, o_h, nu, nv):
    """Replace the base part of ``nu`` (nv: the measured twist, MuJoCo order: the base's linear
    velocity in the world frame, its angular velocity in the base frame, the joint rates) by the
    one the system's momentum gives with the measured joint rates: ``M_bb nu_b = p_b - M_bj qd``.

    The base rows of ``M nu`` are the system's linear momentum P (world frame) and its angular
    momentum about the base origin in the base frame; with no external wrench P and the angular
    momentum about a fixed point are conserved. Both are latched at the first step from the
    measured twist (``st[o_h:]``, world frame) and rotated into the base frame with the measured
    attitude; the base origin's motion (``r_b x P``) is neglected, exact when the system starts at
    rest (P = 0). The joint-rate noise then reaches the residual's joint rows through the reduced
    inertia ``M_jj - M_jb M_bb^-1 M_bj`` (the arm's effective inertia, the free-floating dynamics)
    instead of the fixed-base rows ``M_jj``; the base's sensors enter only through the latch's
    first sample (and the nominal c, computed from the measured twist)."""
    q = meas[0:4]
    if first:
        if advance:  # latch the momentum p_b = M_b: nu of the measured twist
            pb = np.empty(6)
            for b in range(6):
                acc = 0.0
                for j in range(nv):
                    acc += Mc[b * nv + j] * nu[j]
                pb[b] = acc
            for i in range(3):
                st[o_h + i] = pb[i]
            st[o_h + 3 : o_h + 6] = _rotate(q, pb[3:6], False)
        return  # the measured twist at the latch
    A = np.empty((6, 6))
    rhs = np.empty((6, 1))
    ang = _rotate(q, st[o_h + 3 : o_h + 6], True)
    for b in range(6):
        acc = st[o_h + b] if b < 3 else ang[b - 3]
        for j in range(6, nv):
            acc -= Mc[b * nv + j] * nu[j]
        rhs[b, 0] = acc
        for c in range(6):
            A[b, c] = Mc[b * nv + c]
    if lu_solve(A, rhs):
        for b in range(6):
            nu[b] = rhs[b, 0]


@njit(cache=True)
def _observer_update(first, advance, fp, na, Mc, nu_m, st, o_r, nv, n):
    """Advance the momentum residual in ``st[o_r:]`` (``[r, nu, c, tau_app]`` nv each, then M
    nv*nv, of the previous step) to the measurement (a no-op unless ``advance``): r_0 = 0 at the
    first step, else ``r = (1 - K_O h) r + K_O ((M + M_prev)/2 (nu - nu_prev) - h (tau_app -
    (c + c_prev)/2))`` row by row (K_O of row i: ``fp[N_F + na + i]`` with ``fp[F_KOJ] = 1``, else
    ``fp[F_KO]``); then nu, c and M of this step are kept for the next one. ``nu_m`` (nv): the
    twist the observer sees (the measured one, or :func:`_momentum_twist`'s)."""
    if not advance:
        return
    h = fp[F_H]
    ko = fp[F_KO]
    per_row = fp[F_KOJ] > 0.0
    o_nu, o_c, o_tau, o_m = o_r + nv, o_r + 2 * nv, o_r + 3 * nv, o_r + 4 * nv
    nn = nv * nv
    if not first:
        keep = 1.0 - ko * h
        hh = 0.5 * h
        for i in range(nv):
            if per_row:
                ko = fp[N_F + na + i]
                keep = 1.0 - ko * h
            s = 0.0
            row = i * nv
            for j in range(nv):
                s += (Mc[row + j] + st[o_m + row + j]) * (nu_m[j] - st[o_nu + j])
            st[o_r + i] = keep * st[o_r + i] + ko * (0.5 * s - h * st[o_tau + i] + hh * (st[o_c + i] + Mc[nn + i]))
    for i in range(nv):
        st[o_nu + i] = nu_m[i]
        st[o_c + i] = Mc[nn + i]
    for i in range(nn):
        st[o_m + i] = Mc[i]


@njit(cache=True)
def control_law(t, first, advance, Mc, meas, ip, fp, ch, st, theta, xi, out, A, b):
    """One control step on the nominal ``M``, ``c`` in ``Mc`` (see the module docstring).

    Parameters
    ----------
    t : float
        Measurement time, s.
    first : bool
        True at the first advancing step (the s_dot estimate is 0 then).
    advance : bool
        True: the s/s_dot memory and the fuzzy parameters advance by one control step.

    Writes ``out``, ``A``, ``b`` (and ``st``, ``theta``, ``xi`` when advancing / AFTSMC).
    """
    n, nv, nu, na = ip[I_N], ip[I_NV], ip[I_NU], ip[I_NA]
    n_p, m, task, mode = ip[I_NP], ip[I_M], ip[I_TASK], ip[I_MODE]
    o_act = I_HDR + nv
    o_pas = o_act + na
    # ---- 2. coupling
    P, cp, Jc, gc = coupling_solve(Mc, ip)
    # ---- 3. controlled variables and task map y_dd = A theta_dd_A + b
    i_qd = 4 + n + 6
    y = np.zeros(m)
    yd = np.zeros(m)
    for j in range(n_p):
        pj = ip[o_pas + j]
        for c in range(na):
            A[j, c] = Jc[6 + j, c]
        b[j] = gc[6 + j]
        y[j] = meas[4 + pj]
        yd[j] = meas[i_qd + pj]
    if task == 2:
        # attitude error quaternion q_e = conj(q_b0) (x) q_b (scalar >= 0), G, G_dot omega
        iw = 4 + n + 3
        ew, ex, ey, ez, gx, gy, gz, h0, h1, h2 = attitude_scalars(st[S_QB0 : S_QB0 + 4], meas[0:4], meas[iw : iw + 3])
        # rows of G = [[ew, -ez, ey], [ez, ew, -ex], [-ey, ex, ew]]: A_att = G J_c[3:6], b_att = G g_c[3:6] + h
        for r in range(3):
            if r == 0:
                g0, g1, g2, hr, yr_, ydr_ = ew, -ez, ey, h0, 2.0 * ex, gx
            elif r == 1:
                g0, g1, g2, hr, yr_, ydr_ = ez, ew, -ex, h1, 2.0 * ey, gy
            else:
                g0, g1, g2, hr, yr_, ydr_ = -ey, ex, ew, h2, 2.0 * ez, gz
            for c in range(na):
                A[n_p + r, c] = g0 * Jc[3, c] + g1 * Jc[4, c] + g2 * Jc[5, c]
            b[n_p + r] = (g0 * gc[3] + g1 * gc[4] + g2 * gc[5]) + hr
            y[n_p + r] = yr_
            yd[n_p + r] = ydr_
    # references
    yr = np.zeros(m)
    ydr = np.zeros(m)
    yddr = np.zeros(m)
    if task == 1 and fp[F_PROF] == PROFILE_RATE_LIMITED:
        if not st[S_PV] > 0.0:  # time the path at its first step from the law's allocation A^+ d
            dvec = np.empty(m)
            for j in range(n_p):
                dvec[j] = ch[C_TARGET, j] - ch[C_Y0, j]
            x, _sg, _lm = damped_pinv_step(A, np.zeros(m), dvec, np.zeros(na), fp[F_SIG0], fp[F_LAM2MAX])
            xmax = 0.0
            for c in range(na):
                xmax = max(xmax, abs(x[c]))
            ta = fp[F_TACC]
            v = fp[F_VMARG] * fp[F_WLIM] / xmax if xmax > 0.0 else 1.0 / ta
            if v * ta > 1.0:
                v = 1.0 / ta
            st[S_PT0] = t
            st[S_PV] = v
            st[S_PDUR] = 1.0 / v + ta
        p, dp, ddp = cruise_path(t - st[S_PT0], st[S_PV], st[S_PDUR], fp[F_TACC])
        for j in range(n_p):
            dy = ch[C_TARGET, j] - ch[C_Y0, j]
            yr[j] = ch[C_Y0, j] + p * dy
            ydr[j] = dp * dy
            yddr[j] = ddp * dy
    elif task == 1:
        for j in range(n_p):
            yr[j] = ch[C_TARGET, j]
    else:
        T = fp[F_T]
        p, dp, ddp = _quintic((t - st[S_T0]) / T)
        vT, aT = dp / T, ddp / (T * T)
        for j in range(n_p):
            dy = ch[C_TARGET, j] - ch[C_Y0, j]
            yr[j] = ch[C_Y0, j] + p * dy
            ydr[j] = vT * dy
            yddr[j] = aT * dy
    # ---- 4. per-channel sliding law
    r_pq = fp[F_R]
    rm1 = r_pq - 1.0
    e_min = fp[F_EMIN]
    sd_a, inv_dt = fp[F_SDA], fp[F_INVDT]
    o_s, o_sd, o_dh, o_e, o_ed = n, n + m, n + 2 * m, n + 3 * m, n + 4 * m
    o_cmd = n + 5 * m + 3
    o_th = o_cmd + m
    s_mem, sd_mem = S_HDR, S_HDR + m
    cmd = np.empty(m)
    for j in range(m):
        ej = y[j] - yr[j]
        edj = yd[j] - ydr[j]
        aej = abs(ej)
        sj = edj + ch[C_ALPHA, j] * math.copysign(aej**r_pq, ej)
        if first:
            sdj = 0.0
        else:
            sdj = st[sd_mem + j] + sd_a * ((sj - st[s_mem + j]) * inv_dt - st[sd_mem + j])
        out[o_e + j] = ej
        out[o_ed + j] = edj
        out[o_s + j] = sj
        out[o_sd + j] = sdj
        if mode == MODE_BASELINE:
            cmd[j] = yddr[j] - ch[C_KP, j] * ej - ch[C_KD, j] * edj
        else:
            eq = ch[C_ALPHAR, j] * (aej if aej > e_min else e_min) ** rm1 * edj
            x = sj * ch[C_INVB, j]
            x = 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
            cmd[j] = yddr[j] - eq - ch[C_ETA, j] * math.sin(_HALF_PI * x) - ch[C_K, j] * sj
    if mode == MODE_AFTSMC:
        # fuzzy basis: normalised Gaussian grades of s and s_dot, product inference
        mu1 = np.empty(_N_SETS)
        mu2 = np.empty(_N_SETS)
        for j in range(m):
            x1 = out[o_s + j] * ch[C_INVS, j]
            x1 = 1.0 if x1 > 1.0 else (-1.0 if x1 < -1.0 else x1)
            x2 = out[o_sd + j] * ch[C_INVSD, j]
            x2 = 1.0 if x2 > 1.0 else (-1.0 if x2 < -1.0 else x2)
            t1 = 0.0
            t2 = 0.0
            for i in range(_N_SETS):
                c = -1.0 + i / 3.0
                d1 = x1 - c
                d2 = x2 - c
                mu1[i] = math.exp(d1 * d1 * _NEG_INV2S2)
                mu2[i] = math.exp(d2 * d2 * _NEG_INV2S2)
                t1 += mu1[i]
                t2 += mu2[i]
            dh = 0.0
            for i in range(_N_SETS):
                a1 = mu1[i] / t1
                for k in range(_N_SETS):
                    v = a1 * (mu2[k] / t2)
                    xi[j, _N_SETS * i + k] = v
                    dh += theta[j, _N_SETS * i + k] * v
            out[o_dh + j] = dh
            cmd[j] -= dh
    else:
        for j in range(m):
            out[o_dh + j] = 0.0
    for j in range(m):
        out[o_cmd + j] = cmd[j]
    if advance:
        for j in range(m):
            st[s_mem + j] = out[o_s + j]
            st[sd_mem + j] = out[o_sd + j]
    # ---- 5. damped pseudo-inverse with null-space damping
    #      theta_dd = z + A^T (A A^T + lambda^2 I)^-1 (y_dd_cmd - b - A z),  z = -K_n theta_dot_A
    z = np.empty(na)
    nk = -fp[F_KN]
    knp = fp[F_KNP]
    o_qa0 = S_HDR + 2 * m
    for c in range(na):
        ja = ip[o_act + c]
        z[c] = meas[i_qd + ja] * nk
        if knp > 0.0:
            z[c] -= (meas[4 + ja] - st[o_qa0 + c]) * knp
    thdd, sig, lam = damped_pinv_step(A, b, cmd, z, fp[F_SIG0], fp[F_LAM2MAX])
    o_qh = o_qa0 + na
    if st[S_CHECK] > 0.0 and advance:  # the first step of a new passive set: is it feasible?
        st[S_CHECK] = 0.0
        if sig < fp[F_SIGF]:
            st[S_HOLD] = 1.0
            for c in range(na):
                st[o_qh + c] = meas[4 + ip[o_act + c]]
    holding = st[S_HOLD] > 0.0
    if holding:  # bring the active joints to rest and hold them there (critically damped, K_n)
        kh = 0.25 * fp[F_KN] * fp[F_KN]
        for c in range(na):
            ja = ip[o_act + c]
            thdd[c] = meas[i_qd + ja] * nk - (meas[4 + ja] - st[o_qh + c]) * kh
    wlim = fp[F_WLIM]
    if wlim > 0.0:  # joint-rate servo: theta_dd within k_w [-limit - theta_dot, limit - theta_dot]
        kw = fp[F_WGAIN] if fp[F_WGAIN] > 0.0 else 1.0 / fp[F_H]
        ws = wlim * (1.0 - fp[F_WRES])  # the servo's target: the limit less its reserve
        for c in range(na):
            qdc = meas[i_qd + ip[o_act + c]]
            hi = (ws - qdc) * kw
            lo = (-ws - qdc) * kw
            if thdd[c] > hi:
                thdd[c] = hi
            elif thdd[c] < lo:
                thdd[c] = lo
    out[n + 5 * m + 1] = sig
    out[n + 5 * m + 2] = lam
    for c in range(na):
        out[o_th + c] = thdd[c]
    # ---- 6. nu_dot_u = J_c theta_dd + g_c ; tau_A = [M_au M_aa][nu_dot_u; theta_dd] + c_a
    w = np.empty(nv)
    for r in range(nu):
        s = 0.0
        for c in range(na):
            s += Jc[r, c] * thdd[c]
        w[r] = s + gc[r]
    for c in range(na):
        w[nu + c] = thdd[c]
    # momentum observer: r_k from the previous step's memory, then subtracted at the active joints
    ko = fp[F_KO]
    o_r = S_HDR + 2 * m + 2 * na
    o_app = o_r  # the applied estimate: r itself, or r_a when it is shaped
    if ko > 0.0:
        nu_m = meas[4 + n : 4 + n + nv]  # a view: the observer only reads it
        if fp[F_MOMB] > 0.0:  # the base twist from the momentum, not from the base's sensors
            nu_m = nu_m.copy()
            _momentum_twist(first, advance, Mc, meas, st, o_r + 6 * nv + nv * nv + 3 * n, nu_m, nv)
        _observer_update(first, advance, fp, na, Mc, nu_m, st, o_r, nv, n)
        if fp[F_BA] > 0.0 or fp[F_RLIM] > 0.0:
            o_app = o_r + 4 * nv + nv * nv
            _applied_update(advance, fp, st, o_r, o_app, o_r + 6 * nv + nv * nv + 3 * n + 6, nv)
            o_app += nv
    nsat = 0
    for i in range(na):
        s = 0.0
        for c in range(nv):
            s += P[nu + i, c] * w[c]
        v = s + cp[nu + i]
        ja = ip[o_act + i]
        if ko > 0.0:
            v -= st[o_app + 6 + ja]
        lim = fp[N_F + i]
        if v > lim:
            v = lim
            nsat += 1
        elif v < -lim:
            v = -lim
            nsat += 1
        out[ja] = v
        if ko > 0.0 and advance:
            st[o_r + 3 * nv + 6 + ja] = v  # tau_app of the coming step
    out[n + 5 * m] = nsat
    if ko > 0.0:
        o_dist = o_th + na
        for i in range(n):
            out[o_dist + i] = st[o_r + 6 + i]
        for i in range(6):
            out[o_dist + n + i] = st[o_r + i]
    # adaptation (forward Euler over the coming control step) with projection |theta| <= theta_max
    if advance and mode == MODE_AFTSMC and not holding:
        for j in range(m):
            g = ch[C_GDT, j] * out[o_s + j]
            tmax = ch[C_TMAX, j]
            for l in range(_N_SETS * _N_SETS):
                v = theta[j, l] + g * xi[j, l]
                theta[j, l] = tmax if v > tmax else (-tmax if v < -tmax else v)


def warm_up() -> None:
    """Compile (or load from numba's cache) the two entry points on a tiny synthetic system.

    The FMU build calls this in the staged package so that the FMU ships numba's cache
    (``__pycache__/kernel.*.nbi``/``.nbc``, keyed by the source's content hash and the CPU):
    instantiating the FMU on a machine like the build machine then loads instead of compiling.
    """
    n, nv, na, n_p, m = 2, 8, 1, 1, 1
    Mc = np.zeros(nv * nv + nv)
    Mc[: nv * nv] = np.eye(nv).ravel()
    meas = np.zeros(4 + n + nv)
    meas[0] = 1.0
    qpos, qvel = np.zeros(7 + n), np.zeros(nv)
    int_params = np.array([n, nv, 6 + n_p, na, n_p, m, 1, MODE_AFTSMC, 0, 1, 2, 3, 4, 5, 7, 6, 0, 1], dtype=np.int64)
    float_params = np.ones(N_F + na + nv)
    channel_params = np.ones((N_CH, m))
    state = np.zeros(state_size(nv, m, na))
    theta, xi = np.zeros((m, 49)), np.zeros((m, 49))
    out = np.zeros(out_layout(n, m, na)["size"])
    prepare(meas, qpos, qvel)
    latch(0.0, meas, int_params, channel_params, state, True)
    control_law(
        0.0,
        True,
        True,
        Mc,
        meas,
        int_params,
        float_params,
        channel_params,
        state,
        theta,
        xi,
        out,
        np.zeros((m, na)),
        np.zeros(m),
    )
    from ._vendor.mjcapi import ADDRESSES

    if ADDRESSES is not None:  # compile only: a NaN measurement returns before any call
        meas[0] = np.nan
        full_step(
            ADDRESSES,
            0,
            0,
            0.0,
            True,
            True,
            True,
            True,
            qpos,
            qvel,
            Mc,
            meas,
            int_params,
            float_params,
            channel_params,
            state,
            theta,
            xi,
            out,
            np.zeros((m, na)),
            np.zeros(m),
        )
        full_step_into(
            ADDRESSES,
            0,
            0,
            0.0,
            True,
            True,
            True,
            meas,
            np.zeros(meas.size, np.int64),
            qpos,
            qvel,
            Mc,
            meas,
            int_params,
            float_params,
            channel_params,
            state,
            theta,
            xi,
            out,
            np.zeros((m, na)),
            np.zeros(m),
            np.zeros(3),
            np.zeros(3, np.int64),
        )


@njit(cache=True)
def full_step(
    fa, m, d, t, first, advance, do_latch, set_target, qpos, qvel, Mc, meas, ip, fp, ch, st, theta, xi, out, A, b
):
    """One whole control step in one call: :func:`prepare`, :func:`latch` (if ``do_latch``),
    MuJoCo's nominal ``M(q)``, ``c(q, nu)`` through its C functions (``fa``: the addresses of
    ``mjcapi.ADDRESSES``; ``m``, ``d`` the raw ``mjModel*``/``mjData*`` of the nominal model whose
    ``qpos``/``qvel`` arrays are given) into ``Mc``, then :func:`control_law`.

    Returns the code of :func:`prepare` (0: the step was taken; else nothing changed)."""
    code = prepare(meas, qpos, qvel)
    if code != 0:
        return code
    rate_filter(first, advance, meas, qpos, qvel, ip, fp, st)
    if do_latch:
        latch(t, meas, ip, ch, st, set_target)
    call_md(fa[I_KINEMATICS], m, d)
    call_md(fa[I_COMPOS], m, d)
    call_md(fa[I_CRB], m, d)
    call_md(fa[I_COMVEL], m, d)
    nv = ip[I_NV]
    addr = Mc.ctypes.data
    call_rne(fa[I_RNE], m, d, 0, addr + nv * nv * 8)
    call_full_m(fa[I_FULLM], m, d, addr)
    control_law(t, first, advance, Mc, meas, ip, fp, ch, st, theta, xi, out, A, b)
    return 0


@njit(cache=True)
def full_step_into(
    fa,
    m,
    d,
    t,
    first,
    do_latch,
    set_target,
    block,
    gather,
    qpos,
    qvel,
    Mc,
    meas,
    ip,
    fp,
    ch,
    st,
    theta,
    xi,
    out,
    A,
    b,
    dst,
    omap,
):
    """:func:`full_step` (advancing) with the measurement gathered from ``block[gather]`` and the
    outputs scattered as ``dst[i] = out[omap[i]]``. Returns 0, the code of :func:`prepare`
    (nothing changed) or 3 (the step was taken but an output is not finite)."""
    for i in range(meas.size):
        meas[i] = block[gather[i]]
    code = full_step(
        fa, m, d, t, first, True, do_latch, set_target, qpos, qvel, Mc, meas, ip, fp, ch, st, theta, xi, out, A, b
    )
    if code != 0:
        return code
    ok = True
    for i in range(dst.size):
        v = out[omap[i]]
        dst[i] = v
        if not math.isfinite(v):
            ok = False
    return 0 if ok else 3


@njit(cache=True)
def arrays_step_into(c, t, block, gather, dst, omap):
    """:func:`full_step_into` on the :data:`ControllerArrays` ``c``, for a step after the first (no
    latch): the compiled loops' call (from Python, :func:`full_step_into` with the arrays one by one
    dispatches faster). Returns its code."""
    return full_step_into(
        c.mj_functions,
        c.model,
        c.data,
        t,
        False,
        False,
        False,
        block,
        gather,
        c.qpos,
        c.qvel,
        c.Mc,
        c.meas,
        c.int_params,
        c.float_params,
        c.channel_params,
        c.state,
        c.theta,
        c.xi,
        c.out,
        c.A,
        c.b,
        dst,
        omap,
    )
