"""Seed 004's impedance learning (eq. (10), (19)): the reference model against its closed form,
the update rule by hand, and §4.3.1's simulation with both signs of the rates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from interaction.errors import ConfigurationError
from interaction.impedance_learning import ImpedanceLearning, ImpedanceProfile, ImpedanceReference, TrialRecord
from interaction.types import PointReference
from platforms.arm.model import HOME
from sims.plants.arm import ArmSim, SpringDamperEnvironment, build_arm_model
from sims.rigs.arm import null_space_controller


def test_reference_follows_the_mass_spring_damper_step_response() -> None:
    """Constant C_d, G_d and a force step F: e = x_d − x_r is M_d ë + C_d ė + G_d e = F from rest,
    e(t) = F/G_d (1 − e^{−ζωt}(cos ω_d t + ζω/ω_d sin ω_d t)); semi-implicit Euler at h = 0.1 ms."""
    m, c, k, force, h = 2.0, 20.0, 400.0, 5.0, 1e-4
    steps = 10_000
    reference = ImpedanceReference(m, ImpedanceProfile.constant(c, k, steps), period=h)
    omega, zeta = math.sqrt(k / m), c / (2 * math.sqrt(k * m))
    omega_d = omega * math.sqrt(1 - zeta**2)
    worst = 0.0
    for i in range(steps):
        x_r, v_r, _ = reference.step(force, (0.1, 0.0, 0.0))
        t = (i + 1) * h
        exact = force / k * (1 - math.exp(-zeta * omega * t) * (math.cos(omega_d * t) + zeta * omega / omega_d * math.sin(omega_d * t)))
        worst = max(worst, abs((0.1 - x_r) - exact))
    assert worst < 2e-3 * force / k


def test_update_is_eq_19() -> None:
    """C_d ← C_d − α_C ė_x (ṙ − ṙ_d) and G_d ← G_d − α_G e_x (ṙ − ṙ_d), ṙ − ṙ_d = b e_f − a ė_x
    (r = 𝒞ζ = a x + b ∫f_e on a robot at x = x_d − e_x), by hand on three samples."""
    learner = ImpedanceLearning(position_weight=10.0, force_weight=3.0, damping_rate=2.0, stiffness_rate=0.5, period=0.1)
    record = TrialRecord(np.array((0.0, 0.1, 0.2)), np.array((1.0, 0.5, 0.0)), np.array((0.0, 1.0, 2.0)))
    output_rate = 3.0 * record.force_error - 10.0 * record.error_rate
    updated = learner.update(ImpedanceProfile.constant(15.0, 10.0, 3), record)
    np.testing.assert_allclose(updated.damping, 15.0 - 2.0 * record.error_rate * output_rate)
    np.testing.assert_allclose(updated.stiffness, 10.0 - 0.5 * record.error * output_rate)
    np.testing.assert_allclose(learner.cost_signal(record), 10.0 * record.error - 3.0 * np.array((0.0, 0.0, 0.1)))


def test_profiles_stay_within_their_bounds_and_bad_input_is_refused() -> None:
    """Updates clip to the bounds; bad weights, bounds, inertia or period raise; a NaN force is counted."""
    learner = ImpedanceLearning(position_weight=1.0, force_weight=1.0, damping_rate=1e6, stiffness_rate=1e6, period=1e-3, damping_bounds=(5.0, 50.0))
    record = TrialRecord(np.full(4, 1.0), np.full(4, 1.0), np.full(4, 100.0))  # ṙ − ṙ_d > 0: both fall hard
    updated = learner.update(ImpedanceProfile.constant(20.0, 20.0, 4), record)
    np.testing.assert_array_equal(updated.damping, 5.0)
    np.testing.assert_array_equal(updated.stiffness, 0.0)
    with pytest.raises(ConfigurationError):
        ImpedanceLearning(position_weight=-1.0, force_weight=1.0, damping_rate=1.0, stiffness_rate=1.0, period=1e-3)
    with pytest.raises(ConfigurationError):
        ImpedanceLearning(position_weight=1.0, force_weight=1.0, damping_rate=1.0, stiffness_rate=1.0, period=1e-3, damping_bounds=(0.0, 1.0))
    with pytest.raises(ConfigurationError):
        ImpedanceReference(0.0, ImpedanceProfile.constant(1.0, 1.0, 2), period=1e-3)
    reference = ImpedanceReference(1.0, ImpedanceProfile.constant(1.0, 1.0, 2), period=1e-3)
    assert all(math.isfinite(v) for v in reference.step(math.nan, (0.0, 0.0, 0.0)))
    assert reference.invalid_forces == 1
    with pytest.raises(ConfigurationError):
        ImpedanceLearning(position_weight=1.0, force_weight=1.0, damping_rate=1.0, stiffness_rate=1.0, period=-1e-3)


def test_non_finite_samples_leave_the_profiles_unchanged_there() -> None:
    """One NaN force sample: the profiles keep their values at that sample, are updated elsewhere,
    and the sample is counted."""
    learner = ImpedanceLearning(position_weight=10.0, force_weight=3.0, damping_rate=2.0, stiffness_rate=2.0, period=1e-3)
    record = TrialRecord(np.full(3, 0.1), np.full(3, 0.2), np.array((1.0, math.nan, 1.0)))
    updated = learner.update(ImpedanceProfile.constant(15.0, 10.0, 3), record)
    assert np.all(np.isfinite(updated.damping)) and np.all(np.isfinite(updated.stiffness))
    assert updated.damping[1] == 15.0 and updated.stiffness[1] == 10.0 and updated.damping[0] != 15.0
    assert learner.skipped_samples == 1


def _paper_costs(sign: float) -> list[float]:
    """Seed 004 §4.3.1's 30 trials, 10 s each at 1 kHz, on a robot that tracks x_r exactly against the
    first-order environment C_e ẋ + G_e x = f_e (M_e = 0, C_e = 1, G_e = 10), x_d = 0.2 (1 − e^{−t}),
    C_d⁰ = 15, G_d⁰ = 10, M_d = 1, a = 10, b = 3, α_C = α_G = 2 · ``sign``: the cost of each trial."""
    period, samples = 1e-3, 10_000
    learner = ImpedanceLearning(position_weight=10.0, force_weight=3.0, damping_rate=2.0, stiffness_rate=2.0, period=period, damping_bounds=(1e-3, math.inf))
    profile, costs = ImpedanceProfile.constant(15.0, 10.0, samples), []
    for _ in range(30):
        reference = ImpedanceReference(1.0, profile, period=period)
        errors, rates, forces = np.zeros(samples), np.zeros(samples), np.zeros(samples)
        for k in range(samples):
            decay = math.exp(-k * period)
            desired = (0.2 * (1 - decay), 0.2 * decay, -0.2 * decay)
            x_r, v_r = desired[0] - reference.error, desired[1] - reference.error_rate
            errors[k], rates[k], forces[k] = reference.error, reference.error_rate, 1.0 * v_r + 10.0 * x_r
            reference.step(forces[k], desired)
        record = TrialRecord(errors, rates, forces)
        costs.append(learner.cost(record))
        profile = learner.update(profile, record, sign=sign)
    return costs


@pytest.mark.slow
def test_seed_004_simulation_learns_and_the_flipped_update_does_not() -> None:
    """§4.3.1 (M_e = 0, C_e = 1, G_e = 10, 30 iterations, α = 2): eq. (19) lowers the cost at every
    iteration, to below half (the paper: about a fifth); the same update with its sign flipped
    raises it (so the test sees the sign)."""
    learned, flipped = _paper_costs(1.0), _paper_costs(-1.0)
    assert np.all(np.diff(learned) < 0) and learned[-1] < 0.5 * learned[0]
    assert flipped[-1] > flipped[0]


def test_spring_damper_environment_is_what_the_ft_sensor_measures() -> None:
    """The tip pressed 2 cm into the eq. (9) environment (M_e = 0.5 kg, C_e = 30 N·s/m,
    G_e = 300 N/m, met through a 1e5 N/m contact) by the multi-priority controller: the F/T reading
    (gravity-compensated, tip frame) equals the environment's contact force on every tick within
    0.05 N, and at rest it is the series spring's d / (1/G_e + 1/k_c) for MuJoCo's tip depth d."""
    sim = ArmSim(build_arm_model(None), HOME)
    start = sim.tool_tip_pose().translation.copy()
    down = np.array((0.0, 0.0, -1.0))
    sim.environment = SpringDamperEnvironment(start, down, 0.5, 30.0, 300.0)
    controller = null_space_controller("no-observer")
    for k in range(2000):
        depth = 0.02 * min(1.0, k / 500)
        measured = sim.state()
        command = controller.step(measured, PointReference(start + depth * down, np.zeros(3), np.zeros(3)))
        sim.step_torque(command.torque, 1e-3)
        reading = -float(down @ (sim.tool_tip_pose().rotation @ sim.state().wrench_ext_tool[:3]))
        assert reading == pytest.approx(sim.environment_force, abs=0.05)
    tip_depth = float(down @ (sim.tool_tip_pose().translation - start))
    assert tip_depth > 0.01
    assert sim.environment_force == pytest.approx(tip_depth / (1 / 300.0 + 1 / 1e5), abs=0.02)
