"""The MAVLink link's pieces: the generated dialect on the wire, the frame conversions, the endpoint."""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pinocchio as pin
import pytest

from interaction.errors import ConfigurationError, InteractionError
from links.mavlink import dialect, frames, px4
from links.mavlink.endpoint import MavlinkEndpoint, PeerPolicy, mavlink
from sims.tooling.ports import free_port

pytestmark = [pytest.mark.network]


def _packed(message) -> bytes:
    return message.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))


def test_thrust_body_extension_is_on_the_wire_and_stock_decoders_still_read_it() -> None:
    from pymavlink.dialects.v20 import common as stock

    ours = mavlink.MAVLink_set_attitude_target_message(123, 1, 1, mavlink.ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0.0, [0.1, -0.2, -0.5])
    frame = _packed(ours)
    # MAVLink 2 header is 10 bytes; the extension is the payload's last 12 bytes, three little-endian floats.
    payload_length = frame[1]
    payload = frame[10 : 10 + payload_length]
    assert payload[-12:] == struct.pack("<3f", 0.1, -0.2, -0.5)
    assert mavlink.MAVLink_set_attitude_target_message.crc_extra == stock.MAVLink_set_attitude_target_message.crc_extra
    decoded_stock = stock.MAVLink(None).decode(bytearray(frame))
    assert decoded_stock.type_mask == 32 and decoded_stock.time_boot_ms == 123
    decoded_ours = mavlink.MAVLink(None).decode(bytearray(frame))
    np.testing.assert_allclose(decoded_ours.thrust_body, (0.1, -0.2, -0.5), rtol=1e-7)
    # A stock sender (no extension) reads as thrust_body = 0 here.
    stock_frame = stock.MAVLink_set_attitude_target_message(5, 1, 1, 0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0.4).pack(stock.MAVLink(None, 1, 1))
    assert list(mavlink.MAVLink(None).decode(bytearray(stock_frame)).thrust_body) == [0.0, 0.0, 0.0]


def test_project_messages_round_trip() -> None:
    message = mavlink.MAVLink_body_wrench_setpoint_message(7, 1, 1, [1.5, -2.0, 3.0], [0.1, 0.2, -0.3])
    decoded = mavlink.MAVLink(None).decode(bytearray(_packed(message)))
    assert decoded.get_type() == "BODY_WRENCH_SETPOINT" and decoded.get_msgId() == 54000
    np.testing.assert_allclose(decoded.force, (1.5, -2.0, 3.0), rtol=1e-7)
    np.testing.assert_allclose(decoded.torque, (0.1, 0.2, -0.3), rtol=1e-6)


def test_dialect_generation_is_reproducible(tmp_path) -> None:
    """The cached module is exactly what mavgen makes from the patched definitions."""
    fresh = tmp_path / "interaction.py"
    dialect.generate(fresh)
    assert fresh.read_text() == open(mavlink.__file__).read()


def test_patch_adds_the_extension_once() -> None:
    common = (dialect.PYMAVLINK_V20 / "common.xml").read_text()
    patched = dialect.common_with_thrust_body(common)
    assert patched.count("thrust_body") == 1 and dialect.common_with_thrust_body(patched) == patched


@pytest.mark.parametrize("seed", range(5))
def test_frame_conversions_are_consistent_rotations(seed: int) -> None:
    rng = np.random.default_rng(seed)
    R = pin.SE3.Random().rotation
    R_ned = frames.rotation_to_ned_frd(R)
    assert np.linalg.det(R_ned) == pytest.approx(1.0)
    np.testing.assert_allclose(frames.rotation_from_ned_frd(R_ned), R, atol=1e-15)
    v_body = rng.normal(size=3)
    # A body vector mapped to the world either way gives the same world vector.
    np.testing.assert_allclose(frames.ned_to_world(R_ned @ frames.body_to_frd(v_body)), R @ v_body, atol=1e-14)
    np.testing.assert_allclose(frames.rotation_from_wxyz(frames.quaternion_wxyz(R_ned)), R_ned, atol=1e-14)


def test_frame_conventions_on_known_cases() -> None:
    np.testing.assert_array_equal(frames.world_to_ned(np.array((1.0, 0.0, 0.0))), (0.0, 1.0, 0.0))  # east
    np.testing.assert_array_equal(frames.world_to_ned(np.array((0.0, 0.0, 2.0))), (0.0, 0.0, -2.0))  # up
    # Nose north (ENU yaw 90°) is NED attitude identity.
    facing_north = pin.rpy.rpyToMatrix(0.0, 0.0, math.pi / 2)
    np.testing.assert_allclose(frames.rotation_to_ned_frd(facing_north), np.eye(3), atol=1e-15)
    assert frames.yaw_to_ned(math.pi / 2) == pytest.approx(0.0)
    assert frames.yaw_to_ned(0.0) == pytest.approx(math.pi / 2)  # nose east
    assert frames.yaw_from_ned(frames.yaw_to_ned(0.3)) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        frames.rotation_from_wxyz(np.array((np.nan, 0.0, 0.0, 0.0)))


def test_px4_mode_encoding() -> None:
    assert px4.encode(px4.MainMode.OFFBOARD) == 6 << 16
    assert px4.decode(px4.encode(px4.MainMode.AUTO, px4.AutoMode.LAND)) == (4, 6)
    assert px4.name(px4.encode(px4.MainMode.AUTO, px4.AutoMode.TAKEOFF)) == "AUTO.TAKEOFF"


@pytest.fixture
def pair():
    port = free_port()
    key = bytes(range(32))
    vehicle = MavlinkEndpoint(f"udpin:127.0.0.1:{port}", system_id=1, component_id=1, signing_key=key, accept_unsigned=lambda msg_id: msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT)
    endpoints = [vehicle]
    yield port, key, vehicle, endpoints
    for endpoint in endpoints:
        endpoint.close()


def test_signing_refuses_unsigned_commands_and_accepts_signed_ones(pair) -> None:
    port, key, vehicle, endpoints = pair
    unsigned = MavlinkEndpoint(f"udpout:127.0.0.1:{port}", system_id=255, component_id=190)
    endpoints.append(unsigned)
    unsigned.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    assert vehicle.receive(1.0).get_type() == "HEARTBEAT"  # the policy lets unsigned heartbeats through
    unsigned.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert vehicle.receive(0.3) is None and vehicle.unsigned_refused == 1
    wrong = MavlinkEndpoint(f"udpout:127.0.0.1:{port}", system_id=254, component_id=190, signing_key=bytes(32))
    endpoints.append(wrong)
    wrong.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert vehicle.receive(0.3) is None and vehicle.unsigned_refused == 2
    signed = MavlinkEndpoint(f"udpout:127.0.0.1:{port}", system_id=253, component_id=190, signing_key=key)
    endpoints.append(signed)
    signed.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    message = vehicle.receive(1.0)
    assert message.get_type() == "COMMAND_LONG" and message.get_srcSystem() == 253



def test_a_signing_key_of_the_wrong_length_is_refused() -> None:
    """A signing key that is not 32 bytes raises ConfigurationError (an InteractionError) naming the length."""
    with pytest.raises(ConfigurationError, match="32 bytes, got 31") as refused:
        MavlinkEndpoint(f"udpout:127.0.0.1:{free_port()}", system_id=255, component_id=190, signing_key=bytes(31))
    assert isinstance(refused.value, InteractionError) and isinstance(refused.value, ValueError)

def test_corrupted_packets_are_dropped_and_counted() -> None:
    port = free_port()
    vehicle = MavlinkEndpoint(f"udpin:127.0.0.1:{port}", system_id=1, component_id=1)
    try:
        frame = bytearray(_packed(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3)))
        frame[-1] ^= 0xFF  # break the CRC
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
            raw.sendto(bytes(frame), ("127.0.0.1", port))
            raw.sendto(_packed(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3)), ("127.0.0.1", port))
        message = vehicle.receive(1.0)
        assert message.get_type() == "HEARTBEAT" and vehicle.malformed == 1
    finally:
        vehicle.close()


@pytest.mark.slow
@pytest.mark.network
def test_udpin_serves_a_bounded_set_of_peers_and_forgets_the_silent() -> None:
    """With one place, a second address is dropped and counted (and gets no telemetry) until the
    first has been silent past the timeout; junk alone never earns a place."""
    port = free_port()
    vehicle = MavlinkEndpoint(f"udpin:127.0.0.1:{port}", system_id=1, component_id=1, peers=PeerPolicy(max_peers=1, timeout=0.3))
    first = MavlinkEndpoint(f"udpout:127.0.0.1:{port}", system_id=254, component_id=191)
    second = MavlinkEndpoint(f"udpout:127.0.0.1:{port}", system_id=253, component_id=191)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as junk:
            junk.sendto(b"\xfd", ("127.0.0.1", port))
            assert vehicle.receive(0.2) is None and vehicle.foreign_dropped == 1
        first.mav.heartbeat_send(6, 8, 0, 0, 4)
        assert vehicle.receive(1.0).get_srcSystem() == 254
        second.mav.heartbeat_send(6, 8, 0, 0, 4)
        assert vehicle.receive(0.2) is None and vehicle.foreign_dropped == 2
        vehicle.mav.heartbeat_send(2, 12, 0, 0, 3)
        assert first.receive(1.0).get_type() == "HEARTBEAT" and second.receive(0.2) is None
        time.sleep(0.4)  # the first falls silent past the timeout: its place is free
        second.mav.heartbeat_send(6, 8, 0, 0, 4)
        assert vehicle.receive(1.0).get_srcSystem() == 253
    finally:
        for endpoint in (vehicle, first, second):
            endpoint.close()
