"""Recordings' 3-D scenes (sims.plants.scene_recording), read back with rerun's own reader.

The quick tests log a MuJoCo state directly and compare what the file holds with MuJoCo's own
poses and forces (and the joint torques with Pinocchio's kinematics); the slow ones run `interact
run ... --record` and check the scene, the arrows, the blueprint and the file's size at the stated
rate. The live ones stream to a real rerun gRPC relay (the wheel's ``rerun --serve-grpc --save``) on
a free loopback port and read back what arrived: `interact run --connect`, a plant server's and the
stand-in vehicle's ``--rerun``.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sims.plants.scene_recording import FORCE_SCALE, PLANE_EXTENT, SCENE_RATE_HZ, TORQUE_SCALE, SceneRecording, decimation
from sims.tooling.ports import free_port
from sims.tooling.processes import child_process
from sims.tooling.recording import LiveViewer, Recorder


def read_back(path: Path) -> dict[str, list[dict]]:
    """Every row of the recording, by entity path: {component: value, "t": seconds or None (static)}."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    rows: dict[str, list[dict]] = defaultdict(list)
    for chunk in RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        names = [name for name in batch.schema.names if ":" in name]
        times = batch.column("sim_time").cast(pa.int64()).to_pylist() if "sim_time" in batch.schema.names else [None] * batch.num_rows
        columns = {name: batch.column(name).to_pylist() for name in names}
        for i, t in enumerate(times):
            rows[chunk.entity_path].append({"t": None if t is None else t * 1e-9, **{name: columns[name][i] for name in names}})
    return rows


def pose(row: dict) -> tuple[np.ndarray, np.ndarray]:
    """(translation, rotation matrix) of a row's Transform3D."""
    x, y, z, w = row["Transform3D:quaternion"][0]
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.array((w, x, y, z)))
    return np.array(row["Transform3D:translation"][0]), R.reshape(3, 3)


def scene_of(model: mujoco.MjModel, data: mujoco.MjData, path: Path, robot: str) -> dict[str, list[dict]]:
    recorder = Recorder(path)
    SceneRecording(recorder, model, robot=robot).log_bodies(data)
    recorder.save()
    return read_back(path)


def hexarotor_with_wall():
    from sims.plants.hexarotor import build_hexarotor_model, wall

    return build_hexarotor_model(wall()), "airframe"


def arm():
    from sims.plants.arm import build_arm_model
    from sims.plants.surfaces import table

    return build_arm_model(table()), "base"


@pytest.mark.parametrize("build", [arm, hexarotor_with_wall])
def test_each_geom_and_rotor_disc_sits_where_mujoco_puts_it(build, tmp_path) -> None:
    """Body pose per tick composed with each shape's static pose in its body = MuJoCo's geom_xpos/xmat
    and site_xpos/xmat, at a random configuration (catches quaternion order and frame mistakes)."""
    model, robot = build()
    data = mujoco.MjData(model)
    data.qpos[:] = np.random.default_rng(7).uniform(-1.0, 1.0, model.nq)
    mujoco.mj_normalizeQuat(model, data.qpos)
    mujoco.mj_forward(model, data)
    rows = scene_of(model, data, tmp_path / "scene.rrd", robot)
    shapes = [("geom", i, data.geom_xpos[i], data.geom_xmat[i]) for i in range(model.ngeom)]
    shapes += [("site", i, data.site_xpos[i], data.site_xmat[i]) for i in range(model.nsite) if model.site_type[i] != mujoco.mjtGeom.mjGEOM_SPHERE]
    checked = 0
    for kind, i, position, rotation in shapes:
        item = getattr(model, kind)(i)
        body = model.body(int(item.bodyid[0])).name
        (shape_row,) = rows[f"/world/bodies/{body}/{item.name or f'{kind}{i}'}"]
        p_body_shape, R_body_shape = pose(shape_row)
        if body == "world":
            p_world_body, R_world_body = np.zeros(3), np.eye(3)
        else:
            (body_row,) = rows[f"/world/bodies/{body}"]
            p_world_body, R_world_body = pose(body_row)
        np.testing.assert_allclose(p_world_body + R_world_body @ p_body_shape, position, atol=1e-5)
        np.testing.assert_allclose(R_world_body @ R_body_shape, rotation.reshape(3, 3), atol=1e-5)
        checked += 1
    assert checked == model.ngeom + (6 if robot == "airframe" else 0)


def test_contacts_show_the_floors_push_on_the_robot_and_rotors_their_thrust(tmp_path) -> None:
    """The vehicle at rest on its gear: contact arrows point up at the gear and sum to its weight
    (× FORCE_SCALE); the rotors, off, draw zero arrows at their six sites."""
    from sims.plants.hexarotor import vehicle_on_ground

    sim = vehicle_on_ground()
    rows = scene_of(sim.model, sim.data, tmp_path / "ground.rrd", "airframe")
    (contacts,) = rows["/world/contacts"]
    vectors = np.array(contacts["Arrows3D:vectors"])
    assert len(vectors) >= 3 and np.all(vectors[:, 2] > 0)
    weight = -sim.model.opt.gravity[2] * sim.model.body_subtreemass[sim.model.body("airframe").id]
    np.testing.assert_allclose(vectors.sum(axis=0) / FORCE_SCALE, (0.0, 0.0, weight), atol=0.02 * weight)
    np.testing.assert_allclose(np.array(contacts["Arrows3D:origins"])[:, 2], 0.0, atol=2e-3)
    (rotors,) = rows["/world/actuators"]
    np.testing.assert_allclose(np.array(rotors["Arrows3D:origins"]), sim.data.site_xpos[[sim.model.site(f"rotor{i}").id for i in range(6)]], atol=1e-5)
    np.testing.assert_allclose(np.array(rotors["Arrows3D:vectors"]), 0.0, atol=1e-9)


def test_a_contact_where_the_robot_is_mujocos_geom1_still_shows_the_push_on_the_robot(tmp_path) -> None:
    """The probe's tip ball 3 mm into the wall (MuJoCo lists the sphere first): the arrow pushes the probe back, along −x."""
    import pinocchio as pin

    from sims.plants.hexarotor import HexSim, build_hexarotor_model, wall

    sim = HexSim(build_hexarotor_model(wall(2.0)), pin.SE3(np.eye(3), np.array((2.0 - 0.55 - 0.01 + 0.003, 0.0, 1.5))))
    (contact,) = sim.data.contact[: sim.data.ncon]
    assert sim.model.body_rootid[sim.model.geom_bodyid[contact.geom1]] == sim.model.body("airframe").id
    (arrows,) = scene_of(sim.model, sim.data, tmp_path / "wall.rrd", "airframe")["/world/contacts"]
    ((fx, fy, fz),) = np.array(arrows["Arrows3D:vectors"])
    assert fx < -1.0 * FORCE_SCALE and np.hypot(fy, fz) < 0.01 * abs(fx)


MESH_AND_PLANE = """
<mujoco>
  <asset><mesh name="tetra" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/></asset>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 0.1"/>
    <body name="block"><freejoint/><geom name="tetra" type="mesh" mesh="tetra"/></body>
  </worldbody>
</mujoco>
"""


def test_a_mesh_is_drawn_from_its_vertices_and_an_infinite_plane_is_bounded(tmp_path) -> None:
    model = mujoco.MjModel.from_xml_string(MESH_AND_PLANE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rows = scene_of(model, data, tmp_path / "mesh.rrd", "block")
    (mesh,) = rows["/world/bodies/block/tetra"]
    assert len(mesh["Mesh3D:vertex_positions"]) == 4 and len(mesh["Mesh3D:triangle_indices"]) == 4
    (ground,) = rows["/world/bodies/world/ground"]
    np.testing.assert_allclose(ground["Boxes3D:half_sizes"][0][:2], (PLANE_EXTENT, PLANE_EXTENT))


def test_due_accepts_the_ticks_on_the_stated_rate_only(tmp_path) -> None:
    """Physics time accumulated step by step (0.5 ms), control ticks every 1 ms: 50 recorded ticks per second."""
    scene = SceneRecording(Recorder(tmp_path / "unsaved.rrd"), mujoco.MjModel.from_xml_string(MESH_AND_PLANE), robot="block")
    t, due = 0.0, []
    for _ in range(1000):
        t += 0.0005
        t += 0.0005
        due.append(scene.due(t))
    assert sum(due) == 50 and due[19] and not due[18] and not due[20]


def test_joint_torques_are_arrows_along_the_joint_axes_at_the_joints(tmp_path) -> None:
    """At a random configuration under random motor torques: one arrow per arm joint at the joint's
    origin, along its axis, τ_j × TORQUE_SCALE long, the origins and axes from Pinocchio's kinematics
    of the same MJCF (catches a wrong axis, anchor, sign or scale)."""
    import pinocchio as pin

    from sims.rigs.arm import arm_model

    model, robot = arm()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.5, 1.5, 6)
    torques = rng.uniform(-1.0, 1.0, 6) * model.actuator_ctrlrange[:6, 1]
    data.qpos[:6], data.ctrl[:6] = q, torques
    mujoco.mj_forward(model, data)
    (arrows,) = scene_of(model, data, tmp_path / "torques.rrd", robot)["/world/joint_torques"]
    pinocchio = arm_model().pinocchio
    kinematics = pinocchio.createData()
    pin.computeJointJacobians(pinocchio, kinematics, q)
    axes_world = pin.getJointJacobian(pinocchio, kinematics, pinocchio.njoints - 1, pin.LOCAL_WORLD_ALIGNED)[3:].T
    origins_world = np.array([kinematics.oMi[j].translation for j in range(1, pinocchio.njoints)])
    np.testing.assert_allclose(np.array(arrows["Arrows3D:origins"]), origins_world, atol=1e-6)
    np.testing.assert_allclose(np.array(arrows["Arrows3D:vectors"]), axes_world * torques[:, None] * TORQUE_SCALE, atol=1e-9)
    (legend,) = scene_of(model, data, tmp_path / "legend.rrd", robot)["/world/legend"]
    assert f"{TORQUE_SCALE * 100:g} cm per N·m" in legend["TextDocument:text"][0]


def test_a_spring_damper_environment_is_drawn_as_its_push_on_the_tip_and_its_face(tmp_path) -> None:
    """The arm held at home 5 mm into a mass–spring–damper (seed 004 eq. (9)), 0.1 s in: the "spring"
    arrow at the tip is what MuJoCo's F/T sensor measures there (the environment acts beyond it), up;
    the "spring_face" point is where the face was pushed to, the tip's depth less the contact's
    penetration f_e / k_c (quasi-static)."""
    from platforms.arm.model import HOME
    from sims.plants.arm import ArmSim, SpringDamperEnvironment, build_arm_model
    from sims.rigs.arm import log_arm_scene

    sim = ArmSim(build_arm_model(None), HOME)
    tip = sim.tool_tip_pose().translation.copy()
    down = np.array((0.0, 0.0, -1.0))
    sim.environment = SpringDamperEnvironment(tip - 0.005 * down, down, 0.5, 20.0, 2000.0)  # its face 5 mm above the tip
    for _ in range(100):
        sim.step_servo(HOME, np.zeros(6), 0.001)
    path = tmp_path / "spring.rrd"
    recorder = Recorder(path)
    scene = SceneRecording(recorder, sim.model, robot="base")
    log_arm_scene(scene, sim, None)
    recorder.save()
    rows = read_back(path)
    (push,) = temporal(rows["/world/forces/spring"])
    (measured,) = temporal(rows["/world/forces/ft_measured"])
    (face,) = temporal(rows["/world/points/spring_face"])
    force = np.array(push["Arrows3D:vectors"][0]) / FORCE_SCALE
    assert force[2] > 1.0 and sim.environment.position > 1e-4
    np.testing.assert_allclose(np.array(push["Arrows3D:origins"][0]), sim.tool_tip_pose().translation, atol=1e-12)
    np.testing.assert_allclose(force, np.array(measured["Arrows3D:vectors"][0]) / FORCE_SCALE, atol=1e-6 * force[2])
    tip_depth = float(down @ (sim.tool_tip_pose().translation - sim.environment.face))
    face_depth = float(down @ (np.array(face["Transform3D:translation"][0]) - sim.environment.face))
    np.testing.assert_allclose(tip_depth - face_depth, force[2] / sim.environment.contact_stiffness, rtol=1e-3)  # 1.5e-4 at 0.1 s


def test_the_vehicles_commanded_torque_is_drawn_at_the_body_in_the_world_frame(tmp_path) -> None:
    """log_vehicle_scene on a vehicle yawed 90° and rolled 30°: the commanded torque's arrow sits at the body
    origin and is R_world_body τ_body × TORQUE_SCALE, R from MuJoCo's own xmat."""
    import pinocchio as pin
    from scipy.spatial.transform import Rotation

    from sims.plants.hexarotor import HexSim, build_hexarotor_model
    from sims.rigs.hexarotor import log_vehicle_scene

    rotation = Rotation.from_euler("ZX", (90.0, 30.0), degrees=True).as_matrix()
    sim = HexSim(build_hexarotor_model(None), pin.SE3(rotation, np.array((0.0, 0.0, 1.5))))
    path = tmp_path / "torque.rrd"
    recorder = Recorder(path)
    wrench_body = np.array((1.0, 2.0, 30.0, 0.4, -0.8, 1.2))
    log_vehicle_scene(SceneRecording(recorder, sim.model, robot="airframe"), sim, wrench_body)
    recorder.save()
    (arrow,) = temporal(read_back(path)["/world/torques/commanded"])
    airframe = sim.model.body("airframe").id
    R_world_body = sim.data.xmat[airframe].reshape(3, 3)
    np.testing.assert_allclose(arrow["Arrows3D:origins"][0], sim.data.xpos[airframe], atol=1e-9)
    np.testing.assert_allclose(arrow["Arrows3D:vectors"][0], R_world_body @ wrench_body[3:] * TORQUE_SCALE, atol=1e-9)


@pytest.mark.parametrize(("tick_rate", "every"), [(500.0, 10), (1000.0, 20), (333.0, 7), (30.0, 1), (2000.0, 40)])
def test_a_servers_scene_is_every_nth_tick_nearest_50_hz(tick_rate, every) -> None:
    assert decimation(tick_rate) == every and abs(tick_rate / every - SCENE_RATE_HZ) <= SCENE_RATE_HZ / 2


@pytest.mark.parametrize("rate", [0.0, -500.0, float("nan"), float("inf")])
def test_decimation_refuses_absurd_rates(rate) -> None:
    with pytest.raises(ValueError, match="finite and positive"):
        decimation(rate)
    with pytest.raises(ValueError, match="finite and positive"):
        decimation(500.0, rate)


def test_nothing_is_drawn_without_a_recording() -> None:
    from sims.plants.arm import build_arm_model

    assert SceneRecording.of(Recorder(None), build_arm_model(None), robot="base") is None
    assert SceneRecording.of(None, build_arm_model(None), robot="base") is None


INTERACT = [sys.executable, "-m", "sims.cli"]
FIXED_BYTES = 250_000
"""A recording's fixed part: one chunk per static shape and frame, their schemas, the blueprint (≈160–200 kB measured)."""
BYTES_PER_SECOND = 80_000
"""Per simulated second at 50 Hz with the scalar series (≈38 kB/s measured for arm-admittance, ≈23 kB/s for hex-wall-contact)."""


def recorded_run(tmp_path: Path, name: str, duration: float) -> tuple[Path, dict[str, list[dict]]]:
    path = tmp_path / f"{name}.rrd"
    result = subprocess.run([*INTERACT, "run", name, "--duration", str(duration), "--record", str(path)], capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode in (0, 1), result.stderr  # a short run is incomplete, never a usage error
    return path, read_back(path)


def temporal(rows: list[dict]) -> list[dict]:
    return [row for row in rows if row["t"] is not None]


def blueprint_views(path: Path) -> list[tuple[str, str]]:
    """(class, origin) of every view in the recording's fullest blueprint: a stream sends a new one
    when a series appears, the last (which the viewer makes active) holding every view, and rerun's
    reader lists blueprints in no particular order."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    layouts = []
    for store in reader.blueprints():
        views = []
        for chunk in reader.stream(store=store).to_chunks():
            batch = chunk.to_record_batch()
            if "ViewBlueprint:class_identifier" in batch.schema.names:
                views.append((batch.column("ViewBlueprint:class_identifier").to_pylist()[0][0], batch.column("ViewBlueprint:space_origin").to_pylist()[0][0]))
        layouts.append(views)
    return max(layouts, key=len)


def blueprint_eye(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(position, look target) the blueprint's 3-D view starts its camera at."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        if "EyeControls3D:look_target" in batch.schema.names:
            return np.array(batch.column("EyeControls3D:position").to_pylist()[0][0]), np.array(batch.column("EyeControls3D:look_target").to_pylist()[0][0])
    raise AssertionError("no 3-D camera in the blueprint")


@pytest.mark.slow
@pytest.mark.process
def test_a_configuration_is_drawn_at_its_pose_quaternion_w_first(tmp_path) -> None:
    """log_configuration on a free body: the drawn pose is the one whose qpos (position, quaternion w x y z) was
    given, at a rotation far from the identity (an x y z w slip would draw another rotation)."""
    from interaction.spatial import quaternion_wxyz
    from sims.plants.scene_recording import free_body_model

    model = free_body_model("body", 'type="box" size="0.1 0.05 0.02"')
    T = pin.SE3(pin.exp3(np.array((0.4, -1.1, 0.7))), np.array((0.3, -0.2, 1.5)))
    path = tmp_path / "pose.rrd"
    recorder = Recorder(path)
    SceneRecording(recorder, model, robot="body").log_configuration(mujoco.MjData(model), 0.02, np.r_[T.translation, quaternion_wxyz(T.rotation)])
    recorder.save()
    (row,) = temporal(read_back(path)["/world/bodies/body"])
    translation, rotation = pose(row)
    np.testing.assert_allclose(translation, T.translation, atol=1e-6)
    np.testing.assert_allclose(rotation, T.rotation, atol=1e-6)


def test_a_reference_plant_without_a_model_is_drawn_moving_as_its_closed_form(tmp_path) -> None:
    """core-point-mass's task-dynamics step: the drawn sphere's position along the step force is the
    closed-form step response of 𝔐 ẍ + 𝔅 ẋ + 𝔎 x = f at every recorded tick (50 Hz), the step force
    and the law's force are arrows at it."""
    from interaction import Formulation
    from sims.scenarios.core import POINT_GAINS, STEP_FORCE, point_step_response
    from sims.tooling.identification import SecondOrder

    path = tmp_path / "point.rrd"
    recorder = Recorder(path)
    point_step_response(Formulation.TASK_DYNAMICS, 2.0, recorder)
    recorder.save()
    rows = read_back(path)
    body = temporal(rows["/world/task-dynamics/bodies/point_mass"])
    times, positions = np.array([row["t"] for row in body]), np.array([pose(row)[0] for row in body])
    force = float(np.linalg.norm(STEP_FORCE))
    closed = SecondOrder(POINT_GAINS.inertia[0, 0], POINT_GAINS.damping[0, 0], POINT_GAINS.stiffness[0, 0]).step_trajectory(times, force)
    assert len(body) >= 2.0 * SCENE_RATE_HZ - 1 and np.allclose(np.diff(times), 1.0 / SCENE_RATE_HZ)
    np.testing.assert_allclose(positions @ (STEP_FORCE / force), closed, rtol=0, atol=0.01 * force / POINT_GAINS.stiffness[0, 0])
    np.testing.assert_allclose(positions - np.outer(positions @ STEP_FORCE, STEP_FORCE) / force**2, 0.0, atol=1e-9)  # along the force only
    step = temporal(rows["/world/task-dynamics/forces/step"])[-1]
    np.testing.assert_allclose(step["Arrows3D:vectors"][0], STEP_FORCE * FORCE_SCALE, rtol=1e-6)
    assert temporal(rows["/world/task-dynamics/forces/law"])


def test_a_remote_arm_is_redrawn_from_its_plants_trace(tmp_path) -> None:
    """log_arm_trace_scene: at each recorded tick (50 Hz of the trace's 1 kHz) the tool frame of the links posed
    at the trace's joint positions is Pinocchio's tool pose there (an independent model of the same MJCF), the
    joint torques are the trace's applied ones along the joint axes, the spring pushes back along its axis."""
    from platforms.arm.model import HOME
    from sims.rigs.arm import log_arm_trace_scene, tool_pose
    from sims.rigs.stiff_press import INTO_WORLD

    ticks = 100
    time_s = 1e-3 * np.arange(1, ticks + 1)
    q = HOME + np.outer(np.sin(2 * np.pi * time_s), (0.3, -0.2, 0.25, 0.1, -0.3, 0.4))
    torque = np.outer(np.cos(time_s), (5.0, -4.0, 3.0, 1.0, -1.0, 0.5))
    trace = {"time": time_s, "joint_position": q, "torque": torque, "hand_force": np.zeros((ticks, 3)), "environment_force": 10.0 * time_s}
    path = tmp_path / "remote.rrd"
    recorder = Recorder(path)
    log_arm_trace_scene(recorder, trace, case="remote", spring_into_world=INTO_WORLD)
    recorder.save()
    rows = read_back(path)
    frames = temporal(rows["/world/remote/frames/tool"])
    assert [round(row["t"], 6) for row in frames] == [0.02, 0.04, 0.06, 0.08, 0.1]
    for row in frames:
        k = round(row["t"] * 1e3) - 1
        translation, rotation = pose(row)
        expected = tool_pose(q[k])
        np.testing.assert_allclose(translation, expected.translation, atol=1e-6)
        np.testing.assert_allclose(rotation, expected.rotation, atol=1e-6)
    last = temporal(rows["/world/remote/joint_torques"])[-1]
    np.testing.assert_allclose(np.linalg.norm(last["Arrows3D:vectors"], axis=1), np.abs(torque[-1]) * TORQUE_SCALE, rtol=1e-6)
    spring = temporal(rows["/world/remote/forces/spring"])[-1]
    np.testing.assert_allclose(spring["Arrows3D:vectors"][0], -INTO_WORLD * 1.0 * FORCE_SCALE, rtol=1e-6)


@pytest.mark.slow
def test_arm_admittance_records_the_arm_the_hand_and_the_model_beside_its_plots(tmp_path) -> None:
    """arm-admittance --record: the links, tool and desired frames, the hand's and the F/T's arrows,
    the model's point, the tool's and the model's paths, the scalar series under /arm_admittance, a 3-D view beside the plots;
    50 poses per second, and a file of bounded size."""
    duration = 1.0
    path, rows = recorded_run(tmp_path, "arm-admittance", duration)
    for entity in ("/world/bodies/upper_arm_link/geom2", "/world/bodies/tool/tool_tip_geom", "/world/paths/tool", "/world/paths/model", "/world/legend"):
        assert rows[entity] and rows[entity][0]["t"] is None, entity
    for entity in ("/world/bodies/tool", "/world/frames/tool", "/world/frames/desired", "/world/points/model", "/world/forces/hand", "/world/forces/ft_measured"):
        assert len(temporal(rows[entity])) == round(duration * SCENE_RATE_HZ), entity
    for series in ("tool_offset", "model_offset", "hand_force"):
        assert temporal(rows[f"/arm_admittance/{series}"]), series
    hand = {round(row["t"], 3): np.array(row["Arrows3D:vectors"][0]) / FORCE_SCALE for row in temporal(rows["/world/forces/hand"])}
    measured = {round(row["t"], 3): np.array(row["Arrows3D:vectors"][0]) / FORCE_SCALE for row in temporal(rows["/world/forces/ft_measured"])}
    np.testing.assert_allclose(hand[0.8], (15.0, 0.0, 0.0), atol=1.0)  # hand_guide is on its way to 15 N along x
    np.testing.assert_allclose(measured[0.8], hand[0.8], atol=1.0)  # the F/T sensor reads the hand
    tool = [np.array(row["Transform3D:translation"][0]) for row in temporal(rows["/world/frames/tool"])]
    model = [np.array(row["Transform3D:translation"][0]) for row in temporal(rows["/world/points/model"])]
    assert np.linalg.norm(tool[-1] - tool[0]) > 0.02 and np.max(np.linalg.norm(np.array(tool) - np.array(model), axis=1)) < 0.005
    for name, poses in (("tool", tool), ("model", model)):
        (strip,) = rows[f"/world/paths/{name}"][0]["LineStrips3D:strips"]
        np.testing.assert_allclose(strip, poses, atol=1e-6)  # the whole path, one point per recorded tick
    views = blueprint_views(path)
    assert ("3D", "/world") in views and {origin for kind, origin in views if kind == "TimeSeries"} == {f"/arm_admittance/{s}" for s in ("tool_offset", "model_offset", "hand_force")}
    assert path.stat().st_size < FIXED_BYTES + BYTES_PER_SECOND * duration
    rerun = Path(sys.executable).with_name("rerun")
    if rerun.exists() or shutil.which("rerun"):
        verified = subprocess.run([str(rerun) if rerun.exists() else "rerun", "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120, check=False)
        assert verified.returncode == 0, verified.stderr


@pytest.mark.slow
@pytest.mark.process
def test_hex_wall_contact_records_the_vehicle_the_wall_and_the_contact_force(tmp_path) -> None:
    """hex-wall-contact --record, cut after the touch: the frame, the six rotor discs, the probe, the
    wall; the wall's contact arrow pushes the probe back along −x; rotor, F/T and commanded arrows per tick."""
    path, rows = recorded_run(tmp_path, "hex-wall-contact", 6.5)
    for entity in ("/world/bodies/airframe/geom1", "/world/bodies/probe/geom11", "/world/bodies/tip_ball/probe_tip_geom", "/world/bodies/plate/plate_geom", "/world/bodies/world/floor"):
        assert rows[entity], entity
    assert sum(1 for entity in rows if entity.startswith("/world/bodies/airframe/rotor")) == 6
    assert rows["/world/paths/tool"] and rows["/world/paths/desired"]
    for entity in ("/world/bodies/airframe", "/world/bodies/plate", "/world/frames/tool", "/world/frames/desired", "/world/forces/ft_measured", "/world/forces/commanded", "/world/actuators"):
        assert len(temporal(rows[entity])) >= 6.5 * SCENE_RATE_HZ - 1, entity
    on_wall = [np.array(row["Arrows3D:vectors"]) / FORCE_SCALE for row in temporal(rows["/world/contacts"]) if any(abs(x - 2.0) < 0.01 for x, _, _ in row["Arrows3D:origins"])]
    assert len(on_wall) > 10
    assert np.all(on_wall[-1][:, 0] < -1.0) and np.all(np.abs(on_wall[-1][:, 1:]) < 0.5)  # the wall pushes the probe back
    assert ("3D", "/world") in blueprint_views(path)
    position, look_target = blueprint_eye(path)
    centre = (np.mean((1.0, 1.15, 1.55)), 0.0, 1.5)  # the airframe at the start, the probe 0.15 m and its tip ball 0.55 m ahead
    assert np.linalg.norm(look_target - centre) < 0.01 and 1.5 < np.linalg.norm(position - look_target) < 3.0
    assert path.stat().st_size < FIXED_BYTES + BYTES_PER_SECOND * 6.5
    assert temporal(rows["/hex_wall_contact/normal_force"])


SCENE_SCENARIOS = {
    "arm-force": ("base", "tool"),
    "arm-wipe": ("base", "tool"),
    "arm-fast-tracking": ("base", "tool"),
    "hex-hover-tilted": ("airframe", "probe"),
    "hex-pose-tracking": ("airframe", "probe"),
    "hex-impedance": ("airframe", "probe"),
    "hex-saturation": ("airframe", "probe"),
    "hex-gust": ("airframe", "probe"),
    "hex-admittance": ("airframe", "probe"),
    "hex-rotor-failure": ("airframe", "probe"),
}
"""The other single-run MuJoCo scenarios that record their scene: (root body, the tool's body)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SCENE_SCENARIOS))
def test_single_run_mujoco_scenarios_record_their_scene(name, tmp_path) -> None:
    """`interact run NAME --duration 0.5 --record` (in-process): the robot's bodies, the tool and desired
    frames and the F/T arrow at 50 Hz, beside the scenario's own series."""
    from click.testing import CliRunner

    from sims.cli import main

    path, duration = tmp_path / f"{name}.rrd", 0.5
    result = CliRunner().invoke(main, ["run", name, "--duration", str(duration), "--record", str(path)])
    assert result.exit_code in (0, 1), result.output
    rows = read_back(path)
    root, tool = SCENE_SCENARIOS[name]
    for entity in (f"/world/bodies/{root}", f"/world/bodies/{tool}", "/world/frames/tool", "/world/frames/desired", "/world/forces/ft_measured", "/world/contacts"):
        assert len(temporal(rows[entity])) == round(duration * SCENE_RATE_HZ), entity
    assert any(entity.startswith(f"/{name.replace('-', '_')}/") for entity in rows)
    assert ("3D", "/world") in blueprint_views(path)


@pytest.mark.slow
def test_arm_force_draws_the_tables_push_on_the_tool(tmp_path) -> None:
    """arm-force holds 10 N on the table: at the end the contact arrow under the tip points up, 10 N long."""
    from click.testing import CliRunner

    from sims.cli import main

    path = tmp_path / "arm-force.rrd"
    CliRunner().invoke(main, ["run", "arm-force", "--duration", "1.5", "--record", str(path)])
    last = temporal(read_back(path)["/world/contacts"])[-1]
    total = np.array(last["Arrows3D:vectors"]).sum(axis=0) / FORCE_SCALE
    np.testing.assert_allclose(total, (0.0, 0.0, 10.0), atol=0.3)


@pytest.mark.slow
@pytest.mark.process
def test_the_readme_screenshot_renders_headless(tmp_path) -> None:
    """docs/screenshot.py with MuJoCo's offscreen renderer (EGL): the arm, the hand's red arrow, the green start marker."""
    import os

    from PIL import Image

    script = Path(__file__).resolve().parents[2] / "docs" / "screenshot.py"
    out = tmp_path / "shot.png"
    result = subprocess.run([sys.executable, str(script), str(out)], capture_output=True, text=True, timeout=120, check=False, env={**os.environ, "MUJOCO_GL": "egl"})
    if result.returncode != 0 and ("EGL" in result.stderr or "OpenGL" in result.stderr):
        pytest.skip(f"no offscreen OpenGL here: {result.stderr.strip().splitlines()[-1]}")
    assert result.returncode == 0, result.stderr
    pixels = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert pixels.shape == (640, 960, 3)
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    red = (r > 50) & (r > 1.8 * g) & (r > 1.8 * b)  # the shaded arrow, ≈ (80, 30, 23); the sky is grey-blue
    green = (g > 50) & (g > 1.6 * r) & (g > 1.6 * b)  # the marker, ≈ (31, 96, 45)
    assert red.sum() > 300 and green.sum() > 100


# ---------------------------------------------------------------------------------- live streams


@pytest.fixture
def rerun_relay(tmp_path):
    """A real rerun gRPC relay (the wheel's own binary) on a free loopback port, saving what arrives:
    (the viewer it is, the file it saves to, its process). Stopped at the end."""
    import rerun_cli

    binary = Path(rerun_cli.__file__).with_name("rerun")  # the binary itself: `rerun` in bin/ is a Python wrapper whose child outlives a terminate
    port, saved = free_port(socket.SOCK_STREAM), tmp_path / "arrived.rrd"
    with child_process([str(binary), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port), "--save", str(saved), "--threads", "1"]) as relay:
        viewer = LiveViewer(f"rerun+http://127.0.0.1:{port}/proxy")
        deadline = time.monotonic() + 20.0
        while not viewer.listening(0.2):
            assert relay.poll() is None and time.monotonic() < deadline, "the rerun relay did not start"
            time.sleep(0.05)
        yield viewer, saved, relay


def arrived(saved: Path, entity: str) -> dict[str, list[dict]]:
    """What the relay saved, once ``entity`` is in it and the file has stopped growing (at most 10 s)."""
    size, deadline = -1, time.monotonic() + 10.0
    while time.monotonic() < deadline:
        time.sleep(0.2)
        if saved.exists() and saved.stat().st_size == size and entity in (rows := read_back(saved)):
            return rows
        size = saved.stat().st_size if saved.exists() else -1
    raise AssertionError(f"{entity} did not arrive at the relay within 10 s")


NO_FOOTER = pytest.mark.filterwarnings("ignore:RRD file has no footer")
"""The relay's file has no footer until the relay ends: rerun's reader scans it whole, and says so."""


def test_a_streamed_path_is_its_last_window_redrawn_every_few_poses(tmp_path) -> None:
    """A recorder streaming to a file (a server's --rerun): 600 poses of a frame with a path → the path
    redrawn every PATH_REDRAW_EVERY poses (and once at the end) as its last PATH_WINDOW points (not on
    every pose once the window is full); every pose in the file once, in batches."""
    from sims.tooling.recording import PATH_REDRAW_EVERY, PATH_WINDOW

    path = tmp_path / "streamed.rrd"
    recorder = Recorder(path, incremental=True)
    recorder.log_path_of("world/frame", "world/path", (255, 0, 0))
    translations = np.c_[np.arange(600) * 1e-3, np.zeros(600), np.ones(600)]
    for k, translation in enumerate(translations):
        recorder.log_pose("world/frame", k * 0.02, translation, (0.0, 0.0, 0.0, 1.0))
    recorder.save()
    rows = read_back(path)
    strips = [row["LineStrips3D:strips"][0] for row in rows["/world/path"]]
    assert len(strips) == 600 // PATH_REDRAW_EVERY + 1
    np.testing.assert_allclose(strips[-1], translations[-PATH_WINDOW:])
    poses = sorted(temporal(rows["/world/frame"]), key=lambda row: row["t"])
    np.testing.assert_allclose([row["Transform3D:translation"][0] for row in poses], translations)


def test_spawn_without_a_display_says_so_in_one_line_and_exits_2(monkeypatch) -> None:
    """No DISPLAY / WAYLAND_DISPLAY: one line naming the missing display, exit 2, nothing run."""
    from click.testing import CliRunner

    from sims.cli import main

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = CliRunner().invoke(main, ["run", "core-point-mass", "--spawn"])
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1 and "display" in result.output, result.output


def test_connect_with_no_viewer_listening_says_so_and_exits_2() -> None:
    """--connect to a loopback port nobody listens on: one line, exit 2, before the run (rerun itself would retry 5 s, then drop it all)."""
    from click.testing import CliRunner

    from sims.cli import main

    result = CliRunner().invoke(main, ["run", "core-point-mass", "--connect", str(free_port(socket.SOCK_STREAM))])
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1 and "no rerun viewer listens" in result.output, result.output


def scene_rows(rows: dict[str, list[dict]]) -> dict[str, list[dict]]:
    """The temporal rows of every entity, sorted by time, without rerun's own bookkeeping columns."""
    return {entity: sorted(temporal(entity_rows), key=lambda row: row["t"]) for entity, entity_rows in rows.items() if temporal(entity_rows)}


@pytest.mark.slow
@pytest.mark.process
@pytest.mark.network
@NO_FOOTER
def test_connect_streams_the_same_scene_as_record(rerun_relay, tmp_path) -> None:
    """`interact run arm-admittance --connect ADDR` to a relay: what arrived is what `--record` writes
    for the same run, entity by entity and value by value (bodies, frames, arrows, joint torques,
    series, the paths), and the blueprint lays the 3-D view beside the plots."""
    from click.testing import CliRunner

    from sims.cli import main

    viewer, saved, _ = rerun_relay
    host, port = viewer.address
    streamed = CliRunner().invoke(main, ["run", "arm-admittance", "--duration", "0.3", "--connect", f"{host}:{port}"])
    assert streamed.exit_code in (0, 1) and f"streamed to the rerun viewer at {viewer.url}" in streamed.output, streamed.output
    recorded_path = tmp_path / "recorded.rrd"
    CliRunner().invoke(main, ["run", "arm-admittance", "--duration", "0.3", "--record", str(recorded_path)])
    live, recorded = arrived(saved, "/world/paths/tool"), read_back(recorded_path)
    live_temporal, recorded_temporal = scene_rows(live), scene_rows(recorded)
    assert set(live_temporal) == set(recorded_temporal) and "/world/joint_torques" in live_temporal and "/world/forces/hand" in live_temporal
    for entity, rows in recorded_temporal.items():
        assert [row["t"] for row in live_temporal[entity]] == pytest.approx([row["t"] for row in rows], abs=1e-9), entity
        for component in rows[0]:
            if component != "t" and ":" in component:
                for live_row, row in zip(live_temporal[entity], rows):
                    np.testing.assert_allclose(np.array(live_row[component], dtype=float), np.array(row[component], dtype=float), atol=1e-9, err_msg=f"{entity} {component}")
    assert len(live_temporal["/world/bodies/tool"]) == round(0.3 * SCENE_RATE_HZ)
    statics = {entity for entity, rows in recorded.items() if any(row["t"] is None for row in rows)}
    assert statics <= {entity for entity, rows in live.items() if any(row["t"] is None for row in rows)}
    (recorded_strip,) = [row for row in recorded["/world/paths/tool"] if row["t"] is None][-1]["LineStrips3D:strips"]
    (live_strip,) = [row for row in live["/world/paths/tool"] if row["t"] is None][-1]["LineStrips3D:strips"]
    np.testing.assert_allclose(live_strip, recorded_strip, atol=1e-9)
    views = blueprint_views(saved)
    assert ("3D", "/world") in views and {origin for kind, origin in views if kind == "TimeSeries"} == {f"/arm_admittance/{s}" for s in ("tool_offset", "model_offset", "hand_force")}


@pytest.mark.slow
@pytest.mark.process
@pytest.mark.network
@NO_FOOTER
def test_a_viewer_that_goes_away_ends_the_stream_not_the_run(rerun_relay) -> None:
    """The relay killed mid-stream: logging goes on, save() returns and says why the stream ended;
    what was sent before the kill arrived."""
    viewer, saved, relay = rerun_relay
    recorder = Recorder(None, viewer=viewer)
    for k in range(50):
        recorder.log("run/before", k * 0.02, float(k))
    assert len(temporal(arrived(saved, "/run/before")["/run/before"])) == 50
    relay.kill()
    relay.wait(timeout=5.0)
    for k in range(50, 5000):
        recorder.log("run/after", k * 0.02, float(k))
    recorder.save()
    assert recorder.live_error is not None and "gRPC" in recorder.live_error


def at_times(trace_times: np.ndarray, times: list[float]) -> np.ndarray:
    """The trace's index at each of ``times`` (the same instants: the server logs its scene after a tick's trace)."""
    indices = np.searchsorted(trace_times, np.asarray(times) - 1e-9)
    np.testing.assert_allclose(trace_times[indices], times, atol=1e-9)
    return indices


@pytest.mark.slow
@pytest.mark.network
def test_a_plant_server_with_rerun_file_records_its_bodies_moving(tmp_path) -> None:
    """`interact arm-server --hand push --rerun FILE` (in-process, no controller: the hold yields a
    little to the 15 N push from 0.5 s): the arm's bodies at 50 Hz (every 10th tick at 500 Hz), the
    tool frame where the server's own trace has it, the tool moving after the push, the hand's
    arrow, and joint torques as long as the torques the trace says were applied."""
    from click.testing import CliRunner

    from sims.cli import main

    path, trace_path = tmp_path / "arm-server.rrd", tmp_path / "trace.npz"
    listen = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    result = CliRunner().invoke(main, ["arm-server", "--listen", listen, "--hand", "push", "--duration", "1.0", "--max-wall-time", "30", "--rerun", str(path), "--trace", str(trace_path)])
    assert result.exit_code == 0, result.output
    rows, trace = read_back(path), np.load(trace_path)
    for entity in ("/world/bodies/upper_arm_link", "/world/bodies/tool", "/world/frames/tool", "/world/forces/hand", "/world/forces/ft_measured", "/world/joint_torques"):
        assert len(temporal(rows[entity])) == round(1.0 * SCENE_RATE_HZ), entity
    tool = temporal(rows["/world/frames/tool"])
    ticks = at_times(trace["time"], [row["t"] for row in tool])
    np.testing.assert_array_equal(np.diff(ticks), 10)
    positions = np.array([row["Transform3D:translation"][0] for row in tool])
    np.testing.assert_allclose(positions, trace["tool_position"][ticks], atol=1e-6)
    assert np.linalg.norm(positions[-1] - positions[0]) > 2e-4  # moved under the push: 0.56 mm in 1.5 s measured
    hand = {round(row["t"], 3): np.array(row["Arrows3D:vectors"][0]) / FORCE_SCALE for row in temporal(rows["/world/forces/hand"])}
    np.testing.assert_allclose(hand[0.802], (0.0, 15.0, 0.0), atol=1e-9)
    torques = temporal(rows["/world/joint_torques"])
    lengths = np.array([np.linalg.norm(row["Arrows3D:vectors"], axis=1) for row in torques]) / TORQUE_SCALE
    np.testing.assert_allclose(lengths, np.abs(trace["torque"][at_times(trace["time"], [row["t"] for row in torques])]), atol=1e-6)
    assert "/world/legend" in rows and ("3D", "/world") in blueprint_views(path)


@pytest.mark.slow
def test_the_stand_in_vehicle_with_rerun_file_records_its_scene(tmp_path) -> None:
    """`interact vehicle --max-sim-time 0.5 --rerun FILE` (in-process, no GCS: it stands disarmed on its
    gear): the airframe at 50 Hz where the vehicle stands, the rotors' arrows zero, the floor's push
    on the gear equal to its weight."""
    from click.testing import CliRunner

    from sims.cli import main
    from sims.plants.hexarotor import vehicle_on_ground

    path = tmp_path / "vehicle.rrd"
    address = f"udpin:127.0.0.1:{free_port()}"
    result = CliRunner().invoke(main, ["vehicle", "--mavlink", address, "--max-sim-time", "0.5", "--max-wall-time", "30", "--rerun", str(path)])
    assert result.exit_code == 0, result.output
    rows = read_back(path)
    airframe = temporal(rows["/world/bodies/airframe"])
    assert len(airframe) == round(0.5 * SCENE_RATE_HZ)
    standing = vehicle_on_ground("open", (1.0, 0.0))  # where StandInVehicle puts it by default
    np.testing.assert_allclose(airframe[-1]["Transform3D:translation"][0], standing.data.xpos[standing.model.body("airframe").id], atol=1e-3)
    np.testing.assert_allclose(np.array(temporal(rows["/world/actuators"])[-1]["Arrows3D:vectors"]), 0.0, atol=1e-9)
    weight = -standing.model.opt.gravity[2] * standing.model.body_subtreemass[standing.model.body("airframe").id]
    np.testing.assert_allclose(np.array(temporal(rows["/world/contacts"])[-1]["Arrows3D:vectors"]).sum(axis=0) / FORCE_SCALE, (0.0, 0.0, weight), atol=0.02 * weight)
    assert len(temporal(rows["/world/torques/commanded"])) == len(airframe)


SEVERAL_CASES = {
    "arm-nullspace-push": (("observer", "no-observer", "conventional"), ("bodies/forearm_link", "joint_torques", "forces/elbow_push", "points/desired", "frames/tool")),
    "arm-stiff-admittance": (("bare", "feedforward", "pc"), ("bodies/tool", "joint_torques", "forces/spring", "points/spring_face", "frames/desired", "frames/tool")),
    "arm-delayed-contact": (("5ms_bare", "5ms_pc", "20ms_bare", "20ms_pc"), ("bodies/tool", "joint_torques", "forces/spring", "points/spring_face", "frames/desired", "frames/tool")),
}
"""Scenarios that run several cases in one recording and draw a scene per case: (the cases, what each case's scene holds)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SEVERAL_CASES))
def test_a_scenario_of_several_cases_records_one_scene_per_case_side_by_side(name, tmp_path) -> None:
    """NAME --record (cut to 0.2 s): each case's arm under /world/<case> at 50 Hz with its joint
    torques and its own arrows and frames, nothing under /world/bodies, and one 3-D view per case."""
    from click.testing import CliRunner

    from sims.cli import main

    path = tmp_path / "cases.rrd"
    result = CliRunner().invoke(main, ["run", name, "--duration", "0.2", "--record", str(path)])
    assert result.exit_code in (0, 1), result.output
    rows = read_back(path)
    cases, entities = SEVERAL_CASES[name]
    for case in cases:
        for entity in entities:
            assert len(temporal(rows[f"/world/{case}/{entity}"])) == round(0.2 * SCENE_RATE_HZ), (case, entity)
        assert rows[f"/world/{case}/legend"]
    assert not any(entity.startswith("/world/bodies") for entity in rows)
    assert {origin for kind, origin in blueprint_views(path) if kind == "3D"} == {f"/world/{case}" for case in cases}
    if "forces/spring" in entities:
        springs_push_up_by_hookes_law(rows, cases)


def springs_push_up_by_hookes_law(rows: dict[str, list[dict]], cases: tuple[str, ...]) -> None:
    """Each case's spring arrow points up and is k·depth long, the depth of the recorded tool frame
    below the spring's face (the tip at home, where the recorded face point stays): Hooke's law from
    the recording's own poses (both scenarios press a lossless 20 kN/m spring), to within what the tip
    moves in the one physics step by which the spring's force (computed at its start) lags the pose."""
    from platforms.arm.model import HOME
    from sims.plants.arm import ArmSim, build_arm_model
    from sims.rigs import stiff_press
    from sims.scenarios import arm_stiff_admittance

    assert arm_stiff_admittance.ENVIRONMENT_STIFFNESS == stiff_press.ENVIRONMENT_STIFFNESS == 20_000.0
    stiffness = stiff_press.ENVIRONMENT_STIFFNESS  # [N/m]
    sim = ArmSim(build_arm_model(None), HOME)
    face_z = sim.tool_tip_pose().translation[2]
    for case in cases:
        faces = np.array([row["Transform3D:translation"][0] for row in temporal(rows[f"/world/{case}/points/spring_face"])])
        np.testing.assert_allclose(faces[:, 2], face_z, atol=1e-12)
        arrows = np.array([row["Arrows3D:vectors"][0] for row in sorted(temporal(rows[f"/world/{case}/forces/spring"]), key=lambda row: row["t"])]) / FORCE_SCALE
        tool_z = np.array([row["Transform3D:translation"][0][2] for row in sorted(temporal(rows[f"/world/{case}/frames/tool"]), key=lambda row: row["t"])])
        assert arrows[:, 2].max() > 1.0, case
        np.testing.assert_allclose(arrows[:, :2], 0.0, atol=1e-9)
        lag = stiffness * np.abs(np.gradient(tool_z, 1.0 / SCENE_RATE_HZ)) * sim.physics_period  # [N]
        assert np.all(np.abs(arrows[:, 2] - stiffness * np.maximum(face_z - tool_z, 0.0)) <= 1.5 * lag + 0.01), case


@pytest.mark.parametrize("case", ["", "a/b", "two words", "ünï"])
def test_a_case_name_is_one_entity_path_part(case, tmp_path) -> None:
    with pytest.raises(ValueError, match="case must be"):
        SceneRecording(Recorder(tmp_path / "x.rrd"), mujoco.MjModel.from_xml_string(MESH_AND_PLANE), robot="block", case=case)
