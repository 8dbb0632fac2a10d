"""Checks used when objects are built: shapes, finiteness, symmetry and definiteness.

They run at construction time, never on the control hot path (except :func:`all_finite`,
which is the one cheap run-time check the laws make on each measurement).
"""

from __future__ import annotations

import math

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


def all_finite(*vectors: np.ndarray) -> bool:
    """True if every entry of every 1-D array is finite (and its square does not overflow).

    One concatenation and one dot product (cheaper than ``np.isfinite(a).all()`` per array).
    """
    flat = np.concatenate(vectors) if len(vectors) > 1 else vectors[0]
    return math.isfinite(float(flat @ flat))
