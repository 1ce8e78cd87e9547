"""``python -m sim run`` end to end, as a user runs it."""

import json
import subprocess
import sys

import numpy as np

from sim.flightlog import SCHEMA


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sim", *args], capture_output=True, text=True, timeout=120, cwd=cwd)


def test_help():
    r = _run("--help")
    assert r.returncode == 0 and "run" in r.stdout
    r = _run("run", "--help")
    assert r.returncode == 0 and "--controller" in r.stdout and "--out" in r.stdout


def test_run_paper_writes_the_report(tmp_path):
    out = tmp_path / "paper"
    r = _run("run", "paper", "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "scenario",
        "controller",
        "sim_seconds",
        "wall_seconds",
        "real_time_factor",
        "waypoints",
        "final_position",
        "attitude_error_deg",
        "ka_final",
        "ka_monotone",
        "torque_total_variation",
    ):
        assert key in summary
    assert summary["scenario"] == "paper" and summary["controller"] == "asmc" and summary["sim_seconds"] == 30.0
    assert set(summary["attitude_error_deg"]) == {"rms", "max"}
    with np.load(out / "log.npz") as log:
        for key, (cols, _) in SCHEMA.items():
            assert log[key].shape[0] == 3000 and (cols == 1 or log[key].shape[1] == cols), key
        assert log["waypoints_enu"].shape == (3, 4)
    png = (out / "figure.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_json_output_and_pd(tmp_path):
    r = _run("run", "paper", "--controller", "pd", "--json", "--no-figure")
    assert r.returncode == 0
    assert json.loads(r.stdout)["controller"] == "pd"


def test_bad_scenario_exit_code(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("duration = 'long'")
    r = _run("run", str(f))
    assert r.returncode == 2 and "bad.toml" in r.stdout
    assert _run("run", "nope").returncode == 2


def test_failed_flight_exit_code(tmp_path):
    f = tmp_path / "short.toml"
    f.write_text("duration = 2.0\n")  # the paper mission cannot finish in 2 s
    r = _run("run", str(f), "--no-figure")
    assert r.returncode == 1


def test_scheduled_failures_apply_in_process_and_across_the_two_processes(tmp_path):
    f = tmp_path / "faults.toml"
    f.write_text(
        'duration = 8.0\n[[faults]]\nat = 4.0\nunit = "gps"\ntype = "off"\n'
        '[[faults]]\nat = 5.0\nunit = "battery"\ntype = "wrong"\n'
    )
    r = _run("run", str(f), "--json", "--no-figure")
    s = json.loads(r.stdout)
    assert [(x["t_s"], x["failure"], x["source"]) for x in s["failures"]] == [(4.0, "gps off", "scenario")]
    out = tmp_path / "two"
    r = _run("--scenario", str(f), "--spawn-autopilot", "--out", str(out), "--no-figure", "-v")
    s = json.loads((out / "summary.json").read_text())
    assert [(x["t_s"], x["failure"]) for x in s["failures"]] == [(4.0, "gps off")], r.stdout + r.stderr
    # the autopilot process read the same file and applied its own unit, the battery
    assert "failure scheduled: battery wrong" in r.stderr and "GPS #0 fail" in r.stderr


def test_wind_options_fly_the_same_air_in_process_and_across_the_two_processes(tmp_path):
    f = tmp_path / "short.toml"
    f.write_text("duration = 6.0\n")
    wind = ("--wind", "4/270", "--turbulence", "light", "--no-figure")
    r = _run("run", str(f), "--out", str(tmp_path / "one"), *wind)
    assert r.returncode in (0, 1), r.stdout + r.stderr  # 6 s is too short for the mission: only the air matters
    r = _run("--scenario", str(f), "--spawn-autopilot", "--out", str(tmp_path / "two"), *wind)
    with np.load(tmp_path / "one" / "log.npz") as one, np.load(tmp_path / "two" / "log.npz") as two:
        assert one["wind"][:, 1].mean() > 2.0 and one["wind"][:, 0].std() > 0.1  # from the west, gusting
        assert np.array_equal(one["wind"], two["wind"]), r.stdout + r.stderr  # the same seeded air, step by step
        assert np.abs(one["position"] - two["position"]).max() < 1e-3
    assert _run("--wind", "west", "--scenario", str(f)).returncode == 2
