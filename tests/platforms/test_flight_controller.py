"""The onboard flight controller's wrench against the closed forms of its cascade (module docstring)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from platforms.hexarotor import HexarotorModel
from platforms.hexarotor.flight_controller import FlightController, FlightGains, FlightSetpoint

PERIOD = 0.002  # [s]


@pytest.fixture(scope="module")
def model() -> HexarotorModel:
    return HexarotorModel.load()


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return pin.skew(a) @ b


def test_at_the_setpoint_and_at_rest_it_asks_the_hover_wrench(model, random_pose, rng) -> None:
    """Pose on the setpoint, no motion: the body wrench is the hover wrench (−m Rᵀg, c × −m Rᵀg) at any attitude."""
    for _ in range(10):
        T = random_pose(rng)
        controller = FlightController(model, period=PERIOD)
        wrench = controller.wrench(T, np.zeros(6), FlightSetpoint(T.translation.copy(), T.rotation.copy()))
        np.testing.assert_allclose(wrench, model.body.hover_wrench_body(T.rotation), rtol=0, atol=1e-10)


def test_position_error_gives_the_pid_force(model, rng) -> None:
    """Level, at rest, p_d − p = e: f_body = m (K_p e + K_i e h − g) after the first tick (∫e = e h)."""
    gains = FlightGains()
    for _ in range(10):
        error = 0.1 * rng.normal(size=3)
        controller = FlightController(model, period=PERIOD, gains=gains)
        wrench = controller.wrench(pin.SE3.Identity(), np.zeros(6), FlightSetpoint(error, np.eye(3)))
        force = model.mass * (gains.position * error + gains.integral * error * PERIOD - model.body.gravity_world)
        np.testing.assert_allclose(wrench[:3], force, rtol=0, atol=1e-10)
        np.testing.assert_allclose(wrench[3:], _cross(model.body.com_body, force), rtol=0, atol=1e-10)


def test_attitude_and_rate_errors_give_lees_torque(model, rng) -> None:
    """R = R_d Rz(θ) with ω = 0: τ = −K_R sin θ J e_z; R = R_d with rate ω: τ = −K_ω J ω + ω × J ω (about the CoM)."""
    gains, J = FlightGains(), model.body.inertia_com
    controller = FlightController(model, period=PERIOD, gains=gains)
    for _ in range(10):
        R_desired, theta, omega = pin.exp3(rng.normal(size=3)), rng.uniform(-1.5, 1.5), rng.normal(size=3)
        R = R_desired @ pin.exp3(np.array((0.0, 0.0, theta)))
        torque = controller.attitude_torque(R, np.zeros(3), R_desired, np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(torque, -gains.attitude * np.sin(theta) * J[:, 2], rtol=0, atol=1e-10)
        torque = controller.attitude_torque(R_desired, omega, R_desired, np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(torque, -gains.rate * J @ omega + _cross(omega, J @ omega), rtol=0, atol=1e-10)


def test_saturation_holds_the_integral(model) -> None:
    """While the allocator reports saturation ∫e is held: the second tick's force equals the first's."""
    controller = FlightController(model, period=PERIOD)
    setpoint = FlightSetpoint(np.array((0.2, -0.1, 0.3)), np.eye(3))
    first = controller.wrench(pin.SE3.Identity(), np.zeros(6), setpoint)
    np.testing.assert_array_equal(controller.wrench(pin.SE3.Identity(), np.zeros(6), setpoint, saturated=True), first)
    assert not np.array_equal(controller.wrench(pin.SE3.Identity(), np.zeros(6), setpoint), first)
