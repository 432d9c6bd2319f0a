from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ProtocolVersion(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    PROTOCOL_VERSION_UNSPECIFIED: _ClassVar[ProtocolVersion]
    PROTOCOL_VERSION_CURRENT: _ClassVar[ProtocolVersion]

class Status(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    STATUS_UNSPECIFIED: _ClassVar[Status]
    STATUS_DEADLINE_MISSED: _ClassVar[Status]
    STATUS_NOT_CONVERGED: _ClassVar[Status]
    STATUS_UNREACHABLE: _ClassVar[Status]
    STATUS_AT_BOUND: _ClassVar[Status]
    STATUS_INVALID_TARGET: _ClassVar[Status]
    STATUS_UNSUPPORTED_VERSION: _ClassVar[Status]
    STATUS_UNKNOWN_ROBOT: _ClassVar[Status]
    STATUS_DECODE_ERROR: _ClassVar[Status]
    STATUS_STALE: _ClassVar[Status]
    STATUS_SUPERSEDED: _ClassVar[Status]
    STATUS_INTERNAL_ERROR: _ClassVar[Status]
    STATUS_OK: _ClassVar[Status]
    STATUS_LIMITED: _ClassVar[Status]
    STATUS_SEARCHING: _ClassVar[Status]
    STATUS_BUSY: _ClassVar[Status]
    STATUS_TOO_LARGE: _ClassVar[Status]
    STATUS_EXPIRED: _ClassVar[Status]
PROTOCOL_VERSION_UNSPECIFIED: ProtocolVersion
PROTOCOL_VERSION_CURRENT: ProtocolVersion
STATUS_UNSPECIFIED: Status
STATUS_DEADLINE_MISSED: Status
STATUS_NOT_CONVERGED: Status
STATUS_UNREACHABLE: Status
STATUS_AT_BOUND: Status
STATUS_INVALID_TARGET: Status
STATUS_UNSUPPORTED_VERSION: Status
STATUS_UNKNOWN_ROBOT: Status
STATUS_DECODE_ERROR: Status
STATUS_STALE: Status
STATUS_SUPERSEDED: Status
STATUS_INTERNAL_ERROR: Status
STATUS_OK: Status
STATUS_LIMITED: Status
STATUS_SEARCHING: Status
STATUS_BUSY: Status
STATUS_TOO_LARGE: Status
STATUS_EXPIRED: Status

class Target(_message.Message):
    __slots__ = ("protocol_version", "robot_id", "sequence", "client_send_time_ns", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz", "client_id", "max_age_ms")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROBOT_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_SEND_TIME_NS_FIELD_NUMBER: _ClassVar[int]
    X_MM_FIELD_NUMBER: _ClassVar[int]
    Y_MM_FIELD_NUMBER: _ClassVar[int]
    Z_MM_FIELD_NUMBER: _ClassVar[int]
    QW_FIELD_NUMBER: _ClassVar[int]
    QX_FIELD_NUMBER: _ClassVar[int]
    QY_FIELD_NUMBER: _ClassVar[int]
    QZ_FIELD_NUMBER: _ClassVar[int]
    CLIENT_ID_FIELD_NUMBER: _ClassVar[int]
    MAX_AGE_MS_FIELD_NUMBER: _ClassVar[int]
    protocol_version: int
    robot_id: str
    sequence: int
    client_send_time_ns: int
    x_mm: float
    y_mm: float
    z_mm: float
    qw: float
    qx: float
    qy: float
    qz: float
    client_id: str
    max_age_ms: float
    def __init__(self, protocol_version: _Optional[int] = ..., robot_id: _Optional[str] = ..., sequence: _Optional[int] = ..., client_send_time_ns: _Optional[int] = ..., x_mm: _Optional[float] = ..., y_mm: _Optional[float] = ..., z_mm: _Optional[float] = ..., qw: _Optional[float] = ..., qx: _Optional[float] = ..., qy: _Optional[float] = ..., qz: _Optional[float] = ..., client_id: _Optional[str] = ..., max_age_ms: _Optional[float] = ...) -> None: ...

class SectionState(_message.Message):
    __slots__ = ("theta_rad", "phi_rad", "cable_displacement_mm")
    THETA_RAD_FIELD_NUMBER: _ClassVar[int]
    PHI_RAD_FIELD_NUMBER: _ClassVar[int]
    CABLE_DISPLACEMENT_MM_FIELD_NUMBER: _ClassVar[int]
    theta_rad: float
    phi_rad: float
    cable_displacement_mm: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, theta_rad: _Optional[float] = ..., phi_rad: _Optional[float] = ..., cable_displacement_mm: _Optional[_Iterable[float]] = ...) -> None: ...

class Solution(_message.Message):
    __slots__ = ("protocol_version", "robot_id", "sequence", "client_send_time_ns", "server_receive_time_ns", "server_send_time_ns", "status", "solve_status", "sections", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz", "position_error_mm", "orientation_error_rad", "iterations", "solve_time_us", "deadline_us", "superseded_sequences", "message", "client_id", "target_age_us", "max_age_ms", "bending_margin_rad", "reach_margin_mm")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROBOT_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_SEND_TIME_NS_FIELD_NUMBER: _ClassVar[int]
    SERVER_RECEIVE_TIME_NS_FIELD_NUMBER: _ClassVar[int]
    SERVER_SEND_TIME_NS_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    SOLVE_STATUS_FIELD_NUMBER: _ClassVar[int]
    SECTIONS_FIELD_NUMBER: _ClassVar[int]
    X_MM_FIELD_NUMBER: _ClassVar[int]
    Y_MM_FIELD_NUMBER: _ClassVar[int]
    Z_MM_FIELD_NUMBER: _ClassVar[int]
    QW_FIELD_NUMBER: _ClassVar[int]
    QX_FIELD_NUMBER: _ClassVar[int]
    QY_FIELD_NUMBER: _ClassVar[int]
    QZ_FIELD_NUMBER: _ClassVar[int]
    POSITION_ERROR_MM_FIELD_NUMBER: _ClassVar[int]
    ORIENTATION_ERROR_RAD_FIELD_NUMBER: _ClassVar[int]
    ITERATIONS_FIELD_NUMBER: _ClassVar[int]
    SOLVE_TIME_US_FIELD_NUMBER: _ClassVar[int]
    DEADLINE_US_FIELD_NUMBER: _ClassVar[int]
    SUPERSEDED_SEQUENCES_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_ID_FIELD_NUMBER: _ClassVar[int]
    TARGET_AGE_US_FIELD_NUMBER: _ClassVar[int]
    MAX_AGE_MS_FIELD_NUMBER: _ClassVar[int]
    BENDING_MARGIN_RAD_FIELD_NUMBER: _ClassVar[int]
    REACH_MARGIN_MM_FIELD_NUMBER: _ClassVar[int]
    protocol_version: int
    robot_id: str
    sequence: int
    client_send_time_ns: int
    server_receive_time_ns: int
    server_send_time_ns: int
    status: Status
    solve_status: Status
    sections: _containers.RepeatedCompositeFieldContainer[SectionState]
    x_mm: float
    y_mm: float
    z_mm: float
    qw: float
    qx: float
    qy: float
    qz: float
    position_error_mm: float
    orientation_error_rad: float
    iterations: int
    solve_time_us: float
    deadline_us: float
    superseded_sequences: _containers.RepeatedScalarFieldContainer[int]
    message: str
    client_id: str
    target_age_us: float
    max_age_ms: float
    bending_margin_rad: float
    reach_margin_mm: float
    def __init__(self, protocol_version: _Optional[int] = ..., robot_id: _Optional[str] = ..., sequence: _Optional[int] = ..., client_send_time_ns: _Optional[int] = ..., server_receive_time_ns: _Optional[int] = ..., server_send_time_ns: _Optional[int] = ..., status: _Optional[_Union[Status, str]] = ..., solve_status: _Optional[_Union[Status, str]] = ..., sections: _Optional[_Iterable[_Union[SectionState, _Mapping]]] = ..., x_mm: _Optional[float] = ..., y_mm: _Optional[float] = ..., z_mm: _Optional[float] = ..., qw: _Optional[float] = ..., qx: _Optional[float] = ..., qy: _Optional[float] = ..., qz: _Optional[float] = ..., position_error_mm: _Optional[float] = ..., orientation_error_rad: _Optional[float] = ..., iterations: _Optional[int] = ..., solve_time_us: _Optional[float] = ..., deadline_us: _Optional[float] = ..., superseded_sequences: _Optional[_Iterable[int]] = ..., message: _Optional[str] = ..., client_id: _Optional[str] = ..., target_age_us: _Optional[float] = ..., max_age_ms: _Optional[float] = ..., bending_margin_rad: _Optional[float] = ..., reach_margin_mm: _Optional[float] = ...) -> None: ...

class Percentiles(_message.Message):
    __slots__ = ("p50_us", "p99_us", "p999_us", "max_us", "count")
    P50_US_FIELD_NUMBER: _ClassVar[int]
    P99_US_FIELD_NUMBER: _ClassVar[int]
    P999_US_FIELD_NUMBER: _ClassVar[int]
    MAX_US_FIELD_NUMBER: _ClassVar[int]
    COUNT_FIELD_NUMBER: _ClassVar[int]
    p50_us: float
    p99_us: float
    p999_us: float
    max_us: float
    count: int
    def __init__(self, p50_us: _Optional[float] = ..., p99_us: _Optional[float] = ..., p999_us: _Optional[float] = ..., max_us: _Optional[float] = ..., count: _Optional[int] = ...) -> None: ...

class ServerStatus(_message.Message):
    __slots__ = ("protocol_version", "robot_id", "server_time_ns", "uptime_s", "state", "received", "answered", "superseded", "rejected", "missed", "receive_to_publish", "solve_time", "tick_lateness", "rate_hz", "last_sequence", "message", "missed_gc", "missed_solver", "missed_scheduling", "queries", "ticks_skipped", "deadline_us", "stale_after_ms", "expired", "too_large", "busy", "queries_busy", "active_clients", "server_id", "out_of_order", "server_start_unix_ns")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROBOT_ID_FIELD_NUMBER: _ClassVar[int]
    SERVER_TIME_NS_FIELD_NUMBER: _ClassVar[int]
    UPTIME_S_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    RECEIVED_FIELD_NUMBER: _ClassVar[int]
    ANSWERED_FIELD_NUMBER: _ClassVar[int]
    SUPERSEDED_FIELD_NUMBER: _ClassVar[int]
    REJECTED_FIELD_NUMBER: _ClassVar[int]
    MISSED_FIELD_NUMBER: _ClassVar[int]
    RECEIVE_TO_PUBLISH_FIELD_NUMBER: _ClassVar[int]
    SOLVE_TIME_FIELD_NUMBER: _ClassVar[int]
    TICK_LATENESS_FIELD_NUMBER: _ClassVar[int]
    RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    LAST_SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    MISSED_GC_FIELD_NUMBER: _ClassVar[int]
    MISSED_SOLVER_FIELD_NUMBER: _ClassVar[int]
    MISSED_SCHEDULING_FIELD_NUMBER: _ClassVar[int]
    QUERIES_FIELD_NUMBER: _ClassVar[int]
    TICKS_SKIPPED_FIELD_NUMBER: _ClassVar[int]
    DEADLINE_US_FIELD_NUMBER: _ClassVar[int]
    STALE_AFTER_MS_FIELD_NUMBER: _ClassVar[int]
    EXPIRED_FIELD_NUMBER: _ClassVar[int]
    TOO_LARGE_FIELD_NUMBER: _ClassVar[int]
    BUSY_FIELD_NUMBER: _ClassVar[int]
    QUERIES_BUSY_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_CLIENTS_FIELD_NUMBER: _ClassVar[int]
    SERVER_ID_FIELD_NUMBER: _ClassVar[int]
    OUT_OF_ORDER_FIELD_NUMBER: _ClassVar[int]
    SERVER_START_UNIX_NS_FIELD_NUMBER: _ClassVar[int]
    protocol_version: int
    robot_id: str
    server_time_ns: int
    uptime_s: float
    state: Status
    received: int
    answered: int
    superseded: int
    rejected: int
    missed: int
    receive_to_publish: Percentiles
    solve_time: Percentiles
    tick_lateness: Percentiles
    rate_hz: float
    last_sequence: int
    message: str
    missed_gc: int
    missed_solver: int
    missed_scheduling: int
    queries: int
    ticks_skipped: int
    deadline_us: float
    stale_after_ms: float
    expired: int
    too_large: int
    busy: int
    queries_busy: int
    active_clients: int
    server_id: str
    out_of_order: int
    server_start_unix_ns: int
    def __init__(self, protocol_version: _Optional[int] = ..., robot_id: _Optional[str] = ..., server_time_ns: _Optional[int] = ..., uptime_s: _Optional[float] = ..., state: _Optional[_Union[Status, str]] = ..., received: _Optional[int] = ..., answered: _Optional[int] = ..., superseded: _Optional[int] = ..., rejected: _Optional[int] = ..., missed: _Optional[int] = ..., receive_to_publish: _Optional[_Union[Percentiles, _Mapping]] = ..., solve_time: _Optional[_Union[Percentiles, _Mapping]] = ..., tick_lateness: _Optional[_Union[Percentiles, _Mapping]] = ..., rate_hz: _Optional[float] = ..., last_sequence: _Optional[int] = ..., message: _Optional[str] = ..., missed_gc: _Optional[int] = ..., missed_solver: _Optional[int] = ..., missed_scheduling: _Optional[int] = ..., queries: _Optional[int] = ..., ticks_skipped: _Optional[int] = ..., deadline_us: _Optional[float] = ..., stale_after_ms: _Optional[float] = ..., expired: _Optional[int] = ..., too_large: _Optional[int] = ..., busy: _Optional[int] = ..., queries_busy: _Optional[int] = ..., active_clients: _Optional[int] = ..., server_id: _Optional[str] = ..., out_of_order: _Optional[int] = ..., server_start_unix_ns: _Optional[int] = ...) -> None: ...

class SectionInfo(_message.Message):
    __slots__ = ("length_mm", "max_bending_rad", "cable_count", "cable_radius_mm", "cable_offset_rad")
    LENGTH_MM_FIELD_NUMBER: _ClassVar[int]
    MAX_BENDING_RAD_FIELD_NUMBER: _ClassVar[int]
    CABLE_COUNT_FIELD_NUMBER: _ClassVar[int]
    CABLE_RADIUS_MM_FIELD_NUMBER: _ClassVar[int]
    CABLE_OFFSET_RAD_FIELD_NUMBER: _ClassVar[int]
    length_mm: float
    max_bending_rad: float
    cable_count: int
    cable_radius_mm: float
    cable_offset_rad: float
    def __init__(self, length_mm: _Optional[float] = ..., max_bending_rad: _Optional[float] = ..., cable_count: _Optional[int] = ..., cable_radius_mm: _Optional[float] = ..., cable_offset_rad: _Optional[float] = ...) -> None: ...

class RobotInfo(_message.Message):
    __slots__ = ("protocol_version", "robot_id", "name", "sections", "total_length_mm", "key_prefix", "server_id", "server_host", "server_pid", "server_start_unix_ns", "max_cable_speed_mm_s", "max_bending_speed_rad_s", "max_target_payload_bytes", "max_string_chars", "max_clients", "client_idle_s", "deadline_us", "stale_after_ms", "contract_revision", "max_target_age_ms", "ok_position_tolerance_mm", "ok_orientation_tolerance_rad")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROBOT_ID_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    SECTIONS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_LENGTH_MM_FIELD_NUMBER: _ClassVar[int]
    KEY_PREFIX_FIELD_NUMBER: _ClassVar[int]
    SERVER_ID_FIELD_NUMBER: _ClassVar[int]
    SERVER_HOST_FIELD_NUMBER: _ClassVar[int]
    SERVER_PID_FIELD_NUMBER: _ClassVar[int]
    SERVER_START_UNIX_NS_FIELD_NUMBER: _ClassVar[int]
    MAX_CABLE_SPEED_MM_S_FIELD_NUMBER: _ClassVar[int]
    MAX_BENDING_SPEED_RAD_S_FIELD_NUMBER: _ClassVar[int]
    MAX_TARGET_PAYLOAD_BYTES_FIELD_NUMBER: _ClassVar[int]
    MAX_STRING_CHARS_FIELD_NUMBER: _ClassVar[int]
    MAX_CLIENTS_FIELD_NUMBER: _ClassVar[int]
    CLIENT_IDLE_S_FIELD_NUMBER: _ClassVar[int]
    DEADLINE_US_FIELD_NUMBER: _ClassVar[int]
    STALE_AFTER_MS_FIELD_NUMBER: _ClassVar[int]
    CONTRACT_REVISION_FIELD_NUMBER: _ClassVar[int]
    MAX_TARGET_AGE_MS_FIELD_NUMBER: _ClassVar[int]
    OK_POSITION_TOLERANCE_MM_FIELD_NUMBER: _ClassVar[int]
    OK_ORIENTATION_TOLERANCE_RAD_FIELD_NUMBER: _ClassVar[int]
    protocol_version: int
    robot_id: str
    name: str
    sections: _containers.RepeatedCompositeFieldContainer[SectionInfo]
    total_length_mm: float
    key_prefix: str
    server_id: str
    server_host: str
    server_pid: int
    server_start_unix_ns: int
    max_cable_speed_mm_s: float
    max_bending_speed_rad_s: float
    max_target_payload_bytes: int
    max_string_chars: int
    max_clients: int
    client_idle_s: float
    deadline_us: float
    stale_after_ms: float
    contract_revision: int
    max_target_age_ms: float
    ok_position_tolerance_mm: float
    ok_orientation_tolerance_rad: float
    def __init__(self, protocol_version: _Optional[int] = ..., robot_id: _Optional[str] = ..., name: _Optional[str] = ..., sections: _Optional[_Iterable[_Union[SectionInfo, _Mapping]]] = ..., total_length_mm: _Optional[float] = ..., key_prefix: _Optional[str] = ..., server_id: _Optional[str] = ..., server_host: _Optional[str] = ..., server_pid: _Optional[int] = ..., server_start_unix_ns: _Optional[int] = ..., max_cable_speed_mm_s: _Optional[float] = ..., max_bending_speed_rad_s: _Optional[float] = ..., max_target_payload_bytes: _Optional[int] = ..., max_string_chars: _Optional[int] = ..., max_clients: _Optional[int] = ..., client_idle_s: _Optional[float] = ..., deadline_us: _Optional[float] = ..., stale_after_ms: _Optional[float] = ..., contract_revision: _Optional[int] = ..., max_target_age_ms: _Optional[float] = ..., ok_position_tolerance_mm: _Optional[float] = ..., ok_orientation_tolerance_rad: _Optional[float] = ...) -> None: ...

class ErrorReply(_message.Message):
    __slots__ = ("protocol_version", "robot_id", "sequence", "status", "message", "client_id")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROBOT_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_ID_FIELD_NUMBER: _ClassVar[int]
    protocol_version: int
    robot_id: str
    sequence: int
    status: Status
    message: str
    client_id: str
    def __init__(self, protocol_version: _Optional[int] = ..., robot_id: _Optional[str] = ..., sequence: _Optional[int] = ..., status: _Optional[_Union[Status, str]] = ..., message: _Optional[str] = ..., client_id: _Optional[str] = ...) -> None: ...
