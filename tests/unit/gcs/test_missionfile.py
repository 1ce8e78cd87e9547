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
    f.write_text(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"
        "1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\t8.5457\t2.0\t1\n"
    )
    items = mf.load(f)
    assert len(items) == 1 and items[0].seq == 0 and items[0].frame == 3


@pytest.mark.parametrize(
    "text, where, reason",
    [
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 47 8 488 1\n1 0 3 16 0 0\n", ":3:", "expected 12 values"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 47 8 488 1\n1 0 3 16 0 x 0 0 47 8 2 1\n", ":3:", "not a number"),
        ('{"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem"}]}}', "mission.items[0]", "SimpleItem"),
        (
            '{"fileType": "Plan", "mission": {"items": [{"type": "SimpleItem", "params": [1]}]}}',
            "items[0]",
            "7 numbers",
        ),
        ('{"fileType": "Plan",\n "mission": [}', ":2:", "not valid JSON"),
        ("1, 2, 3\n", ":1:", "expected 4 values"),
        ("1, 2, x, 0\n", ":1:", "not a number"),
    ],
)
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


# --- positions that are not positions: refused with file, line (or item) and reason ------------------------------

_HOME_ROW = "0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"


def _wpl(*rows: str) -> str:
    return "QGC WPL 110\n" + _HOME_ROW + "".join(r + "\n" for r in rows)


def _plan(*items: tuple[int, int, list]) -> str:
    import json

    return json.dumps(
        {
            "fileType": "Plan",
            "mission": {
                "items": [
                    {"type": "SimpleItem", "frame": frame, "command": command, "params": params}
                    for frame, command, params in items
                ]
            },
        }
    )


@pytest.mark.parametrize(
    "row, reason",
    [
        ("1\t0\t3\t16\t0\t0.5\t0\t0\tnan\t8.5457\t2.0\t1", "latitude nan"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\tnan\t2.0\t1", "longitude nan"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t91.0\t8.5457\t2.0\t1", "latitude 91"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t-90.5\t8.5457\t2.0\t1", "latitude -90.5"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\t180.5\t2.0\t1", "longitude 180.5"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\tinf\t2.0\t1", "longitude inf"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\t8.5457\tnan\t1", "altitude nan"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\t8.5457\t-inf\t1", "altitude -inf"),
        ("1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\t8.5457\t1e9\t1", "altitude 1e+09"),
        ("1\t0\t3\t22\t0\t0\t0\tnan\tnan\t8.5457\t3.0\t1", "latitude nan"),  # TAKEOFF
        ("1\t0\t3\t19\t5\t0\t0\tnan\t47.3978\t8.5457\tnan\t1", "altitude nan"),  # LOITER_TIME
        ("1\t0\t3\t17\t0\t0\t0\tnan\t95\t8.5457\t3\t1", "latitude 95"),  # LOITER_UNLIM
        ("1\t0\t3\t21\t0\t0\t0\tnan\tnan\t8.5457\t0\t1", "latitude nan"),  # LAND: only both NaN mean "here"
        ("1\t0\t1\t16\t0\t0.5\t0\t0\tnan\t2.0\t-3.0\t1", "x nan"),  # LOCAL_NED metres
        ("1\t0\t1\t16\t0\t0.5\t0\t0\t1.0\t1e7\t-3.0\t1", "y 1e+07"),
    ],
)
def test_wpl_row_with_a_bad_position_is_refused_with_its_line(tmp_path, row, reason):
    f = tmp_path / "bad.txt"
    f.write_text(_wpl("1\t0\t3\t16\t0\t0.5\t0\t0\t47.3978\t8.5457\t2.0\t1", "# a comment", row))
    with pytest.raises(mf.MissionFileError) as exc:
        mf.load(f)
    assert exc.value.path == str(f) and exc.value.where == "5"
    assert str(exc.value).startswith(f"{f}:5: ") and reason in exc.value.reason


def test_positions_that_mean_here_or_are_no_position_stay_accepted(tmp_path):
    f = tmp_path / "ok.txt"
    f.write_text(
        _wpl(
            "1\t0\t3\t16\t0\t0.5\t0\tnan\t0\t0\t2.0\t1",  # WAYPOINT 0/0: "here" (PX4)
            "2\t0\t3\t178\t1\t3\t-1\t0\tnan\tnan\tnan\t1",  # DO_CHANGE_SPEED: x/y/z are no position
            "3\t0\t3\t20\t0\t0\t0\t0\tnan\tnan\tnan\t1",  # RTL
            "4\t0\t3\t21\t0\t0\t0\tnan\tnan\tnan\tnan\t1",  # LAND with NaN position: here (common/mission.py)
        )
    )
    items = mf.load(f)
    assert [it.command for it in items] == [16, 178, 20, 21]
    assert (items[3].x, items[3].y) == (0, 0)  # 0/0, "here" on the vehicle
    assert [mf.load(f"{n}") for n in mf.builtin_names() if mf.detect_name(n) == "wpl"]  # the shipped ones load


def test_a_nan_latitude_is_never_read_as_the_equator(tmp_path):
    f = tmp_path / "bad.txt"
    f.write_text(_wpl("1\t0\t3\t16\t0\t0.5\t0\t0\tnan\t8.5457\t2.0\t1"))
    with pytest.raises(mf.MissionFileError, match=r":3: .*latitude nan"):
        mf.load(f)


@pytest.mark.parametrize(
    "items, where, reason",
    [
        ([(3, 16, [0, 0.5, 0, None, None, 8.5, 2.0])], "mission.items[0]", "latitude nan"),
        (
            [(3, 16, [0, 0.5, 0, None, 47.4, 8.5, 2.0]), (3, 16, [0, 0.5, 0, None, 47.4, -200, 2.0])],
            "mission.items[1]",
            "longitude -200",
        ),
        ([(3, 22, [0, 0, 0, None, 47.4, 8.5, None])], "mission.items[0]", "altitude nan"),
        ([(3, 16, [0, 0.5, 0, None, 47.4, 8.5, 5e5])], "mission.items[0]", "altitude 500000"),
        ([(3, 16, [0, 0.5, 0, None, 120, 8.5, 2])], "mission.items[0]", "latitude 120"),
    ],
)
def test_plan_item_with_a_bad_position_is_refused(tmp_path, items, where, reason):
    f = tmp_path / "bad.plan"
    f.write_text(_plan(*items))
    with pytest.raises(mf.MissionFileError) as exc:
        mf.load(f)
    assert exc.value.where == where and reason in exc.value.reason and str(f) in str(exc.value)


def test_plan_land_here_is_accepted(tmp_path):
    f = tmp_path / "ok.plan"
    f.write_text(_plan((3, 16, [0, 0.5, 0, None, 47.4, 8.5, 2.0]), (3, 21, [0, 0, 0, None, None, None, None])))
    assert [it.command for it in mf.load(f)] == [16, 21]


@pytest.mark.parametrize(
    "text, line, reason",
    [
        ("0, 0, 1, 0\n# far\n\n1e9, 0, 1, 0\n", "4", "x 1e+09"),
        ("0, 0, 1, 0\n0, -3e6, 1, 0\n", "2", "y -3e+06"),
        ("0, 0, 1, 0\n0, 0, 2e5, 0 # up\n", "2", "altitude 200000"),
    ],
)
def test_local_rows_with_an_absurd_position_are_refused_with_their_line(tmp_path, text, line, reason):
    f = tmp_path / "bad.txt"
    f.write_text(text)
    with pytest.raises(mf.MissionFileError) as exc:
        mf.load(f, DEFAULT_HOME)
    assert exc.value.where == line and reason in exc.value.reason and str(f) in str(exc.value)


def test_cli_upload_of_a_bad_file_fails_before_looking_for_a_vehicle(tmp_path):
    """No vehicle listens on the URL: the file error (exit 2, file:line) comes first, at once."""
    import time

    from autopilot.common.exitcodes import ExitCode
    from tests.support.procs import gcs, udp_port

    f = tmp_path / "BAD.txt"
    f.write_text(_wpl("1\t0\t3\t16\t0\t0.5\t0\t0\tnan\t8.5457\t2.0\t1"))
    t0 = time.monotonic()
    r = gcs("--url", f"udpin:127.0.0.1:{udp_port()}", "--timeout", "20", "mission", "upload", str(f), timeout=60)
    out = r.stdout + r.stderr
    assert r.returncode == ExitCode.USAGE, out
    assert f"{f.name}:3:" in out.replace("\n", "") and "latitude nan" in out
    assert time.monotonic() - t0 < 15  # never waited for the 20 s heartbeat timeout
