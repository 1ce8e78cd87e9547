"""The autopilot process: the flight controller wired to the simulator over Zenoh.

Lockstep (default): every HIL_SENSOR (published last of its step) triggers one control step; the controller's clock
is the sensor time, and the answer echoes its ``time_usec``. Real time: the controller runs its own 100 Hz loop on
the newest sensor data (ring buffers polled in the loop, so no callback thread competes for the GIL), records
period, deadline misses and sensor-to-actuator latency, and publishes them with its status.

If the simulator's liveliness token disappears (crash, or a hang longer than the 1 s link lease) the controller
enters its failsafe and says so on the status key and in the log.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import zenoh

from autopilot.common.simlink import keys
from autopilot.common.simlink.inbox import Inbox, Waker
from autopilot.common.simlink.mavframe import FrameError
from autopilot.common.simlink.messages import (
    STATE_SIZE,
    ActuatorControls,
    ControllerState,
    HilGps,
    HilSensor,
    InjectFailure,
    Odometry,
    decode,
    encode,
)
from autopilot.common.simlink.peer import PeerWatch, StatusReporter
from autopilot.common.simlink.runtime import RECENT, LoopStats, StopFlag, freeze_startup_objects, realtime_priority
from autopilot.common.simlink.transport import ZenohSettings, publisher
from autopilot.flight_controller import FlightController
from autopilot.mavlink.interface import MavlinkInterface
from autopilot.mavlink.link import Endpoint
from autopilot.mavlink.log_service import LogFolder
from autopilot.mavlink.snapshot import telemetry_from
from autopilot.params import ParamStore
from autopilot.ulog.logger import Logger, defaults, param_rows
from autopilot.ulog.topics import LogInput

log = logging.getLogger("autopilot")

EXIT_OK, EXIT_LINK_LOST = 0, 3
PHASE_TARGET = 0.0015  # s after a sensor sample's publication at which the real-time loop aims to run
PHASE_GAIN = 0.2
IDLE_WAKE = 0.05  # s wall: how often a lockstep loop without MAVLink looks at its stop flag and the simulator
PHASE_STEP = 0.0002  # s, largest phase correction per tick (keeps the period error far below 1 ms)


@dataclass(frozen=True)
class NodeOptions:
    vehicle_id: int = 1
    realtime: bool = False
    exit_on_sim_loss: bool = False
    status_period: float = 1.0  # s, wall
    mavlink: tuple[Endpoint, ...] = ()  # MAVLink endpoints; empty = no MAVLink interface
    mavlink_poll: float = 0.005  # s wall between MAVLink polls in lockstep
    params_file: Path | None = None  # where parameters persist across restarts (None: not kept)
    signing_key: bytes | None = None  # MAVLink 2 signing: unsigned state-changing messages are ignored
    storage: Path | None = None  # PX4 SITL's rootfs: ULog files in <storage>/log, MAVLink FTP's root (None: neither)


class AutopilotNode:
    def __init__(self, fc: FlightController, opts: NodeOptions, settings: ZenohSettings) -> None:
        self.fc = fc
        self.opts = opts
        self.settings = settings
        self.vid = opts.vehicle_id
        self.sim = PeerWatch(keys.key(self.vid, keys.ALIVE_SIM))
        self.reporter = StatusReporter(self.status, log, opts.status_period)
        self.steps = 0
        self.bad_frames = 0
        self.scheduler: str | None = None  # real time: "fifo" (PX4 posix's SCHED_FIFO) or "normal" (no privilege)
        self.stats = LoopStats(fc.config.control_period)
        self._seq = 0
        self._last_time_usec: int | None = None
        self._last_values: tuple[float, ...] | None = None
        self._last_poll = 0.0
        self.mav: MavlinkInterface | None = None
        self.ulog: Logger | None = None
        self._waker: Waker | None = None

    # --- the simulator link ----------------------------------------------------------------------------------

    @property
    def sim_alive(self) -> bool:
        return self.sim.alive

    @property
    def events(self) -> list[dict[str, Any]]:
        return self.reporter.events

    def _poll_liveliness(self) -> None:
        for alive, _ in self.sim.changes():
            if alive:
                log.info("simulator link up")
                continue
            self.fc.enter_failsafe("simulator link lost")
            self.reporter.event("simulator_lost", sim_time_s=self._sim_time(), action="failsafe: motors stopped")
            if self.mav is not None:
                self.mav.statustext("simulator link lost: failsafe, motors stopped", 2)  # MAV_SEVERITY_CRITICAL
                self._poll_mavlink(force=True)

    def _sim_time(self) -> float | None:
        return self._last_time_usec / 1e6 if self._last_time_usec is not None else None

    def status(self) -> dict[str, Any]:
        fc = self.fc
        return {
            "vehicle_id": self.vid,
            "mode": "realtime" if self.opts.realtime else "lockstep",
            "sim_time_s": self._sim_time(),
            "steps": self.steps,
            "armed": fc.armed,
            "failsafe": fc.failsafe,
            "simulator_alive": self.sim_alive,
            "waypoint": fc.guidance.active,
            "mission_finished": fc.guidance.finished,
            "bad_frames": self.bad_frames,
            "loop": self.stats.summary(RECENT) if self.opts.realtime else None,  # the last 30 s
            "scheduler": self.scheduler,
            "events": self.reporter.recent(),
        }

    def _control(self, sensor: HilSensor, gps: HilGps | None, truth: Odometry | None) -> None:
        try:
            act, state = self.fc.step(sensor, gps, truth)
        except ValueError as exc:
            # e.g. truth feedback without ODOMETRY: answer with stopped motors rather than stall or crash
            self.bad_frames += 1
            if self.bad_frames <= 5:
                log.error("cannot control at t=%.3f s: %s", sensor.time_usec / 1e6, exc)
            act = ActuatorControls(sensor.time_usec, (0.0, 0.0, 0.0, 0.0), False)
            state = ControllerState(sensor.time_usec, (math.nan,) * STATE_SIZE)
        self._last_time_usec = sensor.time_usec
        step = keys.pack_step(self.steps)
        self._last_values = state.values
        if self.ulog is not None:
            fc = self.fc
            self.ulog.step(LogInput(sensor.time_usec, telemetry_from(fc, state.values), gps, fc.last_setpoint,
                                    fc.commander.manual_sticks, state.values, self.vid))  # fmt: skip
        if self.mav is None:  # nobody to tell: log the news (with MAVLink, the interface is its one consumer)
            news = self.fc.take_news()
            for e in news.events:
                log.info("%s", e)
                self._log_text(6, e)  # MAV_SEVERITY_INFO
            for severity, text in news.alerts:
                log.warning("%s", text)
                self._log_text(severity, text)
        for f in self.fc.take_simulator_failures():
            # before this step's answer, on the same session: the simulator has it when the answer arrives and
            # applies it from this step on
            frame = encode(InjectFailure(f.unit, f.kind, f.instance, f.value), self._seq, self.vid)
            self._failure_pub.put(frame, attachment=step)
            self._seq += 1
            self.reporter.event("failure_forwarded", logging.INFO, failure=f.name, sim_time_s=self._sim_time())
        # The state first: a batched put costs ~1 µs, and the express motors after it flush both at once (the
        # other order would leave the state in the batch until the next step's motors).
        self._state_pub.put(encode(state, self._seq, self.vid), attachment=step)
        self._motor_pub.put(encode(act, self._seq + 1, self.vid), attachment=step)
        self._seq += 2
        self.steps += 1

    def _poll_mavlink(self, force: bool = False) -> None:
        if self.mav is None:
            return
        now = time.monotonic()
        if force or now - self._last_poll >= self.opts.mavlink_poll:
            self._last_poll = now
            self.mav.poll(now)
            if self._waker is not None:
                self._waker.served()

    def _decode(self, payload: bytes):
        try:
            return decode(payload)
        except FrameError as exc:
            self.bad_frames += 1
            if self.bad_frames <= 5:
                log.warning("dropped a malformed simulator frame: %s", exc)
            return None

    # --- main ------------------------------------------------------------------------------------------------

    def run(self, stop: StopFlag) -> int:
        with self.settings.open() as session:
            lockstep = not self.opts.realtime
            self.reporter.attach(session.declare_publisher(keys.key(self.vid, keys.STATUS_AUTOPILOT)))
            self._motor_pub = publisher(session, keys.key(self.vid, keys.ACTUATORS), lockstep, trigger=True)
            self._state_pub = publisher(session, keys.key(self.vid, keys.CONTROLLER_STATE), lockstep)
            self._failure_pub = publisher(session, keys.key(self.vid, keys.FAILURES), lockstep)
            self.sim.declare(session, keys.alive_wildcard(self.vid))
            token = session.liveliness().declare_token(keys.key(self.vid, keys.ALIVE_AUTOPILOT))
            storage = self.opts.storage
            initial = defaults(ParamStore(self.fc))  # before the parameter file applies its values
            store = ParamStore(self.fc, self.opts.params_file) if self.opts.mavlink or storage else None
            if storage is not None:
                for folder in ("log", "data"):  # PX4 SITL's rootfs has its log folder; data: the user's files
                    (storage / folder).mkdir(parents=True, exist_ok=True)
            if storage is not None and store is not None:
                self.ulog = Logger(storage, lambda: self.fc.config.logger, param_rows(store, initial), self.vid)
            if self.opts.mavlink and store is not None:
                self.mav = MavlinkInterface(self.fc, self.vid, list(self.opts.mavlink),
                                            lambda: telemetry_from(self.fc, self._last_values), store,
                                            self.opts.signing_key, storage, self._log_folder(), initial)  # fmt: skip
                self.mav.text_listeners.append(self._log_text)
            log.info("autopilot for vehicle %d up (%s)", self.vid, "real time" if self.opts.realtime else "lockstep")
            try:
                freeze_startup_objects()
                code = self._run_realtime(session, stop) if self.opts.realtime else self._run_lockstep(session, stop)
            finally:
                self.reporter.publish(force=True)
                token.undeclare()
                if self.ulog is not None:
                    self.ulog.close()
                if self.mav is not None:
                    self.mav.close()
            return code

    def _log_text(self, severity: int, text: str) -> None:
        """A status text into the log being written, as PX4 logs its mavlink_log messages."""
        if self.ulog is not None:
            self.ulog.text(ord("0") + severity, text, self._last_time_usec or 0)

    def _log_folder(self) -> LogFolder | None:
        ulog, storage = self.ulog, self.opts.storage
        if ulog is None or storage is None:
            return None
        return LogFolder(ulog.root, lambda: ulog.path, ulog.flush)

    def _lost_and_leaving(self) -> bool:
        return self.opts.exit_on_sim_loss and self.sim.seen and not self.sim.alive

    def _run_lockstep(self, session: zenoh.Session, stop: StopFlag) -> int:
        # One FIFO for the step's frames (GPS and truth before the HIL_SENSOR that completes it), woken by the
        # MAVLink sockets too, so commands are answered as they arrive rather than at the next control step.
        inbox = Inbox(session, keys.sensors_wildcard(self.vid), keys.key(self.vid, keys.SENSORS_IMU))
        fds, period = (self.mav.fileno, self.opts.mavlink_poll) if self.mav is not None else (None, IDLE_WAKE)
        gps: HilGps | None = None
        truth: Odometry | None = None
        with Waker([inbox], period, fds) as self._waker:
            while not stop:
                # between steps: the simulator is integrating the answer just sent
                self._poll_liveliness()
                if self._lost_and_leaving():
                    return EXIT_LINK_LOST
                self.reporter.publish()
                self._poll_mavlink()
                payload = inbox.get()
                while payload:  # WAKE is empty
                    msg = self._decode(payload)
                    if isinstance(msg, HilSensor):
                        if self.fc.failsafe and self.sim_alive:
                            # a (new) simulator is back: a fresh start, like a physics reset
                            log.warning("simulator is back; failsafe cleared, vehicle stays disarmed")
                            self.fc.failsafe = None
                        t = msg.time_usec
                        self._control(msg, gps if gps is not None and gps.time_usec == t else None,
                                      truth if truth is not None and truth.time_usec == t else None)  # fmt: skip
                        break
                    if isinstance(msg, HilGps):
                        gps = msg
                    elif isinstance(msg, Odometry):
                        truth = msg
                    payload = inbox.get()  # the rest of the step is on its way
                else:
                    self._poll_mavlink(force=True)  # woken: a MAVLink socket is readable, or the period is up
        return stop.exit_code or EXIT_OK

    def _run_realtime(self, session: zenoh.Session, stop: StopFlag) -> int:
        ring = zenoh.handlers.RingChannel
        imu_sub = session.declare_subscriber(keys.key(self.vid, keys.SENSORS_IMU), ring(1))
        truth_sub = session.declare_subscriber(keys.key(self.vid, keys.SENSORS_TRUTH), ring(1))
        gps_sub = session.declare_subscriber(keys.key(self.vid, keys.SENSORS_GPS), ring(1))
        period = self.fc.config.control_period
        stats = self.stats
        last_imu_time: int | None = None
        gps: HilGps | None = None
        truth: Odometry | None = None
        self.scheduler = "fifo" if realtime_priority() else "normal"
        log.info("real-time loop on the %s scheduler", self.scheduler)
        next_tick = time.perf_counter()
        last_start: float | None = None
        while not stop:
            now = time.perf_counter()
            if now < next_tick:
                time.sleep(next_tick - now)
            start = time.perf_counter()
            if last_start is not None:
                stats.periods.append(start - last_start)
            last_start = start
            next_tick += period
            self._poll_liveliness()
            if self._lost_and_leaving():
                return EXIT_LINK_LOST
            self.reporter.publish()
            self._poll_mavlink(force=True)
            s = gps_sub.try_recv()
            if s is not None and isinstance(m := self._decode(s.payload.to_bytes()), HilGps):
                gps = m
            s = truth_sub.try_recv()
            if s is not None and isinstance(m := self._decode(s.payload.to_bytes()), Odometry):
                truth = m
            sample = imu_sub.try_recv()
            if sample is None:
                if last_imu_time is not None:
                    stats.stale_inputs += 1
                continue
            imu = self._decode(sample.payload.to_bytes())
            if not isinstance(imu, HilSensor):
                continue
            last_imu_time = imu.time_usec
            if self.fc.failsafe and self.sim_alive:
                log.warning("simulator is back; failsafe cleared, vehicle stays disarmed")
                self.fc.failsafe = None
            self._control(imu, gps if gps is not None and gps.time_usec == imu.time_usec else None, truth)
            if sample.timestamp is not None:
                sent = sample.timestamp.get_time()
                lag = (datetime.now(UTC) - sent.astimezone(UTC)).total_seconds()
                stats.latencies.append(lag)
                # Phase lock: the loop keeps its own 100 Hz clock but drifts its phase (by at most PHASE_STEP a
                # tick) until it runs PHASE_TARGET after each sample arrives. Without this, a tick landing just
                # before the sample would act on data one period old, for good.
                if lag > period:
                    lag -= period * int(lag / period)
                next_tick += max(-PHASE_STEP, min(PHASE_STEP, PHASE_GAIN * (PHASE_TARGET - lag)))
            if time.perf_counter() > next_tick:
                stats.deadline_misses += 1
                next_tick = time.perf_counter()  # do not try to catch up with a burst
        return stop.exit_code or EXIT_OK
