"""Control allocation: a body wrench → six rotor thrusts within [0, f_max].

Exact when feasible: f = A⁻¹ W (A is square and well conditioned for ±30° alternating tilts).
Otherwise, and always with failed rotors, a box-constrained QP solved by DAQP:

    min_f  ½ ‖S (A f − W)‖² + ½ ε ‖f‖²   s.t.  0 ≤ f_i ≤ f_max,i   (f_i = 0 for failed rotors)

with S = diag(s) the priority: by default torque first (s = 100), then the vertical force and the
interaction (probe) axis (s = 10), and the lateral force last (s = 1), so an infeasible demand
gives up tangential force before attitude or the contact force. ε = 1e-6 keeps the QP strictly
convex when rotors fail. The result says which bounds are active.

A QP that DAQP cannot solve (a demand of 1e14 N overflows its working set) is a fault, not an
exception: the allocator keeps the last feasible thrusts (before any, those of a level hover),
flags the result ``failed`` and counts it (``failures``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import daqp
import numba
import numpy as np

from interaction.errors import ConfigurationError
from interaction.spatial import cross3
from platforms.hexarotor.model import HexarotorModel

DEFAULT_PRIORITY = np.array((10.0, 1.0, 10.0, 100.0, 100.0, 100.0))
"""s for (f_x, f_y, f_z, τ_x, τ_y, τ_z) in the body frame: torque, then f_z and f_x (probe axis), then f_y."""


class Allocation(NamedTuple):
    """The allocator's answer.

    Attributes:
        thrusts: f, one per rotor [N].
        wrench: A f, the body wrench actually produced (about the body origin) [N, N·m].
        saturated: True when the demand was infeasible: the produced wrench differs from it.
        at_lower: indices of rotors at 0 N.
        at_upper: indices of rotors at f_max.
        failed: True when the QP failed and ``thrusts`` are the last feasible ones (see the module docstring).
    """

    thrusts: np.ndarray
    wrench: np.ndarray
    saturated: bool
    at_lower: tuple[int, ...]
    at_upper: tuple[int, ...]
    failed: bool = False


class Allocator:
    """Allocates body wrenches to rotor thrusts (see the module docstring).

    Args:
        model: the vehicle.
        priority: s, weights of the wrench components when the demand is infeasible.
        failed_rotors: indices of rotors that produce no thrust.
    """

    def __init__(self, model: HexarotorModel, *, priority: np.ndarray = DEFAULT_PRIORITY, failed_rotors: tuple[int, ...] = ()) -> None:
        n = model.rotor_count
        if any(not 0 <= i < n for i in failed_rotors):
            raise ConfigurationError(f"failed rotor indices must be in 0..{n - 1}, got {failed_rotors}")
        priority = np.asarray(priority, dtype=float)
        if priority.shape != (6,) or np.any(priority <= 0):
            raise ConfigurationError(f"priority must be 6 positive weights, got {priority.tolist()}")
        self.model = model
        self.failed_rotors = tuple(sorted(failed_rotors))
        self.A = model.allocation
        self._A_inv = np.linalg.inv(self.A) if not failed_rotors else None
        weighted = priority[:, None] * self.A
        self._H = weighted.T @ weighted + 1e-6 * np.eye(n)
        self._AtS2 = weighted.T * priority
        self._upper = model.thrust_max.astype(float).copy()
        self._upper[list(self.failed_rotors)] = 0.0
        self._lower = np.zeros(n)
        self._no_constraints = np.zeros((0, n))
        self.failures = 0
        """QPs that failed (each answered with the last feasible thrusts)."""
        self._feasible = np.zeros(n)  # until the level hover below is allocated
        self._feasible = self.allocate(model.body.hover_wrench_body(np.eye(3))).thrusts

    @property
    def wrench_envelope(self) -> tuple[np.ndarray, np.ndarray]:
        """(lowest, highest) value each body-wrench component can take over 0 ≤ f ≤ f_max [N, N·m]:
        a demand outside this box is beyond what the working rotors can ever produce."""
        A = self.A
        return np.minimum(A, 0.0) @ self._upper, np.maximum(A, 0.0) @ self._upper

    @property
    def lost_directions(self) -> np.ndarray:
        """Unit body wrenches the working rotors cannot produce at all (columns; empty if none)."""
        working = [i for i in range(self.model.rotor_count) if i not in self.failed_rotors]
        u, s, _ = np.linalg.svd(self.A[:, working])
        rank = int(np.sum(s > 1e-9 * s[0]))
        return u[:, rank:]

    def hover_thrust_direction(self) -> np.ndarray:
        """Body-frame direction u of the total thrust in which the working rotors can hover.

        With every rotor working, u = e_z. With one failed, the hover wrench m g (u, c × u) must be
        orthogonal to the lost direction d = (d_f, d_τ): (d_f + d_τ × c) · u = 0; u is the unit
        vector of that plane closest to e_z (the smallest tilt).
        """
        lost = self.lost_directions
        up = np.array((0.0, 0.0, 1.0))
        if lost.shape[1] == 0:
            return up
        if lost.shape[1] > 1:
            raise ConfigurationError(f"{lost.shape[1]} wrench directions lost: no hover attitude to choose")
        d = lost[:, 0]
        normal = d[:3] + cross3(d[3:], self.model.body.com_body)
        normal /= np.linalg.norm(normal)
        direction = up - (up @ normal) * normal
        return direction / np.linalg.norm(direction)

    def exact_inverse_and_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(A⁻¹, lower, upper) of the exact allocation, for a compiled tick that applies it itself
        (then :meth:`accept_exact`); None with failed rotors (every demand then goes to the QP)."""
        return None if self._A_inv is None else (self._A_inv, self._lower, self._upper)

    def accept_exact(self, thrusts: np.ndarray, wrench_body: np.ndarray) -> Allocation:
        """The answer for thrusts f = A⁻¹ W found within their bounds (they become the last feasible ones)."""
        self._feasible = thrusts
        return Allocation(thrusts, wrench_body, False, (), ())

    def allocate(self, wrench_body: np.ndarray) -> Allocation:
        """Thrusts for a body wrench (about the body origin, body frame)."""
        if wrench_body.shape != (6,):
            raise ConfigurationError(f"wrench_body must have shape (6,), got {wrench_body.shape}")
        if not math.isfinite(wrench_body.dot(wrench_body)):
            raise ConfigurationError(f"wrench_body must be finite, got {wrench_body.tolist()}")
        if self._A_inv is not None:
            thrusts = np.empty(self.model.rotor_count)
            if _exact_thrusts_within_bounds(self._A_inv, wrench_body, self._lower, self._upper, thrusts):
                return self.accept_exact(thrusts, wrench_body.copy())
        thrusts, _, exitflag, _ = daqp.solve(self._H, -(self._AtS2 @ wrench_body), self._no_constraints, self._upper, self._lower)
        failed = exitflag < 1
        if failed:
            self.failures += 1
            thrusts = self._feasible
        thrusts = np.clip(thrusts, self._lower, self._upper)
        self._feasible = thrusts
        tolerance = 1e-7 * self._upper.max()
        at_lower = tuple(int(i) for i in np.flatnonzero(thrusts <= self._lower + tolerance))
        at_upper = tuple(int(i) for i in np.flatnonzero((thrusts >= self._upper - tolerance) & (self._upper > 0)))
        achieved = self.A @ thrusts
        # Infeasible means the demand was not met (a failed rotor at 0 N alone is not saturation).
        saturated = bool(np.max(np.abs(achieved - wrench_body)) > 1e-5 * (1.0 + np.max(np.abs(wrench_body))))
        return Allocation(thrusts, achieved, saturated or failed, at_lower, at_upper, failed)


@numba.njit(cache=True)
def _exact_thrusts_within_bounds(A_inv, wrench_body, lower, upper, thrusts):
    """Writes f = A⁻¹ W into ``thrusts``; True when every f_i lies within [lower_i, upper_i] (the
    demand is feasible as it is; compiled: a 6 × 6 product and a box test)."""
    feasible = True
    for i in range(thrusts.shape[0]):
        total = 0.0
        for j in range(wrench_body.shape[0]):
            total += A_inv[i, j] * wrench_body[j]
        thrusts[i] = total
        if not lower[i] <= total <= upper[i]:
            feasible = False
    return feasible
