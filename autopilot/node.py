"""The autopilot process: the flight controller wired to the simulator over Zenoh.

Every HIL_SENSOR (published last of its step) triggers one control step; the answer echoes its ``time_usec``. In
lockstep (default) the controller's clock is the sensor time and the simulator waits for the answer. In real time
the simulator paces the samples on its wall clock and the controller acts on each as it arrives (the newest, if
it was held up), recording period, deadline misses, stale samples and sensor-to-actuator latency for its status.

If the simulator's liveliness token disappears (crash, or a hang longer than the 1 s link lease) the controller
enters its failsafe and says so on the status key, in the log and to the ground station (STATUSTEXT). In lockstep
through a router, the token may go with the router rather than the simulator: simulated time stands still
meanwhile, so the failsafe waits until the simulator has stayed away for LINK_GRACE with this process's own router
link up (transport.LinkWatch), unless its last status said its run was over. A HIL_SENSOR of a step already
controlled (the simulator publishes a step again when its answer was lost) is answered with the same answer, so a
link fault loses and doubles nothing.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import zenoh

from autopilot.common.exitcodes import ExitCode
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
from autopilot.common.simlink.transport import LINK_GRACE, LinkWatch, ZenohSettings, publisher
from autopilot.flight_controller import FlightController
from autopilot.mavlink.interface import MavlinkInterface
from autopilot.mavlink.link import Endpoint
from autopilot.mavlink.log_service import LogFolder
from autopilot.mavlink.snapshot import telemetry_from
from autopilot.params import ParamStore
from autopilot.ulog.logger import Logger, defaults, param_rows
from autopilot.ulog.topics import LogInput

log = logging.getLogger("autopilot")

IDLE_WAKE = 0.05  # s wall: how often a lockstep loop without MAVLink looks at its stop flag and the simulator
SENSOR_TIMEOUT = 0.2  # s wall, real time: no fresh sensor sample this long and the ground station is told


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
        self._link: LinkWatch | None = None  # lockstep through a router: is a lost simulator the router's doing?
        self._sim_status: zenoh.Subscriber | None = None  # with _link: the simulator's status, to tell an end
        self._sim_outcome: str | None = None
        self._sim_lost = False  # the simulator counts as lost (failsafe entered)
        self._answer: list[tuple[zenoh.Publisher, bytes, bytes]] = []  # the last step's answer, to send again
        self.repeated = 0  # steps answered again (the simulator published them twice)

    # --- the simulator link ----------------------------------------------------------------------------------

    @property
    def sim_alive(self) -> bool:
        return self.sim.alive

    @property
    def events(self) -> list[dict[str, Any]]:
        return self.reporter.events

    def _poll_liveliness(self) -> None:
        for alive, _ in self.sim.changes():
            now = time.monotonic()
            if alive:
                away = self._link.back(now) if self._link is not None else None
                if away is not None and not self._sim_lost:
                    self.reporter.event("simulator_link_restored", away_s=round(away, 3), sim_time_s=self._sim_time())
                else:
                    log.info("simulator link up")
                self._sim_lost = False
            elif self._link is not None and self._sim_left():
                self._declare_sim_lost()  # it said it was done before its token went: not a link fault
            elif self._link is not None:
                self.reporter.event(
                    "simulator_link_lost",
                    sim_time_s=self._sim_time(),
                    action=f"lockstep waits up to {LINK_GRACE:g} s before the failsafe",
                )
            else:
                self._declare_sim_lost()
        if self._link is not None and not self.sim.alive and self.sim.seen and not self._sim_lost:
            if self._link.gone(time.monotonic()):
                self._declare_sim_lost()

    def _sim_left(self) -> bool:
        """The simulator's last status (published just before it withdraws its token) says its run is over."""
        if self._sim_status is None:
            return False
        while (sample := self._sim_status.try_recv()) is not None:
            try:
                self._sim_outcome = json.loads(sample.payload.to_bytes()).get("outcome")
            except (ValueError, AttributeError):
                continue
        return self._sim_outcome not in (None, "running")

    def _declare_sim_lost(self) -> None:
        self._sim_lost = True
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
            "repeated_answers": self.repeated,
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
            self.ulog.step(LogInput.of(self.fc, sensor.time_usec, gps, state.values, self.vid))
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
        self._answer = [
            (self._state_pub, encode(state, self._seq, self.vid), step),
            (self._motor_pub, encode(act, self._seq + 1, self.vid), step),
        ]
        for pub, frame, att in self._answer:
            pub.put(frame, attachment=att)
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
        with self.settings.open(lambda: bool(stop)) as session:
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
                self.mav = MavlinkInterface(
                    self.fc,
                    self.vid,
                    list(self.opts.mavlink),
                    lambda: telemetry_from(self.fc, self._last_values),
                    store,
                    self.opts.signing_key,
                    storage,
                    self._log_folder(),
                    initial,
                )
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

    def _sensor_news(self, what: str, text: str, severity: int, **details: Any) -> None:
        """A gap in the simulator's sensor samples (real time), on the status key, in the log and to the ground
        station (severity 4 WARNING, 6 INFO)."""
        self.reporter.event(what, sim_time_s=self._sim_time(), **details)
        if self.mav is not None:
            self.mav.statustext(f"simulator link: {text}", severity)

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
        return self.opts.exit_on_sim_loss and self._sim_lost and not self.sim.alive

    def _repeat_answer(self) -> None:
        """The simulator published a step already controlled (its answer was lost with a link): the same answer."""
        for pub, frame, att in self._answer:
            pub.put(frame, attachment=att)
        self.repeated += 1

    def _run_lockstep(self, session: zenoh.Session, stop: StopFlag) -> int:
        # One FIFO for the step's frames (GPS and truth before the HIL_SENSOR that completes it), woken by the
        # MAVLink sockets too, so commands are answered as they arrive rather than at the next control step.
        inbox = Inbox(session, keys.sensors_wildcard(self.vid), keys.key(self.vid, keys.SENSORS_IMU))
        if self.settings.routed:
            self._link = LinkWatch(session)
            self._sim_status = session.declare_subscriber(
                keys.key(self.vid, keys.STATUS_SIM), zenoh.handlers.RingChannel(1)
            )
        fds, period = (self.mav.fileno, self.opts.mavlink_poll) if self.mav is not None else (None, IDLE_WAKE)
        gps: HilGps | None = None
        truth: Odometry | None = None
        with Waker([inbox], period, fds) as self._waker:
            while not stop:
                # between steps: the simulator is integrating the answer just sent
                self._poll_liveliness()
                if self._lost_and_leaving():
                    return ExitCode.PEER_LOST
                self.reporter.publish()
                self._poll_mavlink()
                payload = inbox.get()
                while payload:  # WAKE is empty
                    msg = self._decode(payload)
                    if isinstance(msg, HilSensor):
                        if msg.time_usec == self._last_time_usec and self._answer:
                            self._repeat_answer()
                            break
                        if self.fc.failsafe and self.sim_alive:
                            # a (new) simulator is back: a fresh start, like a physics reset
                            log.warning("simulator is back; failsafe cleared, vehicle stays disarmed")
                            self.fc.failsafe = None
                        t = msg.time_usec
                        self._control(
                            msg,
                            gps if gps is not None and gps.time_usec == t else None,
                            truth if truth is not None and truth.time_usec == t else None,
                        )
                        break
                    if isinstance(msg, HilGps):
                        gps = msg
                    elif isinstance(msg, Odometry):
                        truth = msg
                    payload = inbox.get()  # the rest of the step is on its way
                else:
                    self._poll_mavlink(force=True)  # woken: a MAVLink socket is readable, or the period is up
        return stop.exit_code or ExitCode.OK

    def _run_realtime(self, session: zenoh.Session, stop: StopFlag) -> int:
        """One control step per HIL_SENSOR, as it arrives: PX4's rate controller runs on each gyro sample in the
        same way (a work item triggered by the sensor topic), so the controller acts on a sample the moment it is
        there, never on one a period old. The simulator paces the samples on its wall clock; a loop period is the
        time between two steps. The main thread blocks in the inbox's ``recv()`` (GIL released); GPS and truth,
        published just before the HIL_SENSOR of their step, wait in single-slot rings. When no sample comes, the
        waker wakes the loop every IDLE_WAKE for liveliness, MAVLink and the ground station's warning."""
        ring = zenoh.handlers.RingChannel
        truth_sub = session.declare_subscriber(keys.key(self.vid, keys.SENSORS_TRUTH), ring(1))
        gps_sub = session.declare_subscriber(keys.key(self.vid, keys.SENSORS_GPS), ring(1))
        inbox = Inbox(session, keys.key(self.vid, keys.SENSORS_IMU))
        period = self.fc.config.control_period
        period_us = round(period * 1e6)
        stats = self.stats
        last_imu_time: int | None = None
        gps: HilGps | None = None
        truth: Odometry | None = None
        self.scheduler = "fifo" if realtime_priority() else "normal"
        log.info("real-time loop on the %s scheduler, one step per sensor sample", self.scheduler)
        last_start: float | None = None
        last_fresh = time.perf_counter()  # when the newest sample arrived
        starved = False  # no fresh sample for SENSOR_TIMEOUT: the ground station was told
        with Waker([inbox], IDLE_WAKE) as self._waker:
            while not stop:
                sample = inbox.get_newest()  # after a hold-up, the newest: older ones count as stale below
                start = time.perf_counter()
                self._poll_liveliness()
                if self._lost_and_leaving():
                    return ExitCode.PEER_LOST
                self.reporter.publish()
                self._poll_mavlink(force=True)
                if sample is None:  # woken: no sample this long
                    if last_imu_time is not None and not starved and start - last_fresh > SENSOR_TIMEOUT:
                        starved = True
                        self._sensor_news(
                            "sensor_data_stopped",
                            f"no sensor data for {SENSOR_TIMEOUT:g} s",
                            4,
                            action="no new commands: the simulator holds the last one",
                        )
                    continue
                imu = self._decode(sample.payload.to_bytes())
                if not isinstance(imu, HilSensor):
                    continue
                if starved:
                    starved = False
                    gap = start - last_fresh
                    self._sensor_news(
                        "sensor_data_resumed", f"sensor data back after {gap:.1f} s", 6, gap_s=round(gap, 3)
                    )
                last_fresh = start
                if last_start is not None:
                    stats.periods.append(start - last_start)
                last_start = start
                if last_imu_time is not None and imu.time_usec > last_imu_time:
                    # the simulator's steps this loop never acted on (lost, or overwritten while it was late)
                    stats.stale_inputs += max(0, round((imu.time_usec - last_imu_time) / period_us) - 1)
                last_imu_time = imu.time_usec
                s = gps_sub.try_recv()
                if s is not None and isinstance(m := self._decode(s.payload.to_bytes()), HilGps):
                    gps = m
                s = truth_sub.try_recv()
                if s is not None and isinstance(m := self._decode(s.payload.to_bytes()), Odometry):
                    truth = m
                if self.fc.failsafe and self.sim_alive:
                    log.warning("simulator is back; failsafe cleared, vehicle stays disarmed")
                    self.fc.failsafe = None
                self._control(imu, gps if gps is not None and gps.time_usec == imu.time_usec else None, truth)
                if sample.timestamp is not None:
                    sent = sample.timestamp.get_time()
                    stats.latencies.append((datetime.now(UTC) - sent.astimezone(UTC)).total_seconds())
                if time.perf_counter() - start > period:
                    stats.deadline_misses += 1  # the step took longer than a period: the next sample waited
        return stop.exit_code or ExitCode.OK
