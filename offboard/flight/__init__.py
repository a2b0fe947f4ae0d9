"""One flight of one vehicle: the session that turns a flight plan into setpoints.

``runner`` (the phases: connect, preflight, arm, fly, disarm; faults end in
an `Outcome`), ``flown_vehicle`` (the vehicle's model, from a file or a
PX4 vehicle's parameters, and the guidance built on it), ``session`` (the
setpoint tick loop on the vehicle's clock and the fault checks),
``position_source`` (``--position``: the streams of
position fixes and the rules of the choice among them), ``source_choice``
(the preflight's choice, measured and tuned to), ``mission_planning`` (the
flight's plans, each failure a named outcome), ``landing`` (a landing
planned in a worker thread), ``takeover`` (a vehicle found flying is
landed), ``member`` (a swarm member's part), ``flight_metadata`` (what the
recording says of the flight), ``config``, ``outcome`` and ``summary``
(`FlightSummary`).

``link`` is how a flight talks to its vehicle: the `Link` interface, MAVLink
(``vehicle_link``, ``mavlink_phases``, ``vehicle_params``) or CRTP through
cflib (``crtp_link``, ``crtp_phases``, ``crtp_telemetry``,
``legacy_setpoint``, ``extpos_forward``), chosen from the URL
(``link_choice``), and what the telemetry says (``vehicle_state``,
``vehicle_clock``; ``rejections`` counts what is not believed).
"""
