"""The parameter table generated from the configuration's declarations: one row per declaration (per axis),
name order, shared and optional fields, the declaration checks, and docs/parameters.md in sync with it."""

from dataclasses import dataclass

import pytest

from autopilot import config
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.params import ParamError, ParamStore, table
from autopilot.params_doc import PATH, render
from autopilot.paramspec import XY_Z, enum, optional, own, shared


def test_docs_parameters_md_is_the_generated_reference():
    assert PATH.read_text() == render(), "run python -m autopilot.params_doc"


def test_the_table_is_in_name_order_with_each_name_once():
    names = [p.name for p in table()]
    assert names == sorted(names) and len(set(names)) == len(names) and max(map(len, names)) <= 16
    assert {"ASMC_C_R", "ASMC_C_P", "ASMC_C_Y", "POS_K3_XY", "POS_K3_Z", "MIS_ACK_RPT"} <= set(names)


@dataclass(frozen=True)
class _Inner:
    gain: tuple[float, float, float] = own((1.0, 1.0, 2.0), "T_GAIN", 0.0, 9.0, axes=XY_Z)
    twin: float = shared(3.0, "T_LIM")


@dataclass(frozen=True)
class _Toy:
    lim: float = own(3.0, "T_LIM", 0.0, 9.0, "m", "a limit")
    way: str = own("a", "T_WAY", conv=enum(("a", "b")))
    inner: _Inner | None = optional(_Inner, "no inner group here")


def test_axes_shared_fields_and_an_optional_group_from_the_declarations():
    rows = {p.name: p for p in table(_Toy)}
    assert list(rows) == ["T_GAIN_XY", "T_GAIN_Z", "T_LIM", "T_WAY"]
    assert (rows["T_WAY"].kind, rows["T_WAY"].lo, rows["T_WAY"].hi) == ("INT32", 0.0, 1.0)
    toy = _Toy()
    assert rows["T_GAIN_Z"].get(toy) == 2.0  # an absent group reads as its defaults
    with pytest.raises(ParamError, match="T_GAIN_XY: no inner group here"):
        rows["T_GAIN_XY"].apply(toy, 4.0)
    assert rows["T_LIM"].apply(toy, 5.0) == _Toy(lim=5.0)  # the shared field's group is absent: skipped
    with_inner = _Toy(inner=_Inner())
    assert rows["T_LIM"].apply(with_inner, 5.0) == _Toy(lim=5.0, inner=_Inner(twin=5.0))
    assert rows["T_GAIN_XY"].apply(with_inner, 4.0).inner.gain == (4.0, 4.0, 2.0)
    assert rows["T_WAY"].apply(toy, 1).way == "b"


def test_a_shared_name_nobody_declares_is_refused():
    @dataclass(frozen=True)
    class Broken:
        x: float = shared(1.0, "NOBODY")

    with pytest.raises(TypeError, match="NOBODY"):
        table(Broken)


def test_a_px4_profile_value_shared_with_the_envelope_reaches_both():
    s = ParamStore(FlightController(config.apply_profile(FlightControllerConfig(), {}, "px4")))
    s.set("MPC_TILTMAX_AIR", 30.0)
    cfg = s.fc.config
    assert cfg.commander.sticks.tilt_max_air == 30.0 and cfg.envelope.tilt_max_deg == 30.0
    assert s.fc.commander.config().envelope == cfg.envelope and s.fc.commander.p == cfg.commander


def test_the_take_off_altitude_is_one_value_for_the_parameter_and_the_command():
    s = ParamStore(FlightController(FlightControllerConfig()))
    s.set("MIS_TAKEOFF_ALT", 6.0)
    assert s.fc.commander.p.takeoff_altitude == 6.0 and s.fc.config.commander.takeoff_altitude == 6.0
    s.fc.set_takeoff_altitude(4.0)  # a takeoff command's altitude (NAV_TAKEOFF param7)
    assert s.value(s.index["MIS_TAKEOFF_ALT"]) == 4.0 and s.fc.commander.p.takeoff_altitude == 4.0


def test_mis_ack_rpt_is_what_the_mission_service_reads():
    s = ParamStore(FlightController(FlightControllerConfig()))
    assert s.fc.mission_ack_repeats == 3
    s.set("MIS_ACK_RPT", 0)
    assert s.fc.mission_ack_repeats == 0
    with pytest.raises(ParamError, match="out of range"):
        s.set("MIS_ACK_RPT", 11)
