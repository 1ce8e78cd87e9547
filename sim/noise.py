"""Seeded noise streams, drawn in blocks.

Python's random.gauss costs about a microsecond a draw and the sensors need a dozen per step; drawing blocks
with numpy and handing them out one row at a time costs a tenth of that. Each stream has its own generator, seeded
from a name, so streams are independent and reproducible.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator
from functools import partial
from itertools import chain

import numpy as np

from autopilot.common.linalg3 import ZERO3, Vec3

# Rows a draw: a flight of 30 s at 100 Hz asks for 3000 rows of most streams but 300 of the GPS's; the sequence of
# rows does not depend on it (numpy's generators fill a block from one stream of draws).
BLOCK = 512


def _seed(name: str) -> int:
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


class NoiseStream:
    """Rows of three samples: Gaussian with σ = ``scale`` or uniform in ±``scale`` per component.

    ``next()`` is a C-level call into a chain of blocks, each a zip of one flat list of floats taken three at a time
    (a block is drawn when the previous one is used up, as the first row of it is asked for), so a row costs about
    0.1 µs and no row is built before it is asked for."""

    def __init__(self, name: str, scale: Vec3 | float, kind: str = "normal") -> None:
        if kind not in ("normal", "uniform"):
            raise ValueError(f"unknown noise kind {kind!r}")
        self._rng = np.random.Generator(np.random.PCG64(_seed(name)))
        self._scale = np.broadcast_to(np.asarray(scale, dtype=float), (3,)).copy()
        self._kind = kind
        self._zero = not np.any(self._scale)
        self.next: Callable[[], Vec3] = (lambda: ZERO3) if self._zero else partial(next, self._rows())

    def _block(self) -> Iterator[Vec3]:
        if self._kind == "normal":
            block = self._rng.standard_normal((BLOCK, 3))
        else:
            block = self._rng.uniform(-1.0, 1.0, (BLOCK, 3))
        flat = iter((block * self._scale).ravel().tolist())
        return zip(flat, flat, flat)

    def _rows(self) -> Iterator[Vec3]:
        return chain.from_iterable(iter(self._block, None))
