"""The vehicle's telemetry: a table from message to encoder and default interval (PX4-like rates,
vehicle time), the schedule that sends each every n-th control period, and the messages sent
only on request. Encoders read one :class:`Snapshot` and speak MAVLink's frames (NED/FRD) through
:mod:`links.mavlink.frames`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from interaction.spatial import yaw_of
from links.mavlink import frames
from links.mavlink.endpoint import MavlinkEndpoint, mavlink
from links.mavlink.fixed_frame import FixedFrame
from platforms.hexarotor import HexarotorModel
from sims.plants.hexarotor import VehicleState
from sims.plants.hexarotor_sensors import HOME, HexSensors, SensorReading, geodetic
from sims.vehicle.rules import Mode, Px4Rules

SENSORS = mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mavlink.MAV_SYS_STATUS_SENSOR_GPS
CAPABILITIES = mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
FLIGHT_SW_VERSION = (1 << 24) | (16 << 16)  # PX4 v1.16


class Snapshot:
    """One instant: the plant's state with its MAVLink-frame views (each computed once, on first
    use) and the vehicle's status as the rules hold it."""

    def __init__(self, state: VehicleState, *, time: float, rules: Px4Rules, custom_mode: int, model: HexarotorModel, sensors: HexSensors) -> None:
        self.state, self.time, self.rules, self.custom_mode = state, time, rules, custom_mode
        self.model, self.sensors = model, sensors

    @property
    def time_boot_ms(self) -> int:
        return round(self.time * 1e3)

    @property
    def time_usec(self) -> int:
        return round(self.time * 1e6)

    @functools.cached_property
    def reading(self) -> SensorReading:
        return self.sensors.read(self.state, self.time)

    @functools.cached_property
    def R_ned(self) -> np.ndarray:
        return frames.rotation_to_ned_frd(self.state.T_world_body.rotation)

    @functools.cached_property
    def q(self) -> np.ndarray:
        return frames.quaternion_wxyz(self.R_ned)

    @functools.cached_property
    def position_ned(self) -> np.ndarray:
        return frames.world_to_ned(self.state.T_world_body.translation)

    @functools.cached_property
    def velocity_ned(self) -> np.ndarray:
        return frames.world_to_ned(self.state.T_world_body.rotation.dot(self.state.twist_body[:3]))

    @functools.cached_property
    def rates_frd(self) -> np.ndarray:
        return frames.body_to_frd(self.state.twist_body[3:])


Encoder = Callable[[object, Snapshot], None]
"""``encoder(mav, snapshot)`` sends one message through pymavlink's ``mav``."""


def _heartbeat(mav, s: Snapshot) -> None:
    armed = s.rules.armed
    base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    status = mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY
    if s.rules.in_failsafe:
        status = mavlink.MAV_STATE_CRITICAL
    mav.heartbeat_send(mavlink.MAV_TYPE_HEXAROTOR, mavlink.MAV_AUTOPILOT_PX4, base, s.custom_mode, status)


def _sys_status(mav, s: Snapshot) -> None:
    present = SENSORS | mavlink.MAV_SYS_STATUS_PREARM_CHECK
    health = SENSORS | (mavlink.MAV_SYS_STATUS_PREARM_CHECK if s.rules.prearm_ok else 0)
    mav.sys_status_send(present, present, health, 100, 16000, -1, -1, 0, 0, 0, 0, 0, 0)


_LANDED_STATE_BY_MODE = {Mode.LAND: mavlink.MAV_LANDED_STATE_LANDING, Mode.TAKEOFF: mavlink.MAV_LANDED_STATE_TAKEOFF}


def _extended_sys_state(mav, s: Snapshot) -> None:
    if s.rules.landed:
        landed_state = mavlink.MAV_LANDED_STATE_ON_GROUND
    else:
        landed_state = _LANDED_STATE_BY_MODE.get(s.rules.mode, mavlink.MAV_LANDED_STATE_IN_AIR)
    mav.extended_sys_state_send(mavlink.MAV_VTOL_STATE_MC, landed_state)


def _attitude(mav, s: Snapshot) -> None:
    roll, pitch, yaw = pin.rpy.matrixToRpy(s.R_ned)
    mav.attitude_send(s.time_boot_ms, roll, pitch, yaw, *s.rates_frd)


def _attitude_quaternion(mav, s: Snapshot) -> None:
    mav.attitude_quaternion_send(s.time_boot_ms, *s.q, *s.rates_frd)


def _local_position_ned(mav, s: Snapshot) -> None:
    mav.local_position_ned_send(s.time_boot_ms, *s.position_ned, *s.velocity_ned)


ODOMETRY = FixedFrame(mavlink.MAVLink_odometry_message)
TOOL_WRENCH = FixedFrame(mavlink.MAVLink_tool_wrench_message)
_UNKNOWN_COVARIANCES = (math.nan,) * 42  # pose_covariance[21], velocity_covariance[21]: NaN in the first entry is "unknown"
_ODOMETRY_TAIL = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_NED, 0, mavlink.MAV_ESTIMATOR_TYPE_AUTOPILOT, 100)  # frame_id, child_frame_id, reset_counter, estimator_type, quality


def _odometry(mav, s: Snapshot) -> None:
    """As PX4 v1.16 fills it from EKF2's odometry (streams/ODOMETRY.hpp): pose in local NED
    (``frame_id`` LOCAL_NED), velocity in local NED too (``child_frame_id`` LOCAL_NED, EKF2's
    velocity frame), body rates FRD. Sent every lockstep tick: packed as one struct (wire order:
    time, position, q, velocity, rates, covariances, then the 1-byte fields)."""
    ODOMETRY.send(mav, s.time_usec, *s.position_ned.tolist(), *s.q.tolist(), *s.velocity_ned.tolist(), *s.rates_frd.tolist(), *_UNKNOWN_COVARIANCES, *_ODOMETRY_TAIL)


def _home_position(mav, s: Snapshot) -> None:
    """Home (streams/HOME_POSITION.hpp): geodetic and local NED position, heading as a quaternion, no approach vector."""
    home = s.rules.home
    position_ned = frames.world_to_ned(home.position_world)
    latitude, longitude = geodetic(position_ned)
    q = frames.quaternion_wxyz(pin.rpy.rpyToMatrix(0.0, 0.0, frames.yaw_to_ned(home.yaw_world)))
    altitude_mm = round((HOME[2] + home.position_world[2]) * 1e3)
    mav.home_position_send(round(latitude * 1e7), round(longitude * 1e7), altitude_mm, *position_ned, q, 0.0, 0.0, 0.0, s.time_usec)


def _highres_imu(mav, s: Snapshot) -> None:
    r = s.reading
    pressure_pa = r.pressure_hpa * 100.0  # PX4 fills HIGHRES_IMU.abs_pressure in Pa (SCALED_PRESSURE in hPa)
    mav.highres_imu_send(s.time_usec, *r.accel_frd, *r.gyro_frd, *r.mag_frd, pressure_pa, 0.0, r.altitude_amsl, r.temperature, 0x1FFF)


def _global_position_int(mav, s: Snapshot) -> None:
    r = s.reading
    heading = math.degrees(yaw_of(s.R_ned))
    relative_alt_mm = int(s.state.T_world_body.translation[2] * 1e3)
    mav.global_position_int_send(s.time_boot_ms, round(r.latitude * 1e7), round(r.longitude * 1e7), int(r.altitude_amsl * 1e3), relative_alt_mm, *(round(v * 100) for v in r.velocity_ned), _centidegrees(heading))


def _gps_raw_int(mav, s: Snapshot) -> None:
    r = s.reading
    speed = float(np.hypot(r.gps_velocity_ned[0], r.gps_velocity_ned[1]))
    course = math.degrees(math.atan2(r.gps_velocity_ned[1], r.gps_velocity_ned[0]))
    mav.gps_raw_int_send(s.time_usec, mavlink.GPS_FIX_TYPE_3D_FIX, round(r.latitude * 1e7), round(r.longitude * 1e7), int(r.altitude_amsl * 1e3), 80, 120, int(speed * 100), _centidegrees(course), 12)


def _actuator_output_status(mav, s: Snapshot) -> None:
    count = s.model.rotor_count
    outputs = list(s.state.thrusts / s.model.thrust_max) + [0.0] * (32 - count)
    mav.actuator_output_status_send(s.time_usec, (1 << count) - 1, outputs)


def _tool_wrench(mav, s: Snapshot) -> None:
    """The F/T wrench (about the tip, tip axes) re-expressed in body axes, still about the tip, FRD."""
    R_body_tool = s.model.body.T_body_tool.rotation
    force_body, torque_body = R_body_tool.dot(s.state.wrench_ext_tool[:3]), R_body_tool.dot(s.state.wrench_ext_tool[3:])
    TOOL_WRENCH.send(mav, s.time_usec, *frames.body_to_frd(force_body).tolist(), *frames.body_to_frd(torque_body).tolist())


def _autopilot_version(mav, s: Snapshot) -> None:
    mav.autopilot_version_send(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)


@dataclass(frozen=True)
class Stream:
    """A periodic message: its encoder and default interval [s] (vehicle time)."""

    encode: Encoder
    interval: float


STREAMS: dict[str, Stream] = {
    "HEARTBEAT": Stream(_heartbeat, 1.0),
    "SYS_STATUS": Stream(_sys_status, 1.0),
    "EXTENDED_SYS_STATE": Stream(_extended_sys_state, 0.2),
    "ATTITUDE": Stream(_attitude, 0.02),
    "ATTITUDE_QUATERNION": Stream(_attitude_quaternion, 0.02),
    "LOCAL_POSITION_NED": Stream(_local_position_ned, 0.033),
    "ODOMETRY": Stream(_odometry, 0.033),
    "HOME_POSITION": Stream(_home_position, 2.0),  # PX4's 0.5 Hz on its normal and onboard links (mavlink_main.cpp)
    "HIGHRES_IMU": Stream(_highres_imu, 0.02),
    "GLOBAL_POSITION_INT": Stream(_global_position_int, 0.1),
    "GPS_RAW_INT": Stream(_gps_raw_int, 0.2),
    "ACTUATOR_OUTPUT_STATUS": Stream(_actuator_output_status, 0.1),
    "TOOL_WRENCH": Stream(_tool_wrench, 0.02),
}
"""The periodic messages, in the order that breaks ties between equal rates."""

ON_REQUEST: dict[str, Encoder] = {"AUTOPILOT_VERSION": _autopilot_version}
"""Messages sent only on REQUEST_MESSAGE (as is every stream)."""


class Telemetry:
    """Sends the streams on their schedule: each every n-th control period, counted (not
    accumulated in floating point) and with one phase for all, so messages of one rate always
    leave on the same tick.

    Args:
        link: the vehicle's endpoint.
        snapshot: the instant to report, taken when a message is due.
        period: control period [s].
    """

    def __init__(self, link: MavlinkEndpoint, snapshot: Callable[[], Snapshot], *, period: float) -> None:
        self.link, self.snapshot, self.period = link, snapshot, period
        self._every: dict[str, int | None] = {name: self._periods(stream.interval) for name, stream in STREAMS.items()}
        self._tick = 0

    def _periods(self, interval: float) -> int:
        """An interval [s] in whole control periods (at least one)."""
        return max(1, round(interval / self.period))

    def restart(self) -> None:
        """Start the schedule over: this tick is tick 0, when every stream is due."""
        self._tick = 0

    def send_due(self) -> None:
        """One tick: send every stream whose period has come round, the most frequent first (a
        lockstep controller waits for its per-tick state, not for the status messages). The streams
        sent every tick (ODOMETRY and TOOL_WRENCH in lockstep) leave together in one datagram, so
        a controller wakes once for its instant; the others follow, one datagram each."""
        due = [name for name, every in sorted(self._every.items(), key=lambda item: item[1] or 1 << 30) if every is not None and self._tick % every == 0]
        self._tick += 1
        if not due:
            return
        snapshot, mav = self.snapshot(), self.link.mav
        every_tick = [name for name in due if self._every[name] == 1]
        with self.link.one_datagram():
            for name in every_tick:
                STREAMS[name].encode(mav, snapshot)
        for name in due[len(every_tick):]:
            STREAMS[name].encode(mav, snapshot)

    def send_once(self, message_id: int) -> bool:
        """REQUEST_MESSAGE: send ``message_id`` now; False if the vehicle has no such message."""
        name = message_name(message_id)
        encode = STREAMS[name].encode if name in STREAMS else ON_REQUEST.get(name)
        if encode is None:
            return False
        encode(self.link.mav, self.snapshot())
        return True

    def set_interval(self, message_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL: 0 restores the default, < 0 stops the stream; False if
        ``message_id`` is not a stream."""
        name = message_name(message_id)
        if name not in STREAMS:
            return False
        if interval_us == 0:
            self._every[name] = self._periods(STREAMS[name].interval)
        elif interval_us < 0:
            self._every[name] = None
        else:
            self._every[name] = self._periods(interval_us * 1e-6)
        return True


def message_name(message_id: int) -> str | None:
    """The dialect's name of a message id, None if it has none."""
    cls = mavlink.mavlink_map.get(message_id)
    return None if cls is None else cls.msgname


def _centidegrees(degrees: float) -> int:
    """An angle as MAVLink's 0..35999 cdeg."""
    return round(degrees * 100) % 36000
