"""The hexarotor's experiment rig: the vehicle model, a hover start, the flight loop (measure → body
wrench → allocate → rotor-lag compensation → rotors) that experiments and the hex-server share.

The plant itself is :class:`sims.plants.hexarotor.HexSim`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin

from interaction import PoseReference, SpatialImpedance, ToolState
from interaction.types import LawStep
from platforms.hexarotor import Allocation, Allocator, HexarotorModel
from platforms.hexarotor.controllers import BodyState, HexWrenchController
from platforms.hexarotor.flight_controller import FlightController, FlightSetpoint
from platforms.hexarotor.impedance_tick import HexImpedanceTick
from platforms.hexarotor.rotor_dynamics import RotorLagCompensation
from sims.plants.hexarotor import HexSim, VehicleState, build_hexarotor_model
from sims.plants.scene_recording import SceneRecording
from sims.rigs.tunings import HEX_PERIOD

HOVER = np.array((0.0, 0.0, 1.5))  # [m]


@functools.cache
def vehicle() -> HexarotorModel:
    return HexarotorModel.load()


def new_sim(surface=None, T_world_body: pin.SE3 | None = None) -> HexSim:
    """A vehicle in hover at ``T_world_body`` (level at HOVER by default), rotors at hover thrust."""
    T = T_world_body or pin.SE3(np.eye(3), HOVER.copy())
    sim = HexSim(build_hexarotor_model(surface), T)
    sim.reset(T, hover_thrusts(T))
    return sim


def hover_thrusts(T_world_body: pin.SE3) -> np.ndarray:
    """The rotor thrusts that hold the vehicle at attitude ``T_world_body.rotation`` [N]."""
    return Allocator(vehicle()).allocate(vehicle().body.hover_wrench_body(T_world_body.rotation)).thrusts


def tool_state(state: VehicleState) -> ToolState:
    """The probe tip's measured state for the core's laws (tool frame quantities)."""
    return vehicle().body.tool_state(state.T_world_body, state.twist_body, state.wrench_ext_tool, state.accel_body)


def body_wrench(wrench_tool: np.ndarray) -> np.ndarray:
    """A wrench at the probe tip (tip frame) as the body wrench about the body origin."""
    return vehicle().body.wrench_at_body(wrench_tool)


class FlightLoop:
    """One tick: measure → body wrench (flight controller or a core law at the tool) → allocate → rotors."""

    def __init__(self, sim: HexSim, allocator: Allocator | None = None) -> None:
        self.sim = sim
        self.allocator = allocator or Allocator(vehicle())
        self.flight = FlightController(vehicle(), period=HEX_PERIOD)
        self.rotors = RotorLagCompensation(vehicle().rotor_time_constant, HEX_PERIOD, vehicle().thrust_max)
        self.impedance = HexImpedanceTick(vehicle().body, self.allocator, self.rotors)
        self.last: Allocation | None = None

    def fly(self, setpoint: FlightSetpoint, *, cancel_measured_wrench: bool = False) -> VehicleState:
        state = self.sim.state()
        saturated = self.last is not None and self.last.saturated
        measured = body_wrench(state.wrench_ext_tool) if cancel_measured_wrench else None
        self._apply(self.flight.wrench(state.T_world_body, state.twist_body, setpoint, saturated=saturated, measured_wrench_body=measured), state)
        return state

    def interact(self, law_step: LawStep) -> VehicleState:
        state = self.sim.state()
        measured = BodyState(state.T_world_body, state.twist_body, state.wrench_ext_tool, state.accel_body)
        self._apply(HexWrenchController(vehicle().body, law_step).step(measured).wrench, state)
        return state

    def impede(self, law: SpatialImpedance, reference: PoseReference) -> VehicleState:
        """One tick of a 6-D impedance at the probe tip, in one compiled call where it applies
        (:class:`~platforms.hexarotor.impedance_tick.HexImpedanceTick`): what :meth:`interact` does
        with ``lambda tool, dynamics: law.step(tool, reference, dynamics)``."""
        if self.impedance.allocator is not self.allocator:  # swapped (a rotor failure detected)
            self.impedance = HexImpedanceTick(vehicle().body, self.allocator, self.rotors)
        state = self.sim.state()
        tick = self.impedance.step(law, reference, state.T_world_body, state.twist_body, state.wrench_ext_tool, state.accel_body, state.thrusts)
        self.last = tick.allocation
        self.sim.step(tick.thrust_command, HEX_PERIOD)
        return state

    def apply_body_wrench(self, wrench_body: np.ndarray) -> VehicleState:
        """One tick under a given body wrench (f, τ) about the body origin, body frame."""
        state = self.sim.state()
        self._apply(wrench_body, state)
        return state

    def _apply(self, wrench: np.ndarray, state: VehicleState) -> None:
        self.last = self.allocator.allocate(wrench)
        self.sim.step(self.rotors.command(self.last.thrusts, state.thrusts), HEX_PERIOD)


def attitude_error_deg(R: np.ndarray, R_desired: np.ndarray) -> float:
    return math.degrees(float(np.linalg.norm(pin.log3(R_desired.T @ R))))



def log_vehicle_scene(scene: SceneRecording, sim: HexSim, wrench_commanded_body: np.ndarray, T_world_desired: pin.SE3 | None = None) -> None:
    """One recorded tick of the vehicle's 3-D scene (:mod:`sims.plants.scene_recording`): its bodies,
    rotor thrusts and contacts, the probe tip's frame ("tool") and F/T reading there, the force and
    the torque of the body wrench the rotors were commanded (the allocation's A f: body frame, about
    the body origin [N, N·m]; on the ground, motors off: zero) at the body origin, a push on
    the probe (``sim.hand``) and the wind at the body (``sim.wind``) where set, and a desired frame
    (the set body pose, or a tool reference) where given."""
    t, T_world_body, T_world_tip = sim.time, sim.T_world_body, sim.tip_pose()
    scene.log_bodies(sim.data)
    scene.log_frame("tool", t, T_world_tip)
    if T_world_desired is not None:
        scene.log_frame("desired", t, T_world_desired)
    scene.log_force("ft_measured", t, T_world_tip.translation, T_world_tip.rotation @ sim.state().wrench_ext_tool[:3])
    scene.log_force("commanded", t, T_world_body.translation, T_world_body.rotation @ wrench_commanded_body[:3])
    scene.log_torque("commanded", t, T_world_body.translation, T_world_body.rotation @ wrench_commanded_body[3:])
    if sim.hand is not None:
        scene.log_force("hand", t, T_world_tip.translation, sim.hand(t))
    if sim.wind is not None:
        scene.log_force("wind", t, T_world_body.translation, sim.wind(t))
