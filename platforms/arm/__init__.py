"""The UR5e-like arm: Pinocchio model from the MJCF, task-space dynamics, wrench → joint torques,
and the arm as a redundant manipulator for a 3-D position task (seed 004)."""

from platforms.arm.actuation import TorqueMap
from platforms.arm.model import ARM_MJCF, ArmModel, ArmState
from platforms.arm.null_space import ArmNullSpace
from platforms.arm.task_space import ArmTaskSpace, TaskFrame

__all__ = ["ARM_MJCF", "ArmModel", "ArmNullSpace", "ArmState", "ArmTaskSpace", "TaskFrame", "TorqueMap"]
