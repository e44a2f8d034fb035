"""Compiled helpers of the controller's flight options (numba), called by :mod:`controller_fmu.kernel`.

:func:`cruise_path` is the scalar path of the rate-limited task-1 reference (``F_PROF =
PROFILE_RATE_LIMITED``), :func:`_applied_update` the filtered, rate-limited applied disturbance
estimate (``F_BA > 0`` or ``F_RLIM > 0``) and :func:`rate_filter` the first-order filtered joint-rate
estimate (``F_RATE = 1``) and the fused joint angles (``F_LQ > 0``). The array layout is :mod:`controller_fmu.layout`'s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import layout as _layout
from ._vendor.jitcache import drop_stale_cache
from .layout import F_BA, F_BR, F_H, F_KO, F_LQ, F_RATE, F_RLIM, F_RLIM0, I_M, I_N, I_NA, I_NV, S_HDR

# the compiled code freezes the layout's constants: numba's cache of it must follow them
drop_stale_cache(__file__, [_layout.__file__])

__all__ = ["cruise_path", "rate_filter"]


@njit(cache=True)
def _blend(tau, a, ta):
    """The cycloidal acceleration phase of :func:`cruise_path` at ``tau`` in [0, ta]: ``(p, p_dot,
    p_ddot)`` with ``p_ddot = a (1 - cos(2 pi tau / ta))`` (``a = v / ta``)."""
    w = 2.0 * math.pi / ta
    c = math.cos(w * tau)
    return a * (0.5 * tau * tau - (1.0 - c) / (w * w)), a * (tau - math.sin(w * tau) / w), a * (1.0 - c)


@njit(cache=True)
def cruise_path(tau, v, T, ta):
    """Scalar rate-limited path from 0 to 1: ``(p, p_dot, p_ddot)`` at ``tau`` s after its start, for
    cruise rate ``v`` (1/s), duration ``T = 1 / v + ta`` (s) and acceleration time ``ta`` (s); 0
    before the start, 1 after ``T``.

    The acceleration phases are cycloidal, ``p_ddot = (v / ta) (1 - cos(2 pi tau / ta))``: the
    acceleration and its rate (the jerk) start and end at zero, so the law's feed-forward torque
    has no corner (a trapezoid's acceleration step is a torque step the size of the path's
    inertial torque, all high-frequency). The phase covers ``v ta / 2`` as a trapezoid's does, so the
    timing ``T = 1 / v + ta`` is the trapezoid's; its peak acceleration is ``2 v / ta``."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= T:
        return 1.0, 0.0, 0.0
    a = v / ta
    if tau < ta:
        return _blend(tau, a, ta)
    r = T - tau
    if r < ta:
        p, dp, ddp = _blend(r, a, ta)
        return 1.0 - p, dp, -ddp
    return v * (tau - 0.5 * ta), v, 0.0


@njit(cache=True)
def _applied_update(advance, fp, st, o_r, o_sh, o_su, nv):
    """The applied estimate r_a (``st[o_sh + nv:]``, nv) from the residual r (``st[o_r:]``), a no-op
    unless ``advance``: with ``b_a = fp[F_BA] > 0`` first ``r_2 = b_a r_2 + (1 - b_a) r`` (the
    first-order filter ``K/(s + K)`` sampled exactly, ``b_a = exp(-K h)``), then with
    ``R = fp[F_RLIM] > 0`` ``r_a += clip(r_2 - r_a, -R h, R h)`` (else ``r_a = r_2``). r_2 and r_a
    start at 0 (with the rate limit: the soft start).

    The start-up: with ``R_0 = fp[F_RLIM0] > 0`` each component slews at ``R_0`` instead of R
    through its start-up ramp, the load present at t = 0 taken up in ``|L| / R_0``; every later slew
    (a friction reversal, a disturbance's swing) is R's. A component's phase ``st[o_su + i]``:
    ``k >= 0`` steps without a clipped slew (the residual still rising with the observer and the
    measurement latency), -1 on its ramp (a slew clipped at R_0), -2 done: from -1 at the step that
    closes the gap, from ``k`` after ``3 / K_O`` (``fp[F_KO]``) without a clipped slew (a load
    whose residual never outruns R_0 needs no ramp)."""
    if not advance:
        return
    ba = fp[F_BA]
    h = fp[F_H]
    step = fp[F_RLIM] * h
    step0 = fp[F_RLIM0] * h
    arm = 3.0 / fp[F_KO] if fp[F_KO] > 0.0 else 0.0
    for i in range(nv):
        x = st[o_r + i]
        if ba > 0.0:
            x = ba * st[o_sh + i] + (1.0 - ba) * x
            st[o_sh + i] = x
        if step > 0.0:
            phase = st[o_su + i]
            rising = step0 > 0.0 and phase > -2.0
            lim = step0 if rising else step
            ra = st[o_sh + nv + i]
            dx = x - ra
            clipped = dx > lim or dx < -lim
            if dx > lim:
                dx = lim
            elif dx < -lim:
                dx = -lim
            if rising:
                if clipped:
                    st[o_su + i] = -1.0
                elif phase == -1.0 or (phase + 1.0) * h >= arm:
                    st[o_su + i] = -2.0
                else:
                    st[o_su + i] = phase + 1.0
            x = ra + dx
        st[o_sh + nv + i] = x


@njit(cache=True)
def rate_filter(first, advance, meas, qpos, qvel, ip, fp, st):
    """The joint rates and angles the law and the observer use (a no-op unless ``fp[F_RATE] = 1``
    or ``fp[F_LQ] > 0``); ``meas`` in MuJoCo order, ``qpos[7:]``/``qvel[6:]`` updated with it.

    * Rates (``fp[F_RATE] = 1``): the measured rates are replaced by their first-order filter
      ``y = b_r y_prev + (1 - b_r) qd`` (``b_r = fp[F_BR] = exp(-2 pi f_r h)``, y_prev in
      ``st[rate_offset:]``, ``y = qd`` at the first step). Its lag at low frequency is
      ``b_r h / (1 - b_r)`` (2.71 ms at f_r = 50 Hz, h = 1 ms).
    * Angles (``L = fp[F_LQ] > 0``): the measured angle is fused with the integrated rate, the
      steady-state Kalman filter of ``q_k = q_{k-1} + h (qd_{k-1} + qd_k) / 2`` (the trapezoid: no
      lag of order h q_dd / L) observed through ``q_meas``: ``q_pred = q_hat_prev + h (qd_prev +
      qd) / 2``, ``q_hat = q_pred + L (q_meas - q_pred)`` (``q_hat`` and ``qd_prev`` in
      ``st[angle_offset:]``, ``q_hat = q_meas`` at the first step). Its corner is ``L / (2 pi h)`` Hz;
      below it the angle is the measurement's, above it the integrated rate's (a motor-side
      resolver's differenced rate integrates to its own angle, so the fused angle keeps the
      resolver's resolution, not the output sensor's quantum).

    The memories advance only with ``advance``."""
    lq = fp[F_LQ]
    if fp[F_RATE] == 0.0 and lq == 0.0:
        return
    n, nv, na, m = ip[I_N], ip[I_NV], ip[I_NA], ip[I_M]
    o = S_HDR + 2 * m + 2 * na + 6 * nv + nv * nv  # rate_offset(nv, m, na)
    i_qd = 4 + n + 6
    if fp[F_RATE] != 0.0:
        b = fp[F_BR]
        for i in range(n):
            x = meas[i_qd + i]
            y = x if first else b * st[o + i] + (1.0 - b) * x
            if advance:
                st[o + i] = y
            meas[i_qd + i] = y
            qvel[6 + i] = y
    if lq > 0.0:
        oq = o + n  # angle_offset(nv, m, na): q_hat (n), then the rate of the last step (n)
        h = fp[F_H]
        for i in range(n):
            x = meas[4 + i]
            r = meas[i_qd + i]
            if first:
                y = x
            else:
                pred = st[oq + i] + 0.5 * h * (st[oq + n + i] + r)
                y = pred + lq * (x - pred)
            if advance:
                st[oq + i] = y
                st[oq + n + i] = r
            meas[4 + i] = y
            qpos[7 + i] = y


@njit(cache=True)
def _rotate(q, v, inverse):
    """``R(q) v`` (``R(q)^T v`` with ``inverse``), q (4,) scalar first (normalised here), v (3,)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * s, x * s, y * s, z * s
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
    out = np.empty(3)
    for i in range(3):
        acc = 0.0
        for j in range(3):
            acc += (R[j, i] if inverse else R[i, j]) * v[j]
        out[i] = acc
    return out
