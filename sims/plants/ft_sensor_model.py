"""A realistic 6-axis F/T sensor: per-axis bias, slow drift, white noise, quantisation, finite range,
and on a multirotor the rotors' vibration (:class:`RotorVibration`).

It wraps an ideal reading (MuJoCo's ``force``/``torque`` pair at the sensor site: the wrench the
sensor exerts on what hangs beyond it, about its origin, in its frame) and returns what a strain-gauge
sensor and its DAQ would report:

    r(t) = clip_range( q · round((W(t) + b₀ + ḃ t + n(t)) / q) ),   n ~ N(0, diag σ²) per sample,

with a saturation flag per axis where |W + b + n| reaches the range. The ideal reading stays in
every sample for ground truth.

Numbers (:data:`MINI45`), an ATI Mini45 with the SI-145-5 calibration, from ATI's published
specification table (ati-ia.com, "Mini45 F/T Sensor", metric calibrations; the stored reference corpus
used here did not hold the table, so these are quoted as ATI lists them and should be checked against
the current sheet): sensing range ±145 N (Fx, Fy), ±290 N (Fz), ±5 N·m (Tx, Ty, Tz); resolution
1/16 N (forces) and 1/752 N·m (torques). We take the resolution as the per-sample noise σ (ATI's
resolution is the smallest change the system resolves, set by its noise). Quantisation: a 16-bit
converter over each axis's full span (2 · range / 2¹⁶: 4.4 mN, 8.9 mN, 0.15 mN·m), finer than the
noise, as on the real system. Bias: σ 3 N and 0.1 N·m per axis (an unbiased strain-gauge sensor's
offset after mounting: "a few N / 0.1 N·m", issue #17). Drift: a constant rate per axis drawn with
σ 1 mN/s and 20 µN·m/s (0.6 N and 12 mN·m over ten minutes, the order of a warm-up drift); ours, as
ATI gives no drift rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from interaction.errors import ConfigurationError
from interaction.validation import as_vector


@dataclass(frozen=True)
class FtSensorSpec:
    """What a sensor model draws from (per axis Fx, Fy, Fz, Tx, Ty, Tz; read-only arrays).

    Attributes:
        range: |r_i| the sensor measures up to [N, N·m].
        noise_sigma: σ of the white noise per sample [N, N·m].
        bias_sigma: σ of the bias b₀ drawn per sensor [N, N·m].
        drift_sigma: σ of the drift rate ḃ drawn per sensor [N/s, N·m/s].
        bits: converter resolution over each axis's span −range … +range.
    """

    range: np.ndarray
    noise_sigma: np.ndarray
    bias_sigma: np.ndarray
    drift_sigma: np.ndarray
    bits: int = 16
    quantum: np.ndarray = field(init=False, repr=False)
    """The converter's step per axis, 2 · range / 2^bits [N, N·m]."""

    def __post_init__(self) -> None:
        for name in ("range", "noise_sigma", "bias_sigma", "drift_sigma"):
            value = as_vector(name, getattr(self, name), 6)
            if not (np.all(np.isfinite(value)) and np.all(value >= 0)):
                raise ConfigurationError(f"{name} must be finite and >= 0, got {value.tolist()}")
            object.__setattr__(self, name, value)
        if not np.all(self.range > 0) or not (isinstance(self.bits, int) and 8 <= self.bits <= 32):
            raise ConfigurationError(f"need a positive range and 8 <= bits <= 32, got {self.range.tolist()}, {self.bits!r}")
        quantum = 2.0 * self.range / 2.0**self.bits
        quantum.setflags(write=False)
        object.__setattr__(self, "quantum", quantum)


MINI45 = FtSensorSpec(
    range=(145.0, 145.0, 290.0, 5.0, 5.0, 5.0),  # [N, N·m] ATI Mini45, SI-145-5
    noise_sigma=(1 / 16, 1 / 16, 1 / 16, 1 / 752, 1 / 752, 1 / 752),  # [N, N·m] its resolution, taken as σ
    bias_sigma=(3.0, 3.0, 3.0, 0.1, 0.1, 0.1),  # [N, N·m]
    drift_sigma=(1e-3, 1e-3, 1e-3, 2e-5, 2e-5, 2e-5),  # [N/s, N·m/s]
)
"""An ATI Mini45 (SI-145-5) as the module docstring states it."""


@dataclass(frozen=True)
class RotorVibration:
    """Rotor-induced vibration seen by a F/T sensor on a multirotor (the hexarotor's probe).

    Each rotor i adds a sinusoid at its rotation frequency f_i = f_h √(T_i / T_h) (thrust ∝ ω²),
    its phase integrated sample by sample from a random start, with an amplitude per rotor and axis
    drawn once per sensor from N(0, σ²) at hover and scaled by T_i / T_h: an imbalance fixed to that
    rotor, whose force grows with ω² as the thrust does. Numbers are ours: f_h = 90 Hz at
    the 3.5 kg hexarotor's hover thrust per rotor (5.72 N; ~5400 rpm, a 10-inch propeller's order);
    σ 0.17 N and 0.02 N·m per rotor, which makes the six rotors' sum ~0.3 N rms per force axis, what
    0.105 kg of probe under ~3 m/s² of airframe vibration loads the sensor with (ArduPilot's guide
    calls vibration below 30 m/s² acceptable: this is a well-balanced vehicle).

    Attributes:
        hover_frequency: f_h [Hz].
        hover_thrust: T_h [N].
        amplitude_sigma: σ per axis of each rotor's amplitude (6,) [N, N·m].
    """

    hover_frequency: float
    hover_thrust: float
    amplitude_sigma: np.ndarray

    def __post_init__(self) -> None:
        if not (self.hover_frequency > 0 and self.hover_thrust > 0):
            raise ConfigurationError(f"hover_frequency and hover_thrust must be positive, got {self.hover_frequency}, {self.hover_thrust}")
        sigma = as_vector("amplitude_sigma", self.amplitude_sigma, 6)
        if not (np.all(np.isfinite(sigma)) and np.all(sigma >= 0)):
            raise ConfigurationError(f"amplitude_sigma must be finite and >= 0, got {sigma.tolist()}")
        object.__setattr__(self, "amplitude_sigma", sigma)


HEXAROTOR_VIBRATION = RotorVibration(hover_frequency=90.0, hover_thrust=3.5 * 9.81 / 6, amplitude_sigma=(0.17, 0.17, 0.17, 0.02, 0.02, 0.02))
"""The hexarotor's rotors as the probe's sensor feels them (see :class:`RotorVibration`)."""


class FtReading(NamedTuple):
    """One sample.

    Attributes:
        wrench: what the sensor reports, about its origin, in its frame [N, N·m].
        saturated: per axis, at or beyond the range (the reported value is clipped to it).
        ideal: the true wrench (ground truth), same frame and point.
        bias: the true bias at this instant (ground truth).
    """

    wrench: np.ndarray
    saturated: np.ndarray
    ideal: np.ndarray
    bias: np.ndarray


class RealisticFtSensor:
    """One physical sensor: its bias and drift rate drawn once from ``spec`` with a seeded generator.

    Args:
        spec: :class:`FtSensorSpec` (e.g. :data:`MINI45`).
        seed: the generator's seed (bias, drift and the noise sequence all follow from it).
    """

    def __init__(self, spec: FtSensorSpec, *, seed: int, vibration: RotorVibration | None = None, rotors: int = 6) -> None:
        self.spec = spec
        self._rng = np.random.default_rng(seed)
        self.bias_initial = self._rng.normal(size=6) * spec.bias_sigma
        """b₀ [N, N·m] (ground truth)."""
        self.drift_rate = self._rng.normal(size=6) * spec.drift_sigma
        """ḃ [N/s, N·m/s] (ground truth)."""
        self.vibration = vibration
        self._vibration_amplitude = None if vibration is None else self._rng.normal(size=(rotors, 6)) * vibration.amplitude_sigma
        self._rotor_phase = np.zeros(rotors) if vibration is None else self._rng.uniform(0.0, 2.0 * np.pi, rotors)
        self._last_time: float | None = None

    def bias_at(self, time: float) -> np.ndarray:
        """b(t) = b₀ + ḃ t [N, N·m] (ground truth)."""
        return self.bias_initial + self.drift_rate * time

    def vibration_wrench(self, time: float, rotor_thrusts: np.ndarray) -> np.ndarray:
        """Advance the rotors' phases to ``time`` at the rate their thrusts give; their wrench then [N, N·m]."""
        vibration = self.vibration
        dt = 0.0 if self._last_time is None else time - self._last_time
        self._last_time = time
        load = np.maximum(rotor_thrusts, 0.0) / vibration.hover_thrust  # (ω / ω_h)²
        self._rotor_phase += 2.0 * np.pi * vibration.hover_frequency * np.sqrt(load) * dt
        return (load * np.sin(self._rotor_phase)) @ self._vibration_amplitude

    def read(self, ideal_sensor: np.ndarray, time: float, *, rotor_thrusts: np.ndarray | None = None) -> FtReading:
        """The reported sample for the true wrench ``ideal_sensor`` at ``time`` [s]; with a
        :class:`RotorVibration`, ``rotor_thrusts`` [N] set the rotors' frequencies."""
        spec = self.spec
        bias = self.bias_at(time)
        analog = ideal_sensor + bias + self._rng.normal(size=6) * spec.noise_sigma
        if self.vibration is not None:
            if rotor_thrusts is None:
                raise ConfigurationError("a sensor with rotor vibration needs the rotor thrusts")
            analog = analog + self.vibration_wrench(time, rotor_thrusts)
        saturated = np.abs(analog) >= spec.range
        wrench = np.minimum(np.maximum(np.rint(analog / spec.quantum) * spec.quantum, -spec.range), spec.range)  # np.clip and np.round cost 5 µs each on 6 values
        return FtReading(wrench, saturated, np.array(ideal_sensor, dtype=float), bias)
