"""The wall task on real PX4 SITL (issue 15, ``interact sitl-flight px4 --scene wall``).

The offboard controller runs :func:`~sims.rigs.wall_mission.wall_mission` against real PX4 v1.16 on the
physics bridge's wall scene, at :data:`PX4_WALL_PERIOD`:

* free flight (take-off, approach, retreat): position/velocity/acceleration + yaw setpoints
  (SET_POSITION_TARGET_LOCAL_NED), flown by PX4's own position and attitude loops;
* contact: seed 002's hybrid motion/force law at the probe tip (force along the probe, motion in the
  other directions). PX4 has no body-wrench input, so the law's wrench is realised as
  SET_ATTITUDE_TARGET: the attitude held constant (the one at the start of the contact phase: PX4's
  attitude loop does the rotational part) and the law's body force as ``thrust_body``, normalised as
  PX4's allocator normalises it (:func:`links.mavlink.px4.thrust_body_scale`); the law's torque is
  left to PX4's attitude loop;
* the state: pose and twist from PX4's own estimate (ODOMETRY), the probe's F/T from the bridge's second
  link (TOOL_WRENCH of the realistic sensor, component :data:`~sims.rigs.ft_link.FT_MEASURED`); its clock
  (the bridge's sim time, PX4's lockstep clock) is the task's.

The figures come from what the controller measures (the realistic F/T reading); the bridge's ground
truth (ideal wrench, true pose, component :data:`~sims.rigs.ft_link.FT_TRUTH`) gives the local origin and
the sensor chain's error, reported beside them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from interaction.trajectory import min_jerk
from interaction.types import LawStep
from platforms.hexarotor.flight_controller import FlightSetpoint
from sims.rigs.ft_link import FT_MEASURED, FT_TRUTH
from sims.rigs.hexarotor import HOVER
from sims.rigs.offboard import MavlinkWallVehicle
from sims.rigs.sitl_flight import (
    PX4_OUTPUT_RANGE,
    SETPOINT_RATE,
    WARNING,
    FlightLog,
    arm_until_accepted,
    hold_for,
    pre_arm_ok,
    px4_sitl,
    recording_client,
    request_streams,
    wait_for,
)
from sims.rigs.tunings import PX4_WALL_FORCE_GAINS, PX4_WALL_SEARCH_FORCE
from sims.rigs.wall_mission import WALL_FORCE, WALL_START_BODY, WallFigures, wall_mission
from sims.tooling.ports import free_port
from sims.tooling.report import ScenarioReport, at_most, equal, reported

if TYPE_CHECKING:
    from links.mavlink.endpoint import MavlinkEndpoint
    from links.mavlink.offboard import OffboardClient

PX4_WALL_PERIOD = 0.01  # [s] the offboard controller's period: one setpoint and one state per 10 ms
PX4_APPROACH_GAP = 0.10  # [m] the approach aims this short of the wall: PX4 overshoots a moving position setpoint by a few cm, its estimate is off by ~1 cm
TRANSIT = 4.0  # [s] from the take-off point to the task's start pose (min-jerk)
SETTLE = 2.0  # [s] at the start pose before the task
FT_WAIT = 10.0  # [s] of wall time without an F/T message: the bridge is gone (a loaded machine stalls the lockstep for seconds)


@dataclass(frozen=True)
class Px4WallFlight:
    """The wall mission on real PX4, as the offboard controller measured it, and the ground truth beside it."""

    wall: WallFigures
    """From the realistic F/T reading."""
    truth_force_peak_N: float
    """Largest normal force of the ideal (ground-truth) probe wrench over the whole task."""
    sensor_chain_rms_error_N: float
    """rms of the measured normal force − the ideal one while touching (> 0.5 N)."""
    thrust_scale_ratio: float
    """Median, over the contact ticks within 0.5 N of the set force, of the normal force commanded through ``thrust_body`` / the measured one:
    1 when PX4 makes of ``thrust_body`` the force :func:`~links.mavlink.px4.thrust_body_scale` says."""
    saturated_outputs: int
    """SERVO_OUTPUT_RAW samples during the task with a rotor at 0 or 1."""
    refused_commands: int
    """Contact ticks whose force was not finite (held on a position setpoint instead)."""
    autopilot_warnings: int
    controller_period_p95_ms: float
    """95th percentile of the controller's period in vehicle time [ms] (nominal 10 ms: it lags when above)."""
    flight_wall_time_s: float


PX4_WALL_TARGETS = (
    at_most("force_steady_error_N", 0.5, "N", field="wall.force_steady_error_N"),
    at_most("force_rms_error_N", 0.8, "N", field="wall.force_rms_error_N"),
    equal("contact_losses", 0.0, field="wall.contact_losses"),
    at_most("impact_peak_ratio", 2.0, "1", field="wall.impact_peak_ratio"),
    reported("slide_distance_m", "m", field="wall.slide_distance_m"),
    reported("force_tracking_rms_from_contact_N", "N", field="wall.force_tracking_rms_from_contact_N"),
    reported("force_off_normal_deg", "deg", field="wall.force_off_normal_deg"),
    reported("truth_force_peak_N", "N"),
    reported("sensor_chain_rms_error_N", "N"),
    reported("thrust_scale_ratio", "1"),
    reported("saturated_outputs", ""),
    equal("refused_commands", 0.0),
    reported("autopilot_warnings", ""),
    reported("controller_period_p95_ms", "ms"),
    reported("flight_wall_time_s", "s"),
)


class Px4WallVehicle(MavlinkWallVehicle):
    """The wall task's vehicle (:class:`~sims.rigs.wall_mission.WallVehicle`) on real PX4 and the bridge's F/T link.

    Each ``fly``/``interact``/``hold`` sends one setpoint and waits until the F/T clock has advanced by
    ``period`` (or more, when this process lags: then the latest state is taken).

    Args:
        client: the offboard link to PX4 (its ``origin_world`` set).
        ft_link: the bridge's F/T link (udpin, loopback).
        period: the controller's period [s].
        thrust_scale: force per unit of ``thrust_body`` per body axis [N].
    """

    def __init__(self, client: OffboardClient, ft_link: MavlinkEndpoint, *, period: float, thrust_scale: np.ndarray) -> None:
        super().__init__(client)
        self.ft_link, self.period, self.thrust_scale = ft_link, period, np.asarray(thrust_scale, dtype=float)
        self.ft_time = -math.inf
        self.truth_T_world_body: pin.SE3 | None = None
        self.truth_wrench_tip = np.zeros(6)
        """The ideal probe wrench about the tip, body FLU axes."""
        self._attitude: np.ndarray | None = None
        self._commanded_normal = math.nan
        self.invalid_truth_messages = 0
        """Ground-truth messages dropped for a value that is not finite (the measured ones: ``client.invalid_messages``)."""
        self.refused_commands = 0
        """Contact ticks whose force could not be sent (not finite): a hold setpoint went instead."""
        self.log_times: list[float] = []
        self.log_measured_normal: list[float] = []
        self.log_truth_normal: list[float] = []
        self.log_commanded_normal: list[float] = []
        """The normal (world −x) force asked for through ``thrust_body`` [N], NaN in free flight."""

    @property
    def time(self) -> float:
        return self.ft_time

    def read_ft(self, timeout: float) -> None:
        """Take what the F/T link has (waiting up to ``timeout`` for the first message)."""
        from links.mavlink import frames

        m = self.ft_link.receive(timeout)
        while m is not None:
            kind, component = m.get_type(), m.get_srcComponent()
            if kind == "TOOL_WRENCH" and component == FT_MEASURED:
                self.client.absorb(m)
                self.ft_time = max(self.ft_time, m.time_usec * 1e-6)
            elif kind == "TOOL_WRENCH" and component == FT_TRUTH:
                wrench = np.concatenate((frames.frd_to_body(np.asarray(m.force)), frames.frd_to_body(np.asarray(m.torque))))
                if np.all(np.isfinite(wrench)):
                    self.truth_wrench_tip = wrench
                else:
                    self.invalid_truth_messages += 1
            elif kind == "ODOMETRY" and component == FT_TRUTH:
                position = np.array((m.x, m.y, m.z))
                try:
                    R = frames.rotation_from_ned_frd(frames.rotation_from_wxyz(np.asarray(m.q)))
                except ValueError:
                    R = None
                if R is not None and np.all(np.isfinite(position)):
                    self.truth_T_world_body = pin.SE3(R, frames.ned_to_world(position))
                else:
                    self.invalid_truth_messages += 1
            m = self.ft_link.receive(0.0)

    def advance(self) -> None:
        """Read both links until the F/T clock is ``period`` past the last state.

        Raises:
            VehicleTimeout: no F/T message for :data:`FT_WAIT` s of wall time.
        """
        from links.mavlink.offboard import VehicleTimeout

        target = self.ft_time + self.period - 1e-6
        deadline = time.monotonic() + FT_WAIT
        while True:
            self.client.poll(0.0)
            self.read_ft(0.002)
            if self.ft_time >= target:
                break
            if time.monotonic() > deadline:
                raise VehicleTimeout("TOOL_WRENCH from the bridge", FT_WAIT, f"F/T clock at {self.ft_time:.3f} s")
        self.state = self.client.telemetry
        self._log()

    def _log(self) -> None:
        R = self.state.T_world_body.rotation
        self.log_times.append(self.ft_time)
        self.log_commanded_normal.append(self._commanded_normal)
        self._commanded_normal = math.nan
        self.log_measured_normal.append(-float(R.dot(self.state.wrench_tool[:3])[0]))
        R_true = self.truth_T_world_body.rotation if self.truth_T_world_body is not None else R
        self.log_truth_normal.append(-float(R_true.dot(self.truth_wrench_tip[:3])[0]))


    def fly(self, setpoint: FlightSetpoint) -> None:
        self._attitude = None
        super().fly(setpoint)

    def interact(self, law_step: LawStep) -> None:
        """The law's wrench as PX4 takes it: the attitude held since contact began, the body force as ``thrust_body``."""
        from links.mavlink import px4

        tool = self.tool_state()
        command = law_step(tool, self.body.task_dynamics(tool.T_world_tool, tool.twist_tool))
        force_body = self.body.wrench_at_body(command.wrench)[:3]
        if self._attitude is None:
            self._attitude = self.state.T_world_body.rotation.copy()
        try:
            thrust = px4.thrust_body_for_force(force_body, self.thrust_scale)
        except ValueError:  # the safe action: hold where it is on PX4's position loop
            self.refused_commands += 1
            self.hold()
            return
        self.client.send_attitude_thrust(self._attitude, thrust)
        self._commanded_normal = float(self._attitude.dot(thrust * self.thrust_scale)[0])  # the push toward the wall (world +x)
        self.advance()


def local_origin(craft: Px4WallVehicle, seconds: float = 1.0) -> np.ndarray:
    """Where PX4's local origin lies in the world [m]: the true body position − PX4's estimate, averaged over ``seconds`` at rest."""
    offsets = []
    end = time.monotonic() + seconds
    while time.monotonic() < end or not offsets:
        craft.client.poll(0.0)
        craft.read_ft(0.01)
        if craft.truth_T_world_body is not None and "ODOMETRY" in craft.client.latest:
            offsets.append(craft.truth_T_world_body.translation - (craft.client.telemetry.T_world_body.translation - craft.client.origin_world))
    return np.mean(offsets, axis=0)


def take_off_to_start(client: OffboardClient, craft: Px4WallVehicle, log: FlightLog) -> None:
    """Stream a hover setpoint above the start, switch to OFFBOARD, arm (PX4 takes off on the setpoint), then fly to the task's start pose."""
    from links.mavlink import px4
    from links.mavlink.offboard import SetpointStream

    ground = craft.state.T_world_body.translation.copy()
    above = np.array((ground[0], ground[1], HOVER[2]))
    with SetpointStream(SETPOINT_RATE) as stream:
        stream.set(client.send_position_target, above, 0.0)
        hold_for(client, 1.0)
        client.set_mode(px4.MainMode.OFFBOARD)
        arm_until_accepted(client, log, 30.0)
        wait_for(client, lambda: abs(client.telemetry.T_world_body.translation[2] - HOVER[2]) < 0.05, 30.0, "the hover altitude")
        stream.set(None)
        craft.advance()
        first = craft.state.T_world_body.translation.copy()
        for k in range(round((TRANSIT + SETTLE) / PX4_WALL_PERIOD)):
            blend, _, _ = min_jerk(min(k * PX4_WALL_PERIOD / TRANSIT, 1.0))
            craft.fly(FlightSetpoint(first + blend * (WALL_START_BODY.translation - first), WALL_START_BODY.rotation))


def fly_px4_wall(report: ScenarioReport, *, hold: float = 10.0, trace: Path | None = None) -> None:
    """Real PX4 on the bridge's wall scene: take off, touch the wall with 5 N, hold ``hold`` s, slide 0.3 m, retreat, land, disarm.

    With a ``trace`` path, the controller's record from the task's start goes there (``numpy.savez``: vehicle time
    [s], the measured and the true normal force [N], the normal force asked through ``thrust_body`` [N], NaN in free flight).
    """
    from links.mavlink import px4
    from links.mavlink.endpoint import MavlinkEndpoint, mavlink
    from links.mavlink.offboard import CommandError
    from platforms.hexarotor import HexarotorModel

    model = HexarotorModel.load()
    com = model.body.com_body
    allocation_com = model.allocation - np.vstack((np.zeros((3, model.rotor_count)), np.cross(com, model.allocation[:3].T).T))  # τ about the CoM = τ_origin − c × f
    thrust_scale = px4.thrust_body_scale(allocation_com, model.thrust_max)
    started = time.monotonic()
    ft_port = free_port()
    ft_link = MavlinkEndpoint(f"udpin:127.0.0.1:{ft_port}", system_id=254, component_id=mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
    try:
        with px4_sitl("wall", ft_port) as address:
            client, log = recording_client(address)
            try:
                client.connect(timeout=60.0)
                request_streams(client)
                for _ in range(3):
                    try:
                        client.set_message_interval(mavlink.MAVLINK_MSG_ID_ODOMETRY, PX4_WALL_PERIOD / 2, retries=5)
                        break
                    except CommandError:
                        hold_for(client, 1.0)
                craft = Px4WallVehicle(client, ft_link, period=PX4_WALL_PERIOD, thrust_scale=thrust_scale)
                wait_for(client, lambda: pre_arm_ok(client) and "ODOMETRY" in client.latest and "LOCAL_POSITION_NED" in client.latest, 120.0, "pre-arm checks and a position estimate")
                client.origin_world = local_origin(craft)
                craft.advance()
                take_off_to_start(client, craft, log)
                task_start, task_wall = len(craft.log_times), (time.monotonic(), math.nan)
                figures = wall_mission(craft, hold=hold, start_body=WALL_START_BODY, period=PX4_WALL_PERIOD, approach_gap=PX4_APPROACH_GAP, force_gains=PX4_WALL_FORCE_GAINS, search_force=PX4_WALL_SEARCH_FORCE)
                task_wall = (task_wall[0], time.monotonic())
                client.land()
                wait_for(client, lambda: not client.telemetry.armed, 60.0, "landing and disarm")
            finally:
                client.close()
    finally:
        ft_link.close()
    report.judge(_flight_figures(craft, log, figures, task_start, task_wall, started), PX4_WALL_TARGETS)
    report.notes += [f"STATUSTEXT {severity}: {text}" for severity, text in log.texts if severity <= WARNING]
    if trace is not None:
        np.savez(trace, time=craft.log_times[task_start:], measured_normal=craft.log_measured_normal[task_start:], true_normal=craft.log_truth_normal[task_start:], commanded_normal=craft.log_commanded_normal[task_start:])


def _flight_figures(craft: Px4WallVehicle, log: FlightLog, figures: WallFigures, first: int, task_wall: tuple[float, float], started: float) -> Px4WallFlight:
    """The task's figures and, from the log's samples since index ``first``, the ground truth's (``task_wall``: the task's wall-clock span)."""
    times = np.array(craft.log_times[first:])
    measured, truth = np.array(craft.log_measured_normal[first:]), np.array(craft.log_truth_normal[first:])
    commanded = np.array(craft.log_commanded_normal[first:])
    touching = truth > 0.5
    steady = touching & np.isfinite(commanded) & (np.abs(measured - WALL_FORCE) < 0.5)
    pwm = log.window(log.servo_times, log.servo_pwm, *task_wall)
    low, high = PX4_OUTPUT_RANGE
    return Px4WallFlight(
        wall=figures,
        truth_force_peak_N=float(np.max(truth)) if len(truth) else math.nan,
        sensor_chain_rms_error_N=float(np.sqrt(np.mean((measured[touching] - truth[touching]) ** 2))) if np.any(touching) else math.nan,
        thrust_scale_ratio=float(np.median(commanded[steady] / measured[steady])) if np.any(steady) else math.nan,
        saturated_outputs=int(np.sum(np.any((pwm <= low + 0.5) | (pwm >= high - 0.5), axis=1))) if len(pwm) else 0,
        refused_commands=craft.refused_commands,
        autopilot_warnings=sum(severity <= WARNING for severity, _ in log.texts[log.texts_before_arm :]),
        controller_period_p95_ms=float(np.percentile(np.diff(times), 95) * 1e3) if len(times) > 1 else math.nan,
        flight_wall_time_s=time.monotonic() - started,
    )
