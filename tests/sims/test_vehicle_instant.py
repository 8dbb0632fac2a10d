"""One lockstep instant on the wire: the vehicle stepped by hand in this thread, a raw UDP socket or the
offboard client as its peer. The instant's ODOMETRY and TOOL_WRENCH leave in one datagram and report
the state the plant is in after the step (not the one before it); the client's ``next_state``
returns with that instant, the slower streams sent behind it still unread."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest

from links.mavlink import frames
from links.mavlink.endpoint import mavlink
from links.mavlink.offboard import OffboardClient
from sims.tooling.ports import free_port
from sims.vehicle.stand_in import StandInVehicle

pytestmark = [pytest.mark.slow, pytest.mark.network]

PER_TICK = (mavlink.MAVLINK_MSG_ID_ODOMETRY, mavlink.MAVLINK_MSG_ID_TOOL_WRENCH)


def _serve_one_setpoint(vehicle: StandInVehicle) -> None:
    """What the vehicle's loop does with one lockstep setpoint (heartbeats before it handled too)."""
    while True:
        message = vehicle.link.receive(2.0)
        assert message is not None, "no setpoint reached the vehicle"
        if vehicle.handle(message):
            break
    vehicle.release()
    vehicle.tick()
    vehicle.telemetry.send_due()


def test_an_instants_odometry_and_tool_wrench_arrive_in_one_datagram_with_the_plants_new_state() -> None:
    """After each setpoint: one datagram, ODOMETRY then TOOL_WRENCH of one time stamp, the step's
    end (2 ms per setpoint), their pose and wrench the plant's own after the step (a push on the
    probe that grows every tick tells the new instant from the one before)."""
    port = free_port()
    vehicle = StandInVehicle(f"udpin:127.0.0.1:{port}", lockstep=True, scene="open", ft_sensor="ideal")
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(2.0)
    sender = mavlink.MAVLink(None, srcSystem=254, srcComponent=191)
    # a push up on the probe tip, growing by 1 N a tick: every instant's wrench differs from the one before
    vehicle.sim.hand = lambda t: np.array((0.0, 0.0, 2.0 + 500.0 * t))
    try:
        for message_id in PER_TICK:
            vehicle.telemetry.set_interval(message_id, 2000)
        for tick in range(1, 6):
            setpoint = sender.body_wrench_setpoint_encode(tick, 1, 1, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]).pack(sender)
            peer.sendto(setpoint, ("127.0.0.1", port))
            _serve_one_setpoint(vehicle)
            datagram = peer.recv(65536)
            odometry, wrench = mavlink.MAVLink(None).parse_buffer(datagram)[:2]  # the slower streams of tick 0 leave in datagrams of their own
            assert (odometry.get_type(), wrench.get_type()) == ("ODOMETRY", "TOOL_WRENCH")
            assert odometry.time_usec == wrench.time_usec == round(vehicle.time * 1e6) == tick * 2000
            state = vehicle.sim.state()
            np.testing.assert_allclose((odometry.x, odometry.y, odometry.z), frames.world_to_ned(state.T_world_body.translation), atol=1e-6)
            R_body_tool = vehicle.model.body.T_body_tool.rotation
            np.testing.assert_allclose(wrench.force, frames.body_to_frd(R_body_tool @ state.wrench_ext_tool[:3]), rtol=1e-6, atol=1e-5)
            peer.settimeout(0.05)
            while True:  # the rest of this tick's telemetry: never another per-tick message
                try:
                    rest = mavlink.MAVLink(None).parse_buffer(peer.recv(65536)) or []
                except TimeoutError:
                    break
                assert all(m.get_msgId() not in PER_TICK for m in rest)
            peer.settimeout(2.0)
    finally:
        peer.close()
        vehicle.close()


def test_next_state_returns_with_its_instant_and_leaves_the_slower_streams_unread() -> None:
    """At tick 0 every stream is due: ``next_state`` returns once ODOMETRY and TOOL_WRENCH are in,
    ATTITUDE (sent after them) still unread; the next ``poll`` reads it."""
    port = free_port()
    vehicle = StandInVehicle(f"udpin:127.0.0.1:{port}", lockstep=True, scene="open", ft_sensor="ideal")
    client = OffboardClient(f"udpout:127.0.0.1:{port}")
    try:
        for message_id in PER_TICK:
            vehicle.telemetry.set_interval(message_id, 2000)
        client.send_body_wrench(np.zeros(6))
        while True:
            message = vehicle.link.receive(2.0)
            assert message is not None
            if vehicle.handle(message):
                break
        vehicle.release()  # the telemetry schedule restarts: this is tick 0, when every stream is due
        vehicle.telemetry.send_due()
        state = client.next_state(after=-math.inf, timeout=2.0)
        assert state.time == 0.0 and "ATTITUDE" not in client.latest
        client.poll(0.5)
        assert "ATTITUDE" in client.latest
    finally:
        client.close()
        vehicle.close()


def test_a_new_sources_first_heartbeat_is_answered_at_once() -> None:
    """A client's first HEARTBEAT is answered with the vehicle's own at once (a connecting client waits for no
    1 Hz timer); its next one is not, nor is anyone's answer repeated: the stream stays at 1 Hz."""
    port = free_port()
    vehicle = StandInVehicle(f"udpin:127.0.0.1:{port}", lockstep=True, scene="open")
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(0.2)
    sender = mavlink.MAVLink(None, srcSystem=254, srcComponent=191)
    try:
        for answered in (True, False):
            peer.sendto(sender.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(sender), ("127.0.0.1", port))
            message = vehicle.link.receive(2.0)
            assert message is not None and message.get_type() == "HEARTBEAT"
            vehicle.handle(message)
            try:
                replies = mavlink.MAVLink(None).parse_buffer(peer.recv(65536)) or []
            except TimeoutError:
                replies = []
            assert [reply.get_type() for reply in replies] == (["HEARTBEAT"] if answered else []), replies
    finally:
        peer.close()
        vehicle.close()
