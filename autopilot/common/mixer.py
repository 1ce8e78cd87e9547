"""The X quadrotor's mixer geometry in PX4 quad-X motor order: rotor thrusts ↔ collective thrust and body torque.

The plant integrates with it and the controller's allocation inverts it, so both sides share this one definition.
Motors (body FRD, x forward, y right): 1 front-right (CCW), 2 rear-left (CCW), 3 front-left (CW),
4 rear-right (CW). Rotor i at (x_i, y_i) pushing along −z_B gives roll torque −y_i f_i and pitch torque x_i f_i;
its drag reacts against its spin, so a CCW rotor (seen from above) yaws the body clockwise from above, which is
positive yaw about FRD's z (down). Hence

    [F ]   [  1   1   1   1 ] [f1]
    [T1] = [ -s   s   s  -s ] [f2]      s = l sin δ, c = l cos δ, k = kt / kf
    [T2]   [  c  -c   c  -c ] [f3]
    [T3]   [  k   k  -k  -k ] [f4]

(IMAV-M's matrix is the same vehicle written in a z-up frame with another motor numbering.)
"""

from __future__ import annotations

from autopilot.common.airframe import Airframe
from autopilot.common.linalg3 import Vec3

Rotors = tuple[float, float, float, float]

# Spin direction per motor in PX4 order: +1 = CCW seen from above.
SPIN = (1.0, 1.0, -1.0, -1.0)
# Rotor position signs (x, y) per motor in PX4 order.
POSITION_SIGNS = ((1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0))


def wrench_from_thrusts(af: Airframe, f: Rotors) -> tuple[float, Vec3]:
    """Collective thrust F (N, along −z_B) and body torque (N m) produced by rotor thrusts f (N)."""
    c, s, k = af.arm_x, af.arm_y, af.yaw_moment_ratio
    f1, f2, f3, f4 = f
    return (
        f1 + f2 + f3 + f4,
        (s * (-f1 + f2 + f3 - f4), c * (f1 - f2 + f3 - f4), k * (f1 + f2 - f3 - f4)),
    )


def thrusts_from_wrench(af: Airframe, thrust: float, torque: Vec3) -> Rotors:
    """Exact inverse of :func:`wrench_from_thrusts` (no clipping)."""
    c, s, k = af.arm_x, af.arm_y, af.yaw_moment_ratio
    a = 0.25 * thrust
    r = 0.25 * torque[0] / s
    p = 0.25 * torque[1] / c
    y = 0.25 * torque[2] / k
    return (a - r + p + y, a + r - p + y, a + r + p - y, a - r - p - y)
