"""Time series of a flight, one row per control step, saved as ``log.npz`` (schema in :data:`SCHEMA`)."""

from __future__ import annotations

import os
import tempfile
import zipfile
from collections.abc import Iterator, Mapping
from typing import IO, Any

import numpy as np
from numpy.lib import format as npy

from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.simlink.messages import STATE_SIZE, Slots
from sim.plant import PlantState

# key: (columns, meaning)
SCHEMA: dict[str, tuple[int, str]] = {
    "t": (1, "simulated time, s"),
    "position": (3, "NED position, m"),
    "velocity": (3, "NED velocity, m/s"),
    "q": (4, "attitude, body-to-world quaternion (w, x, y, z)"),
    "omega": (3, "body rates Ω, rad/s"),
    "rotors": (4, "rotor speeds, rad/s, PX4 order"),
    "motor_cmd": (4, "motor commands ω_cmd/ω_max, PX4 order"),
    "wind": (3, "NED velocity of the air at the vehicle, m/s (steady wind + turbulence; zero without a wind model)"),
    "q_ref": (4, "shaped attitude command D̄ (reference model output)"),
    "q_cmd": (4, "raw attitude command from the position loop"),
    "rate_ref": (3, "Ω̄, rad/s"),
    "accel_ref": (3, "dΩ̄/dt, rad/s²"),
    "s": (3, "sliding variable, eq. 16 (NaN for PD)"),
    "Ka": (3, "adaptive switching gain diagonal (NaN for PD)"),
    "torque": (3, "torque command, N m"),
    "gibbs": (3, "Gibbs vector of D̃"),
    "thrust": (1, "collective thrust command, N"),
    "waypoint": (1, "active waypoint index (-1: no controller state that step)"),
    "flags": (1, "controller flags (autopilot.common.simlink.messages FLAG_*; 0: no controller state that step)"),
    "error_angle": (1, "angle of D̃ against the D̄ the attitude law was given, rad"),
    "position_est": (3, "NED position the controller used (estimate, or truth with truth feedback)"),
    "q_est": (4, "attitude the controller used"),
}

_STATE_KEYS = (
    "q_ref",
    "q_cmd",
    "rate_ref",
    "accel_ref",
    "s",
    "Ka",
    "torque",
    "gibbs",
    "thrust",
    "waypoint",
    "flags",
    "error_angle",
    "position_est",
    "q_est",
)

# Called through Any: numpy's stub types the result as a list, which the compiled build would check (it is a str).
_dtype_to_descr: Any = npy.dtype_to_descr


_PLANT_KEYS = (("position", 3), ("velocity", 3), ("q", 4), ("omega", 3), ("rotors", 4), ("motor_cmd", 4), ("wind", 3))
_STATE_AT = 1 + sum(w for _, w in _PLANT_KEYS)  # the first column of the controller state in a packed row
WIDTH = _STATE_AT + STATE_SIZE  # float64 columns in a packed row (496 bytes)
_CHUNK = 1024  # rows kept as tuples (10 s of flight, 2.9 MB) before they are packed and written to disk


def _columns() -> Iterator[tuple[str, int, int, bool]]:
    """(key, first column, end column, one-dimensional) of every key, in :data:`SCHEMA` order for log.npz."""
    yield "t", 0, 1, True
    col = 1
    for key, width in _PLANT_KEYS:
        yield key, col, col + width, False
        col += width
    for key in _STATE_KEYS:
        slot = getattr(Slots, key)
        if isinstance(slot, slice):
            yield key, _STATE_AT + slot.start, _STATE_AT + slot.stop, False
        else:
            yield key, _STATE_AT + slot, _STATE_AT + slot + 1, True


# The integer keys, and what a step without a controller state (NaN there, which has no integer) logs for each:
# no waypoint, and no flag set, so bit tests on flags read it as "not armed, not finished".
_INT_KEYS = {"waypoint": -1, "flags": 0}


def _as_int(key: str, values: np.ndarray) -> np.ndarray:
    """An integer key's column as int, NaN as that key's no-state value."""
    return np.where(np.isnan(values), _INT_KEYS[key], values).astype(int)


class FlightLog:
    """The whole flight, one row per step, in bounded memory however long the session runs.

    Rows are appended as tuples (0.1 µs in the 100 Hz loop). Every ``_CHUNK`` rows they are packed into one
    float64 block (3 µs a row) and written to an unnamed temporary file (in ``spill_dir``, default the system's
    temporary directory; the file has no name, so it goes when the log is closed or the process ends, even by
    SIGKILL): 496 bytes a row, 179 MB on disk per simulated hour, while memory holds at most ``_CHUNK`` + 1 rows.
    Blocks are stored column by column, so one key of the whole flight reads without the others: :meth:`save`
    writes log.npz one key at a time and :meth:`blocks` feeds the summary block by block, both in bounded memory.
    Only :meth:`arrays` holds the whole flight at once (short flights, tests, the in-process runner).
    """

    def __init__(self, spill_dir: str | None = None) -> None:
        self._chunk = _CHUNK  # every block on disk has exactly this many rows, so block i starts at i × its size
        self._rows: list[tuple] = []
        self._spill_dir = spill_dir
        self._file: IO[bytes] | None = None
        self._packed = 0

    def __len__(self) -> int:
        return self._packed + len(self._rows)

    @property
    def rows_in_memory(self) -> int:
        """Rows held in memory (at most ``_CHUNK`` + 1); the others are on disk."""
        return len(self._rows)

    @property
    def bytes_on_disk(self) -> int:
        return self._packed * WIDTH * 8

    def append(
        self,
        t: float,
        st: PlantState,
        motor_cmd: tuple[float, ...],
        controller_state: tuple[float, ...] | None,
        wind: Vec3 = ZERO3,
    ) -> None:
        """One step; the state is the one the controller saw, the command what it answered, the air it flew in."""
        values = controller_state if controller_state is not None else (np.nan,) * STATE_SIZE
        self._rows.append((t, st.position, st.velocity, st.q, st.omega, st.rotors, motor_cmd, wind, values))
        if len(self._rows) > self._chunk:  # the newest row stays a tuple: set_last_state may still fill it in
            self._spill(_pack(self._rows[:-1]))
            self._packed += len(self._rows) - 1
            del self._rows[:-1]

    def set_last_state(self, controller_state: tuple[float, ...]) -> None:
        """Fill in the controller state of the newest step when it arrives after the step was integrated."""
        row = self._rows[-1]
        self._rows[-1] = (*row[:8], controller_state)

    def close(self) -> None:
        """Drop every row and the file on disk (the log is empty afterwards)."""
        if self._file is not None:
            self._file.close()
            self._file = None
        self._rows.clear()
        self._packed = 0

    def _spill(self, table: np.ndarray) -> None:
        if self._file is None:
            self._file = tempfile.TemporaryFile(prefix="flightlog-", dir=self._spill_dir)
        self._file.write(np.ascontiguousarray(table.T).tobytes())  # column by column

    def _blocks(self, lo: int = 0, hi: int = WIDTH) -> Iterator[np.ndarray]:
        """Columns ``lo:hi`` of every row, block by block in time order (disk, then memory): (rows, hi − lo)."""
        if self._packed:
            assert self._file is not None
            self._file.flush()
            fd, rows = self._file.fileno(), self._chunk
            for b in range(self._packed // rows):
                offset = (b * WIDTH + lo) * rows * 8
                raw = _read_exactly(fd, (hi - lo) * rows * 8, offset)
                yield np.frombuffer(raw, dtype=float).reshape(hi - lo, rows).T
        if self._rows:
            yield _pack(self._rows)[:, lo:hi]

    def blocks(self) -> Iterator[dict[str, np.ndarray]]:
        """The log as consecutive blocks of at most ``_CHUNK`` + 1 rows, each a dict like :meth:`arrays`."""
        for table in self._blocks():
            yield _split(table)

    def arrays(self, step: int = 1) -> dict[str, np.ndarray]:
        """The whole log, one array per key; with ``step``, only every step-th row (rows 0, step, 2 step, …)."""
        if len(self) == 0:
            return {k: np.zeros((0,) if c == 1 else (0, c)) for k, (c, _) in SCHEMA.items()}
        n = -(-len(self) // step)
        out = {
            key: np.empty((n,) if flat else (n, hi - lo), dtype=int if key in _INT_KEYS else float)
            for key, lo, hi, flat in _columns()
        }
        start = done = 0
        for table in self._blocks():
            rows = table[(-start) % step :: step]
            start += len(table)
            for key, part in _split(rows).items():
                out[key][done : done + len(rows)] = part
            done += len(rows)
        return out

    def save(self, path: str | os.PathLike, **extra: np.ndarray) -> None:
        """Write the whole log as ``save(path, self.arrays(), **extra)`` would (same keys, order, shapes, dtypes
        and values), one key at a time and one block of it in memory at a time."""
        n = len(self)
        with zipfile.ZipFile(path, mode="w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
            for key, lo, hi, flat in _columns():
                dtype = np.dtype(int) if key in _INT_KEYS else np.dtype(float)
                shape = (n,) if flat else (n, hi - lo)
                descr = _dtype_to_descr(dtype)
                with zf.open(key + ".npy", "w", force_zip64=True) as fid:
                    npy.write_array_header_1_0(fid, {"descr": descr, "fortran_order": False, "shape": shape})
                    for block in self._blocks(lo, hi):
                        col = block[:, 0] if flat else block
                        fid.write((_as_int(key, col) if key in _INT_KEYS else col.astype(dtype)).tobytes())
            for key, value in extra.items():
                with zf.open(key + ".npy", "w", force_zip64=True) as fid:
                    npy.write_array(fid, np.asanyarray(value), allow_pickle=False)


def _split(table: np.ndarray) -> dict[str, np.ndarray]:
    """A (rows, WIDTH) table as one array per key."""
    out: dict[str, np.ndarray] = {}
    for key, lo, hi, flat in _columns():
        out[key] = table[:, lo] if flat else table[:, lo:hi]
        out[key] = _as_int(key, out[key]) if key in _INT_KEYS else out[key].copy()
    return out


def _read_exactly(fd: int, size: int, offset: int) -> bytes:
    chunks = []
    while size > 0:
        data = os.pread(fd, size, offset)
        if not data:
            raise OSError(f"flight log spill file ends {size} bytes early")
        chunks.append(data)
        size -= len(data)
        offset += len(data)
    return b"".join(chunks) if len(chunks) > 1 else chunks[0]


def _pack(rows: list[tuple]) -> np.ndarray:
    # One flat list, then one reshape: numpy reads a flat list of floats faster than rows of tuples to discover.
    flat: list[float] = []
    for r in rows:
        flat.append(r[0])
        for part in r[1:]:
            flat.extend(part)
    return np.array(flat, dtype=float).reshape(len(rows), WIDTH)


def save(path: str | os.PathLike, arrays: Mapping[str, np.ndarray], **extra: np.ndarray) -> None:
    np.savez_compressed(path, **arrays, **extra)  # type: ignore[arg-type]  # numpy's stub takes **kw for allow_pickle
