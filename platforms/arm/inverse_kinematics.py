"""Inverse kinematics for the arm's tool frame: a pose solver and the resolved-rate inner loop.

Both use the damped least-squares inverse J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ of the tool-frame (LOCAL)
Jacobian, so they stay bounded through singularities.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from interaction.errors import ConfigurationError
from interaction.types import PoseReference
from platforms.arm.model import JOINT_ACCEL_LIMIT, JOINT_SPEED_LIMIT, ArmModel


def damped_least_squares(jacobian: np.ndarray, rhs: np.ndarray, damping: float) -> np.ndarray:
    """Jᵀ (J Jᵀ + λ² I)⁻¹ rhs (Nakamura & Hanafusa's damped least squares), ``rhs`` a vector or
    one right-hand side per column; one Cholesky solve (J Jᵀ + λ² I is positive definite)."""
    gram = jacobian.dot(jacobian.T)
    gram.flat[:: gram.shape[0] + 1] += damping * damping
    _, solution, info = lapack.dposv(gram, rhs)
    if info != 0:
        raise ConfigurationError("J Jᵀ + λ² I is not positive definite (λ = 0 at a singularity, or a non-finite Jacobian)")
    return jacobian.T.dot(solution)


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
        q = pin.integrate(pmodel, q, damped_least_squares(jacobian, error, damping))
    raise ConfigurationError(f"IK did not reach the target within {max_iterations} iterations (residual {np.linalg.norm(error):.2e})")


def scaled_within(vector: np.ndarray, bound: float) -> np.ndarray:
    """``vector`` scaled down as a whole until no entry exceeds ``bound`` in magnitude (its direction kept).

    The scaled largest entry is ``bound`` to within rounding, which can land one ulp above it (about one
    scaling in sixteen at random): the result is clipped to ``bound`` too, so a plant that refuses what is over it
    never sees that ulp."""
    largest = float(np.max(np.abs(vector)))
    return np.clip(vector * (bound / largest), -bound, bound) if largest > bound else vector


class ResolvedRate:
    """Turns a compliant reference Σ_t into a joint reference for a position servo.

    Kinematic and decoupled from the measured state, as a trajectory sent to UR's servoj:
    with q_r the joint reference and T(q_r) its tool pose,
    q̇_r = J⁺(q_r) (V_t' + K e),  e = log(T(q_r)⁻¹ T_t),  V_t' = Ad_{exp(e)} V_t,  q_r += q̇_r h,
    and q̈_r = J⁺(q_r)(V̇_t − J̇ q̇_r) as feed-forward (seed 002, θ̈_d = J†(ẍ_d − J̇ θ̇)).
    Near a singularity J⁺ asks for joint rates no servo follows (hand guiding through the UR's
    wrist alignment, base and last wrist counter-rotating: 4.4 rad/s and 1,200 rad/s² seen), so q̇_r
    and q̈_r are each scaled down as a whole to the servo's limits (:func:`scaled_within`: the tool's
    direction of motion kept, its speed given up for those ticks; K e takes up the lag after).

    Args:
        model: the arm model.
        q0: initial joint reference [rad].
        period: h [s].
        gain: K, the drift-correction gain [1/s] (well below 1/h).
        damping: λ of the damped pseudo-inverse.
        speed_limit: the largest |q̇_r| of any joint [rad/s].
        accel_limit: the largest |q̈_r| of any joint [rad/s²].
    """

    def __init__(
        self, model: ArmModel, q0: np.ndarray, *, period: float, gain: float = 50.0, damping: float = 1e-3, speed_limit: float = JOINT_SPEED_LIMIT, accel_limit: float = JOINT_ACCEL_LIMIT
    ) -> None:
        if not (0 < gain * period < 1):
            raise ConfigurationError(f"gain × period must be in (0, 1), got {gain * period}")
        if not (0.0 < speed_limit < np.inf and 0.0 < accel_limit < np.inf):
            raise ConfigurationError(f"servo limits must be positive and finite, got {speed_limit!r} rad/s, {accel_limit!r} rad/s²")
        self.speed_limit, self.accel_limit = float(speed_limit), float(accel_limit)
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
        pin.computeJointJacobians(pmodel, data)  # at the placements forwardKinematics just computed
        H = pin.updateFramePlacement(pmodel, data, fid).actInv(reference.T_world_desired)  # Σ_t in the reference tool frame
        jacobian = pin.getFrameJacobian(pmodel, data, fid, pin.LOCAL)
        twist = H.act(pin.Motion(reference.twist_desired)).vector + self.gain * pin.log6(H).vector
        accel = H.act(pin.Motion(reference.accel_desired)).vector - pin.getFrameAcceleration(pmodel, data, fid, pin.LOCAL).vector
        velocity, accel = damped_least_squares(jacobian, np.column_stack((twist, accel)), self.damping).T
        velocity, accel = scaled_within(velocity, self.speed_limit), scaled_within(accel, self.accel_limit)
        self.position = pin.integrate(pmodel, self.position, velocity * self.period)
        self.velocity = velocity
        return self.position.copy(), velocity, accel
