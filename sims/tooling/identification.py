"""Closed forms of a mass–spring–damper (and an SE(3) admittance's response to a measured force,
solved independently), identification of one from a response, and the other figures read off simulated
records (windows that must exist, relative errors, contact losses).

Used to read an apparent impedance (𝔐, 𝔅, 𝔎) off a simulated response and to compare it with
the law's gains (seed 000: the behaviour m q̈ + b q̇ + k q = f).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp


@dataclass(frozen=True)
class StepResponse:
    """Features of an underdamped step response x(t) to a force step f at t = 0."""

    peak_time: float
    overshoot: float
    steady_state: float


@dataclass(frozen=True)
class SecondOrder:
    """m q̈ + b q̇ + k q = f."""

    mass: float
    damping: float
    stiffness: float

    @property
    def damping_ratio(self) -> float:
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.mass))

    @property
    def natural_frequency(self) -> float:
        return math.sqrt(self.stiffness / self.mass)

    def step_response(self, force: float) -> StepResponse:
        """Peak time π/ω_d, overshoot exp(−πζ/√(1−ζ²)), steady state f/k (needs ζ < 1)."""
        zeta, omega = self.damping_ratio, self.natural_frequency
        if zeta >= 1:
            raise ValueError(f"no overshoot for damping ratio {zeta:.3f} >= 1")
        root = math.sqrt(1 - zeta**2)
        return StepResponse(math.pi / (omega * root), math.exp(-math.pi * zeta / root), force / self.stiffness)

    def step_trajectory(self, times: np.ndarray, force: float) -> np.ndarray:
        """q(t) from rest under a force step at t = 0: (f/k)(1 − e^(−ζωt)(cos ω_d t + ζ/√(1−ζ²) sin ω_d t)),
        ω_d = ω√(1−ζ²) (needs ζ < 1)."""
        zeta, omega = self.damping_ratio, self.natural_frequency
        if zeta >= 1:
            raise ValueError(f"no underdamped closed form for damping ratio {zeta:.3f} >= 1")
        root = math.sqrt(1 - zeta**2)
        t = np.asarray(times, dtype=float)
        return force / self.stiffness * (1.0 - np.exp(-zeta * omega * t) * (np.cos(omega * root * t) + zeta / root * np.sin(omega * root * t)))


def measure_step_response(times: np.ndarray, response: np.ndarray, *, settled_fraction: float = 0.1) -> StepResponse:
    """Peak time (parabolic refinement of the first maximum), overshoot, and the steady state.

    The steady state is the mean of the last ``settled_fraction`` of the record, which must be
    long enough for the oscillation to have died out. A record with no peak (overdamped, or too
    short) gives NaN peak time and overshoot, which no target accepts.
    """
    tail = max(2, int(len(response) * settled_fraction))
    steady = float(np.mean(response[-tail:]))
    sign = 1.0 if steady >= 0 else -1.0
    x = sign * response
    crossings = np.flatnonzero((x[1:-1] >= x[:-2]) & (x[1:-1] > x[2:]))
    if len(crossings) == 0:
        return StepResponse(math.nan, math.nan, steady)
    i = crossings[0] + 1
    y0, y1, y2 = x[i - 1], x[i], x[i + 1]
    denominator = y0 - 2 * y1 + y2
    shift = 0.5 * (y0 - y2) / denominator if denominator != 0 else 0.0
    dt = times[i + 1] - times[i]
    peak_time = float(times[i] + shift * dt)
    peak = y1 - 0.25 * (y0 - y2) * shift
    return StepResponse(peak_time, float(peak / abs(steady) - 1.0), steady)


def identify_second_order(feature: StepResponse, force: float) -> SecondOrder:
    """Invert the closed forms: k = f/x_ss, ζ from the overshoot, ω_n from the peak time."""
    stiffness = force / feature.steady_state
    log_overshoot = -math.log(feature.overshoot)
    zeta = log_overshoot / math.sqrt(math.pi**2 + log_overshoot**2)
    omega = math.pi / (feature.peak_time * math.sqrt(1 - zeta**2))
    mass = stiffness / omega**2
    return SecondOrder(mass, 2 * zeta * math.sqrt(stiffness * mass), stiffness)


def identify_least_squares(accel: np.ndarray, velocity: np.ndarray, position: np.ndarray, force: np.ndarray) -> SecondOrder:
    """Least-squares fit of m, b, k in m q̈ + b q̇ + k q = f over a recorded motion.

    Needs no settling and no overshoot, only a record that excites all three terms.
    """
    regressors = np.column_stack((accel, velocity, position))
    (mass, damping, stiffness), *_ = np.linalg.lstsq(regressors, np.broadcast_to(force, accel.shape), rcond=None)
    return SecondOrder(float(mass), float(damping), float(stiffness))


def contact_losses(normal_force: np.ndarray) -> int:
    """How often a normal-force record (≥ 0 while touching) drops from > 0 to ≤ 0: lost contacts."""
    touching = normal_force > 0
    return int(np.count_nonzero(touching[:-1] & ~touching[1:]))


def relative_error(value: float, expected: float) -> float:
    return abs(value - expected) / abs(expected)


def over_window(times: np.ndarray, values: np.ndarray, start: float, end: float = math.inf, reduce=np.max) -> float:
    """``reduce`` of ``values`` over ``start <= t < end``: NaN, an incomplete figure, when the
    record stops before ``end`` (a finite end must be reached) or the window holds no sample.

    Args:
        times: the record's sample times [s].
        values: one row per sample.
        start, end: the window [s].
        reduce: e.g. ``np.max``, ``np.mean``, :func:`rms`.
    """
    times = np.asarray(times)
    if len(times) == 0 or (math.isfinite(end) and times[-1] < end - 1e-9):
        return math.nan
    inside = (times >= start) & (times < end)
    return float(reduce(np.asarray(values)[inside])) if np.any(inside) else math.nan


def oscillation_growth_rate(times: np.ndarray, signal: np.ndarray, *, floor: float = 1e-4) -> float:
    """Slope of log(swing) over the successive extrema of an oscillation [1/s] (> 0: growing).

    A swing is half the difference between successive extrema, so a slowly moving mean (the ramp's
    quasi-static force) does not bias it; swings below ``floor`` (in the signal's unit) are numerical
    noise and left out. NaN with fewer than three swings.
    """
    slope = np.diff(signal)
    extrema = np.flatnonzero(np.sign(slope[1:]) * np.sign(slope[:-1]) < 0) + 1
    if len(extrema) < 4:
        return math.nan
    swings = 0.5 * np.abs(np.diff(signal[extrema]))
    swing_times = 0.5 * (times[extrema[1:]] + times[extrema[:-1]])
    keep = swings > floor
    if keep.sum() < 3:
        return math.nan
    rate, _ = np.polyfit(swing_times[keep], np.log(swings[keep]), 1)
    return float(rate)


def contact_growth_rate(times: np.ndarray, force: np.ndarray, start: float, *, floor: float) -> float:
    """:func:`oscillation_growth_rate` of a contact force from ``start`` [s] until it first drops to zero
    (the tool leaving the surface ends the oscillation being measured) [1/s]."""
    window = times > start
    off = np.flatnonzero(window & (force <= 0.0))
    if off.size:
        window &= times < times[off[0]]
    return oscillation_growth_rate(times[window], force[window], floor=floor)


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def admittance_response(inertia: np.ndarray, damping: np.ndarray, stiffness: np.ndarray, T_world_desired: pin.SE3, times: np.ndarray, forces_world: np.ndarray) -> np.ndarray:
    """Where an SE(3) admittance puts its compliant frame Σ_t = T_d exp(z) under a force at Σ_t's
    origin: 𝔐 z̈ + 𝔅 ż + 𝔎 z = Jexp(z)ᵀ w, w = (R_tᵀ f, 0) (seed 001's Σ_t, geodesic coordinates).

    An independent reference for an admittance scenario: scipy's ``solve_ivp`` on the equation
    written out here from the gains, no integrator of the law's own. ``forces_world`` [N] holds
    one row per sample, each held over the period that ends at its time in ``times`` [s] (the
    first from rest at ``times[0]`` minus a period); the result is Σ_t's origin (world) at ``times``.
    """
    inertia_inv = np.linalg.inv(inertia)
    period = float(times[1] - times[0])

    def rate(t: float, y: np.ndarray) -> np.ndarray:
        z, z_dot = y[:6], y[6:]
        f = forces_world[min(int(np.searchsorted(times, t, side="right")), len(times) - 1)]
        rotation = pin.exp6(z).rotation
        wrench = pin.Jexp6(z).T @ np.r_[(T_world_desired.rotation @ rotation).T @ f, np.zeros(3)]
        return np.r_[z_dot, inertia_inv @ (wrench - damping @ z_dot - stiffness @ z)]

    solution = solve_ivp(rate, (times[0] - period, times[-1]), np.zeros(12), t_eval=times, max_step=period, rtol=1e-8, atol=1e-10)
    return np.array([(T_world_desired * pin.exp6(z)).translation for z in solution.y[:6].T])
