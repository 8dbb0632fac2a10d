"""The resolved-rate inner loop keeps its joint reference within the servo's limits (UR5e: π rad/s; 1000 rad/s²),
through the wrist alignment that arm-admittance's hand guiding passes, and the admittance's prediction over the
actuation delay keeps it there too."""

from __future__ import annotations

import numpy as np
import pytest

from interaction.errors import ConfigurationError
from platforms.arm import inverse_kinematics
from platforms.arm.controllers import ArmAdmittanceController
from platforms.arm.inverse_kinematics import ResolvedRate, scaled_within
from platforms.arm.model import HOME, JOINT_ACCEL_LIMIT, JOINT_SPEED_LIMIT, ArmModel


def test_scaling_within_a_bound_keeps_the_direction() -> None:
    scaled = scaled_within(np.array((3.0, -6.0, 1.0)), 2.0)
    np.testing.assert_allclose(scaled, (1.0, -2.0, 1.0 / 3.0))
    inside = np.array((0.5, -2.0))
    assert scaled_within(inside, 2.0) is inside


def test_a_scaled_vector_never_exceeds_its_bound_by_rounding() -> None:
    """4.11 × (π / 4.11) rounds to one ulp above π: the arm-server, whose limit is π, refused such a reference
    (one in a suite run). Over 10⁴ random vectors none may exceed the bound, and each keeps its direction."""
    assert 4.11 * (np.pi / 4.11) > np.pi  # the rounding this guards
    assert np.max(np.abs(scaled_within(np.array((4.11, -1.0)), np.pi))) == np.pi
    rng = np.random.default_rng(0)
    for vector in rng.normal(0.0, 5.0, (10_000, 6)):
        scaled = scaled_within(vector, JOINT_SPEED_LIMIT)
        assert np.max(np.abs(scaled)) <= JOINT_SPEED_LIMIT
        np.testing.assert_allclose(scaled, vector * min(1.0, JOINT_SPEED_LIMIT / np.max(np.abs(vector))), rtol=1e-15)


@pytest.mark.parametrize("limits", [(0.0, 1000.0), (np.pi, np.inf), (float("nan"), 1.0)])
def test_absurd_servo_limits_are_refused(limits) -> None:
    with pytest.raises(ConfigurationError):
        ResolvedRate(ArmModel.load(), HOME, period=2e-3, speed_limit=limits[0], accel_limit=limits[1])


@pytest.mark.slow
@pytest.mark.parametrize("delay_ticks", [0, 2])
def test_hand_guiding_through_the_wrist_alignment_stays_within_the_servo_limits(monkeypatch, delay_ticks: int) -> None:
    """arm-admittance's first 2 s at 500 Hz: the damped inverse asks for more than the limits (4.4 rad/s,
    1,200 rad/s² measured before the limits), and every servo reference sent keeps within them."""
    from sims.rigs.hand_guiding import guide

    asked, sent = [], []
    scale = inverse_kinematics.scaled_within

    def noting(vector, bound):
        asked.append(np.max(np.abs(vector)) / bound)
        return scale(vector, bound)

    def sending(self, measured):
        reference = step(self, measured)
        sent.append((np.max(np.abs(reference.velocity)), np.max(np.abs(reference.accel))))
        return reference

    step = ArmAdmittanceController.step
    monkeypatch.setattr(inverse_kinematics, "scaled_within", noting)
    monkeypatch.setattr(ArmAdmittanceController, "step", sending)
    guide(2.0, period=2e-3, delay_ticks=delay_ticks)
    sent = np.array(sent)
    assert max(asked) > 1.2  # the passage happened: the inverse asked for more than the servo takes
    assert sent[:, 0].max() <= JOINT_SPEED_LIMIT * (1 + 1e-12)
    assert sent[:, 1].max() <= JOINT_ACCEL_LIMIT * (1 + 1e-12)
