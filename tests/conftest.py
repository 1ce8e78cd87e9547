import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))


import pytest


@pytest.fixture
def procs(tmp_path):
    """Start project processes with ``procs.start(name, args)``; all are reaped, and none may be left over."""
    from tests.support.procs import Proc, project_processes

    started: list[Proc] = []
    endpoints: set[str] = set()

    class Starter:
        workdir = tmp_path

        def start(self, name: str, args: list[str]) -> Proc:
            endpoints.update(a for a in args if a.startswith("tcp/"))
            p = Proc(name, args, tmp_path)
            started.append(p)
            return p

    yield Starter()
    for p in started:
        p.stop()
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
