"""The MuJoCo hexarotor: scenes (open air, a wall, wind), the plant and its F/T sensor.

The plant applies linear aerodynamic drag −c_d v (world frame, at the centre of mass) and an
optional wind force profile; rotor thrusts follow their commands through MuJoCo's first-order
actuator filter (30 ms). A wall is a plate of :mod:`sims.plants.surfaces` facing the vehicle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from interaction.spatial import cross3, quaternion_wxyz
from platforms.hexarotor.model import HEXAROTOR_MJCF
from sims.plants.ft_sensor import ForceTorqueSensor, SensorFrameSample
from sims.plants.mujoco_tools import contact_force_on_geom, force_torque_slice, physics_substeps
from sims.plants.surfaces import Surface, add_surface

PROBE_SENSOR = ForceTorqueSensor(
    # The MJCF's probe body plus its tip ball (5 g at 0.40 m; a sphere's spin does not load the probe).
    tool_inertia=pin.Inertia(0.1, np.array((0.2, 0.0, 0.0)), np.diag((1e-5, 1.4e-3, 1.4e-3))) + pin.Inertia(0.005, np.array((0.4, 0.0, 0.0)), np.zeros((3, 3))),
    T_sensor_tip=pin.SE3(pin.rpy.rpyToMatrix(0.0, np.pi / 2, 0.0), np.array((0.41, 0.0, 0.0))),
)
DRAG = 0.3  # linear drag coefficient [N·s/m]


def wall(x: float = 2.0, *, height: float = 1.5, stiffness: float = 5000.0, friction: float = 0.3, contact_timeconst: float = 0.01) -> Surface:
    """A vertical wall at ``x`` [m] facing −x (the vehicle approaches from x < ``x``)."""
    return Surface("wall", (x, 0.0, height), (-1.0, 0.0, 0.0), stiffness, None, contact_timeconst, friction, extent=1.0)


def build_hexarotor_model(surface: Surface | None = None, *, timestep: float = 0.001) -> mujoco.MjModel:
    """Compile the hexarotor with a floor at z = 0 (for the landing gear) and an optional wall."""
    spec = mujoco.MjSpec.from_file(str(HEXAROTOR_MJCF))
    spec.option.timestep = timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # the pyramidal cone chattered in sliding contact
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.1], contype=2, conaffinity=2, friction=[0.8, 0.005, 0.0001], solref=[0.02, 1.0])
    if surface is not None:
        add_surface(spec, surface, timestep)
    return spec.compile()


@dataclass(frozen=True, slots=True)
class VehicleState:
    """Measured state: pose, body twist (v, ω) and spatial acceleration in the body frame, the F/T
    wrench at the probe tip (tip frame), and the rotors' actual thrusts."""

    T_world_body: pin.SE3
    twist_body: np.ndarray
    accel_body: np.ndarray
    wrench_ext_tool: np.ndarray
    thrusts: np.ndarray


class HexSim:
    """The simulated vehicle: thrust commands in, state out."""

    def __init__(self, model: mujoco.MjModel, T_world_body: pin.SE3, *, drag: float = DRAG) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.physics_period = float(model.opt.timestep)
        self.drag = float(drag)
        self._body = model.body("airframe").id
        self._probe = model.body("probe").id
        self._tip_site = model.site("probe_tip").id
        self._ft_site = model.site("ft_site").id
        self._tip_geom = model.geom("probe_tip_geom").id
        self._ft_slice = force_torque_slice(model)
        self._motion_to_ft = pin.SE3(np.eye(3), model.body_pos[self._probe].copy()).inverse().action  # a body twist → the F/T frame's (6 × 6)
        self.wind: Callable[[float], np.ndarray] | None = None
        """Optional wind force profile t -> force at the CoM, world frame [N]."""
        self.hand: Callable[[float], np.ndarray] | None = None
        """Optional push t -> force on the probe tip, world frame [N] (a person's hand)."""
        self.failed_rotors: set[int] = set()
        """Rotors that produce no thrust whatever they are commanded (a failure)."""
        self._floor = model.geom("floor").id
        self._rotation = np.empty(9)
        self._gravity = model.opt.gravity.copy()
        self.reset(T_world_body)

    def reset(self, T_world_body: pin.SE3, thrusts: np.ndarray | None = None) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:3] = T_world_body.translation
        self.data.qpos[3:7] = quaternion_wxyz(T_world_body.rotation)
        if thrusts is not None:
            self.data.act[:6] = thrusts
            self.data.ctrl[:6] = thrusts
        mujoco.mj_forward(self.model, self.data)
        self._sensor_twist = self._twist_body()

    @property
    def time(self) -> float:
        return float(self.data.time)

    def step(self, thrusts: np.ndarray, period: float) -> None:
        """Hold rotor thrust commands for ``period`` seconds (clipped to [0, f_max] by MuJoCo)."""
        thrusts = np.array(thrusts, dtype=float)
        for rotor in self.failed_rotors:
            thrusts[rotor] = 0.0
            self.data.act[rotor] = 0.0
        self.data.ctrl[:6] = thrusts
        substeps = physics_substeps(period, self.physics_period)
        for substep in range(substeps):
            force = self.data.qvel[:3] * -self.drag
            if self.wind is not None:
                force = force + np.asarray(self.wind(self.time))
            self.data.xfrc_applied[self._body, :3] = force
            if self.hand is not None:
                push = np.asarray(self.hand(self.time), dtype=float)
                self.data.xfrc_applied[self._probe, :3] = push
                self.data.xfrc_applied[self._probe, 3:] = cross3(self.data.site_xpos[self._tip_site] - self.data.xipos[self._probe], push)
            if substep == substeps - 1:  # the state the F/T reading of this step belongs to
                self._sensor_twist = self._twist_body()
            mujoco.mj_step(self.model, self.data)

    @property
    def T_world_body(self) -> pin.SE3:
        mujoco.mju_quat2Mat(self._rotation, self.data.qpos[3:7])  # MuJoCo's (w, x, y, z) order
        return pin.SE3(self._rotation.reshape(3, 3), self.data.qpos[:3].copy())

    def _twist_body(self) -> np.ndarray:
        """Body twist (v, ω) from MuJoCo's free joint (linear velocity in world, angular in body)."""
        R = self.data.xmat[self._body].reshape(3, 3)
        return np.concatenate((R.T.dot(self.data.qvel[:3]), self.data.qvel[3:6]))

    def state(self) -> VehicleState:
        """Pose, body twist and the F/T wrench at the probe tip (probe gravity/inertia compensated).

        The F/T reading, the acceleration and the orientation they are compensated with belong to
        the state at which the last physics step evaluated them (one step old, like a sensor's
        latency); the pose and twist returned are the current ones.
        """
        T = self.T_world_body
        twist_body = np.concatenate((T.rotation.T.dot(self.data.qvel[:3]), self.data.qvel[3:6]))
        R_sensed, accel_body, twist_ft, accel_ft = self._sensed_motion()
        wrench = PROBE_SENSOR.wrench_at_tip(self.data.sensordata[self._ft_slice], twist_ft, accel_ft, R_sensed, self._gravity)
        return VehicleState(T, twist_body, accel_body, wrench, self.data.act[:6].copy())

    def _sensed_motion(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """R_world_body, the body's spatial acceleration, and the sensor frame's twist and
        acceleration, at the state the last physics step evaluated the F/T reading."""
        R_sensed = self.data.xmat[self._body].reshape(3, 3)
        twist_sensed = self._sensor_twist
        # MuJoCo free joint: linear acceleration in world, angular in body; the body's spatial
        # acceleration (LOCAL) is (Rᵀ p̈ − ω × Rᵀ ṗ, ω̇).
        accel_body = np.concatenate((R_sensed.T.dot(self.data.qacc[:3]) - cross3(twist_sensed[3:], twist_sensed[:3]), self.data.qacc[3:6]))
        return R_sensed, accel_body, self._motion_to_ft.dot(twist_sensed), self._motion_to_ft.dot(accel_body)

    def sensor_frame_sample(self) -> SensorFrameSample:
        """The probe sensor's ideal reading and its frame's motion and attitude (the sensor frame's
        axes are the body's), at the state the last physics step evaluated them."""
        R_sensed, _, twist_ft, accel_ft = self._sensed_motion()
        return SensorFrameSample(self.data.sensordata[self._ft_slice].copy(), twist_ft, accel_ft, R_sensed.copy())

    def actuator_wrench_body(self) -> np.ndarray:
        """Ground truth: the wrench (f, τ) the rotors applied on the last physics step, body frame,
        about the body origin: MuJoCo's actuator forces through their moment arms (``qfrc_actuator``
        on the free joint: force in world, torque in body, made body here with that step's pose)."""
        R = self.data.xmat[self._body].reshape(3, 3)
        generalized = self.data.qfrc_actuator[:6]
        return np.concatenate((R.T.dot(generalized[:3]), generalized[3:6]))

    def actuator_thrusts(self) -> np.ndarray:
        """Ground truth: the rotor thrusts MuJoCo applied on the last physics step [N]."""
        return self.data.actuator_force[:6].copy()

    def contact_force_world(self) -> np.ndarray:
        """Ground truth: total contact force on the probe tip, world frame [N]."""
        return contact_force_on_geom(self.model, self.data, self._tip_geom)

    def on_floor(self) -> bool:
        """True while a landing-gear sphere touches the floor."""
        ncon = self.data.ncon  # iterating MuJoCo's contact list ends on an IndexError, 90 µs in flight (none to walk)
        return ncon > 0 and bool(np.any(self.data.contact.geom[:ncon] == self._floor))

    def tip_pose(self) -> pin.SE3:
        return pin.SE3(self.data.site_xmat[self._tip_site].reshape(3, 3).copy(), self.data.site_xpos[self._tip_site].copy())


def vehicle_on_ground(scene: str = "open", xy=(0.0, 0.0), *, timestep: float = 0.001, plant: Callable[[mujoco.MjModel, pin.SE3], HexSim] = HexSim) -> HexSim:
    """The vehicle at rest on its landing gear at world ``xy``, rotors off, sim time 0: where the
    MAVLink stand-in and the SITL bridges start. ``scene`` is "open" or "wall" (:func:`wall`);
    ``plant`` builds the sim from the model and the start pose (a HexSim or one of its kind)."""
    if scene not in ("open", "wall"):
        raise ValueError(f"scene must be 'open' or 'wall', got {scene!r}")
    sim = plant(build_hexarotor_model(wall() if scene == "wall" else None, timestep=timestep), pin.SE3(np.eye(3), np.array((xy[0], xy[1], 0.3))))
    for _ in range(round(1.0 / timestep)):  # one second to come to rest
        sim.step(np.zeros(6), timestep)
    sim.data.time = 0.0
    return sim

