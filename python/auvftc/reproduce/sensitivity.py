"""Sensitivity of the Tables 1-2 runs to the settings the paper leaves open.

The paper does not give the control interval T, how the "variance 1" of the current's white
noise w (Eq. 25) relates to T, nor whether its simulations ran with the desired-trajectory
adjustment of Eq. 24 active; and it states a 30 % model error (nominal = 0.7 x true). The study
runs every Tables 1-2 scenario for every combination of

- T in ``T_VALUES`` (s); the plant is integrated by RK4 with a step of at most
  ``PLANT_STEP_MAX`` (``substeps`` = ceil(T / PLANT_STEP_MAX));
- the current-noise reading (``NOISE_READINGS``): ``per-step`` (ours: w ~ N(-1.5, 1) drawn once
  per step at T = 0.01 s, i.e. a white noise of intensity 1 x 0.01 (m/s^2)^2 s, kept for every T
  by a per-step variance of 0.01 / T) or ``white`` (continuous white noise of intensity 1
  (m/s^2)^2 s: per-step variance 1 / T);
- the Eq. 24 adjustment on / off (``Backstepping.adjust``);
- the model factor (nominal / true) 0.7 and 1.0;
- the fault-compensation variant: ``literal`` (Eq. 19c/20d as printed), ``applied_bound`` (the
  fix) and ``off`` (no u2),

over the paper's 100 s horizon, with the paper scenarios' seed (the grid, ``cases()``). The cell
T = 0.01 s, per-step, adjustment on, factor 0.7 is the paper scenario itself (bit-identical).
``seed_cases()`` adds the cells T = 0.01 s, Eq. 24 on, factor 0.7 for both readings and every
variant with the other seeds ``EXTRA_SEEDS`` (other realisations of the current), to show
whether an outcome is one realisation's. The runs go through the core without logs, on a
thread pool (the core releases the GIL).

Outcomes: ``in`` (finished, |z1| <= eps1 in every DOF at every step after 10 s), ``out``
(finished, not in region) or ``diverged`` with the time (s).
"""

from __future__ import annotations

import csv
import io
import math
import sys
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..paper import paper_scenario
from ..results import simulate
from ..scenario import Scenario
from .plan import TABLE_RUNS

#: Control intervals T (s).
T_VALUES: tuple[float, ...] = (0.001, 0.002, 0.005, 0.01, 0.02)
#: The paper scenarios' control interval (s).
T_PAPER = 0.01
#: Largest RK4 step of the plant (s).
PLANT_STEP_MAX = 0.01
#: Intensity ((m/s^2)^2 s) of our per-step reading: variance 1 per step at T = 0.01 s.
PER_STEP_INTENSITY = 1.0 * T_PAPER
#: Intensity ((m/s^2)^2 s) of the continuous-white-noise reading.
WHITE_INTENSITY = 1.0
#: reading -> what it means.
NOISE_READINGS: dict[str, str] = {
    "per-step": "w ~ N(-1.5, 1) per step at T = 0.01 s (ours); per-step variance 0.01 / T",
    "white": "continuous white noise of intensity 1 (m/s^2)^2 s; per-step variance 1 / T",
}
ADJUST: tuple[bool, ...] = (True, False)
MODEL_FACTORS: tuple[float, ...] = (0.7, 1.0)
VARIANTS: tuple[str, ...] = ("literal", "applied_bound", "off")
VARIANT_LABEL = {"literal": "literal", "applied_bound": "fix", "off": "no u2"}
#: Seeds of the current's realisation beside the paper scenarios' own (``seed_cases``).
EXTRA_SEEDS: tuple[int, ...] = (1, 2, 3)
DOF6 = ("x", "y", "z", "roll", "pitch", "yaw")
#: Columns of the study's CSV.
COLUMNS = ("run", "T", "noise", "adjust", "factor", "variant", "seed", "status", "stopped_at",
           "stopped_quantity", "in_region", "worst_dof", "worst_ratio", "e_in_region",
           "worst_e_ratio", *(f"max_z1_{d}" for d in DOF6), "t_final", "wall_s")
#: The stored study shipped with the package (written by docs/sensitivity_study.py).
STORED = Path(__file__).with_name("sensitivity.csv")


@dataclass(frozen=True)
class Case:
    """One cell of the study: a Tables 1-2 run and the settings the paper leaves open."""

    run: str
    T: float
    noise: str
    adjust: bool
    factor: float
    variant: str
    seed: int | None = None

    def scenario(self, t_final: float | None = None) -> Scenario:
        """The scenario of this cell (paper scenario `run` with the settings applied; `seed`:
        None for the scenario's own)."""
        sc = case_scenario(self.run, self.T, self.noise, self.adjust, self.factor,
                           self.variant, t_final)
        return sc if self.seed is None else sc.replace(seed=int(self.seed))


def case_scenario(run: str, T: float, noise: str, adjust: bool, factor: float, variant: str,
                  t_final: float | None = None) -> Scenario:
    """Paper scenario `run` with control interval `T` (s), current-noise reading `noise`
    ("per-step" or "white"), Eq. 24 adjustment `adjust`, model factor `factor` (nominal /
    true) and fault compensation `variant`; `t_final` (s) overrides the horizon."""
    if noise not in NOISE_READINGS:
        raise ValueError(f"invalid parameter `noise` = {noise!r}: expected one of "
                         f"{', '.join(NOISE_READINGS)}")
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"invalid parameter `T` = {T!r}: expected a positive interval (s)")
    sc = paper_scenario(run)
    cur = sc.current
    if cur.enabled:
        if noise == "per-step":
            # at T = 0.01 s this is w_var = 1.0 exactly: the paper scenario itself
            cur = cur.replace(noise="per_step", w_var=PER_STEP_INTENSITY / T)
        else:
            cur = cur.replace(noise="white", w_var=WHITE_INTENSITY)
    substeps = max(1, math.ceil(T / PLANT_STEP_MAX - 1e-9))
    ctrl = sc.controller.replace(adjust=bool(adjust), fault_compensation=variant)
    # the study measures where the paper's law diverges: a capsize is flagged (the run is not
    # in region) but does not stop the run, so that each divergence time is the law's own
    sc = sc.replace(dt=float(T), substeps=substeps, current=cur, uncertainty=float(factor),
                    controller=ctrl,
                    attitude_limits=sc.attitude_limits.replace(stop=False))
    if t_final is not None:
        sc = sc.replace(t_final=float(t_final))
    return sc


def cases(runs: Sequence[str] = TABLE_RUNS, t_values: Sequence[float] = T_VALUES,
          noises: Sequence[str] = tuple(NOISE_READINGS), adjusts: Sequence[bool] = ADJUST,
          factors: Sequence[float] = MODEL_FACTORS,
          variants: Sequence[str] = VARIANTS) -> list[Case]:
    """Every combination, in table order (run, noise, adjust, factor, variant, T)."""
    return [Case(r, t, n, a, f, v) for r in runs for n in noises for a in adjusts
            for f in factors for v in variants for t in t_values]


def seed_cases(runs: Sequence[str] = TABLE_RUNS,
               seeds: Sequence[int] = EXTRA_SEEDS) -> list[Case]:
    """T = 0.01 s, Eq. 24 on, factor 0.7, both readings, every variant, with other seeds."""
    return [Case(r, T_PAPER, n, True, 0.7, v, int(sd)) for r in runs for n in NOISE_READINGS
            for v in VARIANTS for sd in seeds]


_PAPER_SEED: dict[str, int] = {}


def paper_seed(run: str) -> int:
    """The seed of paper scenario `run`."""
    if run not in _PAPER_SEED:
        _PAPER_SEED[run] = int(paper_scenario(run).seed)
    return _PAPER_SEED[run]


def grid(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of the grid (the paper scenarios' own seed), without the extra seeds."""
    return [r for r in rows if r.get("seed") is None or int(r["seed"]) == paper_seed(r["run"])]


def _row(case: Case, sc: Scenario, summary: dict[str, Any], status: dict[str, Any],
         wall: float) -> dict[str, Any]:
    region = [float(x) for x in summary["region"]]
    finished = status["status"] == "finished"
    z1 = [float(x) for x in summary["max_abs_z1_after"]] if finished else [math.nan] * 6
    e = [float(x) for x in summary["max_abs_e_after"]] if finished else [math.nan] * 6
    ratios = [a / b for a, b in zip(z1, region)]
    worst = max(range(len(ratios)), key=lambda i: -1.0 if math.isnan(ratios[i]) else ratios[i])
    return {
        "run": case.run, "T": case.T, "noise": case.noise, "adjust": case.adjust,
        "factor": case.factor, "variant": case.variant, "seed": int(sc.seed),
        "status": status["status"],
        "stopped_at": float(status["t"]) if status["status"] == "diverged" else None,
        "stopped_quantity": status.get("quantity") if status["status"] == "diverged" else None,
        "in_region": bool(summary["in_region_after"]),
        "worst_dof": DOF6[worst] if finished else None,
        "worst_ratio": ratios[worst] if finished else None,
        "e_in_region": bool(summary["e_in_region_after"]),
        "worst_e_ratio": max(a / b for a, b in zip(e, region)) if finished else None,
        **{f"max_z1_{d}": (v if finished else None) for d, v in zip(DOF6, z1)},
        "t_final": float(sc.t_final), "wall_s": round(wall, 4),
    }


def run_case(case: Case, t_final: float | None = None) -> dict[str, Any]:
    """Simulate one cell (no log) and return its row (see ``COLUMNS``)."""
    sc = case.scenario(t_final)
    t0 = time.perf_counter()
    r = simulate(sc, log=False)
    return _row(case, sc, r.summary, r.status_info, time.perf_counter() - t0)


def run_study(todo: Sequence[Case] | None = None, threads: int = 2,
              t_final: float | None = None, stream: Any = None) -> list[dict[str, Any]]:
    """Run the cells (default: ``cases() + seed_cases()``) on `threads` threads; rows in the
    order of `todo`. Progress lines go to `stream` (None: stderr; False: nowhere)."""
    todo = cases() + seed_cases() if todo is None else list(todo)
    stream = sys.stderr if stream is None else stream
    rows: list[dict[str, Any] | None] = [None] * len(todo)
    t0 = time.perf_counter()
    # the longest runs (small T) first, so the pool ends evenly
    order = sorted(range(len(todo)), key=lambda i: todo[i].T)
    with ThreadPoolExecutor(max_workers=max(1, int(threads))) as pool:
        futures = {pool.submit(run_case, todo[i], t_final): i for i in order}
        for k, fut in enumerate(futures, 1):
            rows[futures[fut]] = fut.result()
            if stream and (k % 60 == 0 or k == len(todo)):
                print(f"[sensitivity {k}/{len(todo)}] {time.perf_counter() - t0:.1f} s",
                      file=stream, flush=True)
    return [r for r in rows if r is not None]


# ----------------------------------------------------------------------------------------------
# storing


def to_csv(rows: Iterable[dict[str, Any]], header: Sequence[str] = ()) -> str:
    """The rows as CSV, after `header` lines written as ``# ...`` comments."""
    buf = io.StringIO()
    for h in header:
        buf.write(f"# {h}\n")
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else
                        (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k])) for k in COLUMNS})
    return buf.getvalue()


def _parse(key: str, v: str) -> Any:
    if v == "":
        return None
    if key in ("adjust", "in_region", "e_in_region"):
        return v == "True"
    if key in ("run", "noise", "variant", "status", "stopped_quantity", "worst_dof"):
        return v
    if key == "seed":
        return int(v)
    return float(v)


def from_csv(text: str) -> tuple[list[dict[str, Any]], list[str]]:
    """(rows, header comment lines) of a CSV written by ``to_csv``."""
    lines = text.splitlines()
    header = [ln[2:] for ln in lines if ln.startswith("# ")]
    body = [ln for ln in lines if not ln.startswith("#")]
    rows = [{k: _parse(k, v) for k, v in r.items()} for r in csv.DictReader(body)]
    return rows, header


def load_stored(path: Path | None = None) -> tuple[list[dict[str, Any]], list[str]] | None:
    """The stored study (rows, header), or None when the file is missing."""
    p = STORED if path is None else Path(path)
    if not p.exists():
        return None
    return from_csv(p.read_text(encoding="utf-8"))


# ----------------------------------------------------------------------------------------------
# showing


def seeds_md(rows: Sequence[dict[str, Any]]) -> str:
    """The extra-seed cells (T = 0.01 s, Eq. 24 on, 0.7): one line per (run, variant), one cell
    per (reading, seed)."""
    sel = [r for r in rows if r["T"] == T_PAPER and r["adjust"] and r["factor"] == 0.7]
    seeds = sorted({int(r["seed"]) for r in sel})
    if len(seeds) < 2:
        return "No extra seeds in the study."
    by = {(r["run"], r["variant"], r["noise"], int(r["seed"])): r for r in sel}
    head = ["run", "variant"] + [f"{n} seed {sd}" for n in NOISE_READINGS for sd in seeds]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(" --- " for _ in head) + "|"]
    for run in dict.fromkeys(r["run"] for r in sel):
        for v in VARIANTS:
            cells = [outcome(by[k]) if (k := (run, v, n, sd)) in by else "—"
                     for n in NOISE_READINGS for sd in seeds]
            lines.append(f"| `{run}` | {VARIANT_LABEL[v]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def outcome(row: dict[str, Any]) -> str:
    """"in", "out" or "div <t>" (diverged at t s); the status otherwise."""
    if row["status"] == "diverged":
        return f"div {row['stopped_at']:.3g}"
    if row["status"] != "finished":
        return str(row["status"])
    return "in" if row["in_region"] else "out"


def table_md(rows: Sequence[dict[str, Any]]) -> str:
    """One line per (run, noise, adjust, factor), one cell per (variant, T): in / out /
    div t (s); the grid rows only."""
    rows = grid(rows)
    t_values = sorted({r["T"] for r in rows})
    variants = [v for v in VARIANTS if any(r["variant"] == v for r in rows)]
    cell: dict[tuple[Any, ...], str] = {}
    keys: list[tuple[Any, ...]] = []
    for r in rows:
        k = (r["run"], r["noise"], r["adjust"], r["factor"])
        if k not in keys:
            keys.append(k)
        cell[k + (r["variant"], r["T"])] = outcome(r)
    head = ["run", "noise", "Eq. 24", "factor"] + [
        f"{VARIANT_LABEL[v]} T={t:g}" for v in variants for t in t_values]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(" --- " for _ in head) + "|"]
    for k in keys:
        cells = [f"`{k[0]}`", k[1], "on" if k[2] else "off", f"{k[3]:g}"] + [
            cell.get(k + (v, t), "—") for v in variants for t in t_values]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def counts_md(rows: Sequence[dict[str, Any]]) -> str:
    """Per variant, noise reading and T: how many cells ended in region / out / diverged (the
    grid rows only)."""
    rows = grid(rows)
    t_values = sorted({r["T"] for r in rows})
    out = ["| variant | noise | " + " | ".join(f"T={t:g} s" for t in t_values) + " |",
           "|" + "|".join(" --- " for _ in range(2 + len(t_values))) + "|"]
    for v in VARIANTS:
        for n in NOISE_READINGS:
            sel = [r for r in rows if r["variant"] == v and r["noise"] == n]
            if not sel:
                continue
            cells = []
            for t in t_values:
                s = [r for r in sel if r["T"] == t]
                k_in = sum(1 for r in s if outcome(r) == "in")
                k_div = sum(1 for r in s if r["status"] == "diverged")
                cells.append(f"{k_in} in / {len(s) - k_in - k_div} out / {k_div} div")
            out.append(f"| {VARIANT_LABEL[v]} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def write_figure(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """A grid of outcomes: one panel per (noise reading, variant); rows (run, Eq. 24, factor),
    columns T; green in region, orange out, red diverged (time in s written in the cell)."""
    from ..plots import _figure, _save

    rows = grid(rows)
    t_values = sorted({r["T"] for r in rows})
    keys: list[tuple[Any, ...]] = []
    for r in rows:
        k = (r["run"], r["adjust"], r["factor"])
        if k not in keys:
            keys.append(k)
    fig = _figure((15.0, 0.28 * len(keys) + 2.2))
    colours = {"in": "#4caf50", "out": "#ff9800", "div": "#e53935", "other": "#9e9e9e"}
    by = {(r["run"], r["adjust"], r["factor"], r["noise"], r["variant"], r["T"]): r
          for r in rows}
    panels = [(n, v) for n in NOISE_READINGS for v in VARIANTS]
    axes = fig.subplots(1, len(panels), sharey=True)
    for j, (ax, (n, v)) in enumerate(zip(axes, panels)):
        for i, k in enumerate(keys):
            for c, t in enumerate(t_values):
                r = by.get(k + (n, v, t))
                if r is None:
                    continue
                o = outcome(r)
                col = colours["div" if o.startswith("div") else o if o in colours else "other"]
                ax.add_patch(_rect(c, i, col))
                if o.startswith("div"):
                    ax.text(c + 0.5, i + 0.5, f"{r['stopped_at']:.0f}", ha="center",
                            va="center", fontsize=6, color="white")
        ax.set_xlim(0, len(t_values))
        ax.set_ylim(len(keys), 0)
        ax.set_xticks([c + 0.5 for c in range(len(t_values))])
        ax.set_xticklabels([f"{t:g}" for t in t_values], fontsize=7, rotation=45)
        ax.set_xlabel("T (s)", fontsize=8)
        ax.set_title(f"{VARIANT_LABEL[v]}, {n}", fontsize=9)
        if j == 0:
            ax.set_yticks([i + 0.5 for i in range(len(keys))])
            ax.set_yticklabels([f"{k[0]} Eq24 {'on' if k[1] else 'off'} {k[2]:g}"
                                for k in keys], fontsize=6)
    fig.suptitle("Tables 1-2 runs: in region after 10 s (green), out (orange), diverged "
                 "(red, time in s) vs control interval T, current-noise reading, Eq. 24 "
                 "adjustment, model factor and fault compensation", fontsize=9)
    return _save(fig, Path(path))


def _rect(x: float, y: float, colour: str) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), 1.0, 1.0, facecolor=colour, edgecolor="white", linewidth=0.5)
