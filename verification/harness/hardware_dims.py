"""Envelope dimensions of the plant's hardware model, from the ideal corner to the "nominal" profile.

A requirement judged on the flight arm with the plant at the "nominal" hardware profile
(``base = { hardware = { hardware_profile = "nominal" } }``) may widen its envelope towards the
ideal sensors and drive with these dimensions; "nominal" is their far corner (docs/design.md
§13.3). Each maps one sampled number onto ``[hardware]`` fields, which win over the profile's:

============================  ========  ==================  ==============================================
dimension                     unit      nominal .. ideal    ``[hardware]`` fields it sets
============================  ========  ==================  ==============================================
``resolver_bits``             bit       14 .. 32            ``resolver_bits`` (integer: the sample rounded)
``latency_steps``             steps     2 .. 0              ``latency_steps`` (integer: the sample rounded)
``torque_loop_lag_ms``        ms        1.59 .. 0           ``torque_bandwidth_hz = 1 / (2 pi lag)`` (0: inf)
``friction_fraction``         1         0.05 .. 0           ``friction_coulomb = f R``, ``friction_static =
                                                            s f R`` (s = 1.2, the "nominal" profile's
                                                            stiction ratio), ``friction_viscous = f R /
                                                            w_max``
``ripple_fraction``           1         0.01 .. 0           ``ripple_fraction``
``base_sensing_fraction``     1         1 .. 0              the nominal ``base_att_noise``, ``gyro_noise``,
                                                            ``gyro_bias`` times the fraction
============================  ========  ==================  ==============================================

(R = 2332 N.m the rating, w_max = 0.0698 rad/s the joint-rate limit, as the profiles'; for another
arm each joint's own R_i and w_i, one value per joint: docs/arms.md.) 32 resolver
bits resolve 1.5e-12 rad at the output of a 1000:1 gear: the exact rate, for every purpose here.
"""

from __future__ import annotations

import math

__all__ = ["HARDWARE_DIMS", "hardware_fields"]

#: dimension -> unit
HARDWARE_DIMS = {
    "resolver_bits": "bit",
    "latency_steps": "plant steps",
    "torque_loop_lag_ms": "ms",
    "friction_fraction": "1",
    "ripple_fraction": "1",
    "base_sensing_fraction": "1",
}


def hardware_fields(dims: dict, step_size: float = 1e-3, ratings=None, rate_limits=None) -> dict:
    """The ``[hardware]`` fields of sampled hardware dimensions.

    Parameters
    ----------
    dims : dict of str -> float
        :data:`HARDWARE_DIMS` names -> sampled values.
    step_size : float
        The plant's internal step, s (the nominal gyro noise is per sample).
    ratings, rate_limits : sequence of float, shape (n,), optional
        Each joint's torque rating (N.m) and joint-rate limit (rad/s) the friction is a fraction
        of (another arm's); None: the SSRMS's R and w_max (one value for every joint).

    Returns
    -------
    dict of str -> value
        ``plant.PlantConfig`` field names -> SI values.
    """
    from plant.hardware import JOINT_RATE_LIMIT, PROFILES, TORQUE_RATING_NM, profile_fields

    stiction = PROFILES["nominal"]["friction_static_ratio"]  # the far corner's stiction ratio

    out: dict = {}
    for dim, v in sorted(dims.items()):
        if dim in ("resolver_bits", "latency_steps"):
            out[dim] = int(round(v))
        elif dim == "torque_loop_lag_ms":
            out["torque_bandwidth_hz"] = math.inf if v <= 0 else 1.0 / (2.0 * math.pi * v * 1e-3)
        elif dim == "friction_fraction":
            if ratings is None:
                fc = float(v) * TORQUE_RATING_NM
                out["friction_coulomb"] = fc
                out["friction_static"] = stiction * fc
                out["friction_viscous"] = fc / JOINT_RATE_LIMIT
            else:
                fcs = [float(v) * r for r in ratings]
                lims = rate_limits if rate_limits is not None else [JOINT_RATE_LIMIT] * len(fcs)
                out["friction_coulomb"] = fcs
                out["friction_static"] = [stiction * fc for fc in fcs]
                out["friction_viscous"] = [fc / w for fc, w in zip(fcs, lims)]
        elif dim == "ripple_fraction":
            out["ripple_fraction"] = float(v)
        elif dim == "base_sensing_fraction":
            nom = profile_fields("nominal", 7, step_size)
            out["base_att_noise"] = float(v) * nom["base_att_noise"]
            out["gyro_noise"] = float(v) * nom["gyro_noise"]
            out["gyro_bias"] = [float(v) * b for b in nom["gyro_bias"]]
        else:
            raise KeyError(dim)
    return out
