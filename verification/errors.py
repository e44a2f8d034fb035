"""Exception classes of the verification package.

Every bad-input problem raised anywhere in freeswing (plant, controller, scenario, requirement)
is mapped to exit code 2 at the CLI edge, and nowhere else.
"""

__all__ = ["FreeswingInputError"]


class FreeswingInputError(ValueError):
    """Bad user input: a malformed file, an unknown field, a value outside what is allowed.

    The message is one line naming the file, the field and what is allowed.
    """
