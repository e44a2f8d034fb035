"""Sinusoidal joint-torque disturbance (model-and-control.md §1), vectorised over joints.

``τ_dist,i(t) = bias_i + amplitude_i · sin(2π frequency_i · t + phase_i)``; the external input
``tau_ext`` is added by the simulator.
"""

import numpy as np

__all__ = ["sinusoidal_torque", "SinusoidalDisturbance"]


def sinusoidal_torque(t, amplitude, frequency, phase, bias):
    """Disturbance torque at time(s) ``t``.

    Parameters
    ----------
    t : float or array_like, shape (T,)
        Time, s.
    amplitude, frequency, phase, bias : array_like, shape (n,)
        N·m, Hz, rad, N·m per joint.

    Returns
    -------
    ndarray, shape (n,) for scalar ``t``, else (T, n)
        Torque, N·m.
    """
    t = np.asarray(t, dtype=float)
    a, f, p, b = (np.asarray(x, dtype=float) for x in (amplitude, frequency, phase, bias))
    arg = 2.0 * np.pi * f * t[..., None] + p
    return b + a * np.sin(arg)


class SinusoidalDisturbance:
    """Preallocated evaluator of :func:`sinusoidal_torque` for the stepping loop.

    Parameters
    ----------
    amplitude, frequency, phase, bias : array_like, shape (n,)
        N·m, Hz, rad, N·m per joint.
    """

    def __init__(self, amplitude, frequency, phase, bias):
        self.amplitude = np.array(amplitude, dtype=float)
        self.omega = 2.0 * np.pi * np.array(frequency, dtype=float)
        self.phase = np.array(phase, dtype=float)
        self.bias = np.array(bias, dtype=float)
        self.has_wave = bool(np.any(self.amplitude != 0.0))
        self._buf = np.empty_like(self.amplitude)

    def wave_into(self, t, out):
        """Add the sinusoidal part at time ``t`` (s) to ``out`` (shape (n,), N·m) in place."""
        if self.has_wave:
            b = self._buf
            np.multiply(self.omega, t, out=b)
            b += self.phase
            np.sin(b, out=b)
            b *= self.amplitude
            out += b
        return out

    def __call__(self, t):
        """Disturbance torque at scalar time ``t`` (s), shape (n,), N·m."""
        out = self.bias.copy()
        return self.wave_into(t, out)
