"""Hexarotor flight and the core's impedance at the probe, on the MuJoCo vehicle."""

from __future__ import annotations

import numpy as np
import pytest

from sims.scenarios import hexarotor as hex_scenarios


def test_tilted_hover_holds_position_and_attitude() -> None:
    """Hover at 20° pitch, 10° roll: ≤ 1 cm and ≤ 0.5° after settling, without saturating."""
    result = hex_scenarios.tilted_hover()
    assert result["position_error_max"] <= 0.01
    assert result["attitude_error_max"] <= 0.5
    assert result["max_thrust"] < hex_scenarios.vehicle().thrust_max[0]


def test_pose_tracking_translation_and_yaw() -> None:
    """1 m and 30° yaw in 4 s: position RMSE ≤ 5 mm, attitude RMSE ≤ 1.5°."""
    result = hex_scenarios.pose_tracking()
    assert result["position_rmse"] <= 0.005
    assert result["attitude_rmse"] <= 1.5


def test_impedance_at_the_probe_renders_the_desired_impedance() -> None:
    """The core's full-compensation impedance on the vehicle: 𝔐, 𝔅, 𝔎 along the probe within 5 %."""
    mass, damping, stiffness = hex_scenarios.impedance_push()
    g = hex_scenarios.HEX_IMPEDANCE_GAINS
    assert mass == pytest.approx(g.inertia[2, 2], rel=0.05)
    assert damping == pytest.approx(g.damping[2, 2], rel=0.05)
    assert stiffness == pytest.approx(g.stiffness[2, 2], rel=0.05)


def test_rotor_lag_inversion_reaches_the_desired_thrust_in_one_period() -> None:
    """With ḟ = (f_cmd − f)/τ, the inverted command lands the thrust on f_des after one period."""
    import math

    from platforms.hexarotor.rotor_dynamics import RotorLagCompensation

    tau, h = 0.03, 0.002
    compensation = RotorLagCompensation(tau, h, np.full(6, 100.0))
    measured, desired = np.full(6, 5.0), np.array((5.2, 4.8, 5.3, 5.0, 5.1, 4.9))  # small steps: no clipping
    command = compensation.command(desired, measured)
    reached = measured + (1 - math.exp(-h / tau)) * (command - measured)
    np.testing.assert_allclose(reached, desired, atol=1e-12)


def test_saturation_keeps_bounds_and_priorities() -> None:
    """Beyond the rotors: no thrust outside [0, f_max], torque and lift kept, the lateral force gives."""
    result = hex_scenarios.saturation()
    assert result["violations"] == 0
    assert result["torque_error"] <= 0.05 and result["vertical_force_error"] <= 0.5
    assert result["lateral_shortfall"] > 20.0  # the demand really was infeasible
    assert result["tilt_max"] <= 5.0 and result["final_position_error"] <= 0.05


def test_gust_is_rejected() -> None:
    """A 15 N peak gust: the vehicle deviates (a few cm) and comes back within 1 cm."""
    result = hex_scenarios.gust()
    assert 0.01 < result["max_deviation"] < 0.2
    assert result["recovery_time"] < 3.0


def test_admittance_push_follows_the_model() -> None:
    """A person's push in hover: the probe tip follows the admittance model within 1 cm RMS."""
    result = hex_scenarios.admittance_push()
    assert result["tracking_rmse"] <= 0.01
    assert result["tracking_max"] < 0.02


def test_rotor_failure_lands() -> None:
    """Rotor 3 out, detected after 50 ms: the vehicle stays up, descends and lands softly, upright."""
    result = hex_scenarios.rotor_failure()
    assert result["landed"] == 1.0
    assert result["touchdown_speed"] < 0.5
    assert result["max_tilt_deg"] < 90.0
    assert result["landing_time"] > 4.0  # after the planned descent, not a fall
