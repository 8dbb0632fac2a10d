"""The core's contract at its border, for every law: whatever comes in, a finite command within its
limits comes out, or a :class:`ShapeError` that names the argument; bad values are faults, not
exceptions (issue 14, row by row).

Inputs are drawn with hypothesis from normal values mixed with NaN, ±Inf, ±1e150 and degenerate
rotations (2·I, a reflection, rank 1); the dynamics may be singular.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings

from interaction import (
    ComputedTorque,
    Fault,
    ForceControl,
    ForceGains,
    Formulation,
    HybridMotionForce,
    ImpedanceGains,
    JointDynamics,
    JointReference,
    JointState,
    MotionGains,
    PointAdmittance,
    PointImpedance,
    PointReference,
    PointState,
    PoseReference,
    ShapeError,
    SpatialAdmittance,
    SpatialImpedance,
    TaskDynamics,
    ToolState,
    TorqueLimits,
)
from interaction.errors import ConfigurationError
from interaction.multi_priority import MultiPriorityImpedance, ProjectedNullSpaceImpedance
from interaction.redundancy import DecoupledDynamics
from sims.tooling.law_campaign import DEGENERATE_ROTATIONS, LAW_CASES, POWER, VIOLATIONS, WRENCH_LIMITS, decoupled_dynamics

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
"""A seeded slice in the suite; ``python benchmarks/robustness.py`` runs the campaign at 10⁴ inputs per law."""
LIMITS = WRENCH_LIMITS
GAINS6 = ImpedanceGains.critically_damped(np.r_[np.full(3, 300.0), np.full(3, 20.0)], np.r_[np.full(3, 2.0), np.full(3, 0.05)], 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("case", LAW_CASES, ids=lambda case: case.name)
def test_every_law_is_finite_limited_and_flags_bad_input(case) -> None:
    """Any run of wild ticks: each command finite and within its limits, every bad input flagged, no exception."""
    law = case.build()

    @SETTINGS
    @given(case.ticks)
    def run(ticks) -> None:
        verdicts = case.run(law, ticks)
        assert not set(verdicts) & set(VIOLATIONS), list(zip(verdicts, ticks))

    run()


@pytest.mark.parametrize("rotation", DEGENERATE_ROTATIONS, ids=("2I", "reflection", "rank-1", "zero"))
@pytest.mark.parametrize("where", ("state", "reference"))
def test_a_rotation_that_is_not_one_is_an_invalid_measurement(rotation, where) -> None:
    """A measured or desired "rotation" that is scaled, reflected or singular is flagged INVALID_MEASUREMENT by every SE(3) law."""
    T_bad = pin.SE3(rotation, np.zeros(3))
    state = ToolState(T_bad if where == "state" else pin.SE3.Identity(), np.zeros(6), np.zeros(6), np.zeros(6))
    reference = PoseReference(T_bad if where == "reference" else pin.SE3.Identity())
    dynamics = TaskDynamics.free(np.eye(6))
    hybrid = HybridMotionForce(np.array(((0.0, 0.0, 1.0, 0.0, 0.0, 0.0),)), motion_gains=MotionGains.critically_damped(30.0, 6), force_gains=ForceGains(np.ones(6), np.ones(6), np.ones(6)), period=1e-3)
    outputs = [
        SpatialImpedance(GAINS6, formulation=formulation, pose_error=pose_error).step(state, reference, dynamics) for formulation in Formulation for pose_error in ("geodesic", "euler")
    ]
    outputs.append(hybrid.step(state, reference, np.zeros(6), dynamics))
    outputs.append(SpatialAdmittance(GAINS6, period=1e-3).step(state, reference))
    assert all(output.fault is Fault.INVALID_MEASUREMENT for output in outputs), [output.fault for output in outputs]


def test_hybrid_motion_force_holds_on_a_singular_inertia_instead_of_raising() -> None:
    """HybridMotionForce: a singular Λ is a fault with a held command, not a LinAlgError."""
    law = HybridMotionForce(
        np.array(((0.0, 0.0, 1.0, 0.0, 0.0, 0.0),)),
        motion_gains=MotionGains.critically_damped(30.0, 6),
        force_gains=ForceGains(proportional=np.full(6, 1.0), integral=np.full(6, 10.0), damping=np.full(6, 50.0)),
        period=1e-3,
        limits=LIMITS,
    )
    singular = np.diag((1.0, 1.0, 0.0, 1.0, 1.0, 1.0))
    command = law.step(ToolState(pin.SE3.Identity(), np.zeros(6), np.zeros(6)), PoseReference(pin.SE3.Identity()), np.zeros(6), TaskDynamics.trusted(singular, np.zeros(6), np.zeros(6)))
    assert command.fault is Fault.NONFINITE_RESULT and np.all(np.isfinite(command.wrench))


def test_a_held_command_is_limited_for_power_along_the_twist_of_now() -> None:
    """The safe action re-limits the repeated command: it may not inject more than the power limit along today's twist."""
    law = SpatialImpedance(GAINS6, limits=LIMITS)
    reference = PoseReference(pin.SE3(np.eye(3), np.array((0.05, 0.0, 0.0))))
    dynamics = TaskDynamics.free(np.eye(6))
    first = law.step(ToolState(pin.SE3.Identity(), np.zeros(6), np.zeros(6)), reference, dynamics)
    assert first.fault is Fault.NONE and first.wrench[0] > 5.0  # the spring pulls along +x
    twist = np.r_[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # moving along the pull: power = f·v
    held = law.step(ToolState(pin.SE3.Identity(), twist, np.r_[np.nan, np.zeros(5)]), reference, dynamics)
    assert held.fault is Fault.INVALID_MEASUREMENT
    assert held.wrench @ twist <= POWER * (1 + 1e-9)


# -- admittance --------------------------------------------------------------------------------


def test_point_admittance_flags_a_non_finite_reference() -> None:
    """PointAdmittance: a NaN in the reference is not passed through; it is a fault and the output stays finite."""
    law = PointAdmittance(ImpedanceGains(inertia=2.0, damping=4.0, stiffness=10.0 * np.ones(3)), period=1e-3)
    state = PointState(np.zeros(3), np.zeros(3), np.ones(3))
    good = law.step(state, PointReference(np.zeros(3), np.zeros(3), np.zeros(3)))
    bad = law.step(state, PointReference(np.array((np.nan, 0.0, 0.0)), np.zeros(3), np.zeros(3)))
    assert good.fault is Fault.NONE
    assert bad.fault is Fault.INVALID_MEASUREMENT
    assert np.all(np.isfinite(np.r_[bad.reference.position_world, bad.reference.velocity_world, bad.reference.accel_world]))


def test_point_admittance_absurd_force_is_a_fault() -> None:
    """PointAdmittance: a finite but absurd force sample (1e150) is refused like a NaN one, the reference stays finite."""
    law = PointAdmittance(ImpedanceGains(inertia=2.0, damping=4.0, stiffness=10.0 * np.ones(3)), period=1e-3)
    out = law.step(PointState(np.zeros(3), np.zeros(3), np.array((1e150, 0.0, 0.0))), PointReference(np.zeros(3), np.zeros(3), np.zeros(3)))
    assert out.fault is Fault.INVALID_MEASUREMENT
    assert np.all(np.isfinite(np.r_[out.reference.position_world, out.reference.velocity_world, out.reference.accel_world]))
    assert np.allclose(out.reference.position_world, 0.0)


# -- joint-space laws ----------------------------------------------------------------------------


def _decoupled(shape_of: dict[str, tuple[int, ...]] | None = None) -> DecoupledDynamics:
    """A well-posed decomposition of a 6-joint arm with a 3-D task, with the terms named in
    ``shape_of`` replaced by zeros of the given shape."""
    dynamics = decoupled_dynamics(np.random.default_rng(4))
    for name, shape in (shape_of or {}).items():
        setattr(dynamics, name, np.zeros(shape))
    return dynamics


NULL_SPACE_LAWS = {
    "multi-priority": lambda: MultiPriorityImpedance(stiffness=np.full(3, 1000.0), damping=np.full(3, 30.0), null_stiffness=10.0, null_damping=0.4, posture=np.zeros(6), torque_limits=TorqueLimits(np.full(6, 50.0))),
    "projected": lambda: ProjectedNullSpaceImpedance(stiffness=np.full(3, 1000.0), damping=np.full(3, 30.0), null_stiffness=10.0, null_damping=0.4, posture=np.zeros(6), torque_limits=TorqueLimits(np.full(6, 50.0))),
}
WRONG_SHAPES = [
    ("mass_upper", (5, 5)),
    ("mass_upper", (6,)),
    ("coriolis_matrix", (6, 5)),
    ("nonlinear_torque", (5,)),
    ("gravity_torque", (7,)),
    ("jacobian", (3, 5)),
    ("jacobian", (2, 6)),
    ("jacobian_rate", (3, 7)),
    ("velocity", (4,)),
]


@pytest.mark.parametrize("law", sorted(NULL_SPACE_LAWS))
@pytest.mark.parametrize(("name", "shape"), WRONG_SHAPES)
def test_null_space_laws_refuse_wrongly_shaped_dynamics_by_name(law, name, shape) -> None:
    """A decomposition with a wrongly shaped term is a ShapeError naming it, before any compiled kernel reads it (no segfault)."""
    step = NULL_SPACE_LAWS[law]().step
    with pytest.raises(ShapeError, match=name):
        step(PointState(np.zeros(3), np.zeros(3), np.zeros(3)), JointState(np.zeros(6), np.zeros(6)), PointReference(np.zeros(3), np.zeros(3), np.zeros(3)), _decoupled({name: shape}))


@pytest.mark.parametrize("law", sorted(NULL_SPACE_LAWS))
@pytest.mark.parametrize(
    ("argument", "call"),
    [
        ("task", lambda step, d: step(PointState(np.zeros(2), np.zeros(2), np.zeros(2)), JointState(np.zeros(6), np.zeros(6)), PointReference(np.zeros(3), np.zeros(3), np.zeros(3)), d)),
        ("joints", lambda step, d: step(PointState(np.zeros(3), np.zeros(3), np.zeros(3)), JointState(np.zeros(5), np.zeros(5)), PointReference(np.zeros(3), np.zeros(3), np.zeros(3)), d)),
        ("reference", lambda step, d: step(PointState(np.zeros(3), np.zeros(3), np.zeros(3)), JointState(np.zeros(6), np.zeros(6)), PointReference(np.zeros(4), np.zeros(4), np.zeros(4)), d)),
    ],
)
def test_null_space_laws_refuse_wrongly_shaped_states_by_name(law, argument, call) -> None:
    """A task state, joint state or reference of the wrong dimension is a ShapeError naming the argument."""
    with pytest.raises(ShapeError, match=argument):
        call(NULL_SPACE_LAWS[law]().step, _decoupled())


# -- dimensions and construction -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "argument"),
    [
        (lambda: SpatialImpedance(GAINS6).step(ToolState(pin.SE3.Identity(), np.zeros(6), np.zeros(6)), PoseReference(pin.SE3.Identity()), TaskDynamics.trusted(np.eye(3), np.zeros(3), np.zeros(3))), "dynamics"),
        (lambda: PointImpedance(ImpedanceGains(1.0, 1.0, np.ones(3))).step(PointState(np.zeros(2), np.zeros(2), np.zeros(2)), PointReference(np.zeros(3), np.zeros(3), np.zeros(3)), TaskDynamics.free(np.eye(3))), "state"),
        (lambda: PointImpedance(ImpedanceGains(1.0, 1.0, np.ones(3))).step(PointState(np.zeros(3), np.zeros(3), np.zeros(3)), PointReference(np.zeros(2), np.zeros(2), np.zeros(2)), TaskDynamics.free(np.eye(3))), "reference"),
        (lambda: PointAdmittance(ImpedanceGains(1.0, 1.0, np.ones(3)), period=1e-3).step(PointState(np.zeros(3), np.zeros(3), np.zeros(3)), PointReference(np.zeros(2), np.zeros(2), np.zeros(2))), "reference"),
        (lambda: ForceControl(ForceGains(np.ones(6), np.ones(6), np.ones(6)), period=1e-3).step(ToolState(pin.SE3.Identity(), np.zeros(6), np.zeros(6)), np.zeros(6), TaskDynamics.trusted(np.eye(3), np.zeros(3), np.zeros(3))), "dynamics"),
        (lambda: ComputedTorque(MotionGains.critically_damped(4.0, 6)).step(JointState(np.zeros(6), np.zeros(6)), JointReference(np.zeros(5), np.zeros(5), np.zeros(5)), JointDynamics(np.eye(6), np.zeros(6), np.zeros(6))), "reference"),
        (lambda: ComputedTorque(MotionGains.critically_damped(4.0, 6)).step(JointState(np.zeros(6), np.zeros(6)), JointReference(np.zeros(6), np.zeros(6), np.zeros(6)), JointDynamics(np.eye(5), np.zeros(5), np.zeros(5))), "model"),
        (lambda: ComputedTorque(MotionGains.critically_damped(4.0, 6), torque_limits=TorqueLimits(np.ones(5))), "torque_limits"),
    ],
)
def test_mismatched_dimensions_are_shape_errors_naming_the_argument(build, argument) -> None:
    """Dimensions that do not fit together are ShapeError (naming the argument), never a raw numpy ValueError."""
    with pytest.raises(ShapeError, match=argument):
        build()


@pytest.mark.parametrize("bounds", [[], [[1.0, 2.0]], [1.0, math.inf, 0.0]])
def test_torque_limits_refuse_an_empty_or_ill_formed_bound(bounds) -> None:
    """TorqueLimits needs a non-empty vector of positive bounds."""
    with pytest.raises(ConfigurationError):
        TorqueLimits(bounds)
