"""Client side of the parameter protocol: list (re-requesting missing indices), get, set (with the echo), and
parameter files: plain ``NAME VALUE`` rows as MAVProxy writes them, or QGroundControl's ``.params`` (tab-separated
``sysid compid name value type`` rows, MAV_PARAM_TYPE, after ``#`` comment lines). INT32 values travel byte-wise
(PX4)."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

from autopilot.common.fields import INT_PARAM_TYPES, param_from_wire, param_to_wire, text
from gcs.link import Vehicle

TIMEOUT = 1.0
RETRIES = 3


class ParamClientError(RuntimeError):
    pass


def _name(msg) -> str:
    return text(msg.param_id)


def decode(msg) -> float:
    return param_from_wire(msg.param_type, msg.param_value)


def list_all(v: Vehicle, progress: Callable[[int, int], None] | None = None) -> dict[str, tuple[float, int]]:
    """name → (value, MAV_PARAM_TYPE) for every parameter of the vehicle's autopilot component."""
    got: dict[int, tuple[str, float, int]] = {}
    count = None
    v.conn.mav.param_request_list_send(v.sysid, v.compid)
    for _ in range(RETRIES + 1):
        while True:
            msg = v.recv(["PARAM_VALUE"], TIMEOUT)
            if msg is None:
                break
            count = msg.param_count
            got[msg.param_index] = (_name(msg), decode(msg), msg.param_type)
            if progress:
                progress(len(got), count)
            if len(got) == count:
                return {n: (val, t) for n, val, t in got.values()}
        if count is None:
            v.conn.mav.param_request_list_send(v.sysid, v.compid)
            continue
        for i in set(range(count)) - set(got):
            v.conn.mav.param_request_read_send(v.sysid, v.compid, b"", i)
    raise ParamClientError(f"parameter list incomplete: {len(got)} of {count}")


def get(v: Vehicle, name: str) -> tuple[float, int]:
    for _ in range(RETRIES + 1):
        v.conn.mav.param_request_read_send(v.sysid, v.compid, name.encode(), -1)
        msg = v.recv(["PARAM_VALUE"], TIMEOUT, lambda p: _name(p) == name)
        if msg is not None:
            return decode(msg), msg.param_type
    raise ParamClientError(f"no parameter {name} (the vehicle did not answer)")


def set_(v: Vehicle, name: str, value: float) -> float:
    """Set a parameter (its type read from the vehicle first); returns the value now in force, raising when the
    vehicle kept another."""
    _, ptype = get(v, name)
    if ptype in INT_PARAM_TYPES and value != round(value):
        raise ParamClientError(f"{name} is an integer parameter")
    raw = param_to_wire(ptype in INT_PARAM_TYPES, value)
    for _ in range(RETRIES + 1):
        v.conn.mav.param_set_send(v.sysid, v.compid, name.encode(), raw, ptype)
        msg = v.recv(["PARAM_VALUE"], TIMEOUT, lambda p: _name(p) == name)
        if msg is not None:
            now = decode(msg)
            if not math.isclose(now, value, rel_tol=1e-6, abs_tol=1e-9):
                # the vehicle says why in a STATUSTEXT, which may follow the echo
                text = v.recv(["STATUSTEXT"], 0.5, lambda t: name in t.text)
                reason = text.text if text is not None else "refused"
                raise ParamClientError(f"{name} stays {now:g}: {reason}")
            return now
    raise ParamClientError(f"{name}: no answer to PARAM_SET")


QGC_SUFFIX = ".params"


def qgc_format(path: str | os.PathLike) -> bool:
    return Path(path).suffix.lower() == QGC_SUFFIX


def save(
    path: str | os.PathLike,
    params: dict[str, tuple[float, int]],
    sysid: int = 1,
    compid: int = 1,
    qgc: bool | None = None,
) -> None:
    """NAME VALUE rows, or QGC's .params (``qgc``; default: by the file's suffix)."""
    if qgc if qgc is not None else qgc_format(path):
        lines = [
            "# Onboard parameters for Vehicle " + str(sysid),
            "#",
            "# Stack: PX4 Pro",
            "# Vehicle: Multi-Rotor",
            "#",
            "# Vehicle-Id Component-Id Name Value Type",
        ]
        for n, (val, ptype) in sorted(params.items()):
            value = str(int(val)) if ptype in INT_PARAM_TYPES else f"{val:.18g}"
            lines.append(f"{sysid}\t{compid}\t{n}\t{value}\t{ptype}")
    else:
        lines = [f"{n:<16} {val:.9g}" for n, (val, _) in sorted(params.items())]
    Path(path).write_text("\n".join(lines) + "\n")


def read_file(path: str | os.PathLike) -> list[tuple[str, float]]:
    """The (name, value) rows of a parameter file, either format, line by line: ``NAME VALUE`` (MAVProxy's .parm,
    ``#`` comments) or QGC's ``SYSID COMPID NAME VALUE TYPE``. Errors name the file and line."""
    out = []
    for n, raw in enumerate(Path(path).read_text(errors="replace").splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split("\t") if "\t" in line else line.replace(",", " ").split()
        parts = [x.strip() for x in parts if x.strip()]
        if len(parts) == 5:
            sysid, compid, name, value, ptype = parts
            try:
                int(sysid), int(compid), int(ptype)
            except ValueError:
                raise ValueError(f"{path}:{n}: sysid, compid and type must be integers: {raw.strip()!r}") from None
            if int(ptype) not in range(1, 11):
                raise ValueError(f"{path}:{n}: {ptype} is not a MAV_PARAM_TYPE (1-10)")
        elif len(parts) == 2:
            name, value = parts
        else:
            raise ValueError(f"{path}:{n}: expected NAME VALUE or SYSID COMPID NAME VALUE TYPE, got {raw.strip()!r}")
        try:
            out.append((name, float(value)))
        except ValueError:
            raise ValueError(f"{path}:{n}: not a number: {value!r}") from None
    return out
