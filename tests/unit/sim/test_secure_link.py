"""The secure link's access-control block and per-process configurations (sim.secure_link), and the per-process
configuration file a routed SitlStack hands out."""

import json
from pathlib import Path

import pytest
import zenoh

from sim.secure_link import access_control, client_config, router_config, vehicle_ids, writes
from sim.stack import SitlStack, VehicleEndpoints


def test_each_process_may_write_only_its_own_keys():
    assert writes("sim", 3) == ["vehicle/3/sensors/**", "vehicle/3/status/sim", "vehicle/3/alive/sim"]
    ap = writes("autopilot", 3)
    assert "vehicle/3/actuators/**" in ap and "vehicle/3/alive/autopilot" in ap
    assert not any(k.startswith("vehicle/3/sensors") for k in ap)


def test_the_acl_denies_by_default_and_binds_each_name_to_its_vehicle():
    acl = access_control([1, 2])
    assert acl["enabled"] and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    by_subject = {p["subjects"][0]: p["rules"] for p in acl["policies"]}
    assert set(by_subject) == {"sim-1", "autopilot-1", "sim-2", "autopilot-2"}
    for name, ids in by_subject.items():
        n = name.rsplit("-", 1)[1]
        for rid in ids:
            assert all(k.startswith(f"vehicle/{n}/") for k in rules[rid]["key_exprs"]), (name, rid)
        ingress_puts = [
            k
            for rid in ids
            if "ingress" in rules[rid]["flows"] and "put" in rules[rid]["messages"]
            for k in rules[rid]["key_exprs"]
        ]
        assert ingress_puts == writes(name.rsplit("-", 1)[0], int(n))
    assert {s["id"]: s["cert_common_names"] for s in acl["subjects"]}["autopilot-2"] == ["autopilot-2"]
    assert "usernames" in access_control([1], "usernames")["subjects"][0]


def test_the_configurations_are_zenohs(tmp_path: Path):
    for cfg in (
        router_config(tmp_path, "tls/127.0.0.1:7447", [1], users=True),
        client_config(tmp_path, "sim-1", "tls/127.0.0.1:7447", "pw"),
    ):
        zenoh.Config.from_json5(json.dumps(cfg))  # parsed by Zenoh itself: no unknown key


def test_vehicle_id_ranges():
    assert vehicle_ids("1-3,7") == [1, 2, 3, 7]
    with pytest.raises(ValueError):
        vehicle_ids("0-2")


def test_a_routed_stack_gives_each_process_its_own_file():
    stack = SitlStack(zenoh_router="tls/127.0.0.1:7447", zenoh_config=Path("secure/{role}-{id}.json5"))
    ep = VehicleEndpoints(4, 1, 2, "tls/127.0.0.1:7447")
    assert stack._zenoh_flags(ep)[:2] == ["--zenoh-config", "secure/sim-4.json5"]
    assert stack._zenoh_flags(ep, autopilot=True)[:2] == ["--zenoh-config", "secure/autopilot-4.json5"]
