"""The one mode map (autopilot/common/modes.py) as the standard-modes protocol sees it: every Mode has PX4's name,
nav_state and standard mode (PX4 lib/modes/standard_modes.hpp, lib/modes/ui.hpp), and the standard mode maps back."""

import pytest

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import (
    MAIN_TERMINATION,
    PX4_MODES,
    Mode,
    StandardMode,
)


def test_every_mode_has_its_px4_entry_with_a_distinct_nav_state_and_name():
    for mode in Mode:
        assert mode.value in PX4_MODES, f"{mode.name} has no PX4_MODES entry"
    nav = [p.nav_state for p in PX4_MODES.values()]
    names = [p.name for p in PX4_MODES.values()]
    assert len(set(nav)) == len(nav) and len(set(names)) == len(names)


def test_standard_mode_numbers_are_mavlinks():
    for s in StandardMode:
        assert getattr(m, f"MAV_STANDARD_MODE_{s.name}") == s.value
    assert m.MAV_STANDARD_MODE_ENUM_END == max(StandardMode) + 1  # no standard mode left out


@pytest.mark.parametrize(
    ("mode", "standard", "name", "nav_state"),
    [
        (Mode.MISSION, StandardMode.MISSION, "Mission", 3),
        (Mode.HOLD, StandardMode.NON_STANDARD, "Hold", 4),
        (Mode.RTL, StandardMode.SAFE_RECOVERY, "Return", 5),
        (Mode.OFFBOARD, StandardMode.NON_STANDARD, "Offboard", 14),
        (Mode.TAKEOFF, StandardMode.TAKEOFF, "Takeoff", 17),
        (Mode.LAND, StandardMode.LAND, "Land", 18),
    ],
)
def test_px4s_mapping_for_a_multicopter(mode, standard, name, nav_state):
    assert mode.standard_mode is standard
    assert (mode.px4.name, mode.px4.nav_state) == (name, nav_state)
    assert mode.px4.advanced and mode.px4.user_selectable  # PX4: only Altitude and Position are not advanced


def test_px4_manual_class_modes_are_the_only_ones_not_advanced_and_termination_is_not_selectable():
    basic = {p.name for p in PX4_MODES.values() if not p.advanced}
    assert basic == {"Altitude", "Position"}
    assert [p.name for p in PX4_MODES.values() if not p.user_selectable] == ["Termination"]
    assert PX4_MODES[(MAIN_TERMINATION, 0)].nav_state == 13


def test_standard_modes_map_back_to_the_mode_that_reports_them():
    reported = [mode for mode in Mode if mode.standard_mode != StandardMode.NON_STANDARD]
    assert len({mode.standard_mode for mode in reported}) == len(reported)  # one mode per standard mode
    for mode in reported:
        assert Mode.from_standard_mode(mode.standard_mode) is mode
        assert Mode.from_standard_mode(int(mode.standard_mode)) is mode
    assert Mode.from_standard_mode(StandardMode.NON_STANDARD) is None
    assert Mode.from_standard_mode(StandardMode.CRUISE) is None  # fixed-wing only (PX4: POSCTL on a plane)
    assert Mode.from_standard_mode(200) is None
