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

The velocity terms are written from the exact identities J#ᵀMq̈ = Ξ_x(ẍ − J̇q̇) and
ZᵀMq̈ = Ξ_ϑ(ϑ̇ − Ż#q̇): η_x = J#ᵀc − Ξ_x J̇q̇ and η_ϑ = Zᵀc − Ξ_ϑŻ#q̇, where
Ξ_ϑŻ#q̇ = (ŻᵀM + ZᵀṀ)q̇ − Ξ̇_ϑϑ and Ṁ = C + Cᵀ. The Coriolis *matrices* the laws multiply
errors by (eq. (22)) are η_xx = (J#ᵀC − Ξ_x J̇)J# and η_ϑϑ = (ZᵀC − Ξ_ϑŻ#)Z = ZᵀCZ + ZᵀMŻ;
they make Ξ̇_x − 2η_xx and Ξ̇_ϑ − 2η_ϑϑ skew-symmetric (the property seed 004's proof uses;
tested). The seed swaps the labels η_21/η_22 of eq. (22); here each matrix is named by the
velocity it multiplies.

Choice of Z (continuity): Z(q) = P[−J_a⁻¹J_b; I_r] (the minimal null-space basis of seed 004's
ref. [19]), with the split of the joints into m "independent" columns a and r "redundant" columns
b fixed once, where J_a is best conditioned at the start. Z is then a smooth function of q alone:
no SVD, no sign or basis flips along a trajectory, and ϑ is simply the redundant joints' share of
q̇. It is defined while J_a stays regular; :attr:`NullSpaceBasis.condition` reports cond(J_a)
every update and :class:`DecoupledDynamics` refuses a split whose J_a has become singular.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg.lapack as lapack

from interaction.errors import ConfigurationError, ShapeError


class NullSpaceBasis:
    """Z(q) = P[−J_a⁻¹J_b; I_r] for a fixed split of the joints (module docstring).

    Args:
        independent: the m joint indices a whose Jacobian columns J_a are inverted.
        joints: n.
        condition_limit: cond(J_a) above which the basis is refused (``ConfigurationError``).
    """

    def __init__(self, independent: tuple[int, ...], joints: int, *, condition_limit: float = 1e6) -> None:
        if len(set(independent)) != len(independent) or not all(0 <= i < joints for i in independent) or not 0 < len(independent) < joints:
            raise ConfigurationError(f"independent joints must be 1..{joints - 1} distinct indices below {joints}, got {independent}")
        self.independent = tuple(int(i) for i in independent)
        self.redundant = tuple(i for i in range(joints) if i not in self.independent)
        self.joints = joints
        self.condition_limit = float(condition_limit)
        self.condition = math.nan
        """cond(J_a) at the last update (1-norm estimate from the LU factors)."""
        self._a = np.array(self.independent)
        self._b = np.array(self.redundant)
        self._basis = np.zeros((joints, len(self.redundant)))
        self._basis[self._b, np.arange(len(self.redundant))] = 1.0

    @classmethod
    def best_conditioned(cls, jacobian: np.ndarray, **options: float) -> "NullSpaceBasis":
        """The split whose J_a is best conditioned for this Jacobian (m × n, full row rank)."""
        m, n = jacobian.shape
        best = min(itertools.combinations(range(n), m), key=lambda columns: np.linalg.cond(jacobian[:, columns]))
        return cls(best, n, **options)

    @property
    def dimension(self) -> int:
        """r = n − m."""
        return len(self.redundant)

    def basis(self, jacobian: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Z (n × r) with JZ = 0, and the LU factors of J_a (for :meth:`rate`)."""
        if jacobian.shape != (len(self.independent), self.joints):
            raise ShapeError(f"the Jacobian must be ({len(self.independent)}, {self.joints}), got {jacobian.shape}")
        lu, pivots, info = lapack.dgetrf(jacobian[:, self._a])
        if info == 0:
            anorm = np.abs(jacobian[:, self._a]).sum(axis=0).max()
            rcond, _ = lapack.dgecon(lu, anorm, norm="1")
            self.condition = 1.0 / rcond if rcond > 0 else math.inf
        else:
            self.condition = math.inf
        if not self.condition < self.condition_limit:
            raise ConfigurationError(f"J_a (joints {self.independent}) is singular here (cond {self.condition:.3g}); choose another split")
        solved, _ = lapack.dgetrs(lu, pivots, jacobian[:, self._b])
        basis = self._basis.copy()
        basis[self._a] = -solved
        return basis, (lu, pivots)

    def rate(self, basis: np.ndarray, jacobian_rate: np.ndarray, factors: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Ż along the motion: from J Z = 0, J_a Ż_a = −J̇ Z, and Ż_b = 0 (the identity block)."""
        solved, _ = lapack.dgetrs(*factors, jacobian_rate.dot(basis))
        rate = np.zeros_like(basis)
        rate[self._a] = -solved
        return rate


@dataclass(frozen=True, slots=True)
class DecoupledDynamics:
    """Seed 004 eq. (20)–(25) at one (q, q̇): the two subsystems and the maps between them.

    Task quantities in the task's frame (world axes for a position task), null-space ones in ϑ
    coordinates (rad/s of the redundant joints, for the basis of :class:`NullSpaceBasis`).

    Attributes:
        jacobian: J (m × n).
        jacobian_inverse: J# = M⁻¹JᵀΞ_x (n × m), eq. (23).
        basis: Z (n × r), JZ = 0.
        basis_inverse: Z# = Ξ_ϑ⁻¹ZᵀM (r × n), eq. (23).
        task_inertia: Ξ_x = (JM⁻¹Jᵀ)⁻¹, eq. (24).
        task_coriolis: η_xx = (J#ᵀC − Ξ_x J̇)J#, the matrix the task law multiplies z by.
        task_bias: η_x = J#ᵀc − Ξ_x J̇q̇, the velocity-dependent task force.
        task_gravity: g_x = J#ᵀg.
        null_inertia: Ξ_ϑ = ZᵀMZ, eq. (24).
        null_coriolis: η_ϑϑ = ZᵀCZ + ZᵀMŻ.
        null_bias: η_ϑ = Zᵀc − Ξ_ϑŻ#q̇.
        null_gravity: g_ϑ = Zᵀg.
        null_velocity: ϑ = Z#q̇, eq. (5).
    """

    jacobian: np.ndarray
    jacobian_inverse: np.ndarray
    basis: np.ndarray
    basis_inverse: np.ndarray
    task_inertia: np.ndarray
    task_coriolis: np.ndarray
    task_bias: np.ndarray
    task_gravity: np.ndarray
    null_inertia: np.ndarray
    null_coriolis: np.ndarray
    null_bias: np.ndarray
    null_gravity: np.ndarray
    null_velocity: np.ndarray

    @classmethod
    def compute(
        cls,
        mass_matrix: np.ndarray,
        coriolis_matrix: np.ndarray,
        bias_torque: np.ndarray,
        gravity_torque: np.ndarray,
        jacobian: np.ndarray,
        jacobian_rate: np.ndarray,
        velocity: np.ndarray,
        null_basis: NullSpaceBasis,
    ) -> "DecoupledDynamics":
        """Decompose M q̈ + c + g = τ + τ_ext for the task J.

        Args:
            mass_matrix: M(q), full and symmetric.
            coriolis_matrix: C(q, q̇) with Ṁ = C + Cᵀ (Pinocchio's ``computeCoriolisMatrix``).
            bias_torque: c, every velocity-dependent joint torque (C q̇ plus joint damping).
            gravity_torque: g(q).
            jacobian, jacobian_rate: J and J̇ of the task (m × n).
            velocity: q̇.
            null_basis: the split that builds Z from J.
        """
        cholesky, info = lapack.dpotrf(mass_matrix, lower=0)
        if info != 0:
            raise ConfigurationError("the mass matrix is not positive definite")
        minv_jt, _ = lapack.dpotrs(cholesky, jacobian.T, lower=0)  # M⁻¹Jᵀ
        task_inertia = _spd_inverse(jacobian.dot(minv_jt), "J M⁻¹ Jᵀ (the task is singular here)")
        j_inverse = minv_jt.dot(task_inertia)  # J#
        basis, factors = null_basis.basis(jacobian)
        basis_rate = null_basis.rate(basis, jacobian_rate, factors)
        m_basis = mass_matrix.dot(basis)  # MZ
        null_inertia = basis.T.dot(m_basis)
        null_inertia_inverse = _spd_inverse(null_inertia, "ZᵀMZ")
        basis_inverse = null_inertia_inverse.dot(m_basis.T)  # Z#
        null_velocity = basis_inverse.dot(velocity)
        mass_rate = coriolis_matrix + coriolis_matrix.T  # Ṁ = C + Cᵀ
        coupling = m_basis.T.dot(basis_rate)  # ZᵀMŻ
        null_inertia_rate = coupling + coupling.T + basis.T.dot(mass_rate).dot(basis)  # Ξ̇_ϑ
        null_basis_inverse_rate = (
            basis_rate.T.dot(mass_matrix.dot(velocity)) + basis.T.dot(mass_rate.dot(velocity)) - null_inertia_rate.dot(null_velocity)
        )
        task_rate = task_inertia.dot(jacobian_rate)  # Ξ_x J̇
        return cls(
            jacobian=jacobian,
            jacobian_inverse=j_inverse,
            basis=basis,
            basis_inverse=basis_inverse,
            task_inertia=task_inertia,
            task_coriolis=(j_inverse.T.dot(coriolis_matrix) - task_rate).dot(j_inverse),
            task_bias=j_inverse.T.dot(bias_torque) - task_rate.dot(velocity),
            task_gravity=j_inverse.T.dot(gravity_torque),
            null_inertia=null_inertia,
            null_coriolis=basis.T.dot(coriolis_matrix).dot(basis) + coupling,
            null_bias=basis.T.dot(bias_torque) - null_basis_inverse_rate,
            null_gravity=basis.T.dot(gravity_torque),
            null_velocity=null_velocity,
        )

    @property
    def extended_jacobian(self) -> np.ndarray:
        """J_e = [J; Z#] (n × n), eq. (20): ẋ_e = J_e q̇."""
        return np.vstack((self.jacobian, self.basis_inverse))

    @property
    def extended_jacobian_inverse(self) -> np.ndarray:
        """J_e# = [J#, Z] (n × n), with J_e# J_e = I (seed 004 §3.2)."""
        return np.hstack((self.jacobian_inverse, self.basis))

    def torque(self, task_force: np.ndarray, null_force: np.ndarray) -> np.ndarray:
        """τ = JᵀF_x + Z#ᵀF_ϑ, the inverse of [F_x; F_ϑ] = J_e^{#T}τ (eq. (25), (35))."""
        return self.jacobian.T.dot(task_force) + self.basis_inverse.T.dot(null_force)


def _spd_inverse(matrix: np.ndarray, what: str) -> np.ndarray:
    cholesky, info = lapack.dpotrf(matrix, lower=0)
    if info != 0:
        raise ConfigurationError(f"{what}: not positive definite")
    inverse, _ = lapack.dpotri(cholesky, lower=0)
    return np.triu(inverse) + np.triu(inverse, 1).T
