"""Physical contact between emulated vehicles: centres closer than a radius.

The emulator has no collision geometry; two Crazyflies touch when their
centres come closer than ``radius_m`` (default 0.15 m: a Crazyflie 2.x is
0.092 m motor to motor, about 0.13 m with its propellers, so at 0.15 m
the propeller discs of two vehicles overlap). Contact is checked on the
true positions after every physics pass of the fleet, at most 20 ms of
vehicle time apart (at 2 m/s closing speed: 4 cm).

`ContactMonitor` remembers which pairs have touched: a pair is reported
once, when it first comes closer than the radius.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

DEFAULT_RADIUS_M = 0.15
"""Centre distance below which two vehicles touch, m."""


@dataclass(frozen=True)
class Contact:
    """Two vehicles touched: at vehicle time ``t`` (s), centres ``distance_m`` apart.

    ``system_ids`` is the pair, lower id first.
    """

    t: float
    system_ids: tuple[int, int]
    distance_m: float


def close_pairs(
    positions_world: Sequence[Sequence[float]], radius_m: float
) -> list[tuple[int, int, float]]:
    """Index pairs ``(i, j, distance_m)``, ``i < j``, closer than ``radius_m``."""
    out = []
    for i in range(len(positions_world)):
        for j in range(i + 1, len(positions_world)):
            d = math.dist(positions_world[i], positions_world[j])
            if d < radius_m:
                out.append((i, j, d))
    return out


class ContactMonitor:
    """New contacts among vehicles with ids ``system_ids``, each pair reported once."""

    def __init__(self, system_ids: Sequence[int], radius_m: float = DEFAULT_RADIUS_M):
        if not radius_m >= 0:
            raise ValueError(f"contact radius = {radius_m!r}: expected >= 0 m")
        self.system_ids = tuple(system_ids)
        self.radius_m = radius_m
        self.contacts: list[Contact] = []
        self._seen: set[tuple[int, int]] = set()

    def check(
        self, t: float, positions_world: Sequence[Sequence[float]]
    ) -> list[Contact]:
        """The contacts that are new at vehicle time ``t`` (s)."""
        new = []
        for i, j, d in close_pairs(positions_world, self.radius_m):
            pair = (self.system_ids[i], self.system_ids[j])
            if pair not in self._seen:
                self._seen.add(pair)
                new.append(Contact(t, pair, d))
        self.contacts += new
        return new
