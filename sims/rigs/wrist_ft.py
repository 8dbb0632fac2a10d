"""The arm with a realistic wrist sensor: its tip wrench from the :mod:`interaction.ft` pipeline.

:class:`RealisticWristSim` is an :class:`~sims.plants.arm.ArmSim` whose :meth:`state` (and
:meth:`wrench_ext_tool`) carries, instead of the ideal known-tool driver's wrench, what the pipeline
makes of a :class:`~sims.plants.ft_sensor_model.RealisticFtSensor` (:data:`MINI45`: bias, drift,
noise, quantisation, range) sampled once per control period: the tool's 10 parameters as the MJCF
gives them, compensated from the sensor frame's motion, moved to the tip, unfiltered (the Mini45's
σ of 1/16 N is below what the force and impedance loops react to, and a low-pass would put its
lag into the stiff contacts' loops). It is tared held at the start
(:meth:`~sims.rigs.ft_measurement.FtMeasurement.tare_held`, 0.2 s of samples). The ideal reading
stays available as :meth:`wrench_ext_tool_ideal` for ground truth.
"""

from __future__ import annotations

import mujoco
import numpy as np

from interaction.ft import BiasMode, ForceTorquePipeline, InertialParameters, PayloadCompensation, SensorBias
from sims.plants.arm import SERVO_FREQUENCY, TOOL_SENSOR, ArmSim
from sims.plants.ft_sensor_model import MINI45, RealisticFtSensor
from sims.rigs.ft_measurement import FtMeasurement
from sims.rigs.tunings import ARM_PERIOD

WRIST_SENSOR_SEED = 41
"""The wrist sensor the arm's contact scenarios share (its bias, drift and noise follow from it)."""
WRIST_TARE_TIME = 0.2  # [s] of samples averaged for the tare


def wrist_pipeline() -> ForceTorquePipeline:
    """The wrist sensor's pipeline: the tool's 10 parameters as the MJCF gives them, the tip, a tare-able bias, no filter."""
    compensation = PayloadCompensation(InertialParameters.from_inertia(TOOL_SENSOR.tool_inertia), TOOL_SENSOR.T_sensor_tip)
    return ForceTorquePipeline(compensation, SensorBias(BiasMode.TARE, period=ARM_PERIOD, ramp_time=ARM_PERIOD), range_sensor=MINI45.range)


class RealisticWristSim(ArmSim):
    """An ArmSim read through a realistic wrist sensor and the pipeline (see the module docstring).

    Args:
        model, q0, servo_frequency: as :class:`ArmSim`.
        seed: the sensor's seed (:data:`WRIST_SENSOR_SEED` by default).
    """

    def __init__(self, model: mujoco.MjModel, q0: np.ndarray, *, seed: int = WRIST_SENSOR_SEED, servo_frequency: float = SERVO_FREQUENCY) -> None:
        self.ft = FtMeasurement(RealisticFtSensor(MINI45, seed=seed), wrist_pipeline(), gravity_world=model.opt.gravity, period=ARM_PERIOD)
        super().__init__(model, q0, servo_frequency=servo_frequency)

    def reset(self, q0: np.ndarray) -> None:
        """As :meth:`ArmSim.reset`, then tare held there (0.2 s of samples before t = 0)."""
        super().reset(q0)
        self.ft.tare_held(self.sensor_frame_sample(), self.time, tare_samples=round(WRIST_TARE_TIME / ARM_PERIOD))
        self._wrench_tip = self.ft.measure(self.sensor_frame_sample(), self.time)

    def step_torque(self, torque: np.ndarray, period: float) -> None:
        """As :meth:`ArmSim.step_torque`, then one sample of the sensor through the pipeline."""
        super().step_torque(torque, period)
        self._wrench_tip = self.ft.measure(self.sensor_frame_sample(), self.time)

    def step_servo(self, position_ref: np.ndarray, velocity_ref: np.ndarray, period: float, accel_ref: np.ndarray | None = None, *, feedforward: np.ndarray | None = None) -> None:
        """As :meth:`ArmSim.step_servo`, then one sample of the sensor through the pipeline."""
        super().step_servo(position_ref, velocity_ref, period, accel_ref, feedforward=feedforward)
        self._wrench_tip = self.ft.measure(self.sensor_frame_sample(), self.time)

    def wrench_ext_tool(self) -> np.ndarray:
        """The pipeline's last output: the environment's wrench about the tip, tip frame [N, N·m] (NaN on a fault)."""
        return self._wrench_tip.copy()

    def wrench_ext_tool_ideal(self) -> np.ndarray:
        """Ground truth: the ideal sensor through the known-tool driver (:meth:`ArmSim.wrench_ext_tool`)."""
        return ArmSim.wrench_ext_tool(self)
