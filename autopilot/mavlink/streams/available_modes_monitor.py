"""AVAILABLE_MODES_MONITOR (437): the sequence number of the set of AVAILABLE_MODES, 0.3 Hz on every link (PX4's
AVAILABLE_MODES stream in its NORMAL and ONBOARD sets), and only after the set has changed once: until then PX4's
stream sends nothing, and neither does this one (``modes_seq`` None, filled in by the standard-modes service).
"""

from autopilot.mavlink import dialect
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    if t.modes_seq is None:
        return False
    dialect.send_available_modes_monitor(mav, t.modes_seq)
    return True


STREAM = Stream("AVAILABLE_MODES_MONITOR", dialect.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR, 0.3, 0.3, send)
