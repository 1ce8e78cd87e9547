"""Time series of a flight, one row per control step, saved as ``log.npz`` (schema in :data:`SCHEMA`)."""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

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
    "q_ref": (4, "shaped attitude command D̄ (reference model output)"),
    "q_cmd": (4, "raw attitude command from the position loop"),
    "rate_ref": (3, "Ω̄, rad/s"),
    "accel_ref": (3, "dΩ̄/dt, rad/s²"),
    "s": (3, "sliding variable, eq. 16 (NaN for PD)"),
    "Ka": (3, "adaptive switching gain diagonal (NaN for PD)"),
    "torque": (3, "torque command, N m"),
    "gibbs": (3, "Gibbs vector of D̃"),
    "thrust": (1, "collective thrust command, N"),
    "waypoint": (1, "active waypoint index"),
    "flags": (1, "controller flags (autopilot.common.simlink.messages FLAG_*)"),
    "error_angle": (1, "angle of D̃ against the D̄ the attitude law was given, rad"),
    "position_est": (3, "NED position the controller used (estimate, or truth with truth feedback)"),
    "q_est": (4, "attitude the controller used"),
}

_STATE_KEYS = ("q_ref", "q_cmd", "rate_ref", "accel_ref", "s", "Ka", "torque", "gibbs", "thrust", "waypoint",
               "flags", "error_angle", "position_est", "q_est")  # fmt: skip


_PLANT_KEYS = (("position", 3), ("velocity", 3), ("q", 4), ("omega", 3), ("rotors", 4), ("motor_cmd", 4))
_CHUNK = 8192  # rows kept as tuples (82 s of flight, 23 MB) before they are packed into one float64 array


class FlightLog:
    """Rows are appended as tuples (0.1 µs in the 100 Hz loop) and packed into float64 arrays every ``_CHUNK``
    rows: 470 bytes a row instead of the tuples' 2.8 kB, so an hour-long SITL session stays under 200 MB.
    Packing costs 3 µs a row, the same conversion ``arrays()`` does once at the end of a short flight."""

    def __init__(self) -> None:
        self._rows: list[tuple] = []
        self._chunks: list[np.ndarray] = []
        self._packed = 0

    def __len__(self) -> int:
        return self._packed + len(self._rows)

    def append(
        self, t: float, st: PlantState, motor_cmd: tuple[float, ...], controller_state: tuple[float, ...] | None
    ) -> None:
        """One step; the state is the one the controller saw, the command what it answered."""
        values = controller_state if controller_state is not None else (np.nan,) * STATE_SIZE
        self._rows.append((t, st.position, st.velocity, st.q, st.omega, st.rotors, motor_cmd, values))
        if len(self._rows) > _CHUNK:  # the newest row stays a tuple: set_last_state may still fill it in
            self._chunks.append(_pack(self._rows[:-1]))
            self._packed += len(self._rows) - 1
            del self._rows[:-1]

    def set_last_state(self, controller_state: tuple[float, ...]) -> None:
        """Fill in the controller state of the newest step when it arrives after the step was integrated."""
        row = self._rows[-1]
        self._rows[-1] = (*row[:7], controller_state)

    def arrays(self) -> dict[str, np.ndarray]:
        n = len(self)
        if n == 0:
            return {k: np.zeros((0,) if c == 1 else (0, c)) for k, (c, _) in SCHEMA.items()}
        table = np.concatenate([*self._chunks, _pack(self._rows)]) if self._rows else np.concatenate(self._chunks)
        out: dict[str, np.ndarray] = {"t": table[:, 0].copy()}
        col = 1
        for key, width in _PLANT_KEYS:
            out[key] = table[:, col : col + width].copy()
            col += width
        state = table[:, col:]
        for key in _STATE_KEYS:
            out[key] = state[:, getattr(Slots, key)]
        out["waypoint"] = out["waypoint"].astype(int)
        out["flags"] = out["flags"].astype(int)
        return out


def _pack(rows: list[tuple]) -> np.ndarray:
    return np.array([(r[0], *r[1], *r[2], *r[3], *r[4], *r[5], *r[6], *r[7]) for r in rows], dtype=float)


def save(path: str | os.PathLike, arrays: Mapping[str, np.ndarray], **extra: np.ndarray) -> None:
    np.savez_compressed(path, **arrays, **extra)  # type: ignore[arg-type]  # numpy's stub takes **kw for allow_pickle
