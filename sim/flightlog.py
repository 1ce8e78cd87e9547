"""Time series of a flight, one row per control step, saved as ``log.npz`` (schema in :data:`SCHEMA`)."""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from autopilot.simlink.messages import STATE_SIZE, Slots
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
    "flags": (1, "controller flags (autopilot.simlink.messages FLAG_*)"),
    "error_angle": (1, "angle of D̃ against the D̄ the attitude law was given, rad"),
    "position_est": (3, "NED position the controller used (estimate, or truth with truth feedback)"),
    "q_est": (4, "attitude the controller used"),
}

_STATE_KEYS = ("q_ref", "q_cmd", "rate_ref", "accel_ref", "s", "Ka", "torque", "gibbs", "thrust", "waypoint",
               "flags", "error_angle", "position_est", "q_est")  # fmt: skip


class FlightLog:
    def __init__(self) -> None:
        self._rows: list[tuple] = []

    def __len__(self) -> int:
        return len(self._rows)

    def append(
        self, t: float, st: PlantState, motor_cmd: tuple[float, ...], controller_state: tuple[float, ...] | None
    ) -> None:
        """One step; the state is the one the controller saw, the command what it answered."""
        values = controller_state if controller_state is not None else (np.nan,) * STATE_SIZE
        self._rows.append((t, st.position, st.velocity, st.q, st.omega, st.rotors, motor_cmd, values))

    def set_last_state(self, controller_state: tuple[float, ...]) -> None:
        """Fill in the controller state of the newest step when it arrives after the step was integrated."""
        row = self._rows[-1]
        self._rows[-1] = (*row[:7], controller_state)

    def arrays(self) -> dict[str, np.ndarray]:
        n = len(self._rows)
        out: dict[str, np.ndarray] = {}
        if n == 0:
            return {k: np.zeros((0,) if c == 1 else (0, c)) for k, (c, _) in SCHEMA.items()}
        cols = list(zip(*self._rows))
        out["t"] = np.asarray(cols[0], dtype=float)
        for key, col in zip(("position", "velocity", "q", "omega", "rotors", "motor_cmd"), cols[1:7]):
            out[key] = np.asarray(col, dtype=float).reshape(n, -1)
        state = np.asarray(cols[7], dtype=float).reshape(n, STATE_SIZE)
        for key in _STATE_KEYS:
            out[key] = state[:, getattr(Slots, key)]
        out["waypoint"] = out["waypoint"].astype(int)
        out["flags"] = out["flags"].astype(int)
        return out


def save(path: str | os.PathLike, arrays: Mapping[str, np.ndarray], **extra: np.ndarray) -> None:
    np.savez_compressed(path, **arrays, **extra)
