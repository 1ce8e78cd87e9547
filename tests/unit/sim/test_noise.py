"""The noise streams hand out the generator's draws in order, whatever the block size."""

from __future__ import annotations

import numpy as np
import pytest

from sim import noise


@pytest.mark.parametrize("kind", ["normal", "uniform"])
def test_rows_are_one_draw_across_blocks(kind: str) -> None:
    n = 3 * noise.BLOCK + 7  # across three block boundaries
    s = noise.NoiseStream("1/test", (0.5, 2.0, 0.001), kind)
    rows = [s.next() for _ in range(n)]
    rng = np.random.Generator(np.random.PCG64(noise._seed("1/test")))
    draw = rng.standard_normal((n, 3)) if kind == "normal" else rng.uniform(-1.0, 1.0, (n, 3))
    expected = (draw * np.array([0.5, 2.0, 0.001])).tolist()
    assert rows == [tuple(r) for r in expected]
    assert all(type(r) is tuple and type(r[0]) is float for r in rows)


def test_zero_scale_is_silent() -> None:
    s = noise.NoiseStream("1/zero", 0.0)
    assert s.next() == (0.0, 0.0, 0.0)
