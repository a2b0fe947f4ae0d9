"""The parameter protocol: read one, read all, the value, set one."""

from dataclasses import dataclass
from typing import ClassVar

from protocol.messages.base import BaseMessage, Text, wire_map


@dataclass(frozen=True, kw_only=True)
class ParamRequestRead(BaseMessage):
    """PARAM_REQUEST_READ (#20): read one parameter by id or index.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        param_id: Parameter name (≤ 16 ASCII characters), used if index is -1.
        param_index: Parameter index, or -1 to use param_id.
    """

    mavlink_name: ClassVar[str] = "PARAM_REQUEST_READ"
    wire_fields = wire_map(param_id=Text(16))
    target_system: int
    target_component: int
    param_id: str = ""
    param_index: int = -1


@dataclass(frozen=True, kw_only=True)
class ParamRequestList(BaseMessage):
    """PARAM_REQUEST_LIST (#21): ask for every parameter.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
    """

    mavlink_name: ClassVar[str] = "PARAM_REQUEST_LIST"
    target_system: int
    target_component: int


@dataclass(frozen=True, kw_only=True)
class ParamValue(BaseMessage):
    """PARAM_VALUE (#22): one parameter, sent on request or after a set.

    Attributes:
        param_id: Parameter name (≤ 16 ASCII characters).
        param_value: Value as float32 (PX4 packs INT32 bytewise in it).
        param_type: MAV_PARAM_TYPE.
        param_count: Total number of parameters.
        param_index: Index of this parameter.
    """

    mavlink_name: ClassVar[str] = "PARAM_VALUE"
    wire_fields = wire_map(param_id=Text(16))
    param_id: str
    param_value: float
    param_type: int
    param_count: int
    param_index: int


@dataclass(frozen=True, kw_only=True)
class ParamSet(BaseMessage):
    """PARAM_SET (#23): set one parameter; answered by PARAM_VALUE.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        param_id: Parameter name (≤ 16 ASCII characters).
        param_value: New value as float32.
        param_type: MAV_PARAM_TYPE.
    """

    mavlink_name: ClassVar[str] = "PARAM_SET"
    wire_fields = wire_map(param_id=Text(16))
    target_system: int
    target_component: int
    param_id: str
    param_value: float
    param_type: int
