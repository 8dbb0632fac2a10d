"""The figures and targets of a force regulated on a surface (arm-force): overshoot, settling, hold
RMS, steady error and contact losses from first contact."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sims.tooling.identification import contact_losses
from sims.tooling.report import at_most, equal


@dataclass(frozen=True)
class ContactForce:
    """How a regulated normal force behaved from first contact (all NaN if never touched)."""

    overshoot_ratio: float
    """(peak − target) / target, 0 when it never passed the target."""
    settling_time_s: float
    """From first contact into ±band·target for good."""
    force_rms_N: float
    """RMS of force − target from ``hold_after`` past contact."""
    force_steady_error_N: float
    """|mean force − target| over the last second."""
    contact_losses: float
    """How often the force dropped to zero after first contact (a count)."""


def force_figures(times: np.ndarray, forces: np.ndarray, target: float, *, band: float = 0.02, hold_after: float = 0.5) -> ContactForce:
    """Overshoot, settling time (into ±band·target for good), hold RMS and steady error, from first contact."""
    touching = np.flatnonzero(forces > 0.05 * target)
    if len(touching) == 0:
        return ContactForce(math.nan, math.nan, math.nan, math.nan, math.nan)
    contact = touching[0]
    outside = np.flatnonzero(np.abs(forces[contact:] - target) > band * target)
    settled_at = contact + (outside[-1] + 1 if len(outside) else 0)
    hold = times >= times[contact] + hold_after
    last_second = times >= times[-1] - 1.0
    return ContactForce(
        overshoot_ratio=max(0.0, float(np.max(forces[contact:]) - target) / target),
        settling_time_s=float(times[min(settled_at, len(times) - 1)] - times[contact]),
        force_rms_N=float(np.sqrt(np.mean((forces[hold] - target) ** 2))),
        force_steady_error_N=abs(float(np.mean(forces[last_second])) - target),
        contact_losses=float(contact_losses(forces[contact:])),
    )


ARM_FORCE_TARGETS = (
    at_most("force_steady_error_N", 0.1, "N"),
    at_most("force_rms_N", 0.4, "N"),
    at_most("overshoot_ratio", 0.2, "1"),
    at_most("settling_time_s", 0.5, "s"),
    equal("contact_losses", 0.0),
)
