"""The px4 profile in-process on the real plant (docs/px4-compatibility.md §10): what it changes in the
configuration, the landing descent profile, RTL's descent to RTL_DESCEND_ALT and its delay, COM_DISARM_PRFLT,
MPC_YAW_MODE and NAV_ACC_RAD; its parameters over the parameter table, refused in the paper profile."""

import math
from dataclasses import replace

import pytest

from autopilot import config
from autopilot.common.geo import DEFAULT_HOME
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import MissionItem
from autopilot.common.modes import Mode
from autopilot.control import envelope
from autopilot.control.asmc import AsmcParams
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.mission import to_waypoints
from autopilot.params import ParamError, ParamStore
from sim import runner, scenario
from tests.support.harness import Harness


class Px4(Harness):
    """The commander harness with the px4 profile applied to the scenario's configuration."""

    def __init__(self, duration: float = 200.0, **env) -> None:
        def px4(cfg):
            cfg = config.apply_profile(cfg, {}, "px4")
            return replace(cfg, envelope=replace(cfg.envelope, **env))

        super().__init__(duration=duration, configure=px4)

    def climb_to(self, altitude: float) -> None:
        self.fc.set_takeoff_altitude(altitude)
        assert self.fc.arm()[0] and self.fc.set_mode(Mode.TAKEOFF)[0]
        self.run_until(lambda: self.fc.mode is Mode.HOLD, 120.0)


def test_profiles_are_one_definition_each():
    sc = scenario.paper()
    base = runner.flight_controller_config(sc)
    assert config.apply_profile(base, {}, "paper") is base  # the paper's flight, untouched
    px4 = config.apply_profile(base, {}, "px4")
    assert px4.envelope == envelope.EnvelopeParams() and px4.feedback == "estimated"
    assert px4.asmc == AsmcParams() and px4.position.max_horizontal_speed == envelope.XY_CRUISE
    assert px4.commander.rtl_altitude == envelope.RTL_RETURN_ALT
    # a scenario's own [asmc] table and feedback stay
    named = config.apply_profile(base, {"asmc": {}, "feedback": "truth"}, "px4")
    assert named.asmc == base.asmc and named.feedback == "truth"
    with pytest.raises(ValueError, match="profile"):
        config.apply_profile(base, {}, "ardupilot")


def test_landing_descends_on_pxs_profile_not_at_land_speed():
    h = Px4()
    h.climb_to(20.0)
    h.step(5.0)  # the velocity integral's take-off transient settles (0.54 m/s² at HOLD, 0.05 after 5 s)
    assert h.fc.set_mode(Mode.LAND)[0]
    rates = []  # (height, descent rate) once settled
    t0 = h.fc.time
    while h.fc.armed and h.fc.time - t0 < 90:
        h.step(0.1)
        if h.fc.time - t0 > 2.0 and h.altitude > 0.3:
            rates.append((h.altitude, h.sim.state.velocity[2]))
    took = h.fc.time - t0
    fast = [v for a, v in rates if a > 11.0]
    slow = [v for a, v in rates if 1.0 < a < 4.5]
    assert max(fast) == pytest.approx(1.5, abs=0.1) and min(fast) > 1.3, "MPC_Z_V_AUTO_DN above MPC_LAND_ALT1"
    assert max(slow) == pytest.approx(0.7, abs=0.08), "MPC_LAND_SPEED below MPC_LAND_ALT2"
    assert "disarmed after landing" in h.events
    assert took < 20.0 / 0.7, f"20 m in {took:.1f} s"


def test_rtl_descends_to_rtl_descend_alt_waits_then_lands():
    h = Px4(rtl_land_delay=3.0)
    h.climb_to(15.0)
    h.fc.reposition((20.0, 0.0, -15.0), math.nan)
    h.run_until(lambda: math.dist(h.sim.state.position, (20.0, 0.0, -15.0)) < 0.3, 60.0)
    assert h.fc.set_mode(Mode.RTL)[0]
    h.run_until(lambda: math.hypot(*h.sim.state.position[:2]) < 0.3 and h.altitude < 10.2, 60.0)
    assert h.fc.mode is Mode.RTL  # holding at RTL_DESCEND_ALT for RTL_LAND_DELAY
    waited = h.run_until(lambda: h.fc.mode is Mode.LAND, 10.0)
    assert 2.0 < waited <= 3.5 and abs(h.altitude - 10.0) < 0.3
    h.run_until(lambda: not h.fc.armed, 60.0)


def test_rtl_land_delay_minus_one_hovers_at_the_descend_altitude():
    h = Px4(rtl_land_delay=-1.0, rtl_descend_alt=8.0)
    h.climb_to(12.0)
    assert h.fc.set_mode(Mode.RTL)[0]
    h.step(30.0)
    assert h.fc.mode is Mode.RTL and h.altitude == pytest.approx(8.0, abs=0.2)


def test_preflight_disarm_after_com_disarm_prflt_only_without_take_off():
    h = Px4(disarm_preflight=3.0)
    assert h.fc.arm()[0]
    h.step(2.9)
    assert h.fc.armed
    h.step(0.2)
    assert not h.fc.armed and "disarmed: no take-off (COM_DISARM_PRFLT)" in h.events
    h2 = Px4(disarm_preflight=3.0)
    h2.climb_to(3.0)
    h2.step(5.0)
    assert h2.fc.armed  # flying: the pre-flight timeout no longer applies
    off = Px4(disarm_preflight=-1.0)
    assert off.fc.arm()[0]
    off.step(15.0)
    assert off.fc.armed


@pytest.mark.parametrize(("mode", "heading"), [(0, 0.0), (1, math.pi), (2, 0.0)])
def test_mpc_yaw_mode_faces_the_waypoint_or_home(mode, heading):
    """A waypoint 30 m north of a vehicle 10 m north of home: mode 0 faces it (north), 1 faces home (south), 2 away
    from home (north)."""
    h = Px4(yaw_mode=mode)
    h.climb_to(5.0)
    h.fc.reposition((10.0, 0.0, -5.0), math.nan)
    h.run_until(lambda: math.dist(h.sim.state.position, (10.0, 0.0, -5.0)) < 0.3, 60.0)
    item = MissionItem(0, m.MAV_FRAME_LOCAL_NED, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, math.nan, 400000, 0, -5.0)
    h.fc.load_mission(to_waypoints([item], DEFAULT_HOME, h.fc.position(), h.fc.acceptance_radius))
    assert h.fc.set_mode(Mode.MISSION)[0]
    h.step(6.0)
    assert abs(math.remainder(h.fc.commander.task.yaw - heading, 2 * math.pi)) < 0.05


def test_nav_acc_rad_is_the_radius_of_items_without_one():
    fc = FlightController(config.apply_profile(FlightControllerConfig(), {}, "px4"))
    item = MissionItem(0, m.MAV_FRAME_LOCAL_NED, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, math.nan, 10000, 0, -5.0)
    assert to_waypoints([item], DEFAULT_HOME, (0, 0, 0), fc.acceptance_radius)[0].acceptance_radius == 2.0
    own = item._replace(param2=0.7)
    assert to_waypoints([own], DEFAULT_HOME, (0, 0, 0), fc.acceptance_radius)[0].acceptance_radius == 0.7
    assert FlightController(FlightControllerConfig()).acceptance_radius == 0.5  # the paper's


def test_envelope_parameters_take_effect_and_are_refused_in_the_paper_profile():
    s = ParamStore(FlightController(config.apply_profile(FlightControllerConfig(), {}, "px4")))
    assert s.value(s.index["MPC_TILTMAX_AIR"]) == 45.0 and s.value(s.index["NAV_ACC_RAD"]) == 2.0
    assert s.value(s.index["MPC_XY_CRUISE"]) == 5.0 and s.value(s.index["RTL_RETURN_ALT"]) == 30.0
    s.set("MPC_TILTMAX_AIR", 30.0)
    s.set("MPC_YAW_MODE", 1)
    assert s.fc.config.envelope is not None and s.fc.config.envelope.tilt_max_deg == 30.0
    assert s.fc.config.envelope.yaw_mode == 1
    with pytest.raises(ParamError, match="ALT2"):
        s.set("MPC_LAND_ALT2", 20.0)  # above MPC_LAND_ALT1: refused, the old value stays
    assert s.fc.config.envelope.land_alt2 == 5.0
    paper = ParamStore(FlightController(FlightControllerConfig()))
    assert paper.value(paper.index["MPC_TKO_SPEED"]) == 1.5  # PX4's value is shown
    with pytest.raises(ParamError, match="paper profile"):
        paper.set("MPC_TKO_SPEED", 2.0)
    paper.set("MPC_TILTMAX_AIR", 30.0)  # shared with the stick modes, which every profile flies
    assert paper.fc.commander.p.sticks.tilt_max_air == 30.0 and paper.fc.config.envelope is None
