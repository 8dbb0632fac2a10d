"""Compiled recursive dynamics of the arm's fixed serial chain of revolute joints (numba).

The chain is read once from the ``pinocchio.Model`` (the model stays the source of truth: joint
placements, axes, link inertias, armature, damping, the tool frame's placement and gravity), then
one compiled call per tick gives what the task space needs, with the recursions of Featherstone,
*Rigid Body Dynamics Algorithms* (2008), in Pinocchio's convention (twists (v, ω), each body's
quantities in its own frame, ``liMi`` the pose of body i in its parent):

* forward pass: oMi, v_i = liMi⁻¹·v_{i−1} + S_i q̇_i, the bias acceleration
  a_i = liMi⁻¹·a_{i−1} + v_i × S_i q̇_i (q̈ = 0), and the same with a_0 = −g for the RNEA (§5.3);
* RNEA backward pass: f_i = I_i a_i^g + v_i ×* I_i v_i, τ_i = S_iᵀ f_i, f_{i−1} += liMi·f_i, so
  nle = c + g; g alone from the gravity accelerations (v = 0);
* CRBA (§6.2): composite inertias I^c_{i−1} += liMi·I^c_i (a congruence), M_ij = S_iᵀ X I^c_j S_j, plus
  the armature on the diagonal (as Pinocchio's ``crba``);
* the tool frame (fixed on the last body): pose, body twist, the LOCAL Jacobian (column j =
  Ad_{oMf⁻¹ oMj} S_j) and its bias acceleration J̇q̇ = fMp⁻¹·a_parent.

Only revolute joints (Pinocchio RX, RY, RZ, RevoluteUnaligned), each the child of the previous:
what the arm is; anything else is refused at construction.
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
PARAMETERS_PER_JOINT = 30
"""Row layout of :func:`chain_parameters`: placement R (9), p (3), axis (3), mass (1), centre of
mass (3), rotational inertia about it (9), armature (1), damping (1); a last row holds the tool
frame's placement in the last body (R 9, p 3) and gravity (3)."""


def chain_parameters(model: pin.Model, tool_frame_id: int) -> np.ndarray:
    """The chain read from Pinocchio's model, one row per joint and a last row (see
    :data:`PARAMETERS_PER_JOINT`), read-only.

    Raises:
        ConfigurationError: a joint that is not revolute, a chain that branches, or a tool frame
            not on the last body.
    """
    n = model.njoints - 1
    if model.nq != n or model.nv != n:
        raise ConfigurationError(f"the chain needs one degree of freedom per joint, got nq={model.nq}, nv={model.nv}, {n} joints")
    rows = np.zeros((n + 1, PARAMETERS_PER_JOINT))
    for i in range(1, n + 1):
        joint = model.joints[i]
        kind = joint.shortname()
        if kind in _AXES:
            axis = np.array(_AXES[kind])
        elif kind == "JointModelRevoluteUnaligned":
            axis = np.array(joint.extract().axis, dtype=float)
        else:
            raise ConfigurationError(f"joint {model.names[i]!r} is {kind}: the compiled chain takes revolute joints only")
        if model.parents[i] != i - 1:
            raise ConfigurationError(f"joint {model.names[i]!r} is not the child of the previous joint: the compiled chain is serial")
        placement, inertia = model.jointPlacements[i], model.inertias[i]
        rows[i - 1] = np.concatenate(
            (placement.rotation.ravel(), placement.translation, axis, [inertia.mass], inertia.lever, inertia.inertia.ravel(), [model.armature[i - 1]], [model.damping[i - 1]])
        )
    frame = model.frames[tool_frame_id]
    if frame.parentJoint != n:
        raise ConfigurationError(f"frame {frame.name!r} is on joint {frame.parentJoint}, not on the last body ({n})")
    rows[n, :12] = np.concatenate((frame.placement.rotation.ravel(), frame.placement.translation))
    rows[n, 12:15] = model.gravity.linear
    rows.setflags(write=False)
    return rows


@numba.njit(cache=True, inline="always")
def _rotation_about_into(axis, angle, out):
    """Rodrigues: the rotation by ``angle`` about the unit ``axis``, into ``out`` (3 × 3)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = t * x * x + c, t * x * y - s * z, t * x * z + s * y
    out[1, 0], out[1, 1], out[1, 2] = t * x * y + s * z, t * y * y + c, t * y * z - s * x
    out[2, 0], out[2, 1], out[2, 2] = t * x * z - s * y, t * y * z + s * x, t * z * z + c


@numba.njit(cache=True, inline="always")
def _cross_into(a, b, out, offset):
    """out[offset:offset + 3] = a × b (3-vectors)."""
    out[offset] = a[1] * b[2] - a[2] * b[1]
    out[offset + 1] = a[2] * b[0] - a[0] * b[2]
    out[offset + 2] = a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True, inline="always")
def _motion_act_inverse_into(R, p, motion, out):
    """out = X⁻¹·m for X = (R, p): (Rᵀ(v − p × ω), Rᵀω)."""
    w0, w1, w2 = motion[3], motion[4], motion[5]
    s0 = motion[0] - (p[1] * w2 - p[2] * w1)
    s1 = motion[1] - (p[2] * w0 - p[0] * w2)
    s2 = motion[2] - (p[0] * w1 - p[1] * w0)
    for k in range(3):
        out[k] = R[0, k] * s0 + R[1, k] * s1 + R[2, k] * s2
        out[3 + k] = R[0, k] * w0 + R[1, k] * w1 + R[2, k] * w2


@numba.njit(cache=True, inline="always")
def _force_act_add(R, p, force, out):
    """out += X·f for X = (R, p): (R f, p × R f + R n)."""
    f0 = R[0, 0] * force[0] + R[0, 1] * force[1] + R[0, 2] * force[2]
    f1 = R[1, 0] * force[0] + R[1, 1] * force[1] + R[1, 2] * force[2]
    f2 = R[2, 0] * force[0] + R[2, 1] * force[1] + R[2, 2] * force[2]
    out[0] += f0
    out[1] += f1
    out[2] += f2
    out[3] += p[1] * f2 - p[2] * f1 + R[0, 0] * force[3] + R[0, 1] * force[4] + R[0, 2] * force[5]
    out[4] += p[2] * f0 - p[0] * f2 + R[1, 0] * force[3] + R[1, 1] * force[4] + R[1, 2] * force[5]
    out[5] += p[0] * f1 - p[1] * f0 + R[2, 0] * force[3] + R[2, 1] * force[4] + R[2, 2] * force[5]


@numba.njit(cache=True, inline="always")
def _inertia_times_into(mass, com, rotational, motion, out):
    """out = I·m for the inertia (m, c, I_c) about the body origin: f = m(v − c × ω), n = I_c ω + c × f."""
    w0, w1, w2 = motion[3], motion[4], motion[5]
    f0 = mass * (motion[0] - (com[1] * w2 - com[2] * w1))
    f1 = mass * (motion[1] - (com[2] * w0 - com[0] * w2))
    f2 = mass * (motion[2] - (com[0] * w1 - com[1] * w0))
    out[0], out[1], out[2] = f0, f1, f2
    out[3] = rotational[0] * w0 + rotational[1] * w1 + rotational[2] * w2 + com[1] * f2 - com[2] * f1
    out[4] = rotational[3] * w0 + rotational[4] * w1 + rotational[5] * w2 + com[2] * f0 - com[0] * f2
    out[5] = rotational[6] * w0 + rotational[7] * w1 + rotational[8] * w2 + com[0] * f1 - com[1] * f0


@numba.njit(cache=True, inline="always")
def _own_inertia(mass, com, rotational, first_moment, about_origin):
    """The body's inertia as (m, h = m c, I_O = I_c + m(|c|² I − c cᵀ)) about its origin."""
    squared = com[0] * com[0] + com[1] * com[1] + com[2] * com[2]
    for i in range(3):
        first_moment[i] = mass * com[i]
        for j in range(3):
            about_origin[i, j] = rotational[3 * i + j] + mass * ((squared if i == j else 0.0) - com[i] * com[j])


@numba.njit(cache=True, inline="always")
def _composite_add(R, p, mass, first_moment, about_origin, parent_mass, parent_first_moment, parent_about_origin, u, rotated):
    """Adds a (composite) inertia (m, h, I_O) of a child at pose X = (R, p) to its parent's:
    h' = R h + m p, I_O' = R I_O Rᵀ + m(|p|² I − p pᵀ) + 2(u·p) I − (p uᵀ + u pᵀ) with u = R h
    (the parallel-axis theorem about the parent's origin; Featherstone's X* I X⁻¹ in 10 numbers)."""
    for i in range(3):
        u[i] = R[i, 0] * first_moment[0] + R[i, 1] * first_moment[1] + R[i, 2] * first_moment[2]
    for i in range(3):
        for j in range(3):
            rotated[i, j] = R[i, 0] * about_origin[0, j] + R[i, 1] * about_origin[1, j] + R[i, 2] * about_origin[2, j]
    p_squared = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
    u_dot_p = u[0] * p[0] + u[1] * p[1] + u[2] * p[2]
    for i in range(3):
        for j in range(3):
            value = rotated[i, 0] * R[j, 0] + rotated[i, 1] * R[j, 1] + rotated[i, 2] * R[j, 2]
            value += mass * ((p_squared if i == j else 0.0) - p[i] * p[j]) - (p[i] * u[j] + u[i] * p[j])
            if i == j:
                value += 2.0 * u_dot_p
            parent_about_origin[i, j] += value
        parent_first_moment[i] += u[i] + mass * p[i]
    parent_mass[0] += mass


@numba.njit(cache=True)
def chain_terms(parameters, position, velocity, R_world_tool, p_world_tool, twist_tool, jacobian_tool, accel_bias_tool, mass, nle, gravity_torque):
    """One pass over the chain at (q, q̇), written into the outputs (all in the tool frame, LOCAL):
    tool pose, body twist, Jacobian J, J̇q̇ (spatial, q̈ = 0), full M (with armature), nle = c + g
    (Pinocchio's, without the joint damping) and g."""
    n = position.shape[0]
    rotations = np.empty((n + 1, 3, 3))  # oR_i; entry n: the tool
    origins = np.empty((n + 1, 3))
    local_R = np.empty((n, 3, 3))
    rotation_q = np.empty((3, 3))
    motions = np.zeros((n + 1, 4, 6))  # per body: v, a (q̈ = 0), a with −g, the gravity acceleration alone; entry 0: the base
    forces = np.zeros((n, 2, 6))  # per body: RNEA force, gravity force
    composite_mass, composite_moment, composite_origin = np.zeros((n, 1)), np.zeros((n, 3)), np.zeros((n, 3, 3))  # (m, h, I_O) per body
    for k in range(3):
        motions[0, 3, k] = -parameters[n, 12 + k]
    R_parent, p_parent = np.eye(3), np.zeros(3)
    momentum = np.empty(6)
    for i in range(n):
        row = parameters[i]
        axis = row[12:15]
        _rotation_about_into(axis, position[i], rotation_q)
        R = local_R[i]
        for r in range(3):
            for c in range(3):
                R[r, c] = row[3 * r] * rotation_q[0, c] + row[3 * r + 1] * rotation_q[1, c] + row[3 * r + 2] * rotation_q[2, c]
        p = row[9:12]
        for r in range(3):
            origins[i, r] = p_parent[r] + R_parent[r, 0] * p[0] + R_parent[r, 1] * p[1] + R_parent[r, 2] * p[2]
            for c in range(3):
                rotations[i, r, c] = R_parent[r, 0] * R[0, c] + R_parent[r, 1] * R[1, c] + R_parent[r, 2] * R[2, c]
        R_parent, p_parent = rotations[i], origins[i]
        parent, body = motions[i], motions[i + 1]
        _motion_act_inverse_into(R, p, parent[0], body[0])
        _motion_act_inverse_into(R, p, parent[1], body[1])
        _motion_act_inverse_into(R, p, parent[3], body[3])
        qd = velocity[i]
        v = body[0]
        for k in range(3):
            v[3 + k] += axis[k] * qd
        # v × (S q̇) = (v_lin × ω_j, v_ang × ω_j), ω_j = axis q̇: the bias of a and a^g
        c0, c1, c2 = (v[1] * axis[2] - v[2] * axis[1]) * qd, (v[2] * axis[0] - v[0] * axis[2]) * qd, (v[0] * axis[1] - v[1] * axis[0]) * qd
        c3, c4, c5 = (v[4] * axis[2] - v[5] * axis[1]) * qd, (v[5] * axis[0] - v[3] * axis[2]) * qd, (v[3] * axis[1] - v[4] * axis[0]) * qd
        body[1, 0] += c0
        body[1, 1] += c1
        body[1, 2] += c2
        body[1, 3] += c3
        body[1, 4] += c4
        body[1, 5] += c5
        for k in range(6):  # a with −g: the map is linear, so a^g = a + the gravity acceleration
            body[2, k] = body[1, k] + body[3, k]
        mass_i, com, rotational = row[15], row[16:19], row[19:28]
        _inertia_times_into(mass_i, com, rotational, v, momentum)
        force = forces[i, 0]
        _inertia_times_into(mass_i, com, rotational, body[2], force)
        force[0] += v[4] * momentum[2] - v[5] * momentum[1]  # v ×* (I v) = (ω × h, ω × k + v × h)
        force[1] += v[5] * momentum[0] - v[3] * momentum[2]
        force[2] += v[3] * momentum[1] - v[4] * momentum[0]
        force[3] += v[4] * momentum[5] - v[5] * momentum[4] + v[1] * momentum[2] - v[2] * momentum[1]
        force[4] += v[5] * momentum[3] - v[3] * momentum[5] + v[2] * momentum[0] - v[0] * momentum[2]
        force[5] += v[3] * momentum[4] - v[4] * momentum[3] + v[0] * momentum[1] - v[1] * momentum[0]
        _inertia_times_into(mass_i, com, rotational, body[3], forces[i, 1])
        composite_mass[i, 0] = mass_i
        _own_inertia(mass_i, com, rotational, composite_moment[i], composite_origin[i])
    u_scratch, rotated_scratch = np.empty(3), np.empty((3, 3))
    for i in range(n - 1, -1, -1):  # backward: torques; forces and composite inertias to the parent
        row = parameters[i]
        axis = row[12:15]
        nle[i] = axis[0] * forces[i, 0, 3] + axis[1] * forces[i, 0, 4] + axis[2] * forces[i, 0, 5]
        gravity_torque[i] = axis[0] * forces[i, 1, 3] + axis[1] * forces[i, 1, 4] + axis[2] * forces[i, 1, 5]
        if i > 0:
            R, p = local_R[i], row[9:12]
            _force_act_add(R, p, forces[i, 0], forces[i - 1, 0])
            _force_act_add(R, p, forces[i, 1], forces[i - 1, 1])
            _composite_add(R, p, composite_mass[i, 0], composite_moment[i], composite_origin[i], composite_mass[i - 1], composite_moment[i - 1], composite_origin[i - 1], u_scratch, rotated_scratch)
    column, moved = np.empty(6), np.empty(6)
    for j in range(n):  # CRBA: M_ij = S_iᵀ (X_{i←j})ᵀ I^c_j S_j for i ≤ j
        axis = parameters[j, 12:15]
        h, inertia = composite_moment[j], composite_origin[j]
        _cross_into(axis, h, column, 0)  # I^c_j S_j = (ω × h, I_O ω) for ω = the axis
        for r in range(3):
            column[3 + r] = inertia[r, 0] * axis[0] + inertia[r, 1] * axis[1] + inertia[r, 2] * axis[2]
        mass[j, j] = axis[0] * column[3] + axis[1] * column[4] + axis[2] * column[5] + parameters[j, 28]
        for i in range(j - 1, -1, -1):
            for k in range(6):
                moved[k] = 0.0
            _force_act_add(local_R[i + 1], parameters[i + 1, 9:12], column, moved)
            for k in range(6):
                column[k] = moved[k]
            other = parameters[i, 12:15]
            mass[i, j] = other[0] * column[3] + other[1] * column[4] + other[2] * column[5]
            mass[j, i] = mass[i, j]
    tool = parameters[n]
    R_tool, p_tool = tool[0:9].reshape(3, 3), tool[9:12]
    last_R, last_p = rotations[n - 1], origins[n - 1]
    for r in range(3):
        p_world_tool[r] = last_p[r] + last_R[r, 0] * p_tool[0] + last_R[r, 1] * p_tool[1] + last_R[r, 2] * p_tool[2]
        for c in range(3):
            R_world_tool[r, c] = last_R[r, 0] * R_tool[0, c] + last_R[r, 1] * R_tool[1, c] + last_R[r, 2] * R_tool[2, c]
    _motion_act_inverse_into(R_tool, p_tool, motions[n, 0], twist_tool)
    _motion_act_inverse_into(R_tool, p_tool, motions[n, 1], accel_bias_tool)
    world_twist, local_twist = np.empty(6), np.empty(6)
    for j in range(n):  # column j: the joint's axis in world, seen at the tool frame
        axis = parameters[j, 12:15]
        Rj, oj = rotations[j], origins[j]
        for k in range(3):
            world_twist[3 + k] = Rj[k, 0] * axis[0] + Rj[k, 1] * axis[1] + Rj[k, 2] * axis[2]
        _cross_into(oj, world_twist[3:], world_twist, 0)
        _motion_act_inverse_into(R_world_tool, p_world_tool, world_twist, local_twist)
        for k in range(6):
            jacobian_tool[k, j] = local_twist[k]
