"""The failsafes decided in one place (autopilot/failsafe.py): one mapper per *_ACT parameter, one action per
step (the most severe asked for), the link losses the MAVLink services only report, and parameters read from the
configuration in force (a set takes effect on the next step, with nothing copied)."""

from dataclasses import replace

import pytest

from autopilot.common.modes import LandedState, Mode
from autopilot.failsafe import (
    TERMINATE,
    Failsafes,
    Link,
    VehicleView,
    from_gf_action,
    from_low_bat_act,
    from_nav_dll_or_rcl_act,
)
from autopilot.flight_controller import FlightControllerConfig
from autopilot.geofence import GF_HOLD, GF_LAND, GF_NONE, GF_RETURN, GF_TERMINATE, GF_WARN


class Config:
    """A settable configuration, read by the failsafes through a callable as the flight controller's is."""

    def __init__(self) -> None:
        self.value = FlightControllerConfig()

    def __call__(self) -> FlightControllerConfig:
        return self.value


def _flying(mode=Mode.MISSION, **kw) -> VehicleView:
    base = VehicleView(1.0, True, True, mode, True, 1.0, 0.0, 0.0, landed=LandedState.IN_AIR, flying=True)
    return base._replace(**kw)


def test_each_act_parameter_has_one_mapper_with_px4s_numbering():
    assert [from_nav_dll_or_rcl_act(v) for v in range(4)] == [None, Mode.HOLD, Mode.RTL, Mode.LAND]
    got = [from_gf_action(v) for v in (GF_NONE, GF_WARN, GF_HOLD, GF_RETURN, GF_TERMINATE, GF_LAND)]
    assert got == [None, None, Mode.HOLD, Mode.RTL, TERMINATE, Mode.LAND]
    assert [from_low_bat_act(0, level) for level in (1, 2, 3)] == [None, None, None]
    assert [from_low_bat_act(2, level) for level in (1, 2, 3)] == [None, Mode.LAND, Mode.LAND]
    assert [from_low_bat_act(3, level) for level in (1, 2, 3)] == [None, Mode.RTL, Mode.LAND]


def test_one_action_per_step_the_most_severe():
    cfg = Config()
    fs = Failsafes(cfg)
    # emergency battery (land) and a data-link loss (RTL) on the same step: land wins, both are reported
    d = fs.update(_flying(battery_remaining=0.01, silence=((Link.GCS, 60.0),)))
    assert d.action is Mode.LAND
    texts = [r.text for r in d.reports]
    assert any("Emergency battery" in t for t in texts) and any("ground station lost" in t for t in texts)


def test_data_link_loss_waits_for_the_first_heartbeat_and_reacts_once():
    fs = Failsafes(Config())
    assert fs.update(_flying(silence=((Link.GCS, None),))).action is None  # nobody ever connected
    assert fs.update(_flying(silence=((Link.GCS, 9.0),))).action is None
    assert fs.update(_flying(silence=((Link.GCS, 10.5),))).action is Mode.RTL
    assert fs.update(_flying(silence=((Link.GCS, 11.0),))).reports == ()  # once
    d = fs.update(_flying(silence=((Link.GCS, 0.1),)))
    assert [r.text for r in d.reports] == ["ground station link regained"] and d.action is None


def test_offboard_loss_drops_the_target_and_holds_only_in_offboard():
    fs = Failsafes(Config())
    d = fs.update(_flying(Mode.OFFBOARD, silence=((Link.OFFBOARD, 1.5),)))
    assert d.offboard_lost and d.action is Mode.HOLD
    fs = Failsafes(Config())
    d = fs.update(_flying(Mode.HOLD, silence=((Link.OFFBOARD, 1.5),)))
    assert d.offboard_lost and d.action is None and d.reports == ()


@pytest.mark.parametrize(("act", "mode"), [(1, Mode.HOLD), (2, Mode.RTL), (3, Mode.LAND)])
def test_manual_control_loss_follows_nav_rcl_act_unless_armed_without_sticks(act, mode):
    cfg = Config()
    cfg.value = replace(cfg.value, commander=replace(cfg.value.commander, rc_loss_action=act))
    fs = Failsafes(cfg)
    fs.reset(manual_present=True)
    d = fs.update(_flying(Mode.POSCTL, manual_lost=True))
    assert d.action is mode and "manual control lost" in d.reports[0].text
    fs.reset(manual_present=False)  # armed without sticks: their loss is no failsafe
    assert fs.update(_flying(Mode.POSCTL, manual_lost=True)).action is None


def test_a_parameter_set_takes_effect_on_the_next_step_with_nothing_pushed():
    cfg = Config()
    fs = Failsafes(cfg)
    assert fs.update(_flying(silence=((Link.GCS, 20.0),))).action is Mode.RTL
    fs = Failsafes(cfg)
    cfg.value = replace(cfg.value, failsafe=replace(cfg.value.failsafe, gcs_loss_timeout=30.0, gcs_loss_action=3))
    assert fs.update(_flying(silence=((Link.GCS, 20.0),))).action is None  # the new COM_DL_LOSS_T
    assert fs.update(_flying(silence=((Link.GCS, 31.0),))).action is Mode.LAND  # the new NAV_DLL_ACT
