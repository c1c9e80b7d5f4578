"""auvftc: fault-tolerant control and simulation of autonomous underwater vehicles.

Run ``auvftc COMMAND --help`` for the options of a command.

Exit status: 0 success; 1 a run that did not finish (diverged, capsized, interrupted) or a
study that did not meet its claim (invalid runs, success rate below --min-success);
2 bad input (one line ``error: <message>`` on stderr); 130 interrupted (Ctrl-C).
Output: results on stdout (with --json: only JSON); progress, warnings and "saved ..." lines
on stderr. Thrusters are numbered from 0 everywhere (CLI, plots, Python API).
"""

# The command line's one home: each subcommand is a module of this package (add_arguments(parser),
# run(args) -> int); main() imports only the chosen one, so one subcommand's optional
# dependencies never break another. The output and error handling every command shares is
# `output` (one `error:` line and exit 2 for bad input, 130 for Ctrl-C).

from __future__ import annotations

import argparse
import importlib
import sys
from typing import List, Optional

from .output import (  # noqa: F401  (re-exported: the commands' shared helpers)
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_NOT_MET,
    EXIT_OK,
    Parser,
    UsageError,
    info,
    jsonable,
    print_json,
    run_command,
)

# subcommand -> (module, help)
SUBCOMMANDS = {
    "reproduce": ("auvftc.cli.reproduce", "run every simulation of the paper, print Tables 1-2 "
                                          "beside the paper's, write results.json, report.md, "
                                          "figures"),
    "simulate": ("auvftc.cli.simulate", "run one scenario (paper name or TOML file), save .npz "
                                        "and figures"),
    "scenarios": ("auvftc.cli.scenarios", "list the named scenarios, or print one as a TOML "
                                          "file (--toml NAME) that `auvftc simulate` reads"),
    "montecarlo": ("auvftc.cli.montecarlo", "randomized fault/current study of a scenario"),
    "ftc-sweep": ("auvftc.cli.ftc_sweep", "single-fault sweep: every thruster x fault kind, for "
                                          "each fault estimation x allocation configuration"),
    "bench": ("auvftc.cli.bench", "benchmarks: Rust core vs the numpy reference, steps/s"),
}


def version() -> str:
    """The installed auvftc version."""
    try:
        from .._core import __version__

        return str(__version__)
    except ImportError:  # pragma: no cover - extension not built
        from importlib.metadata import version as _v

        return _v("auvftc")


def build_parser(argv: List[str]) -> argparse.ArgumentParser:
    parser = Parser(prog="auvftc", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"auvftc {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if name == chosen:
            importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    module = importlib.import_module(SUBCOMMANDS[args.command][0])
    return run_command(lambda: module.run(args))
