"""The emulated Crazyflie's own radio protocol (CRTP) over UDP, as cflib sees it.

One module per service, each pure (packets in, packets out): ``link``
(echo, source, sink, null), ``platform`` (protocol version 12),
``memory`` (no memories), ``console`` (text to the client), ``log`` and
``log_variables`` (TOC v2, log blocks, the variables in firmware units),
``param`` and ``param_table`` (TOC v2, read, write, set by name; the
controller's real gains), ``commander`` (the legacy setpoint into the
vehicle's commander, the one the MAVLink bridge feeds), ``localization``
(external position and pose). ``server`` dispatches datagrams to them and
counts what it refuses (``refusal``: a refusal that is still answered);
``transport`` is the one UDP socket, ``endpoint``
joins the two for the runner, and ``no_mavlink`` stands in for the
MAVLink link when the vehicle speaks CRTP only (``--link none``).
"""
