"""The vehicle's CRTP behaviour: datagrams in, datagrams out, refusals counted.

`CrtpServer` is pure, like `sitl.px4.server.VehicleServer`: the endpoint
moves the bytes. Each datagram is one packet (`protocol.crtp.packet`); it
goes to its port's service:

| port | served by |
|---|---|
| 15 LINKCTRL | `sitl.crtp.link` (echo, source; sink and null dropped) |
| 13 PLATFORM | `sitl.crtp.platform` (protocol version 12, versions, commands) |
| 5 LOGGING | `sitl.crtp.log` (TOC v2, blocks, data pushed by `due`) |
| 2 PARAM | `sitl.crtp.param` (TOC v2, read, write, set by name) |
| 4 MEM | `sitl.crtp.memory` (no memories) |
| 3 COMMANDER, 7 COMMANDER_GENERIC | `sitl.crtp.commander` (legacy setpoint; stop) |
| 6 LOCALIZATION | `sitl.crtp.localization` (external position, pose: fused) |

Not served, counted as ``crtp_unsupported``: 0 CONSOLE from the client, 8
SETPOINT_HL, 9 SUPERVISOR, and the parts each module names. Ports no
firmware has (1, 10, 11, 12, 14) are ``crtp_unknown_port``. Every refusal
is counted in ``rejected`` by reason (`REASONS`), which the runner merges
with the MAVLink counters (`sitl.px4.rejections`); nothing refused ever
reaches the commander.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket, decode_packet
from protocol.crtp.ports import Port
from sitl.crtp.commander import handle_commander, handle_generic
from sitl.crtp.link import handle_link
from sitl.crtp.localization import Fuse, LocalizationService
from sitl.crtp.log import LogService
from sitl.crtp.log_variables import EstimateSource, LogInputs, log_variables
from sitl.crtp.memory import handle_memory
from sitl.crtp.param import ParamService
from sitl.crtp.param_table import param_entries
from sitl.crtp.platform import handle_platform
from sitl.crtp.refusal import Refused
from sitl.vehicle import Vehicle

REASONS = {
    "crtp_empty": "a CRTP datagram of 0 bytes",
    "crtp_oversize": "a CRTP datagram over 31 bytes",
    "crtp_unknown_port": "a CRTP port no firmware has",
    "crtp_unknown_channel": "a CRTP channel the port does not have",
    "crtp_unsupported": "a CRTP service the emulator does not serve",
    "crtp_malformed": "a CRTP payload of the wrong layout",
    "crtp_unknown_id": "a CRTP TOC, param or memory id that does not exist",
    "crtp_setpoint": "a CRTP setpoint with NaN or infinite fields",
    "crtp_position": "a CRTP external position with NaN or infinite fields",
    "crtp_param_read_only": "a CRTP write to a read-only parameter",
    "crtp_param_refused": "a CRTP parameter value the emulator cannot honour",
    "crtp_internal_error": "a CRTP packet a handler failed on",
}
"""Every reason ``CrtpServer.rejected`` counts, and what it means."""

Handler = Callable[["CrtpServer", CrtpPacket, float], list[CrtpPacket]]


class CrtpServer:
    """Answers, setpoints and log data of one emulated Crazyflie over CRTP."""

    def __init__(
        self,
        vehicle: Vehicle,
        estimate: EstimateSource,
        owns_motors: bool = False,
        fuse: Fuse | None = None,
    ) -> None:
        """Serve ``vehicle``.

        Args:
            vehicle: the emulated vehicle (setpoints in, state out).
            estimate: the vehicle's own estimate at a vehicle time, the one
                MAVLink's ``LOCAL_POSITION_NED`` reports
                (``VehicleServer.snapshot``); ``stateEstimate.*`` read it.
            owns_motors: CRTP is the vehicle's only face (``--link none``),
                so ``stabilizer.stop`` may switch the motors.
            fuse: takes external positions into the vehicle's estimate
                (`sitl.crtp.localization`); None: recorded only.
        """
        self.vehicle = vehicle
        self.rejected: Counter[str] = Counter()
        self.setpoints = 0
        """Setpoints given to the commander (legacy and stop)."""
        self.log = LogService(
            log_variables(), lambda now: LogInputs(vehicle, estimate(now))
        )
        self.param = ParamService(param_entries(vehicle, owns_motors))
        if self.log.crc == self.param.crc:  # cflib's cache keys on the CRC alone
            raise ValueError(
                f"log and param TOC CRC {self.log.crc:#010x}: expected two"
            )
        self.localization = LocalizationService(fuse)

    def handle(self, datagram: bytes, now: float) -> list[bytes]:
        """The datagrams answering one datagram at vehicle time ``now`` (s)."""
        try:
            pk = decode_packet(datagram)
            if pk.is_null:
                return []
            replies = self._dispatch(pk, now)
        except Refused as refused:
            self.rejected[refused.reason] += 1
            replies = refused.replies
        except CrtpError as exc:
            self.rejected[exc.reason] += 1
            return []
        except Exception:  # a handler's bug must not stop the vehicle
            self.rejected["crtp_internal_error"] += 1
            return []
        return [r.to_bytes() for r in replies]

    def _dispatch(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        try:
            port = Port(pk.port)
        except ValueError:
            text = f"port {pk.port}: no firmware has it"
            raise CrtpError("crtp_unknown_port", text) from None
        handler = self._HANDLERS.get(port)
        if handler is None:
            raise CrtpError("crtp_unsupported", f"port {port.name}: not served")
        return handler(self, pk, now)

    def _link(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        return handle_link(pk)

    def _platform(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        return handle_platform(pk)

    def _log(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        return self.log.handle(pk, now)

    def _param(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        return self.param.handle(pk, now)

    def _memory(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        return handle_memory(pk)

    def _commander(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        out = handle_commander(self.vehicle, pk)
        self.setpoints += 1
        return out

    def _generic(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        out = handle_generic(self.vehicle, pk)
        self.setpoints += 1
        return out

    def _localization(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        return self.localization.handle(pk, now)

    _HANDLERS: dict[Port, Handler] = {
        Port.LINKCTRL: _link,
        Port.PLATFORM: _platform,
        Port.LOGGING: _log,
        Port.PARAM: _param,
        Port.MEM: _memory,
        Port.COMMANDER: _commander,
        Port.COMMANDER_GENERIC: _generic,
        Port.LOCALIZATION: _localization,
    }

    def due(self, now: float, link_silence_s: float) -> list[bytes]:
        """The log data due at vehicle time ``now`` (`LogService.due`)."""
        return [pk.to_bytes() for pk in self.log.due(now, link_silence_s)]

    def next_event(self) -> float:
        """Vehicle time of the next log sample (inf when none runs)."""
        return self.log.next_event()
