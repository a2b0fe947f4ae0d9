"""Free loopback ports, for the processes the tools and the tests start.

A child process that must listen on (or send to) a port known in advance
gets one the kernel has just found free: bind port 0, read the port, close.
Imported as ``ports`` by the tools (``tools/`` is their ``sys.path[0]``) and
by the tests (pytest's ``pythonpath``).
"""

from __future__ import annotations

import socket


def _free_port(kind: socket.SocketKind, host: str) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port free on ``host`` right now (a MAVLink link's)."""
    return _free_port(socket.SOCK_DGRAM, host)


def free_tcp_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` right now (a viewer's, a gRPC server's)."""
    return _free_port(socket.SOCK_STREAM, host)
