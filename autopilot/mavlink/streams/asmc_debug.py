"""The ASMC's own state as DEBUG_VECT (250), four vectors per send, for live plots in a ground station.

Names (10 characters at most): ``ASMC_S`` sliding variable s (eq. 16), ``ASMC_KA`` adaptive gain diagonal Ka
(eq. 25), ``ASMC_G`` Gibbs vector of the attitude error (eq. 11), ``ASMC_TQ`` torque command (N m). NaN for the
PD baseline, which has no s or Ka.
"""

from autopilot.mavlink.streams import Stream

from pymavlink.dialects.v20 import common as m  # isort: skip

NAMES = ("ASMC_S", "ASMC_KA", "ASMC_G", "ASMC_TQ")


def send(mav, t) -> None:
    us = t.time_boot_ms * 1000
    for name, v in zip(NAMES, (t.s, t.Ka, t.gibbs, t.torque)):
        mav.debug_vect_send(name.encode(), us, *v)


STREAM = Stream("ASMC_DEBUG", m.MAVLINK_MSG_ID_DEBUG_VECT, 10.0, 50.0, send)
