"""Exception class of the controller package."""

__all__ = ["ControllerError"]


class ControllerError(ValueError):
    """Bad controller configuration or a non-finite measurement.

    The message is one line naming the field and what is allowed, e.g.
    ``"eta must be > 0 (got -1.0)"`` or ``"measurement q has a non-finite value"``.
    """
