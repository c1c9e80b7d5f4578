"""auvftc: fault-tolerant control and simulation of autonomous underwater vehicles.

Run ``auvftc COMMAND --help`` for the options of a command."""

# Each subcommand lives in its own module; this file only dispatches.

from __future__ import annotations

import argparse
import importlib
import sys
from typing import List, Optional

# subcommand -> (module, help); the module provides add_arguments(parser) and run(args) -> int
SUBCOMMANDS = {
    "reproduce": ("auvftc.reproduce", "run every simulation of the paper, print Tables 1-2 "
                                      "beside the paper's, write results.json, report.md, figures"),
    "simulate": ("auvftc.simulate_cli", "run one scenario (paper name or TOML file), save .npz "
                                        "and a figure"),
    "montecarlo": ("auvftc.montecarlo", "randomized fault/current study of a scenario"),
    "ftc-sweep": ("auvftc.ftc_sweep", "single-fault sweep: every thruster x fault kind, for each "
                                      "fault estimation x allocation configuration"),
    "bench": ("auvftc.bench", "benchmarks: Rust core vs the numpy reference, steps/s"),
}


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="auvftc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    # only the chosen subcommand's module is imported: one subcommand's optional
    # dependencies never break another
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if name == chosen:
            importlib.import_module(module).add_arguments(p)
    args = parser.parse_args(argv)
    module = importlib.import_module(SUBCOMMANDS[args.command][0])
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
