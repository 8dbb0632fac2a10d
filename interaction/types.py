"""Values that cross the core's boundary: measured state, references, task dynamics, commands.

Frames and points are in the names. "tool" is the interaction frame (where the F/T sensor's
wrench is reported and the behaviour is rendered); "world" is z-up. Twists are (v, ω) and
wrenches (f, τ), linear part first (Pinocchio's order). A body twist of the tool is the tool's
velocity relative to the world, expressed in the tool frame; a wrench "about the tool origin,
in the tool frame" is what ``wrench_*_tool`` means.

Shapes are checked when a value is built (a wrong shape is a programming error and raises
:class:`~interaction.errors.ShapeError`); NaN and Inf are not: they are run-time data, and each
law answers them with its documented safe action.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
import pinocchio as pin

from interaction.errors import ShapeError
from interaction.validation import all_plausible, is_rotation

_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)


def _check_shape(name: str, array: np.ndarray, shape: tuple[int, ...]) -> None:
    if not isinstance(array, np.ndarray) or array.shape != shape:
        got = array.shape if isinstance(array, np.ndarray) else type(array).__name__
        raise ShapeError(f"{name} must be a numpy array of shape {shape}, got {got}")


def _slot_setters(cls: type, *names: str) -> tuple:
    """The ``__set__`` of each named slot of a frozen, slotted dataclass: the unchecked per-tick
    constructors write through them (cheaper than ``object.__setattr__`` by name)."""
    return tuple(cls.__dict__[name].__set__ for name in names)


def _check_same_shape(record: object, *names: str) -> None:
    """Every named (non-None) field is an array of the first field's shape."""
    shape = np.shape(getattr(record, names[0]))
    for name in names:
        value = getattr(record, name)
        if value is not None:
            _check_shape(name, value, shape)


@dataclass(frozen=True, slots=True)
class ToolState:
    """Measured state of the interaction (tool) frame of a rigid body or manipulator.

    Attributes:
        T_world_tool: pose of the tool frame in the world frame.
        twist_tool: body twist (v, ω) of the tool w.r.t. the world, in the tool frame [m/s, rad/s].
        wrench_ext_tool: wrench (f, τ) the environment exerts on the tool, about the tool origin,
            in the tool frame [N, N·m] (an F/T sensor reading, sign flipped if the sensor reports
            the wrench the tool exerts).
        accel_tool: body acceleration d(twist_tool)/dt in the tool frame [m/s², rad/s²]; only the
            joint-dynamics (measured acceleration) impedance formulation reads it.
    """

    T_world_tool: pin.SE3
    twist_tool: np.ndarray
    wrench_ext_tool: np.ndarray
    accel_tool: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.T_world_tool, pin.SE3):
            raise ShapeError(f"T_world_tool must be a pinocchio.SE3, got {type(self.T_world_tool).__name__}")
        _check_shape("twist_tool", self.twist_tool, (6,))
        _check_shape("wrench_ext_tool", self.wrench_ext_tool, (6,))
        if self.accel_tool is not None:
            _check_shape("accel_tool", self.accel_tool, (6,))

    @classmethod
    def trusted(cls, T_world_tool: pin.SE3, twist_tool: np.ndarray, wrench_ext_tool: np.ndarray, accel_tool: np.ndarray | None = None) -> ToolState:
        """Build without the type and shape checks, for platforms whose values are right by
        construction (the per-tick path); NaN and Inf are still the law's to answer."""
        state = _new(cls)
        set_pose, set_twist, set_wrench, set_accel = _TOOL_STATE_SETTERS
        set_pose(state, T_world_tool)
        set_twist(state, twist_tool)
        set_wrench(state, wrench_ext_tool)
        set_accel(state, accel_tool)
        return state


@dataclass(frozen=True, slots=True)
class PoseReference:
    """Desired motion of the tool frame.

    Attributes:
        T_world_desired: desired pose Σ_d in the world frame.
        twist_desired: body twist of Σ_d w.r.t. the world, in Σ_d [m/s, rad/s].
        accel_desired: d(twist_desired)/dt, in Σ_d [m/s², rad/s²].
    """

    T_world_desired: pin.SE3
    twist_desired: np.ndarray = field(default_factory=lambda: _ZERO6)
    accel_desired: np.ndarray = field(default_factory=lambda: _ZERO6)
    is_static: bool = field(init=False, repr=False, compare=False)
    """True when Σ_d is at rest (twist and acceleration zero): laws skip the moving-frame terms."""
    is_plausible: bool = field(init=False, repr=False, compare=False)
    """True when Σ_d's rotation is one and its values are finite and plausible
    (:func:`~interaction.validation.all_plausible`); a law given a reference that is not holds."""

    def __post_init__(self) -> None:
        if not isinstance(self.T_world_desired, pin.SE3):
            raise ShapeError(f"T_world_desired must be a pinocchio.SE3, got {type(self.T_world_desired).__name__}")
        _check_shape("twist_desired", self.twist_desired, (6,))
        _check_shape("accel_desired", self.accel_desired, (6,))
        static = (self.twist_desired is _ZERO6 or not self.twist_desired.any()) and (self.accel_desired is _ZERO6 or not self.accel_desired.any())
        object.__setattr__(self, "is_static", static)
        plausible = all_plausible(self.T_world_desired.translation, self.twist_desired, self.accel_desired) and is_rotation(self.T_world_desired.rotation)
        object.__setattr__(self, "is_plausible", plausible)

    @classmethod
    def moving(cls, T_world_desired: pin.SE3, twist_desired: np.ndarray, accel_desired: np.ndarray) -> PoseReference:
        """Build without checks, as moving: for laws whose outputs are finite (6,) arrays and a proper
        pose by construction (the caller vouches for :attr:`is_plausible`)."""
        reference = _new(cls)
        set_pose, set_twist, set_accel, set_static, set_plausible = _POSE_REFERENCE_SETTERS
        set_pose(reference, T_world_desired)
        set_twist(reference, twist_desired)
        set_accel(reference, accel_desired)
        set_static(reference, False)
        set_plausible(reference, True)
        return reference


@dataclass(frozen=True, slots=True)
class PointState:
    """Measured state of a point in Rⁿ (seed 000's point mass), all in the world frame.

    Attributes:
        position_world: ξ [m].
        velocity_world: ξ̇ [m/s].
        force_ext_world: force the environment exerts on the point [N].
        accel_world: ξ̈ [m/s²] (read by the measured-acceleration formulation only).
    """

    position_world: np.ndarray
    velocity_world: np.ndarray
    force_ext_world: np.ndarray
    accel_world: np.ndarray | None = None

    def __post_init__(self) -> None:
        _check_same_shape(self, "position_world", "velocity_world", "force_ext_world", "accel_world")


@dataclass(frozen=True, slots=True)
class PointReference:
    """Desired trajectory ξ_d(t) of a point in Rⁿ, world frame [m, m/s, m/s²]."""

    position_world: np.ndarray
    velocity_world: np.ndarray
    accel_world: np.ndarray

    def __post_init__(self) -> None:
        _check_same_shape(self, "position_world", "velocity_world", "accel_world")


@dataclass(frozen=True, slots=True)
class TaskDynamics:
    """Task-space dynamics at the interaction frame, as supplied by a platform (seed 000).

    The plant obeys Λ V̇ + μ + γ = W_act + W_ext, with V the body twist at the interaction frame,
    W_act the actuator wrench and W_ext the environment's wrench, all in that frame:

    Attributes:
        inertia: Λ, symmetric positive definite [kg, kg·m, kg·m²].
        bias_wrench: μ = η(q, V) V, Coriolis and centrifugal wrench [N, N·m].
        gravity_wrench: γ, the wrench gravity demands of the actuators to hold still [N, N·m].
    """

    inertia: np.ndarray
    bias_wrench: np.ndarray
    gravity_wrench: np.ndarray

    def __post_init__(self) -> None:
        try:
            n = self.bias_wrench.shape[0]
            ok = self.bias_wrench.shape == self.gravity_wrench.shape == (n,) and self.inertia.shape == (n, n)
        except (AttributeError, IndexError):
            ok = False
        if not ok:
            shapes = [getattr(a, "shape", type(a).__name__) for a in (self.inertia, self.bias_wrench, self.gravity_wrench)]
            raise ShapeError(f"TaskDynamics must be inertia (n, n), bias_wrench (n,), gravity_wrench (n,) arrays, got {shapes}")

    @classmethod
    def trusted(cls, inertia: np.ndarray, bias_wrench: np.ndarray, gravity_wrench: np.ndarray) -> TaskDynamics:
        """Build without the shape check, for platforms whose arrays are right by construction
        (the per-tick path); everything else should use the checked constructor."""
        dynamics = _new(cls)
        set_inertia, set_bias, set_gravity = _TASK_DYNAMICS_SETTERS
        set_inertia(dynamics, inertia)
        set_bias(dynamics, bias_wrench)
        set_gravity(dynamics, gravity_wrench)
        return dynamics

    @classmethod
    def free(cls, inertia: np.ndarray) -> TaskDynamics:
        """A plant with inertia Λ and no bias or gravity (a point mass or body in free space)."""
        n = inertia.shape[0]
        return cls(inertia, np.zeros(n), np.zeros(n))


_new = object.__new__
_TOOL_STATE_SETTERS = _slot_setters(ToolState, "T_world_tool", "twist_tool", "wrench_ext_tool", "accel_tool")
_POSE_REFERENCE_SETTERS = _slot_setters(PoseReference, "T_world_desired", "twist_desired", "accel_desired", "is_static", "is_plausible")
_TASK_DYNAMICS_SETTERS = _slot_setters(TaskDynamics, "inertia", "bias_wrench", "gravity_wrench")


class Limited(enum.Flag):
    """Which output limit acted on a command."""

    NONE = 0
    FORCE = enum.auto()
    TORQUE = enum.auto()
    POWER = enum.auto()
    LINEAR_SPEED = enum.auto()
    ANGULAR_SPEED = enum.auto()
    TORQUE_RATE = enum.auto()


class Fault(enum.Enum):
    """Why a law fell back to its safe action this tick (``NONE`` when it did not)."""

    NONE = "none"
    INVALID_MEASUREMENT = "invalid-measurement"
    NONFINITE_RESULT = "nonfinite-result"


_NO_FAULT, _NOT_LIMITED = Fault.NONE, Limited.NONE  # module constants for the per-tick path (an enum member's lookup costs more)


class WrenchCommand(NamedTuple):
    """A wrench for the platform to realise (an immutable record; a NamedTuple for speed).

    Attributes:
        wrench: the actuator wrench, in the law's interaction frame (tool frame for the SE(3)
            laws, about the tool origin; world frame for the point laws) [N, N·m].
        limited: the output limits that acted.
        fault: why the safe action was taken, if it was.
    """

    wrench: np.ndarray
    limited: Limited = Limited.NONE
    fault: Fault = Fault.NONE



class LawStep(Protocol):
    """A wrench-level law bound to its reference, as a platform controller steps it.

    (tool state, task dynamics at the tool) → the actuator wrench about the tool origin, in the
    tool frame; e.g. ``lambda tool, dynamics: law.step(tool, reference, dynamics)``.
    """

    def __call__(self, tool: ToolState, dynamics: TaskDynamics, /) -> WrenchCommand: ...

class TorqueCommand(NamedTuple):
    """Joint torques for the platform to apply (an immutable record).

    Attributes:
        torque: one entry per joint [N·m or N].
        limited: the output limits that acted.
        fault: why the safe action was taken, if it was.
    """

    torque: np.ndarray
    limited: Limited = Limited.NONE
    fault: Fault = Fault.NONE


@dataclass(frozen=True, slots=True)
class JointState:
    """Measured joint positions [rad] and velocities [rad/s]."""

    position: np.ndarray
    velocity: np.ndarray

    def __post_init__(self) -> None:
        _check_same_shape(self, "position", "velocity")


@dataclass(frozen=True, slots=True)
class JointReference:
    """Desired joint trajectory q_d, q̇_d, q̈_d [rad, rad/s, rad/s²]."""

    position: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray

    def __post_init__(self) -> None:
        _check_same_shape(self, "position", "velocity", "accel")


@dataclass(frozen=True, slots=True)
class JointDynamics:
    """A model of M(q) q̈ + c(q, q̇) + g(q) = τ (seed 003 eq. (7.1)), as a platform computes it.

    Attributes:
        mass_matrix: M(q) [kg·m²].
        bias_torque: c(q, q̇) = C(q, q̇) q̇ + F(q, q̇), Coriolis, centrifugal and friction [N·m].
        gravity_torque: g(q) [N·m].
    """

    mass_matrix: np.ndarray
    bias_torque: np.ndarray
    gravity_torque: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.bias_torque)[0] if np.ndim(self.bias_torque) == 1 else -1
        _check_shape("bias_torque", self.bias_torque, (n,))
        _check_shape("gravity_torque", self.gravity_torque, (n,))
        _check_shape("mass_matrix", self.mass_matrix, (n, n))


@dataclass(slots=True)
class Diagnostics:
    """Counters a law keeps while it runs: how often each safe action and limit acted."""

    steps: int = 0
    invalid_measurements: int = 0
    nonfinite_results: int = 0
    limited_steps: int = 0
    counts_by_limit: dict[str, int] = field(default_factory=dict)

    def record(self, limited: Limited, fault: Fault) -> None:
        """Count one step's outcome."""
        self.steps += 1
        if fault is _NO_FAULT and limited is _NOT_LIMITED:
            return
        if fault is Fault.INVALID_MEASUREMENT:
            self.invalid_measurements += 1
        elif fault is Fault.NONFINITE_RESULT:
            self.nonfinite_results += 1
        if limited:
            self.limited_steps += 1
            for flag in Limited:
                if flag and flag in limited:
                    self.counts_by_limit[flag.name.lower()] = self.counts_by_limit.get(flag.name.lower(), 0) + 1
