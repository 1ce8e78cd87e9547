"""The flight log packs old rows into arrays (bounded memory for long SITL sessions) without changing a value."""

import random

import numpy as np
import pytest

from sim import flightlog
from sim.flightlog import FlightLog
from sim.plant import PlantState


def _fill(n: int) -> FlightLog:
    rnd = random.Random(3)
    log = FlightLog()
    for k in range(n):
        f = lambda m: tuple(rnd.uniform(-5, 5) for _ in range(m))  # noqa: E731
        st = PlantState(f(3), f(3), f(4), f(3), f(4), False)
        late = k % 5 == 0  # the controller state of some steps arrives after the step (lockstep order)
        state = f(flightlog.STATE_SIZE)
        log.append(k * 0.01, st, f(4), None if late else state)
        if late:
            log.set_last_state(state)
    return log


@pytest.mark.parametrize("chunk", [1, 7, 30, 10_000])
def test_packed_log_equals_the_unpacked_one(monkeypatch, chunk):
    reference = _fill(61).arrays()
    monkeypatch.setattr(flightlog, "_CHUNK", chunk)
    log = _fill(61)
    assert len(log) == 61
    packed = log.arrays()
    assert packed.keys() == reference.keys()
    for key in reference:
        assert packed[key].shape == reference[key].shape, key
        assert np.array_equal(packed[key], reference[key], equal_nan=True), key


def test_empty_log_has_every_key():
    a = FlightLog().arrays()
    assert set(a) == set(flightlog.SCHEMA) and a["position"].shape == (0, 3)
