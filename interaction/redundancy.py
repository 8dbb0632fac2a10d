"""Task / null-space decomposition of a redundant manipulator (seed 004 §2.1, §3.2).

For an n-joint arm with an m-dimensional task (r = n − m redundant DoF), joint space
M q̈ + c + g = τ + τ_ext splits into two dynamically decoupled subsystems:

* the inertia-weighted inverses (seed 004 eq. (23)):
  J# = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹ and Z# = (ZᵀMZ)⁻¹ZᵀM, with JZ = 0 and Z of full column rank (eq. (4));
* the extended velocity ẋ_e = [ẋ; ϑ] = [J; Z#] q̇ (eq. (20)), ϑ the minimal null-space velocity
  (eq. (5)); its inertia Ξ_e = J_e^{#T} M J_e^{#} = diag(Ξ_x, Ξ_ϑ), Ξ_x = (JM⁻¹Jᵀ)⁻¹,
  Ξ_ϑ = ZᵀMZ (eq. (24));
* each subsystem's dynamics (eq. (25)), with F_x = J#ᵀτ, F_ϑ = Zᵀτ and τ = JᵀF_x + Z#ᵀF_ϑ:
  F_x = Ξ_x ẍ + η_x + g_x − J#ᵀτ_ext,   F_ϑ = Ξ_ϑ ϑ̇ + η_ϑ + g_ϑ − Zᵀτ_ext.

The velocity terms follow from the exact identities J#ᵀMq̈ = Ξ_x(ẍ − J̇q̇) and
ZᵀMq̈ = Ξ_ϑ(ϑ̇ − Ż#q̇): η_x = J#ᵀc − Ξ_x J̇q̇ and η_ϑ = Zᵀc − Ξ_ϑŻ#q̇, where
Ξ_ϑŻ#q̇ = (ŻᵀM + ZᵀṀ)w − ZᵀMŻϑ with w = q̇ − Zϑ = J#ẋ and Ṁ = C + Cᵀ. The Coriolis
*matrices* the laws multiply errors by (eq. (22)) are η_xx = (J#ᵀC − Ξ_x J̇)J# and
η_ϑϑ = (ZᵀC − Ξ_ϑŻ#)Z = ZᵀCZ + ZᵀMŻ; they make Ξ̇_x − 2η_xx and Ξ̇_ϑ − 2η_ϑϑ skew-symmetric
(the property seed 004's proof uses; tested). The seed swaps the labels η_21/η_22 of eq. (22);
here each matrix is named by the velocity it multiplies.

The laws evaluate this per tick in :mod:`interaction.redundancy_kernels` (compiled), as the two
accelerations α_x = ẍ − J̇q̇ and α_ϑ = ϑ̇ − Ż#q̇ of the extended coordinates realised by
τ = JᵀΞ_xα_x + MZα_ϑ + c + g (eq. (25) solved for τ: F_x = Ξ_xα_x + J#ᵀ(c + g),
F_ϑ = Ξ_ϑα_ϑ + Zᵀ(c + g)); :class:`DecoupledDynamics` holds the joint-space terms and gives the
matrices of eq. (20)–(25) on demand (tests, inspection).

Choice of Z (continuity): Z(q) = P[−J_a⁻¹J_b; I_r] (the minimal null-space basis of seed 004's
ref. [19]), with the split of the joints into m "independent" columns a and r "redundant" columns
b fixed once, where J_a is best conditioned at the start. Z is then a smooth function of q alone:
no SVD, no sign or basis flips along a trajectory, and ϑ is in rad/s of the redundant joints
(ϑ = q̇_b when the task is at rest, ẋ = 0). It is defined while J_a stays regular; where J_a nears a
singularity the entries of J_a⁻¹J_b grow without bound, so a basis with ‖J_a⁻¹J_b‖_F above
``basis_limit`` is refused (``ConfigurationError`` from :meth:`NullSpaceBasis.basis`; the laws'
kernels apply the same rule and hold their last torque instead).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.linalg.lapack as lapack

from interaction.errors import ConfigurationError, ShapeError


class NullSpaceBasis:
    """Z(q) = P[−J_a⁻¹J_b; I_r] for a fixed split of the joints (module docstring).

    Args:
        independent: the m joint indices a whose Jacobian columns J_a are inverted.
        joints: n.
        basis_limit: ‖J_a⁻¹J_b‖_F above which the basis is refused (J_a near singular).
    """

    def __init__(self, independent: tuple[int, ...], joints: int, *, basis_limit: float = 1e3) -> None:
        if len(set(independent)) != len(independent) or not all(0 <= i < joints for i in independent) or not 0 < len(independent) < joints:
            raise ConfigurationError(f"independent joints must be 1..{joints - 1} distinct indices below {joints}, got {independent}")
        self.independent = tuple(int(i) for i in independent)
        self.redundant = tuple(i for i in range(joints) if i not in self.independent)
        self.joints = joints
        self.basis_limit = float(basis_limit)
        self.basis_limit_sq = self.basis_limit**2
        m = len(self.independent)
        contiguous = self.independent == tuple(range(m))
        self._a = slice(0, m) if contiguous else np.array(self.independent)
        self._b = slice(m, joints) if contiguous else np.array(self.redundant)
        self._identity = np.zeros((joints, joints - m))
        self._identity[self._b] = np.eye(joints - m)
        self.independent_indices = np.array(self.independent, dtype=np.int64)
        self.redundant_indices = np.array(self.redundant, dtype=np.int64)
        """The split as index arrays (for the compiled kernels)."""

    @classmethod
    def best_conditioned(cls, jacobian: np.ndarray, **options: float) -> "NullSpaceBasis":
        """The split whose J_a is best conditioned for this Jacobian (m × n, full row rank)."""
        m, n = jacobian.shape
        best = min(itertools.combinations(range(n), m), key=lambda columns: np.linalg.cond(jacobian[:, columns]))
        return cls(best, n, **options)

    def basis(self, jacobian: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Z (n × r) with JZ = 0, and the LU factors of J_a (for :meth:`rate`)."""
        if jacobian.shape != (len(self.independent), self.joints):
            raise ShapeError(f"the Jacobian must be ({len(self.independent)}, {self.joints}), got {jacobian.shape}")
        lu, pivots, info = lapack.dgetrf(jacobian[:, self._a])
        solved, _ = lapack.dgetrs(lu, pivots, jacobian[:, self._b])
        size = solved.ravel().dot(solved.ravel())
        if info != 0 or not size < self.basis_limit_sq:
            raise ConfigurationError(f"J_a (joints {self.independent}) is singular here (‖J_a⁻¹J_b‖_F = {math.sqrt(size):.3g}); choose another split")
        basis = self._identity.copy()
        basis[self._a] = -solved
        return basis, (lu, pivots)

    def rate(self, basis: np.ndarray, jacobian_rate: np.ndarray, factors: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Ż along the motion: from J Z = 0, J_a Ż_a = −J̇ Z, and Ż_b = 0 (the identity block)."""
        solved, _ = lapack.dgetrs(*factors, jacobian_rate.dot(basis))
        rate = np.zeros_like(basis)
        rate[self._a] = -solved
        return rate


class DecoupledDynamics:
    """Seed 004 eq. (20)–(25) at one (q, q̇): the joint-space terms, and the decomposition's
    matrices computed from them on demand.

    :meth:`update` only stores the terms (the laws decompose them per tick in the compiled
    kernels of :mod:`interaction.redundancy_kernels`); the properties below are the matrices of
    eq. (20)–(25) in plain numpy, for tests and inspection. Task quantities are in the task's frame
    (world axes for a position task), null-space ones in ϑ coordinates (rad/s of the redundant
    joints for :class:`NullSpaceBasis`).

    Attributes set by :meth:`update`: mass_upper (M, upper triangle read), coriolis_matrix (C),
    nonlinear_torque (c + g), gravity_torque (g), jacobian (J), jacobian_rate (J̇), velocity (q̇).
    """

    def __init__(self, null_basis: NullSpaceBasis) -> None:
        self.null_basis = null_basis

    def update(
        self,
        mass_upper: np.ndarray,
        coriolis_matrix: np.ndarray,
        nonlinear_torque: np.ndarray,
        gravity_torque: np.ndarray,
        jacobian: np.ndarray,
        jacobian_rate: np.ndarray,
        velocity: np.ndarray,
    ) -> "DecoupledDynamics":
        """Take the terms of M q̈ + c + g = τ + τ_ext and the task J at (q, q̇); returns self.

        Args:
            mass_upper: M(q); only its upper triangle is read (Pinocchio's ``crba`` fills that).
            coriolis_matrix: C(q, q̇) with Ṁ = C + Cᵀ (Pinocchio's ``computeCoriolisMatrix``).
            nonlinear_torque: c + g, every joint torque but M q̈ (c: C q̇ plus joint damping).
            gravity_torque: g(q).
            jacobian, jacobian_rate: J and J̇ of the task (m × n).
            velocity: q̇.
        """
        self.mass_upper, self.coriolis_matrix, self.nonlinear_torque, self.gravity_torque = (
            mass_upper,
            coriolis_matrix,
            nonlinear_torque,
            gravity_torque,
        )
        self.jacobian, self.jacobian_rate, self.velocity = jacobian, jacobian_rate, velocity
        return self

    # -- the matrices of eq. (20)–(25), on demand -----------------------------------------------

    @property
    def bias_torque(self) -> np.ndarray:
        """c = (c + g) − g."""
        return self.nonlinear_torque - self.gravity_torque

    @property
    def mass_matrix(self) -> np.ndarray:
        upper = np.triu(self.mass_upper)
        return upper + np.triu(upper, 1).T

    @property
    def basis(self) -> np.ndarray:
        """Z (n × r), JZ = 0."""
        return self.null_basis.basis(self.jacobian)[0]

    @property
    def basis_rate(self) -> np.ndarray:
        """Ż (n × r)."""
        basis, factors = self.null_basis.basis(self.jacobian)
        return self.null_basis.rate(basis, self.jacobian_rate, factors)

    @property
    def task_inertia(self) -> np.ndarray:
        """Ξ_x = (JM⁻¹Jᵀ)⁻¹, eq. (24)."""
        return _spd_inverse(self.jacobian.dot(np.linalg.solve(self.mass_matrix, self.jacobian.T)), "J M⁻¹ Jᵀ")

    @property
    def null_inertia(self) -> np.ndarray:
        """Ξ_ϑ = ZᵀMZ, eq. (24)."""
        return self.basis.T.dot(self.mass_matrix).dot(self.basis)

    @property
    def jacobian_inverse(self) -> np.ndarray:
        """J# = M⁻¹JᵀΞ_x (n × m), eq. (23)."""
        return np.linalg.solve(self.mass_matrix, self.jacobian.T).dot(self.task_inertia)

    @property
    def basis_inverse(self) -> np.ndarray:
        """Z# = Ξ_ϑ⁻¹ZᵀM (r × n), eq. (23)."""
        return np.linalg.solve(self.null_inertia, self.basis.T.dot(self.mass_matrix))

    @property
    def extended_jacobian(self) -> np.ndarray:
        """J_e = [J; Z#] (n × n), eq. (20): ẋ_e = J_e q̇."""
        return np.vstack((self.jacobian, self.basis_inverse))

    @property
    def extended_jacobian_inverse(self) -> np.ndarray:
        """J_e# = [J#, Z] (n × n), with J_e# J_e = I (seed 004 §3.2)."""
        return np.hstack((self.jacobian_inverse, self.basis))

    @property
    def null_velocity(self) -> np.ndarray:
        """ϑ = Z#q̇, eq. (5)."""
        return self.basis_inverse.dot(self.velocity)

    @property
    def task_coriolis(self) -> np.ndarray:
        """η_xx = (J#ᵀC − Ξ_x J̇)J#."""
        j_inverse = self.jacobian_inverse
        return (j_inverse.T.dot(self.coriolis_matrix) - self.task_inertia.dot(self.jacobian_rate)).dot(j_inverse)

    @property
    def null_coriolis(self) -> np.ndarray:
        """η_ϑϑ = ZᵀCZ + ZᵀMŻ."""
        basis = self.basis
        return basis.T.dot(self.coriolis_matrix).dot(basis) + basis.T.dot(self.mass_matrix).dot(self.basis_rate)

    @property
    def task_bias(self) -> np.ndarray:
        """η_x = J#ᵀc − Ξ_x J̇q̇."""
        return self.jacobian_inverse.T.dot(self.bias_torque) - self.task_inertia.dot(self.jacobian_rate.dot(self.velocity))

    @property
    def null_bias(self) -> np.ndarray:
        """η_ϑ = Zᵀc − Ξ_ϑŻ#q̇, with Ξ_ϑŻ#q̇ = (ŻᵀM + ZᵀṀ)w − ZᵀMŻϑ, w = q̇ − Zϑ."""
        mass, mass_rate, basis, basis_rate, theta = (
            self.mass_matrix,
            self.coriolis_matrix + self.coriolis_matrix.T,
            self.basis,
            self.basis_rate,
            self.null_velocity,
        )
        w = self.velocity - basis.dot(theta)
        basis_inverse_rate_term = basis_rate.T.dot(mass.dot(w)) + basis.T.dot(mass_rate.dot(w)) - basis.T.dot(mass).dot(basis_rate.dot(theta))
        return basis.T.dot(self.bias_torque) - basis_inverse_rate_term

    @property
    def task_gravity(self) -> np.ndarray:
        """g_x = J#ᵀg."""
        return self.jacobian_inverse.T.dot(self.gravity_torque)

    @property
    def null_gravity(self) -> np.ndarray:
        """g_ϑ = Zᵀg."""
        return self.basis.T.dot(self.gravity_torque)


def _spd_inverse(matrix: np.ndarray, what: str) -> np.ndarray:
    cholesky, info = lapack.dpotrf(matrix, lower=0)
    if info != 0:
        raise ConfigurationError(f"{what}: not positive definite")
    inverse, _ = lapack.dpotri(cholesky, lower=0)
    return np.triu(inverse) + np.triu(inverse, 1).T
