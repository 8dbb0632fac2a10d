"""Scenarios on the MuJoCo UR5e-like arm: seeds 000–003 through the torque and servo interfaces."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pinocchio as pin

from interaction import (
    ComputedTorque,
    ForceGains,
    Formulation,
    HybridMotionForce,
    ImpedanceGains,
    JointReference,
    JointState,
    MotionGains,
    PoseReference,
    SpatialAdmittance,
    SpatialImpedance,
    ToolState,
    TorqueLimits,
    WrenchCommand,
    WrenchLimits,
)
from interaction.trajectory import GeodesicMove
from interaction.admittance import ExactMassSpringDamper
from interaction.types import JointDynamics, TaskDynamics
from platforms.arm import ArmModel, ArmTaskSpace, TorqueMap
from platforms.arm.inverse_kinematics import ResolvedRate, solve_pose
from platforms.arm.model import HOME
from sims.arm import ArmSim, Surface, board, build_arm_model, table
from sims.identification import identify_least_squares, relative_error
from sims.report import Metric, ScenarioReport, Table
from sims.scenarios import RunOptions, register

PERIOD = 1e-3  # control period [s] (1 kHz); physics runs at 2 kHz
SAFETY_LIMITS = WrenchLimits(force=150.0, torque=20.0)  # [N, N·m] on every law's output
HOME_TIP_HEIGHT = 0.4279  # tool tip height at HOME [m]


@functools.cache
def arm_model() -> ArmModel:
    return ArmModel.load()


class TorqueLoop:
    """One controller tick on the torque interface: measure → task space → law → τ → plant."""

    def __init__(self, sim: ArmSim, law_step: Callable[[ToolState, TaskDynamics], WrenchCommand], *, model: ArmModel | None = None, joint_accel: bool = False) -> None:
        self.sim = sim
        self.law_step = law_step
        self.task = ArmTaskSpace(model or arm_model())
        self.torque_map = TorqueMap(self.task, period=PERIOD)
        self.joint_accel = joint_accel
        self.last_state: ToolState | None = None

    def tick(self) -> WrenchCommand:
        measured = self.sim.state()
        self.task.update(measured.position, measured.velocity)
        tool = self.task.tool_state(measured.wrench_ext_tool, measured.acceleration if self.joint_accel else None)
        self.last_state = tool
        command = self.law_step(tool, self.task.dynamics)
        self.sim.step_torque(self.torque_map.torques(command, measured.velocity).torque, PERIOD)
        return command


def _gains_for(stiffness: np.ndarray, inertia: np.ndarray, damping_ratio: float) -> ImpedanceGains:
    return ImpedanceGains.critically_damped(stiffness, inertia, damping_ratio)


def home_dynamics() -> TaskDynamics:
    task = ArmTaskSpace(arm_model())
    task.update(HOME, np.zeros(6))
    return task.dynamics


# --------------------------------------------------------------------------------------------
# arm-compliance: seed 001's equilibrium force against the table
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ComplianceCase:
    name: str
    robot_stiffness: float  # K_P along the table normal [N/m]
    environment_stiffness: float  # K_env [N/m]
    depth: float  # dx_rd: desired tip position below the table's rest face [m]


COMPLIANCE_CASES = (
    ComplianceCase("stiff_env", 1000.0, 100_000.0, 0.01),
    ComplianceCase("stiff_robot", 20_000.0, 200.0, 0.02),  # K_P = 1e5 N/m is past what a 1 kHz PD loop holds stably here
    ComplianceCase("mid", 4000.0, 4000.0, 0.005),
)


def compliance_contact(case: ComplianceCase, duration: float = 2.0, recorder=None) -> tuple[float, float]:
    """Compliance control (PD + g, seed 001 eq. (4)) pressing into the table; (measured, predicted) force [N]."""
    face = HOME_TIP_HEIGHT - 0.002
    sim = ArmSim(build_arm_model(table(face, stiffness=case.environment_stiffness, damping=2 * math.sqrt(case.environment_stiffness * 0.5))), HOME)
    T_desired = sim.tool_tip_pose()
    T_desired.translation = T_desired.translation + np.array((0.0, 0.0, face - case.depth - T_desired.translation[2]))
    stiffness = np.r_[np.full(3, case.robot_stiffness), np.full(3, 200.0)]
    law = SpatialImpedance(_gains_for(stiffness, home_dynamics().inertia, 1.0), formulation=Formulation.GRAVITY_ONLY, limits=SAFETY_LIMITS)
    move = GeodesicMove(sim.tool_tip_pose(), T_desired, 0.5)
    loop = TorqueLoop(sim, lambda tool, dynamics: law.step(tool, move.reference(sim.time), dynamics))
    steps = int(round(duration / PERIOD))
    forces = np.empty(steps)
    for k in range(steps):
        loop.tick()
        forces[k] = sim.contact_force_world()[2]
        if recorder is not None and k % 5 == 0:
            recorder.log(f"arm_compliance/{case.name}/contact_force_z", sim.time, forces[k])
    measured = float(np.mean(forces[-steps // 5 :]))
    k_env, k_p = case.environment_stiffness, case.robot_stiffness
    predicted = k_env / (1 + k_env / k_p) * case.depth  # seed 001: h_e = (I + K K_P⁻¹)⁻¹ K dx_rd
    return measured, predicted


@register("arm-compliance", "Seed 001 compliance control pressing the table: equilibrium force vs (I + K K_P⁻¹)⁻¹ K dx_rd in both extremes and between")
def run_arm_compliance(options: RunOptions) -> ScenarioReport:
    report = ScenarioReport("arm-compliance")
    rows = []
    for case in COMPLIANCE_CASES:
        options.progress.start(f"compliance ({case.name})")
        measured, predicted = compliance_contact(case, options.duration or 2.0, options.recorder)
        rows.append((case.name, f"{case.robot_stiffness:g}", f"{case.environment_stiffness:g}", f"{measured:.4f}", f"{predicted:.4f}"))
        report.metrics.append(Metric.at_most(f"force_rel_error_{case.name}", relative_error(measured, predicted), 0.05, "1"))
    report.tables.append(Table("steady contact force", ("case", "K_P_N_per_m", "K_env_N_per_m", "measured_N", "seed_001_N"), tuple(rows)))
    options.recorder.save()
    return report


# --------------------------------------------------------------------------------------------
# arm-impedance: apparent impedance identified from a force pulse, per formulation
# --------------------------------------------------------------------------------------------

IMPEDANCE_GAINS = ImpedanceGains.critically_damped(
    stiffness=np.r_[np.full(3, 300.0), np.full(3, 20.0)],  # [N/m, N·m/rad]
    inertia=np.r_[np.full(3, 3.0), np.full(3, 0.05)],  # [kg, kg·m²]
    damping_ratio=0.3,
)
PULSE_AXIS = 2  # tool z (pointing down at HOME)
PULSE_PEAK = 10.0  # [N]
PULSE_LENGTH = 0.4  # [s], half-sine


def hand_pulse(direction_world: np.ndarray, peak: float = PULSE_PEAK, length: float = PULSE_LENGTH, start: float = 0.1) -> Callable[[float], np.ndarray]:
    """A person's push: a half-sine force of ``peak`` newtons at the tool tip."""

    def force(t: float) -> np.ndarray:
        phase = (t - start) / length
        return peak * math.sin(math.pi * phase) * direction_world if 0.0 <= phase <= 1.0 else np.zeros(3)

    return force


def impedance_pulse(formulation: Formulation, duration: float = 2.5, recorder=None) -> tuple[float, float, float, float]:
    """Push the tool in free space under the 6-D impedance.

    Returns the least-squares (m, b, k) on the pulse axis and the fraction of ticks on which the
    output limits acted.
    """
    sim = ArmSim(build_arm_model(None), HOME)
    reference = PoseReference(sim.tool_tip_pose())
    direction_world = reference.T_world_desired.rotation[:, PULSE_AXIS]
    sim.hand = hand_pulse(direction_world)
    law = SpatialImpedance(IMPEDANCE_GAINS, formulation=formulation, limits=SAFETY_LIMITS)
    loop = TorqueLoop(sim, lambda tool, dynamics: law.step(tool, reference, dynamics), joint_accel=formulation is Formulation.JOINT_DYNAMICS)
    steps = int(round(duration / PERIOD))
    rows = np.zeros((steps, 4))
    task = ArmTaskSpace(arm_model())
    for k in range(steps):
        loop.tick()
        measured = sim.state()
        task.update(measured.position, measured.velocity)
        tool = task.tool_state(measured.wrench_ext_tool, measured.acceleration)
        error = pin.log6(reference.T_world_desired.actInv(tool.T_world_tool)).vector
        force_tool = tool.T_world_tool.rotation.T @ sim.hand(sim.time)
        rows[k] = (tool.accel_tool[PULSE_AXIS], tool.twist_tool[PULSE_AXIS], error[PULSE_AXIS], force_tool[PULSE_AXIS])
        if recorder is not None and k % 5 == 0:
            recorder.log(f"arm_impedance/{formulation.value}/error", sim.time, error)
            recorder.log(f"arm_impedance/{formulation.value}/hand_force", sim.time, force_tool[PULSE_AXIS])
    fit = identify_least_squares(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])
    return fit.mass, fit.damping, fit.stiffness, law.diagnostics.limited_steps / law.diagnostics.steps


@register("arm-impedance", "Force pulse on the tool in free space: apparent inertia, damping, stiffness per seed 000 formulation")
def run_arm_impedance(options: RunOptions) -> ScenarioReport:
    report = ScenarioReport("arm-impedance")
    axis = PULSE_AXIS
    desired = (IMPEDANCE_GAINS.inertia[axis, axis], IMPEDANCE_GAINS.damping[axis, axis], IMPEDANCE_GAINS.stiffness[axis, axis])
    rows = []
    for formulation in Formulation:
        options.progress.start(f"impedance pulse ({formulation.value})")
        *identified, limited = impedance_pulse(formulation, options.duration or 2.5, options.recorder)
        errors = [relative_error(value, target) for value, target in zip(identified, desired)]
        rows.append((formulation.value, *(f"{v:.4g}" for v in identified), *(f"{e:.3f}" for e in errors), f"{limited:.2f}"))
        if formulation is Formulation.TASK_DYNAMICS:
            report.metrics += [
                Metric.at_most("inertia_rel_error", errors[0], 0.05, "1"),
                Metric.at_most("damping_rel_error", errors[1], 0.05, "1"),
                Metric.at_most("stiffness_rel_error", errors[2], 0.05, "1"),
            ]
        else:
            report.metrics.append(Metric.reported(f"inertia_rel_error_{formulation.value.replace('-', '_')}", errors[0], "1"))
    report.tables.append(
        Table(
            f"apparent impedance along tool z (desired 𝔐 = {desired[0]:g} kg, 𝔅 = {desired[1]:.4g} N·s/m, 𝔎 = {desired[2]:g} N/m)",
            ("formulation", "inertia_kg", "damping_Ns_per_m", "stiffness_N_per_m", "inertia_err", "damping_err", "stiffness_err", "limited_fraction"),
            tuple(rows),
        )
    )
    inertia = home_dynamics().inertia
    ratios = np.sort(np.linalg.eigvals(np.linalg.solve(inertia, IMPEDANCE_GAINS.inertia)).real)
    report.notes += [
        f"no-acceleration and gravity-only leave the arm's own Λ(q) apparent (seed 000): Λ_zz = {inertia[axis, axis]:.2f} kg at HOME.",
        "joint-dynamics feeds back the last measured acceleration: a_k = (I − Λ⁻¹𝔐) a_(k−1) + …, stable only for 0 < Λ⁻¹𝔐 < 2I;"
        f" at HOME the eigenvalues of Λ⁻¹𝔐 reach {ratios[-1]:.2f} (wrist rotations), so that loop diverges and its figures are not an impedance.",
    ]
    options.recorder.save()
    return report
