"""The flight controller: one object stepped with the simulator link's sensor messages, returning motor commands.

Per control period: state from the feedback source → waypoint guidance → position loop (thrust and raw attitude
command) → attitude reference model (D̄, Ω̄, dΩ̄/dt) → attitude law (ASMC or PD baseline) → allocation. The
in-process runner and the Zenoh-connected process step this same object with the same decoded messages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import NamedTuple

from autopilot.actuator_outputs import UNSET, OutputParams, set_actuators
from autopilot.battery import Battery, BatteryParams
from autopilot.checks import VehicleFacts, arming_refusal
from autopilot.commander import (
    SEVERITY_CRITICAL,
    SEVERITY_INFO,
    SEVERITY_WARNING,
    Commander,
    CommanderParams,
    MissionProgress,
    News,
    OffboardTarget,
    Setpoint,
)
from autopilot.common.airframe import Airframe
from autopilot.common.compiled import python_class
from autopilot.common.failures import AUTOPILOT_UNITS, SIMULATOR_UNITS, Failure, Kind, Scheduled, Unit
from autopilot.common.fence import Geofence
from autopilot.common.geo import DEFAULT_HOME, GeoPoint
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import LandedState, Mode
from autopilot.common.rotations import (
    QUAT_IDENTITY,
    dcm_from_quat,
    euler_zyx_from_quat,
    gibbs_from_dcm,
    quat_from_dcm,
    quat_normalize,
    rotation_angle,
    yaw_from_quat,
)
from autopilot.common.scenario_file import CONTROLLERS, FEEDBACK
from autopilot.common.simlink.messages import (
    FLAG_AIRBORNE,
    FLAG_ARMED,
    FLAG_FAILSAFE,
    FLAG_FINISHED,
    FLAG_LARGE_ERROR,
    FLAG_SATURATED,
    STATE_SIZE,
    ActuatorControls,
    ControllerState,
    HilGps,
    HilSensor,
    Odometry,
    Slots,
)
from autopilot.control import asmc, envelope, follow, pd, reference
from autopilot.control.allocation import allocate
from autopilot.control.guidance import Waypoint, WaypointGuidance
from autopilot.control.orbit import Orbit
from autopilot.control.position import (
    PositionParams,
    ThrustAttitude,
    position_command,
    thrust_attitude,
    thrust_attitude_envelope,
)
from autopilot.control.sticks import Sticks
from autopilot.estimation.estimator import Estimator, EstimatorParams
from autopilot.failsafe import QUIET, TERMINATE, Decision, FailsafeParams, Failsafes, Link, VehicleView
from autopilot.failure_params import FailureMagnitudes
from autopilot.geofence import GeofenceParams
from autopilot.health import NAMES as HEALTH_NAMES
from autopilot.health import HealthParams, SensorHealth
from autopilot.mission import DEFAULT_ACCEPTANCE_RADIUS
from autopilot.modes.hold import HoldTask
from autopilot.modes.orbit import OrbitTask
from autopilot.modes.registry import MODES, spec
from autopilot.paramspec import derived, enum, optional, own
from autopilot.sdlog import LoggerParams

_NAN3 = (math.nan, math.nan, math.nan)


@python_class
@dataclass(frozen=True)
class FlightControllerConfig:
    controller: str = own(
        "asmc",
        "ATT_CTRL",
        doc="attitude controller: 0 ASMC (the paper's), 1 PD baseline (IMAV-M's)",
        conv=enum(CONTROLLERS),
        disarmed_only=True,
    )
    asmc: asmc.AsmcParams = field(default_factory=asmc.AsmcParams)
    pd: pd.PdParams = field(default_factory=pd.PdParams)
    reference: reference.ReferenceParams = field(default_factory=reference.ReferenceParams)
    position: PositionParams = field(default_factory=PositionParams)
    # the controller's model of the vehicle
    airframe: Airframe = derived(
        Airframe,
        "MPC_THR_HOVER",
        0.1,
        0.9,
        "",
        "normalised hover thrust (offboard thrust mapping)",
        get=lambda af: af.hover_thrust / af.max_collective_thrust,
        why="MPC_THR_HOVER is read-only: it follows the airframe (m g / 18.6 N)",
    )
    control_period: float = 0.01  # s (paper: 100 Hz)
    feedback: str = "truth"  # "truth": ideal feedback from ODOMETRY (the paper); "estimated": from the sensors
    estimator: EstimatorParams = field(default_factory=EstimatorParams)
    home: GeoPoint = DEFAULT_HOME  # origin of the local NED frame
    airborne_altitude: float = 0.05  # m above the take-off point, for the adaptation gating
    commander: CommanderParams = field(default_factory=CommanderParams)
    failsafe: FailsafeParams = field(default_factory=FailsafeParams)
    geofence: GeofenceParams = field(default_factory=GeofenceParams)
    health: HealthParams = field(default_factory=HealthParams)
    battery: BatteryParams = field(default_factory=BatteryParams)  # the pack and PX4's battery simulator
    failures: tuple[Scheduled, ...] = ()  # a scenario's [[faults]]; the autopilot applies its own units (battery)
    failure_magnitudes: FailureMagnitudes = field(default_factory=FailureMagnitudes)  # SYS_FAIL_{G,A}_*
    outputs: OutputParams = field(default_factory=OutputParams)  # PWM_MAIN_FUNCn
    # PX4's flight envelope (the px4 profile); None: the paper's
    envelope: envelope.EnvelopeParams | None = optional(
        envelope.EnvelopeParams, "the paper profile flies without PX4's envelope (start with --profile px4)"
    )
    mission_ack_repeats: int = own(
        3, "MIS_ACK_RPT", 0, 10, "", "extra copies of a mission upload's final ACK and of each download answer (0: off)"
    )
    logger: LoggerParams = field(default_factory=LoggerParams)  # the ULog logger's SDLOG_* (autopilot/ulog/)

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, not {self.controller!r}")
        if self.feedback not in FEEDBACK:
            raise ValueError(f"feedback must be one of {FEEDBACK}, not {self.feedback!r}")
        if not self.control_period > 0:
            raise ValueError("control_period must be positive")


class VehicleState(NamedTuple):
    """What the controller believes: NED position and velocity, attitude quaternion, body rates."""

    position: Vec3
    velocity: Vec3
    q: tuple[float, float, float, float]
    rates: Vec3


class AttitudeOutput(NamedTuple):
    """One step of the attitude law (NaN s and Ka for the PD baseline)."""

    torque: Vec3
    s: Vec3
    Ka: Vec3
    gibbs: Vec3
    large: bool
    error_angle: float


class FlightController:
    """The flight controller. Its public methods are the operations the MAVLink services may use
    (autopilot/mavlink/port.py names exactly which); everything else is stepped by the node."""

    def __init__(
        self, config: FlightControllerConfig, mission: Sequence[Waypoint] = (), auto_start: bool = False
    ) -> None:
        self.config = config
        self.auto_start = auto_start  # arm and fly the mission at the first state estimate (headless runs)
        self.guidance = WaypointGuidance(tuple(mission))
        # the commander, its tasks and the failsafes read the one configuration in force, so a parameter set
        # (which replaces ``config`` whole) takes effect on the next step
        self.commander = Commander(lambda: self.config, self.guidance)
        self.ref = reference.restart(QUAT_IDENTITY)
        self.asmc_state = asmc.initial_state(config.asmc)
        self.saturated = False
        self.state: VehicleState | None = None
        self.time = 0.0  # s, simulated time of the last step
        self.failsafe: str | None = None  # reason, while a failsafe is active
        self.last_sensor: HilSensor | None = None  # the HIL_SENSOR of the last step (telemetry: HIGHRES_IMU, ...)
        self.last_actuators: ActuatorControls | None = None  # the motor outputs of the last step (SERVO_OUTPUT_RAW)
        self.last_setpoint: Setpoint | None = None  # the commander's setpoint of the last step (the ULog logger)
        self._idle = True
        self._last_stamp: int | None = None  # µs, the previous step's HilSensor.time_usec (see step)
        self._law_invalid = 0  # non-finite attitude-law samples not reported yet (see _law_refused)
        self._law_invalid_reported: float | None = None  # s, the last such report
        self.battery = Battery(lambda: self.config.battery)
        self.health = SensorHealth(config.health)
        self.failsafes = Failsafes(lambda: self.config)
        self._silence: dict[Link, float | None] = {}  # what the MAVLink services report (report_link)
        self._lost_imu: list[str] = []  # IMU sensors that failed on this step, for the failsafe
        self.actuator_set: tuple[float, ...] = UNSET  # DO_SET_ACTUATOR's six values (NaN: unset)
        self._to_simulator: list[Failure] = []  # failures for the simulator, sent before the next actuator message
        self._forwarded_at = -math.inf  # s, the step whose answer last carried failures to the simulator
        self._scheduled = [s for s in config.failures if s.failure.unit in AUTOPILOT_UNITS]
        self.speed_override: float | None = None  # m/s, see set_cruise_speed
        self._v_sp: Vec3 | None = None  # the envelope's last velocity setpoint (None: start at the vehicle's)
        self._v_int: Vec3 = ZERO3  # the envelope's velocity integral, m/s² (PX4 MPC_*_VEL_I_ACC)
        self.estimator = (
            Estimator(config.estimator, config.home, config.control_period) if config.feedback == "estimated" else None
        )

    # --- state machine ------------------------------------------------------------------------------------------

    @property
    def armed(self) -> bool:
        return self.commander.armed

    @property
    def mode(self) -> Mode:
        return self.commander.mode

    @property
    def available_modes(self) -> tuple[Mode, ...]:
        """The modes this vehicle flies, as AVAILABLE_MODES lists them: every row of the mode registry."""
        return tuple(MODES)

    def facts(self) -> VehicleFacts:
        """The view the arming checks and mode requirements judge (autopilot/checks.py)."""
        failed = self.health.failed()
        st, sticks = self.state, self.commander.manual.sticks
        return self.commander.facts()._replace(
            has_state=st is not None,
            failsafe=self.failsafe,
            failed_sensor=HEALTH_NAMES[failed[0]] if failed else None,
            fence_breach=self.failsafes.fence.outside(st.position) if st is not None else None,
            fence_margin=self.failsafes.fence.margin(st.position) if st is not None else None,
            mission_fence=(
                self.failsafes.fence.mission_outside(self.guidance.waypoints[self.guidance.active :], st.position)
                if st is not None and self.mode is Mode.MISSION and not self.armed
                else None
            ),
            throttle=sticks.throttle if sticks is not None and self.commander.manual.present else None,
            arm_throttle=spec(self.mode).requires.arm_throttle,
        )

    def arming_refusal(self) -> str | None:
        """Why arming is refused now, or None: SYS_STATUS's pre-arm bit is this being None while disarmed."""
        return arming_refusal(self.facts())

    def arm(self, force: bool = False) -> tuple[bool, str]:
        """Arm at the current state: reference restarted at the current attitude, Ka = K0 (docs/conventions.md,
        Controller)."""
        if self.armed and self.state is not None:
            return True, "already armed"
        why = arming_refusal(self.facts(), force)
        if why is not None or self.state is None:
            return False, why or "arming refused: no state estimate yet"
        ok, text = self.commander.arm(self.state.position, yaw_from_quat(self.state.q))
        self._restart_attitude()
        self.asmc_state = asmc.initial_state(self.config.asmc)
        self.failsafes.reset(self.commander.manual.present)
        return ok, text

    def disarm(self, force: bool = False) -> tuple[bool, str]:
        return self.commander.disarm(force)

    def set_mode(self, mode: Mode) -> tuple[bool, str]:
        if self.state is None:
            return False, "no state estimate yet"
        ok, why = self.commander.set_mode(mode, self.state.position, yaw_from_quat(self.state.q))
        return ok, why

    def set_cruise_speed(self, speed: float | None) -> None:
        """A temporary horizontal speed limit (DO_CHANGE_SPEED, a mission's speed item, DO_REPOSITION), m/s, on top
        of MPC_XY_CRUISE (the configuration, which it does not change); None returns to the configured one."""
        if speed is not None and not 0.0 < speed <= 100.0:
            raise ValueError(f"speed {speed} m/s out of (0, 100]")
        self.speed_override = speed

    def position(self) -> Vec3:
        return self.state.position if self.state is not None else ZERO3

    @property
    def acceptance_radius(self) -> float:
        """Default acceptance radius of uploaded mission items, m: NAV_ACC_RAD in PX4's envelope."""
        e = self.config.envelope
        return e.acceptance_radius if e is not None else DEFAULT_ACCEPTANCE_RADIUS

    @property
    def landed(self) -> LandedState:
        return self.commander.landed

    @property
    def home(self) -> GeoPoint:
        return self.config.home

    def set_takeoff_altitude(self, altitude: float) -> None:
        """Metres above the take-off point for the next TAKEOFF (a takeoff command's): MIS_TAKEOFF_ALT becomes it."""
        self.config = replace(self.config, commander=replace(self.config.commander, takeoff_altitude=altitude))

    @property
    def mission_ack_repeats(self) -> int:
        """MIS_ACK_RPT: extra copies of a mission upload's final ACK and of each download answer."""
        return self.config.mission_ack_repeats

    def reposition(self, target: Vec3, yaw: float) -> tuple[bool, str]:
        """Fly to the NED ``target`` and hold there (DO_REPOSITION); NaN ``yaw`` keeps the heading. A target the
        geofence does not allow is accepted but not flown to (PX4's navigator): the vehicle holds where it is."""
        com = self.commander
        if com.armed and com.airborne and not self.failsafes.fence.allows(target):
            com.report("Reposition is outside geofence", SEVERITY_CRITICAL)
            return (True, "already holding") if com.mode is Mode.HOLD else self.set_mode(Mode.HOLD)
        return com.reposition(target, yaw)

    def start_orbit(
        self, center: tuple[float, float] | None, z: float, radius: float, velocity: float, yaw_behaviour: float
    ) -> tuple[bool, str]:
        """DO_ORBIT (centre north/east and NED z; NaN or None: keep, see Commander.start_orbit)."""
        if self.state is None:
            return False, "no state estimate yet"
        if self.mode is not Mode.ORBIT:
            ok, why = self.set_mode(Mode.ORBIT)
            if not ok:
                return ok, why
        text = self.commander.task_of(OrbitTask).apply(
            center, z, radius, velocity, yaw_behaviour, yaw_from_quat(self.state.q)
        )
        return True, text

    @property
    def orbit(self) -> Orbit | None:
        """The orbit flown, while in ORBIT mode (ORBIT_EXECUTION_STATUS)."""
        return self.commander.task_of(OrbitTask).circle if self.commander.mode is Mode.ORBIT else None

    def follow_target(self, position: Vec3 | None, velocity: Vec3 | None) -> None:
        """A FOLLOW_TARGET position (and velocity, if it has one), NED, stamped with the controller's time; None
        when the stream is lost."""
        com = self.commander
        if position is None:
            com.target = None
        else:
            rsp = self.config.commander.follow.responsiveness
            com.target = follow.fuse(com.target, position, velocity, self.time, rsp)

    def set_offboard(self, target: OffboardTarget | None) -> None:
        """The newest valid offboard setpoint, or None when the stream is lost."""
        self.commander.offboard = target

    def report_link(self, link: Link, silence: float | None) -> None:
        """A MAVLink service's report: wall seconds since ``link`` was last heard (None: never). The failsafe
        decides what it means on the next step."""
        self._silence[link] = silence

    def set_manual_control(self, sticks: Sticks) -> bool:
        """The newest valid MANUAL_CONTROL input, stamped with the simulated time of the last step (the loss timer
        COM_RC_LOSS_T runs on it); False when COM_RC_IN_MODE takes no MAVLink manual control."""
        return self.commander.manual_input(sticks, self.time)

    def take_news(self) -> News:
        """What happened since the last call, for the ground station (one consumer: autopilot/mavlink/interface.py,
        or the node's log when there is no MAVLink)."""
        return self.commander.take_news()

    def mission_progress(self) -> MissionProgress:
        return self.commander.mission_progress()

    def load_mission(self, waypoints: tuple[Waypoint, ...], current: int = 0, new: bool = True) -> None:
        """Replace the mission (``new``: an upload or a clear) or move its current item; MISSION mode flies on from
        the vehicle's position, or holds there when the mission is now empty."""
        index = next((i for i, w in enumerate(waypoints) if w.seq >= current), len(waypoints))
        if new:
            self.speed_override = None
        st = self.state
        self.commander.load_mission(
            waypoints,
            index,
            new,
            st.position if st is not None else None,
            yaw_from_quat(st.q) if st is not None else 0.0,
        )

    def load_geofence(self, fence: Geofence) -> None:
        """The fence to enforce from the next step (an empty one: only GF_MAX_HOR_DIST / GF_MAX_VER_DIST)."""
        self.failsafes.fence.fence = fence
        self.commander.fence = fence

    def load_rally_points(self, points: tuple[Vec3, ...]) -> None:
        """NED rally points: RTL goes to the closest of them and home."""
        self.commander.rally_points = tuple(points)

    # --- failures (MAV_CMD_INJECT_FAILURE, or a scenario's schedule) ------------------------------------------

    @property
    def failure_injection_enabled(self) -> bool:
        return self.config.failsafe.failure_injection

    def set_actuators(self, values: tuple[float, ...]) -> None:
        """DO_SET_ACTUATOR (checked values, NaN unchanged): the peripheral outputs' actuator set."""
        self.actuator_set = set_actuators(self.actuator_set, values)

    def _mission_requests(self) -> None:
        """What a passed mission item asks of the vehicle besides flying: DO_SET_ACTUATOR values (checked at
        upload), a disarm (refused in the air unless forced, as PX4's commander refuses it)."""
        out = self.commander.out
        if out.actuators:
            self.set_actuators(out.actuators)
            out.actuators = ()
        if out.disarm is not None:
            ok, why = self.commander.disarm(force=out.disarm, why="disarmed by mission item")
            out.disarm = None
            if not ok:
                self.commander.report(why, SEVERITY_WARNING)

    def failure_magnitude(self, unit: Unit, kind: Kind) -> float | None:
        """SYS_FAIL_{G,A}_*: the size of an IMU bias, noise or drift injected without one (None: no such failure)."""
        return self.config.failure_magnitudes.of(unit, kind)

    def inject_failure(self, f: Failure) -> tuple[bool, str]:
        """Put a failure in force where it lives: battery here, sensors, GPS and motors in the simulator (sent with
        the next step's answer). MAVLink-link failures belong to the MAVLink interface, not here."""
        if not self.config.failsafe.failure_injection:
            return False, "failure injection disabled (SYS_FAILURE_EN = 0)"
        if f.unit in SIMULATOR_UNITS:
            self._to_simulator.append(f)
        elif f.unit is Unit.BATTERY:
            self.battery.wrong = self._wrong_charge() if f.kind is Kind.WRONG else None
        else:
            return False, f"{f.name}: not a failure of the flight controller"
        self.commander.report(f"failure injected: {f.name}", SEVERITY_WARNING)
        return True, f.name

    def _wrong_charge(self) -> float:
        """What ``battery wrong`` reports: a charge just below the critical threshold, as PX4 SITL does."""
        return max(0.0, self.config.failsafe.bat_critical - 0.01)

    def take_simulator_failures(self) -> list[Failure]:
        """The failures to forward to the simulator, once (with this step's answer)."""
        out, self._to_simulator = self._to_simulator, []
        if out:
            self._forwarded_at = self.time
        return out

    def failures_in_force(self) -> bool:
        """Every failure injected shows in the last sensor sample stepped: the simulator applies those forwarded
        with a step's answer from the next sample on."""
        return not self._to_simulator and self.time > self._forwarded_at

    def enter_failsafe(self, reason: str) -> None:
        """Loss of the simulator link: with no sensor data there is nothing to fly on, so the motors stop."""
        self.failsafe = reason
        self.auto_start = False
        self.commander.disarm(force=True)

    def _restart_attitude(self) -> None:
        assert self.state is not None
        self.ref = reference.restart(self.state.q, self.state.rates)

    # --- one control period -------------------------------------------------------------------------------------

    def estimate(self, sensor: HilSensor, gps: HilGps | None, truth: Odometry | None) -> VehicleState | None:
        """The state to control on, or None while the estimator is not initialised."""
        if self.estimator is not None:
            e = self.estimator.update(sensor, gps)
            return VehicleState(e.position, e.velocity, e.q, e.rates) if e.valid else None
        if truth is None:
            raise ValueError("truth feedback needs ODOMETRY in every step")
        return VehicleState(truth.position, truth.velocity, quat_normalize(truth.q), truth.rates)

    def step(
        self, sensor: HilSensor, gps: HilGps | None = None, truth: Odometry | None = None
    ) -> tuple[ActuatorControls, ControllerState]:
        """One control period: state → setpoint → (idle, or position loop → attitude law → allocation)."""
        self.last_sensor = sensor
        st = self.estimate(sensor, gps, truth)
        t_us = sensor.time_usec
        # The interval the reference model, Ka and the battery integrate over: the measured one since the previous
        # step's sample (in real time a sample can be late or lost), clamped to [0.5, 3] Ts; the nominal Ts on the
        # first step, after a gap (> 10 Ts: a stall, not jitter), when the stamp did not advance, and when within
        # 1 µs of Ts (so lockstep, 10 000 µs apart exactly, stays bit-identical).
        cfg = self.config
        ts = cfg.control_period
        gap_us = t_us - self._last_stamp if self._last_stamp is not None else 0
        self._last_stamp = t_us
        dt = min(max(gap_us * 1e-6, 0.5 * ts), 3.0 * ts)
        if not 0 < gap_us <= 10e6 * ts or abs(gap_us - 1e6 * ts) <= 1.0:
            dt = ts
        if st is None:
            return self._no_state_output(t_us)
        self.state = st
        self.time = t = t_us * 1e-6
        com = self.commander
        self.battery.simulate(com.armed, dt)
        self._watch_health(sensor, gps)
        manual_lost = com.watch_manual(t)
        decision = self.failsafes.update(self._view(st, manual_lost))
        if decision is not QUIET:
            self._apply(decision)
        com.position_valid = self.failsafes.position_valid
        if self.auto_start:
            self._auto_start()
        sp = com.setpoint(t, st.position, st.velocity, yaw_from_quat(st.q))
        self._mission_requests()
        self.last_setpoint = sp
        airborne = st.position[2] < com.ground_z - cfg.airborne_altitude
        self._follow_setpoint_news(sp)
        if sp.idle:
            return self._idle_output(t_us, st, airborne)
        self._idle = False
        cmd, rate_ff = self._thrust_attitude(sp, st, dt)
        law = self._attitude_law(st, airborne, dt)
        af = cfg.airframe
        alloc = allocate(af, cmd.thrust, law.torque)
        self.battery.update(cmd.thrust / af.hover_thrust, dt)
        self.saturated = alloc.saturated
        ref = self.ref
        q_cmd = quat_from_dcm(cmd.D_bar)
        self.ref = reference.step(cfg.reference, ref, q_cmd, dt, rate_ff)
        flags = (
            FLAG_ARMED
            | (FLAG_AIRBORNE if airborne else 0)
            | (FLAG_SATURATED if alloc.saturated else 0)
            | (FLAG_LARGE_ERROR if law.large else 0)
            | (FLAG_FINISHED if self.guidance.finished else 0)
        )
        # Laid out as messages.Slots (a test checks the order against the slot table).
        values = (
            *law.s,
            *law.Ka,
            *law.torque,
            *ref.q,
            *ref.rate,
            *ref.accel,
            *law.gibbs,
            *q_cmd,
            cmd.thrust,
            float(self.guidance.active),
            float(flags),
            law.error_angle,
            *st.position,
            *st.q,
        )
        self.last_actuators = ActuatorControls(t_us, alloc.commands, True)
        return self.last_actuators, ControllerState(t_us, values)

    # --- the stages of one step ---------------------------------------------------------------------------------

    def _auto_start(self) -> None:
        if self.auto_start and not self.armed:
            self.auto_start = False
            if self.arm()[0]:
                self.set_mode(Mode.MISSION)

    def _watch_health(self, sensor: HilSensor, gps: HilGps | None) -> None:
        """Scheduled failures, then sensor health from the HIL messages (both feedback modes)."""
        while self._scheduled and self._scheduled[0].at <= self.time + 1e-9:
            f = self._scheduled.pop(0).failure
            self.battery.wrong = self._wrong_charge() if f.kind is Kind.WRONG else None
            self.commander.report(f"failure scheduled: {f.name}", SEVERITY_WARNING)
        com = self.commander
        est = self.estimator
        if est is not None:
            self.health.rejected = est.rejecting
        if self._lost_imu:
            self._lost_imu = []
        for unit, ok, why in self.health.update(self.time, sensor, gps):
            name = HEALTH_NAMES[unit]
            if ok:
                com.report(f"{name} recovered", SEVERITY_INFO)
            else:
                com.report(f"{name} #0 fail: {why}", SEVERITY_CRITICAL)
            if not ok and unit in (Unit.GYRO, Unit.ACCEL):
                self._lost_imu.append(name)
            if est is not None:  # a sensor judged failed (stuck, off, garbage) is not fused until it recovers
                est.ignore = frozenset(self.health.failed())

    def _view(self, st: VehicleState, manual_lost: bool) -> VehicleView:
        """The failsafes' one view of the vehicle, this step."""
        com = self.commander
        roll, pitch, _ = euler_zyx_from_quat(st.q)
        return VehicleView(
            t=self.time,
            armed=com.armed,
            airborne=st.position[2] < com.ground_z - self.config.airborne_altitude,
            mode=com.mode,
            gps_healthy=self.health.healthy(Unit.GPS),
            battery_remaining=self.battery.remaining,
            roll=roll,
            pitch=pitch,
            position=st.position,
            landed=com.landed,
            flying=com.airborne,
            manual_present=com.manual.present,
            manual_lost=manual_lost,
            lost_imu=" and ".join(self._lost_imu),
            silence=tuple(self._silence.items()),
            repositioning=com.mode is Mode.HOLD and com.task_of(HoldTask).leg is not None,
        )

    def _apply(self, d: Decision) -> None:
        """The failsafes' decision: every report to the ground station, then the one action."""
        com = self.commander
        for r in d.reports:
            if r.text:
                com.report(r.text, r.severity)
        if d.offboard_lost:
            com.offboard = None
        if d.action == TERMINATE:
            com.disarm(force=True)
        elif d.hold_here and com.mode is Mode.HOLD:
            com.reposition(None, math.nan)
        elif isinstance(d.action, Mode) and not self.set_mode(d.action)[0] and d.action in (Mode.HOLD, Mode.RTL):
            self.set_mode(Mode.LAND)  # PX4's failsafe fallback: a mode that cannot run (no position) → land

    def _follow_setpoint_news(self, sp: Setpoint) -> None:
        """A mission's new speed limit, and the attitude reference restart on a mode switch or on leaving idle
        (docs/conventions.md, Controller: on arming and on every mode switch)."""
        if sp.speed_limit is not None:
            self.set_cruise_speed(sp.speed_limit)
        if sp.mode_changed or (self._idle and not sp.idle):
            self._restart_attitude()
            self._v_sp = None  # PX4 starts a new trajectory at the vehicle's velocity

    def _no_state_output(self, t_us: int) -> tuple[ActuatorControls, ControllerState]:
        values: list = [0.0] * STATE_SIZE
        values[Slots.flags] = float(FLAG_FAILSAFE if self.failsafe else 0)
        values[Slots.q_ref] = values[Slots.q_cmd] = values[Slots.q_est] = QUAT_IDENTITY
        self.last_actuators = ActuatorControls(t_us, (0.0, 0.0, 0.0, 0.0), False)
        return self.last_actuators, ControllerState(t_us, tuple(values))

    def _idle_output(self, t_us: int, st: VehicleState, airborne: bool) -> tuple[ActuatorControls, ControllerState]:
        """Armed on the ground: rotors at their minimum, no attitude control (PX4 spins its motors at idle)."""
        self._idle = True
        self._v_int = ZERO3
        af = self.config.airframe
        idle = math.sqrt(af.rotor_thrust_min / af.kf) / af.omega_max if self.armed else 0.0
        values: list = [0.0] * STATE_SIZE
        values[Slots.flags] = float(
            (FLAG_AIRBORNE if airborne else 0)
            | (FLAG_FAILSAFE if self.failsafe else 0)
            | (FLAG_ARMED if self.armed else 0)
        )
        values[Slots.q_ref] = values[Slots.q_cmd] = values[Slots.q_est] = st.q
        values[Slots.position_est] = st.position
        motors = (idle, idle, idle, idle)
        self.last_actuators = ActuatorControls(t_us, motors, self.armed)
        return self.last_actuators, ControllerState(t_us, tuple(values))

    def _thrust_attitude(self, sp: Setpoint, st: VehicleState, dt: float) -> tuple[ThrustAttitude, Vec3]:
        """The collective thrust and raw attitude command, with the reference model's rate feed-forward."""
        cfg = self.config
        af = cfg.airframe
        if sp.offboard is not None:
            # Offboard attitude: the target replaces the position loop's command as the reference model's input,
            # its body rates become the model's rate feed-forward, and thrust maps linearly (1.0 = 4 × rotor max).
            o = sp.offboard
            self._v_int = ZERO3
            thrust = o.thrust if o.thrust is not None else af.hover_thrust / af.max_collective_thrust
            cmd = ThrustAttitude(
                thrust * af.max_collective_thrust,
                dcm_from_quat(o.attitude if o.attitude is not None else self.ref.q),
                0.0,
            )
            return cmd, o.rates
        pos = cfg.position
        if self.speed_override is not None:
            pos = replace(pos, max_horizontal_speed=min(pos.max_horizontal_speed, self.speed_override))
        r_bar = position_command(pos, sp.position, st.position)
        env = cfg.envelope
        if env is not None and not spec(self.mode).own_shaping and not sp.level:
            limits = self._limits(env, pos, sp)
            v0 = self._v_sp if self._v_sp is not None else st.velocity
            out = thrust_attitude_envelope(
                pos,
                env,
                limits,
                af.mass,
                af.gravity,
                r_bar,
                sp.velocity,
                st.position,
                st.velocity,
                sp.yaw,
                v0,
                dt,
                sp.leg_start,
                self._v_int,
                sp.through,
            )
            self._v_sp = out.velocity_setpoint
            self._v_int = out.integral if self._in_air(st) else ZERO3  # PX4 integrates only once in flight
            return out.command, ZERO3
        # The paper's law: no envelope, or a mode that shapes its own setpoints and feeds its acceleration forward
        # (orbit, follow target, the stick modes; docs/px4-compatibility.md §7), or a level descent (no shaping
        # horizontally, the land speed vertically)
        self._v_sp = None
        self._v_int = ZERO3
        return thrust_attitude(
            pos, af.mass, af.gravity, r_bar, sp.velocity, st.position, st.velocity, sp.yaw, sp.acceleration
        ), ZERO3

    def _in_air(self, st: VehicleState) -> bool:
        return st.position[2] < self.commander.ground_z - self.config.airborne_altitude

    def _limits(self, env: envelope.EnvelopeParams, pos: PositionParams, sp: Setpoint) -> envelope.Limits:
        """The mode's speeds (PX4: MPC_XY_CRUISE and MPC_Z_V_AUTO_* in autonomous modes, MPC_TKO_SPEED in a
        take-off, the MPC_*_VEL_MAX_* limits offboard; a landing's descent rate is the commander's)."""
        mode = self.mode
        if mode is Mode.OFFBOARD:
            xy, up, down = env.xy_vel_max, env.z_vel_max_up, env.z_vel_max_dn
        else:
            xy = min(pos.max_horizontal_speed, env.xy_vel_max)
            height = self.commander.ground_z - self.position()[2]
            up = envelope.takeoff_speed(height, env) if mode is Mode.TAKEOFF or sp.takeoff else env.z_v_auto_up
            down = env.z_v_auto_dn
        down = max(down, sp.velocity[2])
        af = self.config.airframe
        return envelope.Limits(xy, up, down, math.radians(env.tilt_max_deg), af.max_collective_thrust)

    def _attitude_law(self, st: VehicleState, airborne: bool, dt: float | None = None) -> AttitudeOutput:
        """The torque of the configured law (ASMC or PD) toward the reference model's D̄, Ω̄, dΩ̄/dt; ``dt`` is the
        step's interval (None: the nominal period). A non-finite sample gives zero torque and is reported."""
        cfg = self.config
        af = cfg.airframe
        ref = self.ref
        D = dcm_from_quat(st.q)
        D_bar = dcm_from_quat(ref.q)
        if cfg.controller == "asmc":
            adapt = not cfg.asmc.gate_adaptation or (airborne and not self.saturated)
            out, self.asmc_state = asmc.step(
                cfg.asmc,
                af.inertia,
                self.asmc_state,
                D,
                st.rates,
                D_bar,
                ref.rate,
                ref.accel,
                cfg.control_period if dt is None else dt,
                adapt,
            )
            if out.invalid:  # zero torque, Ka and the slew kept (asmc.step)
                self._law_refused()
            return AttitudeOutput(out.torque, out.s, self.asmc_state.Ka, out.gibbs, out.large_error, out.error_angle)
        torque = pd.torque(cfg.pd, af.inertia, D, st.rates, D_bar, ref.rate)
        if not all(math.isfinite(x) for x in torque):  # as the ASMC does
            torque = ZERO3
            self._law_refused()
        D_tilde = asmc.attitude_error(D_bar, D)
        g = gibbs_from_dcm(D_tilde, asmc.GIBBS_MIN_DENOMINATOR)
        return AttitudeOutput(torque, _NAN3, _NAN3, g, False, rotation_angle(D_tilde))

    def _law_refused(self) -> None:
        """A non-finite attitude-law sample (zero torque, gains kept): reported to the ground station at once, then
        at most once per 5 s of a persistent fault, with the count since the previous report."""
        self._law_invalid += 1
        last = self._law_invalid_reported
        if last is not None and 0.0 <= self.time - last < 5.0:
            return
        n, self._law_invalid, self._law_invalid_reported = self._law_invalid, 0, self.time
        self.commander.report("attitude law: non-finite input, torque 0" + (f", {n}x" if n > 1 else ""))
