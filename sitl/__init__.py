"""Software-in-the-loop Crazyflie emulator that speaks MAVLink.

It shares nothing with ``offboard/`` but ``protocol/`` and the wire.
"""
