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

Per tick, :meth:`DecoupledDynamics.update` computes only factors and vectors (Cholesky factors
of M, JM⁻¹Jᵀ and ZᵀMZ, M⁻¹Jᵀ, Z, Ż, ϑ), and a law states what it wants as the two
accelerations α_x = ẍ − J̇q̇ and α_ϑ = ϑ̇ − Ż#q̇ of the extended coordinates;
:meth:`DecoupledDynamics.torque` then returns τ = JᵀΞ_xα_x + MZα_ϑ + c + g, which is eq. (25)
solved for τ (F_x = Ξ_xα_x + J#ᵀ(c + g), F_ϑ = Ξ_ϑα_ϑ + Zᵀ(c + g)). The matrices of eq. (20)–(25)
are properties, computed on demand (tests, inspection).

Choice of Z (continuity): Z(q) = P[−J_a⁻¹J_b; I_r] (the minimal null-space basis of seed 004's
ref. [19]), with the split of the joints into m "independent" columns a and r "redundant" columns
b fixed once, where J_a is best conditioned at the start. Z is then a smooth function of q alone:
no SVD, no sign or basis flips along a trajectory, and ϑ is simply the redundant joints' share of
q̇. It is defined while J_a stays regular; where J_a nears a singularity the entries of J_a⁻¹J_b
grow without bound, so a basis with ‖Z‖_F above ``basis_limit`` is refused
(``ConfigurationError``).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.linalg.blas as blas
import scipy.linalg.lapack as lapack

from interaction.errors import ConfigurationError, ShapeError


class NullSpaceBasis:
    """Z(q) = P[−J_a⁻¹J_b; I_r] for a fixed split of the joints (module docstring).

    Args:
        independent: the m joint indices a whose Jacobian columns J_a are inverted.
        joints: n.
        basis_limit: ‖Z‖_F above which the basis is refused (J_a near singular).
    """

    def __init__(self, independent: tuple[int, ...], joints: int, *, basis_limit: float = 1e3) -> None:
        if len(set(independent)) != len(independent) or not all(0 <= i < joints for i in independent) or not 0 < len(independent) < joints:
            raise ConfigurationError(f"independent joints must be 1..{joints - 1} distinct indices below {joints}, got {independent}")
        self.independent = tuple(int(i) for i in independent)
        self.redundant = tuple(i for i in range(joints) if i not in self.independent)
        self.joints = joints
        self.basis_limit = float(basis_limit)
        self._limit_sq = self.basis_limit**2
        m = len(self.independent)
        contiguous = self.independent == tuple(range(m))
        self._a = slice(0, m) if contiguous else np.array(self.independent)
        self._b = slice(m, joints) if contiguous else np.array(self.redundant)
        self._identity = np.zeros((joints, joints - m))
        self._identity[self._b] = np.eye(joints - m)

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

    def basis(self, jacobian: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Z (n × r) with JZ = 0, and the LU factors of J_a (for :meth:`rate`)."""
        if jacobian.shape != (len(self.independent), self.joints):
            raise ShapeError(f"the Jacobian must be ({len(self.independent)}, {self.joints}), got {jacobian.shape}")
        lu, pivots, info = lapack.dgetrf(jacobian[:, self._a])
        solved, _ = lapack.dgetrs(lu, pivots, jacobian[:, self._b])
        size = solved.ravel().dot(solved.ravel())
        if info != 0 or not size < self._limit_sq:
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
    """Seed 004 eq. (20)–(25) at one (q, q̇), refreshed in place by :meth:`update`.

    Task quantities in the task's frame (world axes for a position task), null-space ones in ϑ
    coordinates (rad/s of the redundant joints for :class:`NullSpaceBasis`). Attributes set by
    :meth:`update` (arrays are replaced every update, never written into):

    Attributes:
        jacobian, jacobian_rate: J, J̇ (m × n).
        basis, basis_rate: Z, Ż (n × r).
        minv_jt: M⁻¹Jᵀ (n × m).
        nonlinear_torque: c + g (every joint torque but M q̈).
        null_velocity: ϑ = Z#q̇, eq. (5).
        task_share_velocity: w = q̇ − Zϑ = J#ẋ.
        task_bias_accel: J̇q̇.
        null_velocity_terms: η_ϑϑϑ + Ξ_ϑŻ#q̇ = Zᵀ(Cq̇ + Cᵀw) + ŻᵀMw (what a law with ϑ_d = 0
            cancels; module docstring).
    """

    def __init__(self, null_basis: NullSpaceBasis) -> None:
        self.null_basis = null_basis

    def update(
        self,
        mass_upper: np.ndarray,
        coriolis_matrix: np.ndarray,
        bias_torque: np.ndarray,
        gravity_torque: np.ndarray,
        jacobian: np.ndarray,
        jacobian_rate: np.ndarray,
        velocity: np.ndarray,
    ) -> "DecoupledDynamics":
        """Decompose M q̈ + c + g = τ + τ_ext for the task J at (q, q̇); returns self.

        Args:
            mass_upper: M(q); only its upper triangle is read (Pinocchio's ``crba`` fills that).
            coriolis_matrix: C(q, q̇) with Ṁ = C + Cᵀ (Pinocchio's ``computeCoriolisMatrix``).
            bias_torque: c, every velocity-dependent joint torque (C q̇ plus joint damping).
            gravity_torque: g(q).
            jacobian, jacobian_rate: J and J̇ of the task (m × n).
            velocity: q̇.
        """
        cholesky, info = lapack.dpotrf(mass_upper, lower=0)
        if info != 0:
            raise ConfigurationError("the mass matrix is not positive definite")
        minv_jt, _ = lapack.dpotrs(cholesky, jacobian.T, lower=0)
        task_cholesky, info = lapack.dpotrf(jacobian.dot(minv_jt), lower=0)
        if info != 0:
            raise ConfigurationError("J M⁻¹ Jᵀ is not positive definite (the task is singular here)")
        basis, factors = self.null_basis.basis(jacobian)
        basis_rate = self.null_basis.rate(basis, jacobian_rate, factors)
        m_basis = blas.dsymm(1.0, mass_upper, basis)  # MZ
        null_cholesky, info = lapack.dpotrf(basis.T.dot(m_basis), lower=0)
        if info != 0:
            raise ConfigurationError("ZᵀMZ is not positive definite")
        null_velocity, _ = lapack.dpotrs(null_cholesky, m_basis.T.dot(velocity), lower=0)
        task_share = velocity - basis.dot(null_velocity)
        self.mass_upper, self.coriolis_matrix, self.bias_torque, self.gravity_torque = mass_upper, coriolis_matrix, bias_torque, gravity_torque
        self.jacobian, self.jacobian_rate, self.velocity = jacobian, jacobian_rate, velocity
        self.minv_jt, self.basis, self.basis_rate, self.m_basis = minv_jt, basis, basis_rate, m_basis
        self._task_cholesky, self._null_cholesky = task_cholesky, null_cholesky
        self.nonlinear_torque = bias_torque + gravity_torque
        self.null_velocity = null_velocity
        self.task_share_velocity = task_share
        self.task_bias_accel = jacobian_rate.dot(velocity)
        self.null_velocity_terms = basis.T.dot(coriolis_matrix.dot(velocity) + coriolis_matrix.T.dot(task_share)) + basis_rate.T.dot(
            blas.dsymv(1.0, mass_upper, task_share)
        )
        return self

    # -- what the laws use per tick ------------------------------------------------------------

    def task_inertia_times(self, vector: np.ndarray) -> np.ndarray:
        """Ξ_x v (by the Cholesky factor of Ξ_x⁻¹ = JM⁻¹Jᵀ)."""
        return lapack.dpotrs(self._task_cholesky, vector, lower=0)[0]

    def null_inertia_solve(self, vector: np.ndarray) -> np.ndarray:
        """Ξ_ϑ⁻¹ v."""
        return lapack.dpotrs(self._null_cholesky, vector, lower=0)[0]

    def task_inverse_inertia_times(self, vector: np.ndarray) -> np.ndarray:
        """Ξ_x⁻¹ v = J M⁻¹ Jᵀ v."""
        return self.jacobian.dot(self.minv_jt.dot(vector))

    def jacobian_inverse_times(self, vector: np.ndarray) -> np.ndarray:
        """J# v = M⁻¹JᵀΞ_x v."""
        return self.minv_jt.dot(self.task_inertia_times(vector))

    def task_coriolis_accel(self, joint_velocity: np.ndarray) -> np.ndarray:
        """Ξ_x⁻¹ η_xx z for ``joint_velocity`` = J# z: J M⁻¹ C J# z − J̇ J# z."""
        return self.minv_jt.T.dot(self.coriolis_matrix.dot(joint_velocity)) - self.jacobian_rate.dot(joint_velocity)

    def torque(self, task_accel: np.ndarray, null_accel: np.ndarray) -> np.ndarray:
        """τ = JᵀΞ_x α_x + MZ α_ϑ + c + g for α_x = ẍ − J̇q̇, α_ϑ = ϑ̇ − Ż#q̇ (eq. (25) solved for τ)."""
        return self.jacobian.T.dot(self.task_inertia_times(task_accel)) + self.m_basis.dot(null_accel) + self.nonlinear_torque

    # -- the matrices of eq. (20)–(25), on demand -----------------------------------------------

    @property
    def mass_matrix(self) -> np.ndarray:
        upper = np.triu(self.mass_upper)
        return upper + np.triu(upper, 1).T

    @property
    def task_inertia(self) -> np.ndarray:
        """Ξ_x = (JM⁻¹Jᵀ)⁻¹, eq. (24)."""
        return self.task_inertia_times(np.eye(self.jacobian.shape[0]))

    @property
    def null_inertia(self) -> np.ndarray:
        """Ξ_ϑ = ZᵀMZ, eq. (24)."""
        return self.basis.T.dot(self.m_basis)

    @property
    def jacobian_inverse(self) -> np.ndarray:
        """J# = M⁻¹JᵀΞ_x (n × m), eq. (23)."""
        return self.minv_jt.dot(self.task_inertia)

    @property
    def basis_inverse(self) -> np.ndarray:
        """Z# = Ξ_ϑ⁻¹ZᵀM (r × n), eq. (23)."""
        return self.null_inertia_solve(self.m_basis.T)

    @property
    def extended_jacobian(self) -> np.ndarray:
        """J_e = [J; Z#] (n × n), eq. (20): ẋ_e = J_e q̇."""
        return np.vstack((self.jacobian, self.basis_inverse))

    @property
    def extended_jacobian_inverse(self) -> np.ndarray:
        """J_e# = [J#, Z] (n × n), with J_e# J_e = I (seed 004 §3.2)."""
        return np.hstack((self.jacobian_inverse, self.basis))

    @property
    def task_coriolis(self) -> np.ndarray:
        """η_xx = (J#ᵀC − Ξ_x J̇)J#."""
        j_inverse = self.jacobian_inverse
        return (j_inverse.T.dot(self.coriolis_matrix) - self.task_inertia.dot(self.jacobian_rate)).dot(j_inverse)

    @property
    def null_coriolis(self) -> np.ndarray:
        """η_ϑϑ = ZᵀCZ + ZᵀMŻ."""
        return self.basis.T.dot(self.coriolis_matrix).dot(self.basis) + self.m_basis.T.dot(self.basis_rate)

    @property
    def task_bias(self) -> np.ndarray:
        """η_x = J#ᵀc − Ξ_x J̇q̇."""
        return self.jacobian_inverse.T.dot(self.bias_torque) - self.task_inertia.dot(self.task_bias_accel)

    @property
    def null_bias(self) -> np.ndarray:
        """η_ϑ = Zᵀc − Ξ_ϑŻ#q̇, with Ξ_ϑŻ#q̇ = (ŻᵀM + ZᵀṀ)w − ZᵀMŻϑ."""
        mass, mass_rate, w = self.mass_matrix, self.coriolis_matrix + self.coriolis_matrix.T, self.task_share_velocity
        basis_inverse_rate_term = (
            self.basis_rate.T.dot(mass.dot(w)) + self.basis.T.dot(mass_rate.dot(w)) - self.m_basis.T.dot(self.basis_rate.dot(self.null_velocity))
        )
        return self.basis.T.dot(self.bias_torque) - basis_inverse_rate_term

    @property
    def task_gravity(self) -> np.ndarray:
        """g_x = J#ᵀg."""
        return self.jacobian_inverse.T.dot(self.gravity_torque)

    @property
    def null_gravity(self) -> np.ndarray:
        """g_ϑ = Zᵀg."""
        return self.basis.T.dot(self.gravity_torque)
