"""One arming-check table (autopilot/checks.py): what the vehicle reports as armable (SYS_STATUS's pre-arm bit,
MAVSDK's health.is_armable) is what arm() does, for every refusal reason."""

from dataclasses import replace

import pytest

from autopilot.checks import ARM_THROTTLE_CENTRE, ARM_THROTTLE_LOW, ARMING_CHECKS, VehicleFacts, arming_refusal
from autopilot.common.failures import parse
from autopilot.common.fence import Circle, Geofence
from autopilot.common.modes import LandedState, Mode
from autopilot.control.sticks import Sticks
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.geofence import GF_HOLD, GF_NONE, GeofenceParams
from autopilot.mavlink.snapshot import telemetry_from
from tests.support.harness import Harness

# an inclusion fence 10 m around a point 50 m north: home is outside it
AWAY = Geofence(circles=(Circle(True, (50.0, 0.0), 10.0),))
READY = VehicleFacts(LandedState.ON_GROUND, False, True, False, False, False)


def _reported_and_done(fc):
    """(the pre-arm bit as SYS_STATUS sends it, whether arm() arms, arm()'s text)."""
    armable = telemetry_from(fc, None).armable
    ok, why = fc.arm()
    return armable, ok, why


def _no_state():
    return FlightController(FlightControllerConfig())


def _sim_link_lost():
    h = Harness()
    h.fc.enter_failsafe("simulator link lost")
    return h.fc


def _sensor_failed():
    h = Harness()
    assert h.fc.inject_failure(parse("gps", "off"))[0]
    for f in h.fc.take_simulator_failures():  # what the simulator link carries to the plant
        h.sim.inject(f)
    h.run_until(lambda: h.fc.health.failed(), 10.0)
    return h.fc


def _outside_fence(action=GF_HOLD):
    h = Harness()
    h.fc.config = replace(h.fc.config, geofence=GeofenceParams(action=action))
    h.fc.load_geofence(AWAY)
    h.step(0.1)
    return h.fc


def _in_the_air():
    h = Harness()
    assert h.fc.arm()[0]
    h.fc.set_mode(h.fc.mode.TAKEOFF)
    h.run_until(lambda: h.altitude > 1.5, 20.0)
    assert h.fc.disarm(force=True)[0]  # motors off in the air: not on the ground, so no arming
    return h.fc


def _stabilized_throttle_up():
    h = Harness()
    h.fc.set_manual_control(Sticks(0.0, 0.0, -0.5, 0.0))  # a quarter throttle (MANUAL_CONTROL z 250)
    h.step(0.1)
    assert h.fc.set_mode(Mode.STABILIZED)[0]
    return h.fc


def _position_throttle_up():
    h = Harness()
    h.fc.set_manual_control(Sticks(0.0, 0.0, 0.3, 0.0))  # 65 % throttle
    h.step(0.1)
    assert h.fc.set_mode(Mode.POSCTL)[0]
    return h.fc


@pytest.mark.parametrize(
    ("vehicle", "reason"),
    [
        (_no_state, "no state estimate yet"),
        (_sim_link_lost, "simulator link lost"),
        (_sensor_failed, "GPS failure"),
        (_outside_fence, "vehicle outside geofence"),
        (_in_the_air, "not on the ground"),
        (_stabilized_throttle_up, "high throttle"),  # PX4: "Arming denied: high throttle"
        (_position_throttle_up, "throttle above center"),
    ],
)
def test_every_refusal_reason_clears_the_reported_prearm_bit(vehicle, reason):
    armable, ok, why = _reported_and_done(vehicle())
    assert armable is ok is False
    assert why == f"arming refused: {reason}"


def test_a_ready_vehicle_reports_armable_and_arms():
    armable, ok, why = _reported_and_done(Harness().fc)
    assert armable is ok is True and why == "armed"


def test_inclusion_fence_leaving_home_outside_with_gf_action_hold_is_not_armable():
    """MAVSDK's is_armable said True here while arm() refused ("vehicle outside geofence")."""
    fc = _outside_fence(GF_HOLD)
    assert telemetry_from(fc, None).armable is False
    assert fc.arm() == (False, "arming refused: vehicle outside geofence")


def test_the_same_fence_with_gf_action_none_is_armable_and_arms():
    fc = _outside_fence(GF_NONE)
    assert telemetry_from(fc, None).armable is True and fc.arm()[0]


def test_each_check_refuses_alone_and_force_overrides_all_but_the_state():
    assert arming_refusal(READY) is None
    failing = [
        READY._replace(has_state=False),
        READY._replace(failsafe="simulator link lost"),
        READY._replace(failed_sensor="GPS"),
        READY._replace(fence_breach="Geofence violated"),
        READY._replace(landed=LandedState.IN_AIR),
        READY._replace(throttle=-0.5, arm_throttle=ARM_THROTTLE_LOW),
    ]
    assert len(failing) == len(ARMING_CHECKS)  # one case per row of the table
    for facts, (check, forceable) in zip(failing, ARMING_CHECKS, strict=True):
        assert check(facts) is not None and arming_refusal(facts) == f"arming refused: {check(facts)}"
        assert (arming_refusal(facts, force=True) is None) is forceable


@pytest.mark.parametrize(
    ("need", "throttle", "refused"),
    [(ARM_THROTTLE_LOW, -0.81, False), (ARM_THROTTLE_LOW, -0.8, True), (ARM_THROTTLE_CENTRE, 0.2, False),
     (ARM_THROTTLE_CENTRE, 0.21, True), (ARM_THROTTLE_LOW, None, False), ("", 1.0, False)],
)  # fmt: skip
def test_the_throttle_check_uses_px4s_thresholds_and_skips_a_lost_signal(need, throttle, refused):
    facts = READY._replace(throttle=throttle, arm_throttle=need)
    assert (arming_refusal(facts) is not None) is refused
