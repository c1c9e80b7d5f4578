"""The ``auvftc montecarlo`` command (``add_arguments`` / ``run``)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import IO, Any

from ..montecarlo.dispersion import PRESETS, parse_disperse
from ..montecarlo.result import MonteCarloResult, check_save_path, check_writable
from ..montecarlo.runners import monte_carlo
from ..named import scenario_from
from .output import UsageError, info, print_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="a paper scenario name (e.g. ellipse-case2) or a TOML file")
    p.add_argument("--runs", type=int, default=100, help="number of runs (default: 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the study (default: 0)")
    p.add_argument("--threads", type=int, default=None, help="worker threads (default: all)")
    p.add_argument("--disperse", action="append", default=[], metavar="PATH=DIST",
                   help="a dispersion: PATH=uniform:LOW:HIGH, PATH=normal:MEAN:STD or "
                        "PATH=choice:V1,V2 (repeatable), e.g. faults[0].onset=uniform:10:60")
    p.add_argument("--preset", choices=sorted(PRESETS), default=None,
                   help="a ready-made study added before the --disperse ones: paper-faults = "
                        "random thruster, Eq. 27 loss 0.2-0.9 from 10-60 s, uncertainty "
                        "0.5-1.0, current w_mean -2.5..-0.5")
    p.add_argument("--t-final", type=float, default=None, help="override the horizon (s)")
    p.add_argument("--out", default=None,
                   help="write the per-run table to FILE.csv, FILE.parquet or FILE.npz")
    p.add_argument("--plot", default=None,
                   help="histogram/CDF figure (PNG; default: beside --out, or "
                        "montecarlo-<scenario>.png)")
    p.add_argument("--no-plot", action="store_true", help="do not write the figure")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed scheduler at ADDRESS")
    p.add_argument("--chunk-size", type=int, default=None, help="runs per Dask task")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true",
                   help="print the study's summary as JSON on stdout (NaN as null); every "
                        "other line goes to stderr")
    p.add_argument("--min-success", type=float, default=None, metavar="RATE",
                   help="the study's claim: exit 1 if the success rate is below RATE (0..1)")
    p.add_argument("--store", default=None, metavar="DIR",
                   help="write each shard of runs to the study store DIR as it completes; "
                        "rerun the same command to resume after an interruption")


def _rate(x: float) -> str:
    """A rate with 4 decimals, or n/a when it is undefined (NaN: nothing to judge)."""
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.4f}"


def _print_summary(res: MonteCarloResult, out: IO[str]) -> None:
    s = res.summary()
    c = s["counts"]
    computed = res.n_runs - res.resumed
    rate = computed / res.elapsed if res.elapsed > 0 and computed > 0 else math.nan
    resumed = f"; {res.resumed} read back from the store" if res.resumed else ""
    out.write(f"{s['scenario']}: {s['n_runs']} runs, seed {s['seed']}, {res.elapsed:.2f} s "
              f"({rate:.1f} runs/s over the {computed} computed now{resumed})\n")
    out.write("  " + ", ".join(f"{k} {v}" for k, v in c.items()) + "\n")
    out.write(f"  success rate (z1 in region after t_transient): {_rate(s['success_rate'])}\n")
    out.write(f"  e success rate (e in region after t_transient): "
              f"{_rate(s['e_success_rate'])}\n")
    out.write(f"  recovered rate (z1 and e in region from recovery_from): "
              f"{_rate(s['recovered_rate'])}\n")
    out.write(f"  divergence rate: {_rate(s['divergence_rate'])} (numerical blow-up "
              f"{_rate(s['numerical_blowup_rate'])}, physical "
              f"{_rate(s['physical_divergence_rate'])})\n")
    out.write(f"  capsize rate (roll or pitch out of attitude_limits): "
              f"{_rate(s['capsize_rate'])}\n")
    out.write(f"  {'metric (finished runs)':34s} {'mean':>11s} {'p05':>11s} {'median':>11s} "
              f"{'p95':>11s} {'max':>11s}\n")
    for name, st in s["metrics"].items():
        out.write(f"  {name:34s} " + " ".join(f"{st[k]:11.4g}" for k in
                                               ("mean", "p05", "median", "p95", "max")) + "\n")
    bad = [(i, m) for i, m in sorted(res.messages.items())][:5]
    for i, m in bad:
        out.write(f"  run {i}: {m}\n")
    if len(res.messages) > len(bad):
        out.write(f"  ... {len(res.messages) - len(bad)} more runs did not finish\n")


def run(args: argparse.Namespace) -> int:
    """Exit 0; 1 when some runs were invalid or the success rate is below --min-success;
    2 (raised as bad input) when every run is invalid."""
    if args.runs < 1:
        raise UsageError(f"--runs = {args.runs}: expected a number of runs >= 1")
    if args.min_success is not None and not 0.0 <= args.min_success <= 1.0:
        raise UsageError(f"--min-success = {args.min_success}: expected a rate in [0, 1]")
    sc = scenario_from(args.scenario)
    if args.t_final is not None:
        sc = sc.replace(t_final=args.t_final)
    disp: list[dict[str, Any]] = []
    if args.preset:
        disp.extend(PRESETS[args.preset](sc))
    disp.extend(parse_disperse(s) for s in args.disperse)
    # the outputs' formats, folders and dependencies, before the first run
    if args.out:
        check_save_path(args.out, "--out")
    plot = None
    if not args.no_plot:
        plot = args.plot or (Path(args.out).with_suffix(".png") if args.out
                             else Path(f"montecarlo-{sc.name}.png"))
        check_writable(plot, "--plot")
    res = monte_carlo(sc, disp, n_runs=args.runs, seed=args.seed, threads=args.threads,
                      client=args.dask, progress=not args.quiet, chunk_size=args.chunk_size,
                      store=args.store)
    counts = res.counts
    if res.n_runs and counts["invalid"] == res.n_runs:
        first = min(res.messages) if res.messages else None
        why = f" (run {first}: {res.messages[first]})" if first is not None else ""
        raise UsageError(f"every one of the {res.n_runs} runs is invalid{why}: check the "
                         "--disperse paths and values")
    if args.json:
        _print_summary(res, sys.stderr)
        print_json(res.summary())
    else:
        _print_summary(res, sys.stdout)
    if args.out:
        info(f"saved {res.save(args.out)}")
    if plot is not None:
        info(f"saved {res.plot(plot)}")
    rc = 0
    if counts["invalid"]:
        info(f"not met: {counts['invalid']} of {res.n_runs} runs are invalid")
        rc = 1
    if args.min_success is not None and not res.success_rate >= args.min_success:
        info(f"not met: success rate {res.success_rate:.4f} < --min-success "
             f"{args.min_success:g}")
        rc = 1
    return rc
