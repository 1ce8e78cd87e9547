"""Mission files: round trips in every format, and bad files refused with file, line and reason."""

import pytest

from autopilot.common.geo import DEFAULT_HOME, GeoPoint, geodetic_to_ned
from gcs import missionfile as mf

m = mf.m


def _paper(tmp_path):
    f = tmp_path / "paper.txt"
    f.write_text("# the paper's waypoints, ENU\n0, 0, 1, 0.5236\n5 0 1 0.5236\n5, 5, 1, 0\n")
    return f


def test_local_rows_become_global_relative_items(tmp_path):
    items = mf.load(_paper(tmp_path), DEFAULT_HOME)
    assert [it.frame for it in items] == [m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT] * 3
    n, e, _ = geodetic_to_ned(DEFAULT_HOME, GeoPoint(items[1].x * 1e-7, items[1].y * 1e-7, DEFAULT_HOME.alt))
    assert (n, e) == pytest.approx((0.0, 5.0), abs=0.02) and items[1].z == 1.0
    assert items[0].param4 == pytest.approx(60.0, abs=0.01)  # heading 30° from east = NED yaw 60°


@pytest.mark.parametrize("fmt", ["wpl", "plan"])
def test_round_trip(tmp_path, fmt):
    items = mf.load(_paper(tmp_path), DEFAULT_HOME)
    out = tmp_path / f"m.{fmt}"
    (mf.save_wpl if fmt == "wpl" else mf.save_plan)(out, items, DEFAULT_HOME)
    assert mf.detect(out) == fmt
    back = mf.load(out)
    assert len(back) == len(items)
    tol = 10 if fmt == "wpl" else 0  # pymavlink's WPL writer keeps 6 decimals of a degree (11 cm)
    for a, b in zip(items, back):
        assert (a.frame, a.command) == (b.frame, b.command)
        assert abs(a.x - b.x) <= tol and abs(a.y - b.y) <= tol
        assert b.z == pytest.approx(a.z) and b.param4 == pytest.approx(a.param4, abs=1e-6)


def test_wpl_home_row_is_dropped(tmp_path):
    f = tmp_path / "m.txt"
    f.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"
                 "1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\t8.5457\t2.0\t1\n")
    items = mf.load(f)
    assert len(items) == 1 and items[0].seq == 0 and items[0].frame == 3


@pytest.mark.parametrize("text, where, reason", [
    ("QGC WPL 110\n0 1 0 16 0 0 0 0 47 8 488 1\n1 0 3 16 0 0\n", ":3:", "expected 12 values"),
    ("QGC WPL 110\n0 1 0 16 0 0 0 0 47 8 488 1\n1 0 3 16 0 x 0 0 47 8 2 1\n", ":3:", "not a number"),
    ('{"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem"}]}}', "mission.items[0]", "SimpleItem"),
    ('{"fileType": "Plan", "mission": {"items": [{"type": "SimpleItem", "params": [1]}]}}', "items[0]", "7 numbers"),
    ('{"fileType": "Plan",\n "mission": [}', ":2:", "not valid JSON"),
    ("1, 2, 3\n", ":1:", "expected 4 values"),
    ("1, 2, x, 0\n", ":1:", "not a number"),
])  # fmt: skip
def test_bad_files(tmp_path, text, where, reason):
    f = tmp_path / "bad"
    f.write_text(text)
    with pytest.raises(mf.MissionFileError) as exc:
        mf.load(f, DEFAULT_HOME)
    assert where in str(exc.value) and reason in str(exc.value) and str(f) in str(exc.value)


def test_missing_file_and_missing_home(tmp_path):
    with pytest.raises(mf.MissionFileError, match="cannot read"):
        mf.load(tmp_path / "nope.txt")
    with pytest.raises(mf.MissionFileError, match="home"):
        mf.load(_paper(tmp_path))


def test_the_paper_mission_ships_with_the_package():
    from autopilot.common.scenario_file import PAPER_WAYPOINTS

    items = mf.load("paper", DEFAULT_HOME)
    assert len(items) == len(PAPER_WAYPOINTS) == 3
    assert items[2].z == 1.0 and items[2].param4 == pytest.approx(90.0)
