"""The hexarotor over Zenoh: a remote interaction controller at the body-wrench level, the
watchdog's position hold when it dies, and the setpoint level driven straight from the link."""

from __future__ import annotations

import signal
import socket
import time

import numpy as np
import pytest

from interaction.spatial import rotation_from_wxyz
from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint
from links.zenoh.keys import RobotKeys
from links.zenoh.session import SessionOptions
from sims.rigs.link_probes import watchdog_timing
from sims.tooling.ports import free_port
from sims.tooling.processes import child_process, interact_command, last_json_line, read

pytestmark = [pytest.mark.slow, pytest.mark.process, pytest.mark.network]

KEYS = RobotKeys("interaction", "hex")
PERIOD = 0.002
WRENCH_DEADLINE = 0.020


def _server(endpoint: str, trace, duration: float) -> list[str]:
    return interact_command("hex-server", "--listen", endpoint, "--duration", str(duration), "--wait-for-controller", "30", "--max-wall-time", "60", "--trace", str(trace))


def _tilt_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))


def test_remote_impedance_hovers_and_the_watchdog_holds_position(tmp_path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    trace_path = tmp_path / "hex.npz"
    # Peers do not route for each other: to query the controller's params the observer must be
    # reachable too (gossip then connects the two listening peers directly).
    observer = LinkEndpoint(SessionOptions(connect=(endpoint,), listen=("tcp/127.0.0.1:0",)), KEYS)
    try:
        with child_process(_server(endpoint, trace_path, 5.0)) as server:
            with child_process(interact_command("controller", "--connect", endpoint, "--robot", "hex", "--law", "impedance")) as controller:
                end = time.monotonic() + 30
                while time.monotonic() < end and (observer.query_json(KEYS.status, 0.2) or {}).get("time", 0.0) < 2.5:
                    time.sleep(0.05)
                params = observer.query_json(KEYS.params, 1.0)
                controller.send_signal(signal.SIGKILL)
            server.wait(timeout=60.0)
            assert server.returncode == 0, read(server.log)
            status = last_json_line(read(server.out))
    finally:
        observer.close()
    assert params["law"] == "impedance" and params["interface"] == "wrench" and len(params["stiffness"]) == 6

    trace = np.load(trace_path)
    mode, position, rotation = trace["mode"], trace["body_position"], trace["body_rotation"]
    flying = np.flatnonzero(mode == wire.PlantMode.WRENCH)
    assert len(flying) > 1000 and status["commands"]["lost"] == 0
    start = position[0]
    # Under the remote impedance (a spring of 𝔎 about the start pose, no integral) the hover holds
    # within 2 cm and 1° (it settles a few mm low: the model's gravity wrench vs MuJoCo's rotors).
    assert np.max(np.linalg.norm(position[flying] - start, axis=1)) < 0.02
    assert max(_tilt_deg(R) for R in rotation[flying]) < 1.0
    hold = np.flatnonzero(mode == wire.PlantMode.HOLD)
    assert len(hold) > 0 and status["watchdog_trips"] == 1
    trip = hold[0]
    held_after, ran_until = watchdog_timing(trace["wall_time"], trace["arrived"], trip)  # wall time: the watchdog's clock
    # At the first tick past the deadline (a stalled server delays it, never skips it), not before it.
    assert held_after >= WRENCH_DEADLINE - 3 * PERIOD and ran_until <= WRENCH_DEADLINE + PERIOD, (held_after, ran_until)
    # The onboard flight controller holds the pose of the trip: no fall, no drift.
    assert np.all(mode[trip:] == wire.PlantMode.HOLD)
    assert np.max(np.linalg.norm(position[trip:] - position[trip], axis=1)) < 0.03


def test_setpoint_level_from_the_link_moves_the_vehicle(tmp_path) -> None:
    """This test is the controller: it answers every state with a setpoint 0.3 m above the start."""
    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    link = LinkEndpoint(SessionOptions(connect=(endpoint,)), KEYS)
    states = link.inbox(KEYS.state, frozenset((wire.Kind.BODY_STATE,)))
    commands = link.publisher(KEYS.command)
    target = None
    try:
        with child_process(_server(endpoint, tmp_path / "hex.npz", 3.0)) as server:
            link.declare_presence(KEYS.controller_token(link.stream))
            seen, seq = 0, 0
            end = time.monotonic() + 60
            while server.poll() is None and time.monotonic() < end:
                seen, state = states.wait(seen, time.perf_counter() + 0.1)
                if state is None:
                    continue
                if target is None:
                    target = state.position_world + np.array((0.0, 0.0, 0.3))
                commands.put(wire.encode_setpoint_command(link.stream, seq, state.header.time, state.header.seq, target, np.zeros(3), np.zeros(3), np.array((1.0, 0.0, 0.0, 0.0))))
                seq += 1
            assert server.returncode == 0, read(server.log)
            status = last_json_line(read(server.out))
        _, last = states.latest()
    finally:
        link.close()
    assert status["mode"] == "setpoint" and status["commands"]["lost"] == 0
    assert np.linalg.norm(last.position_world - target) < 0.02  # 3 s to climb 0.3 m
    assert _tilt_deg(rotation_from_wxyz(last.quaternion_wxyz)) < 1.0
