"""The ``px4``/``paper`` profile option of every program that starts an autopilot, without processes: the default
is px4 everywhere but the paper's own runs, and a bad name is a usage error."""

import pytest

from autopilot import cli as autopilot_cli
from gcs.cli import build_parser as gcs_parser
from gcs.live import sitl_profile
from sim import fleet
from sim.stack import SitlStack, VehicleEndpoints


def test_autopilot_flies_px4_unless_told_paper():
    assert autopilot_cli.build_parser().parse_args([]).profile == "px4"
    assert autopilot_cli.build_parser().parse_args(["--profile", "paper"]).profile == "paper"
    with pytest.raises(SystemExit):
        autopilot_cli.build_parser().parse_args(["--profile", "ardupilot"])


def test_sitl_stack_passes_its_profile_to_every_autopilot():
    ep = VehicleEndpoints(1, 14550, 14540, "tcp/127.0.0.1:7447")
    cmd = SitlStack()._autopilot_command(ep)
    assert cmd[cmd.index("--profile") + 1] == "px4"
    cmd = SitlStack(profile="paper")._autopilot_command(ep)
    assert cmd[cmd.index("--profile") + 1] == "paper"
    with pytest.raises(ValueError, match="profile"):
        SitlStack(profile="ardupilot").check()


def test_fleet_takes_the_profile_and_reports_it():
    args = fleet.build_parser().parse_args([])
    assert fleet.stack_from_args(args).profile == "px4"
    stack = fleet.stack_from_args(fleet.build_parser().parse_args(["--profile", "paper"]))
    assert stack.profile == "paper" and fleet.endpoints(stack)["profile"] == "paper"


@pytest.mark.parametrize(
    ("argv", "profile"),
    [
        (["fly", "paper", "--sitl"], "paper"),  # make demo: the paper's flight
        (["fly", "mission.plan", "--sitl"], "px4"),
        (["fly", "paper", "--sitl", "--profile", "px4"], "px4"),
    ],
)
def test_gcs_fly_sitl_flies_the_papers_mission_as_the_paper(argv, profile):
    assert sitl_profile(gcs_parser().parse_args(argv)) == profile


def test_sim_sitl_gives_every_autopilot_px4s_payload_link_unless_ports_are_free():
    stack = fleet.stack_from_args(fleet.build_parser().parse_args(["--vehicles", "2"]))
    assert stack.payload_port == 14280
    for vid in (1, 2):
        cmd = stack._autopilot_command(VehicleEndpoints(vid, 14550, 14539 + vid, "tcp/127.0.0.1:7447"))
        assert f"payload=udpin:127.0.0.1:{14279 + vid}" in cmd  # PX4 SITL: 14280 + instance
    assert fleet.stack_from_args(fleet.build_parser().parse_args(["--free-ports"])).payload_port is None
    assert not any("payload=" in a for a in SitlStack()._autopilot_command(VehicleEndpoints(1, 1, 2, "tcp/x:1")))
