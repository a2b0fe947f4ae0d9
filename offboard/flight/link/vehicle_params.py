"""Reading the vehicle's parameters: PARAM_REQUEST_READ until answered, or an outcome.

``--vehicle px4`` takes the thrust at hover and the attitude gains from
the vehicle (`offboard.vehicle.px4`). Each parameter is asked for by name
and asked again every `offboard.flight.session.RETRY_S` (0.5 vehicle s)
until its PARAM_VALUE arrives (`offboard.flight.link.vehicle_state` keeps the
values heard); what has not been answered within ``timeout_s`` ends the
flight before anything else is sent, as `Outcome.VEHICLE_PARAMS_FAILED`
with the names missing and how often they were asked for.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

from offboard.flight.link.vehicle_link import VehicleLink
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.session import RETRY_S, Session


def read_params(
    session: Session, names: Sequence[str], timeout_s: float
) -> dict[str, float]:
    """The values of ``names``, asked for until answered (vehicle s).

    Args:
        session: the flight's, connected (the vehicle known).
        names: the parameters, by their ids (16 characters at most).
        timeout_s: how long to wait for the last answer, vehicle s.

    Returns:
        Name -> value, as the vehicle answered (REAL32 values).

    Raises:
        FlightEnded: VEHICLE_PARAMS_FAILED naming the unanswered ones; or a
            fault of the session (telemetry lost).
    """
    link = session.vehicle
    assert isinstance(link, VehicleLink)  # PX4 parameters are MAVLink
    state = link.state
    asked: Counter[str] = Counter()
    next_ask = dict.fromkeys(names, -float("inf"))

    def answered(t: float) -> bool:
        missing = [n for n in names if n not in state.params]
        for name in missing:
            if t >= next_ask[name]:
                link.send_param_read(name)
                asked[name] += 1
                next_ask[name] = t + RETRY_S
        return not missing

    session.tick_until(answered, timeout_s, None, "")
    missing = [n for n in names if n not in state.params]
    if missing:
        times = ", ".join(f"{n} {asked[n]}x" for n in missing)
        raise FlightEnded(
            Outcome.VEHICLE_PARAMS_FAILED,
            f"no PARAM_VALUE for {', '.join(missing)} within {timeout_s:g} s "
            f"(PARAM_REQUEST_READ sent {times}); --vehicle px4 needs them",
        )
    return {n: state.params[n] for n in names}
