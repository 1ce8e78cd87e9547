"""The ASMC's own state as DEBUG_VECT (250), four vectors per send, for live plots in a ground station.

The names and what each vector means: autopilot/common/asmc_debug.py.
"""

from autopilot.common.asmc_debug import NAMES
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    us = t.time_boot_ms * 1000
    for name, v in zip(NAMES, (t.s, t.Ka, t.gibbs, t.torque)):
        mav.debug_vect_send(name.encode(), us, *v)
    return True


STREAM = Stream("ASMC_DEBUG", m.MAVLINK_MSG_ID_DEBUG_VECT, 10.0, 50.0, send)
