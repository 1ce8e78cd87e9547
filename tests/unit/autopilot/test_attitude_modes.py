"""STABILIZED, MANUAL and ACRO flown in-process on the real plant with the px4 profile (estimated feedback) and
stick inputs: the switching and arming rules, a throttle take-off and landing, the stabilized tilt and its
release, the acro rate and the attitude it holds, and the manual-control loss on simulated time. Expected values
are PX4's formulas written out here."""

import math

import numpy as np
import pytest

from autopilot.common.failures import parse
from autopilot.common.modes import Mode
from autopilot.common.rotations import euler_zyx_from_quat
from autopilot.config import apply_profile
from autopilot.control.sticks import Sticks
from tests.support.stick_flight import CENTRE, StickFlight

LOW = Sticks(0.0, 0.0, -1.0, 0.0)


class Flight(StickFlight):
    def __init__(self) -> None:
        self.rows: list[tuple[float, ...]] = []  # t, roll, pitch, yaw (deg), body rates (deg/s), height (m)
        super().__init__(120.0, lambda cfg: apply_profile(cfg, {}, "px4"))
        self.fly(1.0, None)

    def fly(self, seconds: float, sticks: Sticks | None = CENTRE, watch=None) -> np.ndarray:
        """As StickFlight's; the rows of that stretch from the plant's true state."""
        k = len(self.rows)

        def row(_state) -> None:
            s = self.sim.state
            self.rows.append((self.fc.time, *np.degrees(euler_zyx_from_quat(s.q)), *np.degrees(s.omega),
                              -s.position[2]))  # fmt: skip

        super().fly(seconds, sticks, row)
        return np.array(self.rows[k:])

    def take_off(self, mode: Mode, height: float = 10.0) -> None:
        """Arm in ``mode`` with the throttle low, climb on a little more than the hover thrust, then centre."""
        self.fly(0.5, LOW)
        assert self.fc.set_mode(mode)[0]
        assert self.fc.arm() == (True, "armed")
        self.fly(1.0, LOW)
        assert self.height < 0.05  # idle on the ground
        while self.height < height:
            self.fly(0.1, Sticks(0.0, 0.0, 0.15, 0.0))
        rows = self.fly(2.0, CENTRE)
        assert np.hypot(rows[-1, 1], rows[-1, 2]) < 1.0

    @property
    def texts(self) -> list[str]:
        return [text for _, text in self.alerts]

    @property
    def height(self) -> float:
        return -self.sim.state.position[2]


def test_the_modes_need_manual_control_and_a_low_throttle_to_arm():
    f = Flight()
    for mode in (Mode.STABILIZED, Mode.MANUAL, Mode.ACRO):
        assert f.fc.set_mode(mode) == (False, f"{mode.name} refused: No manual control input")
    f.fly(0.5, Sticks(0.0, 0.0, -0.7, 0.0))  # 15 % throttle: not low (PX4: below 10 %)
    for mode in (Mode.STABILIZED, Mode.MANUAL, Mode.ACRO):
        assert f.fc.set_mode(mode)[0]
        assert f.fc.arm() == (False, "arming refused: high throttle")
    f.fly(0.5, LOW)
    assert f.fc.arm() == (True, "armed")


def test_stabilized_half_pitch_holds_half_mpc_man_tilt_max_and_release_levels():
    f = Flight()
    f.take_off(Mode.STABILIZED)
    rows = f.fly(3.0, Sticks(0.5, 0.0, 0.0, 0.0))
    pitch = rows[100:, 2]  # after the first second
    assert pitch == pytest.approx(-0.5 * 35.0, abs=1.0)  # nose down by 17.5° (MPC_MAN_TILT_MAX 35°)
    assert np.abs(rows[100:, 1]).max() < 1.0
    rows = f.fly(3.0, CENTRE)
    tilt = np.hypot(rows[:, 1], rows[:, 2])
    assert tilt[150:].max() < 1.0  # level within 1.5 s
    assert f.height > 3.0 and f.fc.armed


def test_stabilized_yaw_stick_turns_at_the_curve_and_the_heading_locks():
    f = Flight()
    f.take_off(Mode.STABILIZED)
    rows = f.fly(2.0, Sticks(0.0, 0.0, 0.0, 0.5))
    y = 0.5 - 0.1  # deadzone MPC_HOLD_DZ 0.1, then expo MPC_YAW_EXPO 0.6
    y /= 0.9
    want = 150.0 * (0.4 * y + 0.6 * y**3)
    assert np.mean(rows[100:, 6]) == pytest.approx(want, rel=0.05)
    f.fly(1.0, CENTRE)
    rows = f.fly(2.0, CENTRE)
    assert np.ptp(rows[:, 3]) < 1.0


def test_acro_rate_is_px4s_curve_and_release_holds_the_attitude():
    f = Flight()
    f.take_off(Mode.STABILIZED)
    assert f.fc.set_mode(Mode.ACRO)[0]
    rows = f.fly(1.0, Sticks(0.0, 0.3, 0.0, 0.0))
    assert np.mean(rows[50:, 4]) == pytest.approx(0.3 * 100.0, rel=0.1)  # MC_ACRO_R_MAX 100°/s, linear curve
    roll = rows[-1, 1]
    assert roll > 20.0
    rows = f.fly(2.0, CENTRE)
    assert np.abs(rows[50:, 4:7]).max() < 5.0  # the attitude holds: no rate
    assert rows[50:, 1] == pytest.approx(rows[50, 1], abs=1.0)
    f.fly(1.0, Sticks(0.0, -0.3, 0.0, 0.0))  # and back
    rows = f.fly(1.0, CENTRE)
    assert abs(rows[-1, 1]) < 5.0 and f.height > 3.0 and f.fc.armed


def test_stabilized_lands_with_the_throttle_and_disarms():
    f = Flight()
    f.take_off(Mode.STABILIZED, 3.0)
    while f.fc.armed and f.fc.time < 60.0:
        f.fly(0.1, Sticks(0.0, 0.0, -0.2, 0.0))  # a little under the hover thrust
    assert "landed" in f.events and "disarmed after landing" in f.events


def test_manual_control_loss_in_stabilized_runs_nav_rcl_act():
    f = Flight()
    f.take_off(Mode.STABILIZED)
    f.fly(1.0, None)  # COM_RC_LOSS_T 0.5 s
    assert "Manual control lost" in f.texts
    assert "Failsafe activated: manual control lost, returning" in f.texts and f.fc.mode is Mode.RTL
    assert math.isfinite(f.height) and f.fc.armed


def test_manual_control_loss_without_a_position_lands():
    """STABILIZED flies on without GPS (it needs no position); the loss's RTL cannot run, so PX4's fallback lands."""
    f = Flight()
    f.take_off(Mode.STABILIZED)
    assert f.fc.inject_failure(parse("gps", "off"))[0]
    for failure in f.fc.take_simulator_failures():
        f.sim.inject(failure)
    while f.fc.failsafes.position_valid and f.fc.time < 60.0:
        f.fly(0.5, CENTRE)
    assert not f.fc.failsafes.position_valid and f.fc.mode is Mode.STABILIZED
    f.fly(1.0, None)
    assert "Failsafe activated: manual control lost, returning" in f.texts and f.fc.mode is Mode.LAND
