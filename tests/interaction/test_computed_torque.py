"""Seed 003's computed torque on a two-link planar arm with closed-form dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from interaction import ComputedTorque, JointDynamics, JointReference, JointState, MotionGains

G = 9.81


def two_link_dynamics(q: np.ndarray, dq: np.ndarray, m1: float = 2.0, m2: float = 1.5, l1: float = 0.5, l2: float = 0.4) -> JointDynamics:
    """M, c, g of a planar arm with point masses at the link ends (textbook closed form)."""
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    M = np.array(((m1 * l1**2 + m2 * (l1**2 + 2 * l1 * l2 * c2 + l2**2), m2 * (l1 * l2 * c2 + l2**2)), (m2 * (l1 * l2 * c2 + l2**2), m2 * l2**2)))
    c = np.array((-m2 * l1 * l2 * s2 * (2 * dq[0] * dq[1] + dq[1] ** 2), m2 * l1 * l2 * s2 * dq[0] ** 2))
    g = np.array(((m1 + m2) * l1 * G * math.cos(q[0]) + m2 * G * l2 * math.cos(q[0] + q[1]), m2 * G * l2 * math.cos(q[0] + q[1])))
    return JointDynamics(M, c, g)


def simulate(model_mass_scale: float, seconds: float = 2.0, h: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Regulate from rest to q_d; the controller's model has masses scaled by ``model_mass_scale``."""
    law = ComputedTorque(MotionGains.critically_damped(8.0, 2), period=h)
    q, dq = np.array((0.2, -0.4)), np.zeros(2)
    q_d = np.array((0.9, 0.5))
    reference = JointReference(q_d, np.zeros(2), np.zeros(2))
    errors = []
    for _ in range(int(seconds / h)):
        tau = law.step(JointState(q, dq), reference, two_link_dynamics(q, dq, 2.0 * model_mass_scale, 1.5 * model_mass_scale)).torque
        for _ in range(4):  # RK4 on the true plant, torque held
            def f(x):
                d = two_link_dynamics(x[:2], x[2:])
                return np.r_[x[2:], np.linalg.solve(d.mass_matrix, tau - d.bias_torque - d.gravity_torque)]

            x = np.r_[q, dq]
            k1 = f(x)
            k2 = f(x + h / 8 * k1)
            k3 = f(x + h / 8 * k2)
            k4 = f(x + h / 4 * k3)
            x = x + h / 24 * (k1 + 2 * k2 + 2 * k3 + k4)
            q, dq = x[:2], x[2:]
        errors.append(q_d - q)
    return np.arange(1, len(errors) + 1) * h, np.array(errors)


def test_exact_model_gives_the_designed_error_dynamics() -> None:
    """ë + 2ω ė + ω² e = 0 (critically damped): e(t) = e₀ (1 + ω t) e^(−ω t), within 1 % of e₀."""
    times, errors = simulate(1.0)
    e0 = np.array((0.7, 0.9))
    omega = 8.0
    expected = e0 * ((1 + omega * times) * np.exp(-omega * times))[:, None]
    assert np.max(np.abs(errors - expected)) < 0.01 * np.max(np.abs(e0))


@pytest.mark.slow
def test_mass_error_leaves_the_bias_seed_003_predicts() -> None:
    """10 % light model masses: at rest M̂ K_p e = g − ĝ (seed 003: ΔV drives q̈), so the steady
    error solves e = (M̂(q) K_p)⁻¹ (g(q) − ĝ(q)) at q = q_d − e (fixed point, computed here)."""
    _, wrong = simulate(0.9, seconds=3.0)
    q_d, kp = np.array((0.9, 0.5)), 64.0
    e = np.zeros(2)
    for _ in range(50):
        q = q_d - e
        true, model = two_link_dynamics(q, np.zeros(2)), two_link_dynamics(q, np.zeros(2), 1.8, 1.35)
        e = np.linalg.solve(model.mass_matrix * kp, true.gravity_torque - model.gravity_torque)
    np.testing.assert_allclose(wrong[-1], e, rtol=0.01)
    assert np.linalg.norm(e) > 0.03  # the bias is real, not numerical noise
