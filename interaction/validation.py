"""Checks used when objects are built: shapes, finiteness, symmetry and definiteness.

They run at construction time, never on the control hot path, except :func:`all_plausible` and
:func:`is_rotation`, the two cheap run-time checks the laws make on each measurement, and
:func:`plausible_pose_measurement`, both in one compiled call for the 6-D laws' tick.
"""

from __future__ import annotations

import numba
import numpy as np

from interaction.errors import GainError, ShapeError

_SYMMETRY_RTOL = 1e-9


def as_vector(name: str, value: object, size: int) -> np.ndarray:
    """Return ``value`` as a new read-only float64 vector of length ``size``.

    Raises:
        ShapeError: if it does not have shape ``(size,)``.
    """
    array = np.array(value, dtype=float)
    if array.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},), got {array.shape}")
    array.setflags(write=False)
    return array


def as_matrix(name: str, value: object, size: int) -> np.ndarray:
    """Return ``value`` as a new read-only ``size x size`` float64 matrix.

    A vector of length ``size`` is taken as the diagonal, a scalar as a multiple of the identity.
    """
    array = np.array(value, dtype=float)
    if array.ndim == 0:
        array = float(array) * np.eye(size)
    elif array.shape == (size,):
        array = np.diag(array)
    if array.shape != (size, size):
        raise ShapeError(f"{name} must be a scalar, a ({size},) diagonal or a ({size}, {size}) matrix, got shape {array.shape}")
    array.setflags(write=False)
    return array


def check_finite(name: str, array: np.ndarray) -> None:
    """Raise :class:`GainError` if ``array`` holds NaN or Inf."""
    if not np.all(np.isfinite(array)):
        raise GainError(f"{name} must be finite, got {array.tolist()}")


def check_symmetric_definite(name: str, matrix: np.ndarray, *, definite: bool) -> None:
    """Raise :class:`GainError` unless ``matrix`` is finite, symmetric and positive (semi)definite.

    Args:
        name: the gain's name, used in the message.
        matrix: a square matrix.
        definite: require positive definite; otherwise positive semidefinite.
    """
    check_finite(name, matrix)
    scale = max(1.0, float(np.max(np.abs(matrix))))
    if np.max(np.abs(matrix - matrix.T)) > _SYMMETRY_RTOL * scale:
        raise GainError(f"{name} must be symmetric, got asymmetry {np.max(np.abs(matrix - matrix.T)):.3g}")
    eigenvalues = np.linalg.eigvalsh(matrix)
    floor = _SYMMETRY_RTOL * scale
    if definite and eigenvalues.min() <= floor:
        raise GainError(f"{name} must be symmetric positive definite, got eigenvalues {np.round(eigenvalues, 6).tolist()}")
    if not definite and eigenvalues.min() < -floor:
        raise GainError(f"{name} must be symmetric positive semidefinite, got eigenvalues {np.round(eigenvalues, 6).tolist()}")


PLAUSIBLE_MAGNITUDE = 1e6
"""The largest norm a measured or commanded vector may have, in SI units ([m], [m/s], [N], [N·m],
[rad], …). Beyond it a sample is corrupt, like a NaN: no sensor of these robots measures a
meganewton, no tool moves at a thousand km/s, no joint turns a million radians. Finite but absurd
values are bad input (a 1e150 N wrench sample is not a push)."""


def all_plausible(*vectors: np.ndarray) -> bool:
    """True if the 1-D arrays, taken as one vector, are finite with norm ≤ :data:`PLAUSIBLE_MAGNITUDE`.

    One concatenation and one dot product (cheaper than ``np.isfinite(a).all()`` per array); a NaN
    fails the comparison, an Inf or an overflow exceeds the bound.
    """
    flat = np.concatenate(vectors) if len(vectors) > 1 else vectors[0]
    return float(flat @ flat) <= PLAUSIBLE_MAGNITUDE * PLAUSIBLE_MAGNITUDE


ROTATION_TOLERANCE = 1e-6
"""How far RᵀR may be from I, entry by entry, for R to be taken as a rotation (a measured pose
that went through float32 or a quaternion of norm 1 ± 1e-7 passes; 2·I, a reflection does not)."""


@numba.njit(cache=True)
def is_rotation(R: np.ndarray) -> bool:
    """True if R is a proper rotation: finite, RᵀR = I within :data:`ROTATION_TOLERANCE`, det R > 0."""
    for i in range(3):
        for j in range(3):
            dot = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            if not abs(dot - (1.0 if i == j else 0.0)) <= ROTATION_TOLERANCE:  # False for NaN too
                return False
    det = R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0]) + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    return det > 0.0


@numba.njit(cache=True)
def plausible_pose_measurement(R, translation, twist, wrench, accel) -> bool:
    """``is_rotation(R) and all_plausible(translation, twist, wrench, accel)`` in one compiled call
    (the measured tool pose, twist, wrench and acceleration of a 6-D law's tick; pass zeros for an
    acceleration that is not measured)."""
    total = sum_of_squares(translation) + sum_of_squares(twist) + sum_of_squares(wrench) + sum_of_squares(accel)
    return total <= PLAUSIBLE_MAGNITUDE * PLAUSIBLE_MAGNITUDE and is_rotation(R)


@numba.njit(cache=True)
def sum_of_squares(values) -> float:
    """Σ xᵢ² over an array of any shape (compiled; a compiled check compares it with
    :data:`PLAUSIBLE_MAGNITUDE` squared, as :func:`all_plausible` does)."""
    total = 0.0
    for value in values.flat:
        total += value * value
    return total
