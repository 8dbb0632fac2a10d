"""An offboard controller's side of the link: commands with acknowledgement, setpoints, telemetry.

Everything crossing this class is in the package's frames (world ENU, body FLU, SI units); the
conversion to MAVLink's NED/FRD happens in :mod:`links.mavlink.frames` only.

Command levels, as the vehicle takes them:

(a) :meth:`OffboardClient.send_position_target`: position/velocity/acceleration + yaw
    (SET_POSITION_TARGET_LOCAL_NED): an outer loop (e.g. admittance) over the autopilot's loops;
(b) :meth:`OffboardClient.send_attitude_thrust`: attitude + 3-D body thrust (SET_ATTITUDE_TARGET
    with ``thrust_body`` and type_mask bit 32);
(c) :meth:`OffboardClient.send_body_wrench`: a body wrench for fully actuated vehicles
    (BODY_WRENCH_SETPOINT, the project dialect);
(d) :meth:`OffboardClient.send_rotor_controls`: normalised rotor commands (SET_ACTUATOR_CONTROL_TARGET).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Self

import numpy as np
import pinocchio as pin

from interaction.errors import InteractionError
from links.mavlink import frames, px4, type_masks
from links.mavlink.endpoint import MavlinkEndpoint, mavlink
from links.mavlink.param_encoding import wire_to_value

ACCELERATION_LIMIT = 2.0 * 9.80665  # [m/s²] the largest acceleration target sent (2 g: far beyond what a multirotor holds)
_RESULT_NAMES = {value: name for name, value in vars(mavlink).items() if name.startswith("MAV_RESULT_") and isinstance(value, int)}


class CommandError(InteractionError, RuntimeError):
    """A command was denied by the vehicle or never acknowledged.

    Attributes:
        command: the MAV_CMD id.
        result: the MAV_RESULT of the COMMAND_ACK, None when none came.
    """

    def __init__(self, command: int, result: int | None, detail: str = "") -> None:
        self.command, self.result = command, result
        outcome = "no COMMAND_ACK" if result is None else _RESULT_NAMES.get(result, str(result))
        super().__init__(f"command {command}: {outcome}{': ' + detail if detail else ''}")


class VehicleTimeout(InteractionError, TimeoutError):
    """The vehicle did not send what was awaited in time (a :class:`TimeoutError` too).

    Attributes:
        awaited: what was awaited (``"HEARTBEAT from system 1"``, ``"PARAM_VALUE for MPC_XY_VEL_MAX"``).
        timeout: how long was waited [s].
    """

    def __init__(self, awaited: str, timeout: float, detail: str = "") -> None:
        self.awaited, self.timeout = awaited, timeout
        super().__init__(f"no {awaited} within {timeout} s{': ' + detail if detail else ''}")


@dataclass
class Telemetry:
    """The latest vehicle state, in the package's frames.

    Attributes:
        time: vehicle time of the last ODOMETRY [s].
        T_world_body: pose (ENU ← FLU).
        twist_body: body twist (v, ω), FLU [m/s, rad/s].
        wrench_tool: the tool's measured wrench about the tool tip, body FLU axes [N, N·m].
        wrench_time: vehicle time of that wrench [s].
    """

    time: float = -math.inf
    T_world_body: pin.SE3 = field(default_factory=pin.SE3.Identity)
    twist_body: np.ndarray = field(default_factory=lambda: np.zeros(6))
    wrench_tool: np.ndarray = field(default_factory=lambda: np.zeros(6))
    wrench_time: float = -math.inf
    armed: bool = False
    custom_mode: int = 0
    landed_state: int = 0
    heartbeat_time: float = -math.inf
    """Wall-clock time of the vehicle's last HEARTBEAT."""
    status_texts: list[str] = field(default_factory=list)

    @property
    def mode(self) -> str:
        return px4.name(self.custom_mode)


class OffboardClient:
    """Drives one vehicle (system ``target_system``, autopilot component 1) over MAVLink.

    Args:
        address: pymavlink connection string: ``udpin:0.0.0.0:14540`` for real PX4 SITL (its
            offboard link sends from 14580 to 14540), ``udpout:127.0.0.1:PORT`` for a stand-in that
            listens with ``udpin`` (README, "MAVLink").
        system_id, component_id: this controller's ids (an onboard computer by default).
        signing_key: MAVLink 2 signing key, if the vehicle requires signed messages.
        heartbeat_type: the MAV_TYPE it announces. MAV_TYPE_GCS by default: PX4 sends STATUSTEXT
            (the reasons for its denials) only to links with a fresh ground-station heartbeat
            (streams/STATUSTEXT.hpp); MAV_TYPE_ONBOARD_CONTROLLER gets no texts from PX4.
        bytewise_parameters: the vehicle encodes integer parameters bytewise (PX4, the stand-in); False for
            ArduPilot, which casts them to float (:func:`~links.mavlink.param_encoding.wire_to_value`).
    """

    def __init__(
        self,
        address: str,
        *,
        system_id: int = 254,
        component_id: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER,
        target_system: int = 1,
        signing_key: bytes | None = None,
        heartbeat_type: int = mavlink.MAV_TYPE_GCS,
        bytewise_parameters: bool = True,
    ) -> None:
        self.heartbeat_type = heartbeat_type
        self.bytewise_parameters = bytewise_parameters
        self.link = MavlinkEndpoint(address, system_id=system_id, component_id=component_id, signing_key=signing_key)
        self._mav = _LockedSender(self.link)  # senders usable from a SetpointStream thread too
        self.target_system = target_system
        self.telemetry = Telemetry()
        self._acks: dict[int, int] = {}
        self.latest: dict[str, object] = {}
        """The last message of each type from the vehicle."""
        self.parameters: dict[str, float] = {}
        """PARAM_VALUEs received, by name."""
        self.parameter_count = 0
        self.invalid_messages = 0
        """Telemetry messages dropped because a value was not finite (the last valid state is kept)."""
        self._boot = time.monotonic()
        self._last_heartbeat_sent = -math.inf
        self.origin_world = np.zeros(3)
        """Where the vehicle's local NED origin lies in the package's world frame [m] (ENU): added to
        every ODOMETRY position, taken off every position setpoint. Zero for the stand-in; real PX4
        puts its origin where its estimator started."""

    # ------------------------------------------------------------------ receiving

    def poll(self, timeout: float = 0.0, *, spin: bool = False) -> int:
        """Read what has arrived (waiting up to ``timeout`` for the first message, busy-polling with
        ``spin``); returns how many."""
        count = 0
        message = self.link.receive(timeout, spin=spin)
        while message is not None:
            self.absorb(message)
            count += 1
            message = self.link.receive(0.0)
        self._heartbeat_if_due()
        return count

    def absorb(self, m) -> None:
        """Take one message from the vehicle into :attr:`telemetry`, :attr:`latest` and the
        acknowledgements: what :meth:`poll` does with each message, for callers that read
        ``client.link`` themselves (to time events message by message)."""
        if m.get_srcSystem() != self.target_system:
            return
        kind, t = m.get_type(), self.telemetry
        self.latest[kind] = m
        if kind == "HEARTBEAT" and m.get_srcComponent() == 1:
            t.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            t.custom_mode, t.heartbeat_time = m.custom_mode, time.monotonic()
        elif kind == "ODOMETRY":
            self._odometry(m)
        elif kind == "TOOL_WRENCH":
            wrench = np.concatenate((frames.frd_to_body(np.asarray(m.force)), frames.frd_to_body(np.asarray(m.torque))))
            if not np.all(np.isfinite(wrench)):
                self.invalid_messages += 1
                return
            t.wrench_tool, t.wrench_time = wrench, m.time_usec * 1e-6
        elif kind == "EXTENDED_SYS_STATE":
            t.landed_state = m.landed_state
        elif kind == "COMMAND_ACK":
            self._acks[m.command] = m.result
        elif kind == "STATUSTEXT":
            t.status_texts.append(m.text)
        elif kind == "PARAM_VALUE":
            self.parameters[m.param_id] = wire_to_value(m.param_value, m.param_type, bytewise=self.bytewise_parameters)
            self.parameter_count = m.param_count

    def _odometry(self, m) -> None:
        """ODOMETRY into the pose and twist, in the frames its fields name: pose in local NED
        (``frame_id``); velocity in body FRD or local NED (``child_frame_id``: PX4 v1.16 sends
        LOCAL_NED, rotated into the body here with the message's own attitude); body rates FRD.
        Anything else, or a value that is not finite, is dropped and counted."""
        t = self.telemetry
        values = np.array((m.x, m.y, m.z, m.vx, m.vy, m.vz, m.rollspeed, m.pitchspeed, m.yawspeed))  # position, velocity, rates
        try:
            R = frames.rotation_from_ned_frd(frames.rotation_from_wxyz(np.asarray(m.q)))  # NaN q: MAVLink's "invalid"
        except ValueError:
            R = None
        known_frames = m.frame_id == mavlink.MAV_FRAME_LOCAL_NED and m.child_frame_id in (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD)
        if R is None or not known_frames or not np.isfinite(values).all():
            self.invalid_messages += 1  # keep the last valid state; a law never sees NaN (or a guessed frame) from here
            return
        velocity_body = frames.frd_to_body(values[3:6]) if m.child_frame_id == mavlink.MAV_FRAME_BODY_FRD else frames.ned_to_body(values[3:6], R)
        twist_body = np.empty(6)
        twist_body[:3], twist_body[3:] = velocity_body, frames.frd_to_body(values[6:])
        t.T_world_body = pin.SE3(R, frames.ned_to_world(values[:3]) + self.origin_world)
        t.twist_body = twist_body
        t.time = m.time_usec * 1e-6

    def _heartbeat_if_due(self) -> None:
        now = time.monotonic()
        if now - self._last_heartbeat_sent >= 1.0:
            self._mav.heartbeat_send(self.heartbeat_type, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)
            self._last_heartbeat_sent = now

    def connect(self, timeout: float = 10.0) -> None:
        """Announce ourselves and wait for the vehicle's heartbeat.

        Raises:
            VehicleTimeout: no heartbeat from the vehicle within ``timeout``.
        """
        deadline = time.monotonic() + timeout
        while self.telemetry.heartbeat_time == -math.inf:
            if time.monotonic() > deadline:
                raise VehicleTimeout(f"HEARTBEAT from system {self.target_system}", timeout)
            self._last_heartbeat_sent = -math.inf  # keep announcing until the vehicle answers
            self.poll(0.1)

    def next_state(self, after: float, timeout: float = 2.0, *, spin: bool = False) -> Telemetry:
        """Wait for the pose and the tool wrench of one vehicle instant later than ``after``
        (``spin``: busy-poll, for the lowest latency); returns as soon as they are in, the messages
        behind them unread until the next :meth:`poll` or wait.

        Raises:
            VehicleTimeout: if they do not arrive within ``timeout`` seconds of wall time.
        """
        deadline = time.monotonic() + timeout
        t = self.telemetry
        while not (t.time > after and t.wrench_time == t.time):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise VehicleTimeout(f"state newer than t = {after:.3f} s", timeout)
            message = self.link.receive(min(remaining, 0.05), spin=spin)
            if message is not None:  # one at a time: what follows the instant is left for the next read
                self.absorb(message)
            self._heartbeat_if_due()
        return t

    # ------------------------------------------------------------------ commands

    def command(self, command: int, *params: float, timeout: float = 0.5, retries: int = 3, keep_alive=None) -> None:
        """COMMAND_LONG, retried (confirmation 0, 1, …) until a COMMAND_ACK arrives.

        Args:
            keep_alive: called while waiting (a lockstep controller keeps its setpoints going).

        Raises:
            CommandError: on any result but ACCEPTED, or no ACK after ``retries`` tries.
        """
        values = list(params) + [0.0] * (7 - len(params))
        for confirmation in range(retries):
            self._acks.pop(command, None)
            self._mav.command_long_send(self.target_system, 1, command, confirmation, *values)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                if keep_alive is not None:
                    keep_alive()
                self.poll(0.0 if keep_alive is not None else 0.02)
                if command in self._acks:
                    result = self._acks.pop(command)
                    if result == mavlink.MAV_RESULT_IN_PROGRESS:
                        deadline = time.monotonic() + timeout
                        continue
                    if result != mavlink.MAV_RESULT_ACCEPTED:
                        reason = self.telemetry.status_texts[-1] if self.telemetry.status_texts else ""
                        raise CommandError(command, result, reason)
                    return
        raise CommandError(command, None)

    def arm(self, **kwargs) -> None:
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, **kwargs)

    def disarm(self, *, force: bool = False, **kwargs) -> None:
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, px4.FORCE_ARM_DISARM if force else 0, **kwargs)

    def set_mode(self, main: px4.MainMode, sub: px4.AutoMode | int = 0, **kwargs) -> None:
        self.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(main), int(sub), **kwargs)

    def takeoff(self, altitude_amsl: float = math.nan, **kwargs) -> None:
        self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, altitude_amsl, **kwargs)

    def land(self, **kwargs) -> None:
        self.command(mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, **kwargs)

    def set_message_interval(self, message_id: int, interval: float, **kwargs) -> None:
        """Ask for ``message_id`` every ``interval`` seconds (vehicle time)."""
        self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, interval * 1e6, **kwargs)

    def read_parameters(self, timeout: float = 2.0) -> dict[str, float]:
        """PARAM_REQUEST_LIST, then every PARAM_VALUE until all ``param_count`` have arrived.

        Raises:
            VehicleTimeout: if some are missing after ``timeout`` seconds.
        """
        self.parameters.clear()
        self._mav.param_request_list_send(self.target_system, 1)
        deadline = time.monotonic() + timeout
        while not (self.parameter_count and len(self.parameters) >= self.parameter_count):
            if time.monotonic() > deadline:
                raise VehicleTimeout(f"full parameter list ({self.parameter_count})", timeout, f"got {len(self.parameters)}")
            self.poll(0.05)
        return dict(self.parameters)

    def read_parameter(self, name: str, timeout: float = 1.0) -> float:
        """PARAM_REQUEST_READ; the value the vehicle holds.

        Raises:
            VehicleTimeout: no PARAM_VALUE for ``name`` within ``timeout``.
        """
        return self._parameter_exchange(name, lambda: self._mav.param_request_read_send(self.target_system, 1, name.encode(), -1), timeout)

    def set_parameter(self, name: str, value: float, timeout: float = 1.0) -> float:
        """PARAM_SET; returns the value the vehicle holds afterwards (unchanged if it refused).

        Raises:
            VehicleTimeout: no PARAM_VALUE for ``name`` within ``timeout``.
        """
        return self._parameter_exchange(name, lambda: self._mav.param_set_send(self.target_system, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32), timeout)

    def _parameter_exchange(self, name: str, send: Callable[[], None], timeout: float) -> float:
        """``send()`` until a PARAM_VALUE for ``name`` answers; its value."""
        self.parameters.pop(name, None)
        deadline = time.monotonic() + timeout
        resend = -math.inf
        while name not in self.parameters:
            now = time.monotonic()
            if now > deadline:
                raise VehicleTimeout(f"PARAM_VALUE for {name}", timeout)
            if now - resend > 0.5:  # UDP: repeat until answered, as ground stations do
                send()
                resend = now
            self.poll(0.05)
        return self.parameters[name]

    # ------------------------------------------------------------------ setpoints

    def _time_boot_ms(self) -> int:
        return int((time.monotonic() - self._boot) * 1e3) & 0xFFFFFFFF

    def send_position_target(self, position_world: np.ndarray, yaw_world: float, velocity_world: np.ndarray | None = None, accel_world: np.ndarray | None = None) -> None:
        """(a) Position [m] (+ velocity [m/s], acceleration [m/s²] feed-forward) and yaw [rad], world ENU."""
        p = frames.world_to_ned(np.asarray(position_world) - self.origin_world)
        moving = velocity_world is not None or accel_world is not None
        v = frames.world_to_ned(velocity_world) if velocity_world is not None else np.zeros(3)
        a = frames.world_to_ned(accel_world) if accel_world is not None else np.zeros(3)
        mask = type_masks.POSITION_VELOCITY_ACCEL if moving else type_masks.POSITION_ONLY
        self._mav.set_position_target_local_ned_send(self._time_boot_ms(), self.target_system, 1, type_masks.POSITION_TARGET_FRAME, mask, *p, *v, *a, frames.yaw_to_ned(yaw_world), 0.0)

    def send_acceleration_target(self, accel_world: np.ndarray, yaw_world: float) -> None:
        """(a') Acceleration [m/s², world ENU, gravity excluded] and yaw [rad] only: ArduCopter's GUIDED
        acceleration control (:mod:`links.mavlink.ardupilot`).

        Raises:
            ValueError: an acceleration that is not 3 finite values of at most :data:`ACCELERATION_LIMIT`,
                or a yaw that is not finite (the autopilot does not check either).
        """
        a = np.asarray(accel_world, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) > ACCELERATION_LIMIT or not math.isfinite(yaw_world):
            raise ValueError(f"acceleration target must be 3 finite values within {ACCELERATION_LIMIT} m/s² and a finite yaw, got {a}, {yaw_world}")
        self._mav.set_position_target_local_ned_send(
            self._time_boot_ms(), self.target_system, 1, type_masks.POSITION_TARGET_FRAME, type_masks.ACCEL_ONLY, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *frames.world_to_ned(a), frames.yaw_to_ned(yaw_world), 0.0
        )

    def send_attitude_thrust(self, R_world_body: np.ndarray, thrust_body: np.ndarray) -> None:
        """(b) Attitude (ENU ← FLU) and body thrust (FLU), normalised to the vehicle's total thrust, −1..1."""
        q = frames.quaternion_wxyz(frames.rotation_to_ned_frd(R_world_body))
        self._mav.set_attitude_target_send(self._time_boot_ms(), self.target_system, 1, type_masks.ATTITUDE_THRUST_BODY, q, 0.0, 0.0, 0.0, 0.0, frames.body_to_frd(thrust_body))

    def send_body_wrench(self, wrench_body: np.ndarray) -> None:
        """(c) Body wrench (f, τ) about the body origin, body FLU [N, N·m]."""
        self._mav.body_wrench_setpoint_send(self._time_boot_ms(), self.target_system, 1, frames.body_to_frd(wrench_body[:3]), frames.body_to_frd(wrench_body[3:]))

    def send_rotor_controls(self, controls: np.ndarray) -> None:
        """(d) Rotor commands, each 0..1 of its maximum thrust (rotors 1–6, actuator group 0)."""
        values = np.zeros(8)
        values[: len(controls)] = controls
        self._mav.set_actuator_control_target_send(int(time.monotonic() * 1e6), 0, self.target_system, 1, values)

    def close(self) -> None:
        self.link.close()


class _LockedSender:
    """``client._mav.x_send(...)``: the dialect's sender ``x_send`` under the endpoint's send lock."""

    def __init__(self, link: MavlinkEndpoint) -> None:
        self._link = link

    def __getattr__(self, name: str):
        method = getattr(self._link.mav, name)

        def locked(*args, **kwargs):
            with self._link.locked():
                return method(*args, **kwargs)

        return locked


class SetpointStream:
    """Re-sends the latest setpoint at a fixed rate from a background thread, as offboard SDKs do
    (PX4 wants more than 2 Hz before and during OFFBOARD; MAVSDK streams at 20 Hz).

    ``stream.set(client.send_body_wrench, wrench)`` replaces what is streamed; ``None`` pauses.

    Args:
        rate: setpoints per second, 20–500 Hz.
    """

    def __init__(self, rate: float) -> None:
        if not 20.0 <= rate <= 500.0:
            raise ValueError(f"setpoint rate must be 20–500 Hz, got {rate}")
        self.period = 1.0 / rate
        self.sent = 0
        self._setpoint = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="setpoint-stream", daemon=True)

    def set(self, send: Callable | None, *args) -> None:
        with self._lock:
            self._setpoint = None if send is None else (send, args)

    def _run(self) -> None:
        next_send = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                setpoint = self._setpoint
            if setpoint is not None:
                send, args = setpoint
                send(*args)
                self.sent += 1
            next_send += self.period
            delay = next_send - time.monotonic()
            if delay < -self.period:  # fell behind (a busy machine): no burst to catch up
                next_send, delay = time.monotonic(), 0.0
            self._stop.wait(max(delay, 0.0))

    def __enter__(self) -> Self:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
