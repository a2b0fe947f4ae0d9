"""The emulated Crazyflie firmware: what runs on the vehicle's own MCU.

``commander`` (the legacy RPYT setpoint, thrust rules, watchdog and tumble
check), ``attitude_controller`` and ``pid`` (the angle and rate loops),
``mixer`` (power distribution onto the four motors) and ``thrust_map``
(motor command -> thrust and yaw torque). Pure: no MAVLink, no sockets;
`sitl.vehicle` runs it tick by tick.
"""
