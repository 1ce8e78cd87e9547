"""PX4 parameters this vehicle stores without modelling them: PX4's names, types, defaults, ranges and units.

PX4's integration suite (test/mavsdk_tests) and ground stations such as QGC set or read these names. PX4
answers a PARAM_SET or PARAM_REQUEST_READ of an unknown name with no PARAM_VALUE at all, so a client that waits
for one times out; a vehicle that wants to be driven like PX4 has to hold every name such a client touches. Each
row here is one parameter as PX4 declares it (its module.yaml or *_params.c). ``effect`` says what happens when
the vehicle changes it:

- ``STORED``: kept and reported, no effect on the flight ("stored, no effect here" in docs/px4-compatibility.md).
- ``MODEL``: a suite case depends on what PX4 does with it; the vehicle should act on it (``why`` says which case
  and what it checks). Until it does, it is stored like the others.

``source`` says where the row's numbers come from: ``px4`` (read in PX4's parameter definition), ``px4-ref``
(PX4's parameter reference, not re-read in the source) or ``tests`` (the name is in PX4's test files, the numbers
are not in any PX4 source found: the row's default and range are this project's choice and say so).

This module is data and checks only: the parameter store (autopilot/params.py) holds :data:`STORED_PARAMS` beside
the configuration's parameters, and docs/parameters.md lists them as "stored, no effect here".
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Literal

Kind = Literal["INT32", "REAL32"]


class Effect(enum.Enum):
    STORED = "stored"
    MODEL = "model"


@dataclass(frozen=True)
class StoredParam:
    name: str  # ≤ 16 characters (MAVLink param_id)
    kind: Kind
    default: float
    lo: float
    hi: float
    unit: str
    doc: str
    effect: Effect = Effect.STORED
    why: str = ""  # for MODEL: the suite case and what it checks
    users: tuple[str, ...] = ()  # who touches it: PX4 suite files (test_*.py, autopilot_tester*.py) or "QGC"
    source: Literal["px4", "px4-ref", "tests"] = "px4"

    def check(self, value: float) -> str | None:
        """Why ``value`` is refused, or None: PX4's range and, for INT32, an integer."""
        if not math.isfinite(value):
            return f"{self.name}: value must be finite"
        if self.kind == "INT32" and value != int(value):
            return f"{self.name}: INT32 needs an integer, got {value:g}"
        if not self.lo <= value <= self.hi:
            return f"{self.name}: {value:g} is outside [{self.lo:g}, {self.hi:g}]"
        return None


I: Kind = "INT32"
R: Kind = "REAL32"
_M = Effect.MODEL
_T = "autopilot_tester.py"
_GEO = ("test_multicopter_emergency_geofence.py", "test_multicopter_contingency_geofence.py")
_RTL = ("autopilot_tester_rtl.py", "test_multicopter_rtl.py", "test_multicopter_rtl_with_geofence.py")


def _outputs() -> tuple[StoredParam, ...]:
    """PWM limits of the outputs: PX4 SITL's simulated outputs use fixed values (autopilot/actuator_outputs.py),
    the functions PWM_MAIN_FUNCn are modelled there."""
    rows: list[StoredParam] = []
    for n in range(1, 9):
        rows.append(
            StoredParam(
                f"PWM_MAIN_MIN{n}",
                I,
                1000,
                800,
                1400,
                "us",
                f"output {n} minimum PWM",
                users=("QGC",),
                source="px4-ref",
            )
        )
        rows.append(
            StoredParam(
                f"PWM_MAIN_MAX{n}",
                I,
                2000,
                1600,
                2200,
                "us",
                f"output {n} maximum PWM",
                users=("QGC",),
                source="px4-ref",
            )
        )
        rows.append(
            StoredParam(
                f"PWM_MAIN_DIS{n}",
                I,
                900,
                0,
                2200,
                "us",
                f"output {n} PWM when disarmed",
                users=("QGC",),
                source="px4-ref",
            )
        )
    return tuple(rows)


STORED_PARAMS: tuple[StoredParam, ...] = (
    # --- commander: failsafes ---------------------------------------------------------------------------------
    StoredParam(
        "COM_RCL_EXCEPT",
        I,
        0,
        0,
        31,
        "",
        "RC loss exceptions (bitmask): 1 Mission, 2 Hold, 4 Offboard, 8 External mode, 16 Altitude cruise",
        _M,
        "test_multicopter_offboard (x3) set 4 (Offboard): no RC-loss failsafe while in Offboard without a "
        "manual control link; other modes keep it",
        (_T, "test_multicopter_offboard.py"),
        "px4-ref",
    ),
    # --- estimator ----------------------------------------------------------------------------------------------
    StoredParam(
        "EKF2_HGT_REF",
        I,
        1,
        0,
        3,
        "",
        "height reference: 0 baro, 1 GNSS, 2 range sensor, 3 vision",
        _M,
        "test_multicopter_failsafe baro/gps (x6): a mission continues when the baro is lost or stuck with "
        "either reference, and a GPS loss lands (baro 300 s, GNSS 180 s) — the height falls back to the "
        "other source",
        (_T, "test_multicopter_failsafe.py"),
        "px4-ref",
    ),
    StoredParam(
        "SENS_BAR_AUTOCAL",
        I,
        1,
        0,
        1,
        "",
        "baro auto-calibration against GNSS height",
        users=("test_param_ftp.py",),
        source="px4-ref",
    ),
    # --- position controller (stored: this vehicle's position loop has its own gains, POS_K*) ---------------
    StoredParam(
        "MPC_XY_P",
        R,
        0.95,
        0.0,
        2.0,
        "",
        "horizontal position P gain",
        users=("test_param_ftp.py", "QGC"),
        source="px4-ref",
    ),
    StoredParam("MPC_Z_P", R, 1.0, 0.0, 1.5, "", "vertical position P gain", users=("QGC",), source="px4-ref"),
    StoredParam(
        "MC_AIRMODE",
        I,
        0,
        0,
        2,
        "",
        "air mode: 0 off, 1 roll/pitch, 2 roll/pitch/yaw",
        users=("test_multicopter_failure_injection.py",),
        source="px4-ref",
    ),
    StoredParam(
        "CA_FAILURE_MODE",
        I,
        0,
        0,
        1,
        "",
        "motor failure handling: 0 ignore, 1 remove the motor (and its opposite) from the allocation",
        users=("test_multicopter_failure_injection.py",),
        source="px4-ref",
    ),
    # --- geofence ---------------------------------------------------------------------------------------------
    StoredParam(
        "GF_SOURCE",
        I,
        0,
        0,
        1,
        "",
        "geofence position source: 0 global position estimate, 1 raw GNSS",
        _M,
        "test_multicopter_emergency_geofence::..._exclusion_circle_..._gnss_source sets 1 (the estimate "
        "and GNSS agree in simulation, so the case passes either way)",
        _GEO,
    ),
    StoredParam(
        "GF_PRE_ACTION",
        I,
        2,
        1,
        5,
        "",
        "pre-geofence action (areas of that level only): 1 warning, 2 hold, 3 return, 5 land",
    ),
    # --- return -----------------------------------------------------------------------------------------------
    StoredParam(
        "RTL_CONE_ANG",
        I,
        45,
        0,
        90,
        "deg",
        "half-angle of the return altitude cone (0 always climb to RTL_RETURN_ALT, 90 only to RTL_DESCEND_ALT)",
        users=("QGC",),
    ),
    StoredParam(
        "RTL_MIN_DIST", R, 10.0, 0.5, 10000.0, "m", "within this distance the return altitude comes from the cone"
    ),
    StoredParam("RTL_LOITER_RAD", R, 80.0, 25.0, 10000.0, "m", "loiter radius of the return descent"),
    StoredParam("RTL_PLD_MD", I, 0, 0, 2, "", "return precision landing: 0 off, 1 opportunistic, 2 required"),
    StoredParam("RTL_TIME_FACTOR", R, 1.1, 1.0, 2.0, "", "return time estimate safety factor"),
    StoredParam("RTL_TIME_MARGIN", I, 100, 0, 3600, "s", "return time estimate safety margin"),
    StoredParam(
        "RTL_APPR_FORCE",
        I,
        0,
        0,
        1,
        "",
        "return only to destinations with a VTOL approach",
        users=("autopilot_tester_rtl.py",),
    ),
    StoredParam(
        "MIS_TKO_LAND_REQ",
        I,
        0,
        0,
        5,
        "",
        "mission take-off/landing requirement: 0 none, 1 take-off, "
        "2 landing, 3 both, 4 both or neither, 5 landing if take-off",
        users=("autopilot_tester_rtl.py",),
        source="px4-ref",
    ),
    StoredParam("NAV_LOITER_RAD", R, 80.0, 25.0, 10000.0, "m", "loiter radius (fixed-wing)", source="px4-ref"),
    # --- what QGC reads on connection ---------------------------------------------------------------------------
    StoredParam(
        "SYS_AUTOSTART", I, 0, 0, 9999999, "", "airframe (autostart script) number", users=("QGC",), source="px4-ref"
    ),
    StoredParam(
        "SYS_AUTOCONFIG",
        I,
        0,
        0,
        2,
        "",
        "reset parameters on next boot: 1 airframe, 2 all",
        users=("QGC",),
        source="px4-ref",
    ),
    StoredParam(
        "RC_MAP_FLTMODE",
        I,
        0,
        0,
        18,
        "",
        "RC channel of the flight mode switch (0 none)",
        users=("QGC",),
        source="px4-ref",
    ),
    StoredParam("BAT1_N_CELLS", I, 0, 0, 16, "", "battery 1 cells in series", users=("QGC",), source="px4-ref"),
    StoredParam(
        "BAT1_V_CHARGED", R, 4.05, 0.0, 10.0, "V", "battery 1 full cell voltage", users=("QGC",), source="px4-ref"
    ),
    StoredParam(
        "BAT1_V_EMPTY", R, 3.6, 0.0, 10.0, "V", "battery 1 empty cell voltage", users=("QGC",), source="px4-ref"
    ),
    *_outputs(),
)

BY_NAME: dict[str, StoredParam] = {p.name: p for p in STORED_PARAMS}


def table_errors(rows: tuple[StoredParam, ...] = STORED_PARAMS) -> list[str]:
    """What is wrong with the table: duplicate or over-long names, defaults outside their range, MODEL rows
    without a reason. Empty when it is sound."""
    errors: list[str] = []
    seen: set[str] = set()
    for p in rows:
        if p.name in seen:
            errors.append(f"{p.name}: listed twice")
        seen.add(p.name)
        if not 0 < len(p.name) <= 16 or p.name != p.name.upper():
            errors.append(f"{p.name}: a MAVLink param_id is 1-16 upper-case characters")
        if p.lo > p.hi:
            errors.append(f"{p.name}: empty range")
        why = p.check(p.default)
        if why:
            errors.append(f"default {why}")
        if p.effect is Effect.MODEL and not p.why:
            errors.append(f"{p.name}: MODEL without the case that needs it")
    return errors
