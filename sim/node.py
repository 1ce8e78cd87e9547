"""The simulator process: one vehicle's plant and sensors, talking to an autopilot only over Zenoh.

Lockstep (default): for step k the simulator publishes HIL_GPS (when due), ODOMETRY and then HIL_SENSOR, all
stamped t_k with step k as attachment, and integrates only once the actuator message echoing t_k (and, when a
report is wanted, the controller state of step k) has arrived. Nothing is ever integrated with made-up commands:
if the autopilot's liveliness token goes (crash, or a hang longer than the link lease) or no answer comes within
``lockstep_timeout``, the run stops, says so, and still writes its report. A ``speed`` factor paces lockstep on
the wall clock; without one it runs as fast as the two processes allow.

Real time: the simulator paces itself on the wall clock (``speed`` = 1, or faster/slower) and integrates with the
newest command; if none arrives for ``motor_timeout`` (the link's 1 s lease) it holds the last one until then,
then cuts the motors and the vehicle falls (logged); the first command after that drives them again.
"""

from __future__ import annotations

import logging
import queue
import time
from dataclasses import dataclass
from typing import Any

from autopilot.common.exitcodes import ExitCode
from autopilot.common.failures import Failure, FailureError
from autopilot.common.simlink import keys
from autopilot.common.simlink.inbox import Inbox, Waker
from autopilot.common.simlink.mavframe import FrameError
from autopilot.common.simlink.messages import (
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
from autopilot.common.simlink.runtime import (
    RECENT,
    SampleWindow,
    StopFlag,
    freeze_startup_objects,
    percentiles_ms,
    realtime_priority,
)
from autopilot.common.simlink.transport import LEASE_MS, LINK_GRACE, LinkWatch, ZenohSettings, publisher
from sim.scenario import Scenario
from sim.simulation import Simulation

log = logging.getLogger("sim")

WAKE_PERIOD = 0.05  # s wall: how often a wait for the autopilot looks at the clock, the stop flag and liveliness
RESEND_AFTER = 0.5  # s wall, lockstep through a router: a step's sensors go again if no answer came in this time


@dataclass(frozen=True)
class SimOptions:
    vehicle_id: int = 1
    realtime: bool = False
    speed: float | None = None  # lockstep: None = as fast as possible; real time: default 1
    want_controller_state: bool = True  # wait for the controller state too (needed for a full log)
    startup_timeout: float = 30.0  # s wall, waiting for the autopilot to appear
    lockstep_timeout: float = 5.0  # s wall without an answer before the run is declared failed
    # s wall, real time: hold the last command as long as the link may still be alive (its lease: a blackout
    # shorter than that is flown through), then cut the motors, as an ESC does when its signal stops
    motor_timeout: float = LEASE_MS / 1000


class AutopilotLostError(RuntimeError):
    pass


class SimulatorNode:
    def __init__(self, scenario: Scenario, opts: SimOptions, settings: ZenohSettings) -> None:
        self.scenario = scenario
        self.opts = opts
        self.settings = settings
        self.vid = opts.vehicle_id
        self.sim = Simulation(scenario)
        self.autopilot = PeerWatch(keys.key(self.vid, keys.ALIVE_AUTOPILOT))
        self.reporter = StatusReporter(self.status, log, context=lambda: {"sim_time_s": self._sim_time()})
        self.latencies = SampleWindow()  # sensor → actuator round trips: the newest hour, in fixed memory
        self.wall_seconds = 0.0
        self.outcome = "running"
        self._seq = 0
        self._arrived = 0.0
        self.motors = "commanded"  # real time: "commanded", "held" (no new command yet) or "cut" (motor_timeout)
        self.unasked = 0  # answers stamped with a time the simulator has not reached (never applied)
        self.resent = 0  # steps whose sensors were published again (lockstep through a router, after a link fault)
        self._link: LinkWatch | None = None  # lockstep through a router: is a lost autopilot the router's doing?
        self._deadline = 0.0  # monotonic: no answer by then and the autopilot counts as lost
        self._step_frames: list[tuple[Any, bytes, bytes]] = []  # the step's sensor messages, to publish again
        self._last_send = 0.0

    @property
    def events(self) -> list[dict[str, Any]]:
        return self.reporter.events

    @property
    def autopilot_alive(self) -> bool:
        return self.autopilot.alive

    def _sim_time(self) -> float:
        return self.sim.k * self.scenario.control_period

    def _event(self, what: str, level: int = logging.WARNING, **details: Any) -> None:
        self.reporter.event(what, level, **details)

    def status(self) -> dict[str, Any]:
        return {
            "vehicle_id": self.vid,
            "mode": "realtime" if self.opts.realtime else "lockstep",
            "sim_time_s": self._sim_time(),
            "outcome": self.outcome,
            "autopilot_alive": self.autopilot.alive,
            "motors": self.motors,
            # the round trip a sensor sample's answer took (the last 30 s), what the link costs the loop
            "sensor_to_actuator_ms": percentiles_ms(self.latencies, RECENT),
            "events": self.reporter.recent(),
        }

    def _poll_liveliness(self) -> None:
        for alive, at in self.autopilot.changes():
            now = time.monotonic()
            if alive:
                away = self._link.back(now) if self._link is not None else None
                self._event("autopilot_up", logging.INFO, **({"away_s": round(away, 3)} if away is not None else {}))
            elif self._link is not None:
                self._event(
                    "autopilot_lost",
                    detected_after_s=round(now - at, 4),
                    note=f"lockstep waits for it (or the router) up to {LINK_GRACE:g} s",
                )
            else:
                self._event("autopilot_lost", detected_after_s=round(now - at, 4))

    @staticmethod
    def _stamp_into(q: queue.SimpleQueue):
        """A callback handing (frame, arrival time) to the main loop: Zenoh's thread does nothing else."""
        return lambda s: q.put((s.payload.to_bytes(), time.monotonic()))

    def _publish_step(self) -> float:
        """Publish step k's sensor messages (HIL_SENSOR last: it triggers the controller). Returns the wall time."""
        step = keys.pack_step(self.sim.k)
        ts = self._session.new_timestamp() if self.opts.realtime else None
        if self._link is not None:
            self._step_frames.clear()
        for msg in self.sim.sensor_messages():
            pub = self._pubs[type(msg)]
            frame = encode(msg, self._seq, self.vid)
            self._seq += 1
            if ts is not None:
                pub.put(frame, attachment=step, timestamp=ts)
            else:
                pub.put(frame, attachment=step)
            if self._link is not None:
                self._step_frames.append((pub, frame, step))
        self._last_send = time.monotonic()
        return self._last_send

    def _resend(self) -> None:
        """The step's sensor messages again, the same bytes: the autopilot answers a step it has already
        controlled with the answer it sent, so a message lost with a router is made good and none is doubled."""
        for pub, frame, step in self._step_frames:
            pub.put(frame, attachment=step)
        self._last_send = time.monotonic()
        self.resent += 1
        log.info("no answer within %.1f s: step %d's sensors again", RESEND_AFTER, self.sim.k)

    def _answer(self, inbox: Inbox, kind: type, t_us: int, stop: StopFlag):
        """The first ``kind`` from ``inbox`` stamped ``t_us``, waiting until the deadline; None if stopped first.
        Older ones are stale answers (an earlier run, or a step's answer sent twice after a link fault); a later
        one answers nothing this simulator asked, so it is dropped too rather than trusted."""
        msg = self._next(inbox, kind, stop)
        while msg is not None and msg.time_usec != t_us:
            if msg.time_usec > t_us:
                self.unasked += 1
                if self.unasked <= 5:
                    log.warning("dropped a %s for t=%d µs while at t=%d µs", kind.__name__, msg.time_usec, t_us)
            msg = self._next(inbox, kind, stop)
        return msg

    def _next(self, inbox: Inbox, kind: type, stop: StopFlag):
        """The next well-formed message of ``kind`` from ``inbox``, waiting until the deadline (monotonic).

        Through a router, an autopilot whose token is gone is waited for (the deadline moves) until
        :class:`LinkWatch` says it is lost; once it is back, a step left unanswered is published again."""
        while not stop:
            self._poll_liveliness()
            now = time.monotonic()
            if not self.autopilot_alive:
                if self._link is None or self._link.gone(now):
                    raise AutopilotLostError("autopilot liveliness lost")
                self._deadline = max(self._deadline, now + self.opts.lockstep_timeout)
            elif self._link is not None and now - self._last_send >= RESEND_AFTER:
                self._resend()
            if now >= self._deadline:
                raise AutopilotLostError(f"no answer within {self.opts.lockstep_timeout:.1f} s")
            frame = inbox.get()
            if not frame:
                continue  # woken to look at the clock, the stop flag and the autopilot's liveliness
            self._arrived = time.monotonic()
            try:
                msg = decode(frame)
            except FrameError as exc:
                log.warning("dropped a malformed autopilot frame: %s", exc)
                continue
            if isinstance(msg, kind):
                return msg
        return None

    def run(self, stop: StopFlag) -> int:
        t_start = time.monotonic()
        with self.settings.open(lambda: bool(stop)) as session:
            self._session = session
            lockstep = not self.opts.realtime
            self.reporter.attach(session.declare_publisher(keys.key(self.vid, keys.STATUS_SIM)))
            self._pubs = {
                HilSensor: publisher(session, keys.key(self.vid, keys.SENSORS_IMU), lockstep, trigger=True),
                HilGps: publisher(session, keys.key(self.vid, keys.SENSORS_GPS), lockstep),
                Odometry: publisher(session, keys.key(self.vid, keys.SENSORS_TRUTH), lockstep),
            }
            self._failures = Inbox(session, keys.key(self.vid, keys.FAILURES))  # read when a step's answer is in
            if lockstep and self.settings.routed:
                self._link = LinkWatch(session)
            if lockstep:  # the main loop waits on these (see autopilot.common.simlink.inbox)
                self._motors = Inbox(session, keys.key(self.vid, keys.ACTUATORS))
                # only when read: an unread FIFO fills, and a full one holds up Zenoh's receive thread (the motors)
                self._states = (
                    Inbox(session, keys.key(self.vid, keys.CONTROLLER_STATE))
                    if self.opts.want_controller_state
                    else None
                )
            else:  # the loop paces itself and reads what has come; callbacks stamp each arrival for the latency
                self._rt_motors: queue.SimpleQueue[tuple[bytes, float]] = queue.SimpleQueue()
                self._rt_states: queue.SimpleQueue[tuple[bytes, float]] = queue.SimpleQueue()
                for k, q in ((keys.ACTUATORS, self._rt_motors), (keys.CONTROLLER_STATE, self._rt_states)):
                    session.declare_subscriber(keys.key(self.vid, k), self._stamp_into(q))
            self.autopilot.declare(session, keys.alive_wildcard(self.vid))
            token = session.liveliness().declare_token(keys.key(self.vid, keys.ALIVE_SIM))
            try:
                code = self._wait_for_autopilot(stop)
                if code is None:
                    freeze_startup_objects()
                    t0 = time.monotonic()
                    if lockstep:
                        with Waker([i for i in (self._motors, self._states) if i is not None], WAKE_PERIOD):
                            code = self._run_lockstep(stop)
                    else:
                        code = self._run_realtime(stop)
                    self.wall_seconds = time.monotonic() - t0
            finally:
                self.reporter.publish(force=True)
                token.undeclare()
        log.info("simulator finished in %.2f s wall: %s", time.monotonic() - t_start, self.outcome)
        return code

    def _wait_for_autopilot(self, stop: StopFlag) -> int | None:
        deadline = time.monotonic() + self.opts.startup_timeout
        imu_pub = self._pubs[HilSensor]
        while not stop:
            self._poll_liveliness()
            # zenoh 1.10's stub says bool; the object is a MatchingStatus
            if self.autopilot_alive and imu_pub.matching_status.matching:  # type: ignore[attr-defined]
                return None
            if time.monotonic() > deadline:
                self.outcome = "no autopilot"
                self._event("no_autopilot", logging.ERROR, waited_s=self.opts.startup_timeout)
                return ExitCode.PEER_LOST
            time.sleep(0.02)
        self.outcome = "interrupted"
        return stop.exit_code

    def _pace(self, t0: float, speed: float | None) -> None:
        if speed:
            target = t0 + self.sim.k * self.scenario.control_period / speed
            delay = target - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    def _run_lockstep(self, stop: StopFlag) -> int:
        sim = self.sim
        t0 = time.monotonic()
        logged: int | None = None  # time_usec of the integrated step whose controller state the log still lacks
        try:
            while not sim.done and not stop:
                self._pace(t0, self.opts.speed)
                sent = self._publish_step()
                self._deadline = sent + self.opts.lockstep_timeout
                # While the controller works on this step: the bookkeeping, and the last step's controller state
                # for the log (published just before that step's motors, so already here). Only the answer, the
                # integration and the next sensors are on the step's critical path.
                self.reporter.publish()
                if logged is not None and not self._log_state(logged, stop):
                    break
                t_us = sim.time_usec
                act = self._answer(self._motors, ActuatorControls, t_us, stop)
                if act is None:
                    break
                self.latencies.append(self._arrived - sent)
                self._take_failures()  # published just before this step's answer, so already queued
                sim.apply(act, None)
                logged = t_us if self.opts.want_controller_state else None
            if logged is not None and not stop:
                self._deadline = time.monotonic() + self.opts.lockstep_timeout
                self._log_state(logged, stop)
        except AutopilotLostError as exc:
            self.outcome = "autopilot lost"
            self._event(
                "lockstep_stopped",
                logging.ERROR,
                reason=str(exc),
                note="the plant was not stepped with made-up commands",
            )
            return ExitCode.PEER_LOST
        if stop:
            self.outcome = "interrupted"
            return stop.exit_code or ExitCode.OK
        self.outcome = "completed"
        return ExitCode.OK

    def _log_state(self, t_us: int, stop: StopFlag) -> bool:
        """Fill the controller state of step ``t_us`` into its log row (the newest); False if stopped first."""
        assert self._states is not None  # want_controller_state
        state = self._answer(self._states, ControllerState, t_us, stop)
        if state is None:
            return False
        if state.time_usec == t_us:
            self.sim.log.set_last_state(state.values)
        return True

    def _take_failures(self) -> None:
        """Failures the autopilot forwarded (MAV_CMD_INJECT_FAILURE), in force from the step about to be integrated."""
        while True:
            frame = self._failures.try_get()
            if frame is None:
                return
            try:
                msg = decode(frame)
                if not isinstance(msg, InjectFailure):
                    raise FrameError(f"{type(msg).__name__} on the failures key")
                f = Failure.from_numbers(msg.unit, msg.kind, msg.instance, msg.value)
                self.sim.inject(f)
            except (FrameError, FailureError, ValueError) as exc:
                log.warning("dropped a failure frame: %s", exc)
                continue
            self._event("failure_injected", logging.INFO, failure=f.name, step=self.sim.k)

    def _run_realtime(self, stop: StopFlag) -> int:
        """Each period: publish step k's sensors at t_k, wait for t_k + dt, then integrate [t_k, t_k + dt] with
        the newest command received by then (normally the answer to step k)."""
        sim = self.sim
        speed = self.opts.speed or 1.0
        t0 = time.monotonic()
        last: ActuatorControls | None = None
        state: ControllerState | None = None
        last_at = t0
        cut = False
        sent_at: dict[int, float] = {}
        if realtime_priority():
            log.info("real-time loop on the fifo scheduler")
        while not sim.done and not stop:
            self._poll_liveliness()
            self.reporter.publish()
            sent_at[sim.time_usec] = self._publish_step()
            sim.k += 1
            self._pace(t0, speed)  # until t_{k+1}
            sim.k -= 1
            while True:
                try:
                    frame, arrived = self._rt_motors.get_nowait()
                    msg = decode(frame)
                except queue.Empty:
                    break
                except FrameError as exc:
                    log.warning("dropped a malformed autopilot frame: %s", exc)
                    continue
                if isinstance(msg, ActuatorControls):
                    last, last_at = msg, arrived
                    if msg.time_usec in sent_at:
                        self.latencies.append(arrived - sent_at.pop(msg.time_usec))
                    if cut:
                        cut = False
                        self._event("motor_commands_resumed", logging.INFO)
            while True:
                try:
                    m = decode(self._rt_states.get_nowait()[0])
                except queue.Empty:
                    break
                except FrameError:
                    continue
                if isinstance(m, ControllerState):
                    state = m
            for k in [k for k in sent_at if k < sim.time_usec - 1_000_000]:
                del sent_at[k]  # answers that never came
            silent = time.monotonic() - last_at
            self.motors = "cut" if cut else "held" if silent > 2 * self.scenario.control_period else "commanded"
            if last is not None and silent > self.opts.motor_timeout and not cut:
                cut = True
                self._event(
                    "motors_cut",
                    silent_for_s=round(silent, 3),
                    note="no actuator command: held the last one, now cutting the motors",
                )
            motors = (0.0, 0.0, 0.0, 0.0) if (cut or last is None) else last.motors
            armed = bool(last is not None and last.armed and not cut)
            self._take_failures()
            sim.apply(ActuatorControls(sim.time_usec, motors, armed, False), state)
        self.outcome = "interrupted" if stop else "completed"
        return (stop.exit_code or ExitCode.OK) if stop else ExitCode.OK

    def link_summary(self) -> dict[str, Any]:
        return {
            "mode": "realtime" if self.opts.realtime else "lockstep",
            "outcome": self.outcome,
            "steps": self.sim.k,
            "sensor_to_actuator_ms": percentiles_ms(self.latencies),
            "resent_steps": self.resent,
            "unasked_answers": self.unasked,
            "events": self.events,
        }
