"""Baseline PD attitude law of IMAV-M (docs/vehicle-model.md §4), kept as the comparison controller.

T̄ = Ω × (J Ω) + J (K1 e_a + K2 (Ω̄ − Ω)), e_a the 1-2-3 Euler angles of D̄ Dᵀ, then clipped to the torque limits.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import Mat3, Vec3, cross, hadamard, mat_mul_t
from autopilot.common.rotations import euler123_from_dcm
from autopilot.paramspec import RPY, own


@python_class
@dataclass(frozen=True)
class PdParams:
    K1: Vec3 = own((20.0, 20.0, 5.0), "PD_K1", 0.0, 500.0, "", "PD attitude gain K1", axes=RPY)
    K2: Vec3 = own((10.0, 10.0, 5.0), "PD_K2", 0.0, 500.0, "", "PD rate gain K2", axes=RPY)
    torque_limit: Vec3 = (2.21, 2.21, 0.21)  # IMAV-M's values (they suit a "+" frame; the allocator clips too)


def torque(p: PdParams, J: Vec3, D: Mat3, Omega: Vec3, D_bar: Mat3, Omega_bar: Vec3) -> Vec3:
    e = euler123_from_dcm(mat_mul_t(D_bar, D))
    gyro = cross(Omega, hadamard(J, Omega))
    out = []
    for i in range(3):
        t = gyro[i] + J[i] * (p.K1[i] * e[i] + p.K2[i] * (Omega_bar[i] - Omega[i]))
        lim = p.torque_limit[i]
        out.append(-lim if t < -lim else (lim if t > lim else t))
    return (out[0], out[1], out[2])
