"""The result of a Monte Carlo study (``MonteCarloResult``: arrays, rates, summary, CSV/Parquet/npz
save and load, plot) and ``describe``."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import IO, Any

import numpy as np

from .. import _atomic, _core
from ..results import ArrayAccess
from ..scenario import Scenario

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
        #: Runs read back from a study store (``store=``) rather than computed in ``elapsed``:
        #: the rate of this call is ``(n_runs - resumed) / elapsed`` runs/s.
        self.resumed = 0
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
        from ..results import DOF_NAMES_6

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
        """Runs that ran to their end, diverged or capsized (not invalid, interrupted or
        errored)."""
        return self._mask("finished", "diverged", "capsized")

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
        without valid runs, and NaN when no valid run has a step from its ``recovery_from``
        to the end (the horizon stops before the recovery window ends: nothing to judge)."""
        judged = np.asarray(self.arrays["recovery_from"], dtype=float) < self.scenario.t_final
        if not np.any(judged & self.valid):
            return math.nan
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

    @property
    def capsize_rate(self) -> float:
        """Fraction of the valid runs in which the vehicle capsized (its roll or pitch left
        the scenario's ``attitude_limits``): those stopped "capsized" and, with
        ``attitude_limits.stop = False``, those that ran on after it (a finite
        ``capsize_time``). Counted apart from divergences; NaN without valid runs."""
        t = np.asarray(self.arrays["capsize_time"], dtype=float)
        return self._rate(self._mask("capsized") | np.isfinite(t))

    def rates(self) -> dict[str, float]:
        """Every rate above, by name."""
        return {k: getattr(self, k) for k in (
            "success_rate", "e_success_rate", "recovered_rate", "divergence_rate",
            "numerical_blowup_rate", "physical_divergence_rate", "capsize_rate")}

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
            "metrics": stats, "elapsed_s": self.elapsed, "resumed_runs": self.resumed,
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
        pyarrow: ``pip install 'auvftc[parquet]'``) or ``.npz`` (arrays + metadata). Written
        atomically (whole or not at all). The format and its dependencies are checked first
        (``check_save_path``)."""
        path = check_save_path(path)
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
        panels = [
            ("in_region_fraction", self.arrays["in_region_fraction"], "in-region fraction"),
            ("time_to_enter", self.arrays["time_to_enter"],
             "time z1 enters the region for good (s, from t = 0)"),
            ("energy_abs32", self.arrays["energy_abs32"],
             r"energy $\int\sum|u|^{1.5}dt$ (N$^{1.5}$ s)"),
        ]
        # every DOF: positions (m) and attitude (rad) in their own panels, so an attitude
        # failure is as visible as a position one
        if z.ndim == 2 and z.shape[1] == 6:
            panels.append(("max_abs_z1_pos", np.max(z[:, :3], axis=1) if z.size else z[:, 0],
                           "max |z1| x, y, z after transient (m)"))
            panels.append(("max_abs_z1_att", np.max(z[:, 3:], axis=1) if z.size else z[:, 0],
                           "max |z1| roll, pitch, yaw after transient (rad)"))
        else:
            panels.append(("max_abs_z1", np.max(z, axis=1) if z.size else np.zeros(0),
                           "max |z1| yaw after transient (rad)"))
        fig = Figure(figsize=(3.4 * len(panels) + 1.0, 6.5))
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
            f"capsized {c['capsized']}, invalid {c['invalid']}", fontsize=11)
        fig.tight_layout()
        path = Path(out)
        with _atomic.atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        return path


#: The table formats of ``MonteCarloResult.save`` and the modules each needs (with the extra
#: that installs them).
SAVE_FORMATS: dict[str, tuple[str, ...]] = {".csv": (), ".npz": (),
                                           ".parquet": ("pandas", "pyarrow")}


def _importable(module: str) -> bool:
    import importlib

    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def check_save_path(path: str | Path, name: str = "path") -> Path:
    """Check, before any work, that a table can be saved to `path`: a known format
    (``SAVE_FORMATS``), its optional dependencies importable (else ModuleNotFoundError naming
    the extra to install), and a folder that exists (or can be created) and is writable.
    Returns the path."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in SAVE_FORMATS:
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {str(path)!r}: expected a .csv, .parquet or .npz "
            "file name")
    missing = [m for m in SAVE_FORMATS[ext] if not _importable(m)]
    if missing:
        raise ModuleNotFoundError(
            f"saving to {ext} needs {' and '.join(SAVE_FORMATS[ext])} ({', '.join(missing)} "
            f"not installed): pip install 'auvftc[parquet]', or save to .csv or .npz")
    return check_writable(path, name)


def check_writable(path: str | Path, name: str = "path") -> Path:
    """Check that a file can be written at `path`: not a folder, and its folder exists (or can
    be created) and is writable. Returns the path."""
    import os

    path = Path(path)
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {str(path)!r}: expected a file in a writable folder "
            f"({str(folder)!r} is not one)")
    if path.is_dir():
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {str(path)!r}: expected a file name, found a folder")
    return path


def _fmt_cell(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        return "nan" if math.isnan(v) else repr(float(v))
    if isinstance(v, (np.integer,)):
        return str(int(v))
    return str(v)


def _write_csv(f: IO[str], cols: dict[str, np.ndarray], header: bool = True) -> None:
    w = csv.writer(f)
    if header:
        w.writerow(list(cols))
    n = len(next(iter(cols.values()))) if cols else 0
    arrs = list(cols.values())
    for i in range(n):
        w.writerow([_fmt_cell(a[i]) for a in arrs])
