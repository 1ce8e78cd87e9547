"""``python -m sim compare``: fly a scenario for several controller configurations × seeds × variations, in
parallel, and write campaign.json, campaign.md and the figures.

    python -m sim compare [SCENARIO] [-c CONFIG ...] [-V VARIATION ...] [-n SEEDS] [-j WORKERS] [--out DIR]
                          [--scheduler tcp://HOST:8786] [--resume DIR]
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from rich.console import Console

from autopilot.common.exitcodes import ExitCode
from sim.campaign import journal, output, tables
from sim.campaign import spec as sp
from sim.campaign.cluster import ClusterLostError
from sim.campaign.run import PoolBrokenError, default_workers, run_campaign

EPILOG = """\
configurations ([LABEL=]SPEC):
  asmc            the scenario's own ASMC ([asmc] table; the pure law for 'paper')
  pure            the pure law, sign switching and eq. 25 adaptation
  bl:EPS          boundary layer sat(s/EPS) instead of sign(s)
  dz[:EPS]        dead-zone adaptation (Ka frozen while |s_i| < EPS, default 0.01)
  bldz:EPS        boundary layer and dead zone
  flight_stack    the flight-stack preset
  pd              IMAV-M's PD baseline
  FILE.toml       a scenario file's controller, [asmc] and [reference]
  ...,KEY=VALUE   one more [asmc] field for any ASMC spec (pure,Gamma=1: a scalar means every axis)
  default: %(configs)s

variations:
  nominal, mass+P / mass-P (plant mass P %% off the controller's model), inertia+P / inertia-P,
  step[X][@T] (torque step of X K0 on s-dot from T s; default step3@10), rotorE[@T][mN] (motor N at
  effectiveness E from T s; default motor 1, 10 s), estimated (estimator instead of ideal feedback),
  noiseK (estimated feedback, sensor noise x K), wind:V[:TURB] (V m/s from the west, Dryden turbulence
  none|light|moderate|severe, default none), all (= %(all)s)
  default: nominal

files in --out: journal.jsonl (the plan, then every flight as it arrives), campaign.json (every flight's
scenario and metrics, statistics), campaign.md (tables), traces.npz (attitude-error traces), boxplots.png,
tradeoff.png, traces.png, overview.png (with the 'plots' extra).

a cluster (the 'cluster' extra, Dask distributed): start `dask scheduler` on one machine and
`dask worker tcp://HOST:8786 --nthreads 1 --nworkers N` on each (this package installed), then
--scheduler tcp://HOST:8786. An interrupted campaign (Ctrl-C, a lost scheduler) keeps its journal:
--resume DIR flies only the flights it does not hold and writes the files.

exit status: 0 campaign flown and written, 1 some flight raised (see campaign.md), 2 bad arguments or
configuration (nothing flown), 3 the scheduler (or every local worker) was lost: --resume DIR, 130
interrupted.
"""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m sim compare",
        description="Controller campaigns: fly SCENARIO for every configuration x variation x seed on a pool of "
        "worker processes, each flight from fresh state (deterministic per seed, whatever the worker count), and "
        "tabulate median, "
        "p95 and worst of each metric, the boundary-layer trade-off and ASMC / PD ratios.",
        epilog=EPILOG % {"configs": " ".join(sp.DEFAULT_CONFIGS), "all": ", ".join(sp.ALL_VARIATIONS)},
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", nargs="?", help="built-in scenario ('paper', the default) or a TOML file")
    p.add_argument("-c", "--configs", nargs="+", metavar="CONFIG", help="controller configurations (see below)")
    p.add_argument("-V", "--variations", nargs="+", metavar="VARIATION",
                   help="variations of plant, feedback, disturbances and faults (default nominal)")  # fmt: skip
    p.add_argument("-n", "--seeds", type=int, help="seeds per configuration and variation (default 10)")
    p.add_argument("--first-seed", type=int, help="seeds are FIRST..FIRST+SEEDS-1 (default 1)")
    p.add_argument("--duration", type=float, help="override the scenario's duration, s")
    p.add_argument("-j", "--workers", type=int, help=f"worker processes (default: all cores, {default_workers()})")
    p.add_argument("--out", type=Path, default=Path("out/campaign"), help="output directory (default out/campaign)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="fly on the Dask cluster of this scheduler (tcp://HOST:8786), not locally")  # fmt: skip
    p.add_argument("--resume", type=Path, metavar="DIR",
                   help="finish the campaign whose journal is in DIR (its plan; only missing flights fly)")  # fmt: skip
    p.add_argument("--process-per-flight", action="store_true",
                   help="a new worker process for every flight (slower; the results are the same)")  # fmt: skip
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--replot", type=Path, metavar="DIR",
                   help="fly nothing: write campaign.md and the figures again from DIR's campaign.json")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-q", "--quiet", action="store_true", help="print only errors")
    return p


PLAN_OPTIONS = {"scenario": "SCENARIO", "configs": "-c", "variations": "-V", "seeds": "-n",
                "first_seed": "--first-seed", "duration": "--duration"}  # fmt: skip


def parse_spec(args: argparse.Namespace) -> sp.CampaignSpec:
    configs = tuple(sp.parse_config(c) for c in args.configs or sp.DEFAULT_CONFIGS)
    variations = sp.expand_variations(args.variations or ["nominal"])
    first = 1 if args.first_seed is None else args.first_seed
    if first < 0:
        raise sp.CampaignError("--first-seed must be >= 0")
    return sp.CampaignSpec(args.scenario or "paper", configs, variations,
                           sp.seed_list(10 if args.seeds is None else args.seeds, first), args.duration)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as exc:  # --help (0) or a usage error (2), already printed by argparse
        return int(exc.code or 0)
    logging.basicConfig(level=logging.ERROR if args.quiet else logging.WARNING)
    err = Console(stderr=True)
    out = Console(quiet=args.quiet)
    if args.workers is not None and args.workers < 1:
        err.print("[red]error:[/] --workers must be at least 1")
        return ExitCode.USAGE
    if args.replot is not None:
        try:
            written, skipped = output.replot(args.replot, figures=not args.no_figures)
        except sp.CampaignError as exc:
            err.print(f"[red]error:[/] {exc}")
            return ExitCode.USAGE
        if skipped:
            err.print(f"[yellow]figures skipped:[/] {skipped}")
        for path in written:
            out.print(f"wrote {path}", highlight=False)
        return ExitCode.OK
    given = [flag for key, flag in PLAN_OPTIONS.items() if getattr(args, key) is not None]
    if args.resume is not None and given:
        err.print(f"[red]error:[/] --resume flies the plan in its journal: {', '.join(given)} cannot change it")
        return ExitCode.USAGE
    out_dir = args.resume if args.resume is not None else args.out
    try:
        spec = parse_spec(args) if args.resume is None else None
        result = run_campaign(spec, args.workers, out_dir, figures=not args.no_figures, console=err,
                              progress=not (args.no_progress or args.quiet),
                              process_per_flight=args.process_per_flight, scheduler=args.scheduler,
                              resume=args.resume is not None)  # fmt: skip
    except sp.CampaignError as exc:
        err.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    except (ClusterLostError, PoolBrokenError) as exc:
        what = "scheduler lost" if isinstance(exc, ClusterLostError) else "workers lost"
        err.print(f"[red]{what}[/] ({exc}): the flights that arrived are in {out_dir / journal.NAME}; "
                  f"--resume {out_dir} flies the rest")  # fmt: skip
        return ExitCode.CLUSTER_LOST
    except KeyboardInterrupt:
        err.print(f"[yellow]interrupted[/]: the flights that arrived are in {out_dir / journal.NAME}; "
                  f"--resume {out_dir} flies the rest")  # fmt: skip
        return ExitCode.INTERRUPTED
    doc = result.doc
    c = doc["campaign"]
    flown = c["flights"] - result.resumed
    note = f", {result.resumed} read back from the journal" if result.resumed else ""
    where = f"cluster workers ({args.scheduler})" if args.scheduler else "workers"
    out.print(f"{flown} flights in {c['wall_seconds']:.1f} s on {c['workers']} {where} "
              f"({c['flight_seconds']:.1f} s of flights{note})", highlight=False)  # fmt: skip
    for v in c["variations"]:
        line = tables.verdict(doc["epsilon_tradeoff"], v["label"])
        if line:
            out.print(f"{v['label']}: {line.replace('**', '')}", highlight=False)
    vs = doc["asmc_vs_pd"]
    for v, e in vs.get("variations", {}).items():
        ratios = ", ".join(f"{k} {tables.num(x['ratio']['median']) if x['ratio'] else '—'}"
                           for k, x in e["configs"].items())  # fmt: skip
        out.print(f"{v}: ASMC / {vs['pd']} attitude error rms, median: {ratios}", highlight=False)
    if result.figures_skipped:
        err.print(f"[yellow]figures skipped:[/] {result.figures_skipped}")
    for path in result.written:
        out.print(f"wrote {path}", highlight=False)
    if result.raised:
        err.print(f"[red]{result.raised} flight(s) raised[/] (tracebacks in campaign.json, summary in campaign.md)")
        return ExitCode.FLIGHT_RAISED
    return ExitCode.OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
