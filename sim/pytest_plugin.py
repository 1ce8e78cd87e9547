"""pytest plugin (registered as ``sitl`` through the ``pytest11`` entry point): a whole SITL stack per test.

    import pytest

    @pytest.mark.sitl(vehicles=1, speed=3)          # optional; these are the defaults
    def test_my_ground_software(sitl):
        url = sitl.vehicles[0].gcs_url               # "udpin:127.0.0.1:PORT" for pymavlink
        mavsdk_url = sitl.vehicles[0].mavsdk_url     # "udpin://127.0.0.1:PORT" for MAVSDK
        ...

The marker takes :class:`sim.stack.SitlStack`'s arguments (``vehicles`` for ``vehicles_count``, ``speed``,
``realtime``, ``scenario``, ``duration``, ``controller``, ``feedback``, ``profile`` (default ``px4``, PX4 SITL's
envelope; ``paper`` flies as the paper), ``healthy_timeout``, ``shared_gcs_port``,
``autopilot_args``, ``first_id``, ``zenoh_router``, ``zenoh_config``, ``monitor``; keep the ports free, the default,
so that tests never collide with a ground station on 14550).
The fixture yields once every vehicle is armable with a home position, keeps the processes' output in the test's
``tmp_path/sitl``, appends it to the report of a failing test, and fails the test if a process outlives teardown.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from sim.stack import SitlStack


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "sitl(**options): options of the `sitl` fixture's SitlStack")


@pytest.fixture
def sitl(request: pytest.FixtureRequest, tmp_path) -> Iterator[SitlStack]:
    """A running simulator + autopilot stack on free loopback ports (see the module docstring)."""
    marker = request.node.get_closest_marker("sitl")
    options = dict(marker.kwargs) if marker else {}
    if "vehicles" in options:
        options["vehicles_count"] = options.pop("vehicles")
    options.setdefault("log_dir", tmp_path / "sitl")
    stack = SitlStack(**options)
    with stack:
        pids = stack.pids
        yield stack
    assert stack.log_dir is not None  # set when the stack starts
    for log in sorted(stack.log_dir.glob("*.log")):
        request.node.add_report_section("teardown", log.stem, log.read_text(errors="replace")[-4000:])
    alive = [pid for pid in pids if _running(pid)]
    assert not alive, f"SITL processes outlived the stack: {alive}"


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False
