"""The MuJoCo arm as a networked plant (a hardware stand-in): ``interact arm-server``.

Served by :class:`~sims.servers.plant_server.PlantServer` (the real-time loop, watchdog, single
controller, status). The arm's part:

* state: joint state, applied torque and F/T reading (``JOINT_STATE``), and the F/T alone. The
  reading is the sim's: ``interact arm-server`` serves the realistic wrist sensor through the
  :mod:`interaction.ft` pipeline, as the sensor's driver beside a real arm would
  (:class:`sims.rigs.wrist_ft.RealisticWristSim`; ``--ft-sensor ideal``: the ideal one);
* commands: torque → the motors, deadline 20 ms; servo → the embedded joint servo (q_r, q̇_r, q̈_r),
  deadline 100 ms. A late command (the due one has not come: the server applies the newest earlier
  one) is a torque re-applied as it is, or a servo reference carried along its own velocity over
  the periods it is late (:meth:`ArmPlant.carried_servo_target`: first-order hold), so a stalled
  controller does not stop an arm the law was moving;
* limits, as a motor driver has them: a torque command is clamped to the motors' range (the MJCF's
  ctrlrange) and then to the rate limit from the torque applied last; that value, and only that,
  is applied, published as applied and held. A servo reference outside the joint range, or faster
  or harder than :class:`ArmLimits`, is refused (dropped, counted by reason in the status);
* hold: the servo keeps the joints where they were at the trip. Tripping from the torque
  interface, the servo keeps as feed-forward the part of the last applied torque that balanced
  loads outside the arm's dynamics (τ − M q̈ − b − D q̇: a hand's push, a payload), so the torque
  does not jump at the trip when the arm is pushed, while whatever accelerated the arm is dropped:
  the hold then moves a joint no further than its 25 Hz critically damped servo takes to stop the
  motion at the trip, |q̇₀| / (ω e) with ω = 2π·25 rad/s, as long as the motors do not saturate;
* ROS 2 mirror: joint states, the F/T wrench and the tool's pose and twist;
* optionally the channel's passivity controller (:class:`~interaction.passivity.ChannelPassivityController`)
  on torque commands, before the drivers' limits: it observes the energy the delayed loop generates,
  f·(q̇_used − q̇), with q̇_used the velocity of the state the command answers (kept here as it was
  sent), and damps the joints with −α M(q) q̇ while it is negative; it is then told what the drivers
  applied, so its books hold the torque the arm received, not the one it asked for. The trace holds
  the channel's books kept here beside it, ΔT Σ (τ_law·q̇_used − τ_applied·q̇), and its damping α [1/s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction.passivity import ChannelPassivityController
from links.zenoh import wire
from links.zenoh.ros2 import Ros2Mirror, joint_state_cdr, pose_stamped_cdr, twist_stamped_cdr, wrench_stamped_cdr
from links.zenoh.wire import PlantMode, ServoCommandMessage, TorqueCommandMessage
from platforms.arm.actuation import TORQUE_RATE_LIMIT
from platforms.arm.model import JOINT_ACCEL_LIMIT, JOINT_SPEED_LIMIT, ArmState
from sims.plants.arm import ArmSim
from sims.plants.scene_recording import SceneRecording
from sims.rigs.arm import log_arm_scene
from sims.rigs.stiff_press import joint_inertia

JOINT_NAMES = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"]


@dataclass(frozen=True)
class ArmDeadlines:
    """No valid command for this long → hold [s]."""

    torque: float = 0.020
    servo: float = 0.100


@dataclass(frozen=True)
class ArmLimits:
    """What the arm-server's drivers accept (the torque range and the joint range come from the MJCF).

    Attributes:
        torque_rate: ṫ_max on commanded torques [N·m/s].
        servo_speed: |q̇_r| per joint [rad/s]; faster servo references are refused.
        servo_accel: |q̈_r| per joint [rad/s²]; larger ones are refused.
    """

    torque_rate: float = TORQUE_RATE_LIMIT
    servo_speed: float = JOINT_SPEED_LIMIT  # the limits the admittance's inner loop keeps within
    servo_accel: float = JOINT_ACCEL_LIMIT


class ArmPlant:
    """The arm's part of a :class:`~sims.servers.plant_server.PlantServer` (see the module docstring)."""

    platform = "ur5e-like arm"
    command_kinds = frozenset((wire.Kind.TORQUE_COMMAND, wire.Kind.SERVO_COMMAND))
    mirror_topics = ("joint_states", "tool_wrench", "tool_pose", "tool_twist")

    VELOCITY_RING = 2048
    """How many published states' velocities are kept for the passivity controller (beyond any delay a server takes)."""

    def __init__(
        self, sim: ArmSim, deadlines: ArmDeadlines = ArmDeadlines(), limits: ArmLimits = ArmLimits(), *, channel: ChannelPassivityController | None = None
    ) -> None:
        self.sim = sim
        self.channel = channel
        self._sent_velocity = np.zeros((self.VELOCITY_RING, sim.nv_arm))
        self.channel_energy = 0.0
        """ΔT Σ (τ_law·q̇_used − τ_applied·q̇) over the torque commands [J] (with a channel controller)."""
        self._damping = 0.0
        self._mass = np.zeros((sim.model.nv, sim.model.nv))  # M(q), the channel damper's metric
        self.deadlines = deadlines
        self.limits = limits
        self.joints = sim.nv_arm
        self._joint_lower, self._joint_upper = sim.model.jnt_range[: sim.nv_arm].T.copy()
        self.applied_torque = sim.servo_bias_torque()  # what the servo applies at rest: a first torque command ramps from here
        self.clamped_commands = 0
        """Torque commands the range or the rate limit changed."""
        self.hold_position = sim.data.qpos[: sim.nv_arm].copy()
        self._hold_feedforward: np.ndarray | None = None
        self._measured: ArmState | None = None  # the state last published; sampling the sensor here would shift its noise against an in-process run
        self._hand_at_start = np.zeros(3)

    @property
    def time(self) -> float:
        return self.sim.time

    def state_payloads(self, stream: int, seq: int, mode: PlantMode) -> tuple[bytes, bytes]:
        sim, measured = self.sim, self.sim.state()
        self._measured = measured
        self._sent_velocity[seq % self.VELOCITY_RING] = measured.velocity
        self._hand_at_start = np.zeros(3) if sim.hand is None else np.asarray(sim.hand(sim.time), dtype=float)  # the hand over the coming period starts here
        state = wire.encode_joint_state(stream, seq, sim.time, mode, measured.position, measured.velocity, self.applied_torque, measured.wrench_ext_tool)
        return state, wire.encode_wrench(stream, seq, sim.time, measured.wrench_ext_tool)

    def mirror(self, mirror: Ros2Mirror) -> None:
        sim, measured = self.sim, self._measured
        mirror.publish("joint_states", joint_state_cdr(sim.time, JOINT_NAMES, measured.position, measured.velocity, self.applied_torque))
        mirror.publish("tool_wrench", wrench_stamped_cdr(sim.time, "tool_tip", measured.wrench_ext_tool))
        mirror.publish("tool_pose", pose_stamped_cdr(sim.time, "world", sim.tool_tip_pose()))
        mirror.publish("tool_twist", twist_stamped_cdr(sim.time, "tool_tip", sim.tool_tip_twist()))

    def deadline(self, command: wire.Message) -> float:
        return self.deadlines.torque if isinstance(command, TorqueCommandMessage) else self.deadlines.servo

    def refusal(self, command: wire.Message) -> str | None:
        """Why a servo reference is refused (None: accepted; torques are clamped, never refused)."""
        if not isinstance(command, ServoCommandMessage):
            return None
        if np.any(command.position < self._joint_lower) or np.any(command.position > self._joint_upper):
            return "servo position outside the joint range"
        if np.max(np.abs(command.velocity)) > self.limits.servo_speed:
            return "servo velocity beyond the speed limit"
        if np.max(np.abs(command.accel)) > self.limits.servo_accel:
            return "servo acceleration beyond the limit"
        return None

    def _limited(self, torque: np.ndarray, period: float) -> np.ndarray:
        """The torque the drivers apply for a commanded one: the motors' range, then the rate limit."""
        sim, step = self.sim, self.limits.torque_rate * period
        limited = np.clip(np.clip(torque, sim.torque_lower, sim.torque_upper), self.applied_torque - step, self.applied_torque + step)
        self.clamped_commands += not np.array_equal(limited, torque)
        return limited

    def carried_servo_target(self, command: ServoCommandMessage, ahead: float) -> tuple[np.ndarray, np.ndarray]:
        """A late servo reference carried ``ahead`` seconds past its own instant at its velocity (q_e + q̇_e·ahead,
        q̇_e; q̈ = 0: within the speed limit it was checked against), stopped at the joint range."""
        carried = command.position + ahead * command.velocity
        position = np.clip(carried, self._joint_lower, self._joint_upper)
        return position, np.where(position == carried, command.velocity, 0.0)

    def apply(self, command: wire.Message, period: float, late_ticks: int) -> PlantMode:
        if isinstance(command, TorqueCommandMessage):
            torque = command.torque
            if self.channel is not None:
                used, now = self._sent_velocity[command.answers % self.VELOCITY_RING], self._measured.velocity
                step = self.channel.step(torque, used, now, joint_inertia(self.sim, self._mass))
                applied = self._limited(step.force, period)
                self.channel.applied(applied)
                self.channel_energy += period * float(torque @ used - applied @ now)
                self._damping = step.damping
            else:
                applied = self._limited(torque, period)
            self.sim.step_torque(applied, period)
            mode = PlantMode.TORQUE
        elif late_ticks == 0:
            self.sim.step_servo(command.position, command.velocity, period, command.accel)
            mode = PlantMode.SERVO
        else:
            self.sim.step_servo(*self.carried_servo_target(command, late_ticks * period), period)
            mode = PlantMode.SERVO
        self.applied_torque = self.sim.data.ctrl[: self.joints].copy()
        return mode

    def trip(self, mode: PlantMode) -> None:
        self.hold_position = self.sim.data.qpos[: self.joints].copy()
        self._hold_feedforward = self.sim.load_torque() if mode is PlantMode.TORQUE else None

    def hold(self, period: float) -> None:
        self.sim.step_servo(self.hold_position, np.zeros(self.joints), period, feedforward=self._hold_feedforward)
        self.applied_torque = self.sim.data.ctrl[: self.joints].copy()

    def status(self) -> dict:
        sim, limits = self.sim, self.limits
        return {
            "torque_deadline": self.deadlines.torque,
            "servo_deadline": self.deadlines.servo,
            "torque_range": [sim.torque_lower.tolist(), sim.torque_upper.tolist()],
            "torque_rate_limit": limits.torque_rate,
            "joint_range": [self._joint_lower.tolist(), self._joint_upper.tolist()],
            "servo_speed_limit": limits.servo_speed,
            "servo_accel_limit": limits.servo_accel,
            "clamped_torque_commands": self.clamped_commands,
        }

    def log_scene(self, scene: SceneRecording) -> None:
        """The arm's links, joint torques and contacts, the tool tip's frame, the F/T reading and the hand's push (:func:`~sims.rigs.arm.log_arm_scene`)."""
        sim = self.sim
        log_arm_scene(scene, sim, None, hand_force_world=None if sim.hand is None else sim.hand(sim.time))

    def record(self, trace: dict[str, list]) -> None:
        sim = self.sim
        trace.setdefault("tool_position", []).append(sim.tool_tip_pose().translation)
        trace.setdefault("joint_position", []).append(sim.data.qpos[: sim.nv_arm].copy())
        trace.setdefault("hand_force", []).append(self._hand_at_start)
        trace.setdefault("torque", []).append(self.applied_torque)
        trace.setdefault("environment_force", []).append(sim.environment_force)
        if self.channel is not None:
            trace.setdefault("channel_energy", []).append(self.channel_energy)
            trace.setdefault("channel_controller_energy", []).append(self.channel.observed_energy)
            trace.setdefault("channel_damping", []).append(self._damping)
