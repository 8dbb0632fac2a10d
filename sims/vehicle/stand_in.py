"""The stand-in vehicle: the MuJoCo hexarotor and its onboard flight controller behind a MAVLink
endpoint, behaving towards ground stations and offboard controllers as a PX4 vehicle does.

``interact vehicle --mavlink udpin:127.0.0.1:14540 [--lockstep] [--scene wall]``

What it implements (PX4 behaviour where PX4 has one):

* HEARTBEAT at 1 Hz: MAV_TYPE_HEXAROTOR, MAV_AUTOPILOT_PX4, base_mode (armed, custom mode
  enabled), PX4 custom_mode (:mod:`links.mavlink.px4`).
* COMMAND_LONG and COMMAND_INT, each answered by COMMAND_ACK: arm/disarm (400; force = 21196),
  DO_SET_MODE (176), NAV_TAKEOFF (22), NAV_LAND (21), SET_MESSAGE_INTERVAL (511), REQUEST_MESSAGE
  (512), GET_HOME_POSITION (410). NaN in a parameter a command can do without is its default.
* STATUSTEXT only while a MAV_TYPE_GCS heartbeat is fresh on the link, as PX4 does.
* Offboard: OFFBOARD is refused unless setpoints arrived faster than 2 Hz for at least 1 s; when
  they stop for COM_OF_LOSS_T (1 s) in OFFBOARD, the failsafe acts: back off 0.3 m against the
  measured contact force if the tool touches something, hold for IC_FS_HOLD_T, then land.
  Setpoints: SET_POSITION_TARGET_LOCAL_NED (position/velocity/acceleration + yaw),
  SET_ATTITUDE_TARGET with ``thrust_body`` (bit 32) or collective ``thrust``, normalised as PX4's
  allocation normalises them (:func:`links.mavlink.px4.thrust_body_scale`, as PX4's allocator: each thrust column of its mix over the mean of its non-zero entries),
  BODY_WRENCH_SETPOINT (the project dialect; allocated onboard), SET_ACTUATOR_CONTROL_TARGET
  (group 0, rotors 1–6 as 0..1 of their maximum thrust). A setpoint with a NaN or out-of-range
  value in a field it uses, or beyond the limits a user sets by PARAM_SET (geofence, speeds,
  accelerations, tilt, rates, wrench: :mod:`sims.vehicle.limits`), is refused, counted and
  reported by STATUSTEXT; the vehicle flies on with the last accepted one.
* One owner: the source (UDP address and MAVLink ids) that entered OFFBOARD; others' setpoints,
  mode changes, arming and PARAM_SET are refused (DENIED, STATUSTEXT) until it is lost
  (:mod:`sims.vehicle.rules`).
* An allocation that fails is a fault, not an exception: the rotors hold the last feasible
  thrusts, the fault is counted (:attr:`StandInVehicle.allocation_faults`) and reported.
* Telemetry at PX4-like rates (sim time), changeable with SET_MESSAGE_INTERVAL: ATTITUDE,
  ATTITUDE_QUATERNION, LOCAL_POSITION_NED, ODOMETRY, HOME_POSITION, HIGHRES_IMU, SYS_STATUS (pre-arm-check bit
  0x10000000 when armable), EXTENDED_SYS_STATE, GLOBAL_POSITION_INT and GPS_RAW_INT around the
  home position, ACTUATOR_OUTPUT_STATUS, TOOL_WRENCH. TOOL_WRENCH is what a real probe sensor and
  its onboard driver give (``ft_sensor="realistic"``, the default: the Mini45-like sensor with the
  rotors' vibration through the :mod:`interaction.ft` pipeline, tared on the ground before
  take-off; :func:`sims.rigs.probe_ft.probe_sim_on_ground`), or the ideal one (``"ideal"``).
* The PARAM protocol over the flight and interaction parameters (:mod:`sims.vehicle.params`).
* MAVLink 2 signing with ``--signing-key``: unsigned messages other than HEARTBEAT are refused
  (PARAM_SET and mode changes among them); timestamps as the MAVLink 2 spec has them
  (:mod:`links.mavlink.endpoint`).
* ``udpin``: a bounded set of peers, each forgotten after a silence; datagrams from others are
  dropped and counted, so a flood of source ports cannot slow the vehicle.
* Real time (paced by the wall clock) or lockstep: physics waits at t = 0 (telemetry flowing) for
  the first setpoint; then each received setpoint advances the simulation by one control period
  and the per-tick telemetry follows at once, so a controller runs deterministically (the same
  setpoints give the same states, bit for bit) and faster than real time; when no setpoint
  arrives for 0.5 s of wall time the vehicle runs on in real time, so timeouts and failsafes still
  act if the controller dies.

A lost ground station changes nothing: the vehicle keeps its mode (the offboard controller's
setpoints, not GCS heartbeats, decide the offboard failsafe).

This module binds the parts (see :mod:`sims.vehicle`) to the endpoint and the MuJoCo physics.
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass

import numpy as np

from interaction.errors import ConfigurationError
from interaction.spatial import cross3, yaw_of
from links.mavlink import px4
from links.mavlink.endpoint import DEFAULT_PEERS, MavlinkEndpoint, PeerPolicy, mavlink, peer_of
from links.mavlink.param_encoding import value_to_wire, wire_to_value
from platforms.hexarotor import Allocator, HexarotorModel
from platforms.hexarotor.flight_controller import FlightController, FlightSetpoint
from platforms.hexarotor.rotor_dynamics import RotorLagCompensation
from sims.plants.hexarotor import VehicleState, vehicle_on_ground
from sims.plants.hexarotor_sensors import HOME, HexSensors
from sims.plants.scene_recording import SceneRecording, decimation
from sims.rigs.hexarotor import log_vehicle_scene
from sims.rigs.probe_ft import probe_sim_on_ground
from sims.rigs.tunings import HEX_PERIOD
from sims.tooling.recording import Recorder
from sims.vehicle.offboard import SetpointDecoder
from sims.vehicle.params import Parameters
from sims.vehicle.rules import SELECTABLE_MODES, Mode, Px4Rules, Sample, Severity
from sims.vehicle.setpoints import AttitudeThrust, BodyWrench, PositionTarget, RotorThrusts, Setpoint
from sims.vehicle.telemetry import Snapshot, Telemetry

LOCKSTEP_GRACE = 0.5  # [s] of wall time without a setpoint before lockstep runs on in real time (a controller that pauses longer loses determinism)

PX4_MODES: dict[Mode, tuple[px4.MainMode, px4.AutoMode | int]] = {
    Mode.ALTCTL: (px4.MainMode.ALTCTL, 0),
    Mode.POSCTL: (px4.MainMode.POSCTL, 0),
    Mode.LOITER: (px4.MainMode.AUTO, px4.AutoMode.LOITER),
    Mode.TAKEOFF: (px4.MainMode.AUTO, px4.AutoMode.TAKEOFF),
    Mode.LAND: (px4.MainMode.AUTO, px4.AutoMode.LAND),
    Mode.OFFBOARD: (px4.MainMode.OFFBOARD, 0),
}
"""Each mode as PX4's (main, sub) mode."""
_MODE_OF_PX4 = {main_sub: mode for mode, main_sub in PX4_MODES.items()}

_SEVERITY = {Severity.INFO: mavlink.MAV_SEVERITY_INFO, Severity.WARNING: mavlink.MAV_SEVERITY_WARNING, Severity.CRITICAL: mavlink.MAV_SEVERITY_CRITICAL}

# Commands only the owner may give while another source owns the vehicle (see Px4Rules.obeys).
_OWNED_COMMANDS = frozenset({mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_LAND})

# Parameters each command cannot do without: there a value that is not finite is refused; a NaN in any
# other parameter means that parameter's default, as PX4 reads it (e.g. ARM_DISARM's force code).
_REQUIRED_PARAMS = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: (1,),
    mavlink.MAV_CMD_DO_SET_MODE: (2,),
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: (1, 2),
    mavlink.MAV_CMD_REQUEST_MESSAGE: (1,),
}

GCS_TIMEOUT = 2.5  # [s] of wall time: a link is a ground station's while its MAV_TYPE_GCS heartbeats are this fresh (PX4's telemetry_status HEARTBEAT_TIMEOUT_US)


@dataclass(frozen=True)
class Command:
    """A COMMAND_LONG or COMMAND_INT, read as PX4 reads both (mavlink_receiver.cpp): params 1–7,
    COMMAND_INT's x and y as degrees × 1e7 in params 5 and 6, its z in param 7.

    Attributes:
        message: the message it came in (its sender, its target).
    """

    command: int
    params: tuple[float, ...]
    message: object

    @classmethod
    def of(cls, m) -> Command:
        if m.get_type() == "COMMAND_INT":
            return cls(m.command, (m.param1, m.param2, m.param3, m.param4, m.x / 1e7, m.y / 1e7, m.z), m)
        return cls(m.command, tuple(getattr(m, f"param{i}") for i in range(1, 8)), m)

    def param(self, i: int, default: float = math.nan) -> float:
        """Parameter ``i`` (1–7); ``default`` where it is NaN (unset)."""
        value = self.params[i - 1]
        return default if math.isnan(value) else value


def requested_mode(main: int, sub: int) -> Mode | None:
    """The mode a DO_SET_MODE asks for (PX4's main mode; the sub mode counts in AUTO only); None
    if it is none the vehicle can be put in."""
    mode = _MODE_OF_PX4.get((main, sub if main == px4.MainMode.AUTO else 0))
    return mode if mode in SELECTABLE_MODES else None


FT_SENSORS = ("realistic", "ideal")
"""What the probe's TOOL_WRENCH is read from (see :class:`StandInVehicle`)."""


def _compile_tick_kernels(model: HexarotorModel, state: VehicleState) -> None:
    """Call each compiled kernel a tick uses once, on throwaway controllers: numba compiles on the first
    call (seconds on a cold cache, a fresh install's first run), and a lockstep client whose first
    setpoints met that stall would time out."""
    flight, hold = FlightController(model, period=HEX_PERIOD), FlightSetpoint(state.T_world_body.translation.copy(), state.T_world_body.rotation.copy())
    wrench = flight.wrench(state.T_world_body, state.twist_body, hold, saturated=False)
    flight.attitude_torque(state.T_world_body.rotation, state.twist_body[3:], state.T_world_body.rotation, np.zeros(3), np.zeros(3))
    Allocator(model).allocate(wrench)


class StandInVehicle:
    """The vehicle process (see the module docstring).

    Args:
        address: pymavlink connection string the vehicle listens on.
        lockstep: step the simulation per received setpoint (see the module docstring).
        scene: "open" or "wall" (a wall at x = 2 m, like ``hex-wall-contact``).
        signing_key: 32-byte MAVLink 2 signing key; None for no signing.
        start_xy: where the vehicle stands on the ground, world frame [m].
        peers: ``udpin`` only: how many peers it serves at once, and after how long a silence [s]
            one is forgotten (:class:`links.mavlink.endpoint.PeerPolicy`).
        ft_sensor: "realistic" (the probe's sensor as a real vehicle has it) or "ideal" (MuJoCo's reading, the known probe compensated).
        recorder: where the vehicle draws its 3-D scene (:mod:`sims.plants.scene_recording`), every
            n-th physics tick (:func:`~sims.plants.scene_recording.decimation`: 50 Hz); the caller saves it (None: nowhere).
    """

    def __init__(
        self,
        address: str,
        *,
        lockstep: bool = False,
        scene: str = "open",
        signing_key: bytes | None = None,
        start_xy=(1.0, 0.0),
        peers: PeerPolicy = DEFAULT_PEERS,
        ft_sensor: str = "realistic",
        recorder: Recorder | None = None,
    ) -> None:
        if ft_sensor not in FT_SENSORS:
            raise ConfigurationError(f"ft_sensor must be one of {FT_SENSORS}, got {ft_sensor!r}")
        self.model = HexarotorModel.load()
        self.sensors = HexSensors(self.model)  # telemetry is the estimator's output: no noise
        self.sim = probe_sim_on_ground(scene, start_xy) if ft_sensor == "realistic" else vehicle_on_ground(scene, start_xy)
        self.flight = FlightController(self.model, period=HEX_PERIOD)
        self.allocator = Allocator(self.model)
        self.rotors = RotorLagCompensation(self.model.rotor_time_constant, HEX_PERIOD, self.model.thrust_max)
        _compile_tick_kernels(self.model, self.sim.state())  # before the link opens: never mid-flight
        self.link = MavlinkEndpoint(address, system_id=1, component_id=1, signing_key=signing_key, accept_unsigned=lambda msg_id: msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT, peers=peers)
        self.lockstep = lockstep
        self.parameters = Parameters()
        self.flight.gains = self.parameters.flight_gains()
        self.rules = Px4Rules(self.parameters, period=HEX_PERIOD, T_world_body=self.sim.T_world_body)
        com = self.model.body.com_body
        allocation_com = self.model.allocation - np.vstack((np.zeros((3, self.model.rotor_count)), np.cross(com, self.model.allocation[:3].T).T))  # τ about the CoM = τ_origin − c × f
        self.setpoints = SetpointDecoder(self.model.thrust_max, self.parameters, lambda: yaw_of(self.sim.T_world_body.rotation), thrust_scale=px4.thrust_body_scale(allocation_com, self.model.thrust_max))
        self.telemetry = Telemetry(self.link, self._snapshot, period=HEX_PERIOD)
        self._saturated = False
        self._allocation_failing = False
        self.refused_setpoints = 0
        """Setpoints refused (NaN, out of range, wrong target): each also sent as STATUSTEXT."""
        self.failed_messages = 0
        """Messages whose handling failed (reported by STATUSTEXT and dropped)."""
        self.thrust_command = np.zeros(self.model.rotor_count)
        self.allocation_faults = 0
        """Ticks whose allocation failed (the rotors held :attr:`thrust_command` of the tick before)."""
        self._feasible = np.zeros(self.model.rotor_count)
        """The last thrusts an allocation found: the safe action when one fails."""
        self._stopping = False
        self._held = lockstep
        """Lockstep only: physics waits at t = 0 for the first setpoint, so a run is reproducible
        from its first setpoint on, however long the controller took to connect."""
        self.clock_ticks = 0
        """Steps the wall clock drove (real time; in lockstep, after LOCKSTEP_GRACE without a setpoint)."""
        self._handlers = {
            "COMMAND_LONG": self._command,
            "COMMAND_INT": self._command,
            "HEARTBEAT": self._heartbeat,
            "PARAM_REQUEST_LIST": self._param_request_list,
            "PARAM_REQUEST_READ": self._param_request_read,
            "PARAM_SET": self._param_set,
        } | dict.fromkeys(SetpointDecoder.MESSAGES, self._setpoint)
        self._commands = {
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mavlink.MAV_CMD_DO_SET_MODE: self._do_set_mode,
            mavlink.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mavlink.MAV_CMD_NAV_LAND: self._land,
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: lambda c: _result(self.telemetry.set_interval(int(c.param(1)), c.param(2)), refused=mavlink.MAV_RESULT_UNSUPPORTED),
            mavlink.MAV_CMD_REQUEST_MESSAGE: lambda c: _result(self.telemetry.send_once(int(c.param(1))), refused=mavlink.MAV_RESULT_UNSUPPORTED),
            mavlink.MAV_CMD_GET_HOME_POSITION: lambda c: _result(self.telemetry.send_once(mavlink.MAVLINK_MSG_ID_HOME_POSITION)),
        }
        self._gcs_heard = -math.inf
        """When a MAV_TYPE_GCS heartbeat last arrived (monotonic wall clock [s])."""
        self._greeted: collections.deque = collections.deque(maxlen=16)  # the peers' addresses whose first heartbeat was answered at once
        self._scene_every = decimation(1.0 / HEX_PERIOD)
        self.scene_recording = SceneRecording.of(recorder, self.sim.model, robot="airframe", rate_hz=1.0 / (HEX_PERIOD * self._scene_every))
        self._physics_ticks = 0
        self._state: VehicleState | None = None
        self._sample: Sample | None = None

    @property
    def time(self) -> float:
        return self.sim.time

    @property
    def armed(self) -> bool:
        return self.rules.armed

    @property
    def custom_mode(self) -> int:
        """The rules' mode as PX4's HEARTBEAT.custom_mode."""
        return px4.encode(*PX4_MODES[self.rules.mode])

    # ---------------------------------------------------------------------------------- physics

    def state(self) -> VehicleState:
        """The plant's state at this instant, computed once: the telemetry of an instant and the
        tick that starts from it read the same record."""
        if self._state is None:
            self._state = self.sim.state()
        return self._state

    def sample(self) -> Sample:
        """What the rules read of this instant, computed once (:meth:`run` computes it after the
        instant's telemetry is out, while the controller computes its next setpoint)."""
        if self._sample is None:
            state = self.state()
            tool_force_world = state.T_world_body.rotation.dot(self.model.body.T_body_tool.rotation.dot(state.wrench_ext_tool[:3]))
            self._sample = Sample(self.time, state.T_world_body, self.sim.on_floor(), float(state.twist_body[2]), tool_force_world)
        return self._sample

    def tick(self) -> None:
        """One control period: the rules decide what the motors follow, physics steps."""
        state = self.state()
        target = self.rules.update(self.sample())
        thrusts = np.zeros(self.model.rotor_count) if target is None else self._thrusts(target, state)
        self.thrust_command = thrusts
        self.sim.step(self.rotors.command(thrusts, state.thrusts), HEX_PERIOD)
        self._state = self._sample = None  # a new instant
        if self.scene_recording is not None and self._physics_ticks % self._scene_every == 0:
            log_vehicle_scene(self.scene_recording, self.sim, self.model.allocation @ thrusts)
        self._physics_ticks += 1
        self.rules.auto_disarm(self.time)
        self._send_notices()

    def _thrusts(self, target: Setpoint, state: VehicleState) -> np.ndarray:
        """Rotor thrusts [N] for a setpoint: given, or allocated from the body wrench it asks for."""
        match target:
            case RotorThrusts(thrusts=thrusts):
                return thrusts
            case BodyWrench(wrench_body=wrench):
                pass
            case AttitudeThrust(R_world_body=attitude, thrust_body=force_body):
                torque = self.flight.attitude_torque(state.T_world_body.rotation, state.twist_body[3:], attitude, np.zeros(3), np.zeros(3))
                wrench = np.concatenate((force_body, torque + cross3(self.model.body.com_body, force_body)))
            case PositionTarget():
                wrench = self.flight.wrench(state.T_world_body, state.twist_body, target.flight_setpoint(state.T_world_body.translation), saturated=self._saturated)
        allocation = self.allocator.allocate(wrench) if np.all(np.isfinite(wrench)) else None
        if allocation is None or allocation.failed:  # the safe action: hold the last feasible thrusts, flag, count
            if not self._allocation_failing:  # one report per episode, not one per tick
                self._status(mavlink.MAV_SEVERITY_CRITICAL, "Allocation failed: holding rotor thrusts")
            self.allocation_faults += 1
            self._saturated = self._allocation_failing = True  # the flight controller's anti-windup sees the demand unmet
            return self._feasible
        self._saturated, self._allocation_failing = allocation.saturated, False
        self._feasible = allocation.thrusts
        return allocation.thrusts

    # ---------------------------------------------------------------------------------- messages

    def handle(self, message) -> bool:
        """Act on one message; True if it was an offboard setpoint (a lockstep tick)."""
        self.rules.heard(self.time, self.link.source_of(message))
        handler = self._handlers.get(message.get_type())
        return handler is not None and handler(message)

    def _obeys(self, m) -> bool:
        """Whether the rules obey the sender of ``m`` (one owner); a refusal is reported at once."""
        if self.rules.obeys(self.time, self.link.source_of(m)):
            return True
        self._send_notices()
        return False

    def _setpoint(self, m) -> bool:
        if getattr(m, "target_system", 1) not in (0, 1) or not self._obeys(m):
            return False  # an intruder's setpoint is no lockstep tick either
        try:
            setpoint = self.setpoints.decode(m)
        except ValueError as error:
            self.refused_setpoints += 1
            self._status(mavlink.MAV_SEVERITY_WARNING, f"Setpoint refused: {error}")
            return True  # still a tick: the controller is alive, only its value is bad
        self.rules.setpoint_received(self.time, setpoint, self.link.source_of(m))
        return True

    def _heartbeat(self, m) -> bool:
        """A client's heartbeat; the first from a peer's address is answered with ours at once, not at the
        next whole second of the 1 Hz stream, so a client connecting waits for no timer (once per address:
        the endpoint admits a few peers, so no stream of heartbeats can make the vehicle send more)."""
        if m.type == mavlink.MAV_TYPE_GCS:
            self._gcs_heard = time.monotonic()
        address = peer_of(m)
        if address not in self._greeted:
            self._greeted.append(address)
            self.telemetry.send_once(mavlink.MAVLINK_MSG_ID_HEARTBEAT)
        return False

    def _command(self, m) -> bool:
        if m.target_system not in (0, 1):
            return False
        command = Command.of(m)
        if any(not math.isfinite(command.params[i - 1]) for i in _REQUIRED_PARAMS.get(m.command, ())):
            result = mavlink.MAV_RESULT_DENIED
            self._status(mavlink.MAV_SEVERITY_WARNING, f"Command {m.command}: required parameter not finite")
        elif m.command in _OWNED_COMMANDS and not self._obeys(m):
            result = mavlink.MAV_RESULT_DENIED
        elif m.command in self._commands:
            result = self._commands[m.command](command)
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        self._send_notices()
        self.link.mav.command_ack_send(m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent())
        return False

    def _arm_disarm(self, c: Command) -> int:
        """PX4's Commander: param1 rounds to 1 (arm) or 0 (disarm); param2 = 21196 forces, NaN does not."""
        force = c.param(2, 0.0) == px4.FORCE_ARM_DISARM
        if c.param(1) >= 0.5:
            return _result(self.rules.arm(time=self.time, T_world_body=self.sim.T_world_body, force=force))
        return _result(self.rules.disarm(force=force))

    def _do_set_mode(self, c: Command) -> int:
        mode = requested_mode(int(c.param(2)), int(c.param(3, 0.0)))
        if mode is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        return _result(self.rules.request_mode(mode, time=self.time, T_world_body=self.sim.T_world_body, source=self.link.source_of(c.message)))

    def _takeoff(self, c: Command) -> int:
        altitude = c.param(7)  # AMSL; NaN: the default (MIS_TAKEOFF_ALT)
        return _result(self.rules.takeoff(None if math.isnan(altitude) else altitude - HOME[2], T_world_body=self.sim.T_world_body))

    def _land(self, c: Command) -> int:
        self.rules.land(T_world_body=self.sim.T_world_body)
        return mavlink.MAV_RESULT_ACCEPTED

    def _param_request_list(self, m) -> bool:
        for name in self.parameters:
            self._send_param(name)
        return False

    def _param_request_read(self, m) -> bool:
        name = m.param_id if m.param_index < 0 else self.parameters.name_at(m.param_index)
        if name in self.parameters:
            self._send_param(name)
        return False

    def _param_set(self, m) -> bool:
        name = m.param_id
        if name not in self.parameters:
            self._status(mavlink.MAV_SEVERITY_WARNING, f"Unknown parameter {name}")
            return False
        if not self._obeys(m):
            self._send_param(name)  # refused: the value it holds
            return False
        try:
            self.parameters.set(name, wire_to_value(m.param_value, m.param_type))
            self.flight.gains = self.parameters.flight_gains()
        except ConfigurationError as error:
            self._status(mavlink.MAV_SEVERITY_WARNING, str(error))
        self._send_param(name)  # PX4 answers with the value it holds
        return False

    def _send_param(self, name: str) -> None:
        wire, param_type = value_to_wire(self.parameters[name], integer=self.parameters.spec(name).integer)
        self.link.mav.param_value_send(name.encode(), wire, param_type, len(self.parameters), self.parameters.index(name))

    def _status(self, severity: int, text: str) -> None:
        """STATUSTEXT, sent as PX4 sends it: only while a ground station's heartbeat is fresh on the
        link (streams/STATUSTEXT.hpp, ``is_gcs_connected``); otherwise the text is not sent."""
        if time.monotonic() - self._gcs_heard <= GCS_TIMEOUT:
            self.link.mav.statustext_send(severity, text.encode()[:50])

    def _send_notices(self) -> None:
        for notice in self.rules.take_notices():
            self._status(_SEVERITY[notice.severity], notice.text)

    def _snapshot(self) -> Snapshot:
        return Snapshot(self.state(), time=self.time, rules=self.rules, custom_mode=self.custom_mode, model=self.model, sensors=self.sensors)

    # ---------------------------------------------------------------------------------- run

    def run(self, *, max_sim_time: float = math.inf, max_wall_time: float = math.inf, spin: bool = False) -> None:
        """Serve until ``max_sim_time`` of simulation or ``max_wall_time`` of wall time.

        The clock ticks every control period of wall time; in lockstep a received setpoint ticks it
        at once instead, and the wall-clock ticks resume only after LOCKSTEP_GRACE without one.
        ``spin`` polls the socket instead of sleeping in select(): one core busy, but no wake-up
        latency of an idle core (a few hundred µs on a virtual machine).
        """
        start = time.monotonic()
        next_tick = start + HEX_PERIOD
        self._stopping = False
        while self.time < max_sim_time and time.monotonic() - start < max_wall_time and not self._stopping:
            message = self.link.receive(0.0 if spin else min(max(0.0, next_tick - time.monotonic()), 0.05))
            if self._stopping:
                break
            if message is None and time.monotonic() < next_tick:
                continue  # woke early (spin, or to look at the stop flag): not yet the clock's tick
            if message is not None and self._handle_safely(message) and self.lockstep:
                self.release()
                self._step_and_report()
                next_tick = time.monotonic() + LOCKSTEP_GRACE
            elif time.monotonic() >= next_tick:  # the clock's own tick (a stream of other messages cannot stop it)
                if self._held:
                    self.telemetry.send_due()  # heartbeats and state flow; physics stays frozen
                else:
                    self.clock_ticks += 1
                    self._step_and_report()
                next_tick = max(next_tick + HEX_PERIOD, time.monotonic() - 0.05)  # late: catch up, but no long burst

    def release(self) -> None:
        """Lockstep: let the physics start, from the settled state at t = 0, and the telemetry
        schedule with it (what the first setpoint does, however long the connection took)."""
        if self._held:
            self._held = False
            self.telemetry.restart()

    def _handle_safely(self, message) -> bool:
        """:meth:`handle`, with any failure on a message reported and counted, never fatal."""
        try:
            return self.handle(message)
        except Exception as error:  # noqa: BLE001 — one bad message must not stop the vehicle
            self.failed_messages += 1
            self._status(mavlink.MAV_SEVERITY_ERROR, f"{message.get_type()} dropped: {type(error).__name__}")
            return False

    def stop(self) -> None:
        """Make :meth:`run` return (from another thread)."""
        self._stopping = True

    def _step_and_report(self) -> None:
        self.tick()
        self.telemetry.send_due()
        self.sample()  # the next tick's reading of this instant, off the round trip

    def close(self) -> None:
        self.link.close()


def _result(accepted: bool, *, refused: int = mavlink.MAV_RESULT_DENIED) -> int:
    """COMMAND_ACK's result for a decision."""
    return mavlink.MAV_RESULT_ACCEPTED if accepted else refused
