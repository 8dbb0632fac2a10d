"""The geodesic spring's wrench W = −Jlog6(H)ᵀ 𝔎 log6(H) in one compiled call (numba).

A transcription of Pinocchio's ``log3``/``log6``/``Jlog3``/``Jlog6`` (``src/spatial/log.hxx``,
Pinocchio 3), with the same Taylor thresholds (ε^{1/3} for log, ε^{1/4} for the Jacobians), for
the per-tick path of :class:`~interaction.pose_error.GeodesicSpring`: one call instead of two
Pinocchio calls, their records and two products. Rotations within ε^{1/3} of a half turn (where
Pinocchio's log3 takes its singular branch) are left to Pinocchio: the kernel answers False.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS = float(np.finfo(float).eps)
_LOG_PRECISION = _EPS ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion<double>::precision<2>()
_JACOBIAN_PRECISION = _EPS ** (1.0 / 4.0)  # precision<3>()


@numba.njit(cache=True)
def _add_half_skew(v, M):
    """M += ½ [v]ₓ (Pinocchio's ``addSkew(0.5 v, M)``)."""
    M[0, 1] -= 0.5 * v[2]
    M[0, 2] += 0.5 * v[1]
    M[1, 0] += 0.5 * v[2]
    M[1, 2] -= 0.5 * v[0]
    M[2, 0] -= 0.5 * v[1]
    M[2, 1] += 0.5 * v[0]


@numba.njit(cache=True)
def geodesic_wrench(R, p, negative_stiffness, out):
    """Writes −Jlog6(H)ᵀ 𝔎 log6(H) for H = (R, p) into ``out`` (twist order (v, ω); ``negative_stiffness`` = −𝔎);
    returns False, writing nothing, for a rotation near a half turn."""
    a0, a1, a2 = 0.5 * (R[2, 1] - R[1, 2]), 0.5 * (R[0, 2] - R[2, 0]), 0.5 * (R[1, 0] - R[0, 1])
    a_squared = a0 * a0 + a1 * a1 + a2 * a2
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    cosine = 0.5 * (trace - 1.0)
    if cosine < -1.0 + _LOG_PRECISION:
        return False
    if trace <= 3.0 - _LOG_PRECISION:
        theta = math.acos(cosine)
    else:
        theta = math.sqrt(max(0.0, 2.0 * (1.0 - cosine)) + _EPS * _EPS)  # a product of rotations can round to a trace above 3
    scale = theta / math.sin(theta) if theta >= _LOG_PRECISION else 1.0 + a_squared / 6.0 + a_squared * a_squared * 3.0 / 40.0
    w = np.array((scale * a0, scale * a1, scale * a2))
    st, ct = math.sin(theta), math.cos(theta)
    if trace >= 3.0 - _LOG_PRECISION:  # log6's linear part: α p − ½ ω × p + β (ω·p) ω
        alpha, beta = 1.0 - a_squared / 12.0 - a_squared * a_squared / 720.0, 1.0 / 12.0 + a_squared / 720.0
    else:
        alpha, beta = theta * st / (2.0 * (1.0 - ct)), 1.0 / (theta * theta) - st / (2.0 * theta * (1.0 - ct))
    w_dot_p = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    error = np.empty(6)
    error[0] = alpha * p[0] - 0.5 * (w[1] * p[2] - w[2] * p[1]) + beta * w_dot_p * w[0]
    error[1] = alpha * p[1] - 0.5 * (w[2] * p[0] - w[0] * p[2]) + beta * w_dot_p * w[1]
    error[2] = alpha * p[2] - 0.5 * (w[0] * p[1] - w[1] * p[0]) + beta * w_dot_p * w[2]
    error[3], error[4], error[5] = w[0], w[1], w[2]
    force = np.zeros(6)  # −𝔎 e
    for i in range(6):
        for j in range(6):
            force[i] += negative_stiffness[i, j] * error[j]
    # Jlog3 = A = α₃ ω ωᵀ + d I + ½ [ω]ₓ, and Jlog6 = [[A, B], [0, A]] with B = C A
    if theta < _JACOBIAN_PRECISION:
        alpha3, diagonal = 1.0 / 12.0 + theta * theta / 720.0, 0.5 * (2.0 - theta * theta / 6.0)
        beta6, beta_dot_over_theta = 1.0 / 12.0 + theta * theta / 720.0, 1.0 / 360.0
    else:
        st_1mct = st / (1.0 - ct)
        alpha3, diagonal = 1.0 / (theta * theta) - st_1mct / (2.0 * theta), 0.5 * theta * st_1mct
        inverse, inverse_2_2ct = 1.0 / theta, 1.0 / (2.0 * (1.0 - ct))
        inverse_squared = inverse * inverse
        beta6 = inverse_squared - st * inverse * inverse_2_2ct
        beta_dot_over_theta = -2.0 * inverse_squared * inverse_squared + (1.0 + st * inverse) * inverse_squared * inverse_2_2ct
    A = np.empty((3, 3))
    C = np.empty((3, 3))
    t2 = theta * theta
    v3 = beta_dot_over_theta * w_dot_p * w - (t2 * beta_dot_over_theta + 2.0 * beta6) * p
    for i in range(3):
        for j in range(3):
            A[i, j] = alpha3 * w[i] * w[j] + (diagonal if i == j else 0.0)
            C[i, j] = v3[i] * w[j] + beta6 * w[i] * p[j] + (w_dot_p * beta6 if i == j else 0.0)
    _add_half_skew(w, A)
    _add_half_skew(p, C)
    u = np.empty(3)  # Cᵀ f_v
    for k in range(3):
        u[k] = C[0, k] * force[0] + C[1, k] * force[1] + C[2, k] * force[2]
    for j in range(3):  # out = Jlog6ᵀ f = (Aᵀ f_v, Bᵀ f_v + Aᵀ f_ω), Bᵀ f_v = Aᵀ (Cᵀ f_v)
        out[j] = A[0, j] * force[0] + A[1, j] * force[1] + A[2, j] * force[2]
        out[3 + j] = A[0, j] * (force[3] + u[0]) + A[1, j] * (force[4] + u[1]) + A[2, j] * (force[5] + u[2])
    return True
