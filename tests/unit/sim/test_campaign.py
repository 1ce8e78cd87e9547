"""Controller campaigns (sim/campaign/, ``python -m sim compare``): tokens, variations, the plan's checks before any
flight, determinism across worker counts, the statistics, campaign.json / campaign.md and the command line.

Campaigns here are tiny (2–4 flights of about a second); the real one is in docs/results.md §4 and
tests/bench/bench_campaign.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from autopilot.common.exitcodes import ExitCode
from autopilot.common.failures import Kind, Unit
from sim.campaign import cli, output, plots, run, stats, tables
from sim.campaign.jsonable import jsonable
from sim.campaign.spec import (
    CampaignError,
    CampaignSpec,
    ControllerFacts,
    expand_variations,
    parse_config,
    parse_variation,
    seed_list,
)
from sim.campaign.worker import fly
from sim.scenario import paper

SHORT = 2.5  # s: the take-off and the first 0.5 s of the attitude-error window (which starts at 2 s)


def _spec(configs=("pure", "pd"), variations=("nominal",), seeds=(1, 2), duration=SHORT) -> CampaignSpec:
    return CampaignSpec("paper", tuple(parse_config(c) for c in configs), expand_variations(variations),
                        tuple(seeds), duration)  # fmt: skip


# --- tokens -----------------------------------------------------------------------------------------------------


def test_configuration_tokens_give_the_asmc_tables_the_runner_reads():
    assert parse_config("pure").tables == {"asmc": {"switching": "sign", "adaptation": "pure"}}
    bl = parse_config("bl:0.05")
    assert bl.label == "bl:0.05" and bl.controller == "asmc"
    assert bl.tables["asmc"] == {"switching": "boundary_layer", "adaptation": "pure", "boundary_layer": 0.05}
    assert parse_config("dz").tables["asmc"] == {"switching": "sign", "adaptation": "dead_zone", "boundary_layer": 0.01}
    assert parse_config("pd").controller == "pd" and parse_config("pd").tables == {}
    fast = parse_config("fast=pure,Gamma=1")
    assert fast.label == "fast" and fast.tables["asmc"]["Gamma"] == [1.0, 1.0, 1.0]
    assert parse_config("pure,Gamma=1").label == "pure,Gamma=1"
    f = parse_config("sim/scenarios/gusty-hover.toml")
    assert f.label == "gusty-hover" and f.tables["asmc"]["Gamma"] == [1.0, 1.0, 1.0]


@pytest.mark.parametrize("token", ["bl", "bl:-1", "bl:x", "zz", "pure:3", "=pure", "pd,Gamma=1", "pure,Gamma",
                                   "nofile.toml"])  # fmt: skip
def test_bad_configuration_tokens_are_refused(token):
    with pytest.raises(CampaignError):
        parse_config(token)


@pytest.mark.parametrize("token", ["mass-100", "mass20", "rotor1.5", "rotor0.7m5", "noisy", "step0", ""])
def test_bad_variation_tokens_are_refused(token):
    with pytest.raises(CampaignError):
        parse_variation(token)


def test_variations_change_what_they_say_and_nothing_else():
    base = paper()
    K0 = (0.1, 0.1, 0.1)
    heavy = parse_variation("mass+20").apply(base, K0)
    assert heavy.vehicle.mass == pytest.approx(1.2) and heavy.model is not None and heavy.model.mass == 1.0
    light = parse_variation("inertia-30").apply(base, K0)
    assert light.vehicle.inertia == pytest.approx((0.0105, 0.0105, 0.014))
    assert light.model is not None and light.model.inertia == base.vehicle.inertia
    step = parse_variation("step3@10").apply(base, K0)
    assert step.disturbances.step_time == 10.0
    # ½ J⁻¹ d = 3 K0 on every axis (tests/unit/autopilot/control/test_unknown_bound.py's disturbance)
    assert step.disturbances.step_torque == pytest.approx((0.009, 0.009, 0.012))
    assert step.disturbances.uniform_torque == base.disturbances.uniform_torque
    rotor = parse_variation("rotor0.7@10").apply(base, K0)
    (fault,) = rotor.faults
    assert fault.at == 10.0 and fault.failure.unit is Unit.MOTOR and fault.failure.kind is Kind.WRONG
    assert fault.failure.instance == 1 and fault.failure.value == 0.7
    est = parse_variation("estimated").apply(base, K0)
    assert est.feedback == "estimated" and est.sensors == base.sensors
    noisy = parse_variation("noise5").apply(base, K0)
    assert noisy.feedback == "estimated"
    assert noisy.sensors.gyro_noise == pytest.approx(5 * base.sensors.gyro_noise)
    assert noisy.sensors.gps_position_noise == pytest.approx(5 * base.sensors.gps_position_noise)
    assert noisy.sensors.gyro_bias == base.sensors.gyro_bias
    assert parse_variation("nominal").apply(base, K0) == base
    assert [v.label for v in expand_variations(["all"])][:2] == ["nominal", "mass+20"]


# --- the plan: everything checked before a flight starts -----------------------------------------------------------


def test_plan_seeds_every_stream_and_nests_configs_variations_seeds():
    base, flights, facts = _spec(variations=("nominal", "mass+20"), seeds=(3, 4)).plan()
    assert base.duration == SHORT
    assert [(f.config, f.variation, f.seed) for f in flights][:3] == [("pure", "nominal", 3), ("pure", "nominal", 4),
                                                                       ("pure", "mass+20", 3)]  # fmt: skip
    assert [f.index for f in flights] == list(range(8))
    for f in flights:
        assert f.scenario.seed == f.seed and f.scenario.sensors.seed == f.seed
    assert facts["pure"].switching == "sign" and facts["pd"].controller == "pd"
    assert facts["pure"].resolved["asmc"]["ka_max"] == "inf"  # the paper preset, resolved by the runner


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (dict(configs=("pure,switching=bogus",)), "switching"),
        (dict(configs=("pure,nope=1",)), "nope"),
        (dict(configs=("pure", "pure")), "twice"),
        (dict(variations=("rotor0.7@10",)), "after the"),
        (dict(seeds=()), "no seed"),
        (dict(seeds=(1, 1)), "twice"),
        (dict(duration=-1.0), "duration"),
    ],
)
def test_a_bad_campaign_fails_before_any_flight(monkeypatch, tmp_path, spec, message):
    def no_flight(*a, **k):
        raise AssertionError("a flight started")

    monkeypatch.setattr(run, "run_flights", no_flight)
    with pytest.raises(CampaignError, match=message):
        run.run_campaign(_spec(**spec), 1, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_seed_list():
    assert seed_list(3, 5) == (5, 6, 7)
    with pytest.raises(CampaignError):
        seed_list(0)


# --- statistics ----------------------------------------------------------------------------------------------------


def test_quantiles_and_worst_treat_a_missing_value_as_the_worst():
    assert stats.quantile([1.0, 2.0, 3.0, 4.0, 5.0], 0.5) == 3.0
    assert stats.quantile([1.0, 2.0], 0.95) == pytest.approx(1.95)
    d = stats.describe([1.0, None, 2.0, float("nan")])
    assert d["missing"] == 2 and d["worst"] == math.inf and d["median"] == math.inf and d["best"] == 1.0
    d = stats.describe([3.0, None, 1.0])
    assert d["median"] == 3.0 and d["p95"] == math.inf
    assert stats.describe([None, None]) is None
    d = stats.describe([0.9, 0.5, 1.0, None], higher_is_better=True)  # a share: the worst is the smallest
    assert d["worst"] == -math.inf and d["best"] == 1.0 and d["median"] == pytest.approx(0.7)
    assert stats.describe([0.9, 0.5, 1.0], higher_is_better=True)["p95"] == pytest.approx(0.54)
    s = stats.spread([1.0, 2.0, 3.0, math.inf])
    assert s["n"] == 3 and s["median"] == 2.0 and s["max"] == 3.0


def _record(index, config, seed, rms, tv, completed=True):
    return {"index": index, "config": config, "variation": "nominal", "seed": seed, "error": None,
            "metrics": {"attitude_error_rms_deg": rms, "torque_total_variation": tv, "completed": completed,
                        "waypoint_times_s": [1.0], "ka_end": None}}  # fmt: skip


def _facts(controller, switching=None, eps=None):
    return ControllerFacts(controller, switching, "pure" if controller == "asmc" else None, eps, None, {})


def test_epsilon_tradeoff_picks_the_most_precise_eps_meeting_both_targets_and_ratios_are_paired_by_seed():
    recs, i = [], 0
    table = {"pure": (0.1, 1.0), "bl:0.01": (0.12, 0.2), "bl:0.05": (0.14, 0.09), "bl:0.1": (0.2, 0.05),
             "pd": (1.0, 0.06)}  # fmt: skip
    for seed in (1, 2, 3):
        for c, (rms, tv) in table.items():
            recs.append(_record(i, c, seed, rms * seed, tv * seed))
            i += 1
    facts = {"pure": _facts("asmc", "sign"), "bl:0.01": _facts("asmc", "boundary_layer", 0.01),
             "bl:0.05": _facts("asmc", "boundary_layer", 0.05), "bl:0.1": _facts("asmc", "boundary_layer", 0.1),
             "pd": _facts("pd")}  # fmt: skip
    groups = stats.group(recs)
    t = stats.epsilon_tradeoff(groups, facts, ["nominal"])["variations"]["nominal"]
    assert t["meeting"] == [0.05] and t["best"] == 0.05  # 0.01 cuts only 5×, 0.1 costs 2× the rms
    row = {r["epsilon"]: r for r in t["rows"]}
    assert row[0.05]["tv_cut"]["median"] == pytest.approx(1.0 / 0.09)
    assert row[0.05]["rms_ratio"]["median"] == pytest.approx(1.4)
    assert row[0.05]["meets_every_seed"]
    assert "ε = 0.05" in tables.verdict({"variations": {"nominal": t}}, "nominal")
    vs = stats.asmc_vs_pd(groups, facts, ["nominal"])["variations"]["nominal"]
    assert vs["configs"]["pure"]["ratio"]["median"] == pytest.approx(0.1)
    assert vs["configs"]["bl:0.1"]["ratio"]["max"] == pytest.approx(0.2)
    assert "pd" not in vs["configs"] and vs["pd_completed"] == 3
    # no ε meets both targets: say so, and give the closest misses
    del facts["bl:0.05"]
    t = stats.epsilon_tradeoff(groups, facts, ["nominal"])["variations"]["nominal"]
    assert t["best"] is None and t["largest_cut_within_rms_limit"] == 0.01 and t["smallest_rms_ratio_with_cut"] == 0.1
    assert "No ε tried meets both targets" in tables.verdict({"variations": {"nominal": t}}, "nominal")


# --- flights, determinism, files --------------------------------------------------------------------------------


def test_a_flight_that_raises_is_reported_not_fatal():
    _, flights, _ = _spec(configs=("pure",), seeds=(1,)).plan()
    broken = flights[0].__class__(0, "pure", "nominal", 1, None, None)  # type: ignore[arg-type]
    o = fly(broken)
    assert o.metrics is None and o.error is not None and "AttributeError" in o.error


SPEC4 = dict(configs=("pure", "bl:0.05"), variations=("nominal",), seeds=(1, 2))


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    """The same 4-flight campaign on 1 and on 2 workers."""
    spec = _spec(**SPEC4)
    out1, out2 = tmp_path_factory.mktemp("one"), tmp_path_factory.mktemp("two")
    r1 = run.run_campaign(spec, 1, out1, figures=False, progress=False)
    r2 = run.run_campaign(spec, 2, out2, progress=False)
    return r1, r2, out1, out2


def test_results_do_not_depend_on_the_worker_count_or_on_what_a_worker_flew_before(campaigns):
    r1, r2, out1, out2 = campaigns
    j1, j2 = (json.loads((o / "campaign.json").read_text()) for o in (out1, out2))
    assert j1["campaign"]["workers"] == 1 and j2["campaign"]["workers"] == 2
    assert [f["metrics"] for f in j1["flights"]] == [f["metrics"] for f in j2["flights"]]
    # a process of its own for every flight, and the flights flown in this process in reverse order
    fresh = run.run_campaign(_spec(**SPEC4), 2, None, progress=False, process_per_flight=True)
    assert [f["metrics"] for f in fresh.doc["flights"]] == [f["metrics"] for f in j1["flights"]]
    _, flights, _ = _spec(**SPEC4).plan()
    here = {f.index: json.loads(json.dumps(jsonable(fly(f).metrics))) for f in reversed(flights)}
    assert [here[i] for i in range(len(flights))] == [f["metrics"] for f in j1["flights"]]
    assert [f["scenario"] for f in j1["flights"]] == [f["scenario"] for f in j2["flights"]]
    assert j1["aggregates"] == j2["aggregates"] and j1["epsilon_tradeoff"] == j2["epsilon_tradeoff"]
    t1, t2 = np.load(out1 / "traces.npz"), np.load(out2 / "traces.npz")
    for k in t1.files:
        np.testing.assert_array_equal(t1[k], t2[k])
    # the seeds differ from each other (different disturbance realisations)
    m = [f["metrics"]["torque_total_variation"] for f in j1["flights"][:2]]
    assert m[0] != m[1]


def test_campaign_json_holds_every_flight_its_configuration_and_the_statistics(campaigns):
    _, _, out, _ = campaigns
    text = (out / "campaign.json").read_text()
    doc = json.loads(text)  # strict JSON: no NaN or Infinity
    assert "NaN" not in text and "Infinity" not in text
    assert doc["format"] == output.FORMAT
    c = doc["campaign"]
    assert c["flights"] == 4 and c["seeds"] == [1, 2] and c["duration_s"] == SHORT
    assert [x["label"] for x in c["configs"]] == ["pure", "bl:0.05"]
    assert c["configs"][1]["resolved"]["asmc"]["boundary_layer"] == 0.05
    f = doc["flights"][2]
    assert (f["config"], f["variation"], f["seed"]) == ("bl:0.05", "nominal", 1)
    assert f["scenario"]["controller_tables"]["asmc"]["switching"] == "boundary_layer"
    assert f["scenario"]["seed"] == 1 and f["scenario"]["sensors"]["seed"] == 1 and f["scenario"]["duration"] == SHORT
    for key in ("attitude_error_rms_deg", "attitude_error_max_deg", "waypoint_times_s", "final_error_m",
                "torque_total_variation", "ka_end", "saturated_share", "completed", "sliding_max",
                "surface_share"):  # fmt: skip
        assert key in f["metrics"], key
    agg = doc["aggregates"]["nominal"]["pure"]
    rms = [x["metrics"]["attitude_error_rms_deg"] for x in doc["flights"][:2]]
    assert agg["attitude_error_rms_deg"]["median"] == pytest.approx(np.median(rms))
    assert agg["attitude_error_rms_deg"]["worst"] == pytest.approx(max(rms))
    assert agg["flights"] == 2 and agg["raised"] == 0
    assert doc["epsilon_tradeoff"]["reference"] == "pure"
    assert [r["epsilon"] for r in doc["epsilon_tradeoff"]["variations"]["nominal"]["rows"]] == [0.05]
    assert doc["asmc_vs_pd"]["pd"] is None  # no pd in this campaign: no ratios, and said so
    assert doc["raised"] == []


def test_campaign_md_tabulates_median_p95_and_worst(campaigns):
    _, _, out, _ = campaigns
    md = (out / "campaign.md").read_text()
    assert md.startswith("# Campaign: paper, 2 configurations × 1 variations × 2 seeds")
    assert "## nominal" in md and "| `pure` |" in md and "| `bl:0.05` |" in md
    headers = ("attitude error rms (°)", "attitude error max (°)", "last waypoint at (s)", "final error (m)",
               "torque total variation (N m/s)", "Ka at the end (max axis)", "saturated (%)", "completed")  # fmt: skip
    for header in headers:
        assert header in md, header
    assert "median / p95 / worst" in md
    assert "| 0.05 |" in md  # the trade-off row
    row = next(line for line in md.splitlines() if line.startswith("| `pure` |"))
    assert row.count(" / ") >= 2 * 6  # six triples; no waypoint after the take-off in 2.5 s: "—"


def test_figures_are_written_or_their_absence_explained(campaigns, monkeypatch, tmp_path):
    r1, r2, out1, out2 = campaigns
    assert r1.figures_skipped and "--no-figures" in r1.figures_skipped
    if plots.available() is None:
        for name in ("boxplots.png", "tradeoff.png", "traces.png", "overview.png"):
            assert (out2 / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    monkeypatch.setattr(plots, "available", lambda: "No module named 'matplotlib' (install the 'plots' extra)")
    _, skipped = output.write(r2.doc, {}, [], tmp_path, figures=True)
    assert "plots" in skipped and not list(tmp_path.glob("*.png")) and (tmp_path / "campaign.md").exists()


# --- the command line ---------------------------------------------------------------------------------------------


def test_help_exits_0_and_lists_the_tokens(capsys):
    assert cli.main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "python -m sim compare" in text and "bl:EPS" in text and "rotorE" in text and "exit status" in text


def test_the_sim_command_dispatches_compare(capsys):
    from sim import cli as sim_cli

    assert sim_cli.main(["compare", "--help"]) == 0
    assert "python -m sim compare" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [["-c", "bl:-1"], ["-V", "wobble"], ["-n", "0"], ["-j", "0"], ["--duration", "0"], ["nosuch.toml"],
     ["--seeds", "x"], ["-V", "step@50"]],
)  # fmt: skip
def test_bad_arguments_exit_2_before_flying(argv, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main([*argv, "--out", str(out), "--no-progress"]) == ExitCode.USAGE
    assert not out.exists()


def test_a_campaign_exits_0_and_writes_its_files(tmp_path, capsys):
    out = tmp_path / "c"
    code = cli.main(["-c", "pure", "pd", "-n", "1", "--duration", "1.0", "--out", str(out), "--no-figures",
                     "--no-progress"])  # fmt: skip
    assert code == ExitCode.OK
    text = capsys.readouterr().out
    assert "2 flights" in text and "ASMC / pd" in text
    assert {p.name for p in out.iterdir()} == {"journal.jsonl", "campaign.json", "campaign.md", "traces.npz"}


def test_a_flight_that_raised_makes_exit_1(monkeypatch, tmp_path, capsys):
    real = run.run_campaign

    def with_one_raised(*a, **k):
        return real(*a, **k)._replace(raised=1)

    monkeypatch.setattr(cli, "run_campaign", with_one_raised)
    code = cli.main(["-c", "pure", "-n", "1", "--duration", "1.0", "--out", str(tmp_path), "--no-figures", "-q"])
    assert code == ExitCode.FLIGHT_RAISED
