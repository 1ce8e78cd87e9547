"""The logger's parameters (PX4's SDLOG_*), shared by the flight controller's configuration and the logger."""

from __future__ import annotations

from dataclasses import dataclass

# SDLOG_MODE (PX4 src/modules/logger/params.c)
DISABLED, ARMED_UNTIL_DISARM, BOOT_UNTIL_DISARM, BOOT_UNTIL_SHUTDOWN, AUX1, FIRST_ARM_UNTIL_SHUTDOWN = -1, 0, 1, 2, 3, 4
# SDLOG_PROFILE bits: the sets this logger knows (PX4 has more; they add nothing here)
PROFILE_DEFAULT, PROFILE_HIGH_RATE = 1, 16


@dataclass(frozen=True)
class LoggerParams:
    mode: int = ARMED_UNTIL_DISARM  # SDLOG_MODE
    profile: int = PROFILE_DEFAULT  # SDLOG_PROFILE
    utc_offset: int = 0  # SDLOG_UTC_OFFSET, minutes: the file names' local time
    dirs_max: int = 0  # SDLOG_DIRS_MAX: the oldest log folders beyond this many are deleted (0: keep all)
    uuid: int = 1  # SDLOG_UUID: write the vehicle's sys_uuid into each log

    def __post_init__(self) -> None:
        if not DISABLED <= self.mode <= FIRST_ARM_UNTIL_SHUTDOWN:
            raise ValueError(f"SDLOG_MODE {self.mode} is not one of -1..4")
