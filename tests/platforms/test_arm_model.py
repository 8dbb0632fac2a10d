"""The arm's Pinocchio model (built from the MJCF) against MuJoCo (the same MJCF), and its task space."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from interaction import WrenchCommand
from platforms.arm import ArmModel, ArmTaskSpace, TaskFrame, TorqueMap
from platforms.arm.model import ARM_MJCF, HOME


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.load()


def test_pinocchio_matches_mujoco_at_50_random_configurations(arm) -> None:
    """Tool pose, tool Jacobian, M(q), bias c(q, q̇) and gravity g(q) agree within 1e-8."""
    rng = np.random.default_rng(7)
    mj_model = mujoco.MjModel.from_xml_path(str(ARM_MJCF))
    mj_data = mujoco.MjData(mj_model)
    site = mj_model.site("tool_tip").id
    task = ArmTaskSpace(arm)
    data = arm.pinocchio.createData()
    for _ in range(50):
        q, dq = rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6)
        mj_data.qpos[:], mj_data.qvel[:] = q, dq
        mujoco.mj_forward(mj_model, mj_data)
        task.update(q, dq)
        np.testing.assert_allclose(task.T_world_tool.translation, mj_data.site_xpos[site], atol=1e-8)
        np.testing.assert_allclose(task.T_world_tool.rotation, mj_data.site_xmat[site].reshape(3, 3), atol=1e-8)
        jacp, jacr = np.zeros((3, 6)), np.zeros((3, 6))
        mujoco.mj_jacSite(mj_model, mj_data, jacp, jacr, site)
        pin.computeJointJacobians(arm.pinocchio, data, q)
        pin.updateFramePlacements(arm.pinocchio, data)
        np.testing.assert_allclose(
            pin.getFrameJacobian(arm.pinocchio, data, arm.tool_frame_id, pin.LOCAL_WORLD_ALIGNED), np.vstack((jacp, jacr)), atol=1e-8
        )
        mass = np.zeros((6, 6))
        mujoco.mj_fullM(mj_model, mj_data, mass)
        np.testing.assert_allclose(task.mass_matrix, mass, atol=1e-8)
        damping = mj_model.dof_damping * dq  # MuJoCo: qfrc_passive; the platform adds it to c
        np.testing.assert_allclose(task.bias_torque + task.gravity_torque, mj_data.qfrc_bias + damping, atol=1e-8)
        mj_data.qvel[:] = 0.0
        mujoco.mj_forward(mj_model, mj_data)
        np.testing.assert_allclose(task.gravity_torque, mj_data.qfrc_bias, atol=1e-8)


def test_torque_limits_come_from_the_mjcf(arm) -> None:
    """150 N·m on the three big joints, 28 N·m on the wrist (the motors' ctrlrange)."""
    np.testing.assert_array_equal(arm.torque_limits, (150, 150, 150, 28, 28, 28))


def test_task_dynamics_reproduce_the_joint_dynamics(arm, rng) -> None:
    """Λ V̇ + μ + γ = J⁻ᵀ(M q̈ + c + g) for V̇ = J q̈ + J̇ q̇, away from singularities."""
    task = ArmTaskSpace(arm)
    data = arm.pinocchio.createData()
    for _ in range(20):
        q = HOME + rng.uniform(-0.5, 0.5, 6)
        dq, ddq = rng.normal(size=6), rng.normal(size=6)
        task.update(q, dq)
        assert task.regularized_modes == 0
        pin.forwardKinematics(arm.pinocchio, data, q, dq, ddq)
        accel = pin.getFrameAcceleration(arm.pinocchio, data, arm.tool_frame_id, pin.LOCAL).vector
        torque = task.mass_matrix @ ddq + task.bias_torque + task.gravity_torque
        d = task.dynamics
        np.testing.assert_allclose(
            d.inertia @ accel + d.bias_wrench + d.gravity_wrench, np.linalg.solve(task.jacobian.T, torque), rtol=1e-8, atol=1e-8
        )


def test_task_space_equals_the_plain_operational_space_terms(arm, rng) -> None:
    """Tool twist, J, J̇q̇, g, c, Λ, μ, γ of one update equal, to 1e-10, the plain computation from
    computeAllTerms, getFrameVelocity, RNEA's gravity and explicit inverses (``baseline.osc_step``'s terms)."""
    model, data, fid = arm.pinocchio, arm.pinocchio.createData(), arm.tool_frame_id
    task = ArmTaskSpace(arm)
    for _ in range(20):
        q, dq = HOME + rng.uniform(-0.5, 0.5, 6), rng.normal(size=6)
        assert task.update(q, dq) and task.regularized_modes == 0
        pin.computeAllTerms(model, data, q, dq)
        jacobian = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        jdot_qdot = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector  # q̈ = 0
        twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector
        mass = np.triu(data.M) + np.triu(data.M, 1).T
        gravity = pin.computeGeneralizedGravity(model, model.createData(), q)
        bias = pin.rnea(model, model.createData(), q, dq, np.zeros(6)) - gravity + arm.joint_damping * dq
        mass_inverse = np.linalg.inv(mass)
        inertia = np.linalg.inv(jacobian @ mass_inverse @ jacobian.T)
        scale = np.abs(inertia).max()
        np.testing.assert_allclose(task.twist_tool, twist, rtol=0, atol=1e-10)
        np.testing.assert_allclose(task.jacobian, jacobian, rtol=0, atol=1e-10)
        np.testing.assert_allclose(task.accel_bias, jdot_qdot, rtol=0, atol=1e-10)
        np.testing.assert_allclose(task.gravity_torque, gravity, rtol=0, atol=1e-10)
        np.testing.assert_allclose(task.bias_torque, bias, rtol=0, atol=1e-10)
        np.testing.assert_allclose(task.minv_jt, mass_inverse @ jacobian.T, rtol=0, atol=1e-10 * np.abs(mass_inverse).max())
        np.testing.assert_allclose(task.dynamics.inertia, inertia, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(task.dynamics.bias_wrench, inertia @ (jacobian @ mass_inverse @ bias - jdot_qdot), rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(task.dynamics.gravity_wrench, inertia @ jacobian @ mass_inverse @ gravity, rtol=0, atol=1e-10 * scale)


@pytest.mark.parametrize(("name", "joint", "value"), [("wrist", 4, 0.0), ("elbow", 2, 0.0), ("shoulder", None, None)])
def test_regularisation_keeps_inertia_and_torques_bounded_near_singularities(arm, name, joint, value) -> None:
    """Approaching a singularity, ‖Λ‖ stays ≤ κ_max/s₁ and the torques for a bounded wrench stay bounded."""
    task = ArmTaskSpace(arm, condition_limit=1e4)
    torque_map = TorqueMap(task, period=1e-3, rate_limit=np.inf)
    norms, torques = [], []
    for distance in (1e-1, 1e-2, 1e-4, 1e-7, 0.0):
        q = HOME.copy()
        if name == "shoulder":
            # Wrist centre on the shoulder axis: a2 c2 + a3 c23 + d5 s234 = 0, solved numerically here.
            q[1], q[2] = -np.pi / 2, 0.0
            q[3] = -np.pi / 2 + distance
        else:
            q[joint] = value + distance
        task.update(q, np.zeros(6))
        bound = task.condition_limit / np.linalg.eigvalsh(task.jacobian @ task.minv_jt)[-1]
        norms.append(np.linalg.norm(task.inertia, 2) / bound)
        command = torque_map.torques(WrenchCommand(np.full(6, 10.0)), np.zeros(6))
        torques.append(np.max(np.abs(command.torque)))
        assert np.all(np.isfinite(task.inertia)) and np.all(np.isfinite(task.dynamics.bias_wrench))
    assert task.regularized_modes >= 1  # at the singularity itself the rule is active
    assert max(norms) <= 1.0 + 1e-9
    assert max(torques) <= 150.0 and np.all(np.isfinite(torques))


def test_null_space_posture_torque_does_not_accelerate_the_task(arm, rng) -> None:
    """For a 3-D task, J M⁻¹ N τ₀ = 0: the posture term is dynamically consistent."""
    task = ArmTaskSpace(arm, task_frame=TaskFrame.TOOL_POSITION_WORLD)
    q = HOME + rng.uniform(-0.3, 0.3, 6)
    task.update(q, np.zeros(6))
    torque_map = TorqueMap(task, period=1e-3, rate_limit=np.inf, posture=q + rng.uniform(-0.5, 0.5, 6), posture_stiffness=20.0)
    without = TorqueMap(task, period=1e-3, rate_limit=np.inf)
    zero = WrenchCommand(np.zeros(3))
    posture_part = torque_map.torques(zero, np.zeros(6), q).torque - without.torques(zero, np.zeros(6), q).torque
    assert np.linalg.norm(posture_part) > 1.0
    np.testing.assert_allclose(task.jacobian @ np.linalg.solve(task.mass_matrix, posture_part), 0.0, atol=1e-10)


def test_torque_rate_limit(arm) -> None:
    """|τ_k − τ_(k−1)| ≤ 1 N·m per ms, starting from g(q)."""
    task = ArmTaskSpace(arm)
    task.update(HOME, np.zeros(6))
    torque_map = TorqueMap(task, period=1e-3, rate_limit=1000.0)
    command = torque_map.torques(WrenchCommand(np.array((0.0, 0.0, 500.0, 0.0, 0.0, 0.0))), np.zeros(6))
    assert np.max(np.abs(command.torque - task.gravity_torque)) <= 1.0 + 1e-12


@pytest.mark.parametrize("period", [2e-3, 1e-3])
def test_the_servo_reaches_each_target_at_the_end_of_its_period_not_before(period: float) -> None:
    """A joint ramp q(t) = q₀ + v t sent as end-of-period targets (q(t + h), v): the servo tracks the ramp itself,
    so at every period's end the joints are at q(t) (to 1e-9 rad). Holding the target over the whole period instead
    put them 0.62 (500 Hz) to 0.75 (1 kHz) of v h ahead of it."""
    from sims.plants.arm import ArmSim, build_arm_model

    sim, v = ArmSim(build_arm_model(None), HOME), np.full(6, 0.3)
    for k in range(round(1.0 / period)):
        sim.step_servo(HOME + v * (k + 1) * period, v, period, np.zeros(6))
        if sim.time > 0.2:
            np.testing.assert_allclose(sim.data.qpos[:6], HOME + v * sim.time, rtol=0, atol=1e-9)


def test_the_servo_follows_a_parabola_given_as_end_of_period_targets() -> None:
    """q(t) = q₀ + ½ a t² as (q, q̇, q̈) at each period's end, 500 Hz: the joints stay within 2e-5 rad of it (6e-6
    measured, MuJoCo's own integration error at this size). With q̇_ref = q̇_e + q̈_e r (the sign flipped) they are
    7e-5 off, and with the velocity held at q̇_e over the period 3.6e-5. (The ½ q̈_e r² term moves them by less than
    the integration error here: flipping its sign is not visible at this scale.)"""
    from sims.plants.arm import ArmSim, build_arm_model

    sim, a, period = ArmSim(build_arm_model(None), HOME), np.full(6, 2.0), 2e-3
    for k in range(300):
        t = (k + 1) * period
        sim.step_servo(HOME + 0.5 * a * t * t, a * t, period, a)
        if sim.time > 0.2:
            np.testing.assert_allclose(sim.data.qpos[:6], HOME + 0.5 * a * sim.time**2, rtol=0, atol=2e-5)


def test_tool_force_sensor_reads_zero_in_free_motion() -> None:
    """Fast joint motion through the servo, no contact: the compensated F/T reading is zero."""
    import math

    from sims.plants.arm import ArmSim, build_arm_model

    sim = ArmSim(build_arm_model(None), HOME)
    worst = 0.0
    for k in range(1000):
        t, w = (k + 1) * 1e-3, 2 * math.pi * 0.8  # the target for the end of the period
        sim.step_servo(HOME + 0.4 * math.sin(w * t), np.full(6, 0.4 * w * math.cos(w * t)), 1e-3, np.full(6, -0.4 * w * w * math.sin(w * t)))
        worst = max(worst, float(np.max(np.abs(sim.state().wrench_ext_tool))))
    assert worst < 1e-9


def test_nan_joint_state_holds_the_last_torque(arm) -> None:
    """A NaN q: the task space refuses the update and the torque map repeats the last torque."""
    task = ArmTaskSpace(arm)
    assert task.update(HOME, np.zeros(6))
    torque_map = TorqueMap(task, period=1e-3)
    first = torque_map.torques(WrenchCommand(task.dynamics.gravity_wrench), np.zeros(6))
    assert not task.update(np.r_[np.nan, HOME[1:]], np.zeros(6)) and task.invalid_updates == 1
    held = torque_map.hold()
    np.testing.assert_array_equal(held.torque, first.torque)
    assert held.fault.value == "invalid-measurement"


def test_simulated_tool_twist_is_pinocchio_body_twist(arm, rng) -> None:
    """MuJoCo's object velocity is (ω, v); ArmSim.tool_tip_twist returns (v, ω) in the tip frame,
    as Pinocchio's LOCAL frame velocity (what the ROS 2 mirror publishes as TwistStamped)."""
    from sims.plants.arm import ArmSim, build_arm_model

    sim = ArmSim(build_arm_model(None), HOME)
    data = arm.pinocchio.createData()
    for _ in range(5):
        q, dq = HOME + rng.uniform(-0.5, 0.5, 6), rng.normal(size=6)
        sim.data.qpos[:6], sim.data.qvel[:6] = q, dq
        mujoco.mj_forward(sim.model, sim.data)
        pin.forwardKinematics(arm.pinocchio, data, q, dq)
        expected = pin.getFrameVelocity(arm.pinocchio, data, arm.tool_frame_id, pin.LOCAL).vector
        np.testing.assert_allclose(sim.tool_tip_twist(), expected, atol=1e-9)


def test_body_push_is_the_point_force_pinocchio_predicts(arm) -> None:
    """The elbow push of seed 004's scenarios, as MuJoCo applies it (xfrc_applied on the forearm),
    is the generalized force J_pᵀ F of Pinocchio's point Jacobian at the push point, and it loads
    the shoulder pan, shoulder lift and elbow joints (not one direction only)."""
    import mujoco

    from sims.plants.arm import ArmSim, build_arm_model
    from sims.rigs.hands import ELBOW_PUSH_DIRECTION, elbow_push

    sim = ArmSim(build_arm_model(None), HOME + 0.1)
    sim.body_push = elbow_push(0.0, 10.0, ramp=1e-9)
    sim.data.time = 1.0
    mujoco.mj_forward(sim.model, sim.data)
    free = sim.data.qfrc_smooth.copy()
    sim.apply_external_forces()
    mujoco.mj_forward(sim.model, sim.data)
    applied = sim.data.qfrc_smooth - free
    force = sim.body_push.force_world(1.0)
    np.testing.assert_allclose(force, (30.0 + 10.0 * np.sin(2 * np.pi * 0.1)) * ELBOW_PUSH_DIRECTION)
    data = arm.pinocchio.createData()
    frame = arm.pinocchio.getFrameId("forearm_link")
    pin.computeJointJacobians(arm.pinocchio, data, HOME + 0.1)
    pin.updateFramePlacements(arm.pinocchio, data)
    jacobian = pin.getFrameJacobian(arm.pinocchio, data, frame, pin.LOCAL_WORLD_ALIGNED)
    lever = sim.body_push_point() - data.oMf[frame].translation
    point_jacobian = jacobian[:3] - pin.skew(lever) @ jacobian[3:]
    np.testing.assert_allclose(applied[:6], point_jacobian.T @ force, atol=1e-9)
    assert np.all(np.abs(applied[:3]) > 1.0) and np.all(np.abs(applied[3:6]) < 1e-9)


def test_tool_state_refuses_a_wrench_of_the_wrong_shape(arm) -> None:
    """The F/T wrench is the caller's: a (1,) or (7,) array or a list raises ShapeError instead of broadcasting in the law."""
    from interaction.errors import ShapeError

    task = ArmTaskSpace(arm)
    task.update(HOME, np.zeros(6))
    for wrench in (np.zeros(1), np.zeros(7), [0.0] * 6):
        with pytest.raises(ShapeError):
            task.tool_state(wrench)
    assert task.tool_state(np.zeros(6)).wrench_ext_tool.shape == (6,)
