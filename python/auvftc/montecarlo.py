"""Monte Carlo studies: many closed-loop runs of one scenario under declared dispersions.

A study is a scenario, a list of dispersions and a seed::

    import auvftc
    from auvftc.montecarlo import Choice, Normal, Uniform

    mc = auvftc.monte_carlo(
        "ellipse-case2",
        [Uniform("uncertainty", 0.5, 1.0),            # nominal model = factor x true model
         Uniform("faults[0].onset", 10.0, 60.0),      # s
         Normal("current.w_mean", -1.5, 0.3),         # m/s^2
         Choice("faults[4]", [auvftc.TotalFailure(onset=20.0), auvftc.NoFault()])],
        n_runs=1000, seed=1)
    mc.success_rate, mc.summary(), mc.to_dataframe(), mc.save("study.parquet")

A dispersion's ``path`` addresses any field of the scenario's JSON form (``Scenario.to_dict``):
``uncertainty``, ``seed``, ``eta0[2]``, ``controller.eps1[5]``, ``current.w_mean``,
``faults[0].onset``, a whole table (``faults[3]``, ``faults``, ``controller``), and
``faults[*].onset`` (the same draw written into every element that has the field).

Run ``i`` draws its values from a ChaCha8 stream keyed by ``seed`` and numbered ``i``, and
its scenario's own ``seed`` (current, noise) is replaced by one derived from ``(seed, i)``: a
run depends on ``(seed, i)`` only, so a study gives identical results on any number of
threads, in any number of shards, locally or on a Dask cluster (``client=``). The runs are
executed by the Rust core (rayon), detached from the GIL; only per-run summaries are kept
(memory flat in the number of runs), full logs only for ``log_indices``.

The per-run metrics are every field of the single-run summary (``simulate(...).summary``), as
the core describes them (``METRICS``): a metric added to the core's ``Summary`` appears in the
arrays, ``metric_columns()``, ``summary()`` and the CSV/Parquet/npz tables with no edit here.

Also the ``auvftc montecarlo`` command (``add_arguments`` / ``run``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
import uuid
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Callable, Union

import numpy as np

from . import _atomic, _core
from .faults import Eq27, NoFault
from .results import ArrayAccess
from .scenario import Scenario, scenario_from

#: Names of the run statuses, indexed by the ``status_code`` array.
STATUS_NAMES: tuple[str, ...] = tuple(_core.MONTE_CARLO_STATUS_NAMES)

#: Names of the divergence kinds, indexed by the ``diverged_kind_code`` array.
DIVERGED_KIND_NAMES: tuple[str, ...] = tuple(_core.MONTE_CARLO_DIVERGED_KIND_NAMES)

#: The per-run metrics, name -> kind, in the order of the core's ``Summary`` (every field of
#: ``simulate(...).summary`` but the status), read from the core: "scalar" (float, NaN when
#: undefined), "count" (int), "bool", "per_dof" (float, one column per DOF). Units: see
#: :class:`MonteCarloResult`.
METRICS: dict[str, str] = dict(_core.SUMMARY_METRICS)

#: The per-run arrays of ``_core.monte_carlo`` besides the metrics.
_RUN_KEYS = ("index", "status", "diverged_t", "diverged_kind", "samples")

ScenarioLike = Union[Scenario, str, Path, dict[str, Any]]


# ----------------------------------------------------------------------------------------------
# Dispersions


def _jsonable(x: Any) -> Any:
    """Scenario objects (faults, controllers, ...) and numpy values to plain JSON values."""
    if hasattr(x, "to_dict"):
        return x.to_dict()
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x


@dataclass(frozen=True)
class Uniform:
    """``path`` uniform on [low, high) (units of the field). Integer fields (seed, substeps,
    rpf power) are rounded."""

    path: str
    low: float
    high: float

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path,
                "dist": {"kind": "uniform", "low": float(self.low), "high": float(self.high)}}


@dataclass(frozen=True)
class Normal:
    """``path`` Gaussian N(mean, std^2) (units of the field). Integer fields are rounded."""

    path: str
    mean: float
    std: float

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path,
                "dist": {"kind": "normal", "mean": float(self.mean), "std": float(self.std)}}


@dataclass(frozen=True)
class Choice:
    """``path`` one of ``values``, equally likely: numbers, booleans, strings, or whole tables
    (fault profiles, lists of them, controllers: anything with ``to_dict``). The recorded
    sample is the value for numbers (booleans 0/1), else the index in ``values``."""

    path: str
    values: tuple[Any, ...]

    def __init__(self, path: str, values: Sequence[Any]):
        object.__setattr__(self, "path", path)
        object.__setattr__(self, "values", tuple(values))

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "dist": {"kind": "choice", "values": _jsonable(self.values)}}


Dispersion = Union[Uniform, Normal, Choice, dict[str, Any]]


def dispersions_to_list(dispersions: Iterable[Dispersion] | None) -> list[dict[str, Any]]:
    """The JSON form (list of ``{"path", "dist"}``) of dispersion objects or dicts."""
    return [_jsonable(d) for d in (dispersions or [])]


def parse_disperse(spec: str) -> dict[str, Any]:
    """A dispersion from the command-line form ``PATH=uniform:LOW:HIGH``,
    ``PATH=normal:MEAN:STD`` or ``PATH=choice:V1,V2,...`` (values read as JSON, else text)."""
    if "=" not in spec:
        raise _core.ParameterError(
            f"invalid parameter `--disperse` = {spec!r}: expected PATH=uniform:LOW:HIGH, "
            "PATH=normal:MEAN:STD or PATH=choice:V1,V2")
    path, rhs = spec.split("=", 1)
    kind, _, rest = rhs.partition(":")
    kind = kind.strip().lower()
    try:
        if kind in ("uniform", "normal"):
            a, b = (float(x) for x in rest.split(":"))
            d: Dispersion = Uniform(path, a, b) if kind == "uniform" else Normal(path, a, b)
            return d.to_dict()
        if kind == "choice":
            vals: list[Any] = []
            for v in rest.split(","):
                try:
                    vals.append(json.loads(v))
                except json.JSONDecodeError:
                    vals.append(v.strip())
            return Choice(path.strip(), vals).to_dict()
    except ValueError:
        pass
    raise _core.ParameterError(
        f"invalid parameter `--disperse` = {spec!r}: expected PATH=uniform:LOW:HIGH, "
        "PATH=normal:MEAN:STD or PATH=choice:V1,V2")


def paper_faults_preset(scenario: ScenarioLike) -> list[dict[str, Any]]:
    """A default fault/current study of a scenario (``--preset paper-faults``): one thruster,
    chosen uniformly, loses effectiveness as Eq. 27 (final loss uniform 0.2-0.9, tau = 10 s)
    from an onset uniform on 10-60 s; nominal model = uniform 0.5-1.0 x true model; current
    mean drive w_mean uniform on -2.5..-0.5 m/s^2 (the paper: -1.5)."""
    sc = scenario_from(scenario)
    m = sc.n_thrusters
    tables = []
    for j in range(m):
        faults = [NoFault()] * m
        faults[j] = Eq27(onset=20.0, final=0.5, tau=10.0)
        tables.append(faults)
    return dispersions_to_list([
        Choice("faults", tables),
        Uniform("faults[*].onset", 10.0, 60.0),
        Uniform("faults[*].final", 0.2, 0.9),
        Uniform("uncertainty", 0.5, 1.0),
        Uniform("current.w_mean", -2.5, -0.5),
    ])


PRESETS: dict[str, Callable[[ScenarioLike], list[dict[str, Any]]]] = {
    "paper-faults": paper_faults_preset,
}


# ----------------------------------------------------------------------------------------------
# Result


def describe(values: Any) -> dict[str, float]:
    """Statistics of a sample, NaN values ignored: n, mean, std (ddof 1), min, p05, median,
    p95, max (NaN when empty)."""
    x = np.asarray(values, dtype=float).ravel()
    x = x[np.isfinite(x)]
    if not x.size:
        return {"n": 0, **{k: math.nan for k in ("mean", "std", "min", "p05", "median", "p95",
                                                 "max")}}
    q = np.percentile(x, [5, 50, 95])
    return {"n": int(x.size), "mean": float(x.mean()),
            "std": float(x.std(ddof=1)) if x.size > 1 else 0.0, "min": float(x.min()),
            "p05": float(q[0]), "median": float(q[1]), "p95": float(q[2]),
            "max": float(x.max())}


class MonteCarloResult(ArrayAccess):
    """The runs of a study, one row per run, in index order.

    Arrays (``result["energy_sq"]`` or ``result.energy_sq``): index, status_code (int8 into
    ``STATUS_NAMES``), diverged_t (s, NaN unless diverged), diverged_kind_code (int8 into
    ``DIVERGED_KIND_NAMES``: none, numerical, physical), samples (n_runs, n_dispersions: the
    values drawn, see ``paths``), and one array per metric of ``metric_kinds`` (every field of
    the single-run summary, bit-identical to ``simulate`` of the same run; NaN, counts 0,
    bools False for runs that did not run; per-DOF metrics (n_runs, n_dof)). Those of the
    current core, with their units (z1 = eta - eta_R, e = eta - eta_d; m for positions, rad for
    angles):

    - steps: control steps simulated;
    - max_abs_z1_after, max_abs_e_after (per DOF; m, rad): max |z1_i|, |e_i| after t_transient;
      region (per DOF; m, rad): the region they are measured against;
    - in_region_fraction, e_in_region_fraction: fraction of the steps after t_transient with
      z1 (e) in the region; in_region_after, e_in_region_after (bool): finished and in the
      region at every such step; time_to_enter, e_time_to_enter (s): after which z1 (e)
      stays in the region (NaN: ends outside);
    - energy_abs32 (N^1.5 s): integral of sum |u_applied|^1.5; energy_sq (N^2 s): of sum
      u_applied^2; max_abs_u_cmd, max_abs_u, max_abs_u_applied (N): max |u*| (the law's
      output), |u| (after constraint handling), |u_applied|;
    - u_limit_violations, constraint_active_steps, degraded_steps: steps where the thrusters'
      own saturation had to act, the constraint handling acted, the allocator could not
      deliver the demanded wrench; max_unattainable: max |unattainable_i| / capacity_i;
    - fault_onset (s, NaN: healthy), recovery_from (s): the first fault onset and the start
      of the recovery window; z1_recovered, e_recovered (bool): finished and z1 (e) in the
      region at every step from recovery_from.

    ``status`` and ``diverged_kind`` are the arrays of names, ``messages`` maps the index of
    each run that did not finish to why, ``logs`` the indices asked for to (summary, log
    arrays).
    """

    def __init__(self, scenario: Scenario, dispersions: list[dict[str, Any]], seed: int,
                 arrays: dict[str, np.ndarray], messages: dict[int, str],
                 logs: dict[int, Any] | None = None, elapsed: float = float("nan"),
                 metric_kinds: dict[str, str] | None = None):
        self.scenario = scenario
        self.dispersions = dispersions
        self.seed = int(seed)
        self.arrays = arrays
        self.messages = {int(k): str(v) for k, v in messages.items()}
        self.logs = dict(logs or {})
        self.elapsed = float(elapsed)
        #: The metrics of the arrays, name -> kind (see ``METRICS``), in table order.
        self.metric_kinds: dict[str, str] = (
            {str(k): str(v) for k, v in metric_kinds.items()} if metric_kinds is not None
            else {k: v for k, v in METRICS.items() if k in arrays})

    # --- construction --------------------------------------------------------------------
    @classmethod
    def _from_core(cls, scenario: Scenario, dispersions: list[dict[str, Any]], seed: int,
                   parts: list[dict[str, Any]], elapsed: float) -> MonteCarloResult:
        """Concatenate chunk outputs of ``_core.monte_carlo`` (in index order; at least one,
        possibly of 0 runs). The metrics are those the core describes (``metrics``)."""
        if not parts:
            raise ValueError("_from_core needs at least one part (a 0-run one will do)")
        kinds = {str(k): str(v) for k, v in parts[0]["metrics"]}
        arrays = {k: np.concatenate([p[k] for p in parts]) for k in (*_RUN_KEYS, *kinds)}
        arrays["status_code"] = arrays.pop("status").astype(np.int8)
        arrays["diverged_kind_code"] = arrays.pop("diverged_kind").astype(np.int8)
        messages: dict[int, str] = {}
        logs: dict[int, Any] = {}
        for p in parts:
            messages.update(p["messages"])
            logs.update(p.get("logs", {}))
        return cls(scenario, dispersions, seed, arrays, messages, logs, elapsed, kinds)

    # --- access --------------------------------------------------------------------------
    def __getitem__(self, name: str) -> np.ndarray:
        if name == "status":
            return self.status
        if name == "diverged_kind":
            return self.diverged_kind
        return self.arrays[name]

    def __len__(self) -> int:
        return self.n_runs

    def __repr__(self) -> str:
        c = self.counts
        return (f"MonteCarloResult({self.scenario.name!r}, {self.n_runs} runs, seed "
                f"{self.seed}, success {self.success_rate:.3f}, "
                + ", ".join(f"{k} {v}" for k, v in c.items() if v) + ")")

    @property
    def n_runs(self) -> int:
        return int(self.arrays["index"].shape[0])

    @property
    def paths(self) -> list[str]:
        """The dispersion paths, in the order of the ``samples`` columns."""
        return [str(d["path"]) for d in self.dispersions]

    @property
    def dof_names(self) -> tuple[str, ...]:
        from .results import DOF_NAMES_6

        return DOF_NAMES_6 if self.scenario.n_dof == 6 else ("yaw",)

    @property
    def status(self) -> np.ndarray:
        """Status name of each run ("finished", "diverged", "invalid", ...)."""
        return np.asarray(STATUS_NAMES, dtype=object)[self.arrays["status_code"]]

    @property
    def diverged_kind(self) -> np.ndarray:
        """What diverged in each run: "numerical" (the law or the model blew up), "physical"
        (the vehicle left its physical range) or "none"."""
        return np.asarray(DIVERGED_KIND_NAMES, dtype=object)[self.arrays["diverged_kind_code"]]

    @property
    def counts(self) -> dict[str, int]:
        """Number of runs of each status."""
        code = self.arrays["status_code"]
        return {name: int(np.count_nonzero(code == i)) for i, name in enumerate(STATUS_NAMES)}

    def _mask(self, *names: str) -> np.ndarray:
        code = self.arrays["status_code"]
        return np.isin(code, [STATUS_NAMES.index(n) for n in names])

    @property
    def valid(self) -> np.ndarray:
        """Runs that ran to their end or diverged (not invalid, interrupted or errored)."""
        return self._mask("finished", "diverged")

    def _rate(self, hit: np.ndarray) -> float:
        """Fraction of the valid runs where `hit` holds; NaN without valid runs."""
        v = self.valid
        n = int(np.count_nonzero(v))
        return float(np.count_nonzero(np.asarray(hit, dtype=bool) & v) / n) if n else math.nan

    @property
    def success_rate(self) -> float:
        """Fraction of the valid runs (finished or diverged) that finished with z1 in the
        region at every step after t_transient (``in_region_after``); NaN without valid runs."""
        return self._rate(self.arrays["in_region_after"])

    @property
    def e_success_rate(self) -> float:
        """Fraction of the valid runs that finished with e = eta - eta_d in the region at every
        step after t_transient (``e_in_region_after``); NaN without valid runs."""
        return self._rate(self.arrays["e_in_region_after"])

    @property
    def recovered_rate(self) -> float:
        """Fraction of the valid runs that recovered: finished with both z1 and e in the region
        at every step from ``recovery_from`` (``z1_recovered`` and ``e_recovered``); NaN
        without valid runs."""
        return self._rate(self.arrays["z1_recovered"] & self.arrays["e_recovered"])

    @property
    def divergence_rate(self) -> float:
        """Fraction of the valid runs that diverged (numerically or physically); NaN without
        valid runs."""
        return self._rate(self._mask("diverged"))

    @property
    def numerical_blowup_rate(self) -> float:
        """Fraction of the valid runs that diverged numerically (a number of the law or the
        model overflowed or became NaN); NaN without valid runs."""
        return self._rate(self.arrays["diverged_kind_code"]
                          == DIVERGED_KIND_NAMES.index("numerical"))

    @property
    def physical_divergence_rate(self) -> float:
        """Fraction of the valid runs that diverged physically (speed, position or pitch left
        its range); NaN without valid runs."""
        return self._rate(self.arrays["diverged_kind_code"]
                          == DIVERGED_KIND_NAMES.index("physical"))

    def rates(self) -> dict[str, float]:
        """Every rate above, by name."""
        return {k: getattr(self, k) for k in (
            "success_rate", "e_success_rate", "recovered_rate", "divergence_rate",
            "numerical_blowup_rate", "physical_divergence_rate")}

    # --- statistics ----------------------------------------------------------------------
    def metric_columns(self) -> dict[str, np.ndarray]:
        """Every per-run metric (``metric_kinds``) as 1-D columns, in the summary's order;
        per-DOF ones split per DOF (``max_abs_z1_after_x``, ..., ``max_abs_z1_after_yaw``)."""
        out: dict[str, np.ndarray] = {}
        for k, kind in self.metric_kinds.items():
            a = self.arrays[k]
            if kind == "per_dof":
                for j, name in enumerate(self.dof_names[: a.shape[1]]):
                    out[f"{k}_{name}"] = a[:, j]
            else:
                out[k] = a
        return out

    def summary(self) -> dict[str, Any]:
        """Statistics of the study: counts per status, the rates (``rates()``: success,
        e-success, recovered, divergence, numerical blow-up, physical divergence), and for
        every metric column over the finished runs (NaN values ignored; bools as 0/1, so
        their mean is a fraction): n, mean, std, min, p05, median, p95, max. Plain Python
        values (JSON-ready)."""
        fin = self._mask("finished")
        stats = {name: describe(np.asarray(col, dtype=float)[fin])
                 for name, col in self.metric_columns().items()}
        return {
            "scenario": self.scenario.name, "n_runs": self.n_runs, "seed": self.seed,
            "dispersions": self.dispersions, "counts": self.counts, **self.rates(),
            "metrics": stats, "elapsed_s": self.elapsed,
        }

    # --- export --------------------------------------------------------------------------
    def columns(self) -> dict[str, np.ndarray]:
        """Every per-run column in table order (what ``to_dataframe`` and ``save`` write)."""
        cols: dict[str, np.ndarray] = {"index": self.arrays["index"], "status": self.status}
        cols.update(self.metric_columns())
        cols["diverged_t"] = self.arrays["diverged_t"]
        cols["diverged_kind"] = self.diverged_kind
        names = self.paths
        for j, p in enumerate(names):
            key = p if names.count(p) == 1 else f"{p}#{j}"
            cols[key] = self.arrays["samples"][:, j]
        cols["message"] = np.asarray([self.messages.get(int(i), "")
                                      for i in self.arrays["index"]], dtype=object)
        return cols

    def to_dataframe(self) -> Any:
        """A pandas DataFrame, one row per run (needs pandas); study metadata in ``.attrs``."""
        try:
            import pandas as pd
        except ModuleNotFoundError:  # pragma: no cover - depends on the environment
            raise ModuleNotFoundError(
                "to_dataframe needs pandas: pip install 'auvftc[parquet]'") from None
        df = pd.DataFrame(self.columns())
        df.attrs.update({"scenario": self.scenario.name, "seed": self.seed,
                         "dispersions": self.dispersions})
        return df

    def save(self, path: str | Path) -> Path:
        """Write the per-run table: ``.csv`` (no pandas needed), ``.parquet`` (pandas and
        pyarrow) or ``.npz`` (arrays + metadata). Written atomically (whole or not at all)."""
        path = Path(path)
        ext = path.suffix.lower()
        if ext == ".csv":
            cols = self.columns()
            with _atomic.atomic_path(path) as tmp, open(tmp, "w", newline="",
                                                         encoding="utf-8") as f:
                _write_csv(f, cols)
        elif ext == ".parquet":
            df = self.to_dataframe()
            df.attrs = {}
            with _atomic.atomic_path(path, suffix=".parquet") as tmp:
                df.to_parquet(tmp, index=False)
        elif ext == ".npz":
            meta = json.dumps({"scenario": self.scenario.to_dict(), "seed": self.seed,
                               "dispersions": self.dispersions, "messages": self.messages,
                               "elapsed": self.elapsed, "metric_kinds": self.metric_kinds},
                              allow_nan=True)

            def write(f: Any) -> None:
                np.savez_compressed(f, __meta__=np.array(meta), **self.arrays)

            _atomic.write_with(path, write)
        else:
            raise _core.ParameterError(
                f"invalid parameter `path` = {str(path)!r}: expected a .csv, .parquet or .npz "
                "file name")
        return path

    @classmethod
    def load(cls, path: str | Path) -> MonteCarloResult:
        """Read a result written by ``save`` to ``.npz``."""
        with np.load(Path(path), allow_pickle=False) as z:
            meta = json.loads(str(z["__meta__"]))
            arrays = {k: z[k] for k in z.files if k != "__meta__"}
        return cls(Scenario.from_dict(meta["scenario"]), meta["dispersions"], meta["seed"],
                   arrays, {int(k): v for k, v in meta["messages"].items()},
                   elapsed=meta.get("elapsed", math.nan), metric_kinds=meta.get("metric_kinds"))

    def plot(self, out: str | Path) -> Path:
        """Histograms (top) and empirical CDFs (bottom) of the key metrics over the finished
        runs, written to a PNG (matplotlib, Agg canvas; no display needed)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fin = self._mask("finished")
        z = self.arrays["max_abs_z1_after"]
        zpos = np.max(z[:, : min(3, z.shape[1])], axis=1) if z.size else np.zeros(0)
        panels = [
            ("in_region_fraction", self.arrays["in_region_fraction"], "in-region fraction"),
            ("time_to_enter", self.arrays["time_to_enter"], "time to enter region (s)"),
            ("energy_abs32", self.arrays["energy_abs32"], r"energy $\int\sum|u|^{1.5}dt$"),
            ("max_abs_z1", zpos, "max |z1| after transient (m)" if z.shape[1] == 6
             else "max |z1| after transient (rad)"),
        ]
        fig = Figure(figsize=(15, 6.5))
        FigureCanvasAgg(fig)
        axes = fig.subplots(2, len(panels))
        for j, (_, col, label) in enumerate(panels):
            x = np.asarray(col, dtype=float)[fin]
            x = x[np.isfinite(x)]
            ax_h, ax_c = axes[0, j], axes[1, j]
            if x.size:
                ax_h.hist(x, bins=min(40, max(5, int(np.sqrt(x.size)))), color="tab:blue",
                          alpha=0.8)
                xs = np.sort(x)
                ax_c.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post")
            for ax in (ax_h, ax_c):
                ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useOffset=False)
            ax_h.set_title(label, fontsize=10)
            ax_c.set_xlabel(label, fontsize=9)
            ax_h.set_ylabel("runs")
            ax_c.set_ylabel("CDF")
            ax_c.set_ylim(0, 1.02)
            ax_c.grid(alpha=0.3)
        c = self.counts
        fig.suptitle(
            f"{self.scenario.name}: {self.n_runs} runs (seed {self.seed}), success "
            f"{self.success_rate:.2%}, finished {c['finished']}, diverged {c['diverged']}, "
            f"invalid {c['invalid']}", fontsize=11)
        fig.tight_layout()
        path = Path(out)
        with _atomic.atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        return path


def _fmt_cell(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        return "nan" if math.isnan(v) else repr(float(v))
    if isinstance(v, (np.integer,)):
        return str(int(v))
    return str(v)


def _write_csv(f: IO[str], cols: dict[str, np.ndarray]) -> None:
    w = csv.writer(f)
    w.writerow(list(cols))
    n = len(next(iter(cols.values()))) if cols else 0
    arrs = list(cols.values())
    for i in range(n):
        w.writerow([_fmt_cell(a[i]) for a in arrs])


# ----------------------------------------------------------------------------------------------
# Progress


class ProgressBar:
    """A plain-text progress bar on stderr: redrawn in place on a terminal (at most every
    0.1 s), a line per quarter otherwise."""

    def __init__(self, total: int, label: str = "monte carlo", stream: IO[str] | None = None):
        self.total = max(int(total), 0)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.last = -1.0
        self.quarter = -1
        self.done = 0

    def __call__(self, done: int, total: int | None = None) -> None:
        self.done = int(done)
        now = time.perf_counter()
        if self.tty:
            if now - self.last < 0.1 and done < self.total:
                return
            self.last = now
            self.stream.write("\r" + self._line(now))
            self.stream.flush()
        else:
            q = 4 * self.done // self.total if self.total else 4
            if q > self.quarter:
                self.quarter = q
                self.stream.write(self._line(now) + "\n")
                self.stream.flush()

    def _line(self, now: float) -> str:
        el = now - self.t0
        frac = self.done / self.total if self.total else 1.0
        width = 30
        bar = "#" * round(width * frac) + "." * (width - round(width * frac))
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        eta_s = f"{eta:5.0f} s" if math.isfinite(eta) else "    ? s"
        return (f"{self.label} [{bar}] {self.done}/{self.total} runs  {rate:7.1f} runs/s  "
                f"eta {eta_s}")

    def close(self) -> None:
        if self.tty:
            self(self.done)
            self.stream.write("\n")
            self.stream.flush()


# ----------------------------------------------------------------------------------------------
# Running


def _mc_chunk(scenario_json: str, dispersions_json: str, start: int, count: int, seed: int,
              threads: int | None, log_indices: list[int] | None = None
              ) -> dict[str, Any]:
    """Runs ``start .. start+count`` of a study: what a Dask worker executes (it imports
    auvftc and calls the same core function as a local run)."""
    from auvftc import _core as core

    return core.monte_carlo(scenario_json, dispersions_json, int(count), int(seed),
                            threads=threads, start_index=int(start),
                            log_indices=log_indices)


def _chunks(n_runs: int, size: int) -> list[tuple[int, int]]:
    return [(s, min(size, n_runs - s)) for s in range(0, n_runs, size)]


def _run_local(sj: str, dj: str, n_runs: int, seed: int, threads: int | None,
               chunk_size: int | None, bar: Callable[[int, int], None] | None,
               log_indices: list[int] | None) -> list[dict[str, Any]]:
    size = int(chunk_size) if chunk_size else max(n_runs, 1)
    parts = []
    for start, count in _chunks(n_runs, size):
        cb = None
        if bar is not None:
            def cb(done: int, _total: int, start: int = start) -> None:
                bar(start + done, n_runs)
        parts.append(_core.monte_carlo(sj, dj, count, seed, threads=threads,
                                       start_index=start, progress=cb,
                                       log_indices=log_indices))
    return parts


def _dask_client(client: Any) -> tuple[Any, bool]:
    if isinstance(client, str):
        try:
            from dask.distributed import Client
        except ModuleNotFoundError:  # pragma: no cover - depends on the environment
            raise ModuleNotFoundError(
                "client= needs dask.distributed: pip install 'auvftc[dask]'") from None
        return Client(client), True
    return client, False


def _run_dask(client: Any, sj: str, dj: str, n_runs: int, seed: int, threads: int | None,
              chunk_size: int | None, bar: Callable[[int, int], None] | None,
              log_indices: list[int] | None) -> list[dict[str, Any]]:
    from dask.distributed import as_completed

    client, owned = _dask_client(client)
    try:
        if not chunk_size:
            try:
                n_workers = max(1, len(client.scheduler_info()["workers"]))
            except Exception:  # noqa: BLE001 - any scheduler hiccup: one worker assumed
                n_workers = 1
            chunk_size = max(1, math.ceil(n_runs / (4 * n_workers)))
        token = uuid.uuid4().hex[:8]
        chunks = _chunks(n_runs, int(chunk_size))
        futures = [client.submit(_mc_chunk, sj, dj, start, count, seed, threads, log_indices,
                                 key=f"auvftc-mc-{token}-{start}", pure=False)
                   for start, count in chunks]
        start_of = {f.key: start for f, (start, _) in zip(futures, chunks)}
        by_start: dict[int, dict[str, Any]] = {}
        done = 0
        try:
            for fut in as_completed(futures):
                part = fut.result()
                by_start[start_of[fut.key]] = part
                done += len(part["index"])
                if bar is not None:
                    bar(done, n_runs)
        except BaseException:
            client.cancel(futures)
            raise
        return [by_start[s] for s, _ in chunks]
    finally:
        if owned:
            client.close()


def monte_carlo(scenario: ScenarioLike, dispersions: Iterable[Dispersion] | None = None,
                n_runs: int = 100, seed: int = 0, threads: int | None = None,
                client: Any = None,
                progress: bool | Callable[[int, int], None] = True,
                as_dataframe: bool = False, chunk_size: int | None = None,
                log_indices: Sequence[int] | None = None) -> Any:
    """Run a Monte Carlo study of `scenario` (a Scenario, paper scenario name, TOML/JSON file
    or dict) under `dispersions` (``Uniform``/``Normal``/``Choice`` or their dict form).

    n_runs: number of runs (indices 0..n_runs-1); seed: the study's seed (run i depends on
    (seed, i) only). threads: worker threads of the local run (None: every core; on a Dask
    worker, every core of the worker). client: a ``dask.distributed.Client`` or a scheduler
    address; the runs are then sharded into chunks of `chunk_size` (default: about 4 chunks
    per worker) executed on the cluster and gathered in index order, giving the same result
    as a local run. progress: True for a text bar on stderr, False for none, or a callable
    ``progress(done, total)``. as_dataframe: return ``result.to_dataframe()`` instead.
    log_indices: run indices whose full log is kept (``result.logs``).

    Returns a :class:`MonteCarloResult`. Ctrl-C cancels cleanly (KeyboardInterrupt). An
    invalid base scenario or dispersion raises ParameterError/ScenarioError before any run;
    a run whose drawn values are invalid is recorded with status "invalid".
    """
    if int(n_runs) < 0:
        raise _core.ParameterError(
            f"invalid parameter `n_runs` = {n_runs}: expected a number of runs >= 0")
    if int(seed) < 0:
        raise _core.ParameterError(
            f"invalid parameter `seed` = {seed}: expected an integer in 0..2^64-1")
    if chunk_size is not None and int(chunk_size) < 1:
        raise _core.ParameterError(
            f"invalid parameter `chunk_size` = {chunk_size}: expected a number of runs >= 1")
    sc = scenario_from(scenario)
    disp = dispersions_to_list(dispersions)
    sj, dj = sc.to_json(), json.dumps(disp, allow_nan=False)
    n = int(n_runs)
    li = [int(i) for i in log_indices] if log_indices else None
    # validate (base scenario, paths, distributions) before spending time or a cluster; the
    # 0-run result is the table of a 0-run study
    empty = _core.monte_carlo(sj, dj, 0, int(seed), threads=1)
    bar: Any | None
    if progress is True:
        bar = ProgressBar(n)
    elif callable(progress):
        bar = progress
    else:
        bar = None
    t0 = time.perf_counter()
    try:
        if client is None:
            parts = _run_local(sj, dj, n, int(seed), threads, chunk_size, bar, li)
        else:
            parts = _run_dask(client, sj, dj, n, int(seed), threads, chunk_size, bar, li)
    finally:
        if isinstance(bar, ProgressBar):
            bar.close()
    res = MonteCarloResult._from_core(sc, disp, int(seed), parts or [empty],
                                      time.perf_counter() - t0)
    return res.to_dataframe() if as_dataframe else res


def run_scenario(scenario: ScenarioLike, dispersions: Iterable[Dispersion] | None,
                 seed: int, index: int) -> tuple[Scenario, list[float]]:
    """The perturbed scenario that run `index` of a study simulates (its seed already the
    run's) and the values drawn for it: ``auvftc.simulate(run_scenario(...)[0])`` reproduces
    the run. Raises only if a path does not resolve; the scenario may be invalid."""
    sc = scenario_from(scenario)
    js, samples = _core.monte_carlo_scenario(
        sc.to_json(), json.dumps(dispersions_to_list(dispersions)), int(seed), int(index))
    d = json.loads(js)
    d["name"] = sc.name
    return Scenario.from_dict(d), list(samples)


# ----------------------------------------------------------------------------------------------
# Command line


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


def _print_summary(res: MonteCarloResult, out: IO[str]) -> None:
    s = res.summary()
    c = s["counts"]
    rate = res.n_runs / res.elapsed if res.elapsed > 0 else math.nan
    out.write(f"{s['scenario']}: {s['n_runs']} runs, seed {s['seed']}, {res.elapsed:.2f} s "
              f"({rate:.1f} runs/s)\n")
    out.write("  " + ", ".join(f"{k} {v}" for k, v in c.items()) + "\n")
    out.write(f"  success rate (z1 in region after t_transient): {s['success_rate']:.4f}\n")
    out.write(f"  e success rate (e in region after t_transient): {s['e_success_rate']:.4f}\n")
    out.write(f"  recovered rate (z1 and e in region from recovery_from): "
              f"{s['recovered_rate']:.4f}\n")
    out.write(f"  divergence rate: {s['divergence_rate']:.4f} (numerical blow-up "
              f"{s['numerical_blowup_rate']:.4f}, physical {s['physical_divergence_rate']:.4f})\n")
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
    sc = scenario_from(args.scenario)
    if args.t_final is not None:
        sc = sc.replace(t_final=args.t_final)
    disp: list[dict[str, Any]] = []
    if args.preset:
        disp.extend(PRESETS[args.preset](sc))
    disp.extend(parse_disperse(s) for s in args.disperse)
    res = monte_carlo(sc, disp, n_runs=args.runs, seed=args.seed, threads=args.threads,
                      client=args.dask, progress=not args.quiet, chunk_size=args.chunk_size)
    _print_summary(res, sys.stdout)
    if args.out:
        print(f"saved {res.save(args.out)}")
    if not args.no_plot:
        plot = args.plot or (Path(args.out).with_suffix(".png") if args.out
                             else Path(f"montecarlo-{sc.name}.png"))
        print(f"saved {res.plot(plot)}")
    return 0


__all__ = [
    "DIVERGED_KIND_NAMES",
    "METRICS",
    "PRESETS",
    "STATUS_NAMES",
    "Choice",
    "MonteCarloResult",
    "Normal",
    "ProgressBar",
    "Uniform",
    "add_arguments",
    "describe",
    "dispersions_to_list",
    "monte_carlo",
    "paper_faults_preset",
    "parse_disperse",
    "run",
    "run_scenario",
]
