"""The ULog file format (PX4's log format, docs.px4.io "ULog File Format"), written as a stream.

A file is the 16-byte header, the definitions section (flag bits, formats, info, parameters with their
defaults) and the data section (subscriptions, data, logged strings, parameter changes, dropouts, syncs). Every
message is ``uint16 size | uint8 type | payload`` (little-endian; size excludes the 3-byte header). A data
message's payload is ``uint16 msg_id`` and the topic's fields packed without padding, its first field the
``uint64_t timestamp`` in µs of the vehicle's boot clock.

This module only encodes bytes onto a binary stream; what is logged and when is the logger's job
(autopilot/ulog/).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
SYNC_MAGIC = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"
COMPAT_DEFAULT_PARAMETERS = 0x01  # compat_flags[0] bit 0: the file carries 'Q' default-parameter messages
DEFAULT_SYSTEM, DEFAULT_CONFIG = 1, 2  # 'Q' default_types bits: the system's default, the airframe's default

# ULog's basic types and their struct codes
TYPES = {
    "int8_t": "b",
    "uint8_t": "B",
    "int16_t": "h",
    "uint16_t": "H",
    "int32_t": "i",
    "uint32_t": "I",
    "int64_t": "q",
    "uint64_t": "Q",
    "float": "f",
    "double": "d",
    "bool": "?",
    "char": "c",
}

# Logged-string levels: the Linux kernel's, as ASCII digits (PX4 writes '0' + severity, as MAV_SEVERITY)
EMERG, ALERT, CRIT, ERR, WARNING, NOTICE, INFO, DEBUG = (ord("0") + i for i in range(8))

_HEADER = struct.Struct("<HB")


class ULogError(ValueError):
    pass


@dataclass(frozen=True)
class Field:
    """One field of a format: a basic type or a nested :class:`Format`, a scalar (count 0) or an array."""

    type: str | Format
    name: str
    count: int = 0

    def code(self) -> str:
        one = self.type.code() if isinstance(self.type, Format) else TYPES[self.type]
        return one * max(self.count, 1)

    def spec(self) -> str:
        t = self.type.name if isinstance(self.type, Format) else self.type
        return f"{t}[{self.count}] {self.name}" if self.count else f"{t} {self.name}"


@dataclass(frozen=True)
class Format:
    """A message format ('F'): a name and its fields. A top-level (logged) format starts with the uint64_t
    timestamp; a nested one need not."""

    name: str
    fields: tuple[Field, ...]
    packer: struct.Struct = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for f in self.fields:
            if not isinstance(f.type, Format) and f.type not in TYPES:
                raise ULogError(f"{self.name}.{f.name}: unknown type {f.type!r}")
        object.__setattr__(self, "packer", struct.Struct("<" + self.code()))

    def code(self) -> str:
        return "".join(f.code() for f in self.fields)

    def spec(self) -> str:
        return f"{self.name}:" + "".join(f"{f.spec()};" for f in self.fields)

    def nested(self) -> list[Format]:
        """The nested formats it uses, innermost first, each once."""
        out: list[Format] = []
        for f in self.fields:
            if isinstance(f.type, Format):
                for n in (*f.type.nested(), f.type):
                    if n not in out:
                        out.append(n)
        return out


def fields(spec: str) -> tuple[Field, ...]:
    """Fields from ``"uint64_t timestamp; float[4] q; ..."`` (basic types only)."""
    out = []
    for item in spec.split(";"):
        item = item.strip()
        if not item:
            continue
        t, name = item.split()
        count = 0
        if t.endswith("]"):
            t, n = t[:-1].split("[")
            count = int(n)
        out.append(Field(t, name, count))
    return tuple(out)


def _key_value(value: str | int | float | bytes) -> tuple[str, bytes]:
    """The type string and bytes of an info value: text as char[n], int as int32_t, float as float."""
    if isinstance(value, bool):
        value = int(value)
    if isinstance(value, str):
        raw = value.encode()
        return f"char[{len(raw)}]", raw
    if isinstance(value, bytes):
        return f"uint8_t[{len(value)}]", value
    if isinstance(value, int):
        return "int32_t", struct.pack("<i", value)
    return "float", struct.pack("<f", value)


class ULogWriter:
    """Writes one ULog file onto ``stream``: definitions first (formats, info, parameters), then, from the first
    :meth:`add_logged`, the data section (formats may no longer be added)."""

    def __init__(self, stream: BinaryIO, timestamp_us: int, default_parameters: bool = False) -> None:
        self.stream = stream
        self._formats: dict[str, Format] = {}
        self._msg_ids: dict[tuple[str, int], int] = {}
        self._sizes: dict[int, int] = {}  # msg_id → payload size
        self.data_section = False
        stream.write(MAGIC + bytes([VERSION]) + struct.pack("<Q", timestamp_us))
        compat = bytes([COMPAT_DEFAULT_PARAMETERS if default_parameters else 0]) + bytes(7)
        self._message("B", compat + bytes(8) + bytes(24))  # no incompatible flags, nothing appended

    def _message(self, kind: str, payload: bytes) -> None:
        if len(payload) > 0xFFFF:
            raise ULogError(f"'{kind}' message of {len(payload)} bytes (at most 65535)")
        self.stream.write(_HEADER.pack(len(payload), ord(kind)) + payload)

    # --- definitions -------------------------------------------------------------------------------------------

    def add_format(self, fmt: Format) -> None:
        """Its nested formats first; each name once (the same definition again is a no-op)."""
        for f in (*fmt.nested(), fmt):
            known = self._formats.get(f.name)
            if known is not None:
                if known.spec() != f.spec():
                    raise ULogError(f"format {f.name} defined twice, differently")
                continue
            if self.data_section:
                raise ULogError(f"format {f.name} after the definitions section")
            self._formats[f.name] = f
            self._message("F", f.spec().encode())

    def info(self, key: str, value: str | int | float | bytes) -> None:
        t, raw = _key_value(value)
        k = f"{t} {key}".encode()
        self._message("I", bytes([len(k)]) + k + raw)

    def info_multi(self, key: str, value: str | int | float | bytes, continued: bool = False) -> None:
        t, raw = _key_value(value)
        k = f"{t} {key}".encode()
        self._message("M", bytes([int(continued), len(k)]) + k + raw)

    def parameter(self, name: str, value: int | float, integer: bool) -> None:
        """A parameter ('P'): in the definitions its initial value, in the data section a change."""
        self._message("P", _param(name, value, integer))

    def parameter_default(self, name: str, value: int | float, integer: bool, types: int = DEFAULT_SYSTEM) -> None:
        self._message("Q", bytes([types]) + _param(name, value, integer))

    # --- data --------------------------------------------------------------------------------------------------

    def add_logged(self, fmt: Format, multi_id: int = 0) -> int:
        """Subscribe ('A') to a format (added if it is new, which the data section forbids); its msg_id."""
        if fmt.fields[:1] != (Field("uint64_t", "timestamp"),):
            raise ULogError(f"a logged format starts with uint64_t timestamp ({fmt.name} does not)")
        self.add_format(fmt)
        self.data_section = True
        key = (fmt.name, multi_id)
        if key in self._msg_ids:
            raise ULogError(f"{fmt.name} instance {multi_id} subscribed twice")
        msg_id = len(self._msg_ids)
        self._msg_ids[key] = msg_id
        self._sizes[msg_id] = fmt.packer.size
        self._message("A", struct.pack("<BH", multi_id, msg_id) + fmt.name.encode())
        return msg_id

    def data(self, msg_id: int, fmt: Format, values: Sequence[float | int | bool | bytes]) -> None:
        """One sample ('D') of a subscription: the values flattened in field order, the timestamp first."""
        payload = fmt.packer.pack(*values)
        self.stream.write(_HEADER.pack(len(payload) + 2, 68) + struct.pack("<H", msg_id) + payload)

    def logged_string(self, level: int, text: str, timestamp_us: int, tag: int | None = None) -> None:
        raw = text.encode()
        if tag is None:
            self._message("L", struct.pack("<BQ", level, timestamp_us) + raw)
        else:
            self._message("C", struct.pack("<BHQ", level, tag, timestamp_us) + raw)

    def dropout(self, duration_ms: int) -> None:
        self._message("O", struct.pack("<H", min(max(duration_ms, 0), 0xFFFF)))

    def sync(self) -> None:
        self._message("S", SYNC_MAGIC)


def _param(name: str, value: int | float, integer: bool) -> bytes:
    k = f"{'int32_t' if integer else 'float'} {name}".encode()
    raw = struct.pack("<i", int(value)) if integer else struct.pack("<f", value)
    return bytes([len(k)]) + k + raw


def log_files(log_root: Path) -> list[Path]:
    """The ULog files of a log folder (PX4's layout: one folder per day or session), oldest first: the order of
    the log ids of LOG_ENTRY."""
    if not log_root.is_dir():
        return []
    return sorted(p for p in log_root.glob("*/*.ulg") if p.is_file())
