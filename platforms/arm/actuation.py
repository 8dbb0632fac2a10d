"""Wrench → joint torques for the arm, with limits as real torque-controlled arms have them.

τ = Jᵀ (W − γ) + g + N τ_posture, then |τ_i| ≤ τ_max,i, then |τ_k − τ_{k−1}| ≤ ṫ_max h.

* The task-space gravity wrench γ in the law's output is swapped for the joint-space gravity
  torque g: identical where J is square and regular (Jᵀγ = g), and still exact where the
  regularisation of Λ (see :mod:`platforms.arm.task_space`) damps a singular mode.
* N = I − Jᵀ J̄ᵀ with J̄ = M⁻¹ Jᵀ Λ is the dynamically consistent null-space projector: a posture
  torque through N produces no task-space acceleration (tasks of dimension < 6).
* The rate limit defaults to libfranka's 1 N·m per ms; on the first call the previous torque is
  taken as g(q), so a controller starting on a resting arm does not ramp up from zero, or as the
  torque the arm applies now when given (``reset(previous)``: taking over a running arm).

The map and the clip run per tick in :func:`platforms.arm.kernels.limited_torque` (compiled).
"""

from __future__ import annotations

import numpy as np

from interaction.errors import ConfigurationError
from interaction.types import Fault, Limited, TorqueCommand, WrenchCommand
from platforms.arm import kernels
from platforms.arm.task_space import ArmTaskSpace

_new_tuple = tuple.__new__  # a TorqueCommand from its three fields, without the NamedTuple's Python-level __new__ (per tick)

TORQUE_RATE_LIMIT = 1000.0
"""ṫ_max [N·m/s]: libfranka's 1 N·m per ms, the controllers' default and the arm-server's motor drivers'."""


class TorqueMap:
    """Maps a law's wrench to limited joint torques.

    Args:
        task_space: the arm's task space (updated for this tick before each call).
        period: control period h [s].
        rate_limit: ṫ_max [N·m/s] (inf for none).
        posture: q₀ for the null-space posture term (None: no posture term).
        posture_stiffness, posture_damping: K_q [N·m/rad] and D_q [N·m·s/rad] of τ_posture.
    """

    def __init__(
        self,
        task_space: ArmTaskSpace,
        *,
        period: float,
        rate_limit: float = TORQUE_RATE_LIMIT,
        posture: np.ndarray | None = None,
        posture_stiffness: float = 10.0,
        posture_damping: float = 2.0,
    ) -> None:
        if not (np.isfinite(period) and period > 0) or not rate_limit > 0:
            raise ConfigurationError(f"period and rate_limit must be positive, got {period}, {rate_limit}")
        self.task_space = task_space
        self.period = float(period)
        self.rate_limit = float(rate_limit)
        self.posture = None if posture is None else np.array(posture, dtype=float)
        self.posture_stiffness = float(posture_stiffness)
        self.posture_damping = float(posture_damping)
        self.limits = task_space.model.torque_limits
        self._upper = self.limits
        self._lower = -self.limits
        self._step = self.rate_limit * self.period
        self._previous: np.ndarray | None = None
        self._no_extra = np.zeros(task_space.model.nv)

    def reset(self, previous: np.ndarray | None = None) -> None:
        """Forget the previous torque: the next call rate-limits from ``previous`` (the torque the
        arm is applying now, when taking over a running arm), or from g(q) if None."""
        self._previous = None if previous is None else np.array(previous, dtype=float)

    def hold(self) -> TorqueCommand:
        """The safe action when the joint state is not usable: repeat the last torque (the last
        gravity torque before the first command), flagged INVALID_MEASUREMENT."""
        previous = self.task_space.gravity_torque if self._previous is None else self._previous
        return TorqueCommand(previous, Limited.NONE, Fault.INVALID_MEASUREMENT)

    def torques(self, command: WrenchCommand, velocity: np.ndarray, position: np.ndarray | None = None) -> TorqueCommand:
        """τ for this tick from the law's command (see the module docstring)."""
        ts = self.task_space
        extra = self._no_extra
        if self.posture is not None and position is not None and ts.dimension < ts.model.nv:
            posture_torque = self.posture_stiffness * (self.posture - position) - self.posture_damping * velocity
            extra = posture_torque - ts.jacobian.T.dot(ts.inertia.dot(ts.minv_jt.T.dot(posture_torque)))
        previous = ts.gravity_torque if self._previous is None else self._previous
        torque = np.empty(previous.shape[0])
        finite, torque_acted, rate_acted = kernels.limited_torque(
            ts.jacobian, command.wrench, ts.dynamics.gravity_wrench, ts.gravity_torque, extra, previous, self.lower, self.upper, self.step_limit, torque
        )
        return self.finish(torque, command.limited, command.fault, finite, torque_acted, rate_acted)

    @property
    def lower(self) -> np.ndarray:
        """−τ_max [N·m], the torque box's lower side (what :func:`~platforms.arm.kernels.limited_torque` takes)."""
        return self._lower

    @property
    def upper(self) -> np.ndarray:
        """τ_max [N·m] (read-only)."""
        return self._upper

    @property
    def step_limit(self) -> float:
        """ṫ_max h [N·m], the most the torque may move in one period."""
        return self._step

    @property
    def last_torque(self) -> np.ndarray | None:
        """The torque the next tick's rate limit acts around; None before the first (then g(q) of that tick)."""
        return self._previous

    def finish(self, torque: np.ndarray, limited: Limited, fault: Fault, finite: bool, torque_acted: bool, rate_acted: bool) -> TorqueCommand:
        """End a tick whose τ :func:`~platforms.arm.kernels.limited_torque` wrote into ``torque``
        (here, or inside a fused compiled tick): it becomes the previous torque, and the limits that
        acted and the fault are added to the law's (``limited``, ``fault``)."""
        if torque_acted:
            limited |= Limited.TORQUE
        if rate_acted:
            limited |= Limited.TORQUE_RATE
        self._previous = torque
        return _new_tuple(TorqueCommand, (torque, limited, fault if finite else Fault.NONFINITE_RESULT))
