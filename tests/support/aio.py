"""asyncio helpers for the MAVSDK tests (its native and gRPC APIs both hand out async iterators)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator, Callable
from typing import Any


async def first(stream: AsyncIterator[Any], pred: Callable[[Any], bool], timeout: float) -> Any:
    """The first value of ``stream`` that satisfies ``pred``, within ``timeout`` wall-clock seconds."""

    async def scan() -> Any:
        async for value in stream:
            if pred(value):
                return value

    return await asyncio.wait_for(scan(), timeout)
