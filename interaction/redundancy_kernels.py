"""Compiled per-tick numerics of seed 004's two redundancy laws (numba, ``cache=True``).

Each kernel takes the joint-space terms a platform supplies (M, C, c + g, J, J̇) and the law's
state and gains, decomposes (seed 004 eq. (20)–(25), the basis of :mod:`interaction.redundancy`)
and returns the torque. Both laws are written as the accelerations of the extended coordinates,
α_x = ẍ − J̇q̇ and α_ϑ = ϑ̇ − Ż#q̇, realised by τ = JᵀΞ_xα_x + MZα_ϑ + c + g (eq. (25) solved for
τ; the identities are in :mod:`interaction.redundancy`), so no J#, Z# or η matrix is formed.
Tests check every torque against eq. (35)–(36) written with those matrices.

Why compiled: the same numerics in numpy are ~100 calls of 0.3–1 µs each (73 µs per tick on the
development machine); compiled, with loops for the small products, the kernel takes ~7 µs and the
whole controller tick ~34 µs (``interact bench arm.nullspace_step``). The first call in a fresh
environment compiles both kernels (~7 s); numba caches the result on disk.

Status codes: 0 ok; 1 M not positive definite; 2 J M⁻¹ Jᵀ not (the task is singular); 3 J_a
singular (‖J_a⁻¹J_b‖_F above the basis limit); 4 ZᵀMZ not positive definite.
"""

from __future__ import annotations

import numba
import numpy as np

from interaction.small_linalg import cho_solve, cho_solve_vector, cholesky, full, lu_solve, mm, mv, tmm, tmv

OK, MASS_NOT_DEFINITE, TASK_SINGULAR, SPLIT_SINGULAR, NULL_NOT_DEFINITE = 0, 1, 2, 3, 4
STATUS_MESSAGES = {
    MASS_NOT_DEFINITE: "the mass matrix is not positive definite",
    TASK_SINGULAR: "J M⁻¹ Jᵀ is not positive definite (the task is singular here)",
    SPLIT_SINGULAR: "J_a of the null-space basis split is singular here; choose another split",
    NULL_NOT_DEFINITE: "ZᵀMZ is not positive definite",
}


@numba.njit(cache=True)
def _decompose(mass_upper, jacobian, jacobian_rate, velocity, independent, redundant, basis_limit_sq):
    """The factors both laws use: M, M⁻¹Jᵀ, JM⁻¹Jᵀ and its factor, Z, Ż, MZ, the factor of
    ZᵀMZ, ϑ and w = q̇ − Zϑ; plus a status code."""
    n, m = jacobian.shape[1], jacobian.shape[0]
    r = n - m
    mass = full(mass_upper)
    mass_factor, ok = cholesky(mass_upper, False)
    empty = np.zeros((0, 0))
    if not ok:
        return MASS_NOT_DEFINITE, mass, empty, empty, empty, empty, empty, empty, empty, np.zeros(0), np.zeros(0)
    minv_jt = cho_solve(mass_factor, jacobian.T.copy())
    task_inverse_inertia = mm(jacobian, minv_jt)
    task_factor, ok = cholesky(task_inverse_inertia, False)
    if not ok:
        return TASK_SINGULAR, mass, minv_jt, task_inverse_inertia, task_factor, empty, empty, empty, empty, np.zeros(0), np.zeros(0)
    j_a = np.empty((m, m))
    j_b = np.empty((m, r))
    for i in range(m):
        for k in range(m):
            j_a[i, k] = jacobian[i, independent[k]]
        for k in range(r):
            j_b[i, k] = jacobian[i, redundant[k]]
    solved, ok = lu_solve(j_a, j_b)  # J_a⁻¹J_b
    basis = np.zeros((n, r))
    for c in range(r):
        basis[redundant[c], c] = 1.0
        for k in range(m):
            basis[independent[k], c] = -solved[k, c]
    if not (ok and np.sum(solved**2) < basis_limit_sq):
        return SPLIT_SINGULAR, mass, minv_jt, task_inverse_inertia, task_factor, basis, empty, empty, empty, np.zeros(0), np.zeros(0)
    basis_rate_a, _ = lu_solve(j_a, mm(jacobian_rate, basis))  # Ż_a = −J_a⁻¹ J̇ Z, Ż_b = 0
    basis_rate = np.zeros((n, r))
    for c in range(r):
        for k in range(m):
            basis_rate[independent[k], c] = -basis_rate_a[k, c]
    m_basis = mm(mass, basis)
    null_factor, ok = cholesky(tmm(basis, m_basis), False)
    if not ok:
        return NULL_NOT_DEFINITE, mass, minv_jt, task_inverse_inertia, task_factor, basis, basis_rate, m_basis, null_factor, np.zeros(0), np.zeros(0)
    null_velocity = cho_solve_vector(null_factor, tmv(m_basis, velocity))
    task_share = velocity - mv(basis, null_velocity)
    return OK, mass, minv_jt, task_inverse_inertia, task_factor, basis, basis_rate, m_basis, null_factor, null_velocity, task_share


@numba.njit(cache=True)
def multi_priority_torque(
    mass_upper, coriolis, nonlinear_torque, jacobian, jacobian_rate, position, velocity, independent, redundant, basis_limit_sq,
    task_position, task_velocity, reference_position, reference_velocity, reference_accel,
    sliding_gain, damping, null_damping, null_stiffness, posture, disturbance_estimate,
):  # fmt: skip
    """Seed 004 eq. (26)–(36) (signs of :mod:`interaction.multi_priority`); returns (τ, J#z, status).

    α_x = ẍ_s − Ξ_x⁻¹(B z + η_xx z) − J̇q̇ − JM⁻¹τ̂, with Ξ_x⁻¹η_xx z = JM⁻¹C(J#z) − J̇(J#z);
    α_ϑ = −Ξ_ϑ⁻¹(K_vϑ + ZᵀK_φq̃ + Zᵀ(Cq̇ + Cᵀw) + ŻᵀMw), the last two = η_ϑϑϑ + Ξ_ϑŻ#q̇.
    """
    status, mass, minv_jt, task_inverse_inertia, task_factor, basis, basis_rate, m_basis, null_factor, null_velocity, task_share = _decompose(
        mass_upper, jacobian, jacobian_rate, velocity, independent, redundant, basis_limit_sq
    )
    if status != OK:
        return np.zeros(velocity.shape[0]), np.zeros(velocity.shape[0]), status
    error = task_position - reference_position
    error_rate = task_velocity - reference_velocity
    sliding = error_rate + mv(sliding_gain, error)
    sliding_joint = mv(minv_jt, cho_solve_vector(task_factor, sliding))
    task_accel = (
        reference_accel
        - mv(sliding_gain, error_rate)
        - mv(task_inverse_inertia, mv(damping, sliding))
        - (tmv(minv_jt, mv(coriolis, sliding_joint)) - mv(jacobian_rate, sliding_joint))
        - mv(jacobian_rate, velocity)
        - tmv(minv_jt, disturbance_estimate)
    )
    null_terms = tmv(basis, mv(coriolis, velocity) + tmv(coriolis, task_share)) + tmv(basis_rate, mv(mass, task_share))
    null_feedback = mv(null_damping, null_velocity) + tmv(basis, mv(null_stiffness, position - posture))
    null_accel = -cho_solve_vector(null_factor, null_feedback + null_terms)
    torque = tmv(jacobian, cho_solve_vector(task_factor, task_accel)) + mv(m_basis, null_accel) + nonlinear_torque
    return torque, sliding_joint, OK


@numba.njit(cache=True)
def projected_posture_torque(
    mass_upper, nonlinear_torque, jacobian, jacobian_rate, position, velocity, independent, redundant, basis_limit_sq,
    task_position, task_velocity, reference_position, reference_velocity, reference_accel,
    stiffness, damping, null_stiffness, joint_damping, posture,
):  # fmt: skip
    """The comparison law [47]: α_x = ẍ_r − Ξ_x⁻¹(Bė + Ke) − J̇q̇, α_ϑ = Ξ_ϑ⁻¹Zᵀτ₀ with
    τ₀ = −K_φq̃ − Dq̇ (so MZα_ϑ = Nτ₀); returns (τ, status)."""
    status, mass, minv_jt, task_inverse_inertia, task_factor, basis, basis_rate, m_basis, null_factor, null_velocity, task_share = _decompose(
        mass_upper, jacobian, jacobian_rate, velocity, independent, redundant, basis_limit_sq
    )
    if status != OK:
        return np.zeros(velocity.shape[0]), status
    error = task_position - reference_position
    error_rate = task_velocity - reference_velocity
    task_accel = reference_accel - mv(task_inverse_inertia, mv(damping, error_rate) + mv(stiffness, error)) - mv(jacobian_rate, velocity)
    posture_torque = -mv(null_stiffness, position - posture) - mv(joint_damping, velocity)
    null_accel = cho_solve_vector(null_factor, tmv(basis, posture_torque))
    torque = tmv(jacobian, cho_solve_vector(task_factor, task_accel)) + mv(m_basis, null_accel) + nonlinear_torque
    return torque, OK
