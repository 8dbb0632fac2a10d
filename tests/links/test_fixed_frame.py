"""The per-tick frames the vehicle packs itself (:mod:`links.mavlink.fixed_frame`) equal pymavlink's own
encoding byte for byte, signed and unsigned, and pymavlink's parser (checking the signature) reads
them back; the endpoint sends a batch of them as one datagram."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest

from links.mavlink.endpoint import MavlinkEndpoint, mavlink
from links.mavlink.fixed_frame import FixedFrame

KEY = bytes(range(7, 39))
ODOMETRY = FixedFrame(mavlink.MAVLink_odometry_message)
TOOL_WRENCH = FixedFrame(mavlink.MAVLink_tool_wrench_message)


class _Frames:
    def __init__(self) -> None:
        self.written: list[bytes] = []

    def write(self, frame: bytes) -> None:
        self.written.append(bytes(frame))


def _mav(*, signed: bool, timestamp: int = 123_456_789, link_id: int = 3):
    """A dialect MAVLink object writing into a list; signing as pymavlink sets it up."""
    mav = mavlink.MAVLink(_Frames(), srcSystem=1, srcComponent=1)
    mav.seq = 250  # wraps past 255 within the test
    if signed:
        mav.signing.secret_key, mav.signing.sign_outgoing = KEY, True
        mav.signing.timestamp, mav.signing.link_id = timestamp, link_id
    return mav


def _odometry_fields(rng) -> dict:
    covariance = [math.nan] + list(rng.normal(size=20))
    return {
        "time_usec": int(rng.integers(0, 2**63)),
        "frame_id": mavlink.MAV_FRAME_LOCAL_NED,
        "child_frame_id": mavlink.MAV_FRAME_BODY_FRD,
        "x": rng.normal(), "y": rng.normal(), "z": rng.normal(),
        "q": list(rng.normal(size=4)),
        "vx": rng.normal(), "vy": rng.normal(), "vz": rng.normal(),
        "rollspeed": rng.normal(), "pitchspeed": rng.normal(), "yawspeed": rng.normal(),
        "pose_covariance": covariance, "velocity_covariance": covariance[::-1],
        "reset_counter": int(rng.integers(0, 256)), "estimator_type": mavlink.MAV_ESTIMATOR_TYPE_AUTOPILOT, "quality": int(rng.integers(-1, 101)),
    }


def _wire(message_class, fields: dict) -> list:
    """A message's field values in wire order, arrays expanded (what FixedFrame.send takes)."""
    values = []
    for name in message_class.ordered_fieldnames:
        value = fields[name]
        values += list(value) if isinstance(value, list) else [value]
    return values


CASES = [
    ("odometry", mavlink.MAVLink_odometry_message, ODOMETRY, lambda rng: _odometry_fields(rng)),
    ("odometry, trailing zeros", mavlink.MAVLink_odometry_message, ODOMETRY, lambda rng: _odometry_fields(rng) | {"reset_counter": 0, "estimator_type": 0, "quality": 0}),
    ("tool wrench", mavlink.MAVLink_tool_wrench_message, TOOL_WRENCH, lambda rng: {"time_usec": int(rng.integers(0, 2**40)), "force": list(rng.normal(size=3)), "torque": list(rng.normal(size=3))}),
    ("tool wrench, torque z = 0", mavlink.MAVLink_tool_wrench_message, TOOL_WRENCH, lambda rng: {"time_usec": 2_000, "force": list(rng.normal(size=3)), "torque": [0.5, 0.0, 0.0]}),
    ("tool wrench, all zero", mavlink.MAVLink_tool_wrench_message, TOOL_WRENCH, lambda rng: {"time_usec": 0, "force": [0.0] * 3, "torque": [0.0] * 3}),
]


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
@pytest.mark.parametrize(("name", "message_class", "fixed", "draw"), CASES, ids=[case[0] for case in CASES])
def test_fixed_frames_equal_pymavlinks_encoding_byte_for_byte(name, message_class, fixed, draw, signed) -> None:
    """Ten messages in a row (the sequence number wrapping, the signing timestamp counting up): the
    same bytes as pymavlink's ``send`` of the same message, and the same state left behind."""
    rng = np.random.default_rng(20)
    ours, theirs = _mav(signed=signed), _mav(signed=signed)
    for _ in range(10):
        fields = draw(rng)
        fixed.send(ours, *_wire(message_class, fields))
        theirs.send(message_class(**fields))
    assert ours.file.written == theirs.file.written
    assert (ours.seq, ours.signing.timestamp, ours.total_packets_sent, ours.total_bytes_sent) == (theirs.seq, theirs.signing.timestamp, theirs.total_packets_sent, theirs.total_bytes_sent)


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_pymavlink_reads_the_fixed_frames_back_checking_their_signature(signed) -> None:
    """Parsed by pymavlink (the signature verified with the key where signed): the values sent."""
    rng = np.random.default_rng(3)
    sender = _mav(signed=signed)
    fields = _odometry_fields(rng)
    ODOMETRY.send(sender, *_wire(mavlink.MAVLink_odometry_message, fields))
    TOOL_WRENCH.send(sender, 77, 1.0, -2.0, 3.0, 0.25, 0.0, -0.5)
    receiver = mavlink.MAVLink(None)
    if signed:
        receiver.signing.secret_key = KEY
    odometry, wrench = receiver.parse_buffer(b"".join(sender.file.written))
    assert odometry.get_type() == "ODOMETRY" and odometry.get_signed() == signed and odometry.get_seq() == 250
    assert odometry.time_usec == fields["time_usec"] and odometry.quality == fields["quality"]
    np.testing.assert_allclose(odometry.q, fields["q"], rtol=1e-6)
    np.testing.assert_allclose(odometry.velocity_covariance[1:], fields["velocity_covariance"][1:], rtol=1e-6)
    assert wrench.get_type() == "TOOL_WRENCH" and wrench.get_seq() == 251 and wrench.time_usec == 77
    np.testing.assert_allclose((*wrench.force, *wrench.torque), (1.0, -2.0, 3.0, 0.25, 0.0, -0.5))
    if signed:  # a wrong key refuses them
        stranger = mavlink.MAVLink(None)
        stranger.signing.secret_key = bytes(32)
        stranger.robust_parsing = True
        assert [m.get_type() for m in stranger.parse_buffer(b"".join(sender.file.written))] == ["BAD_DATA", "BAD_DATA"]


def test_one_datagram_carries_every_frame_sent_within_it() -> None:
    """Two messages sent inside ``one_datagram`` arrive in one UDP datagram, in order, and parse."""
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(2.0)
    endpoint = MavlinkEndpoint(f"udpout:127.0.0.1:{receiver.getsockname()[1]}", system_id=1, component_id=1)
    try:
        with endpoint.one_datagram():
            ODOMETRY.send(endpoint.mav, *_wire(mavlink.MAVLink_odometry_message, _odometry_fields(np.random.default_rng(1))))
            endpoint.mav.heartbeat_send(mavlink.MAV_TYPE_HEXAROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)
        datagram = receiver.recv(4096)
        assert [m.get_type() for m in mavlink.MAVLink(None).parse_buffer(datagram)] == ["ODOMETRY", "HEARTBEAT"]
        endpoint.mav.heartbeat_send(mavlink.MAV_TYPE_HEXAROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)  # after it: one datagram per message again
        assert [m.get_type() for m in mavlink.MAVLink(None).parse_buffer(receiver.recv(4096))] == ["HEARTBEAT"]
    finally:
        endpoint.close()
        receiver.close()
