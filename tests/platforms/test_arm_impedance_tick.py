"""The fused compiled torque tick (platforms.arm.impedance_tick) against the general path and against an
independent plain-Pinocchio operational-space computation of the same law."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from interaction import Fault, ImpedanceGains, Limited, PoseReference, SpatialImpedance, WrenchLimits
from interaction.impedance import Formulation
from platforms.arm import ArmModel, ArmState
from platforms.arm.actuation import TORQUE_RATE_LIMIT
from platforms.arm.controllers import ArmTorqueController
from platforms.arm.model import HOME

PERIOD = 1e-3
SLOW_PERIOD = 1.0
"""A control period over which the torque-rate limit (1 N·m/ms) allows 1000 N·m: it never acts, so τ is the law's."""


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.load()


def _gains(stiffness: float) -> ImpedanceGains:
    return ImpedanceGains.spatial(translational_stiffness=stiffness, rotational_stiffness=stiffness / 20.0, mass=3.0, rotational_inertia=0.08)


class PlainOperationalSpace:
    """The same tick written the plain way: Pinocchio's computeAllTerms, the LOCAL frame Jacobian and J̇q̇,
    Λ = (J M⁻¹ Jᵀ)⁻¹, μ, γ, the law with Pinocchio's log6 / Jlog6, τ = Jᵀ(W − γ) + g, the torque box and
    the rate box around the last torque (g(q) before the first); a held tick repeats the last torque."""

    def __init__(self, arm: ArmModel, gains: ImpedanceGains, formulation: Formulation, T_world_desired: pin.SE3, period: float) -> None:
        self.model, self.data, self.frame, self.period = arm.pinocchio, arm.pinocchio.createData(), arm.tool_frame_id, period
        self.damping, self.limits, self.gains, self.formulation = np.array(arm.pinocchio.damping), arm.torque_limits, gains, formulation
        self.T_world_desired, self.previous, self.last_wrench = T_world_desired, None, np.zeros(6)

    def step(self, q: np.ndarray, dq: np.ndarray, wrench_ext: np.ndarray) -> tuple[np.ndarray, Limited, Fault]:
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            return self.previous, Limited.NONE, Fault.INVALID_MEASUREMENT
        model, data, frame = self.model, self.data, self.frame
        pin.computeAllTerms(model, data, q, dq)
        T = pin.updateFramePlacement(model, data, frame)
        J = pin.getFrameJacobian(model, data, frame, pin.LOCAL)
        jdot_qdot = pin.getFrameAcceleration(model, data, frame, pin.LOCAL).vector
        twist = pin.getFrameVelocity(model, data, frame, pin.LOCAL).vector
        M = np.triu(data.M) + np.triu(data.M, 1).T
        gravity = pin.computeGeneralizedGravity(model, model.createData(), q)
        minv_jt = np.linalg.solve(M, J.T)
        inertia = np.linalg.inv(J @ minv_jt)
        bias = inertia @ (minv_jt.T @ (data.nle - gravity + self.damping * dq) - jdot_qdot)
        gravity_wrench = inertia @ (minv_jt.T @ gravity)
        fault = Fault.NONE
        if not np.all(np.isfinite(wrench_ext)) or np.abs(wrench_ext).max() > 1e6:  # the law's plausibility border
            wrench, fault = self.last_wrench, Fault.INVALID_MEASUREMENT
        else:
            H = self.T_world_desired.actInv(T)
            restoring = -pin.Jlog6(H).T @ self.gains.stiffness @ pin.log6(H).vector
            behaviour = restoring - self.gains.damping @ twist
            if self.formulation is Formulation.TASK_DYNAMICS:
                wrench = inertia @ np.linalg.solve(self.gains.inertia, wrench_ext + behaviour) + bias + gravity_wrench - wrench_ext
            elif self.formulation is Formulation.NO_ACCELERATION:
                wrench = bias + gravity_wrench + behaviour
            else:
                wrench = gravity_wrench + behaviour
            self.last_wrench = wrench
        raw = J.T @ (wrench - gravity_wrench) + gravity
        previous = gravity if self.previous is None else self.previous
        boxed = np.clip(raw, -self.limits, self.limits)
        step = TORQUE_RATE_LIMIT * self.period
        torque = np.clip(raw, np.maximum(-self.limits, previous - step), np.minimum(self.limits, previous + step))
        limited = (Limited.TORQUE if np.any(boxed != raw) else Limited.NONE) | (Limited.TORQUE_RATE if np.any(torque != boxed) else Limited.NONE)
        self.previous = torque
        return torque, limited, fault


def _home_tool(arm: ArmModel) -> pin.SE3:
    model, data = arm.pinocchio, arm.pinocchio.createData()
    pin.framesForwardKinematics(model, data, HOME)
    return data.oMf[arm.tool_frame_id].copy()


def _three_ways(arm: ArmModel, gains: ImpedanceGains, formulation: Formulation, T_world_desired: pin.SE3, period: float = PERIOD):
    reference = PoseReference(T_world_desired)
    fused_law, general_law = SpatialImpedance(gains, formulation=formulation), SpatialImpedance(gains, formulation=formulation)
    fused = ArmTorqueController(arm, fused_law.bound(reference), period=period)
    general = ArmTorqueController(arm, lambda tool, dynamics: general_law.step(tool, reference, dynamics), period=period)
    assert fused._fused_law is not None and general._fused_law is None  # the two paths under test
    return fused, general, PlainOperationalSpace(arm, gains, formulation, T_world_desired, period), (fused_law, general_law)


def _states(rng: np.random.Generator, count: int):
    """Random states near HOME, with F/T wrenches, a non-finite joint state, a NaN and an absurd wrench among them."""
    q = HOME + rng.uniform(-0.05, 0.05, 6)
    for k in range(count):
        q = q + rng.normal(scale=0.005, size=6)
        dq = rng.normal(scale=0.2, size=6)
        wrench = rng.normal(scale=(8, 8, 8, 1, 1, 1))
        if k == 5:
            q_bad = q.copy()
            q_bad[2] = np.nan
            yield q_bad, dq, wrench
        elif k == 9:
            yield q, dq, np.array((np.nan, 0, 0, 0, 0, 0))
        elif k == 13:
            yield q, dq, np.array((0, 0, 3e9, 0, 0, 0))  # finite but absurd
        else:
            yield q, dq, wrench


CASES = [  # formulation, 𝔎 translational [N/m], control period [s], the limits that must act on some tick (and only they)
    (Formulation.TASK_DYNAMICS, 500.0, SLOW_PERIOD, Limited.NONE),
    (Formulation.NO_ACCELERATION, 300.0, SLOW_PERIOD, Limited.NONE),
    (Formulation.GRAVITY_ONLY, 200.0, SLOW_PERIOD, Limited.NONE),
    (Formulation.TASK_DYNAMICS, 2e5, SLOW_PERIOD, Limited.TORQUE),
    (Formulation.TASK_DYNAMICS, 2e5, PERIOD, Limited.TORQUE | Limited.TORQUE_RATE),
]


@pytest.mark.parametrize(("formulation", "stiffness", "period", "limits_acting"), CASES)
def test_fused_tick_equals_the_general_path_and_plain_pinocchio(arm, formulation, stiffness, period, limits_acting) -> None:
    """τ, the limits that acted and the fault are the general path's and a plain Pinocchio OSC's to 1e-10 (relative) on
    random states with F/T wrenches, through a held non-finite joint state and refused wrenches, with no
    limit acting (τ is the law's), with the torque box acting, and with both limits; the law's counters and
    last_state agree too."""
    rng = np.random.default_rng(int(stiffness) + len(formulation.value) + int(period))
    T_world_desired = _home_tool(arm) * pin.exp6(rng.normal(scale=(0.01, 0.01, 0.01, 0.05, 0.05, 0.05)))
    fused, general, plain, (fused_law, general_law) = _three_ways(arm, _gains(stiffness), formulation, T_world_desired, period)
    limited_seen = Limited.NONE
    faults = set()
    for q, dq, wrench in _states(rng, 24):
        measured = ArmState(q, dq, wrench)
        a, b = fused.step(measured), general.step(measured)
        torque, limited, fault = plain.step(q, dq, wrench)
        np.testing.assert_allclose(a.torque, torque, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(a.torque, b.torque, rtol=1e-10, atol=1e-10)
        assert a.limited == b.limited == limited and a.fault == b.fault == fault
        assert np.all(np.isfinite(a.torque)) and np.all(np.abs(a.torque) <= arm.torque_limits)
        limited_seen |= a.limited
        faults.add(a.fault)
        state_a, state_b = fused.last_state, general.last_state
        np.testing.assert_allclose(state_a.T_world_tool.homogeneous, state_b.T_world_tool.homogeneous, rtol=0, atol=1e-12)
        np.testing.assert_allclose(state_a.twist_tool, state_b.twist_tool, rtol=0, atol=1e-12)
        assert state_a.wrench_ext_tool is state_b.wrench_ext_tool
    assert faults == {Fault.NONE, Fault.INVALID_MEASUREMENT}
    assert fused_law.diagnostics == general_law.diagnostics and fused_law.diagnostics.invalid_measurements == 2
    assert fused.task.invalid_updates == general.task.invalid_updates == 1
    assert limited_seen == limits_acting


def test_law_not_fusable_takes_the_general_path(arm) -> None:
    """Output limits, a moving reference, the measured-acceleration formulation or a plain callable are not fused."""
    reference = PoseReference(pin.SE3(np.eye(3), np.array((0.4, 0.1, 0.4))))
    moving = PoseReference(reference.T_world_desired, np.full(6, 0.1), np.zeros(6))
    cases = [
        SpatialImpedance(_gains(300.0), limits=WrenchLimits(force=50.0)).bound(reference),
        SpatialImpedance(_gains(300.0)).bound(moving),
        SpatialImpedance(_gains(300.0)).bound(lambda: reference),
    ]
    for law_step in cases:
        assert ArmTorqueController(arm, law_step, period=PERIOD)._fused_law is None
    joint = SpatialImpedance(_gains(300.0), formulation=Formulation.JOINT_DYNAMICS).bound(reference)
    assert ArmTorqueController(arm, joint, period=PERIOD, joint_accel=True)._fused_law is None
    assert ArmTorqueController(arm, SpatialImpedance(_gains(300.0)).bound(reference), period=PERIOD)._fused_law is not None


def test_fused_tick_at_a_half_turn_takes_the_laws_own_log(arm) -> None:
    """Σ_d half a turn from the tool: the kernel refuses the rotation and the tick is the general path's, Pinocchio's log included."""
    T_world_desired = _home_tool(arm) * pin.SE3(pin.exp3(np.array((0.0, 0.0, np.pi))), np.zeros(3))
    fused, general, _, _ = _three_ways(arm, _gains(300.0), Formulation.TASK_DYNAMICS, T_world_desired)
    measured = ArmState(HOME.copy(), np.zeros(6), np.zeros(6))
    general_ticks = []
    law_torques = fused._law_torques
    fused._law_torques = lambda *args: general_ticks.append(1) or law_torques(*args)
    a, b = fused.step(measured), general.step(measured)
    assert general_ticks == [1]  # the compiled tick handed this one over
    np.testing.assert_array_equal(a.torque, b.torque)
    assert a.limited == b.limited and a.fault == b.fault == Fault.NONE


def test_fused_tick_refuses_a_state_of_the_wrong_shape(arm) -> None:
    """q of 5 entries raises the general path's ShapeError, not a compiled error."""
    from interaction.errors import ShapeError

    fused, _, _, _ = _three_ways(arm, _gains(300.0), Formulation.TASK_DYNAMICS, pin.SE3(np.eye(3), np.array((0.4, 0.1, 0.4))))
    with pytest.raises(ShapeError):
        fused.step(ArmState(np.zeros(5), np.zeros(5), np.zeros(6)))
