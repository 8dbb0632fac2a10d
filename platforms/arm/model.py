"""The arm's Pinocchio model, built from the same MJCF MuJoCo simulates (the one source of truth).

Traps handled here: Pinocchio's ``crba`` fills only the upper triangle of M (symmetrised where a
full M is needed); it adds the MJCF joint armature to M; its ``rnea`` ignores joint damping, which
MuJoCo applies as a passive force, so the damping torque D q̇ is added to the bias explicitly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError, ShapeError

ARM_MJCF = Path(__file__).resolve().parents[2] / "sims" / "models" / "ur5e.xml"
"""The UR5e-like arm's MJCF (shipped with the package under ``sims/models``)."""

HOME = np.array((0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0))
"""A working posture: tool pointing down, about 0.5 m in front of the base [rad]."""

JOINT_SPEED_LIMIT = np.pi
"""|q̇| of every joint's servo reference [rad/s] (UR5e: 180 °/s on each joint)."""

JOINT_ACCEL_LIMIT = 1000.0
"""|q̈| of every joint's servo reference [rad/s²] (what the stand-in's servo accepts)."""


def _actuator_limits(mjcf: Path, joint_names: list[str]) -> np.ndarray:
    """Torque limits per joint from the MJCF motors' ctrlrange (symmetric)."""
    limits = {}
    for motor in ElementTree.parse(mjcf).getroot().iter("motor"):
        low, high = (float(v) for v in motor.get("ctrlrange", "-inf inf").split())
        limits[motor.get("joint")] = min(-low, high)
    missing = [name for name in joint_names if name not in limits]
    if missing:
        raise ConfigurationError(f"{mjcf.name}: no motor for joint(s) {missing}")
    return np.array([limits[name] for name in joint_names])


@dataclass(frozen=True)
class ArmModel:
    """The immutable arm model. Each user makes its own workspace (``pin.Data``) from it.

    Attributes:
        pinocchio: the Pinocchio model (from ``buildModelFromMJCF``).
        tool_frame: name of the interaction frame (an MJCF site), "tool_tip" by default.
        torque_limits: |τ_i| bounds from the MJCF motors [N·m].
        joint_damping: D, the MJCF joint damping [N·m·s/rad] (MuJoCo applies it passively).
    """

    pinocchio: pin.Model
    tool_frame: str = "tool_tip"
    mjcf: Path = ARM_MJCF
    torque_limits: np.ndarray = field(init=False)
    joint_damping: np.ndarray = field(init=False)
    tool_frame_id: int = field(init=False)
    ft_frame_id: int = field(init=False)

    def __post_init__(self) -> None:
        model = self.pinocchio
        if not model.existFrame(self.tool_frame):
            raise ConfigurationError(f"no frame {self.tool_frame!r} in {self.mjcf.name}; frames: {[f.name for f in model.frames]}")
        joint_names = [model.names[j] for j in range(1, model.njoints)]
        object.__setattr__(self, "torque_limits", _frozen(_actuator_limits(self.mjcf, joint_names)))
        object.__setattr__(self, "joint_damping", _frozen(np.array(model.damping)))
        object.__setattr__(self, "tool_frame_id", model.getFrameId(self.tool_frame))
        object.__setattr__(self, "ft_frame_id", model.getFrameId("ft_site"))

    @classmethod
    def load(cls, mjcf: str | Path = ARM_MJCF, tool_frame: str = "tool_tip") -> ArmModel:
        """Build the Pinocchio model from the MJCF file."""
        path = Path(mjcf)
        return cls(pin.buildModelFromMJCF(str(path)), tool_frame, path)

    @property
    def nv(self) -> int:
        return self.pinocchio.nv

    @property
    def joint_names(self) -> list[str]:
        return [self.pinocchio.names[j] for j in range(1, self.pinocchio.njoints)]

    def with_mass_scale(self, scale: float) -> ArmModel:
        """A copy whose link masses and inertias are scaled (a deliberately wrong controller model)."""
        model = self.pinocchio.copy()
        for j in range(model.njoints):
            inertia = model.inertias[j]
            model.inertias[j] = pin.Inertia(inertia.mass * scale, inertia.lever, inertia.inertia * scale)
        return ArmModel(model, self.tool_frame, self.mjcf)


@dataclass(frozen=True, slots=True)
class ArmState:
    """Measured joint state of the arm [rad, rad/s] and the F/T wrench at the tool.

    Attributes:
        position: q.
        velocity: q̇.
        wrench_ext_tool: wrench the environment exerts on the tool, about the tool frame's
            origin, in the tool frame (the F/T reading after tool-gravity compensation) [N, N·m].
        acceleration: q̈ [rad/s²] where measured (read only by the joint-dynamics formulation).
        applied_torque: the joint torques the arm applied over the last period [N·m], where the
            plant reports them (a controller that takes over a running arm starts from them).
    """

    position: np.ndarray
    velocity: np.ndarray
    wrench_ext_tool: np.ndarray
    acceleration: np.ndarray | None = None
    applied_torque: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = getattr(self.position, "shape", None)
        if n is None or getattr(self.velocity, "shape", None) != n or getattr(self.wrench_ext_tool, "shape", None) != (6,):
            raise ShapeError(f"ArmState: position and velocity must match and wrench be (6,), got {n}, {np.shape(self.velocity)}, {np.shape(self.wrench_ext_tool)}")


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array
