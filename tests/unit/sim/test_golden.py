"""The paper scenario's flights under every variation and five configurations give exactly the metrics and the
logged arrays recorded in tests/unit/sim/data/golden_flights.json (tests/support/golden_flights.py): a faster
loop must not move a single bit of any flight."""

import json

import pytest

from tests.support import golden_flights as gf


@pytest.fixture(scope="module")
def golden():
    return json.loads(gf.PATH.read_text())


def test_the_golden_plan_is_the_recorded_one(golden):
    planned = [(f.index, f.config, f.variation, f.seed) for f in gf.flights()]
    assert planned == [(r["index"], r["config"], r["variation"], r["seed"]) for r in golden["flights"]]


@pytest.mark.slow
@pytest.mark.parametrize("index", range(45))
def test_every_golden_flight_is_bit_for_bit_the_recorded_one(golden, index):
    f = gf.flights()[index]
    want = golden["flights"][index]
    got = gf.record(f)
    assert got["metrics"] == want["metrics"], (f.config, f.variation)
    changed = sorted(k for k in want["log"] if got["log"].get(k) != want["log"][k])
    assert not changed, f"{f.config} / {f.variation}: logged arrays changed: {changed}"
