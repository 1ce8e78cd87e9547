"""Geofence and rally files for the ground station: the plain-text areas file and a .plan's geoFence and
rallyPoints become the items PX4 stores (checked by the vehicle's own validators), round trips, and bad input
refused with file, line or key, and the reason."""

import json

import pytest

from autopilot.common import fence as fe
from autopilot.common.geo import DEFAULT_HOME
from gcs import fencefile as ff
from gcs import missionfile as mf
from tests.support.plans import qgc_plan

m = ff.m
AREAS = """# a field with a no-fly box and two rally points
polygon inclusion 47.39820 8.54530  47.39820 8.54590  47.39730 8.54590  47.39730 8.54530
polygon exclusion 47.39770 8.54555  47.39775 8.54565  47.39765 8.54565   # a triangle
circle inclusion 47.397742 8.545594 120
return 47.397742 8.545594 10
rally 47.39800 8.54600 15
rally 47.39750 8.54550 12.5
"""


def _vehicle_accepts(fence, rally):
    assert all(fe.validate_fence_item(it) == m.MAV_MISSION_ACCEPTED for it in fence)
    assert fe.validate_fence(fence) == (m.MAV_MISSION_ACCEPTED, "")
    assert all(fe.validate_rally_item(it) == m.MAV_MISSION_ACCEPTED for it in rally)


def test_an_areas_file_becomes_px4_fence_and_rally_items(tmp_path):
    f = tmp_path / "field.txt"
    f.write_text(AREAS)
    assert mf.detect(f) == "areas" and mf.load(f) == []  # no mission in it
    fr = mf.load_fence_rally(f)
    assert [it.command for it in fr.fence] == [5001] * 4 + [5002] * 3 + [5003, 5000]
    assert [it.seq for it in fr.fence] == list(range(9)) and fr.fence[0].param1 == 4 and fr.fence[4].param1 == 3
    assert fr.fence[7].param1 == 120 and fr.fence[0].x == 473982000 and fr.fence[0].y == 85453000
    assert [(it.command, it.z, it.mission_type) for it in fr.rally] == [(5100, 15.0, 2), (5100, 12.5, 2)]
    _vehicle_accepts(fr.fence, fr.rally)
    g = fe.build_fence(fr.fence, DEFAULT_HOME)
    assert fe.inside(g, (0.0, 0.0)) and fe.inside(g, (30.0, 0.0))  # in the field (or the circle)
    assert not fe.inside(g, (-4.66, 1.7)) and not fe.inside(g, (200.0, 0.0))  # in the triangle; beyond both


def test_only_the_kinds_a_file_mentions_are_replaced(tmp_path):
    f = tmp_path / "rally.txt"
    f.write_text("rally 47.398 8.546 15\n")
    fr = mf.load_fence_rally(f)
    assert fr.fence is None and len(fr.rally) == 1
    wpl = tmp_path / "m.wpl"
    mf.save_wpl(wpl, [], DEFAULT_HOME)
    assert mf.load_fence_rally(wpl).fence is None and mf.load_fence_rally(wpl).rally is None


def test_areas_round_trip_and_plan_round_trip(tmp_path):
    src = tmp_path / "field.txt"
    src.write_text(AREAS)
    fr = mf.load_fence_rally(src)
    out = tmp_path / "back.txt"
    ff.save_areas(out, fr.fence, fr.rally)
    again = mf.load_fence_rally(out)
    assert again.fence == fr.fence and again.rally == fr.rally
    plan = tmp_path / "all.plan"
    mf.save_plan(plan, [], DEFAULT_HOME, fr.fence, fr.rally)
    doc = json.loads(plan.read_text())
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [True, False]
    assert doc["geoFence"]["circles"][0]["circle"]["radius"] == 120 and len(doc["rallyPoints"]["points"]) == 2
    back = mf.load_fence_rally(plan)
    assert back.fence == fr.fence and back.rally == fr.rally


def test_a_qgc_plan_carries_fence_and_rally_beside_its_mission(tmp_path):
    doc = qgc_plan([[47.3985, 8.5450], [47.3985, 8.5462], [47.3970, 8.5462]], [[47.3979, 8.5457, 20]])
    f = tmp_path / "qgc.plan"
    f.write_text(json.dumps(doc))
    assert len(mf.load(f)) == 1
    fr = mf.load_fence_rally(f)
    assert [it.command for it in fr.fence] == [5001, 5001, 5001, 5004] and fr.fence[3].param1 == 5
    assert len(fr.rally) == 1 and fr.rally[0].z == 20
    _vehicle_accepts(fr.fence, fr.rally)


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        ("polygon inclusion 47.1 8.1 47.2 8.2\n", "1", "3 or more vertices, not 2"),
        ("rally 47.1 8.1 5\npolygon inside 47.1 8.1 47.2 8.2 47.3 8.1\n", "2", "inclusion or exclusion"),
        ("polygon exclusion 47.1 8.1 47.2 8.2 47.3\n", "1", "not lat lon pairs"),
        ("circle inclusion 47.1 8.1 0\n", "1", "radius 0 m is not a positive number"),
        ("circle inclusion 47.1 8.1\n", "1", "lat lon radius"),
        ("rally 95 8.1 10\n", "1", "latitude 95"),
        ("# c\n\nrally 47.1 8.1 ten\n", "3", "not a number"),
        ("return 47.1 8.1 nan\n", "1", "altitude nan"),
        ("rally 47.1 8.1 10\nwaypoint 47.1 8.1 10\n", "2", "unknown line 'waypoint'"),
    ],
)
def test_bad_areas_lines_are_refused_with_their_line(tmp_path, text, line, reason):
    f = tmp_path / "bad.txt"
    f.write_text(text)
    with pytest.raises(mf.MissionFileError) as e:
        mf.load_fence_rally(f)
    assert e.value.where == line and reason in e.value.reason and str(f) in str(e.value)


@pytest.mark.parametrize(
    ("fence", "rally", "where", "reason"),
    [
        (
            {"polygons": [{"inclusion": True, "polygon": [[47.1, 8.1], [47.2, 8.2]]}]},
            None,
            "geoFence.polygons[0]",
            "3 or more",
        ),
        (
            {"circles": [{"inclusion": True, "circle": {"center": [47.1, 8.1], "radius": -1}}]},
            None,
            "geoFence.circles[0]",
            "radius -1",
        ),
        ({"circles": [{"inclusion": True, "circle": {"radius": 5}}]}, None, "geoFence.circles[0]", "bad area"),
        (None, {"points": [[47.1, 8.1]]}, "rallyPoints.points[0]", "[lat, lon, altitude]"),
        (None, {"points": [[47.1, 200, 5]]}, "rallyPoints.points[0]", "longitude 200"),
    ],
)
def test_bad_plan_areas_are_refused_with_their_key(tmp_path, fence, rally, where, reason):
    doc = {"fileType": "Plan", "mission": {"items": []}}
    if fence is not None:
        doc["geoFence"] = fence
    if rally is not None:
        doc["rallyPoints"] = rally
    f = tmp_path / "bad.plan"
    f.write_text(json.dumps(doc))
    with pytest.raises(mf.MissionFileError) as e:
        mf.load_fence_rally(f)
    assert e.value.where == where and reason in e.value.reason
