"""Where the test vehicles are: the scenarios' home and points near it (a flat-earth offset, good to centimetres
over the few hundred metres the tests fly; independent of autopilot/common/geo.py on purpose)."""

import math

HOME = (47.397742, 8.545594, 488.0)  # lat, lon deg; alt m AMSL (the paper scenario's home)
M_PER_DEG = 111194.9  # metres per degree of latitude on the sphere the vehicle uses


def near_home(north: float, east: float) -> tuple[float, float]:
    """Latitude and longitude of the point ``north``, ``east`` metres from home."""
    return HOME[0] + north / M_PER_DEG, HOME[1] + east / (M_PER_DEG * math.cos(math.radians(HOME[0])))
