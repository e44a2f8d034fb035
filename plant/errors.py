"""Exception type of the ``plant`` package."""

__all__ = ["PlantError"]


class PlantError(ValueError):
    """Bad argument or unusable input given to the plant.

    The message is one line naming the offending field (or file) and what is allowed.
    """
