"""The MuJoCo hexarotor as a networked plant over Zenoh: ``interact hex-server``.

Served by :class:`~sims.servers.plant_server.PlantServer` (the real-time loop, watchdog, single
controller, status). The vehicle's part:

* state: pose, body twist and the probe's F/T reading (``BODY_STATE``), and the F/T alone. The
  reading is the sim's: ``interact hex-server`` serves the realistic probe sensor through the
  :mod:`interaction.ft` pipeline onboard (:func:`sims.rigs.probe_ft.probe_sim`; ``--ft-sensor
  ideal``: the ideal one);
* commands, both realised by the onboard allocation and rotor-lag compensation, as in-process:
  a body wrench (``BODY_WRENCH_COMMAND``, the interaction controller's level; deadline 20 ms), or a
  setpoint for the onboard flight controller (``SETPOINT_COMMAND``; deadline 100 ms);
* limits: a body wrench with a component beyond what the rotors can ever produce (the
  allocator's wrench envelope), and a setpoint outside the geofence (a radius about the start, a
  height above the ground) or faster or harder than :class:`HexLimits`, are refused (dropped,
  counted by reason in the status). An allocation the QP cannot solve holds the last feasible
  thrusts, flagged and counted (``allocation_failures``), and the tick goes on;
* hold (also before the first command): the onboard flight controller holds the pose the vehicle
  had when the watchdog tripped (at rest: the start pose), so a lost controller never drops it;
* ROS 2 mirror: the probe's wrench, pose and twist.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction.spatial import quaternion_wxyz, rotation_from_wxyz
from links.zenoh import wire
from links.zenoh.ros2 import Ros2Mirror, pose_stamped_cdr, twist_stamped_cdr, wrench_stamped_cdr
from links.zenoh.wire import BodyWrenchCommandMessage, PlantMode, SetpointCommandMessage
from platforms.hexarotor.flight_controller import FlightSetpoint
from sims.plants.hexarotor import HexSim
from sims.plants.scene_recording import SceneRecording
from sims.rigs.hexarotor import FlightLoop, log_vehicle_scene, vehicle
from sims.rigs.tunings import HEX_ACCEL_LIMIT, HEX_GEOFENCE_HEIGHT, HEX_GEOFENCE_RADIUS, HEX_SPEED_LIMIT


@dataclass(frozen=True)
class HexDeadlines:
    """No valid command for this long → hold [s]."""

    wrench: float = 0.020
    setpoint: float = 0.100


@dataclass(frozen=True)
class HexLimits:
    """What the hex-server accepts of a setpoint (world frame).

    Attributes:
        geofence_radius: horizontal distance from the start position [m].
        geofence_height: height above the ground (z = 0) [m]; below the ground is refused too.
        horizontal_speed, vertical_speed: |v_xy|, |v_z| [m/s] (the vertical: the ascent limit, both ways).
        accel: |a| of the feed-forward acceleration [m/s²] (the horizontal limit, on the whole vector).
    """

    geofence_radius: float = HEX_GEOFENCE_RADIUS
    geofence_height: float = HEX_GEOFENCE_HEIGHT
    horizontal_speed: float = HEX_SPEED_LIMIT[0]
    vertical_speed: float = HEX_SPEED_LIMIT[1]
    accel: float = HEX_ACCEL_LIMIT[0]


class HexPlant:
    """The hexarotor's part of a :class:`~sims.servers.plant_server.PlantServer` (see the module docstring)."""

    platform = "tilted-rotor hexarotor"
    command_kinds = frozenset((wire.Kind.BODY_WRENCH_COMMAND, wire.Kind.SETPOINT_COMMAND))
    joints = None
    mirror_topics = ("tool_wrench", "tool_pose", "tool_twist")

    def __init__(self, sim: HexSim, deadlines: HexDeadlines = HexDeadlines(), limits: HexLimits = HexLimits()) -> None:
        self.sim = sim
        self.deadlines = deadlines
        self.limits = limits
        self.loop = FlightLoop(sim)
        self._wrench_lower, self._wrench_upper = self.loop.allocator.wrench_envelope
        self._measured = sim.state()
        self._home_world = self._measured.T_world_body.translation.copy()
        self._hold = FlightSetpoint(self._measured.T_world_body.translation.copy(), self._measured.T_world_body.rotation.copy())

    @property
    def time(self) -> float:
        return self.sim.time

    def state_payloads(self, stream: int, seq: int, mode: PlantMode) -> tuple[bytes, bytes]:
        measured = self._measured = self.sim.state()
        T = measured.T_world_body
        state = wire.encode_body_state(stream, seq, self.sim.time, mode, T.translation, quaternion_wxyz(T.rotation), measured.twist_body, measured.wrench_ext_tool)
        return state, wire.encode_wrench(stream, seq, self.sim.time, measured.wrench_ext_tool)

    def mirror(self, mirror: Ros2Mirror) -> None:
        measured, t = self._measured, self.sim.time
        tool = vehicle().body.tool_state(measured.T_world_body, measured.twist_body, measured.wrench_ext_tool)
        mirror.publish("tool_wrench", wrench_stamped_cdr(t, "probe_tip", measured.wrench_ext_tool))
        mirror.publish("tool_pose", pose_stamped_cdr(t, "world", tool.T_world_tool))
        mirror.publish("tool_twist", twist_stamped_cdr(t, "probe_tip", tool.twist_tool))

    def deadline(self, command: wire.Message) -> float:
        return self.deadlines.wrench if isinstance(command, BodyWrenchCommandMessage) else self.deadlines.setpoint

    def refusal(self, command: wire.Message) -> str | None:
        """Why a command is refused (see the module docstring), or None."""
        limits = self.limits
        if isinstance(command, BodyWrenchCommandMessage):
            if np.any(command.wrench_body < self._wrench_lower) or np.any(command.wrench_body > self._wrench_upper):
                return "body wrench beyond what the rotors can produce"
            return None
        if isinstance(command, SetpointCommandMessage):
            position, velocity = command.position_world, command.velocity_world
            if np.hypot(*(position[:2] - self._home_world[:2])) > limits.geofence_radius or not 0.0 <= position[2] <= limits.geofence_height:
                return "setpoint outside the geofence"
            if np.hypot(*velocity[:2]) > limits.horizontal_speed or abs(velocity[2]) > limits.vertical_speed:
                return "setpoint velocity beyond the speed limit"
            if np.linalg.norm(command.accel_world) > limits.accel:
                return "setpoint acceleration beyond the limit"
        return None

    def apply(self, command: wire.Message, period: float, late_ticks: int) -> PlantMode:
        """Apply the wrench, or fly to the setpoint; a late one is re-applied as it is."""
        if isinstance(command, BodyWrenchCommandMessage):
            self.loop.apply_body_wrench(command.wrench_body)
            return PlantMode.WRENCH
        self.loop.fly(FlightSetpoint(command.position_world, rotation_from_wxyz(command.quaternion_wxyz), command.velocity_world, command.accel_world))
        return PlantMode.SETPOINT

    def trip(self, mode: PlantMode) -> None:
        T = self.sim.state().T_world_body
        self._hold = FlightSetpoint(T.translation.copy(), T.rotation.copy())

    def hold(self, period: float) -> None:
        self.loop.fly(self._hold)

    def status(self) -> dict:
        limits = self.limits
        return {
            "wrench_deadline": self.deadlines.wrench,
            "setpoint_deadline": self.deadlines.setpoint,
            "wrench_envelope": [self._wrench_lower.tolist(), self._wrench_upper.tolist()],
            "geofence_radius": limits.geofence_radius,
            "geofence_height": limits.geofence_height,
            "speed_limit": [limits.horizontal_speed, limits.vertical_speed],
            "accel_limit": limits.accel,
            "allocation_failures": self.loop.allocator.failures,
        }

    def log_scene(self, scene: SceneRecording) -> None:
        """The vehicle's bodies, rotor thrusts and contacts, the probe tip's frame and F/T reading, the commanded body wrench (:func:`~sims.rigs.hexarotor.log_vehicle_scene`)."""
        log_vehicle_scene(scene, self.sim, np.zeros(6) if self.loop.last is None else self.loop.last.wrench)

    def record(self, trace: dict[str, list]) -> None:
        T = self.sim.T_world_body
        trace.setdefault("body_position", []).append(T.translation.copy())
        trace.setdefault("body_rotation", []).append(T.rotation.copy())
        trace.setdefault("tool_force", []).append(self._measured.wrench_ext_tool[:3].copy())
