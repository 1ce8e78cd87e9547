"""The Python API behind ``gcs fly --sitl`` and the pytest plugin: a stack of several vehicles, its teardown,
and a stack that cannot start."""

import json
from pathlib import Path

import pytest

from sim.stack import SitlStack, StackError
from tests.support.procs import gcs


@pytest.mark.sitl(vehicles=2, speed=3)
def test_two_vehicles_each_on_their_own_ports(sitl):
    ports = {p for v in sitl.vehicles for p in (v.gcs_port, v.api_port)}
    assert len(ports) == 4 and len({v.zenoh_endpoint for v in sitl.vehicles}) == 2
    for v in sitl.vehicles:
        for url in (v.gcs_url, v.api_url):
            r = gcs("--url", url, "--json", "heartbeat", timeout=60)
            assert r.returncode == 0, r.stdout + r.stderr
            assert json.loads(r.stdout)["sysid"] == v.vehicle_id


@pytest.mark.sitl(vehicles=2, speed=3, shared_gcs_port=True)
def test_sysid_picks_one_vehicle_of_several_on_one_link(sitl):
    """PX4 SITL fleets all send to 14550: `--sysid` is how a ground station tells them apart."""
    one, two = sitl.vehicles
    assert one.gcs_url == two.gcs_url

    def ask(url, *args):
        r = gcs("--url", url, "--json", *args, timeout=60)
        assert r.returncode == 0, r.stdout + r.stderr
        return json.loads(r.stdout)

    assert ask(one.gcs_url, "--sysid", "2", "heartbeat")["sysid"] == 2
    assert ask(one.gcs_url, "--sysid", "2", "arm")["sysid"] == 2
    assert ask(two.api_url, "heartbeat")["armed"] is True
    assert ask(one.api_url, "heartbeat")["armed"] is False


def test_close_reaps_everything_and_reports_exit_codes(tmp_path):
    stack = SitlStack(speed=3, log_dir=tmp_path)
    with stack:
        pids = stack.pids
        assert len(pids) == 2
    codes = stack.close() or {}
    for pid in pids:
        assert not Path(f"/proc/{pid}").exists() or open(f"/proc/{pid}/stat").read().split()[2] == "Z"
    assert codes == {}  # already closed by the context manager
    assert "simulated / wall time" in (tmp_path / "sim-1.log").read_text()  # the simulator wrote its summary


def test_a_stack_that_cannot_start_says_why(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle]\nmass = -1\n")
    with pytest.raises(StackError) as err:
        with SitlStack(scenario=str(bad), log_dir=tmp_path / "logs", healthy_timeout=30):
            pass
    assert "exited with status 2" in str(err.value) and "mass" in str(err.value)
