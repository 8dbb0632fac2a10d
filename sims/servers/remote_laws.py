"""The laws ``interact controller`` runs on a remote plant, with the in-process scenarios' gains.

Each factory builds a platform controller from the first measured state so that its first
command is the one that keeps the plant where it is: a controller that starts, or restarts, on a
running plant is bumpless, also when it is pushed or loaded.

* admittance (arm only, servo interface): Σ_d = T(q₀), the resolved-rate reference starts at q₀.
* impedance (arm: torque interface; hexarotor: body wrench): Σ_d = T₀ exp(−𝔎⁻¹ W_ext), the
  spring already balancing the measured wrench (at rest the law's equilibrium is 𝔎 e = W_ext,
  e = log(Σ_d⁻¹ T)); on the arm the torque-rate limit starts from the torque it applies now.

Each factory returns a :class:`RemoteLaw`: the platform controller with its params (law,
interface, gains, frame), a :class:`~links.zenoh.controller.PlatformController`.
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin

from interaction import Formulation, ImpedanceGains, PoseReference, SpatialImpedance
from interaction.errors import ConfigurationError
from links.zenoh.controller import ControllerParams, MeasuredState, PlatformCommand
from platforms.arm.controllers import ArmAdmittanceController, ArmTorqueController
from platforms.arm.model import ArmState
from platforms.hexarotor.controllers import BodyState, HexWrenchController
from sims.rigs.arm import arm_model, tool_pose
from sims.rigs.hexarotor import vehicle
from sims.rigs.stiff_press import press_law, press_move
from sims.rigs.tunings import ARM_ADMITTANCE_GAINS, ARM_IMPEDANCE_GAINS, ARM_SAFETY_LIMITS, HEX_IMPEDANCE_GAINS


def _balanced(T_world_tool: pin.SE3, gains: ImpedanceGains, wrench_ext_tool: np.ndarray) -> PoseReference:
    """Σ_d whose spring balances the measured wrench at the current pose."""
    return PoseReference(T_world_tool * pin.exp6(-np.linalg.solve(gains.stiffness, wrench_ext_tool)))


class LawNotForPlatform(ConfigurationError):
    """A law asked of a plant whose platform cannot run it.

    Attributes:
        law: the law asked for.
        measured: the plant's first measured state (its type says the platform).
    """

    def __init__(self, law: str, measured: MeasuredState, *, expected: str, hint: str) -> None:
        self.law, self.measured = law, measured
        super().__init__(f"{law} runs on {expected}, got a {type(measured).__name__}; {hint}")


ARM_TOOL_FRAME = "arm tool tip, translation first"
HEX_TOOL_FRAME = "hexarotor probe tip, translation first"


class RemoteLaw:
    """A platform controller and the law it runs: what ``interact controller`` steps and describes.

    Args:
        controller: the arm's or the hexarotor's platform controller (its ``interface`` is reported).
        law: the law's name, as ``--law`` gives it.
        gains: the law's 𝔐, 𝔅, 𝔎.
        frame: where the gains act, in words.
    """

    def __init__(self, controller: ArmTorqueController | ArmAdmittanceController | HexWrenchController, law: str, gains: ImpedanceGains, frame: str) -> None:
        self.controller = controller
        self._params = ControllerParams(law, controller.interface, gains, frame)

    def step(self, measured: MeasuredState) -> PlatformCommand:
        return self.controller.step(measured)

    def params(self) -> ControllerParams:
        return self._params


def admittance(first: MeasuredState, period: float, actuation_delay: float = 0.0) -> RemoteLaw:
    """Seed 000/001 hand guiding through the arm's embedded servo (the arm-admittance gains); its
    reference predicted over the plant's actuation delay."""
    if not isinstance(first, ArmState):
        raise LawNotForPlatform("admittance", first, expected="the arm's servo interface (an ArmState)", hint="a vehicle takes --law impedance")
    controller = ArmAdmittanceController(
        arm_model(), ARM_ADMITTANCE_GAINS, PoseReference(tool_pose(first.position)), first.position, period=period, actuation_delay=actuation_delay
    )
    return RemoteLaw(controller, "admittance", ARM_ADMITTANCE_GAINS, ARM_TOOL_FRAME)


def impedance(first: MeasuredState, period: float, actuation_delay: float = 0.0) -> RemoteLaw:
    """Seed 000's 6-D impedance with full task-dynamics compensation, holding the current pose.
    The actuation delay is not predicted over: the law acts on the measured state."""
    if isinstance(first, BodyState):
        body = vehicle().body
        law = SpatialImpedance(HEX_IMPEDANCE_GAINS, formulation=Formulation.TASK_DYNAMICS)  # the allocation is the limit
        reference = _balanced(first.T_world_body * body.T_body_tool, HEX_IMPEDANCE_GAINS, first.wrench_ext_tool)
        controller = HexWrenchController(body, lambda tool, dynamics: law.step(tool, reference, dynamics))
        return RemoteLaw(controller, "impedance", HEX_IMPEDANCE_GAINS, HEX_TOOL_FRAME)
    law = SpatialImpedance(ARM_IMPEDANCE_GAINS, limits=ARM_SAFETY_LIMITS)
    reference = _balanced(tool_pose(first.position), ARM_IMPEDANCE_GAINS, first.wrench_ext_tool)
    controller = ArmTorqueController(arm_model(), lambda tool, dynamics: law.step(tool, reference, dynamics), period=period)
    controller.torque_map.reset(first.applied_torque)
    return RemoteLaw(controller, "impedance", ARM_IMPEDANCE_GAINS, ARM_TOOL_FRAME)


def press(first: MeasuredState, period: float, actuation_delay: float = 0.0) -> RemoteLaw:
    """The stiff press (:mod:`sims.rigs.stiff_press`): Σ_d moved 1 cm down from the current pose over
    0.5 s, on the law's own clock (one period per state, as the plant's). The delay is not predicted
    over: it is the delay whose effect the press shows."""
    if not isinstance(first, ArmState):
        raise LawNotForPlatform("press", first, expected="the arm's torque interface (an ArmState)", hint="a vehicle takes --law impedance")
    move, law, ticks = press_move(tool_pose(first.position)), press_law(), itertools.count()
    controller = ArmTorqueController(arm_model(), lambda tool, dynamics: law.step(tool, move.reference(next(ticks) * period), dynamics), period=period)
    controller.torque_map.reset(first.applied_torque)
    return RemoteLaw(controller, "press", law.gains, ARM_TOOL_FRAME)


LAWS = {"admittance": admittance, "impedance": impedance, "press": press}
