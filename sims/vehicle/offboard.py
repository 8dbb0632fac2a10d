"""The offboard setpoint messages decoded into :mod:`sims.vehicle.setpoints`, one decoder per
message type, each checking what it reads (MAVLink NED/FRD in, the package's ENU/FLU out).

* SET_POSITION_TARGET_LOCAL_NED: position and/or velocity (+ acceleration) + yaw, LOCAL_NED only,
  whole x/y/z groups only, no forces;
* SET_ATTITUDE_TARGET with ``thrust_body`` (3-D, −1..1) or a collective ``thrust`` (PX4's
  ``fill_thrust``: along body −z FRD), normalised as PX4's allocation normalises them
  (:func:`links.mavlink.px4.thrust_body_scale`);
* BODY_WRENCH_SETPOINT (project dialect), within IC_WRENCH_F / IC_WRENCH_T;
* SET_ACTUATOR_CONTROL_TARGET, group 0, each rotor 0..1 of its maximum thrust.

Every decoded setpoint then passes :func:`sims.vehicle.limits.check_setpoint` (geofence, speeds,
accelerations, tilt, wrench), and given body or yaw rates :func:`~sims.vehicle.limits.check_body_rates`.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from interaction.errors import ConfigurationError
from links.mavlink import frames, type_masks
from sims.vehicle.limits import check_body_rates, check_setpoint
from sims.vehicle.params import Parameters
from sims.vehicle.setpoints import AttitudeThrust, BodyWrench, PositionTarget, RotorThrusts, Setpoint


class SetpointDecoder:
    """Decodes the setpoint messages of :data:`MESSAGES`.

    Args:
        thrust_max: each rotor's maximum thrust [N].
        thrust_scale: force per unit of normalised thrust along body x, y, z [N]
            (:func:`links.mavlink.px4.thrust_body_scale`).
        parameters: the vehicle's parameters (the setpoint limits, read at each message).
        current_yaw: the vehicle's yaw now, world ENU [rad] (for targets that leave yaw unset).
    """

    MESSAGES = frozenset({"SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET", "BODY_WRENCH_SETPOINT", "SET_ACTUATOR_CONTROL_TARGET"})

    def __init__(self, thrust_max: np.ndarray, parameters: Parameters, current_yaw: Callable[[], float], *, thrust_scale: np.ndarray) -> None:
        self.thrust_max = thrust_max
        self.thrust_scale = thrust_scale
        self.parameters = parameters
        self.current_yaw = current_yaw
        self._decoders: dict[str, Callable[[object], Setpoint]] = {
            "SET_POSITION_TARGET_LOCAL_NED": self._position_target,
            "SET_ATTITUDE_TARGET": self._attitude_thrust,
            "BODY_WRENCH_SETPOINT": self._body_wrench,
            "SET_ACTUATOR_CONTROL_TARGET": self._rotor_thrusts,
        }

    def decode(self, message) -> Setpoint:
        """The setpoint a message of :data:`MESSAGES` carries.

        Raises:
            ValueError: (a :class:`~interaction.errors.ConfigurationError` for what the vehicle
                does not take) if a field it uses is not finite, out of range, beyond a limit
                (:mod:`sims.vehicle.limits`) or unsupported.
        """
        setpoint = self._decoders[message.get_type()](message)
        check_setpoint(setpoint, self.parameters)
        return setpoint

    def _position_target(self, m) -> PositionTarget:
        if m.coordinate_frame != type_masks.POSITION_TARGET_FRAME:
            raise ConfigurationError(f"frame {m.coordinate_frame} unsupported")
        mask = m.type_mask
        if mask & type_masks.FORCE_SET:
            raise ConfigurationError("force setpoints unsupported")
        groups = (type_masks.POSITION_IGNORE, type_masks.VELOCITY_IGNORE, type_masks.ACCEL_IGNORE)
        if any((mask & group) not in (0, group) for group in groups):
            raise ConfigurationError("partial x/y/z masks unsupported")
        position_ignored, velocity_ignored, accel_ignored = ((mask & group) == group for group in groups)
        if position_ignored and velocity_ignored:
            raise ConfigurationError("neither position nor velocity")
        position = None if position_ignored else frames.ned_to_world(_finite_vector("position", (m.x, m.y, m.z)))
        velocity = np.zeros(3) if velocity_ignored else frames.ned_to_world(_finite_vector("velocity", (m.vx, m.vy, m.vz)))
        accel = np.zeros(3) if accel_ignored else frames.ned_to_world(_finite_vector("acceleration", (m.afx, m.afy, m.afz)))
        yaw_world = self.current_yaw() if mask & type_masks.YAW_IGNORE else frames.yaw_from_ned(_finite_scalar("yaw", m.yaw))
        if not mask & type_masks.YAW_RATE_IGNORE:  # given (the stand-in does not fly it): within MC_YAWRATE_MAX
            check_body_rates(np.array((0.0, 0.0, _finite_scalar("yaw_rate", m.yaw_rate))), self.parameters)
        return PositionTarget(position, yaw_world, velocity, accel)

    def _attitude_thrust(self, m) -> AttitudeThrust:
        if m.type_mask & type_masks.ATTITUDE_IGNORE:
            raise ConfigurationError("attitude must be given with thrust")
        if m.type_mask & type_masks.THRUST_BODY_SET:
            thrust = _finite_vector("thrust_body", m.thrust_body)
        elif not m.type_mask & type_masks.THROTTLE_IGNORE:
            thrust = np.array((0.0, 0.0, -_finite_scalar("thrust", m.thrust)))  # collective: along body −z (FRD)
        else:
            raise ConfigurationError("neither thrust nor thrust_body")
        if np.max(np.abs(thrust)) > 1.0:
            raise ConfigurationError("thrust outside -1..1")
        if (m.type_mask & type_masks.BODY_RATES_IGNORE) != type_masks.BODY_RATES_IGNORE:  # given (not flown): within MC_*RATE_MAX
            check_body_rates(frames.frd_to_body(_finite_vector("body rates", (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate))), self.parameters)
        R_world_body = frames.rotation_from_ned_frd(frames.rotation_from_wxyz(_finite_vector("q", m.q)))
        return AttitudeThrust(R_world_body, frames.frd_to_body(thrust) * self.thrust_scale)

    def _body_wrench(self, m) -> BodyWrench:
        force = frames.frd_to_body(_finite_vector("force", m.force))
        torque = frames.frd_to_body(_finite_vector("torque", m.torque))
        return BodyWrench(np.concatenate((force, torque)))

    def _rotor_thrusts(self, m) -> RotorThrusts:
        count = len(self.thrust_max)
        controls = _finite_vector("controls", m.controls)
        if m.group_mlx != 0 or np.any(controls[:count] < 0.0) or np.any(controls[:count] > 1.0):
            raise ConfigurationError("rotor controls must be group 0, 0..1")
        return RotorThrusts(controls[:count] * self.thrust_max)


def _finite_vector(name: str, values) -> np.ndarray:
    vector = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(vector)):
        raise ConfigurationError(f"{name} not finite")
    return vector


def _finite_scalar(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise ConfigurationError(f"{name} not finite")
    return float(value)
