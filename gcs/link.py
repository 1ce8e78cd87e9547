"""The ground station's MAVLink connection: pymavlink connection strings, waiting for a vehicle, commands."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from autopilot.common.geo import GeoPoint
from autopilot.common.mavlink_dialect import mavutil
from autopilot.common.vehicle_status import autopilot_heartbeat

m = mavutil.mavlink
GCS_SYSID, GCS_COMPID = 255, 190


class NoVehicleError(RuntimeError):
    pass


class CommandError(RuntimeError):
    def __init__(self, command: int, result: int | None) -> None:
        name = m.enums["MAV_CMD"][command].name if command in m.enums["MAV_CMD"] else str(command)
        results = m.enums["MAV_RESULT"]
        res = "no answer" if result is None else results[result].name if result in results else f"result {result}"
        super().__init__(f"{name}: {res}")
        self.command, self.result = command, result


@dataclass
class Vehicle:
    conn: mavutil.mavfile
    sysid: int
    compid: int = 1
    texts: list[str] | None = None
    listeners: list[Callable] = field(default_factory=list)  # called with every message from this vehicle
    recorders: list[Callable] = field(default_factory=list)  # called with every message received or sent
    tickers: list[Callable[[], None]] = field(default_factory=list)  # called while waiting (setpoint streams)
    _last_heartbeat: float = 0.0

    def record(self, recorder: Callable) -> None:
        """Give ``recorder`` every message from now on, received (from any system) or sent."""
        self.recorders.append(recorder)
        self.conn.mav.set_send_callback(lambda msg: [r(msg) for r in self.recorders])

    def next_message(self, timeout: float):
        """The next message from any system on the link (recorders and this vehicle's listeners see it).

        Also keeps our 1 Hz GCS heartbeat going: without it PX4 declares the ground station lost after
        COM_DL_LOSS_T and flies its NAV_DLL_ACT failsafe (RTL) in the middle of a mission."""
        now = time.monotonic()
        if now - self._last_heartbeat >= 1.0:
            self._last_heartbeat = now
            send_heartbeat(self.conn)
        for tick in self.tickers:
            tick()
        # short waits while something streams, so that it keeps its rate while we wait for an answer
        msg = self.conn.recv_match(blocking=True, timeout=min(timeout, 0.01 if self.tickers else 1.0))
        if msg is None:
            return None
        for recorder in self.recorders:
            recorder(msg)
        if msg.get_srcSystem() == self.sysid:
            for listener in self.listeners:
                listener(msg)
            if msg.get_type() == "STATUSTEXT" and self.texts is not None:
                self.texts.append(msg.text)
        return msg

    def recv(self, types: list[str], timeout: float, cond=lambda msg: True):
        """The next message of ``types`` from this vehicle satisfying ``cond``, or None after ``timeout``."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.next_message(min(left, 0.2))
            if msg is None or msg.get_srcSystem() != self.sysid:
                continue
            if msg.get_type() in types and cond(msg):
                return msg

    def command(self, cmd: int, *params: float, retries: int = 3, timeout: float = 1.0) -> int:
        """COMMAND_LONG, re-sent unchanged on timeout (idempotent on the vehicle); raises CommandError unless
        ACCEPTED."""
        p = list(params) + [math.nan] * (7 - len(params))
        for _ in range(retries + 1):
            self.conn.mav.command_long_send(self.sysid, self.compid, cmd, 0, *p)
            ack = self.recv(["COMMAND_ACK"], timeout, lambda a: a.command == cmd)
            if ack is not None:
                if ack.result != m.MAV_RESULT_ACCEPTED:
                    raise CommandError(cmd, ack.result)
                return ack.result
        raise CommandError(cmd, None)

    def request_rate(self, message_id: int, hz: float) -> bool:
        """SET_MESSAGE_INTERVAL for this link; False (not an error) if the vehicle refuses it."""
        try:
            self.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, 1e6 / hz, retries=1)
        except CommandError:
            return False
        return True

    def home(self, timeout: float = 5.0) -> GeoPoint:
        self.conn.mav.command_long_send(self.sysid, 0, m.MAV_CMD_GET_HOME_POSITION, 0, *([math.nan] * 7))
        msg = self.recv(["HOME_POSITION"], timeout)
        if msg is None:
            raise NoVehicleError("the vehicle sent no HOME_POSITION")
        return GeoPoint(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)


def send_heartbeat(conn: mavutil.mavfile) -> None:
    conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, m.MAV_STATE_ACTIVE)


def connect(url: str, sysid: int | None = None, timeout: float = 10.0) -> Vehicle:
    """Open ``url`` and wait for an autopilot's heartbeat (of vehicle ``sysid`` if given)."""
    try:
        conn = mavutil.mavlink_connection(url, source_system=GCS_SYSID, source_component=GCS_COMPID)
    except (OSError, ValueError) as exc:  # serial.SerialException is an OSError
        raise NoVehicleError(
            f"cannot open {url}: {exc}. Connection strings look like udpin:127.0.0.1:14550, "
            "udpout:HOST:PORT, tcp:HOST:PORT or a serial device."
        ) from None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        send_heartbeat(conn)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is None or autopilot_heartbeat(hb) is None:
            continue
        if sysid is not None and hb.get_srcSystem() != sysid:
            continue
        return Vehicle(conn, hb.get_srcSystem(), hb.get_srcComponent(), [], _last_heartbeat=time.monotonic())
    conn.close()
    who = f"vehicle {sysid}" if sysid is not None else "any vehicle"
    raise NoVehicleError(
        f"no heartbeat from {who} on {url} within {timeout:g} s. Is the vehicle running and "
        "sending to this address? (PX4-style vehicles send ground-station traffic to UDP 14550 "
        "and API traffic to 14540 + id - 1.)"
    )
