"""``python -m sim compare``: fly a scenario for several controller configurations × seeds × variations, in
parallel, and write campaign.json, campaign.md and the figures.

    python -m sim compare [SCENARIO] [-c CONFIG ...] [-V VARIATION ...] [-n SEEDS] [-j WORKERS] [--out DIR]
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from rich.console import Console

from autopilot.common.exitcodes import ExitCode
from sim.campaign import output, tables
from sim.campaign import spec as sp
from sim.campaign.run import default_workers, run_campaign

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

files in --out: campaign.json (every flight's scenario and metrics, statistics), campaign.md (tables),
traces.npz (attitude-error traces), boxplots.png, tradeoff.png, traces.png, overview.png (with the
'plots' extra).

exit status: 0 campaign flown and written, 1 some flight raised (see campaign.md), 2 bad arguments or
configuration (nothing flown), 130 interrupted.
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
    p.add_argument("scenario", nargs="?", default="paper", help="built-in scenario ('paper') or a TOML file")
    p.add_argument("-c", "--configs", nargs="+", metavar="CONFIG", default=list(sp.DEFAULT_CONFIGS),
                   help="controller configurations (see below)")  # fmt: skip
    p.add_argument("-V", "--variations", nargs="+", metavar="VARIATION", default=["nominal"],
                   help="variations of plant, feedback, disturbances and faults (see below)")  # fmt: skip
    p.add_argument("-n", "--seeds", type=int, default=10, help="seeds per configuration and variation (default 10)")
    p.add_argument("--first-seed", type=int, default=1, help="seeds are FIRST..FIRST+SEEDS-1 (default 1)")
    p.add_argument("--duration", type=float, help="override the scenario's duration, s")
    p.add_argument("-j", "--workers", type=int, help=f"worker processes (default: all cores, {default_workers()})")
    p.add_argument("--out", type=Path, default=Path("out/campaign"), help="output directory (default out/campaign)")
    p.add_argument("--process-per-flight", action="store_true",
                   help="a new worker process for every flight (slower; the results are the same)")  # fmt: skip
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--replot", type=Path, metavar="DIR",
                   help="fly nothing: write campaign.md and the figures again from DIR's campaign.json")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-q", "--quiet", action="store_true", help="print only errors")
    return p


def parse_spec(args: argparse.Namespace) -> sp.CampaignSpec:
    configs = tuple(sp.parse_config(c) for c in args.configs)
    variations = sp.expand_variations(args.variations)
    if args.first_seed < 0:
        raise sp.CampaignError("--first-seed must be >= 0")
    return sp.CampaignSpec(args.scenario, configs, variations, sp.seed_list(args.seeds, args.first_seed),
                           args.duration)  # fmt: skip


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
    try:
        spec = parse_spec(args)
        result = run_campaign(spec, args.workers, args.out, figures=not args.no_figures, console=err,
                              progress=not (args.no_progress or args.quiet),
                              process_per_flight=args.process_per_flight)  # fmt: skip
    except sp.CampaignError as exc:
        err.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    except KeyboardInterrupt:
        err.print("[yellow]interrupted[/]: no files written")
        return ExitCode.INTERRUPTED
    doc = result.doc
    c = doc["campaign"]
    out.print(f"{c['flights']} flights in {c['wall_seconds']:.1f} s on {c['workers']} workers "
              f"({c['flight_seconds']:.1f} s of flights)")  # fmt: skip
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
