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

OK, MASS_NOT_DEFINITE, TASK_SINGULAR, SPLIT_SINGULAR, NULL_NOT_DEFINITE = 0, 1, 2, 3, 4
STATUS_MESSAGES = {
    MASS_NOT_DEFINITE: "the mass matrix is not positive definite",
    TASK_SINGULAR: "J M⁻¹ Jᵀ is not positive definite (the task is singular here)",
    SPLIT_SINGULAR: "J_a of the null-space basis split is singular here; choose another split",
    NULL_NOT_DEFINITE: "ZᵀMZ is not positive definite",
}


PIVOT_TOLERANCE = 1e-12
"""A pivot below this fraction of its column's scale is taken as zero (numerically singular)."""


@numba.njit(cache=True)
def _cholesky(matrix, lower_triangle):
    """Lower Cholesky factor of a symmetric matrix of which only the upper triangle is read
    (``lower_triangle`` False) or only the lower; returns (L, ok), ok False when a pivot is not
    positive relative to its diagonal entry."""
    n = matrix.shape[0]
    factor = np.zeros((n, n))
    for j in range(n):
        total = matrix[j, j]
        for k in range(j):
            total -= factor[j, k] * factor[j, k]
        if not total > PIVOT_TOLERANCE * abs(matrix[j, j]):
            return factor, False
        factor[j, j] = np.sqrt(total)
        for i in range(j + 1, n):
            total = matrix[i, j] if lower_triangle else matrix[j, i]
            for k in range(j):
                total -= factor[i, k] * factor[j, k]
            factor[i, j] = total / factor[j, j]
    return factor, True


@numba.njit(cache=True)
def _cho_solve(factor, rhs):
    """Solve L Lᵀ X = B for a matrix B (n × k)."""
    n, k = rhs.shape
    out = rhs.copy()
    for c in range(k):
        for i in range(n):
            total = out[i, c]
            for j in range(i):
                total -= factor[i, j] * out[j, c]
            out[i, c] = total / factor[i, i]
        for i in range(n - 1, -1, -1):
            total = out[i, c]
            for j in range(i + 1, n):
                total -= factor[j, i] * out[j, c]
            out[i, c] = total / factor[i, i]
    return out


@numba.njit(cache=True)
def _cho_solve_vector(factor, rhs):
    return _cho_solve(factor, rhs.reshape(-1, 1)).ravel()


@numba.njit(cache=True)
def _lu_solve(matrix, rhs):
    """Solve A X = B (A square, B n × k) by Gaussian elimination with partial pivoting;
    returns (X, ok), ok False when a pivot falls below the tolerance of A's largest entry."""
    n, k = rhs.shape
    a = matrix.copy()
    out = rhs.copy()
    scale = np.max(np.abs(a))
    for j in range(n):
        pivot = j + np.argmax(np.abs(a[j:, j]))
        if not abs(a[pivot, j]) > PIVOT_TOLERANCE * scale:
            return out, False
        if pivot != j:
            for c in range(n):
                a[j, c], a[pivot, c] = a[pivot, c], a[j, c]
            for c in range(k):
                out[j, c], out[pivot, c] = out[pivot, c], out[j, c]
        for i in range(j + 1, n):
            ratio = a[i, j] / a[j, j]
            for c in range(j, n):
                a[i, c] -= ratio * a[j, c]
            for c in range(k):
                out[i, c] -= ratio * out[j, c]
    for c in range(k):
        for i in range(n - 1, -1, -1):
            total = out[i, c]
            for j in range(i + 1, n):
                total -= a[i, j] * out[j, c]
            out[i, c] = total / a[i, i]
    return out, True


@numba.njit(cache=True)
def _mm(a, b):
    """A B by loops (cheaper than a BLAS call at these sizes)."""
    n, k = a.shape
    c = b.shape[1]
    out = np.zeros((n, c))
    for i in range(n):
        for j in range(k):
            aij = a[i, j]
            for l in range(c):
                out[i, l] += aij * b[j, l]
    return out


@numba.njit(cache=True)
def _tmm(a, b):
    """Aᵀ B."""
    k, n = a.shape
    c = b.shape[1]
    out = np.zeros((n, c))
    for j in range(k):
        for i in range(n):
            aji = a[j, i]
            for l in range(c):
                out[i, l] += aji * b[j, l]
    return out


@numba.njit(cache=True)
def _mv(a, x):
    """A x."""
    n, k = a.shape
    out = np.zeros(n)
    for i in range(n):
        total = 0.0
        for j in range(k):
            total += a[i, j] * x[j]
        out[i] = total
    return out


@numba.njit(cache=True)
def _tmv(a, x):
    """Aᵀ x."""
    k, n = a.shape
    out = np.zeros(n)
    for j in range(k):
        xj = x[j]
        for i in range(n):
            out[i] += a[j, i] * xj
    return out


@numba.njit(cache=True)
def _full(upper):
    n = upper.shape[0]
    full = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            full[i, j] = upper[i, j]
            full[j, i] = upper[i, j]
    return full


@numba.njit(cache=True)
def _decompose(mass_upper, jacobian, jacobian_rate, velocity, independent, redundant, basis_limit_sq):
    """The factors both laws use: M, M⁻¹Jᵀ, JM⁻¹Jᵀ and its factor, Z, Ż, MZ, the factor of
    ZᵀMZ, ϑ and w = q̇ − Zϑ; plus a status code."""
    n, m = jacobian.shape[1], jacobian.shape[0]
    r = n - m
    mass = _full(mass_upper)
    mass_factor, ok = _cholesky(mass_upper, False)
    empty = np.zeros((0, 0))
    if not ok:
        return MASS_NOT_DEFINITE, mass, empty, empty, empty, empty, empty, empty, empty, np.zeros(0), np.zeros(0)
    minv_jt = _cho_solve(mass_factor, jacobian.T.copy())
    task_inverse_inertia = _mm(jacobian, minv_jt)
    task_factor, ok = _cholesky(task_inverse_inertia, False)
    if not ok:
        return TASK_SINGULAR, mass, minv_jt, task_inverse_inertia, task_factor, empty, empty, empty, empty, np.zeros(0), np.zeros(0)
    j_a = np.empty((m, m))
    j_b = np.empty((m, r))
    for i in range(m):
        for k in range(m):
            j_a[i, k] = jacobian[i, independent[k]]
        for k in range(r):
            j_b[i, k] = jacobian[i, redundant[k]]
    solved, ok = _lu_solve(j_a, j_b)  # J_a⁻¹J_b
    basis = np.zeros((n, r))
    for c in range(r):
        basis[redundant[c], c] = 1.0
        for k in range(m):
            basis[independent[k], c] = -solved[k, c]
    if not (ok and np.sum(solved**2) < basis_limit_sq):
        return SPLIT_SINGULAR, mass, minv_jt, task_inverse_inertia, task_factor, basis, empty, empty, empty, np.zeros(0), np.zeros(0)
    basis_rate_a, _ = _lu_solve(j_a, _mm(jacobian_rate, basis))  # Ż_a = −J_a⁻¹ J̇ Z, Ż_b = 0
    basis_rate = np.zeros((n, r))
    for c in range(r):
        for k in range(m):
            basis_rate[independent[k], c] = -basis_rate_a[k, c]
    m_basis = _mm(mass, basis)
    null_factor, ok = _cholesky(_tmm(basis, m_basis), False)
    if not ok:
        return NULL_NOT_DEFINITE, mass, minv_jt, task_inverse_inertia, task_factor, basis, basis_rate, m_basis, null_factor, np.zeros(0), np.zeros(0)
    null_velocity = _cho_solve_vector(null_factor, _tmv(m_basis, velocity))
    task_share = velocity - _mv(basis, null_velocity)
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
    sliding = error_rate + _mv(sliding_gain, error)
    sliding_joint = _mv(minv_jt, _cho_solve_vector(task_factor, sliding))
    task_accel = (
        reference_accel
        - _mv(sliding_gain, error_rate)
        - _mv(task_inverse_inertia, _mv(damping, sliding))
        - (_tmv(minv_jt, _mv(coriolis, sliding_joint)) - _mv(jacobian_rate, sliding_joint))
        - _mv(jacobian_rate, velocity)
        - _tmv(minv_jt, disturbance_estimate)
    )
    null_terms = _tmv(basis, _mv(coriolis, velocity) + _tmv(coriolis, task_share)) + _tmv(basis_rate, _mv(mass, task_share))
    null_feedback = _mv(null_damping, null_velocity) + _tmv(basis, _mv(null_stiffness, position - posture))
    null_accel = -_cho_solve_vector(null_factor, null_feedback + null_terms)
    torque = _tmv(jacobian, _cho_solve_vector(task_factor, task_accel)) + _mv(m_basis, null_accel) + nonlinear_torque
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
    task_accel = reference_accel - _mv(task_inverse_inertia, _mv(damping, error_rate) + _mv(stiffness, error)) - _mv(jacobian_rate, velocity)
    posture_torque = -_mv(null_stiffness, position - posture) - _mv(joint_damping, velocity)
    null_accel = _cho_solve_vector(null_factor, _tmv(basis, posture_torque))
    torque = _tmv(jacobian, _cho_solve_vector(task_factor, task_accel)) + _mv(m_basis, null_accel) + nonlinear_torque
    return torque, OK
