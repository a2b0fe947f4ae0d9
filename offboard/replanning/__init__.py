"""In-flight replanning: the remaining mission, replanned at a fixed rate.

`remaining_mission` builds what is left of a mission from a state at a
time (pure); `Replanner` solves it, accepts or rejects the result and
keeps the last good plan (pure: the clock is passed in); `splice` joins
an accepted plan to the flight without a jump in the commanded setpoint;
`in_flight` runs all this inside the runner's setpoint loop. See
docs/replanning.md.
"""

from offboard.replanning.remaining_mission import Remaining, remaining_mission
from offboard.replanning.replanner import (
    Arrival,
    Replanner,
    ReplanResult,
    ReplanSettings,
)
from offboard.replanning.splice import splice_start

__all__ = [
    "Arrival",
    "Remaining",
    "ReplanResult",
    "ReplanSettings",
    "Replanner",
    "remaining_mission",
    "splice_start",
]
