"""The flight configuration: the controller's defaults, each value with the rule it comes from.

The rules' values are rounded to the digits stated (a decimal that every parameter file and FMI
master carries exactly, so an SSP's parameter set and the FMU's defaults are the same numbers).

docs/design.md §13 gives the analysis; the values were chosen on the tuning set
(``tools/flight_analysis/tuning_set.py``: its own seed and scenarios, never the verification seed)
after the analysis was written. :data:`PAPER_LAW` switches every flight feature off again: with it
(and the paper's arm, armature 0) the controller is the paper's law (Jia et al. 2021) plus
whatever observer gain the caller sets.
"""

from __future__ import annotations

import math

from ._vendor.arm import FLIGHT_ARMATURE_KGM2, clip_for_rating
from .estimate import fusion_corner_rule

__all__ = [
    "FLIGHT_ARMATURE_KGM2",
    "JOINT_RATE_LIMIT",
    "TORQUE_RATING_NM",
    "ESTIMATE_RATE_LIMIT",
    "estimate_rate_limit",
    "ESTIMATE_STARTUP_RATE_LIMIT",
    "estimate_startup_rate_limit",
    "arm_controller_defaults",
    "PATH_ACCEL_S",
    "ANGLE_FILTER_HZ",
    "RATE_SERVO_GAIN",
    "RATE_SERVO_RESERVE",
    "OBSERVER_BASE_TWIST",
    "PAPER_LAW",
]

#: joint-rate limit of an SSRMS-class joint, rad/s (4 deg/s; CTL-JNT-001)
JOINT_RATE_LIMIT = 0.0698
#: joint torque rating, N.m (CTL-TRQ-001)
TORQUE_RATING_NM = 2332.0
#: CTL-SMOOTH-001's moving-average window, s (its bound HF_max: 1 % of the rating)
_HF_WINDOW = 0.05


def _ramp_rule(rating: float, beta: float) -> float:
    """``8 beta HF_max / W``, N.m/s rounded to 0.1: the slew whose ramp corner ``R W / 8`` is the
    share ``beta`` of CTL-SMOOTH-001's bound HF_max (1 % of the joint torque ``rating``, N.m; W = 0.05 s)."""
    return round(8.0 * beta * (0.01 * float(rating)) / _HF_WINDOW, 1)


def estimate_rate_limit(rating: float) -> float:
    """:data:`ESTIMATE_RATE_LIMIT`'s rule at another joint torque rating (N.m): ``8 beta HF_max / W``
    with HF_max 1 % of the rating, beta = 1/2 and W = 0.05 s, N.m/s rounded to 0.1 (2332 N.m gives
    :data:`ESTIMATE_RATE_LIMIT`, 1865.6 N.m/s)."""
    return _ramp_rule(rating, 0.5)


#: rate limit of the applied disturbance estimate, N.m/s: ``R = 8 beta HF_max / W`` with beta = 1/2
#: (docs/design.md §13.4): a ramp's corner is ``R W / 8`` above or below its centred W-average, so one
#: reversal or one start-up ramp of the applied estimate takes at most half of CTL-SMOOTH-001's bound,
#: and R stays above the envelope's steepest disturbance slew (248 N.m at 1 Hz on joint 4 in task 2:
#: 1558 N.m/s), which it does not clip: 1865.6 N.m/s. The rule assumes a residual that ramps one way at a
#: time; a residual whose noise keeps the estimate slewing both ways needs ``R W / 4`` (any signal's bound,
#: half of this R). On the measured base twist that is the case (the tuning set: 24-26 N.m of HF with ideal
#: sensors at 1866 N.m/s); on the momentum's base twist (:data:`OBSERVER_BASE_TWIST`, §13.10) the residual's
#: noise is 3-5 N.m std and the ramp rule holds (§13.11: CTL-SMOOTH-001's box on the tuning set, worst HF
#: 16.2 N.m; a 345 N.m load present at t = 0 is taken up in 0.19 s instead of 0.37 s)
ESTIMATE_RATE_LIMIT = estimate_rate_limit(TORQUE_RATING_NM)


def estimate_startup_rate_limit(rating: float) -> float:
    """:data:`ESTIMATE_STARTUP_RATE_LIMIT`'s rule at another joint torque rating (N.m): ``8 beta_0
    HF_max / W`` with beta_0 = 1, HF_max 1 % of the rating and W = 0.05 s, N.m/s rounded to 0.1 (twice
    :func:`estimate_rate_limit`; 2332 N.m gives 3731.2 N.m/s)."""
    return _ramp_rule(rating, 1.0)


#: rate limit of the applied disturbance estimate through its start-up ramp, N.m/s (docs/design.md
#: §13.12): the ramp that takes up a load present at t = 0 runs one way from rest, with no reversal
#: under it, so its corner may take the whole of CTL-SMOOTH-001's bound (beta_0 = 1: R_0 W / 8 =
#: HF_max) where a later slew gets half; CTL-SMOOTH-001's own box has no load at t = 0 but the model
#: error's, whose ramps are shorter than W / 2. A 0.54 rad/s^2 x I_eff load at start-up is taken up
#: in half the time of :data:`ESTIMATE_RATE_LIMIT`'s ramp: 3731.2 N.m/s
ESTIMATE_STARTUP_RATE_LIMIT = estimate_startup_rate_limit(TORQUE_RATING_NM)


def arm_controller_defaults(drives) -> dict:
    """The controller's defaults another arm's drives set (its ``[arm]`` table, docs/arms.md), by the
    rules of the SSRMS's defaults at that arm's numbers.

    Parameters
    ----------
    drives : dict or None
        ``torque_rating_Nm``, ``rate_limit_rad_s`` and ``armature_kgm2``, n values each (the build
        manifest's ``drives``); None: the SSRMS, no override.

    Returns
    -------
    dict
        ``joint_rate_limit`` the smallest joint-rate limit (rad/s; one limit for every active joint),
        ``tau_max`` per joint the SSRMS's clip-to-rating ratio 1e4/2332 times the rating (N.m;
        :func:`clip_for_rating`), ``observer_rate_limit`` and ``observer_startup_rate_limit`` the
        estimate's slew rules at the smallest rating (N.m/s; :func:`estimate_rate_limit`,
        :func:`estimate_startup_rate_limit`), ``armature`` the arm's J_m N^2 (kg.m^2).
        Empty for None.
    """
    if not drives:
        return {}
    return {
        "joint_rate_limit": min(float(x) for x in drives["rate_limit_rad_s"]),
        "tau_max": tuple(clip_for_rating(r) for r in drives["torque_rating_Nm"]),
        "observer_rate_limit": estimate_rate_limit(min(float(r) for r in drives["torque_rating_Nm"])),
        "observer_startup_rate_limit": estimate_startup_rate_limit(min(float(r) for r in drives["torque_rating_Nm"])),
        "armature": tuple(float(a) for a in drives["armature_kgm2"]),
    }


#: acceleration time of the rate-limited path, s. The cycloidal phase's feed-forward torque has no
#: corner; the time is the tuning set's choice: at 0.5 s the passive joints' acceleration (2 v / t_a)
#: drove joint 3 to the rate limit within the first second and the joint-rate servo's clamp then put
#: 360 N.m of high-frequency torque into the command; 2 s keeps every active joint below the limit
#: there and costs 1.5 s of the 20 s deadline (task 1 settles near 14 s)
PATH_ACCEL_S = 2.0
#: the "nominal" hardware profile's sensors (docs/design.md §13.3, §13.5): output-side angle quantum
#: 0.01 deg (std quantum / sqrt(12)) with 0.003 deg noise, rad; the resolver chain's rate noise, rad/s
_SIGMA_Q = math.hypot(math.radians(0.01) / math.sqrt(12.0), math.radians(0.003))
_SIGMA_R = 5.90e-5
#: corner of the angle fusion, Hz: the steady-state Kalman gain at those noise levels and a 1 ms step
#: (:func:`controller_fmu.estimate.fusion_corner_rule`): 0.129 Hz
ANGLE_FILTER_HZ = round(fusion_corner_rule(_SIGMA_Q, _SIGMA_R, 1e-3), 3)
#: gain of the joint-rate servo, 1/s: ``k_w = 1 / (10 tau)`` with tau the lag between an active
#: joint's true rate and the servo's correction at the "nominal" profile (2 ms latency, the
#: resolver's 100 Hz filter and the 100 Hz torque loop, 1 / (2 pi 100 Hz) each): 19.3 1/s. The
#: one-step bound (k_w = 1 / h) corrects to the limit from a rate 3.6 ms old and let the true rate
#: pass it (0.069826 rad/s on the study's task 1 at the "nominal" profile)
_TAU_LAG = 2e-3 + 2.0 / (2.0 * math.pi * 100.0)
RATE_SERVO_GAIN = round(1.0 / (10.0 * _TAU_LAG), 1)
#: reserve of the joint-rate servo, a fraction of the limit: the servo holds the measured rate to
#: ``(1 - reserve) limit``. On the study's task 1 at the "nominal" profile the true rate ran 0.0017 rad/s
#: (2.4 % of the limit) above the servo's target (the resolver's filter, the latency and the
#: acceleration the servo does not command: the uncancelled disturbance); twice that, 5 %
RATE_SERVO_RESERVE = 0.05
#: the base twist the observer's residual uses: the momentum's, from the measured joint rates
#: (docs/design.md §13.10): the joint rates' noise reaches the residual through the arm's reduced
#: inertia instead of its fixed-base rows (on CTL-OBS-002's tuning points the raw residual's worst
#: error on joints 1-3 fell from 403 to 35 N.m); the base's rate sensing enters only through c(q, nu) and the
#: momentum latched at the first step
OBSERVER_BASE_TWIST = "momentum"
#: the parameters that switch the flight features off (the paper's step reference, no joint-rate
#: limit, the observer's residual applied as it is on the measured base twist, the measured angles);
#: armature and observer gain are the caller's (the arm's and the study's)
PAPER_LAW = {
    "reference_profile": "step",
    "joint_rate_limit": 0.0,
    "observer_rate_limit": 0.0,
    "observer_filter_hz": 0.0,  # off
    "observer_base_twist": "measured",
    "angle_estimate": "measured",
}
