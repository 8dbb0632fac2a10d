"""Compiled per-tick numerics of the arm's task space and torque map (numba, ``cache=True``).

:func:`task_dynamics` (for :class:`~platforms.arm.task_space.ArmTaskSpace`): from Pinocchio's M (upper triangle), nle, J_com and the task Jacobian J with its bias
acceleration J̇q̇, one call returns the task velocity J q̇, g, c, M⁻¹Jᵀ and Λ, μ, γ with the regularisation rule of
:mod:`platforms.arm.task_space`: the exact inverse through Cholesky while the bound
‖Λ⁻¹‖_F‖Λ‖_F on cond(Λ⁻¹) stays below κ_max, else the per-mode rule on the eigenvalues.

Status codes: 0 ok; 1 M not positive definite; 2 Λ⁻¹ has no usable eigen decomposition.

:func:`limited_torque` (for :class:`~platforms.arm.actuation.TorqueMap`): τ = Jᵀ(W − γ) + g + extra,
then one clip to the intersection of the torque box and the rate box around the previous torque.

The first call in a fresh environment compiles (a few seconds); numba caches the result on disk.
"""

from __future__ import annotations

import numba
import numpy as np

from interaction.small_linalg import cho_inverse, cho_solve_transposed_into, cholesky, frobenius_sq, mm, mv, tmv

OK, MASS_NOT_DEFINITE, NO_EIGEN_DECOMPOSITION = 0, 1, 2


@numba.njit(cache=True)
def regularized_inverse(inertia_inv, condition_limit, inertia):
    """Λ from Λ⁻¹ by the documented rule, written into ``inertia``; returns (damped modes, ok)."""
    n = inertia_inv.shape[0]
    factor, ok = cholesky(inertia_inv, False)
    if ok:
        cho_inverse(factor, inertia)
        if frobenius_sq(inertia_inv) * frobenius_sq(inertia) < condition_limit**2:
            return 0, True
    if not np.all(np.isfinite(inertia_inv)):
        return 0, False
    eigenvalues, vectors = np.linalg.eigh(0.5 * (inertia_inv + inertia_inv.T))  # ascending
    largest = eigenvalues[-1]
    if not (np.isfinite(largest) and largest > 0.0):
        return 0, False
    floor = largest / condition_limit
    inverted = np.empty(n)
    damped = 0
    for i in range(n):
        if eigenvalues[i] < floor:
            inverted[i] = max(eigenvalues[i], 0.0) / floor**2
            damped += 1
        else:
            inverted[i] = 1.0 / eigenvalues[i]
    inertia[:, :] = mm(vectors * inverted, np.ascontiguousarray(vectors.T))
    return damped, True


@numba.njit(cache=True)
def task_dynamics(
    mass_upper, nle, com_jacobian, weight, damping, velocity, jacobian, accel_bias, condition_limit,
    task_velocity, gravity, bias, minv_jt, inertia, bias_wrench, gravity_wrench,
):  # fmt: skip
    """Fills ẋ, g, c, M⁻¹Jᵀ, Λ, μ, γ (the last seven arguments, fresh arrays from the caller: numba
    then boxes no new arrays); returns (status, damped modes).

    ẋ = J q̇, g = J_comᵀ(−m g_world), c = nle − g + D q̇, Λ⁻¹ = J M⁻¹ Jᵀ, μ = Λ(J M⁻¹ c − J̇q̇), γ = Λ J M⁻¹ g.
    """
    task_velocity[:] = mv(jacobian, velocity)
    gravity[:] = tmv(com_jacobian, weight)
    bias[:] = nle - gravity + damping * velocity
    factor, ok = cholesky(mass_upper, False)
    if not ok:
        return MASS_NOT_DEFINITE, 0
    cho_solve_transposed_into(factor, jacobian, minv_jt)
    damped, ok = regularized_inverse(mm(jacobian, minv_jt), condition_limit, inertia)
    if not ok:
        return NO_EIGEN_DECOMPOSITION, damped
    bias_wrench[:] = mv(inertia, tmv(minv_jt, bias) - accel_bias)
    gravity_wrench[:] = mv(inertia, tmv(minv_jt, gravity))
    return OK, damped


@numba.njit(cache=True)
def limited_torque(jacobian, wrench, gravity_wrench, gravity_torque, extra_torque, previous, lower, upper, step, out):
    """Writes τ into ``out``; returns (finite, torque limit acted, rate limit acted). A
    non-finite τ is replaced by the previous torque before the clip."""
    torque = tmv(jacobian, wrench - gravity_wrench) + gravity_torque + extra_torque
    finite = np.all(np.isfinite(torque))
    if not finite:
        torque = previous.copy()
    torque_acted, rate_acted = False, False
    for i in range(torque.shape[0]):
        boxed = min(max(torque[i], lower[i]), upper[i])
        out[i] = min(max(torque[i], max(lower[i], previous[i] - step)), min(upper[i], previous[i] + step))
        torque_acted |= boxed != torque[i]
        rate_acted |= out[i] != boxed
    return finite, torque_acted, rate_acted
