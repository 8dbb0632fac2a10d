"""Task-space dynamics of the arm at its interaction frame, singularity-robust.

With the joint-space model M q̈ + c + g = τ + Jᵀ W_ext (c includes the joint damping D q̇) and
τ = Jᵀ W_act, the tool obeys the core's Λ V̇ + μ + γ = W_act + W_ext with (seed 000)

    Λ⁻¹ = J M⁻¹ Jᵀ,   μ = Λ (J M⁻¹ c − J̇ q̇),   γ = Λ J M⁻¹ g.

Regularisation rule (documented, tested): let s₁ ≥ … ≥ s_m be the eigenvalues of Λ⁻¹ and
ε = s₁ / κ_max. Modes with s_i ≥ ε are inverted exactly; softer modes get the damped inverse
s_i / (s_i² + λ_i²) with λ_i² = ε² − s_i², i.e. s_i / ε². This is damped least squares applied per
mode: continuous at s_i = ε, zero at a singularity, and ‖Λ‖ ≤ 1/ε = κ_max / s₁, so Λ, μ, γ and
the torques Jᵀ W stay finite and bounded through the wrist (q5 → 0), elbow (q3 → 0) and shoulder
singularities. Away from them (cond(Λ⁻¹) < κ_max) nothing changes.

The numerics run per tick in one compiled call, :func:`platforms.arm.kernels.tick_terms`: the
recursive dynamics of the chain read from Pinocchio's model (:mod:`platforms.arm.chain_dynamics`), then Λ, μ, γ.
"""

from __future__ import annotations

import enum
import math

import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError, ShapeError
from interaction.types import TaskDynamics, ToolState
from platforms.arm import kernels
from platforms.arm.chain_dynamics import chain_parameters
from platforms.arm.model import ArmModel


class TaskFrame(enum.Enum):
    """Which task coordinates the dynamics are written in."""

    TOOL = "tool"
    """6-D: body twist (v, ω) of the tool in the tool frame (Pinocchio LOCAL)."""
    TOOL_POSITION_WORLD = "tool-position-world"
    """3-D: velocity of the tool origin in world axes (LOCAL_WORLD_ALIGNED, linear rows)."""


class ArmTaskSpace:
    """The arm's kinematics and task-space dynamics for one (q, q̇), with a private workspace.

    Call :meth:`update` once per tick; then read the attributes.

    Args:
        model: the arm model.
        task_frame: 6-D tool frame (default) or 3-D world-aligned tool position.
        condition_limit: κ_max of the regularisation rule (module docstring).
    """

    def __init__(self, model: ArmModel, *, task_frame: TaskFrame | str = TaskFrame.TOOL, condition_limit: float = 1e4) -> None:
        if not (np.isfinite(condition_limit) and condition_limit > 1):
            raise ConfigurationError(f"condition_limit must be a finite number > 1, got {condition_limit}")
        if model.nv != 6:
            raise ConfigurationError(f"the task space's per-tick layout (kernels.TICK_ROWS) is for 6 joints, got {model.nv}")
        self.model = model
        self.task_frame = TaskFrame(task_frame)
        self.condition_limit = float(condition_limit)
        self._data = model.pinocchio.createData()  # for update_kinematics
        self._pinocchio, self._frame = model.pinocchio, model.tool_frame_id
        self._chain = chain_parameters(model.pinocchio, model.tool_frame_id)
        self._shape = (model.nv,)  # q and q̇ alike (revolute joints: nq = nv)
        self.dimension = 6 if self.task_frame is TaskFrame.TOOL else 3
        self._position_task = self.task_frame is TaskFrame.TOOL_POSITION_WORLD
        self._terms = np.zeros((kernels.TICK_ROWS, 6))
        self._pose: pin.SE3 | None = None
        self._dynamics: TaskDynamics | None = None
        self.twist_tool = self._terms[4]
        """The tool's body twist (v, ω) at the last update, in the tool frame (LOCAL) [m/s, rad/s]."""
        self.regularized_modes = 0
        """How many modes the last update damped (0 away from singularities)."""
        self.invalid_updates = 0
        """Updates refused because q or q̇ was not finite."""

    def update(self, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Compute pose, twist, Jacobian, M, c, g and Λ, μ, γ at (q, q̇).

        Returns False, and keeps the previous values, when q or q̇ is not finite: the caller then
        takes its safe action (``TorqueMap.hold``) instead of running a law on garbage.
        """
        if position.shape != self._shape or velocity.shape != self._shape:
            raise ShapeError(f"q and q̇ must have shape {self._shape}, got {position.shape}, {velocity.shape}")
        # One compiled pass (the chain read from Pinocchio's model at construction) fills this
        # tick's rows of kernels.TICK_ROWS: a fresh array, so that records of earlier ticks keep their values.
        terms = np.empty((kernels.TICK_ROWS, 6))
        status, damped = kernels.tick_terms(self._chain, position, velocity, self.condition_limit, self._position_task, terms)
        return self.adopt(status, damped, terms, position)

    def adopt(self, status: int, damped: int, terms: np.ndarray, position: np.ndarray) -> bool:
        """Take the result of a compiled pass of :func:`~platforms.arm.kernels.tick_terms` at q =
        ``position`` (``update``'s, or a fused tick's that ran it inside): its rows become this
        update's terms. Returns False, keeping the previous ones, when the state was not finite.

        Raises:
            ConfigurationError: M not positive definite, or Λ⁻¹ without an eigen decomposition.
        """
        if status == kernels.STATE_NOT_FINITE:
            self.invalid_updates += 1
            return False
        if status == kernels.MASS_NOT_DEFINITE:
            raise ConfigurationError(f"the mass matrix is not positive definite at q = {position.tolist()}")
        if status != kernels.OK:
            raise ConfigurationError("task-space inverse inertia has no eigen decomposition (non-finite state?)")
        self._terms = terms
        self._pose, self._dynamics = None, None  # built from the rows when first read
        self.twist_tool = terms[4]
        self.regularized_modes = damped
        return True

    @property
    def T_world_tool(self) -> pin.SE3:
        """Pose of the tool frame in the world at the last update (one object per update)."""
        if self._pose is None:
            terms = self._terms
            self._pose = pin.SE3(terms[0:3, 0:3], terms[3, 0:3])
        return self._pose

    @property
    def dynamics(self) -> TaskDynamics:
        """Λ, μ, γ of the task at the last update (one object per update)."""
        if self._dynamics is None:
            terms, m = self._terms, self.dimension
            self._dynamics = TaskDynamics.trusted(terms[28 : 28 + m, :m], terms[8, :m], terms[9, :m])
        return self._dynamics

    @property
    def gravity_torque(self) -> np.ndarray:
        """g(q) at the last update [N·m]."""
        return self._terms[6]

    @property
    def chain(self) -> np.ndarray:
        """The chain's parameters read from Pinocchio's model (:func:`~platforms.arm.chain_dynamics.chain_parameters`, read-only)."""
        return self._chain

    @property
    def jacobian(self) -> np.ndarray:
        """J of the task at the last update (6-D: the tool's, LOCAL; 3-D: the tool origin's, world axes)."""
        return self._terms[10 : 10 + self.dimension]

    @property
    def accel_bias(self) -> np.ndarray:
        """J̇q̇ of the task at the last update (the spatial acceleration at q̈ = 0; 3-D: classical, world axes)."""
        return self._terms[5, : self.dimension]

    @property
    def bias_torque(self) -> np.ndarray:
        """c(q, q̇) at the last update, with the joint damping D q̇ [N·m]."""
        return self._terms[7]

    @property
    def minv_jt(self) -> np.ndarray:
        """M⁻¹Jᵀ at the last update."""
        return self._terms[22:28, : self.dimension]

    @property
    def inertia(self) -> np.ndarray:
        """Λ at the last update (the same array as ``dynamics.inertia``)."""
        return self.dynamics.inertia

    def update_kinematics(self, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Only the tool pose and twist at (q, q̇), for laws that need no dynamics (admittance);
        the dynamics attributes keep their previous values. False if q or q̇ is not finite."""
        model, data, fid = self._pinocchio, self._data, self._frame
        if not self._usable(position, velocity):
            return False
        pin.forwardKinematics(model, data, position, velocity)
        self._pose = pin.updateFramePlacement(model, data, fid).copy()
        self.twist_tool = pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector
        return True

    def _usable(self, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Shapes right (else ShapeError) and every entry finite (else counted, False)."""
        if position.shape != self._shape or velocity.shape != self._shape:
            raise ShapeError(f"q and q̇ must have shape {self._shape}, got {position.shape}, {velocity.shape}")
        if not math.isfinite(position.dot(position) + velocity.dot(velocity)):
            self.invalid_updates += 1
            return False
        return True

    @property
    def mass_matrix(self) -> np.ndarray:
        """M(q) at the last update, full, with the joint armature."""
        return self._terms[16:22].copy()

    def tool_state(self, wrench_ext_tool: np.ndarray, joint_accel: np.ndarray | None = None) -> ToolState:
        """The core's measured state of the tool frame (6-D task frame only).

        With a measured q̈ the tool's body acceleration V̇ = J q̈ + J̇ q̇ is filled in too. The
        wrench is the caller's (a sensor's), so its shape is checked here; pose, twist and V̇ are
        this update's.
        """
        if not isinstance(wrench_ext_tool, np.ndarray) or wrench_ext_tool.shape != (6,):
            raise ShapeError(f"wrench_ext_tool must be a numpy array of shape (6,), got {getattr(wrench_ext_tool, 'shape', type(wrench_ext_tool).__name__)}")
        accel = None if joint_accel is None else self.jacobian @ joint_accel + self.accel_bias
        return ToolState.trusted(self.T_world_tool, self.twist_tool, wrench_ext_tool, accel)
