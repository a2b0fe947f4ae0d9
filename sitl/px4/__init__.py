"""The vehicle's PX4-style MAVLink face: what a ground station or SDK sees.

``server`` (answers, commands and streams of one vehicle), ``telemetry``
(messages from the vehicle's state, world/FLU -> NED/FRD), ``setpoint_bridge``
(SET_ATTITUDE_TARGET -> the Crazyflie's legacy setpoint), ``state_machine``
(arming, PX4 modes, the offboard-loss failsafe), ``autopilot`` (the HOLD and
LAND position controller), ``params`` (the parameter table) and
``rejections`` (what was refused, reported without flooding). Pure: messages
and vehicle time in, messages out; the runner moves the bytes.
"""
