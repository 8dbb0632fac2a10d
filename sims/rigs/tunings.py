"""Every gain set, control period and safety limit the experiments and servers share, once.

A scenario, a networked plant and a remote controller that run "the arm-admittance gains" read
them from here, so that a remote run is comparable with the in-process one. Units in brackets;
(translation, rotation) blocks in the package's linear-first order.
"""

from __future__ import annotations

import numpy as np

from interaction import ForceGains, ImpedanceGains, WrenchLimits

# --------------------------------------------------------------------------------------------
# The arm (UR5e-like, MuJoCo physics at 2 kHz)
# --------------------------------------------------------------------------------------------

ARM_PERIOD = 1e-3
"""The arm's control period [s] (1 kHz); physics runs at 2 kHz."""

ARM_SAFETY_LIMITS = WrenchLimits(force=150.0, torque=20.0)
"""[N, N·m] on every arm law's output wrench."""

ARM_IMPEDANCE_GAINS = ImpedanceGains.critically_damped(
    stiffness=np.r_[np.full(3, 300.0), np.full(3, 20.0)],  # [N/m, N·m/rad]
    inertia=np.r_[np.full(3, 3.0), np.full(3, 0.05)],  # [kg, kg·m²]
    damping_ratio=0.3,
)
"""Seed 000's 6-D impedance at the tool tip (arm-impedance, the remote impedance controller)."""

ARM_ADMITTANCE_GAINS = ImpedanceGains(
    inertia=np.r_[np.full(3, 5.0), np.full(3, 0.2)],  # [kg, kg·m²]
    damping=np.r_[np.full(3, 6.0), np.full(3, 1.0)],  # [N·s/m, N·m·s/rad]: low damping, ζ ≈ 0.21
    stiffness=np.r_[np.full(3, 40.0), np.full(3, 10.0)],  # [N/m, N·m/rad]
)
"""Seed 000/001 hand guiding through the embedded servo (arm-admittance, arm-zenoh-admittance)."""

ARM_CONTACT_FORCE_GAINS = ForceGains(proportional=np.full(6, 1.0), integral=np.full(6, 20.0), damping=np.full(6, 600.0), contact_threshold=1.0)
"""Seed 002's PI force loop with damping on the table and the board (arm-force, arm-wipe)."""

# Seed 004 §4.2.1's gains, translation block, unchanged: K_p = 1000, B_p = 30 read as the task
# stiffness K and damping B (see interaction.multi_priority for the closed loop's damping), K_v = 10
# (joint stiffness K_φ), B_v = 0.4 (null-space damping). The observer rate is ours (the paper gives none).
NULLSPACE_TASK_STIFFNESS = 1000.0  # K [N/m] (the paper's K_p, translation)
NULLSPACE_TASK_DAMPING = 30.0  # B [N·s/m] (the paper's B_p)
NULLSPACE_JOINT_STIFFNESS = 10.0  # K_φ [N·m/rad] (the paper's K_v)
NULLSPACE_DAMPING = 0.4  # [N·m·s/rad] (the paper's B_v)
OBSERVER_RATE = 200.0  # Γ⁻¹ [N·m/rad]

# --------------------------------------------------------------------------------------------
# The tilted-rotor hexarotor (MuJoCo physics at 1 kHz)
# --------------------------------------------------------------------------------------------

HEX_PERIOD = 0.002
"""The hexarotor's control period [s] (500 Hz), in-process, on the stand-in vehicle and the hex-server."""

HEX_GEOFENCE_RADIUS = 20.0
"""[m] the farthest a setpoint may lie horizontally from the start (PX4's GF_MAX_HOR_DIST, which PX4
ships at 0, off); the stand-in vehicle and the hex-server refuse beyond."""

HEX_GEOFENCE_HEIGHT = 10.0
"""[m] the highest a setpoint may lie above the start (PX4's GF_MAX_VER_DIST, off in PX4 by default)."""

HEX_SPEED_LIMIT = (5.0, 2.0, 1.5)
"""[m/s] horizontal, ascent, descent setpoint speed (PX4's MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP,
MPC_Z_VEL_MAX_DN; PX4's defaults 12, 3, 1.5 are for larger vehicles than this 3.5 kg one)."""

HEX_ACCEL_LIMIT = (5.0, 4.0, 3.0)
"""[m/s²] horizontal, upward, downward setpoint feed-forward acceleration (PX4's MPC_ACC_HOR_MAX,
MPC_ACC_UP_MAX, MPC_ACC_DOWN_MAX, at PX4's defaults)."""

HEX_IMPEDANCE_GAINS = ImpedanceGains.critically_damped(
    stiffness=np.r_[np.full(3, 40.0), np.full(3, 4.0)],  # [N/m, N·m/rad]
    inertia=np.r_[np.full(3, 2.0), np.full(3, 0.1)],  # [kg, kg·m²]
    damping_ratio=0.3,
)
"""The core's 6-D impedance at the probe tip (hex-impedance, the remote impedance controller)."""

HEX_ADMITTANCE_GAINS = ImpedanceGains(
    inertia=np.r_[np.full(3, 3.0), np.full(3, 0.5)],  # [kg, kg·m²]
    damping=np.r_[np.full(3, 6.0), np.full(3, 2.0)],  # [N·s/m, N·m·s/rad]
    stiffness=np.r_[np.full(3, 6.0), np.full(3, 5.0)],  # [N/m, N·m/rad]
)
"""Seed 000's admittance of an aerial vehicle, flown by the onboard position loop (hex-admittance)."""

WALL_MOTION_FREQUENCY = np.array((6.0, 6.0, 6.0, 15.0, 15.0, 15.0))
"""The wall task's motion loop natural frequencies [rad/s], translation then rotation (15: the probe's yaw must stay stiff)."""

WALL_FORCE_GAINS = ForceGains(proportional=np.full(6, 1.0), integral=np.full(6, 10.0), damping=np.full(6, 150.0), contact_threshold=0.5)
"""Seed 002's PI force loop along the probe on the wall (hex-wall-contact, hex-mavlink-wall)."""

PX4_WALL_FORCE_GAINS = ForceGains(proportional=np.zeros(6), integral=np.full(6, 10.0), damping=np.full(6, 40.0), contact_threshold=0.5)
"""The same loop realised through real PX4 (hex-px4-wall): about 50 ms from command to thrust (10 ms
period, PX4's attitude loop, 30 ms rotor lag) and PX4's estimated velocity. With 150 N·s/m the damping's
own loop (b/m = 43 1/s) is past its phase margin at that delay and limit-cycled at 5 Hz (±3 N) before
contact; 40 N·s/m gives b/m = 11 1/s (0.6 rad of lag at the crossover). No proportional term: at the
touch K_fp (f_d − f) pulls the probe off the wall while PX4's delay lets the impact peak pass (with
K_fp 0.5: −1.8 N after a 4 N peak, and the probe bounced off for 0.15 s in 2 of 4 flights); the
feed-forward and the integral (10 1/s: a 0.1 s time constant against the wall) carry the force."""
PX4_WALL_SEARCH_FORCE = 0.5
"""[N] the demand until contact with those gains: 0.5 / 40 = 1.25 cm/s toward the wall (with
hex-wall-contact's 1.5 N and K_fp 0.5: 5.6 cm/s, a 10 N impact and a bounce on real PX4)."""
ARDUPILOT_WALL_FORCE_GAINS = ForceGains(proportional=np.zeros(6), integral=np.full(6, 4.0), damping=np.full(6, 40.0), contact_threshold=0.5)
"""The same loop realised through real ArduCopter (hex-ardupilot-wall): its acceleration target is jerk-limited
(PSC_JERK_XY, 5 m/s³: 17.5 N/s on this vehicle) and reaches the wall ~0.1 s after the command. With PX4's
integral of 10 1/s the force limit-cycled at ~1 Hz, growing from ±0.7 N to ±10 N in two swings until the probe
left the wall; 4 1/s puts the loop's crossover at 4 rad/s, where 0.1 s costs 23° of phase."""
ARDUPILOT_WALL_MOTION_FREQUENCY = np.array((3.0, 3.0, 3.0, 15.0, 15.0, 15.0))
"""The wall task's motion loop on real ArduCopter [rad/s]: its translation is an open-loop acceleration target there,
and with the in-process 6 rad/s (crossover 12.3 rad/s) a 0.1 s delay leaves 5° of phase margin; the probe swung
sideways ±0.5 m and left the wall. 3 rad/s crosses at 6.2 rad/s: 40° of margin at that delay."""

