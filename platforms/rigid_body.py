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
from interaction.spatial import cross3
from interaction.types import TaskDynamics, ToolState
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
    _inertia_tool_pin: pin.Inertia = field(init=False, repr=False, compare=False)
    _gravity_map: np.ndarray = field(init=False, repr=False, compare=False)
    _Ad_tool_body: np.ndarray = field(init=False, repr=False, compare=False)
    _Ad_tool_body_dual: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ConfigurationError(f"mass must be a finite positive number of kg, got {self.mass}")
        inertia_com = as_matrix("inertia_com", self.inertia_com, 3)
        check_symmetric_definite("inertia_com", inertia_com, definite=True)
        object.__setattr__(self, "inertia_com", inertia_com)
        object.__setattr__(self, "gravity_world", as_vector("gravity_world", self.gravity_world, 3))
        object.__setattr__(self, "com_body", as_vector("com_body", self.com_body, 3))
        body_inertia = pin.Inertia(float(self.mass), self.com_body.copy(), inertia_com)
        tool_inertia_pin = self.T_body_tool.actInv(body_inertia)
        tool_inertia = tool_inertia_pin.matrix()
        tool_inertia.setflags(write=False)
        object.__setattr__(self, "inertia_tool", tool_inertia)
        object.__setattr__(self, "_inertia_tool_pin", tool_inertia_pin)
        object.__setattr__(self, "_gravity_map", -tool_inertia[:, :3])
        object.__setattr__(self, "com_tool", as_vector("com_tool", self.T_body_tool.actInv(self.com_body.copy()), 3))
        object.__setattr__(self, "_Ad_tool_body", self.T_body_tool.inverse().action)
        object.__setattr__(self, "_Ad_tool_body_dual", self.T_body_tool.dualAction)

    def hover_wrench_body(self, R_world_body: np.ndarray) -> np.ndarray:
        """The body wrench (about the body origin, body frame) that holds the body still against
        gravity at attitude R: f = −m Rᵀ g through the centre of mass, so τ = c × f."""
        force = -self.mass * R_world_body.T.dot(self.gravity_world)
        return np.concatenate((force, cross3(self.com_body, force)))

    def tool_state(self, T_world_body: pin.SE3, twist_body: np.ndarray, wrench_ext_tool: np.ndarray, accel_body: np.ndarray | None = None) -> ToolState:
        """The body's measured state seen at the tool frame: V_tool = Ad_{T_tool_body} V_body, the
        same for the spatial acceleration (a body-fixed frame); the wrench is already at the tool."""
        Ad = self._Ad_tool_body
        accel = None if accel_body is None else Ad.dot(accel_body)
        return ToolState(T_world_body * self.T_body_tool, Ad.dot(twist_body), wrench_ext_tool, accel)

    def wrench_at_body(self, wrench_tool: np.ndarray) -> np.ndarray:
        """A wrench about the tool origin (tool frame) as the same wrench about the body origin,
        in the body frame: Ad_{T_tool_body}ᵀ W = Ad*_{T_body_tool} W."""
        return self._Ad_tool_body_dual.dot(wrench_tool)

    def task_dynamics(self, T_world_tool: pin.SE3, twist_tool: np.ndarray) -> TaskDynamics:
        """Λ, μ, γ at the tool frame for the body at this pose and body twist (tool frame).

        Gravity enters as an acceleration: the gravity wrench about the tool is I (Rᵀg, 0).
        """
        inertia = self._inertia_tool_pin
        twist = pin.Motion(twist_tool)
        gravity_wrench = self._gravity_map.dot(T_world_tool.rotation.T.dot(self.gravity_world))  # −Λ[:, :3] Rᵀg
        return TaskDynamics.trusted(self.inertia_tool, twist.cross(inertia * twist).vector, gravity_wrench)
