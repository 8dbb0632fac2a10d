"""The fused hexarotor impedance tick against the generic path and against an independent computation:
Pinocchio's RNEA/CRBA of a free flyer at the tool, log6/Jlog6, numpy's lstsq (scipy's bounded least
squares when saturated) and the closed-form lag inversion."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import lsq_linear

from interaction import Formulation, PoseReference, SpatialImpedance, WrenchLimits
from interaction.errors import ShapeError
from interaction.types import Fault
from platforms.hexarotor import Allocator, HexarotorModel
from platforms.hexarotor.allocation import DEFAULT_PRIORITY
from platforms.hexarotor.impedance_tick import HexImpedanceTick
from platforms.hexarotor.rotor_dynamics import RotorLagCompensation
from sims.rigs.tunings import HEX_IMPEDANCE_GAINS, HEX_PERIOD


@pytest.fixture(scope="module")
def hexarotor() -> HexarotorModel:
    return HexarotorModel.load()


def _tick(hexarotor: HexarotorModel, failed_rotors: tuple[int, ...] = ()) -> HexImpedanceTick:
    return HexImpedanceTick(hexarotor.body, Allocator(hexarotor, failed_rotors=failed_rotors), RotorLagCompensation(hexarotor.rotor_time_constant, HEX_PERIOD, hexarotor.thrust_max))


def _generic(tick: HexImpedanceTick, law: SpatialImpedance, reference: PoseReference, *measured):
    """The generic path, each stage its own call (what ``FlightLoop.interact`` runs)."""
    body = tick.body
    tool = body.tool_state(*measured[:4])
    command = law.step(tool, reference, body.task_dynamics(tool.T_world_tool, tool.twist_tool))
    allocation = tick.allocator.allocate(body.wrench_at_body(command.wrench))
    return command, allocation, tick.rotors.command(allocation.thrusts, measured[4])


def _no_fallback(*_):
    raise AssertionError("the fused tick fell back to the generic path")


def _draw(rng: np.random.Generator, hexarotor: HexarotorModel, *, scale: float = 1.0):
    """A measured state near hover (tilt ≈ 0.1 rad, errors ≈ 2 cm and 0.02 rad, F/T ≈ 0.2 N) and a reference at rest near the tool."""
    T_world_body = pin.SE3(pin.exp3(0.1 * scale * rng.normal(size=3)), rng.normal(size=3))
    hover = np.linalg.solve(hexarotor.allocation, hexarotor.body.hover_wrench_body(T_world_body.rotation))
    measured = (T_world_body, 0.1 * scale * rng.normal(size=6), 0.2 * scale * rng.normal(size=6), 0.3 * rng.normal(size=6), np.clip(hover + 0.3 * rng.normal(size=6), 0.0, hexarotor.thrust_max))
    offset = pin.SE3(pin.exp3(0.02 * scale * rng.normal(size=3)), 0.02 * scale * rng.normal(size=3))
    return measured, PoseReference(T_world_body * hexarotor.body.T_body_tool * offset)


def _independent(hexarotor: HexarotorModel, formulation: Formulation, reference: PoseReference, T_world_body, twist_body, wrench_ext, accel_body, thrusts_measured):
    """The tick written plainly: (W_tool, W_body, f by lstsq, f_cmd)."""
    body, gains = hexarotor.body, HEX_IMPEDANCE_GAINS
    T_body_tool = body.T_body_tool
    T_world_tool = T_world_body * T_body_tool
    twist = T_body_tool.actInv(pin.Motion(twist_body)).vector
    accel = T_body_tool.actInv(pin.Motion(accel_body)).vector
    # Newton–Euler at the tool: a free flyer whose joint frame is the tool, the body hung on it.
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "tool")
    model.appendBodyToJoint(joint, pin.Inertia(body.mass, body.com_body.copy(), body.inertia_com), T_body_tool.inverse())
    model.gravity = pin.Motion(np.r_[body.gravity_world, np.zeros(3)])
    data = model.createData()
    quat = pin.Quaternion(T_world_tool.rotation)
    q = np.r_[T_world_tool.translation, quat.x, quat.y, quat.z, quat.w]
    inertia = pin.crba(model, data, q)
    inertia = np.triu(inertia) + np.triu(inertia, 1).T
    bias_and_gravity = pin.rnea(model, data, q, twist, np.zeros(6))
    gravity = pin.rnea(model, data, q, np.zeros(6), np.zeros(6))
    H = reference.T_world_desired.actInv(T_world_tool)
    restoring = -pin.Jlog6(H).T @ gains.stiffness @ pin.log6(H).vector
    behaviour = restoring - gains.damping @ twist
    wrench_tool = {
        Formulation.TASK_DYNAMICS: inertia @ np.linalg.solve(gains.inertia, wrench_ext + behaviour) + bias_and_gravity - wrench_ext,
        Formulation.JOINT_DYNAMICS: inertia @ accel + bias_and_gravity - gains.inertia @ accel + behaviour,
        Formulation.NO_ACCELERATION: bias_and_gravity + behaviour,
        Formulation.GRAVITY_ONLY: gravity + behaviour,
    }[formulation]
    wrench_body = T_body_tool.act(pin.Force(wrench_tool)).vector
    thrusts = np.linalg.lstsq(hexarotor.allocation, wrench_body, rcond=None)[0]
    lag_gain = 1.0 / (1.0 - math.exp(-HEX_PERIOD / hexarotor.rotor_time_constant))
    return wrench_tool, wrench_body, thrusts, np.clip(thrusts_measured + lag_gain * (thrusts - thrusts_measured), 0.0, hexarotor.thrust_max)


@pytest.mark.parametrize("formulation", list(Formulation))
def test_fused_tick_equals_the_generic_path_and_newton_euler_with_lstsq(hexarotor, rng, formulation) -> None:
    """On 40 random feasible states near hover: the fused tick answers alone (no fallback) and its
    wrench, body wrench, thrusts and rotor commands equal the generic path's and the independent ones to 1e-10."""
    fused, generic = _tick(hexarotor), _tick(hexarotor)
    fused._realise = _no_fallback
    law_fused, law_generic = SpatialImpedance(HEX_IMPEDANCE_GAINS, formulation=formulation), SpatialImpedance(HEX_IMPEDANCE_GAINS, formulation=formulation)
    feasible = 0
    while feasible < 40:
        measured, reference = _draw(rng, hexarotor)
        wrench_tool, wrench_body, thrusts, thrust_command = _independent(hexarotor, formulation, reference, *measured)
        if not np.all((thrusts > 0) & (thrusts < hexarotor.thrust_max)):
            continue  # infeasible draws are the next test's
        feasible += 1
        tick = fused.step(law_fused, reference, *measured)
        command, allocation, generic_command = _generic(generic, law_generic, reference, *measured)
        for value, expected in ((tick.command.wrench, command.wrench), (tick.allocation.wrench, allocation.wrench), (tick.allocation.thrusts, allocation.thrusts), (tick.thrust_command, generic_command)):
            np.testing.assert_allclose(value, expected, rtol=0, atol=1e-10)
        for value, expected in ((tick.command.wrench, wrench_tool), (tick.allocation.wrench, wrench_body), (tick.allocation.thrusts, thrusts), (tick.thrust_command, thrust_command)):
            np.testing.assert_allclose(value, expected, rtol=0, atol=1e-10)
        assert (tick.command.fault, tick.command.limited, tick.allocation.saturated) == (command.fault, command.limited, False)
    assert law_fused.diagnostics == law_generic.diagnostics and law_fused.diagnostics.steps == 40
    np.testing.assert_array_equal(fused.allocator._feasible, generic.allocator._feasible)


def test_an_infeasible_demand_takes_the_qp_as_the_generic_path_does(hexarotor, rng) -> None:
    """A 300 N push on the probe saturates the rotors: the tick equals the generic path (the DAQP box QP) and
    scipy's bounded least squares of the same weighted problem, within [0, f_max], flagged saturated."""
    fused, generic = _tick(hexarotor), _tick(hexarotor)
    law_fused, law_generic = SpatialImpedance(HEX_IMPEDANCE_GAINS), SpatialImpedance(HEX_IMPEDANCE_GAINS)
    weighted = DEFAULT_PRIORITY[:, None] * hexarotor.allocation
    problem = np.vstack((weighted, math.sqrt(1e-6) * np.eye(6)))
    for _ in range(10):
        (T, twist, wrench, accel, thrusts), reference = _draw(rng, hexarotor)
        wrench = wrench + np.r_[0.0, 0.0, 300.0, 0.0, 0.0, 0.0]
        tick = fused.step(law_fused, reference, T, twist, wrench, accel, thrusts)
        command, allocation, thrust_command = _generic(generic, law_generic, reference, T, twist, wrench, accel, thrusts)
        assert tick.allocation.saturated and allocation.saturated
        np.testing.assert_array_equal(tick.allocation.thrusts, allocation.thrusts)
        np.testing.assert_array_equal(tick.thrust_command, thrust_command)
        np.testing.assert_array_equal(tick.command.wrench, command.wrench)
        demand = DEFAULT_PRIORITY * hexarotor.body.T_body_tool.act(pin.Force(command.wrench)).vector
        bounded = lsq_linear(problem, np.r_[demand, np.zeros(6)], bounds=(0.0, hexarotor.thrust_max), method="bvls", tol=1e-14).x
        np.testing.assert_allclose(tick.allocation.thrusts, bounded, rtol=0, atol=1e-8)
        assert np.all((tick.thrust_command >= 0) & (tick.thrust_command <= hexarotor.thrust_max))


@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e12])
@pytest.mark.parametrize("where", ["pose", "twist", "wrench", "accel"])
def test_a_state_that_is_not_plausible_is_held_as_the_law_holds_it(hexarotor, rng, bad, where) -> None:
    """NaN, Inf or an absurd 1e12 in the pose, twist, F/T wrench or acceleration: the tick repeats the last
    valid wrench with the law's INVALID_MEASUREMENT, counted, exactly as the generic path; the rotor
    commands stay finite and within [0, f_max]."""
    fused, generic = _tick(hexarotor), _tick(hexarotor)
    law_fused, law_generic = SpatialImpedance(HEX_IMPEDANCE_GAINS), SpatialImpedance(HEX_IMPEDANCE_GAINS)
    measured, reference = _draw(rng, hexarotor)
    valid = fused.step(law_fused, reference, *measured)
    _generic(generic, law_generic, reference, *measured)
    T, twist, wrench, accel, thrusts = (value.copy() for value in measured)
    {"twist": twist, "wrench": wrench, "accel": accel}.get(where, T.translation)[1] = bad
    if where == "pose":
        T = pin.SE3(T.rotation, np.r_[0.0, bad, 0.0])
    tick = fused.step(law_fused, reference, T, twist, wrench, accel, thrusts)
    command, _, thrust_command = _generic(generic, law_generic, reference, T, twist, wrench, accel, thrusts)
    assert tick.command.fault is Fault.INVALID_MEASUREMENT is command.fault
    np.testing.assert_array_equal(tick.command.wrench, valid.command.wrench)
    np.testing.assert_array_equal(tick.thrust_command, thrust_command)
    assert np.all(np.isfinite(tick.thrust_command)) and np.all((tick.thrust_command >= 0) & (tick.thrust_command <= hexarotor.thrust_max))
    assert law_fused.diagnostics == law_generic.diagnostics and law_fused.diagnostics.invalid_measurements == 1


def test_where_the_fused_tick_does_not_apply_the_generic_path_answers(hexarotor, rng) -> None:
    """A moving reference, an output limit that acts, a failed rotor, an Euler-angle spring and a pose error
    within the compiled log's margin of a half turn (Pinocchio's log then) each give the generic path's
    answer exactly (and the limit is recorded by the law)."""
    cases = [
        ("moving", {}, (), lambda reference, _: PoseReference(reference.T_world_desired, rng.normal(size=6), rng.normal(size=6))),
        ("limited", {"limits": WrenchLimits(force=0.5)}, (), None),
        ("failed rotor", {}, (2,), None),
        ("euler spring", {"pose_error": "euler"}, (), None),
        ("half turn", {}, (), lambda _, measured: PoseReference(measured[0] * hexarotor.body.T_body_tool * pin.SE3(pin.exp3(np.array((0.0, 0.0, math.pi - 1e-7))), np.zeros(3)))),
    ]
    for name, law_options, failed, moved in cases:
        fused, generic = _tick(hexarotor, failed), _tick(hexarotor, failed)
        law_fused, law_generic = SpatialImpedance(HEX_IMPEDANCE_GAINS, **law_options), SpatialImpedance(HEX_IMPEDANCE_GAINS, **law_options)
        for _ in range(5):
            measured, reference = _draw(rng, hexarotor)
            reference = moved(reference, measured) if moved else reference
            tick = fused.step(law_fused, reference, *measured)
            command, allocation, thrust_command = _generic(generic, law_generic, reference, *measured)
            np.testing.assert_array_equal(tick.command.wrench, command.wrench, err_msg=name)
            np.testing.assert_array_equal(tick.allocation.thrusts, allocation.thrusts, err_msg=name)
            np.testing.assert_array_equal(tick.thrust_command, thrust_command, err_msg=name)
            assert tick.command.limited == command.limited, name
        assert law_fused.diagnostics == law_generic.diagnostics, name
    assert law_fused.diagnostics.steps == 5


@pytest.mark.parametrize("bad", ["twist", "wrench", "accel", "pose", "thrusts"])
def test_wrong_shapes_are_refused_as_the_generic_path_refuses_them(hexarotor, bad) -> None:
    """A (5,) twist, a list wrench, a (6, 1) acceleration, a 4 × 4 array for the pose or five measured
    thrusts raise the generic path's error (ShapeError; the lag inversion's ConfigurationError)."""
    from interaction.errors import ConfigurationError

    args = [pin.SE3(np.eye(3), np.r_[0.0, 0.0, 1.5]), np.zeros(6), np.zeros(6), np.zeros(6), np.full(6, 5.0)]
    index = {"pose": 0, "twist": 1, "wrench": 2, "accel": 3, "thrusts": 4}[bad]
    args[index] = {"twist": np.zeros(5), "wrench": [0.0] * 6, "accel": np.zeros((6, 1)), "pose": np.eye(4), "thrusts": np.zeros(5)}[bad]
    reference = PoseReference(pin.SE3(np.eye(3), np.r_[0.3, 0.0, 1.5]))
    with pytest.raises(ConfigurationError if bad == "thrusts" else ShapeError):
        _tick(hexarotor).step(SpatialImpedance(HEX_IMPEDANCE_GAINS), reference, *args)


def test_the_joint_dynamics_law_without_a_measured_acceleration_is_refused_as_the_law_refuses_it(hexarotor) -> None:
    """The measured-acceleration formulation given no acceleration raises the law's ConfigurationError."""
    from interaction.errors import ConfigurationError

    reference = PoseReference(pin.SE3(np.eye(3), np.r_[0.3, 0.0, 1.5]))
    with pytest.raises(ConfigurationError, match="acceleration"):
        _tick(hexarotor).step(SpatialImpedance(HEX_IMPEDANCE_GAINS, formulation="joint-dynamics"), reference, pin.SE3(np.eye(3), np.r_[0.0, 0.0, 1.5]), np.zeros(6), np.zeros(6), None, np.full(6, 5.0))
