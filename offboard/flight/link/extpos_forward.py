"""Motion capture to a Crazyflie: every fix sent as external position (CRTP port 6).

In a motion-capture lab the mocap streams to the offboard computer; the
runner flies on it (`offboard.flight.link.mocap_input`) and forwards each fix
to the vehicle with cflib's ``cf.extpos.send_extpos(x, y, z)``: one CRTP
packet on the LOCALIZATION port, channel 0, header ``0x6C``, payload x, y,
z as little-endian float32 (m, world frame, z up; crtp.md section 7). The
Crazyflie's Kalman estimator fuses it with its IMU (with the standard
deviation of ``locSrv.extPosStdDev``), so its own ``stateEstimate`` stays
on the mocap too: what its watchdog, a ``--position vehicle`` flight and
its attitude controller rely on.

Forwarding runs on the mocap reader's thread (cflib's ``send_packet`` takes
its own lock), so a fix reaches the vehicle as soon as it arrives, at the
mocap's rate. Nothing is sent before cflib's ``connected`` (the connect
sequence is one request at a time) nor after the link closes; a fix that
is not finite is never sent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from cflib.crazyflie import Crazyflie


class ExtposForward:
    """Sends positions to one Crazyflie as external position.

    Args:
        cf: the link's cflib ``Crazyflie``.

    Attributes:
        sent: positions sent.
        held: positions not sent (before ``connected``, after closing).
    """

    def __init__(self, cf: Crazyflie) -> None:
        self._cf = cf
        self._closed = False
        self.sent = 0
        self.held = 0

    def __call__(self, position_world: Sequence[float]) -> bool:
        """Send ``position_world`` (m, world, z up); False when held or not finite."""
        x, y, z = (float(c) for c in position_world)
        if not all(math.isfinite(c) for c in (x, y, z)):
            return False
        if self._closed or not self._cf.is_connected():
            self.held += 1
            return False
        self._cf.extpos.send_extpos(x, y, z)
        self.sent += 1
        return True

    def close(self) -> None:
        """Send nothing more (before the link closes)."""
        self._closed = True
