"""The world the emulated vehicles fly in, and what watches them.

``dynamics`` (the 6-DOF rigid body, motor lag and ground plane),
``wind`` (steady wind and gusts), ``contact`` (two vehicles touching) and
``mocap`` (the motion-capture system: noisy, late, lossy position samples).
Pure: no MAVLink, no sockets.
"""
