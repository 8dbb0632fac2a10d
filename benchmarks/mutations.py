"""Planted defects (habit 17): each applied to a copy of the repository, the scenarios it names run
there, and a table printed: defect → the scenario and metrics that caught it, or NOT CAUGHT.

A defect counts as caught only by a scenario that reports ``passed: false`` (a crash is shown, not
counted). The working tree is never touched: the tracked files are copied to a temporary folder,
one defect at a time is written into the copy, its scenarios run there with ``PYTHONPATH`` on the
copy, and the original text is put back.

    python benchmarks/mutations.py                 # every defect, table at the end
    python benchmarks/mutations.py --only NAME     # one defect
    python benchmarks/mutations.py --list          # the defects, nothing run

A new law or scenario adds its mutations to :data:`MUTATIONS`.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    """One planted defect: ``original`` (exact, once in ``path``) becomes ``replacement``."""

    name: str
    path: str
    original: str
    replacement: str
    scenarios: tuple[str, ...]
    """The scenarios expected to catch it, run in this order until one does."""


MUTATIONS = (
    # --- issue 16's table ---
    Mutation("arm: sign of J̇q̇ in μ flipped", "platforms/arm/kernels.py", "tmv(minv_jt, bias) - accel_bias", "tmv(minv_jt, bias) + accel_bias", ("arm-fast-tracking",)),
    Mutation("allocation: rotor reaction torque halved", "platforms/hexarotor/model.py", "cross3(p, n) + c * n", "cross3(p, n) + 0.5 * c * n", ("hex-hover-tilted",)),
    Mutation("admittance: damping halved", "interaction/admittance.py", "-gains.inertia_inv @ gains.damping", "-gains.inertia_inv @ (0.5 * gains.damping)", ("arm-admittance", "hex-admittance")),
    Mutation("force: feed-forward F_d dropped", "interaction/force.py", "return wrench_desired + self.gains.proportional", "return self.gains.proportional", ("hex-wall-contact",)),
    Mutation(
        "allocation: clipping skipped (unconstrained inverse kept)",
        "platforms/hexarotor/allocation.py",
        "if _exact_thrusts_within_bounds(self._A_inv, wrench_body, self._lower, self._upper, thrusts):",
        "if _exact_thrusts_within_bounds(self._A_inv, wrench_body, self._lower, self._upper, thrusts) or True:",
        ("hex-saturation",),
    ),
    Mutation("learning: C_d update with e_x instead of ė_x", "interaction/impedance_learning.py", "self.damping_rate * error_rate * output_rate", "self.damping_rate * error * output_rate", ("arm-impedance-learning",)),
    Mutation(
        "learning: the arm tracks only 0.9 of x_r",
        "sims/scenarios/arm_redundancy.py",
        "PointReference(start + x_r * down, v_r * down, a_r * down)",
        "PointReference(start + 0.9 * x_r * down, 0.9 * v_r * down, 0.9 * a_r * down)",
        ("arm-impedance-learning",),
    ),
    Mutation("stiff contact: the board out of reach", "sims/scenarios/arm.py", "board(BOARD_X, stiffness=math.inf)", "board(BOARD_X + 0.05, stiffness=math.inf)", ("arm-stiff-contact",)),
    Mutation("gust: 5× larger", "sims/rigs/hands.py", "0.5 * (1.0 - math.cos(2.0 * math.pi * phase)) * peak_world", "2.5 * (1.0 - math.cos(2.0 * math.pi * phase)) * peak_world", ("hex-gust",)),
    Mutation("force: integral winds up while the output is limited", "interaction/force.py", "if command.fault is Fault.NONE and not command.limited:", "if command.fault is Fault.NONE:", ("core-point-mass",)),
    # --- core laws ---
    Mutation("impedance: damping halved", "interaction/impedance.py", "behaviour = restoring - mv(damping, error_rate)", "behaviour = restoring - 0.5 * mv(damping, error_rate)", ("core-point-mass", "arm-impedance")),
    Mutation("impedance (point): stiffness × 0.8", "interaction/impedance.py", "restoring_wrench=-self.gains.stiffness.dot(error)", "restoring_wrench=-0.8 * self.gains.stiffness.dot(error)", ("core-point-mass",)),
    Mutation("impedance (SE(3)): spring stiffness × 0.8", "interaction/impedance.py", "self.spring: Spring = make_spring(pose_error, gains.stiffness)", "self.spring: Spring = make_spring(pose_error, 0.8 * gains.stiffness)", ("core-rigid-body",)),
    Mutation("admittance: stiffness × 0.8", "interaction/admittance.py", "-gains.inertia_inv @ gains.stiffness", "-gains.inertia_inv @ (0.8 * gains.stiffness)", ("core-point-mass", "arm-admittance")),
    Mutation("force: integral of −F_e", "interaction/force.py", "self.integral + wrench_error * self.period", "self.integral - wrench_error * self.period", ("arm-force", "core-point-mass")),
    Mutation("hybrid: measured wrench's sign flipped", "interaction/hybrid.py", "wrench_error = wrench_desired + state.wrench_ext_tool", "wrench_error = wrench_desired - state.wrench_ext_tool", ("hex-wall-contact", "arm-wipe")),
    Mutation(
        "computed torque: velocity error reversed",
        "interaction/computed_torque.py",
        "gains.derivative @ (reference.velocity - state.velocity)",
        "gains.derivative @ (state.velocity - reference.velocity)",
        ("arm-computed-torque",),
    ),
    # --- the arm ---
    Mutation(
        "arm: gravity compensation × 0.9",
        "platforms/arm/kernels.py",
        "    chain_terms(parameters, position, velocity, R, p, twist, local_jacobian, local_accel, mass, nle, gravity)\n",
        "    chain_terms(parameters, position, velocity, R, p, twist, local_jacobian, local_accel, mass, nle, gravity)\n    gravity[:] = 0.9 * gravity\n",
        ("arm-compliance", "arm-impedance"),
    ),
    # --- the allocation and the rotors ---
    Mutation("allocation: moment arm p × n reversed", "platforms/hexarotor/model.py", "cross3(p, n) + c * n", "cross3(n, p) + c * n", ("hex-hover-tilted",)),
    Mutation(
        "rotors: lag inversion dropped",
        "platforms/hexarotor/rotor_dynamics.py",
        "thrust_measured[i] + gain * (thrust_desired[i] - thrust_measured[i])",
        "thrust_measured[i] + 1.0 * (thrust_desired[i] - thrust_measured[i])",
        ("hex-impedance", "hex-pose-tracking"),
    ),
    Mutation(
        "flight controller: position integral of −e",
        "platforms/hexarotor/flight_controller.py",
        "integral[i] + position_error * period",
        "integral[i] - position_error * period",
        ("hex-gust", "hex-pose-tracking"),
    ),
    Mutation(
        "hex impedance tick: rotor-lag inversion dropped",
        "platforms/hexarotor/impedance_tick.py",
        "terms[4, 3, :3], terms[4, 3, 3] = body.gravity_world, rotors.gain",
        "terms[4, 3, :3], terms[4, 3, 3] = body.gravity_world, 1.0",
        ("hex-impedance",),
    ),
    # --- seed 004 ---
    Mutation("seed 004: observer update's sign flipped", "interaction/multi_priority.py", "self.estimate + self.period * self.rate.dot(sliding_joint)", "self.estimate - self.period * self.rate.dot(sliding_joint)", ("arm-nullspace-push",)),
    Mutation("seed 004: null-space stiffness pushes away from the posture", "interaction/redundancy_kernels.py", "mv(null_stiffness, position - posture))", "mv(null_stiffness, posture - position))", ("arm-nullspace-push",)),
    Mutation("learning: G_d update's sign flipped", "interaction/impedance_learning.py", "stiffness = profile.stiffness - sign * self.stiffness_rate", "stiffness = profile.stiffness + sign * self.stiffness_rate", ("arm-impedance-learning",)),
    Mutation(
        "learning: reference model driven by −f_e",
        "interaction/impedance_learning.py",
        "self.error_accel = (force - self.profile.damping[i]",
        "self.error_accel = (-force - self.profile.damping[i]",
        ("arm-impedance-learning",),
    ),
    # --- issue 18: energy tank ---
    Mutation("tank: stiffening refills the tank instead of drawing from it", "interaction/energy.py", "            self._energy -= drawn", "            self._energy += drawn", ("arm-variable-stiffness",)),
    Mutation("tank: ½ missing in the variable spring's potential", "interaction/variable_impedance.py", "0.5 * float(error @ self.constant.stiffness @ error + self.variable @ (error * error))", "0.5 * float(error @ self.constant.stiffness @ error) + float(self.variable @ (error * error))", ("arm-variable-stiffness",)),
    # --- issue 18: passivity controller on the admittance ---
    Mutation("passive admittance: PC disabled (α computed, never fed)", "interaction/passive_admittance.py", "wrench_fed = wrench + T_tool_compliant.act(pin.Force(-damping * relative_twist)).vector if damping else wrench", "wrench_fed = wrench", ("arm-stiff-admittance",)),
    Mutation("passive admittance: α sign flipped (a negative damper)", "interaction/passive_admittance.py", "pin.Force(-damping * relative_twist)", "pin.Force(damping * relative_twist)", ("arm-stiff-admittance",)),
    Mutation("passive admittance: environment's energy booked with the wrong sign", "interaction/passive_admittance.py", "self.environment_energy += 0.5 *", "self.environment_energy -= 0.5 *", ("arm-stiff-admittance",)),
    Mutation("stiff admittance: the bare run's servo gets its feed-forward back", "sims/scenarios/arm_stiff_admittance.py", "sim.step_servo(position, zero, ARM_PERIOD, zero)", "sim.step_servo(position, velocity, ARM_PERIOD, accel)", ("arm-stiff-admittance",)),
    Mutation("channel PC: disabled (α computed, never applied)", "interaction/passivity.py", "PassivityStep(force - damping * direction if damping else force, damping, observed)", "PassivityStep(force, damping, observed)", ("arm-delayed-contact",)),
    Mutation("channel PC: α sign flipped", "interaction/passivity.py", "force - damping * direction if damping else force", "force + damping * direction if damping else force", ("arm-delayed-contact",)),
    Mutation("channel observer: the law's and the plant's powers swapped (its sign)", "interaction/passivity.py", "generated = law_power - float(force @ velocity)", "generated = float(force @ velocity) - law_power", ("arm-delayed-contact",)),
    Mutation("channel PC: the damper on the law's late velocity (the wrong side of the delay)", "interaction/passivity.py", "direction = velocity if metric is None else metric @ velocity", "direction = velocity_used if metric is None else metric @ velocity_used", ("arm-delayed-contact",)),
    Mutation("channel PC: the same damping on every joint (no inertia metric)", "sims/rigs/stiff_press.py", "return out[: sim.nv_arm, : sim.nv_arm]", "return np.eye(sim.nv_arm)", ("arm-delayed-contact",)),
    Mutation("channel PC: books on the torque asked for, not the one the drivers applied", "sims/servers/arm_plant.py", "                self.channel.applied(applied)\n", "", ("arm-zenoh-delay",)),
    Mutation("delayed contact: the law gets the current state (no delay)", "sims/scenarios/arm_delayed_contact.py", "used = line[0]", "used = line[-1]", ("arm-delayed-contact",)),
    Mutation("hex: the tank bypassed (k_v applied as asked)", "sims/scenarios/hex_variable_impedance.py", "tank = StiffnessTank(6, **TANK) if with_tank else None", "tank = None", ("hex-variable-impedance",)),
    Mutation(
        "learning tank: the damper's work never refills it",
        "interaction/variable_impedance.py",
        "dissipated = self._damping_last * self._rate[0] * (self.error - self._error[0])",
        "dissipated = 0.0",
        ("arm-impedance-learning",),
    ),
    Mutation("learning: the tanked trials run bare (tank bypassed)", "sims/scenarios/arm_redundancy.py", "        if tank is None:\n            self.reference = ImpedanceReference(", "        if True:\n            self.reference = ImpedanceReference(", ("arm-impedance-learning",)),
    Mutation(
        "learning: a replayed tanked trial kept where the tank changed G_d",
        "sims/scenarios/arm_redundancy.py",
        "    if not np.array_equal(model.reference.profile.stiffness, bare.stiffness):\n        return None\n",
        "",
        ("arm-impedance-learning",),
    ),
    Mutation("learning books: the integrator's ½MΔė² with its sign flipped", "sims/scenarios/arm_redundancy.py", "step**2 - 0.5 * inertia * rate_step**2", "step**2 + 0.5 * inertia * rate_step**2", ("arm-impedance-learning",)),
    Mutation("tank: refilled with twice the damper's work", "interaction/variable_impedance.py", "self.tank.step(pin.log6(H).vector, variable_stiffness_desired, self.last_dissipated)", "self.tank.step(pin.log6(H).vector, variable_stiffness_desired, 2.0 * self.last_dissipated)", ("hex-variable-impedance", "arm-variable-stiffness")),
    Mutation(
        "arm admittance: the reference predicted over the delay not kept within the servo's speed limit",
        "platforms/arm/controllers.py",
        "scaled_within(velocity + tau * accel, self.inner.speed_limit)",
        "velocity + tau * accel",
        ("arm-zenoh-admittance",),
    ),
    # --- the links ---
    Mutation(
        "zenoh plant: the command answering state k applied at tick k (no actuation delay)",
        "sims/servers/plant_server.py",
        "due = (self.tick - self.delay_ticks) & SEQ_MASK",
        "due = self.tick & SEQ_MASK",
        ("arm-zenoh-admittance",),
    ),
    Mutation(
        "zenoh plant: --delay-ticks ignored (always one period)",
        "sims/servers/plant_server.py",
        "due = (self.tick - self.delay_ticks) & SEQ_MASK",
        "due = (self.tick - 1) & SEQ_MASK",
        ("arm-zenoh-delay",),
    ),
    Mutation(
        "zenoh: joint state's wrench negated on the wire",
        "links/zenoh/wire.py",
        "_floats(position, velocity, effort, wrench_ext_tool)",
        "_floats(position, velocity, effort, -wrench_ext_tool)",
        ("arm-zenoh-admittance",),
    ),
    Mutation(
        "MAVLink: odometry's body rates kept in FRD (not turned to FLU)",
        "links/mavlink/offboard.py",
        "velocity_body, frames.frd_to_body(values[6:])",
        "velocity_body, values[6:]",
        ("hex-mavlink-wall",),
    ),
    Mutation(
        "MAVLink: the vehicle's own TOOL_WRENCH frame with the torque where the force goes",
        "sims/vehicle/telemetry.py",
        "*frames.body_to_frd(force_body).tolist(), *frames.body_to_frd(torque_body).tolist()",
        "*frames.body_to_frd(torque_body).tolist(), *frames.body_to_frd(force_body).tolist()",
        ("hex-mavlink-wall",),
    ),
    Mutation(
        "MAVLink: F/T force kept in FRD (not turned to the body's FLU)",
        "links/mavlink/offboard.py",
        "frames.frd_to_body(np.asarray(m.force))",
        "np.asarray(m.force)",
        ("hex-mavlink-wall",),
    ),
    # --- issue 17: the F/T pipeline ---
    Mutation("ft: gravity's sign in the payload regressor flipped", "interaction/ft/payload.py", "accel.linear = accel.linear - gravity_sensor", "accel.linear = accel.linear + gravity_sensor", ("arm-ft-calibration",)),
    Mutation("ft calibration: the known tool's mass not subtracted", "sims/scenarios/arm_ft.py", "payload_mass = result.mass - tool.mass", "payload_mass = result.mass", ("arm-ft-calibration",)),
    Mutation("ft: the inertial terms dropped from the compensation", "interaction/ft/compensation.py", "        if self.inertial:\n", "        if False:\n", ("arm-ft-inertial",)),
    Mutation("ft: a new bias taken at once (no ramp)", "interaction/ft/bias.py", "self._ramp_samples = int(round(ramp_time / period))", "self._ramp_samples = 1", ("arm-ft-rebias",)),
    Mutation("ft: the change detector's window never drops old terms", "interaction/ft/identification.py", "self.statistic += term - self._terms[self._next]", "self.statistic += term", ("arm-payload-pickup",)),
    Mutation("ft: RLS covariance not re-opened on a detected change", "sims/scenarios/arm_ft.py", "            rls.restart(PICKUP_REOPEN)\n", "", ("arm-payload-pickup",)),
    Mutation(
        "ft: the contact scenarios' held tare skipped (the sensor's bias read as a contact)",
        "sims/rigs/ft_measurement.py",
        "        self.pipeline.tare(np.mean(readings, axis=0), sample.twist_sensor, sample.accel_sensor, gravity_sensor)\n",
        "",
        ("arm-admittance", "hex-wall-contact"),
    ),
    Mutation("ft: the low-pass's state not carried between samples", "interaction/ft/filter.py", "zip(self._coefficients, self._state)", "zip(self._coefficients, self._state.copy())", ("hex-probe-ft", "arm-ft-inertial")),
)


@dataclass(frozen=True)
class Verdict:
    """What one scenario said about one defect."""

    scenario: str
    caught: bool
    detail: str
    """The failing metrics, or why there is no report."""


def copy_repository(target: Path) -> None:
    """The tracked and untracked-not-ignored files of the working tree, copied under ``target``."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPOSITORY, capture_output=True, check=True).stdout
    for relative in filter(None, listed.decode().split("\0")):
        source = REPOSITORY / relative
        if source.is_file():
            (target / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / relative)


def run_scenario(copy: Path, scenario: str, timeout: float, numba_cache: Path) -> Verdict:
    """``python -m sims.cli run SCENARIO --json`` in the copy, its compiled kernels cached in ``numba_cache``."""
    environment = {**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1", "NUMBA_CACHE_DIR": str(numba_cache)}
    try:
        result = subprocess.run([sys.executable, "-m", "sims.cli", "run", scenario, "--json"], cwd=copy, env=environment, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return Verdict(scenario, False, f"timed out after {timeout:g} s")
    try:
        report = json.loads(result.stdout)
    except json.JSONDecodeError:
        last = (result.stderr.strip().splitlines() or ["no output"])[-1]
        return Verdict(scenario, False, f"crashed (exit {result.returncode}): {last[:80]}")
    failing = [f"{name} = {'none' if metric['value'] is None else format(metric['value'], '.3g')}" for name, metric in report["metrics"].items() if not metric["ok"]]
    return Verdict(scenario, not report["passed"], ", ".join(failing[:3]) + (f" (+{len(failing) - 3} more)" if len(failing) > 3 else ""))


def try_mutation(copy: Path, mutation: Mutation, timeout: float) -> list[Verdict]:
    """Apply ``mutation`` to the copy, run its scenarios until one catches it, put the text back.

    The rows share one cache of compiled kernels, except a defect in a module that compiles kernels:
    numba keys a kernel's cache on its own file only, so a kernel that calls into the mutated module
    from another file would run its cached, unmutated code (and a mutated one would outlive the row).
    Such a row compiles afresh in a cache of its own, dropped after it."""
    path = copy / mutation.path
    original = path.read_text()
    if original.count(mutation.original) != 1:
        raise SystemExit(f"{mutation.name}: expected the original text once in {mutation.path}, found it {original.count(mutation.original)} times")
    path.write_text(original.replace(mutation.original, mutation.replacement))
    compiles = "numba" in original
    cache = Path(tempfile.mkdtemp(prefix="numba-", dir=copy)) if compiles else copy / ".numba-cache"
    verdicts = []
    try:
        for scenario in mutation.scenarios:
            verdicts.append(run_scenario(copy, scenario, timeout, cache))
            if verdicts[-1].caught:
                break
    finally:
        path.write_text(original)
        if compiles:
            shutil.rmtree(cache, ignore_errors=True)
    return verdicts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="run the one defect of this name")
    parser.add_argument("--list", action="store_true", help="list the defects and their scenarios, run nothing")
    parser.add_argument("--timeout", type=float, default=600.0, help="per scenario run [s]")
    arguments = parser.parse_args()
    mutations = [m for m in MUTATIONS if arguments.only in (None, m.name)]
    if not mutations:
        raise SystemExit(f"no defect named {arguments.only!r}; known: {'; '.join(m.name for m in MUTATIONS)}")
    if arguments.list:
        for mutation in mutations:
            print(f"{mutation.name}  [{mutation.path}]  → {', '.join(mutation.scenarios)}")
        return 0
    started = time.monotonic()
    rows = []
    with tempfile.TemporaryDirectory(prefix="mutations-") as folder:
        copy = Path(folder)
        copy_repository(copy)
        for mutation in mutations:
            verdicts = try_mutation(copy, mutation, arguments.timeout)
            catch = next((v for v in verdicts if v.caught), None)
            caught_by = f"{catch.scenario}: {catch.detail}" if catch else "NOT CAUGHT (" + "; ".join(f"{v.scenario}: {v.detail or 'passed'}" for v in verdicts) + ")"
            rows.append((mutation.name, f"`{mutation.path}`", caught_by))
            print(f"{mutation.name}: {caught_by}", file=sys.stderr, flush=True)
    caught = sum(not row[2].startswith("NOT CAUGHT") for row in rows)
    print("| defect | file | caught by (scenario: failing metrics) |\n|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print(f"\n{caught} of {len(rows)} caught; wall time {time.monotonic() - started:.0f} s")
    return 0 if caught == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
