"""The plan of a whole flight: take-off, mission, hold and landing on one time line."""

from offboard.flight_plan.build import (
    FLARE_HEIGHT,
    build_flight,
    landing_from,
    transfer_plan,
)
from offboard.flight_plan.margins import with_jerk_limit, with_margins
from offboard.flight_plan.segments import (
    NO_FEED_FORWARD,
    FeedForward,
    FlightPlan,
    Reference,
    Segment,
)
from offboard.flight_plan.start_wait import WAIT_MAX_S, hold_at_start, release_wait

__all__ = [
    "FeedForward",
    "NO_FEED_FORWARD",
    "FLARE_HEIGHT",
    "WAIT_MAX_S",
    "FlightPlan",
    "Reference",
    "Segment",
    "build_flight",
    "hold_at_start",
    "landing_from",
    "release_wait",
    "transfer_plan",
    "with_jerk_limit",
    "with_margins",
]
