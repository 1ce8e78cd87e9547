"""Aerodynamic force and moment from the air-relative velocity: body drag and rotor drag (docs/vehicle-model.md §7.1).

With v_b = D (v − w) the air-relative velocity in body axes (w the air's NED velocity) and, for rotor i at r_i
(FRD, the rotor plane ``rotor_height`` above the centre of mass), v_i = v_b + Ω × r_i its local air velocity:

    body drag    F_body = −(c_lin + c_quad ‖v_b‖) ⊙ v_b                    (per body axis)
    rotor drag   H_i    = −ω_i (k_d v_i,x, k_d v_i,y, k_z v_i,z)            (in-plane drag, induced inflow)
    force  F = F_body + Σ H_i (body, returned in NED),   moment  M = Σ r_i × H_i (body)

The rotor-drag form is the one of Faessler et al. (RA-L 2018) and RotorPy's multirotor model: the in-plane drag
of a rotor grows with its speed and the air's speed across its disc. The moment arises because the rotor plane
sits above the centre of mass and because rotors at different speeds drag differently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.common.airframe import Airframe
from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import Vec3, mat_t_vec, mat_vec
from autopilot.common.mixer import POSITION_SIGNS
from autopilot.common.rotations import Quat, dcm_from_quat


@python_class
@dataclass(frozen=True)
class AeroParams:
    """A scenario's ``[aero]`` table (sources in docs/vehicle-model.md §7.1)."""

    body_linear: Vec3 = (0.0, 0.0, 0.0)  # N/(m/s) per body axis
    body_quadratic: Vec3 = (0.005, 0.005, 0.01)  # N/(m/s)² per body axis (RotorPy, AscTec Hummingbird)
    rotor_drag: float = 1.19e-4  # k_d, N/((rad/s)(m/s)) per rotor (RotorPy, AscTec Hummingbird)
    rotor_inflow: float = 2.32e-4  # k_z, N/((rad/s)(m/s)) per rotor (RotorPy, AscTec Hummingbird)
    rotor_height: float = 0.0  # m, rotor plane above the centre of mass (RotorPy: in the plane of the centre)

    def __post_init__(self) -> None:
        values = (*self.body_linear, *self.body_quadratic, self.rotor_drag, self.rotor_inflow)
        if not all(math.isfinite(v) and v >= 0.0 for v in values) or not math.isfinite(self.rotor_height):
            raise ValueError("aerodynamic coefficients must be finite and non-negative")


def wrench(
    p: AeroParams, af: Airframe, q: Quat, velocity: Vec3, omega: Vec3, rotors: tuple[float, ...], air: Vec3
) -> tuple[Vec3, Vec3]:
    """(force in NED, N; moment in body FRD, N m) on a vehicle with attitude ``q`` (body-to-world), NED
    ``velocity``, body rates ``omega`` and rotor speeds ``rotors`` (rad/s, PX4 order) in air moving at ``air``."""
    d = dcm_from_quat(q)  # world to body
    bx, by, bz = mat_vec(d, (velocity[0] - air[0], velocity[1] - air[1], velocity[2] - air[2]))
    speed = math.sqrt(bx * bx + by * by + bz * bz)
    (l1, l2, l3), (c1, c2, c3) = p.body_linear, p.body_quadratic
    fx = -(l1 + c1 * speed) * bx
    fy = -(l2 + c2 * speed) * by
    fz = -(l3 + c3 * speed) * bz
    mx = my = mz = 0.0
    wx, wy, wz = omega
    kd, kz = p.rotor_drag, p.rotor_inflow
    z = -p.rotor_height
    for (sx, sy), w_i in zip(POSITION_SIGNS, rotors, strict=True):
        x, y = sx * af.arm_x, sy * af.arm_y
        # local air velocity of the rotor hub: v_b + Ω × r_i
        vx = bx + wy * z - wz * y
        vy = by + wz * x - wx * z
        vz = bz + wx * y - wy * x
        hx, hy, hz = -w_i * kd * vx, -w_i * kd * vy, -w_i * kz * vz
        fx += hx
        fy += hy
        fz += hz
        mx += y * hz - z * hy
        my += z * hx - x * hz
        mz += x * hy - y * hx
    return mat_t_vec(d, (fx, fy, fz)), (mx, my, mz)
