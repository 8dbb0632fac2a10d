"""The onboard flight controller a PX4-like stack runs on the vehicle: position → velocity →
acceleration → force, attitude → torque, for a fully actuated airframe (body wrench out).

Translation (world frame): a_cmd = a_d + K_v (v_d − v) + K_p (p_d − p) + K_i ∫(p_d − p) dt,
f_world = m (a_cmd − g). Attitude: the geometric SO(3) controller of Lee, Leok & McClamroch (2010),
e_R = ½ vee(R_dᵀ R − Rᵀ R_d), e_ω = ω − Rᵀ R_d ω_d,
τ = −K_R e_R − K_ω e_ω + ω × J ω + J (Rᵀ R_d ω̇_d − ω̂ Rᵀ R_d ω_d). Because all six wrench
components are actuated, position and attitude are set independently (a tilted hover is a
setpoint, not a manoeuvre). The body wrench is taken about the body origin: the force acts at the
centre of mass c, so τ_origin = τ + c × f_body. Safe action: a non-finite state or setpoint makes
it repeat its last valid wrench (hover thrust before the first), counted in ``invalid_measurements``;
the position integral is left untouched.

With a failed rotor the vehicle can only lift along one body direction u (the allocator's
``hover_thrust_direction``): setting ``thrust_axis = u`` makes the controller fly it like a
multirotor whose thrust axis is u — the attitude is computed each tick so that R u points along
the demanded force f_world (heading from the setpoint), and only the force along u is requested.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError
from interaction.spatial import cross3
from interaction.validation import PLAUSIBLE_MAGNITUDE, all_plausible, sum_of_squares
from platforms.hexarotor.model import HexarotorModel

_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


@dataclass(frozen=True, slots=True)
class FlightSetpoint:
    """What the autopilot tracks (world frame for translation, body frame for rates).

    Attributes:
        position: p_d [m]; velocity: v_d [m/s]; accel: a_d [m/s²] (world frame).
        attitude: R_d (world ← body).
        angular_velocity: ω_d, body frame [rad/s]; angular_accel: ω̇_d [rad/s²].
    """

    position: np.ndarray
    attitude: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: _ZERO3)
    accel: np.ndarray = field(default_factory=lambda: _ZERO3)
    angular_velocity: np.ndarray = field(default_factory=lambda: _ZERO3)
    angular_accel: np.ndarray = field(default_factory=lambda: _ZERO3)

    @classmethod
    def from_pose_reference(cls, reference, T_body_tool: pin.SE3) -> FlightSetpoint:
        """The body setpoint that puts the tool frame on a :class:`PoseReference` of the tool."""
        T_world_body = reference.T_world_desired * T_body_tool.inverse()
        twist_body = T_body_tool.act(pin.Motion(reference.twist_desired))
        accel_body = T_body_tool.act(pin.Motion(reference.accel_desired))
        R = T_world_body.rotation
        v_body, w_body = twist_body.linear, twist_body.angular
        # World-frame translational acceleration of the body origin: R (v̇ + ω × v).
        return cls(T_world_body.translation.copy(), R.copy(), R @ v_body, R @ (accel_body.linear + cross3(w_body, v_body)), w_body.copy(), accel_body.angular.copy())


@dataclass(frozen=True)
class FlightGains:
    """Translational [1/s², 1/s, 1/s³] and rotational [1/s², 1/s] gains, scaled by m and J."""

    position: float = 36.0
    velocity: float = 12.0
    integral: float = 8.0
    attitude: float = 400.0
    rate: float = 40.0
    integral_limit: float = 0.5  # [m·s]

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "attitude", "rate", "integral_limit"):
            if not getattr(self, name) > 0:
                raise ConfigurationError(f"FlightGains.{name} must be positive, got {getattr(self, name)}")
        if self.integral < 0:
            raise ConfigurationError(f"FlightGains.integral must be >= 0, got {self.integral}")


class FlightController:
    """The cascade of the module docstring, stepped at a fixed period; returns a body wrench."""

    def __init__(self, model: HexarotorModel, *, period: float, gains: FlightGains | None = None) -> None:
        self.model = model
        self.period = float(period)
        self.gains = gains or FlightGains()
        self._mass = model.mass
        self._inertia = model.body.inertia_com
        self._com = model.body.com_body
        self._gravity = model.body.gravity_world
        self._integral = np.zeros(3)
        self._last = np.r_[0.0, 0.0, self._mass * -self._gravity[2], 0.0, 0.0, 0.0]
        self.invalid_measurements = 0
        """Ticks on which the state or setpoint was not finite (the last wrench was held)."""
        self.thrust_axis: np.ndarray | None = None
        """Body direction of the only producible lift (after a rotor failure); None: fully actuated."""

    def reset(self) -> None:
        self._integral = np.zeros(3)

    def wrench(
        self,
        T_world_body: pin.SE3,
        twist_body: np.ndarray,
        setpoint: FlightSetpoint,
        *,
        saturated: bool = False,
        measured_wrench_body: np.ndarray | None = None,
    ) -> np.ndarray:
        """Body wrench (f, τ) about the body origin, body frame.

        Args:
            saturated: the allocator could not realise the previous wrench; the position integral
                is then held (conditional integration, so saturation does not wind it up).
            measured_wrench_body: the F/T-measured interaction wrench moved to the body origin;
                when given it is cancelled (feed-forward), so an outer admittance loop alone
                decides how the vehicle yields to it.
        """
        sp, g = setpoint, self.gains
        R = T_world_body.rotation
        force_world = np.empty(3)
        if not _force_world(
            R, T_world_body.translation, twist_body, sp.position, sp.attitude, sp.velocity, sp.accel, sp.angular_velocity, sp.angular_accel,
            self._integral, saturated, g.position, g.velocity, g.integral, g.integral_limit, self.period, self._mass, self._gravity, force_world,
        ):  # fmt: skip
            self.invalid_measurements += 1
            return self._last.copy()  # safe action: hold the last valid wrench (hover before the first)
        attitude = setpoint.attitude if self.thrust_axis is None else self._thrust_axis_attitude(force_world, setpoint.attitude)
        wrench = np.empty(6)
        _body_wrench(
            R, twist_body, force_world, attitude, sp.angular_velocity, sp.angular_accel, _NO_AXIS if self.thrust_axis is None else self.thrust_axis,
            self._inertia, self._com, g.attitude, g.rate, wrench,
        )  # fmt: skip
        if measured_wrench_body is not None and all_plausible(measured_wrench_body):
            wrench = wrench - measured_wrench_body
        self._last = wrench
        return wrench

    def attitude_torque(self, R: np.ndarray, omega: np.ndarray, attitude: np.ndarray, angular_velocity: np.ndarray, angular_accel: np.ndarray) -> np.ndarray:
        """Lee's SO(3) law (module docstring): the torque about the centre of mass, body frame,
        for the attitude R (world ← body) and body rate ω to track R_d, ω_d, ω̇_d."""
        return _attitude_torque(R, omega, attitude, angular_velocity, angular_accel, self._inertia, self.gains.attitude, self.gains.rate)

    def _thrust_axis_attitude(self, force_world: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """R with R u along force_world and the heading of ``heading``'s x axis (Lee et al.)."""
        u = self.thrust_axis
        up = np.array((0.0, 0.0, 1.0))
        axis = cross3(up, u)
        sin = float(np.linalg.norm(axis))
        R_u = np.eye(3) if sin < 1e-12 else pin.exp3(np.arcsin(min(1.0, sin)) * axis / sin)  # R_u e_z = u
        z = force_world / np.linalg.norm(force_world)
        y = cross3(z, heading[:, 0])
        y = y / np.linalg.norm(y)
        virtual = np.column_stack((cross3(y, z), y, z))  # its z axis is where u must point
        return virtual @ R_u.T


_NO_AXIS = np.zeros(3)
"""``thrust_axis`` for the kernels when the vehicle is fully actuated (no projection)."""


@numba.njit(cache=True, boundscheck=True)  # setpoint arrays of a wrong shape raise, as they did in numpy
def _force_world(
    R, translation, twist_body, position_d, attitude_d, velocity_d, accel_d, angular_velocity_d, angular_accel_d,
    integral, saturated, k_p, k_v, k_i, integral_limit, period, mass, gravity, out,
):  # fmt: skip
    """The translational cascade of the module docstring: writes f_world = m (a_cmd − g) into
    ``out`` and advances ∫e in place (held while ``saturated``). Returns False, touching nothing,
    when the pose, twist or setpoint is not plausible (as :func:`all_plausible` of them all)."""
    total = sum_of_squares(R) + sum_of_squares(translation) + 1.0 + sum_of_squares(twist_body) + sum_of_squares(position_d) + sum_of_squares(attitude_d)
    total += sum_of_squares(velocity_d) + sum_of_squares(accel_d) + sum_of_squares(angular_velocity_d) + sum_of_squares(angular_accel_d)
    if not total <= PLAUSIBLE_MAGNITUDE * PLAUSIBLE_MAGNITUDE:  # the homogeneous matrix's last row counts 1
        return False
    for i in range(3):
        position_error = position_d[i] - translation[i]
        velocity_world = R[i, 0] * twist_body[0] + R[i, 1] * twist_body[1] + R[i, 2] * twist_body[2]
        if not saturated:
            integral[i] = min(max(integral[i] + position_error * period, -integral_limit), integral_limit)
        accel = accel_d[i] + k_v * (velocity_d[i] - velocity_world) + k_p * position_error + k_i * integral[i]
        out[i] = mass * (accel - gravity[i])
    return True


@numba.njit(cache=True)
def _cross(a, b):
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))


@numba.njit(cache=True, boundscheck=True)  # setpoint arrays of a wrong shape raise, as they did in numpy
def _attitude_torque(R, omega, attitude, angular_velocity, angular_accel, inertia, k_attitude, k_rate):
    """Lee's SO(3) torque about the centre of mass (see :meth:`FlightController.attitude_torque`);
    the 3 × 3 products by loops (a BLAS call each cost more than the whole law at this size)."""
    if attitude.shape != (3, 3) or angular_velocity.shape != (3,) or angular_accel.shape != (3,):
        raise ValueError("the setpoint's attitude must be 3 × 3 and its angular velocity and acceleration of shape (3,)")
    R_rel = np.empty((3, 3))  # RᵀR_d
    for i in range(3):
        for j in range(3):
            R_rel[i, j] = R[0, i] * attitude[0, j] + R[1, i] * attitude[1, j] + R[2, i] * attitude[2, j]
    attitude_error = 0.5 * np.array((R_rel[1, 2] - R_rel[2, 1], R_rel[2, 0] - R_rel[0, 2], R_rel[0, 1] - R_rel[1, 0]))  # ½ vee(R_dᵀR − RᵀR_d)
    omega_desired, accel_desired = np.empty(3), np.empty(3)  # RᵀR_d ω_d, RᵀR_d ω̇_d
    for i in range(3):
        omega_desired[i] = R_rel[i, 0] * angular_velocity[0] + R_rel[i, 1] * angular_velocity[1] + R_rel[i, 2] * angular_velocity[2]
        accel_desired[i] = R_rel[i, 0] * angular_accel[0] + R_rel[i, 1] * angular_accel[1] + R_rel[i, 2] * angular_accel[2]
    rate_error = omega - omega_desired
    demand = -k_attitude * attitude_error - k_rate * rate_error + accel_desired - _cross(omega, omega_desired)
    inertia_demand, momentum = np.empty(3), np.empty(3)  # J demand, J ω
    for i in range(3):
        inertia_demand[i] = inertia[i, 0] * demand[0] + inertia[i, 1] * demand[1] + inertia[i, 2] * demand[2]
        momentum[i] = inertia[i, 0] * omega[0] + inertia[i, 1] * omega[1] + inertia[i, 2] * omega[2]
    return inertia_demand + _cross(omega, momentum)


@numba.njit(cache=True, boundscheck=True)  # setpoint arrays of a wrong shape raise, as they did in numpy
def _body_wrench(R, twist_body, force_world, attitude, angular_velocity, angular_accel, thrust_axis, inertia, com, k_attitude, k_rate, out):
    """Writes the body wrench (f_body, τ + c × f_body) into ``out``: f_body = Rᵀ f_world, projected
    on ``thrust_axis`` unless it is zero (fully actuated), τ Lee's attitude torque."""
    force_body = np.empty(3)
    for i in range(3):
        force_body[i] = R[0, i] * force_world[0] + R[1, i] * force_world[1] + R[2, i] * force_world[2]
    if thrust_axis[0] != 0.0 or thrust_axis[1] != 0.0 or thrust_axis[2] != 0.0:
        force_body = (force_body[0] * thrust_axis[0] + force_body[1] * thrust_axis[1] + force_body[2] * thrust_axis[2]) * thrust_axis
    torque = _attitude_torque(R, twist_body[3:], attitude, angular_velocity, angular_accel, inertia, k_attitude, k_rate) + _cross(com, force_body)
    out[:3] = force_body
    out[3:] = torque
