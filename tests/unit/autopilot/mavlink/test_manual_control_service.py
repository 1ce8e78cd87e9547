"""MANUAL_CONTROL service in-process, through the port only: PX4's scaling, the target filter, refusals."""

from types import SimpleNamespace

import pytest

from autopilot.control.sticks import Sticks
from autopilot.mavlink.manual_control_service import ManualControlService
from tests.support.mavlink_fakes import Client, FakeVehicle, Rig

GCS = Client()


def _mc(x=0, y=0, z=500, r=0, target=1):
    return GCS.msg("manual_control", target, x, y, z, r, 0)


def test_px4_scaling_of_the_four_axes():
    rig = Rig()
    svc = ManualControlService(rig.port)
    svc.handle(rig.link, _mc(1000, -500, 500, 250))
    svc.handle(rig.link, _mc(0, 0, 0, -1000))
    svc.handle(rig.link, _mc(0, 0, 1000, 0))
    assert rig.vehicle.sticks[0] == Sticks(1.0, -0.5, 0.0, 0.25)  # z 500 is the centre
    assert rig.vehicle.sticks[1] == Sticks(0.0, 0.0, -1.0, -1.0)
    assert rig.vehicle.sticks[2].throttle == pytest.approx(1.0)
    assert svc.latest == rig.vehicle.sticks[2]
    assert not rig.texts


def test_only_this_vehicle_or_broadcast():
    rig = Rig()
    svc = ManualControlService(rig.port)
    svc.handle(rig.link, _mc(100, target=2))
    assert rig.vehicle.sticks == [] and svc.latest is None
    svc.handle(rig.link, _mc(100, target=0))
    assert rig.vehicle.sticks == [Sticks(0.1, 0.0, 0.0, 0.0)]


@pytest.mark.parametrize(
    "fields, word",
    [
        ((1001, 0, 500, 0), "x=1001"),
        ((0, -1001, 500, 0), "y=-1001"),
        ((0, 0, -1, 0), "z=-1"),
        ((0, 0, 1001, 0), "z=1001"),
        ((0, 0, 500, 32767), "r=32767"),
    ],
)
def test_out_of_range_is_refused_with_a_reason_once_and_the_old_input_kept(fields, word):
    rig = Rig()
    svc = ManualControlService(rig.port)
    svc.handle(rig.link, _mc(200))
    for _ in range(5):
        svc.handle(rig.link, _mc(*fields))
    assert rig.vehicle.sticks == [Sticks(0.2, 0.0, 0.0, 0.0)]  # stored state unchanged
    said = [t for t, _ in rig.texts]
    assert len(said) == 1 and word in said[0], said
    assert svc.refused == 5
    svc.handle(rig.link, _mc(300))  # a good one ends the bad run; the next bad one is reported again
    svc.handle(rig.link, _mc(*fields))
    assert len(rig.texts) == 2 and len(rig.vehicle.sticks) == 2


def test_non_finite_axis_is_refused():
    rig = Rig()
    svc = ManualControlService(rig.port)
    nan_x = SimpleNamespace(target=1, x=float("nan"), y=0, z=500, r=0, get_type=lambda: "MANUAL_CONTROL")
    svc.handle(rig.link, nan_x)
    assert rig.vehicle.sticks == [] and rig.said("not finite")


def test_refused_by_the_vehicle_com_rc_in_mode():
    rig = Rig(FakeVehicle(allow=False))
    svc = ManualControlService(rig.port)
    for _ in range(3):
        svc.handle(rig.link, _mc(100))
    assert svc.latest is None
    assert [t for t, _ in rig.texts] == ["manual control ignored: COM_RC_IN_MODE"]
