"""Impedance control with task-space dynamics compensation (seed 000), in Rⁿ and on SE(3).

The platform supplies the task-space dynamics Λ V̇ + μ + γ = W_act + W_ext at the interaction
frame (:class:`~interaction.types.TaskDynamics`); the law returns the actuator wrench W_act that
renders the desired impedance 𝔐 q̈ + 𝔅 q̇ + 𝔎 q = W_ext (seed 000). Four formulations:

``TASK_DYNAMICS`` (full compensation, seed 000 main law; seed 001 eq. (8)–(9))
    q̈* = 𝔐⁻¹(W_ext − 𝔅 q̇ − 𝔎 q),   W_act = Λ (a_ff + q̈*) + μ + γ − W_ext.
    Seed 000 writes Λ V̇ − 𝔐 q̈ with measured accelerations; solving its closed loop for the
    acceleration gives this form, which needs the F/T wrench W_ext instead of an acceleration.
``JOINT_DYNAMICS`` (seed 000, alternative 1)
    W_act = Λ V̇ + μ + γ − (𝔐 q̈ + 𝔅 q̇ + 𝔎 q) with the *measured* V̇ and q̈ = V̇ − a_ff: the
    joint-dynamics compensation M θ̈ + c + g − Jᵀ(…) seen at the tool (Jᵀ maps one to the other
    for a square, regular J). Sampled, it feeds back the last measured acceleration: the loop
    a_k = (I − Λ⁻¹𝔐) a_{k−1} + … is stable only for 0 < Λ⁻¹𝔐 < 2I.
``NO_ACCELERATION`` (seed 000, alternative 2)
    W_act = Λ a_ff + μ + γ − (𝔅 q̇ + 𝔎 q): no acceleration or wrench feedback, so the plant's
    own inertia Λ stays apparent: Λ q̈ + 𝔅 q̇ + 𝔎 q = W_ext. (Λ a_ff is the feed-forward of the
    reference's acceleration, zero for regulation.)
``GRAVITY_ONLY`` (seed 000, alternative 3 = seed 001's compliance control, eq. (4))
    W_act = γ − (𝔅 q̇ + 𝔎 q): PD plus gravity compensation. At rest, 𝔎 q = W_ext, so against an
    environment spring the contact wrench is (I + K_env 𝔎⁻¹)⁻¹ K_env dx_rd (seed 001).

All laws end in :class:`~interaction.safe_output.SafeOutput`: limits, and on a measurement that
is not plausible (not finite, absurdly large, a rotation that is not one) or a non-finite result
the safe action of holding the last valid command (counted). The measured state and the
reference are checked on entry (``INVALID_MEASUREMENT``); the platform's dynamics are checked
through the result they enter (``NONFINITE_RESULT``).
"""

from __future__ import annotations

import enum
from collections.abc import Callable

import numba
import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError, ShapeError
from interaction.gains import ImpedanceGains
from interaction.geodesic_kernel import geodesic_wrench
from interaction.limits import NO_WRENCH_LIMITS, WrenchLimits
from interaction.pose_error import PoseErrorKind, Spring, make_spring
from interaction.safe_output import SafeOutput
from interaction.small_linalg import mv
from interaction.types import (
    Diagnostics,
    Fault,
    PointReference,
    PointState,
    PoseReference,
    TaskDynamics,
    ToolState,
    WrenchCommand,
)
from interaction.validation import all_plausible, plausible_pose_measurement

_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)


class Formulation(enum.Enum):
    """Seed 000's four impedance formulations (see the module docstring)."""

    TASK_DYNAMICS = "task-dynamics"
    JOINT_DYNAMICS = "joint-dynamics"
    NO_ACCELERATION = "no-acceleration"
    GRAVITY_ONLY = "gravity-only"


def impedance_wrench(
    formulation: Formulation,
    gains: ImpedanceGains,
    dynamics: TaskDynamics,
    *,
    restoring_wrench: np.ndarray,
    error_rate: np.ndarray,
    accel_feedforward: np.ndarray,
    wrench_ext: np.ndarray,
    accel_measured: np.ndarray | None,
) -> np.ndarray:
    """The actuator wrench of one formulation, all vectors in the interaction frame.

    Args:
        formulation: which of seed 000's laws.
        gains: 𝔐, 𝔅 (and 𝔎, already inside ``restoring_wrench``).
        dynamics: Λ, μ, γ of the plant at the interaction frame.
        restoring_wrench: the spring's wrench on the tool, −𝔎 q for small errors.
        error_rate: q̇ (the relative twist Ṽ on SE(3)).
        accel_feedforward: a_ff, the acceleration the plant has when q̈ = 0.
        wrench_ext: measured W_ext.
        accel_measured: measured V̇ (JOINT_DYNAMICS only).
    """
    accel = _NO_ACCEL[: error_rate.shape[0]] if accel_measured is None else accel_measured
    return _coded_wrench(_FORMULATION_CODES[formulation], gains, dynamics, restoring_wrench, error_rate, accel_feedforward, wrench_ext, accel)


def _coded_wrench(code, gains, dynamics, restoring_wrench, error_rate, accel_feedforward, wrench_ext, accel_measured):
    """:func:`impedance_wrench` with the formulation as its kernel code and every argument given (the per-tick path)."""
    return _formulation_wrench(
        code,
        gains.inertia,
        gains.inertia_inv,
        gains.damping,
        dynamics.inertia,
        dynamics.bias_wrench,
        dynamics.gravity_wrench,
        restoring_wrench,
        error_rate,
        accel_feedforward,
        wrench_ext,
        accel_measured,
    )


_FORMULATION_CODES = {Formulation.TASK_DYNAMICS: 0, Formulation.JOINT_DYNAMICS: 1, Formulation.NO_ACCELERATION: 2, Formulation.GRAVITY_ONLY: 3}
_NO_ACCEL = np.zeros(6)


@numba.njit(cache=True)
def _formulation_wrench(code, inertia, inertia_inv, damping, plant_inertia, bias, gravity, restoring, error_rate, accel_feedforward, wrench_ext, accel_measured):
    """The four formulations of the module docstring (compiled: a handful of n × n products)."""
    behaviour = restoring - mv(damping, error_rate)
    if code == 0:  # TASK_DYNAMICS
        return mv(plant_inertia, accel_feedforward + mv(inertia_inv, wrench_ext + behaviour)) + bias + gravity - wrench_ext
    if code == 1:  # JOINT_DYNAMICS
        return mv(plant_inertia, accel_measured) + bias + gravity - mv(inertia, accel_measured - accel_feedforward) + behaviour
    if code == 2:  # NO_ACCELERATION
        return mv(plant_inertia, accel_feedforward) + bias + gravity + behaviour
    return gravity + behaviour  # GRAVITY_ONLY


class _Impedance:
    def __init__(self, gains: ImpedanceGains, formulation: Formulation | str, limits: WrenchLimits | None, dimension: int) -> None:
        if gains.dimension != dimension:
            raise ShapeError(f"{type(self).__name__} needs {dimension}-D gains, got {gains.dimension}-D")
        self.gains = gains
        self.formulation = Formulation(formulation)
        self._formulation_code = _FORMULATION_CODES[self.formulation]
        self._output = SafeOutput(dimension, limits or NO_WRENCH_LIMITS, WrenchCommand)

    @property
    def diagnostics(self) -> Diagnostics:
        """Counts of steps, safe actions and limits acted."""
        return self._output.diagnostics

    def _check_dynamics(self, dynamics: TaskDynamics) -> None:
        n = self.gains.dimension
        if dynamics.inertia.shape != (n, n):
            raise ShapeError(f"dynamics must be {n}-D to match the gains, got inertia of shape {dynamics.inertia.shape}")

    def _accel_measured(self, accel: np.ndarray | None) -> np.ndarray | None:
        if self.formulation is Formulation.JOINT_DYNAMICS and accel is None:
            raise ConfigurationError("the joint-dynamics formulation feeds back the measured acceleration: the state must carry it")
        return accel


class PointImpedance(_Impedance):
    """Seed 000's point-mass impedance in Rⁿ with task-space compensation: q = ξ − ξ_d.

    ``step`` returns the actuator force in the world frame.
    """

    def __init__(
        self,
        gains: ImpedanceGains,
        *,
        formulation: Formulation | str = Formulation.TASK_DYNAMICS,
        limits: WrenchLimits | None = None,
    ) -> None:
        super().__init__(gains, formulation, limits, gains.dimension)

    def step(self, state: PointState, reference: PointReference, dynamics: TaskDynamics) -> WrenchCommand:
        """One tick: measured state, desired trajectory and plant dynamics in, force out."""
        self._check_dynamics(dynamics)
        n = self.gains.dimension
        if state.position_world.shape != (n,):
            raise ShapeError(f"state must be {n}-D to match the gains, got position_world of shape {state.position_world.shape}")
        if reference.position_world.shape != (n,):
            raise ShapeError(f"reference must be {n}-D to match the gains, got position_world of shape {reference.position_world.shape}")
        accel_measured = self._accel_measured(state.accel_world)
        measured = (state.position_world, state.velocity_world, state.force_ext_world, reference.position_world, reference.velocity_world, reference.accel_world)
        if accel_measured is not None:
            measured += (accel_measured,)
        if not all_plausible(*measured):
            return self._output.hold(Fault.INVALID_MEASUREMENT, state.velocity_world)
        error = state.position_world - reference.position_world
        force = impedance_wrench(
            self.formulation,
            self.gains,
            dynamics,
            restoring_wrench=-self.gains.stiffness.dot(error),
            error_rate=state.velocity_world - reference.velocity_world,
            accel_feedforward=reference.accel_world,
            wrench_ext=state.force_ext_world,
            accel_measured=accel_measured,
        )
        return self._output.finish(force, state.velocity_world)


class SpatialImpedance(_Impedance):
    """6-D impedance on SE(3), geometrically consistent (seed 000, "Desired impedance in 6D").

    With H = T_d⁻¹ T (tool in Σ_d), G = H⁻¹ and V_d' = Ad_G V_d the desired twist in the tool
    frame, the error rate is Ṽ = V − V_d' and the feed-forward acceleration is
    a_ff = Ad_G V̇_d − ad_V V_d' (the tool's V̇ when Ṽ̇ = 0). The spring is the chosen pose-error
    model's restoring wrench; inertia and damping act on Ṽ̇ and Ṽ in the tool frame. The law is
    left-invariant: moving the world frame changes nothing. ``step`` returns the actuator wrench
    about the tool origin, in the tool frame.
    """

    def __init__(
        self,
        gains: ImpedanceGains,
        *,
        formulation: Formulation | str = Formulation.TASK_DYNAMICS,
        pose_error: PoseErrorKind | str = PoseErrorKind.GEODESIC,
        limits: WrenchLimits | None = None,
    ) -> None:
        super().__init__(gains, formulation, limits, 6)
        self.spring: Spring = make_spring(pose_error, gains.stiffness)
        self._geodesic_gains: np.ndarray | None = None
        """(−𝔎, 𝔐, 𝔐⁻¹, 𝔅) stacked for the compiled tick (:func:`geodesic_impedance_tick`), while ``spring`` is the
        geodesic one built here (a law that swaps in its own spring, e.g. a scheduled one, takes the general path)."""
        self._compiled_spring = self.spring if self.spring.kind is PoseErrorKind.GEODESIC else None
        if self._compiled_spring is not None:
            self._geodesic_gains = np.ascontiguousarray(np.stack((-self.spring.stiffness, gains.inertia, gains.inertia_inv, gains.damping)))
            self._geodesic_gains.setflags(write=False)

    def bound(self, reference: PoseReference | Callable[[], PoseReference]) -> BoundSpatialImpedance:
        """This law bound to its reference (fixed, or asked for at every tick): a
        :class:`~interaction.types.LawStep` that a platform may run compiled (:attr:`compiled_gains`)."""
        return BoundSpatialImpedance(self, reference)

    @property
    def compiled_gains(self) -> np.ndarray | None:
        """(−𝔎, 𝔐, 𝔐⁻¹, 𝔅) stacked (read-only) for :func:`geodesic_impedance_tick`, when a caller may run
        this law's whole tick inside its own compiled call: this class itself (a subclass may step otherwise),
        the built-in geodesic spring, a formulation that reads no measured acceleration and no output
        limits (their clip is :meth:`finish`'s). None otherwise."""
        if type(self) is not SpatialImpedance or self.spring is not self._compiled_spring or self.formulation is Formulation.JOINT_DYNAMICS or self._output.limits != NO_WRENCH_LIMITS:
            return None
        return self._geodesic_gains

    @property
    def formulation_code(self) -> int:
        """The formulation's code in :func:`geodesic_impedance_tick`."""
        return self._formulation_code

    @property
    def held_wrench(self) -> np.ndarray:
        """The wrench the safe action repeats now (the last valid one, zero before it; read-only)."""
        return self._output.last

    def accept(self, wrench: np.ndarray) -> None:
        """End a tick that a caller computed with :func:`geodesic_impedance_tick` and found finite
        (with :attr:`compiled_gains`, which no limit changes): the held wrench and the counters, as
        :meth:`step` ends its own."""
        self._output.accept(wrench)

    def hold(self, fault: Fault, twist_tool: np.ndarray) -> WrenchCommand:
        """The safe action for a tick a caller found unusable (counted as :meth:`step` counts its own)."""
        return self._output.hold(fault, twist_tool)

    def step(self, state: ToolState, reference: PoseReference, dynamics: TaskDynamics) -> WrenchCommand:
        """One tick: measured tool state, desired pose/twist/acceleration, task dynamics in."""
        self._check_dynamics(dynamics)
        accel_measured = self._accel_measured(state.accel_tool)
        T = state.T_world_tool
        twist = state.twist_tool
        accel = _ZERO6 if accel_measured is None else accel_measured  # zeros: not measured (read by JOINT_DYNAMICS only)
        if not reference.is_plausible:
            return self._output.hold(Fault.INVALID_MEASUREMENT, twist)
        T_desired = reference.T_world_desired
        H = None
        if reference.is_static:
            error_rate, accel_feedforward = twist, _ZERO6
        else:
            H = T_desired.actInv(T)
            twist_desired_tool = H.actInv(pin.Motion(reference.twist_desired))  # Ad_G V_d, G = H⁻¹
            error_rate = twist - twist_desired_tool.vector
            accel_feedforward = (H.actInv(pin.Motion(reference.accel_desired)) - pin.Motion(twist).cross(twist_desired_tool)).vector
        if self.spring is self._compiled_spring:
            wrench = np.empty(6)
            status = geodesic_impedance_tick(
                self._formulation_code, T.homogeneous, T_desired.homogeneous, twist, state.wrench_ext_tool, accel, error_rate, accel_feedforward,
                self._geodesic_gains, dynamics.inertia, dynamics.bias_wrench, dynamics.gravity_wrench, wrench,
            )  # fmt: skip
            if status == TICK_OK:
                return self._output.finish(wrench, twist)
            if status == TICK_NOT_PLAUSIBLE:
                return self._output.hold(Fault.INVALID_MEASUREMENT, twist)
        elif not plausible_pose_measurement(T.rotation, T.translation, twist, state.wrench_ext_tool, accel):
            return self._output.hold(Fault.INVALID_MEASUREMENT, twist)
        if H is None:
            H = T_desired.actInv(T)
        wrench = _coded_wrench(self._formulation_code, self.gains, dynamics, self.spring.restoring_wrench(H), error_rate, accel_feedforward, state.wrench_ext_tool, accel)
        return self._output.finish(wrench, twist)


class BoundSpatialImpedance:
    """A :class:`SpatialImpedance` bound to its reference: the :class:`~interaction.types.LawStep`
    ``(tool, dynamics) → law.step(tool, reference, dynamics)``, with the reference fixed or asked for
    at every tick (a callable: a trajectory on the caller's clock).

    A platform that computes the task dynamics in compiled code may run the whole tick there
    (:attr:`SpatialImpedance.compiled_gains`, :meth:`current_reference`); calling it runs the law as is.
    """

    __slots__ = ("law", "reference")

    def __init__(self, law: SpatialImpedance, reference: PoseReference | Callable[[], PoseReference]) -> None:
        if not (isinstance(reference, PoseReference) or callable(reference)):
            raise ConfigurationError(f"reference must be a PoseReference or a callable returning one, got {type(reference).__name__}")
        self.law = law
        self.reference = reference

    def current_reference(self) -> PoseReference:
        """The reference of this tick (asks a callable once per call)."""
        reference = self.reference
        return reference if isinstance(reference, PoseReference) else reference()

    def __call__(self, tool: ToolState, dynamics: TaskDynamics, /) -> WrenchCommand:
        return self.law.step(tool, self.current_reference(), dynamics)


TICK_OK, TICK_NOT_PLAUSIBLE, TICK_HALF_TURN = 0, 1, 2
"""The status codes of :func:`geodesic_impedance_tick`."""


@numba.njit(cache=True)
def geodesic_impedance_tick(code, T_world_tool, T_world_desired, twist, wrench_ext, accel, error_rate, accel_feedforward, gains, plant_inertia, bias, gravity, out):
    """The geodesic 6-D law's tick in one compiled call, into ``out``, the poses as 4 × 4 homogeneous
    matrices: the measurement check
    (:func:`~interaction.validation.plausible_pose_measurement`), H = T_d⁻¹ T, the spring's
    −Jlog6(H)ᵀ 𝔎 log6(H) (:func:`~interaction.geodesic_kernel.geodesic_wrench`) and the formulation;
    ``gains`` stacks (−𝔎, 𝔐, 𝔐⁻¹, 𝔅). Returns 0 ok, 1 measurement not plausible, 2 H within the
    kernel's margin of a half turn (the caller then takes Pinocchio's log)."""
    R, p = T_world_tool[:3, :3], T_world_tool[:3, 3]
    R_desired, p_desired = T_world_desired[:3, :3], T_world_desired[:3, 3]
    if not plausible_pose_measurement(R, p, twist, wrench_ext, accel):
        return TICK_NOT_PLAUSIBLE
    R_H, p_H = np.empty((3, 3)), np.empty(3)
    for i in range(3):
        p_H[i] = R_desired[0, i] * (p[0] - p_desired[0]) + R_desired[1, i] * (p[1] - p_desired[1]) + R_desired[2, i] * (p[2] - p_desired[2])
        for j in range(3):
            R_H[i, j] = R_desired[0, i] * R[0, j] + R_desired[1, i] * R[1, j] + R_desired[2, i] * R[2, j]
    restoring = np.empty(6)
    if not geodesic_wrench(R_H, p_H, gains[0], restoring):
        return TICK_HALF_TURN
    wrench = _formulation_wrench(code, gains[1], gains[2], gains[3], plant_inertia, bias, gravity, restoring, error_rate, accel_feedforward, wrench_ext, accel)
    for i in range(6):  # a loop: a numba slice assignment costs more
        out[i] = wrench[i]
    return TICK_OK
