"""Software-in-the-loop Crazyflie emulator that speaks MAVLink (and CRTP).

It shares nothing with ``offboard/`` but ``protocol/`` and the wire.

The process: ``cli`` (the ``sitl`` command, with ``fault_cli`` and
``fleet_cli`` for its fault and fleet options), ``runner`` (one vehicle's
loop on one link), ``fleet`` (several vehicles on one clock), ``vehicle``
(firmware + physics in 1 ms ticks), ``clock`` (vehicle time against wall
time) and ``profile`` (the shipped vehicles, ``profiles/*.toml``). Inside:

- `sitl.firmware`: the emulated Crazyflie firmware;
- `sitl.physics`: the rigid body, wind, contact and motion capture;
- `sitl.px4`: the PX4-style MAVLink face (server, telemetry, modes);
- `sitl.crtp`: the Crazyflie's own face, CRTP over UDP for cflib (``--crtp``);
- `sitl.link`: the emulator's own impaired radio link.
"""
