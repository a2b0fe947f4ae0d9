"""CRTP, the Crazyflie's own radio protocol, as both processes may need it.

Pure: no sockets, no threads. ``packet`` (the header byte and the payload),
``ports`` (port, channel and command numbers), ``types`` (the log and param
type codes with their struct formats), ``toc`` (table-of-contents v2
replies and their CRC) and ``payloads`` (the fixed layouts: the legacy
setpoint, external position and pose, log data, the link magic). Facts
from ``shared/notes/crtp.md``, checked against cflib 0.1.34.
"""
