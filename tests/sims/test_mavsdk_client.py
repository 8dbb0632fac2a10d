"""MAVSDK (the native MAVSDK-Python 4 binding, the test extra) drives the stand-in vehicle through its
public API only, as an app would: connection, discovery, health, parameters, arm, takeoff, offboard
(position, velocity, attitude), land, disarm.

The vehicle runs in real time in a thread of the test process and sends to MAVSDK's UDP port as
PX4's offboard link does (``udpout`` to a client listening with ``udpin``); MAVSDK runs in-process
(no mavsdk_server) and is destroyed after each test.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

mavsdk = pytest.importorskip("mavsdk")

from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.offboard import Attitude, Offboard, PositionNedYaw, VelocityNedYaw  # noqa: E402
from mavsdk.plugins.param import Param  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry  # noqa: E402

from links.mavlink import frames  # noqa: E402
from links.mavlink.endpoint import mavlink  # noqa: E402
from sims.tooling.ports import free_port  # noqa: E402
from sims.vehicle.stand_in import StandInVehicle  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.network, pytest.mark.process]


class App:
    """A stand-in vehicle in a thread and a MAVSDK instance connected to it; :meth:`close` stops both."""

    def __init__(self, **vehicle_options) -> None:
        port = free_port()
        self.vehicle = StandInVehicle(f"udpout:127.0.0.1:{port}", **vehicle_options)
        self.thread = threading.Thread(target=self.vehicle.run, kwargs={"max_wall_time": 90.0}, daemon=True)
        self.thread.start()
        self.mavsdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        start = time.monotonic()
        assert self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
        self.system = self.mavsdk.first_autopilot(10.0)
        self.discovery_time = time.monotonic() - start
        assert self.system is not None, "no autopilot discovered"
        self.telemetry, self.action, self.param, self.offboard = Telemetry(self.system), Action(self.system), Param(self.system), Offboard(self.system)

    def close(self) -> None:
        self.mavsdk.destroy()
        self.vehicle.stop()
        self.thread.join(timeout=10.0)
        self.vehicle.close()

    def wait(self, condition, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = condition()
            if value:
                return value
            time.sleep(0.05)
        raise AssertionError(f"{what} not within {timeout} s")


@pytest.fixture
def app():
    a = App()
    yield a
    a.close()


_HEALTH_FLAGS = ("is_gyrometer_calibration_ok", "is_accelerometer_calibration_ok", "is_magnetometer_calibration_ok", "is_local_position_ok", "is_global_position_ok", "is_home_position_ok", "is_armable")


def _healthy(app: App):
    """A condition: every flag of MAVSDK's health is true."""
    return lambda: all(getattr(app.telemetry.health(), flag) for flag in _HEALTH_FLAGS)


def _position_ned(app: App) -> np.ndarray:
    p = app.telemetry.position_velocity_ned().position
    return np.array((p.north_m, p.east_m, p.down_m))


def test_discovery_health_and_parameters(app) -> None:
    """Discovered within two heartbeats; every health flag true (home and global position included);
    float and int parameters read and written (PX4's bytewise integer encoding)."""
    assert app.discovery_time < 2.5
    app.wait(_healthy(app), 5.0, "all health flags true")
    home = app.telemetry.home()
    assert home.latitude_deg == pytest.approx(47.397742, abs=1e-5) and home.absolute_altitude_m == pytest.approx(488.0, abs=0.5)
    assert app.param.get_param_float("MPC_TKO_SPEED") == pytest.approx(0.8)
    app.param.set_param_float("MPC_TKO_SPEED", 1.2)
    assert app.param.get_param_float("MPC_TKO_SPEED") == pytest.approx(1.2) and app.vehicle.parameters["MPC_TKO_SPEED"] == pytest.approx(1.2)
    assert app.param.get_param_int("SYS_AUTOSTART") == 22100
    app.param.set_param_int("SYS_AUTOSTART", 22101)
    assert app.param.get_param_int("SYS_AUTOSTART") == 22101 and app.vehicle.parameters["SYS_AUTOSTART"] == 22101


def test_arm_takeoff_offboard_land_disarm(app) -> None:
    """The whole app flow: arm (MAVSDK leaves the force code NaN), take off to MIS_TAKEOFF_ALT, hold
    a NED position, fly a NED velocity, hold an attitude with the hover thrust, stop offboard, land,
    disarm."""
    app.wait(_healthy(app), 5.0, "all health flags true")
    app.action.arm()
    armed_at = time.monotonic()
    app.action.takeoff()
    app.wait(lambda: app.telemetry.in_air(), 5.0, "in air")
    airborne = time.monotonic() - armed_at
    app.wait(lambda: app.telemetry.flight_mode() == FlightMode.HOLD, 10.0, "takeoff done (HOLD)")
    assert -_position_ned(app)[2] == pytest.approx(1.5, abs=0.1)
    print(f"discovery {app.discovery_time:.2f} s, arm to airborne {airborne:.2f} s")

    north, east, _ = _position_ned(app)
    target = np.array((north + 0.5, east, -2.0))
    app.offboard.set_position_ned(PositionNedYaw(*target, 90.0))  # a setpoint before start, as PX4 requires; MAVSDK streams it at 20 Hz
    time.sleep(1.2)  # the stand-in's rule: a stream of at least OFFBOARD_MIN_DURATION before OFFBOARD
    app.offboard.start()
    assert app.telemetry.flight_mode() == FlightMode.OFFBOARD or app.wait(lambda: app.telemetry.flight_mode() == FlightMode.OFFBOARD, 2.0, "offboard")
    time.sleep(4.0)
    errors = []
    for _ in range(20):
        errors.append(float(np.linalg.norm(_position_ned(app) - target)))
        time.sleep(0.05)
    print(f"offboard hold error mean {np.mean(errors) * 100:.2f} cm, max {np.max(errors) * 100:.2f} cm")
    assert np.max(errors) < 0.05

    app.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.5, 0.0, 90.0))
    east_before = _position_ned(app)[1]
    time.sleep(2.0)
    velocity = app.telemetry.position_velocity_ned().velocity
    assert velocity.east_m_s == pytest.approx(0.5, abs=0.1) and _position_ned(app)[1] - east_before > 0.6

    model = app.vehicle.model
    hover = model.mass * 9.81 / float(sum(axis[2] * f for axis, f in zip(model.rotor_axes, model.thrust_max)))  # PX4's normalisation: MPC_THR_HOVER
    app.offboard.set_attitude(Attitude(0.0, 0.0, 90.0, hover))
    time.sleep(1.5)
    attitude = app.telemetry.attitude_euler()
    assert abs(attitude.roll_deg) < 1.0 and abs(attitude.pitch_deg) < 1.0 and abs(app.telemetry.position_velocity_ned().velocity.down_m_s) < 0.2

    app.offboard.set_position_ned(PositionNedYaw(*_position_ned(app), 90.0))
    app.offboard.stop()
    app.wait(lambda: app.telemetry.flight_mode() == FlightMode.HOLD, 2.0, "HOLD after offboard")
    app.action.land()
    app.wait(lambda: app.telemetry.landed_state() == LandedState.ON_GROUND, 15.0, "landed")
    app.action.disarm()
    app.wait(lambda: not app.telemetry.armed(), 2.0, "disarmed")
    assert not math.isnan(airborne)


def test_signed_per_tick_odometry_packed_by_the_vehicle_is_what_mavsdk_reports() -> None:
    """ODOMETRY as the vehicle packs it itself (:mod:`links.mavlink.fixed_frame`), signed, every tick,
    in one datagram with TOOL_WRENCH (a message MAVSDK does not know): MAVSDK's odometry is the
    vehicle's pose at rest, position and attitude in local NED."""
    app = App(signing_key=bytes(range(32)))
    try:
        for message_id in (mavlink.MAVLINK_MSG_ID_ODOMETRY, mavlink.MAVLINK_MSG_ID_TOOL_WRENCH):
            app.vehicle.telemetry.set_interval(message_id, 2000)
        received = []
        app.telemetry.subscribe_odometry(lambda odometry, _: received.append(odometry))
        app.wait(lambda: len(received) >= 50, 5.0, "50 ODOMETRY messages")
        T = app.vehicle.sim.T_world_body  # at rest on the ground: the pose of every message
        odometry = received[-1]
        position = odometry.position_body
        np.testing.assert_allclose((position.x_m, position.y_m, position.z_m), frames.world_to_ned(T.translation), atol=1e-5)
        q = odometry.q
        np.testing.assert_allclose((q.w, q.x, q.y, q.z), frames.quaternion_wxyz(frames.rotation_to_ned_frd(T.rotation)), atol=1e-6)
    finally:
        app.close()
