"""Scenarios on the MuJoCo tilted-rotor hexarotor: flight, the core's laws at the probe, contact."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from interaction import (
    Formulation,
    PoseReference,
    SpatialAdmittance,
    SpatialImpedance,
)
from interaction.trajectory import min_jerk
from platforms.hexarotor import Allocator
from platforms.hexarotor.flight_controller import FlightGains, FlightSetpoint
from sims.plants.hexarotor import DRAG
from sims.plants.scene_recording import SceneRecording
from sims.rigs.hands import one_minus_cosine_gust, probe_push
from sims.rigs.hexarotor import HOVER, FlightLoop, attitude_error_deg, log_vehicle_scene, new_sim, tool_state, vehicle
from sims.rigs.probe_ft import probe_sim
from sims.rigs.tunings import HEX_ADMITTANCE_GAINS, HEX_IMPEDANCE_GAINS, HEX_PERIOD
from sims.rigs.wall_mission import HEX_WALL_CONTACT_TARGETS, wall_contact
from sims.scenarios import RunOptions, register
from sims.tooling.identification import SecondOrder, admittance_response, identify_least_squares, over_window, relative_error
from sims.tooling.plots import Panel, save_figure
from sims.tooling.report import ScenarioReport, at_most, equal, reported

# --------------------------------------------------------------------------------------------
# hex-hover-tilted and hex-pose-tracking: the onboard flight controller
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TiltedHover:
    """How well the tilted hover held, after settling (NaN: the run ended before ``settle``)."""

    position_error_max_m: float
    """Largest distance from HOVER."""
    attitude_error_max_deg: float
    """Largest rotation from the set attitude."""
    rotor_thrust_max_N: float
    """Largest rotor thrust at the end."""
    saturated_ticks: int
    """Ticks on which the allocation saturated."""
    allocation_torque_residual_max_Nm: float
    """Largest |A f − τ_MuJoCo| over the flight: the allocation matrix A times the thrusts MuJoCo
    applied, against the torque MuJoCo's actuators applied (moment arms and reaction torques)."""
    allocation_force_residual_max_N: float
    """The same for the force."""


def tilted_hover(duration: float = 5.0, settle: float = 2.5, recorder=None) -> TiltedHover:
    """Hold HOVER at 10° roll, 20° pitch (full actuation: no translation needed to tilt); the
    thrusts are unequal there, so the rotors' reaction torques do not cancel in A f."""
    sim = new_sim()
    loop = FlightLoop(sim)
    attitude = pin.rpy.rpyToMatrix(math.radians(10.0), math.radians(20.0), 0.0)
    setpoint = FlightSetpoint(HOVER.copy(), attitude)
    scene = SceneRecording.of(recorder, sim.model, robot="airframe")
    allocation = vehicle().allocation
    steps = int(round(duration / HEX_PERIOD))
    times, position_errors, attitude_errors, residuals = np.empty(steps), np.empty(steps), np.empty(steps), np.empty((steps, 6))
    saturated = 0
    for k in range(steps):
        state = loop.fly(setpoint)
        saturated += loop.last.saturated
        times[k] = sim.time
        position_errors[k] = np.linalg.norm(state.T_world_body.translation - HOVER)
        attitude_errors[k] = attitude_error_deg(state.T_world_body.rotation, attitude)
        residuals[k] = np.abs(allocation @ sim.actuator_thrusts() - sim.actuator_wrench_body())
        if recorder is not None and k % 5 == 0:
            recorder.log("hex_hover_tilted/position_error", sim.time, state.T_world_body.translation - HOVER)
            recorder.log("hex_hover_tilted/rotor_thrusts", sim.time, state.thrusts)
        if scene is not None and scene.due(sim.time):
            log_vehicle_scene(scene, sim, loop.last.wrench, pin.SE3(attitude, HOVER))
    return TiltedHover(
        over_window(times, position_errors, settle),
        over_window(times, attitude_errors, settle),
        float(np.max(sim.data.act[:6])),
        saturated,
        over_window(times, residuals[:, 3:], settle),
        over_window(times, residuals[:, :3], settle),
    )


HOVER_TILTED_TARGETS = (
    at_most("position_error_max_m", 0.01, "m"),
    at_most("attitude_error_max_deg", 0.5, "deg"),
    reported("rotor_thrust_max_N", "N"),
    at_most("allocation_torque_residual_max_Nm", 1e-6, "N·m"),
    at_most("allocation_force_residual_max_N", 1e-6, "N"),
)


@register("hex-hover-tilted", "Fully actuated hover at 20° pitch and 10° roll on the onboard flight controller")
def run_hex_hover_tilted(options: RunOptions, report: ScenarioReport) -> None:
    report.judge(tilted_hover(options.duration or 5.0, recorder=options.recorder), HOVER_TILTED_TARGETS)
    report.notes.append("errors are taken after 2.5 s of settling from level hover; the allocation residuals compare A f with the wrench MuJoCo's actuators applied")


@dataclass(frozen=True)
class PoseTracking:
    """Tracking errors over the move and the hold."""

    position_rmse_m: float
    """RMS distance from the set position."""
    attitude_rmse_deg: float
    """RMS rotation from the set attitude."""


def pose_tracking(duration: float = 6.0, move_time: float = 4.0, recorder=None) -> PoseTracking:
    """Translate 1 m along x while yawing 30°, minimum-jerk over ``move_time``, then hold."""
    sim = new_sim()
    loop = FlightLoop(sim)
    distance, yaw = np.array((1.0, 0.0, 0.0)), math.radians(30.0)
    scene = SceneRecording.of(recorder, sim.model, robot="airframe")
    position_errors, attitude_errors = [], []
    for k in range(int(round(duration / HEX_PERIOD))):
        s, ds, dds = min_jerk(sim.time / move_time)
        rate, accel = ds / move_time, dds / move_time**2
        setpoint = FlightSetpoint(
            HOVER + s * distance,
            pin.rpy.rpyToMatrix(0.0, 0.0, s * yaw),
            rate * distance if sim.time < move_time else np.zeros(3),
            accel * distance if sim.time < move_time else np.zeros(3),
            np.array((0.0, 0.0, rate * yaw if sim.time < move_time else 0.0)),
            np.array((0.0, 0.0, accel * yaw if sim.time < move_time else 0.0)),
        )
        state = loop.fly(setpoint)
        position_errors.append(np.linalg.norm(state.T_world_body.translation - setpoint.position))
        attitude_errors.append(attitude_error_deg(state.T_world_body.rotation, setpoint.attitude))
        if recorder is not None and k % 5 == 0:
            recorder.log("hex_pose_tracking/position", sim.time, state.T_world_body.translation)
            recorder.log("hex_pose_tracking/position_error", sim.time, position_errors[-1])
        if scene is not None and scene.due(sim.time):
            log_vehicle_scene(scene, sim, loop.last.wrench, pin.SE3(setpoint.attitude, setpoint.position))
    if sim.time < move_time:
        return PoseTracking(math.nan, math.nan)  # cut short of the move's end: no figure
    return PoseTracking(float(np.sqrt(np.mean(np.square(position_errors)))), float(np.sqrt(np.mean(np.square(attitude_errors)))))


POSE_TRACKING_TARGETS = (at_most("position_rmse_m", 0.005, "m"), at_most("attitude_rmse_deg", 1.5, "deg"))


@register("hex-pose-tracking", "Translate 1 m while yawing 30° (minimum jerk, 4 s) on the onboard flight controller")
def run_hex_pose_tracking(options: RunOptions, report: ScenarioReport) -> None:
    report.judge(pose_tracking(options.duration or 6.0, recorder=options.recorder), POSE_TRACKING_TARGETS)


# --------------------------------------------------------------------------------------------
# hex-impedance: the core's 6-D impedance at the probe tip, identified from a push
# --------------------------------------------------------------------------------------------


HEX_PUSH_RECORD = 3.0  # [s]: the fit needs the 0.2–0.8 s push and its decay


def impedance_push(duration: float = 5.0, recorder=None) -> SecondOrder:
    """A half-sine 4 N push along the probe on the hovering vehicle; least-squares m [kg], b [N·s/m], k [N/m] along tool z."""
    sim = probe_sim()
    loop = FlightLoop(sim)
    reference = PoseReference(sim.T_world_body * vehicle().body.T_body_tool)
    law = SpatialImpedance(HEX_IMPEDANCE_GAINS, formulation=Formulation.TASK_DYNAMICS)  # the allocation is the limit
    direction = reference.T_world_desired.rotation[:, 2]

    def push(t: float) -> np.ndarray:
        phase = (t - 0.2) / 0.6
        return 4.0 * math.sin(math.pi * phase) * direction if 0 <= phase <= 1 else np.zeros(3)

    sim.hand = push
    scene = SceneRecording.of(recorder, sim.model, robot="airframe")
    rows = []
    for k in range(int(round(duration / HEX_PERIOD))):
        loop.impede(law, reference)
        tool = tool_state(sim.state())
        error = pin.log6(reference.T_world_desired.actInv(tool.T_world_tool)).vector
        force = tool.T_world_tool.rotation.T @ push(sim.time)
        rows.append((tool.accel_tool[2], tool.twist_tool[2], error[2], force[2]))
        if recorder is not None and k % 5 == 0:
            recorder.log("hex_impedance/error", sim.time, error)
        if scene is not None and scene.due(sim.time):
            log_vehicle_scene(scene, sim, loop.last.wrench, reference.T_world_desired)
    if duration < HEX_PUSH_RECORD:
        return SecondOrder(math.nan, math.nan, math.nan)
    rows = np.array(rows)
    return identify_least_squares(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])


@dataclass(frozen=True)
class HexImpedanceFigures:
    """The identified impedance along the probe against HEX_IMPEDANCE_GAINS, |identified − desired| / |desired| (dimensionless)."""

    inertia_rel_error: float
    """Inertia."""
    damping_rel_error: float
    """Damping."""
    stiffness_rel_error: float
    """Stiffness."""


HEX_IMPEDANCE_TARGETS = tuple(at_most(f"{name}_rel_error", 0.05, "1") for name in ("inertia", "damping", "stiffness"))


@register("hex-impedance", "The core's 6-D impedance at the probe tip in free flight: inertia, damping, stiffness from a push")
def run_hex_impedance(options: RunOptions, report: ScenarioReport) -> None:
    fit = impedance_push(options.duration or 5.0, options.recorder)
    g = HEX_IMPEDANCE_GAINS
    figures = HexImpedanceFigures(relative_error(fit.mass, g.inertia[2, 2]), relative_error(fit.damping, g.damping[2, 2]), relative_error(fit.stiffness, g.stiffness[2, 2]))
    report.judge(figures, HEX_IMPEDANCE_TARGETS)


# --------------------------------------------------------------------------------------------
# hex-wall-contact: approach, touch, hold 5 N for 10 s, slide 0.3 m, retreat (hybrid at the probe)
# --------------------------------------------------------------------------------------------


@register("hex-wall-contact", "Approach a wall, touch with the probe, hold 5 N for 10 s, slide 0.3 m, retreat (hybrid motion/force)", in_demo=True)
def run_hex_wall_contact(options: RunOptions, report: ScenarioReport) -> None:
    options.progress.start("wall contact")
    report.judge(wall_contact(options.recorder, options.progress, duration=options.duration or math.inf, plot=options.plot), HEX_WALL_CONTACT_TARGETS)


# --------------------------------------------------------------------------------------------
# hex-saturation: a demand beyond the rotors; hex-gust: a gust in hover
# --------------------------------------------------------------------------------------------


DEMAND_START, DEMAND_END = 1.0, 2.0  # [s] the infeasible demand
ROTOR_SETTLING = 0.1  # [s] ≈ 3 rotor time constants: the plant's thrusts reach the allocation's


@dataclass(frozen=True)
class Saturation:
    """What the allocation kept and gave up under an infeasible demand, read from the wrench the
    plant received (MuJoCo's actuator forces through their moment arms)."""

    thrust_limit_violations: int
    """Ticks on which the allocation commanded a thrust outside [0, f_max] (MuJoCo's ctrlrange
    would clip it silently: the priorities below then fail)."""
    priority_torque_error_Nm: float
    """Largest |τ_plant − τ_demand| while the demand lasted (after the rotors' settling)."""
    priority_vertical_force_error_N: float
    """Largest |f_z,plant − f_z,demand| over the same window."""
    lateral_force_shortfall_N: float
    """Largest f_y,demand − f_y,plant: the lateral force given up."""
    tilt_max_deg: float
    """Largest tilt from level over the run."""
    final_position_error_m: float
    """Distance from HOVER at the end (NaN if the run ends within 2 s of the demand's end)."""


def saturation(duration: float = 6.0, recorder=None, plot=None) -> Saturation:
    """Hover, then ask for 50 N sideways at the probe tip for 1 s (3 × what the rotors give); with
    ``plot``, the figure of the allocation against its bounds (:func:`_plot_saturation`)."""
    sim = new_sim()
    loop = FlightLoop(sim)
    setpoint = FlightSetpoint(HOVER.copy(), np.eye(3))
    model = vehicle()
    scene = SceneRecording.of(recorder, sim.model, robot="airframe")
    steps = int(round(duration / HEX_PERIOD))
    times, demands, received, thrusts = np.empty(steps), np.empty((steps, 6)), np.empty((steps, 6)), np.empty((steps, model.rotor_count))
    violations, tilt_max = 0, 0.0
    for k in range(steps):
        t = sim.time
        state = sim.state()
        wrench = loop.flight.wrench(state.T_world_body, state.twist_body, setpoint, saturated=loop.last is not None and loop.last.saturated)
        if DEMAND_START <= t < DEMAND_END:
            wrench = wrench + np.r_[0.0, 50.0, 0.0, 0.0, 0.0, 0.0]  # demanded on top of the autopilot's
        loop.apply_body_wrench(wrench)
        times[k], demands[k], received[k] = t, wrench, sim.actuator_wrench_body()
        commanded = thrusts[k] = loop.last.thrusts
        violations += int(np.any(commanded < -1e-9) or np.any(commanded > model.thrust_max + 1e-9))
        tilt_max = max(tilt_max, attitude_error_deg(state.T_world_body.rotation, np.eye(3)))
        if recorder is not None and k % 5 == 0:
            recorder.log("hex_saturation/rotor_thrusts", t, sim.actuator_thrusts())
            recorder.log("hex_saturation/received_wrench", t, received[k])
        if scene is not None and scene.due(sim.time):
            log_vehicle_scene(scene, sim, loop.last.wrench, pin.SE3(np.eye(3), HOVER))
    shortfall = demands - received
    if plot is not None:
        _plot_saturation(plot, times, thrusts, model.thrust_max, demands, received)
    window = (DEMAND_START + ROTOR_SETTLING, DEMAND_END)
    recovered = times[-1] >= DEMAND_END + 2.0  # else the final error says nothing of the recovery
    return Saturation(
        violations,
        over_window(times, np.max(np.abs(shortfall[:, 3:]), axis=1), *window),
        over_window(times, np.abs(shortfall[:, 2]), *window),
        over_window(times, shortfall[:, 1], *window),
        tilt_max,
        float(np.linalg.norm(sim.T_world_body.translation - HOVER)) if recovered else math.nan,
    )


def _plot_saturation(path, times: np.ndarray, thrusts: np.ndarray, thrust_max: np.ndarray, demands: np.ndarray, received: np.ndarray) -> None:
    """The commanded rotor thrusts against their bounds [0, f_max], and the body wrench demanded
    against the one the plant received (MuJoCo's): lateral force given up, lift and torque kept."""
    bounds = [("f_max", times, np.full_like(times, float(np.max(thrust_max)))), ("0", times, np.zeros_like(times))]
    panels = [
        Panel(f"commanded thrusts of the {thrusts.shape[1]} rotors, bounds 0 and f_max = {np.max(thrust_max):g} N (flat lines)", "t [s]", "[N]", [*bounds, *((f"rotor {i}", times, thrusts[:, i]) for i in range(thrusts.shape[1]))]),
        Panel("body force: demanded vs received", "t [s]", "[N]", [(f"{label} {axis}", times, wrench[:, i]) for i, axis in ((1, "f_y"), (2, "f_z")) for label, wrench in (("demanded", demands), ("received", received))]),
        Panel(f"body torque: received − demanded (kept, after the rotors' {ROTOR_SETTLING:g} s lag)", "t [s]", "[N·m]", [(axis, times, received[:, 3 + i] - demands[:, 3 + i]) for i, axis in enumerate(("τ_x", "τ_y", "τ_z"))]),
    ]
    save_figure(path, panels, title=f"hex-saturation: 50 N sideways demanded {DEMAND_START:g}–{DEMAND_END:g} s")


SATURATION_TARGETS = (
    equal("thrust_limit_violations", 0.0),
    at_most("priority_torque_error_Nm", 0.05, "N·m"),
    at_most("priority_vertical_force_error_N", 0.5, "N"),
    reported("lateral_force_shortfall_N", "N"),
    at_most("tilt_max_deg", 5.0, "deg"),
    at_most("final_position_error_m", 0.05, "m"),
)


@register("hex-saturation", "Demand 50 N sideways (beyond the rotors) in hover: bounds kept, torque and lift kept, lateral force given up")
def run_hex_saturation(options: RunOptions, report: ScenarioReport) -> None:
    report.judge(saturation(options.duration or 6.0, options.recorder, options.plot), SATURATION_TARGETS)


GUST_PEAK, GUST_START, GUST_LENGTH = 15.0, 1.0, 0.5  # [N], [s], [s]
RECOVERY_BAND = 0.01  # [m]


@dataclass(frozen=True)
class Gust:
    """The hovering vehicle's excursion under the gust, and the position loop's closed form."""

    max_deviation_m: float
    """Largest distance from HOVER."""
    recovery_time_s: float
    """From the gust's start to the last tick outside 1 cm of HOVER (NaN: not back by the end)."""
    max_deviation_closed_form_m: float
    """The same from the position loop's closed form (below)."""
    recovery_time_closed_form_s: float
    """The same from the closed form."""

    @property
    def max_deviation_rel_error(self) -> float:
        """|measured − closed form| / closed form (dimensionless)."""
        return relative_error(self.max_deviation_m, self.max_deviation_closed_form_m)

    @property
    def recovery_time_rel_error(self) -> float:
        """|measured − closed form| / closed form (dimensionless)."""
        return relative_error(self.recovery_time_s, self.recovery_time_closed_form_s)


def position_loop_response(times: np.ndarray, force: np.ndarray) -> np.ndarray:
    """x(t) of the flight controller's position loop under a force along one axis, in closed form:
    m ẍ = f − c ẋ − m (K_v ẋ + K_p x + K_i ∫x), so X/F = s / (m s³ + (m K_v + c) s² + m K_p s + m K_i)
    (FlightGains, the vehicle's mass, the plant's linear drag c; rotor lag compensated, no saturation)."""
    import scipy.signal  # here: a second's import that only this closed form needs

    g, m = FlightGains(), vehicle().mass
    system = scipy.signal.lti([1.0, 0.0], [m, m * g.velocity + DRAG, m * g.position, m * g.integral])
    return scipy.signal.lsim(system, force, times)[1]


def recovery_time(times: np.ndarray, deviations: np.ndarray) -> float:
    """From the gust's start to the last sample outside RECOVERY_BAND; NaN if the record ends outside it."""
    outside = np.flatnonzero(deviations > RECOVERY_BAND)
    if len(outside) and outside[-1] == len(deviations) - 1:
        return math.nan
    return float(times[outside[-1]] - GUST_START) if len(outside) else 0.0


def gust(duration: float = 6.0, recorder=None) -> Gust:
    """A 1-cosine gust of 15 N peak along +x (0.5 s) hits the hovering vehicle at t = 1 s."""
    sim = new_sim()
    loop = FlightLoop(sim)
    setpoint = FlightSetpoint(HOVER.copy(), np.eye(3))

    wind = one_minus_cosine_gust(np.array((GUST_PEAK, 0.0, 0.0)), start=GUST_START, length=GUST_LENGTH)
    sim.wind = wind
    scene = SceneRecording.of(recorder, sim.model, robot="airframe")
    times, deviations = [], []
    for k in range(int(round(duration / HEX_PERIOD))):
        state = loop.fly(setpoint)
        times.append(sim.time)
        deviations.append(float(np.linalg.norm(state.T_world_body.translation - HOVER)))
        if recorder is not None and k % 5 == 0:
            recorder.log("hex_gust/deviation", sim.time, deviations[-1])
            recorder.log("hex_gust/wind", sim.time, wind(sim.time))
        if scene is not None and scene.due(sim.time):
            log_vehicle_scene(scene, sim, loop.last.wrench, pin.SE3(np.eye(3), HOVER))
    times, deviations = np.array(times), np.array(deviations)
    closed_times = np.arange(0.0, 10.0, HEX_PERIOD)
    closed = np.abs(position_loop_response(closed_times, np.array([wind(t)[0] for t in closed_times])))
    peak_time = closed_times[np.argmax(closed)]
    return Gust(
        over_window(times, deviations, 0.0, peak_time + 0.5),  # NaN if the run ends before the peak
        recovery_time(times, deviations),
        float(np.max(closed)),
        recovery_time(closed_times, closed),
    )


GUST_TARGETS = (
    reported("max_deviation_m", "m"),
    reported("recovery_time_s", "s"),
    at_most("max_deviation_rel_error", 0.3, "1"),  # the closed form leaves out the rotors' residual lag: +22 % measured
    at_most("recovery_time_rel_error", 0.25, "1"),
    reported("max_deviation_closed_form_m", "m"),
    reported("recovery_time_closed_form_s", "s"),
)


@register("hex-gust", "A 15 N gust (0.5 s) on the hovering vehicle: deviation and recovery to within 1 cm, against the position loop's closed form")
def run_hex_gust(options: RunOptions, report: ScenarioReport) -> None:
    report.judge(gust(options.duration or 6.0, options.recorder), GUST_TARGETS)
    report.notes.append("closed form: X/F = s / (m s³ + (m K_v + c) s² + m K_p s + m K_i), the position loop with the plant's drag; rotor lag and the 2 ms period left out")


# --------------------------------------------------------------------------------------------
# hex-admittance: seed 000's "admittance control of a quadrotor", on the fully actuated vehicle
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AdmittancePush:
    """How the probe tip followed the admittance equation under the push (NaN: cut short)."""

    tracking_rmse_m: float
    """RMS of |tip − reference|, the reference being 𝔐 z̈ + 𝔅 ż + 𝔎 z = Jexp(z)ᵀ w_push solved by
    scipy (:func:`admittance_response`), driven by the push the plant applied."""
    tracking_max_m: float
    """Largest |tip − reference|."""
    final_offset_m: float
    """Tip's distance from its start at the end."""
    decay_rate_per_s: float
    """−b/2m of m ÿ + b ẏ + k y = f_y fitted (least squares) to the tip's sideways motion."""
    decay_rate_model_per_s: float
    """The decay rate the gains set, −𝔅/2𝔐."""

    @property
    def decay_rate_rel_error(self) -> float:
        """|fitted − (−𝔅/2𝔐)| / (𝔅/2𝔐) (dimensionless)."""
        return relative_error(self.decay_rate_per_s, self.decay_rate_model_per_s)


PUSH_END = 4.5  # [s] probe_push lets go


def admittance_push(duration: float = 8.0, recorder=None) -> AdmittancePush:
    """A person pushes the probe tip (6 N sideways, then 4 N along the probe); the admittance's
    compliant frame is flown by the onboard position/attitude loops; compared with the equation."""
    sim = probe_sim()
    loop = FlightLoop(sim)
    T_body_tool = vehicle().body.T_body_tool
    reference = PoseReference(sim.T_world_body * T_body_tool)
    admittance = SpatialAdmittance(HEX_ADMITTANCE_GAINS, period=HEX_PERIOD)
    push = probe_push()
    sim.hand = push
    scene = SceneRecording.of(recorder, sim.model, robot="airframe")
    steps = int(round(duration / HEX_PERIOD))
    times, forces, tips = np.empty(steps), np.empty((steps, 3)), np.empty((steps, 3))
    for k in range(steps):
        state = sim.state()
        compliant = admittance.step(tool_state(state), reference).reference
        forces[k] = push(sim.time)  # what the plant applies over this period
        loop.fly(FlightSetpoint.from_pose_reference(compliant, T_body_tool), cancel_measured_wrench=True)
        times[k], tips[k] = sim.time, sim.tip_pose().translation
        if recorder is not None and k % 5 == 0:
            recorder.log("hex_admittance/tip_offset", sim.time, tips[k] - reference.T_world_desired.translation)
        if scene is not None and scene.due(sim.time):
            log_vehicle_scene(scene, sim, loop.last.wrench, compliant.T_world_desired)
    g = HEX_ADMITTANCE_GAINS
    predicted = admittance_response(g.inertia, g.damping, g.stiffness, reference.T_world_desired, times, forces)
    errors = np.linalg.norm(tips - predicted, axis=1)
    sideways = tips[:, 1] - reference.T_world_desired.translation[1]
    velocity = np.gradient(sideways, times)
    fit = identify_least_squares(np.gradient(velocity, times), velocity, sideways, forces[:, 1])
    complete = times[-1] >= PUSH_END + 1.0
    return AdmittancePush(
        float(np.sqrt(np.mean(np.square(errors)))) if complete else math.nan,
        float(np.max(errors)),
        float(np.linalg.norm(tips[-1] - reference.T_world_desired.translation)),
        -fit.damping / (2 * fit.mass) if complete else math.nan,
        -g.damping[1, 1] / (2 * g.inertia[1, 1]),
    )


HEX_ADMITTANCE_TARGETS = (
    at_most("tracking_rmse_m", 0.01, "m"),
    reported("tracking_max_m", "m"),
    at_most("decay_rate_rel_error", 0.15, "1"),
    reported("decay_rate", "1/s", field="decay_rate_per_s"),
    reported("decay_rate_model", "1/s", field="decay_rate_model_per_s"),
)


@register("hex-admittance", "A push on the probe in hover: the vehicle yields through its onboard position loop as the admittance predicts")
def run_hex_admittance(options: RunOptions, report: ScenarioReport) -> None:
    report.judge(admittance_push(options.duration or 8.0, options.recorder), HEX_ADMITTANCE_TARGETS)
    report.notes.append(
        "the onboard loops cancel the F/T-measured push (feed-forward), so the admittance alone decides how the vehicle yields;"
        " without it the 6 rad/s position loop is itself pushed aside by F/(m ω²) ≈ 5 cm for 6 N."
    )


# --------------------------------------------------------------------------------------------
# hex-rotor-failure: one rotor fails in hover; reallocate on five, tilt to hover, land
# --------------------------------------------------------------------------------------------

FAILED_ROTOR = 2
GEAR_HEIGHT = 0.135  # [m] from the body origin to the bottom of the landing gear


@dataclass(frozen=True)
class RotorFailure:
    """How the vehicle came down on five rotors."""

    landed: float
    """1.0 when it rests upright on the floor after a soft, controlled touchdown, else 0.0."""
    max_tilt_deg: float
    """Largest tilt from level in flight."""
    hover_tilt_deg: float
    """The tilt five-rotor hover needs (the one lift axis from vertical)."""
    landing_time_s: float
    """When it touched the floor (NaN if never)."""
    touchdown_speed_m_per_s: float
    """Speed at touchdown (NaN if never)."""


def rotor_failure(duration: float = 12.0, *, detection_delay: float = 0.05, recorder=None) -> RotorFailure:
    """Rotor FAILED_ROTOR stops at t = 1 s; after ``detection_delay`` the allocator drops it and the
    autopilot flies the five rotors along their one lift direction (tilting ≈ 16° to hover), holds,
    descends and lands; the motors stop on touchdown."""
    sim = new_sim()
    loop = FlightLoop(sim)
    failed = Allocator(vehicle(), failed_rotors=(FAILED_ROTOR,))
    direction = failed.hover_thrust_direction()
    up = np.array((0.0, 0.0, 1.0))
    t_fail, t_detect, t_descend = 1.0, 1.0 + detection_delay, 4.0
    descent = None
    tilt_max, landed_at, touchdown_speed = 0.0, math.nan, math.nan
    scene = SceneRecording.of(recorder, sim.model, robot="airframe")
    for k in range(int(round(duration / HEX_PERIOD))):
        t = sim.time
        if t >= t_fail:
            sim.failed_rotors = {FAILED_ROTOR}
        if t >= t_detect and loop.allocator is not failed:
            loop.allocator = failed
            loop.flight.thrust_axis = direction
        if t < t_descend:
            setpoint = FlightSetpoint(HOVER.copy(), np.eye(3))
        else:
            if descent is None:
                descent = (t, sim.T_world_body.translation.copy())
            start_time, start = descent
            s, ds, dds = min_jerk((t - start_time) / 5.0)
            target = np.array((start[0], start[1], GEAR_HEIGHT - 0.05))  # aim slightly below the floor: touch down
            setpoint = FlightSetpoint(start + s * (target - start), np.eye(3), ds / 5.0 * (target - start), dds / 25.0 * (target - start))
        state = sim.state()
        if math.isnan(landed_at) and sim.on_floor():
            landed_at, touchdown_speed = t, float(np.linalg.norm(state.T_world_body.rotation @ state.twist_body[:3]))
        if not math.isnan(landed_at):
            sim.step(np.zeros(6), HEX_PERIOD)  # on the ground: motors off
        else:
            loop.fly(setpoint)
            tilt_max = max(tilt_max, attitude_error_deg(state.T_world_body.rotation, np.eye(3)))
        if recorder is not None and k % 5 == 0:
            recorder.log("hex_rotor_failure/position", t, state.T_world_body.translation)
            recorder.log("hex_rotor_failure/rotor_thrusts", t, state.thrusts)
        if scene is not None and scene.due(sim.time):
            log_vehicle_scene(scene, sim, np.zeros(6) if not math.isnan(landed_at) else loop.last.wrench, pin.SE3(setpoint.attitude, setpoint.position))
    final = sim.state()
    upright = attitude_error_deg(final.T_world_body.rotation, np.eye(3)) < 45.0
    resting = float(np.linalg.norm(final.twist_body)) < 0.05 and sim.on_floor()
    soft = touchdown_speed < 0.5 and landed_at >= t_descend  # a controlled descent, not a fall
    return RotorFailure(float(resting and upright and soft), tilt_max, math.degrees(math.acos(direction @ up)), landed_at, touchdown_speed)


ROTOR_FAILURE_TARGETS = (
    equal("landed", 1.0),
    reported("max_tilt_deg", "deg"),
    reported("hover_tilt_deg", "deg"),
    reported("landing_time_s", "s"),
    reported("touchdown_speed_m_per_s", "m/s"),
)


@register("hex-rotor-failure", "Rotor 3 of 6 fails in hover (detected after 50 ms): five-rotor flight along the one lift axis, descent and landing")
def run_hex_rotor_failure(options: RunOptions, report: ScenarioReport) -> None:
    report.judge(rotor_failure(options.duration or 12.0, recorder=options.recorder), ROTOR_FAILURE_TARGETS)
