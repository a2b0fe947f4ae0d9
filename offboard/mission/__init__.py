"""What is asked: missions and swarms as frozen, validated values, and their files.

``model`` (`Mission`, `VehicleLimits`, waypoints, corridors, `TimeMode`),
``obstacles`` (keep-out boxes and cylinders), ``file`` (the mission TOML
format and the shipped missions in ``shipped/``), ``swarm`` and
``swarm_file`` (several vehicles sharing a room and a clock),
``vehicle_check`` (the mission's ``[vehicle]`` against the vehicle flown).
"""
