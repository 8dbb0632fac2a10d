"""Inverse kinematics for the arm's tool frame: a pose solver and the resolved-rate inner loop.

Both use the damped least-squares inverse J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ of the tool-frame (LOCAL)
Jacobian, so they stay bounded through singularities.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError
from interaction.types import PoseReference
from platforms.arm.model import ArmModel


def damped_pseudo_inverse(jacobian: np.ndarray, damping: float) -> np.ndarray:
    """Jᵀ (J Jᵀ + λ² I)⁻¹ (Nakamura & Hanafusa's damped least squares)."""
    return jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + damping**2 * np.eye(jacobian.shape[0]))


def solve_pose(model: ArmModel, T_world_target: pin.SE3, q0: np.ndarray, *, tolerance: float = 1e-10, max_iterations: int = 200, damping: float = 1e-6) -> np.ndarray:
    """Joint positions that put the tool frame at ``T_world_target``, starting from ``q0``.

    Raises:
        ConfigurationError: if the pose is not reached within ``max_iterations``.
    """
    pmodel = model.pinocchio
    data = pmodel.createData()
    q = np.array(q0, dtype=float)
    fid = model.tool_frame_id
    for _ in range(max_iterations):
        pin.framesForwardKinematics(pmodel, data, q)
        error = pin.log6(data.oMf[fid].actInv(T_world_target)).vector
        if np.linalg.norm(error) < tolerance:
            return q
        jacobian = pin.computeFrameJacobian(pmodel, data, q, fid, pin.LOCAL)
        q = pin.integrate(pmodel, q, damped_pseudo_inverse(jacobian, damping) @ error)
    raise ConfigurationError(f"IK did not reach the target within {max_iterations} iterations (residual {np.linalg.norm(error):.2e})")


class ResolvedRate:
    """Turns a compliant reference Σ_t into a joint reference for a position servo.

    Kinematic and decoupled from the measured state, as a trajectory sent to UR's servoj:
    with q_r the joint reference and T(q_r) its tool pose,
    q̇_r = J⁺(q_r) (V_t' + K e),  e = log(T(q_r)⁻¹ T_t),  V_t' = Ad_{exp(e)} V_t,  q_r += q̇_r h,
    and q̈_r = J⁺(q_r)(V̇_t − J̇ q̇_r) as feed-forward (seed 002, θ̈_d = J†(ẍ_d − J̇ θ̇)).

    Args:
        model: the arm model.
        q0: initial joint reference [rad].
        period: h [s].
        gain: K, the drift-correction gain [1/s] (well below 1/h).
        damping: λ of the damped pseudo-inverse.
    """

    def __init__(self, model: ArmModel, q0: np.ndarray, *, period: float, gain: float = 50.0, damping: float = 1e-3) -> None:
        if not (0 < gain * period < 1):
            raise ConfigurationError(f"gain × period must be in (0, 1), got {gain * period}")
        self.model = model
        self._data = model.pinocchio.createData()
        self.period = float(period)
        self.gain = float(gain)
        self.damping = float(damping)
        self.position = np.array(q0, dtype=float)
        self.velocity = np.zeros(model.nv)
        self._zero = np.zeros(model.nv)

    def step(self, reference: PoseReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the joint reference toward Σ_t; returns (q_r, q̇_r, q̈_r)."""
        pmodel, data, fid = self.model.pinocchio, self._data, self.model.tool_frame_id
        pin.forwardKinematics(pmodel, data, self.position, self.velocity, self._zero)
        pin.updateFramePlacement(pmodel, data, fid)
        jacobian = pin.computeFrameJacobian(pmodel, data, self.position, fid, pin.LOCAL)
        inverse = damped_pseudo_inverse(jacobian, self.damping)
        H = data.oMf[fid].actInv(reference.T_world_desired)  # Σ_t in the reference tool frame
        error = pin.log6(H).vector
        velocity = inverse @ (H.act(pin.Motion(reference.twist_desired)).vector + self.gain * error)
        accel_bias = pin.getFrameAcceleration(pmodel, data, fid, pin.LOCAL).vector
        accel = inverse @ (H.act(pin.Motion(reference.accel_desired)).vector - accel_bias)
        self.position = pin.integrate(pmodel, self.position, velocity * self.period)
        self.velocity = velocity
        return self.position.copy(), velocity, accel
