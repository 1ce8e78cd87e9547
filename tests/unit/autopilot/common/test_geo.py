"""Local NED ↔ geodetic (azimuthal equidistant about home, as PX4's map_projection) and the ISA barometer."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from autopilot.common import geo

SETTINGS = settings(max_examples=200, deadline=None)

offset = st.floats(min_value=-10_000.0, max_value=10_000.0)
homes = st.builds(
    geo.GeoPoint,
    st.floats(min_value=-80.0, max_value=80.0),
    st.floats(min_value=-179.0, max_value=179.0),
    st.floats(min_value=-100.0, max_value=4000.0),
)
METRES_PER_DEG = geo.EARTH_RADIUS * math.pi / 180.0  # ≈ 111 195 m


@SETTINGS
@given(offset, offset, st.floats(min_value=-500.0, max_value=500.0))
@example(0.0, 0.0, 0.0)
@example(1e-9, -1e-9, 0.0)
@example(10_000.0, -10_000.0, -100.0)
def test_round_trip_default_home(north, east, down) -> None:
    home = geo.DEFAULT_HOME
    p = geo.ned_to_geodetic(home, north, east, down)
    n2, e2, d2 = geo.geodetic_to_ned(home, p)
    assert n2 == pytest.approx(north, abs=1e-6)
    assert e2 == pytest.approx(east, abs=1e-6)
    assert d2 == pytest.approx(down, abs=1e-9)
    assert p.alt == pytest.approx(home.alt - down, abs=1e-12)


@SETTINGS
@given(homes, offset, offset)
def test_round_trip_any_home(home, north, east) -> None:
    p = geo.ned_to_geodetic(home, north, east, 0.0)
    n2, e2, _ = geo.geodetic_to_ned(home, p)
    assert n2 == pytest.approx(north, abs=1e-6)
    assert e2 == pytest.approx(east, abs=1e-6)


@SETTINGS
@given(homes, offset, offset)
def test_distances_are_preserved_from_home(home, north, east) -> None:
    """Azimuthal equidistant: the great-circle distance from home equals the local radius."""
    p = geo.ned_to_geodetic(home, north, east, 0.0)
    lat0, lon0, lat, lon = map(math.radians, (home.lat, home.lon, p.lat, p.lon))
    # haversine, well conditioned for small distances
    h = math.sin((lat - lat0) / 2) ** 2 + math.cos(lat0) * math.cos(lat) * math.sin((lon - lon0) / 2) ** 2
    dist = 2 * geo.EARTH_RADIUS * math.asin(math.sqrt(h))
    assert dist == pytest.approx(math.hypot(north, east), abs=1e-6)
    # north moves latitude up, east moves longitude up. Far east of home the circles of latitude curve away from
    # the local east axis (by about east² tan(lat) / 2R), so "north" must beat that drop.
    drop = east**2 * abs(math.tan(math.radians(home.lat))) / (2 * geo.EARTH_RADIUS)
    if north > drop + 1.0:
        assert p.lat > home.lat
    if east > 1.0:
        assert (p.lon - home.lon + 180) % 360 - 180 > 0


def test_small_latitude_step_is_about_1_11_cm_north() -> None:
    home = geo.DEFAULT_HOME
    p = geo.GeoPoint(home.lat + 1e-7, home.lon, home.alt)
    n, e, d = geo.geodetic_to_ned(home, p)
    assert n == pytest.approx(0.0111195, rel=1e-4)  # 1e-7° × π/180 × 6 371 000 m
    assert abs(e) < 1e-9 and d == 0.0
    # and a 1e-7° longitude step is cos(lat) times that, east
    q = geo.GeoPoint(home.lat, home.lon + 1e-7, home.alt)
    n, e, _ = geo.geodetic_to_ned(home, q)
    assert e == pytest.approx(1e-7 * METRES_PER_DEG * math.cos(math.radians(home.lat)), rel=1e-4)
    assert abs(n) < 1e-6


def test_cardinal_offsets() -> None:
    home = geo.DEFAULT_HOME
    p = geo.ned_to_geodetic(home, 1000.0, 0.0, -20.0)
    assert p.lat - home.lat == pytest.approx(1000.0 / METRES_PER_DEG, rel=1e-9)
    assert p.lon == pytest.approx(home.lon, abs=1e-12)
    assert p.alt == pytest.approx(508.0)
    p = geo.ned_to_geodetic(home, 0.0, 1000.0, 0.0)
    assert p.lon - home.lon == pytest.approx(1000.0 / METRES_PER_DEG / math.cos(math.radians(home.lat)), rel=1e-6)
    assert geo.ned_to_geodetic(home, 0.0, 0.0, 5.0) == geo.GeoPoint(home.lat, home.lon, home.alt - 5.0)
    assert geo.geodetic_to_ned(home, home) == (0.0, 0.0, 0.0)


@SETTINGS
@given(st.floats(min_value=-400.0, max_value=10_000.0))
def test_pressure_altitude_round_trip(alt) -> None:
    p = geo.pressure_from_altitude(alt)
    assert geo.altitude_from_pressure(p) == pytest.approx(alt, abs=1e-6)


def test_isa_reference_values() -> None:
    assert geo.pressure_from_altitude(0.0) == pytest.approx(1013.25)
    assert geo.pressure_from_altitude(1000.0) == pytest.approx(898.75, abs=0.1)  # ISA table
    assert geo.pressure_from_altitude(488.0) == pytest.approx(955.98, abs=0.05)  # ISA at PX4 SITL home altitude
    # about 0.12 hPa per metre near sea level, falling with height
    assert geo.pressure_from_altitude(0.0) - geo.pressure_from_altitude(1.0) == pytest.approx(0.12, abs=0.005)
    assert geo.pressure_from_altitude(5000.0) < geo.pressure_from_altitude(4999.0)
