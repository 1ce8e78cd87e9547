"""The return path around the geofence (autopilot/common/fence_path.py): straight when clear, around an exclusion
polygon or circle by its corners, inside a concave inclusion polygon, every leg clear of the fence."""

import itertools
import math

import pytest

from autopilot.common.fence import Circle, Geofence, Polygon, inside
from autopilot.common.fence_path import MARGIN, fence_path, segment_clear

WALL = Polygon(False, ((20.0, -10.0), (20.0, 10.0), (30.0, 10.0), (30.0, -10.0)))  # 20..30 north, ±10 east


def _clear_all_along(fence, start, path, clearance):
    pts = [start, *path]
    return all(segment_clear(fence, a, b, clearance) for a, b in itertools.pairwise(pts))


def test_a_clear_line_is_flown_straight():
    assert fence_path(Geofence(), (50.0, 0.0), (0.0, 0.0)) == [(0.0, 0.0)]
    assert fence_path(Geofence(polygons=(WALL,)), (50.0, 40.0), (50.0, -40.0)) == [(50.0, -40.0)]


def test_the_return_goes_round_an_exclusion_polygon_by_its_nearer_corners():
    fence = Geofence(polygons=(WALL,))
    path = fence_path(fence, (50.0, 2.0), (0.0, 0.0))
    assert len(path) == 3 and path[-1] == (0.0, 0.0)
    assert all(abs(e) > 10.0 + MARGIN / 2 for _, e in path[:-1])  # beside the wall, off its ends by the margin
    assert len({math.copysign(1.0, e) for _, e in path[:-1]}) == 1  # both corners on one side
    assert _clear_all_along(fence, (50.0, 2.0), path, MARGIN / 2)
    length = sum(math.dist(a, b) for a, b in itertools.pairwise([(50.0, 2.0), *path]))
    assert length < 50.0 + 2 * 25.0  # shorter than a detour round the far side


def test_an_exclusion_circle_and_a_concave_inclusion_are_kept_to():
    circle = Geofence(circles=(Circle(False, (25.0, 0.0), 8.0),))
    path = fence_path(circle, (50.0, 0.0), (0.0, 0.0))
    assert len(path) > 1 and _clear_all_along(circle, (50.0, 0.0), path, MARGIN / 2)
    # a U-shaped inclusion: from the top of the right arm to the top of the left arm, round the bottom
    u = Polygon(
        True,
        (
            (0.0, 0.0),
            (100.0, 0.0),
            (100.0, 30.0),
            (20.0, 30.0),
            (20.0, 70.0),
            (100.0, 70.0),
            (100.0, 100.0),
            (0.0, 100.0),
        ),
    )
    fence = Geofence(polygons=(u,))
    path = fence_path(fence, (90.0, 15.0), (90.0, 85.0))
    assert path[-1] == (90.0, 85.0) and all(inside(fence, p) for p in path)
    assert min(n for n, _ in path) < 20.0  # round the bottom of the U
    assert _clear_all_along(fence, (90.0, 15.0), path, 0.0)


def test_no_path_falls_back_to_the_straight_line():
    closed = Polygon(False, ((-5.0, -1000.0), (-5.0, 1000.0), (5.0, 1000.0), (5.0, -1000.0)))
    box = Polygon(True, ((-50.0, -50.0), (-50.0, 50.0), (50.0, 50.0), (50.0, -50.0)))
    assert fence_path(Geofence(polygons=(closed, box)), (20.0, 0.0), (-20.0, 0.0)) == [(-20.0, 0.0)]


@pytest.mark.parametrize("margin", [5.0, 20.0])
def test_the_corners_keep_the_margin(margin):
    path = fence_path(Geofence(polygons=(WALL,)), (50.0, 0.0), (0.0, 0.0), margin)
    for n, e in path[:-1]:
        assert abs(e) - 10.0 >= margin - 1e-6 or min(abs(n - 20.0), abs(n - 30.0)) >= margin - 1e-6
