"""The laws ``interact controller`` runs on the arm, with the in-process scenarios' gains.

Each factory builds a platform controller from the first measured state so that its first
command is the one that keeps the arm where it is: a controller that starts, or restarts, on a
running plant is bumpless, also when the arm is pushed or loaded.

* admittance: Σ_d = T(q₀), the resolved-rate reference starts at q₀.
* impedance: Σ_d = T(q₀) exp(−𝔎⁻¹ W_ext): the spring already balances the measured wrench
  (at rest the law's equilibrium is 𝔎 e = W_ext, e = log(Σ_d⁻¹ T)), and the torque-rate limit
  starts from the torque the arm applies now.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from interaction import PoseReference, SpatialImpedance
from platforms.arm.controllers import ArmAdmittanceController, ArmTorqueController
from platforms.arm.model import ArmState
from platforms.arm.task_space import ArmTaskSpace
from sims.scenarios.arm import ADMITTANCE_GAINS, IMPEDANCE_GAINS, SAFETY_LIMITS, arm_model


def tool_pose(position: np.ndarray) -> pin.SE3:
    """T_world_tool at the joint position (Pinocchio, the controller's own model)."""
    task = ArmTaskSpace(arm_model())
    task.update(position, np.zeros_like(position))
    return task.T_world_tool


def admittance(first: ArmState, period: float) -> ArmAdmittanceController:
    """Seed 000/001 hand guiding through the embedded servo (the arm-admittance gains)."""
    return ArmAdmittanceController(arm_model(), ADMITTANCE_GAINS, PoseReference(tool_pose(first.position)), first.position, period=period)


def impedance(first: ArmState, period: float) -> ArmTorqueController:
    """Seed 000's 6-D impedance with full task-dynamics compensation (the arm-impedance gains)."""
    law = SpatialImpedance(IMPEDANCE_GAINS, limits=SAFETY_LIMITS)
    balance = np.linalg.solve(IMPEDANCE_GAINS.stiffness, first.wrench_ext_tool)
    reference = PoseReference(tool_pose(first.position) * pin.exp6(-balance))
    controller = ArmTorqueController(arm_model(), lambda tool, dynamics: law.step(tool, reference, dynamics), period=period)
    controller.torque_map.reset(first.applied_torque)
    return controller


LAWS = {"admittance": admittance, "impedance": impedance}

GAINS = {"admittance": ADMITTANCE_GAINS, "impedance": IMPEDANCE_GAINS}


def params(law: str) -> dict:
    """What the controller's ``params`` queryable answers."""
    gains = GAINS[law]
    return {
        "law": law,
        "interface": "servo" if law == "admittance" else "torque",
        "inertia": gains.inertia.tolist(),
        "damping": gains.damping.tolist(),
        "stiffness": gains.stiffness.tolist(),
        "frame": "tool (tip), translation first",
    }
