"""The standard-modes protocol against the real processes with pymavlink (docs/px4-compatibility.md §1.6): the
vehicle's common-dialect links carry AVAILABLE_MODES and CURRENT_MODE, decoded here with pymavlink's ``all``
dialect; DO_SET_STANDARD_MODE switches the vehicle, and CURRENT_MODE and HEARTBEAT follow."""

from autopilot.common.modes import Mode, StandardMode
from tests.support.mavlink import NAN, _set, _start, m

CMD = m.MAV_CMD_DO_SET_STANDARD_MODE
AVAILABLE_MODES = 435


def _standard(c, standard):
    return c.command(CMD, int(standard), NAN, NAN, NAN, NAN, NAN, NAN)


def _follow(c, mode):
    """CURRENT_MODE and the HEARTBEAT both report ``mode``."""
    cur = c.recv_beyond_common(["CURRENT_MODE"], timeout=10, cond=lambda x: x.custom_mode == mode.custom_mode)
    assert cur.standard_mode == mode.standard_mode and cur.intended_custom_mode == mode.custom_mode
    c.recv(["HEARTBEAT"], timeout=5, cond=lambda h: h.custom_mode == mode.custom_mode)


def test_available_modes_current_mode_and_set_standard_mode(procs):
    c = _start(procs)
    try:
        # every mode the vehicle flies, once, indexed from 1, right after the ACK
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, AVAILABLE_MODES, 0) == m.MAV_RESULT_ACCEPTED
        modes = [c.recv_beyond_common(["AVAILABLE_MODES"], timeout=5) for _ in Mode]
        assert sorted(x.mode_index for x in modes) == list(range(1, len(Mode) + 1))
        assert {x.custom_mode for x in modes} == {mode.custom_mode for mode in Mode}
        for x in modes:
            mode = Mode.from_custom_mode(x.custom_mode)
            assert x.number_modes == len(Mode) and x.standard_mode == mode.standard_mode
            assert x.mode_name == ("" if mode.standard_mode else mode.px4.name)
        # one of them by index; beyond the count: DENIED with the reason
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, AVAILABLE_MODES, 1) == m.MAV_RESULT_ACCEPTED
        assert c.recv_beyond_common(["AVAILABLE_MODES"], timeout=5).mode_index == 1
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, AVAILABLE_MODES, len(Mode) + 1) == m.MAV_RESULT_DENIED
        c.wait_text("available modes: no mode index")

        _follow(c, Mode.HOLD)  # the 0.5 Hz stream: HOLD, a mode without a standard one
        # refusals: a fixed-wing standard mode (FAILED), MISSION without a mission (the DO_SET_MODE refusal)
        assert _standard(c, StandardMode.CRUISE) == m.MAV_RESULT_FAILED
        c.wait_text("set standard mode: CRUISE not supported")
        c.conn.mav.mission_clear_all_send(1, 1, m.MAV_MISSION_TYPE_MISSION)  # the scenario's mission
        assert c.recv(["MISSION_ACK"]).type == m.MAV_MISSION_ACCEPTED
        assert _standard(c, StandardMode.MISSION) == m.MAV_RESULT_TEMPORARILY_REJECTED
        c.wait_text("no mission")
        c.recv(["HEARTBEAT"], timeout=5, cond=lambda h: h.custom_mode == Mode.HOLD.custom_mode)

        # PX4's take-off climbs at 1.5 m/s (px4 profile): 10 m lasts long enough for a 1 Hz HEARTBEAT to show it
        assert _set(c, "MIS_TAKEOFF_ALT", 10.0)[0] == 10.0
        assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        assert _standard(c, StandardMode.TAKEOFF) == m.MAV_RESULT_ACCEPTED
        _follow(c, Mode.TAKEOFF)
        c.wait_text("takeoff complete")
        _follow(c, Mode.HOLD)
        assert _standard(c, StandardMode.SAFE_RECOVERY) == m.MAV_RESULT_ACCEPTED
        _follow(c, Mode.RTL)
        assert _standard(c, StandardMode.LAND) == m.MAV_RESULT_ACCEPTED
        _follow(c, Mode.LAND)
        # the set of modes never changed, so PX4's AVAILABLE_MODES_MONITOR stays silent
        assert "AVAILABLE_MODES_MONITOR" not in c.seen_beyond_common
    finally:
        c.close()
