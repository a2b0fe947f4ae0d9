"""The vehicle flown: its model (mass, thrust limits, thrust model, attitude lag).

``model`` (`VehicleModel`), ``thrust_model`` (the `ThrustModel` protocol
every force-to-thrust conversion satisfies, and the linear
fraction-of-hover model), ``file`` (vehicle files: TOML, the format in
``docs/vehicles.md``), ``px4`` (the model of a PX4 vehicle from its own
parameters), and ``shipped/`` (``cf1-2014``, ``cf21``). Pure data and
arithmetic: no I/O beyond reading a file, no MAVLink.
"""
