"""Adaptive fuzzy estimate of the lumped disturbance (model-and-control.md §6), one system per
controlled variable, vectorised over the m controlled variables.

* inputs ``x1 = s / s_range`` and ``x2 = s_dot / sd_range``, clipped to [-1, 1];
* 7 Gaussian sets each (NB NM NS ZO PS PM PB), ``mu_m(x) = exp(-(x - c_m)^2 / (2 sigma^2))``,
  ``c_m = -1 + m/3`` (m = 0..6), ``sigma = 1/6`` (neighbours cross at ~0.61);
* 49 rules ``IF s is A_i AND s_dot is B_k THEN d is C_h`` with the antidiagonal table
  ``h = clip(i + k - 3, 0, 6)`` (rule l = 7 i + k);
* product inference and centre-average defuzzification ``d_hat = theta^T xi``,
  ``xi_l = w_l / sum(w)``, ``w_l = mu_Ai(s) mu_Bk(s_dot)``. Because the inference is a product,
  ``xi = outer(mu(s)/sum mu(s), mu(s_dot)/sum mu(s_dot))``, which is how it is computed;
* Wang adaptation ``theta_dot = gamma s xi`` (forward Euler at the control step) with projection
  ``|theta_l| <= theta_max``;
* initial parameters: ``"zero"`` (pure adaptation) or ``"prior"`` (``theta_l = d_range c_h(l)``,
  the rule table as prior knowledge).
"""

from __future__ import annotations

from operator import mul

import numpy as np

__all__ = ["CENTRES", "SIGMA", "N_SETS", "N_RULES", "SET_NAMES", "RULE_TABLE", "memberships",
           "basis", "FuzzyEstimator"]

N_SETS = 7
N_RULES = N_SETS * N_SETS
SET_NAMES = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
#: centres c_m = -1 + m/3 of the normalised universe [-1, 1]
CENTRES = -1.0 + np.arange(N_SETS) / 3.0
#: Gaussian width of every set
SIGMA = 1.0 / 6.0
_I, _K = np.meshgrid(np.arange(N_SETS), np.arange(N_SETS), indexing="ij")
#: output set index h(i, k) = clip(i + k - 3, 0, 6); rows: s set i, columns: s_dot set k
RULE_TABLE = np.clip(_I + _K - 3, 0, N_SETS - 1)
RULE_TABLE.setflags(write=False)
_INV2S2 = 1.0 / (2.0 * SIGMA * SIGMA)


def memberships(x):
    """Membership grades ``mu_m(x)`` of normalised inputs, shape ``x.shape + (7,)`` (x clipped to
    [-1, 1] first)."""
    x = np.clip(np.asarray(x, dtype=float), -1.0, 1.0)
    return np.exp(-((x[..., None] - CENTRES) ** 2) * _INV2S2)


def basis(s, sd, s_range, sd_range):
    """Fuzzy basis functions ``xi`` of (s, s_dot), shape ``(m, 49)``, each row summing to 1."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    sd = np.atleast_1d(np.asarray(sd, dtype=float))
    mu1 = memberships(s / s_range)
    mu2 = memberships(sd / sd_range)
    w = mu1[:, :, None] * mu2[:, None, :]
    w = w.reshape(w.shape[0], N_RULES)
    return w / w.sum(axis=1, keepdims=True)


class FuzzyEstimator:
    """Adaptive fuzzy systems, one per controlled variable.

    Parameters
    ----------
    m : int
        Number of controlled variables.
    s_range, sd_range : float or array_like (m,)
        Universes of s (units of e_dot) and s_dot (units of e_ddot), > 0.
    d_range : float or array_like (m,)
        Scale of the output centres for the ``"prior"`` initialisation (units of y_ddot).
    gamma : float or array_like (m,)
        Adaptation rate, > 0.
    theta_max : float or array_like (m,)
        Projection bound of every parameter, > 0.
    dt : float
        Control step, s (forward-Euler step of the adaptation).
    init : {"zero", "prior"}
        Initial parameters.

    Attributes
    ----------
    theta : ndarray, shape (m, 49)
        Adjustable output centres.
    xi : ndarray, shape (m, 49)
        Basis of the last :meth:`estimate`.
    d_hat : ndarray, shape (m,)
        Last estimate.
    """

    def __init__(self, m, s_range, sd_range, d_range, gamma, theta_max, dt, init="zero"):
        self.m = int(m)
        shape = (self.m,)
        self.inv_s = 1.0 / np.broadcast_to(np.asarray(s_range, dtype=float), shape).copy()
        self.inv_sd = 1.0 / np.broadcast_to(np.asarray(sd_range, dtype=float), shape).copy()
        self.d_range = np.broadcast_to(np.asarray(d_range, dtype=float), shape).copy()
        self.gamma = np.broadcast_to(np.asarray(gamma, dtype=float), shape).copy()
        self.theta_max = np.broadcast_to(np.asarray(theta_max, dtype=float), shape).copy()
        self.dt = float(dt)
        if init not in ("zero", "prior"):
            raise ValueError("init must be 'zero' or 'prior'")
        self.init = init
        self._tmax_col = self.theta_max[:, None]
        # full-shape bounds: the projection's minimum/maximum then run without broadcasting
        self._tmax_full = np.repeat(self._tmax_col, N_RULES, axis=1)
        self._neg_tmax_full = -self._tmax_full
        self._gdt = self.gamma * self.dt
        self._gdt_l = self._gdt.tolist()
        m = self.m
        self.theta = np.zeros((m, N_RULES))
        self.xi = np.zeros((m, N_RULES))
        self.d_hat = np.zeros(m)
        # preallocated buffers and persistent views (no per-step allocation)
        self._xi3 = self.xi.reshape(m, N_SETS, N_SETS)
        self._theta_row = self.theta.reshape(m, 1, N_RULES)
        self._xi_col = self.xi.reshape(m, N_RULES, 1)
        self._dh3 = self.d_hat.reshape(m, 1, 1)
        self._x = np.empty(2 * m)                       # [s / s_range, s_dot / sd_range]
        self._x_col = self._x[:, None]
        self._inv = np.concatenate([self.inv_s, self.inv_sd])
        self._inv_l = self._inv.tolist()
        self._mu = np.empty((2 * m, N_SETS))             # rows: mu(s_j) then mu(s_dot_j)
        self._neg_k = np.full((2 * m, N_SETS), -_INV2S2)
        self._mu1 = self._mu[:m, :, None]
        self._mu2 = self._mu[m:, None, :]
        self._musum = np.empty(2 * m)
        self._musum_col = self._musum[:, None]
        self._ones = np.ones(N_SETS)
        self._tmp = np.empty((m, N_RULES))
        self._step = np.empty(m)
        self._step_col = self._step[:, None]
        self._tmax_l = self.theta_max.tolist()
        self._bound = [0.0] * m
        self.reset()

    def prior_theta(self):
        """``d_range c_h(l)`` for every rule, shape (m, 49)."""
        return self.d_range[:, None] * CENTRES[RULE_TABLE.ravel()][None, :]

    def reset(self):
        """Parameters back to their initial values, estimate to 0."""
        if self.init == "prior":
            self.theta[...] = np.clip(self.prior_theta(), -self._tmax_col, self._tmax_col)
        else:
            self.theta[...] = 0.0
        self.xi[...] = 0.0
        self.d_hat[...] = 0.0
        self._bound = np.abs(self.theta).max(axis=1).tolist()
        self._nclip = 0

    def estimate(self, s, sd):
        """``d_hat = theta^T xi(s, s_dot)`` (m,); stores ``xi`` for :meth:`adapt`.

        Parameters
        ----------
        s, sd : array_like, shape (m,)
            Sliding variables and their rates.

        Returns
        -------
        ndarray, shape (m,)
            The internal estimate array (overwritten by the next call: copy it to keep it)."""
        # normalise and clip on Python floats (m <= 6: cheaper than four numpy calls)
        x = self._x
        x[:] = [(1.0 if v > 1.0 else (-1.0 if v < -1.0 else v)) for v in map(mul, [*s, *sd], self._inv_l)]
        mu = self._mu
        np.subtract(self._x_col, CENTRES, out=mu)
        np.multiply(mu, mu, out=mu)
        np.multiply(mu, self._neg_k, out=mu)             # * (-1 / (2 sigma^2))
        np.exp(mu, out=mu)
        mu.dot(self._ones, out=self._musum)
        mu /= self._musum_col                          # each row sums to 1
        np.multiply(self._mu1, self._mu2, out=self._xi3)  # product inference, normalised
        np.matmul(self._theta_row, self._xi_col, out=self._dh3)
        return self.d_hat

    def adapt(self, s):
        """One forward-Euler step ``theta += dt gamma s xi`` then projection ``|theta| <= theta_max``
        (uses the ``xi`` of the last :meth:`estimate`).

        The projection is exact; it is skipped while a running upper bound of ``max |theta_l|``
        per channel (previous bound + ``|dt gamma s|``, since ``0 <= xi_l <= 1``) stays below
        ``theta_max``. After a clip the bound is ``min(bound, theta_max)`` (still an upper bound:
        clipping never increases ``|theta_l|``) and every 32nd clip it is refreshed to the exact
        maximum, so a saturated estimator clips every step without a reduction each time and an
        unsaturated one gets a tight bound back. (A clip that changes nothing is a bitwise no-op:
        the parameters do not depend on when the clip runs.)"""
        g_l = [g * v for g, v in zip(self._gdt_l, s)]     # dt gamma s
        self._step[:] = g_l
        np.multiply(self._step_col, self.xi, out=self._tmp)
        self.theta += self._tmp
        bound = self._bound
        clip = False
        for j, g in enumerate(g_l):
            bound[j] += abs(g)
            if bound[j] > self._tmax_l[j]:
                clip = True
        if clip:
            np.minimum(self.theta, self._tmax_full, out=self.theta)
            np.maximum(self.theta, self._neg_tmax_full, out=self.theta)
            self._nclip += 1
            if self._nclip & 31:
                self._bound = [b if b < t else t for b, t in zip(bound, self._tmax_l)]
            else:
                self._bound = np.abs(self.theta).max(axis=1).tolist()
