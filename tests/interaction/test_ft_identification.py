"""Identification: exact data give exact parameters (static LS, RLS); conditioning; change detection."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from interaction import ConfigurationError
from interaction.errors import InteractionError
from interaction.ft import (
    InertialParameters,
    PayloadChangeDetector,
    RecursiveInertialIdentification,
    icosahedron_directions,
    identify_static,
    payload_regressor,
    physically_consistent,
    pseudo_inertia,
)

G = 9.81  # [m/s²]
BODY = pin.Inertia(1.7, np.array((0.04, -0.01, 0.05)), np.array(((3e-3, 2e-4, -1e-4), (2e-4, 4e-3, 3e-4), (-1e-4, 3e-4, 1.5e-3))))
BIAS = np.array((2.5, -3.0, 1.2, 0.08, -0.11, 0.05))  # [N, N·m]


def _static_reading(gravity_sensor: np.ndarray, body: pin.Inertia = BODY) -> np.ndarray:
    """r = −m g + b_f, g × (m c) + b_τ, written out (the sensor holds the body against gravity)."""
    m, c = body.mass, body.lever
    return np.concatenate((-m * gravity_sensor, np.cross(gravity_sensor, m * c))) + BIAS


def _excitation(rng, n):
    """n random samples of a free motion: twist, spatial acceleration, gravity in S."""
    for _ in range(n):
        quaternion = rng.normal(size=4)
        R = pin.Quaternion(*(quaternion / np.linalg.norm(quaternion))).toRotationMatrix()
        yield np.r_[rng.normal(scale=0.3, size=3), rng.normal(scale=3.0, size=3)], np.r_[rng.normal(scale=2.0, size=3), rng.normal(scale=15.0, size=3)], R.T @ np.array((0, 0, -G))


def test_icosahedron_directions_are_unit_balanced_and_isotropic() -> None:
    """12 unit vectors, Σ u = 0, Σ u uᵀ = 4 I (what makes the static regressor's columns orthogonal)."""
    u = icosahedron_directions()
    assert u.shape == (12, 3)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(u.sum(axis=0), 0.0, atol=1e-14)
    np.testing.assert_allclose(u.T @ u, 4.0 * np.eye(3), atol=1e-14)


def test_static_least_squares_recovers_exact_parameters_from_exact_data() -> None:
    """Noise-free readings at the 12 icosahedron poses → m, c, b to 1e-9; condition number 1."""
    gravity = G * icosahedron_directions()
    result = identify_static(gravity, np.array([_static_reading(g) for g in gravity]))
    assert result.mass == pytest.approx(BODY.mass, abs=1e-9)
    np.testing.assert_allclose(result.com_sensor, BODY.lever, atol=1e-9)
    np.testing.assert_allclose(result.bias_sensor, BIAS, atol=1e-9)
    assert result.condition_number == pytest.approx(1.0, abs=1e-9)
    assert np.all(result.residual_rms < 1e-12)


def test_clustered_poses_condition_worse_and_parallel_ones_are_refused() -> None:
    """12 poses within 45° of hanging straight down: condition number ≈ 4.2 (> 3; still exact); all parallel: refused."""
    tilt = np.deg2rad(45.0)
    azimuths = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    cone = np.array([(np.sin(tilt * (1 + k % 2) / 2) * np.cos(a), np.sin(tilt * (1 + k % 2) / 2) * np.sin(a), -np.cos(tilt * (1 + k % 2) / 2)) for k, a in enumerate(azimuths)])
    result = identify_static(G * cone, np.array([_static_reading(G * u) for u in cone]))
    assert result.condition_number > 3.0
    assert result.mass == pytest.approx(BODY.mass, abs=1e-9)
    parallel = np.tile((0.0, 0.0, -G), (12, 1))
    with pytest.raises(ConfigurationError, match="do not determine"):
        identify_static(parallel, np.array([_static_reading(g) for g in parallel]))


def test_rls_recovers_all_ten_parameters_and_bias_from_exact_data(rng) -> None:
    """Noise-free free-motion samples: RLS (λ = 0.995) → π (all 10) and b to 1e-9."""
    rls = RecursiveInertialIdentification(forgetting=0.995, initial_covariance=1e6)
    truth = np.r_[BODY.toDynamicParameters(), BIAS]
    for twist, accel, gravity in _excitation(rng, 3000):
        V = pin.Motion(twist)
        reading = (BODY * pin.Motion(accel - np.r_[gravity, 0, 0, 0]) + V.cross(BODY * V)).vector + BIAS  # spatial-inertia algebra, not the regressor
        rls.update(reading, twist, accel, gravity)
    np.testing.assert_allclose(rls.theta, truth, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(physically_consistent(rls.inertial_vector, margin=1e-7), rls.inertial_vector)  # consistent already: untouched


def test_rls_with_forgetting_reidentifies_a_picked_up_payload(rng) -> None:
    """After the body gains 0.5 kg at 8 cm, a restarted RLS converges to the new π within 1e-9 in 2000 samples."""
    rls = RecursiveInertialIdentification(forgetting=0.99, initial_covariance=1e6)
    samples = list(_excitation(rng, 4000))
    heavier = BODY + pin.Inertia(0.5, np.array((0.0, 0.08, 0.02)), np.diag((1e-4, 1e-4, 1e-4)))
    for k, (twist, accel, gravity) in enumerate(samples):
        body = BODY if k < 2000 else heavier
        if k == 2000:
            rls.restart(1e6)
        rls.update(payload_regressor(twist, accel, gravity) @ body.toDynamicParameters() + BIAS, twist, accel, gravity)
    np.testing.assert_allclose(rls.inertial_vector, heavier.toDynamicParameters(), atol=1e-9)
    np.testing.assert_allclose(rls.bias_sensor, BIAS, atol=1e-9)


def test_rls_at_rest_does_not_wind_up_and_still_identifies_when_the_motion_comes() -> None:
    """5000 samples of one resting pose (λ = 0.99: forgetting, no excitation) never raise, and P stays symmetric
    positive definite within its opening trace (16 p₀); the free motion after them identifies π and b no slower than
    an RLS opened fresh on the same motion. Without the bound P lost its definiteness after 2707 such samples and
    the next update raised (after 2·10⁴ at λ = 0.999)."""
    truth = np.r_[BODY.toDynamicParameters(), BIAS]
    twist, accel, gravity = np.zeros(6), np.zeros(6), np.array((0.0, 0.0, -G))
    resting = payload_regressor(twist, accel, gravity) @ truth[:10] + BIAS
    rested, fresh = (RecursiveInertialIdentification(forgetting=0.99, initial_covariance=1e3) for _ in range(2))
    for _ in range(5000):
        rested.update(resting, twist, accel, gravity)
    assert np.linalg.eigvalsh(rested.covariance)[0] > 0 and np.trace(rested.covariance) <= 16e3 * (1 + 1e-12)
    for twist, accel, gravity in _excitation(np.random.default_rng(0), 2000):
        for rls in (rested, fresh):
            rls.update(payload_regressor(twist, accel, gravity) @ truth[:10] + BIAS, twist, accel, gravity)
    assert np.max(np.abs(rested.theta - truth)) <= min(1e-9, np.max(np.abs(fresh.theta - truth)))


def test_change_detector_stays_quiet_on_noise_and_fires_on_a_new_payload(rng) -> None:
    """Residual = white noise of σ: no alarm in 20 000 samples (α = 1e-9); +0.2 kg: alarm within one window."""
    sigma = np.array((0.06, 0.06, 0.06, 0.0015, 0.0015, 0.0015))  # [N, N·m]
    detector = PayloadChangeDetector(sigma, window=50, false_alarm=1e-9)
    assert not any(detector.update(rng.normal(size=6) * sigma) for _ in range(20_000))
    extra = np.concatenate((np.array((0.0, 0.0, -0.2 * G)), np.zeros(3)))  # 0.2 kg more, hanging
    fired = [detector.update(rng.normal(size=6) * sigma + extra) for _ in range(50)]
    assert any(fired) and fired.index(True) < 50


def test_rls_and_detector_skip_a_bad_sample(rng) -> None:
    """A NaN reading: RLS leaves θ̂ and P as they were and counts it; the detector neither takes nor fires on its NaN residual."""
    rls = RecursiveInertialIdentification(forgetting=0.99, initial_covariance=1e3, initial=np.r_[BODY.toDynamicParameters(), BIAS])
    theta, covariance = rls.theta.copy(), rls.covariance.copy()
    twist, accel, gravity = next(_excitation(rng, 1))
    residual = rls.update(np.full(6, np.nan), twist, accel, gravity)
    assert np.isnan(residual).all() and rls.skipped == 1
    np.testing.assert_array_equal(rls.theta, theta)
    np.testing.assert_array_equal(rls.covariance, covariance)
    detector = PayloadChangeDetector(np.ones(6), window=2, false_alarm=1e-3)
    assert not detector.update(residual)
    assert not detector.update(np.zeros(6)) and not detector.update(np.zeros(6)) and detector.statistic == 0.0


def test_pseudo_inertia_is_the_second_moment_of_the_mass() -> None:
    """For a cloud of point masses, J(π) = Σ mᵢ [xᵢ; 1][xᵢ; 1]ᵀ (π summed from Pinocchio's point inertias): positive definite."""
    rng = np.random.default_rng(3)
    masses, points = rng.uniform(0.1, 1.0, 7), rng.normal(scale=0.05, size=(7, 3))
    pi = sum(pin.Inertia(m, x, np.zeros((3, 3))).toDynamicParameters() for m, x in zip(masses, points))
    moment = sum(m * np.outer(np.r_[x, 1.0], np.r_[x, 1.0]) for m, x in zip(masses, points))
    np.testing.assert_allclose(pseudo_inertia(pi), moment, atol=1e-15)
    assert np.linalg.eigvalsh(pseudo_inertia(pi))[0] > 0


def _principal_moments_about_com(pi: np.ndarray) -> np.ndarray:
    """Eigenvalues of I_c = Ī − m [c]ₓᵀ[c]ₓ, written out from π (not from J)."""
    m, c = pi[0], pi[1:4] / pi[0]
    xx, xy, yy, xz, yz, zz = pi[4:]
    inertia_origin = np.array(((xx, xy, xz), (xy, yy, yz), (xz, yz, zz)))
    return np.linalg.eigvalsh(inertia_origin - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c)))


def test_a_poorly_excited_noisy_fit_goes_non_physical_and_the_projection_is_a_body_closer_to_the_truth() -> None:
    """The 0.2 kg tool, 500 samples of slow motion (ω ~ 0.2 rad/s, ω̇ ~ 2 rad/s²) and the Mini45's noise: the
    unconstrained RLS estimate has a negative pseudo-inertia eigenvalue; projected (margin 1e-7) it has
    m > 0, principal moments ≥ 0 that meet the triangle inequalities, J no farther from the truth's, and it is the set's
    nearest point to the estimate (the projection's variational inequality against three members)."""
    tool = pin.Inertia(0.2, np.array((0.0, 0.0, 0.03)), np.diag((1e-4, 1e-4, 5e-5)))
    sigma = np.array((1 / 16, 1 / 16, 1 / 16, 1 / 752, 1 / 752, 1 / 752))  # [N, N·m]
    rng = np.random.default_rng(0)
    rls = RecursiveInertialIdentification(forgetting=1.0, initial_covariance=1e6)
    for _ in range(500):
        quaternion = rng.normal(size=4)
        R = pin.Quaternion(*(quaternion / np.linalg.norm(quaternion))).toRotationMatrix()
        twist, accel = np.r_[rng.normal(scale=0.05, size=3), rng.normal(scale=0.2, size=3)], np.r_[rng.normal(scale=0.3, size=3), rng.normal(scale=2.0, size=3)]
        gravity = R.T @ np.array((0.0, 0.0, -G))
        V = pin.Motion(twist)
        reading = (tool * pin.Motion(accel - np.r_[gravity, 0, 0, 0]) + V.cross(tool * V)).vector + rng.normal(size=6) * sigma
        rls.update(reading, twist, accel, gravity)
    estimate, truth = rls.inertial_vector, tool.toDynamicParameters()
    assert np.linalg.eigvalsh(pseudo_inertia(estimate))[0] < 0  # the unconstrained fit is no body
    projected = physically_consistent(estimate, margin=1e-7)
    assert np.linalg.eigvalsh(pseudo_inertia(projected))[0] >= 1e-7 - 1e-15
    InertialParameters(projected)  # a positive mass: the compensation accepts it
    moments = np.sort(_principal_moments_about_com(projected))
    assert moments[0] >= 0 and moments[2] <= moments[0] + moments[1] + 1e-12
    distance = np.linalg.norm(pseudo_inertia(projected) - pseudo_inertia(truth))
    assert distance <= np.linalg.norm(pseudo_inertia(estimate) - pseudo_inertia(truth))
    # the nearest point of the convex set {J ⪰ εI}: ⟨Ĵ − J_p, Y − J_p⟩ ≤ 0 for every Y in it (the truth, εI, a point cloud)
    cloud = sum(pin.Inertia(0.05, x, np.zeros((3, 3))).toDynamicParameters() for x in rng.normal(scale=0.05, size=(6, 3)))
    for member in (pseudo_inertia(truth), 1e-7 * np.eye(4), pseudo_inertia(cloud)):
        assert np.sum((pseudo_inertia(estimate) - pseudo_inertia(projected)) * (member - pseudo_inertia(projected))) <= 1e-15


@pytest.mark.parametrize(("vector", "margin"), [(np.full(10, np.nan), 1e-7), (np.ones(10), -1.0), (np.ones(10), np.inf), (np.ones(9), 1e-7)])
def test_physically_consistent_refuses_bad_input(vector, margin) -> None:
    """NaN parameters, a negative or infinite margin, a wrong length: refused with the package's errors."""
    with pytest.raises(InteractionError):
        physically_consistent(vector, margin=margin)
