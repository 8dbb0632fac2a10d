"""The UR5e-like arm: Pinocchio model from the MJCF, task-space dynamics, wrench → joint torques."""

from platforms.arm.actuation import TorqueMap
from platforms.arm.model import ARM_MJCF, ArmModel, ArmState
from platforms.arm.task_space import ArmTaskSpace, TaskFrame

__all__ = ["ARM_MJCF", "ArmModel", "ArmState", "ArmTaskSpace", "TaskFrame", "TorqueMap"]
