"""Local NED ↔ geodetic conversion about a home point: azimuthal equidistant projection, as PX4's map_projection.

One definition, used by the simulator's GPS, the autopilot's mission frames and the ground station.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.common.compiled import python_class

EARTH_RADIUS = 6371000.0  # m, PX4's CONSTANTS_RADIUS_OF_EARTH
GRAVITY = 9.81  # m/s² (IMAV-M)
# IMAV-M's magnetic field vector, read as NED components (gauss): the simulator's truth and the estimator's model.
MAG_FIELD_NED = (0.5, -0.8, 0.002)


@python_class
@dataclass(frozen=True)
class GeoPoint:
    lat: float  # deg
    lon: float  # deg
    alt: float  # m AMSL


# A field near Zurich, as PX4 SITL's default home (47.397742, 8.545594, 488 m).
DEFAULT_HOME = GeoPoint(47.397742, 8.545594, 488.0)


def ned_to_geodetic(home: GeoPoint, north: float, east: float, down: float) -> GeoPoint:
    lat0, lon0 = math.radians(home.lat), math.radians(home.lon)
    x, y = north / EARTH_RADIUS, east / EARTH_RADIUS
    c = math.sqrt(x * x + y * y)
    if c < 1e-15:
        return GeoPoint(home.lat, home.lon, home.alt - down)
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * math.sin(lat0) + x * sin_c * math.cos(lat0) / c)
    lon = lon0 + math.atan2(y * sin_c, c * math.cos(lat0) * cos_c - x * math.sin(lat0) * sin_c)
    return GeoPoint(math.degrees(lat), math.degrees(lon), home.alt - down)


def geodetic_to_ned(home: GeoPoint, point: GeoPoint) -> tuple[float, float, float]:
    lat0, lon0 = math.radians(home.lat), math.radians(home.lon)
    lat, lon = math.radians(point.lat), math.radians(point.lon)
    cos_d_lon = math.cos(lon - lon0)
    arg = math.sin(lat0) * math.sin(lat) + math.cos(lat0) * math.cos(lat) * cos_d_lon
    arg = max(-1.0, min(1.0, arg))
    c = math.acos(arg)
    k = c / math.sin(c) if abs(c) > 1e-15 else 1.0
    north = k * (math.cos(lat0) * math.sin(lat) - math.sin(lat0) * math.cos(lat) * cos_d_lon) * EARTH_RADIUS
    east = k * math.cos(lat) * math.sin(lon - lon0) * EARTH_RADIUS
    return (north, east, home.alt - point.alt)


def pressure_from_altitude(alt_amsl: float) -> float:
    """ISA static pressure, hPa, below 11 km."""
    return 1013.25 * (1.0 - 2.25577e-5 * alt_amsl) ** 5.25588


def altitude_from_pressure(p_hpa: float) -> float:
    return (1.0 - (p_hpa / 1013.25) ** (1.0 / 5.25588)) / 2.25577e-5
