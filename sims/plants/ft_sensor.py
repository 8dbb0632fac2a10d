"""The 6-axis F/T sensor's driver: tool gravity and inertia compensation, moved to the tip.

MuJoCo's force/torque sensors report the wrench W_s the parent body exerts on the tool (child) at
the sensor site, in the site frame. The tool's Newton–Euler equation at the sensor frame, gravity
entering as an acceleration, gives the environment's wrench on the tool:

    W_ext = I (a − a_g) + v ×* (I v) − W_s,   a_g = (Rᵀ g, 0),

with I the tool's spatial inertia about the sensor, v and a its body twist and spatial
acceleration (as IMU-equipped sensors compensate), then moved to the tip.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin


class SensorFrameSample(NamedTuple):
    """A F/T sensor site at one instant (sensor frame S = the MJCF site "ft_site"), as a plant reports it.

    Attributes:
        wrench_sensor: MuJoCo's ideal reading, the wrench the sensor exerts on what it carries, about S, in S [N, N·m].
        twist_sensor: S's body twist (v, ω), in S [m/s, rad/s].
        accel_sensor: its spatial acceleration, in S (Pinocchio LOCAL) [m/s², rad/s²].
        R_world_sensor: S's orientation in the world.
    """

    wrench_sensor: np.ndarray
    twist_sensor: np.ndarray
    accel_sensor: np.ndarray
    R_world_sensor: np.ndarray


@dataclass(frozen=True)
class ForceTorqueSensor:
    """A sensor with a tool hanging from it.

    Attributes:
        tool_inertia: the tool's spatial inertia about the sensor site, in its frame.
        T_sensor_tip: the tip (interaction frame) in the sensor frame.
    """

    tool_inertia: pin.Inertia
    T_sensor_tip: pin.SE3
    _inertia_matrix: np.ndarray = field(init=False, repr=False, compare=False)
    _force_to_tip: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_inertia_matrix", self.tool_inertia.matrix())  # I as a 6 × 6 (linear first)
        object.__setattr__(self, "_force_to_tip", self.T_sensor_tip.inverse().dualAction)  # a wrench about S, in S → about the tip, in the tip frame

    def wrench_at_tip(self, sensordata: np.ndarray, twist: np.ndarray, accel: np.ndarray, R_world_sensor: np.ndarray, gravity_world: np.ndarray) -> np.ndarray:
        """W_ext about the tip, tip frame [N, N·m].

        Args:
            sensordata: (force, torque) of the MuJoCo sensors at the site.
            twist, accel: the sensor frame's body twist (v, ω) and spatial acceleration (LOCAL).
            R_world_sensor: the sensor frame's orientation in the world.
            gravity_world: gravitational acceleration [m/s²].
        """
        wrench = np.empty(6)
        _external_wrench_at_tip(self._inertia_matrix, self._force_to_tip, sensordata, twist, accel, R_world_sensor, gravity_world, wrench)
        return wrench


@numba.njit(cache=True, boundscheck=True)
def _external_wrench_at_tip(inertia, force_to_tip, sensordata, twist, accel, R_world_sensor, gravity_world, out):
    """Writes X (I (a − a_g) + v ×* (I v) − W_s) into ``out`` (the module docstring's W_ext, then X
    the dual adjoint to the tip), with a_g = (Rᵀ g, 0) and v ×* (f, n) = (ω × f, ω × n + v × f)."""
    relative_accel = accel.copy()
    for k in range(3):
        relative_accel[k] -= R_world_sensor[0, k] * gravity_world[0] + R_world_sensor[1, k] * gravity_world[1] + R_world_sensor[2, k] * gravity_world[2]
    momentum = inertia @ np.ascontiguousarray(twist)
    f, n = momentum[:3], momentum[3:]
    v0, v1, v2, w0, w1, w2 = twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]
    wrench_sensor = inertia @ relative_accel - np.ascontiguousarray(sensordata)
    wrench_sensor[0] += w1 * f[2] - w2 * f[1]
    wrench_sensor[1] += w2 * f[0] - w0 * f[2]
    wrench_sensor[2] += w0 * f[1] - w1 * f[0]
    wrench_sensor[3] += w1 * n[2] - w2 * n[1] + v1 * f[2] - v2 * f[1]
    wrench_sensor[4] += w2 * n[0] - w0 * n[2] + v2 * f[0] - v0 * f[2]
    wrench_sensor[5] += w0 * n[1] - w1 * n[0] + v0 * f[1] - v1 * f[0]
    out[:] = force_to_tip @ wrench_sensor
