"""Tracking gains derived from the vehicle's lags, not tuned per airframe.

Each world axis of the tracking loop is a double integrator (commanded
specific force to position) behind the vehicle's own response: the thrust
direction follows the attitude loop (horizontally), the thrust magnitude
follows the motors (vertically). Modelled as a first-order lag ``tau``
and a pure delay ``T`` (link, motion capture, half a setpoint period), the
loop with the controller ``C(s) = kp + kd s + ki / s`` is

    L(s) = C(s) e^(-s T) / ((tau s + 1) s^2).

The gains are the fastest of one family that keeps a phase margin of
`PHASE_MARGIN_DEG` on that loop: ``kp = w^2``, ``kd = 2 w`` (a critically
damped double integrator at ``w`` rad/s) and ``ki = INTEGRAL_RATIO w^3``
(the integral's zero a decade below ``w``'s corner, so it costs a few
degrees). `design_axis` searches ``w`` by bisection on the margin,
computed on a frequency grid (`phase_margin_deg`).

Horizontally the feedback is led by the attitude lag
(`offboard.guidance.tracking.LeadFilter`), which leaves
``LEAD_RATIO * attitude_lag_s``; vertically the motors' lag
(`offboard.vehicle.model.VehicleModel.thrust_lag_s`) is used as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard.guidance.tracking import LEAD_RATIO, TrackingGains
from offboard.vehicle.model import VehicleModel

PHASE_MARGIN_DEG = 30.0
"""The phase margin every axis keeps on the model, deg. The model is not
conservative: the emulated attitude loops lag 20-30 ms more than the
first-order lag (`VehicleModel.attitude_delay_s`, counted by the feed-forward
only), so less is flown. Chosen in flight, in the emulator with every realism
effect (table_4_2, 5 % thrust-map error, 1 mm / 10 ms mocap): 45 deg gave
3.0 / 2.1 cm RMS (cf1-2014 / cf21), 35 deg 2.1 / 1.2, 30 deg 1.8 / 1.0, 25
deg no better than 30; the attitude delay added to the model's (softer
gains) flew cf1-2014 at 2.2 cm."""
INTEGRAL_RATIO = 0.1
"""``ki = INTEGRAL_RATIO w^3``: the integral's zero at a tenth of ``w``."""
DELAY_S = 0.03
"""The loop's pure delay, s: half a 100 Hz setpoint period, a few ms of link
and about 10 ms of motion capture (the lab's, crazyflie.md §14.6) with margin."""
LAB_LATENCY_S = 0.02
"""A position fix this late on arrival (mocap processing and the link, one
way) is what `DELAY_S` covers ..."""
LAB_INTERVAL_S = 0.01
"""... at this interval between fixes (100 Hz) ..."""
LAB_ROUND_TRIP_S = 0.005
"""... over a link with this round trip (a few ms of WiFi or USB both ways)."""
INTEGRAL_LIMIT_G = 0.2
"""The integral's least reach, as a share of gravity (a 20 % thrust-map
error); a vehicle with a thrust uncertainty u gets ``0.1 + 2 u`` if that is
more (cf1-2014, u = 0.1: 0.3 g, an uncompensated cell down to 3.6 V under
load with a 5 % map error needs 23 %)."""
_W = np.logspace(-2, 3, 4000)
"""The frequencies the margin is computed on, rad/s."""


@dataclass(frozen=True)
class AxisDesign:
    """The gains of one axis and the margin they keep.

    Attributes:
        omega: the design frequency ``w``, rad/s.
        kp: 1/s^2. kd: 1/s. ki: 1/s^3.
        phase_margin_deg: the margin on the modelled loop, deg.
        crossover: where ``|L| = 1``, rad/s.
    """

    omega: float
    kp: float
    kd: float
    ki: float
    phase_margin_deg: float
    crossover: float


def loop_response(
    kp: float, kd: float, ki: float, lag_s: float, delay_s: float, w: np.ndarray
) -> np.ndarray:
    """``L(jw)`` of one axis (module docstring), complex, shape of ``w``."""
    s = 1j * w
    return (kp + kd * s + ki / s) * np.exp(-s * delay_s) / ((lag_s * s + 1) * s**2)


def phase_margin_deg(
    kp: float, kd: float, ki: float, lag_s: float, delay_s: float
) -> tuple[float, float]:
    """The phase margin (deg) and the crossover (rad/s) of one axis's loop.

    The crossover is the highest frequency where ``|L|`` falls through 1;
    the margin is 180 deg plus the phase there, summed term by term (no
    unwrapping): ``atan2(kd w - ki / w, kp) - w T - atan(w tau) - 180 deg``.
    """
    L = loop_response(kp, kd, ki, lag_s, delay_s, _W)
    above = np.abs(L) >= 1.0
    k = int(np.flatnonzero(above)[-1]) if above.any() else 0
    w = float(_W[k])
    margin = math.atan2(kd * w - ki / w, kp) - w * delay_s - math.atan(w * lag_s)
    return math.degrees(margin), w


def _family(w: float) -> tuple[float, float, float]:
    return w * w, 2.0 * w, INTEGRAL_RATIO * w**3


def design_axis(lag_s: float, delay_s: float = DELAY_S) -> AxisDesign:
    """The fastest gains of the family that keep `PHASE_MARGIN_DEG`.

    Args:
        lag_s: the first-order lag the axis sees, s (>= 0).
        delay_s: the loop's delay, s (>= 0; ``lag_s + delay_s > 0``).

    Raises:
        ValueError: a negative lag or delay, or neither positive.
    """
    if not (lag_s >= 0 and delay_s >= 0 and lag_s + delay_s > 0):
        raise ValueError(
            f"lag_s = {lag_s!r}, delay_s = {delay_s!r}: expected >= 0, not both 0"
        )
    lo, hi = 0.05, 200.0  # the margin falls as w rises: bisect on it
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if phase_margin_deg(*_family(mid), lag_s, delay_s)[0] >= PHASE_MARGIN_DEG:
            lo = mid
        else:
            hi = mid
    kp, kd, ki = _family(lo)
    pm, wc = phase_margin_deg(kp, kd, ki, lag_s, delay_s)
    return AxisDesign(lo, kp, kd, ki, pm, wc)


def loop_delay_s(
    latency_s: float, interval_s: float, round_trip_s: float | None = None
) -> float:
    """The loop's delay for a position source measured in flight conditions, s.

    `DELAY_S`, plus what the fixes and the setpoints spend beyond the lab's
    (`LAB_LATENCY_S`, `LAB_ROUND_TRIP_S`), plus half of what the fixes come
    further apart than `LAB_INTERVAL_S`: a slow or laggy link gets softer
    gains rather than a loop without margin (a 20 ms link each way with
    20 % loss diverged on the lab's gains).

    The guidance clock follows the fixes' stamps, so a fix's latency holds
    what the source spends before stamping (motion capture) but not the way
    down the link; the measured round trip holds both ways of the link.
    Without one (a link that does not answer TIMESYNC), the way down is
    taken as long as the latency beyond the lab's, and the way up too.

    Args:
        latency_s: median fix latency, arrival minus stamp, s (>= 0).
        interval_s: median interval between fixes, s (> 0).
        round_trip_s: the link's round trip, vehicle s (a high percentile),
            or None if unmeasured.
    """
    if round_trip_s is None:
        extra = 2.0 * max(latency_s - LAB_LATENCY_S, 0.0)
    else:
        lab = LAB_LATENCY_S + LAB_ROUND_TRIP_S
        extra = max(latency_s + round_trip_s - lab, 0.0)
    return DELAY_S + extra + 0.5 * max(interval_s - LAB_INTERVAL_S, 0.0)


def vehicle_gains(vehicle: VehicleModel, delay_s: float = DELAY_S) -> TrackingGains:
    """Tracking gains for ``vehicle``, the integral on every axis.

    Horizontally from its attitude lag, vertically from its motors' lag,
    each as the lead filter leaves it (``LEAD_RATIO`` of the lag).
    """
    h = design_axis(LEAD_RATIO * vehicle.attitude_lag_s, delay_s)
    z = design_axis(LEAD_RATIO * vehicle.thrust_lag_s, delay_s)
    return TrackingGains(
        kp=np.array([h.kp, h.kp, z.kp]),
        kd=np.array([h.kd, h.kd, z.kd]),
        ki=np.array([h.ki, h.ki, z.ki]),
        integral_axes="all",
        integral_limit=max(INTEGRAL_LIMIT_G, 0.1 + 2 * vehicle.thrust_uncertainty)
        * 9.81,
    )
