"""Wind: a steady wind plus Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797, low-altitude form), seeded.

The air's velocity in NED (m/s, the direction it moves towards) is the steady wind plus three turbulence
components: u along the steady wind's horizontal direction (north when there is none), v horizontal across it,
w vertical (down). Each is white noise through its Dryden shaping filter (docs/vehicle-model.md §2.6):

    H_u(s) = σ_u √(2 L_u/(π V)) / (1 + (L_u/V) s)
    H_v(s) = σ_v √(L_v/(π V)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)²,   H_w likewise with σ_w, L_w

with the low-altitude scales (h in feet, clamped to 10 … 1000 ft; W20 the wind speed at 20 ft of the intensity)

    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2,  σ_w = 0.1 W20,  σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4

Each filter is discretised exactly for a held step (the sampled process has the continuous process's
autocorrelation at every lag): u as a first-order Gauss-Markov process, v and w as two-state processes whose
driving noise covariance is P − Φ P Φᵀ, P the stationary covariance. The noise comes from its own streams
(sim/noise.py), so wind never changes any other noise source's samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.scenario_file import TURBULENCE, wind_vector
from sim.noise import NoiseStream

FT = 0.3048  # m
KNOT = 1852.0 / 3600.0  # m/s
# MIL-F-8785C's low-altitude intensities: the wind speed W20 at 20 ft, in knots
TURBULENCE_W20_KT = dict(zip(TURBULENCE, (0.0, 15.0, 30.0, 45.0), strict=True))
H_MIN_FT, H_MAX_FT = 10.0, 1000.0  # the low-altitude model's range
MIN_AIRSPEED = 1.0  # m/s, the V of the frozen-turbulence time scales L/V when the steady wind is slower (ours)


@python_class
@dataclass(frozen=True)
class WindParams:
    """A scenario's ``[wind]`` table: steady wind (NED, m/s, towards) and the turbulence intensity."""

    steady: Vec3 = ZERO3
    turbulence: str = "none"  # none | light | moderate | severe (MIL-F-8785C)

    def __post_init__(self) -> None:
        if self.turbulence not in TURBULENCE_W20_KT:
            raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE_W20_KT)}, not {self.turbulence!r}")
        if len(self.steady) != 3 or not all(math.isfinite(v) for v in self.steady):
            raise ValueError("steady wind must be three finite numbers (north, east, down), m/s")

    @classmethod
    def from_speed(cls, speed: float, from_deg: float, turbulence: str = "none") -> WindParams:
        """Horizontal wind of ``speed`` m/s blowing *from* ``from_deg`` (clockwise from north, as meteorology)."""
        return cls(wind_vector(speed, from_deg), turbulence)


class DrydenScales:
    """σ (m/s) and L (m) of the u, v, w components at a height (low-altitude form)."""

    def __init__(self, w20: float, height: float) -> None:
        h = min(max(height / FT, H_MIN_FT), H_MAX_FT)
        d = 0.177 + 0.000823 * h
        self.sigma_w = 0.1 * w20
        self.sigma_u = self.sigma_v = self.sigma_w / d**0.4
        self.L_u = self.L_v = h / d**1.2 * FT
        self.L_w = h * FT


class FirstOrder:
    """Dryden's u filter sampled every dt: x ← a x + σ √(1 − a²) n, a = e^{−V dt/L}."""

    def __init__(self, sigma: float, length: float, airspeed: float, dt: float) -> None:
        self.a = math.exp(-airspeed * dt / length)
        self.b = sigma * math.sqrt(1.0 - self.a * self.a)
        self.x = 0.0

    def start(self, n: float, sigma: float) -> None:
        self.x = sigma * n  # drawn from the stationary distribution

    def step(self, n: float) -> float:
        self.x = self.a * self.x + self.b * n
        return self.x


class SecondOrder:
    """Dryden's v or w filter, K (1 + √3 T s)/(1 + T s)² with T = L/V, exactly sampled every dt.

    State x = (y0, ẏ0) of 1/(s² + 2s/T + 1/T²) driven by white noise; output C x with C ∝ (1, √3 T), scaled so
    the stationary variance is σ². Stationary covariance of the state for unit noise intensity:
    P = diag(T³/4, T/4); the step's noise covariance is P − Φ P Φᵀ.
    """

    def __init__(self, sigma: float, length: float, airspeed: float, dt: float) -> None:
        T = length / airspeed
        e = math.exp(-dt / T)
        r = dt / T
        self.phi = np.array([[e * (1.0 + r), e * dt], [-e * r / T, e * (1.0 - r)]])
        P = np.diag([T**3 / 4.0, T / 4.0])
        Q = P - self.phi @ P @ self.phi.T
        self.chol = np.linalg.cholesky(0.5 * (Q + Q.T))
        self.p_chol = np.linalg.cholesky(P)
        c = np.array([1.0, math.sqrt(3.0) * T])
        self.c = c * (sigma / math.sqrt(float(c @ P @ c)))
        self.x = np.zeros(2)

    def start(self, n1: float, n2: float) -> None:
        self.x = self.p_chol @ np.array([n1, n2])

    def step(self, n1: float, n2: float) -> float:
        self.x = self.phi @ self.x + self.chol @ np.array([n1, n2])
        return float(self.c @ self.x)


class Wind:
    """The air's NED velocity, one sample per control step, stationary from the first step on."""

    def __init__(self, p: WindParams, seed: int, dt: float, height: float = 0.0) -> None:
        self.p = p
        self.dt = dt
        self._w20 = TURBULENCE_W20_KT[p.turbulence] * KNOT
        n, e, _ = p.steady
        horizontal = math.hypot(n, e)
        self._u_dir = (n / horizontal, e / horizontal) if horizontal > 0.0 else (1.0, 0.0)
        self._airspeed = max(math.sqrt(sum(v * v for v in p.steady)), MIN_AIRSPEED)
        self._noise_a = NoiseStream(f"{seed}/wind_a", 1.0)
        self._noise_b = NoiseStream(f"{seed}/wind_b", 1.0)
        self._height_key: int | None = None
        self.gust: Vec3 = ZERO3  # turbulence of the last sample, (u, v, w)
        if self._w20 > 0.0:
            self._build(height, start=True)

    def _build(self, height: float, start: bool = False) -> None:
        # The scales follow the height in 0.5 m bands (constant below 10 ft, where a hover spends its time);
        # a new band keeps each filter's output and restarts its internal state consistently with it.
        key = round(min(max(height, H_MIN_FT * FT), H_MAX_FT * FT) / 0.5)
        if key == self._height_key:
            return
        self._height_key = key
        s = DrydenScales(self._w20, key * 0.5)
        V, dt = self._airspeed, self.dt
        old = self.gust if not start else None
        self._u = FirstOrder(s.sigma_u, s.L_u, V, dt)
        self._v = SecondOrder(s.sigma_v, s.L_v, V, dt)
        self._w = SecondOrder(s.sigma_w, s.L_w, V, dt)
        if old is None:
            a = self._noise_a.next()
            b = self._noise_b.next()
            self._u.start(a[0], s.sigma_u)
            self._v.start(a[1], a[2])
            self._w.start(b[0], b[1])
        else:
            # Keep the outputs continuous: put each state on its output with zero derivative.
            self._u.x = old[0]
            for f, y in ((self._v, old[1]), (self._w, old[2])):
                f.x = np.array([y / f.c[0], 0.0])

    def sample(self, height: float) -> Vec3:
        """The air's NED velocity for the next step, at ``height`` m above the ground."""
        if self._w20 == 0.0:
            return self.p.steady
        self._build(height)
        a = self._noise_a.next()
        b = self._noise_b.next()
        u = self._u.step(a[0])
        v = self._v.step(a[1], a[2])
        w = self._w.step(b[0], b[1])
        self.gust = (u, v, w)
        cn, ce = self._u_dir
        sn, se, sd = self.p.steady
        return (sn + u * cn - v * ce, se + u * ce + v * cn, sd + w)
