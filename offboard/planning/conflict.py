"""A conflict proven without a solver: the constraint groups and why."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Conflict:
    """Constraint groups that cannot hold together, proven by an exact check.

    Attributes:
        blocks: the groups (``"thrust_max"``, ``"final"``, ``"waypoint[0]"``,
            ...), in the order the message names them.
        reason: why, in physical terms, for the operator; "" for the
            geometric conflicts (two boxes that do not meet, ...), whose
            groups say it all.
        timed: the conflict depends on the final time (another tf may
            remove it), so the diagnosis reports the minimum feasible tf.
    """

    blocks: tuple[str, ...]
    reason: str = ""
    timed: bool = False
