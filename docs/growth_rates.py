"""Why the single-axis models of arm-delayed-contact and arm-stiff-admittance miss the measured growth rates.

``PYTHONPATH=. .venv/bin/python docs/growth_rates.py`` (about a minute). It prints, for the bare runs:

1. the measured rate as the scenarios measure it (:func:`~sims.tooling.identification.contact_growth_rate`,
   swings above 1e-3 / 1e-4 N) and with the swings below 0.1 N left out (0.3–0.5 % of the static force);
2. for arm-delayed-contact, the whole arm's sampled loop linearised at HOME: M(q) (with armature, as
   MuJoCo's), the joint damping, the spring K_env along world z at the tip (J_zᵀK_env J_z), the gravity-only
   6-D PD acting through the tool's body Jacobian on the state N ticks old (and g(q) compensated at it), the
   torque held over each 1 ms tick (exact ZOH), the N-tick delay as N copies of the state; its dominant
   eigenvalue's rate and frequency, and the same linear loop driven by the scenario's ramp, its contact force
   against MuJoCo's over the window the scenario measures.
"""

from __future__ import annotations

import importlib
import math

import mujoco
import numpy as np
import pinocchio as pin
import scipy.linalg

from interaction.trajectory import min_jerk
from platforms.arm.model import HOME
from sims.plants.arm import ArmSim, build_arm_model
from sims.rigs import stiff_press as press
from sims.rigs.arm import arm_model
from sims.rigs.tunings import ARM_PERIOD
from sims.tooling.identification import contact_growth_rate

SWING_FLOOR = 0.1  # [N]: a swing below it is a wiggle of the ramp's transient, not the contact oscillation
delayed = importlib.import_module("sims.scenarios.arm_delayed_contact")
stiff = importlib.import_module("sims.scenarios.arm_stiff_admittance")


class WholeArmDelayedLoop:
    """The linearised sampled loop of arm-delayed-contact on all six joints (module docstring, 2)."""

    def __init__(self, delay_ticks: int) -> None:
        arm = arm_model()
        model, data = arm.pinocchio, arm.pinocchio.createData()
        q = np.array(HOME, dtype=float)
        sim = ArmSim(build_arm_model(None), HOME)
        mass = np.zeros((sim.model.nv, sim.model.nv))
        mujoco.mj_forward(sim.model, sim.data)
        mujoco.mj_fullM(sim.model, sim.data, mass)
        n = self.n = 6
        mass = mass[:n, :n]
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        self.J_body = pin.getFrameJacobian(model, data, arm.tool_frame_id, pin.LOCAL)
        self.J_normal = pin.getFrameJacobian(model, data, arm.tool_frame_id, pin.LOCAL_WORLD_ALIGNED)[2:3, :]
        gravity_gradient = pin.computeGeneralizedGravityDerivatives(model, data, q)
        gains = press.gains()
        self.K, self.B, self.gravity_gradient = gains.stiffness, gains.damping, gravity_gradient
        spring = press.ENVIRONMENT_STIFFNESS * self.J_normal.T @ self.J_normal
        inverse = np.linalg.inv(mass)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ (spring + gravity_gradient), -inverse @ np.diag(sim.model.dof_damping[:n])]])
        Bc = np.vstack([np.zeros((n, n)), inverse])
        held = scipy.linalg.expm(np.block([[A, Bc], [np.zeros((n, 3 * n))]]) * ARM_PERIOD)
        self.Ad, self.Bd = held[: 2 * n, : 2 * n], held[: 2 * n, 2 * n :]
        self.delay = delay_ticks

    def law(self, state: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """τ − g of the gravity-only PD on a (delayed) state, linearised: Jᵀ(−K J δq − B J δq̇) + (∂g/∂q) δq."""
        n = self.n
        error = state - desired
        return -(self.J_body.T @ self.K @ self.J_body @ error[:n] + self.J_body.T @ self.B @ self.J_body @ error[n:]) + self.gravity_gradient @ state[:n]

    def dominant_mode(self) -> tuple[float, float]:
        """ln|λ|/ΔT [1/s] and the frequency [Hz] of the one-tick map's largest eigenvalue."""
        n, N = self.n, self.delay
        size = 2 * n * (N + 1)
        transition = np.zeros((size, size))
        transition[: 2 * n, : 2 * n] = self.Ad
        feedback = self.law(np.eye(2 * n), np.zeros((2 * n, 2 * n)))  # the law's matrix on the state
        transition[: 2 * n, 2 * n * N :] += self.Bd @ feedback
        for i in range(N):
            transition[2 * n * (i + 1) : 2 * n * (i + 2), 2 * n * i : 2 * n * (i + 1)] = np.eye(2 * n)
        eigenvalues = np.linalg.eigvals(transition)
        top = eigenvalues[np.argmax(np.abs(eigenvalues))]
        return math.log(abs(top)) / ARM_PERIOD, abs(math.atan2(top.imag, top.real)) / (2 * math.pi * ARM_PERIOD)

    def ramp_force(self, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """The contact force [N] per tick as the scenario's ramp drives the linear loop (a two-sided spring)."""
        n, steps = self.n, round(duration / ARM_PERIOD)
        to_joints = np.linalg.inv(self.J_body)
        history = [np.zeros(2 * n)] * (self.delay + 1)
        times, force = np.zeros(steps), np.zeros(steps)
        for k in range(steps):
            t = k * ARM_PERIOD
            s, ds, _ = min_jerk(min(t / press.RAMP, 1.0))
            depth_rate = press.DEPTH * ds / press.RAMP if t < press.RAMP else 0.0
            desired = np.r_[to_joints @ np.r_[0.0, 0.0, press.DEPTH * s, 0.0, 0.0, 0.0], to_joints @ np.r_[0.0, 0.0, depth_rate, 0.0, 0.0, 0.0]]
            state = self.Ad @ history[-1] + self.Bd @ self.law(history[0], desired)  # the state delay ticks old, the reference of now
            history = [*history[1:], state]
            times[k], force[k] = t + ARM_PERIOD, press.ENVIRONMENT_STIFFNESS * max(0.0, -float(self.J_normal[0] @ state[:n]))
        return times, force


def main() -> None:
    measured = delayed.delayed_run(20, False, duration=0.6)
    loop = WholeArmDelayedLoop(20)
    rate, frequency = loop.dominant_mode()
    times, force = loop.ramp_force(0.6)
    off = measured.time[np.flatnonzero((measured.time > 0.1) & (measured.force <= 0.0))[0]]
    window = (measured.time > 0.1) & (measured.time < off)
    print("arm-delayed-contact, 20 ms, bare:")
    print(f"  measured as the scenario does (floor {delayed.GROWTH_FLOOR} N): {contact_growth_rate(measured.time, measured.force, 0.1, floor=delayed.GROWTH_FLOOR):+.1f} 1/s")
    print(f"  measured, swings below {SWING_FLOOR} N left out: {contact_growth_rate(measured.time, measured.force, 0.1, floor=SWING_FLOOR):+.1f} 1/s")
    print(f"  single-axis root (the scenario's model): {press.predicted_growth_rate(20):+.1f} 1/s")
    print(f"  whole-arm sampled loop: dominant mode {rate:+.1f} 1/s at {frequency:.1f} Hz")
    print(f"  whole-arm loop under the ramp, measured the same way (floor {SWING_FLOOR} N): {contact_growth_rate(times, force, 0.1, floor=SWING_FLOOR):+.1f} 1/s")
    rms = float(np.sqrt(np.mean((force[window] - measured.force[window]) ** 2)))
    print(f"  its contact force against MuJoCo's, 0.1 s to the first loss of contact ({off:.3f} s): {rms:.2f} N RMS (MuJoCo's: {np.sqrt(np.mean(measured.force[window] ** 2)):.2f} N RMS)")
    print(f"  5 ms: whole-arm dominant mode {WholeArmDelayedLoop(5).dominant_mode()[0]:+.1f} 1/s; single-axis {press.predicted_growth_rate(5):+.1f} 1/s")
    run = stiff.contact_run(False, duration=1.5)
    print("arm-stiff-admittance, bare:")
    print(f"  measured as the scenario does (floor {stiff.GROWTH_FLOOR} N): {contact_growth_rate(run.time, run.force, 0.1, floor=stiff.GROWTH_FLOOR):+.2f} 1/s")
    print(f"  measured, swings below {SWING_FLOOR} N left out: {contact_growth_rate(run.time, run.force, 0.1, floor=SWING_FLOOR):+.2f} 1/s")
    print(f"  single-axis sampled loop (the scenario's model): {stiff.predicted_growth_rate():+.2f} 1/s")


if __name__ == "__main__":
    main()
