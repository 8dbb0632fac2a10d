"""Task-space dynamics of a free rigid body at a body-fixed tool frame.

Body-frame Newton–Euler at any body-fixed frame: with Λ the spatial inertia expressed there and V
the body twist, W = Λ V̇ − ad_Vᵀ(Λ V) (Featherstone; Pinocchio's ``v ×* (I v)``). Gravity adds
the wrench (m g, c × m g) at the tool origin, c the centre of mass in the tool frame. So, in the
core's form Λ V̇ + μ + γ = W_act + W_ext:

    Λ = Ad_{T_body_tool}ᵀ I_body Ad_{T_body_tool},  μ = −ad_Vᵀ(Λ V) = V ×* (Λ V),  γ = −(m Rᵀ g, c × m Rᵀ g).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError
from interaction.spatial import cross3, twist_cross_wrench
from interaction.types import TaskDynamics
from interaction.validation import as_matrix, as_vector, check_symmetric_definite

GRAVITY_WORLD = np.array((0.0, 0.0, -9.81))
"""Gravitational acceleration in the z-up world frame [m/s²]."""


@dataclass(frozen=True)
class RigidBody:
    """A rigid body with a tool frame.

    Attributes:
        mass: m [kg].
        inertia_com: rotational inertia about the centre of mass, in body axes [kg·m²].
        T_body_tool: pose of the tool frame in the body frame.
        gravity_world: gravitational acceleration in the world frame [m/s²].
        com_body: centre of mass in the body frame [m] (zero: the body frame is at the CoM).
    """

    mass: float
    inertia_com: np.ndarray
    T_body_tool: pin.SE3 = field(default_factory=pin.SE3.Identity)
    gravity_world: np.ndarray = field(default_factory=lambda: GRAVITY_WORLD.copy())
    com_body: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia_tool: np.ndarray = field(init=False, repr=False, compare=False)
    com_tool: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ConfigurationError(f"mass must be a finite positive number of kg, got {self.mass}")
        inertia_com = as_matrix("inertia_com", self.inertia_com, 3)
        check_symmetric_definite("inertia_com", inertia_com, definite=True)
        object.__setattr__(self, "inertia_com", inertia_com)
        object.__setattr__(self, "gravity_world", as_vector("gravity_world", self.gravity_world, 3))
        object.__setattr__(self, "com_body", as_vector("com_body", self.com_body, 3))
        body_inertia = pin.Inertia(float(self.mass), self.com_body.copy(), inertia_com)
        tool_inertia = self.T_body_tool.actInv(body_inertia).matrix()
        tool_inertia.setflags(write=False)
        object.__setattr__(self, "inertia_tool", tool_inertia)
        object.__setattr__(self, "com_tool", as_vector("com_tool", self.T_body_tool.actInv(self.com_body.copy()), 3))

    def task_dynamics(self, T_world_tool: pin.SE3, twist_tool: np.ndarray) -> TaskDynamics:
        """Λ, μ, γ at the tool frame for the body at this pose and body twist (tool frame)."""
        inertia = self.inertia_tool
        gravity_force_tool = self.mass * (T_world_tool.rotation.T @ self.gravity_world)
        gravity_wrench = np.concatenate((gravity_force_tool, cross3(self.com_tool, gravity_force_tool)))
        return TaskDynamics(inertia, twist_cross_wrench(twist_tool, inertia @ twist_tool), -gravity_wrench)
