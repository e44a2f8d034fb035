"""The controller FMU's bridge over a short dropout of a measured input: hold its last valid value.

A non-finite value on a measured input channel (``q[i]``, ``qd[i]``, ``base_quat[k]``,
``base_omega[k]``, ``base_vel[k]``) takes that channel's last valid value for at most
:func:`hold_steps` consecutive steps (:data:`HOLD_MAX_S` worth, at least one); a longer run is
refused. :class:`InputHold` keeps the last valid inputs and each channel's count of consecutive
non-finite steps; the FMU adapter (``freeswing_controller``) logs one Warning per dropout (channel and
time), computes the torque from the held value (bounded by ``tau_max`` as always) and discards a
longer run or one in the first sampled step (no valid value to hold). The variable array keeps what
the master set (a held value is used, never written back); the hold is adapter state, and the FMU
declares no get/set FMU state.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["HOLD_MAX_S", "hold_steps", "InputHold"]

#: s; longest dropout of a measured input bridged with the channel's last valid value. 10 ms is a
#: short dropout (a few lost bus cycles of a 1 kHz sensor bus): at the 0.0698 rad/s joint-rate
#: limit a held angle is off by at most 7e-4 rad (4 quanta of a 0.01 deg sensor), and a held rate
#: is at most 10 ms stale (shorter than the observer's time constant 1 / K_O = 16 ms); beyond that
#: the measurement is lost, not late.
HOLD_MAX_S = 0.010


def hold_steps(control_step: float) -> int:
    """Consecutive steps a non-finite measured input may be held: ``floor(HOLD_MAX_S / h)``, at
    least 1 (h = ``control_step``, s; 10 at 1 ms), at most 2**31 (a step so small that the
    quotient overflows holds that long)."""
    q = HOLD_MAX_S / control_step + 1e-9
    return max(1, int(math.floor(q)) if q < 2.0**31 else 2**31)


class InputHold:
    """Last valid inputs and each channel's run of non-finite steps.

    Parameters
    ----------
    names : sequence of str
        The input channels' names, in the order of the input vectors passed to the methods.
    """

    def __init__(self, names):
        self.names = list(names)
        n = len(self.names)
        #: the inputs of the last sampled step (held values included)
        self.last = np.zeros(n)
        #: consecutive non-finite steps of each channel
        self.run = np.zeros(n, dtype=np.int64)
        self.n_hold = 1
        self.h = 1e-3
        self._active = False  # a count is non-zero

    def reset(self, control_step: float) -> None:
        """A new run at sample time ``control_step`` (s): no count."""
        self.h = float(control_step)
        self.n_hold = hold_steps(self.h)
        self.run[:] = 0
        self._active = False

    def accept(self, x) -> None:
        """``x`` (finite) was sampled: it is every channel's last valid value."""
        self.last[:] = x
        if self._active:
            self.run[:] = 0
            self._active = False

    def hold(self, x):
        """The inputs ``x`` (some non-finite) with each non-finite one replaced by its last valid
        value.

        Returns
        -------
        held : ndarray or None
            The inputs to use (None: a channel is non-finite for more than ``n_hold`` steps).
        dropped : list of int
            Channels whose dropout starts at this step (one warning each).
        reason : str or None
            Why the inputs cannot be held (``held`` is None), one line.
        """
        x = np.asarray(x, dtype=float)
        bad = ~np.isfinite(x)
        run = self.run
        run[bad] += 1
        run[~bad] = 0
        self._active = True
        over = np.flatnonzero(run > self.n_hold)
        if over.size:
            names = ", ".join(self.names[i] for i in over)
            return (
                None,
                [],
                f"non-finite input {names} for {int(run[over].max())} consecutive steps; a dropout is held for at "
                f"most {self.n_hold} steps ({self.n_hold * self.h * 1e3:g} ms)",
            )
        held = np.where(bad, self.last, x)
        self.last[:] = held
        return held, [int(i) for i in np.flatnonzero(run == 1)], None

    def warning(self, i: int, value: float) -> str:
        """The message of channel ``i``'s dropout start (``value``: its non-finite input)."""
        return (
            f"input {self.names[i]} is not finite ({value!r}); its last valid value {self.last[i]!r} is held "
            f"(a dropout, for at most {self.n_hold} steps)"
        )
