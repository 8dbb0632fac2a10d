"""Seed 001's compliance control against an environment spring: the equilibrium force."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest

from interaction import Formulation, ImpedanceGains, PointImpedance, PointReference, TaskDynamics

PERIOD = 5e-4  # control period [s]
DESIRED = np.array((0.004, -0.003, -0.01))  # x_d, inside the environment resting at x_r = 0 [m]
GRAVITY = np.array((0.0, 0.0, -9.81))  # [m/s²]


@dataclass(frozen=True)
class Case:
    """One robot-vs-environment stiffness case: K_P and K [N/m]."""

    name: str
    robot_stiffness: np.ndarray
    environment_stiffness: np.ndarray


_SHAPE = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5) @ np.diag((1.0, 0.5, 2.0)) @ pin.rpy.rpyToMatrix(0.3, -0.2, 0.5).T  # anisotropic, full matrix
_ROBOT = np.diag((300.0, 200.0, 250.0))
STIFF_ENV = Case("stiff_env", _ROBOT, 100.0 * 250.0 * _SHAPE)  # K ≫ K_P
STIFF_ROBOT = Case("stiff_robot", 100.0 * _ROBOT, 2.5 * _SHAPE)  # K_P ≫ K
CASES = [STIFF_ENV, STIFF_ROBOT, Case("mid", _ROBOT, 250.0 * _SHAPE)]


def _equilibrium_force(point_plant, mass: float, case: Case, duration: float = 3.0) -> np.ndarray:
    """PD + gravity compensation (seed 001 eq. (4)) against the spring K (x − x_r), under gravity,
    damped critically for the mass on both springs; the force the point exerts on the environment."""
    stiffness_env = case.environment_stiffness
    damping = ImpedanceGains.critically_damped(case.robot_stiffness + stiffness_env, mass * np.eye(3)).damping
    law = PointImpedance(ImpedanceGains(inertia=mass, damping=damping, stiffness=case.robot_stiffness), formulation=Formulation.GRAVITY_ONLY)
    plant = point_plant(gravity=GRAVITY, environment=lambda x, v: -stiffness_env @ x)
    reference = PointReference(DESIRED, np.zeros(3), np.zeros(3))
    dynamics = TaskDynamics(mass * np.eye(3), np.zeros(3), -mass * GRAVITY)
    for _ in range(int(round(duration / PERIOD))):
        plant.step(law.step(plant.state(), reference, dynamics).wrench, PERIOD)
    return -plant.force_ext_world


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=lambda case: case.name)
def test_equilibrium_force_matches_seed_001(point_plant, point_mass, case) -> None:
    """h_e = (I + K K_P⁻¹)⁻¹ K dx_rd within 0.5 %, under gravity with gravity compensation."""
    measured = _equilibrium_force(point_plant, point_mass, case)
    # Independent closed form: at rest K_P (x_d − x) = K (x − x_r)  ⇒  x = (K_P + K)⁻¹(K_P x_d + K x_r).
    x = np.linalg.solve(case.robot_stiffness + case.environment_stiffness, case.robot_stiffness @ DESIRED)
    expected = case.environment_stiffness @ x
    assert np.linalg.norm(measured - expected) <= 0.005 * np.linalg.norm(expected)
    seed_001 = np.linalg.solve(np.eye(3) + case.environment_stiffness @ np.linalg.inv(case.robot_stiffness), case.environment_stiffness @ DESIRED)
    np.testing.assert_allclose(seed_001, expected, rtol=1e-9)  # seed 001's form is the same equilibrium


def test_extreme_cases_reduce_as_seed_001_says(point_plant, point_mass) -> None:
    """K ≫ K_P: h_e ≈ K_P dx (robot spring sets it); K_P ≫ K: h_e ≈ K dx (environment sets it)."""
    measured_env = _equilibrium_force(point_plant, point_mass, STIFF_ENV)
    measured_robot = _equilibrium_force(point_plant, point_mass, STIFF_ROBOT)
    assert np.linalg.norm(measured_env - STIFF_ENV.robot_stiffness @ DESIRED) <= 0.02 * np.linalg.norm(STIFF_ENV.robot_stiffness @ DESIRED)
    assert np.linalg.norm(measured_robot - STIFF_ROBOT.environment_stiffness @ DESIRED) <= 0.02 * np.linalg.norm(STIFF_ROBOT.environment_stiffness @ DESIRED)
