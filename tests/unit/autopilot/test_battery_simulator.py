"""PX4 v1.16's battery simulator (SIM_BAT_ENABLE, SIM_BAT_DRAIN, SIM_BAT_MIN_PCT), flown in lockstep in-process
with the px4 profile: the charge falls linearly while armed, stops at the floor, is full again on disarm, and the
low-battery failsafes act on it as they do on any charge."""

from __future__ import annotations

import pytest

from autopilot.battery import Battery, BatteryParams
from autopilot.common.modes import Mode
from autopilot.config import apply_profile
from autopilot.params import ParamError, ParamStore
from tests.support.harness import Harness


def test_the_simulator_drains_linearly_while_armed_floors_and_refills_on_disarm():
    b = Battery()
    assert b.p.sim_enable and b.p.sim_drain == 60.0 and b.p.sim_min_pct == 50.0  # PX4 v1.16's defaults
    for _ in range(1500):
        b.simulate(True, 0.01)
    assert b.remaining == pytest.approx(0.75, abs=1e-9)
    for _ in range(3000):
        b.simulate(True, 0.01)
    assert b.remaining == 0.5  # SIM_BAT_MIN_PCT
    b.p = BatteryParams(sim_min_pct=20.0)  # lowered in flight: drains on from the floor
    b.simulate(True, 0.6)
    assert b.remaining == pytest.approx(0.49)
    b.simulate(False, 0.01)
    assert b.remaining == 1.0 and b.voltage == pytest.approx(4 * 4.2 - 0.02 * b.current)
    b.p = BatteryParams(sim_enable=False, capacity_mah=100.0)  # the charge the thrust drew
    b.update(1.0, 3.6)
    assert b.remaining == pytest.approx(1.0 - 12.5 / 100.0)


def test_parameters_are_px4s_and_refuse_what_px4_refuses():
    h = Harness()
    store = ParamStore(h.fc)
    assert [store.value(store.index[n]) for n in ("SIM_BAT_ENABLE", "SIM_BAT_DRAIN", "SIM_BAT_MIN_PCT")] == [1, 60, 50]
    for name, bad in (("SIM_BAT_DRAIN", 0.5), ("SIM_BAT_MIN_PCT", 101.0), ("SIM_BAT_ENABLE", 0.5)):
        with pytest.raises(ParamError):
            store.set(name, bad)
    assert store.set("SIM_BAT_ENABLE", 0) == 0 and not h.fc.battery.p.sim_enable


def test_min_pct_5_reaches_bat_low_thr_51_s_after_arming_the_failsafe_acts_and_disarm_refills():
    h = Harness(duration=400.0, configure=lambda c: apply_profile(c, {}, "px4"))
    store = ParamStore(h.fc)
    store.set("SIM_BAT_MIN_PCT", 5.0)
    store.set("SIM_BAT_DRAIN", 60.0)
    h.run_until(lambda: h.fc.arm()[0], 30.0)
    armed_at = h.fc.time
    h.fc.set_takeoff_altitude(2.5)
    assert h.fc.set_mode(Mode.TAKEOFF)[0]
    h.run_until(lambda: any("Low battery" in text for _, text in h.alerts), 60.0)
    low_at = h.fc.time - armed_at
    assert low_at == pytest.approx(0.85 * 60.0, abs=0.15)  # BAT_LOW_THR 0.15: 51 s
    assert h.fc.mode is Mode.HOLD and h.fc.armed  # COM_LOW_BAT_ACT 3 only warns at the low level
    h.run_until(lambda: h.fc.mode is Mode.RTL, 10.0)
    critical_at = h.fc.time - armed_at
    assert critical_at == pytest.approx(0.93 * 60.0, abs=0.15)  # BAT_CRIT_THR 0.07: RTL (COM_LOW_BAT_ACT 3)
    assert any("Failsafe activated: critical battery, returning" in text for _, text in h.alerts)
    h.run_until(lambda: not h.fc.armed, 200.0)
    assert "disarmed after landing" in h.events
    assert not any("Emergency battery" in text for _, text in h.alerts)  # the floor (5 %) is not below 5 %
    h.step(0.02)
    assert h.fc.battery.remaining == 1.0  # full again on disarm
