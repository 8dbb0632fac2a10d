"""The plants' F/T driver (compiled) against the core's payload compensation, an independent implementation."""

from __future__ import annotations

import numpy as np
import pytest

from interaction.ft import InertialParameters, PayloadCompensation
from sims.plants.arm import TOOL_SENSOR
from sims.plants.hexarotor import PROBE_SENSOR

GRAVITY_WORLD = np.array((0.0, 0.0, -9.81))


@pytest.mark.parametrize("sensor", [TOOL_SENSOR, PROBE_SENSOR], ids=["arm-tool", "hexarotor-probe"])
def test_wrench_at_tip_equals_the_cores_compensation(sensor, rng, random_pose) -> None:
    """W_ext at the tip from a reading, twist, acceleration and attitude equals the core's
    PayloadCompensation (inertial parameters, body regressor) to 1e-10, on random samples."""
    compensation = PayloadCompensation(InertialParameters.from_inertia(sensor.tool_inertia), sensor.T_sensor_tip)
    for _ in range(50):
        R_world_sensor = random_pose(rng).rotation
        reading, twist, accel = 20.0 * rng.normal(size=6), 3.0 * rng.normal(size=6), 30.0 * rng.normal(size=6)
        expected = compensation.wrench_ext_tip(reading, twist, accel, R_world_sensor.T @ GRAVITY_WORLD)
        np.testing.assert_allclose(sensor.wrench_at_tip(reading, twist, accel, R_world_sensor, GRAVITY_WORLD), expected, rtol=0, atol=1e-10 * max(1.0, np.abs(expected).max()))
