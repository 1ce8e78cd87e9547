"""A lossy UDP link for tests: a thread relaying datagrams between a vehicle's MAVLink link and one client.

    with LossyProxy(vehicle_port=stack.vehicles[0].api_port, loss=0.2, seed=7) as proxy:
        url = proxy.client_url_mavsdk          # MAVSDK listens there ("udpin://127.0.0.1:PORT")
        proxy.drop_next_accepted_ack()         # lose exactly the next MISSION_ACK(ACCEPTED) to the client

The vehicle's link is ``udpout`` to ``vehicle_port``: the proxy binds that port (where MAVSDK would listen) and
answers the vehicle from it. Towards the client it sends from a socket of its own to ``client_port``, where the
client listens (``udpin``) and answers to that socket. Everything is on 127.0.0.1, on ports the kernel chose.

Loss is by datagram, each direction with its own ``random.Random`` seeded from ``seed`` and the direction, so a
run's drops follow from its seed (which datagram meets which draw still depends on timing). One-shot rules decode
the datagrams going their way with pymavlink, only while they are armed. ``watch`` names message types to record,
forwarded or dropped, in ``watched`` (picked out by the frame header's message id, decoded only when they match).
"""

from __future__ import annotations

import random
import select
import socket
import threading
from collections import Counter
from collections.abc import Callable
from typing import Any

from autopilot.common.mavlink_dialect import common as m
from sim.stack import free_ports

TO_CLIENT, TO_VEHICLE = "to_client", "to_vehicle"


def decode(datagram: bytes) -> list[Any]:
    """The MAVLink messages in one datagram (none when it is not MAVLink)."""
    parser = m.MAVLink(None)
    parser.robust_parsing = True
    try:
        msgs = parser.parse_buffer(datagram) or []
    except m.MAVError:
        return []
    return [x for x in msgs if x.get_type() != "BAD_DATA"]


def msg_id(datagram: bytes) -> int | None:
    """The message id in the header of the datagram's first frame (MAVLink 2 or 1), without decoding it."""
    if len(datagram) >= 10 and datagram[0] == 0xFD:
        return int.from_bytes(datagram[7:10], "little")
    if len(datagram) >= 6 and datagram[0] == 0xFE:
        return datagram[5]
    return None


def is_accepted_mission_ack(msg: Any) -> bool:
    return msg.get_type() == "MISSION_ACK" and msg.type == m.MAV_MISSION_ACCEPTED


class LossyProxy:
    """Relays vehicle ⇄ client, dropping datagrams by seeded chance (``loss``, or per direction) or by rule."""

    def __init__(
        self,
        vehicle_port: int,
        client_port: int | None = None,
        loss: float = 0.0,
        loss_to_client: float | None = None,
        loss_to_vehicle: float | None = None,
        seed: int = 0,
        watch: tuple[str, ...] = (),
    ) -> None:
        self.vehicle_port = vehicle_port
        self.client_port = client_port if client_port is not None else free_ports(socket.SOCK_DGRAM)[0]
        self.loss = {
            TO_CLIENT: loss if loss_to_client is None else loss_to_client,
            TO_VEHICLE: loss if loss_to_vehicle is None else loss_to_vehicle,
        }
        self.reseed(seed)
        self.forwarded: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()  # by chance
        self.dropped_by_rule: list[Any] = []  # the decoded messages a rule dropped
        self._watch = frozenset(getattr(m, f"MAVLINK_MSG_ID_{name}") for name in watch)
        self.watched: list[tuple[str, Any, bool]] = []  # (direction, message, forwarded) of the watched types
        self._rules: list[tuple[str, Callable[[Any], bool]]] = []
        self._lock = threading.Lock()
        self._vehicle_addr: tuple[str, int] | None = None
        self._vehicle_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._client_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._vehicle_sock.bind(("127.0.0.1", vehicle_port))
            self._client_sock.bind(("127.0.0.1", 0))
        except OSError:
            self._vehicle_sock.close()
            self._client_sock.close()
            raise
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"lossy-proxy-{vehicle_port}", daemon=True)

    @property
    def client_url_mavsdk(self) -> str:
        return f"udpin://127.0.0.1:{self.client_port}"

    @property
    def client_url(self) -> str:
        """pymavlink connection string for the client side."""
        return f"udpin:127.0.0.1:{self.client_port}"

    # --- control (any thread) ----------------------------------------------------------------------------------

    def reseed(self, seed: int) -> None:
        """Restart both directions' random drops from ``seed``."""
        self._rng = {d: random.Random(f"{seed}:{d}") for d in (TO_CLIENT, TO_VEHICLE)}

    def drop_next(self, direction: str, predicate: Callable[[Any], bool]) -> None:
        """Drop the next datagram going ``direction`` that holds a message matching ``predicate``, once."""
        if direction not in (TO_CLIENT, TO_VEHICLE):
            raise ValueError(f"direction must be {TO_CLIENT!r} or {TO_VEHICLE!r}")
        with self._lock:
            self._rules.append((direction, predicate))

    def drop_next_accepted_ack(self) -> None:
        """Drop the next MISSION_ACK with type ACCEPTED going to the client (an upload's final ACK)."""
        self.drop_next(TO_CLIENT, is_accepted_mission_ack)

    @property
    def armed_rules(self) -> int:
        with self._lock:
            return len(self._rules)

    # --- lifecycle ---------------------------------------------------------------------------------------------

    def start(self) -> LossyProxy:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self._vehicle_sock.close()
        self._client_sock.close()

    def __enter__(self) -> LossyProxy:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the relay thread ----------------------------------------------------------------------------------------

    def _run(self) -> None:
        socks = [self._vehicle_sock, self._client_sock]
        while not self._stop.is_set():
            readable, _, _ = select.select(socks, [], [], 0.05)
            for sock in readable:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:  # e.g. ICMP port unreachable from a client not listening yet
                    continue
                if sock is self._vehicle_sock:
                    self._vehicle_addr = addr
                    self._relay(TO_CLIENT, data, self._client_sock, ("127.0.0.1", self.client_port))
                elif self._vehicle_addr is not None:
                    self._relay(TO_VEHICLE, data, self._vehicle_sock, self._vehicle_addr)

    def _relay(self, direction: str, data: bytes, out: socket.socket, dest: tuple[str, int]) -> None:
        if self._rule_drops(direction, data):
            self._record(direction, data, False)
            return
        if self._rng[direction].random() < self.loss[direction]:
            self.dropped[direction] += 1
            self._record(direction, data, False)
            return
        try:
            out.sendto(data, dest)
            self.forwarded[direction] += 1
        except OSError:
            pass  # nobody listening there (yet): lost, as on a real link
        self._record(direction, data, True)

    def _record(self, direction: str, data: bytes, forwarded: bool) -> None:
        if self._watch and msg_id(data) in self._watch:
            self.watched.extend((direction, x, forwarded) for x in decode(data) if x.get_msgId() in self._watch)

    def _rule_drops(self, direction: str, data: bytes) -> bool:
        with self._lock:
            rules = [(i, p) for i, (d, p) in enumerate(self._rules) if d == direction]
            if not rules:
                return False
            msgs = decode(data)
            for i, predicate in rules:
                hit = next((x for x in msgs if predicate(x)), None)
                if hit is not None:
                    del self._rules[i]
                    self.dropped_by_rule.append(hit)
                    return True
        return False
