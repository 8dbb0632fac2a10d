"""Iterative impedance learning along one task axis (seed 004 §2.2–2.3, eq. (9)–(19)).

A trial of fixed length t_f is repeated k = 1, 2, … from the same start (Lemma 1 needs
r^k(0) = r_d(0)). Within trial k the reference x_r follows the impedance model (eq. (10))

    M_d (ẍ_d − ẍ_r) + C_d^k(t) (ẋ_d − ẋ_r) + G_d^k(t) (x_d − x_r) = f_e(t),

with the measured interaction force f_e (the force the robot exerts on the environment, positive
when it presses in) and profiles C_d^k(t), G_d^k(t) sampled on the trial's tick grid. M_d is fixed
at the apparent inertia (Remark 1). Between trials both profiles are updated point by point by
eq. (19),

    C_d^k = C_d^{k−1} − α_C ė_x (ṙ^k − ṙ_d),   G_d^k = G_d^{k−1} − α_G e_x (ṙ^k − ṙ_d),

with e_x = x_d − x_r and the output r = 𝒞ζ of eq. (13)–(14): ζ = [x, ẋ, ∫f_e], 𝒞 = [a, 0, b]
(seed 004 §4.3.1: [10, 0, 3]). On a robot that follows its reference, x = x_r = x_d − e_x, so with
r_d = a x_d + b ∫f_d

    r − r_d = b ∫e_f − a e_x,   ṙ − ṙ_d = b e_f − a ė_x,   e_f = f_e − f_d,

and θ = |r − r_d| = |a e_x − b ∫e_f| is Remark 2's cost. Lemma 1 asks ‖1 − λ𝒞ℬ‖ < 1 with
ℬ = [0; −M_e⁻¹; I], i.e. 𝒞ℬ = b > 0: λ > 0 and the rates α = λα'/α are positive, as printed.
(Read with ṙ − ṙ_d = a ė_x − b e_f instead, the same law would need negative rates; the scenario
``arm-impedance-learning`` also runs the update with its sign flipped, and that cost rises.)

Safe action: samples of a trial record that are not finite leave the profiles unchanged there
(counted in :attr:`ImpedanceLearning.skipped_samples`); a non-finite force in
:meth:`ImpedanceReference.step` counts as zero force for that tick (counted in
:attr:`ImpedanceReference.invalid_forces`).

Per-iteration figure of merit: the RMS of θ(t) over the trial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from interaction.errors import ConfigurationError


@dataclass
class ImpedanceProfile:
    """C_d(t) and G_d(t) on the trial's tick grid t_i = i h, i = 0 … N − 1 [N·s/m, N/m]."""

    damping: np.ndarray
    stiffness: np.ndarray

    @classmethod
    def constant(cls, damping: float, stiffness: float, samples: int) -> "ImpedanceProfile":
        return cls(np.full(samples, float(damping)), np.full(samples, float(stiffness)))

    def __post_init__(self) -> None:
        if self.damping.shape != self.stiffness.shape or self.damping.ndim != 1:
            raise ConfigurationError(f"damping and stiffness profiles must be equal-length vectors, got {self.damping.shape}, {self.stiffness.shape}")


class ImpedanceReference:
    """x_r from x_d and f_e through eq. (10), one axis, for one trial (semi-implicit Euler).

    Args:
        inertia: M_d [kg].
        profile: this trial's C_d(t), G_d(t).
        period: h [s] (the profile's sample spacing).
    """

    def __init__(self, inertia: float, profile: ImpedanceProfile, *, period: float) -> None:
        if not (math.isfinite(inertia) and inertia > 0 and period > 0):
            raise ConfigurationError(f"M_d and the period must be positive, got {inertia}, {period}")
        self.inertia = float(inertia)
        self.profile = profile
        self.period = float(period)
        self.index = 0
        self.invalid_forces = 0
        """Ticks whose force was not finite (taken as zero)."""
        self.error = 0.0
        """e_x = x_d − x_r [m]."""
        self.error_rate = 0.0
        self.error_accel = 0.0

    def step(self, force: float, desired: tuple[float, float, float]) -> tuple[float, float, float]:
        """Advance one tick under f_e; returns (x_r, ẋ_r, ẍ_r) for desired (x_d, ẋ_d, ẍ_d).

        A non-finite force is treated as zero force for this tick (the reference relaxes toward
        x_d, it never takes a NaN); past the profile's end its last sample is held.
        """
        i = min(self.index, self.profile.damping.shape[0] - 1)
        if not math.isfinite(force):
            force = 0.0
            self.invalid_forces += 1
        self.error_accel = (force - self.profile.damping[i] * self.error_rate - self.profile.stiffness[i] * self.error) / self.inertia
        self.error_rate += self.period * self.error_accel
        self.error += self.period * self.error_rate
        self.index += 1
        x_d, v_d, a_d = desired
        return x_d - self.error, v_d - self.error_rate, a_d - self.error_accel


@dataclass(frozen=True)
class TrialRecord:
    """What one trial leaves for the learner, per tick: e_x, ė_x and e_f = f_e − f_d."""

    error: np.ndarray
    error_rate: np.ndarray
    force_error: np.ndarray


class ImpedanceLearning:
    """The update of eq. (19) between trials, with its cost (module docstring).

    Args:
        position_weight: a [1/m] in θ = |a e_x − b ∫e_f| (𝒞 = [a, 0, b]).
        force_weight: b [1/(N·s)].
        damping_rate: α_C, stiffness_rate: α_G (> 0: Lemma 1 with 𝒞ℬ = b > 0).
        period: h [s].
        damping_bounds, stiffness_bounds: the profiles are kept within these (a stable impedance
            model needs C_d > 0 and G_d ≥ 0) [N·s/m], [N/m].
    """

    def __init__(
        self,
        *,
        position_weight: float,
        force_weight: float,
        damping_rate: float,
        stiffness_rate: float,
        period: float,
        damping_bounds: tuple[float, float] = (1e-3, math.inf),
        stiffness_bounds: tuple[float, float] = (0.0, math.inf),
    ) -> None:
        for name, value in (
            ("position_weight", position_weight),
            ("force_weight", force_weight),
            ("damping_rate", damping_rate),
            ("stiffness_rate", stiffness_rate),
        ):
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"{name} must be a finite number >= 0, got {value}")
        if not (math.isfinite(period) and period > 0):
            raise ConfigurationError(f"period must be a finite positive number, got {period}")
        if not (damping_bounds[0] > 0 and stiffness_bounds[0] >= 0):
            raise ConfigurationError(f"bounds must keep C_d > 0 and G_d >= 0, got {damping_bounds}, {stiffness_bounds}")
        self.position_weight = float(position_weight)
        self.force_weight = float(force_weight)
        self.damping_rate = float(damping_rate)
        self.stiffness_rate = float(stiffness_rate)
        self.period = float(period)
        self.damping_bounds = damping_bounds
        self.stiffness_bounds = stiffness_bounds
        self.skipped_samples = 0
        """Samples of trial records that were not finite (the profiles kept their values there)."""

    def cost_signal(self, trial: TrialRecord) -> np.ndarray:
        """a e_x − b ∫e_f = −(r − r_d) (the integral by the rectangle rule on the tick grid)."""
        integral = np.concatenate(([0.0], np.cumsum(trial.force_error)[:-1])) * self.period
        return self.position_weight * trial.error - self.force_weight * integral

    def cost(self, trial: TrialRecord) -> float:
        """RMS of θ(t) = |r − r_d| over the trial."""
        return float(np.sqrt(np.mean(self.cost_signal(trial) ** 2)))

    def update(self, profile: ImpedanceProfile, trial: TrialRecord, *, sign: float = 1.0) -> ImpedanceProfile:
        """Eq. (19): the profiles for the next trial. ``sign=-1`` flips the update (to show that
        the flipped law does not learn); the learning law is the default."""
        output_rate = self.force_weight * trial.force_error - self.position_weight * trial.error_rate  # ṙ − ṙ_d
        usable = np.isfinite(output_rate) & np.isfinite(trial.error)
        self.skipped_samples += int(np.count_nonzero(~usable))
        output_rate = np.where(usable, output_rate, 0.0)
        error, error_rate = np.where(usable, trial.error, 0.0), np.where(usable, trial.error_rate, 0.0)
        damping = profile.damping - sign * self.damping_rate * error_rate * output_rate
        stiffness = profile.stiffness - sign * self.stiffness_rate * error * output_rate
        return ImpedanceProfile(np.clip(damping, *self.damping_bounds), np.clip(stiffness, *self.stiffness_bounds))
