"""Compiled per-tick numerics of the arm's task space and torque map (numba, ``cache=True``).

:func:`tick_terms` (for :class:`~platforms.arm.task_space.ArmTaskSpace`): from (q, q̇) and the chain read
from Pinocchio's model, one call returns the tool's pose and twist, the task Jacobian J and J̇q̇, M, g, c
(:mod:`platforms.arm.chain_dynamics`), then (:func:`task_dynamics`) M⁻¹Jᵀ and Λ, μ, γ with the regularisation rule of
:mod:`platforms.arm.task_space`: the exact inverse through Cholesky while the bound
‖Λ⁻¹‖_F‖Λ‖_F on cond(Λ⁻¹) stays below κ_max, else the per-mode rule on the eigenvalues.

Status codes: 0 ok; 1 M not positive definite; 2 Λ⁻¹ has no usable eigen decomposition; 3 q or q̇
not finite (or so large that its squares overflow).

:func:`limited_torque` (for :class:`~platforms.arm.actuation.TorqueMap`): τ = Jᵀ(W − γ) + g + extra,
then one clip to the intersection of the torque box and the rate box around the previous torque.

The first call in a fresh environment compiles (a few seconds); numba caches the result on disk.
"""

from __future__ import annotations

import numba
import numpy as np

from interaction.small_linalg import cho_inverse, cho_solve_transposed_into, cholesky, frobenius_sq, mm, mv, tmv
from platforms.arm.chain_dynamics import chain_terms

OK, MASS_NOT_DEFINITE, NO_EIGEN_DECOMPOSITION, STATE_NOT_FINITE = 0, 1, 2, 3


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
def task_dynamics(mass_upper, gravity, bias, jacobian, accel_bias, condition_limit, minv_jt, inertia, bias_wrench, gravity_wrench):
    """Fills M⁻¹Jᵀ, Λ, μ, γ (the last four arguments) from M (upper triangle read), g, c (with
    the joint damping) and J, J̇q̇; returns (status, damped modes).

    Λ⁻¹ = J M⁻¹ Jᵀ, μ = Λ(J M⁻¹ c − J̇q̇), γ = Λ J M⁻¹ g.
    """
    factor, ok = cholesky(mass_upper, False)
    if not ok:
        return MASS_NOT_DEFINITE, 0
    cho_solve_transposed_into(factor, jacobian, minv_jt)
    damped, ok = regularized_inverse(mm(jacobian, minv_jt), condition_limit, inertia)
    if not ok:
        return NO_EIGEN_DECOMPOSITION, damped
    bias_part = mv(inertia, tmv(minv_jt, bias) - accel_bias)
    gravity_part = mv(inertia, tmv(minv_jt, gravity))
    for i in range(bias_part.shape[0]):  # a loop: a numba slice assignment costs more
        bias_wrench[i], gravity_wrench[i] = bias_part[i], gravity_part[i]
    return OK, damped


TICK_ROWS = 34
"""Rows of :func:`tick_terms`'s output (6 columns; a 6-joint arm): 0–2 R_world_tool (columns 0–2),
3 p_world_tool (0–2), 4 the tool's body twist (LOCAL), 5 J̇q̇ of the task, 6 g, 7 c (with the joint
damping), 8 μ, 9 γ, 10–15 J (task rows), 16–21 M, 22–27 M⁻¹Jᵀ, 28–33 Λ (a 3-D task: the first 3
rows/columns of its blocks)."""


@numba.njit(cache=True)
def tick_terms(parameters, position, velocity, condition_limit, position_task, out):
    """Everything :class:`~platforms.arm.task_space.ArmTaskSpace` gives per tick, in one call:
    the chain's terms (:func:`~platforms.arm.chain_dynamics.chain_terms`), the task Jacobian and
    J̇q̇ (6-D: the tool's LOCAL ones; 3-D, ``position_task``: the tool origin's in world axes,
    LOCAL_WORLD_ALIGNED linear rows, with the classical acceleration R(a + ω × v)), then
    :func:`task_dynamics`. Writes the rows of :data:`TICK_ROWS` into ``out``; returns (status, damped modes)."""
    n = position.shape[0]
    if not np.isfinite(position.dot(position) + velocity.dot(velocity)):
        return STATE_NOT_FINITE, 0
    # Contiguous temporaries, copied into ``out`` at the end: views of ``out`` would compile the kernels
    # below a second time, for non-contiguous arrays (seconds of numba compilation, once per environment).
    R, p, twist, local_jacobian, local_accel = np.empty((3, 3)), np.empty(3), np.empty(6), np.empty((6, n)), np.empty(6)
    mass, nle, gravity = np.empty((n, n)), np.empty(n), np.empty(n)
    chain_terms(parameters, position, velocity, R, p, twist, local_jacobian, local_accel, mass, nle, gravity)
    bias = np.empty(n)
    for i in range(n):
        bias[i] = nle[i] - gravity[i] + parameters[i, 29] * velocity[i]
    if position_task:
        m = 3
        jacobian, accel = np.empty((3, n)), np.empty(3)
        v, w, a = twist[0:3], twist[3:6], local_accel
        classical = np.empty(3)
        classical[0] = a[0] + w[1] * v[2] - w[2] * v[1]
        classical[1] = a[1] + w[2] * v[0] - w[0] * v[2]
        classical[2] = a[2] + w[0] * v[1] - w[1] * v[0]
        for r in range(3):
            accel[r] = R[r, 0] * classical[0] + R[r, 1] * classical[1] + R[r, 2] * classical[2]
            for c in range(n):
                jacobian[r, c] = R[r, 0] * local_jacobian[0, c] + R[r, 1] * local_jacobian[1, c] + R[r, 2] * local_jacobian[2, c]
    else:
        m = 6
        jacobian, accel = local_jacobian, local_accel
    minv_jt, inertia, bias_wrench, gravity_wrench = np.empty((n, m)), np.empty((m, m)), np.empty(m), np.empty(m)
    status, damped = task_dynamics(mass, gravity, bias, jacobian, accel, condition_limit, minv_jt, inertia, bias_wrench, gravity_wrench)
    _rows_into(R, out, 0)  # loops: a numba slice assignment costs more than the copy
    _row_into(p, out, 3)
    _row_into(twist, out, 4)
    _row_into(accel, out, 5)
    _row_into(gravity, out, 6)
    _row_into(bias, out, 7)
    _row_into(bias_wrench, out, 8)
    _row_into(gravity_wrench, out, 9)
    _rows_into(jacobian, out, 10)
    _rows_into(mass, out, 16)
    _rows_into(minv_jt, out, 22)
    _rows_into(inertia, out, 28)
    return status, damped


@numba.njit(cache=True, inline="always")
def _row_into(vector, out, row):
    """out[row, :len] = vector."""
    for c in range(vector.shape[0]):
        out[row, c] = vector[c]


@numba.njit(cache=True, inline="always")
def _rows_into(matrix, out, row):
    """out[row : row + rows, :columns] = matrix."""
    for r in range(matrix.shape[0]):
        for c in range(matrix.shape[1]):
            out[row + r, c] = matrix[r, c]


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
