"""The Zenoh link: wire layout, sequence tracking, session options, presence, queries, auth, CDR.

Sessions here are loopback peers on free ports with scouting off, closed at the end of each test.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import socket
import struct
import subprocess
import threading
import time
from typing import ClassVar

import numpy as np
import pinocchio as pin
import pytest
import zenoh

from interaction.errors import ConfigurationError, InteractionError
from links.zenoh import wire
from links.zenoh.controller import RemoteController
from links.zenoh.endpoint import LinkEndpoint, PeerNotFound
from links.zenoh.keys import RobotKeys, ros2_data_key
from links.zenoh.ros2 import TOPICS, TYPESTORE, Ros2Mirror, joint_state_cdr, pose_stamped_cdr, twist_stamped_cdr, wrench_stamped_cdr
from links.zenoh.sequence import SequenceTracker
from links.zenoh.session import SessionOptions, TlsFiles
from sims.rigs.link_probes import MANGLES
from sims.tooling.ports import free_port

pytestmark = [pytest.mark.network]

KEYS = RobotKeys("test", "arm")
RNG = np.random.default_rng(7)


def _wait_for(condition, timeout: float = 3.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


def _connects(options: SessionOptions) -> bool:
    """Whether a session with these options gets a peer within 1.5 s (closed again either way)."""
    try:
        client = LinkEndpoint(options, KEYS)
    except ConfigurationError:  # Zenoh refused to open it at all
        return False
    try:
        return _wait_for(lambda: bool(list(client.session.info.peers_zid())), 1.5)
    finally:
        client.close()


# ---------------------------------------------------------------------------- wire layout


def test_every_kind_round_trips_bit_for_bit() -> None:
    q, dq, tau, w = (RNG.normal(size=6) for _ in range(4))
    state = wire.decode(wire.encode_joint_state(5, 7, 1.25, wire.PlantMode.SERVO, q, dq, tau, w))
    assert state.header == wire.Header(wire.Kind.JOINT_STATE, 5, 7, 1.25) and state.mode is wire.PlantMode.SERVO
    for decoded, sent in zip((state.position, state.velocity, state.effort, state.wrench_ext_tool), (q, dq, tau, w)):
        assert np.array_equal(decoded, sent)
    torque = wire.decode(wire.encode_torque_command(1, 2**32 + 3, 0.5, 9, tau))
    assert torque.header.seq == 3 and torque.answers == 9 and np.array_equal(torque.torque, tau)  # seq wraps at 2³²
    servo = wire.decode(wire.encode_servo_command(1, 4, 0.5, 8, q, dq, tau))
    assert servo.answers == 8 and np.array_equal(servo.position, q) and np.array_equal(servo.velocity, dq) and np.array_equal(servo.accel, tau)
    assert np.array_equal(wire.decode(wire.encode_wrench(1, 2, 3.0, w)).wrench_ext_tool, w)


def test_vehicle_kinds_round_trip_and_refuse_a_non_unit_quaternion() -> None:
    p, v, a, w = (RNG.normal(size=n) for n in (3, 3, 3, 6))
    quaternion = RNG.normal(size=4)
    quaternion /= np.linalg.norm(quaternion)
    state = wire.decode(wire.encode_body_state(1, 2, 0.5, wire.PlantMode.WRENCH, p, quaternion, w, -w))
    assert state.mode is wire.PlantMode.WRENCH and np.array_equal(state.position_world, p) and np.array_equal(state.quaternion_wxyz, quaternion)
    assert np.array_equal(state.twist_body, w) and np.array_equal(state.wrench_ext_tool, -w)
    command = wire.decode(wire.encode_body_wrench_command(1, 3, 0.5, 2, w))
    assert command.answers == 2 and np.array_equal(command.wrench_body, w)
    setpoint = wire.decode(wire.encode_setpoint_command(1, 4, 0.5, 2, p, v, a, quaternion))
    assert [np.array_equal(x, y) for x, y in zip((setpoint.position_world, setpoint.velocity_world, setpoint.accel_world, setpoint.quaternion_wxyz), (p, v, a, quaternion))] == [True] * 4
    for payload in (wire.encode_setpoint_command(1, 5, 0.5, 2, p, v, a, 2 * quaternion), wire.encode_body_state(1, 6, 0.5, wire.PlantMode.HOLD, p, np.zeros(4), w, w)):
        with pytest.raises(wire.WireError, match="quaternion"):
            wire.decode(payload)


def test_the_layout_is_what_the_docstring_says() -> None:
    """Offsets checked with struct, independently of the codec: header 20 bytes, then n and mode."""
    q = np.arange(6.0)
    payload = wire.encode_joint_state(0xA1B2C3D4, 42, 2.5, wire.PlantMode.TORQUE, q, q + 10, q + 20, q + 30)
    assert len(payload) == 20 + 4 + 8 * (3 * 6 + 6)
    assert payload[:2] == b"IC" and payload[2] == 1 and payload[3] == wire.Kind.JOINT_STATE
    assert struct.unpack_from("<IId", payload, 4) == (0xA1B2C3D4, 42, 2.5)
    assert struct.unpack_from("<HH", payload, 20) == (6, wire.PlantMode.TORQUE)
    assert struct.unpack_from("<6d", payload, 24) == tuple(q)
    assert struct.unpack_from("<6d", payload, 24 + 18 * 8) == tuple(q + 30)


@pytest.mark.parametrize("mangle", MANGLES)
def test_malformed_payloads_are_refused(mangle) -> None:
    """Each mangled payload is refused with an InteractionError that says what was expected and what came."""
    payload = wire.encode_torque_command(1, 1, 0.0, 0, np.ones(6))
    with pytest.raises(wire.WireError, match=r"^expected .+, got .+") as refused:
        wire.decode(mangle(payload))
    assert isinstance(refused.value, InteractionError) and refused.value.expected and refused.value.got


# ---------------------------------------------------------------------------- sequence numbers


def test_sequence_tracker_counts_loss_reorder_and_restarts() -> None:
    tracker = SequenceTracker()
    assert [tracker.accept(1, s) for s in (0, 1, 2, 5, 4, 5, 6)] == [True, True, True, True, False, False, True]
    assert (tracker.lost, tracker.out_of_order, tracker.received) == (2, 2, 5)
    assert tracker.accept(2, 0) and tracker.streams == 2 and tracker.lost == 2  # a restarted sender is no loss
    wrap = SequenceTracker()
    assert wrap.accept(1, 2**32 - 1) and wrap.accept(1, 0) and wrap.lost == 0  # seq wraps at 2³²


# ---------------------------------------------------------------------------- sessions


def test_default_session_listens_nowhere_and_does_not_scout() -> None:
    config = SessionOptions().config()
    assert json.loads(config.get_json("listen/endpoints")) == []
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    assert json.loads(config.get_json("mode")) == "peer"


@pytest.mark.parametrize(
    "options",
    [SessionOptions(mode="broker"), SessionOptions(user="alice"), SessionOptions(extra={"no/such/key": 1}), SessionOptions(credentials_file="/nonexistent")],
)
def test_bad_session_options_are_refused_with_the_reason(options) -> None:
    with pytest.raises(ConfigurationError):
        options.config()


def test_key_chunks_are_checked() -> None:
    with pytest.raises(ConfigurationError):
        RobotKeys("a/b", "arm")
    assert KEYS.command == "test/arm/command" and KEYS.alive_plant == "test/arm/alive/plant"


def test_state_flows_and_malformed_samples_are_counted(pair) -> None:
    plant, controller = pair
    inbox = controller.inbox(KEYS.state, frozenset((wire.Kind.JOINT_STATE,)), backlog=8, joints=6)
    publisher = plant.publisher(KEYS.state)
    time.sleep(0.3)  # declarations propagate
    q = RNG.normal(size=6)
    for seq in range(3):
        publisher.put(wire.encode_joint_state(plant.stream, seq, 0.002 * seq, wire.PlantMode.TORQUE, q, q, q, np.zeros(6)))
    publisher.put(b"garbage")
    publisher.put(wire.encode_torque_command(plant.stream, 0, 0.0, 0, q))  # a command on the state key
    publisher.put(wire.encode_joint_state(plant.stream, 3, 0.006, wire.PlantMode.TORQUE, q[:5], q[:5], q[:5], np.zeros(6)))  # 5 joints
    assert _wait_for(lambda: inbox.counts()["malformed"] == 3)
    messages = inbox.take()
    assert [m.header.seq for m in messages] == [0, 1, 2] and np.array_equal(messages[-1].position, q)
    assert inbox.counts()["lost"] == 0


def test_presence_and_queries(pair) -> None:
    plant, controller = pair
    seen = controller.presence(KEYS.alive_plant)
    plant.serve_json(KEYS.status, lambda: {"mode": "hold", "tick": 3})
    plant.declare_presence(KEYS.alive_plant)  # after the queryable: seeing the token means it answers
    assert seen.wait_alive(3.0)
    assert controller.query_json(KEYS.status) == {"mode": "hold", "tick": 3}
    assert controller.query_json(KEYS.params, timeout=0.3) is None  # nobody serves it
    plant.close()
    assert _wait_for(lambda: not seen.alive) and seen.vanished == 1



def test_a_missing_plant_is_refused_with_the_key_and_the_wait(pair) -> None:
    """No plant token, then a token but no status reply: PeerNotFound (an InteractionError, a
    ConnectionError and a TimeoutError) that names the peer, the key and the time waited."""
    plant, controller = pair
    remote = RemoteController(controller, lambda first, period, actuation_delay: None, params={"law": "none"})
    with pytest.raises(PeerNotFound, match="no plant on test/arm/alive/plant within 0.2 s") as missing:
        remote.run(plant_timeout=0.2)
    assert (missing.value.peer, missing.value.key, missing.value.timeout, missing.value.reply) == ("plant", KEYS.alive_plant, 0.2, False)
    assert isinstance(missing.value, InteractionError) and isinstance(missing.value, ConnectionError) and isinstance(missing.value, TimeoutError)
    plant.declare_presence(KEYS.alive_plant)  # alive, but nobody serves the status
    with pytest.raises(PeerNotFound, match="no reply from the plant on test/arm/status within 1.0 s") as silent:
        remote.run(plant_timeout=1.0)
    assert silent.value.reply

class _RaisingOnAbsurd:
    """A law that raises a LinAlgError on a joint position beyond 1e100 rad (as a singular Λ makes a core law do)."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def step(self, measured):
        if np.max(np.abs(measured.position)) > 1e100:
            raise np.linalg.LinAlgError("Singular matrix")
        return self.inner.step(measured)

    def params(self):
        return self.inner.params()


@contextlib.contextmanager
def _serving(remote: RemoteController, controllers, *, max_wall_time: float, silence_timeout: float, join_timeout: float, settle: float = 0.2):
    """``remote.run`` in a thread, the block entered once the plant sees the controller's token; the dict it yields
    holds the run's summary once the block is left (the thread joined and checked ended)."""
    summary: dict = {}
    thread = threading.Thread(target=lambda: summary.update(remote.run(max_wall_time=max_wall_time, plant_timeout=5.0, silence_timeout=silence_timeout)))
    thread.start()
    try:
        assert controllers.wait_alive(5.0)
        time.sleep(settle)  # declarations propagate
        yield summary
    finally:
        thread.join(timeout=join_timeout)
    assert not thread.is_alive()


def _answered_resting_states(plant, stand_in_plant, remote: RemoteController, count: int) -> None:
    """Send ``count`` states of the arm at rest at HOME, each once the previous one is answered."""
    from platforms.arm.model import HOME

    z = np.zeros(6)
    for seq in range(count):
        stand_in_plant.states.put(wire.encode_joint_state(plant.stream, seq, 0.002 * seq, wire.PlantMode.TORQUE, HOME, z, z, z))
        assert _wait_for(lambda seq=seq: stand_in_plant.commands.counts()["received"] > seq, 3.0), (remote.states.counts(), remote.answered, remote.ended)


def _factory(law: str):
    from sims.servers import remote_laws

    if law == "raising":
        return lambda first, period, actuation_delay: _RaisingOnAbsurd(remote_laws.impedance(first, period, actuation_delay))
    return remote_laws.LAWS[law]


class _NamingLaw:
    """A law whose torque names the state it answers (its first joint position carries the seq)."""

    def step(self, measured):
        from interaction.types import TorqueCommand

        return TorqueCommand(np.full(6, measured.position[0]))

    def params(self):
        raise NotImplementedError


@pytest.mark.parametrize(("delay_ticks", "answered"), [(1, [13]), (3, [11, 12, 13]), (10, [10, 11, 12, 13])])
def test_queued_states_are_answered_while_their_answers_are_still_due(pair, stand_in_plant, delay_ticks, answered) -> None:
    """States 10–13 queued at once (the newest, 13, is the plant's tick now): under a contract of d periods the plant
    applies the answer to state j at tick j + d, so j is answered when j + d > 13, the others stepped and counted
    superseded. With d = 1 that is the newest only."""
    plant, controller = pair
    remote = RemoteController(controller, lambda first, period, actuation_delay: _NamingLaw(), params={})
    z = np.zeros(6)
    queued = [(0.0, wire.decode(wire.encode_joint_state(plant.stream, seq, 0.002 * seq, wire.PlantMode.TORQUE, np.full(6, float(seq)), z, z, z))) for seq in range(10, 14)]
    remote._answer(queued, 0.002, delay_ticks)
    assert _wait_for(lambda: stand_in_plant.commands.counts()["received"] >= len(answered), 3.0)
    time.sleep(0.1)  # nothing more comes
    commands = stand_in_plant.commands.take()
    assert [command.answers for command in commands] == answered
    assert [command.torque[0] for command in commands] == [float(seq) for seq in answered]  # each answers its own state
    assert remote.answered == len(answered) and remote.superseded == 4 - len(answered)


@pytest.mark.slow
@pytest.mark.parametrize("law", ["impedance", "admittance", "raising"])
def test_the_remote_controller_loop_survives_wire_valid_extreme_states(pair, stand_in_plant, law) -> None:
    """States with 1e150 joint positions, velocities, efforts or wrench, between normal ones: the controller never
    publishes a non-finite command (the plant's inbox finds none malformed), a step that raises is counted, and the loop
    goes on answering the normal states after them."""
    from platforms.arm.model import HOME

    plant, controller = pair
    commands, states, controllers = stand_in_plant.commands, stand_in_plant.states, stand_in_plant.controllers
    remote = RemoteController(controller, _factory(law), params={"law": law})
    with _serving(remote, controllers, max_wall_time=120.0, silence_timeout=1.0, join_timeout=90.0, settle=0.3) as summary:
        z, big = np.zeros(6), np.full(6, 1e150)
        normal = (HOME, z, z, z)
        extremes = [(big, z, z, z), (HOME, big, z, z), (HOME, z, big, z), (HOME, z, z, big), (big, big, big, big)]
        sequence = [normal] * 3 + [state for extreme in extremes for state in (extreme, normal)]
        for seq, fields in enumerate(sequence):
            states.put(wire.encode_joint_state(plant.stream, seq, 0.002 * seq, wire.PlantMode.TORQUE, *fields))
            _wait_for(lambda seq=seq: remote.answered + remote.step_errors + remote.nonfinite_commands > seq, 60.0 if seq == 0 else 2.0)  # the first step may compile the arm's kernels (20–30 s cold)
    assert summary["answered"] >= 3 + len(extremes)
    assert commands.counts()["malformed"] == 0
    assert summary["answered"] + summary["step_errors"] + summary["nonfinite_commands"] == len(sequence)
    if law == "raising":
        assert summary["step_errors"] == 2  # the two states with 1e150 rad
    _, last = commands.latest()
    assert last.answers == len(sequence) - 1  # the normal state after the last extreme was answered


@pytest.mark.slow
def test_user_password_authentication(tmp_path) -> None:
    """A listener with a credentials file accepts the right user and password, and refuses a wrong
    password, an unknown user and a client without credentials."""
    credentials = tmp_path / "credentials.txt"
    credentials.write_text("robot:s3cret\n")
    port = free_port(socket.SOCK_STREAM)
    endpoint = f"tcp/127.0.0.1:{port}"
    plant = LinkEndpoint(SessionOptions(listen=(endpoint,), user="plant", password="plant-pw", credentials_file=str(credentials)), KEYS)
    try:
        cases = (({"user": "robot", "password": "wrong"}, False), ({"user": "eve", "password": "s3cret"}, False), ({}, False), ({"user": "robot", "password": "s3cret"}, True))
        for credentials_given, connects in cases:
            assert _connects(SessionOptions(connect=(endpoint,), **credentials_given)) is connects, credentials_given
    finally:
        plant.close()


# ---------------------------------------------------------------------------- ROS 2 CDR mirror


def test_cdr_mirror_is_readable_by_an_independent_decoder(cdr_reader, pair) -> None:
    plant, controller = pair
    mirror = Ros2Mirror(plant.session, KEYS, domain=3)
    received: dict[str, list] = {"joint_states": [], "tool_wrench": [], "tool_pose": [], "tool_twist": []}
    for name, samples in received.items():
        key = mirror.key(name)
        controller.session.declare_subscriber(key, lambda sample, samples=samples: samples.append((sample.payload.to_bytes(), sample.attachment.to_bytes())))
    time.sleep(0.3)
    q, dq, tau, w = (np.round(RNG.normal(size=6), 6) for _ in range(4))
    names = ["j1", "j2", "j3", "j4", "j5", "j6"]
    pose = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 1.1), np.array((0.4, -0.1, 0.6)))
    for _ in range(2):
        mirror.publish("joint_states", joint_state_cdr(12.5, names, q, dq, tau))
        mirror.publish("tool_wrench", wrench_stamped_cdr(12.5, "tool_tip", w))
        mirror.publish("tool_pose", pose_stamped_cdr(12.5, "world", pose))
        mirror.publish("tool_twist", twist_stamped_cdr(12.5, "tool_tip", w))
    assert _wait_for(lambda: all(len(v) == 2 for v in received.values()))

    assert mirror.key("joint_states") == ros2_data_key(3, "/test/arm/joint_states", TOPICS["joint_states"], TYPESTORE.hash_rihs01(TOPICS["joint_states"]))
    assert mirror.key("joint_states").startswith("3/test/arm/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_")
    payload, attachment = received["joint_states"][1]
    reader = cdr_reader(payload)
    assert reader.header() == (12, 500_000_000, "")
    assert [reader.string() for _ in range(reader.uint32())] == names
    assert np.allclose(reader.float64_sequence(), q) and np.allclose(reader.float64_sequence(), dq) and np.allclose(reader.float64_sequence(), tau)
    seq, stamp_ns, gid = struct.unpack("<qq16s", attachment)
    assert seq == 2 and abs(stamp_ns - time.time_ns()) < 10e9 and len(gid) == 16

    reader = cdr_reader(received["tool_wrench"][0][0])
    assert reader.header() == (12, 500_000_000, "tool_tip")
    assert np.allclose([reader.float64() for _ in range(6)], w)  # force, then torque
    reader = cdr_reader(received["tool_pose"][0][0])
    assert reader.header() == (12, 500_000_000, "world")
    position, quaternion_xyzw = [reader.float64() for _ in range(3)], [reader.float64() for _ in range(4)]  # ROS: (x, y, z, w)
    assert np.allclose(position, pose.translation)
    assert np.allclose(pin.Quaternion(quaternion_xyzw[3], *quaternion_xyzw[:3]).toRotationMatrix(), pose.rotation)
    reader = cdr_reader(received["tool_twist"][0][0])
    assert reader.header() == (12, 500_000_000, "tool_tip") and np.allclose([reader.float64() for _ in range(6)], w)  # linear first
    mirror.close()


def test_zenoh_config_values_need_their_quotes() -> None:
    """The trap the design card names: a bare JSON5 word is refused; our builder quotes it."""
    with pytest.raises(zenoh.ZError):
        zenoh.Config().insert_json5("mode", "peer")
    assert json.loads(SessionOptions(mode="client").config().get_json("mode")) == "client"


@pytest.mark.slow
def test_clients_reach_each_other_through_a_router() -> None:
    """Several hosts: a router (a Python session can be one) and clients that connect to it."""
    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    router = LinkEndpoint(SessionOptions(mode="router", listen=(endpoint,)), KEYS)
    plant = LinkEndpoint(SessionOptions(mode="client", connect=(endpoint,)), KEYS)
    controller = LinkEndpoint(SessionOptions(mode="client", connect=(endpoint,)), KEYS)
    try:
        inbox = controller.inbox(KEYS.wrench, frozenset((wire.Kind.WRENCH,)))
        publisher = plant.publisher(KEYS.wrench)
        time.sleep(0.5)
        publisher.put(wire.encode_wrench(plant.stream, 0, 0.0, np.arange(6.0)))
        assert _wait_for(lambda: inbox.latest()[0] == 1)
    finally:
        for side in (controller, plant, router):
            side.close()


@pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl makes the test certificates")
@pytest.mark.slow
@pytest.mark.process
def test_tls_with_a_certificate_authority(tmp_path) -> None:
    """TLS locators with a CA-signed certificate: a client trusting the CA connects, one without it does not."""

    def openssl(*arguments: str) -> None:
        subprocess.run(["openssl", *arguments], cwd=tmp_path, check=True, capture_output=True, timeout=30)

    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "1", "-subj", "/CN=test-ca")
    openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "key.pem", "-out", "plant.csr", "-subj", "/CN=localhost")
    (tmp_path / "san.cnf").write_text("subjectAltName=DNS:localhost\n")
    openssl("x509", "-req", "-in", "plant.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-out", "cert.pem", "-days", "1", "-extfile", "san.cnf")
    endpoint = f"tls/localhost:{free_port(socket.SOCK_STREAM)}"
    plant = LinkEndpoint(SessionOptions(listen=(endpoint,), tls=TlsFiles(listen_certificate=str(tmp_path / "cert.pem"), listen_private_key=str(tmp_path / "key.pem"))), KEYS)
    try:
        for tls, connects in ((None, False), (TlsFiles(root_ca_certificate=str(tmp_path / "ca.pem")), True)):
            assert _connects(SessionOptions(connect=(endpoint,), tls=tls)) is connects, tls
    finally:
        plant.close()


class _FreezeWitness:
    """A law that notes, at each build and each step, how many objects the collector has frozen."""

    built: ClassVar[list[int]] = []
    stepped: ClassVar[list[int]] = []

    def __init__(self, first, period, actuation_delay) -> None:
        import gc

        self.built.append(gc.get_freeze_count())

    def step(self, measured):
        import gc

        from interaction.types import TorqueCommand

        self.stepped.append(gc.get_freeze_count())
        return TorqueCommand(np.zeros(6))

    def params(self):
        raise NotImplementedError  # never queried here


def test_the_controller_freezes_the_collector_once_its_first_law_is_warmed_up(pair, stand_in_plant) -> None:
    """Nothing is frozen while the first law is built and warmed up (the throwaway compile runs and the real one's
    build); from its first answered step on the start-up's objects are, and the summary says how many."""
    import gc

    gc.unfreeze()
    _FreezeWitness.built.clear()
    _FreezeWitness.stepped.clear()
    plant, controller = pair
    remote = RemoteController(controller, _FreezeWitness, params={"law": "witness"})
    with _serving(remote, stand_in_plant.controllers, max_wall_time=5.0, silence_timeout=0.3, join_timeout=5.0) as summary:
        _answered_resting_states(plant, stand_in_plant, remote, 2)
    assert summary["answered"] == 2
    assert _FreezeWitness.built == [0, 0] and _FreezeWitness.stepped[:3] == [0, 0, 0]  # the compile's scratch law, then the real one
    assert min(_FreezeWitness.stepped[3:]) > 1000 and summary["frozen_objects"] > 1000  # (frozen objects that die leave the count)


def test_the_controller_keeps_only_the_latest_timing_entries(pair, stand_in_plant, monkeypatch) -> None:
    """A controller that runs for hours notes five times per answered state; it keeps the latest TIMING_KEPT of them
    (here 2 of 3), so its memory does not grow with its run."""
    from links.zenoh import controller as controller_module

    monkeypatch.setattr(controller_module, "TIMING_KEPT", 2)
    plant, controller = pair
    remote = RemoteController(controller, _FreezeWitness, params={"law": "witness"})
    with _serving(remote, stand_in_plant.controllers, max_wall_time=5.0, silence_timeout=0.3, join_timeout=5.0) as summary:
        _answered_resting_states(plant, stand_in_plant, remote, 3)
    assert summary["answered"] == 3
    assert list(remote.timing["seq"]) == [1, 2] and all(len(values) == 2 for values in remote.timing.values())
