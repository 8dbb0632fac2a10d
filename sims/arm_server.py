"""The MuJoCo arm as a networked plant (a hardware stand-in): ``interact arm-server``.

Each period h (500–1000 Hz) the server publishes the joint state and the F/T reading (seq k), waits
for the command that answers seq k until the period ends, then applies one of:

* a fresh command (it answers k): torque → the motors (clipped to their ctrlrange as real motors
  clip), servo → the embedded joint servo (q_r, q̇_r, q̈_r);
* the newest earlier command, if it arrived within the deadline (counted ``late_commands``);
* otherwise **hold**: the deadline watchdog trips (no valid command for T: 20 ms for torque,
  100 ms for servo by default), the servo holds the joints where they were at the trip, and the
  status says ``hold`` until a valid command arrives again. Tripping from the torque interface,
  the servo keeps the last applied torque as feed-forward (τ = τ_trip − b_trip + servo terms), so
  the torque does not jump at the trip even when the arm is pushed or carries a load.

The plant obeys one controller: the first command stream it hears owns it, and commands from any
other stream are dropped and counted (``foreign``) until the owner has tripped the watchdog; then
whoever speaks next takes over (a restarted controller is a new stream).

It runs in real time (the physics of a period is computed as soon as the command is in, and the
next state leaves when the period is over), so a late or missing controller costs what it would
cost a real arm. Status (JSON) answers queries on ``<ns>/<robot>/status`` and is published there at
10 Hz; ``--ros2-domain`` mirrors joint states, the F/T wrench and the tool's pose and twist as
ROS 2 CDR for ROS tools (:mod:`links.zenoh.ros2`).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass

import numpy as np

from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint
from links.zenoh.ros2 import Ros2Mirror, joint_state_cdr, pose_stamped_cdr, twist_stamped_cdr, wrench_stamped_cdr
from links.zenoh.wire import PlantMode, ServoCommandMessage, TorqueCommandMessage
from sims.arm import ArmSim

JOINT_NAMES = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"]
_COMMAND_KINDS = frozenset((wire.Kind.TORQUE_COMMAND, wire.Kind.SERVO_COMMAND))


@dataclass(frozen=True)
class ServerSettings:
    """Rates and deadlines of the arm server."""

    rate_hz: float = 500.0
    torque_deadline: float = 0.020
    """T for the torque interface [s]: no valid command for this long → hold."""
    servo_deadline: float = 0.100
    """T for the servo interface [s]."""
    status_rate_hz: float = 10.0


class ArmServer:
    """The arm behind a :class:`~links.zenoh.endpoint.LinkEndpoint` (see the module docstring).

    Args:
        sim: the MuJoCo arm (any scene; its ``hand`` acts as in-process).
        endpoint: the plant's side of the link.
        settings: rate and deadlines.
        ros2_domain: mirror joint states, F/T wrench, tool pose and twist as ROS 2 CDR on this
            domain (None: off).
    """

    def __init__(self, sim: ArmSim, endpoint: LinkEndpoint, settings: ServerSettings = ServerSettings(), *, ros2_domain: int | None = None) -> None:
        self.sim = sim
        self.endpoint = endpoint
        self.settings = settings
        self.period = 1.0 / settings.rate_hz
        keys = endpoint.keys
        self._state_publisher = endpoint.publisher(keys.state)
        self._wrench_publisher = endpoint.publisher(keys.wrench)
        self._status_publisher = endpoint.session.declare_publisher(keys.status)
        self.commands = endpoint.inbox(keys.command, _COMMAND_KINDS, single_sender=True, joints=sim.nv_arm)
        self.controller = endpoint.presence(keys.alive_controller)
        self.mirror = None if ros2_domain is None else Ros2Mirror(endpoint.session, keys, domain=ros2_domain)
        self.mode = PlantMode.WAITING
        self.tick = 0
        self.hold_position = sim.data.qpos[: sim.nv_arm].copy()
        self.applied_torque = np.zeros(sim.nv_arm)
        self.fresh_commands = 0
        self.late_commands = 0
        self.held_ticks = 0
        self.watchdog_trips = 0
        self.overruns = 0
        self._consumed = 0  # command arrivals already looked at
        self._hold_feedforward: np.ndarray | None = None
        self.round_trips: list[float] = []
        """Seconds from a state leaving to its answer arriving, one per answered tick."""
        self.trace: dict[str, list] = {"time": [], "tool_position": [], "hand_force": [], "torque": [], "mode": [], "fresh": []}
        self._fresh = False
        endpoint.serve_json(keys.status, self.status)  # once status() has everything it reads
        endpoint.declare_presence(keys.alive_plant)  # last: whoever sees it can already query and hear us

    def status(self) -> dict:
        """The plant's status (also the queryable's JSON reply)."""
        round_trips = np.array(self.round_trips[-10000:]) * 1e3
        return {
            "platform": "ur5e-like arm",
            "mode": self.mode.name.lower(),
            "tick": self.tick,
            "time": self.sim.time,
            "period": self.period,
            "torque_deadline": self.settings.torque_deadline,
            "servo_deadline": self.settings.servo_deadline,
            "controller_present": self.controller.alive,
            "commands": self.commands.counts(),
            "fresh_commands": self.fresh_commands,
            "late_commands": self.late_commands,
            "held_ticks": self.held_ticks,
            "watchdog_trips": self.watchdog_trips,
            "overruns": self.overruns,
            "round_trip_ms_p50": float(np.median(round_trips)) if len(round_trips) else None,
            "round_trip_ms_p99": float(np.percentile(round_trips, 99)) if len(round_trips) else None,
        }

    def _publish_state(self) -> None:
        sim, stream, k = self.sim, self.endpoint.stream, self.tick
        measured = sim.state()
        self._state_publisher.put(wire.encode_joint_state(stream, k, sim.time, self.mode, measured.position, measured.velocity, self.applied_torque, measured.wrench_ext_tool))
        self._wrench_publisher.put(wire.encode_wrench(stream, k, sim.time, measured.wrench_ext_tool))
        if self.mirror is not None:
            self.mirror.publish("joint_states", joint_state_cdr(sim.time, JOINT_NAMES, measured.position, measured.velocity, self.applied_torque))
            self.mirror.publish("tool_wrench", wrench_stamped_cdr(sim.time, "tool_tip", measured.wrench_ext_tool))
            self.mirror.publish("tool_pose", pose_stamped_cdr(sim.time, "world", sim.tool_tip_pose()))
            self.mirror.publish("tool_twist", twist_stamped_cdr(sim.time, "tool_tip", sim.tool_tip_twist()))

    def _command_for_this_tick(self, published_at: float, deadline: float) -> wire.Message | None:
        """The command to apply over this period, or None for hold (see the module docstring)."""
        k = self.tick & 0xFFFFFFFF
        arrivals, command = self.commands.wait(self._consumed, deadline, lambda message: message.answers == k)
        fresh = command is not None and command.answers == k and arrivals > self._consumed
        self._consumed = arrivals
        self._fresh = fresh
        if fresh:
            self.fresh_commands += 1
            self.round_trips.append(self.commands.arrival_time - published_at)
            return command
        if command is None:
            return None
        limit = self.settings.torque_deadline if isinstance(command, TorqueCommandMessage) else self.settings.servo_deadline
        if time.perf_counter() - self.commands.arrival_time <= limit:
            self.late_commands += 1
            return command
        return None

    def _apply(self, command: wire.Message | None) -> None:
        sim, n = self.sim, self.sim.nv_arm
        if isinstance(command, TorqueCommandMessage):
            self.mode = PlantMode.TORQUE
            sim.step_torque(command.torque, self.period)
        elif isinstance(command, ServoCommandMessage):
            self.mode = PlantMode.SERVO
            sim.step_servo(command.position, command.velocity, self.period, command.accel)
        else:
            if self.mode in (PlantMode.TORQUE, PlantMode.SERVO):
                self.watchdog_trips += 1
                self.commands.release()  # the controller is gone: the next one to speak takes over
                self.hold_position = sim.data.qpos[:n].copy()
                torque_mode = self.mode is PlantMode.TORQUE
                self._hold_feedforward = self.applied_torque - sim.servo_bias_torque() if torque_mode else None
            if self.mode is not PlantMode.WAITING:
                self.mode = PlantMode.HOLD
            self.held_ticks += 1
            sim.step_servo(self.hold_position, np.zeros(n), self.period, feedforward=self._hold_feedforward)
        self.applied_torque = sim.data.ctrl[:n].copy()

    def run(self, *, duration: float = math.inf, max_wall_time: float = math.inf, wait_for_controller: float = 0.0) -> dict:
        """Serve until ``duration`` simulated seconds or ``max_wall_time`` wall seconds; the final status.

        With ``wait_for_controller`` > 0 the server first waits up to that long for the
        controller's liveliness token (declared after its subscriber, so it hears the first state),
        and the first tick waits as long for its answer: the clock starts with the controller, so a
        run is comparable with an in-process one. Every later tick gets one period.
        """
        if wait_for_controller > 0 and not self.controller.wait_alive(wait_for_controller):
            raise TimeoutError(f"no controller on {self.endpoint.keys.alive_controller} within {wait_for_controller} s")
        wall_start = time.perf_counter()
        origin = wall_start  # the schedule: tick k's state leaves at origin + k h
        next_status = wall_start
        while self.sim.time < duration - 1e-9 and time.perf_counter() - wall_start < max_wall_time:
            published_at = time.perf_counter()
            self._publish_state()
            first = self.tick == 0 and wait_for_controller > 0
            tick_end = origin + (self.tick + 1) * self.period
            self._apply(self._command_for_this_tick(published_at, published_at + wait_for_controller if first else tick_end))
            self._record()
            if first:
                origin = time.perf_counter() - self.period  # the clock starts now: tick 1 leaves at once
                tick_end = origin + self.period
            if published_at >= next_status:
                self._status_publisher.put(json.dumps(self.status()).encode())
                next_status = published_at + 1.0 / self.settings.status_rate_hz
            self.tick += 1
            remaining = tick_end - time.perf_counter()
            if remaining > 0:
                time.sleep(remaining)
            elif not first:
                self.overruns += 1
        self._publish_state()  # the final state, so a controller sees the end
        return self.status()

    def _record(self) -> None:
        sim = self.sim
        self.trace["time"].append(sim.time)
        self.trace["tool_position"].append(sim.tool_tip_pose().translation)
        self.trace["hand_force"].append(np.zeros(3) if sim.hand is None else np.asarray(sim.hand(sim.time - self.period), dtype=float))
        self.trace["torque"].append(self.applied_torque)
        self.trace["mode"].append(int(self.mode))
        self.trace["fresh"].append(self._fresh)

    def save_trace(self, path: str) -> None:
        """Write the run's trace as .npz: per tick the plant time at its end, tool tip position
        (world), hand force (world), applied torque, mode, and whether the command was fresh."""
        np.savez(path, **{name: np.array(values) for name, values in self.trace.items()})

    def close(self) -> None:
        if self.mirror is not None:
            self.mirror.close()
        self.endpoint.close()
