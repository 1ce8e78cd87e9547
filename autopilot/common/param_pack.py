"""``@PARAM/param.pck``: the packed parameter file of MAVLink FTP (ArduPilot's format, which PX4 main serves).

``uint16 magic | uint16 num_params | uint16 total_params`` (magic 0x671B, or 0x671C with defaults), then per
parameter ``uint8 type | flags << 4``, ``uint8 common_len | (name_len - 1) << 4``, the name's bytes after the
``common_len`` it shares with the previous name, the value, and with defaults (flag bit 0) the default after it.
Types: 1 int8, 2 int16, 3 int32, 4 float, little-endian. Zero bytes between parameters are padding.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

MAGIC, MAGIC_DEFAULTS = 0x671B, 0x671C
INT8, INT16, INT32, FLOAT = 1, 2, 3, 4
FLAG_DEFAULT = 1
_CODES = {INT8: "b", INT16: "h", INT32: "i", FLOAT: "f"}
MAX_NAME = 16


class PackError(ValueError):
    pass


class Packed(NamedTuple):
    name: str
    type: int  # INT8 … FLOAT
    value: float
    default: float | None = None  # with defaults: the default, when it differs from the value


def _common(a: str, b: str) -> int:
    n = 0
    while n < min(len(a), len(b), 15) and a[n] == b[n]:
        n += 1
    return n


def encode(params: list[Packed], with_defaults: bool = False) -> bytes:
    out = bytearray(struct.pack("<HHH", MAGIC_DEFAULTS if with_defaults else MAGIC, len(params), len(params)))
    prev = ""
    for p in params:
        raw = p.name.encode("ascii")
        if not 0 < len(raw) <= MAX_NAME or p.type not in _CODES:
            raise PackError(f"{p.name!r}: name of 1-16 ASCII characters and a type 1-4 expected")
        common = _common(prev, p.name)
        suffix = raw[common:]
        if not suffix:  # a name equal to the previous one: share one byte less
            common -= 1
            suffix = raw[common:]
        has_default = with_defaults and p.default is not None and p.default != p.value
        code = "<" + _CODES[p.type]
        out += bytes([p.type | ((FLAG_DEFAULT if has_default else 0) << 4), common | ((len(suffix) - 1) << 4)])
        out += suffix + struct.pack(code, _cast(p.type, p.value))
        if has_default:
            assert p.default is not None
            out += struct.pack(code, _cast(p.type, p.default))
        prev = p.name
    return bytes(out)


def decode(data: bytes) -> list[Packed]:
    """Every parameter of a packed file; PackError names the byte offset of what is wrong. The header's
    num_params must equal the parameters found (total_params is not checked: uploads put other values there)."""
    if len(data) < 6:
        raise PackError(f"{len(data)} bytes: shorter than the 6-byte header")
    magic, num, _total = struct.unpack_from("<HHH", data, 0)
    if magic not in (MAGIC, MAGIC_DEFAULTS):
        raise PackError(f"offset 0: magic 0x{magic:04X}, not 0x{MAGIC:04X} or 0x{MAGIC_DEFAULTS:04X}")
    with_defaults = magic == MAGIC_DEFAULTS
    out: list[Packed] = []
    prev = b""
    i = 6
    while i < len(data):
        if data[i] == 0:
            i += 1
            continue
        if i + 2 > len(data):
            raise PackError(f"offset {i}: truncated parameter header")
        ptype, flags = data[i] & 0x0F, data[i] >> 4
        common, name_len = data[i + 1] & 0x0F, (data[i + 1] >> 4) + 1
        if ptype not in _CODES:
            raise PackError(f"offset {i}: unknown type {ptype}")
        if common > len(prev) or common + name_len > MAX_NAME:
            raise PackError(f"offset {i}: name of {common} + {name_len} characters after {prev.decode()!r}")
        code = "<" + _CODES[ptype]
        size = struct.calcsize(code)
        has_default = with_defaults and bool(flags & FLAG_DEFAULT)
        end = i + 2 + name_len + size * (2 if has_default else 1)
        if end > len(data):
            raise PackError(f"offset {i}: truncated parameter")
        name = prev[:common] + data[i + 2 : i + 2 + name_len]
        (value,) = struct.unpack_from(code, data, i + 2 + name_len)
        default = struct.unpack_from(code, data, i + 2 + name_len + size)[0] if has_default else None
        try:
            text = name.decode("ascii")
        except UnicodeDecodeError:
            raise PackError(f"offset {i}: name is not ASCII") from None
        out.append(Packed(text, ptype, float(value), None if default is None else float(default)))
        prev = name
        i = end
    if len(out) != num:
        raise PackError(f"header says {num} parameters, the file holds {len(out)}")
    return out


def _cast(ptype: int, value: float) -> float | int:
    return value if ptype == FLOAT else int(value)
