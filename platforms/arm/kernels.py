"""Compiled per-tick numerics of the arm's task space and torque map (numba, ``cache=True``).

:func:`task_dynamics` (for :class:`~platforms.arm.task_space.ArmTaskSpace`): from Pinocchio's M (upper triangle), nle, J_com and the task Jacobian J with its bias
acceleration J̇q̇, one call returns g, c, M⁻¹Jᵀ and Λ, μ, γ with the regularisation rule of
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

from interaction.small_linalg import cho_solve, cholesky, mm, mv, tmv

OK, MASS_NOT_DEFINITE, NO_EIGEN_DECOMPOSITION = 0, 1, 2


@numba.njit(cache=True)
def regularized_inverse(inertia_inv, condition_limit):
    """Λ from Λ⁻¹ by the documented rule; returns (Λ, damped modes, ok)."""
    n = inertia_inv.shape[0]
    factor, ok = cholesky(inertia_inv, False)
    if ok:
        inverse = cho_solve(factor, np.eye(n))
        if np.sum(inertia_inv**2) * np.sum(inverse**2) < condition_limit**2:
            return inverse, 0, True
    if not np.all(np.isfinite(inertia_inv)):
        return np.zeros((n, n)), 0, False
    eigenvalues, vectors = np.linalg.eigh(0.5 * (inertia_inv + inertia_inv.T))  # ascending
    largest = eigenvalues[-1]
    if not (np.isfinite(largest) and largest > 0.0):
        return np.zeros((n, n)), 0, False
    floor = largest / condition_limit
    inverted = np.empty(n)
    soft = 0
    for i in range(n):
        if eigenvalues[i] < floor:
            inverted[i] = max(eigenvalues[i], 0.0) / floor**2
            soft += 1
        else:
            inverted[i] = 1.0 / eigenvalues[i]
    scaled = vectors * inverted  # columns scaled
    return mm(scaled, np.ascontiguousarray(vectors.T)), soft, True


@numba.njit(cache=True)
def task_dynamics(mass_upper, nle, com_jacobian, weight, damping, velocity, jacobian, accel_bias, condition_limit):
    """Returns (status, g, c, M⁻¹Jᵀ, Λ, μ, γ, damped modes).

    g = J_comᵀ(−m g_world), c = nle − g + D q̇, Λ⁻¹ = J M⁻¹ Jᵀ, μ = Λ(J M⁻¹ c − J̇q̇), γ = Λ J M⁻¹ g.
    """
    n, m = velocity.shape[0], jacobian.shape[0]
    gravity = tmv(com_jacobian, weight)
    bias = nle - gravity + damping * velocity
    factor, ok = cholesky(mass_upper, False)
    if not ok:
        return MASS_NOT_DEFINITE, gravity, bias, np.zeros((n, m)), np.zeros((m, m)), np.zeros(m), np.zeros(m), 0
    minv_jt = cho_solve(factor, jacobian.T.copy())
    inertia, soft, ok = regularized_inverse(mm(jacobian, minv_jt), condition_limit)
    if not ok:
        return NO_EIGEN_DECOMPOSITION, gravity, bias, minv_jt, inertia, np.zeros(m), np.zeros(m), soft
    bias_wrench = mv(inertia, tmv(minv_jt, bias) - accel_bias)
    gravity_wrench = mv(inertia, tmv(minv_jt, gravity))
    return OK, gravity, bias, minv_jt, inertia, bias_wrench, gravity_wrench, soft


@numba.njit(cache=True)
def limited_torque(jacobian, wrench, gravity_wrench, gravity_torque, extra_torque, previous, lower, upper, step):
    """Returns (τ, finite, torque limit acted, rate limit acted); a non-finite τ is replaced by
    the previous torque before the clip."""
    torque = tmv(jacobian, wrench - gravity_wrench) + gravity_torque + extra_torque
    finite = np.all(np.isfinite(torque))
    if not finite:
        torque = previous.copy()
    out = np.empty(torque.shape[0])
    torque_acted, rate_acted = False, False
    for i in range(torque.shape[0]):
        boxed = min(max(torque[i], lower[i]), upper[i])
        out[i] = min(max(torque[i], max(lower[i], previous[i] - step)), min(upper[i], previous[i] + step))
        torque_acted |= boxed != torque[i]
        rate_acted |= out[i] != boxed
    return out, finite, torque_acted, rate_acted
