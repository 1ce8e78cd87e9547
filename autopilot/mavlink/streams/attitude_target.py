"""ATTITUDE_TARGET (83): the shaped attitude command D̄, its rate Ω̄ and the normalised collective thrust."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    mav.attitude_target_send(t.time_boot_ms, 0, list(t.q_ref), *t.rate_ref, t.thrust_normalized)
    return True


STREAM = Stream("ATTITUDE_TARGET", m.MAVLINK_MSG_ID_ATTITUDE_TARGET, 2.0, 10.0, send)
