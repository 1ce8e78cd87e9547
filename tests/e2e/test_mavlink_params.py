"""PARAM protocol with a real client (pymavlink) against the real processes, and parameter persistence."""

import json

import pytest

from tests.support.mavlink import NAN, _name, _set, _start, m


def test_list_read_and_indices(client):
    c = client
    c.conn.mav.param_request_list_send(1, 0)  # compid 0, as QGC does
    seen = {}
    while True:
        v = c.recv(["PARAM_VALUE"], timeout=5)
        seen[v.param_index] = (_name(v), v.param_count, v.param_type)
        if len(seen) == v.param_count:
            break
    count = next(iter(seen.values()))[1]
    assert sorted(seen) == list(range(count)) and count >= 30
    names = {n for n, _, _ in seen.values()}
    for required in (
        "ASMC_C_R",
        "ASMC_K0_R",
        "ASMC_GAM_Y",
        "ASMC_KA_MAX",
        "ATT_CTRL",
        "MPC_THR_HOVER",
        "MIS_TAKEOFF_ALT",
        "RTL_RETURN_ALT",
        "PD_K1_R",
        "POS_K3_XY",
    ):
        assert required in names
    by_name = {n: (i, t) for i, (n, _, t) in seen.items()}
    assert by_name["ATT_CTRL"][1] == m.MAV_PARAM_TYPE_INT32 and by_name["ASMC_C_R"][1] == m.MAV_PARAM_TYPE_REAL32
    c.conn.mav.param_request_read_send(1, 1, b"ASMC_K0_P", -1)
    v = c.recv(["PARAM_VALUE"], cond=lambda p: _name(p) == "ASMC_K0_P")
    assert v.param_value == pytest.approx(0.1) and v.param_index == by_name["ASMC_K0_P"][0]
    c.conn.mav.param_request_read_send(1, 1, b"", by_name["MIS_TAKEOFF_ALT"][0])
    assert c.recv(["PARAM_VALUE"], cond=lambda p: _name(p) == "MIS_TAKEOFF_ALT").param_value == pytest.approx(2.5)


def test_set_echoes_the_value_in_force_and_refuses_bad_values(client):
    c = client
    assert _set(c, "ASMC_C_R", 3.0)[0] == pytest.approx(3.0)
    value, v = _set(c, "ASMC_C_R", 1000.0)  # out of range: the old value is echoed
    assert value == pytest.approx(3.0) and v.param_index >= 0
    c.wait_text("out of range")
    assert _set(c, "ASMC_C_R", NAN)[0] == pytest.approx(3.0)
    assert _set(c, "ATT_CTRL", 1, m.MAV_PARAM_TYPE_INT32)[0] == 1  # byte-wise INT32
    assert _set(c, "ATT_CTRL", 0, m.MAV_PARAM_TYPE_REAL32)[0] == 1  # wrong type: refused, stored type echoed
    assert _set(c, "ATT_CTRL", 0, m.MAV_PARAM_TYPE_INT32)[0] == 0
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert _set(c, "ATT_CTRL", 1, m.MAV_PARAM_TYPE_INT32)[0] == 0  # only while disarmed
    c.wait_text("only be changed while disarmed")


def test_a_gain_change_shows_in_the_controller_telemetry(client):
    c = client
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
    c.wait_text("takeoff complete")

    def ka():
        return c.recv(["DEBUG_VECT"], cond=lambda d: d.name == "ASMC_KA")

    before = ka()
    assert before.x < 0.12  # Γ = 0.01: Ka barely moves
    assert _set(c, "ASMC_GAM_R", 50.0)[0] == pytest.approx(50.0)
    after = c.recv(["DEBUG_VECT"], timeout=15, cond=lambda d: d.name == "ASMC_KA" and d.x > before.x + 0.02)
    assert after.y == pytest.approx(before.y, abs=0.01)  # only the roll gain was changed


def test_parameters_persist_across_restarts(procs, tmp_path):
    path = tmp_path / "params.json"
    c = _start(procs, "--params", str(path), name="first")
    assert _set(c, "ASMC_K0_Y", 0.25)[0] == pytest.approx(0.25)
    c.close()
    assert json.loads(path.read_text())["ASMC_K0_Y"] == pytest.approx(0.25)
    c2 = _start(procs, "--params", str(path), name="second")
    c2.conn.mav.param_request_read_send(1, 1, b"ASMC_K0_Y", -1)
    v = c2.recv(["PARAM_VALUE"], cond=lambda p: _name(p) == "ASMC_K0_Y")
    assert v.param_value == pytest.approx(0.25)
    c2.close()
