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
from interaction.multi_priority import MultiPriorityImpedance, ProjectedNullSpaceImpedance
from interaction.types import Fault, JointState, LawStep, PointReference, PoseReference, ToolState, TorqueCommand
from interaction.validation import all_plausible
from platforms.arm.actuation import TorqueMap
from platforms.arm.inverse_kinematics import ResolvedRate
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
    """

    interface = "torque"

    def __init__(self, model: ArmModel, law_step: LawStep, *, period: float, joint_accel: bool = False) -> None:
        self.task = ArmTaskSpace(model)
        self.torque_map = TorqueMap(self.task, period=period)
        self.law_step = law_step
        self.joint_accel = joint_accel
        self.last_state: ToolState | None = None
        """The tool state of the last valid tick."""

    def step(self, measured: ArmState) -> TorqueCommand:
        """One tick: τ for the coming period."""
        if not self.task.update(measured.position, measured.velocity):
            return self.torque_map.hold()
        tool = self.task.tool_state(measured.wrench_ext_tool, measured.acceleration if self.joint_accel else None)
        self.last_state = tool
        return self.torque_map.torques(self.law_step(tool, self.task.dynamics), measured.velocity)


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
            admittance's present instead of its past.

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
            position, velocity = position + tau * velocity + 0.5 * tau * tau * accel, velocity + tau * accel
        return ServoReference(position, velocity, accel, compliant.fault)
