"""Small dense linear algebra compiled with numba, for the per-tick kernels (n ≤ ~12).

Cholesky and LU solves that report a numerically singular matrix instead of raising, and matrix
products written as loops: at these sizes a BLAS call costs more than the arithmetic.
"""

from __future__ import annotations

import numba
import numpy as np

PIVOT_TOLERANCE = 1e-12
"""A pivot below this fraction of its column's scale is taken as zero (numerically singular)."""


@numba.njit(cache=True)
def cholesky(matrix, lower_triangle):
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
def cho_solve_in_place(factor, out):
    """Overwrite B (n × k) with the solution X of L Lᵀ X = B."""
    n, k = out.shape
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


@numba.njit(cache=True)
def cho_solve(factor, rhs):
    """Solve L Lᵀ X = B for a matrix B (n × k)."""
    out = rhs.copy()
    cho_solve_in_place(factor, out)
    return out


@numba.njit(cache=True)
def cho_solve_vector(factor, rhs):
    return cho_solve(factor, rhs.reshape(-1, 1)).ravel()


@numba.njit(cache=True)
def lu_solve(matrix, rhs):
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
def mm(a, b):
    """A B by loops (cheaper than a BLAS call at these sizes)."""
    n, k = a.shape
    c = b.shape[1]
    out = np.zeros((n, c))
    for i in range(n):
        for j in range(k):
            aij = a[i, j]
            for col in range(c):
                out[i, col] += aij * b[j, col]
    return out


@numba.njit(cache=True)
def tmm(a, b):
    """Aᵀ B."""
    k, n = a.shape
    c = b.shape[1]
    out = np.zeros((n, c))
    for j in range(k):
        for i in range(n):
            aji = a[j, i]
            for col in range(c):
                out[i, col] += aji * b[j, col]
    return out


@numba.njit(cache=True)
def mv(a, x):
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
def tmv(a, x):
    """Aᵀ x."""
    k, n = a.shape
    out = np.zeros(n)
    for j in range(k):
        xj = x[j]
        for i in range(n):
            out[i] += a[j, i] * xj
    return out


@numba.njit(cache=True)
def full(upper):
    n = upper.shape[0]
    full = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            full[i, j] = upper[i, j]
            full[j, i] = upper[i, j]
    return full


@numba.njit(cache=True)
def cho_inverse(factor, out):
    """(L Lᵀ)⁻¹ written into ``out``."""
    n = out.shape[0]
    for i in range(n):  # loops: a slice assignment costs more than these 36 stores
        for j in range(n):
            out[i, j] = 1.0 if i == j else 0.0
    cho_solve_in_place(factor, out)


@numba.njit(cache=True)
def cho_solve_transposed_into(factor, matrix, out):
    """(L Lᵀ)⁻¹ Aᵀ written into ``out`` (A is k × n, out n × k)."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = matrix[j, i]
    cho_solve_in_place(factor, out)


@numba.njit(cache=True)
def frobenius_sq(matrix):
    """‖A‖_F²."""
    total = 0.0
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            total += matrix[i, j] * matrix[i, j]
    return total
