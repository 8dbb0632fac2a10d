"""A realistic F/T sensor read through the :mod:`interaction.ft` pipeline once per control period:
the measurement the arm's and the hexarotor's experiments, stand-ins and servers run on.

:class:`FtMeasurement` pairs a :class:`~sims.plants.ft_sensor_model.RealisticFtSensor` (bias, drift,
noise, quantisation, range; rotor vibration on a multirotor) with a
:class:`~interaction.ft.ForceTorquePipeline` (saturation → bias → the carried body's gravity and
inertia from its 10 parameters → tip → optional low-pass). Before a run it is tared *held*: the
sensor is sampled ``tare_samples`` times, one control period apart, ending at the run's start,
while the plant stays in its initial state (the physics is not stepped: the robot is held still
for those samples, as an operator holds it for a tare), and the bias is taken at once as
b = mean_k(r_k) − Y π (Y π the carried body's own wrench in that state; ``interaction.ft.bias``).
On a multirotor the rotors spin at their initial thrusts meanwhile, so their vibration averages
out over the tare as it would in hover. Each later :meth:`measure` samples the sensor for the
state the last physics step evaluated and returns the pipeline's tip wrench (NaN on a fault,
which the laws hold on); the ideal reading stays in :attr:`last_reading` for ground truth.
"""

from __future__ import annotations

import numpy as np

from interaction.ft import ForceTorquePipeline, FtSample
from sims.plants.ft_sensor import SensorFrameSample
from sims.plants.ft_sensor_model import FtReading, RealisticFtSensor


class FtMeasurement:
    """One sensor and its pipeline, sampled once per control period (see the module docstring).

    Args:
        sensor: the realistic sensor model.
        pipeline: its pipeline (the carried body's parameters, the tip, the bias mode, the filter).
        gravity_world: gravitational acceleration, world frame [m/s²].
        period: the control period the sensor is sampled at [s].
    """

    def __init__(self, sensor: RealisticFtSensor, pipeline: ForceTorquePipeline, *, gravity_world: np.ndarray, period: float) -> None:
        self.sensor = sensor
        self.pipeline = pipeline
        self.period = float(period)
        self._gravity_world = np.array(gravity_world, dtype=float)
        self.last_reading: FtReading | None = None
        """The last sample as the sensor reported it, with the ideal reading and true bias (ground truth)."""
        self.last: FtSample | None = None
        """The pipeline's last output."""

    def tare_held(self, sample: SensorFrameSample, time: float, *, tare_samples: int, rotor_thrusts: np.ndarray | None = None) -> None:
        """Tare while held in the state ``sample`` describes: ``tare_samples`` readings at
        time − (n − k) · period, k = 0 … n − 1, averaged; the bias taken at once (no ramp: nothing reads it yet)."""
        readings = [self.sensor.read(sample.wrench_sensor, time - (tare_samples - k) * self.period, rotor_thrusts=rotor_thrusts).wrench for k in range(tare_samples)]
        gravity_sensor = sample.R_world_sensor.T @ self._gravity_world
        self.pipeline.tare(np.mean(readings, axis=0), sample.twist_sensor, sample.accel_sensor, gravity_sensor)
        while self.pipeline.bias.ramping:
            self.pipeline.bias.step()

    def measure(self, sample: SensorFrameSample, time: float, *, rotor_thrusts: np.ndarray | None = None) -> np.ndarray:
        """One sample at ``time``: the environment's wrench about the tip, tip frame [N, N·m] (a fresh array; NaN on a fault)."""
        reading = self.sensor.read(sample.wrench_sensor, time, rotor_thrusts=rotor_thrusts)
        gravity_sensor = sample.R_world_sensor.T @ self._gravity_world
        self.last_reading = reading
        self.last = self.pipeline.step(reading.wrench, sample.twist_sensor, sample.accel_sensor, gravity_sensor, saturated=reading.saturated)
        return self.last.wrench_ext_tip.copy()

    @property
    def faults(self) -> int:
        """Samples the pipeline answered with ``Fault.INVALID_MEASUREMENT`` (saturated or implausible)."""
        return self.pipeline.saturated_samples + self.pipeline.invalid_samples
