"""The logger's parameters (PX4's SDLOG_*, src/modules/logger/params.c), held by the flight controller's
configuration and read by the ULog logger (autopilot/ulog/)."""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.paramspec import px4

# SDLOG_MODE
DISABLED, ARMED_UNTIL_DISARM, BOOT_UNTIL_DISARM, BOOT_UNTIL_SHUTDOWN, AUX1, FIRST_ARM_UNTIL_SHUTDOWN = -1, 0, 1, 2, 3, 4
# SDLOG_PROFILE bits: the sets this logger knows (PX4 has more; they add nothing here)
PROFILE_DEFAULT, PROFILE_HIGH_RATE = 1, 16


@dataclass(frozen=True)
class LoggerParams:
    mode: int = px4(
        ARMED_UNTIL_DISARM,
        "SDLOG_MODE",
        -1,
        4,
        "",
        "logging: -1 off, 0 arming to disarm, 1 boot to disarm, 2 boot to shutdown, 3 as 0 (no RC AUX1), "
        "4 first arming to shutdown",
        modelled="3 (AUX1 switch) logs as 0",
    )
    profile: int = px4(
        PROFILE_DEFAULT,
        "SDLOG_PROFILE",
        0,
        4095,
        "",
        "logged topics: bit 0 default set, bit 4 high rate",
        modelled="bits 0 and 4",
    )
    utc_offset: int = px4(0, "SDLOG_UTC_OFFSET", -1000, 1000, "min", "log file names' offset from UTC")
    dirs_max: int = px4(0, "SDLOG_DIRS_MAX", 0, 1000, "", "log folders kept, the oldest deleted (0: all)")
    uuid: int = px4(1, "SDLOG_UUID", 0, 1, "", "write the vehicle's UUID into each log")
