"""The gait phases of a walk, as states with their transitions.

::

    SETTLE --t_start--> START --t_first_step--> SINGLE --touchdown--> DOUBLE --plan end--> SINGLE
    START: steps = 0 and no stop -> ENDED; DOUBLE: last step and no stop -> ENDED
    DOUBLE, steps done, stop on -> STOP_SINGLE --touchdown--> STOP_DOUBLE --plan end--> HOLD
    HOLD --hold_time--> ENDED

Touchdown is the planned one, or earlier when the swing foot's sensed normal force exceeds the
threshold after a given fraction of the swing (4.3.1.5 with force sensing).
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["Phase"]


class Phase(IntEnum):
    """Gait phase; the integer is the phase code of recorded logs (order as listed)."""

    SETTLE = 0  #: hold ``home`` while the plant settles
    START = 1  #: double support: the CoM shifts over the first stance foot
    SINGLE = 2  #: single support of a walking step (the swing foot follows its quintic)
    DOUBLE = 3  #: double support of a walking step
    STOP_SINGLE = 4  #: single support of the stop step
    STOP_DOUBLE = 5  #: double support of the stop step (the ZMP moves between the feet)
    HOLD = 6  #: standing after the stop
    ENDED = 7  #: done: the controller holds its last command

    @property
    def single_support(self) -> bool:
        """One foot on the ground."""
        return self in _SINGLE_SUPPORT

    @property
    def double_support_of_step(self) -> bool:
        """The double support that ends a step."""
        return self in _DOUBLE_OF_STEP


# (sets built once: a member lookup on the enum class costs more than the test itself)
_SINGLE_SUPPORT = frozenset((Phase.SINGLE, Phase.STOP_SINGLE))
_DOUBLE_OF_STEP = frozenset((Phase.DOUBLE, Phase.STOP_DOUBLE))

#: Phase names in code order (the log's phase column).
PHASE_NAMES: tuple[str, ...] = tuple(p.name.lower() for p in Phase)
