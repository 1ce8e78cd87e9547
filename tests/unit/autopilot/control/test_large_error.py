"""Large attitude errors: the ASMC itself (not the reference model) is handed D̄ at 179.9° and 180° of yaw error.

Flight-stack configuration (large-error mode on, Ka capped): no NaN/inf, error < 2° within 5 s, tilt < 10°, Ka
within its cap. Pure paper configuration: the Gibbs vector is singular there, but every output stays finite.
"""

import math

import numpy as np
import pytest

from autopilot.common.airframe import Airframe
from autopilot.common.linalg3 import mat_mul_t
from autopilot.common.rotations import (
    dcm_from_quat,
    quat_from_euler_zyx,
    rotation_angle,
    tilt_angle,
    yaw_from_quat,
)
from autopilot.control import asmc
from autopilot.control.allocation import allocate
from sim.plant import Plant, PlantState

AF = Airframe()
DT = 0.01


def _hover_turn(params: asmc.AsmcParams, yaw_error: float, duration: float = 5.0):
    plant = Plant(AF, DT)
    w_hover = math.sqrt(AF.hover_thrust / (4 * AF.kf))
    yaw0 = 0.3
    st = PlantState((0.0, 0.0, -20.0), q=quat_from_euler_zyx(0.0, 0.0, yaw0), rotors=(w_hover,) * 4)
    D_bar = dcm_from_quat(quat_from_euler_zyx(0.0, 0.0, yaw0 + yaw_error))
    a_st = asmc.initial_state(params)
    rows = []
    for k in range(round(duration / DT)):
        D = dcm_from_quat(st.q)
        out, a_st = asmc.step(params, AF.inertia, a_st, D, st.omega, D_bar, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
        alloc = allocate(AF, AF.hover_thrust / max(0.5, D[8]), out.torque)
        rows.append(
            (
                k * DT,
                rotation_angle(mat_mul_t(D_bar, D)),
                tilt_angle(D),
                *out.torque,
                *out.s,
                *a_st.Ka,
                *alloc.commands,
                out.large_error,
                yaw_from_quat(st.q),
            )
        )
        st = plant.step(st, tuple(c * AF.omega_max for c in alloc.commands)).state
    return np.array(rows, dtype=float)


@pytest.mark.parametrize("yaw_error_deg", [179.9, 180.0, -179.9])
def test_flight_stack_turns_through_180_degrees(yaw_error_deg):
    p = asmc.AsmcParams()  # flight-stack defaults: large-error mode on, Ka capped
    assert p.large_error_mode and math.isfinite(p.ka_max)
    r = _hover_turn(p, math.radians(yaw_error_deg))
    assert np.all(np.isfinite(r))
    t, err, tilt = r[:, 0], np.degrees(r[:, 1]), np.degrees(r[:, 2])
    assert err[0] == pytest.approx(abs(yaw_error_deg), abs=1e-6)
    assert err[-1] < 2.0  # within 5 s
    assert np.max(tilt) < 10.0
    Ka = r[:, 9:12]
    assert np.all(Ka <= p.ka_max)
    assert r[0, 16] == 1.0 and r[-1, 16] == 0.0  # the large-error mode steered, then handed back
    # the turn direction never reverses: yaw error decreases monotonically once the turn is under way
    moving = (t > 0.5) & (err > 5.0)
    assert np.all(np.diff(err[moving]) < 1e-6)


def test_turn_direction_is_fixed_at_exactly_180_degrees():
    """At exactly 180° both turns are equally short; whichever is chosen, it is kept to the end."""
    r = _hover_turn(asmc.AsmcParams(), math.pi)
    yaw = np.unwrap(r[:, 17])
    step = np.diff(yaw)
    direction = np.sign(yaw[-1] - yaw[0])
    assert abs(yaw[-1] - yaw[0]) == pytest.approx(math.pi, abs=math.radians(2.0))
    assert np.all(direction * step > -1e-4)  # never turns back


@pytest.mark.parametrize("yaw_error_deg", [179.9, 180.0])
def test_pure_paper_law_stays_finite_at_the_singularity(yaw_error_deg):
    r = _hover_turn(asmc.AsmcParams.paper(), math.radians(yaw_error_deg), duration=2.0)
    assert np.all(np.isfinite(r))  # torque, s, Ka and motor commands
    motors = r[:, 12:16]
    assert np.all((motors >= 0.0) & (motors <= 1.0))
