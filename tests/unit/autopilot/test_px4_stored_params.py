"""The table of PX4 parameters stored without effect: sound rows, PX4's numbers for the names the suite touches,
and no name the vehicle already models."""

import math

import pytest

from autopilot.common.failures import DEFAULT_ACCEL_NOISE
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.params import ParamError, ParamStore, table
from autopilot.px4_stored_params import BY_NAME, STORED_PARAMS, Effect, StoredParam, table_errors


def test_the_table_is_sound():
    assert table_errors() == []


def test_table_errors_finds_each_kind_of_mistake():
    bad = (
        StoredParam("DUP", "INT32", 0, 0, 1, "", "x"),
        StoredParam("DUP", "INT32", 0, 0, 1, "", "x"),
        StoredParam("A_NAME_LONGER_THAN_16", "REAL32", 0.0, 0.0, 1.0, "", "x"),
        StoredParam("OUT", "REAL32", 2.0, 0.0, 1.0, "", "x"),
        StoredParam("HALF", "INT32", 0.5, 0, 1, "", "x"),
        StoredParam("NOWHY", "INT32", 0, 0, 1, "", "x", Effect.MODEL),
    )
    errors = "\n".join(table_errors(bad))
    for word in (
        "DUP: listed twice",
        "A_NAME_LONGER_THAN_16",
        "OUT: 2 is outside",
        "HALF: INT32 needs an integer",
        "NOWHY: MODEL without",
    ):
        assert word in errors


@pytest.mark.parametrize(
    "name",
    [
        "COM_RCL_EXCEPT",
        "EKF2_HGT_REF",
        "RTL_TYPE",
        "SENS_BAR_AUTOCAL",
        "MPC_XY_P",
        "GF_SOURCE",
        "GF_CONT_H_MARGIN",
        "GF_CONT_ACTION",
        "COM_FAIL_ACT_T",
        "MC_AIRMODE",
        "CA_FAILURE_MODE",
        "RTL_APPR_FORCE",
        "MIS_TKO_LAND_REQ",
    ],
)
def test_every_name_the_suite_sets_or_gets_is_listed(name):
    assert name in BY_NAME or name in ParamStore(FlightController(FlightControllerConfig())).index  # or modelled


@pytest.mark.parametrize(
    "name, kind, default, lo, hi",
    [
        ("COM_RCL_EXCEPT", "INT32", 0, 0, 31),
        ("EKF2_HGT_REF", "INT32", 1, 0, 3),
        ("GF_SOURCE", "INT32", 0, 0, 1),
        ("MPC_XY_P", "REAL32", 0.95, 0.0, 2.0),
        ("PWM_MAIN_DIS5", "INT32", 900, 0, 2200),
    ],
)
def test_px4_types_defaults_and_ranges(name, kind, default, lo, hi):
    p = BY_NAME[name]
    assert (p.kind, p.default, p.lo, p.hi) == (kind, default, lo, hi)


def test_check_refuses_what_px4_refuses():
    hgt = BY_NAME["EKF2_HGT_REF"]
    assert hgt.check(3) is None
    assert "outside" in (hgt.check(4) or "")
    assert "integer" in (hgt.check(1.5) or "")
    assert "finite" in (BY_NAME["MPC_XY_P"].check(math.nan) or "")


def test_the_names_the_suite_needs_are_modelled_where_their_effect_is_needed():
    store = ParamStore(FlightController(FlightControllerConfig()))
    modelled = (
        ("PWM_MAIN_FUNC1", "INT32", 101),
        ("PWM_MAIN_FUNC5", "INT32", 0),
        ("SYS_FAIL_G_BIAS", "REAL32", 0.05),
        ("SYS_FAIL_A_NOISE", "REAL32", DEFAULT_ACCEL_NOISE),
    )
    for name, kind, default in modelled:
        i = store.index[name]
        assert name not in BY_NAME and store.params[i].kind == kind and store.value(i) == pytest.approx(default)
    store.set("PWM_MAIN_FUNC5", 305)
    assert store.fc.config.outputs.functions[4] == 305


def test_no_name_is_both_modelled_and_stored():
    assert {p.name for p in table()} & set(BY_NAME) == set()


def test_the_store_holds_them_typed_range_checked_and_persisted(tmp_path):
    path = tmp_path / "params.json"
    store = ParamStore(FlightController(FlightControllerConfig()), path)
    assert len(store) == len(table()) + len(STORED_PARAMS) > 100  # PX4's test_param_ftp asks for more than 100
    assert [p.name for p in store.params] == sorted(p.name for p in store.params)  # PX4's order: by name
    i = store.index["MPC_XY_P"]
    assert store.value(i) == pytest.approx(0.95) and store.params[i].kind == "REAL32"
    assert store.set("MPC_XY_P", 1.95) == pytest.approx(1.95)
    assert store.set("SENS_BAR_AUTOCAL", 0) == 0.0
    for name, bad, why in (
        ("MPC_XY_P", 2.5, "outside"),
        ("RTL_TYPE", 1.5, "integer"),
        ("MPC_XY_P", math.inf, "finite"),
    ):
        with pytest.raises(ParamError, match=why):
            store.set(name, bad)
    assert store.value(i) == pytest.approx(1.95)
    again = ParamStore(FlightController(FlightControllerConfig()), path)
    assert again.value(i) == pytest.approx(1.95) and again.value(again.index["SENS_BAR_AUTOCAL"]) == 0.0


def test_model_rows_name_a_case_and_stored_rows_do_not_claim_one():
    assert all(p.why for p in STORED_PARAMS if p.effect is Effect.MODEL)
    assert {p.name for p in STORED_PARAMS if p.effect is Effect.MODEL} >= {
        "COM_RCL_EXCEPT",
        "EKF2_HGT_REF",
    }
