"""One controller tick of the arm, for either actuation interface, with no plant attached.

The same objects run in-process (the MuJoCo scenarios) and in a controller process on another
machine (``interact controller``): a measured :class:`~platforms.arm.model.ArmState` goes in,
a command for one of the arm's two interfaces comes out.

* :class:`ArmTorqueController`: the torque interface. Task space at the tool (Λ, μ, γ), a
  wrench-level law from the core, then :class:`~platforms.arm.actuation.TorqueMap`.
* :class:`ArmNullSpaceController`: the torque interface for seed 004's redundancy laws: a 3-D
  tool-position task, its task/null-space decomposition, then the law's torques.
* :class:`ArmAdmittanceController`: the embedded position servo (seed 001: admittance is the law
  for an arm whose servo the controller cannot bypass). F/T wrench → the core's
  :class:`~interaction.admittance.SpatialAdmittance` (compliant frame Σ_t) → resolved-rate
  inverse kinematics → joint references (q_r, q̇_r, q̈_r) for the servo.

Safe action on a non-finite joint state: the torque controller repeats its last torque
(``TorqueMap.hold``), the admittance controller repeats its last joint reference with zero
velocity and acceleration (the servo then holds position); both flag ``INVALID_MEASUREMENT``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from interaction.admittance import SpatialAdmittance
from interaction.errors import ConfigurationError
from interaction.gains import ImpedanceGains
from interaction.impedance import TICK_NOT_PLAUSIBLE, TICK_OK, BoundSpatialImpedance, SpatialImpedance
from interaction.multi_priority import MultiPriorityImpedance, ProjectedNullSpaceImpedance
from interaction.types import Fault, JointState, LawStep, Limited, PointReference, PoseReference, ToolState, TorqueCommand
from interaction.validation import all_plausible
from platforms.arm.actuation import TorqueMap
from platforms.arm.impedance_tick import LAW_NONFINITE, impedance_torque_tick
from platforms.arm.inverse_kinematics import ResolvedRate, scaled_within
from platforms.arm.kernels import TICK_ROWS
from platforms.arm.model import ArmModel, ArmState
from platforms.arm.null_space import ArmNullSpace
from platforms.arm.task_space import ArmTaskSpace


class ServoReference(NamedTuple):
    """Joint references for the embedded position servo (as UR's servoj) [rad, rad/s, rad/s²]."""

    position: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray
    fault: Fault = Fault.NONE


class ArmTorqueController:
    """Measured joint state and F/T → limited joint torques, through a wrench-level law.

    Args:
        model: the arm model.
        law_step: the law and its reference (see :class:`~interaction.types.LawStep`).
        period: control period [s] (the torque-rate limit acts per period).
        joint_accel: pass the measured q̈ on to the tool state (the joint-dynamics formulation).

    A ``law_step`` that is a :class:`~interaction.impedance.BoundSpatialImpedance` with a fixed
    reference at rest, whose law compiles (:attr:`~interaction.impedance.SpatialImpedance.compiled_gains`),
    runs each tick in one compiled call (:mod:`platforms.arm.impedance_tick`), with the same results;
    every other law, and that one near a half-turn error, takes the general path.
    """

    interface = "torque"

    def __init__(self, model: ArmModel, law_step: LawStep, *, period: float, joint_accel: bool = False) -> None:
        self.task = ArmTaskSpace(model)
        self.torque_map = TorqueMap(self.task, period=period)
        self.law_step = law_step
        self.joint_accel = joint_accel
        self._last_state: ToolState | None = None
        self._last_wrench_ext: np.ndarray | None = None  # a fused tick's; its ToolState is built when read
        fusable = None if joint_accel else _fusable(law_step)
        self._fused_law = fusable
        if fusable is not None:  # what the compiled tick takes that stays as built
            law, reference = fusable
            task, torque_map = self.task, self.torque_map
            self._fused_constants = (task.chain, task.condition_limit, law.formulation_code, reference.T_world_desired.homogeneous, law.compiled_gains, _ZERO6)
            self._fused_limits = (torque_map.lower, torque_map.upper, torque_map.step_limit)

    @property
    def last_state(self) -> ToolState | None:
        """The tool state of the last valid tick."""
        if self._last_wrench_ext is not None:
            self._last_state = ToolState.trusted(self.task.T_world_tool, self.task.twist_tool, self._last_wrench_ext)
            self._last_wrench_ext = None
        return self._last_state

    def step(self, measured: ArmState) -> TorqueCommand:
        """One tick: τ for the coming period."""
        if self._fused_law is not None:
            return self._fused_step(measured)
        if not self.task.update(measured.position, measured.velocity):
            return self.torque_map.hold()
        return self._law_torques(measured, self.law_step)

    def _law_torques(self, measured: ArmState, law_step: LawStep) -> TorqueCommand:
        """The general path after a valid update: the tool state, the law in Python, the torque map."""
        tool = self.task.tool_state(measured.wrench_ext_tool, measured.acceleration if self.joint_accel else None)
        self._last_state, self._last_wrench_ext = tool, None
        return self.torque_map.torques(law_step(tool, self.task.dynamics), measured.velocity)

    def _fused_step(self, measured: ArmState) -> TorqueCommand:
        """The tick in one compiled call (:func:`~platforms.arm.impedance_tick.impedance_torque_tick`);
        what it does not take (a state of the wrong shape, a half-turn error) goes the general way."""
        position, velocity, wrench_ext = measured.position, measured.velocity, measured.wrench_ext_tool
        task, torque_map = self.task, self.torque_map
        if position.shape != _JOINTS or not isinstance(wrench_ext, np.ndarray):  # ArmState has checked q̇'s shape against q's, and the wrench's
            if not task.update(position, velocity):  # raises ShapeError on q, q̇; tool_state on the wrench
                return torque_map.hold()
            return self._law_torques(measured, self.law_step)
        law = self._fused_law[0]
        previous = torque_map.last_torque
        terms, wrench, torque = np.empty((TICK_ROWS, 6)), np.empty(6), np.empty(6)
        status, damped, law_status, finite, torque_acted, rate_acted = impedance_torque_tick(
            *self._fused_constants, position, velocity, wrench_ext, law.held_wrench,
            _ZERO6_WRITABLE if previous is None else previous, previous is not None, *self._fused_limits, terms, wrench, torque,
        )  # fmt: skip
        if not task.adopt(status, damped, terms, position):
            return torque_map.hold()
        if law_status == TICK_OK:
            law.accept(wrench)
            limited, fault = _NOT_LIMITED, _NO_FAULT
        elif law_status == TICK_NOT_PLAUSIBLE or law_status == LAW_NONFINITE:
            command = law.hold(Fault.INVALID_MEASUREMENT if law_status == TICK_NOT_PLAUSIBLE else Fault.NONFINITE_RESULT, task.twist_tool)
            limited, fault = command.limited, command.fault
        else:  # within the geodesic kernel's margin of a half turn: the law's own Pinocchio log
            return self._law_torques(measured, self.law_step)
        self._last_wrench_ext = wrench_ext
        return torque_map.finish(torque, limited, fault, finite, torque_acted, rate_acted)


_JOINTS = (6,)
_NOT_LIMITED, _NO_FAULT = Limited.NONE, Fault.NONE
_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)
_ZERO6_WRITABLE = np.zeros(6)  # the kernel's unread "previous" before the first torque


def _fusable(law_step: LawStep) -> tuple[SpatialImpedance, PoseReference] | None:
    """(law, reference) when ``law_step`` can run as one compiled tick (see :class:`ArmTorqueController`)."""
    if not isinstance(law_step, BoundSpatialImpedance) or law_step.law.compiled_gains is None:
        return None
    reference = law_step.reference
    if not isinstance(reference, PoseReference) or not reference.is_static or not reference.is_plausible:
        return None
    return law_step.law, reference


class ArmNullSpaceController:
    """Measured joint state → joint torques through a redundancy law of seed 004.

    Args:
        model: the arm model.
        law: :class:`~interaction.multi_priority.MultiPriorityImpedance` or the comparison
            :class:`~interaction.multi_priority.ProjectedNullSpaceImpedance`.
        q0: the configuration the null-space basis is chosen at (the start).

    A non-finite joint state reaches the law with the last valid decomposition; the law then
    holds its last torque (flagged ``INVALID_MEASUREMENT``).
    """

    interface = "torque"

    def __init__(self, model: ArmModel, law: MultiPriorityImpedance | ProjectedNullSpaceImpedance, q0: np.ndarray) -> None:
        self.null_space = ArmNullSpace(model, q0)
        self.law = law

    def step(self, measured: ArmState, reference: PointReference) -> TorqueCommand:
        """One tick: τ for the coming period, the tool tip tracking ``reference`` (world)."""
        if all_plausible(measured.position, measured.velocity):
            self.null_space.update(measured.position, measured.velocity)
        return self.law.step(self.null_space.task_state(), JointState(measured.position, measured.velocity), reference, self.null_space.dynamics)


class ArmAdmittanceController:
    """Measured joint state and F/T → joint references for the embedded servo (seed 000/001).

    Args:
        model: the arm model.
        gains: the admittance's 𝔐, 𝔅, 𝔎 (tool frame, translation first).
        reference: the rest pose Σ_d the admittance springs back to (and its motion).
        q0: the joint position the resolved-rate reference starts from (the measured one, so the
            first reference is where the arm is: a bumpless start).
        period: control period [s].
        actuation_delay: τ [s], how long after its state a reference is applied (a networked
            plant's contract: d periods, :mod:`sims.servers.plant_server`). The reference is
            predicted over τ from its own motion at constant acceleration,
            q_r(t + τ) = q_r + q̇_r τ + ½ q̈_r τ², q̇_r(t + τ) = q̇_r + q̈_r τ, so the servo tracks the
            admittance's present instead of its past; the predicted q̇_r is kept within the inner
            loop's speed limit as q̇_r is (:class:`~platforms.arm.inverse_kinematics.ResolvedRate`).

    Raises:
        ConfigurationError: ``actuation_delay`` not finite, negative, or over 1 s.
    """

    interface = "servo"

    def __init__(self, model: ArmModel, gains: ImpedanceGains, reference: PoseReference, q0: np.ndarray, *, period: float, actuation_delay: float = 0.0) -> None:
        if not (math.isfinite(actuation_delay) and 0.0 <= actuation_delay <= 1.0):
            raise ConfigurationError(f"actuation_delay must be in [0, 1] s, got {actuation_delay!r}")
        self.task = ArmTaskSpace(model)
        self.admittance = SpatialAdmittance(gains, period=period)
        self.inner = ResolvedRate(model, q0, period=period)
        self.reference = reference
        self.actuation_delay = float(actuation_delay)
        self._zero = np.zeros(model.nv)

    def step(self, measured: ArmState) -> ServoReference:
        """One tick: the joint reference for the instant it will be applied (now + ``actuation_delay``)."""
        if not self.task.update_kinematics(measured.position, measured.velocity):
            return ServoReference(self.inner.position.copy(), self._zero, self._zero, Fault.INVALID_MEASUREMENT)
        compliant = self.admittance.step(self.task.tool_state(measured.wrench_ext_tool), self.reference)
        position, velocity, accel = self.inner.step(compliant.reference)
        tau = self.actuation_delay
        if tau > 0.0:
            position, velocity = position + tau * velocity + 0.5 * tau * tau * accel, scaled_within(velocity + tau * accel, self.inner.speed_limit)
        return ServoReference(position, velocity, accel, compliant.fault)
