"""The twist check of real PX4 (``interact sitl-flight px4 --task twist``) without PX4: its figures on synthetic
flights with closed-form answers, and what it records of the client and of the bridge's truth from messages
as pymavlink decodes them. The flight itself is in the ``sitl`` lane (test_sitl_flights.py)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from links.mavlink import frames
from links.mavlink.endpoint import mavlink
from links.mavlink.offboard import OffboardClient
from sims.rigs.ft_link import FT_TRUTH
from sims.rigs.sitl_twist import TWIST_TARGETS, ClientTwist, TruthRecord, twist_figures
from sims.tooling.report import ScenarioReport

YAW = math.radians(60.0)
R_YAW = pin.rpy.rpyToMatrix(0.0, 0.0, YAW)


def _velocity_world(t: np.ndarray) -> np.ndarray:
    """A smooth out-and-back move, world ENU [m/s]: v = a sin(2πt/8) along (1.2, 0.6, 0.3)/|·|."""
    direction = np.array((1.2, 0.6, 0.3)) / np.linalg.norm((1.2, 0.6, 0.3))
    return 0.3 * np.sin(2 * math.pi * t / 8.0)[:, None] * direction


def _specific_force_frd(t: float) -> np.ndarray:
    """The move's specific force in body FRD, closed form: R_z(60°)ᵀ(v̇ − g), v̇ = 0.3 (2π/8) cos(2πt/8) along the move."""
    direction = np.array((1.2, 0.6, 0.3)) / np.linalg.norm((1.2, 0.6, 0.3))
    accel_world = 0.3 * (2 * math.pi / 8.0) * math.cos(2 * math.pi * t / 8.0) * direction
    return frames.body_to_frd(R_YAW.T @ (accel_world - np.array((0.0, 0.0, -9.81))))


def _flight(client_body_velocity, estimate_error_world=(0.0, 0.0, 0.0), estimate_lag=0.0, accelerometer=_specific_force_frd):
    """Truth every 4 ms from 0 to 20 s; the client's ODOMETRY every 10 ms and LOCAL_POSITION_NED every 20 ms from
    2 to 18 s, the estimate being the truth ``estimate_lag`` s late plus ``estimate_error_world``; the client's body
    velocity is ``client_body_velocity(v_estimate_world)``; HIGHRES_IMU every 4 ms from 2 to 18 s, ``accelerometer(t)``."""
    truth = TruthRecord()
    for t in np.arange(0.0, 20.0, 0.004):
        truth.times.append(t)
        truth.twists_body.append(np.concatenate((R_YAW.T @ _velocity_world(np.array([t]))[0], (0.0, 0.0, 0.01))))
        truth.R_world_body.append(R_YAW)
        truth.positions_world.append(np.zeros(3))
    client = ClientTwist()
    for k in range(200, 1800):
        t = k * 0.01
        v_estimate = _velocity_world(np.array([t - estimate_lag]))[0] + np.asarray(estimate_error_world)
        client.times.append(t)
        client.twists_body.append(np.concatenate((client_body_velocity(v_estimate), (0.0, 0.0, 0.01))))
        client.R_world_body.append(R_YAW)
        client.positions_world.append(np.zeros(3))
        if k % 2 == 0:
            client.estimate_velocities_world[round(t * 1e3)] = v_estimate
    for t in np.arange(2.0, 18.0, 0.004):
        client.accelerometer_times.append(t)
        client.accelerometer_frd.append(accelerometer(t))
    return client, truth


def _slip_rms(times: np.ndarray) -> float:
    """|(R_z(60°) − I) v| = 2 sin 30° |v_horizontal| = |v_horizontal|, rms over ``times``."""
    return float(np.sqrt(np.mean(np.sum(_velocity_world(times)[:, :2] ** 2, axis=1))))


def test_a_client_that_reads_the_frames_right_shows_only_the_estimator_s_error() -> None:
    """Estimate = truth + a constant world error δ, client body velocity = Rᵀ v_estimate: the error against the truth is
    |δ| (both ways), the client adds 0 to the estimate, and a frame slip would be |(R_z(60°) − I) v| = |v_horizontal|."""
    delta = np.array((0.004, -0.003, 0.001))
    client, truth = _flight(lambda v: R_YAW.T @ v, estimate_error_world=delta)
    figures = twist_figures(client, truth, (2.0, 18.0), warnings=0, started=0.0)
    assert figures.linear_rms_error_m_s == pytest.approx(np.linalg.norm(delta), rel=1e-9)
    assert figures.estimator_rms_error_m_s == pytest.approx(np.linalg.norm(delta), rel=1e-9)
    assert figures.client_vs_estimate_rms_m_s < 1e-12
    assert abs(figures.excess_over_estimator_m_s) < 1e-9
    assert figures.angular_rms_error_rad_s < 1e-12
    assert figures.frame_slip_rms_m_s == pytest.approx(_slip_rms(np.array(client.times)), rel=1e-3)
    assert figures.yaw_min_deg == pytest.approx(60.0)
    assert figures.true_peak_speed_m_s == pytest.approx(0.3, rel=1e-3)
    assert figures.best_lag_ms == 0.0
    assert (figures.samples, figures.matched_estimates) == (1600, 800)
    report = ScenarioReport("sitl-px4-twist")
    report.judge(figures, TWIST_TARGETS)
    assert report.passed


def test_a_client_that_takes_the_world_velocity_for_the_body_s_fails() -> None:
    """The issue's bug: the LOCAL_NED velocity read as body FRD. The client's error over PX4's own estimate is then the
    frame slip itself, |v_horizontal| at 60° of yaw, and the check fails; the estimator's own error stays 0."""
    client, truth = _flight(lambda v: v)
    figures = twist_figures(client, truth, (2.0, 18.0), warnings=0, started=0.0)
    assert figures.estimator_rms_error_m_s < 1e-12
    assert figures.client_vs_estimate_rms_m_s == pytest.approx(_slip_rms(np.array(client.times)[::2]), rel=1e-3)
    assert figures.linear_rms_error_m_s == pytest.approx(figures.frame_slip_rms_m_s, rel=1e-6)  # the truth interpolated on its 4 ms grid
    report = ScenarioReport("sitl-px4-twist")
    report.judge(figures, TWIST_TARGETS)
    assert not report.passed
    assert not report.metric("client_vs_estimate_rms_m_s").ok and not report.metric("excess_over_estimator_m_s").ok


def test_the_accelerometer_px4_reports_is_checked_against_the_truth_s_specific_force() -> None:
    """An accelerometer that reads the closed-form specific force plus a constant bias b: its rms and mean error are
    |b| (the truth's p̈ differenced on its 4 ms grid); one read in FLU instead of FRD is 2 g off and fails the target."""
    bias = np.array((0.003, -0.002, 0.004))
    client, truth = _flight(lambda v: R_YAW.T @ v, accelerometer=lambda t: _specific_force_frd(t) + bias)
    figures = twist_figures(client, truth, (2.0, 18.0), warnings=0, started=0.0)
    assert figures.accelerometer_rms_error_m_s2 == pytest.approx(np.linalg.norm(bias), abs=1e-6)
    assert figures.accelerometer_mean_error_m_s2 == pytest.approx(np.linalg.norm(bias), abs=1e-6)
    assert figures.accelerometer_samples == 4000
    client, truth = _flight(lambda v: R_YAW.T @ v, accelerometer=lambda t: frames.frd_to_body(_specific_force_frd(t)))
    report = ScenarioReport("sitl-px4-twist")
    report.judge(twist_figures(client, truth, (2.0, 18.0), warnings=0, started=0.0), TWIST_TARGETS)
    assert report.metric("accelerometer_rms_error_m_s2").value == pytest.approx(2 * 9.81, rel=1e-3)
    assert not report.passed and not report.metric("accelerometer_rms_error_m_s2").ok


def test_client_twist_keeps_px4_s_accelerometer_by_its_time_and_drops_a_nan_one() -> None:
    record, client = ClientTwist(), OffboardClient("udpout:127.0.0.1:9")
    try:
        for xacc in (0.1, math.nan):
            message = _decoded(lambda mav, x=xacc: mav.highres_imu_encode(7_000_000, x, -0.2, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
            record.take(client, message)
    finally:
        client.close()
    assert record.accelerometer_times == [7.0]
    np.testing.assert_allclose(record.accelerometer_frd, [(0.1, -0.2, -9.8)], rtol=1e-6)


def test_an_estimate_30_ms_late_shows_as_the_best_lag() -> None:
    client, truth = _flight(lambda v: R_YAW.T @ v, estimate_lag=0.03)
    assert twist_figures(client, truth, (2.0, 18.0), warnings=0, started=0.0).best_lag_ms == pytest.approx(-30.0)


def test_a_flight_that_never_moved_or_never_turned_fails() -> None:
    """At rest (all speeds ×0.01) the move did not happen; at yaw 0 a frame slip cannot show: each fails its event target."""
    client, truth = _flight(lambda v: R_YAW.T @ v)
    truth.twists_body = [np.concatenate((0.01 * row[:3], row[3:])) for row in truth.twists_body]
    report = ScenarioReport("sitl-px4-twist")
    report.judge(twist_figures(client, truth, (2.0, 18.0), warnings=0, started=0.0), TWIST_TARGETS)
    assert not report.metric("true_peak_speed_m_s").ok
    client, truth = _flight(lambda v: v)
    client.R_world_body = [np.eye(3)] * len(client.R_world_body)
    report = ScenarioReport("sitl-px4-twist")
    report.judge(twist_figures(client, truth, (2.0, 18.0), warnings=0, started=0.0), TWIST_TARGETS)
    assert not report.metric("yaw_min_deg").ok


def _decoded(pack) -> object:
    """A message as a receiver's pymavlink decodes it (``pack(mav)`` returns the message object)."""
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    receiver = mavlink.MAVLink(None)
    return receiver.parse_char(pack(sender).pack(sender))


def test_client_twist_keeps_what_the_client_took_and_counts_what_it_dropped() -> None:
    """PX4's ODOMETRY (velocity in LOCAL_NED, yaw 60°) through a real client: recorded as the client made it (body
    velocity Rᵀ v); a NaN one is dropped by the client and counted; LOCAL_POSITION_NED is kept by its millisecond."""
    client = OffboardClient("udpout:127.0.0.1:9")
    record = ClientTwist()
    R_ned_frd = frames.rotation_to_ned_frd(R_YAW)
    q = frames.quaternion_wxyz(R_ned_frd)
    v_ned = frames.world_to_ned(np.array((0.2, 0.1, 0.05)))
    nan21 = [math.nan] * 21

    def odometry(usec, vx):
        return lambda mav: mav.odometry_encode(usec, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_NED, 1.0, 2.0, -3.0, q, vx, *v_ned[1:], 0, 0, 0, nan21, nan21, 0, 0, 0)

    try:
        for message in (
            _decoded(odometry(5_000_000, v_ned[0])),
            _decoded(odometry(5_010_000, math.nan)),
            _decoded(lambda mav: mav.local_position_ned_encode(5000, 2.0, 1.0, -3.0, *v_ned)),
        ):
            client.absorb(message)
            record.take(client, message)
    finally:
        client.close()
    assert record.times == [5.0]
    np.testing.assert_allclose(record.R_world_body[0] @ record.twists_body[0][:3], (0.2, 0.1, 0.05), atol=1e-6)
    np.testing.assert_allclose(record.twists_body[0][:3], R_YAW.T @ np.array((0.2, 0.1, 0.05)), atol=1e-6)
    assert record.dropped_odometry == 1
    np.testing.assert_allclose(record.estimate_velocities_world[5000], (0.2, 0.1, 0.05), atol=1e-6)


def test_truth_record_reads_the_bridge_s_ground_truth_and_ignores_the_rest() -> None:
    """The F/T link's truth ODOMETRY (world NED, velocity body FRD) becomes body FLU and world ENU; the measured
    component's messages are not the truth; a NaN one is counted."""
    record = TruthRecord()
    q = frames.quaternion_wxyz(frames.rotation_to_ned_frd(R_YAW))
    nan21 = [math.nan] * 21

    def truth(vx, component):
        sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=component)
        message = sender.odometry_encode(2_000_000, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, 1.0, 2.0, -3.0, q, vx, 0.2, -0.1, 0.0, 0.0, 0.3, nan21, nan21, 0, 0, 100)
        return mavlink.MAVLink(None).parse_char(message.pack(sender))

    for message in (truth(0.5, FT_TRUTH), truth(9.0, FT_TRUTH + 1), truth(math.nan, FT_TRUTH)):
        record.take(message)
    assert record.times == [2.0] and record.invalid_messages == 1
    np.testing.assert_allclose(record.twists_body[0], (0.5, -0.2, 0.1, 0.0, 0.0, -0.3), atol=1e-7)
    np.testing.assert_allclose(record.R_world_body[0], R_YAW, atol=1e-6)
    np.testing.assert_allclose(record.positions_world[0], (2.0, 1.0, 3.0), atol=1e-6)
