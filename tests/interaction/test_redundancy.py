"""Seed 004's task / null-space decomposition on the arm, against independent computations:
Pinocchio's forward dynamics (ABA) and finite differences along a motion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from interaction.errors import ConfigurationError, ShapeError
from interaction.redundancy import NullSpaceBasis
from platforms.arm.model import HOME, ArmModel
from platforms.arm.null_space import ArmNullSpace


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.load()


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A configuration around HOME (where J_a of the split stays regular) and a velocity."""
    return HOME + rng.uniform(-0.6, 0.6, 6), rng.normal(0.0, 1.0, 6)


def test_extended_inertia_is_block_diagonal_at_random_configurations(arm, rng) -> None:
    """Ξ_e = J_e^{#T} M J_e^{#} = diag(Ξ_x, Ξ_ϑ) (eq. (24)): off-diagonal blocks below 1e-9, and
    JZ = 0, J_e# J_e = I, N = I − JᵀJ#ᵀ = Z#ᵀZᵀ (the projector both controllers use)."""
    null_space = ArmNullSpace(arm, HOME)
    for _ in range(50):
        q, dq = random_state(rng)
        d = null_space.update(q, dq)
        mass = null_space_mass(arm, q)
        xi = d.extended_jacobian_inverse.T @ mass @ d.extended_jacobian_inverse
        assert np.abs(xi[:3, 3:]).max() < 1e-9 and np.abs(xi[3:, :3]).max() < 1e-9
        np.testing.assert_allclose(xi[:3, :3], d.task_inertia, atol=1e-9)
        np.testing.assert_allclose(xi[3:, 3:], d.null_inertia, atol=1e-9)
        assert np.abs(d.jacobian @ d.basis).max() < 1e-12
        np.testing.assert_allclose(d.extended_jacobian_inverse @ d.extended_jacobian, np.eye(6), atol=1e-9)
        np.testing.assert_allclose(np.eye(6) - d.jacobian.T @ d.jacobian_inverse.T, d.basis_inverse.T @ d.basis.T, atol=1e-9)


def null_space_mass(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    data = arm.pinocchio.createData()
    upper = np.triu(pin.crba(arm.pinocchio, data, q))
    return upper + np.triu(upper, 1).T


def test_subsystem_dynamics_reproduce_forward_dynamics(arm, rng) -> None:
    """For any τ, with q̈ from Pinocchio's ABA (joint damping included): J#ᵀτ = Ξ_x ẍ + η_x + g_x
    and Zᵀτ = Ξ_ϑ ϑ̇ + η_ϑ + g_ϑ (eq. (25)), with ẍ = J q̈ + J̇ q̇ and ϑ̇ = d/dt(Z# q̇) by central
    differences along the motion."""
    null_space = ArmNullSpace(arm, HOME)
    data = arm.pinocchio.createData()
    h = 1e-6
    for _ in range(10):
        q, dq = random_state(rng)
        tau = rng.normal(0.0, 10.0, 6)
        ddq = pin.aba(arm.pinocchio, data, q, dq, tau - arm.joint_damping * dq)
        d = null_space.update(q, dq)
        xdd = d.jacobian @ ddq + jacobian_rate(arm, q, dq) @ dq
        np.testing.assert_allclose(d.jacobian_inverse.T @ tau, d.task_inertia @ xdd + d.task_bias + d.task_gravity, atol=1e-9)

        def theta(s: float) -> np.ndarray:
            return ArmNullSpace(arm, HOME).update(q + dq * s + 0.5 * ddq * s * s, dq + ddq * s).null_velocity

        theta_rate = (theta(h) - theta(-h)) / (2 * h)
        np.testing.assert_allclose(d.basis.T @ tau, d.null_inertia @ theta_rate + d.null_bias + d.null_gravity, atol=1e-6)


def jacobian_rate(arm: ArmModel, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    data = arm.pinocchio.createData()
    pin.computeJointJacobiansTimeVariation(arm.pinocchio, data, q, dq)
    pin.updateFramePlacements(arm.pinocchio, data)
    return pin.getFrameJacobianTimeVariation(arm.pinocchio, data, arm.tool_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]


def test_position_jacobian_rate_is_the_derivative_of_the_jacobian(arm, rng) -> None:
    """Pinocchio's LOCAL_WORLD_ALIGNED J̇ (linear rows) equals dJ/dt by central differences."""
    data = arm.pinocchio.createData()

    def jacobian(q: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(arm.pinocchio, data, q)
        pin.updateFramePlacements(arm.pinocchio, data)
        return pin.getFrameJacobian(arm.pinocchio, data, arm.tool_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3].copy()

    h = 1e-6
    for _ in range(10):
        q, dq = random_state(rng)
        np.testing.assert_allclose(jacobian_rate(arm, q, dq), (jacobian(q + h * dq) - jacobian(q - h * dq)) / (2 * h), atol=1e-8)


def test_coriolis_matrices_make_the_inertia_rates_skew(arm, rng) -> None:
    """Ξ̇_x − 2η_xx and Ξ̇_ϑ − 2η_ϑϑ are skew-symmetric (the property seed 004's Lyapunov proof
    uses), with Ξ̇ by central differences along q̇."""
    h = 1e-6
    for _ in range(10):
        q, dq = random_state(rng)
        d = ArmNullSpace(arm, HOME).update(q, dq)
        plus, minus = ArmNullSpace(arm, HOME).update(q + h * dq, dq), ArmNullSpace(arm, HOME).update(q - h * dq, dq)
        for rate, coriolis in (
            ((plus.task_inertia - minus.task_inertia) / (2 * h), d.task_coriolis),
            ((plus.null_inertia - minus.null_inertia) / (2 * h), d.null_coriolis),
        ):
            skew = rate - 2 * coriolis
            assert np.abs(skew + skew.T).max() < 1e-6 * max(1.0, np.abs(rate).max())


@pytest.mark.slow
def test_null_space_basis_is_continuous_along_a_motion(arm) -> None:
    """Along a smooth joint trajectory, Z(t + δ) − Z(t) = Ż δ + O(δ²) at every step (no jumps, no
    sign or basis flips), with Ż from :meth:`NullSpaceBasis.rate`."""
    null_space = ArmNullSpace(arm, HOME)
    dt = 1e-4
    times = np.arange(0.0, 2.0, dt)
    amplitude, frequency = np.array((0.5, 0.4, -0.5, 0.6, 0.5, 0.8)), np.array((0.5, 0.7, 0.3, 1.1, 0.9, 1.3))
    previous = None
    worst = 0.0
    for t in times:
        q = HOME + amplitude * np.sin(frequency * t)
        dq = amplitude * frequency * np.cos(frequency * t)
        d = null_space.update(q, dq)
        jac_rate = jacobian_rate(arm, q, dq)
        basis, factors = null_space.basis.basis(d.jacobian)
        rate = null_space.basis.rate(basis, jac_rate, factors)
        if previous is not None:
            worst = max(worst, np.abs(basis - previous[0] - 0.5 * dt * (rate + previous[1])).max())
        previous = (basis, rate)
    assert worst < 1e-6  # trapezoid rule, O(δ³) per step; a flip would be O(1)


def test_basis_split_errors() -> None:
    """Bad splits are refused; a singular J_a is refused with the reason, not inverted."""
    with pytest.raises(ConfigurationError):
        NullSpaceBasis((0, 0, 1), 6)
    with pytest.raises(ConfigurationError):
        NullSpaceBasis((0, 1, 6), 6)
    basis = NullSpaceBasis((0, 1, 2), 6)
    with pytest.raises(ShapeError):
        basis.basis(np.zeros((2, 6)))
    singular = np.hstack((np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]]), np.eye(3)))
    with pytest.raises(ConfigurationError, match="singular"):
        basis.basis(singular)
    assert NullSpaceBasis.best_conditioned(singular).independent != (0, 1, 2)
