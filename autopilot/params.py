"""Parameters: the tunable values of the flight stack, by PX4-style name, with limits and persistence.

Each parameter reads its value from, and writes it into, the flight controller's configuration, so a change
takes effect at the next control step. Out-of-range or wrong-type values are refused and the old value stays.
Values persist to a JSON file (when one is given) and are re-applied at start-up; a broken file is reported and
ignored, never half-applied.
"""

from __future__ import annotations

import json
import logging
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from autopilot.common.rotations import wrap_pi
from autopilot.control.envelope import EnvelopeParams

if TYPE_CHECKING:
    from autopilot.flight_controller import FlightController

log = logging.getLogger("autopilot.params")

INT32, REAL32 = "INT32", "REAL32"


@dataclass(frozen=True)
class Param:
    name: str  # ≤ 16 characters (MAVLink param_id)
    kind: str  # INT32 or REAL32
    lo: float
    hi: float
    doc: str
    get: Callable[[FlightController], float]
    set: Callable[[FlightController, float], None]
    disarmed_only: bool = False


class ParamError(ValueError):
    pass


def _cfg(fc: FlightController, **kw) -> None:
    fc.config = replace(fc.config, **kw)


def _axis(group: str, field: str, i: int) -> tuple[Callable, Callable]:
    """Getter/setter for element i of a 3-tuple field of a parameter group (asmc, pd, position)."""

    def get(fc):
        return getattr(getattr(fc.config, group), field)[i]

    def set_(fc, v):
        sub = getattr(fc.config, group)
        vals = list(getattr(sub, field))
        vals[i] = v
        _cfg(fc, **{group: replace(sub, **{field: tuple(vals)})})

    return get, set_


def _xy(group: str, field: str) -> tuple[Callable, Callable]:
    """Getter/setter for the two horizontal elements of a 3-tuple field, kept equal."""
    get, set0 = _axis(group, field, 0)
    _, set1 = _axis(group, field, 1)

    def set_(fc, v):
        set0(fc, v)
        set1(fc, v)

    return get, set_


def _field(group: str, field: str, cast=float) -> tuple[Callable, Callable]:
    def get(fc):
        return float(getattr(getattr(fc.config, group), field))

    def set_(fc, v):
        _cfg(fc, **{group: replace(getattr(fc.config, group), **{field: cast(v)})})

    return get, set_


def _commander(field: str, cast: Callable[[float], float] = float) -> tuple[Callable, Callable]:
    return _field("commander", field, cast)


def _commander_group(group: str, field: str, cast: Callable[[float], float] = float) -> tuple[Callable, Callable]:
    """Getter/setter for a field of a parameter group inside the commander's parameters (orbit, follow, sticks)."""

    def get(fc):
        return float(getattr(getattr(fc.config.commander, group), field))

    def set_(fc, v):
        sub = replace(getattr(fc.config.commander, group), **{field: cast(v)})
        _cfg(fc, commander=replace(fc.config.commander, **{group: sub}))

    return get, set_


def _stick(field: str, cast: Callable[[float], float] = float) -> tuple[Callable, Callable]:
    """The manual modes' stick law (autopilot/control/sticks.py StickParams), inside the commander's parameters."""
    return _commander_group("sticks", field, cast)


def _follow_angle() -> tuple[Callable, Callable]:
    """FLW_TGT_FA: PX4 wraps an out-of-range angle into [-180, 180] (480 → 120) instead of refusing it."""
    get, set_ = _commander_group("follow", "angle")
    return get, lambda fc, v: set_(fc, math.degrees(wrap_pi(math.radians(v))) if not -180 <= v <= 180 else v)


def _controller() -> tuple[Callable, Callable]:
    names = ("asmc", "pd")
    return (lambda fc: float(names.index(fc.config.controller)), lambda fc, v: _cfg(fc, controller=names[int(v)]))


def _switching() -> tuple[Callable, Callable]:
    names = ("sign", "boundary_layer")
    return _enum_field("switching", names)


def _adaptation() -> tuple[Callable, Callable]:
    return _enum_field("adaptation", ("pure", "dead_zone"))


def _enum_field(field: str, names: tuple[str, ...]) -> tuple[Callable, Callable]:
    def get(fc):
        return float(names.index(getattr(fc.config.asmc, field)))

    def set_(fc, v):
        _cfg(fc, asmc=replace(fc.config.asmc, **{field: names[int(v)]}))

    return get, set_


def _takeoff_alt() -> tuple[Callable, Callable]:
    def set_(fc, v):
        fc.commander.takeoff_altitude = float(v)

    return (lambda fc: fc.commander.takeoff_altitude), set_


def _hover_thrust() -> tuple[Callable, Callable]:
    def get(fc):
        af = fc.config.airframe
        return af.hover_thrust / af.max_collective_thrust

    def set_(fc, v):
        # Thrust maps linearly (docs/conventions.md, Thrust: 1.0 = 4 × rotor maximum); the hover value follows from
        # the airframe.
        raise ParamError("MPC_THR_HOVER is read-only: it follows the airframe (m g / 18.6 N)")

    return get, set_


def _cruise() -> tuple[Callable, Callable]:
    def get(fc):
        return min(fc.config.position.max_horizontal_speed, 1e6)

    def set_(fc, v):
        speed = math.inf if v >= 1e6 else float(v)
        _cfg(fc, position=replace(fc.config.position, max_horizontal_speed=speed))

    return get, set_


def _ka_max() -> tuple[Callable, Callable]:
    def get(fc):
        return min(fc.config.asmc.ka_max, 1e6)

    def set_(fc, v):
        _cfg(fc, asmc=replace(fc.config.asmc, ka_max=float(v)))

    return get, set_


def _scaled(group: str, field: str, scale: float) -> tuple[Callable, Callable]:
    """A parameter in other units than the configuration (e.g. µs on the wire for seconds inside)."""

    def get(fc):
        return float(round(getattr(getattr(fc.config, group), field) * scale))

    def set_(fc, v):
        _cfg(fc, **{group: replace(getattr(fc.config, group), **{field: float(v) / scale})})

    return get, set_


def _circuit_breaker(group: str, field: str, magic: int) -> tuple[Callable, Callable]:
    """PX4's circuit breakers: the magic number disables the feature (the configuration's bool is False)."""

    def get(fc):
        return 0.0 if getattr(getattr(fc.config, group), field) else float(magic)

    def set_(fc, v):
        _cfg(fc, **{group: replace(getattr(fc.config, group), **{field: int(v) != magic})})

    return get, set_


def _bool_field(group: str, field: str) -> tuple[Callable, Callable]:
    def get(fc):
        return 1.0 if getattr(getattr(fc.config, group), field) else 0.0

    def set_(fc, v):
        _cfg(fc, **{group: replace(getattr(fc.config, group), **{field: bool(int(v))})})

    return get, set_


def _envelope(field: str, cast: Callable[[float], float] = float) -> tuple[Callable, Callable]:
    """A field of PX4's envelope (autopilot/control/envelope.py); the paper profile flies without one, so there
    the value is PX4's default for reading and a change is refused."""

    def get(fc):
        return float(getattr(fc.config.envelope or EnvelopeParams(), field))

    def set_(fc, v):
        if fc.config.envelope is None:
            raise ParamError("the paper profile flies without PX4's envelope (start with --profile px4)")
        _cfg(fc, envelope=replace(fc.config.envelope, **{field: cast(v)}))

    return get, set_


def _stick_and_envelope(stick_field: str, envelope_field: str) -> tuple[Callable, Callable]:
    """One PX4 parameter that both the stick modes and the envelope read (PX4 has one value for both): read from the
    stick law, written to both (to the envelope only where the profile has one)."""
    get, set_stick = _stick(stick_field)

    def set_(fc, v):
        set_stick(fc, v)
        if fc.config.envelope is not None:
            _cfg(fc, envelope=replace(fc.config.envelope, **{envelope_field: float(v)}))

    return get, set_


def _build() -> list[Param]:
    out: list[Param] = []
    axes = (("R", 0), ("P", 1), ("Y", 2))
    for name, field, lo, hi, doc in (
        ("ASMC_C", "C", 0.01, 50.0, "sliding-surface gain C (eq. 16)"),
        ("ASMC_K0", "K0", 1e-4, 100.0, "initial switching gain K0 = Ka(0) (eq. 25)"),
        ("ASMC_GAM", "Gamma", 0.0, 100.0, "adaptation rate Γ (eq. 25)"),
    ):
        for suffix, i in axes:
            out.append(Param(f"{name}_{suffix}", REAL32, lo, hi, f"{doc}, axis {suffix}", *_axis("asmc", field, i)))
    out += [
        Param("ASMC_KA_MAX", REAL32, 1e-3, 1e6, "cap on each Ka (1e6 = no cap)", *_ka_max()),
        Param("ASMC_SW", INT32, 0, 1, "switching: 0 sign(s) (paper), 1 boundary layer sat(s/eps)", *_switching()),
        Param("ASMC_ADAPT", INT32, 0, 1, "adaptation: 0 pure (eq. 25), 1 dead zone inside eps", *_adaptation()),
        Param("ASMC_EPS", REAL32, 1e-5, 1.0, "boundary layer / dead zone width eps", *_field("asmc", "boundary_layer")),
        Param(
            "ASMC_GATE",
            INT32,
            0,
            1,
            "adapt only when armed, airborne and not saturated",
            *_bool_field("asmc", "gate_adaptation"),
        ),
        Param("ASMC_LARGE", INT32, 0, 1, "large-error mode near 180 deg", *_bool_field("asmc", "large_error_mode")),
        Param(
            "ATT_CTRL",
            INT32,
            0,
            1,
            "attitude controller: 0 ASMC, 1 PD baseline (disarmed only)",
            *_controller(),
            disarmed_only=True,
        ),
    ]
    for name, field, doc in (("PD_K1", "K1", "PD attitude gain K1"), ("PD_K2", "K2", "PD rate gain K2")):
        for suffix, i in axes:
            out.append(Param(f"{name}_{suffix}", REAL32, 0.0, 500.0, f"{doc}, axis {suffix}", *_axis("pd", field, i)))
    for name, field, doc in (("POS_K3", "K3", "position gain K3"), ("POS_K4", "K4", "velocity gain K4")):
        out.append(Param(f"{name}_XY", REAL32, 0.0, 50.0, f"{doc}, horizontal", *_xy("position", field)))
        out.append(Param(f"{name}_Z", REAL32, 0.0, 50.0, f"{doc}, vertical", *_axis("position", field, 2)))
    out += [
        Param("MPC_THR_HOVER", REAL32, 0.1, 0.9, "normalised hover thrust (offboard thrust mapping)", *_hover_thrust()),
        Param(
            "MPC_XY_CRUISE",
            REAL32,
            0.1,
            1e6,
            "horizontal speed limit, m/s (1e6 = none)",
            *_cruise(),
        ),
        Param("MIS_TAKEOFF_ALT", REAL32, 0.5, 100.0, "take-off altitude above the take-off point, m", *_takeoff_alt()),
        Param("RTL_RETURN_ALT", REAL32, 1.0, 150.0, "RTL return altitude above home, m", *_commander("rtl_altitude")),
        Param("MPC_LAND_SPEED", REAL32, 0.1, 3.0, "landing descent speed, m/s", *_commander("land_speed")),
        Param(
            "COM_DL_LOSS_T",
            REAL32,
            1.0,
            300.0,
            "s (wall) without a GCS heartbeat before the failsafe",
            *_field("failsafe", "gcs_loss_timeout"),
        ),
        Param(
            "NAV_DLL_ACT",
            INT32,
            0,
            3,
            "GCS loss action: 0 off, 1 hold, 2 RTL, 3 land",
            *_field("failsafe", "gcs_loss_action", int),
        ),
        Param(
            "COM_OF_LOSS_T",
            REAL32,
            0.1,
            60.0,
            "s (wall) without offboard setpoints before HOLD",
            *_field("failsafe", "offboard_loss_timeout"),
        ),
        Param(
            "COM_DISARM_LAND", REAL32, 0.0, 20.0, "s on the ground before auto-disarm", *_commander("disarm_after_land")
        ),
        # failures and failsafes (appended: the table's indices never change)
        Param(
            "SYS_FAILURE_EN", INT32, 0, 1, "allow MAV_CMD_INJECT_FAILURE", *_bool_field("failsafe", "failure_injection")
        ),
        Param("BAT_LOW_THR", REAL32, 0.0, 0.5, "low battery level (0..1)", *_field("failsafe", "bat_low")),
        Param("BAT_CRIT_THR", REAL32, 0.0, 0.5, "critical battery level (0..1)", *_field("failsafe", "bat_critical")),
        Param("BAT_EMERGEN_THR", REAL32, 0.0, 0.5, "emergency battery level", *_field("failsafe", "bat_emergency")),
        Param(
            "COM_LOW_BAT_ACT",
            INT32,
            0,
            3,
            "low battery action: 0 warn, 2 land, 3 RTL at critical, land at emergency",
            *_field("failsafe", "low_battery_action", int),
        ),
        Param(
            "EKF2_NOAID_TOUT",
            INT32,
            500_000,
            60_000_000,
            "us of dead reckoning before the position is lost",
            *_scaled("failsafe", "position_loss_delay", 1e6),
        ),
        Param("FD_FAIL_R", REAL32, 0.0, 180.0, "deg of roll that is a loss of control", *_field("failsafe", "fd_roll")),
        Param(
            "FD_FAIL_P", REAL32, 0.0, 180.0, "deg of pitch that is a loss of control", *_field("failsafe", "fd_pitch")
        ),
        Param(
            "FD_FAIL_R_TTRI",
            REAL32,
            0.02,
            5.0,
            "s beyond FD_FAIL_R before it counts",
            *_field("failsafe", "fd_roll_time"),
        ),
        Param(
            "FD_FAIL_P_TTRI",
            REAL32,
            0.02,
            5.0,
            "s beyond FD_FAIL_P before it counts",
            *_field("failsafe", "fd_pitch_time"),
        ),
        Param(
            "CBRK_FLIGHTTERM",
            INT32,
            0,
            999_999,
            "121212: attitude failure only warns; else it terminates",
            *_circuit_breaker("failsafe", "flight_termination", 121212),
        ),
        # orbit (PX4 flight_task_orbit_params.yaml) and follow target (follow_target_params.yaml)
        Param(
            "MC_ORBIT_RAD_MAX",
            REAL32,
            1.0,
            10000.0,
            "maximum orbit radius, m",
            *_commander_group("orbit", "radius_max"),
        ),
        Param(
            "MC_ORBIT_YAW_MOD",
            INT32,
            0,
            4,
            "orbit yaw: 0 centre, 1 initial heading, 2 uncontrolled, 3 tangent, 4 RC",
            *_commander_group("orbit", "yaw_mode", int),
        ),
        Param(
            "FLW_TGT_HT",
            REAL32,
            8.0,
            1e4,
            "follow height above home (3D: the target), m",
            *_commander_group("follow", "height"),
        ),
        Param(
            "FLW_TGT_DST", REAL32, 1.0, 1e4, "follow distance to the target, m", *_commander_group("follow", "distance")
        ),
        Param(
            "FLW_TGT_FA", REAL32, -1e4, 1e4, "follow angle from the target's course, deg clockwise", *_follow_angle()
        ),
        Param(
            "FLW_TGT_RS",
            REAL32,
            0.0,
            1.0,
            "target estimator responsiveness (lower follows faster)",
            *_commander_group("follow", "responsiveness"),
        ),
        Param(
            "FLW_TGT_ALT_M",
            INT32,
            0,
            2,
            "follow altitude: 0 2D, 1 2D + terrain, 2 3D",
            *_commander_group("follow", "altitude_mode", int),
        ),
        Param(
            "FLW_TGT_MAX_VEL",
            REAL32,
            0.0,
            20.0,
            "max tangential speed around the target, m/s",
            *_commander_group("follow", "max_velocity"),
        ),
        # manual control: position and altitude modes (appended, as above); PX4's names, ranges and SITL defaults
        Param(
            "COM_RC_LOSS_T",
            REAL32,
            0.0,
            35.0,
            "s (simulated) without manual control before it is lost",
            *_commander("rc_loss_timeout"),
        ),
        Param(
            "NAV_RCL_ACT",
            INT32,
            0,
            3,
            "manual control loss action: 0 warn, 1 hold, 2 RTL, 3 land",
            *_commander("rc_loss_action", int),
        ),
        Param(
            "COM_RC_IN_MODE",
            INT32,
            0,
            4,
            "manual input: 0 RC, 1 MAVLink, 2/3 RC or MAVLink, 4 none",
            *_commander("rc_in_mode", int),
        ),
        Param("MPC_HOLD_DZ", REAL32, 0.0, 1.0, "stick deadzone (manual modes)", *_stick("hold_deadzone")),
        Param("MPC_XY_MAN_EXPO", REAL32, 0.0, 1.0, "pitch/roll stick expo", *_stick("xy_expo")),
        Param("MPC_Z_MAN_EXPO", REAL32, 0.0, 1.0, "throttle stick expo", *_stick("z_expo")),
        Param("MPC_YAW_EXPO", REAL32, 0.0, 1.0, "yaw stick expo", *_stick("yaw_expo")),
        Param("MPC_VEL_MANUAL", REAL32, 3.0, 20.0, "position mode speed at full stick, m/s", *_stick("vel_manual")),
        Param(
            "MPC_Z_VEL_MAX_UP",
            REAL32,
            0.5,
            8.0,
            "climb rate at full throttle, m/s",
            *_stick_and_envelope("z_vel_max_up", "z_vel_max_up"),
        ),
        Param(
            "MPC_Z_VEL_MAX_DN",
            REAL32,
            0.5,
            4.0,
            "descent rate at zero throttle, m/s",
            *_stick_and_envelope("z_vel_max_dn", "z_vel_max_dn"),
        ),
        Param("MPC_MAN_Y_MAX", REAL32, 0.0, 400.0, "yaw rate at full yaw stick, deg/s", *_stick("yaw_rate_max")),
        Param("MPC_MAN_TILT_MAX", REAL32, 1.0, 90.0, "altitude mode tilt at full stick, deg", *_stick("tilt_max")),
        Param("MPC_HOLD_MAX_XY", REAL32, 0.0, 3.0, "speed below which the position locks, m/s", *_stick("hold_max_xy")),
        Param(
            "MPC_POS_MODE",
            INT32,
            0,
            4,
            "position mode: 0 direct velocity, 4 acceleration based",
            *_stick("pos_mode", int),
        ),
        Param(
            "MPC_ACC_HOR",
            REAL32,
            2.0,
            15.0,
            "position mode acceleration, m/s²",
            *_stick_and_envelope("acc_hor", "acc_hor"),
        ),
        Param("MPC_JERK_MAX", REAL32, 0.5, 500.0, "position mode jerk limit, m/s³", *_stick("jerk_max")),
        Param(
            "MPC_TILTMAX_AIR",
            REAL32,
            20.0,
            89.0,
            "position mode tilt limit, deg",
            *_stick_and_envelope("tilt_max_air", "tilt_max_deg"),
        ),
        Param(
            "MPC_HOLD_MAX_Z", REAL32, 0.0, 3.0, "climb rate below which the altitude locks, m/s", *_stick("hold_max_z")
        ),
        Param(
            "GF_ACTION",
            INT32,
            0,
            5,
            "geofence breach: 0 none, 1 warn, 2 hold, 3 RTL, 4 terminate, 5 land",
            *_field("geofence", "action", int),
        ),
        Param(
            "GF_MAX_HOR_DIST",
            REAL32,
            0.0,
            10000.0,
            "max horizontal distance from home, m (0: off)",
            *_field("geofence", "max_hor_dist"),
        ),
        Param(
            "GF_MAX_VER_DIST",
            REAL32,
            0.0,
            10000.0,
            "max height above home, m (0: off)",
            *_field("geofence", "max_ver_dist"),
        ),
    ]
    # PX4's flight envelope (the px4 profile; appended, the table's indices never change). MPC_Z_VEL_MAX_UP/DN,
    # MPC_ACC_HOR and MPC_TILTMAX_AIR are above, shared with the stick modes as in PX4.
    for name, field, lo, hi, doc in (
        ("MPC_XY_VEL_MAX", "xy_vel_max", 0.0, 20.0, "maximum horizontal speed, m/s"),
        ("MPC_Z_V_AUTO_UP", "z_v_auto_up", 0.5, 8.0, "climb rate in autonomous modes, m/s"),
        ("MPC_Z_V_AUTO_DN", "z_v_auto_dn", 0.5, 4.0, "descent rate in autonomous modes, m/s"),
        ("MPC_ACC_UP_MAX", "acc_up_max", 2.0, 15.0, "upward acceleration of the velocity setpoint, m/s^2"),
        ("MPC_ACC_DOWN_MAX", "acc_down_max", 2.0, 15.0, "downward acceleration of the velocity setpoint, m/s^2"),
        ("MPC_TKO_SPEED", "tko_speed", 1.0, 5.0, "take-off climb rate, m/s"),
        ("MPC_LAND_ALT1", "land_alt1", 0.0, 122.0, "landing: MPC_Z_V_AUTO_DN above this height, m"),
        ("MPC_LAND_ALT2", "land_alt2", 0.0, 122.0, "landing: MPC_LAND_SPEED below this height, m"),
        ("NAV_ACC_RAD", "acceptance_radius", 0.05, 200.0, "acceptance radius of mission items without one, m"),
        ("RTL_DESCEND_ALT", "rtl_descend_alt", 0.0, 200.0, "RTL: height over home before landing, m"),
        ("RTL_LAND_DELAY", "rtl_land_delay", -1.0, 300.0, "RTL: s at RTL_DESCEND_ALT before landing (-1 forever)"),
        ("COM_DISARM_PRFLT", "disarm_preflight", -1.0, 20.0, "s armed without a take-off before disarm (<=0 off)"),
    ):
        out.append(Param(name, REAL32, lo, hi, doc, *_envelope(field)))
    out.append(Param("MPC_YAW_MODE", INT32, 0, 3, "heading: 0 to waypoint, 1 to home, 2 away from home, 3 along "
                     "trajectory", *_envelope("yaw_mode", int)))  # fmt: skip
    return out


class ParamStore:
    """The parameter table of one vehicle: invariant order (indices), typed values, persistence."""

    def __init__(self, fc: FlightController, path: Path | None = None) -> None:
        self.fc = fc
        self.path = path
        self.params = _build()
        self.index = {p.name: i for i, p in enumerate(self.params)}
        if path is not None:
            self._load(path)

    def __len__(self) -> int:
        return len(self.params)

    def value(self, i: int) -> float:
        p = self.params[i]
        v = float(p.get(self.fc))
        return float(round(v)) if p.kind == INT32 else v

    def set(self, name: str, value: float) -> float:
        """Apply a value; returns the value now in force. Raises ParamError (old value kept) when refused."""
        i = self.index.get(name)
        if i is None:
            raise ParamError(f"unknown parameter {name}")
        p = self.params[i]
        if not math.isfinite(value):
            raise ParamError(f"{name}: value must be finite")
        if p.kind == INT32 and value != round(value):
            raise ParamError(f"{name}: integer expected")
        if not p.lo <= value <= p.hi:
            raise ParamError(f"{name}: {value:g} out of range [{p.lo:g}, {p.hi:g}]")
        if p.disarmed_only and self.fc.armed:
            raise ParamError(f"{name} can only be changed while disarmed")
        old = self.fc.config
        try:
            p.set(self.fc, value)
        except (TypeError, ValueError) as exc:  # a dataclass refused the combination
            self.fc.config = old
            raise ParamError(f"{name}: {exc}") from None
        self._save()
        return self.value(i)

    def _save(self) -> None:
        if self.path is None:
            return
        data = {p.name: self.value(i) for i, p in enumerate(self.params)}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=self.path.name, suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                json.dump(data, f, indent=1, sort_keys=True)
            os.replace(tmp, self.path)  # atomic: a crash never leaves a half-written file
        except OSError as exc:  # the value stays in force; only its persistence failed
            log.error("could not save parameters to %s: %s", self.path, exc)

    def _load(self, path: Path) -> None:
        if not path.exists():
            return
        try:
            data = json.loads(path.read_text())
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as exc:
            log.error("parameter file %s ignored: %s", path, exc)
            return
        for name, value in data.items():
            try:
                self.set(str(name), float(value))
            except (ParamError, TypeError, ValueError) as exc:
                log.error("parameter file %s: %s kept at its default: %s", path, name, exc)
