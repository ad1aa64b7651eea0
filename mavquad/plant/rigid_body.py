"""Rigid-body Newton-Euler equations (seed 001 eqs. 1-2, seed 002 eq. 15).

    m dv/dt = R(q) F_body + m g e_z + F_drag          (world NED)
    J dw/dt = tau - w x (J w) - w x h_rotors          (body FRD, J diagonal)
    dq/dt   = 1/2 q (x) [0, w]

h_rotors = (0, 0, h_z) is the rotors' spin angular momentum in the body
frame; w x h_rotors is seed 002's gyroscopic moment M_G (eq. 3).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def dcm(qw, qx, qy, qz):
    """Body -> world rotation matrix entries, row-major."""
    return (
        1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy),
        2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx),
        2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy),
    )


@njit(cache=True)
def quaternion_rate(qw, qx, qy, qz, p, q, r):
    return (
        0.5 * (-qx * p - qy * q - qz * r),
        0.5 * (qw * p + qy * r - qz * q),
        0.5 * (qw * q - qx * r + qz * p),
        0.5 * (qw * r + qx * q - qy * p),
    )


@njit(cache=True)
def angular_acceleration(p, q, r, tx, ty, tz, ixx, iyy, izz, h_z):
    """Euler's equations with the rotors' gyroscopic moment w x (0, 0, h_z)."""
    return (
        (tx - (izz - iyy) * q * r - q * h_z) / ixx,
        (ty - (ixx - izz) * p * r + p * h_z) / iyy,
        (tz - (iyy - ixx) * p * q) / izz,
    )
