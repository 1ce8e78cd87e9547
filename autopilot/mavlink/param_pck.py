"""The parameter table as ``@PARAM/param.pck`` (MAVLink FTP): packed as PX4 main packs it, and loaded back.

The packed file holds every parameter PARAM_VALUE lists, in the same order, so its header count equals
PARAM_VALUE's param_count; INT32 values are int32, REAL32 ones float. With defaults, a parameter whose value
differs from its default carries the default (ArduPilot's and PX4 main's rule). A load applies each parameter it
can and reports the rest: unknown names and values the table refuses. A value's type in the file need not be the
parameter's (MAVProxy packs each value in the smallest type that holds it): the table checks the value.
"""

from __future__ import annotations

from autopilot.common import param_pack
from autopilot.common.param_pack import FLOAT, INT32, Packed, PackError
from autopilot.params import INT32 as KIND_INT32
from autopilot.params import ParamError, ParamStore


class StoreParamFiles:
    def __init__(self, store: ParamStore, defaults: list[float]) -> None:
        self.store = store
        self.defaults = defaults  # a parameter's PARAM_VALUE goes to every link once set (params_service)

    def _type(self, i: int) -> int:
        return INT32 if self.store.params[i].kind == KIND_INT32 else FLOAT

    def packed(self, with_defaults: bool) -> bytes:
        rows = [
            Packed(p.name, self._type(i), self.store.value(i), self.defaults[i] if with_defaults else None)
            for i, p in enumerate(self.store.params)
        ]
        return param_pack.encode(rows, with_defaults)

    def load(self, data: bytes) -> list[str]:
        try:
            rows = param_pack.decode(data)
        except PackError as exc:
            return [f"param.pck: {exc}"]
        problems = []
        for r in rows:
            if r.name not in self.store.index:
                problems.append(f"param.pck: unknown parameter {r.name}")
                continue
            try:
                self.store.set(r.name, r.value)
            except ParamError as exc:
                problems.append(f"param.pck: {exc}")
        return problems
