"""The MAVLink numbers this project uses, once, from pymavlink's generated dialect.

Every value is read from ``pymavlink.dialects.v20.common`` (the constants
mavgen generates from ``common.xml``), so a number here cannot drift from
the standard; the enums only give them names and types. Modes (PX4
``custom_mode``, ``MAV_MODE_FLAG``, ``MAV_STATE``, ``MAV_LANDED_STATE``)
live in `protocol.modes`.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

from pymavlink.dialects.v20 import common as _mav


class MavCmd(IntEnum):
    """``MAV_CMD``: the commands sent or served here (COMMAND_LONG/INT)."""

    NAV_LAND = _mav.MAV_CMD_NAV_LAND
    NAV_TAKEOFF = _mav.MAV_CMD_NAV_TAKEOFF
    NAV_RETURN_TO_LAUNCH = _mav.MAV_CMD_NAV_RETURN_TO_LAUNCH
    DO_SET_MODE = _mav.MAV_CMD_DO_SET_MODE
    COMPONENT_ARM_DISARM = _mav.MAV_CMD_COMPONENT_ARM_DISARM
    GET_HOME_POSITION = _mav.MAV_CMD_GET_HOME_POSITION
    SET_MESSAGE_INTERVAL = _mav.MAV_CMD_SET_MESSAGE_INTERVAL
    REQUEST_MESSAGE = _mav.MAV_CMD_REQUEST_MESSAGE
    REQUEST_AUTOPILOT_CAPABILITIES = _mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES


class MavResult(IntEnum):
    """``MAV_RESULT``: the result of a COMMAND_ACK."""

    ACCEPTED = _mav.MAV_RESULT_ACCEPTED
    TEMPORARILY_REJECTED = _mav.MAV_RESULT_TEMPORARILY_REJECTED
    DENIED = _mav.MAV_RESULT_DENIED
    UNSUPPORTED = _mav.MAV_RESULT_UNSUPPORTED
    FAILED = _mav.MAV_RESULT_FAILED
    IN_PROGRESS = _mav.MAV_RESULT_IN_PROGRESS


class MavType(IntEnum):
    """``MAV_TYPE`` of ``HEARTBEAT.type``."""

    GENERIC = _mav.MAV_TYPE_GENERIC
    QUADROTOR = _mav.MAV_TYPE_QUADROTOR
    GCS = _mav.MAV_TYPE_GCS
    ONBOARD_CONTROLLER = _mav.MAV_TYPE_ONBOARD_CONTROLLER


class MavAutopilot(IntEnum):
    """``MAV_AUTOPILOT`` of ``HEARTBEAT.autopilot``."""

    GENERIC = _mav.MAV_AUTOPILOT_GENERIC
    ARDUPILOTMEGA = _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    INVALID = _mav.MAV_AUTOPILOT_INVALID
    PX4 = _mav.MAV_AUTOPILOT_PX4


class MavComponent(IntEnum):
    """``MAV_COMPONENT`` ids of the components in this project."""

    ALL = _mav.MAV_COMP_ID_ALL
    AUTOPILOT = _mav.MAV_COMP_ID_AUTOPILOT1
    """The vehicle's flight controller."""
    MISSION_PLANNER = _mav.MAV_COMP_ID_MISSIONPLANNER
    """A ground station (QGroundControl, MAVProxy, the tests' GCS side)."""
    ONBOARD_COMPUTER = _mav.MAV_COMP_ID_ONBOARD_COMPUTER
    """The offboard guidance process."""
    VISUAL_INERTIAL_ODOMETRY = _mav.MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY
    """Where the emulated motion capture's ODOMETRY comes from."""


class EstimatorType(IntEnum):
    """``MAV_ESTIMATOR_TYPE`` of ``ODOMETRY.estimator_type``."""

    UNKNOWN = _mav.MAV_ESTIMATOR_TYPE_UNKNOWN
    NAIVE = _mav.MAV_ESTIMATOR_TYPE_NAIVE
    VISION = _mav.MAV_ESTIMATOR_TYPE_VISION
    VIO = _mav.MAV_ESTIMATOR_TYPE_VIO
    GPS = _mav.MAV_ESTIMATOR_TYPE_GPS
    GPS_INS = _mav.MAV_ESTIMATOR_TYPE_GPS_INS
    MOCAP = _mav.MAV_ESTIMATOR_TYPE_MOCAP
    LIDAR = _mav.MAV_ESTIMATOR_TYPE_LIDAR
    AUTOPILOT = _mav.MAV_ESTIMATOR_TYPE_AUTOPILOT


class MavFrame(IntEnum):
    """``MAV_FRAME`` of ODOMETRY and local-position messages."""

    LOCAL_NED = _mav.MAV_FRAME_LOCAL_NED
    BODY_FRD = _mav.MAV_FRAME_BODY_FRD
    LOCAL_FRD = _mav.MAV_FRAME_LOCAL_FRD


class AttitudeTargetMask(IntFlag):
    """``ATTITUDE_TARGET_TYPEMASK`` bits of SET_ATTITUDE_TARGET (set = ignore).

    ``THRUST_BODY_SET`` (bit 5) is missing from pymavlink 2.4.50's dialect
    and is taken from ``common.xml``.
    """

    BODY_ROLL_RATE_IGNORE = _mav.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
    BODY_PITCH_RATE_IGNORE = _mav.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    BODY_YAW_RATE_IGNORE = _mav.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
    THRUST_BODY_SET = 32
    THROTTLE_IGNORE = _mav.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
    ATTITUDE_IGNORE = _mav.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE


TYPE_MASK_ATTITUDE = int(
    AttitudeTargetMask.BODY_ROLL_RATE_IGNORE
    | AttitudeTargetMask.BODY_PITCH_RATE_IGNORE
    | AttitudeTargetMask.BODY_YAW_RATE_IGNORE
)
"""SET_ATTITUDE_TARGET mask of an attitude + thrust setpoint (body rates ignored): 7."""

TYPE_MASK_YAW_RATE = int(
    AttitudeTargetMask.BODY_ROLL_RATE_IGNORE | AttitudeTargetMask.BODY_PITCH_RATE_IGNORE
)
"""SET_ATTITUDE_TARGET mask of roll, pitch and thrust with a body yaw rate: 3."""


class MavSeverity(IntEnum):
    """``MAV_SEVERITY`` of ``STATUSTEXT.severity`` (RFC-5424, 0 most severe)."""

    EMERGENCY = _mav.MAV_SEVERITY_EMERGENCY
    ALERT = _mav.MAV_SEVERITY_ALERT
    CRITICAL = _mav.MAV_SEVERITY_CRITICAL
    ERROR = _mav.MAV_SEVERITY_ERROR
    WARNING = _mav.MAV_SEVERITY_WARNING
    NOTICE = _mav.MAV_SEVERITY_NOTICE
    INFO = _mav.MAV_SEVERITY_INFO
    DEBUG = _mav.MAV_SEVERITY_DEBUG


class MavParamType(IntEnum):
    """``MAV_PARAM_TYPE`` of ``PARAM_VALUE.param_type`` / ``PARAM_SET.param_type``."""

    INT32 = _mav.MAV_PARAM_TYPE_INT32
    REAL32 = _mav.MAV_PARAM_TYPE_REAL32


class MavProtocolCapability(IntFlag):
    """``MAV_PROTOCOL_CAPABILITY`` bits of ``AUTOPILOT_VERSION.capabilities``."""

    MISSION_FLOAT = _mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    PARAM_FLOAT = _mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    MISSION_INT = _mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    COMMAND_INT = _mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    FTP = _mav.MAV_PROTOCOL_CAPABILITY_FTP
    SET_ATTITUDE_TARGET = _mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    MAVLINK2 = _mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2


class MavSysStatusSensor(IntFlag):
    """``MAV_SYS_STATUS_SENSOR`` bits of ``SYS_STATUS.onboard_control_sensors_*``."""

    GYRO_3D = _mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    ACCEL_3D = _mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    ANGULAR_RATE_CONTROL = _mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    ATTITUDE_STABILIZATION = _mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    MOTOR_OUTPUTS = _mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    GEOFENCE = _mav.MAV_SYS_STATUS_GEOFENCE
    BATTERY = _mav.MAV_SYS_STATUS_SENSOR_BATTERY
    PREARM_CHECK = _mav.MAV_SYS_STATUS_PREARM_CHECK


class MavMessageId(IntEnum):
    """MAVLink message ids (``MAVLINK_MSG_ID_*``) named where a number is sent.

    As the targets of ``SET_MESSAGE_INTERVAL`` and ``REQUEST_MESSAGE``
    (``param1``) and in the telemetry stream table.
    """

    HEARTBEAT = _mav.MAVLINK_MSG_ID_HEARTBEAT
    SYS_STATUS = _mav.MAVLINK_MSG_ID_SYS_STATUS
    PARAM_SET = _mav.MAVLINK_MSG_ID_PARAM_SET
    ATTITUDE = _mav.MAVLINK_MSG_ID_ATTITUDE
    ATTITUDE_QUATERNION = _mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION
    LOCAL_POSITION_NED = _mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED
    COMMAND_INT = _mav.MAVLINK_MSG_ID_COMMAND_INT
    COMMAND_LONG = _mav.MAVLINK_MSG_ID_COMMAND_LONG
    SET_ATTITUDE_TARGET = _mav.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET
    ATTITUDE_TARGET = _mav.MAVLINK_MSG_ID_ATTITUDE_TARGET
    BATTERY_STATUS = _mav.MAVLINK_MSG_ID_BATTERY_STATUS
    AUTOPILOT_VERSION = _mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION
    HOME_POSITION = _mav.MAVLINK_MSG_ID_HOME_POSITION
    EXTENDED_SYS_STATE = _mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
