"""A horizontal path that keeps to the geofence, for a direct return (PX4's RTL geofence avoidance: a visibility
graph over the fence's corners, shortest path by Dijkstra), pure geometry on the local NED plane.

The graph's nodes are the start, the goal and every corner of the fence moved ``margin`` metres away from the
area it bounds (outward for an exclusion polygon or circle, a circle taken as a regular polygon around it; inward
for an inclusion polygon); two nodes are joined when the segment between them stays inside the fence, every
exclusion area grown by half the margin. Without an obstruction the path is the straight line.
"""

from __future__ import annotations

import heapq
import math

from autopilot.common.fence import Geofence, Point2, in_circle, in_polygon, inside

CIRCLE_SIDES = 16  # an exclusion circle's corners
MARGIN = 10.0  # m from the fence the corners of the path keep


def _unit(x: float, y: float) -> Point2:
    n = math.hypot(x, y)
    return (x / n, y / n) if n > 1e-9 else (0.0, 0.0)


def _offset_corners(vertices: tuple[Point2, ...], margin: float, outward: bool) -> list[Point2]:
    """Each corner moved along its bisector so that both edges are ``margin`` away (at most 3 margins)."""
    out = []
    n = len(vertices)
    for k, v in enumerate(vertices):
        a, b = vertices[k - 1], vertices[(k + 1) % n]
        ua, ub = _unit(v[0] - a[0], v[1] - a[1]), _unit(v[0] - b[0], v[1] - b[1])
        bis = _unit(ua[0] + ub[0], ua[1] + ub[1])  # away from both neighbours
        half = math.acos(max(-1.0, min(1.0, -(ua[0] * ub[0] + ua[1] * ub[1])))) / 2.0  # half the interior angle
        d = min(margin / max(math.sin(half), 1e-3), 3.0 * margin) * (1.0 if outward else -1.0)
        out.append((v[0] + bis[0] * d, v[1] + bis[1] * d))
    return out


def _cross(o: Point2, a: Point2, b: Point2) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p: Point2, q: Point2, a: Point2, b: Point2) -> bool:
    """Proper intersection of segments pq and ab."""
    d1, d2 = _cross(a, b, p), _cross(a, b, q)
    d3, d4 = _cross(p, q, a), _cross(p, q, b)
    return d1 * d2 < 0 and d3 * d4 < 0


def _segment_distance(p: Point2, q: Point2, c: Point2) -> float:
    dx, dy = q[0] - p[0], q[1] - p[1]
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((c[0] - p[0]) * dx + (c[1] - p[1]) * dy) / L2))
    return math.hypot(p[0] + t * dx - c[0], p[1] + t * dy - c[1])


def _crosses_polygon(p: Point2, q: Point2, vertices: tuple[Point2, ...]) -> bool:
    n = len(vertices)
    return any(_segments_cross(p, q, vertices[k - 1], vertices[k]) for k in range(n))


def _grown(vertices: tuple[Point2, ...], by: float) -> tuple[Point2, ...]:
    return tuple(_offset_corners(vertices, by, True))


def segment_clear(fence: Geofence, p: Point2, q: Point2, clearance: float = 0.0) -> bool:
    """Whether the segment ``p``–``q`` stays inside the fence with its exclusion areas grown by ``clearance``."""
    mid = ((p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0)
    within = [
        not _crosses_polygon(p, q, a.vertices) and in_polygon(mid, a.vertices) for a in fence.polygons if a.inclusion
    ]
    within += [in_circle(p, c) and in_circle(q, c) for c in fence.circles if c.inclusion]  # convex: both ends do
    if within and not any(within):
        return False
    for poly in fence.polygons:
        if poly.inclusion:
            continue
        grown = _grown(poly.vertices, clearance) if clearance > 0 else poly.vertices
        if _crosses_polygon(p, q, grown) or in_polygon(mid, grown) or in_polygon(p, grown) or in_polygon(q, grown):
            return False
    return all(_segment_distance(p, q, c.center) >= c.radius + clearance for c in fence.circles if not c.inclusion)


def _nodes(fence: Geofence, margin: float) -> list[Point2]:
    nodes: list[Point2] = []
    for poly in fence.polygons:
        nodes += _offset_corners(poly.vertices, margin, not poly.inclusion)
    for c in fence.circles:
        if c.inclusion:
            continue
        r = (c.radius + margin) / math.cos(math.pi / CIRCLE_SIDES)  # the polygon's edges clear the circle by margin
        nodes += [
            (
                c.center[0] + r * math.cos(2 * math.pi * k / CIRCLE_SIDES),
                c.center[1] + r * math.sin(2 * math.pi * k / CIRCLE_SIDES),
            )
            for k in range(CIRCLE_SIDES)
        ]
    return [n for n in nodes if inside(fence, n)]


def fence_path(fence: Geofence, start: Point2, goal: Point2, margin: float = MARGIN) -> list[Point2]:
    """The corners to fly through from ``start`` to ``goal``, ``goal`` last; ``[goal]`` when the straight line is
    clear, the fence is empty or no path exists (the return then flies direct, as without a fence)."""
    clearance = margin / 2.0
    if fence.empty or segment_clear(fence, start, goal, clearance):
        return [goal]
    pts = [start, goal, *_nodes(fence, margin)]
    dist = [math.inf] * len(pts)
    prev = [-1] * len(pts)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, i = heapq.heappop(heap)
        if d > dist[i]:
            continue
        if i == 1:
            break
        for j in range(1, len(pts)):
            if j == i or not segment_clear(fence, pts[i], pts[j], clearance):
                continue
            nd = d + math.dist(pts[i], pts[j])
            if nd < dist[j]:
                dist[j], prev[j] = nd, i
                heapq.heappush(heap, (nd, j))
    if math.isinf(dist[1]):
        return [goal]
    path = []
    k = 1
    while k != 0:
        path.append(pts[k])
        k = prev[k]
    return path[::-1]
