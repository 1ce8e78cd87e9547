"""One MAVLink endpoint (a pymavlink connection) with its own table of stream intervals.

Kinds follow PX4 SITL: ``gcs`` (UDP 14550, PX4's NORMAL stream set), ``api`` (UDP 14540 + id − 1, ONBOARD) and
``payload`` (PX4 SITL listens on UDP 14280 + id − 1 for payloads and companion components, e.g. a smart battery:
only HEARTBEAT by default here, where PX4 streams its ONBOARD set within 4 kB/s; a client asks for more with
SET_MESSAGE_INTERVAL).
Endpoints are pymavlink connection strings: ``udpout:HOST:PORT``, ``udpin:HOST:PORT``, ``tcpin:HOST:PORT``.

Each link also remembers which (sysid, compid) it has heard from and can send a received frame on unchanged, for
the forwarding between links (autopilot/mavlink/interface.py, PX4's Mavlink::forward_message).
"""

from __future__ import annotations

import logging
import socket
from dataclasses import dataclass

from autopilot.common.mavlink_dialect import mavutil
from autopilot.mavlink.streams.registry import STREAMS
from autopilot.mavlink.streams.stream import Stream

log = logging.getLogger("autopilot.mavlink")

GCS_PORT = 14550
API_BASE_PORT = 14540
PAYLOAD_BASE_PORT = 14280
KINDS = ("gcs", "api", "payload")


@dataclass(frozen=True)
class Endpoint:
    url: str
    kind: str = "gcs"  # "gcs", "api" or "payload": which default stream rates apply

    @classmethod
    def parse(cls, text: str) -> Endpoint:
        """``KIND=URL`` or ``URL`` (kind gcs), e.g. ``api=udpout:127.0.0.1:14540``."""
        kind, _, url = text.rpartition("=")
        kind = kind or "gcs"
        if kind not in KINDS:
            raise ValueError(f"endpoint kind must be gcs, api or payload, not {kind!r}")
        if url.split(":", 1)[0] not in ("udpout", "udpin", "tcpin", "tcp", "udp"):
            raise ValueError(f"unsupported MAVLink endpoint {url!r} (udpout:, udpin:, tcpin:)")
        return cls(url, kind)


def default_endpoints(vehicle_id: int) -> list[Endpoint]:
    """PX4 SITL's: ground stations on 14550, API clients (MAVSDK) on 14540 + id − 1."""
    return [
        Endpoint(f"udpout:127.0.0.1:{GCS_PORT}", "gcs"),
        Endpoint(f"udpout:127.0.0.1:{API_BASE_PORT + vehicle_id - 1}", "api"),
    ]


# With signing on, unsigned messages are accepted only when they cannot change the vehicle's state.
UNSIGNED_ALLOWED = frozenset(
    {
        mavutil.mavlink.MAVLINK_MSG_ID_HEARTBEAT,
        mavutil.mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_LIST,
        mavutil.mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_READ,
        mavutil.mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_LIST,
        mavutil.mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_INT,
        mavutil.mavlink.MAVLINK_MSG_ID_MISSION_REQUEST,
        mavutil.mavlink.MAVLINK_MSG_ID_MISSION_ACK,
        mavutil.mavlink.MAVLINK_MSG_ID_RADIO_STATUS,
    }
)


def accepted_when_signing(msg) -> bool:
    """With signing on, whether a received message counts: signed (the parser checked the signature), or an unsigned
    one of UNSIGNED_ALLOWED. pymavlink returns types it does not know before any signature check: those fail here."""
    return bool(msg.get_signed()) or msg.get_msgId() in UNSIGNED_ALLOWED


def frame_source(buf: bytes) -> tuple[int, int]:
    """(sysid, compid) from a frame's header, for any message id (pymavlink leaves them 0 for unknown types)."""
    if len(buf) < 7:
        return 0, 0
    return (buf[5], buf[6]) if buf[0] == mavutil.mavlink.PROTOCOL_MARKER_V2 else (buf[3], buf[4])


def parse_signing_key(text: str) -> bytes:
    key = bytes.fromhex(text)
    if len(key) != 32:
        raise ValueError("a MAVLink 2 signing key is 32 bytes (64 hex digits)")
    return key


class Link:
    def __init__(self, endpoint: Endpoint, sysid: int, compid: int = 1, signing_key: bytes | None = None) -> None:
        self.endpoint = endpoint
        self.conn = mavutil.mavlink_connection(
            endpoint.url, source_system=sysid, source_component=compid, autoreconnect=True
        )
        self.mav = self.conn.mav
        self.signing = signing_key is not None
        if signing_key is not None:
            self.conn.setup_signing(
                signing_key, sign_outgoing=True, allow_unsigned_callback=lambda _mav, msg_id: msg_id in UNSIGNED_ALLOWED
            )
        self._datagrams = endpoint.url.startswith(("udp", "udpin", "udpout"))
        self.bad_frames = 0
        self._default: dict[int, float | None] = {}
        for sid, st in STREAMS.items():
            hz = st.gcs_hz if endpoint.kind == "gcs" else st.api_hz
            if endpoint.kind == "payload" and sid != mavutil.mavlink.MAVLINK_MSG_ID_HEARTBEAT:
                hz = 0.0
            self._default[sid] = 1.0 / hz if hz > 0 else None
        self.intervals = dict(self._default)
        self._next: dict[int, float] = {}
        self.seen: set[tuple[int, int]] = set()  # (sysid, compid) of every sender heard on this link
        self.forwarded = 0  # frames sent on this link for another link's sender

    def fileno(self) -> int | None:
        """The socket to wait on, or None (a tcpin endpoint before its client connects); it may change."""
        port = getattr(self.conn, "port", None)
        try:
            return port.fileno() if port is not None else None
        except OSError:
            return None

    def receive(self):
        """Every message waiting on the socket (non-blocking); malformed frames are counted and dropped."""
        while True:
            try:
                msg = self.conn.recv_msg()
            except (OSError, ValueError) as exc:
                log.debug("receive error on %s: %s", self.endpoint.url, exc)
                return
            if msg is None:
                self._drop_departed_client()
                if self._datagrams and self.mav.buf_len() > 0:
                    # A MAVLink frame never spans UDP datagrams: leftover bytes are a broken frame. Drop them, or
                    # the parser would swallow the next good datagram to complete it.
                    self.bad_frames += 1
                    self.mav.buf = bytearray()
                    self.mav.buf_index = 0
                    self.mav.expected_length = mavutil.mavlink.HEADER_LEN_V1 + 2
                return
            if msg.get_type() == "BAD_DATA":
                self.bad_frames += 1
                continue
            yield msg

    def _drop_departed_client(self) -> None:
        """A tcpin client that closed cleanly: pymavlink keeps its socket (recv() gives b"" without an error), which
        then reads as ready forever and keeps the next client from being accepted. Close it, as pymavlink does when
        recv() fails, so the endpoint listens again."""
        conn = self.conn
        port = getattr(conn, "port", None)
        if port is None or not isinstance(conn, mavutil.mavtcpin):
            return
        try:
            if port.recv(1, socket.MSG_PEEK):
                return  # the start of a frame still to come
        except BlockingIOError:
            return  # connected, nothing waiting
        except OSError:
            pass  # reset: gone too
        log.info("MAVLink client on %s disconnected", self.endpoint.url)
        port.close()
        conn.port = None
        conn.fd = conn.listen.fileno()

    def heard(self, sysid: int, compid: int) -> None:
        self.seen.add((sysid, compid))

    def has_seen(self, sysid: int, compid: int) -> bool:
        """PX4's MavlinkReceiver::component_was_seen: system 0 (broadcast) if anyone was heard here; component 0 any
        component of that system; otherwise exactly that component."""
        if sysid == 0:
            return bool(self.seen)
        return any(s == sysid and (compid == 0 or c == compid) for s, c in self.seen)

    def send_raw(self, buf: bytes) -> None:
        """One received frame, unchanged (header, sequence, signature), to this link's peer."""
        try:
            self.conn.write(buf)
            self.forwarded += 1
        except OSError as exc:  # a tcpin link without a client, a peer that went away
            log.debug("forward on %s failed: %s", self.endpoint.url, exc)

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: −1 disables, 0 restores the default, > 0 sets the interval."""
        if msg_id not in STREAMS:
            return False
        if interval_us < 0:
            self.intervals[msg_id] = None
        elif interval_us == 0:
            self.intervals[msg_id] = self._default[msg_id]
        else:
            self.intervals[msg_id] = interval_us * 1e-6
        self._next.pop(msg_id, None)
        return True

    def due(self, now: float) -> list[Stream]:
        out = []
        for sid, interval in self.intervals.items():
            if interval is None:
                continue
            nxt = self._next.get(sid)
            if nxt is None or now >= nxt:
                out.append(STREAMS[sid])
                # keep the rate on average without bursting after a stall
                self._next[sid] = now + interval if nxt is None or now - nxt > interval else nxt + interval
        return out

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass
