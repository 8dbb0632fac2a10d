"""F/T pipeline scenarios on the arm (issue 17): ``arm-ft-calibration`` (static identification of an
unknown payload), ``arm-ft-inertial`` (a fast free swing: inertial vs gravity-only compensation,
online RLS), ``arm-ft-rebias`` (re-bias while pressing 10 N), ``arm-payload-pickup`` (a payload
attached mid-swing, detected and re-identified) and ``arm-admittance-payload`` (hand guiding with it).

The arm carries its 0.2 kg tool and an unknown 1.5 kg payload whose centre of mass is 40 mm off the
tool axis (:class:`sims.plants.arm.Payload`, a MuJoCo body); the wrist sensor is the realistic
:data:`sims.plants.ft_sensor_model.MINI45` (bias, drift, noise, quantisation). The servo holds 12
poses in which gravity, seen from the sensor, points at the 12 vertices of an icosahedron (the
conditioning argument is in :mod:`interaction.ft.identification`); at each, the readings are averaged
over a window once the arm has settled, and :func:`interaction.ft.identify_static` returns the total
mass, centre of mass and bias. The payload's share is what remains after the known tool's. Ground
truth: the payload body's mass and CoM in the compiled MuJoCo model, and the sensor model's true bias
averaged over the windows (it drifts).

In ``arm-ft-inertial`` the same arm, tool and payload (parameters as MuJoCo holds them) swing freely,
every joint on its own frequency, after a tare at rest; with no contact and no hand the true W_ext is
zero, so what the pipeline outputs is its error. The same readings feed an RLS of all 10 parameters
and the bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
import pinocchio as pin

from interaction import HybridMotionForce, MotionGains, PoseReference
from interaction.errors import ConfigurationError
from interaction.ft import (
    BiasMode,
    ForceTorquePipeline,
    InertialParameters,
    LowPassDesign,
    PayloadChangeDetector,
    PayloadCompensation,
    RecursiveInertialIdentification,
    SensorBias,
    StaticIdentification,
    WrenchFilter,
    icosahedron_directions,
    identify_static,
    physically_consistent,
)
from interaction.trajectory import ContactSeekingForce
from platforms.arm.controllers import ArmAdmittanceController, ArmTorqueController
from platforms.arm.inverse_kinematics import solve_pose
from platforms.arm.model import HOME, ArmState
from sims.plants.arm import PAYLOAD_BODY, SERVO_FREQUENCY, TOOL_SENSOR, ArmSim, Payload, build_arm_model
from sims.plants.ft_sensor_model import MINI45, RealisticFtSensor
from sims.plants.scene_recording import SceneRecording
from sims.plants.surfaces import table
from sims.rigs.arm import HOME_TIP_HEIGHT, arm_model, log_arm_scene
from sims.rigs.hand_guiding import AdmittanceGuidance, admittance_figures
from sims.rigs.hands import hand_guide
from sims.rigs.tunings import ARM_ADMITTANCE_GAINS, ARM_CONTACT_FORCE_GAINS, ARM_PERIOD, ARM_SAFETY_LIMITS
from sims.scenarios import RunOptions, register
from sims.tooling.plots import Panel, save_figure
from sims.tooling.report import ScenarioReport, at_most, equal, reported

CALIBRATION_PAYLOAD = Payload(mass=1.5, com_tool=(0.04, 0.0, 0.05), inertia_com=(1.2e-3, 1.0e-3, 8e-4))  # [kg, m, kg·m²]
SENSOR_SEED = 17
MOVE_TIME = 1.2  # [s] quintic joint move between poses
SETTLE_TIME = 0.5  # [s] before averaging
AVERAGE_TIME = 0.5  # [s] readings averaged per pose
POSE_TIME = MOVE_TIME + SETTLE_TIME + AVERAGE_TIME
GRAVITY = 9.81  # [m/s²] (the MJCF's)


def calibration_poses(q_start: np.ndarray) -> list[np.ndarray]:
    """Joint positions for the 12 icosahedron gravity directions u_k in the sensor frame, tip held where it is at q_start.

    The sensor orientation is R_k = R_start Q_k with Q_k the smallest rotation taking u_k to the start's
    gravity direction u_0 (so R_kᵀ ĝ = u_k, the tool tilted as little as needed); the order is
    greedy nearest-neighbour from u_0, so each move is short. IK (:func:`solve_pose`) is started from
    the previous pose and from q_start; of the solutions (each angle taken within π of the previous pose's)
    the one nearest the previous pose is kept, so that no move swings a joint round.
    """
    model = arm_model()
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, q_start)
    T_start = data.oMf[model.tool_frame_id]
    u_start = T_start.rotation.T @ np.array((0.0, 0.0, -1.0))
    remaining = list(icosahedron_directions())
    poses, q, u = [], np.array(q_start, dtype=float), u_start
    while remaining:
        u = remaining.pop(int(np.argmax([u @ candidate for candidate in remaining])))
        Q = pin.Quaternion.FromTwoVectors(u, u_start).toRotationMatrix()
        target = pin.SE3(T_start.rotation @ Q, T_start.translation)
        solutions = [q + np.remainder(solve_pose(model, target, start) - q + np.pi, 2 * np.pi) - np.pi for start in (q, q_start)]
        q = min(solutions, key=lambda candidate: float(np.max(np.abs(candidate - q))))
        poses.append(q)
    return poses


def _quintic(q0: np.ndarray, q1: np.ndarray, s: float, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest quintic q(s), q̇, q̈ at s ∈ [0, duration]."""
    x = min(max(s / duration, 0.0), 1.0)
    blend, rate, accel = 10 * x**3 - 15 * x**4 + 6 * x**5, (30 * x**2 - 60 * x**3 + 30 * x**4) / duration, (60 * x - 180 * x**2 + 120 * x**3) / duration**2
    delta = q1 - q0
    return q0 + blend * delta, rate * delta, accel * delta


@dataclass(frozen=True)
class FtCalibration:
    """arm-ft-calibration's figures (NaN where the run was cut short of the 12 poses)."""

    poses: int
    """Poses completed."""
    condition_number: float
    """Of the column-normalised static regressor at the poses the arm reached (1 for the ideal icosahedron)."""
    mass_rel_error: float
    """|m̂_payload − m| / m."""
    com_error_m: float
    """‖ĉ_payload − c‖ [m]."""
    bias_force_error_N: float
    """‖b̂_f − b̄_f‖, b̄ the true bias averaged over the windows [N]."""
    bias_torque_error_Nm: float
    """‖b̂_τ − b̄_τ‖ [N·m]."""
    residual_force_rms_N: float
    """rms of the fit's force residual (noise after averaging, drift, the arm's residual motion) [N]."""
    identified_mass_kg: float
    identified_com_mm: tuple[float, float, float]
    identification: StaticIdentification | None = None
    """The fit itself (tool + payload, and the bias), for the scenarios that go on with it."""
    end_time_s: float = math.nan
    """The sensor's clock when the calibration ended [s] (its bias drifts on from there)."""


def ft_calibration(duration: float | None = None, recorder=None, progress=None) -> FtCalibration:
    """Run the 12-pose calibration (see the module docstring), its 3-D scene in ``recorder``'s."""
    model = build_arm_model(payload=CALIBRATION_PAYLOAD)
    sim = ArmSim(model, HOME)
    scene = SceneRecording.of(recorder, model, robot="base")
    sensor = RealisticFtSensor(MINI45, seed=SENSOR_SEED)
    poses = calibration_poses(HOME)
    budget = math.inf if duration is None else duration
    ticks_move, ticks_settle, ticks_average = (int(round(t / ARM_PERIOD)) for t in (MOVE_TIME, SETTLE_TIME, AVERAGE_TIME))
    gravity_means, reading_means, true_biases = [], [], []
    q_from = HOME.copy()
    for index, q_to in enumerate(poses):
        if sim.time + POSE_TIME > budget + 1e-9:
            break
        for k in range(ticks_move + ticks_settle):
            sim.step_servo(*_quintic(q_from, q_to, (k + 1) * ARM_PERIOD, MOVE_TIME)[:2], ARM_PERIOD, _quintic(q_from, q_to, (k + 1) * ARM_PERIOD, MOVE_TIME)[2])
            if scene is not None and scene.due(sim.time):
                log_arm_scene(scene, sim, None)
        readings, gravities, biases = np.empty((ticks_average, 6)), np.empty((ticks_average, 3)), np.empty((ticks_average, 6))
        zero = np.zeros(6)
        for k in range(ticks_average):
            sim.step_servo(q_to, zero, ARM_PERIOD)
            sample = sim.sensor_frame_sample()
            reading = sensor.read(sample.wrench_sensor, sim.time)
            readings[k], gravities[k], biases[k] = reading.wrench, sample.R_world_sensor.T @ model.opt.gravity, reading.bias
            if recorder is not None and k % 10 == 0:
                recorder.log("arm_ft_calibration/reading_fz", sim.time, reading.wrench[2])
            if scene is not None and scene.due(sim.time):
                log_arm_scene(scene, sim, None)
        reading_means.append(readings.mean(axis=0))
        gravity_means.append(gravities.mean(axis=0))
        true_biases.append(biases.mean(axis=0))
        q_from = q_to
        if progress is not None:
            progress.update(index + 1, len(poses))
    if len(reading_means) < len(poses):
        nan = math.nan
        return FtCalibration(len(reading_means), nan, nan, nan, nan, nan, nan, nan, (nan, nan, nan))
    result = identify_static(np.array(gravity_means), np.array(reading_means))
    tool = TOOL_SENSOR.tool_inertia
    payload_mass = result.mass - tool.mass
    payload_com = (result.mass * result.com_sensor - tool.mass * tool.lever) / payload_mass
    body = model.body(PAYLOAD_BODY).id
    true_mass, true_com = float(model.body_mass[body]), model.body_ipos[body] + model.body_pos[body]  # the tool frame is the sensor frame
    true_bias = np.mean(true_biases, axis=0)
    return FtCalibration(
        poses=len(poses),
        condition_number=result.condition_number,
        mass_rel_error=abs(payload_mass - true_mass) / true_mass,
        com_error_m=float(np.linalg.norm(payload_com - true_com)),
        bias_force_error_N=float(np.linalg.norm(result.bias_sensor[:3] - true_bias[:3])),
        bias_torque_error_Nm=float(np.linalg.norm(result.bias_sensor[3:] - true_bias[3:])),
        residual_force_rms_N=float(np.linalg.norm(result.residual_rms[:3])),
        identified_mass_kg=payload_mass,
        identified_com_mm=tuple(float(c) for c in 1e3 * payload_com),
        identification=result,
        end_time_s=sim.time,
    )


ARM_FT_CALIBRATION_TARGETS = (
    at_most("mass_rel_error", 0.01, "1"),
    at_most("com_error_m", 0.002, "m"),
    at_most("bias_force_error_N", 0.05, "N"),
    at_most("bias_torque_error_Nm", 0.005, "N·m"),
    reported("condition_number", "1"),
    reported("residual_force_rms_N", "N"),
)


@register("arm-ft-calibration", "Static F/T calibration: an unknown 1.5 kg payload (CoM 40 mm off-axis) and the bias of a noisy, drifting Mini45-like sensor from 12 icosahedron poses")
def run_arm_ft_calibration(options: RunOptions, report: ScenarioReport) -> None:
    options.progress.start("ft calibration")
    result = ft_calibration(options.duration, options.recorder, options.progress)
    report.judge(result, ARM_FT_CALIBRATION_TARGETS)
    report.notes.append(f"identified payload {result.identified_mass_kg:.4f} kg at {np.round(result.identified_com_mm, 2).tolist()} mm (MuJoCo: {CALIBRATION_PAYLOAD.mass} kg at {[1e3 * c for c in CALIBRATION_PAYLOAD.com_tool]} mm), {result.poses} poses")


# --------------------------------------------------------------------------------------------
# arm-ft-inertial: a fast free motion, inertial vs gravity-only compensation, and online RLS
# --------------------------------------------------------------------------------------------

SWING_AMPLITUDE = np.array((0.15, 0.15, 0.2, 0.4, 0.5, 0.6))  # [rad] per joint
SWING_FREQUENCY = np.array((0.7, 0.9, 1.1, 1.3, 1.7, 1.9))  # [Hz] distinct, so that the motion excites all 10 parameters
INERTIAL_DURATION = 4.0  # [s]
INERTIAL_MINIMUM = 2.0  # [s] below it (less than 1.4 periods of the slowest joint, 0.7 Hz) no figure: incomplete
TARE_TIME = 0.2  # [s] readings averaged for the tare, at rest
WRENCH_FILTER = LowPassDesign(order=2, cutoff=40.0, sample_rate=1.0 / ARM_PERIOD)
"""The compensated wrench's low-pass (a 2nd-order Butterworth at 40 Hz, 1 kHz)."""


def swing(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q = HOME + A (1 − cos ωt) per joint and its derivatives: starts at rest at HOME, peaks at ω² A (85 rad/s² on wrist 3)."""
    omega = 2 * np.pi * SWING_FREQUENCY
    return HOME + SWING_AMPLITUDE * (1 - np.cos(omega * t)), SWING_AMPLITUDE * omega * np.sin(omega * t), SWING_AMPLITUDE * omega**2 * np.cos(omega * t)


def tare_at_rest(sim: ArmSim, sensor: RealisticFtSensor, pipelines: list[ForceTorquePipeline], *, settle: float) -> None:
    """Hold HOME on the servo, tare every pipeline from the readings averaged over TARE_TIME, then hold
    ``settle`` seconds more, stepping them, so that the tare's ramp is over before the experiment."""
    zero = np.zeros(6)
    gravity_world = sim.model.opt.gravity
    rest = []
    for _ in range(int(round(TARE_TIME / ARM_PERIOD))):
        sim.step_servo(HOME, zero, ARM_PERIOD)
        sample = sim.sensor_frame_sample()
        rest.append(sensor.read(sample.wrench_sensor, sim.time).wrench)
    for pipeline in pipelines:
        pipeline.tare(np.mean(rest, axis=0), zero, zero, sample.R_world_sensor.T @ gravity_world)
    for _ in range(int(round(settle / ARM_PERIOD))):
        sim.step_servo(HOME, zero, ARM_PERIOD)
        sample = sim.sensor_frame_sample()
        reading = sensor.read(sample.wrench_sensor, sim.time)
        for pipeline in pipelines:
            pipeline.step(reading.wrench, sample.twist_sensor, sample.accel_sensor, sample.R_world_sensor.T @ gravity_world)
    if any(pipeline.bias.ramping for pipeline in pipelines):
        raise ConfigurationError(f"settle {settle} s is shorter than a pipeline's bias ramp")


def calibration_parameters(model) -> InertialParameters:
    """π of the tool and the payload as MuJoCo holds them (the arm-ft-inertial compensation's parameters)."""
    body = model.body(PAYLOAD_BODY).id
    payload = InertialParameters.from_mass_com(float(model.body_mass[body]), model.body_ipos[body] + model.body_pos[body], np.diag(model.body_inertia[body]))
    return InertialParameters.from_inertia(TOOL_SENSOR.tool_inertia) + payload


@dataclass(frozen=True)
class FtInertial:
    """arm-ft-inertial's figures: W_ext at the tip in free space is 0 (MuJoCo: no contact, no hand)."""

    force_rms_inertial_N: float
    """rms ‖f̂_ext‖ with the inertial compensation, filtered [N]."""
    torque_rms_inertial_Nm: float
    force_rms_gravity_only_N: float
    """The same with gravity-only compensation [N]."""
    torque_rms_gravity_only_Nm: float
    peak_accel_mps2: float
    """max ‖a‖ of the sensor origin's (classical) acceleration over the run [m/s²]."""
    rls_mass_rel_error: float
    """Online RLS (λ = 0.999) over the same run, from the noisy readings: |m̂ − m| / m of tool + payload."""
    rls_com_error_m: float
    rls_bias_force_error_N: float


def ft_inertial(duration: float | None = None, recorder=None, progress=None, *, trace: dict | None = None) -> FtInertial:
    """Tare at rest, then the swing of :func:`swing`; both compensations and an RLS fed each tick.
    ``trace``, if given, receives the time series ("times", "force_error_inertial", "force_error_gravity_only") [s, N]."""
    duration = INERTIAL_DURATION if duration is None else duration
    model = build_arm_model(payload=CALIBRATION_PAYLOAD)
    sim = ArmSim(model, HOME)
    sensor = RealisticFtSensor(MINI45, seed=SENSOR_SEED)
    parameters = calibration_parameters(model)
    pipelines = {
        inertial: ForceTorquePipeline(
            PayloadCompensation(parameters, TOOL_SENSOR.T_sensor_tip, inertial=inertial),
            SensorBias(BiasMode.TARE, period=ARM_PERIOD, ramp_time=ARM_PERIOD),
            range_sensor=MINI45.range,
            filter=WrenchFilter(WRENCH_FILTER),
        )
        for inertial in (True, False)
    }
    gravity_world = model.opt.gravity
    scene = SceneRecording.of(recorder, model, robot="base")
    tare_at_rest(sim, sensor, list(pipelines.values()), settle=ARM_PERIOD)
    rls = RecursiveInertialIdentification(forgetting=0.999, initial_covariance=1e3)
    start = sim.time
    steps = int(round(duration / ARM_PERIOD))
    errors = {True: np.empty((steps, 6)), False: np.empty((steps, 6))}
    peak = 0.0
    for k in range(steps):
        sim.step_servo(*swing(sim.time + ARM_PERIOD - start)[:2], ARM_PERIOD, swing(sim.time + ARM_PERIOD - start)[2])
        sample = sim.sensor_frame_sample()
        reading = sensor.read(sample.wrench_sensor, sim.time)
        gravity_sensor = sample.R_world_sensor.T @ gravity_world
        for inertial, pipeline in pipelines.items():
            errors[inertial][k] = pipeline.step(reading.wrench, sample.twist_sensor, sample.accel_sensor, gravity_sensor, saturated=reading.saturated).wrench_ext_tip
        rls.update(reading.wrench, sample.twist_sensor, sample.accel_sensor, gravity_sensor)
        v, w = sample.twist_sensor[:3], sample.twist_sensor[3:]
        peak = max(peak, float(np.linalg.norm(sample.accel_sensor[:3] + np.cross(w, v))))
        if recorder is not None and k % 5 == 0:
            recorder.log("arm_ft_inertial/force_error_inertial", sim.time, float(np.linalg.norm(errors[True][k, :3])))
            recorder.log("arm_ft_inertial/force_error_gravity_only", sim.time, float(np.linalg.norm(errors[False][k, :3])))
        if scene is not None and scene.due(sim.time):
            log_arm_scene(scene, sim, None)
        if progress is not None and k % 200 == 0:
            progress.update(k, steps)

    if trace is not None:
        trace.update(times=(np.arange(steps) + 1) * ARM_PERIOD, force_error_inertial=np.linalg.norm(errors[True][:, :3], axis=1), force_error_gravity_only=np.linalg.norm(errors[False][:, :3], axis=1))
    if duration < INERTIAL_MINIMUM:
        return FtInertial(*(math.nan,) * len(fields(FtInertial)))

    def rms(values: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum(values**2, axis=1))))

    estimate = rls.inertial_vector
    return FtInertial(
        force_rms_inertial_N=rms(errors[True][:, :3]),
        torque_rms_inertial_Nm=rms(errors[True][:, 3:]),
        force_rms_gravity_only_N=rms(errors[False][:, :3]),
        torque_rms_gravity_only_Nm=rms(errors[False][:, 3:]),
        peak_accel_mps2=peak,
        rls_mass_rel_error=float(abs(estimate[0] - parameters.mass) / parameters.mass),
        rls_com_error_m=float(np.linalg.norm(estimate[1:4] / estimate[0] - parameters.com_sensor)),
        rls_bias_force_error_N=float(np.linalg.norm(rls.bias_sensor[:3] - sensor.bias_at(sim.time)[:3])),
    )


ARM_FT_INERTIAL_TARGETS = (
    at_most("force_rms_inertial_N", 0.3, "N"),
    reported("torque_rms_inertial_Nm", "N·m"),
    reported("force_rms_gravity_only_N", "N"),
    reported("torque_rms_gravity_only_Nm", "N·m"),
    reported("peak_accel_mps2", "m/s²"),
    at_most("rls_mass_rel_error", 0.01, "1"),
    at_most("rls_com_error_m", 0.002, "m"),
    reported("rls_bias_force_error_N", "N"),
)


@register("arm-ft-inertial", "A fast free swing with the payload: the compensated wrench's error with inertial vs gravity-only compensation, and online RLS of the 10 parameters + bias")
def run_arm_ft_inertial(options: RunOptions, report: ScenarioReport) -> None:
    options.progress.start("ft inertial")
    trace: dict = {}
    report.judge(ft_inertial(options.duration, options.recorder, options.progress, trace=trace), ARM_FT_INERTIAL_TARGETS)
    if options.plot is not None:
        t = trace["times"]
        save_figure(
            options.plot,
            [
                Panel("‖f̂_ext‖ at the tip (true value 0)", "t [s]", "[N]", [("gravity only", t, trace["force_error_gravity_only"]), ("gravity + inertia", t, trace["force_error_inertial"])]),
                Panel("with inertial compensation", "t [s]", "[N]", [("gravity + inertia", t, trace["force_error_inertial"])]),
            ],
            title="arm-ft-inertial: tool + 1.5 kg payload swinging freely, Mini45-like sensor, 40 Hz low-pass",
        )


# --------------------------------------------------------------------------------------------
# arm-ft-rebias: re-bias while pressing 10 N on the table, without a step in the command
# --------------------------------------------------------------------------------------------

PRESS_FORCE = 10.0  # [N] the force loop's target on the table
REBIAS_AT = 2.0  # [s] after the tare, in steady contact
REBIAS_RAMP = 0.5  # [s] T_r
REBIAS_AVERAGE = 0.1  # [s] the readings and the joint-torque contact estimate are averaged over this, before the re-bias
PRESS_DURATION = 3.0  # [s]
WARM_UP_SENSOR = replace(MINI45, drift_sigma=(0.1, 0.1, 0.1, 2e-3, 2e-3, 2e-3))
"""The Mini45 model in its first minutes after power-on: a drift of ~0.1 N/s (ours; the warm-up that
makes a re-bias in contact worth doing; MINI45's own drift would move ~2 mN in this run)."""
PRESS_SEED = 23
_CONTACT_TIMECONST = 0.01  # [s] the table's contact, as in arm-force


def _normal_constraint() -> np.ndarray:
    """A = [v_z]: the force subspace along the tool's z axis (into the table)."""
    return np.array(((0.0, 0.0, 1.0, 0.0, 0.0, 0.0),))


@dataclass(frozen=True)
class PressRecord:
    """One press: per tick, the law's commanded wrench (tip frame) and MuJoCo's contact force on the tip."""

    times: np.ndarray
    command: np.ndarray
    contact_force_N: np.ndarray
    bias_force_error_N: float
    """‖b̂_f − b_f(REBIAS_AT)‖ at the end: the pipeline's bias against the sensor's true one at the re-bias instant (NaN if never reached) [N]."""
    start_s: float = 0.0
    """The simulated time at the press's t = 0, after the tare (where its recording's series start) [s]."""


def press_and_rebias(ramp_time: float | None, duration: float = PRESS_DURATION, *, recorder=None, case: str | None = None) -> PressRecord:
    """Seed 002's hybrid force loop pressing PRESS_FORCE on the table (arm-force's table, law, gains and
    guarded approach), its F/T wrench from the :mod:`interaction.ft` pipeline on a realistic sensor
    (:data:`WARM_UP_SENSOR`), tared at rest before contact. At REBIAS_AT
    the pipeline is re-biased from the readings averaged over REBIAS_AVERAGE and the contact wrench
    estimated from the joint torques over the same window,
    W_ext = −J⁻ᵀ τ_load (τ_load = τ − M q̈ − b − D q̇; independent of the sensor), blended in over ``ramp_time`` (None: no re-bias).
    Its 3-D scene is case ``case`` of ``recorder``'s (:mod:`sims.plants.scene_recording`)."""
    model = build_arm_model(table(HOME_TIP_HEIGHT - 0.003, stiffness=10_000.0, contact_timeconst=_CONTACT_TIMECONST))
    sim = ArmSim(model, HOME)
    sensor = RealisticFtSensor(WARM_UP_SENSOR, seed=PRESS_SEED)
    pipeline = ForceTorquePipeline(
        PayloadCompensation(InertialParameters.from_inertia(TOOL_SENSOR.tool_inertia), TOOL_SENSOR.T_sensor_tip),
        SensorBias(BiasMode.TARE, period=ARM_PERIOD, ramp_time=ARM_PERIOD if ramp_time is None else ramp_time),
        range_sensor=WARM_UP_SENSOR.range,
    )
    gravity_world = model.opt.gravity
    tare_at_rest(sim, sensor, [pipeline], settle=REBIAS_RAMP)  # the same rest in every run, so their noise stays aligned
    reference = PoseReference(sim.tool_tip_pose())
    law = HybridMotionForce(_normal_constraint(), motion_gains=MotionGains.critically_damped(30.0, 6), force_gains=ARM_CONTACT_FORCE_GAINS, period=ARM_PERIOD, limits=ARM_SAFETY_LIMITS)
    setpoint = ContactSeekingForce(PRESS_FORCE)
    commands: list[np.ndarray] = []

    def law_step(tool, dynamics):
        command = law.step(tool, reference, setpoint.wrench(tool, sim.time), dynamics)
        commands.append(command.wrench)
        return command

    arm = arm_model()
    controller = ArmTorqueController(arm, law_step, period=ARM_PERIOD)
    kinematics = arm.pinocchio.createData()
    scene = SceneRecording.of(recorder, model, robot="base", case=case)
    start = sim.time
    steps = int(round(duration / ARM_PERIOD))
    times, forces = np.empty(steps), np.empty(steps)
    rebias_tick = int(round(REBIAS_AT / ARM_PERIOD))
    bias_at_rebias = np.full(6, np.nan)
    average_ticks = int(round(REBIAS_AVERAGE / ARM_PERIOD))
    readings: list[np.ndarray] = []
    contacts: list[np.ndarray] = []
    for k in range(steps):
        sample = sim.sensor_frame_sample()
        reading = sensor.read(sample.wrench_sensor, sim.time)
        gravity_sensor = sample.R_world_sensor.T @ gravity_world
        if ramp_time is not None and rebias_tick - average_ticks <= k < rebias_tick:  # average both over REBIAS_AVERAGE before the re-bias
            q = sim.data.qpos[: sim.nv_arm].copy()
            jacobian = pin.computeFrameJacobian(arm.pinocchio, kinematics, q, arm.tool_frame_id, pin.LOCAL)
            contacts.append(-np.linalg.solve(jacobian.T, sim.load_torque()))  # τ = M q̈ + b − Jᵀ W_ext: W_ext = −J⁻ᵀ τ_load, about the tip, tip frame
            readings.append(reading.wrench)
        if k == rebias_tick:
            bias_at_rebias = reading.bias
            if ramp_time is not None:
                pipeline.tare(np.mean(readings, axis=0), sample.twist_sensor, sample.accel_sensor, gravity_sensor, wrench_ext_tip=np.mean(contacts, axis=0))
        wrench = pipeline.step(reading.wrench, sample.twist_sensor, sample.accel_sensor, gravity_sensor, saturated=reading.saturated).wrench_ext_tip
        n = sim.nv_arm
        torque = controller.step(ArmState(sim.data.qpos[:n].copy(), sim.data.qvel[:n].copy(), wrench, sim.data.qacc[:n].copy()))
        sim.step_torque(torque.torque, ARM_PERIOD)
        times[k], forces[k] = sim.time - start, sim.contact_force_world()[2]
        if scene is not None and scene.due(sim.time):
            log_arm_scene(scene, sim, reference.T_world_desired)
    return PressRecord(times, np.array(commands), forces, float(np.linalg.norm(pipeline.bias.value_sensor[:3] - bias_at_rebias[:3])), start)


@dataclass(frozen=True)
class FtRebias:
    """arm-ft-rebias's figures. The step at the re-bias is the largest one-tick change of the
    commanded wrench's force, less the same run's without a re-bias (same seed: same noise), so that
    only what the re-bias adds is counted."""

    command_step_ramp_N: float
    """With the bias ramped in over T_r = 0.5 s [N]."""
    command_step_no_ramp_N: float
    """With the new bias taken at once [N]."""
    contact_error_before_N: float
    """|mean contact force − 10 N| over the 0.5 s before the re-bias (MuJoCo; the drift since the tare) [N]."""
    bias_error_kept_N: float
    """‖b̂_f − b_f‖ at the re-bias instant had the tare's bias been kept (the drift since the tare) [N]."""
    bias_error_rebiased_N: float
    """The same for the bias the re-bias brought in (the joint-torque estimate's error) [N]."""
    contact_error_end_kept_N: float
    """|mean contact force − 10 N| over the last 0.3 s without the re-bias (MuJoCo) [N]."""
    contact_error_end_rebiased_N: float
    """The same with it (the drift since the re-bias left) [N]."""


def press_runs(duration: float | None = None, recorder=None) -> dict[str, PressRecord]:
    """The three presses: no re-bias ("none"), ramped over REBIAS_RAMP ("ramp"), at once ("step"), each
    a case of ``recorder``'s 3-D scenes."""
    duration = PRESS_DURATION if duration is None else duration
    return {name: press_and_rebias(ramp, duration, recorder=recorder, case=name) for name, ramp in (("none", None), ("ramp", REBIAS_RAMP), ("step", ARM_PERIOD))}


def ft_rebias(duration: float | None = None, runs: dict[str, PressRecord] | None = None) -> FtRebias:
    """arm-ft-rebias's figures from :func:`press_runs` (run here unless given); NaN where the run ends
    before the figures' windows."""
    runs = press_runs(duration) if runs is None else runs
    base = runs["none"].command[:, :3]

    def step_added(name: str) -> float:
        window = runs[name].times > REBIAS_AT - 0.01
        if runs[name].times[-1] < REBIAS_AT + REBIAS_RAMP:
            return math.nan
        added = np.linalg.norm(np.diff(runs[name].command[:, :3] - base, axis=0), axis=1)
        return float(added[window[1:]].max())

    def end_error(name: str) -> float:
        run = runs[name]
        if run.times[-1] < REBIAS_AT + REBIAS_RAMP + 0.3:
            return math.nan
        return float(abs(np.mean(run.contact_force_N[run.times > run.times[-1] - 0.3]) - PRESS_FORCE))

    ramped = runs["ramp"]
    before = (ramped.times > REBIAS_AT - 0.5) & (ramped.times <= REBIAS_AT)
    return FtRebias(
        command_step_ramp_N=step_added("ramp"),
        command_step_no_ramp_N=step_added("step"),
        contact_error_before_N=float(abs(np.mean(ramped.contact_force_N[before]) - PRESS_FORCE)) if before.any() else math.nan,
        bias_error_kept_N=runs["none"].bias_force_error_N,
        bias_error_rebiased_N=ramped.bias_force_error_N,
        contact_error_end_kept_N=end_error("none"),
        contact_error_end_rebiased_N=end_error("ramp"),
    )


ARM_FT_REBIAS_TARGETS = (
    at_most("command_step_ramp_N", 0.1, "N"),
    reported("command_step_no_ramp_N", "N"),
    reported("contact_error_before_N", "N"),
    reported("bias_error_kept_N", "N"),
    at_most("bias_error_rebiased_N", 0.05, "N"),
    reported("contact_error_end_kept_N", "N"),
    reported("contact_error_end_rebiased_N", "N"),
)


@register("arm-ft-rebias", "Re-bias while pressing 10 N on the table (drifting sensor, contact wrench from the joint torques): the commanded wrench's step, ramped vs at once")
def run_arm_ft_rebias(options: RunOptions, report: ScenarioReport) -> None:
    options.progress.start("ft re-bias")
    runs = press_runs(options.duration, options.recorder)
    report.judge(ft_rebias(runs=runs), ARM_FT_REBIAS_TARGETS)
    if options.recorder.enabled:  # on the simulated time axis of the scenes
        for name, run in runs.items():
            for i in range(0, len(run.times), 5):
                options.recorder.log(f"arm_ft_rebias/{name}/command_force_z", run.start_s + float(run.times[i]), float(run.command[i, 2]))
                options.recorder.log(f"arm_ft_rebias/{name}/contact_force", run.start_s + float(run.times[i]), float(run.contact_force_N[i]))
    if options.plot is not None:

        def near(run: PressRecord) -> np.ndarray:
            return (run.times > REBIAS_AT - 0.2) & (run.times < REBIAS_AT + REBIAS_RAMP + 0.2)

        save_figure(
            options.plot,
            [
                Panel("commanded force along the tool z, about the re-bias", "t [s]", "F_z [N]", [(name, run.times[near(run)], run.command[near(run), 2]) for name, run in runs.items()]),
                Panel("what the re-bias adds to the command", "t [s]", "ΔF_z [N]", [(name, run.times[near(run)], run.command[near(run), 2] - runs["none"].command[near(run), 2]) for name, run in runs.items()]),
                Panel("contact force on the table (MuJoCo)", "t [s]", "F [N]", [(name, run.times, run.contact_force_N) for name, run in runs.items()]),
            ],
            title=f"arm-ft-rebias: re-bias at {REBIAS_AT} s while pressing {PRESS_FORCE:g} N (sensor in warm-up)",
        )


# --------------------------------------------------------------------------------------------
# arm-payload-pickup: a payload attached mid-swing, detected and re-identified online
# --------------------------------------------------------------------------------------------

PICKUP_AT = 1.0  # [s] into the swing
PICKUP_DURATION = 5.0  # [s]
PICKUP_WINDOW = 50  # samples of the χ² test (50 ms)
PICKUP_FALSE_ALARM = 1e-9
PICKUP_RESIDUAL_SIGMA = 2.0 * MINI45.noise_sigma
"""σ the detector whitens with: the sensor's noise, doubled for what the model leaves."""
PICKUP_FORGETTING = 0.999  # λ: a 1 s memory at 1 kHz
PICKUP_REOPEN = 1e3  # P after a detected change
PICKUP_CONSISTENCY_MARGIN = 1e-7  # [kg, kg·m²] the adopted π's pseudo-inertia ⪰ this (the tool's smallest eigenvalue: 2.5e-5)
_MASSLESS = (1e-6, (1e-9, 1e-9, 1e-9))  # [kg, kg·m²] the payload body before the pickup (MuJoCo wants a mass)


@dataclass(frozen=True)
class PayloadPickup:
    """arm-payload-pickup's figures (NaN where the run ends first)."""

    false_alarms: int
    """Detections before the pickup."""
    detection_delay_s: float
    """From the pickup to the χ² test firing [s]."""
    reidentified_after_s: float
    """From the detection until the RLS estimate is within 1 % in mass and 2 mm in CoM for good [s]."""
    adopted_after_s: float
    """From the detection until the pipeline compensates with the new estimate (its own convergence
    check passed; until then the payload reads as an external wrench) [s]."""
    mass_rel_error: float
    """Of the final estimate (tool + payload), against MuJoCo."""
    com_error_m: float
    force_rms_after_N: float
    """rms ‖f̂_ext‖ over the last second, the pipeline compensating with the re-identified parameters (true value 0) [N]."""


def payload_pickup(duration: float | None = None, recorder=None, progress=None, *, trace: dict | None = None) -> PayloadPickup:
    """The swing of :func:`swing` with the tool only; at PICKUP_AT the payload body gets its 1.5 kg.

    Per tick: the RLS's a-priori residual feeds the χ² detector; on detection the RLS covariance is
    re-opened (θ̂ kept) and the detector reset; the pipeline compensates with the RLS estimate once
    it has re-converged (its mass within 1 % of the last 0.2 s's mean: a check the controller can
    make without ground truth), and takes the RLS bias through its ramp. ``trace``, if given, receives
    "times", "estimated_mass", "force_error", "true_mass" and "detected_at" [s, kg, N].
    """
    duration = PICKUP_DURATION if duration is None else duration
    model = build_arm_model(payload=Payload(_MASSLESS[0], CALIBRATION_PAYLOAD.com_tool, _MASSLESS[1]))
    body = model.body(PAYLOAD_BODY).id
    sim = ArmSim(model, HOME)
    sensor = RealisticFtSensor(MINI45, seed=SENSOR_SEED)
    tool = InertialParameters.from_inertia(TOOL_SENSOR.tool_inertia)
    pipeline = ForceTorquePipeline(
        PayloadCompensation(tool, TOOL_SENSOR.T_sensor_tip),
        SensorBias(BiasMode.TARE, period=ARM_PERIOD, ramp_time=0.2),
        range_sensor=MINI45.range,
        filter=WrenchFilter(WRENCH_FILTER),
    )
    gravity_world = model.opt.gravity
    scene = SceneRecording.of(recorder, model, robot="base")
    tare_at_rest(sim, sensor, [pipeline], settle=0.2)
    rls = RecursiveInertialIdentification(forgetting=PICKUP_FORGETTING, initial_covariance=1e-6, initial=np.r_[tool.vector, pipeline.bias.value_sensor])
    detector = PayloadChangeDetector(PICKUP_RESIDUAL_SIGMA, window=PICKUP_WINDOW, false_alarm=PICKUP_FALSE_ALARM)
    truth = tool + InertialParameters.from_mass_com(CALIBRATION_PAYLOAD.mass, np.array(CALIBRATION_PAYLOAD.com_tool), np.diag(CALIBRATION_PAYLOAD.inertia_com))
    start = sim.time
    steps = int(round(duration / ARM_PERIOD))
    false_alarms, detected_at, adopted, adopted_at = 0, math.nan, False, math.nan
    good = np.zeros(steps, dtype=bool)
    masses = np.zeros(steps)
    forces = np.full((steps, 3), np.nan)
    picked = False
    recent = int(round(0.2 / ARM_PERIOD))
    for k in range(steps):
        t = sim.time - start
        if not picked and t >= PICKUP_AT:
            model.body_mass[body], model.body_inertia[body] = CALIBRATION_PAYLOAD.mass, CALIBRATION_PAYLOAD.inertia_com
            picked = True
        sim.step_servo(*swing(t + ARM_PERIOD)[:2], ARM_PERIOD, swing(t + ARM_PERIOD)[2])
        sample = sim.sensor_frame_sample()
        reading = sensor.read(sample.wrench_sensor, sim.time)
        gravity_sensor = sample.R_world_sensor.T @ gravity_world
        residual = rls.update(reading.wrench, sample.twist_sensor, sample.accel_sensor, gravity_sensor)
        if detector.update(residual):
            if picked and math.isnan(detected_at):
                detected_at = t
            elif not picked:
                false_alarms += 1
            rls.restart(PICKUP_REOPEN)
            detector.reset()
            adopted = False
        estimate = rls.inertial_vector
        masses[k] = estimate[0]
        good[k] = abs(estimate[0] - truth.mass) <= 0.01 * truth.mass and estimate[0] > 0 and np.linalg.norm(estimate[1:4] / estimate[0] - truth.com_sensor) <= 0.002
        settled = k >= recent and not math.isnan(detected_at) and np.all(np.abs(masses[k - recent : k + 1] - masses[k - recent : k + 1].mean()) <= 0.01 * abs(masses[k - recent : k + 1].mean()))
        if settled and not adopted:
            pipeline.replace_parameters(PayloadCompensation(InertialParameters(physically_consistent(estimate, margin=PICKUP_CONSISTENCY_MARGIN)), TOOL_SENSOR.T_sensor_tip))
            pipeline.bias.set_estimate(rls.bias_sensor)
            adopted, adopted_at = True, t
        forces[k] = pipeline.step(reading.wrench, sample.twist_sensor, sample.accel_sensor, gravity_sensor, saturated=reading.saturated).wrench_ext_tip[:3]
        if recorder is not None and k % 5 == 0:
            recorder.log("arm_payload_pickup/estimated_mass", sim.time, float(estimate[0]))
        if scene is not None and scene.due(sim.time):
            log_arm_scene(scene, sim, None)
        if progress is not None and k % 200 == 0:
            progress.update(k, steps)
    times = np.arange(1, steps + 1) * ARM_PERIOD
    if trace is not None:
        trace.update(times=times, estimated_mass=masses, force_error=np.linalg.norm(forces, axis=1), true_mass=truth.mass, detected_at=detected_at)
    never_bad_after = math.nan
    if not math.isnan(detected_at) and good[-1]:
        last_bad = np.flatnonzero(~good)
        never_bad_after = float(times[last_bad[-1]] if len(last_bad) else times[0]) - detected_at
    last = times > duration - 1.0
    final = rls.inertial_vector
    return PayloadPickup(
        false_alarms=false_alarms,
        detection_delay_s=detected_at - PICKUP_AT,
        reidentified_after_s=never_bad_after,
        adopted_after_s=adopted_at - detected_at,
        mass_rel_error=float(abs(final[0] - truth.mass) / truth.mass),
        com_error_m=float(np.linalg.norm(final[1:4] / final[0] - truth.com_sensor)),
        force_rms_after_N=float(np.sqrt(np.mean(np.sum(forces[last] ** 2, axis=1)))) if adopted and duration >= PICKUP_AT + 2.0 else math.nan,
    )


ARM_PAYLOAD_PICKUP_TARGETS = (
    equal("false_alarms", 0),
    at_most("detection_delay_s", 0.1, "s"),
    at_most("reidentified_after_s", 3.0, "s"),
    reported("adopted_after_s", "s"),
    at_most("mass_rel_error", 0.01, "1"),
    at_most("com_error_m", 0.002, "m"),
    at_most("force_rms_after_N", 0.3, "N"),
)


@register("arm-payload-pickup", "A 1.5 kg payload attached mid-swing: detected by the χ² residual test, re-identified online by RLS (10 parameters + bias), compensated")
def run_arm_payload_pickup(options: RunOptions, report: ScenarioReport) -> None:
    options.progress.start("payload pickup")
    trace: dict = {}
    report.judge(payload_pickup(options.duration, options.recorder, options.progress, trace=trace), ARM_PAYLOAD_PICKUP_TARGETS)
    if options.plot is not None:
        t = trace["times"]
        save_figure(
            options.plot,
            [
                Panel("RLS mass estimate (tool + payload)", "t [s]", "[kg]", [("estimate", t, trace["estimated_mass"]), ("MuJoCo after the pickup", t, np.full_like(t, trace["true_mass"]))]),
                Panel("‖f̂_ext‖ at the tip, the pipeline's output (true value 0)", "t [s]", "[N]", [("pipeline", t, trace["force_error"])]),
            ],
            title=f"arm-payload-pickup: 1.5 kg at {PICKUP_AT} s, detected at {trace['detected_at']:.3f} s",
        )


# --------------------------------------------------------------------------------------------
# arm-admittance-payload: hand guiding with the payload, without and with its compensation
# --------------------------------------------------------------------------------------------

HOLD_DURATION = 10.0  # [s] no hand on the tool
GUIDE_FILTER = LowPassDesign(order=2, cutoff=100.0, sample_rate=1.0 / ARM_PERIOD)
"""Hand guiding's low-pass: 100 Hz. The filter's delay shows in the tool's tracking of the admittance
ODE (driven by the unfiltered hand force): with an ideal sensor and exact parameters, tracking_rmse_m is
0.13 mm unfiltered, 0.93 mm at 100 Hz and 2.4 mm at 40 Hz (the 2nd-order Butterworth's ~5.6 ms group delay)."""
GUIDE_DURATION = 8.0  # [s] arm-admittance's hand profile


@dataclass(frozen=True)
class PayloadGuidance:
    """arm-admittance-payload's figures."""

    drift_uncompensated_m: float
    """Largest tip displacement in 10 s with no hand, the pipeline knowing only the tool [m]."""
    sink_uncompensated_m: float
    """The tip's largest drop below its start in those 10 s (the payload's 14.7 N taken for a push:
    the admittance lets the tool fall, then the arm is driven through its workspace) [m]."""
    drift_compensated_m: float
    """The same with the payload's calibrated mass and CoM compensated [m]."""
    guided: AdmittanceGuidance
    """The hand profile of arm-admittance, compensated: the tool against the admittance ODE."""


def _payload_pipeline(parameters: InertialParameters, bias_sensor: np.ndarray) -> ForceTorquePipeline:
    """A pipeline on the calibrated bias (a sensor not re-tared with the payload on: BiasMode.ESTIMATED)."""
    bias = SensorBias(BiasMode.ESTIMATED, period=ARM_PERIOD, ramp_time=ARM_PERIOD, initial_sensor=bias_sensor)
    return ForceTorquePipeline(PayloadCompensation(parameters, TOOL_SENSOR.T_sensor_tip), bias, range_sensor=MINI45.range, filter=WrenchFilter(GUIDE_FILTER))


def guide_with_payload(
    pipeline: ForceTorquePipeline, sensor: RealisticFtSensor, clock: float, duration: float, *, hand: bool, recorder=None, case: str | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, pin.SE3]:
    """arm-admittance's loop on the arm carrying the payload, its wrench from ``pipeline`` on ``sensor``
    (whose clock starts at ``clock``); returns times, hand forces, tip positions and the rest pose.
    Its 3-D scene is case ``case`` of ``recorder``'s (:mod:`sims.plants.scene_recording`)."""
    sim = ArmSim(build_arm_model(payload=CALIBRATION_PAYLOAD), HOME)
    T_desired = sim.tool_tip_pose()
    sim.hand = hand_guide() if hand else None
    controller = ArmAdmittanceController(arm_model(), ARM_ADMITTANCE_GAINS, PoseReference(T_desired), HOME, period=ARM_PERIOD)
    gravity_world = sim.model.opt.gravity
    scene = SceneRecording.of(recorder, sim.model, robot="base", case=case)
    steps = int(round(duration / ARM_PERIOD))
    times, forces, positions = np.empty(steps), np.zeros((steps, 3)), np.empty((steps, 3))
    n = sim.nv_arm
    for k in range(steps):
        sample = sim.sensor_frame_sample()
        reading = sensor.read(sample.wrench_sensor, clock + sim.time)
        wrench = pipeline.step(reading.wrench, sample.twist_sensor, sample.accel_sensor, sample.R_world_sensor.T @ gravity_world, saturated=reading.saturated).wrench_ext_tip
        servo = controller.step(ArmState(sim.data.qpos[:n].copy(), sim.data.qvel[:n].copy(), wrench, sim.data.qacc[:n].copy()))
        if hand:
            forces[k] = sim.hand(sim.time)
        sim.step_servo(servo.position, servo.velocity, ARM_PERIOD, servo.accel)
        times[k], positions[k] = sim.time, sim.tool_tip_pose().translation
        if scene is not None and scene.due(sim.time):
            log_arm_scene(scene, sim, T_desired, hand_force_world=sim.hand(sim.time) if hand else None)
    return times, forces, positions, T_desired


def payload_guidance(duration: float | None = None, recorder=None) -> PayloadGuidance:
    """Calibrate (arm-ft-calibration), then hold 10 s without and with the payload compensated, then guide by hand."""
    calibration = ft_calibration()
    fit = calibration.identification
    tool = InertialParameters.from_inertia(TOOL_SENSOR.tool_inertia)
    identified = InertialParameters.from_mass_com(fit.mass, fit.com_sensor)  # tool + payload as one point mass: the static fit has no inertia
    sensor = RealisticFtSensor(MINI45, seed=SENSOR_SEED)
    clock = calibration.end_time_s
    hold = HOLD_DURATION if duration is None else min(duration, HOLD_DURATION)

    def drift(parameters: InertialParameters, case: str) -> tuple[float, float]:
        _, _, positions, T_desired = guide_with_payload(_payload_pipeline(parameters, fit.bias_sensor), sensor, clock, hold, hand=False, recorder=recorder, case=case)
        offsets = positions - T_desired.translation
        return float(np.max(np.linalg.norm(offsets, axis=1))), float(np.max(-offsets[:, 2]))

    uncompensated, sink = drift(tool, "uncompensated")
    compensated, _ = drift(identified, "compensated")
    times, forces, positions, T_desired = guide_with_payload(
        _payload_pipeline(identified, fit.bias_sensor), sensor, clock, GUIDE_DURATION if duration is None else duration, hand=True, recorder=recorder, case="guided"
    )
    if recorder is not None:
        for i in range(0, len(times), 5):
            recorder.log("arm_admittance_payload/tool_offset", float(times[i]), positions[i] - T_desired.translation)
            recorder.log("arm_admittance_payload/hand_force", float(times[i]), forces[i])
    return PayloadGuidance(uncompensated, sink, compensated, admittance_figures(times, forces, positions, T_desired, SERVO_FREQUENCY))


ARM_ADMITTANCE_PAYLOAD_TARGETS = (
    reported("drift_uncompensated_m", "m"),
    reported("sink_uncompensated_m", "m"),
    at_most("drift_compensated_m", 0.005, "m"),
    at_most("tracking_rmse_m", 0.002, "m", field="guided.tracking_rmse_m"),
    at_most("oscillation_growth", 0.0, "1/s", field="guided.oscillation_growth_per_s"),
    at_most("oscillation_growth_rel_error", 0.15, "1", field="guided.oscillation_growth_rel_error"),
)


@register("arm-admittance-payload", "Hand guiding with a 1.5 kg payload: the tool's drift in 10 s with no hand, without and with the calibrated compensation, and arm-admittance's hand profile compensated")
def run_arm_admittance_payload(options: RunOptions, report: ScenarioReport) -> None:
    options.progress.start("admittance with payload")
    report.judge(payload_guidance(options.duration, options.recorder), ARM_ADMITTANCE_PAYLOAD_TARGETS)
