"""The client's twist against the bridge's ground truth on real PX4 SITL (issue 15, ``interact sitl-flight
px4 --task twist``).

PX4 v1.16 sends ODOMETRY's velocity in local NED (``child_frame_id`` MAV_FRAME_LOCAL_NED), and a client
that reads it as body FRD is wrong by the yaw angle. That error vanishes at yaw 0 and at rest, so the
flight yaws to :data:`TWIST_YAW` and moves: take off, turn, a minimum-jerk move of :data:`MOVE` out and
back (position, velocity and acceleration setpoints, timed on the vehicle's clock), land.

Over the move, each ODOMETRY the :class:`~links.mavlink.offboard.OffboardClient` took is compared with

* the bridge's true body twist (component :data:`~sims.rigs.ft_link.FT_TRUTH` of the F/T link, every
  4 ms of sim time) at the same instant: both carry the lockstep clock (ODOMETRY's ``time_usec`` is
  PX4's ``timestamp_sample``, the bridge's sim time); the truth is interpolated linearly to it;
* PX4's own velocity estimate in a message the client does not read, LOCAL_POSITION_NED (local NED, the
  same estimator), at the same millisecond: the client's body velocity turned into the world with the
  client's own attitude must be that velocity. A frame slip shows here as
  :attr:`TwistFigures.frame_slip_rms_m_s`; PX4's estimation error does not.

The first comparison is the estimator's error plus the client's; LOCAL_POSITION_NED against the truth
(:attr:`TwistFigures.estimator_rms_error_m_s`) is the estimator's alone. What the estimator is given is checked
too: PX4's accelerometer as it reports it (HIGHRES_IMU, body FRD, its delta velocity less the estimated bias) against the truth's specific
force R_bᵀ(p̈ − g), p̈ differenced from the truth's world velocity (:attr:`TwistFigures.accelerometer_rms_error_m_s2`).
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from interaction.trajectory import min_jerk
from sims.rigs.ft_link import FT_TRUTH
from sims.rigs.sitl_flight import (
    HOVER_ALTITUDE,
    SETPOINT_RATE,
    WARNING,
    arm_until_accepted,
    current_position,
    current_yaw,
    hold_for,
    pre_arm_ok,
    px4_sitl,
    recording_client,
    request_streams,
    wait_for,
)
from sims.tooling.ports import free_port
from sims.tooling.report import ScenarioReport, at_least, at_most, equal, reported

if TYPE_CHECKING:
    from links.mavlink.offboard import OffboardClient

TWIST_YAW = math.radians(60.0)  # [rad] world ENU yaw held over the move: a frame slip there is |R(60°) − I| = 1× the speed
MOVE = np.array((1.2, 0.6, 0.3))  # [m] world ENU, out and back: every axis moves, so no component can hide
MOVE_TIME = 8.0  # [s] each way (min-jerk: peak speed 1.875 |MOVE| / MOVE_TIME ≈ 0.32 m/s, peak acceleration 5.77 |MOVE| / MOVE_TIME² ≈ 0.12 m/s²)
TURN_SETTLE = 6.0  # [s] after the turn to TWIST_YAW, before the move
PAUSE = 2.0  # [s] at the far end and after the return, inside the measured window
ODOMETRY_PERIOD = 0.01  # [s] asked of PX4 for ODOMETRY
ACCELEROMETER_PERIOD = 0.004  # [s] asked of PX4 for HIGHRES_IMU (every IMU sample of its 250 Hz lockstep)


@dataclass
class TruthRecord:
    """The bridge's true state by sim time: body twist (v, ω) FLU, attitude (world ENU ← body FLU), position world ENU."""

    times: list[float] = field(default_factory=list)
    twists_body: list[np.ndarray] = field(default_factory=list)
    R_world_body: list[np.ndarray] = field(default_factory=list)
    positions_world: list[np.ndarray] = field(default_factory=list)
    invalid_messages: int = 0

    def take(self, m) -> None:
        """One message of the F/T link: the ground truth's ODOMETRY (world NED, velocity body FRD) is kept, the rest ignored."""
        from links.mavlink import frames

        if m.get_type() != "ODOMETRY" or m.get_srcComponent() != FT_TRUTH:
            return
        twist = np.concatenate((frames.frd_to_body(np.array((m.vx, m.vy, m.vz))), frames.frd_to_body(np.array((m.rollspeed, m.pitchspeed, m.yawspeed)))))
        position = frames.ned_to_world(np.array((m.x, m.y, m.z)))
        try:
            R = frames.rotation_from_ned_frd(frames.rotation_from_wxyz(np.asarray(m.q)))
        except ValueError:
            R = None
        if R is None or not (np.all(np.isfinite(twist)) and np.all(np.isfinite(position))):
            self.invalid_messages += 1
            return
        self.times.append(m.time_usec * 1e-6)
        self.twists_body.append(twist)
        self.R_world_body.append(R)
        self.positions_world.append(position)


@contextlib.contextmanager
def reading_truth(address: str) -> Iterator[TruthRecord]:
    """A :class:`TruthRecord` filled from the F/T link at ``address`` (udpin, loopback) by a thread of its own while open."""
    from links.mavlink.endpoint import MavlinkEndpoint, mavlink

    link = MavlinkEndpoint(address, system_id=254, component_id=mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
    record, stop = TruthRecord(), threading.Event()

    def run() -> None:
        while not stop.is_set():
            m = link.receive(0.05)
            if m is not None:
                record.take(m)

    thread = threading.Thread(target=run, name="truth-record", daemon=True)
    thread.start()
    try:
        yield record
    finally:
        stop.set()
        thread.join(timeout=2.0)
        link.close()


@dataclass
class ClientTwist:
    """What the client made of each ODOMETRY it took (vehicle time [s], body twist FLU, attitude, position world ENU),
    and PX4's LOCAL_POSITION_NED velocity (world ENU [m/s]) by its ``time_boot_ms``."""

    times: list[float] = field(default_factory=list)
    twists_body: list[np.ndarray] = field(default_factory=list)
    R_world_body: list[np.ndarray] = field(default_factory=list)
    positions_world: list[np.ndarray] = field(default_factory=list)
    estimate_velocities_world: dict[int, np.ndarray] = field(default_factory=dict)
    accelerometer_times: list[float] = field(default_factory=list)
    accelerometer_frd: list[np.ndarray] = field(default_factory=list)
    """PX4's HIGHRES_IMU specific force, body FRD [m/s²], by its ``time_usec`` [s]."""
    dropped_odometry: int = 0

    def take(self, client: OffboardClient, m) -> None:
        """A :func:`~sims.rigs.sitl_flight.recording_client` listener."""
        from links.mavlink import frames

        kind, t = m.get_type(), client.telemetry
        if kind == "ODOMETRY":
            if t.time != m.time_usec * 1e-6:  # the client dropped it (its time stays the last valid one's)
                self.dropped_odometry += 1
                return
            self.times.append(t.time)
            self.twists_body.append(t.twist_body.copy())
            self.R_world_body.append(t.T_world_body.rotation.copy())
            self.positions_world.append(t.T_world_body.translation.copy())
        elif kind == "LOCAL_POSITION_NED":
            self.estimate_velocities_world[m.time_boot_ms] = frames.ned_to_world(np.array((m.vx, m.vy, m.vz)))
        elif kind == "HIGHRES_IMU":
            accel = np.array((m.xacc, m.yacc, m.zacc))
            if np.all(np.isfinite(accel)):
                self.accelerometer_times.append(m.time_usec * 1e-6)
                self.accelerometer_frd.append(accel)


@dataclass(frozen=True)
class TwistFigures:
    """The client's body twist over the yawed move, against the truth and against PX4's own estimate."""

    linear_rms_error_m_s: float
    """rms of |v_client − v_true| (body FLU): PX4's estimation error and the client's together."""
    linear_p99_error_m_s: float
    angular_rms_error_rad_s: float
    """rms of |ω_client − ω_true| (body FLU)."""
    estimator_rms_error_m_s: float
    """rms of |v_LOCAL_POSITION_NED − R_true v_true| (world): PX4's estimation error alone."""
    client_vs_estimate_rms_m_s: float
    """rms of |R_client v_client − v_LOCAL_POSITION_NED| (world) over the ODOMETRY and LOCAL_POSITION_NED of one
    millisecond: what the client adds to PX4's estimate."""
    excess_over_estimator_m_s: float
    """linear_rms_error_m_s − estimator_rms_error_m_s: against the truth, what the client's body twist is off beyond
    PX4's own estimate (the estimate's attitude error alone moves it by ~|δR| |v|, about 1 mm/s here)."""
    frame_slip_rms_m_s: float
    """rms of |(R_true − I) v_true|: what a client that took the world velocity for the body's would add, on this flight."""
    true_peak_speed_m_s: float
    """Largest true |v| over the move: the move happened."""
    yaw_min_deg: float
    """Smallest |yaw| over the move (world ENU): far enough from 0 for a frame slip to show."""
    best_lag_ms: float
    """The shift of the truth (−300…300 ms) that minimises the linear rms (negative: the estimate lags the truth)."""
    accelerometer_rms_error_m_s2: float
    """rms of |a_PX4 − R_bᵀ(p̈ − g)| (body FRD) over the move: the bridge's IMU as PX4 reads it against the truth
    (white noise of 0.02 m/s² per axis goes in; a frame or rotation slip in the bridge shows as a part of g)."""
    accelerometer_mean_error_m_s2: float
    """|mean of a_PX4 − R_bᵀ(p̈ − g)| over the move. PX4's HIGHRES_IMU is its delta velocity less the estimator's
    accelerometer bias (estimator_sensor_bias), and the bridge's accelerometer has none: this is the error of that
    bias estimate, which the estimator's dead reckoning integrates."""
    accelerometer_samples: int
    samples: int
    matched_estimates: int
    """ODOMETRY with a LOCAL_POSITION_NED of the same millisecond."""
    invalid_messages: int
    """ODOMETRY the client dropped, and truth messages with a value that is not finite."""
    autopilot_warnings: int
    flight_wall_time_s: float


TWIST_TARGETS = (
    reported("linear_rms_error_m_s", "m/s"),
    reported("linear_p99_error_m_s", "m/s"),
    reported("angular_rms_error_rad_s", "rad/s"),
    reported("estimator_rms_error_m_s", "m/s"),
    at_most("client_vs_estimate_rms_m_s", 0.001, "m/s"),
    at_most("excess_over_estimator_m_s", 0.002, "m/s"),
    reported("frame_slip_rms_m_s", "m/s"),
    at_least("true_peak_speed_m_s", 0.25, "m/s"),
    at_least("yaw_min_deg", 45.0, "deg"),
    reported("best_lag_ms", "ms"),
    at_most("accelerometer_rms_error_m_s2", 0.05, "m/s²"),
    reported("accelerometer_mean_error_m_s2", "m/s²"),
    at_least("accelerometer_samples", 1000.0),
    at_least("samples", 500.0),
    at_least("matched_estimates", 200.0),
    equal("invalid_messages", 0.0),
    equal("autopilot_warnings", 0.0),
    reported("flight_wall_time_s", "s"),
)


def interpolate(times_from: np.ndarray, rows: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``rows`` (sampled at ``times_from``), one column at a time, linearly interpolated to ``times``."""
    return np.column_stack([np.interp(times, times_from, rows[:, i]) for i in range(rows.shape[1])])


def rms_norm(rows: np.ndarray) -> float:
    """rms of the rows' Euclidean norms (NaN for none)."""
    return float(np.sqrt(np.mean(np.sum(rows**2, axis=1)))) if len(rows) else math.nan


def within_truth(times: np.ndarray, window: tuple[float, float], truth_times: np.ndarray) -> np.ndarray:
    """Which ``times`` are inside ``window`` and 0.1 s inside the truth's record (where it can be interpolated)."""
    inside = (times >= window[0]) & (times <= window[1])
    return inside & (times >= truth_times[0] + 0.1) & (times <= truth_times[-1] - 0.1) if len(truth_times) > 1 else np.zeros_like(inside)


def specific_force_frd(truth: TruthRecord, gravity_world: np.ndarray) -> np.ndarray:
    """The truth's specific force R_bᵀ(p̈ − g) in body FRD at each truth time [m/s²], p̈ the world velocity's central difference."""
    from links.mavlink import frames

    R = np.array(truth.R_world_body).reshape(-1, 3, 3)
    velocity_world = np.einsum("kij,kj->ki", R, np.array(truth.twists_body).reshape(-1, 6)[:, :3])
    accel_world = np.gradient(velocity_world, np.array(truth.times), axis=0)
    return frames.body_to_frd(np.einsum("kji,kj->ki", R, accel_world - gravity_world).T).T


def accelerometer_errors(client: ClientTwist, truth: TruthRecord, window: tuple[float, float]) -> np.ndarray:
    """PX4's accelerometer less the truth's specific force (body FRD, interpolated to its times) within ``window``, one row per sample."""
    from platforms.hexarotor import HexarotorModel

    times, truth_times = np.array(client.accelerometer_times), np.array(truth.times)
    inside = within_truth(times, window, truth_times)
    if not np.any(inside):
        return np.zeros((0, 3))
    true = interpolate(truth_times, specific_force_frd(truth, HexarotorModel.load().body.gravity_world), times[inside])
    return np.array(client.accelerometer_frd).reshape(-1, 3)[inside] - true


def twist_figures(client: ClientTwist, truth: TruthRecord, window: tuple[float, float], warnings: int, started: float) -> TwistFigures:
    """The figures from the client's samples within ``window`` (vehicle time [s]), the truth and LOCAL_POSITION_NED."""
    times, truth_times = np.array(client.times), np.array(truth.times)
    inside = within_truth(times, window, truth_times)
    times = times[inside]
    twists, R = np.array(client.twists_body).reshape(-1, 6)[inside], np.array(client.R_world_body).reshape(-1, 3, 3)[inside]
    truth_twists = np.array(truth.twists_body).reshape(-1, 6)
    true = interpolate(truth_times, truth_twists, times) if len(times) else np.zeros((0, 6))
    truth_velocity_world = np.einsum("kij,kj->ki", np.array(truth.R_world_body).reshape(-1, 3, 3), truth_twists[:, :3])
    true_world = interpolate(truth_times, truth_velocity_world, times) if len(times) else np.zeros((0, 3))
    client_world = np.einsum("kij,kj->ki", R, twists[:, :3])
    stamps = np.floor(times * 1e3 + 1e-6).astype(int)
    matched = np.array([ms in client.estimate_velocities_world for ms in stamps], dtype=bool)
    estimate_world = np.array([client.estimate_velocities_world[ms] for ms in stamps[matched]]).reshape(-1, 3)
    errors = twists[:, :3] - true[:, :3]
    linear_rms, estimator_rms = rms_norm(errors), rms_norm(estimate_world - true_world[matched])
    accelerometer = accelerometer_errors(client, truth, window)
    lags = np.arange(-300, 301) * 1e-3
    lag_rms = [rms_norm(twists[:, :3] - interpolate(truth_times, truth_twists[:, :3], times + lag)) for lag in lags] if len(times) else [math.nan]
    return TwistFigures(
        linear_rms_error_m_s=linear_rms,
        linear_p99_error_m_s=float(np.percentile(np.linalg.norm(errors, axis=1), 99)) if len(errors) else math.nan,
        angular_rms_error_rad_s=rms_norm(twists[:, 3:] - true[:, 3:]),
        estimator_rms_error_m_s=estimator_rms,
        client_vs_estimate_rms_m_s=rms_norm(client_world[matched] - estimate_world),
        excess_over_estimator_m_s=linear_rms - estimator_rms,
        frame_slip_rms_m_s=rms_norm(true_world - true[:, :3]),
        true_peak_speed_m_s=float(np.max(np.linalg.norm(true[:, :3], axis=1))) if len(true) else math.nan,
        yaw_min_deg=float(np.degrees(np.min(np.abs(np.arctan2(R[:, 1, 0], R[:, 0, 0]))))) if len(R) else math.nan,
        best_lag_ms=float(lags[int(np.nanargmin(lag_rms))] * 1e3) if len(times) else math.nan,
        accelerometer_rms_error_m_s2=rms_norm(accelerometer),
        accelerometer_mean_error_m_s2=float(np.linalg.norm(accelerometer.mean(axis=0))) if len(accelerometer) else math.nan,
        accelerometer_samples=len(accelerometer),
        samples=len(times),
        matched_estimates=int(np.sum(matched)),
        invalid_messages=client.dropped_odometry + truth.invalid_messages,
        autopilot_warnings=warnings,
        flight_wall_time_s=time.monotonic() - started,
    )


def hold_vehicle_time(client: OffboardClient, seconds: float) -> None:
    """Keep reading until the vehicle's clock (ODOMETRY's) has advanced ``seconds``: lockstep SITL runs faster or slower than the wall."""
    end = client.telemetry.time + seconds
    wait_for(client, lambda: client.telemetry.time >= end, 60.0 + 10.0 * seconds, f"{seconds} s of vehicle time")


def fly_move(client: OffboardClient, stream, start_world: np.ndarray, offset_world: np.ndarray, duration: float) -> None:
    """Stream a minimum-jerk move from ``start_world`` by ``offset_world`` over ``duration`` s of vehicle time (position,
    velocity and acceleration setpoints at :data:`TWIST_YAW`), a new setpoint with each ODOMETRY."""
    begin = client.telemetry.time
    while (elapsed := client.telemetry.time - begin) < duration:
        s, ds, dds = min_jerk(elapsed / duration)
        stream.set(
            client.send_position_target, start_world + s * offset_world, TWIST_YAW, ds / duration * offset_world, dds / duration**2 * offset_world
        )
        hold_vehicle_time(client, 1e-6)  # the next ODOMETRY
    stream.set(client.send_position_target, start_world + offset_world, TWIST_YAW)


def fly_px4_twist(report: ScenarioReport, *, trace: Path | None = None) -> None:
    """Real PX4 on the open scene: take off, turn to :data:`TWIST_YAW`, move :data:`MOVE` out and back, land; the
    client's twist against the bridge's truth over the move (:class:`TwistFigures`). With a ``trace`` path, the records
    go there (``numpy.savez``: the client's ``time``, ``twist_body``, ``R_world_body``, ``position``; the truth's, prefixed
    ``truth_``; LOCAL_POSITION_NED's ``estimate_time_ms`` and ``estimate_velocity_world``; HIGHRES_IMU's ``accelerometer_time``
    and ``accelerometer_frd``; ``window``: the move's span in vehicle time)."""
    from links.mavlink import px4
    from links.mavlink.endpoint import mavlink
    from links.mavlink.offboard import SetpointStream

    started = time.monotonic()
    ft_port = free_port()
    samples = ClientTwist()
    with reading_truth(f"udpin:127.0.0.1:{ft_port}") as truth, px4_sitl("open", ft_port) as address:
        client, log = recording_client(address, samples.take)
        try:
            client.connect(timeout=60.0)
            request_streams(client)
            client.set_message_interval(mavlink.MAVLINK_MSG_ID_ODOMETRY, ODOMETRY_PERIOD, retries=5)
            client.set_message_interval(mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, ACCELEROMETER_PERIOD, retries=5)
            wait_for(
                client,
                lambda: pre_arm_ok(client) and "LOCAL_POSITION_NED" in client.latest and "ODOMETRY" in client.latest,
                120.0,
                "pre-arm checks and an estimate",
            )
            ground = current_position(client)
            hover = np.array((ground[0], ground[1], HOVER_ALTITUDE))
            with SetpointStream(SETPOINT_RATE) as stream:
                stream.set(client.send_position_target, hover, current_yaw(client))
                hold_for(client, 1.0)
                client.set_mode(px4.MainMode.OFFBOARD)
                arm_until_accepted(client, log, 30.0)
                wait_for(client, lambda: abs(current_position(client)[2] - HOVER_ALTITUDE) < 0.05, 30.0, "the hover altitude")
                stream.set(client.send_position_target, hover, TWIST_YAW)
                hold_vehicle_time(client, TURN_SETTLE)
                begin = client.telemetry.time
                fly_move(client, stream, hover, MOVE, MOVE_TIME)
                hold_vehicle_time(client, PAUSE)
                fly_move(client, stream, hover + MOVE, -MOVE, MOVE_TIME)
                hold_vehicle_time(client, PAUSE)
                window = (begin, client.telemetry.time)
                stream.set(None)
                client.land()
            wait_for(client, lambda: not client.telemetry.armed, 60.0, "landing and disarm")
        finally:
            client.close()
    warnings = sum(severity <= WARNING for severity, _ in log.texts[log.texts_before_arm :])
    report.judge(twist_figures(samples, truth, window, warnings, started), TWIST_TARGETS)
    report.notes += [f"STATUSTEXT {severity}: {text}" for severity, text in log.texts if severity <= WARNING]
    if trace is not None:
        stamps = sorted(samples.estimate_velocities_world)
        np.savez(
            trace,
            time=samples.times,
            twist_body=samples.twists_body,
            R_world_body=samples.R_world_body,
            position=samples.positions_world,
            truth_time=truth.times,
            truth_twist_body=truth.twists_body,
            truth_R_world_body=truth.R_world_body,
            truth_position=truth.positions_world,
            estimate_time_ms=stamps,
            estimate_velocity_world=[samples.estimate_velocities_world[ms] for ms in stamps],
            accelerometer_time=samples.accelerometer_times,
            accelerometer_frd=samples.accelerometer_frd,
            window=window,
        )
