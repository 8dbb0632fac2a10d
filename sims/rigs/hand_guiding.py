"""Hand guiding the arm (seed 000/001): a person pushes the tool, the admittance yields, the
resolved-rate IK and the embedded joint servo follow; compared with an independent reference:
the admittance equation solved by scipy, driven by the force the plant applied
(:func:`sims.tooling.identification.admittance_response`, not a second instance of the law).

Shared by arm-admittance (in-process) and arm-zenoh-admittance (plant and controller over Zenoh).
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from interaction import PoseReference
from platforms.arm.controllers import ArmAdmittanceController, ServoReference
from platforms.arm.model import HOME
from sims.plants.arm import build_arm_model
from sims.plants.scene_recording import SceneRecording
from sims.rigs.arm import arm_model, log_arm_scene, tool_pose
from sims.rigs.hands import hand_guide
from sims.rigs.tunings import ARM_ADMITTANCE_GAINS, ARM_PERIOD
from sims.rigs.wrist_ft import RealisticWristSim
from sims.tooling.identification import admittance_response, relative_error
from sims.tooling.plots import Panel, save_figure

RELEASE_TIME = 4.8  # [s] the hand has let go (hand_guide ends at 4.6 s)


def decay_rate(times: np.ndarray, signal: np.ndarray) -> float:
    """Slope of log|peak| over the successive extrema of an oscillation [1/s] (< 0: decaying)."""
    magnitude = np.abs(signal)
    peaks = np.flatnonzero((magnitude[1:-1] > magnitude[:-2]) & (magnitude[1:-1] >= magnitude[2:])) + 1
    peaks = peaks[magnitude[peaks] > 1e-6]
    if len(peaks) < 3:
        return math.nan
    slope, _ = np.polyfit(times[peaks], np.log(magnitude[peaks]), 1)
    return float(slope)


@dataclass(frozen=True)
class GuidedRun:
    """One hand-guiding run, one entry per period: simulated time at its end [s], the hand's force
    over it (world [N]), the tool tip at its end and the admittance model's (world [m],
    :func:`admittance_response`); the start pose and the servo's natural frequency [Hz]."""

    times: np.ndarray
    forces_world: np.ndarray
    tool_positions: np.ndarray
    model_positions: np.ndarray
    T_desired: pin.SE3
    servo_hz: float

    def figures(self) -> AdmittanceGuidance:
        return admittance_figures(self.times, self.forces_world, self.tool_positions, self.T_desired, self.servo_hz, model_positions=self.model_positions)


def guide(
    duration: float = 8.0, recorder=None, progress=None, *, period: float = ARM_PERIOD, delay_ticks: int = 0, predict: bool = True
) -> GuidedRun:
    """Hand guiding through admittance → resolved-rate IK → embedded servo.

    ``delay_ticks`` d: the reference computed from the state of tick k is applied over period k + d,
    and the arm holds where it started before the first is due — a networked plant's timing
    contract (:mod:`sims.servers.plant_server`), in one process; with ``predict`` the controller is
    told the delay (``actuation_delay`` = d h) as the remote one is.

    With a ``recorder`` that writes a file, the run's 3-D scene is recorded too (:mod:`sims.plants.scene_recording`):
    the arm, the tool and desired frames, the hand's force and the F/T reading at the tool tip, and
    the admittance model's prediction of the tool (a point and its path) beside the tool's own path.
    """
    sim = RealisticWristSim(build_arm_model(None), HOME)
    T_desired = sim.tool_tip_pose()
    sim.hand = hand_guide()
    reference = PoseReference(tool_pose(HOME))  # the controller's own model, as the remote one builds it (the figures use MuJoCo's T_desired)
    controller = ArmAdmittanceController(arm_model(), ARM_ADMITTANCE_GAINS, reference, HOME, period=period, actuation_delay=delay_ticks * period if predict else 0.0)
    in_flight = collections.deque([ServoReference(HOME, np.zeros_like(HOME), np.zeros_like(HOME))] * delay_ticks)  # the hold before the first is due
    scene = SceneRecording.of(recorder, sim.model, robot="base")
    steps = int(round(duration / period))
    times, forces, positions = np.empty(steps), np.empty((steps, 3)), np.empty((steps, 3))
    for k in range(steps):
        in_flight.append(controller.step(sim.state()))
        servo = in_flight.popleft()
        forces[k] = sim.hand(sim.time)  # what the plant applies over this period
        sim.step_servo(servo.position, servo.velocity, period, servo.accel)
        times[k] = sim.time
        positions[k] = sim.tool_tip_pose().translation
        if recorder is not None and k % 5 == 0:
            recorder.log("arm_admittance/tool_offset", sim.time, positions[k] - T_desired.translation)
            recorder.log("arm_admittance/hand_force", sim.time, forces[k])
        if scene is not None and scene.due(sim.time):
            log_arm_scene(scene, sim, T_desired, hand_force_world=forces[k])
        if progress is not None and k % 200 == 0:
            progress.update(k, steps)
    g = ARM_ADMITTANCE_GAINS
    model_positions = admittance_response(g.inertia, g.damping, g.stiffness, T_desired, times, forces)
    if recorder is not None:
        for k in range(0, steps, 5):
            recorder.log("arm_admittance/model_offset", times[k], model_positions[k] - T_desired.translation)
    if scene is not None:
        for k in np.flatnonzero([scene.due(t) for t in times]):
            scene.log_point("model", times[k], model_positions[k])
    return GuidedRun(times, forces, positions, model_positions, T_desired, sim.servo_frequency)


def admittance_guidance(duration: float = 8.0, recorder=None, progress=None, *, period: float = ARM_PERIOD, plot: Path | None = None) -> AdmittanceGuidance:
    """:func:`guide`'s run compared with the reference; with a ``plot`` path, its figure is drawn there
    (:func:`plot_guidance`)."""
    run = guide(duration, recorder, progress, period=period)
    if plot is not None:
        offsets = run.tool_positions - run.T_desired.translation
        plot_guidance(plot, run.times, offsets, run.model_positions - run.T_desired.translation, run.forces_world)
    return run.figures()


def plot_guidance(path: Path, times: np.ndarray, tool_offsets: np.ndarray, model_offsets: np.ndarray, hand_forces: np.ndarray) -> Path:
    """arm-admittance's figure: the tool's offset from its start against the admittance model's
    (world x and y [m]), their difference [mm], and the hand's force [N], against simulated time [s]."""
    step = max(1, len(times) // 2000)  # a few thousand points per curve are plenty for a figure
    t = times[::step]
    panels = [
        Panel(
            "tool offset: measured vs the admittance model M z̈ + B ż + K z = f",
            "t [s]",
            "offset [m]",
            [(f"{label} {axis}", t, offsets[::step, i]) for i, axis in enumerate("xy") for label, offsets in (("tool", tool_offsets), ("model", model_offsets))],
        ),
        Panel("tool − model", "t [s]", "[mm]", [(axis, t, 1e3 * (tool_offsets[::step, i] - model_offsets[::step, i])) for i, axis in enumerate("xyz")]),
        Panel("the hand's force on the tool", "t [s]", "force [N]", [(axis, t, hand_forces[::step, i]) for i, axis in enumerate("xy")]),
    ]
    return save_figure(path, panels, title="arm-admittance: hand guiding through the admittance and the joint servo")


@dataclass(frozen=True)
class AdmittanceGuidance:
    """How the guided tool followed the admittance model, and the two loops' speeds."""

    tracking_rmse_m: float
    """RMS of |tool − reference| over the run (𝔐 z̈ + 𝔅 ż + 𝔎 z = Jexp(z)ᵀ w_hand, solved by scipy)."""
    tracking_max_m: float
    """Largest |tool − reference|."""
    guided_distance_max_m: float
    """Largest distance the hand moved the tool from its start."""
    oscillation_growth_per_s: float
    """Slope of log|peak| of the tool's y offset after release (< 0: decaying; NaN: never released)."""
    oscillation_growth_model_per_s: float
    """The decay rate the gains set, −𝔅/2𝔐."""
    servo_bandwidth_hz: float
    """The embedded joint servo's natural frequency."""
    admittance_natural_frequency_hz: float
    """√(𝔎/𝔐)/2π of the admittance."""

    @property
    def oscillation_growth_rel_error(self) -> float:
        """|measured − (−𝔅/2𝔐)| / (𝔅/2𝔐) (dimensionless)."""
        return relative_error(self.oscillation_growth_per_s, self.oscillation_growth_model_per_s)


def admittance_figures(
    times: np.ndarray, forces_world: np.ndarray, tool_positions: np.ndarray, T_desired: pin.SE3, servo_hz: float, *, model_positions: np.ndarray | None = None
) -> AdmittanceGuidance:
    """The arm-admittance figures from a run's hand forces and tool positions (world, one per
    period); the tool starts at rest on ``T_desired``. ``model_positions``: the reference's tool
    positions (:func:`admittance_response` of these forces) where the caller has them already.

    A run that ends before the hand lets go has no decay to read: its figures are incomplete (NaN).
    """
    g = ARM_ADMITTANCE_GAINS
    if model_positions is None:
        model_positions = admittance_response(g.inertia, g.damping, g.stiffness, T_desired, times, forces_world)
    errors = np.linalg.norm(tool_positions - model_positions, axis=1)
    offsets = tool_positions - T_desired.translation
    m, b, k = g.inertia[1, 1], g.damping[1, 1], g.stiffness[1, 1]
    released = times > RELEASE_TIME
    reached = times[-1] >= RELEASE_TIME + 2.0  # two periods of the 0.45 Hz oscillation at least
    return AdmittanceGuidance(
        tracking_rmse_m=float(np.sqrt(np.mean(errors**2))) if reached else math.nan,
        tracking_max_m=float(np.max(errors)),
        guided_distance_max_m=float(np.max(np.linalg.norm(offsets, axis=1))),
        oscillation_growth_per_s=decay_rate(times[released], offsets[released, 1]) if reached else math.nan,
        oscillation_growth_model_per_s=-b / (2 * m),
        servo_bandwidth_hz=servo_hz,
        admittance_natural_frequency_hz=math.sqrt(k / m) / (2 * math.pi),
    )
