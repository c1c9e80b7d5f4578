"""Per-module table of a `cargo mutants` run (docs/mutation.md).

Usage: python docs/mutation_table.py OUT_DIR [OUT_DIR ...]

Each OUT_DIR is a directory given to `cargo mutants -o` (it holds `mutants.out/outcomes.json`).
Later directories override earlier ones for the same mutant (a re-run of survivors after new
tests), so the table is the latest outcome of every mutant. Prints a Markdown table: caught,
missed, timeout, unviable per file and the score caught / (caught + missed + timeout), then
the surviving mutants.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path


def latest_outcomes(dirs: list[str]) -> dict[str, tuple[str, str]]:
    """Mutant name -> (file, summary), the last directory winning."""
    out: dict[str, tuple[str, str]] = {}
    for d in dirs:
        data = json.loads((Path(d) / "mutants.out" / "outcomes.json").read_text())
        for o in data["outcomes"]:
            m = o["scenario"]
            if not isinstance(m, dict) or "Mutant" not in m:
                continue  # the baseline
            mut = m["Mutant"]
            out[mut["name"]] = (mut["file"], o["summary"])
    return out


def main(dirs: list[str]) -> None:
    outcomes = latest_outcomes(dirs)
    counts: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for file, summary in outcomes.values():
        counts[file][summary] += 1
    print("| file | caught | missed | timeout | unviable | score |")
    print("|---|---:|---:|---:|---:|---:|")
    tot: dict[str, int] = defaultdict(int)
    for file in sorted(counts):
        c = counts[file]
        for k in ("CaughtMutant", "MissedMutant", "Timeout", "Unviable"):
            tot[k] += c[k]
        viable = c["CaughtMutant"] + c["MissedMutant"] + c["Timeout"]
        score = f"{100 * c['CaughtMutant'] / viable:.0f} %" if viable else "–"
        short = file.removeprefix("crates/auv_core/src/")
        print(
            f"| {short} | {c['CaughtMutant']} | {c['MissedMutant']} | {c['Timeout']} "
            f"| {c['Unviable']} | {score} |"
        )
    viable = tot["CaughtMutant"] + tot["MissedMutant"] + tot["Timeout"]
    score = f"{100 * tot['CaughtMutant'] / viable:.1f} %" if viable else "–"
    print(
        f"| **all** | {tot['CaughtMutant']} | {tot['MissedMutant']} | {tot['Timeout']} "
        f"| {tot['Unviable']} | **{score}** |"
    )
    print()
    for name, (_, summary) in sorted(outcomes.items()):
        if summary in ("MissedMutant", "Timeout"):
            print(f"- {summary}: `{name.removeprefix('crates/auv_core/src/')}`")


if __name__ == "__main__":
    main(sys.argv[1:])
