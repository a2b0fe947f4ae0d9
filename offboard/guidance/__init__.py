"""From a reference and an estimate to an attitude + thrust setpoint (thesis ch. 3).

``estimation`` (the velocity observer on position fixes), ``source_tuning``
(its settings from a source's measured rate, latency and spread),
``tracking`` (PID + feed-forward, limited to the vehicle's envelope),
``attitude`` (thrust vector + yaw to an attitude, eqs. 3.17, 3.20),
``thrust_map`` (newtons to the Crazyflie thrust command, eq. 3.11; its
offline fitting in ``thrust_map_fit``), ``vehicle_thrust`` (a vehicle
model's thrust model: its map, or linear), ``step`` (the four in order: one
`Setpoint`), ``tracking_error`` (running RMS and max). Pure: no I/O, time
is passed in.
"""
