"""The plant servers' contract, as reference problems run against every :class:`~sims.servers.plant_server.Plant`.

In the manner of qpsolvers' reference problems: each problem below is written once, with an
expectation that does not come from the plant's code (the wire's own fields, the motor ranges read
from the MJCF, gravity, a bound); every plant in ``PLANTS`` gets every problem. A new plant gets the
suite by adding one :class:`PlantCase`. Known defects are strict xfails naming their issue, so they
turn green (and the xfail loud) when fixed.

No Zenoh and no sockets: :class:`Served` drives the Plant object the way
:class:`~sims.servers.plant_server.PlantServer` does each period (publish the state of seq k; apply
the command that came through the server's own :class:`~links.zenoh.endpoint.Inbox`, or trip and
hold), minus the clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pinocchio as pin
import pytest

from links.zenoh import wire
from links.zenoh.endpoint import Inbox
from links.zenoh.wire import PlantMode
from sims.rigs.link_probes import ARM_HOLD, HEX_HOLD

PLANT_STREAM, CONTROLLER_STREAM = 7, 11


class _Sample:
    """What :meth:`Inbox.on_sample` reads of a Zenoh sample: its payload's bytes."""

    def __init__(self, payload: bytes) -> None:
        self.payload = self
        self._bytes = payload

    def to_bytes(self) -> bytes:
        return self._bytes


class Served:
    """One plant as its server drives it, period by period, without the clock or the link.

    Each :meth:`tick` publishes the state of seq k (returned decoded, as a controller reads it),
    then hands ``payload`` (a command's bytes, or None for silence) to an inbox built as the
    server builds its own (with the plant's value check); a new valid command is applied,
    otherwise the plant trips (if it was commanded) and holds.
    """

    def __init__(self, plant, period: float) -> None:
        self.plant, self.period = plant, period
        self.inbox = Inbox(plant.command_kinds, single_sender=True, joints=plant.joints, check=plant.refusal)
        self.mode = PlantMode.WAITING
        self.seq = 0
        self._consumed = 0
        self._command_seq = 0

    def state(self) -> wire.Message:
        """The state the plant publishes now (seq k, without ticking)."""
        return wire.decode(self.plant.state_payloads(PLANT_STREAM, self.seq, self.mode)[0])

    def command(self, encode: Callable[..., bytes], *fields) -> bytes:
        """A command answering the current seq, from the controller's stream, as bytes."""
        self._command_seq += 1
        return encode(CONTROLLER_STREAM, self._command_seq, self.plant.time, self.seq, *fields)

    def tick(self, payload: bytes | None = None) -> wire.Message:
        published = self.state()
        if payload is not None:
            self.inbox.on_sample(_Sample(payload))
        arrivals, command = self.inbox.latest()
        if arrivals > self._consumed:
            self._consumed = arrivals
            self.mode = self.plant.apply(command, self.period, 0)
        else:
            if self.mode not in (PlantMode.WAITING, PlantMode.HOLD):
                self.plant.trip(self.mode)
                self.mode = PlantMode.HOLD
            self.plant.hold(self.period)
        self.seq += 1
        return published


@dataclass(frozen=True)
class PlantCase:
    """One plant under the contract: how to build it and speak its interfaces.

    Attributes:
        name: the test id.
        build: a fresh plant at rest.
        period: the server's period for it [s] (the CLI's default rate).
        configuration: what "where the robot is" means, from a decoded state message.
        bound: how far the configuration may drift under a hold from rest [rad or m].
        stopping: the further room a hold may take to stop the motion of the state at the trip
            [rad or m] (the servo's or flight controller's own settling, not the plant's code).
        steady: a valid command that asks for what the plant does at rest (bytes, via ``Served.command``).
        move: a valid command towards a target near the start, and that target's configuration.
        effort: the commanded effort the plant must report as applied, with its valid command; None
            where its state message has no applied-effort field.
        nonfinite: a command of its first interface with one field NaN or ±Inf (``value``).
        absurd: a wire-valid but absurd command of its effort interface (``value`` per element).
        out_of_limits: wire-valid commands beyond the plant's limits, by name, with the reason its
            status gives for refusing each.
    """

    name: str
    build: Callable[[], object]
    period: float
    configuration: Callable[[wire.Message], np.ndarray]
    bound: float
    stopping: Callable[[wire.Message], float]
    steady: Callable[[Served], bytes]
    move: Callable[[Served], tuple[bytes, np.ndarray]]
    effort: Callable[[Served], tuple[bytes, np.ndarray]] | None
    nonfinite: Callable[[Served, float], bytes]
    absurd: Callable[[Served, float], bytes]
    out_of_limits: dict[str, tuple[Callable[[Served], bytes], str]]


# --- the arm -------------------------------------------------------------------------------------


def _arm():
    from platforms.arm.model import HOME
    from sims.plants.arm import ArmSim, build_arm_model
    from sims.servers.arm_plant import ArmPlant

    return ArmPlant(ArmSim(build_arm_model(None), HOME))


def _arm_torque_range() -> np.ndarray:
    """The motors' torque range [N·m], read from the MJCF (the one source of truth), (6, 2)."""
    from sims.plants.arm import build_arm_model

    return build_arm_model(None).actuator_ctrlrange[:6].copy()


ARM_TARGET_STEP = np.array((0.05, -0.04, 0.03, 0.0, 0.02, -0.05))  # [rad]


def _arm_servo_to(served: Served, target: np.ndarray) -> bytes:
    return served.command(wire.encode_servo_command, target, np.zeros(6), np.zeros(6))


def _arm_move(served: Served) -> tuple[bytes, np.ndarray]:
    from platforms.arm.model import HOME

    return _arm_servo_to(served, HOME + ARM_TARGET_STEP), HOME + ARM_TARGET_STEP


def _arm_rate_step(period: float) -> float:
    """The most the arm's drivers let a commanded torque change in one period [N·m] (their rate limit)."""
    from platforms.arm.actuation import TORQUE_RATE_LIMIT

    return TORQUE_RATE_LIMIT * period


def _arm_effort(served: Served) -> tuple[bytes, np.ndarray]:
    step = 0.9 * _arm_rate_step(served.period) * np.array((1.0, -1.0, 0.5, -0.5, 0.2, -0.2))  # inside the rate limit
    torque = served.state().effort + step  # near the resting torque: inside every range
    return served.command(wire.encode_torque_command, torque), torque


def _arm_servo(served: Served, position: np.ndarray | None = None, velocity: np.ndarray | None = None, accel: np.ndarray | None = None) -> bytes:
    here = served.state().position
    zero = np.zeros(6)
    return served.command(wire.encode_servo_command, here if position is None else position, zero if velocity is None else velocity, zero if accel is None else accel)


def _arm_one_joint(value: float) -> np.ndarray:
    values = np.zeros(6)
    values[1] = value
    return values


ARM_OUT_OF_LIMITS = {
    "servo-position-8rad": (lambda served: _arm_servo(served, position=served.state().position + _arm_one_joint(8.0)), "servo position outside the joint range"),
    "servo-position-1e150": (lambda served: _arm_servo(served, position=np.full(6, 1e150)), "servo position outside the joint range"),
    "servo-velocity-1e3": (lambda served: _arm_servo(served, velocity=_arm_one_joint(1e3)), "servo velocity beyond the speed limit"),
    "servo-accel-1e150": (lambda served: _arm_servo(served, accel=_arm_one_joint(-1e150)), "servo acceleration beyond the limit"),
}


def _arm_absurd(served: Served, value: float) -> bytes:
    return served.command(wire.encode_torque_command, np.full(6, value))


def _arm_nonfinite(served: Served, value: float) -> bytes:
    torque = np.zeros(6)
    torque[2] = value
    return served.command(wire.encode_torque_command, torque)


ARM = PlantCase(
    name="arm",
    build=_arm,
    period=1 / 500.0,
    configuration=lambda state: np.asarray(state.position),
    bound=ARM_HOLD.bound,  # [rad]
    stopping=ARM_HOLD.stopping,
    steady=lambda served: _arm_servo_to(served, served.state().position),
    move=_arm_move,
    effort=_arm_effort,
    nonfinite=_arm_nonfinite,
    absurd=_arm_absurd,
    out_of_limits=ARM_OUT_OF_LIMITS,
)


# --- the hexarotor -------------------------------------------------------------------------------


def _hex():
    from sims.rigs.hexarotor import new_sim
    from sims.servers.hex_plant import HexPlant

    return HexPlant(new_sim())


def _hex_period() -> float:
    from sims.rigs.tunings import HEX_PERIOD

    return HEX_PERIOD


HEX_TARGET_STEP = np.array((0.1, -0.05, 0.05))  # [m]


def _hex_setpoint(served: Served, position: np.ndarray, quaternion_wxyz: np.ndarray) -> bytes:
    return served.command(wire.encode_setpoint_command, position, np.zeros(3), np.zeros(3), quaternion_wxyz)


def _hex_steady(served: Served) -> bytes:
    state = served.state()
    return _hex_setpoint(served, state.position_world, state.quaternion_wxyz)


def _hex_move(served: Served) -> tuple[bytes, np.ndarray]:
    state = served.state()
    target = state.position_world + HEX_TARGET_STEP
    return _hex_setpoint(served, target, state.quaternion_wxyz), target


def _hover_wrench_body(state: wire.Message) -> np.ndarray:
    """m g up, in body axes, about the centre of mass: what holds a free body still (gravity only)."""
    from platforms.hexarotor.model import HexarotorModel

    w, x, y, z = state.quaternion_wxyz
    R = pin.Quaternion(w, x, y, z).toRotationMatrix()
    return HexarotorModel.load().body.hover_wrench_body(R)


def _hex_absurd(served: Served, value: float) -> bytes:
    return served.command(wire.encode_body_wrench_command, np.full(6, value))


def _hex_nonfinite(served: Served, value: float) -> bytes:
    wrench = _hover_wrench_body(served.state())
    wrench[2] = value
    return served.command(wire.encode_body_wrench_command, wrench)


def _hex_setpoint_with(served: Served, *, position=None, velocity=None, accel=None) -> bytes:
    state, zero = served.state(), np.zeros(3)
    position = state.position_world if position is None else position
    return served.command(wire.encode_setpoint_command, position, zero if velocity is None else velocity, zero if accel is None else accel, state.quaternion_wxyz)


def _hex_wrench_plus(served: Served, component: int, extra: float) -> bytes:
    wrench = _hover_wrench_body(served.state())
    wrench[component] += extra
    return served.command(wire.encode_body_wrench_command, wrench)


HEX_OUT_OF_LIMITS = {
    "wrench-1e14": (lambda served: _hex_absurd(served, 1e14), "body wrench beyond what the rotors can produce"),
    "wrench-fz-200N": (lambda served: _hex_wrench_plus(served, 2, 200.0), "body wrench beyond what the rotors can produce"),
    "setpoint-1e20m": (lambda served: _hex_setpoint_with(served, position=np.array((1e20, 0.0, 1.5))), "setpoint outside the geofence"),
    "setpoint-1e6m": (lambda served: _hex_setpoint_with(served, position=np.array((1e6, 0.0, 1.5))), "setpoint outside the geofence"),
    "setpoint-underground": (lambda served: _hex_setpoint_with(served, position=np.array((0.0, 0.0, -1.0))), "setpoint outside the geofence"),
    "setpoint-1e14m/s": (lambda served: _hex_setpoint_with(served, velocity=np.array((1e14, 0.0, 0.0))), "setpoint velocity beyond the speed limit"),
    "setpoint-accel-1e150": (lambda served: _hex_setpoint_with(served, accel=np.array((0.0, 0.0, 1e150))), "setpoint acceleration beyond the limit"),
}


HEX = PlantCase(
    name="hexarotor",
    build=_hex,
    period=_hex_period(),
    configuration=lambda state: np.asarray(state.position_world),
    bound=HEX_HOLD.bound,  # [m]
    stopping=HEX_HOLD.stopping,
    steady=_hex_steady,
    move=_hex_move,
    effort=None,  # BODY_STATE carries no applied wrench
    nonfinite=_hex_nonfinite,
    absurd=_hex_absurd,
    out_of_limits=HEX_OUT_OF_LIMITS,
)

PLANTS = [ARM, HEX]


def _finite(state: wire.Message) -> bool:
    return all(np.all(np.isfinite(np.asarray(value, dtype=float))) for value in state[2:]) and math.isfinite(state.header.time)


# --- the reference problems ----------------------------------------------------------------------


@pytest.fixture(params=PLANTS, ids=lambda case: case.name)
def case(request) -> PlantCase:
    return request.param


def test_at_rest_with_no_command_the_plant_holds_where_it_started(case) -> None:
    """Before any command (mode WAITING) 1 s of holds keeps the robot within its bound of the start, state finite."""
    served = Served(case.build(), case.period)
    start = case.configuration(served.state())
    for _ in range(int(round(1.0 / case.period))):
        state = served.tick()
        assert _finite(state) and state.mode is PlantMode.WAITING
    assert np.linalg.norm(case.configuration(served.state()) - start) <= case.bound


def test_a_steady_command_keeps_the_robot_where_it_is(case) -> None:
    """A valid command asking for the current configuration keeps it there for 1 s, in the command's mode."""
    served = Served(case.build(), case.period)
    start = case.configuration(served.state())
    for _ in range(int(round(1.0 / case.period))):
        served.tick(case.steady(served))
        assert served.mode not in (PlantMode.WAITING, PlantMode.HOLD)
    state = served.state()
    assert _finite(state) and np.linalg.norm(case.configuration(state) - start) <= case.bound


def test_a_valid_motion_command_is_applied(case) -> None:
    """Commanded towards a target a few cm or degrees away for 3 s, the robot gets to within a fifth of the step."""
    served = Served(case.build(), case.period)
    start = case.configuration(served.state())
    for _ in range(int(round(3.0 / case.period))):
        payload, target = case.move(served)
        served.tick(payload)
    assert np.linalg.norm(case.configuration(served.state()) - target) <= 0.2 * np.linalg.norm(target - start)


def test_the_applied_effort_is_what_it_reports(case) -> None:
    """A valid effort command inside the actuators' range is reported, tick after tick, as exactly the effort applied."""
    if case.effort is None:
        pytest.skip(f"{case.name}: its state message has no applied-effort field")
    served = Served(case.build(), case.period)
    for _ in range(5):
        payload, effort = case.effort(served)
        served.tick(payload)
        np.testing.assert_array_equal(served.state().effort, effort)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_a_nonfinite_command_is_refused_without_changing_the_state(case, value) -> None:
    """A NaN/±Inf command is dropped as malformed and leaves the plant exactly as silence would (bit for bit)."""
    refused, silent = Served(case.build(), case.period), Served(case.build(), case.period)
    for served in (refused, silent):
        for _ in range(10):
            served.tick(case.steady(served))
    served_state = refused.tick(case.nonfinite(refused, value))
    silent.tick()
    assert refused.inbox.malformed == 1 and silent.inbox.malformed == 0
    assert _finite(served_state)
    assert refused.mode is silent.mode is PlantMode.HOLD
    for a, b in zip(refused.state()[2:], silent.state()[2:]):
        np.testing.assert_array_equal(a, b)


def _silence_after(case: PlantCase, payloads: Callable[[Served], bytes], commands: int, seconds: float, *, served: Served | None = None) -> tuple[float, float]:
    """``commands`` ticks under ``payloads``, then ``seconds`` of silence: the largest distance from
    the configuration at the trip during the hold, and the room the case allows for it."""
    served = served or Served(case.build(), case.period)
    for _ in range(commands):
        served.tick(payloads(served))
    trip_state = served.state()
    at_trip = case.configuration(trip_state)
    worst = 0.0
    for _ in range(int(round(seconds / case.period))):
        state = served.tick()
        assert _finite(state)
        worst = max(worst, float(np.linalg.norm(case.configuration(state) - at_trip)))
    assert served.mode in (PlantMode.HOLD, PlantMode.WAITING)  # tripped, or never commanded (the commands refused)
    return worst, case.bound + case.stopping(trip_state)


def test_the_hold_after_silence_keeps_the_robot_within_its_bound(case) -> None:
    """Commanded steadily for 0.2 s, then silent for 2 s: the hold keeps the robot within its bound of the trip."""
    worst, allowed = _silence_after(case, case.steady, int(round(0.2 / case.period)), 2.0)
    assert worst <= allowed


def _absurd_cases():
    for case in PLANTS:
        for value in (1e3, 1e150):
            yield pytest.param(case, value, id=f"{case.name}-{value:g}")


@pytest.mark.parametrize(("case", "value"), list(_absurd_cases()))
def test_the_hold_after_an_absurd_command_keeps_the_robot_within_its_bound(case, value) -> None:
    """Five wire-valid but absurd effort commands (1e3, 1e150 per element), then 2 s of silence: the hold moves the robot
    no further than its bound plus the stopping room of the motion at the trip, state finite, no exception."""
    worst, allowed = _silence_after(case, lambda served: case.absurd(served, value), 5, 2.0)
    assert worst <= allowed


@pytest.mark.parametrize("value", [1e3, -1e3, 1e150], ids=["1e3", "-1e3", "1e150"])
def test_the_arm_reports_the_torque_its_motors_apply(value) -> None:
    """An out-of-range torque is clamped to the motors' MJCF ctrlrange, then to the rate limit from the torque applied
    last; that value is what the motors apply (MuJoCo's ctrl) and what the state reports, tick after tick."""
    served = Served(ARM.build(), ARM.period)
    limits, step = _arm_torque_range(), _arm_rate_step(ARM.period)
    for _ in range(5):
        previous = served.state().effort
        served.tick(ARM.absurd(served, value))
        expected = np.clip(np.clip(np.full(6, value), limits[:, 0], limits[:, 1]), previous - step, previous + step)
        np.testing.assert_array_equal(served.state().effort, expected)
        np.testing.assert_array_equal(served.plant.sim.data.ctrl[:6], expected)
    assert served.plant.status()["clamped_torque_commands"] == 5


def test_a_late_servo_reference_is_carried_along_its_velocity() -> None:
    """A joint ramp q(t) = q₀ + v t as end-of-period servo targets, 500 Hz, with runs of 1–4 late ticks (the newest
    earlier reference re-applied, the server saying how late): carried along its velocity, the target stays on the
    ramp, so the joints do (to 1e-9 rad, as without late ticks). Re-applied as it is, the arm would stop and fall
    behind by up to 4 v h (2.4 mrad)."""
    from platforms.arm.model import HOME

    plant, period, v = ARM.build(), ARM.period, np.full(6, 0.3)
    late, last, late_ticks = 0, None, 0
    for k in range(500):
        if k % 10 >= 10 - (k // 10) % 5 and last is not None:  # the last 1–4 ticks of some tens are late
            late += 1
            late_ticks += 1
        else:
            late, last = 0, wire.decode(wire.encode_servo_command(CONTROLLER_STREAM, k, k * period, k, HOME + v * (k + 1) * period, v, np.zeros(6)))
        plant.apply(last, period, late)
        if plant.time > 0.2:
            np.testing.assert_allclose(plant.sim.data.qpos[:6], HOME + v * plant.time, rtol=0, atol=1e-9)
    assert late_ticks == 100  # 10 runs each of 1, 2, 3 and 4 late ticks


def test_a_carried_servo_reference_stops_at_the_joint_range() -> None:
    """Carried past a joint's upper bound, the reference stops there, with no velocity on that joint; the others go on."""
    from platforms.arm.model import HOME

    plant = ARM.build()
    upper = plant.sim.model.jnt_range[:6, 1]
    start = HOME.copy()
    start[2] = upper[2] - 0.01
    v = np.full(6, 0.5)
    position, velocity = plant.carried_servo_target(wire.decode(wire.encode_servo_command(CONTROLLER_STREAM, 1, 0.0, 0, start, v, np.zeros(6))), 0.1)
    assert position[2] == upper[2] and velocity[2] == 0.0
    np.testing.assert_allclose(np.delete(position, 2), np.delete(start + 0.05, 2), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(np.delete(velocity, 2), 0.5)


def _out_of_limits_cases():
    for case in PLANTS:
        for name, (payload, reason) in case.out_of_limits.items():
            yield pytest.param(case, payload, reason, id=f"{case.name}-{name}")


@pytest.mark.parametrize(("case", "payload", "reason"), list(_out_of_limits_cases()))
def test_a_command_beyond_the_limits_is_refused_as_silence_would(case, payload, reason) -> None:
    """A wire-valid command beyond the plant's limits is refused (counted, by reason) and leaves the plant exactly as
    silence would (bit for bit), then 1 s of silence holds it within its bound: no exception."""
    refused, silent = Served(case.build(), case.period), Served(case.build(), case.period)
    for served in (refused, silent):
        for _ in range(10):
            served.tick(case.steady(served))
    at_trip = case.configuration(refused.state())
    refused.tick(payload(refused))
    silent.tick()
    assert refused.inbox.refused == 1 and dict(refused.inbox.refusals) == {reason: 1} and silent.inbox.refused == 0
    for a, b in zip(refused.state()[2:], silent.state()[2:]):
        np.testing.assert_array_equal(a, b)
    for _ in range(int(round(1.0 / case.period))):
        state = refused.tick(payload(refused))
        assert _finite(state)
    assert refused.mode is PlantMode.HOLD and refused.inbox.refused == 1 + int(round(1.0 / case.period))
    assert refused.inbox.counts()["lost"] == 0  # refused, not lost
    assert np.linalg.norm(case.configuration(refused.state()) - at_trip) <= case.bound


def test_the_hexarotor_survives_a_command_its_allocation_cannot_solve() -> None:
    """Past the border (the check off), a 1e14 N body wrench makes the QP fail every tick: each tick applies the last
    feasible (hover) thrusts, counts the failure and goes on; the 2 s hold afterwards stays finite and near the trip.
    (A 1e20 m setpoint no longer gets that far: the flight controller refuses it as an implausible measurement.)"""
    plant = HEX.build()
    served = Served(plant, HEX.period)
    served.inbox.check = None
    hover = plant.loop.allocator.allocate(_hover_wrench_body(served.state())).thrusts
    for _ in range(5):
        served.tick(_hex_absurd(served, 1e14))
        assert plant.loop.last.failed
        np.testing.assert_array_equal(plant.loop.last.thrusts, hover)
    assert plant.status()["allocation_failures"] == 5
    at_trip = HEX.configuration(served.state())
    for _ in range(int(round(2.0 / HEX.period))):
        state = served.tick()
        assert _finite(state)
    assert served.mode is PlantMode.HOLD and np.linalg.norm(HEX.configuration(served.state()) - at_trip) < 0.15
