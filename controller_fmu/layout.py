"""Array layout of the controller's compiled kernel (:mod:`controller_fmu.kernel`): index constants and offsets.

The integer header of ``int_params`` (``I_*``), the scalar slots of ``float_params`` (``F_*``), the
per-channel rows of ``channel_params`` (``C_*``), the header of ``state`` (``S_*``), the reference
profile and mode codes, and the functions that place the variable-length parts: the ``out`` slices
(:func:`out_layout`) and the offsets of the observer's, the applied estimate's, the rate filter's,
the angle fusion's and the observer's momentum memory and the applied estimate's start-up phases in
``state``. The arrays themselves are described in :mod:`controller_fmu.kernel`.
"""

from __future__ import annotations

__all__ = [
    "slices",
    "out_layout",
    "obs_offset",
    "shape_offset",
    "rate_offset",
    "angle_offset",
    "momentum_offset",
    "startup_offset",
    "state_size",
    "I_N",
    "I_NV",
    "I_NU",
    "I_NA",
    "I_NP",
    "I_M",
    "I_TASK",
    "I_MODE",
    "I_HDR",
    "F_R",
    "F_EMIN",
    "F_SDA",
    "F_INVDT",
    "F_KN",
    "F_KNP",
    "F_SIG0",
    "F_LAM2MAX",
    "F_T",
    "F_KO",
    "F_H",
    "F_PROF",
    "F_WLIM",
    "F_VMARG",
    "F_TACC",
    "F_SIGF",
    "F_RLIM",
    "F_RLIM0",
    "F_BA",
    "F_KOJ",
    "F_RATE",
    "F_BR",
    "F_LQ",
    "F_WGAIN",
    "F_WRES",
    "F_MOMB",
    "N_F",
    "C_ALPHA",
    "C_ALPHAR",
    "C_K",
    "C_ETA",
    "C_INVB",
    "C_KP",
    "C_KD",
    "C_INVS",
    "C_INVSD",
    "C_GDT",
    "C_TMAX",
    "C_TARGET",
    "C_Y0",
    "N_CH",
    "S_T0",
    "S_QB0",
    "S_PT0",
    "S_PV",
    "S_PDUR",
    "S_CHECK",
    "S_HOLD",
    "S_HDR",
    "PROFILE_STEP",
    "PROFILE_RATE_LIMITED",
    "MODE_TSMC",
    "MODE_AFTSMC",
    "MODE_BASELINE",
]

# integer header of ip
I_N, I_NV, I_NU, I_NA, I_NP, I_M, I_TASK, I_MODE, I_HDR = range(9)
# scalar parameters in fp
(
    F_R,
    F_EMIN,
    F_SDA,
    F_INVDT,
    F_KN,
    F_KNP,
    F_SIG0,
    F_LAM2MAX,
    F_T,
    F_KO,
    F_H,
    F_PROF,
    F_WLIM,
    F_VMARG,
    F_TACC,
    F_SIGF,
    F_RLIM,
    F_BA,
    F_KOJ,
    F_RATE,
    F_BR,
    F_LQ,
    F_WGAIN,
    F_WRES,
    F_MOMB,
    F_RLIM0,
    N_F,
) = range(27)
# per-channel rows of ch
(C_ALPHA, C_ALPHAR, C_K, C_ETA, C_INVB, C_KP, C_KD, C_INVS, C_INVSD, C_GDT, C_TMAX, C_TARGET, C_Y0, N_CH) = range(14)
# state header of st
S_T0, S_QB0, S_PT0, S_PV, S_PDUR, S_CHECK, S_HOLD, S_HDR = 0, 1, 5, 6, 7, 8, 9, 10
PROFILE_STEP, PROFILE_RATE_LIMITED = 0, 1
MODE_TSMC, MODE_AFTSMC, MODE_BASELINE = 0, 1, 2


def slices(sizes) -> dict:
    """``(name, length)`` pairs laid end to end: name -> slice, and the total length under ``"size"``."""
    lay, o = {}, 0
    for name, k in sizes:
        lay[name] = slice(o, o + k)
        o += k
    lay["size"] = o
    return lay


def out_layout(n: int, m: int, n_a: int) -> dict:
    """Slices of the ``out`` array by name (and its length under ``"size"``)."""
    return slices(
        (
            ("tau", n),
            ("s", m),
            ("sd", m),
            ("d_hat", m),
            ("e", m),
            ("e_dot", m),
            ("saturated", 1),
            ("sigma_min", 1),
            ("damping", 1),
            ("ydd_cmd", m),
            ("thdd", n_a),
            ("tau_dist_hat", n),
            ("base_wrench_hat", 6),
        )
    )


def obs_offset(m: int, n_a: int) -> int:
    """Start of the observer's memory ``[r, nu, c, tau_app]`` (nv each), ``M`` (nv*nv) in ``st``."""
    return S_HDR + 2 * m + 2 * n_a


def shape_offset(nv: int, m: int, n_a: int) -> int:
    """Start of the applied estimate's memory in ``st``: the filtered residual r_2 (nv), then the
    applied, rate-limited estimate r_a (nv)."""
    return obs_offset(m, n_a) + 4 * nv + nv * nv


def rate_offset(nv: int, m: int, n_a: int) -> int:
    """Start of the rate filter's memory in ``st``: the filtered joint rates (nv - 6)."""
    return shape_offset(nv, m, n_a) + 2 * nv


def angle_offset(nv: int, m: int, n_a: int) -> int:
    """Start of the angle fusion's memory in ``st``: the fused joint angles (nv - 6), then the joint
    rates of the last step (nv - 6)."""
    return rate_offset(nv, m, n_a) + nv - 6


def momentum_offset(nv: int, m: int, n_a: int) -> int:
    """Start of the observer's momentum memory in ``st``: the system's linear momentum (world frame,
    3) and the angular momentum about the base origin (world frame, 3) latched at the first step."""
    return angle_offset(nv, m, n_a) + 2 * (nv - 6)


def startup_offset(nv: int, m: int, n_a: int) -> int:
    """Start of the applied estimate's start-up phases in ``st`` (nv; 0 at the start, -2 once a
    component's start-up ramp is over: :func:`controller_fmu.kernel_flight._applied_update`)."""
    return momentum_offset(nv, m, n_a) + 6


def state_size(nv: int, m: int, n_a: int) -> int:
    """Length of ``st``."""
    return startup_offset(nv, m, n_a) + nv
