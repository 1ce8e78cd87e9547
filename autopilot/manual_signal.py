"""The manual control signal (PX4 commander's ManualControl): the newest MANUAL_CONTROL sticks and whether they are
lost (COM_RC_LOSS_T of simulated time without input). What a loss makes the vehicle do is autopilot/failsafe.py's."""

from __future__ import annotations

from autopilot.control.sticks import Sticks

MAVLINK_MANUAL_MODES = (1, 2, 3)  # COM_RC_IN_MODE values under which MAVLink manual control counts


class ManualSignal:
    def __init__(self) -> None:
        self.sticks: Sticks | None = None  # the newest input (already checked)
        self.at: float | None = None  # simulated time it arrived
        self.lost = False  # no input for COM_RC_LOSS_T since the last one

    @property
    def present(self) -> bool:
        """Input exists and has not timed out (PX4's manual_control_signal_lost is clear)."""
        return self.sticks is not None and not self.lost

    def take(self, sticks: Sticks, t: float, rc_in_mode: int) -> tuple[bool, str | None]:
        """Take the input at simulated time ``t``; (False, None) when COM_RC_IN_MODE takes no MAVLink manual control
        (0 RC only, 4 none), as PX4's manual control selector, or it is not finite; the text says it came back."""
        if rc_in_mode not in MAVLINK_MANUAL_MODES or not sticks.finite:  # never fly NaN
            return False, None
        self.sticks = sticks
        regained = None
        if self.lost and self.at is not None:
            self.lost = False
            regained = f"Manual control regained after {t - self.at:.1f}s"  # PX4 commander's text
        self.at = t
        return True, regained

    def watch(self, t: float, timeout: float) -> bool:
        """True once, on the step the input has been missing for longer than ``timeout``."""
        if self.at is None or self.lost or t - self.at <= timeout:
            return False
        self.lost = True
        return True
