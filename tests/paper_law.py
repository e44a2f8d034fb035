"""The paper's law on the paper's arm, for tests about the law itself.

:data:`PAPER`: the controller parameters that switch the flight features off
(:data:`controller_fmu.flight.PAPER_LAW`) with no drive inertia in the nominal model (the paper's arm).
Import with ``from paper_law import PAPER``.
"""

from controller_fmu.flight import PAPER_LAW

__all__ = ["PAPER"]

PAPER = dict(PAPER_LAW, armature=0.0)
