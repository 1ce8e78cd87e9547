"""The controller integrates the reference model, Ka and the battery over the measured interval between sensor
stamps (real time: a late or lost sample), clamped, and over exactly the nominal period in lockstep."""

from __future__ import annotations

import copy
import functools

import pytest

from autopilot.common.linalg3 import ZERO3
from autopilot.common.simlink.messages import Slots
from autopilot.control import asmc, reference
from autopilot.flight_controller import FlightController
from sim import runner, scenario
from sim.runner import through_codec
from sim.simulation import Simulation

TS_US = 10_000


@functools.cache
def _flying():
    """The paper flight (pure law: Ka adapts on every step), 3 s in, and the next step's messages."""
    sc = scenario.paper()
    sim = Simulation(sc)
    fc = FlightController(runner.flight_controller_config(sc), runner.mission(sc), auto_start=True)
    for _ in range(300):
        act, state = fc.step(*through_codec(sim.sensor_messages()))
        sim.apply(act, state)
    sensor, _, truth = through_codec(sim.sensor_messages())
    assert truth is not None and not fc._idle and fc.armed
    return fc, sensor, truth


def _step_after(interval_us: int | None):
    """A copy of the flying controller stepped once with the next sample stamped ``interval_us`` after the last
    one (None: the copy's first step ever). Returns (controller before, after, controller state values)."""
    fc0, sensor, truth = _flying()
    fc = copy.deepcopy(fc0)
    if interval_us is None:
        fc._last_stamp = None  # as if it had never been stepped
        t = sensor.time_usec + 7_000
    else:
        t = round(fc0.time * 1e6) + interval_us
    _, state = fc.step(sensor._replace(time_usec=t), None, truth._replace(time_usec=t))
    return fc0, fc, state.values


def _advanced_by(before: FlightController, after: FlightController, values, dt: float) -> bool:
    cfg = before.config
    q_cmd = tuple(values[Slots.q_cmd])
    s = tuple(values[Slots.s])
    ref_ok = after.ref == reference.step(cfg.reference, before.ref, q_cmd, dt, ZERO3)
    ka_ok = after.asmc_state.Ka == asmc.adapt(cfg.asmc, before.asmc_state.Ka, s, dt)
    mah = after.battery.used_mah - before.battery.used_mah
    battery_ok = mah == pytest.approx(after.battery.current * dt / 3.6, rel=1e-9)
    return ref_ok and ka_ok and battery_ok


def test_lockstep_interval_is_exactly_the_nominal_period():
    before, after, values = _step_after(TS_US)
    assert before.config.control_period == 0.01
    assert _advanced_by(before, after, values, before.config.control_period)  # bit for bit, not approximately


def test_a_late_sample_advances_the_reference_and_ka_by_the_measured_interval():
    b10, a10, v10 = _step_after(TS_US)
    b20, a20, v20 = _step_after(2 * TS_US)
    assert _advanced_by(b20, a20, v20, 0.02)
    assert not _advanced_by(b20, a20, v20, 0.01)
    # Ka grew by Γ |s| × 20 ms rather than × 10 ms (s of the two steps differs only by the commander's time).
    g10 = [k - k0 for k, k0 in zip(a10.asmc_state.Ka, b10.asmc_state.Ka)]
    g20 = [k - k0 for k, k0 in zip(a20.asmc_state.Ka, b20.asmc_state.Ka)]
    assert all(g > 0 for g in g10)
    assert [g / h for g, h in zip(g20, g10)] == pytest.approx([2.0] * 3, rel=0.05)


@pytest.mark.parametrize(
    "interval_us, dt",
    [
        (TS_US + 1, 0.01),  # within 1 µs of the nominal: the nominal, exactly
        (TS_US - 1, 0.01),
        (15_000, 0.015),
        (30_000, 0.03),
        (2_000, 0.005),  # early: clamped to 0.5 Ts
        (50_000, 0.03),  # late: clamped to 3 Ts
        (1_000_000, 0.01),  # a gap (the link stalled): nominal
        (0, 0.01),  # the same stamp again
        (-TS_US, 0.01),  # time went backwards (a simulator restart)
        (None, 0.01),  # the first step
    ],
)
def test_the_interval_is_clamped_and_gaps_use_the_nominal_period(interval_us, dt):
    before, after, values = _step_after(interval_us)
    assert _advanced_by(before, after, values, dt)
