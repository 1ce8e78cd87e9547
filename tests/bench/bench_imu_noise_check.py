"""Study (not a test): how often PX4's IMU-noise check passes on the px4-profile vehicle, and why it does not always.

    python tests/bench/bench_imu_noise_check.py [--unit gyro|accel] [--sigma S] [--cycles 40] [--feedback truth]

PX4's test_multicopter_failure_injection.py hovers at 10 m and records SCALED_IMU for 3 s three times: healthy,
after `failure gyro|accel garbage`, after `failure ... ok`; on every axis it asks noisy σ > 2 × healthy σ > σ after
OK. Here the same windows (150 samples at 50 Hz, in SCALED_IMU's integer units) are cut from one long hover of the
in-process vehicle (`python -m sim sitl`'s scenario and profile, the failure injected in the simulator as the
MAVLink command does), with ``--rest`` seconds between tries, then the same windows with nothing injected: that
control shows how often the hover's own motion alone already breaks "2 × healthy > after". To find where the
motion comes from, ``--ideal rates|attitude|position`` gives the controller that part of the state from the
simulator's truth instead of the estimator (the estimator still runs on the sensors, the failure included),
``--estimator NAME=VALUE`` changes EstimatorParams, ``--gyro-noise`` the simulated gyro's own σ. Prints the counts
and the spreads (docs/px4-compatibility.md §14 quotes them). Runs on the source build (it subclasses the flight
controller).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from autopilot import config
from autopilot.common import failures as fl
from autopilot.common.failures import Failure, Kind, Unit
from autopilot.common.modes import Mode
from autopilot.common.scenario_file import DEFAULT_PROFILE, PAPER_WAYPOINTS
from autopilot.common.simlink.messages import HilGps, HilSensor, Odometry
from autopilot.control.guidance import Waypoint
from autopilot.flight_controller import FlightController, FlightControllerConfig, VehicleState
from autopilot.mavlink.streams.scaled_imu import STANDARD_GRAVITY, i16
from sim.campaign.output import machine
from sim.sensors import SensorParams
from tests.support.harness import Harness

ALTITUDE_M = 10.0
WINDOW_S = 3.0  # the suite's IMU_WINDOW_S
SAMPLE_EVERY = 2  # 50 Hz SCALED_IMU from the 100 Hz loop
NOISE = {Unit.GYRO: fl.DEFAULT_GYRO_NOISE, Unit.ACCEL: fl.DEFAULT_ACCEL_NOISE}

Spread = tuple[float, float, float]


class PartlyIdeal(FlightController):
    """The flight controller with the parts of its state named in ``ideal`` taken from the simulator's truth."""

    def __init__(self, cfg: FlightControllerConfig, mission: tuple[Waypoint, ...], ideal: frozenset[str]) -> None:
        super().__init__(cfg, mission)
        self.ideal = ideal

    def estimate(self, sensor: HilSensor, gps: HilGps | None, truth: Odometry | None) -> VehicleState | None:
        st = super().estimate(sensor, gps, truth)
        if st is None or truth is None or not self.ideal:
            return st
        ideal = self.ideal
        return VehicleState(
            truth.position if "position" in ideal else st.position,
            truth.velocity if "position" in ideal else st.velocity,
            truth.q if "attitude" in ideal else st.q,
            truth.rates if "rates" in ideal else st.rates,
        )


class Hover:
    """The sitl vehicle in process, hovering at ALTITUDE_M; ``window`` steps it and returns one window's spread."""

    def __init__(self, unit: Unit, a: argparse.Namespace) -> None:
        changes: dict[str, Any] = {k: float(v) for k, v in (kv.split("=", 1) for kv in a.estimator)}

        def configure(cfg: FlightControllerConfig) -> FlightControllerConfig:
            cfg = config.apply_profile(cfg, {}, DEFAULT_PROFILE)
            return replace(cfg, estimator=replace(cfg.estimator, **changes), feedback=a.feedback or cfg.feedback)

        sensors = {} if a.gyro_noise is None else {"sensors": replace(SensorParams(), gyro_noise=a.gyro_noise)}
        self.h = h = Harness(
            PAPER_WAYPOINTS,
            duration=1e6,
            configure=configure,
            controller=lambda cfg, mission: PartlyIdeal(cfg, mission, frozenset(a.ideal)),
            seed=a.seed,
            **sensors,
        )
        self.unit = unit
        self.steps = round(WINDOW_S / h.sc.control_period)
        h.step(1.0 - h.sc.control_period)  # 1 s on the ground, the harness's first step included
        h.fc.set_takeoff_altitude(ALTITUDE_M)
        ok, why = h.fc.arm()
        if not ok:
            raise SystemExit(f"arming refused: {why}")
        h.fc.set_mode(Mode.TAKEOFF)
        h.step(30.0)

    def window(self) -> Spread:
        rows: list[list[int]] = []
        for k in range(self.steps):
            self.h.step()
            if k % SAMPLE_EVERY == 0:
                s = self.h.fc.last_sensor
                assert s is not None
                if self.unit is Unit.GYRO:
                    rows.append([i16(w * 1000.0) for w in s.gyro])  # mrad/s
                else:
                    rows.append([i16(a * 1000.0 / STANDARD_GRAVITY) for a in s.accel])  # mG
        x, y, z = ([r[a] for r in rows] for a in range(3))
        return statistics.pstdev(x), statistics.pstdev(y), statistics.pstdev(z)


def tries(hover: Hover, sigma: float, cycles: int, rest: float) -> list[tuple[Spread, Spread, Spread]]:
    out = []
    for _ in range(cycles):
        healthy = hover.window()
        if sigma > 0:
            hover.h.sim.inject(Failure(hover.unit, Kind.GARBAGE, 1, sigma))
        noisy = hover.window()
        hover.h.sim.inject(Failure(hover.unit, Kind.OK, 1))
        out.append((healthy, noisy, hover.window()))
        hover.h.step(rest)
    return out


def report(title: str, rows: list[tuple[Spread, Spread, Spread]], scale: float, unit: str, noise: bool) -> None:
    n = len(rows)
    louder = [[r[1][a] > 2 * r[0][a] for a in range(3)] for r in rows]
    calmer = [[2 * r[0][a] > r[2][a] for a in range(3)] for r in rows]
    print(f"\n{title}")
    if noise:
        both = sum(all(x) and all(y) for x, y in zip(louder, calmer))
        print(f"  check passed {both}/{n}")
        print(f"  noisy > 2 x healthy failed per axis: {[sum(not x[a] for x in louder) for a in range(3)]}")
    per_axis = [sum(not y[a] for y in calmer) for a in range(3)]
    some = sum(not all(y) for y in calmer)
    print(f"  2 x healthy > after OK failed per axis: {per_axis}, on some axis in {some} of {n}")
    for a, name in enumerate("xyz"):
        h = sorted(r[0][a] * scale for r in rows)
        after = max(r[2][a] / r[0][a] for r in rows if r[0][a] > 0)
        line = f"  {name}: healthy {h[0]:.4f} / {statistics.median(h):.4f} / {h[-1]:.4f} {unit} (min/median/max)"
        if noise:
            line += f", noisy/healthy >= {min(r[1][a] / r[0][a] for r in rows if r[0][a] > 0):.2f}"
        print(line + f", after/healthy <= {after:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--unit", choices=("gyro", "accel"), default="gyro")
    ap.add_argument("--sigma", type=float, help="the injected noise σ (default SYS_FAIL_G_NOISE / SYS_FAIL_A_NOISE)")
    ap.add_argument("--cycles", type=int, default=40, help="tries of each kind (default 40)")
    ap.add_argument("--rest", type=float, default=10.0, help="s of hover between tries (default 10)")
    ap.add_argument("--feedback", choices=("estimated", "truth"), help="default: the profile's (estimated)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--estimator", nargs="*", default=[], metavar="NAME=VALUE", help="EstimatorParams to change")
    ap.add_argument("--ideal", nargs="*", default=[], choices=("rates", "attitude", "position"))
    ap.add_argument("--gyro-noise", type=float, help="the simulated gyro's σ, rad/s (default SensorParams')")
    a = ap.parse_args()
    unit = Unit.GYRO if a.unit == "gyro" else Unit.ACCEL
    sigma = NOISE[unit] if a.sigma is None else a.sigma
    scale, label = (1e-3, "rad/s") if unit is Unit.GYRO else (STANDARD_GRAVITY * 1e-3, "m/s^2")
    print(f"machine: {machine()}")
    t0 = time.perf_counter()
    hover = Hover(unit, a)
    injected = tries(hover, sigma, a.cycles, a.rest)
    control = tries(hover, 0.0, a.cycles, a.rest)
    feedback = a.feedback or "estimated"
    tuning = "".join(f", {kv}" for kv in a.estimator) + "".join(f", ideal {x}" for x in a.ideal)
    if a.gyro_noise is not None:
        tuning += f", gyro noise {a.gyro_noise:g}"
    report(f"{a.unit} garbage sigma {sigma:g} {label}, {feedback} feedback{tuning}", injected, scale, label, True)
    report("the same windows, nothing injected (the hover alone)", control, scale, label, False)
    print(f"\n{2 * a.cycles} tries in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
