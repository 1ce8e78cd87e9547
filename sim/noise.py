"""Seeded noise streams, drawn in blocks.

Python's random.gauss costs about a microsecond a draw and the sensors need a dozen per step; drawing blocks
with numpy and handing them out one row at a time costs a tenth of that. Each stream has its own generator, seeded
from a name, so streams are independent and reproducible.
"""

from __future__ import annotations

import hashlib

import numpy as np

from autopilot.common.linalg3 import Vec3

BLOCK = 4096


def _seed(name: str) -> int:
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


class NoiseStream:
    """Rows of three samples: Gaussian with σ = ``scale`` or uniform in ±``scale`` per component."""

    def __init__(self, name: str, scale: Vec3 | float, kind: str = "normal") -> None:
        if kind not in ("normal", "uniform"):
            raise ValueError(f"unknown noise kind {kind!r}")
        self._rng = np.random.Generator(np.random.PCG64(_seed(name)))
        self._scale = np.broadcast_to(np.asarray(scale, dtype=float), (3,)).copy()
        self._kind = kind
        self._zero = not np.any(self._scale)
        self._rows: list[tuple[float, float, float]] = []
        self._i = 0

    def _refill(self) -> None:
        if self._kind == "normal":
            block = self._rng.standard_normal((BLOCK, 3))
        else:
            block = self._rng.uniform(-1.0, 1.0, (BLOCK, 3))
        self._rows = [tuple(r) for r in (block * self._scale).tolist()]
        self._i = 0

    def next(self) -> Vec3:
        if self._zero:
            return (0.0, 0.0, 0.0)
        if self._i >= len(self._rows):
            self._refill()
        row = self._rows[self._i]
        self._i += 1
        return row
