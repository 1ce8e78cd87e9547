"""The lockstep inbox over real Zenoh sessions on loopback: frames in order, wakes that stay in their process."""

from __future__ import annotations

import socket
import threading

import pytest
import zenoh

from autopilot.common.simlink.inbox import WAKE, Inbox, Waker
from autopilot.common.simlink.transport import ZenohSettings, publisher
from tests.support.procs import free_port

KEY = "vehicle/1/sensors/imu"
pytestmark = pytest.mark.timeout(60)  # every wait below ends on a frame or a wake, never on a clock


@pytest.fixture
def pair():
    """Two peer sessions, the second connected to the first (the autopilot's side of the simulator link)."""
    ep = f"tcp/127.0.0.1:{free_port()}"
    a = ZenohSettings(listen=(ep,)).open()
    b = ZenohSettings(connect=(ep,)).open()
    yield a, b
    b.close()
    a.close()


def _matched(pub: zenoh.Publisher) -> bool:
    return bool(pub.matching_status.matching)  # type: ignore[attr-defined]


def test_frames_arrive_in_publication_order_and_a_wake_is_empty(pair):
    a, b = pair
    inbox = Inbox(b, "vehicle/1/sensors/**", KEY)
    gps, imu = publisher(a, "vehicle/1/sensors/gps"), publisher(a, KEY, trigger=True)
    while not _matched(imu):
        threading.Event().wait(0.01)
    for i in range(50):
        gps.put(b"g%d" % i)
        imu.put(b"i%d" % i)
    got = [inbox.get() for _ in range(100)]
    assert got == [x for i in range(50) for x in (b"g%d" % i, b"i%d" % i)]
    assert inbox.try_get() is None
    threading.Timer(0.05, inbox.wake).start()  # from another thread, while get() blocks
    assert inbox.get() == WAKE == b""


def test_a_wake_never_leaves_its_session(pair):
    """The simulator's wake on the motors key must not reach the autopilot, nor the autopilot's the simulator."""
    a, b = pair
    remote = Inbox(a, KEY)
    pub = publisher(b, KEY, trigger=True)
    while not _matched(pub):  # the remote subscriber (the only one yet) is known
        threading.Event().wait(0.01)
    local = Inbox(b, KEY)
    local.wake()
    pub.put(b"frame")
    assert local.get() == WAKE  # its own session sees the wake, then the frame
    assert local.get() == b"frame"
    assert remote.get() == b"frame"  # the other session only the frame
    assert remote.try_get() is None


def test_the_waker_wakes_at_once_on_a_readable_socket_and_once_per_read(pair):
    _, b = pair
    inbox = Inbox(b, KEY)
    r, w = socket.socketpair()
    try:
        with Waker([inbox], period=3600.0, fds=lambda: [r.fileno()]) as waker:
            w.send(b"x")
            assert inbox.get() == WAKE  # only the socket can have woken it within the hour
            # unread data wakes once: until served() the waker does not look at the socket again (a spin would
            # have queued thousands of wakes by now)
            threading.Event().wait(0.2)
            assert inbox.try_get() is None
            r.recv(1)
            w.send(b"y")
            waker.served()
            assert inbox.get() == WAKE
    finally:
        r.close()
        w.close()


def test_the_waker_wakes_every_period_without_sockets(pair):
    _, b = pair
    inbox = Inbox(b, KEY)
    with Waker([inbox], period=0.01):
        assert [inbox.get() for _ in range(3)] == [WAKE] * 3
