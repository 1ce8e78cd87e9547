"""The magnitudes of the IMU failures PX4 injects (``failure gyro|accel wrong|garbage|drift``), as parameters.

PX4's suite (test_multicopter_failure_injection.py) injects each with "the default SYS_FAIL_{G,A}_* magnitudes"
and expects a healthy multicopter to hold its altitude within 1 m through them; PX4's source holding these
parameters was not available, so the names follow the suite's pattern and the defaults are this project's,
chosen so (docs/px4-compatibility.md §9): a bias the estimator learns (PX4's EKF2_GBIAS_INIT 0.1 rad/s,
EKF2_ABL_LIM 0.4 m/s²), a white noise of the size of a poor IMU's, and a drift reaching such a bias in 20 s. A
MAV_CMD_INJECT_FAILURE whose param4 is 0 or NaN (what clients send) takes these; a param4 value overrides them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from autopilot.common.failures import (
    DEFAULT_ACCEL_BIAS,
    DEFAULT_ACCEL_DRIFT,
    DEFAULT_ACCEL_NOISE,
    DEFAULT_GYRO_BIAS,
    DEFAULT_GYRO_DRIFT,
    DEFAULT_GYRO_NOISE,
    IMU_BIAS_LIMIT,
    Kind,
    Unit,
)
from autopilot.paramspec import px4

_G, _A = IMU_BIAS_LIMIT[Unit.GYRO], IMU_BIAS_LIMIT[Unit.ACCEL]
_WHY = "this project's default (PX4's not found)"


def _magnitude(default: float, name: str, hi: float, unit: str, doc: str) -> Any:
    return px4(default, name, 0.0, hi, unit, doc, modelled=f"yes; {_WHY}")


@dataclass(frozen=True)
class FailureMagnitudes:
    gyro_bias: float = _magnitude(
        DEFAULT_GYRO_BIAS, "SYS_FAIL_G_BIAS", _G, "rad/s", "gyro 'wrong' failure: bias added on each axis"
    )
    accel_bias: float = _magnitude(
        DEFAULT_ACCEL_BIAS, "SYS_FAIL_A_BIAS", _A, "m/s^2", "accel 'wrong' failure: bias added on each axis"
    )
    gyro_noise: float = _magnitude(
        DEFAULT_GYRO_NOISE, "SYS_FAIL_G_NOISE", _G, "rad/s", "gyro 'garbage' failure: white noise sigma on each axis"
    )
    accel_noise: float = _magnitude(
        DEFAULT_ACCEL_NOISE, "SYS_FAIL_A_NOISE", _A, "m/s^2", "accel 'garbage' failure: white noise sigma on each axis"
    )
    gyro_drift: float = _magnitude(
        DEFAULT_GYRO_DRIFT,
        "SYS_FAIL_G_DRIFT",
        _G,
        "rad/s^2",
        "gyro 'drift' failure: growth rate of the bias on each axis",
    )
    accel_drift: float = _magnitude(
        DEFAULT_ACCEL_DRIFT,
        "SYS_FAIL_A_DRIFT",
        _A,
        "m/s^3",
        "accel 'drift' failure: growth rate of the bias on each axis",
    )

    def of(self, unit: Unit, kind: Kind) -> float | None:
        """The magnitude of an IMU failure, or None for a failure that has none here."""
        table = {
            (Unit.GYRO, Kind.WRONG): self.gyro_bias,
            (Unit.ACCEL, Kind.WRONG): self.accel_bias,
            (Unit.GYRO, Kind.GARBAGE): self.gyro_noise,
            (Unit.ACCEL, Kind.GARBAGE): self.accel_noise,
            (Unit.GYRO, Kind.DRIFT): self.gyro_drift,
            (Unit.ACCEL, Kind.DRIFT): self.accel_drift,
        }
        return table.get((unit, kind))
