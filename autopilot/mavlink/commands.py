"""Command microservice: COMMAND_LONG and COMMAND_INT, each answered with COMMAND_ACK to its sender.

Unused parameters arrive as NaN (MAVSDK) or 0 (MAVProxy) and are accepted either way; a value in a parameter
PX4 does not use for the command (autopilot/common/command_checks.py) is answered DENIED, as PX4 does, before
the command is looked at further (so also for a command this vehicle does not fly, such as NAV_WAYPOINT);
retransmissions are answered again and change nothing twice; commands this vehicle does not know are answered
UNSUPPORTED. A refusal
carries its reason in a STATUSTEXT. Each command is a function of (port, sender, command) returning a
:class:`Result`; other services add theirs with :meth:`CommandService.register`. A message sent on request goes out
right after the ACK (PX4's order for REQUEST_MESSAGE), as the result's ``then``. A result with ``until`` holds its
ACK until that condition holds (checked at every poll, at most HOLD_LIMIT): an ACCEPTED failure injection is
answered once the failure shows in the sensor data, so everything the client receives after the ACK carries it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

from autopilot.common.command_checks import INT32_MAX, command_unused_param
from autopilot.common.geo import GeoPoint, geodetic_to_ned
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import FORCE_MAGIC, actuator_set_result, actuator_set_values
from autopilot.common.modes import LandedState, Mode
from autopilot.mavlink import identity
from autopilot.mavlink.port import Handler, Port, Sender, Service
from autopilot.mavlink.streams.registry import STREAMS
from autopilot.mavlink.streams.stream import HeldSends

MAV_RESULT_CANCELLED = 6  # MAVLink common; pymavlink 2.4.50's dialect predates it
# s wall: the longest an ACK waits for its ``until`` (a simulation that stopped stepping), well inside the 0.5 s
# after which MAVSDK sends a command again
HOLD_LIMIT = 0.25


class Command(NamedTuple):
    command: int
    params: tuple[float, float, float, float, float, float, float]  # x, y as plain numbers (COMMAND_INT: degE7)
    is_int: bool
    frame: int = 0  # COMMAND_INT's frame


class Result(NamedTuple):
    result: int
    text: str = ""  # STATUSTEXT when not empty
    then: Callable[[], None] | None = None  # a reply sent right after the COMMAND_ACK
    until: Callable[[], bool] | None = None  # the COMMAND_ACK waits until this is true (at most HOLD_LIMIT)


CommandHandler = Callable[[Port, Sender, Command], Result]


def _ok(ok_why: tuple[bool, str]) -> Result:
    ok, why = ok_why
    return Result(m.MAV_RESULT_ACCEPTED) if ok else Result(m.MAV_RESULT_DENIED, why)


def arm_disarm(port: Port, link: Sender, c: Command) -> Result:
    force = round(c.params[1]) == FORCE_MAGIC if math.isfinite(c.params[1]) else False
    if c.params[0] == 1.0:
        ok, why = port.vehicle.arm(force)
        return Result(m.MAV_RESULT_ACCEPTED) if ok else Result(m.MAV_RESULT_TEMPORARILY_REJECTED, why)
    if c.params[0] == 0.0:
        return _ok(port.vehicle.disarm(force))
    return Result(m.MAV_RESULT_DENIED, f"arm/disarm: param1 must be 0 or 1, not {c.params[0]}")


def takeoff(port: Port, link: Sender, c: Command) -> Result:
    if not port.vehicle.armed:
        return Result(m.MAV_RESULT_TEMPORARILY_REJECTED, "takeoff refused: not armed")
    if port.vehicle.landed is not LandedState.ON_GROUND:
        return Result(m.MAV_RESULT_DENIED, "takeoff refused: already flying")
    alt = c.params[6]
    if math.isfinite(alt):
        # PX4 reads param7 as AMSL; MAVProxy's `takeoff N` sends N above home. Accept both.
        home = port.vehicle.home.alt
        rel = alt - home if alt > home else alt
        if not 0.5 <= rel <= 100.0:
            return Result(m.MAV_RESULT_DENIED, f"takeoff refused: altitude {rel:.1f} m above home out of 0.5-100 m")
        port.vehicle.set_takeoff_altitude(rel)
    return _ok(port.vehicle.set_mode(Mode.TAKEOFF))


def land(port: Port, link: Sender, c: Command) -> Result:
    return _ok(port.vehicle.set_mode(Mode.LAND))


def rtl(port: Port, link: Sender, c: Command) -> Result:
    return _ok(port.vehicle.set_mode(Mode.RTL))


def mission_start(port: Port, link: Sender, c: Command) -> Result:
    if not port.vehicle.armed:
        return Result(m.MAV_RESULT_TEMPORARILY_REJECTED, "mission start refused: not armed")
    return _ok(port.vehicle.set_mode(Mode.MISSION))


def set_mode(port: Port, link: Sender, c: Command) -> Result:
    base, main, sub = c.params[0], c.params[1], c.params[2]
    if not (math.isfinite(base) and int(base) & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
        return Result(m.MAV_RESULT_DENIED, "set mode: only PX4 custom modes (param1 with CUSTOM_MODE_ENABLED)")
    main_i = int(main) if math.isfinite(main) else 0
    sub_i = int(sub) if math.isfinite(sub) else 0
    mode = Mode.from_px4(main_i, sub_i)
    if mode is None:
        return Result(m.MAV_RESULT_DENIED, f"set mode: PX4 mode {main_i}/{sub_i} is not supported")
    return _ok(port.vehicle.set_mode(mode))


def reposition(port: Port, link: Sender, c: Command) -> Result:
    """DO_REPOSITION: COMMAND_INT (x/y degE7; frame GLOBAL = AMSL, GLOBAL_RELATIVE_ALT = above home) or
    COMMAND_LONG (param5/6 degrees, param7 AMSL)."""
    p = c.params
    lat, lon = (p[4] * 1e-7, p[5] * 1e-7) if c.is_int else (p[4], p[5])
    if not (math.isfinite(lat) and math.isfinite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
        return Result(m.MAV_RESULT_DENIED, "reposition: invalid latitude/longitude")
    home = port.vehicle.home
    n, e, _ = geodetic_to_ned(home, GeoPoint(lat, lon, home.alt))
    pos = port.vehicle.position()
    if math.isfinite(p[6]):
        down = (
            -p[6]
            if c.frame in (m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
            else home.alt - p[6]
        )
    else:
        down = pos[2]
    if math.isfinite(p[0]) and 0 < p[0] <= 100:
        port.vehicle.set_cruise_speed(p[0])
    yaw = math.radians(p[3]) if math.isfinite(p[3]) else math.nan
    return _ok(port.vehicle.reposition((n, e, down), yaw))


def orbit(port: Port, link: Sender, c: Command) -> Result:
    """DO_ORBIT (PX4 Commander.cpp switches to ORBIT, FlightTaskOrbit applies the parameters): p1 radius m (sign:
    > 0 clockwise), p2 speed m/s, p3 ORBIT_YAW_BEHAVIOUR, p5/p6 centre (COMMAND_INT x/y degE7, INT32_MAX unset),
    p7 altitude AMSL whatever COMMAND_INT's frame (FlightTaskOrbit takes param7 as AMSL; MAVSDK's do_orbit sends
    an AMSL altitude in GLOBAL_RELATIVE_ALT_INT); NaN keeps the current value, on a new orbit the vehicle's
    position and altitude. Out-of-range radius and speed are clipped as PX4 does (and said)."""
    v = port.vehicle
    if not v.armed or v.landed is LandedState.ON_GROUND:
        return Result(m.MAV_RESULT_TEMPORARILY_REJECTED, "orbit refused: not flying")
    p = c.params
    if c.is_int:
        lat = p[4] * 1e-7 if p[4] != INT32_MAX else math.nan
        lon = p[5] * 1e-7 if p[5] != INT32_MAX else math.nan
    else:
        lat, lon = p[4], p[5]
    center = None
    if math.isfinite(lat) and math.isfinite(lon):
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            return Result(m.MAV_RESULT_DENIED, "orbit: invalid centre latitude/longitude")
        n, e, _ = geodetic_to_ned(v.home, GeoPoint(lat, lon, v.home.alt))
        center = (n, e)
    z = math.nan
    if math.isfinite(p[6]):
        z = v.home.alt - p[6]
    yaw_behaviour = p[2]
    if math.isfinite(yaw_behaviour) and yaw_behaviour not in (0, 1, 2, 3, 4):
        return Result(m.MAV_RESULT_DENIED, f"orbit: yaw behaviour {yaw_behaviour:g} is not 0-4")
    ok, why = v.start_orbit(center, z, p[0], p[1], yaw_behaviour)
    if not ok:
        return Result(m.MAV_RESULT_TEMPORARILY_REJECTED, why)
    return Result(m.MAV_RESULT_ACCEPTED, why if why != "orbit" else "")


def change_speed(port: Port, link: Sender, c: Command) -> Result:
    speed = c.params[1]
    if not math.isfinite(speed) or speed < -2:
        return Result(m.MAV_RESULT_DENIED, "change speed: invalid speed")
    if speed > 100:
        return Result(m.MAV_RESULT_DENIED, "change speed: above 100 m/s")
    if speed > 0:  # -1 / -2: no change or default, as PX4
        port.vehicle.set_cruise_speed(speed)
    return Result(m.MAV_RESULT_ACCEPTED)


def set_actuator(port: Port, link: Sender, c: Command) -> Result:
    """DO_SET_ACTUATOR: p1-p6 the values of actuator set 1-6 in [−1, 1] (NaN: unchanged; COMMAND_INT x/y × 1e-7,
    INT32_MAX unchanged), p7 the actuator set index (0 only); for the outputs whose PWM_MAIN_FUNC is 301-306."""
    if actuator_set_result(c.params, c.is_int) != m.MAV_MISSION_ACCEPTED:
        return Result(m.MAV_RESULT_DENIED, "set actuator: values must be in [-1, 1], actuator set index 0")
    port.vehicle.set_actuators(actuator_set_values(c.params, c.is_int))
    return Result(m.MAV_RESULT_ACCEPTED)


def get_home(port: Port, link: Sender, c: Command) -> Result:
    return Result(m.MAV_RESULT_ACCEPTED, then=_send_stream(port, link, m.MAVLINK_MSG_ID_HOME_POSITION))


def set_message_interval(port: Port, link: Sender, c: Command) -> Result:
    msg_id, interval = c.params[0], c.params[1]
    if not (math.isfinite(msg_id) and math.isfinite(interval)):
        return Result(m.MAV_RESULT_DENIED, "set message interval: message id and interval must be numbers")
    if not link.set_interval(int(msg_id), interval):
        return Result(m.MAV_RESULT_DENIED, f"set message interval: no stream for message {int(msg_id)}")
    return Result(m.MAV_RESULT_ACCEPTED)


def request_message(port: Port, link: Sender, c: Command) -> Result:
    msg_id = int(c.params[0]) if math.isfinite(c.params[0]) else -1
    if msg_id == m.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        return Result(
            m.MAV_RESULT_ACCEPTED, then=lambda: identity.send_autopilot_version(link.mav, port.sysid, port.ftp)
        )
    if msg_id in STREAMS:
        stream = STREAMS[msg_id]
        held = HeldSends(link.mav)
        if not stream.send(held, port.telemetry()):
            return Result(m.MAV_RESULT_DENIED, f"request message: no {stream.name} now")
        return Result(m.MAV_RESULT_ACCEPTED, then=held.release)
    return Result(m.MAV_RESULT_DENIED, f"request message: message {msg_id} is not available")


def autopilot_capabilities(port: Port, link: Sender, c: Command) -> Result:
    return Result(m.MAV_RESULT_ACCEPTED, then=lambda: identity.send_autopilot_version(link.mav, port.sysid, port.ftp))


def _send_stream(port: Port, link: Sender, msg_id: int) -> Callable[[], None]:
    def send() -> None:
        STREAMS[msg_id].send(link.mav, port.telemetry())

    return send


HANDLERS: dict[int, CommandHandler] = {
    m.MAV_CMD_COMPONENT_ARM_DISARM: arm_disarm,
    m.MAV_CMD_NAV_TAKEOFF: takeoff,
    m.MAV_CMD_NAV_LAND: land,
    m.MAV_CMD_NAV_RETURN_TO_LAUNCH: rtl,
    m.MAV_CMD_MISSION_START: mission_start,
    m.MAV_CMD_DO_SET_MODE: set_mode,
    m.MAV_CMD_GET_HOME_POSITION: get_home,
    m.MAV_CMD_DO_SET_ACTUATOR: set_actuator,
    m.MAV_CMD_DO_REPOSITION: reposition,
    m.MAV_CMD_DO_CHANGE_SPEED: change_speed,
    m.MAV_CMD_DO_ORBIT: orbit,
    m.MAV_CMD_SET_MESSAGE_INTERVAL: set_message_interval,
    m.MAV_CMD_REQUEST_MESSAGE: request_message,
    m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: autopilot_capabilities,
}


def from_message(msg) -> Command:
    if msg.get_type() == "COMMAND_INT":
        p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
        return Command(msg.command, p, True, msg.frame)
    p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    return Command(msg.command, p, False)


class CommandService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self._commands: dict[int, CommandHandler] = dict(HANDLERS)
        self._commands[m.MAV_CMD_REQUEST_MESSAGE] = self._request_message
        self._requests: dict[int, CommandHandler] = {}
        # ACKs waiting for their result's ``until``: (since, link, command, result, source system, source component)
        self._held: list[tuple[float, Sender, int, Result, int, int]] = []

    def register(self, command: int, handler: CommandHandler) -> None:
        if command in self._commands:
            raise ValueError(f"command {command} already has a handler")
        self._commands[command] = handler

    def register_request(self, msg_id: int, handler: CommandHandler) -> None:
        """REQUEST_MESSAGE(msg_id) answered by another service, which reads the request's other parameters (PX4's
        MavlinkStream::request_message)."""
        if msg_id in self._requests or msg_id in STREAMS or msg_id == m.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            raise ValueError(f"message {msg_id} already answers REQUEST_MESSAGE")
        self._requests[msg_id] = handler

    def _request_message(self, port: Port, link: Sender, c: Command) -> Result:
        handler = self._requests.get(int(c.params[0])) if math.isfinite(c.params[0]) else None
        return handler(port, link, c) if handler is not None else request_message(port, link, c)

    def handlers(self) -> dict[str, Handler]:
        return {"COMMAND_LONG": self._on_command, "COMMAND_INT": self._on_command}

    def _on_command(self, link: Sender, msg: Any) -> None:
        c = from_message(msg)
        unused = command_unused_param(c.command, c.params, int_xy=c.is_int)
        handler = self._commands.get(c.command)
        if unused:
            res = Result(m.MAV_RESULT_DENIED, f"command {c.command}: param{unused} is not used")
        elif handler is not None:
            res = handler(self.port, link, c)
        else:
            res = Result(m.MAV_RESULT_UNSUPPORTED)
        if res.until is not None and not res.until():
            self._held.append((self.port.now(), link, c.command, res, msg.get_srcSystem(), msg.get_srcComponent()))
            return
        self._answer(link, c.command, res, msg.get_srcSystem(), msg.get_srcComponent())

    def _answer(self, link: Sender, command: int, res: Result, sysid: int, compid: int) -> None:
        link.mav.command_ack_send(command, res.result, 0, 0, sysid, compid)
        if res.then is not None:
            res.then()
        if res.text:
            self.port.statustext(res.text, m.MAV_SEVERITY_WARNING)

    def poll(self, now: float) -> None:
        """The held ACKs whose condition holds now, or that waited HOLD_LIMIT, in the order they came."""
        if not self._held:
            return
        waiting = []
        for held in self._held:
            since, link, command, res, sysid, compid = held
            if (res.until is not None and res.until()) or now - since >= HOLD_LIMIT:
                self._answer(link, command, res, sysid, compid)
            else:
                waiting.append(held)
        self._held = waiting
