"""Benchmarks behind ``interact bench``: per-call wall time of the control hot paths.

Each benchmark times single calls with ``perf_counter_ns`` after a warm-up and reports the
median and 99th percentile in µs. The machine is shared and noisy: compare ratios measured in
one run rather than absolute numbers across runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from interaction import ImpedanceGains, PoseReference, SpatialAdmittance, SpatialImpedance, ToolState


@dataclass(frozen=True)
class BenchResult:
    median_us: float
    p99_us: float
    n: int


def time_calls(call: Callable[[], object], n: int = 20000, warmup: int = 2000) -> BenchResult:
    """Time ``n`` single calls of ``call`` (after ``warmup`` untimed ones)."""
    for _ in range(warmup):
        call()
    samples = np.empty(n)
    clock = time.perf_counter_ns
    for i in range(n):
        start = clock()
        call()
        samples[i] = clock() - start
    return BenchResult(float(np.median(samples)) / 1e3, float(np.percentile(samples, 99)) / 1e3, n)


def _tool_state(rng: np.random.Generator) -> ToolState:
    return ToolState(pin.SE3.Random(), rng.normal(size=6), rng.normal(size=6))


def _bench_impedance6d(n: int, moving: bool) -> BenchResult:
    from platforms.rigid_body import RigidBody

    rng = np.random.default_rng(0)
    body = RigidBody(3.0, np.diag((0.05, 0.06, 0.08)), pin.SE3(np.eye(3), np.array((0.1, 0.0, -0.15))))
    law = SpatialImpedance(ImpedanceGains.spatial(translational_stiffness=400.0, rotational_stiffness=20.0, mass=2.0, rotational_inertia=0.05))
    state = _tool_state(rng)
    reference = PoseReference(pin.SE3.Random(), rng.normal(size=6), rng.normal(size=6)) if moving else PoseReference(pin.SE3.Random())
    dynamics = body.task_dynamics(state.T_world_tool, state.twist_tool)
    return time_calls(lambda: law.step(state, reference, dynamics), n)


def bench_impedance6d(n: int) -> BenchResult:
    """SpatialImpedance.step: geodesic error, full task-dynamics formulation, set point (Σ_d at rest)."""
    return _bench_impedance6d(n, moving=False)


def bench_impedance6d_tracking(n: int) -> BenchResult:
    """The same with a moving Σ_d (twist and acceleration feed-forward terms)."""
    return _bench_impedance6d(n, moving=True)


def bench_admittance6d(n: int) -> BenchResult:
    """SpatialAdmittance.step, geodesic coordinates, exact ZOH."""
    rng = np.random.default_rng(1)
    admittance = SpatialAdmittance(ImpedanceGains.spatial(translational_stiffness=200.0, rotational_stiffness=10.0, mass=5.0, rotational_inertia=0.2), period=2e-3)
    state = _tool_state(rng)
    reference = PoseReference(state.T_world_tool, np.zeros(6), np.zeros(6))
    return time_calls(lambda: admittance.step(state, reference), n)


def _arm_setup():
    from platforms.arm import ArmModel, ArmTaskSpace
    from platforms.arm.controllers import ArmTorqueController
    from platforms.arm.model import HOME
    from sims.plants.arm import ArmSim, build_arm_model

    model = ArmModel.load()
    task = ArmTaskSpace(model)
    task.update(HOME, np.zeros(6))
    gains = ImpedanceGains.critically_damped(np.r_[np.full(3, 500.0), np.full(3, 20.0)], task.inertia, 1.0)
    sim = ArmSim(build_arm_model(None), HOME + 0.05)
    return ArmTorqueController(model, SpatialImpedance(gains).bound(PoseReference(sim.tool_tip_pose())), period=1e-3), sim


def bench_arm_step(n: int) -> BenchResult:
    """One arm controller tick (:class:`~platforms.arm.controllers.ArmTorqueController`): the chain's
    terms and task space (Λ, μ, γ), the 6-D geodesic impedance, the τ map with its limits (one
    compiled call for this law: :mod:`platforms.arm.impedance_tick`)."""
    controller, sim = _arm_setup()
    measured = sim.state()
    return time_calls(lambda: controller.step(measured), n)


def bench_baseline_osc_step(n: int) -> BenchResult:
    """The operational-space step a newcomer writes in plain Python on the same arm model, for the
    ratio ``arm.step`` / this: Pinocchio's computeAllTerms, the tool's frame Jacobian and J̇q̇,
    M⁻¹, Λ = (J M⁻¹ Jᵀ)⁻¹, μ = Λ (J M⁻¹ C q̇ − J̇ q̇), F = Λ a + μ (a a spring-damper's command)
    and τ = Jᵀ F + g (LOCAL_WORLD_ALIGNED axes)."""
    from platforms.arm import ArmModel
    from platforms.arm.model import HOME

    arm = ArmModel.load()
    model, data, frame = arm.pinocchio, arm.pinocchio.createData(), arm.tool_frame_id
    q, v = HOME + 0.05, np.full(arm.nv, 0.1)
    frame_axes = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    target = np.zeros(6)

    def step() -> np.ndarray:
        pin.computeAllTerms(model, data, q, v)
        jacobian = pin.getFrameJacobian(model, data, frame, frame_axes)
        jdot_qdot = pin.getFrameClassicalAcceleration(model, data, frame, frame_axes).vector  # with a = 0: J̇ q̇
        mass_inverse = np.linalg.inv(data.M)
        inertia = np.linalg.inv(jacobian @ mass_inverse @ jacobian.T)
        bias = inertia @ (jacobian @ mass_inverse @ (data.nle - data.g) - jdot_qdot)
        force = inertia @ (-400.0 * target - 40.0 * (jacobian @ v)) + bias
        return jacobian.T @ force + data.g

    return time_calls(step, n)


def bench_arm_closed_loop(n: int) -> BenchResult:
    """One simulated millisecond of the closed loop: controller tick, F/T, two 0.5 ms MuJoCo steps.

    Real-time factor = 1000 µs / median.
    """
    controller, sim = _arm_setup()
    return time_calls(lambda: sim.step_torque(controller.step(sim.state()).torque, 1e-3), n, warmup=200)


def bench_arm_nullspace_step(n: int) -> BenchResult:
    """One tick of seed 004's controller on the arm: Pinocchio terms (M, C, g, J, J̇), the task /
    null-space decomposition (J#, Z, Ż, Z#, Ξ_x, Ξ_ϑ, η's), the law with its observer, τ."""
    from interaction.types import PointReference
    from sims.plants.arm import ArmSim, build_arm_model
    from sims.rigs.arm import null_space_controller

    controller = null_space_controller("observer")
    sim = ArmSim(build_arm_model(None), controller.law.posture + 0.05)
    measured = sim.state()
    reference = PointReference(sim.tool_tip_pose().translation + 0.01, np.zeros(3), np.zeros(3))
    return time_calls(lambda: controller.step(measured, reference), n)


def _hex_tick_setup():
    from sims.rigs.hexarotor import FlightLoop, new_sim, vehicle
    from sims.rigs.tunings import HEX_IMPEDANCE_GAINS

    sim = new_sim()
    law = SpatialImpedance(HEX_IMPEDANCE_GAINS)
    reference = PoseReference(sim.T_world_body * vehicle().body.T_body_tool * pin.SE3(np.eye(3), np.array((0.01, 0.0, 0.0))))
    return FlightLoop(sim), law, reference, sim.state(), vehicle().body


def bench_hex_step(n: int) -> BenchResult:
    """One hexarotor controller tick as ``FlightLoop.impede`` runs it, in one compiled call
    (:class:`~platforms.hexarotor.impedance_tick.HexImpedanceTick`): tool state, rigid-body task
    dynamics, 6-D impedance, wrench to the body, exact allocation with its bounds test, rotor-lag
    inversion; the law's output stage (limits, counters) in Python."""
    loop, law, reference, state, _ = _hex_tick_setup()
    return time_calls(lambda: loop.impedance.step(law, reference, state.T_world_body, state.twist_body, state.wrench_ext_tool, state.accel_body, state.thrusts), n)


def bench_hex_step_generic(n: int) -> BenchResult:
    """The same tick on the generic path (what the fused one falls back to): tool state, task
    dynamics, ``SpatialImpedance.step``, wrench to the body, ``Allocator.allocate`` (exact inverse;
    the QP when infeasible), rotor-lag inversion, each its own call."""
    loop, law, reference, state, body = _hex_tick_setup()

    def tick() -> None:
        tool = body.tool_state(state.T_world_body, state.twist_body, state.wrench_ext_tool, state.accel_body)
        command = law.step(tool, reference, body.task_dynamics(tool.T_world_tool, tool.twist_tool))
        allocation = loop.allocator.allocate(body.wrench_at_body(command.wrench))
        loop.rotors.command(allocation.thrusts, state.thrusts)

    return time_calls(tick, n)


def bench_hex_qp(n: int) -> BenchResult:
    """The saturation-aware allocation alone on an infeasible demand (the DAQP box QP)."""
    from platforms.hexarotor import Allocator, HexarotorModel

    allocator = Allocator(HexarotorModel.load())
    demand = np.array((0.0, 40.0, 34.0, 0.0, 0.0, 0.0))
    return time_calls(lambda: allocator.allocate(demand), n)


def bench_hex_closed_loop(n: int) -> BenchResult:
    """One 2 ms control period of the hovering vehicle on the flight controller: state, wrench,
    allocation, two 1 ms MuJoCo steps. Real-time factor = 2000 µs / median."""
    from platforms.hexarotor.flight_controller import FlightSetpoint
    from sims.rigs.hexarotor import HOVER, FlightLoop, new_sim

    loop = FlightLoop(new_sim())
    setpoint = FlightSetpoint(HOVER.copy(), np.eye(3))
    return time_calls(lambda: loop.fly(setpoint), n, warmup=200)


def _ft_pipeline(filtered: bool):
    from interaction.ft import BiasMode, ForceTorquePipeline, InertialParameters, LowPassDesign, PayloadCompensation, SensorBias, WrenchFilter

    parameters = InertialParameters.from_mass_com(1.7, np.array((0.04, 0.0, 0.05)), np.diag((2e-3, 2e-3, 1e-3)))
    compensation = PayloadCompensation(parameters, pin.SE3(np.eye(3), np.array((0.0, 0.0, 0.06))))
    bias = SensorBias(BiasMode.TARE, period=1e-3, ramp_time=0.5)
    return ForceTorquePipeline(compensation, bias, range_sensor=np.full(6, 1e3), filter=WrenchFilter(LowPassDesign(2, 40.0, 1000.0)) if filtered else None)


def bench_ft_pipeline(n: int) -> BenchResult:
    """ForceTorquePipeline.step: saturation check, bias, inertial compensation (body regressor), to the tip, 2nd-order Butterworth."""
    rng = np.random.default_rng(0)
    pipeline = _ft_pipeline(True)
    reading, twist, accel, gravity = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6), np.array((0.0, 0.0, -9.81))
    return time_calls(lambda: pipeline.step(reading, twist, accel, gravity), n)


def bench_ft_pipeline_unfiltered(n: int) -> BenchResult:
    """The same without the filter (what the filter's per-sample recursion costs is the difference)."""
    rng = np.random.default_rng(0)
    pipeline = _ft_pipeline(False)
    reading, twist, accel, gravity = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6), np.array((0.0, 0.0, -9.81))
    return time_calls(lambda: pipeline.step(reading, twist, accel, gravity), n)


def bench_ft_rls(n: int) -> BenchResult:
    """RecursiveInertialIdentification.update: one 6-D measurement into the 16-parameter RLS."""
    from interaction.ft import RecursiveInertialIdentification

    rng = np.random.default_rng(0)
    rls = RecursiveInertialIdentification(forgetting=0.999, initial_covariance=1e3)
    reading, twist, accel, gravity = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6), np.array((0.0, 0.0, -9.81))
    return time_calls(lambda: rls.update(reading, twist, accel, gravity), n)


BENCHMARKS: dict[str, Callable[[int], BenchResult]] = {
    "core.ft_pipeline": bench_ft_pipeline,
    "core.ft_pipeline.unfiltered": bench_ft_pipeline_unfiltered,
    "core.ft_rls": bench_ft_rls,
    "core.impedance6d": bench_impedance6d,
    "core.impedance6d.tracking": bench_impedance6d_tracking,
    "core.admittance6d": bench_admittance6d,
    "baseline.osc_step": bench_baseline_osc_step,
    "arm.step": bench_arm_step,
    "arm.closed_loop_ms": bench_arm_closed_loop,
    "arm.nullspace_step": bench_arm_nullspace_step,
    "hex.step": bench_hex_step,
    "hex.step.generic": bench_hex_step_generic,
    "hex.allocation_qp": bench_hex_qp,
    "hex.closed_loop_2ms": bench_hex_closed_loop,
}


BASELINE = "baseline.osc_step"
COMPARED_WITH_BASELINE = ("arm.step", "arm.nullspace_step", "hex.step")
"""The controller ticks whose median is shown as a multiple of :data:`BASELINE`'s (issue 20 asks ≤ 0.4)."""


def run_benchmarks(n: int = 20000, names: list[str] | None = None) -> dict[str, BenchResult]:
    """Run the named benchmarks (all by default)."""
    return {name: BENCHMARKS[name](n) for name in (names or BENCHMARKS)}


def ratios_to_baseline(results: dict[str, BenchResult]) -> dict[str, float]:
    """Median of each of :data:`COMPARED_WITH_BASELINE` run here over the baseline's, measured in the same run."""
    if BASELINE not in results:
        return {}
    return {name: results[name].median_us / results[BASELINE].median_us for name in COMPARED_WITH_BASELINE if name in results}
