"""PX4's custom-mode encoding in HEARTBEAT.custom_mode and DO_SET_MODE: main mode in bits 16–23,
sub mode (AUTO only) in bits 24–31, with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED set in base_mode; the
force code of ARM_DISARM; and how PX4 turns SET_ATTITUDE_TARGET's normalised ``thrust_body`` into force."""

from __future__ import annotations

import enum

import numpy as np

FORCE_ARM_DISARM = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 that forces the action (e.g. disarm in the air)


class MainMode(enum.IntEnum):
    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7


class AutoMode(enum.IntEnum):
    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6


def encode(main: MainMode, sub: AutoMode | int = 0) -> int:
    """custom_mode for a PX4 main/sub mode."""
    return (int(main) << 16) | (int(sub) << 24)


def decode(custom_mode: int) -> tuple[int, int]:
    """(main, sub) of a PX4 custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def name(custom_mode: int) -> str:
    """A readable mode name: "OFFBOARD", "AUTO.LAND", …"""
    main, sub = decode(custom_mode)
    main_name = MainMode(main).name if main in MainMode._value2member_map_ else str(main)
    if main == MainMode.AUTO and sub in AutoMode._value2member_map_:
        return f"AUTO.{AutoMode(sub).name}"
    return main_name


def thrust_body_scale(allocation_com: np.ndarray, thrust_max: np.ndarray) -> np.ndarray:
    """Force per unit of PX4's normalised ``thrust_body`` along each body axis [N] (the same in FLU and FRD).

    PX4 v1.16 copies SET_ATTITUDE_TARGET's ``thrust_body`` unchanged into the attitude setpoint
    (mavlink_receiver.cpp, handle_message_set_attitude_target), mc_att_control and mc_rate_control pass
    it on as vehicle_thrust_setpoint, and the control allocator's pseudo-inverse mix M = B⁺ (B: the
    effectiveness per unit rotor command, CA_ROTORn_CT times the axis, about the centre of mass) has each
    thrust column divided by the mean of its non-zero absolute entries, s_a
    (ControlAllocationPseudoInverse.cpp, updateControlAllocationMatrixScale). A normalised thrust t along
    axis a thus commands u = M e_a t / s_a: the force t / s_a, so the scale is 1 / s_a.

    Args:
        allocation_com: body wrench (f, τ) about the centre of mass per newton of each rotor, 6 × n.
        thrust_max: each rotor's maximum thrust [N] (PX4's CA_ROTORn_CT).
    """
    mix = np.linalg.pinv(np.asarray(allocation_com, dtype=float) * np.asarray(thrust_max, dtype=float))
    thrust_columns = np.abs(mix[:, :3])
    nonzero = thrust_columns > np.finfo(np.float32).eps
    return nonzero.sum(axis=0) / np.where(nonzero, thrust_columns, 0.0).sum(axis=0)


def thrust_body_for_force(force_body: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The normalised ``thrust_body`` (body FLU, each axis clipped to −1..1) that asks PX4 for the body force ``force_body`` [N] (FLU).

    Raises:
        ValueError: a force or a scale that is not finite, or a scale that is not positive.
    """
    force, scale = np.asarray(force_body, dtype=float), np.asarray(scale, dtype=float)
    if force.shape != (3,) or not np.all(np.isfinite(force)):
        raise ValueError(f"force_body must be 3 finite values [N], got {force}")
    if scale.shape != (3,) or not np.all(np.isfinite(scale)) or not np.all(scale > 0.0):
        raise ValueError(f"thrust_body scale must be 3 finite positive forces [N], got {scale}")
    return np.clip(force / scale, -1.0, 1.0)
