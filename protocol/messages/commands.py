"""Commands and requests: the command protocol, missions, streams, MAVFTP."""

from dataclasses import dataclass
from typing import ClassVar

from protocol.messages.base import BaseMessage, Blob, wire_map


@dataclass(frozen=True, kw_only=True)
class CommandLong(BaseMessage):
    """COMMAND_LONG (#76): a command with seven float parameters.

    Attributes:
        target_system: Target sysid.
        target_component: Target compid.
        command: MAV_CMD (400 arm/disarm, 176 set mode, 512 request message).
        confirmation: 0 first, incremented on each retry.
        param1: Command parameter 1 (meaning per MAV_CMD).
        param2: Command parameter 2.
        param3: Command parameter 3.
        param4: Command parameter 4.
        param5: Command parameter 5.
        param6: Command parameter 6.
        param7: Command parameter 7.
    """

    mavlink_name: ClassVar[str] = "COMMAND_LONG"
    target_system: int
    target_component: int
    command: int
    confirmation: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    param5: float = 0.0
    param6: float = 0.0
    param7: float = 0.0


@dataclass(frozen=True, kw_only=True)
class CommandInt(BaseMessage):
    """COMMAND_INT (#75): a command with a frame and integer x, y.

    Attributes:
        target_system: Target sysid.
        target_component: Target compid.
        frame: MAV_FRAME of x, y, z.
        command: MAV_CMD.
        current: Unused by the command protocol (0).
        autocontinue: Unused by the command protocol (0).
        param1: Command parameter 1.
        param2: Command parameter 2.
        param3: Command parameter 3.
        param4: Command parameter 4.
        x: Latitude [degE7] or local x [m * 1e4], per frame.
        y: Longitude [degE7] or local y [m * 1e4], per frame.
        z: Altitude or local z [m], per frame.
    """

    mavlink_name: ClassVar[str] = "COMMAND_INT"
    target_system: int
    target_component: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0


@dataclass(frozen=True, kw_only=True)
class CommandAck(BaseMessage):
    """COMMAND_ACK (#77): the one final answer to every command.

    Attributes:
        command: The MAV_CMD acknowledged.
        result: MAV_RESULT (0 accepted, 1 temporarily rejected, 2 denied,
            3 unsupported, 4 failed, 5 in progress, ...).
        progress: Progress [%] while IN_PROGRESS, 255 if unknown.
        result_param2: Command-specific additional result.
        target_system: The requester's sysid (MAVSDK drops other non-zero ids).
        target_component: The requester's compid.
    """

    mavlink_name: ClassVar[str] = "COMMAND_ACK"
    command: int
    result: int
    progress: int = 0
    result_param2: int = 0
    target_system: int = 0
    target_component: int = 0


@dataclass(frozen=True, kw_only=True)
class MissionRequestList(BaseMessage):
    """MISSION_REQUEST_LIST (#43): ask how many mission items there are.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        mission_type: MAV_MISSION_TYPE (0 mission).
    """

    mavlink_name: ClassVar[str] = "MISSION_REQUEST_LIST"
    target_system: int
    target_component: int
    mission_type: int = 0


@dataclass(frozen=True, kw_only=True)
class MissionCount(BaseMessage):
    """MISSION_COUNT (#44): number of mission items (no opaque_id here).

    Attributes:
        target_system: Requester sysid.
        target_component: Requester compid.
        count: Number of items.
        mission_type: MAV_MISSION_TYPE (0 mission).
    """

    mavlink_name: ClassVar[str] = "MISSION_COUNT"
    target_system: int
    target_component: int
    count: int
    mission_type: int = 0


@dataclass(frozen=True, kw_only=True)
class FileTransferProtocol(BaseMessage):
    """FILE_TRANSFER_PROTOCOL (#110): one MAVFTP packet.

    Attributes:
        target_network: Network id (0 for the local network).
        target_system: Target sysid.
        target_component: Target compid.
        payload: MAVFTP packet, zero-padded to 251 bytes (opcode 129 = NAK).
    """

    mavlink_name: ClassVar[str] = "FILE_TRANSFER_PROTOCOL"
    wire_fields = wire_map(payload=Blob(251))
    target_network: int = 0
    target_system: int
    target_component: int
    payload: bytes


@dataclass(frozen=True, kw_only=True)
class RequestDataStream(BaseMessage):
    """REQUEST_DATA_STREAM (#66): legacy stream-rate request (MAVProxy).

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        req_stream_id: MAV_DATA_STREAM (0 all).
        req_message_rate: Requested rate [Hz].
        start_stop: 1 start, 0 stop.
    """

    mavlink_name: ClassVar[str] = "REQUEST_DATA_STREAM"
    target_system: int
    target_component: int
    req_stream_id: int
    req_message_rate: int
    start_stop: int
