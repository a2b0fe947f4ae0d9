"""The world the emulated vehicles fly in, and what watches them.

``dynamics`` (the 6-DOF rigid body, motor lag and ground plane),
``wind`` (steady wind and gusts), ``contact`` (two vehicles touching),
``mocap`` (the motion-capture system: noisy, late, lossy position samples)
and ``estimate`` (the vehicle's own state estimate, the one every protocol
reports: the true state, late and noisy).
Pure: no MAVLink, no sockets.
"""
