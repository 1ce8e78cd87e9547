"""The parameter table: limits, types, effect on the controller configuration, persistence and broken files."""

import json

import pytest

from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.params import ParamError, ParamStore


def _store(path=None):
    return ParamStore(FlightController(FlightControllerConfig()), path)


def test_values_reach_the_configuration_the_controller_steps_with():
    s = _store()
    s.set("ASMC_GAM_P", 0.5)
    s.set("POS_K4_XY", 2.0)
    s.set("ASMC_SW", 1)
    cfg = s.fc.config
    assert cfg.asmc.Gamma == (0.01, 0.5, 0.01) and cfg.position.K4 == (2.0, 2.0, 1.0)
    assert cfg.asmc.switching == "boundary_layer"
    s.set("RTL_RETURN_ALT", 25.0)
    assert s.fc.commander.p.rtl_altitude == 25.0


@pytest.mark.parametrize(
    "name, value, why",
    [
        ("ASMC_C_R", -1.0, "out of range"),
        ("ASMC_C_R", float("inf"), "finite"),
        ("ATT_CTRL", 0.5, "integer"),
        ("NOPE", 1.0, "unknown"),
    ],
)
def test_refusals_keep_the_old_value(name, value, why):
    s = _store()
    before = s.fc.config
    with pytest.raises(ParamError, match=why):
        s.set(name, value)
    assert s.fc.config == before


def test_persistence_and_broken_files(tmp_path, caplog):
    path = tmp_path / "p.json"
    s = _store(path)
    s.set("ASMC_K0_R", 0.3)
    assert json.loads(path.read_text())["ASMC_K0_R"] == pytest.approx(0.3)
    assert _store(path).fc.config.asmc.K0[0] == pytest.approx(0.3)
    path.write_text("{broken")
    assert _store(path).fc.config.asmc.K0[0] == pytest.approx(0.1)  # defaults, file reported
    assert "ignored" in caplog.text
    path.write_text(json.dumps({"ASMC_K0_R": 0.2, "ASMC_C_R": 1e9, "GONE": 1}))
    s3 = _store(path)
    assert s3.fc.config.asmc.K0[0] == pytest.approx(0.2) and s3.fc.config.asmc.C[0] == 2.0  # bad entry skipped


def test_orbit_and_follow_target_parameters_have_px4s_defaults_and_reach_the_commander():
    s = _store()
    defaults = {
        "MC_ORBIT_RAD_MAX": 1000.0,
        "MC_ORBIT_YAW_MOD": 0,
        "FLW_TGT_HT": 8.0,
        "FLW_TGT_DST": 8.0,
        "FLW_TGT_FA": 180.0,
        "FLW_TGT_RS": 0.1,
        "FLW_TGT_ALT_M": 0,
        "FLW_TGT_MAX_VEL": 5.0,
    }
    for name, value in defaults.items():
        assert s.value(s.index[name]) == pytest.approx(value), name
    s.set("MC_ORBIT_RAD_MAX", 50.0)
    s.set("FLW_TGT_DST", 12.0)
    s.set("FLW_TGT_ALT_M", 2)
    p = s.fc.commander.p
    assert p.orbit.radius_max == 50.0 and p.follow.distance == 12.0 and p.follow.altitude_mode == 2
    assert s.fc.config.commander == p  # kept with the configuration too
    assert s.set("FLW_TGT_FA", 480.0) == pytest.approx(120.0)  # PX4 wraps an out-of-range follow angle
    with pytest.raises(ParamError, match="out of range"):
        s.set("FLW_TGT_HT", 5.0)  # PX4's minimum is 8 m
    with pytest.raises(ParamError, match="out of range"):
        s.set("MC_ORBIT_YAW_MOD", 5)


def test_manual_control_parameters_have_px4_sitl_defaults_and_reach_the_commander():
    s = _store()
    want = {
        "COM_RC_LOSS_T": 0.5,
        "NAV_RCL_ACT": 2,
        "COM_RC_IN_MODE": 1,
        "MPC_HOLD_DZ": 0.1,
        "MPC_XY_MAN_EXPO": 0.6,
        "MPC_Z_MAN_EXPO": 0.6,
        "MPC_YAW_EXPO": 0.6,
        "MPC_VEL_MANUAL": 10.0,
        "MPC_Z_VEL_MAX_UP": 3.0,
        "MPC_Z_VEL_MAX_DN": 1.5,
        "MPC_MAN_Y_MAX": 150.0,
        "MPC_MAN_TILT_MAX": 35.0,
        "MPC_HOLD_MAX_XY": 0.8,
        "MPC_HOLD_MAX_Z": 0.6,
        "MPC_POS_MODE": 4,
        "MPC_ACC_HOR": 3.0,
        "MPC_JERK_MAX": 8.0,
        "MPC_TILTMAX_AIR": 45.0,
    }
    for name, value in want.items():
        assert s.value(s.index[name]) == pytest.approx(value), name
    assert s.params[s.index["NAV_RCL_ACT"]].kind == "INT32" and s.params[s.index["COM_RC_IN_MODE"]].kind == "INT32"
    s.set("MPC_VEL_MANUAL", 5.0)
    s.set("COM_RC_LOSS_T", 2.0)
    s.set("NAV_RCL_ACT", 3)
    p = s.fc.commander.p
    assert p.sticks.vel_manual == 5.0 and p.rc_loss_timeout == 2.0 and p.rc_loss_action == 3
    assert s.fc.config.commander == p
    with pytest.raises(ParamError, match="out of range"):
        s.set("MPC_VEL_MANUAL", 50.0)
    assert s.fc.commander.p.sticks.vel_manual == 5.0
    with pytest.raises(ParamError, match="MPC_POS_MODE must be 0 or 4"):
        s.set("MPC_POS_MODE", 2)
    assert s.value(s.index["MPC_POS_MODE"]) == 4
    s.set("MPC_POS_MODE", 0)
    assert s.fc.commander.p.sticks.pos_mode == 0
