"""The MuJoCo arm: scenes (free space, table, board), the plant, its F/T sensor, servo and hand.

Scenes are built from code on top of ``models/ur5e.xml`` with ``mujoco.MjSpec`` and the plates
of :mod:`sims.plants.surfaces`, so a test can choose the environment's stiffness.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError
from interaction.spatial import cross3
from platforms.arm.model import ARM_MJCF, ArmModel, ArmState
from sims.plants.ft_sensor import ForceTorqueSensor, SensorFrameSample
from sims.plants.mujoco_tools import contact_force_on_geom, force_torque_slice, physics_substeps
from sims.plants.surfaces import Surface, add_surface

TOOL_SENSOR = ForceTorqueSensor(
    tool_inertia=pin.Inertia(0.2, np.array((0.0, 0.0, 0.03)), np.diag((1e-4, 1e-4, 5e-5))),  # the MJCF's tool body
    T_sensor_tip=pin.SE3(np.eye(3), np.array((0.0, 0.0, 0.06))),
)


SERVO_FREQUENCY = 25.0
"""[Hz] the embedded joint servo's natural frequency by default (critically damped, like UR's servoj)."""

@dataclass(frozen=True)
class BodyPush:
    """A force on a link of the arm, at a point fixed in that link (a person pushing the elbow).

    Attributes:
        body: the MJCF body name (e.g. "forearm_link").
        point_body: the point of application in the body's frame [m].
        force_world: t -> force, world frame [N].
    """

    body: str
    point_body: np.ndarray
    force_world: Callable[[float], np.ndarray]


@dataclass
class SpringDamperEnvironment:
    """The environment of seed 004 eq. (9) along one world axis, M_e ẍ + C_e ẋ + G_e x = f_e.

    A body of mass M_e on a spring G_e and a damper C_e, with its own state (x, ẋ along ``into``,
    from rest at the face), that the tool tip meets through a stiff one-sided contact
    f_e = max(0, k_c p + c_c ṗ) while the tip is in it (p = tip depth − x > 0). Both are advanced
    at every physics step (semi-implicit Euler); the contact force is applied at the tip as the
    hand's is, so the F/T sensor measures it. With M_e = 0 (seed 004 §4.3.1) there is no body:
    f_e = max(0, C_e ẋ + G_e x) with x the tip's own depth.

    MuJoCo's contact is not used for it: its soft constraints carry load through the contact
    acceleration rather than the penetration, and a moving plate pressed that way loses contact
    for single steps, which a per-sample learning law would learn as spikes.

    Attributes:
        face: a point of the undisturbed face, world frame [m].
        into: unit vector pointing into the environment, world frame.
        mass, damping, stiffness: M_e [kg], C_e [N·s/m], G_e [N/m].
        contact_stiffness: k_c [N/m] (≫ G_e); the contact damping c_c is critical for M_e.
    """

    face: np.ndarray
    into: np.ndarray
    mass: float
    damping: float
    stiffness: float
    contact_stiffness: float = 1e5
    position: float = 0.0
    velocity: float = 0.0

    def reset(self) -> None:
        self.position, self.velocity = 0.0, 0.0

    def step(self, tip_depth: float, tip_rate: float, period: float) -> float:
        """Advance by one physics step with the tip at ``tip_depth`` past the face, moving in at
        ``tip_rate``; returns the contact force on the tip, against ``into`` [N] (≥ 0)."""
        if self.mass == 0.0:
            return max(0.0, self.damping * tip_rate + self.stiffness * tip_depth) if tip_depth > 0 else 0.0
        penetration = tip_depth - self.position
        contact_damping = 2.0 * math.sqrt(self.contact_stiffness * self.mass)
        force = max(0.0, self.contact_stiffness * penetration + contact_damping * (tip_rate - self.velocity)) if penetration > 0 else 0.0
        self.velocity += period * (force - self.damping * self.velocity - self.stiffness * self.position) / self.mass
        self.position += period * self.velocity
        return force


@dataclass(frozen=True)
class Payload:
    """A rigid payload fixed to the tool (a gripped part), beyond the F/T sensor.

    Attributes:
        mass: [kg].
        com_tool: its centre of mass in the tool body's frame, which is the sensor frame [m].
        inertia_com: principal moments about the CoM, along the tool's axes [kg·m²].
    """

    mass: float
    com_tool: tuple[float, float, float]
    inertia_com: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not (self.mass > 0 and len(self.com_tool) == 3 and len(self.inertia_com) == 3 and min(self.inertia_com) > 0):
            raise ConfigurationError(f"a payload needs a positive mass, a 3-D CoM and 3 positive moments, got {self.mass}, {self.com_tool}, {self.inertia_com}")


PAYLOAD_BODY = "payload"
"""The MJCF body :func:`build_arm_model` adds for a :class:`Payload` (child of "tool")."""


def build_arm_model(surface: Surface | None = None, *, timestep: float = 0.0005, payload: Payload | None = None) -> mujoco.MjModel:
    """Compile the arm with an optional surface and an optional payload on the tool, from code."""
    spec = mujoco.MjSpec.from_file(str(ARM_MJCF))
    spec.option.timestep = timestep
    if surface is not None:
        add_surface(spec, surface, timestep)
    if payload is not None:
        body = spec.body("tool").add_body(name=PAYLOAD_BODY)  # its frame is the tool's; the CoM is ipos
        body.mass, body.ipos, body.inertia, body.explicitinertial = payload.mass, list(payload.com_tool), list(payload.inertia_com), True
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02], pos=list(payload.com_tool), contype=0, conaffinity=0, rgba=[0.3, 0.5, 0.9, 1])
    return spec.compile()


class ArmSim:
    """The simulated arm behind its two interfaces: joint torques, or the embedded servo.

    Args:
        model: a compiled scene (:func:`build_arm_model`).
        q0: initial joint positions [rad].
        servo_frequency: natural frequency of the embedded joint servo [Hz] (critically damped).
    """

    def __init__(self, model: mujoco.MjModel, q0: np.ndarray, *, servo_frequency: float = SERVO_FREQUENCY) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.nv_arm = 6
        self.physics_period = float(model.opt.timestep)
        self.servo_frequency = float(servo_frequency)
        self._servo_kp = (2 * math.pi * servo_frequency) ** 2
        self._servo_kd = 2 * 2 * math.pi * servo_frequency
        self._mass = np.zeros((model.nv, model.nv))
        self._site_ft = model.site("ft_site").id
        self._site_tip = model.site("tool_tip").id
        self._tool_body = model.body("tool").id
        self._tip_geom = model.geom("tool_tip_geom").id
        self._damping = model.dof_damping[: self.nv_arm].copy()
        self.torque_lower, self.torque_upper = model.actuator_ctrlrange[: self.nv_arm].T.copy()
        """The motors' torque range [N·m] (the MJCF's ctrlrange): ``data.ctrl`` is always inside it."""
        self._ft_slice = force_torque_slice(model)
        n, data = self.nv_arm, self.data
        # Views into MjData's fixed buffers, kept so that a tick reads them without a lookup (copied where reported)
        self._qpos, self._qvel, self._qacc = data.qpos[:n], data.qvel[:n], data.qacc[:n]
        self._ft_reading, self._R_world_ft = data.sensordata[self._ft_slice], data.site_xmat[self._site_ft].reshape(3, 3)
        self._substeps = (0.0, 0)  # (control period, physics steps in it) of the last step_torque
        self._gravity = model.opt.gravity.copy()
        self._kinematics = ArmModel.load()  # for the F/T driver's inertial compensation
        self._kinematics_data = self._kinematics.pinocchio.createData()
        self.hand: Callable[[float], np.ndarray] | None = None
        """Optional force profile t -> force on the tool tip, world frame [N] (a person's hand)."""
        self.body_push: BodyPush | None = None
        """Optional push on a link (a person leaning on the elbow)."""
        self.environment: SpringDamperEnvironment | None = None
        """Optional environment of seed 004 eq. (9) at the tool tip."""
        self.environment_force = 0.0
        """|f| of the environment on the tip at the last physics step [N] (ground truth)."""
        self.reset(q0)

    def reset(self, q0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        if self.environment is not None:
            self.environment.reset()
        self.data.qpos[: self.nv_arm] = q0
        mujoco.mj_forward(self.model, self.data)
        self._remember_sensor_state()

    @property
    def time(self) -> float:
        return float(self.data.time)

    def apply_external_forces(self) -> None:
        """Write the external forces of the current instant into MuJoCo's ``xfrc_applied``, as
        :meth:`step_torque` and :meth:`step_servo` do before every physics step.

        The hand's force acts at the tool tip, the body push's at its point on its link: each as
        xfrc_applied (force, torque about the body's CoM), which MuJoCo's F/T sensor sees for the
        hand (qfrc_applied would bypass it) and does not see for a push on a link before it. With a
        :class:`SpringDamperEnvironment` this also advances the environment by one physics step
        (its force is part of the tip's). Call ``mujoco.mj_forward`` afterwards to see their
        generalized force in ``data.qfrc_smooth``.
        """
        if self.hand is not None or self.environment is not None:
            tip = self.data.site_xpos[self._site_tip]
            force = np.zeros(3) if self.hand is None else np.asarray(self.hand(self.time), dtype=float)
            if self.environment is not None:
                force = force - self.environment.into * self._environment_push(tip)
            self._apply_point_force(self._tool_body, tip, force)
        if self.body_push is not None:
            body = self.model.body(self.body_push.body).id
            self._apply_point_force(body, self.body_push_point(), np.asarray(self.body_push.force_world(self.time), dtype=float))

    def _environment_push(self, tip: np.ndarray) -> float:
        env = self.environment
        depth = float(env.into @ (tip - env.face))
        rate = float(env.into @ (self.data.site_xmat[self._site_tip].reshape(3, 3) @ self.tool_tip_twist()[:3]))
        self.environment_force = env.step(depth, rate, self.physics_period)
        return self.environment_force

    def _apply_point_force(self, body: int, point_world: np.ndarray, force_world: np.ndarray) -> None:
        self.data.xfrc_applied[body, :3] = force_world
        self.data.xfrc_applied[body, 3:] = cross3(point_world - self.data.xipos[body], force_world)

    def body_push_point(self) -> np.ndarray:
        """Where the body push acts now, world frame [m]."""
        body = self.model.body(self.body_push.body).id
        return self.data.xpos[body] + self.data.xmat[body].reshape(3, 3) @ self.body_push.point_body

    def step_torque(self, torque: np.ndarray, period: float) -> None:
        """Hold joint torques for ``period`` seconds, clipped to the motors' range (``data.ctrl`` is what they apply)."""
        ctrl = self.data.ctrl
        np.maximum(torque, self.torque_lower, out=ctrl)  # the clip as two ufuncs (np.clip costs more on six entries)
        np.minimum(ctrl, self.torque_upper, out=ctrl)
        if period != self._substeps[0]:
            self._substeps = (period, physics_substeps(period, self.physics_period))
        substeps = self._substeps[1]
        for substep in range(substeps):
            self.apply_external_forces()
            if substep == substeps - 1:  # the state the F/T reading of this step belongs to
                self._remember_sensor_state()
            mujoco.mj_step(self.model, self.data)

    def _remember_sensor_state(self) -> None:
        """q, q̇ at which the coming step evaluates its sensors and accelerations: after mj_step,
        qpos/qvel have moved on by one step while sensordata, qacc and site poses have not."""
        self._sensor_q = self._qpos.copy()
        self._sensor_dq = self._qvel.copy()

    def step_servo(
        self,
        position_ref: np.ndarray,
        velocity_ref: np.ndarray,
        period: float,
        accel_ref: np.ndarray | None = None,
        *,
        feedforward: np.ndarray | None = None,
    ) -> None:
        """Run the embedded joint servo (as UR's servoj) for ``period`` seconds.

        ``position_ref``, ``velocity_ref``, ``accel_ref`` (q_e, q̇_e, q̈_e) are the target for the end of the
        period, as servoj's q is reached at the end of its time t. Over the period the servo tracks the
        target's own trajectory, back-interpolated at constant acceleration: with r the time left to the
        period's end, q_ref = q_e − q̇_e r + ½ q̈_e r², q̇_ref = q̇_e − q̈_e r, q̈_ref = q̈_e (a target held
        over the whole period instead put the joints 0.6–0.75 of a period ahead of a ramp). Inside, at
        every physics step: τ = M(q)(q̈_ref + K_d (q̇_ref − q̇) + K_p (q_ref − q)) + b(q, q̇) + D q̇
        (+ ``feedforward``), with MuJoCo's own M and bias: a critically damped joint loop at
        ``servo_frequency``, clipped to the motors' range (``data.ctrl`` is what they apply). A
        controller reaches the arm only through it.
        """
        accel_ref = np.zeros(self.nv_arm) if accel_ref is None else accel_ref
        n = self.nv_arm
        substeps = physics_substeps(period, self.physics_period)
        for substep in range(substeps):
            mujoco.mj_step1(self.model, self.data)  # M and the bias at the current state
            q, dq = self.data.qpos[:n], self.data.qvel[:n]
            mujoco.mj_fullM(self.model, self.data, self._mass)
            left = (substeps - substep) * self.physics_period  # r: from this physics step's state to the period's end
            velocity = velocity_ref - left * accel_ref
            position = position_ref - left * (velocity_ref - 0.5 * left * accel_ref)
            accel = accel_ref + self._servo_kd * (velocity - dq) + self._servo_kp * (position - q)
            self.data.ctrl[:] = self._mass[:n, :n] @ accel + self.data.qfrc_bias[:n] + self._damping * dq
            if feedforward is not None:
                self.data.ctrl[:] += feedforward
            np.clip(self.data.ctrl, self.torque_lower, self.torque_upper, out=self.data.ctrl)
            self.apply_external_forces()
            self._remember_sensor_state()
            mujoco.mj_step2(self.model, self.data)

    def servo_bias_torque(self) -> np.ndarray:
        """b(q, q̇) + D q̇ at the current state: what the servo adds to M a (MuJoCo's own model)."""
        mujoco.mj_step1(self.model, self.data)  # position and velocity stages only; no time step
        n = self.nv_arm
        return self.data.qfrc_bias[:n] + self._damping * self.data.qvel[:n]

    def load_torque(self) -> np.ndarray:
        """τ − (M q̈ + b + D q̇) of the last physics step: the part of the applied torque that
        balanced loads outside the arm's own dynamics (a hand, a payload), not what accelerated it [N·m]."""
        mujoco.mj_step1(self.model, self.data)
        mujoco.mj_fullM(self.model, self.data, self._mass)
        n = self.nv_arm
        return self.data.ctrl[:n] - self._mass[:n, :n] @ self.data.qacc[:n] - self.data.qfrc_bias[:n] - self._damping * self.data.qvel[:n]

    def state(self) -> ArmState:
        """Joint state and the F/T wrench at the tool tip (tool gravity compensated)."""
        return ArmState(self._qpos.copy(), self._qvel.copy(), self.wrench_ext_tool(), self._qacc.copy())

    def wrench_ext_tool(self) -> np.ndarray:
        """Environment's wrench on the tool, about the tip, tip frame, from the F/T sensor (see
        :class:`~sims.plants.ft_sensor.ForceTorqueSensor`). The reading, the acceleration and the
        orientation all belong to the state at which the last physics step evaluated them (half a
        millisecond old, like a sensor's latency); the compensation uses that same state."""
        sample = self.sensor_frame_sample()
        return TOOL_SENSOR.wrench_at_tip(sample.wrench_sensor, sample.twist_sensor, sample.accel_sensor, sample.R_world_sensor, self._gravity)

    def sensor_frame_sample(self) -> SensorFrameSample:
        """The F/T sensor's ideal reading and its frame's motion and attitude, all at the state the last
        physics step evaluated them (what a real sensor with an IMU or the arm's kinematics gives)."""
        kin, kin_data, fid = self._kinematics.pinocchio, self._kinematics_data, self._kinematics.ft_frame_id
        pin.forwardKinematics(kin, kin_data, self._sensor_q, self._sensor_dq, self._qacc)
        return SensorFrameSample(
            self._ft_reading.copy(),
            pin.getFrameVelocity(kin, kin_data, fid, pin.LOCAL).vector,
            pin.getFrameAcceleration(kin, kin_data, fid, pin.LOCAL).vector,
            self._R_world_ft.copy(),
        )

    def contact_force_world(self) -> np.ndarray:
        """Ground truth: total contact force on the tool tip, world frame [N]."""
        return contact_force_on_geom(self.model, self.data, self._tip_geom)

    def tool_tip_twist(self) -> np.ndarray:
        """Ground-truth body twist (v, ω) of the tool tip, tip frame, from MuJoCo (which gives (ω, v))."""
        rotation_first = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._site_tip, rotation_first, 1)
        return np.concatenate((rotation_first[3:], rotation_first[:3]))

    def tool_tip_pose(self) -> pin.SE3:
        """Ground-truth pose of the tool tip from MuJoCo."""
        return pin.SE3(self.data.site_xmat[self._site_tip].reshape(3, 3).copy(), self.data.site_xpos[self._site_tip].copy())
