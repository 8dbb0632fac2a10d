"""The hexarotor's 6-D impedance tick in one compiled call: body state → rotor thrust commands.

One tick is, in order (each stage the compiled function its generic path calls):

1. the tool state, V_tool = Ad_{T_tool_body} V_body and the same for V̇, T_world_tool = T_world_body T_body_tool
   (:meth:`~platforms.rigid_body.RigidBody.tool_state`);
2. the task dynamics Λ, μ, γ at the tool (:meth:`~platforms.rigid_body.RigidBody.task_dynamics`);
3. the geodesic :class:`~interaction.SpatialImpedance` law at a reference at rest, its measurement
   check included (the law's own compiled tick);
4. the wrench about the body origin, Ad*_{T_body_tool} W (:meth:`~platforms.rigid_body.RigidBody.wrench_at_body`);
5. the exact allocation f = A⁻¹ W with its test 0 ≤ f ≤ f_max (:meth:`~platforms.hexarotor.Allocator.allocate`);
6. the rotor-lag inversion (:class:`~platforms.hexarotor.rotor_dynamics.RotorLagCompensation`).

The law's result is finished by the law itself (its limits, counters and held command), so the law's
record is the one a generic tick leaves. Whenever a stage does not apply — a law with another spring or a
reference that moves, a measurement that is not plausible, a rotation near a half turn, a result that is
not finite, an infeasible demand (the QP), failed rotors, an output limit that acted — the tick runs the
generic path instead, which then decides and answers exactly as it always did.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin

from interaction import Formulation, PoseReference, SpatialImpedance, WrenchCommand
from interaction.impedance import geodesic_impedance_tick
from platforms.hexarotor.allocation import Allocation, Allocator, _exact_thrusts_within_bounds
from platforms.hexarotor.rotor_dynamics import RotorLagCompensation, _lag_inverse
from platforms.rigid_body import RigidBody, _bias_and_gravity_wrench, _motions_to_tool

_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)
_DONE = 0  # the kernel's answer when every stage applied; anything else: take the generic path


class ImpedanceTick(NamedTuple):
    """What one tick produced.

    Attributes:
        command: the law's command, its wrench about the tool origin, tool frame [N, N·m].
        allocation: the allocator's answer for that wrench about the body origin.
        thrust_command: the rotor commands after the lag inversion [N].
    """

    command: WrenchCommand
    allocation: Allocation
    thrust_command: np.ndarray


class HexImpedanceTick:
    """Steps a :class:`~interaction.SpatialImpedance` on the vehicle down to the rotor commands (module docstring).

    Args:
        body: the vehicle's rigid body, its tool frame the law's interaction frame.
        allocator: the body wrench → thrusts map (its exact inverse is used only with every rotor working).
        rotors: the rotor-lag inversion of the control period.
    """

    def __init__(self, body: RigidBody, allocator: Allocator, rotors: RotorLagCompensation) -> None:
        self.body = body
        self.allocator = allocator
        self.rotors = rotors
        self._thrust_shape = rotors.thrust_max.shape
        exact = allocator.exact_inverse_and_bounds()
        self._exact = exact is not None and self._thrust_shape == (6,)
        self._vehicle_terms = _vehicle_terms(body, exact, rotors) if self._exact else None

    def step(
        self,
        law: SpatialImpedance,
        reference: PoseReference,
        T_world_body: pin.SE3,
        twist_body: np.ndarray,
        wrench_ext_tool: np.ndarray,
        accel_body: np.ndarray | None,
        thrusts_measured: np.ndarray,
    ) -> ImpedanceTick:
        """One tick from the measured body state (pose world ← body, body twist and acceleration in
        the body frame, F/T wrench about the tip in the tip frame, rotor thrusts [N])."""
        terms = _geodesic_law_terms(law)
        if (
            terms is not None
            and self._exact
            and reference.is_static
            and reference.is_plausible
            and (accel_body is not None or law.formulation is not Formulation.JOINT_DYNAMICS)  # else the law's own error
            and isinstance(T_world_body, pin.SE3)
            and _is_vector6(twist_body)
            and _is_vector6(wrench_ext_tool)
            and (accel_body is None or _is_vector6(accel_body))
            and isinstance(thrusts_measured, np.ndarray)
            and thrusts_measured.shape == self._thrust_shape
        ):
            code, gains, output = terms
            out = np.empty((5, 6))  # wrench_tool, twist_tool, wrench_body, thrusts, thrust_command
            status = _impedance_tick(
                code, gains, self._vehicle_terms, T_world_body.homogeneous, twist_body, wrench_ext_tool, _ZERO6 if accel_body is None else accel_body,
                reference.T_world_desired.homogeneous, thrusts_measured, out,
            )  # fmt: skip
            if status == _DONE:
                wrench_tool = out[0]
                command = output.finish(wrench_tool, out[1])
                if command.wrench is wrench_tool:  # no limit acted: the allocation made for it stands
                    return ImpedanceTick(command, self.allocator.accept_exact(out[3], out[2]), out[4])
                return self._realise(command, thrusts_measured)
        tool = self.body.tool_state(T_world_body, twist_body, wrench_ext_tool, accel_body)
        return self._realise(law.step(tool, reference, self.body.task_dynamics(tool.T_world_tool, tool.twist_tool)), thrusts_measured)

    def _realise(self, command: WrenchCommand, thrusts_measured: np.ndarray) -> ImpedanceTick:
        """The generic path from the law's command on: wrench to the body, allocation (the QP when
        infeasible), rotor-lag inversion."""
        allocation = self.allocator.allocate(self.body.wrench_at_body(command.wrench))
        return ImpedanceTick(command, allocation, self.rotors.command(allocation.thrusts, thrusts_measured))


def _geodesic_law_terms(law: SpatialImpedance):
    """(formulation code, stacked gains (−𝔎, 𝔐, 𝔐⁻¹, 𝔅), the law's output stage) of a law that steps
    through its compiled geodesic tick, else None. The one place that reads the law's compiled-path
    attributes: the fused tick runs exactly what the law's own compiled path runs."""
    if law.spring is not law._compiled_spring:  # None unless the law built its own geodesic spring
        return None
    return law.formulation_code, law._geodesic_gains, law._output


def _vehicle_terms(body: RigidBody, exact: tuple[np.ndarray, np.ndarray, np.ndarray], rotors: RotorLagCompensation) -> np.ndarray:
    """The vehicle's constant terms in one read-only (7, 6, 6) array for the kernel (one argument, not
    eleven): Ad_{T_tool_body}, Ad*_{T_body_tool}, Λ, A⁻¹, the rows (lower, upper, f_max, (g, lag gain)),
    T_body_tool in the top-left 4 × 4, and γ's map −Λ[:, :3] (see :func:`_impedance_tick`)."""
    A_inv, lower, upper = exact
    terms = np.zeros((7, 6, 6))
    terms[0] = body.T_body_tool.inverse().action
    terms[1] = body.T_body_tool.dualAction
    terms[2] = body.inertia_tool
    terms[3] = A_inv
    terms[4, 0], terms[4, 1], terms[4, 2] = lower, upper, rotors.thrust_max
    terms[4, 3, :3], terms[4, 3, 3] = body.gravity_world, rotors.gain
    terms[5, :4, :4] = body.T_body_tool.homogeneous
    terms[6, :, :3] = -body.inertia_tool[:, :3]
    terms.setflags(write=False)
    return terms


def _is_vector6(value: object) -> bool:
    return isinstance(value, np.ndarray) and value.shape == (6,)


@numba.njit(cache=True)
def _impedance_tick(code, gains, vehicle_terms, T_world_body, twist_body, wrench_ext_tool, accel_body, T_world_desired, thrusts_measured, out):
    """Stages 1–6 of the module docstring into ``out`` = (W_tool, V_tool, W_body, f, f_cmd), the
    vehicle's terms laid out by :func:`_vehicle_terms`; returns 0 when all applied, else the stage's
    refusal (1 measurement not plausible, 2 near a half turn, 3 a wrench not finite, 4 the exact
    thrusts outside their bounds)."""
    Ad_tool_body, Ad_tool_body_dual, inertia_tool, A_inv = vehicle_terms[0], vehicle_terms[1], vehicle_terms[2], vehicle_terms[3]
    lower, upper, thrust_max, gravity_world, lag_gain = vehicle_terms[4, 0], vehicle_terms[4, 1], vehicle_terms[4, 2], vehicle_terms[4, 3, :3], vehicle_terms[4, 3, 3]
    T_body_tool, gravity_map = vehicle_terms[5, :4, :4], vehicle_terms[6, :, :3]
    motion_tool = np.empty((2, 6))
    _motions_to_tool(Ad_tool_body, twist_body, accel_body, motion_tool)
    twist_tool = motion_tool[0]
    T_world_tool = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            T_world_tool[i, j] = T_world_body[i, 0] * T_body_tool[0, j] + T_world_body[i, 1] * T_body_tool[1, j] + T_world_body[i, 2] * T_body_tool[2, j] + T_world_body[i, 3] * T_body_tool[3, j]
    bias, gravity = np.empty(6), np.empty(6)
    _bias_and_gravity_wrench(inertia_tool, gravity_map, T_world_tool[:3, :3], gravity_world, twist_tool, bias, gravity)
    wrench_tool = out[0]
    status = geodesic_impedance_tick(code, T_world_tool, T_world_desired, twist_tool, wrench_ext_tool, motion_tool[1], twist_tool, _ZERO6, gains, inertia_tool, bias, gravity, wrench_tool)
    if status != 0:
        return status
    out[1] = twist_tool
    wrench_body = out[2]
    for i in range(6):
        total = 0.0
        for j in range(6):
            total += Ad_tool_body_dual[i, j] * wrench_tool[j]
        wrench_body[i] = total
    squares = 0.0
    for i in range(6):
        squares += wrench_tool[i] * wrench_tool[i] + wrench_body[i] * wrench_body[i]
    if not math.isfinite(squares):  # NaN, Inf, or so large that it overflows (the law's and the allocator's own test)
        return 3
    if not _exact_thrusts_within_bounds(A_inv, wrench_body, lower, upper, out[3]):
        return 4
    _lag_inverse(out[3], thrusts_measured, lag_gain, thrust_max, out[4])
    return _DONE
