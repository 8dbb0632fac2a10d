"""Identification of the carried body and the sensor bias: static poses, online RLS, change detection.

The measurement model, with no contact (:mod:`interaction.ft.payload` eq. (1), bias b):

    r = Y(V, A − a_g) π + b = Φ θ,   Φ = [Y  I₆],   θ = (π, b)                        (3)

(a) Static (V = A = 0): r_f = −m g_S + b_f, r_τ = g_S × (m c) + b_τ, so only m, m c and b (10
    unknowns) are identifiable; the first four columns of Y(0, −a_g) carry them. With N ≥ 2 poses
    whose gravity directions are not all parallel the stacked system has full rank (rank of
    [g]ₓ is 2, so the torque part needs two independent directions; the force part needs g to vary
    for m and b_f to separate). The poses are chosen so that g_S runs over the 12 vertices of an
    icosahedron (:func:`icosahedron_directions`): the directions sum to zero and their second
    moment is isotropic (Σ u uᵀ = 4 I), which makes the regressor's columns orthogonal (the bias
    decoupled from m and m c, the three torque columns [g]ₓ e_j of equal norm): the column-normalised
    condition number is 1 (:attr:`StaticIdentification.condition_number`). Clustered directions
    raise it (a tool that only tilts ±45° about hanging down: see the tests).
    The same linear model underlies Kubus, Kröger & Wahl, "On-line estimation of inertial parameters
    using a recursive total least-squares approach", IROS 2008; the bias enters as six more unknowns.
(b) Online: recursive least squares of all 16 unknowns of (3) with exponential forgetting λ
    (Ljung, "System Identification", 2nd ed. 1999, ch. 11, in the vector-measurement form):
        K = P Φᵀ (λ I + Φ P Φᵀ)⁻¹,  θ ← θ + K (r − Φ θ),  P ← (P − K Φ P) / λ.
    The 6 inertia entries need angular acceleration and velocity in several directions (an
    excitation motion); with λ < 1 old data are forgotten with time constant 1 / ((1 − λ) f), so a
    payload picked up mid-task is re-identified; :meth:`RecursiveInertialIdentification.restart`
    re-opens the covariance when a change is detected.
    The recursion itself is unconstrained: with noise and a motion that excites the inertia poorly,
    π̂ can describe no physical body (a negative mass or principal moment, moments that break the
    triangle inequality). :func:`physically_consistent` projects an estimate onto the consistent set,
    the pseudo-inertia J(π) positive semidefinite (Wensing, Kim & Slotine, "Linear matrix inequalities
    for physically consistent inertial parameter identification: a statistical perspective on the
    mass distribution", IEEE RA-L 3(1), 2018: J ⪰ 0 iff a non-negative mass density has these
    parameters), for use (compensation) without feeding the projection back into θ̂.
(c) Change detection in free motion: the whitened residual e = (r − Φ θ̂) / σ is χ² with 6 degrees
    of freedom per sample when the model holds; the sum over a sliding window of n samples is tested
    against the χ²(6n) quantile 1 − α (a window χ² test, as in Basseville & Nikiforov, "Detection of
    Abrupt Changes", 1993, ch. 2 and 4). σ must cover the sensor noise and what the model leaves (latency,
    acceleration noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from interaction.errors import ConfigurationError, ShapeError
from interaction.ft.payload import payload_regressor
from interaction.validation import all_plausible, as_vector, check_finite

_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)
_NAN6 = np.full(6, np.nan)
_NAN6.setflags(write=False)


def icosahedron_directions() -> np.ndarray:
    """The 12 unit vertices of a regular icosahedron, (12, 3): cyclic permutations of (0, ±1, ±φ)/‖·‖."""
    phi = (1.0 + math.sqrt(5.0)) / 2.0
    vertices = []
    for a in (-1.0, 1.0):
        for b in (-phi, phi):
            vertices += [(0.0, a, b), (a, b, 0.0), (b, 0.0, a)]
    vertices = np.array(vertices)
    return vertices / np.linalg.norm(vertices, axis=1, keepdims=True)


@dataclass(frozen=True)
class StaticIdentification:
    """The result of :func:`identify_static`.

    Attributes:
        mass: m [kg].
        com_sensor: c in the sensor frame [m].
        bias_sensor: b [N, N·m].
        condition_number: of the regressor with unit-norm columns (scale-free; 1 is ideal).
        residual_rms: rms of r − Φ θ̂ per axis [N, N·m].
    """

    mass: float
    com_sensor: np.ndarray
    bias_sensor: np.ndarray
    condition_number: float
    residual_rms: np.ndarray


def static_regressor(gravity_sensor: np.ndarray) -> np.ndarray:
    """The (6, 10) block of (3) for one static pose: columns (m, m c, b)."""
    return np.hstack((payload_regressor(_ZERO6, _ZERO6, gravity_sensor)[:, :4], np.eye(6)))


def identify_static(gravity_sensor: np.ndarray, readings_sensor: np.ndarray) -> StaticIdentification:
    """(a): m, c and b by least squares from N static poses.

    Args:
        gravity_sensor: (N, 3), g in the sensor frame at each pose [m/s²].
        readings_sensor: (N, 6), the (averaged) raw readings there [N, N·m].

    Raises:
        ShapeError: on mismatched shapes.
        ConfigurationError: if the poses do not determine the unknowns (rank < 10).
    """
    gravity_sensor, readings_sensor = np.asarray(gravity_sensor, dtype=float), np.asarray(readings_sensor, dtype=float)
    if gravity_sensor.ndim != 2 or gravity_sensor.shape[1] != 3 or readings_sensor.shape != (gravity_sensor.shape[0], 6):
        raise ShapeError(f"need gravity (N, 3) and readings (N, 6), got {gravity_sensor.shape} and {readings_sensor.shape}")
    check_finite("readings_sensor", readings_sensor)
    regressor = np.vstack([static_regressor(g) for g in gravity_sensor])
    scale = np.linalg.norm(regressor, axis=0)
    singular = np.linalg.svd(regressor / np.where(scale > 0, scale, 1.0), compute_uv=False)
    if singular[-1] <= 1e-9 * singular[0]:
        raise ConfigurationError(f"{len(gravity_sensor)} poses do not determine mass, CoM and bias (singular values {np.round(singular, 6).tolist()}); use gravity directions that are not all parallel")
    theta, *_ = scipy.linalg.lstsq(regressor, readings_sensor.reshape(-1))
    residual = (readings_sensor.reshape(-1) - regressor @ theta).reshape(-1, 6)
    return StaticIdentification(
        mass=float(theta[0]),
        com_sensor=theta[1:4] / theta[0],
        bias_sensor=theta[4:],
        condition_number=float(singular[0] / singular[-1]),
        residual_rms=np.sqrt(np.mean(residual**2, axis=0)),
    )


def pseudo_inertia(inertial_vector: np.ndarray) -> np.ndarray:
    """J(π) = [[Σ, h], [hᵀ, m]] (4 × 4), Σ = ½ tr(Ī) I₃ − Ī, h = m c, Ī the rotational inertia about
    the origin (Wensing, Kim & Slotine 2018): J = ∫ ρ(x) [x; 1][x; 1]ᵀ dV, linear in π."""
    m, h, (xx, xy, yy, xz, yz, zz) = inertial_vector[0], inertial_vector[1:4], inertial_vector[4:10]
    inertia = np.array(((xx, xy, xz), (xy, yy, yz), (xz, yz, zz)))
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def _inertial_vector(J: np.ndarray) -> np.ndarray:
    """π from J: Ī = tr(Σ) I₃ − Σ (tr Σ = ½ tr Ī), h and m read off."""
    inertia = np.trace(J[:3, :3]) * np.eye(3) - J[:3, :3]
    return np.array((J[3, 3], *J[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2], inertia[2, 2]))


def physically_consistent(inertial_vector: object, *, margin: float) -> np.ndarray:
    """The nearest π (10,) whose pseudo-inertia has J ⪰ margin · I₄, nearest in J's Frobenius norm.

    That set is convex and the projection onto it is J's eigenvalues clipped at ``margin`` (Higham,
    "Computing a nearest symmetric positive semidefinite matrix", Linear Algebra Appl. 103, 1988); it
    is never farther from any π in the set than the estimate was. A π already in it is returned as it
    came (exact data keep exact parameters). ``margin`` > 0 [kg, kg·m²] keeps the mass positive
    (m = J₄₄ ≥ margin) and the body non-degenerate.
    """
    vector = np.array(as_vector("inertial_vector", inertial_vector, 10))
    check_finite("inertial_vector", vector)
    if not (margin >= 0.0 and math.isfinite(margin)):
        raise ConfigurationError(f"margin must be finite and >= 0, got {margin}")
    eigenvalues, eigenvectors = np.linalg.eigh(pseudo_inertia(vector))
    if eigenvalues[0] >= margin:
        return vector
    return _inertial_vector((eigenvectors * np.maximum(eigenvalues, margin)) @ eigenvectors.T)


class RecursiveInertialIdentification:
    """(b): RLS of θ = (π, b) ∈ R¹⁶ with forgetting, one update per sample of free motion.

    The covariance is kept within the trace it was (re)opened with, tr P ≤ 16 p₀ (scaled back onto it when
    the forgetting grows it past): without excitation (an arm at rest) forgetting alone multiplies P by 1/λ in
    every direction the samples do not excite, without bound (covariance windup; at λ = 0.999 P had lost its
    positive definiteness after 2·10⁴ samples of one repeated reading, and the next update raised).

    Args:
        forgetting: λ ∈ (0, 1].
        initial_covariance: P₀ = p₀ I (large: little trust in the initial guess).
        initial: θ₀ (16,), e.g. a static identification's m, m c, b and zero inertia.
    """

    def __init__(self, *, forgetting: float, initial_covariance: float, initial: object = np.zeros(16)) -> None:
        if not 0.0 < forgetting <= 1.0:
            raise ConfigurationError(f"forgetting must be in (0, 1], got {forgetting}")
        if not (initial_covariance > 0 and math.isfinite(initial_covariance)):
            raise ConfigurationError(f"initial_covariance must be positive and finite, got {initial_covariance}")
        self.forgetting = float(forgetting)
        self.theta = np.array(as_vector("initial", initial, 16))
        check_finite("initial", self.theta)
        self.covariance = np.empty((16, 16))
        self._phi = np.zeros((6, 16))
        self._phi[:, 10:] = np.eye(6)
        self._innovation_matrix = np.empty((6, 6))
        self.skipped = 0
        """Samples refused as not plausible."""
        self.restart(initial_covariance)

    def restart(self, covariance: float) -> None:
        """Re-open P = covariance · I, keeping θ̂ (after a detected payload change); tr P is kept within 16 · covariance from now on."""
        self.covariance[:] = covariance * np.eye(16)
        self._trace_bound = 16.0 * covariance

    @property
    def inertial_vector(self) -> np.ndarray:
        """π̂ (10,) (may be non-physical before the motion has excited every parameter: :func:`physically_consistent`)."""
        return self.theta[:10].copy()

    @property
    def bias_sensor(self) -> np.ndarray:
        """b̂ (6,) [N, N·m]."""
        return self.theta[10:].copy()

    def residual(self, reading_sensor: np.ndarray, twist_sensor: np.ndarray, accel_sensor: np.ndarray, gravity_sensor: np.ndarray) -> np.ndarray:
        """r − Φ θ̂ for a sample, before (without) updating [N, N·m]."""
        self._phi[:, :10] = payload_regressor(twist_sensor, accel_sensor, gravity_sensor)
        return reading_sensor - self._phi @ self.theta

    def update(self, reading_sensor: np.ndarray, twist_sensor: np.ndarray, accel_sensor: np.ndarray, gravity_sensor: np.ndarray) -> np.ndarray:
        """One RLS step with a free-motion sample (no contact); returns the a-priori residual.

        A sample that is not plausible (:func:`~interaction.validation.all_plausible`) is skipped
        and counted in :attr:`skipped`; the residual returned for it is NaN.
        """
        if not all_plausible(reading_sensor, twist_sensor, accel_sensor, gravity_sensor):
            self.skipped += 1
            return _NAN6
        innovation = self.residual(reading_sensor, twist_sensor, accel_sensor, gravity_sensor)
        phi, P = self._phi, self.covariance
        P_phiT = P @ phi.T  # (16, 6)
        np.matmul(phi, P_phiT, out=self._innovation_matrix)
        self._innovation_matrix.flat[::7] += self.forgetting
        gain = scipy.linalg.solve(self._innovation_matrix, P_phiT.T, assume_a="pos").T  # K = P Φᵀ S⁻¹
        self.theta += gain @ innovation
        P -= gain @ P_phiT.T
        P *= 1.0 / self.forgetting
        P += P.T  # keep P symmetric against round-off
        P *= 0.5
        trace = np.trace(P)
        if trace > self._trace_bound:  # forgetting without excitation: bounded, not wound up
            P *= self._trace_bound / trace
        return innovation


class PayloadChangeDetector:
    """(c): a sliding-window χ² test on the whitened free-motion residual.

    Args:
        noise_sigma: σ per axis of the residual when nothing changed (6,) [N, N·m].
        window: n, samples per window.
        false_alarm: α, the probability that a full window crosses the threshold by chance.
    """

    def __init__(self, noise_sigma: object, *, window: int, false_alarm: float) -> None:
        sigma = as_vector("noise_sigma", noise_sigma, 6)
        if not np.all(sigma > 0) or not np.all(np.isfinite(sigma)):
            raise ConfigurationError(f"noise_sigma must be positive and finite, got {sigma.tolist()}")
        if not (isinstance(window, int) and window >= 1 and 0.0 < false_alarm < 1.0):
            raise ConfigurationError(f"need an integer window >= 1 and 0 < false_alarm < 1, got {window!r}, {false_alarm!r}")
        self._inverse_sigma = 1.0 / sigma
        self.window = window
        import scipy.stats  # here, not at the top: it takes about a second to import, which every sensor-reading process paid

        self.threshold = float(scipy.stats.chi2.ppf(1.0 - false_alarm, 6 * window))
        """χ²(6n) quantile the window sum is compared with."""
        self._terms = np.zeros(window)
        self._whitened = np.empty(6)
        self.reset()

    def reset(self) -> None:
        """Forget the window (after a change has been handled)."""
        self._terms[:] = 0.0
        self._filled, self._next, self.statistic = 0, 0, 0.0

    def update(self, residual_sensor: np.ndarray) -> bool:
        """Add one residual; True when the window is full and its χ² sum exceeds the threshold.
        A residual that is not finite (a skipped sample) is left out: it neither enters nor fires."""
        np.multiply(residual_sensor, self._inverse_sigma, out=self._whitened)
        term = float(self._whitened @ self._whitened)
        if not math.isfinite(term):
            return False
        self.statistic += term - self._terms[self._next]
        self._terms[self._next] = term
        self._next = (self._next + 1) % self.window
        self._filled = min(self._filled + 1, self.window)
        return self._filled == self.window and self.statistic > self.threshold
