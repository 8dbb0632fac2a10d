"""Pose errors on SE(3), the 6-D impedance law, and frame invariants."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

import interaction
import interaction.pose_error
from interaction import (
    EulerSpring,
    Formulation,
    GeodesicSpring,
    ImpedanceGains,
    PoseReference,
    SpatialImpedance,
    SpatialSpring,
    ToolState,
    make_spring,
)
from sims.tooling.identification import SecondOrder, measure_step_response

PERIOD = 1e-3  # control period of the rigid-body loops [s]

twists = st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6).map(np.array)


@settings(max_examples=100, deadline=None)
@given(twist=twists)
def test_log_exp_round_trip(twist: np.ndarray) -> None:
    """log(exp(ξ)) = ξ for ‖ω‖ < π, and exp(log(T)) = T."""
    if np.linalg.norm(twist[3:]) >= math.pi - 1e-3:
        twist = twist * (math.pi - 0.1) / np.linalg.norm(twist[3:])
    T = pin.exp6(twist)
    np.testing.assert_allclose(pin.log6(T).vector, twist, atol=1e-9)
    np.testing.assert_allclose(pin.exp6(pin.log6(T)).homogeneous, T.homogeneous, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_power_is_frame_invariant(random_pose, seed: int) -> None:
    """f·v + τ·ω is the same after moving a twist and a wrench to another frame (Ad and Ad⁻ᵀ)."""
    rng = np.random.default_rng(seed)
    T = random_pose(rng)
    twist, wrench = rng.normal(size=6), rng.normal(size=6)
    twist_other = T.act(pin.Motion(twist)).vector
    wrench_other = T.act(pin.Force(wrench)).vector
    assert wrench_other @ twist_other == pytest.approx(wrench @ twist, rel=1e-9, abs=1e-12)


def _finite_difference_gradient(energy, H: pin.SE3, h: float = 1e-6) -> np.ndarray:
    grad = np.zeros(6)
    for i in range(6):
        step = np.zeros(6)
        step[i] = h
        grad[i] = (energy(H * pin.exp6(step)) - energy(H * pin.exp6(-step))) / (2 * h)
    return grad


@pytest.mark.parametrize("model", [GeodesicSpring, EulerSpring, SpatialSpring])
def test_restoring_wrench_is_minus_the_energy_gradient(random_spd, model, rng) -> None:
    """Each spring's wrench on the tool is −∂U/∂δ for a body-frame perturbation H exp(δ)."""
    K = random_spd(rng, 6, 5.0, 200.0)
    K[:3, 3:] = K[3:, :3] = 0.5 * (K[:3, 3:] + K[:3, 3:].T)  # the spatial spring wants symmetric K_c
    K = K if np.all(np.linalg.eigvalsh(K) > 0) else K + np.eye(6) * (1 - np.linalg.eigvalsh(K).min())
    spring = model(K)
    for _ in range(10):
        H = pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-1.0, 1.0, 3)), 0.3 * rng.normal(size=3))
        np.testing.assert_allclose(spring.restoring_wrench(H), -_finite_difference_gradient(spring.energy, H), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("model", [GeodesicSpring, EulerSpring, SpatialSpring])
def test_small_displacement_stiffness_is_K(model, rng) -> None:
    """For a small δ, W ≈ −K δ: all three models share the same linearisation."""
    K = np.diag((300.0, 200.0, 100.0, 20.0, 10.0, 5.0))
    K[0, 4] = K[4, 0] = K[1, 3] = K[3, 1] = 3.0  # coupling stiffness, symmetric K_c
    spring = model(K)
    delta = 1e-6 * rng.normal(size=6)
    np.testing.assert_allclose(spring.restoring_wrench(pin.exp6(delta)), -K @ delta, rtol=1e-4, atol=1e-12)


@pytest.mark.parametrize("model", [GeodesicSpring, EulerSpring])
def test_error_rate_is_the_error_jacobian_times_relative_twist(model, rng) -> None:
    """ė = E(e)⁻¹ Ṽ: the coordinates' velocity map agrees with finite differences."""
    spring = model(np.eye(6))
    for _ in range(10):
        H = pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-1.0, 1.0, 3)), rng.normal(size=3))
        twist = rng.normal(size=6)
        h = 1e-6
        rate = (spring.coordinates(H * pin.exp6(h * twist)) - spring.coordinates(H * pin.exp6(-h * twist))) / (2 * h)
        np.testing.assert_allclose(spring.velocity_map(spring.coordinates(H)) @ rate, twist, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(spring.pose(spring.coordinates(H)).homogeneous, H.homogeneous, atol=1e-12)


@pytest.mark.parametrize(("old", "new"), [("GeodesicError", GeodesicSpring), ("EulerError", EulerSpring)])
@pytest.mark.parametrize("module", [interaction, interaction.pose_error])
def test_old_spring_names_are_deprecated_aliases(module, old: str, new: type) -> None:
    """The springs' old names still give the springs, with a DeprecationWarning."""
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated, use .*{new.__name__}"):
        assert getattr(module, old) is new
    with pytest.raises(AttributeError):
        module.NoSuchSpring  # noqa: B018


def _regulate(plant, law: SpatialImpedance, reference: PoseReference, body, steps: int) -> None:
    """``steps`` ticks of the closed loop law → rigid-body plant, at PERIOD."""
    for _ in range(steps):
        state = plant.state()
        plant.step(law.step(state, reference, body.task_dynamics(state.T_world_tool, state.twist_tool)).wrench, PERIOD)


def _step_errors(body_plant, body, gains: ImpedanceGains, formulation: Formulation, wrench_tool: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """A constant wrench on the tool of the body held at its start pose by the law (gravity on):
    times and error coordinates log(T_d⁻¹T) (translation, rotation) at each tick."""
    T_start = pin.SE3(pin.rpy.rpyToMatrix(0.3, 0.2, -0.5), np.array((0.5, -0.2, 1.0)))
    plant = body_plant(T_start, environment=lambda T, V: wrench_tool)
    law = SpatialImpedance(gains, formulation=formulation)
    steps = int(round(duration / PERIOD))
    errors = np.zeros((steps + 1, 6))
    for k in range(steps):
        _regulate(plant, law, PoseReference(T_start), body, 1)
        errors[k + 1] = pin.log6(T_start.actInv(plant.T_world_tool)).vector
    return PERIOD * np.arange(steps + 1), errors


def test_law_is_left_invariant(body_gains, rigid_body) -> None:
    """The same physical situation in two world frames gives the same body wrench (1e-9)."""
    rng = np.random.default_rng(3)
    law_a, law_b = SpatialImpedance(body_gains), SpatialImpedance(body_gains)
    worst = 0.0
    for _ in range(20):
        T, T_d, T_shift = pin.SE3.Random(), pin.SE3.Random(), pin.SE3.Random()
        twist, wrench, twist_d, accel_d = (rng.normal(size=6) for _ in range(4))
        dynamics = rigid_body.task_dynamics(T, twist)
        a = law_a.step(ToolState(T, twist, wrench), PoseReference(T_d, twist_d, accel_d), dynamics).wrench
        # Body twists, body wrenches and body-frame dynamics do not change with the world frame.
        b = law_b.step(ToolState(T_shift * T, twist, wrench), PoseReference(T_shift * T_d, twist_d, accel_d), dynamics).wrench
        worst = max(worst, float(np.max(np.abs(a - b)) / np.max(np.abs(a))))
    assert worst < 1e-9


@pytest.mark.slow
def test_converges_from_170_degrees(body_plant, rigid_body) -> None:
    """From a 170° rotation error the geodesic impedance returns to Σ_d (< 0.05°)."""
    axis = np.array((1.0, -2.0, 0.5)) / np.linalg.norm((1.0, -2.0, 0.5))
    T_d = pin.SE3(np.eye(3), np.array((0.0, 0.0, 1.0)))
    plant = body_plant(T_d * pin.SE3(pin.exp3(math.radians(170.0) * axis), np.array((0.05, 0.0, 0.0))))
    gains = ImpedanceGains.critically_damped(np.r_[np.full(3, 100.0), np.full(3, 2.0)], np.r_[np.full(3, 1.0), np.full(3, 0.02)], 1.0)
    _regulate(plant, SpatialImpedance(gains), PoseReference(T_d), rigid_body, 6000)
    assert math.degrees(float(np.linalg.norm(pin.log3(T_d.actInv(plant.T_world_tool).rotation)))) < 0.05


def _wrench_growth(body_gains, kind: str, pitch_deg: float) -> float:
    """‖W_K‖ at pitch ``pitch_deg`` with 0.2 rad roll and yaw, over its value at pitch 45°."""
    spring = make_spring(kind, body_gains.stiffness)
    norm_at = lambda pitch: float(np.linalg.norm(spring.restoring_wrench(pin.SE3(pin.rpy.rpyToMatrix(0.2, math.radians(pitch), 0.2), np.zeros(3)))))  # noqa: E731
    return norm_at(pitch_deg) / norm_at(45.0)


def test_euler_error_is_singular_at_pitch_90_where_geodesic_is_not(body_gains) -> None:
    """‖W‖ grows like 1/cos(pitch) for the Euler error, stays bounded for the geodesic one."""
    euler = [_wrench_growth(body_gains, "euler", pitch) for pitch in (80.0, 89.0, 89.9)]
    geodesic = [_wrench_growth(body_gains, "geodesic", pitch) for pitch in (80.0, 89.0, 89.9)]
    assert euler[2] > 10 * euler[1] / 2 > 10 * euler[0] / 20
    assert euler[2] > 100
    assert max(geodesic) < 2.0


def test_euler_law_at_the_singularity_holds_a_finite_command(body_gains, rigid_body) -> None:
    """At exactly pitch 90° the Euler law's result is not finite: it holds the last command."""
    law = SpatialImpedance(body_gains, pose_error="euler", formulation="gravity-only")
    dynamics = rigid_body.task_dynamics(pin.SE3.Identity(), np.zeros(6))
    first = law.step(ToolState(pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.3, 0.0), np.zeros(3)), np.zeros(6), np.zeros(6)), PoseReference(pin.SE3.Identity()), dynamics)
    singular = law.step(ToolState(pin.SE3(pin.rpy.rpyToMatrix(0.1, math.pi / 2, 0.0), np.zeros(3)), np.zeros(6), np.zeros(6)), PoseReference(pin.SE3.Identity()), dynamics)
    assert np.all(np.isfinite(singular.wrench))
    assert singular.fault.value == "nonfinite-result"
    np.testing.assert_array_equal(singular.wrench, first.wrench)
    assert law.diagnostics.nonfinite_results == 1


@pytest.mark.slow
@pytest.mark.parametrize(("name", "wrench", "axis"), [("translation", np.array((1.0, 0, 0, 0, 0, 0)), 0), ("rotation", np.array((0, 0, 0, 0, 0, 0.02)), 5)])
def test_six_d_step_response_matches_the_desired_impedance(body_plant, rigid_body, body_gains, name, wrench, axis) -> None:
    """On the rigid body (tool off the CoM, gravity on) the 6-D law renders 𝔐, 𝔅, 𝔎 within 1 %."""
    g = body_gains
    expected = SecondOrder(g.inertia[axis, axis], g.damping[axis, axis], g.stiffness[axis, axis]).step_response(float(wrench[axis]))
    times, errors = _step_errors(body_plant, rigid_body, g, Formulation.TASK_DYNAMICS, wrench, 6.0)
    features = measure_step_response(times, errors[:, axis])
    assert features.peak_time == pytest.approx(expected.peak_time, rel=0.01)
    assert features.overshoot == pytest.approx(expected.overshoot, rel=0.01)
    assert features.steady_state == pytest.approx(expected.steady_state, rel=0.01)


def test_tracks_a_screw_motion_from_on_the_trajectory(body_plant, rigid_body, body_gains) -> None:
    """Σ_d(t) = T₀ exp(t V_d) with V̇_d ≠ 0 handled through a_ff: the body stays on it (1 mm, 0.1°)."""
    T0 = pin.SE3(pin.rpy.rpyToMatrix(0.2, -0.3, 0.1), np.array((0.0, 0.0, 1.0)))
    twist_d = np.array((0.3, -0.1, 0.2, 0.4, -0.3, 0.6))
    plant = body_plant(T0, twist_tool=twist_d)
    law = SpatialImpedance(body_gains)
    worst_position = worst_angle = 0.0
    for k in range(2000):
        reference = PoseReference(T0 * pin.exp6(twist_d * k * 1e-3), twist_d, np.zeros(6))
        state = plant.state()
        plant.step(law.step(state, reference, rigid_body.task_dynamics(state.T_world_tool, state.twist_tool)).wrench, 1e-3)
        error = (T0 * pin.exp6(twist_d * (k + 1) * 1e-3)).actInv(plant.T_world_tool)
        worst_position = max(worst_position, float(np.linalg.norm(error.translation)))
        worst_angle = max(worst_angle, math.degrees(float(np.linalg.norm(pin.log3(error.rotation)))))
    assert worst_position < 1e-3 and worst_angle < 0.1


def test_no_acceleration_formulation_shows_the_body_inertia(body_plant, rigid_body, body_gains) -> None:
    """Without acceleration feedback the closed loop is Λ ë + 𝔅 ė + 𝔎 e = W: the body's own
    (coupled, tool-frame) inertia Λ replaces 𝔐. Compared with scipy's LTI solution, 2 % of peak."""
    wrench = np.array((0.05, -0.03, 0.02, 0.0, 0.0, 0.0005))  # small: the linearised closed loop is the claim
    times, errors = _step_errors(body_plant, rigid_body, body_gains, Formulation.NO_ACCELERATION, wrench, 4.0)
    inertia, g = rigid_body.inertia_tool, body_gains
    inertia_inv = np.linalg.inv(inertia)
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-inertia_inv @ g.stiffness, -inertia_inv @ g.damping]])
    B = np.vstack((np.zeros((6, 6)), inertia_inv))
    system = scipy.signal.StateSpace(A, B, np.hstack((np.eye(6), np.zeros((6, 6)))), np.zeros((6, 6)))
    _, expected, _ = scipy.signal.lsim(system, np.tile(wrench, (len(times), 1)), times)
    for axis in (0, 1, 2, 5):
        assert np.max(np.abs(errors[:, axis] - expected[:, axis])) <= 0.02 * np.max(np.abs(expected[:, axis]))
