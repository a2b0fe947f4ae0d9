"""One flight of one vehicle: the session that turns a flight plan into setpoints.

``runner`` (the phases: connect, preflight, arm, fly, disarm; faults end in
an `Outcome`), ``session`` (the setpoint tick loop on the vehicle's clock
and the fault checks), ``vehicle_link`` (heartbeat, commands and setpoints
out, telemetry in), ``vehicle_state`` and ``vehicle_clock`` (what the
telemetry says, believed only when believable; ``rejections`` counts the
rest), ``position_source`` (``--position``: the streams of position fixes
and the rules of the choice among them), ``source_choice`` (the
preflight's choice, measured and tuned to), ``vehicle_params`` (parameters read from the
vehicle, ``--vehicle px4``), ``landing`` (a landing planned in a worker
thread), ``takeover`` (a vehicle found flying is landed), ``member`` (a
swarm member's part), ``config``, ``outcome`` and ``summary``
(`FlightSummary`).
"""
