"""The estimate chain's shaping around the momentum observer (numpy reference of the compiled one).

Three optional stages, each off by default (docs/design.md §13.4-§13.5):

* the **rate estimate**: the joint rates the law and the observer use are a first-order filter of
  the measured rates, ``y_k = b_r y_(k-1) + (1 - b_r) qd_k`` with ``b_r = exp(-2 pi f_r h)`` and
  ``y_0 = qd_0`` (:class:`RateFilter`). Its lag at low frequency (the group delay at DC) is
  ``b_r h / (1 - b_r)``: 2.71 ms at f_r = 50 Hz and h = 1 ms (the continuous filter's 1/(2 pi f_r)
  = 3.18 ms less half a step);
* the **estimate's filter**: the residual r passes a first-order filter of corner f_a,
  ``r_2,k = b_a r_2,(k-1) + (1 - b_a) r_k``, ``b_a = exp(-2 pi f_a h)`` (the exact sampling of
  ``K/(s + K)`` for a signal held over the step), r_2 starting at 0: with the observer's own
  first-order lag the chain is second order;
* the **rate limit** of the applied estimate: ``r_a,k = r_a,(k-1) + clip(r_2,k - r_a,(k-1), -R h,
  R h)``, r_a starting at 0, so the start-up is a ramp at R (the soft start).

Only r_a (``= r`` with both stages off) is subtracted from the active joints' torque; the reported
estimate stays r. :mod:`controller_fmu.kernel` (``_applied_update``, ``rate_filter``) evaluates the
same recursions; tests compare them.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["filter_coefficient", "fusion_gain", "fusion_corner_rule", "AngleFusion", "RateFilter", "AppliedEstimate"]


def filter_coefficient(f_hz: float, h: float) -> float:
    """``exp(-2 pi f h)``, the pole of a first-order filter of corner ``f_hz`` (Hz) sampled at
    ``h`` (s); 0.0 for ``f_hz = inf`` (no filter)."""
    return 0.0 if math.isinf(f_hz) else math.exp(-2.0 * math.pi * f_hz * h)


def fusion_gain(f_hz: float, h: float) -> float:
    """The angle fusion's gain ``L = 1 - exp(-2 pi f h)`` for a corner ``f_hz`` (Hz) at step ``h`` (s)."""
    return 1.0 - math.exp(-2.0 * math.pi * f_hz * h)


def fusion_corner_rule(sigma_q: float, sigma_r: float, h: float) -> float:
    """Corner (Hz) of the angle fusion from the noise levels: the steady-state Kalman gain.

    The model ``q_k = q_{k-1} + h (qd_{k-1} + qd_k) / 2 + w`` (the rate error integrated over a step,
    ``std(w) = h sigma_r``) observed through ``q_meas = q + v`` (``std(v) = sigma_q``: the output
    sensor's quantum / sqrt(12) and its noise, combined) has the steady-state gain
    ``L = (-lam + sqrt(lam^2 + 4 lam)) / 2`` with ``lam = (h sigma_r / sigma_q)^2``; the corner is
    the one whose :func:`fusion_gain` is L.

    Parameters
    ----------
    sigma_q : float
        Angle measurement noise std, rad (> 0).
    sigma_r : float
        Rate measurement noise std, rad/s (> 0).
    h : float
        Control step, s.
    """
    lam = (h * sigma_r / sigma_q) ** 2
    gain = 0.5 * (-lam + math.sqrt(lam * lam + 4.0 * lam))
    return -math.log(1.0 - gain) / (2.0 * math.pi * h)


class AngleFusion:
    """Numpy reference of the kernel's angle fusion: the measured angles (n,) fused with the
    integrated rates, ``q_hat = q_pred + L (q_meas - q_pred)``, ``q_pred = q_hat_prev + h (qd_prev +
    qd) / 2``."""

    def __init__(self, f_hz: float, h: float):
        self.gain, self.h = fusion_gain(f_hz, h), h
        self.y = None
        self.qd_prev = None

    def __call__(self, q, qd):
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        if self.y is None:
            self.y = q.copy()
        else:
            pred = self.y + 0.5 * self.h * (self.qd_prev + qd)
            self.y = pred + self.gain * (q - pred)
        self.qd_prev = qd.copy()
        return self.y.copy()


class RateFilter:
    """First-order filter of the measured joint rates (n,), corner ``f_hz``, step ``h``."""

    def __init__(self, f_hz: float, h: float):
        self.b = filter_coefficient(f_hz, h)
        self.y = None

    def update(self, qd) -> np.ndarray:
        """The filtered rates at the measurement ``qd`` (n,), rad/s (a copy)."""
        qd = np.asarray(qd, dtype=float)
        self.y = qd.copy() if self.y is None else self.b * self.y + (1.0 - self.b) * qd
        return self.y.copy()


class AppliedEstimate:
    """The applied estimate r_a (nv,) from the residual r: filter of corner ``filter_hz`` (inf =
    none), then rate limit ``rate_limit`` N.m/s per component (0 = none), both starting at 0.

    With ``startup_rate_limit`` R_0 > 0 (N.m/s) a component slews at R_0 through its start-up ramp:
    from its first clipped slew to the step that closes the gap, or for ``3 / observer_gain`` s
    (1/s) if no slew is clipped in that time (the kernel's phases,
    :func:`controller_fmu.kernel_flight._applied_update`)."""

    def __init__(
        self,
        nv: int,
        h: float,
        rate_limit: float = 0.0,
        filter_hz: float = math.inf,
        startup_rate_limit: float = 0.0,
        observer_gain: float = 0.0,
    ):
        self.b = filter_coefficient(filter_hz, h)
        self.step = rate_limit * h
        self.step0 = startup_rate_limit * h
        self.arm_steps = 3.0 / observer_gain / h if observer_gain > 0.0 else 0.0
        self.r2 = np.zeros(nv)
        self.ra = np.zeros(nv)
        self.ramping = np.zeros(nv, dtype=bool)  # a start-up slew has been clipped
        self.done = np.zeros(nv, dtype=bool)  # the start-up is over
        self.k = 0  # steps so far

    def update(self, r) -> np.ndarray:
        """r_a after the residual ``r`` (nv,) of this step (a copy)."""
        x = np.asarray(r, dtype=float)
        if self.b > 0.0:
            self.r2 = self.b * self.r2 + (1.0 - self.b) * x
            x = self.r2
        if self.step <= 0.0:
            self.ra = x.copy()
            return self.ra.copy()
        rising = ~self.done if self.step0 > 0.0 else np.zeros_like(self.done)
        lim = np.where(rising, self.step0, self.step)
        gap = x - self.ra
        clipped = np.abs(gap) > lim
        self.ra = self.ra + np.clip(gap, -lim, lim)
        self.k += 1
        ends = rising & ~clipped & (self.ramping | (self.k >= self.arm_steps))
        self.ramping |= rising & clipped
        self.done |= ends
        return self.ra.copy()
