"""A QGroundControl .plan document, as the ground station's plan tests write it."""


def qgc_plan(polygon: list[list[float]], rally: list[list[float]]) -> dict:
    """One waypoint 5 m up, the inclusion ``polygon`` (lat, lon vertices), a 5 m exclusion circle at home and the
    ``rally`` points (lat, lon, alt)."""
    waypoint = {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0.5, 0, None, 47.3978, 8.5456, 5]}
    circle = {"inclusion": False, "version": 1, "circle": {"center": [47.3977, 8.5456], "radius": 5}}
    return {
        "fileType": "Plan",
        "mission": {"items": [waypoint]},
        "geoFence": {
            "version": 2,
            "polygons": [{"inclusion": True, "version": 1, "polygon": polygon}],
            "circles": [circle],
        },
        "rallyPoints": {"version": 2, "points": rally},
    }
