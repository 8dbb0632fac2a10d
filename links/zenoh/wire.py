"""The compact binary layout of the Zenoh link (version 1): what each key carries, byte for byte.

Every payload is little-endian and starts with the same 20-byte header:

====== ====== ============ =====================================================================
offset bytes  type         field
====== ====== ============ =====================================================================
0      2      ``b"IC"``    magic
2      1      u8           layout version (1)
3      1      u8           kind (:class:`Kind`)
4      4      u32          stream: a random id the sender draws when it starts, so a restarted
                           sender is a new stream, not a sequence running backwards
8      4      u32          seq: +1 per message of this kind on this stream (wraps at 2³²)
12     8      f64          time [s]: the plant's clock (simulated or hardware time) of the state
                           the message is, or answers
====== ====== ============ =====================================================================

then the body, all f64 unless noted, n = the number of joints (6 for the arm):

``JOINT_STATE`` (``<ns>/<robot>/state``, plant → controller)
    u16 n, u16 mode (:class:`PlantMode`), q[n] [rad], q̇[n] [rad/s], τ_applied[n] [N·m] (the
    torque the plant applied over the last period), wrench[6] (the F/T reading: the
    environment's wrench on the tool, about the tool tip, tool frame, (f, τ) [N, N·m]).
``WRENCH`` (``<ns>/<robot>/wrench``, plant → anyone)
    wrench[6], as in ``JOINT_STATE``, with that state's seq.
``TORQUE_COMMAND`` (``<ns>/<robot>/command``, controller → plant)
    u32 answers (the seq of the state it was computed from), u16 n, u16 reserved (0), τ[n] [N·m].
``SERVO_COMMAND`` (same key)
    u32 answers, u16 n, u16 reserved (0), q_r[n] [rad], q̇_r[n] [rad/s], q̈_r[n] [rad/s²]: the
    references of the embedded joint servo.
``BODY_STATE`` (``<ns>/<robot>/state`` of a vehicle, plant → controller)
    u16 mode, u16 reserved (0), p[3] (body origin, world frame, z up) [m], q[4] (world ← body,
    (w, x, y, z)), V[6] (body twist (v, ω), body frame FLU) [m/s, rad/s], wrench[6] (the F/T
    reading at the probe tip, tip frame, (f, τ)) [N, N·m].
``BODY_WRENCH_COMMAND`` (vehicle command key)
    u32 answers, u16 reserved (0), u16 reserved (0), W[6]: body wrench (f, τ) about the body
    origin, body frame FLU [N, N·m], allocated onboard.
``SETPOINT_COMMAND`` (vehicle command key)
    u32 answers, u16 reserved (0), u16 reserved (0), p_d[3], v_d[3], a_d[3] (world frame) [m,
    m/s, m/s²], q_d[4] (world ← body attitude, (w, x, y, z)): for the onboard flight controller.

A payload whose magic, version, kind or length is wrong, whose numbers are not finite, or whose
quaternion is not of unit norm (within 1e-6 on ‖q‖²), raises
:class:`WireError` (the receiver drops it and counts it); nothing here clips or repairs a value.
"""

from __future__ import annotations

import enum
import math
import struct
from typing import NamedTuple

import numpy as np

from interaction.errors import InteractionError

MAGIC = b"IC"
VERSION = 1
HEADER = struct.Struct("<2sBBIId")
_JOINT_HEAD = struct.Struct("<HH")
_COMMAND_HEAD = struct.Struct("<IHH")


class WireError(InteractionError, ValueError):
    """A payload that is not a valid version-1 message of the expected kind.

    Attributes:
        expected: what the layout fixes at the place it failed (e.g. ``"124 bytes"``).
        got: what the payload has there.
    """

    def __init__(self, expected: str, got: str) -> None:
        self.expected, self.got = expected, got
        super().__init__(f"expected {expected}, got {got}")


class Kind(enum.IntEnum):
    JOINT_STATE = 1
    WRENCH = 2
    TORQUE_COMMAND = 3
    SERVO_COMMAND = 4
    BODY_STATE = 5
    BODY_WRENCH_COMMAND = 6
    SETPOINT_COMMAND = 7


class PlantMode(enum.IntEnum):
    """What the plant did over the last period."""

    WAITING = 0
    """No command yet (the plant holds its initial position)."""
    TORQUE = 1
    SERVO = 2
    HOLD = 3
    """The command deadline passed: the plant holds the position it had when it tripped."""
    WRENCH = 4
    SETPOINT = 5


class Header(NamedTuple):
    kind: Kind
    stream: int
    seq: int
    time: float


class JointStateMessage(NamedTuple):
    header: Header
    mode: PlantMode
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    wrench_ext_tool: np.ndarray


class WrenchMessage(NamedTuple):
    header: Header
    wrench_ext_tool: np.ndarray


class TorqueCommandMessage(NamedTuple):
    header: Header
    answers: int
    torque: np.ndarray


class ServoCommandMessage(NamedTuple):
    header: Header
    answers: int
    position: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray


class BodyStateMessage(NamedTuple):
    header: Header
    mode: PlantMode
    position_world: np.ndarray
    quaternion_wxyz: np.ndarray
    twist_body: np.ndarray
    wrench_ext_tool: np.ndarray


class BodyWrenchCommandMessage(NamedTuple):
    header: Header
    answers: int
    wrench_body: np.ndarray


class SetpointCommandMessage(NamedTuple):
    header: Header
    answers: int
    position_world: np.ndarray
    velocity_world: np.ndarray
    accel_world: np.ndarray
    quaternion_wxyz: np.ndarray


Message = (
    JointStateMessage | WrenchMessage | TorqueCommandMessage | ServoCommandMessage | BodyStateMessage | BodyWrenchCommandMessage | SetpointCommandMessage
)


def joint_count(message: Message) -> int | None:
    """n of a joint-space message (None for the wrench, which is always 6-D)."""
    if isinstance(message, TorqueCommandMessage):
        return len(message.torque)
    if isinstance(message, (JointStateMessage, ServoCommandMessage)):
        return len(message.position)
    return None


def _header(kind: Kind, stream: int, seq: int, time: float) -> bytes:
    return HEADER.pack(MAGIC, VERSION, kind, stream, seq & 0xFFFFFFFF, time)


def _floats(*arrays: np.ndarray) -> bytes:
    return np.concatenate(arrays).astype("<f8", copy=False).tobytes()


def encode_joint_state(stream: int, seq: int, time: float, mode: PlantMode, position: np.ndarray, velocity: np.ndarray, effort: np.ndarray, wrench_ext_tool: np.ndarray) -> bytes:
    return _header(Kind.JOINT_STATE, stream, seq, time) + _JOINT_HEAD.pack(len(position), mode) + _floats(position, velocity, effort, wrench_ext_tool)


def encode_wrench(stream: int, seq: int, time: float, wrench_ext_tool: np.ndarray) -> bytes:
    return _header(Kind.WRENCH, stream, seq, time) + _floats(wrench_ext_tool)


def encode_torque_command(stream: int, seq: int, time: float, answers: int, torque: np.ndarray) -> bytes:
    return _header(Kind.TORQUE_COMMAND, stream, seq, time) + _COMMAND_HEAD.pack(answers & 0xFFFFFFFF, len(torque), 0) + _floats(torque)


def encode_servo_command(stream: int, seq: int, time: float, answers: int, position: np.ndarray, velocity: np.ndarray, accel: np.ndarray) -> bytes:
    return _header(Kind.SERVO_COMMAND, stream, seq, time) + _COMMAND_HEAD.pack(answers & 0xFFFFFFFF, len(position), 0) + _floats(position, velocity, accel)


def encode_body_state(stream: int, seq: int, time: float, mode: PlantMode, position_world: np.ndarray, quaternion_wxyz: np.ndarray, twist_body: np.ndarray, wrench_ext_tool: np.ndarray) -> bytes:
    return _header(Kind.BODY_STATE, stream, seq, time) + _JOINT_HEAD.pack(0, mode) + _floats(position_world, quaternion_wxyz, twist_body, wrench_ext_tool)


def encode_body_wrench_command(stream: int, seq: int, time: float, answers: int, wrench_body: np.ndarray) -> bytes:
    return _header(Kind.BODY_WRENCH_COMMAND, stream, seq, time) + _COMMAND_HEAD.pack(answers & 0xFFFFFFFF, 0, 0) + _floats(wrench_body)


def encode_setpoint_command(stream: int, seq: int, time: float, answers: int, position_world: np.ndarray, velocity_world: np.ndarray, accel_world: np.ndarray, quaternion_wxyz: np.ndarray) -> bytes:
    return _header(Kind.SETPOINT_COMMAND, stream, seq, time) + _COMMAND_HEAD.pack(answers & 0xFFFFFFFF, 0, 0) + _floats(position_world, velocity_world, accel_world, quaternion_wxyz)


def _values(payload: bytes, offset: int, count: int) -> np.ndarray:
    if len(payload) != offset + 8 * count:
        raise WireError(f"{offset + 8 * count} bytes", f"{len(payload)}")
    values = np.frombuffer(payload, dtype="<f8", offset=offset).astype(float)
    if not math.isfinite(float(values.dot(values))):
        raise WireError("finite values", "a NaN or an Inf")
    return values


def _check_unit(quaternion: np.ndarray) -> None:
    if abs(float(quaternion.dot(quaternion)) - 1.0) > 1e-6:
        raise WireError("a unit quaternion (|‖q‖² − 1| ≤ 1e-6)", f"a quaternion of norm² {float(quaternion.dot(quaternion)):.6g}")


def decode(payload: bytes) -> Message:
    """Parse one payload (any kind), checking everything the layout fixes."""
    if len(payload) < HEADER.size:
        raise WireError(f"at least {HEADER.size} bytes (the header)", f"{len(payload)}")
    magic, version, kind, stream, seq, time = HEADER.unpack_from(payload)
    if magic != MAGIC or version != VERSION:
        raise WireError(f"magic {MAGIC!r}, version {VERSION}", f"magic {magic!r}, version {version}")
    if not math.isfinite(time):
        raise WireError("a finite time", f"{time}")
    try:
        header = Header(Kind(kind), stream, seq, time)
    except ValueError:
        raise WireError(f"a kind in {[k.value for k in Kind]}", f"{kind}") from None
    offset = HEADER.size
    if header.kind is Kind.WRENCH:
        return WrenchMessage(header, _values(payload, offset, 6))
    if header.kind in (Kind.JOINT_STATE, Kind.BODY_STATE):
        if len(payload) < offset + _JOINT_HEAD.size:
            raise WireError(f"at least {offset + _JOINT_HEAD.size} bytes (a state's head)", f"{len(payload)}")
        n, mode = _JOINT_HEAD.unpack_from(payload, offset)
        if mode not in PlantMode._value2member_map_:
            raise WireError(f"a plant mode in {[m.value for m in PlantMode]}", f"{mode}")
        if header.kind is Kind.BODY_STATE:
            v = _values(payload, offset + _JOINT_HEAD.size, 19)
            _check_unit(v[3:7])
            return BodyStateMessage(header, PlantMode(mode), v[:3], v[3:7], v[7:13], v[13:])
        values = _values(payload, offset + _JOINT_HEAD.size, 3 * n + 6)
        return JointStateMessage(header, PlantMode(mode), values[:n], values[n : 2 * n], values[2 * n : 3 * n], values[3 * n :])
    if len(payload) < offset + _COMMAND_HEAD.size:
        raise WireError(f"at least {offset + _COMMAND_HEAD.size} bytes (a command's head)", f"{len(payload)}")
    answers, n, _ = _COMMAND_HEAD.unpack_from(payload, offset)
    offset += _COMMAND_HEAD.size
    if header.kind is Kind.TORQUE_COMMAND:
        return TorqueCommandMessage(header, answers, _values(payload, offset, n))
    if header.kind is Kind.BODY_WRENCH_COMMAND:
        return BodyWrenchCommandMessage(header, answers, _values(payload, offset, 6))
    if header.kind is Kind.SETPOINT_COMMAND:
        v = _values(payload, offset, 13)
        _check_unit(v[9:])
        return SetpointCommandMessage(header, answers, v[:3], v[3:6], v[6:9], v[9:])
    values = _values(payload, offset, 3 * n)
    return ServoCommandMessage(header, answers, values[:n], values[n : 2 * n], values[2 * n :])


def valid_message(payload: bytes, kinds: frozenset[Kind], joints: int | None) -> Message | None:
    """The message in ``payload`` if it decodes, is of one of ``kinds`` and (joint-space) has
    ``joints`` joints when that is given; None for a malformed one."""
    try:
        message = decode(payload)
    except WireError:
        return None
    if message.header.kind not in kinds or (joints is not None and joint_count(message) not in (None, joints)):
        return None
    return message
