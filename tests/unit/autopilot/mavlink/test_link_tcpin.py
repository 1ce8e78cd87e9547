"""A tcpin MAVLink endpoint: a client that leaves frees the endpoint for the next one, and nothing spins."""

from __future__ import annotations

import socket
import time

import pytest

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.link import Endpoint, Link
from tests.support.procs import free_port


def _heartbeat() -> bytes:
    mav = m.MAVLink(None, srcSystem=255, srcComponent=190)
    return mav.heartbeat_encode(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(mav)


def _poll_until(link: Link, predicate, seconds: float = 10.0) -> list:
    """Poll as the interface does (every few ms) until ``predicate(messages so far)``; the messages."""
    got: list = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        got += list(link.receive())
        if predicate(got):
            return got
        time.sleep(0.005)
    raise AssertionError(f"not within {seconds} s; got {got}")


@pytest.mark.timeout(60)
def test_a_client_that_closes_frees_the_endpoint_for_the_next_one():
    port = free_port()
    link = Link(Endpoint(f"tcpin:127.0.0.1:{port}"), 1)
    try:
        assert link.fileno() is None  # listening, no client yet
        first = socket.create_connection(("127.0.0.1", port))
        first.sendall(_heartbeat())
        assert _poll_until(link, lambda got: any(x.get_type() == "HEARTBEAT" for x in got))
        assert link.fileno() is not None
        first.close()  # a clean close: recv() gives b"" from now on
        _poll_until(link, lambda got: link.fileno() is None)  # the departed client's socket is dropped
        second = socket.create_connection(("127.0.0.1", port))
        second.sendall(_heartbeat())
        assert _poll_until(link, lambda got: any(x.get_type() == "HEARTBEAT" for x in got))
        second.close()
    finally:
        link.conn.close()
