"""The arm as a redundant manipulator: a 3-D tool-position task, three redundant DoF (seed 004).

Evaluates, from the Pinocchio model, everything :class:`~interaction.redundancy.DecoupledDynamics`
needs at (q, q̇): M, the Coriolis matrix C (Ṁ = C + Cᵀ), c = C q̇ + D q̇ (D the joint damping
MuJoCo applies), g, and the tool tip's position Jacobian J = ∂p/∂q in world axes with its
derivative J̇ (Pinocchio LOCAL_WORLD_ALIGNED, linear rows; checked against finite differences).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from interaction.redundancy import DecoupledDynamics, NullSpaceBasis
from interaction.types import PointState
from platforms.arm.model import ArmModel


class ArmNullSpace:
    """Task position x = p_tool (world) and the decomposition of the arm's dynamics around it.

    Args:
        model: the arm model.
        q0: the configuration the null-space basis split is chosen at (best-conditioned J_a).
    """

    def __init__(self, model: ArmModel, q0: np.ndarray) -> None:
        self.model = model
        self._data = model.pinocchio.createData()
        self._frame = model.tool_frame_id
        self._damping = model.joint_damping
        pin.computeAllTerms(model.pinocchio, self._data, q0, np.zeros(model.nv))
        self._weight = -self._data.mass[0] * model.pinocchio.gravity.linear  # g(q) = J_comᵀ (−m g_world)
        pin.updateFramePlacement(model.pinocchio, self._data, self._frame)
        jacobian = pin.getFrameJacobian(model.pinocchio, self._data, self._frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        self.basis = NullSpaceBasis.best_conditioned(jacobian)
        self.dynamics = DecoupledDynamics(self.basis)
        self.update(q0, np.zeros(model.nv))

    def update(self, position: np.ndarray, velocity: np.ndarray) -> DecoupledDynamics:
        """Compute the decomposition at (q, q̇) (q, q̇ finite: the controller checks first)."""
        model, data, fid = self.model.pinocchio, self._data, self._frame
        pin.computeAllTerms(model, data, position, velocity)  # M (upper), nle, joint Jacobians, J_com
        pin.updateFramePlacement(model, data, fid)
        coriolis = pin.computeCoriolisMatrix(model, data, position, velocity).copy()
        pin.computeJointJacobiansTimeVariation(model, data, position, velocity)
        jacobian = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        jacobian_rate = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        gravity = data.Jcom.T.dot(self._weight)
        self.tool_position = data.oMf[fid].translation.copy()
        self.tool_velocity = jacobian.dot(velocity)
        nonlinear = data.nle + self._damping * velocity  # c + g, c with MuJoCo's joint damping
        return self.dynamics.update(data.M.copy(), coriolis, nonlinear, gravity, jacobian, jacobian_rate, velocity)

    def task_state(self) -> PointState:
        """x, ẋ of the tool tip (world) at the last update (no force: the laws do not read one)."""
        return PointState(self.tool_position, self.tool_velocity, np.zeros(3))
