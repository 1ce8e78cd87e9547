"""Wind and drag: the Dryden filters against the analytic variance, autocorrelation and PSD of MIL-F-8785C, the
low-altitude scales, seeding, the drag wrench against its formulas, and the wind-off path left untouched."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from autopilot.common.airframe import Airframe
from autopilot.common.exitcodes import ExitCode
from autopilot.common.rotations import quat_from_euler_zyx
from autopilot.common.scenario_file import parse_wind, wind_table
from sim import aero, runner, scenario
from sim.aero import AeroParams
from sim.wind import FT, KNOT, DrydenScales, FirstOrder, SecondOrder, Wind, WindParams

DT = 0.01


def _series(f, n: int, seed: int = 3, two: bool = False) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, 2))
    if two:
        return np.array([f.step(a, b) for a, b in z])
    return np.array([f.step(a) for a, _ in z])


def _autocorr(x: np.ndarray, lags: np.ndarray) -> np.ndarray:
    x = x - x.mean()
    return np.array([np.mean(x[: len(x) - k] * x[k:]) for k in lags])


def _psd_u(f, sigma, L, V):
    w = 2 * math.pi * f
    return 2 * math.pi * sigma**2 * 2 * L / (math.pi * V) / (1 + (L * w / V) ** 2)


def _psd_v(f, sigma, L, V):
    w = 2 * math.pi * f
    x = (L * w / V) ** 2
    return 2 * math.pi * sigma**2 * L / (math.pi * V) * (1 + 3 * x) / (1 + x) ** 2


def test_low_altitude_scales_are_mil_f_8785c():
    s = DrydenScales(30.0 * KNOT, 100 * FT)  # moderate, 100 ft
    d = 0.177 + 0.000823 * 100
    assert s.sigma_w == pytest.approx(0.1 * 30 * KNOT)
    assert s.sigma_u == s.sigma_v == pytest.approx(0.1 * 30 * KNOT / d**0.4)
    assert s.L_u == s.L_v == pytest.approx(100 / d**1.2 * FT) and s.L_w == pytest.approx(100 * FT)
    low, high = DrydenScales(1.0, 0.5), DrydenScales(1.0, 2000.0)  # clamped to 10 … 1000 ft
    assert low.L_w == pytest.approx(10 * FT) and high.L_w == pytest.approx(1000 * FT)


@pytest.mark.parametrize("kind", ["u", "v"])
def test_filters_have_the_dryden_variance_autocorrelation_and_spectrum(kind):
    sigma, L, V, n = 2.0, 5.0, 5.0, 400_000  # T = L/V = 1 s: 4000 correlation times
    if kind == "u":
        f = FirstOrder(sigma, L, V, DT)
        f.start(0.0, sigma)
        x = _series(f, n)
    else:
        f = SecondOrder(sigma, L, V, DT)
        x = _series(f, n, two=True)
    x = x[2000:]
    assert x.std() == pytest.approx(sigma, rel=0.03)
    lags = np.array([0, 25, 50, 100, 200])
    tau = lags * DT * V / L
    analytic = sigma**2 * (np.exp(-tau) if kind == "u" else (1 - tau / 2) * np.exp(-tau))
    np.testing.assert_allclose(_autocorr(x, lags), analytic, atol=0.04 * sigma**2)
    freq, pxx = signal.welch(x, fs=1 / DT, nperseg=8192)
    psd = _psd_u if kind == "u" else _psd_v
    for lo, hi in ((0.02, 0.1), (0.1, 0.5), (0.5, 2.0), (2.0, 8.0)):
        band = (freq >= lo) & (freq < hi)
        expected = np.mean([psd(fr, sigma, L, V) for fr in freq[band]])
        assert np.mean(pxx[band]) == pytest.approx(expected, rel=0.12), (lo, hi)


def test_wind_is_steady_plus_turbulence_seeded_and_aligned_with_the_mean_wind():
    p = WindParams.from_speed(5.0, 270.0, "moderate")  # from the west: blows towards the east
    assert p.steady == pytest.approx((0.0, 5.0, 0.0), abs=1e-12)
    a = Wind(p, seed=7, dt=DT, height=2.0)
    b = Wind(p, seed=7, dt=DT, height=2.0)
    c = Wind(p, seed=8, dt=DT, height=2.0)
    sa = np.array([a.sample(2.0) for _ in range(60_000)])
    sb = np.array([b.sample(2.0) for _ in range(60_000)])
    sc = np.array([c.sample(2.0) for _ in range(10)])
    assert np.array_equal(sa, sb) and not np.allclose(sa[:10], sc)
    s = DrydenScales(30.0 * KNOT, 2.0)
    # u (east, along the wind) and v (north, across it), w down; 600 s is 130 correlation times of u
    assert sa.mean(0) == pytest.approx((0.0, 5.0, 0.0), abs=0.6)
    assert sa[:, 1].std() == pytest.approx(s.sigma_u, rel=0.15)
    assert sa[:, 0].std() == pytest.approx(s.sigma_v, rel=0.15)
    assert sa[:, 2].std() == pytest.approx(s.sigma_w, rel=0.1)
    calm = Wind(WindParams((1.0, 2.0, 0.0)), seed=1, dt=DT)
    assert calm.sample(5.0) == (1.0, 2.0, 0.0)


def test_drag_wrench_matches_its_formulas():
    af, p = Airframe(), AeroParams(body_linear=(0.1, 0.2, 0.3), rotor_height=0.04)
    w = 437.0
    level = quat_from_euler_zyx(0.0, 0.0, 0.0)
    # Level, at rest in a 5 m/s east wind: air velocity (0, −5, 0) in the body, rotor drag 4 k_d ω towards east
    f, m = aero.wrench(p, af, level, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4, (0.0, 5.0, 0.0))
    fy = (0.2 + 0.005 * 5.0) * 5.0 + 4 * p.rotor_drag * w * 5.0
    assert f == pytest.approx((0.0, fy, 0.0), abs=1e-12)
    # the rotor drag acts 4 cm above the centre of mass: a roll moment h F_rotor,y (pushed right at the top)
    assert m == pytest.approx((0.04 * 4 * p.rotor_drag * w * 5.0, 0.0, 0.0), abs=1e-12)
    # Only relative velocity counts; yawed 90°, the same air gives the same NED force
    f2, _ = aero.wrench(
        p, af, quat_from_euler_zyx(0.0, 0.0, math.pi / 2), (1.0, 2.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4, (1.0, 7.0, 0.0)
    )
    assert f2[1] == pytest.approx(0.025 * 5.0 + 0.1 * 5.0 + 4 * p.rotor_drag * w * 5.0, abs=1e-12)
    # roll rate: the rotors' vertical inflow damps it, Σ k_z ω y_i² about x
    _, m3 = aero.wrench(AeroParams(), af, level, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (w,) * 4, (0.0, 0.0, 0.0))
    assert m3[0] == pytest.approx(-4 * AeroParams().rotor_inflow * w * af.arm_y**2, rel=1e-12)


def test_scenario_wind_table_and_command_line_forms():
    assert wind_table({"speed": 5.0, "from": 0.0, "turbulence": "light"}) == (pytest.approx((-5.0, 0.0, 0.0)), "light")
    assert wind_table({"steady": [1, 2, 3]}) == ((1.0, 2.0, 3.0), "none")
    for bad in ({"speed": 1, "steady": [0, 0, 0]}, {"gust": 1}, {"turbulence": "strong"}, {"steady": [1, 2]}):
        with pytest.raises(ValueError):
            wind_table(bad)
    assert parse_wind("1,2,0") == (1.0, 2.0, 0.0)
    assert parse_wind("5/90") == pytest.approx((0.0, -5.0, 0.0), abs=1e-12)
    with pytest.raises(ValueError, match="expected N,E,D"):
        parse_wind("5")
    sc = scenario.from_dict({"wind": {"speed": 3.0, "from": 180.0}, "aero": {"rotor_height": 0.02}})
    assert sc.wind is not None and sc.wind.steady == pytest.approx((3.0, 0.0, 0.0), abs=1e-12)
    assert sc.wind.turbulence == "none" and sc.aero.rotor_height == 0.02
    with pytest.raises(ValueError, match="aero"):
        scenario.from_dict({"aero": {"rotor_drag": -1.0}})


def test_calm_wind_model_only_adds_drag_and_no_wind_model_leaves_the_flight_alone():
    """A [wind] table with zero wind still has air (drag damps the flight); without one the paper flight is the
    same, value for value, as a scenario that never heard of wind."""
    sc = replace(scenario.paper(), duration=6.0)
    base = runner.fly(sc).log
    again = runner.fly(replace(sc, wind=None, aero=AeroParams(rotor_drag=1.0))).log  # aero unused without wind
    assert all(np.array_equal(base[k], again[k], equal_nan=True) for k in base)
    assert not base["wind"].any()
    calm = runner.fly(replace(sc, wind=WindParams())).log
    assert not np.array_equal(base["position"], calm["position"]) and not calm["wind"].any()


def test_command_line_wind_reaches_the_truth_log(tmp_path):
    from sim import cli
    from sim.stack import SitlStack, VehicleEndpoints

    code = cli.main(
        ["run", "paper", "--wind", "5/270", "--turbulence", "light", "--out", str(tmp_path), "--no-figure", "--json"]
    )
    assert code in (ExitCode.OK, ExitCode.MISSION_NOT_COMPLETED)
    with np.load(tmp_path / "log.npz") as f:
        wind = f["wind"]
    assert wind.shape[1] == 3 and wind[:, 1].mean() == pytest.approx(5.0, abs=1.5) and wind[:, 0].std() > 0.3
    assert cli.main(["run", "paper", "--wind", "north"]) == ExitCode.USAGE
    stack = SitlStack(wind="1,2,0", turbulence="severe")
    cmd = stack._sim_command(VehicleEndpoints(1, 14550, 14540, "tcp/127.0.0.1:7447"))
    assert cmd[cmd.index("--wind") + 1] == "1,2,0" and cmd[cmd.index("--turbulence") + 1] == "severe"
    with pytest.raises(ValueError):
        SitlStack(wind="fast").check()


def test_campaign_variation_wind_flies_the_wind():
    from sim.campaign.spec import CampaignError, parse_variation

    v = parse_variation("wind:5:moderate")
    assert (v.kind, v.value, v.turbulence) == ("wind", 5.0, "moderate") and "moderate turbulence" in v.description
    sc = v.apply(scenario.paper(), (0.1, 0.1, 0.1))
    assert sc.wind is not None and sc.wind.steady == pytest.approx((0.0, 5.0, 0.0), abs=1e-12)
    assert parse_variation("wind:3").turbulence == "none"
    with pytest.raises(CampaignError, match="turbulence"):
        parse_variation("wind:5:strong")


def test_the_shipped_wind_scenarios_load_in_both_processes():
    from autopilot import config
    from autopilot.common.scenario_file import load_scenario_table

    sc = runner.load("sim/scenarios/windy.toml")
    assert sc.wind == WindParams.from_speed(5.0, 270.0, "moderate") and sc.waypoints == scenario.PAPER_WAYPOINTS
    config.flight_controller_config(load_scenario_table("sim/scenarios/windy.toml"))  # the autopilot's half
    hover = runner.load("sim/scenarios/hover.toml")
    assert hover.wind is None and hover.waypoints == ((0.0, 0.0, 1.0, 0.0),)
