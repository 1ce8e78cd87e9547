import os
import pathlib
import sys

# gRPC (MAVSDK's gRPC API in tests/e2e/test_mavsdk_grpc.py) must not run its at-fork handlers in the children the
# tests fork with a preexec_fn: they exec at once and never use gRPC. Read when gRPC starts, so set before that.
os.environ.setdefault("GRPC_ENABLE_FORK_SUPPORT", "false")

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))


import pytest


@pytest.fixture
def procs(tmp_path):
    """Start project processes with ``procs.start(name, args)`` and MAVSDK gRPC servers with
    ``procs.mavsdk_server(url)``; all are reaped, and none may be left over."""
    from tests.support.mavsdk_grpc import MavsdkServer, running_servers
    from tests.support.procs import Proc, project_processes

    started: list[Proc] = []
    servers: list[MavsdkServer] = []
    endpoints: set[str] = set()

    class Starter:
        workdir = tmp_path

        def start(self, name: str, args: list[str]) -> Proc:
            endpoints.update(a for a in args if a.startswith("tcp/"))
            p = Proc(name, args, tmp_path)
            started.append(p)
            return p

        def mavsdk_server(self, mavlink_url: str) -> MavsdkServer:
            """MAVSDK's gRPC server on ``mavlink_url`` (tests/support/mavsdk_grpc.py), stopped before the rest."""
            server = MavsdkServer(mavlink_url, tmp_path / f"mavsdk_server-{len(servers)}.log")
            servers.append(server)
            return server

    yield Starter()
    for server in servers:  # the clients first: a server outliving its vehicle would only log reconnects
        server.stop()
    for p in started:
        p.stop()
    left = [pid for server in servers for pid in running_servers(server.mavlink_url)]
    assert not left, f"mavsdk_server left behind: {left}"
    # children of children (an autopilot spawned by the simulator) carry the same endpoints
    from tests.support.procs import wait_for

    def leftovers():
        return [c for c in project_processes() if any(e in c for e in endpoints)]

    wait_for(lambda: not leftovers(), timeout=5.0)
    assert not leftovers(), f"processes left behind: {leftovers()}"


@pytest.fixture
def client(procs):
    """A pymavlink client on the API link of a fresh simulator + autopilot, once the vehicle can arm."""
    from tests.support.mavlink import _start

    c = _start(procs)
    yield c
    c.close()


from hypothesis import settings  # noqa: E402

# Deterministic property tests (a fixed seed derived from each test): CI must not fail by chance.
# Explore with `pytest --hypothesis-seed=N` or HYPOTHESIS_PROFILE=explore.
settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(__import__("os").environ.get("HYPOTHESIS_PROFILE", "ci"))
