"""The MAVLink layer shared by ``offboard/`` and ``sitl/``.

Frames, quaternion and thrust conventions, the message subset and link
handling live here, once (issue 3).
"""
