"""The arm's torque tick under the 6-D geodesic impedance, in one compiled call (numba, ``cache=True``).

Measured (q, q̇, W_ext) → :func:`~platforms.arm.kernels.tick_terms` (tool pose and twist, J, J̇q̇, M, g,
c, then Λ, μ, γ) → the law's :func:`~interaction.impedance.geodesic_impedance_tick` (seed 000's
formulations on SE(3), with its check of the measured values) → :func:`~platforms.arm.kernels.limited_torque`
(τ = Jᵀ(W − γ) + g, the torque box and the rate box). These are the compiled functions the general
path of :class:`~platforms.arm.controllers.ArmTorqueController` calls one at a time from Python;
here one call runs them all, so a tick crosses from Python into compiled code once. What the
general path decides in Python between them is decided here the same way: a state that is not
finite leaves everything as it was (the caller holds the last torque); a measurement the law
refuses, or a law result that is not finite, sends the law's held wrench on to the torque map.

The reference must be at rest (Σ_d fixed: the error rate is the twist, a_ff = 0): the moving case
stays on the general path, as do output wrench limits and the measured-acceleration formulation.
"""

from __future__ import annotations

import numba
import numpy as np

from interaction.impedance import TICK_NOT_PLAUSIBLE, TICK_OK, geodesic_impedance_tick
from platforms.arm.kernels import OK, limited_torque, tick_terms

LAW_NONFINITE = 3
"""The law's status when its wrench is not finite (beyond :func:`~interaction.impedance.geodesic_impedance_tick`'s 0, 1, 2)."""


@numba.njit(cache=True)
def impedance_torque_tick(
    chain, condition_limit, code, T_world_desired, gains, zero6, position, velocity, wrench_ext, held_wrench, previous, has_previous, lower, upper, step, terms, wrench, torque
):
    """One tick into ``terms`` (the rows of :data:`~platforms.arm.kernels.TICK_ROWS`), ``wrench`` (the
    law's, or the held one it answered with) and ``torque``; returns (task status, damped modes, law
    status, τ finite, torque limit acted, rate limit acted). With a task status other than ``OK``
    only ``terms`` may have been written; with the law's ``TICK_HALF_TURN`` nothing after ``terms``.

    ``gains`` stacks (−𝔎, 𝔐, 𝔐⁻¹, 𝔅) and ``code`` is the formulation
    (:attr:`~interaction.impedance.SpatialImpedance.compiled_gains`, ``formulation_code``); ``zero6``
    is a read-only zero 6-vector (the unmeasured acceleration and the feed-forward of a fixed Σ_d);
    ``previous`` is the last torque, or ignored for g(q) of this tick when ``has_previous`` is False.
    """
    status, damped = tick_terms(chain, position, velocity, condition_limit, False, terms)
    if status != OK:
        return status, damped, TICK_OK, True, False, False
    T_world_tool = np.zeros((4, 4))
    inertia, jacobian = np.empty((6, 6)), np.empty((6, 6))
    twist, bias, gravity_wrench, gravity_torque = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    for r in range(3):
        T_world_tool[r, :3] = terms[r, :3]
        T_world_tool[r, 3] = terms[3, r]
    T_world_tool[3, 3] = 1.0
    for r in range(6):  # contiguous copies (loops: a numba slice assignment costs more)
        twist[r], bias[r], gravity_wrench[r], gravity_torque[r] = terms[4, r], terms[8, r], terms[9, r], terms[6, r]
        for c in range(6):
            inertia[r, c], jacobian[r, c] = terms[28 + r, c], terms[10 + r, c]
    law = geodesic_impedance_tick(code, T_world_tool, T_world_desired, twist, wrench_ext, zero6, twist, zero6, gains, inertia, bias, gravity_wrench, wrench)
    if law == TICK_OK and not np.isfinite(wrench.dot(wrench)):  # NaN, Inf, or so large that it overflows
        law = LAW_NONFINITE
    elif law != TICK_OK and law != TICK_NOT_PLAUSIBLE:
        return status, damped, law, True, False, False
    if law != TICK_OK:
        wrench[:] = held_wrench
    start = previous if has_previous else gravity_torque
    finite, torque_acted, rate_acted = limited_torque(jacobian, wrench, gravity_wrench, gravity_torque, zero6, start, lower, upper, step, torque)
    return status, damped, law, finite, torque_acted, rate_acted
