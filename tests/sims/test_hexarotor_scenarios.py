"""Hexarotor flight and the core's impedance at the probe, on the MuJoCo vehicle."""

from __future__ import annotations

import numpy as np
import pytest

from sims.rigs import hexarotor as hex_rig
from sims.scenarios import RunOptions, get

pytestmark = [pytest.mark.slow]


def passed(name: str):
    """Run scenario ``name``; its report, after asserting that it passed."""
    report = get(name).run(RunOptions())
    assert report.passed, report.render()
    return report


def test_tilted_hover_holds_position_and_attitude() -> None:
    """Hover at 20° pitch, 10° roll: hex-hover-tilted's targets after settling, without saturating."""
    report = passed("hex-hover-tilted")
    assert report.metric("rotor_thrust_max_N").value < hex_rig.vehicle().thrust_max[0]


def test_pose_tracking_translation_and_yaw() -> None:
    """1 m and 30° yaw in 4 s: hex-pose-tracking's position and attitude RMSE targets."""
    passed("hex-pose-tracking")


def test_impedance_at_the_probe_renders_the_desired_impedance() -> None:
    """The core's full-compensation impedance on the vehicle: 𝔐, 𝔅, 𝔎 along the probe (hex-impedance's targets)."""
    passed("hex-impedance")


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
    """Beyond the rotors: no thrust outside [0, f_max], torque and lift kept (hex-saturation's targets), the lateral force gives."""
    report = passed("hex-saturation")
    assert report.metric("lateral_force_shortfall_N").value > 20.0  # the demand really was infeasible


def test_gust_is_rejected() -> None:
    """A 15 N peak gust: the vehicle deviates (a few cm) and comes back within 1 cm (hex-gust only reports these)."""
    report = passed("hex-gust")
    assert 0.01 < report.metric("max_deviation_m").value < 0.2
    assert report.metric("recovery_time_s").value < 3.0


def test_admittance_push_follows_the_model() -> None:
    """A person's push in hover: the probe tip follows the admittance model (hex-admittance's target), never 2 cm off."""
    report = passed("hex-admittance")
    assert report.metric("tracking_max_m").value < 0.02


def test_rotor_failure_lands() -> None:
    """Rotor 3 out, detected after 50 ms: the vehicle stays up, descends and lands softly, upright."""
    report = passed("hex-rotor-failure")
    assert report.metric("touchdown_speed_m_per_s").value < 0.5
    assert report.metric("max_tilt_deg").value < 90.0
    assert report.metric("landing_time_s").value > 4.0  # after the planned descent, not a fall


def test_flight_controller_holds_on_a_nan_sample_and_recovers() -> None:
    """One NaN position sample: the last wrench is repeated and counted; the integral is not poisoned."""
    import pinocchio as pin

    from platforms.hexarotor.flight_controller import FlightController, FlightSetpoint

    controller = FlightController(hex_rig.vehicle(), period=0.002)
    setpoint = FlightSetpoint(np.array((0.0, 0.0, 1.5)), np.eye(3))
    good = pin.SE3(np.eye(3), np.array((0.01, 0.0, 1.5)))
    first = controller.wrench(good, np.zeros(6), setpoint)
    bad = pin.SE3(np.eye(3), np.array((np.nan, 0.0, 1.5)))
    held = controller.wrench(bad, np.zeros(6), setpoint)
    np.testing.assert_array_equal(held, first)
    after = controller.wrench(good, np.zeros(6), setpoint)
    assert np.all(np.isfinite(after)) and controller.invalid_measurements == 1


@pytest.mark.parametrize("field", ["position", "velocity", "accel", "angular_velocity", "angular_accel"])
def test_flight_controller_refuses_a_nan_setpoint_field(field: str) -> None:
    """A NaN in any setpoint field (rates included) holds the last wrench: never a NaN wrench."""
    import pinocchio as pin

    from platforms.hexarotor.flight_controller import FlightController, FlightSetpoint

    controller = FlightController(hex_rig.vehicle(), period=0.002)
    good = FlightSetpoint(np.array((0.0, 0.0, 1.5)), np.eye(3))
    pose = pin.SE3(np.eye(3), np.array((0.01, 0.0, 1.5)))
    first = controller.wrench(pose, np.zeros(6), good)
    vector = np.zeros(3) if field != "position" else good.position.copy()
    vector[1] = np.nan
    bad = FlightSetpoint(**{"position": good.position, "attitude": good.attitude, field: vector})
    np.testing.assert_array_equal(controller.wrench(pose, np.zeros(6), bad), first)
    assert controller.invalid_measurements == 1


def test_probe_force_sensor_reads_zero_in_free_flight() -> None:
    """Aggressive free flight: the compensated F/T reading is zero (no phantom wrench) to 1 µN:
    what remains is the tip ball's own spin through its socket (2e-7 kg·m², damping 1e-6)."""
    from interaction.trajectory import min_jerk
    from platforms.hexarotor.flight_controller import FlightSetpoint

    sim = hex_rig.new_sim()
    loop = hex_rig.FlightLoop(sim)
    worst = 0.0
    for _ in range(1000):
        s, ds, dds = min_jerk(sim.time / 1.0)
        step = np.array((1.0, 0.5, 0.0))
        loop.fly(FlightSetpoint(hex_rig.HOVER + s * step, np.eye(3), ds * step, dds * step))
        worst = max(worst, float(np.max(np.abs(sim.state().wrench_ext_tool))))
    assert worst < 1e-6


def test_wall_contact_task() -> None:
    """Approach, touch, hold 5 N for 10 s, slide 0.3 m on a wall with friction 0.3, retreat:
    force errors, contact, impact and slide meet hex-wall-contact's targets."""
    passed("hex-wall-contact")


def test_vehicle_pose_round_trips_through_mujoco_quaternion_order() -> None:
    """reset(T) writes MuJoCo's (w, x, y, z); T_world_body reads it back and agrees with xmat."""
    import pinocchio as pin

    from sims.plants.hexarotor import HexSim, build_hexarotor_model

    T = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 1.1), np.array((0.4, -0.2, 1.5)))
    sim = HexSim(build_hexarotor_model(), T)
    np.testing.assert_allclose(sim.T_world_body.homogeneous, T.homogeneous, atol=1e-12)
    np.testing.assert_allclose(sim.data.xmat[sim.model.body("airframe").id].reshape(3, 3), T.rotation, atol=1e-12)


def test_contact_losses_counts_drops_to_zero() -> None:
    """Two separations in a record → 2; a record that never leaves the surface → 0."""
    from sims.tooling.identification import contact_losses

    assert contact_losses(np.array((0.0, 1.0, 2.0, 0.0, 0.0, 3.0, 0.0))) == 2
    assert contact_losses(np.array((1.0, 2.0, 3.0))) == 0


def test_on_floor_is_the_landing_gear_on_the_floor_only() -> None:
    """At rest on the ground: on the floor. Lifted 1 m: not (no contact at all). Lifted with the probe tip pushed 5 mm
    into the wall: a contact, but not the floor's."""
    import mujoco

    from sims.plants.hexarotor import vehicle_on_ground

    sim = vehicle_on_ground("wall")
    mujoco.mj_step(sim.model, sim.data)
    assert sim.data.ncon > 0 and sim.on_floor()
    sim.data.qpos[2] += 1.0
    mujoco.mj_forward(sim.model, sim.data)
    assert sim.data.ncon == 0 and not sim.on_floor()
    sim.data.qpos[0] += 2.005 - sim.tip_pose().translation[0]  # the wall's face is at x = 2 m
    mujoco.mj_forward(sim.model, sim.data)
    assert sim.data.ncon > 0 and not sim.on_floor()
