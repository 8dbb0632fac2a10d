"""The MuJoCo arm: scenes (free space, table, board), the plant, its F/T sensor, servo and hand.

Scenes are built from code on top of ``models/ur5e.xml`` with ``mujoco.MjSpec``, so a test can
choose the environment's stiffness. The table top and the board are plates on a slide joint along
their normal with spring stiffness K_env and damping (the environment spring of seed 001), under
gravity compensation; the tool tip meets them through a stiff contact (time constant 2 ms,
impedance 0.99; the plate's contact parameters take priority over the tip's), so the
environment compliance is K_env and not a by-product of the contact solver. ``stiffness=math.inf`` welds the plate instead (a rigid surface, contact compliance only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError
from platforms.arm.model import ARM_MJCF, ArmModel, ArmState

TOOL_INERTIA_FT = pin.Inertia(0.2, np.array((0.0, 0.0, 0.03)), np.diag((1e-4, 1e-4, 5e-5)))
"""The tool's spatial inertia about the F/T site, in its frame (the MJCF's tool body)."""
TIP_IN_FT = pin.SE3(np.eye(3), np.array((0.0, 0.0, 0.06)))  # tool tip in the F/T site frame


@dataclass(frozen=True)
class Surface:
    """A plate the tool can touch.

    Attributes:
        kind: "table" (horizontal, normal +z) or "board" (vertical, normal ±x).
        face: a point of the contact face, world frame [m].
        normal: unit outward normal of the face, world frame.
        stiffness: K_env of the plate's mounting spring along the normal [N/m]; inf: rigid.
        damping: damping of the mounting [N·s/m]; None: critical for the plate's mass.
        mass: the plate's mass [kg].
        contact_timeconst: solref time constant of the tip contact [s] (≥ 2 physics steps).
        friction: sliding friction coefficient of the tip contact.
    """

    kind: str
    face: tuple[float, float, float]
    normal: tuple[float, float, float]
    stiffness: float = 5000.0
    damping: float | None = None
    contact_timeconst: float = 0.002
    friction: float = 0.2
    mass: float = 2.0

    @property
    def mount_damping(self) -> float:
        return 2.0 * math.sqrt(self.stiffness * self.mass) if self.damping is None else self.damping


def table(height: float = 0.35, *, stiffness: float = 5000.0, damping: float | None = None, friction: float = 0.2, contact_timeconst: float = 0.002) -> Surface:
    """A horizontal table top at ``height`` [m] under the arm's home tool position."""
    return Surface("table", (-0.49, -0.13, height), (0.0, 0.0, 1.0), stiffness, damping, contact_timeconst, friction)


def board(x: float = -0.75, *, stiffness: float = 5000.0, damping: float | None = None, friction: float = 0.0, contact_timeconst: float = 0.002) -> Surface:
    """A vertical board facing the arm (normal +x) at ``x`` [m]; frictionless by default (the eraser of seed 002)."""
    return Surface("board", (x, -0.13, 0.45), (1.0, 0.0, 0.0), stiffness, damping, contact_timeconst, friction)


def build_arm_model(surface: Surface | None = None, *, timestep: float = 0.0005) -> mujoco.MjModel:
    """Compile the arm with an optional surface, from code."""
    spec = mujoco.MjSpec.from_file(str(ARM_MJCF))
    spec.option.timestep = timestep
    if surface is not None:
        if surface.contact_timeconst < 2 * timestep:
            raise ConfigurationError(f"contact_timeconst {surface.contact_timeconst} s must be at least two physics steps ({2 * timestep} s)")
        normal = np.array(surface.normal, dtype=float)
        thickness = 0.02
        plate = spec.worldbody.add_body(name="plate", pos=list(np.array(surface.face) - thickness * normal), gravcomp=1.0)
        plate.explicitinertial = True
        plate.mass = surface.mass
        plate.inertia = [1e-3, 1e-3, 1e-3]
        if math.isfinite(surface.stiffness):
            plate.add_joint(name="plate_normal", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(normal), stiffness=surface.stiffness, damping=surface.mount_damping)
        half = [0.3, 0.3, thickness] if surface.kind == "table" else [thickness, 0.3, 0.3]
        plate.add_geom(
            name="plate_geom",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            contype=1,
            conaffinity=1,
            friction=[surface.friction, 0.005, 0.0001],
            condim=3 if surface.friction > 0 else 1,  # frictionless: a normal-only contact
            priority=1,  # the plate's friction governs its contacts (MuJoCo would take the max)
            solref=[surface.contact_timeconst, 1.0],
            solimp=[0.99, 0.99, 0.001, 0.5, 2.0],
            rgba=[0.6, 0.5, 0.4, 1.0],
        )
    return spec.compile()


class ArmSim:
    """The simulated arm behind its two interfaces: joint torques, or the embedded servo.

    Args:
        model: a compiled scene (:func:`build_arm_model`).
        q0: initial joint positions [rad].
        servo_frequency: natural frequency of the embedded joint servo [Hz] (critically damped).
    """

    def __init__(self, model: mujoco.MjModel, q0: np.ndarray, *, servo_frequency: float = 25.0) -> None:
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
        force_adr, torque_adr = model.sensor("ft_force").adr[0], model.sensor("ft_torque").adr[0]
        if torque_adr != force_adr + 3:
            raise ConfigurationError("the MJCF must declare the ft_torque sensor right after ft_force")
        self._ft_slice = slice(force_adr, force_adr + 6)
        self._kinematics = ArmModel.load()  # for the F/T driver's inertial compensation
        self._kinematics_data = self._kinematics.pinocchio.createData()
        self.hand: Callable[[float], np.ndarray] | None = None
        """Optional force profile t -> force on the tool tip, world frame [N] (a person's hand)."""
        self.reset(q0)

    def reset(self, q0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: self.nv_arm] = q0
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def _substeps(self, period: float) -> int:
        n = round(period / self.physics_period)
        if n < 1 or abs(n * self.physics_period - period) > 1e-9:
            raise ConfigurationError(f"control period {period} s must be a whole multiple of the physics step {self.physics_period} s")
        return n

    def _apply_hand(self) -> None:
        """The hand's force acts at the tool tip: as xfrc_applied (force, torque about the tool CoM),
        which MuJoCo's F/T sensor sees (qfrc_applied would bypass it)."""
        if self.hand is None:
            return
        force = np.asarray(self.hand(self.time), dtype=float)
        lever = self.data.site_xpos[self._site_tip] - self.data.xipos[self._tool_body]
        self.data.xfrc_applied[self._tool_body, :3] = force
        self.data.xfrc_applied[self._tool_body, 3:] = np.cross(lever, force)

    def step_torque(self, torque: np.ndarray, period: float) -> None:
        """Hold joint torques for ``period`` seconds (clipped by the motors' ctrlrange)."""
        for _ in range(self._substeps(period)):
            self.data.ctrl[:] = torque
            self._apply_hand()
            mujoco.mj_step(self.model, self.data)

    def step_servo(self, position_ref: np.ndarray, velocity_ref: np.ndarray, period: float, accel_ref: np.ndarray | None = None) -> None:
        """Run the embedded joint servo (as UR's servoj) for ``period`` seconds.

        Inside, at every physics step: τ = M(q)(q̈_ref + K_d (q̇_ref − q̇) + K_p (q_ref − q)) + b(q, q̇)
        + D q̇, with MuJoCo's own M and bias: a critically damped joint loop at
        ``servo_frequency``, clipped by the motors. A controller reaches the arm only through it.
        """
        accel_ref = np.zeros(self.nv_arm) if accel_ref is None else accel_ref
        n = self.nv_arm
        for _ in range(self._substeps(period)):
            q, dq = self.data.qpos[:n], self.data.qvel[:n]
            mujoco.mj_fullM(self.model, self.data, self._mass)
            accel = accel_ref + self._servo_kd * (velocity_ref - dq) + self._servo_kp * (position_ref - q)
            self.data.ctrl[:] = self._mass[:n, :n] @ accel + self.data.qfrc_bias[:n] + self._damping * dq
            self._apply_hand()
            mujoco.mj_step(self.model, self.data)

    def state(self) -> ArmState:
        """Joint state and the F/T wrench at the tool tip (tool gravity compensated)."""
        n = self.nv_arm
        return ArmState(self.data.qpos[:n].copy(), self.data.qvel[:n].copy(), self.wrench_ext_tool(), self.data.qacc[:n].copy())

    def wrench_ext_tool(self) -> np.ndarray:
        """Environment's wrench on the tool, about the tip, tip frame, from the F/T sensor.

        The sensor reports the wrench W_s the flange exerts on the tool at ``ft_site``. The F/T
        driver compensates the tool's gravity and inertia (as IMU-equipped sensors do), with the
        tool's Newton–Euler equation at the sensor frame, gravity entering as an acceleration:
        W_ext = I (a − a_g) + v ×* (I v) − W_s, a_g = (Rᵀ g, 0), the acceleration taken from the
        last physics step; then it moves the wrench to the tip.
        """
        n = self.nv_arm
        kin, kin_data, fid = self._kinematics.pinocchio, self._kinematics_data, self._kinematics.ft_frame_id
        pin.forwardKinematics(kin, kin_data, self.data.qpos[:n], self.data.qvel[:n], self.data.qacc[:n])
        twist = pin.getFrameVelocity(kin, kin_data, fid, pin.LOCAL)
        accel = pin.getFrameAcceleration(kin, kin_data, fid, pin.LOCAL)
        R = self.data.site_xmat[self._site_ft].reshape(3, 3)
        accel_gravity = pin.Motion(R.T @ self.model.opt.gravity, np.zeros(3))
        tool_wrench = TOOL_INERTIA_FT * (accel - accel_gravity) + twist.cross(TOOL_INERTIA_FT * twist)
        return TIP_IN_FT.actInv(tool_wrench - pin.Force(self.data.sensordata[self._ft_slice])).vector

    def contact_force_world(self) -> np.ndarray:
        """Ground truth: total contact force on the tool tip geom, world frame [N]."""
        total = np.zeros(3)
        wrench = np.zeros(6)
        for i in range(self.data.ncon):
            contact = self.data.contact[i]
            if self._tip_geom not in (contact.geom1, contact.geom2):
                continue
            mujoco.mj_contactForce(self.model, self.data, i, wrench)
            force_world = contact.frame.reshape(3, 3).T @ wrench[:3]  # on geom2, from geom1
            total += force_world if contact.geom2 == self._tip_geom else -force_world
        return total

    def tool_tip_pose(self) -> pin.SE3:
        """Ground-truth pose of the tool tip from MuJoCo."""
        return pin.SE3(self.data.site_xmat[self._site_tip].reshape(3, 3).copy(), self.data.site_xpos[self._site_tip].copy())
