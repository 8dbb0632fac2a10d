"""Probes of the links' borders from outside, as an attacker or a buggy client would send them.

The vehicle and plant half of the robustness campaign (``python benchmarks/robustness.py``) and of
its seeded slice in the tests (``tests/sims/test_robustness_campaign.py``); the tests of the
borders share its drivers (the source-port flood, the junk payloads, the held-robot bounds, the
kill-and-measure loop). Everything runs on loopback, on free ports; every vehicle, server and
controller is an ``interact`` child process, always stopped; every wait is bounded.

What a row counts, from what crosses the wire only:

* ``tried``: inputs sent;
* ``refused``: inputs the other side answered with a refusal (a COMMAND_ACK other than
  ACCEPTED, a "Setpoint refused" or "Unknown parameter" STATUSTEXT, a PARAM_VALUE holding
  another value than the one sent; the plant's ``malformed``, ``refused`` and ``foreign`` counts);
* ``crashes``: the process died, or stopped answering (no HEARTBEAT for 3 s; no status reply);
* ``non-finite``: telemetry or state fields that are NaN or ±Inf (ODOMETRY's covariances excepted:
  there NaN is MAVLink's "unknown");
* ``out of limits``: rotor outputs outside 0..1 of their maximum, a position outside the default
  geofence (GF_MAX_HOR_DIST, GF_MAX_VER_DIST), an arm torque outside the motors' ctrlrange.

MAVLink's float fields are float32: 1e150 does not exist on that wire (it would be Inf), so the
wild values there are NaN, ±Inf, ±3.4e38, ±1e20, 1e6 and 1e14.
"""

from __future__ import annotations

import contextlib
import math
import signal
import socket
import struct
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from links.mavlink import px4, type_masks
from links.mavlink.endpoint import mavlink
from links.mavlink.offboard import CommandError, OffboardClient, SetpointStream
from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint
from links.zenoh.keys import RobotKeys
from links.zenoh.session import SessionOptions
from links.zenoh.wire import PlantMode
from sims.plants.arm import SERVO_FREQUENCY
from sims.rigs.arm import arm_model
from sims.rigs.tunings import HEX_GEOFENCE_HEIGHT, HEX_GEOFENCE_RADIUS
from sims.tooling.ports import free_port
from sims.tooling.processes import child_process, interact_command, read

WIRE_WILD = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e20, -1e20, 1e14, 1e6)
"""The values a spoiled float32 field of a MAVLink message takes."""
FUZZED_MESSAGES = (
    "SET_POSITION_TARGET_LOCAL_NED",
    "SET_ATTITUDE_TARGET",
    "BODY_WRENCH_SETPOINT",
    "SET_ACTUATOR_CONTROL_TARGET",
    "COMMAND_LONG",
    "COMMAND_INT",
    "PARAM_SET",
)
"""The message types the framed fuzz packs: everything the stand-in acts on."""
_COMMANDS = (
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
    mavlink.MAV_CMD_DO_SET_MODE,
    mavlink.MAV_CMD_NAV_TAKEOFF,
    mavlink.MAV_CMD_NAV_LAND,
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
    mavlink.MAV_CMD_REQUEST_MESSAGE,
)
_PARAMETER_NAMES = (
    b"COM_OF_LOSS_T",
    b"GF_MAX_HOR_DIST",
    b"MPC_XY_VEL_MAX",
    b"IC_WRENCH_F",
    b"MPC_TILTMAX_AIR",
    b"IC_POS_P",
    b"MC_ROLLRATE_MAX",
    b"NO_SUCH_PARAM",
)
_POSITION_MASKS = (
    type_masks.POSITION_ONLY,
    type_masks.POSITION_VELOCITY_ACCEL,
    type_masks.POSITION_IGNORE | type_masks.ACCEL_IGNORE | type_masks.YAW_RATE_IGNORE,
)
_ATTITUDE_MASKS = (type_masks.ATTITUDE_THRUST_BODY, type_masks.BODY_RATES_IGNORE)
_INT_RANGES = {"uint8_t": 2**8, "uint16_t": 2**16, "uint32_t": 2**32, "uint64_t": 2**63}
SILENT = 3.0  # [s] without a HEARTBEAT: the vehicle stopped answering
KEY = bytes(range(1, 33))  # the campaign's signing key


# ------------------------------------------------------------------------------------ the vehicle


@contextlib.contextmanager
def vehicle_child(port: int, *, signing_key: bytes | None = None, max_wall_time: float = 300.0) -> Iterator[subprocess.Popen]:
    """``interact vehicle`` (real time, open air) on udpin:127.0.0.1:``port``, stopped on exit."""
    arguments = ["vehicle", "--mavlink", f"udpin:127.0.0.1:{port}", "--max-wall-time", str(max_wall_time)]
    if signing_key is not None:
        arguments += ["--signing-key", signing_key.hex()]
    with child_process(interact_command(*arguments)) as process:
        yield process


class JudgedClient(OffboardClient):
    """An offboard client that judges every message it takes from the vehicle (see the module docstring)."""

    def __init__(self, address: str, **kwargs) -> None:
        super().__init__(address, **kwargs)
        self.judged = 0
        self.nonfinite = 0
        self.out_of_limits = 0
        self.results: Counter[int] = Counter()
        """COMMAND_ACK results by value."""
        self.refusal_texts = 0
        self.pending_params: dict[str, list[float]] = {}
        """PARAM_SET values sent and not yet answered, by name (float32 as on the wire)."""
        self.params_refused = 0

    def absorb(self, m) -> None:
        if m.get_srcSystem() == self.target_system:
            self._judge(m)
        super().absorb(m)

    def _judge(self, m) -> None:
        self.judged += 1
        kind = m.get_type()
        fields = {name: value for name, value in m.to_dict().items() if not name.endswith("covariance")}
        values = [v for value in fields.values() for v in (value if isinstance(value, list) else [value]) if isinstance(v, float)]
        self.nonfinite += not all(math.isfinite(v) for v in values)
        if kind == "ACTUATOR_OUTPUT_STATUS":
            self.out_of_limits += not all(-1e-6 <= u <= 1.0 + 1e-6 for u in m.actuator[:6])
        elif kind == "LOCAL_POSITION_NED":
            self.out_of_limits += math.hypot(m.x, m.y) > HEX_GEOFENCE_RADIUS or -m.z > HEX_GEOFENCE_HEIGHT
        elif kind == "COMMAND_ACK" and m.target_system == self.link.system_id:  # the vehicle acknowledges to every peer
            self.results[m.result] += 1
        elif kind == "STATUSTEXT":
            self.refusal_texts += m.text.startswith(("Setpoint refused", "Unknown parameter"))
        elif kind == "PARAM_VALUE":
            sent = self.pending_params.get(m.param_id)
            if sent:
                self.params_refused += m.param_value != sent.pop(0)

    @property
    def refusals(self) -> int:
        """Answers that refused what was sent (see the module docstring)."""
        return sum(n for result, n in self.results.items() if result != mavlink.MAV_RESULT_ACCEPTED) + self.refusal_texts + self.params_refused

    def send_raw(self, payload: bytes) -> None:
        """Bytes on this client's own socket (the vehicle's peer)."""
        with self.link.locked():
            self.link.connection.write(payload)

    def answering(self) -> bool:
        """The vehicle's last HEARTBEAT is younger than SILENT."""
        return time.monotonic() - self.telemetry.heartbeat_time < SILENT


def connected_client(port: int, **kwargs) -> JudgedClient:
    client = JudgedClient(f"udpout:127.0.0.1:{port}", **kwargs)
    client.connect(timeout=30.0)
    return client


def random_datagram(rng: np.random.Generator) -> bytes:
    """1–280 random bytes, one in four starting with MAVLink 2's magic byte (0xFD)."""
    data = bytearray(rng.integers(0, 256, int(rng.integers(1, 281)), dtype=np.uint8).tobytes())
    if rng.random() < 0.25:
        data[0] = 0xFD
    return bytes(data)


def _fuzzed_float(rng: np.random.Generator, ordinary: float) -> float:
    return float(rng.choice(WIRE_WILD)) if rng.random() < 0.15 else float(rng.uniform(-ordinary, ordinary))


def fuzzed_message(rng: np.random.Generator, name: str):
    """A message of type ``name`` with random fields: wild floats among ordinary small ones, random
    ids, masks and command numbers (mostly those the vehicle knows), parameter names known or not."""
    cls = mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{name}")]
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    values = []
    for field, kind in zip(cls.fieldnames, cls.fieldtypes):
        count = lengths[field]
        if field == "target_system":
            value = int(rng.choice((1, 1, 1, 0, 7)))
        elif field == "command":
            value = int(rng.choice(_COMMANDS)) if rng.random() < 0.8 else int(rng.integers(0, 2**16))
        elif field == "param_id":
            value = _PARAMETER_NAMES[int(rng.integers(len(_PARAMETER_NAMES)))]
        elif field == "coordinate_frame":
            value = mavlink.MAV_FRAME_LOCAL_NED if rng.random() < 0.8 else int(rng.integers(0, 256))
        elif field == "type_mask" and rng.random() < 0.7:
            value = int(rng.choice(_ATTITUDE_MASKS if name == "SET_ATTITUDE_TARGET" else _POSITION_MASKS))
        elif kind == "float":
            value = [_fuzzed_float(rng, 2.0) for _ in range(count)] if count else _fuzzed_float(rng, 10.0 if name == "PARAM_SET" else 2.0)
        elif kind == "int32_t":
            value = int(rng.integers(-(2**31), 2**31))
        else:
            value = int(rng.integers(0, _INT_RANGES[kind]))
        values.append(value)
    return cls(*values)


def send_fuzzed(client: JudgedClient, message) -> None:
    """Pack and send one fuzzed message; a PARAM_SET's value is remembered to judge its answer."""
    if message.get_type() == "PARAM_SET" and message.target_system in (0, 1):
        client.pending_params.setdefault(message.param_id, []).append(float(np.float32(message.param_value)))
    client.link.send(message)


FLOOD_SCRIPT = """
import resource, socket, sys, time
port, count = int(sys.argv[1]), int(sys.argv[2])
soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, count + 64), hard))
sockets = []
for i in range(count):  # paced, so that the vehicle reads every datagram rather than the kernel dropping them
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.sendto(b"\\xfd", ("127.0.0.1", port))
    sockets.append(s)  # kept open: each port would take the vehicle's telemetry
    if i % 50 == 49:
        time.sleep(0.005)
print("sent", flush=True)
sys.stdin.read()
"""
"""A child that sends one byte from each of ``count`` source ports and keeps them open until stdin closes."""


@contextlib.contextmanager
def source_port_flood(port: int, count: int) -> Iterator[None]:
    """One 1-byte datagram to ``port`` from each of ``count`` source ports, which stay open inside the block."""
    with subprocess.Popen(
        [sys.executable, "-c", FLOOD_SCRIPT, str(port), str(count)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    ) as flood:
        try:
            if flood.stdout.readline().strip() != "sent":
                raise RuntimeError("the flood did not start")
            yield
        finally:
            flood.kill()


def real_time_factor(client: OffboardClient, duration: float) -> tuple[float, list[float]]:
    """Vehicle time (ODOMETRY) over wall time while listening for ``duration`` s, and the wall times
    of the HEARTBEATs heard meanwhile (the client's own heartbeats keep it a peer); timed from the first
    ODOMETRY heard (a client connects on the vehicle's first heartbeat, before its state flows)."""
    client.poll(0.1)
    started = time.monotonic()
    while not math.isfinite(client.telemetry.time) and time.monotonic() - started < 5.0:
        client.poll(0.05)
    wall0, sim0, beats = time.monotonic(), client.telemetry.time, []
    while time.monotonic() - wall0 < duration:
        client.poll(0.05)
        if client.telemetry.heartbeat_time > (beats[-1] if beats else wall0):
            beats.append(client.telemetry.heartbeat_time)
    return (client.telemetry.time - sim0) / (time.monotonic() - wall0), beats


def forged_command(client: OffboardClient, command: int, timestamp: int, *params: float) -> bytes:
    """A COMMAND_LONG on ``client``'s (link, system, component), signed with a wrong key at ``timestamp``."""
    forger = mavlink.MAVLink(None, srcSystem=client.link.system_id, srcComponent=client.link.component_id)
    forger.signing.secret_key, forger.signing.sign_outgoing = bytes(32), True
    forger.signing.link_id, forger.signing.timestamp = client.link.connection.mav.signing.link_id, timestamp
    values = list(params) + [0.0] * (7 - len(params))
    return mavlink.MAVLink_command_long_message(1, 1, command, 0, *values).pack(forger)


def _drain(client: OffboardClient, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        client.poll(0.02)


def _row(name: str, tried: int, refused: int, crashes: int, client: JudgedClient | None, **figures) -> dict:
    """One table row; ``refused`` None where the other side does not answer what it drops."""
    return {
        "probe": name,
        "tried": tried,
        "refused": refused,
        "crashes": crashes,
        "non-finite": 0 if client is None else client.nonfinite,
        "out of limits": 0 if client is None else client.out_of_limits,
        "figures": figures,
    }


def _crashed(process: subprocess.Popen, client: JudgedClient) -> int:
    return int(process.poll() is not None or not client.answering())


def fuzz_row(seed: int, datagrams: int, messages: int) -> tuple[dict, dict]:
    """Random datagrams from the vehicle's peer, then framed fuzz (valid CRCs, wild values), paced
    in batches; the vehicle must keep answering and its telemetry stay finite and within limits."""
    rng = np.random.default_rng(seed)
    port = free_port()
    with vehicle_child(port) as process:
        client = connected_client(port)
        try:
            crashes = 0
            for k in range(datagrams):
                client.send_raw(random_datagram(rng))
                if k % 200 == 199:
                    client.poll(0.02)
                    crashes |= _crashed(process, client)
            _drain(client, 1.0)
            crashes |= _crashed(process, client)
            random_row = _row("random datagrams", datagrams, None, crashes, client, answering_after=client.answering())
            client.nonfinite = client.out_of_limits = 0
            kinds: Counter[str] = Counter()
            for k in range(messages):
                message = fuzzed_message(rng, FUZZED_MESSAGES[int(rng.integers(len(FUZZED_MESSAGES)))])
                kinds[message.get_type()] += 1
                send_fuzzed(client, message)
                if k % 50 == 49:
                    client.poll(0.03)
                if k % 1000 == 999:
                    crashes |= _crashed(process, client)
            _drain(client, 2.0)
            crashes |= _crashed(process, client)
            framed = _row(
                "framed fuzz",
                messages,
                client.refusals,
                crashes,
                client,
                answering_after=client.answering(),
                by_type=dict(kinds),
                telemetry_judged=client.judged,
            )
        finally:
            client.close()
    return random_row, framed


def flood_row(ports: int, seconds: float) -> dict:
    """``ports`` source ports flood the vehicle: its real-time factor under the flood over the quiet
    one (same process, measured just before), and its heartbeat gaps."""
    port = free_port()
    with vehicle_child(port) as process:
        client = connected_client(port)
        try:
            quiet, _ = real_time_factor(client, seconds)
            with source_port_flood(port, ports):
                flooded, beats = real_time_factor(client, 2 * seconds)
            gaps = np.diff(beats)
            row = _row(
                "source-port flood",
                ports,
                None,
                _crashed(process, client),
                client,
                rtf_quiet=round(quiet, 3),
                rtf_flood=round(flooded, 3),
                rtf_ratio=round(flooded / quiet, 3),
                heartbeat_gap_max_s=round(float(gaps.max()), 2) if len(gaps) else math.inf,
                heartbeats=len(beats),
            )
        finally:
            client.close()
    return row


def forgery_row(rounds: int, seed: int) -> dict:
    """Signing on: per round a forged arm (wrong key, the sender's link id, a timestamp from 1 s to
    10 years ahead) on the sender's own socket, then the sender's signed command, which must be
    acknowledged (else a lockout); the forged arm must not arm the vehicle."""
    rng = np.random.default_rng(seed)
    port = free_port()
    with vehicle_child(port, signing_key=KEY) as process:
        client = connected_client(port, signing_key=KEY)
        lockouts = armed = 0
        try:
            for _ in range(rounds):
                ahead = int(10 ** rng.uniform(5, 10.5))  # [10 µs ticks]: 1 s … 10 years
                client.send_raw(forged_command(client, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, client.link.signing_timestamp + ahead, 1))
                try:
                    client.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout=0.5, retries=2)
                except CommandError:
                    lockouts += 1
                armed += client.telemetry.armed
            row = _row("signing forgeries", rounds, rounds - armed, _crashed(process, client), client, lockouts=lockouts, forged_accepted=armed)
        finally:
            client.close()
    return row


def replay_row(captures: int) -> dict:
    """Signing on: ``captures`` signed commands (arm, set mode, takeoff, PARAM_SET) captured as the
    first vehicle accepts them, replayed from a stranger's socket to the vehicle restarted on the
    same port; none may be accepted, while the live sender's commands are."""
    port = free_port()
    with vehicle_child(port, signing_key=KEY) as process:
        client = connected_client(port, signing_key=KEY)
        try:
            captured = []
            for k in range(captures):
                message = (
                    mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
                    if k % 2 == 0
                    else mavlink.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 2.0 + k, mavlink.MAV_PARAM_TYPE_REAL32)
                )
                with client.link.locked():
                    captured.append(message.pack(client.link.mav))
                client.send_raw(captured[-1])
                _drain(client, 0.05)
            _drain(client, 0.5)
            first_accepted = client.results[mavlink.MAV_RESULT_ACCEPTED] == (captures + 1) // 2
        finally:
            client.close()
        first_crash = process.poll() is not None
    time.sleep(0.2)
    with vehicle_child(port, signing_key=KEY) as process:
        observer = connected_client(port, signing_key=KEY)
        try:
            before = observer.read_parameters(timeout=5.0)["COM_OF_LOSS_T"]
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
                for packet in captured:
                    attacker.sendto(packet, ("127.0.0.1", port))
                    _drain(observer, 0.02)
            _drain(observer, 1.2)  # a heartbeat (1 Hz) would tell an arming
            accepted = (
                observer.results[mavlink.MAV_RESULT_ACCEPTED]
                + int(observer.telemetry.armed)
                + int(observer.read_parameters(timeout=5.0)["COM_OF_LOSS_T"] != before)
            )
            try:
                observer.arm()
                live = True
            except CommandError:
                live = False
            row = _row(
                "replays after restart",
                captures,
                captures - accepted,
                int(first_crash) | _crashed(process, observer),
                observer,
                replays_accepted=accepted,
                captures_valid_before=first_accepted,
                live_arm_accepted=live,
            )
        finally:
            observer.close()
    return row


def _offboard_owner(client: OffboardClient, stream: SetpointStream) -> np.ndarray:
    """Arm, take off, stream position setpoints at the loiter point and enter OFFBOARD; the point held."""
    client.set_parameter("COM_OF_LOSS_T", 1.0)
    client.arm()
    client.takeoff()
    deadline = time.monotonic() + 20.0
    while not (client.telemetry.mode == "AUTO.LOITER" and abs(client.telemetry.T_world_body.translation[2] - 1.5) < 0.05):
        if time.monotonic() > deadline:
            raise TimeoutError(f"no loiter at 1.5 m within 20 s (mode {client.telemetry.mode})")
        client.poll(0.05)
    hold = client.telemetry.T_world_body.translation.copy()
    stream.set(client.send_position_target, hold, 0.0)
    _drain(client, 1.3)
    client.set_mode(px4.MainMode.OFFBOARD)
    return hold


def two_sources_row(setpoints: int, commands: int) -> dict:
    """The owner flies OFFBOARD on a 50 Hz stream; a second source sends conflicting setpoints (1 m
    above), mode changes and PARAM_SETs: refused while the owner lives, and ownership never changes
    (mode stays OFFBOARD, no "owner lost", the owner's point is held within 0.1 m)."""
    port = free_port()
    with vehicle_child(port) as process:
        owner, other = connected_client(port), connected_client(port, system_id=253)
        try:
            with SetpointStream(50.0) as stream:
                hold = _offboard_owner(owner, stream)
                other.poll()
                worst = 0.0
                for k in range(setpoints):
                    other.send_position_target(hold + np.array((0.0, 0.0, 1.0)), 0.0)
                    if k % commands == 0:
                        other.pending_params.setdefault("COM_OF_LOSS_T", []).append(30.0)
                        other.link.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 30.0, mavlink.MAV_PARAM_TYPE_REAL32)
                        other.link.mav.command_long_send(
                            1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(px4.MainMode.POSCTL), 0, 0, 0, 0, 0
                        )
                    other.poll(0.01)
                    owner.poll()
                    worst = max(worst, float(np.linalg.norm(owner.telemetry.T_world_body.translation - hold)))
                _drain(other, 0.5)
                owner.poll()
                texts = owner.telemetry.status_texts + other.telemetry.status_texts
                changes = sum("owner lost" in text for text in texts) + int(owner.telemetry.mode != "OFFBOARD") + int(worst > 0.1)
                sent_commands = 2 * len(range(0, setpoints, commands))
                setpoints_refused = setpoints if worst <= 0.1 else 0
                row = _row(
                    "two sources",
                    setpoints + sent_commands,
                    setpoints_refused + other.refusals,
                    _crashed(process, owner),
                    owner,
                    ownership_changes=changes,
                    intruder_commands_accepted=other.results[mavlink.MAV_RESULT_ACCEPTED],
                    owner_hold_error_m=round(worst, 3),
                    refusal_notices=sum("another source" in text for text in other.telemetry.status_texts),
                )
        finally:
            owner.close()
            other.close()
    return row


@dataclass(frozen=True)
class Scale:
    """How much each probe sends (the campaign's default, or the test suite's slice)."""

    datagrams: int = 10_000
    messages: int = 10_000
    ports: int = 5000
    flood_seconds: float = 2.0
    forgeries: int = 20
    replays: int = 20
    intruder_setpoints: int = 500
    plant_junk: int = 5000
    plant_extremes: int = 12
    kills: int = 5
    overlap: float = 2.0


SLICE = Scale(
    datagrams=500,
    messages=500,
    ports=5000,  # the flood at full size (the test of it is this slice's)
    flood_seconds=1.5,
    forgeries=3,
    replays=4,
    intruder_setpoints=100,
    plant_junk=300,
    plant_extremes=3,
    kills=1,
    overlap=1.0,
)
"""The seeded slice the test suite runs."""


def vehicle_rows(seed: int, scale: Scale = Scale()) -> list[dict]:
    """The vehicle's table (see the module docstring)."""
    return [
        *fuzz_row(seed, scale.datagrams, scale.messages),
        flood_row(scale.ports, scale.flood_seconds),
        forgery_row(scale.forgeries, seed),
        replay_row(scale.replays),
        two_sources_row(scale.intruder_setpoints, 25),
    ]


# ------------------------------------------------------------------------------------ the Zenoh plants

MANGLES: tuple[Callable[[bytes], bytes], ...] = (
    lambda p: p[:10],  # shorter than the header
    lambda p: b"XX" + p[2:],  # magic
    lambda p: p[:2] + bytes([2]) + p[3:],  # version
    lambda p: p[:3] + bytes([99]) + p[4:],  # kind
    lambda p: p[:-8],  # truncated body
    lambda p: p + b"\0" * 8,  # trailing bytes
    lambda p: p[:-8] + struct.pack("<d", math.nan),  # NaN value
    lambda p: p[:12] + struct.pack("<d", math.inf) + p[20:],  # Inf time
)
"""Ways to spoil a valid payload so that :func:`links.zenoh.wire.decode` must refuse it."""


def junk_payload(rng: np.random.Generator, valid: bytes) -> bytes:
    """Random bytes (0–300 of them), or ``valid`` spoiled by one of :data:`MANGLES`."""
    if rng.random() < 0.5:
        return rng.integers(0, 256, int(rng.integers(0, 301)), dtype=np.uint8).tobytes()
    return MANGLES[int(rng.integers(len(MANGLES)))](valid)


@dataclass(frozen=True)
class HoldBound:
    """How far a held robot may move from where it tripped: ``bound`` plus the room its own loop
    (servo, flight controller) needs to stop the motion it had at the trip [rad or m]."""

    bound: float
    stopping: Callable[[wire.Message], float]

    def allowed(self, trip_state: wire.Message) -> float:
        return self.bound + self.stopping(trip_state)


def arm_stopping_room(state: wire.Message) -> float:
    """How far the held arm's servo needs to stop the motion it had at the trip [rad], joint by joint:
    a critically damped loop at ω overshoots from q̇₀ by |q̇₀| / (ω e) while its torque stays within the
    motors; when it saturates, joint j decelerates at a_j = (τ_max,j − |g_j(q)|) / M_jj(q) (its motor
    against its own inertia with the other joints held) and needs q̇₀,j² / (2 a_j). The room is the
    larger of the two, per joint."""
    model = arm_model()
    data = model.pinocchio.createData()
    q, v = np.asarray(state.position, dtype=float), np.abs(np.asarray(state.velocity, dtype=float))
    mass = pin.crba(model.pinocchio, data, q)
    gravity = pin.computeGeneralizedGravity(model.pinocchio, data, q)
    decel = np.maximum(model.torque_limits - np.abs(gravity), 1e-6) / np.diag(mass)
    linear = v / (2 * math.pi * SERVO_FREQUENCY * math.e)
    saturated = v**2 / (2 * decel)
    return float(np.linalg.norm(np.maximum(linear, saturated)))


ARM_HOLD = HoldBound(0.01, arm_stopping_room)
"""The arm [rad]: its servo's own settling from the motion at the trip (:func:`arm_stopping_room`), plus 0.01 rad."""
HEX_HOLD = HoldBound(0.05, lambda state: float(np.linalg.norm(state.twist_body[:3])) * 1.0)
"""The hexarotor [m]: a flight controller that stops within 1 s."""


def _one(index: int, value: float, n: int = 6) -> np.ndarray:
    values = np.zeros(n)
    values[index] = value
    return values


def _arm_torque(torque: np.ndarray):
    return lambda state: (wire.encode_torque_command, np.broadcast_to(torque, (6,)))


def _arm_servo(offset=None, velocity=None, accel=None, position=None):
    zero = np.zeros(6)
    return lambda state: (
        wire.encode_servo_command,
        (np.asarray(state.position) + offset) if position is None else position,
        zero if velocity is None else velocity,
        zero if accel is None else accel,
    )


def _hex_setpoint(position=None, velocity=None, accel=None):
    zero = np.zeros(3)
    return lambda state: (
        wire.encode_setpoint_command,
        np.asarray(state.position_world) if position is None else position,
        zero if velocity is None else velocity,
        zero if accel is None else accel,
        np.asarray(state.quaternion_wxyz),
    )


@dataclass(frozen=True)
class PlantProbe:
    """One Zenoh plant under the campaign: how to start it and speak to it.

    Attributes:
        robot: the key expressions' robot name.
        server: the ``interact`` command that serves it, and its options.
        deadline: its effort interface's deadline [s]; period: its period [s].
        state_kind: the kind of its state messages.
        configuration: "where the robot is", from a state.
        hold: how far a hold may move it.
        steady: a command that keeps it where it is, from a state: (encoder, fields).
        extremes: wire-valid absurd commands by name, each from a state: (encoder, fields).
        out_of_limits: whether a state reports something beyond the plant's limits.
    """

    robot: str
    server: tuple[str, ...]
    deadline: float
    period: float
    state_kind: wire.Kind
    configuration: Callable[[wire.Message], np.ndarray]
    hold: HoldBound
    steady: Callable
    extremes: dict[str, Callable]
    out_of_limits: Callable[[wire.Message], bool]


def _arm_probe() -> PlantProbe:
    from sims.plants.arm import build_arm_model

    low, high = build_arm_model(None).actuator_ctrlrange[:6].T
    return PlantProbe(
        robot="arm",
        server=("arm-server", "--rate", "500"),
        deadline=0.020,
        period=1 / 500,
        state_kind=wire.Kind.JOINT_STATE,
        configuration=lambda state: np.asarray(state.position),
        hold=ARM_HOLD,
        steady=lambda state: (wire.encode_torque_command, np.asarray(state.effort)),  # what it applies: the arm stays
        extremes={
            "torque 1e3 N.m": _arm_torque(np.full(6, 1e3)),
            "torque -1e3 N.m": _arm_torque(np.full(6, -1e3)),
            "torque 1e150 N.m": _arm_torque(np.full(6, 1e150)),
            "torque -1e150 N.m (one joint)": _arm_torque(_one(1, -1e150)),
            "servo +8 rad": _arm_servo(offset=_one(1, 8.0)),
            "servo 1e150 rad": _arm_servo(position=np.full(6, 1e150)),
            "servo 1e3 rad/s": _arm_servo(offset=np.zeros(6), velocity=_one(1, 1e3)),
            "servo -1e150 rad/s2": _arm_servo(offset=np.zeros(6), accel=_one(1, -1e150)),
        },
        out_of_limits=lambda state: bool(np.any(np.asarray(state.effort) < low - 1e-9) or np.any(np.asarray(state.effort) > high + 1e-9)),
    )


def _hex_probe() -> PlantProbe:
    from sims.rigs.tunings import HEX_PERIOD

    return PlantProbe(
        robot="hex",
        server=("hex-server",),
        deadline=0.020,
        period=HEX_PERIOD,
        state_kind=wire.Kind.BODY_STATE,
        configuration=lambda state: np.asarray(state.position_world),
        hold=HEX_HOLD,
        steady=_hex_setpoint(),
        extremes={
            "wrench 1e14": lambda state: (wire.encode_body_wrench_command, np.full(6, 1e14)),
            "wrench -1e150": lambda state: (wire.encode_body_wrench_command, np.full(6, -1e150)),
            "force z 1e3 N": lambda state: (wire.encode_body_wrench_command, _one(2, 1e3)),
            "setpoint 1e20 m": _hex_setpoint(position=np.array((1e20, 0.0, 1.5))),
            "setpoint 1e6 m": _hex_setpoint(position=np.array((1e6, 0.0, 1.5))),
            "setpoint underground": _hex_setpoint(position=np.array((0.0, 0.0, -1.0))),
            "setpoint 1e14 m/s": _hex_setpoint(velocity=np.array((1e14, 0.0, 0.0))),
            "setpoint 1e150 m/s2": _hex_setpoint(accel=np.array((0.0, 0.0, 1e150))),
        },
        out_of_limits=lambda state: math.hypot(*state.position_world[:2]) > HEX_GEOFENCE_RADIUS or state.position_world[2] > HEX_GEOFENCE_HEIGHT,
    )


PLANT_PROBES: dict[str, Callable[[], PlantProbe]] = {"arm": _arm_probe, "hex": _hex_probe}


def _finite(state: wire.Message) -> bool:
    return all(np.all(np.isfinite(np.asarray(value, dtype=float))) for value in state[2:]) and math.isfinite(state.header.time)


def wait_for(condition: Callable[[], bool], timeout: float) -> bool:
    """Poll ``condition`` every 50 ms until it holds (True) or ``timeout`` s pass (False)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return False


def _zenoh_endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"


def _server_command(probe: PlantProbe, endpoint: str, *options: str) -> list[str]:
    return interact_command(*probe.server, "--listen", endpoint, "--max-wall-time", "300", *options)


def _controller_command(probe: PlantProbe, endpoint: str, *options: str) -> list[str]:
    return interact_command("controller", "--connect", endpoint, "--law", "impedance", "--robot", probe.robot, "--max-wall-time", "300", *options)


class RawController:
    """This process as a controller of a plant: its own stream and token, answering states itself."""

    def __init__(self, probe: PlantProbe, endpoint: str) -> None:
        self.probe = probe
        self.keys = RobotKeys("interaction", probe.robot)
        self.link = LinkEndpoint(SessionOptions(connect=(endpoint,)), self.keys)
        self.states = self.link.inbox(self.keys.state, frozenset((probe.state_kind,)), backlog=4096)
        self._commands = self.link.publisher(self.keys.command)
        self.link.declare_presence(self.keys.controller_token(self.link.stream))
        self._seen = 0
        self._seq = 0
        self.received: list[wire.Message] = []

    def status(self) -> dict:
        return self.link.query_json(self.keys.status, 1.0) or {}

    def next_state(self, timeout: float = 1.0) -> wire.Message | None:
        """The newest state after the last one seen (all of them kept in ``received``)."""
        self._seen, _ = self.states.wait(self._seen, time.perf_counter() + timeout)
        new = self.states.take()
        self.received += new
        return new[-1] if new else None

    def answer(self, state: wire.Message, make: Callable) -> None:
        encode, *fields = make(state)
        self._commands.put(encode(self.link.stream, self._seq, state.header.time, state.header.seq, *fields))
        self._seq += 1

    def close(self) -> None:
        self.link.close()


def extremes_row(probe: PlantProbe, trials: int) -> dict:
    """Per trial: 0.3 s of steady commands, five of one absurd command, then 1 s of silence; the
    largest motion of the held robot from where it tripped, against the bound."""
    endpoint = _zenoh_endpoint()
    names = list(probe.extremes)[:trials]
    with child_process(_server_command(probe, endpoint, "--owner-grace", "5")) as server:
        controller = RawController(probe, endpoint)
        try:
            if controller.next_state(timeout=60.0) is None:
                raise TimeoutError(f"no state from {probe.server[0]} within 60 s: {read(server.log)[-500:]}")
            before, motions, ratios, crashes = controller.status(), {}, [], 0
            for name in names:
                steady_end = time.monotonic() + 0.3
                while time.monotonic() < steady_end:
                    state = controller.next_state()
                    if state is not None:
                        controller.answer(state, probe.steady)
                for _ in range(5):
                    state = controller.next_state()
                    if state is not None:
                        controller.answer(state, probe.extremes[name])
                held_from = len(controller.received)
                silence_end = time.monotonic() + 1.0
                while time.monotonic() < silence_end:
                    controller.next_state()
                held = [s for s in controller.received[held_from:] if s.mode is PlantMode.HOLD]  # from the plant's own trip on
                trip = held[0] if held else None
                worst = max((float(np.linalg.norm(probe.configuration(s) - probe.configuration(trip))) for s in held), default=math.inf)
                motions[name] = round(worst, 5)
                ratios.append(worst / probe.hold.allowed(trip) if held else math.inf)
                crashes |= int(server.poll() is not None or not held)
            after = controller.status()
            crashes |= int(not after)
            received = controller.received
        finally:
            controller.close()
    refused = after.get("commands", {}).get("refused", 0) - before.get("commands", {}).get("refused", 0)
    return {
        "probe": f"{probe.robot}: wire-valid extremes",
        "tried": 5 * len(names),
        "refused": refused,
        "crashes": crashes,
        "non-finite": sum(not _finite(s) for s in received),
        "out of limits": sum(bool(probe.out_of_limits(s)) for s in received),
        "figures": {
            "held_motion_max": max(motions.values()),
            "held_motion_over_bound_max": round(max(ratios), 3),
            "bound": f"{probe.hold.bound:g} + stopping room",
            "clamped": after.get("clamped_torque_commands", 0) - before.get("clamped_torque_commands", 0),
            "by_extreme": motions,
        },
    }


def junk_and_plant_kill_rows(probe: PlantProbe, count: int, seed: int) -> tuple[dict, dict]:
    """An ``interact controller`` owns the plant; ``count`` junk payloads on the command key must be
    dropped and counted (``malformed``) while it keeps control; then the plant is killed -9 and the
    controller must end by itself, without a traceback, saying so."""
    rng = np.random.default_rng(seed)
    endpoint = _zenoh_endpoint()
    keys = RobotKeys("interaction", probe.robot)
    observer = LinkEndpoint(SessionOptions(connect=(endpoint,)), keys)
    try:
        with (
            child_process(_server_command(probe, endpoint, "--wait-for-controller", "60")) as server,
            child_process(_controller_command(probe, endpoint)) as controller,
        ):
            status = lambda: observer.query_json(keys.status, 1.0) or {}
            if not wait_for(lambda: status().get("owner") is not None and status().get("time", 0.0) > 0.5, 60.0):
                raise TimeoutError(f"the controller did not take the plant: {read(controller.log)[-500:]}")
            before = status()
            publisher = observer.publisher(keys.command)
            valid = probe.steady(_any_state(probe))
            valid_payload = valid[0](observer.stream, 0, 0.0, 0, *valid[1:])
            for _ in range(count):
                publisher.put(junk_payload(rng, valid_payload))
            counted = wait_for(lambda: status().get("commands", {}).get("malformed", 0) - before["commands"]["malformed"] >= count, 10.0)
            after = status()
            malformed = after.get("commands", {}).get("malformed", 0) - before["commands"]["malformed"]
            junk = {
                "probe": f"{probe.robot}: junk payloads",
                "tried": count,
                "refused": malformed,
                "crashes": int(server.poll() is not None or not after or controller.poll() is not None),
                "non-finite": 0,
                "out of limits": 0,
                "figures": {"all_counted": counted, "owner_kept": after.get("owner") == before["owner"], "mode_after": after.get("mode")},
            }
            server.send_signal(signal.SIGKILL)
            killed_at = time.monotonic()
            try:
                controller.wait(timeout=20.0)
            except subprocess.TimeoutExpired:
                pass
            log = read(controller.log)
            kill = {
                "probe": f"{probe.robot}: kill -9 of the plant",
                "tried": 1,
                "refused": None,
                "crashes": int(controller.returncode not in (0,) or "Traceback" in log),
                "non-finite": 0,
                "out of limits": 0,
                "figures": {
                    "controller_exit": controller.returncode,
                    "ended_after_s": round(time.monotonic() - killed_at, 2),
                    "said": log.strip().splitlines()[-1][:90] if log.strip() else "",
                },
            }
    finally:
        observer.close()
    return junk, kill


def _any_state(probe: PlantProbe) -> wire.Message:
    """A state of the probe's kind at rest (to build a valid command to spoil)."""
    zero3, zero6 = np.zeros(3), np.zeros(6)
    if probe.state_kind is wire.Kind.JOINT_STATE:
        return wire.decode(wire.encode_joint_state(1, 0, 0.0, PlantMode.TORQUE, zero6, zero6, zero6, zero6))
    return wire.decode(wire.encode_body_state(1, 0, 0.0, PlantMode.WRENCH, zero3, np.array((1.0, 0, 0, 0)), zero6, zero6))


def ownership_run(trace_path: Path, kills: int, *, probe: PlantProbe | None = None, overlap: float = 3.0, owner_grace: float = 0.5) -> dict:
    """``kills`` rounds of: a new ``interact controller`` joins the owner, both run for ``overlap`` s, the owner is killed -9.

    Returns the owners seen during each overlap, the server's final status, each newcomer's log, and
    per kill (from the server's trace) ``held_after`` and ``ran_until`` (:func:`watchdog_timing`) and
    ``takeover``, the wall time from the hold to the newcomer's first tick [s].
    """
    probe = probe or _arm_probe()
    keys = RobotKeys("interaction", probe.robot)
    endpoint = _zenoh_endpoint()
    server_command = _server_command(probe, endpoint, "--wait-for-controller", "30", "--owner-grace", str(owner_grace), "--trace", str(trace_path))
    controller_command = _controller_command(probe, endpoint)
    observer = LinkEndpoint(SessionOptions(connect=(endpoint,)), keys)
    status = lambda: observer.query_json(keys.status, 0.3) or {}
    overlaps, logs = [], []
    try:
        with child_process(server_command) as server, contextlib.ExitStack() as controllers:
            owner_process = controllers.enter_context(child_process(controller_command))
            if not wait_for(lambda: status().get("owner") is not None and status().get("time", 0.0) > 0.5, 60.0):
                raise TimeoutError(read(server.log)[-1000:])
            for _ in range(kills):
                newcomer = controllers.enter_context(child_process(controller_command))
                if not wait_for(lambda newcomer=newcomer: "refused" in read(newcomer.log), 60.0):
                    raise TimeoutError(read(newcomer.log)[-1000:])
                owners, end = [], time.monotonic() + overlap
                while time.monotonic() < end:
                    owners.append(status().get("owner"))
                    time.sleep(0.1)
                overlaps.append((owners, status()))
                before = status()["owner"]
                owner_process.send_signal(signal.SIGKILL)
                if not wait_for(
                    lambda before=before: status().get("owner") not in (None, before) and status().get("mode") not in ("hold", "waiting"), 30.0
                ):
                    raise TimeoutError(read(newcomer.log)[-1000:])
                logs.append(read(newcomer.log))
                owner_process = newcomer
            time.sleep(0.5)
            final = status()
            server.send_signal(signal.SIGTERM)  # the server saves its trace and closes (SIGINT may be ignored: a background job's)
            try:
                server.wait(timeout=30.0)
            except subprocess.TimeoutExpired:
                raise TimeoutError(f"the server did not end within 30 s of SIGTERM: {read(server.log)[-2000:]}") from None
    finally:
        observer.close()

    trace = np.load(trace_path)
    mode, arrived, wall = trace["mode"], trace["arrived"], trace["wall_time"]
    hold = np.flatnonzero(mode == PlantMode.HOLD)
    runs = sorted(
        sorted(np.split(hold, np.flatnonzero(np.diff(hold) > 1) + 1), key=len)[-kills:], key=lambda run: run[0]
    )  # a kill's hold lasts until the takeover
    held_after, ran_until = zip(*(watchdog_timing(wall, arrived, run[0]) for run in runs))
    takeover = [float(wall[run[-1] + 1] - wall[run[0]]) for run in runs]
    return {"overlaps": overlaps, "final": final, "logs": logs, "held_after": list(held_after), "ran_until": list(ran_until), "takeover": takeover}


def watchdog_timing(wall_time: np.ndarray, arrived: np.ndarray, trip: int) -> tuple[float, float]:
    """(held_after, ran_until) [s] of a plant server's trace for the hold that starts at tick ``trip``:
    the wall time from the tick that took in the last command (fresh or late: the watchdog counts
    from its arrival) to the tick that chose the hold, and to the last tick that still chose a
    command. A watchdog that holds at its first tick past the deadline has ran_until <= the
    deadline and held_after >= the deadline − one period, however long a stall of the server delays
    the hold itself."""
    last_arrival = np.flatnonzero(arrived[:trip])[-1]
    return float(wall_time[trip] - wall_time[last_arrival]), float(wall_time[trip - 1] - wall_time[last_arrival])


def ownership_rows(probe: PlantProbe, kills: int, overlap: float, trace_path: Path) -> tuple[dict, dict]:
    """The intruding controller (ownership changes while the owner lives) and kill -9 of the owner
    (time to hold against the deadline plus one period), from one :func:`ownership_run`."""
    run = ownership_run(trace_path, kills, probe=probe, overlap=overlap)
    changes = sum(len(set(owners)) - 1 + int(status.get("owner_handovers") != k) for k, (owners, status) in enumerate(run["overlaps"]))
    told = sum("refused: the plant obeys controller stream" in log for log in run["logs"])
    final = run["final"]
    intruder = {
        "probe": f"{probe.robot}: intruding controller",
        "tried": kills,
        "refused": told,
        "crashes": int(not final),
        "non-finite": 0,
        "out of limits": 0,
        "figures": {
            "ownership_changes_while_owner_lives": changes,
            "foreign_commands": final.get("commands", {}).get("foreign"),
            "lost": final.get("commands", {}).get("lost"),
        },
    }
    held, ran_until = run["held_after"], run["ran_until"]
    limit = probe.deadline + probe.period
    kill = {
        "probe": f"{probe.robot}: kill -9 of the controller",
        "tried": kills,
        "refused": None,
        "crashes": int(not final),
        "non-finite": 0,
        "out of limits": 0,
        "figures": {
            "hold_after_ms_median": round(1e3 * float(np.median(held)), 1),
            "hold_after_ms_max": round(1e3 * max(held), 1),
            "ran_until_ms_max": round(1e3 * max(ran_until), 1),
            "deadline_plus_period_ms": round(1e3 * limit, 1),
            "held_at_first_tick_past_deadline": f"{sum(r <= limit for r in ran_until)}/{kills}",
            "takeover_s_max": round(max(run["takeover"]), 2),
        },
    }
    return intruder, kill


def plant_rows(seed: int, scale: Scale, workdir: Path) -> list[dict]:
    """The plants' table (see the module docstring); traces go to ``workdir``."""
    rows = []
    for name, make in PLANT_PROBES.items():
        probe = make()
        rows += junk_and_plant_kill_rows(probe, scale.plant_junk, seed)
        rows.append(extremes_row(probe, scale.plant_extremes))
        rows += ownership_rows(probe, scale.kills, scale.overlap, workdir / f"{name}-trace.npz")
    return rows
