"""A faulty TCP link for tests: a relay between a process and its Zenoh router that delays, partitions and resets.

    with FaultProxy(f"127.0.0.1:{router_port}", delay=0.020, jitter=0.005, seed=1) as proxy:
        endpoint = proxy.endpoint                  # "tcp/127.0.0.1:PORT": give it to the process as --connect
        proxy.blackout(3.0)                        # a partition: nothing flows for 3 s, then what was held does
        proxy.reset()                              # every connection torn down with a TCP reset
        proxy.refuse = True                        # new connections are reset at once (the router unreachable)

CI's kernel has no netem, so the faults are made here, in user space, on 127.0.0.1 only. What TCP itself does is
kept: bytes are never lost, reordered or duplicated while a connection lives. Each direction of each connection
is a thread that reads and one that writes; a chunk read at t is written at t + ``delay`` + a uniform draw in
±``jitter`` (seeded per direction), but never before the chunk read ahead of it. A blackout holds everything (a
partition with TCP retransmitting underneath) until it ends; if an end gives up on the link meanwhile (Zenoh's
lease), it closes its side and the proxy closes the other. ``stats`` counts connections and bytes each way.
"""

from __future__ import annotations

import collections
import random
import socket
import struct
import threading
import time
from dataclasses import dataclass, field

UP, DOWN = "up", "down"  # client → server, server → client


@dataclass
class Stats:
    connections: int = 0
    refused: int = 0
    resets: int = 0
    bytes: dict[str, int] = field(default_factory=lambda: {UP: 0, DOWN: 0})


def _hard_close(s: socket.socket) -> None:
    """Close with a TCP reset (SO_LINGER 0), as a middlebox or a crashed host does."""
    try:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    except OSError:
        pass
    s.close()


class _Pipe:
    """One direction of one connection: read, stamp, hold, write in order."""

    def __init__(self, proxy: FaultProxy, src: socket.socket, dst: socket.socket, direction: str) -> None:
        self.proxy, self.src, self.dst, self.direction = proxy, src, dst, direction
        self.rng = random.Random(f"{proxy.seed}-{direction}-{proxy.stats.connections}")
        self.queue: collections.deque[tuple[float, bytes]] = collections.deque()
        self.cv = threading.Condition()
        self.closed = False
        self.last_due = 0.0
        self.threads = [threading.Thread(target=f, daemon=True) for f in (self._read, self._write)]

    def start(self) -> None:
        for t in self.threads:
            t.start()

    def _read(self) -> None:
        try:
            while True:
                data = self.src.recv(65536)
                if not data:
                    break
                p = self.proxy
                due = max(self.last_due, time.monotonic() + max(0.0, p.delay + self.rng.uniform(-p.jitter, p.jitter)))
                self.last_due = due
                with self.cv:
                    self.queue.append((due, data))
                    self.cv.notify()
        except OSError:
            pass
        with self.cv:
            self.closed = True
            self.cv.notify()

    def _write(self) -> None:
        try:
            while True:
                with self.cv:
                    while not self.queue and not self.closed:
                        self.cv.wait()
                    if not self.queue:
                        break
                    due, data = self.queue[0]
                wait = max(due, self.proxy.held_until) - time.monotonic()
                if wait > 0:
                    time.sleep(min(wait, 0.01))
                    continue
                with self.cv:
                    self.queue.popleft()
                self.dst.sendall(data)
                self.proxy.stats.bytes[self.direction] += len(data)
        except OSError:
            pass
        self.proxy._drop(self)


class FaultProxy:
    """Relays TCP connections from ``endpoint`` (a free loopback port) to ``target`` ("host:port")."""

    def __init__(self, target: str, delay: float = 0.0, jitter: float = 0.0, seed: int = 0) -> None:
        host, port = target.rsplit(":", 1)
        self.target = (host, int(port))
        self.delay, self.jitter, self.seed = delay, jitter, seed
        self.refuse = False
        self.held_until = 0.0  # monotonic: nothing is written before this (a blackout)
        self.stats = Stats()
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.port = self._listener.getsockname()[1]
        self._lock = threading.Lock()
        self._conns: list[tuple[socket.socket, socket.socket, list[_Pipe]]] = []
        self._stop = False
        self._thread = threading.Thread(target=self._accept, daemon=True)

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def __enter__(self) -> FaultProxy:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def blackout(self, seconds: float) -> None:
        """Hold every byte, both ways, on every connection, for ``seconds`` from now."""
        self.held_until = time.monotonic() + seconds

    def reset(self) -> None:
        """Tear every connection down with a TCP reset, both ends."""
        with self._lock:
            conns, self._conns = self._conns, []
        for a, b, _ in conns:
            self.stats.resets += 1
            _hard_close(a)
            _hard_close(b)

    def _accept(self) -> None:
        while not self._stop:
            try:
                client, _ = self._listener.accept()
            except OSError:
                return
            if self.refuse:
                self.stats.refused += 1
                _hard_close(client)
                continue
            try:
                server = socket.create_connection(self.target, timeout=2)
            except OSError:
                _hard_close(client)  # the router is down: so is the link through us
                continue
            server.settimeout(None)
            for s in (client, server):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.stats.connections += 1
            pipes = [_Pipe(self, client, server, UP), _Pipe(self, server, client, DOWN)]
            with self._lock:
                self._conns.append((client, server, pipes))
            for p in pipes:
                p.start()

    def _drop(self, pipe: _Pipe) -> None:
        """One direction ended (an end closed, or a reset): close the connection's two sockets."""
        with self._lock:
            for c in self._conns:
                if pipe in c[2]:
                    self._conns.remove(c)
                    break
            else:
                return
        for s in c[:2]:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()

    def close(self) -> None:
        self._stop = True
        self._listener.close()
        self.reset()
        self._thread.join(timeout=5)
