"""``interact view NAME``: a scenario's MuJoCo model in MuJoCo's passive viewer, its controller
run in real time, the mouse as the person's hand.

Where it lives: a leaf beside the scenarios (rank 4, like :mod:`sims.benchmarks`). It assembles
loops from the rigs (plants, tunings, the arm's and the vehicle's loops), which tooling may not
import, and it is no registered experiment, so it is not a scenario; nothing but the CLI imports it.

The mouse. At every ``viewer.sync()`` MuJoCo's passive viewer zeroes ``data.xfrc_applied`` and writes
the user's perturbation into the selected body's row (``Simulate::Sync``: ``mjv_applyPerturbForce``:
Ctrl + right drag pulls the grabbed point towards the cursor with a spring, Ctrl + left drag twists;
a force at the body's centre of mass and a torque). The plants write ``xfrc_applied`` only for their
scripted hands, which a view leaves unset, so the row stays as the viewer wrote it until the next
sync; the hexarotor's air drag owns its airframe's force row, so a push there is handed to it as
wind (a force at the same centre of mass). MuJoCo's F/T sensors measure the constraint wrench
between the sensor's body and its parent, so a push on the tool (arm) or the probe and its tip ball
(hexarotor) is what the sensor measures and the law yields to, as it does to the scripted hand; a
push on a link before the sensor moves the robot without the law feeling it (the overlay says
which). A push is clipped to :data:`MAX_PUSH_FORCE` and :data:`MAX_PUSH_TORQUE`, a non-finite one
dropped; both are counted.

Real time. Each frame runs the control ticks that bring simulated time up to the wall-clock time
since the start, then sleeps to the next frame (:data:`FRAME_PERIOD`). A frame runs at most
:data:`MAX_FRAME_BACKLOG` of simulated time: a host that falls behind runs the simulation slower
than real time, never skipping a physics step or a control tick; the backlog is dropped (the clock
starts again from where the simulation is) and counted, and the real-time factor is shown.
"""

from __future__ import annotations

import abc
import math
import queue
import re
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco.glfw import glfw

from interaction import Formulation, ImpedanceGains, PoseReference, SpatialAdmittance, SpatialImpedance
from platforms.arm.controllers import ArmAdmittanceController
from platforms.arm.model import HOME
from platforms.hexarotor.flight_controller import FlightSetpoint
from sims.plants.arm import ArmSim, build_arm_model
from sims.rigs.arm import TorqueLoop, arm_model
from sims.rigs.hexarotor import FlightLoop, new_sim, tool_state, vehicle
from sims.rigs.tunings import (
    ARM_ADMITTANCE_GAINS,
    ARM_IMPEDANCE_GAINS,
    ARM_PERIOD,
    ARM_SAFETY_LIMITS,
    HEX_ADMITTANCE_GAINS,
    HEX_IMPEDANCE_GAINS,
    HEX_PERIOD,
)

FRAME_PERIOD = 1.0 / 60.0
"""[s] wall time between viewer syncs (the perturbation is read, and the picture refreshed, at 60 Hz)."""

MAX_FRAME_BACKLOG = 0.1
"""[s] the most simulated time one frame runs to catch up with the wall clock."""

MAX_PUSH_FORCE = 100.0
"""[N] the largest mouse force passed on (a firm push of a hand); larger ones are scaled down to it."""

MAX_PUSH_TORQUE = 10.0
"""[N·m] the same for the mouse torque about the body's centre of mass."""

KEY_UP, KEY_DOWN, KEY_HOME = glfw.KEY_UP, glfw.KEY_DOWN, glfw.KEY_HOME
"""The GLFW key codes (handed to ``key_callback``) that switch gains and restart. MuJoCo's viewer
keeps letters (rendering flags), digits (geom groups), Space, Tab, Esc, Page Up, the F keys and
Left/Right for itself; these three reached ``key_callback`` under Xvfb (sent with xdotool) with no
visible effect of the viewer's own."""

KEY_MAP = {KEY_UP: "Up: next gains preset", KEY_DOWN: "Down: previous gains preset", KEY_HOME: "Home: start again (robot, law and clock)"}


@dataclass(frozen=True)
class Preset:
    """A named gain set a view can switch to at run time."""

    label: str
    gains: ImpedanceGains


def _critically_damped(gains: ImpedanceGains, stiffness: float | None = None) -> ImpedanceGains:
    """``gains``' inertia and stiffness (its translational stiffness replaced by ``stiffness`` [N/m]
    where given), damped critically on every axis: 𝔅 = 2 √(𝔎 𝔐) for diagonal gains."""
    K = np.diag(gains.stiffness).copy()
    if stiffness is not None:
        K[:3] = stiffness
    return ImpedanceGains.critically_damped(stiffness=K, inertia=np.diag(gains.inertia), damping_ratio=1.0)


def senses(model: mujoco.MjModel, sensor_site: str, body: int) -> bool:
    """True when a force on ``body`` reaches the F/T sensor at ``sensor_site``: the body is the
    sensor's own body or hangs from it (MuJoCo's force/torque sensors measure the wrench between
    the sensor's body and its parent, so what acts on the subtree beyond it)."""
    sensor_body = int(model.site_bodyid[model.site(sensor_site).id])
    while body > 0:
        if body == sensor_body:
            return True
        body = int(model.body_parentid[body])
    return False


class View(abc.ABC):
    """One viewable experiment: a plant, the law that runs it, and its gain presets.

    Subclasses build the plant once (the viewer holds its ``model`` and ``data`` for the whole
    session) and say how one control tick runs and how a preset is put in place.
    """

    name: str
    period: float
    presets: tuple[Preset, ...]
    sensor_site = "ft_site"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self.preset_index = 0

    @property
    def preset(self) -> Preset:
        return self.presets[self.preset_index]

    @abc.abstractmethod
    def tick(self) -> None:
        """One control period: measure, run the law, step the plant."""

    @abc.abstractmethod
    def use(self, preset: Preset) -> None:
        """Put ``preset``'s gains in place without a jump in the law's state."""

    @abc.abstractmethod
    def restart(self) -> None:
        """The plant back at its start, the law at rest on its reference, the current preset kept."""

    @abc.abstractmethod
    def wrench_measured_tool(self) -> np.ndarray:
        """The F/T reading the law gets: the environment's wrench at the tool (probe) tip, tip frame [N, N·m]."""

    @abc.abstractmethod
    def tool_offset_world(self) -> np.ndarray:
        """The tool (probe) tip's offset from where it started, world frame [m]."""

    def take_push(self, push: np.ndarray) -> None:
        """Apply the mouse's wrenches ``push`` (``xfrc_applied`` rows, world frame, force at each body's
        centre of mass) until the next frame; the default leaves them in ``xfrc_applied``."""
        self.data.xfrc_applied[:] = push

    def select(self, index: int) -> str:
        """Switch to preset ``index`` (wrapping around); returns its label."""
        self.preset_index = index % len(self.presets)
        self.use(self.preset)
        return self.preset.label


class ArmAdmittanceView(View):
    """arm-admittance's hand guiding: seed 000's admittance → resolved-rate IK → embedded joint servo."""

    name = "arm-admittance"
    period = ARM_PERIOD
    presets = (
        Preset("low damping, zeta 0.21 (arm-admittance's)", ARM_ADMITTANCE_GAINS),
        Preset("critically damped", _critically_damped(ARM_ADMITTANCE_GAINS)),
        Preset("no spring: the tool stays where it is left", ImpedanceGains(ARM_ADMITTANCE_GAINS.inertia, 4.0 * ARM_ADMITTANCE_GAINS.damping, np.zeros((6, 6)))),
    )

    def __init__(self) -> None:
        self.sim = ArmSim(build_arm_model(None), HOME)
        super().__init__(self.sim.model, self.sim.data)
        self.T_world_start = self.sim.tool_tip_pose()
        self.restart()

    def restart(self) -> None:
        self.sim.reset(HOME)
        self.controller = ArmAdmittanceController(arm_model(), self.preset.gains, PoseReference(self.T_world_start), HOME, period=ARM_PERIOD)

    def use(self, preset: Preset) -> None:
        coordinates = self.controller.admittance.coordinates
        self.controller.admittance = SpatialAdmittance(preset.gains, period=ARM_PERIOD)
        self.controller.admittance.reset(coordinates)

    def tick(self) -> None:
        servo = self.controller.step(self.sim.state())
        self.sim.step_servo(servo.position, servo.velocity, ARM_PERIOD, servo.accel)

    def wrench_measured_tool(self) -> np.ndarray:
        return self.sim.wrench_ext_tool()

    def tool_offset_world(self) -> np.ndarray:
        return self.sim.tool_tip_pose().translation - self.T_world_start.translation


class ArmImpedanceView(View):
    """arm-impedance's law: seed 000's 6-D impedance at the tool tip, full task-dynamics formulation, on the torque interface."""

    name = "arm-impedance"
    period = ARM_PERIOD
    presets = (
        Preset("300 N/m, zeta 0.3 (arm-impedance's)", ARM_IMPEDANCE_GAINS),
        Preset("soft: 100 N/m, critically damped", _critically_damped(ARM_IMPEDANCE_GAINS, 100.0)),
        Preset("stiff: 1000 N/m, critically damped", _critically_damped(ARM_IMPEDANCE_GAINS, 1000.0)),
    )

    def __init__(self) -> None:
        self.sim = ArmSim(build_arm_model(None), HOME)
        super().__init__(self.sim.model, self.sim.data)
        self.reference = PoseReference(self.sim.tool_tip_pose())
        self.restart()

    def restart(self) -> None:
        self.sim.reset(HOME)
        self.use(self.preset)
        self.loop = TorqueLoop(self.sim, lambda tool, dynamics: self.law.step(tool, self.reference, dynamics))

    def use(self, preset: Preset) -> None:
        self.law = SpatialImpedance(preset.gains, formulation=Formulation.TASK_DYNAMICS, limits=ARM_SAFETY_LIMITS)  # stateless: a switch is bumpless

    def tick(self) -> None:
        self.loop.tick()

    def wrench_measured_tool(self) -> np.ndarray:
        return self.sim.wrench_ext_tool()

    def tool_offset_world(self) -> np.ndarray:
        return self.sim.tool_tip_pose().translation - self.reference.T_world_desired.translation


class _HexView(View):
    """The hexarotor in hover; the mouse on the probe (or its tip ball) is the hand."""

    period = HEX_PERIOD

    def __init__(self) -> None:
        self.sim = new_sim()
        super().__init__(self.sim.model, self.sim.data)
        self._airframe = self.model.body("airframe").id
        self._T_world_body_start = self.sim.T_world_body
        self._hover_thrusts = self.sim.state().thrusts.copy()
        self.reference = PoseReference(self._T_world_body_start * vehicle().body.T_body_tool)
        self.restart()

    def restart(self) -> None:
        self.sim.reset(self._T_world_body_start, self._hover_thrusts)
        self.loop = FlightLoop(self.sim)
        self.use(self.preset)

    def take_push(self, push: np.ndarray) -> None:
        """As :meth:`View.take_push`, the airframe's force handed to the drag's row as wind."""
        super().take_push(push)
        force = push[self._airframe, :3].copy()
        self.sim.wind = (lambda t: force) if force.any() else None

    def wrench_measured_tool(self) -> np.ndarray:
        return self.sim.state().wrench_ext_tool

    def tool_offset_world(self) -> np.ndarray:
        return self.sim.tip_pose().translation - self.reference.T_world_desired.translation


class HexAdmittanceView(_HexView):
    """hex-admittance's law: seed 000's admittance at the probe tip, flown by the onboard position loop."""

    name = "hex-admittance"
    presets = (
        Preset("hex-admittance's (zeta 0.71)", HEX_ADMITTANCE_GAINS),
        Preset("critically damped", _critically_damped(HEX_ADMITTANCE_GAINS)),
    )

    def use(self, preset: Preset) -> None:
        previous = self.admittance  # None at a restart
        self.admittance = SpatialAdmittance(preset.gains, period=HEX_PERIOD)
        if previous is not None:
            self.admittance.reset(previous.coordinates)

    def restart(self) -> None:
        self.admittance: SpatialAdmittance | None = None
        super().restart()

    def tick(self) -> None:
        compliant = self.admittance.step(tool_state(self.sim.state()), self.reference).reference
        self.loop.fly(FlightSetpoint.from_pose_reference(compliant, vehicle().body.T_body_tool), cancel_measured_wrench=True)


class HexImpedanceView(_HexView):
    """hex-impedance's law: the core's 6-D impedance at the probe tip, realised by the allocation."""

    name = "hex-impedance"
    presets = (
        Preset("40 N/m, zeta 0.3 (hex-impedance's)", HEX_IMPEDANCE_GAINS),
        Preset("soft: 10 N/m, critically damped", _critically_damped(HEX_IMPEDANCE_GAINS, 10.0)),
        Preset("stiff: 100 N/m, critically damped", _critically_damped(HEX_IMPEDANCE_GAINS, 100.0)),
    )

    def use(self, preset: Preset) -> None:
        self.law = SpatialImpedance(preset.gains, formulation=Formulation.TASK_DYNAMICS)

    def tick(self) -> None:
        self.loop.impede(self.law, self.reference)


VIEWS: dict[str, Callable[[], View]] = {view.name: view for view in (ArmAdmittanceView, ArmImpedanceView, HexAdmittanceView, HexImpedanceView)}
"""The scenarios ``interact view`` can show, by name."""


@dataclass
class FrameStats:
    """What the stepping loop did so far."""

    ticks: int = 0
    frames: int = 0
    fell_behind: int = 0
    """Frames that could not catch up with the wall clock within MAX_FRAME_BACKLOG (the backlog was dropped)."""
    pushes_clipped: int = 0
    """Frames whose mouse force or torque was scaled down to the limits."""
    pushes_dropped: int = 0
    """Frames whose mouse wrench was not finite (dropped)."""
    peak_force_measured: float = 0.0
    """Largest |force| the F/T sensor reported to the law [N]."""
    wall_seconds: float = 0.0
    """Wall time since the loop began, at the last frame [s]."""
    messages: list[str] = field(default_factory=list)
    """One line per key handled (what it did)."""


def bounded_push(push: np.ndarray) -> tuple[np.ndarray, bool, bool]:
    """``push`` (``xfrc_applied`` rows) with each row's force and torque scaled down to
    MAX_PUSH_FORCE and MAX_PUSH_TORQUE and non-finite rows zeroed; and whether any was clipped, dropped."""
    push = np.array(push, dtype=float)
    finite = np.isfinite(push).all(axis=1)
    dropped = not finite.all()
    push[~finite] = 0.0
    clipped = False
    for columns, limit in ((slice(0, 3), MAX_PUSH_FORCE), (slice(3, 6), MAX_PUSH_TORQUE)):
        norms = np.linalg.norm(push[:, columns], axis=1)
        over = norms > limit
        if over.any():
            clipped = True
            push[over, columns] *= (limit / norms[over])[:, None]
    return push, clipped, dropped


class SteppingLoop:
    """The viewer's step function without a viewer: keys in, the mouse's push in, control ticks up to the clock.

    Args:
        view: what runs.
        clock: wall time [s] (``time.monotonic`` in the viewer; a test passes its own).
    """

    def __init__(self, view: View, clock: Callable[[], float] = time.monotonic) -> None:
        self.view = view
        self.clock = clock
        self.keys: queue.SimpleQueue[int] = queue.SimpleQueue()
        """Key codes from the viewer's ``key_callback`` (its render thread); handled at the next frame."""
        self.stats = FrameStats()
        self.begin()

    def begin(self) -> None:
        """Start the wall clock (and the real-time factor's count) now."""
        self._wall_begun = self.clock()
        self.restart_clock()

    def restart_clock(self) -> None:
        """Pace from now and from the simulation's present time (a backlog before is forgotten)."""
        self._wall_start, self._sim_start = self.clock(), self.view.data.time

    def press(self, key: int) -> str | None:
        """Handle one key now; returns what it did (None: not one of KEY_MAP's)."""
        view = self.view
        if key == KEY_UP:
            return f"gains: {view.select(view.preset_index + 1)}"
        if key == KEY_DOWN:
            return f"gains: {view.select(view.preset_index - 1)}"
        if key == KEY_HOME:
            view.restart()
            self.restart_clock()
            return "started again"
        return None

    def frame(self) -> None:
        """One frame: the keys pressed since the last, the mouse's push as the viewer left it in
        ``xfrc_applied``, then the control ticks that bring simulated time up to the wall clock."""
        view, stats = self.view, self.stats
        while not self.keys.empty():
            message = self.press(self.keys.get_nowait())
            if message is not None:
                stats.messages.append(message)
        push, clipped, dropped = bounded_push(view.data.xfrc_applied)
        stats.pushes_clipped += clipped
        stats.pushes_dropped += dropped
        view.take_push(push)
        target = self._sim_start + (self.clock() - self._wall_start)
        budget = int(MAX_FRAME_BACKLOG / view.period)
        ticks = 0
        while view.data.time + 0.5 * view.period < target and ticks < budget:
            view.tick()
            ticks += 1
        if target - view.data.time > MAX_FRAME_BACKLOG:
            stats.fell_behind += 1
            self.restart_clock()
        stats.ticks += ticks
        stats.frames += 1
        stats.wall_seconds = self.clock() - self._wall_begun
        stats.peak_force_measured = max(stats.peak_force_measured, float(np.linalg.norm(view.wrench_measured_tool()[:3])))

    def real_time_factor(self) -> float:
        """Simulated time run (ticks × period) over wall time since :meth:`begin`, at the last frame (1: real time)."""
        stats = self.stats
        return stats.ticks * self.view.period / stats.wall_seconds if stats.wall_seconds > 0 else math.nan

    def overlay(self, selected_body: int) -> tuple[str, str]:
        """The on-screen hint: labels and values (what is pushed, what the sensor reads, the gains, the keys)."""
        view = self.view
        force = view.wrench_measured_tool()[:3]
        if selected_body > 0:
            name = view.model.body(selected_body).name
            pushed = f"{name} (F/T sees it)" if senses(view.model, view.sensor_site, selected_body) else f"{name} (before the F/T sensor: the law does not feel it)"
        else:
            pushed = "nothing: double-click the tool or probe, then Ctrl + right drag"
        rows = (
            ("scene", view.name),
            ("gains", view.preset.label),
            ("pushing", pushed),
            ("F/T force at the tip", f"{np.linalg.norm(force):.1f} N"),
            ("tip offset", f"{1e3 * np.linalg.norm(view.tool_offset_world()):.0f} mm"),
            ("real time", f"{self.real_time_factor():.2f}x, fell behind {self.stats.fell_behind}"),
            ("keys", "Up / Down gains, Home start again"),
        )
        return "\n".join(label for label, _ in rows), "\n".join(value for _, value in rows)


def display_problem() -> str | None:
    """Why no window can open here (GLFW's own words), or None when one can."""
    from mujoco.glfw import glfw

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if glfw.init():
            return None
    if not caught:
        return "GLFW could not initialise"
    return re.sub(r"^\(\d+\) b['\"](.*)['\"]$", r"\1", str(caught[-1].message))  # glfw writes "(code) b'description'"


def key_map_lines(view: View) -> list[str]:
    """What the keys and the mouse do, for the terminal at start."""
    presets = ", ".join(f"[{i + 1}] {preset.label}" for i, preset in enumerate(view.presets))
    return [
        f"view {view.name}: the controller runs in real time; presets {presets}",
        "mouse: double-click the tool (arm) or the probe (hexarotor) to select it, then Ctrl + right drag pushes it (Ctrl + left drag twists)",
        *(f"key {line}" for line in KEY_MAP.values()),
        "MuJoCo's own keys and mouse stay (F1 shows them); close the window, or Ctrl+C here, to quit",
    ]


def run_viewer(view: View, *, seconds: float = math.inf, echo: Callable[[str], None] = print) -> SteppingLoop:
    """Open MuJoCo's passive viewer on ``view`` and run it in real time until the window closes or
    ``seconds`` of wall time have passed. Call :func:`display_problem` first.

    The viewer renders on a thread of its own; it is joined after closing, because GLFW's exit
    handler running while that thread still tears its window down crashes the interpreter.
    """
    import mujoco.viewer

    loop = SteppingLoop(view)
    for line in key_map_lines(view):
        echo(line)
    before = set(threading.enumerate())
    viewer = mujoco.viewer.launch_passive(view.model, view.data, key_callback=loop.keys.put, show_left_ui=False)
    loop.begin()
    started = time.monotonic()
    try:
        while viewer.is_running() and time.monotonic() - started < seconds:
            frame_start = time.monotonic()
            with viewer.lock():
                loop.frame()
                labels, values = loop.overlay(int(viewer.perturb.select))
            for message in loop.stats.messages:
                echo(message)
            loop.stats.messages.clear()
            viewer.set_texts((None, mujoco.mjtGridPos.mjGRID_TOPLEFT, labels, values))
            viewer.sync()
            time.sleep(max(0.0, FRAME_PERIOD - (time.monotonic() - frame_start)))
    except KeyboardInterrupt:  # Ctrl+C in the terminal: close as the window's close button does
        pass
    finally:
        viewer.close()
        for thread in set(threading.enumerate()) - before:
            thread.join(timeout=5.0)
    return loop


def summary(loop: SteppingLoop) -> str:
    """One line at exit: how long it ran, how close to real time, what the sensor saw."""
    stats, view = loop.stats, loop.view
    return (
        f"view {view.name}: {stats.ticks * view.period:.2f} s simulated in {stats.wall_seconds:.2f} s wall (real-time factor {loop.real_time_factor():.2f}),"
        f" {stats.ticks} control ticks, {stats.frames} frames,"
        f" fell behind {stats.fell_behind}, pushes clipped {stats.pushes_clipped} dropped {stats.pushes_dropped},"
        f" peak F/T force {stats.peak_force_measured:.1f} N"
    )
