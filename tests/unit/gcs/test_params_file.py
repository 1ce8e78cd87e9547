"""Parameter files: QGC's .params (tab-separated sysid, compid, name, value, type) and NAME VALUE rows, written
and read back; a bad row is reported as file:line."""

import pytest

from autopilot.common.mavlink_dialect import common as m
from gcs import params_client as pc

PARAMS = {
    "MPC_LAND_SPEED": (0.7, m.MAV_PARAM_TYPE_REAL32),
    "SDLOG_MODE": (0.0, m.MAV_PARAM_TYPE_INT32),
    "ASMC_K0_R": (0.10000000149011612, m.MAV_PARAM_TYPE_REAL32),
}


def test_qgc_params_round_trip(tmp_path):
    path = tmp_path / "v.params"
    pc.save(path, PARAMS, sysid=3, compid=1)
    lines = path.read_text().splitlines()
    assert lines[0] == "# Onboard parameters for Vehicle 3"
    assert "3\t1\tSDLOG_MODE\t0\t6" in lines
    assert dict(pc.read_file(path)) == pytest.approx({n: v for n, (v, _) in PARAMS.items()})


def test_plain_rows_beside_qgc_rows(tmp_path):
    path = tmp_path / "v.parm"
    pc.save(path, PARAMS)
    assert path.read_text().splitlines()[0].split() == ["ASMC_K0_R", "0.100000001"]
    path.write_text("MPC_LAND_SPEED 0.8  # a comment\n1\t1\tSDLOG_MODE\t2\t6\n")
    assert pc.read_file(path) == [("MPC_LAND_SPEED", 0.8), ("SDLOG_MODE", 2.0)]


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("1\t1\tMPC_LAND_SPEED\tfast\t9\n", ":1: not a number: 'fast'"),
        ("# header\n1\tone\tMPC_LAND_SPEED\t0.7\t9\n", ":2: sysid, compid and type must be integers"),
        ("1\t1\tMPC_LAND_SPEED\t0.7\t42\n", ":1: 42 is not a MAV_PARAM_TYPE"),
        ("\n\nMPC_LAND_SPEED 0.7 9\n", ":3: expected NAME VALUE or SYSID COMPID NAME VALUE TYPE"),
    ],
)
def test_bad_rows_name_file_and_line(tmp_path, text, error):
    path = tmp_path / "bad.params"
    path.write_text(text)
    with pytest.raises(ValueError, match=f"^{path}{error}".replace("(", r"\(").replace("[", r"\[")):
        pc.read_file(path)
