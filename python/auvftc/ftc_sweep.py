"""``auvftc ftc-sweep``: the single-fault sweep of ``docs/ftc.md``.

Every thruster x fault kind {total failure, stuck at 0, stuck at +-25 % of its limit, constant
loss 0.5-0.95}, with the onset uniform in 10-90 s, the model factor uniform in 0.5-1.0 and the
paper's current, for each estimation x allocation configuration. Each (configuration, thruster,
kind) cell is one Monte Carlo study on the Rust engine (all cores). Success = finished, and
z1 = eta - eta_R and e = eta - eta_d inside the region at every step from onset + the recovery
window (15 s) to the end.

    auvftc ftc-sweep --runs 50 --out sweep        # 50 runs per cell: 2,000 per configuration
    auvftc ftc-sweep my_vehicle.toml --runs 10    # the same on a vehicle file's ellipse

writes ``sweep/ftc_sweep.md`` (the table), ``sweep/ftc_sweep.json`` (every count) and
``sweep/ftc_sweep.png`` (the heat map), and prints the table (the command:
:mod:`auvftc.cli.ftc_sweep`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _atomic
from .faults import ConstantLoss, FaultProfile, Stuck, TotalFailure
from .montecarlo import Uniform, monte_carlo
from .montecarlo.progress import ProgressBar
from .paper import paper_scenario
from .scenario import Scenario

#: Estimation x allocation configurations (the ORACLE knows the true faults: an upper bound).
CONFIGS: Dict[str, Dict[str, Any]] = {
    "paper + none (the paper)": {"allocation": "paper", "fault_estimation": "none",
                                 "guidance": "paper"},
    "constrained + none": {"allocation": "constrained", "fault_estimation": "none"},
    "constrained + motion": {"allocation": "constrained", "fault_estimation": "motion"},
    "constrained + thruster_feedback": {"allocation": "constrained",
                                        "fault_estimation": "thruster_feedback"},
    "constrained + ORACLE (true faults, upper bound)": {"allocation": "constrained",
                                                       "fault_estimation": "oracle"},
}
#: The configurations ``auvftc ftc-sweep`` runs by default (the paper, and the constrained
#: allocator with each estimation).
MAIN: Tuple[str, ...] = tuple(CONFIGS)
# every other allocator with each estimation (``auvftc ftc-sweep --all``); appended, so that a
# configuration's draws (its cell seeds follow its position here) do not move
CONFIGS.update({
    f"{alloc} + {label}": {"allocation": alloc, "fault_estimation": est}
    for alloc in ("pseudo_inverse", "weighted")
    for est, label in (("none", "none"), ("motion", "motion"),
                       ("thruster_feedback", "thruster_feedback"),
                       ("oracle", "ORACLE (true faults, upper bound)"))})

#: Fault kinds: name -> (profile at onset 0, extra dispersions on the thruster's profile).
KINDS: Tuple[str, ...] = ("total", "stuck 0", "stuck +25%", "stuck -25%", "loss 0.5-0.95")


def _kind(name: str, limit: float) -> Tuple[FaultProfile, List[Tuple[str, float, float]]]:
    if name == "total":
        return TotalFailure(onset=0.0), []
    if name == "stuck 0":
        return Stuck(onset=0.0, value=0.0), []
    if name == "stuck +25%":
        return Stuck(onset=0.0, value=0.25 * limit), []
    if name == "stuck -25%":
        return Stuck(onset=0.0, value=-0.25 * limit), []
    if name == "loss 0.5-0.95":
        return ConstantLoss(onset=0.0, k_loss=0.5), [("k", 0.5, 0.95)]
    raise ValueError(name)


@dataclass
class SweepResult:
    """Counts per (configuration, thruster, kind): runs, successes, divergences (numerical and
    physical), and the largest |u_cmd| (N)."""

    runs_per_cell: int
    seed: int
    cells: Dict[Tuple[str, int, str], Dict[str, float]] = field(default_factory=dict)

    def rate(self, config: str, thrusters: Sequence[int], kind: Optional[str] = None,
             what: str = "success") -> float:
        """Share of runs with `what` ("success", "diverged", "capsized") over the given
        thrusters (and kind, or all kinds)."""
        kinds = KINDS if kind is None else (kind,)
        n = sum(self.cells[(config, t, k)]["runs"] for t in thrusters for k in kinds)
        x = sum(self.cells[(config, t, k)].get(what, 0) for t in thrusters for k in kinds)
        return x / n if n else math.nan

    def max_u_cmd(self, config: str) -> float:
        return max(c["max_u_cmd"] for (cf, _, _), c in self.cells.items() if cf == config)

    @property
    def configs(self) -> List[str]:
        return list(dict.fromkeys(k[0] for k in self.cells))

    @property
    def n_thrusters(self) -> int:
        return 1 + max((t for _, t, _ in self.cells), default=-1)

    def groups(self) -> List[Tuple[str, Sequence[int]]]:
        """The thruster groups of the table: ODIN's horizontal 0-3 and vertical 4-7 (8
        thrusters), else one group of every thruster."""
        n = self.n_thrusters
        if n == 8:
            return [("0-3", range(0, 4)), ("4-7", range(4, 8))]
        return [(f"0-{n - 1}", range(n))]

    def to_markdown(self, groups: Optional[Sequence[Tuple[str, Sequence[int]]]] = None) -> str:
        """The table: success / diverged per configuration, thruster group (0-based indices)
        and kind."""
        groups = self.groups() if groups is None else groups
        lines = ["| configuration | thrusters | " + " | ".join(KINDS) + " | all |",
                 "|---|---|" + "---|" * (len(KINDS) + 1)]
        for c in self.configs:
            for label, ths in groups:
                cells = [f"{100 * self.rate(c, ths, k):.0f} % / "
                         f"{100 * self.rate(c, ths, k, 'diverged'):.0f} %" for k in KINDS]
                cells.append(f"{100 * self.rate(c, ths):.1f} % / "
                             f"{100 * self.rate(c, ths, None, 'diverged'):.1f} %")
                lines.append(f"| {c} | {label} | " + " | ".join(cells) + " |")
        lines.append("")
        # a sweep stored before capsizes were counted has no such count: say nothing of it
        capsized = "" if not all("capsized" in c for c in self.cells.values()) else (
            " Capsized (roll or pitch past the attitude limits): " + "; ".join(
                f"{c}: {100 * self.rate(c, range(self.n_thrusters), None, 'capsized'):.1f} %"
                for c in self.configs) + ".")
        lines.append(f"Each cell: success / diverged; {self.runs_per_cell} runs per thruster and "
                     f"kind ({self.runs_per_cell * self.n_thrusters * len(KINDS)} per "
                     f"configuration; thrusters numbered from 0).{capsized} Largest "
                     "|u_cmd| per configuration: " + "; ".join(
                         f"{c}: {self.max_u_cmd(c):.3g} N" for c in self.configs) + ".")
        return "\n".join(lines)

    @classmethod
    def from_json(cls, text: str) -> SweepResult:
        """The result back from ``to_json``."""
        d = json.loads(text)
        out = cls(int(d["runs_per_cell"]), int(d["seed"]))
        for c in d["cells"]:
            c = dict(c)
            key = (c.pop("config"), int(c.pop("thruster")), c.pop("kind"))
            out.cells[key] = c
        return out

    def to_json(self) -> str:
        return json.dumps({"runs_per_cell": self.runs_per_cell, "seed": self.seed,
                           "cells": [{"config": c, "thruster": t, "kind": k, **v}
                                     for (c, t, k), v in self.cells.items()]}, indent=1)

    def heatmap(self, path: Path) -> Path:
        """Success rate per thruster (rows) and kind (columns), a panel per configuration."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        cfgs = self.configs
        n = self.n_thrusters
        ncols = min(5, len(cfgs))  # five panels a row
        nrows = -(-len(cfgs) // ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, (1.2 + 0.45 * n) * nrows),
                                 sharey=True, constrained_layout=True, squeeze=False)
        for ax in axes.flat[len(cfgs):]:
            ax.set_visible(False)
        im = None
        for ax, c in zip(axes.flat, cfgs):
            grid = np.array([[self.rate(c, [t], k) for k in KINDS] for t in range(n)])
            im = ax.imshow(100 * grid, vmin=0, vmax=100, cmap="RdYlGn", aspect="auto")
            for t in range(n):
                for j in range(len(KINDS)):
                    # whole percent, small enough for its cell: the numbers never overlap
                    v = 100 * grid[t, j]
                    ax.text(j, t, f"{v:.0f}", ha="center", va="center", fontsize=6,
                            color="white" if v < 15 or v > 85 else "black")
            ax.set_xticks(range(len(KINDS)), KINDS, rotation=60, fontsize=7)
            ax.set_title(c.replace(" (", "\n("), fontsize=8)
        for row in axes:
            row[0].set_yticks(range(n), [f"thruster {i}" for i in range(n)], fontsize=7)
        fig.colorbar(im, ax=axes.ravel().tolist(),
                     label="success (%): z1 and e in region from onset + 15 s")
        _atomic.write_with(Path(path), lambda f: fig.savefig(f, format="png", dpi=110))
        plt.close(fig)
        return Path(path)


def sweep(runs_per_cell: int = 50, seed: int = 11, base: Optional[Scenario] = None,
          configs: Optional[Sequence[str]] = None, progress: bool = True,
          threads: Optional[int] = None, onset: Tuple[float, float] = (10.0, 90.0),
          config_map: Optional[Dict[str, Dict[str, Any]]] = None) -> SweepResult:
    """Run the sweep. `base`: the scenario (default ``ellipse-case1`` with the robust guidance,
    120 s so that a fault at 90 s has its 15 s recovery window); `configs`: names of
    `config_map` (default ``CONFIGS``, of which ``MAIN`` by default; every one of a
    `config_map` given), each a dict of scenario fields;
    `onset`: the range of the fault onset (s)."""
    if int(runs_per_cell) < 1:
        from . import _core

        raise _core.ParameterError(
            f"invalid parameter `runs_per_cell` = {runs_per_cell}: expected an integer >= 1")
    base = base if base is not None else (
        paper_scenario("ellipse-case1").robust().replace(t_final=120.0))
    cmap = CONFIGS if config_map is None else config_map
    names = list(configs) if configs is not None else (
        list(MAIN) if config_map is None else list(cmap))
    limit = float(min(max(abs(a), b) for a, b in zip(base.thrusters.u_min,
                                                      base.thrusters.u_max)))
    out = SweepResult(int(runs_per_cell), int(seed))
    total = len(names) * base.n_thrusters * len(KINDS)
    bar = ProgressBar(total, label="ftc-sweep", unit="cells") if progress else None
    done = 0
    order = list(cmap)
    stride = max(8, base.n_thrusters)  # 8 for ODIN: the seeds of the documented sweeps
    for cname in names:
        # the cell seeds follow the configuration's position in `config_map`, not in
        # `configs`: a configuration run alone gets the draws it gets in the whole sweep
        ci = order.index(cname)
        cfg = cmap[cname]
        for th in range(base.n_thrusters):
            for ki, kind in enumerate(KINDS):
                prof, extra = _kind(kind, limit)
                sc = base.replace(**cfg).with_fault(th, prof)
                disp = [Uniform("uncertainty", 0.5, 1.0), Uniform("seed", 0, 2**31 - 1),
                        Uniform(f"faults[{th}].onset", float(onset[0]), float(onset[1]))]
                disp += [Uniform(f"faults[{th}].{p}", lo, hi) for p, lo, hi in extra]
                cell_seed = int(seed) * 1_000_003 + (ci * stride + th) * len(KINDS) + ki
                mc = monte_carlo(sc, disp, n_runs=int(runs_per_cell), seed=cell_seed,
                                 progress=False, threads=threads)
                ok = (mc["status"] == "finished") & mc["z1_recovered"] & mc["e_recovered"]
                out.cells[(cname, th, kind)] = {
                    "runs": int(runs_per_cell), "success": int(np.count_nonzero(ok)),
                    "diverged": int(np.count_nonzero(mc["status"] == "diverged")),
                    "capsized": int(np.count_nonzero(mc["status"] == "capsized")),
                    "numerical": int(np.count_nonzero(mc["diverged_kind"] == "numerical")),
                    "physical": int(np.count_nonzero(mc["diverged_kind"] == "physical")),
                    "max_u_cmd": float(np.nanmax(mc["max_abs_u_cmd"])),
                }
                done += 1
                if bar is not None:
                    bar(done)  # redrawn in place on a terminal, a line per quarter in a log
    if bar is not None:
        bar.close()
    return out


__all__ = ["CONFIGS", "KINDS", "MAIN", "SweepResult", "sweep"]
