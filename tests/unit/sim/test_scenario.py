"""Scenario files: the built-in one, TOML loading, and clear errors for bad files."""

import math

import pytest

from sim import runner, scenario


def test_paper_scenario_is_the_papers_flight():
    sc = scenario.paper()
    asmc = runner.flight_controller_config(sc).asmc
    assert sc.waypoints == ((0, 0, 1, math.pi / 6), (5, 0, 1, math.pi / 6), (5, 5, 1, 0))
    assert sc.control_period == 0.01 and sc.duration == 30.0 and sc.controller == "asmc"
    assert asmc.C == (2, 2, 2) and asmc.K0 == (0.1, 0.1, 0.1) and asmc.Gamma == (0.01, 0.01, 0.01)
    assert not asmc.large_error_mode and math.isinf(asmc.ka_max) and not asmc.gate_adaptation
    assert sc.vehicle.mass == 1.0 and sc.vehicle.inertia == (0.015, 0.015, 0.02)
    wp = runner.mission(sc)
    # ENU (5, 0, 1, π/6) is 5 m east, 1 m up, heading 30° from east = NED yaw 60°
    assert wp[1].position == pytest.approx((0.0, 5.0, -1.0))
    assert wp[1].yaw == pytest.approx(math.radians(60.0))


def test_shipped_example_loads(tmp_path):
    from pathlib import Path

    sc = runner.load(str(Path(scenario.__file__).parent / "scenarios" / "gusty-hover.toml"))
    assert sc.name == "gusty-hover" and runner.flight_controller_config(sc).asmc.Gamma == (1.0, 1.0, 1.0)
    assert sc.disturbances.step_torque == (0.009, 0.009, 0.012) and sc.disturbances.uniform_torque != (0, 0, 0)


def test_toml_overrides(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        'name = "x"\nduration = 5\ncontroller = "pd"\nwaypoints = [[1, 2, 3, 0.5]]\n'
        "[vehicle]\ninertia = [0.015, 0.015, 0.03]\n[model]\nmass = 1.1\n"
        '[asmc]\npreset = "flight_stack"\nC = [3, 3, 3]\n[initial]\nposition = [0, 0, 2]\nheading = 1.0\n'
        "[disturbances]\nuniform = false\nconstant_torque = [0.001, 0, 0]\n"
    )
    sc = runner.load(str(f))
    assert sc.controller == "pd" and sc.duration == 5.0 and sc.waypoints == ((1, 2, 3, 0.5),)
    assert sc.vehicle.inertia == (0.015, 0.015, 0.03) and sc.model.mass == 1.1
    fc = runner.flight_controller_config(sc)
    assert fc.asmc.C == (3, 3, 3) and fc.asmc.large_error_mode
    assert fc.airframe.mass == 1.1
    assert sc.disturbances.uniform_torque == (0, 0, 0) and sc.disturbances.constant_torque == (0.001, 0, 0)
    assert not sc.initial.plant_state().on_ground


@pytest.mark.parametrize(
    "text, message",
    [
        ("duration = -1", "duration"),
        ('controller = "lqr"', "controller"),
        ("waypoints = [[1, 2, 3]]", "waypoint 0"),
        ("bogus = 1", "unknown key"),
        ("[vehicle]\nmass = -1", "positive"),
        ("[asmc]\nswitching = 'tanh'", "switching"),
        ("[asmc]\nbogus = 1", "unknown AsmcParams"),
        ("name = [", "not valid TOML"),
    ],
)
def test_bad_files_are_refused_with_the_reason(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(scenario.ScenarioError) as exc:
        runner.load(str(f))
    assert message in str(exc.value) and str(f) in str(exc.value)


def test_missing_file():
    with pytest.raises(scenario.ScenarioError, match="no such scenario"):
        scenario.load("/nonexistent/x.toml")
