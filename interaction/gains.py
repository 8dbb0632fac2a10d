"""Gains as frozen, validated records (arrays read-only, checked when built).

Every matrix argument accepts a scalar (times identity), a diagonal vector or a full matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from interaction.errors import GainError
from interaction.validation import as_matrix, check_finite, check_symmetric_definite


def _dimension(*values: object) -> int:
    for value in values:
        shape = np.shape(value)
        if shape:
            return shape[0]
    raise GainError("cannot infer the dimension from scalars alone: pass one gain as a vector or matrix")


def _freeze_matrices(gains: object, definiteness: dict[str, bool]) -> None:
    """Replace each named field of a frozen dataclass by its validated, read-only n×n matrix.

    ``definiteness`` maps field name to True (positive definite) or False (semidefinite).
    """
    n = _dimension(*(getattr(gains, name) for name in definiteness))
    for name, definite in definiteness.items():
        matrix = as_matrix(name, getattr(gains, name), n)
        check_symmetric_definite(name, matrix, definite=definite)
        object.__setattr__(gains, name, matrix)


def _check_positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise GainError(f"{name} must be a finite positive number, got {value}")


@dataclass(frozen=True)
class ImpedanceGains:
    """Desired impedance 𝔐 q̈ + 𝔅 q̇ + 𝔎 q = W_ext (seed 000; seed 001 eq. (13)).

    For the 6-D laws the order is (translation, rotation), matching twists (v, ω).

    Attributes:
        inertia: 𝔐, symmetric positive definite [kg | kg·m²].
        damping: 𝔅, symmetric positive definite [N·s/m | N·m·s/rad].
        stiffness: 𝔎, symmetric positive semidefinite (zero for pure hand guiding) [N/m | N·m/rad].
    """

    inertia: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    inertia_inv: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _freeze_matrices(self, {"inertia": True, "damping": True, "stiffness": False})
        object.__setattr__(self, "inertia_inv", _frozen(np.linalg.inv(self.inertia)))

    @property
    def dimension(self) -> int:
        """n: 3 for a point in R³, 6 for a rigid body on SE(3)."""
        return self.inertia.shape[0]

    @classmethod
    def critically_damped(cls, stiffness: object, inertia: object, damping_ratio: float = 1.0) -> "ImpedanceGains":
        """Damping that gives every mode of (𝔐, 𝔎) the damping ratio ζ.

        With 𝔎 Φ = 𝔐 Φ Ω² and Φᵀ 𝔐 Φ = I (generalized eigenproblem), 𝔅 = 2ζ 𝔐 Φ Ω Φᵀ 𝔐,
        so that Φᵀ 𝔅 Φ = 2ζ Ω: each modal oscillator is m q̈ + 2ζω q̇ + ω² q.

        Args:
            stiffness: 𝔎, symmetric positive definite.
            inertia: 𝔐, symmetric positive definite.
            damping_ratio: ζ > 0 (1 is critical).
        """
        _check_positive("damping_ratio", damping_ratio)
        n = _dimension(stiffness, inertia)
        K = as_matrix("stiffness", stiffness, n)
        M = as_matrix("inertia", inertia, n)
        check_symmetric_definite("stiffness", K, definite=True)
        check_symmetric_definite("inertia", M, definite=True)
        omega_sq, modes = scipy.linalg.eigh(K, M)
        damping = 2.0 * damping_ratio * M @ modes @ np.diag(np.sqrt(omega_sq)) @ modes.T @ M
        return cls(inertia=M, damping=0.5 * (damping + damping.T), stiffness=K)

    @classmethod
    def spatial(
        cls,
        *,
        translational_stiffness: float,
        rotational_stiffness: float,
        mass: float,
        rotational_inertia: float,
        damping_ratio: float = 1.0,
    ) -> "ImpedanceGains":
        """Isotropic 6-D gains [N/m, N·m/rad, kg, kg·m²], critically damped per mode by default."""
        return cls.critically_damped(
            np.r_[np.full(3, translational_stiffness), np.full(3, rotational_stiffness)],
            np.r_[np.full(3, mass), np.full(3, rotational_inertia)],
            damping_ratio,
        )


@dataclass(frozen=True)
class ForceGains:
    """PI force control with feed-forward and velocity damping (seed 002).

    Attributes:
        proportional: K_fp, symmetric positive semidefinite, dimensionless.
        integral: K_fi, symmetric positive semidefinite [1/s].
        damping: K_damp, symmetric positive semidefinite [N·s/m | N·m·s/rad].
        integral_limit: bound on each component of ∫W_e dt [N·s | N·m·s] (anti-windup clamp).
        contact_threshold: the integral only runs while the measured wrench in the controlled
            directions exceeds this norm [N], i.e. in contact; 0 (default) integrates always.
            Stops the integral winding up on the free approach to a surface.
    """

    proportional: np.ndarray
    integral: np.ndarray
    damping: np.ndarray
    integral_limit: float = 50.0
    contact_threshold: float = 0.0

    def __post_init__(self) -> None:
        _freeze_matrices(self, {"proportional": False, "integral": False, "damping": False})
        _check_positive("integral_limit", self.integral_limit)
        if not (np.isfinite(self.contact_threshold) and self.contact_threshold >= 0):
            raise GainError(f"contact_threshold must be a finite number >= 0, got {self.contact_threshold}")

    @property
    def dimension(self) -> int:
        return self.proportional.shape[0]


@dataclass(frozen=True)
class MotionGains:
    """PID gains of a motion loop on a pose or joint error: K_p, K_i, K_d (seeds 002, 003).

    Attributes:
        proportional: K_p, symmetric positive definite [1/s²].
        derivative: K_d, symmetric positive definite [1/s].
        integral: K_i, symmetric positive semidefinite [1/s³]; zero by default.
        integral_limit: bound on each component of the error integral [m·s | rad·s].
    """

    proportional: np.ndarray
    derivative: np.ndarray
    integral: np.ndarray | float = 0.0
    integral_limit: float = 1.0

    def __post_init__(self) -> None:
        _freeze_matrices(self, {"proportional": True, "derivative": True, "integral": False})
        _check_positive("integral_limit", self.integral_limit)

    @property
    def dimension(self) -> int:
        return self.proportional.shape[0]

    @classmethod
    def critically_damped(cls, natural_frequency: float | np.ndarray, dimension: int) -> "MotionGains":
        """K_p = ω², K_d = 2ω per axis: error dynamics ë + 2ω ė + ω² e = 0 [rad/s]."""
        omega = np.broadcast_to(np.asarray(natural_frequency, dtype=float), (dimension,))
        check_finite("natural_frequency", omega)
        if np.any(omega <= 0):
            raise GainError(f"natural_frequency must be positive, got {omega.tolist()}")
        return cls(proportional=np.diag(omega**2), derivative=np.diag(2 * omega))


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array
