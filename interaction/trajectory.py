"""Reference shapers: a minimum-jerk move along the SE(3) geodesic; a guarded force set point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError
from interaction.types import PoseReference, ToolState


def min_jerk(phase: float) -> tuple[float, float, float]:
    """s, ds/dphase, d²s/dphase² of s = 10φ³ − 15φ⁴ + 6φ⁵ for φ clipped to [0, 1]."""
    p = min(max(phase, 0.0), 1.0)
    return 10 * p**3 - 15 * p**4 + 6 * p**5, 30 * p**2 - 60 * p**3 + 30 * p**4, 60 * p - 180 * p**2 + 120 * p**3


@dataclass(frozen=True)
class GeodesicMove:
    """T(t) = T_start exp(s(t) ξ), ξ = log(T_start⁻¹ T_goal), s minimum-jerk over ``duration``.

    The body twist is ṡ ξ and its derivative s̈ ξ (ξ is constant in the moving frame, so
    ad terms vanish): rest to rest, with zero acceleration at both ends.
    """

    T_start: pin.SE3
    T_goal: pin.SE3
    duration: float
    start_time: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ConfigurationError(f"duration must be a finite positive number of seconds, got {self.duration}")
        object.__setattr__(self, "screw", pin.log6(self.T_start.actInv(self.T_goal)).vector)

    def reference(self, t: float) -> PoseReference:
        """The pose, body twist and acceleration at time ``t`` [s]."""
        phase = (t - self.start_time) / self.duration
        s, ds, dds = min_jerk(phase)
        if phase >= 1.0 or phase <= 0.0:
            return PoseReference(self.T_start * pin.exp6(s * self.screw))
        return PoseReference(self.T_start * pin.exp6(s * self.screw), (ds / self.duration) * self.screw, (dds / self.duration**2) * self.screw)


class ContactSeekingForce:
    """The force set point of a guarded approach: a small search force until contact is felt,
    then a minimum-jerk ramp to the target (as force-controlled robots approach a surface).

    Args:
        target: the normal force to hold [N].
        search: the force pushing toward the surface before contact [N].
        threshold: measured normal force that counts as contact [N].
        ramp: duration of the ramp from ``search`` to ``target`` [s].
    """

    def __init__(self, target: float, *, search: float = 2.0, threshold: float = 1.0, ramp: float = 0.15) -> None:
        self.target, self.search, self.threshold, self.ramp = target, search, threshold, ramp
        self.contact_time: float | None = None

    def wrench(self, tool: ToolState, t: float) -> np.ndarray:
        """F_d along the tool's z axis (into the surface), from the tool's F/T reading."""
        if self.contact_time is None and -tool.wrench_ext_tool[2] > self.threshold:
            self.contact_time = t
        force = self.search
        if self.contact_time is not None:
            force += (self.target - self.search) * min_jerk((t - self.contact_time) / self.ramp)[0]
        return np.array((0.0, 0.0, force, 0.0, 0.0, 0.0))
