"""Spatial-vector algebra in this package's ordering: twists V = (v, ω), wrenches W = (f, τ).

Pinocchio orders its ``Motion`` and ``Force`` the same way, so ``pin.SE3.action`` is the twist
adjoint Ad_T used here. These helpers take and return plain arrays.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors, as [a]ₓ b (np.cross costs ~15 µs on tiny arrays, this 0.6 µs)."""
    return pin.skew(a).dot(b)


def twist_cross(twist_a: np.ndarray, twist_b: np.ndarray) -> np.ndarray:
    """ad_{V_a} V_b = (ω_a × v_b + v_a × ω_b, ω_a × ω_b), both twists in the same frame."""
    return pin.Motion(twist_a).cross(pin.Motion(twist_b)).vector


def vee_antisymmetric(matrix: np.ndarray) -> np.ndarray:
    """vee(as(A)): the vector of the antisymmetric part as(A) = (A − Aᵀ)/2 (seed 003's "as")."""
    return 0.5 * np.array(
        (matrix[2, 1] - matrix[1, 2], matrix[0, 2] - matrix[2, 0], matrix[1, 0] - matrix[0, 1])
    )


def yaw_of(R: np.ndarray) -> float:
    """Heading of a rotation about the vertical: the Z–Y–X yaw atan2(R₁₀, R₀₀) [rad]."""
    return math.atan2(R[1, 0], R[0, 0])

