"""Simulation results: named numpy arrays, summary metrics, a status; saved to ``.npz``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Dict, Optional, Tuple, Union

import numpy as np

from . import _atomic, _core
from .named import scenario_from
from .scenario import Scenario, warn_metrics
from .sensors import warn_sensing


def _npz_path(path: Union[str, Path]) -> Path:
    """`path` for a ``.npz`` save: ``.npz`` added to a name without a suffix; any other suffix
    (``x.mat``, ``x.csv``) refused rather than silently replaced."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        return path
    if path.suffix == "":
        return path.with_suffix(".npz")
    raise _core.ParameterError(
        f"invalid parameter `path` = {str(path)!r}: expected a .npz file name (a result saves "
        "only to .npz; `to_dataframe()` gives a table for other formats)")


class Status(str):
    """A run's status: equal to its word ("finished", "diverged", "capsized", "interrupted"),
    so that ``r.status == "diverged"`` holds, and printed as its message, which says when and
    why (``diverged at t = 4.38 s: u_cmd[0] (thrust command, N) = 2.2e125 left its range``,
    ``capsized at t = 41.20 s: roll 60.3° left its range ±60.0°``). ``t`` (s), ``quantity`` and
    ``value`` describe how a run stopped (for a capsize: "roll" or "pitch", its angle in rad,
    and ``info["limit"]``, the range it left, in rad), ``kind`` what diverged ("numerical" or
    "physical"; None otherwise); ``info`` is the whole dict (``result.status_info``)."""

    info: Dict[str, Any]

    def __new__(cls, info: Dict[str, Any]) -> Status:
        obj = super().__new__(cls, str(info["status"]))
        obj.info = dict(info)
        return obj

    @property
    def name(self) -> str:
        """The status word as a plain str."""
        return str.__str__(self)

    @property
    def message(self) -> str:
        return str(self.info.get("message") or self.name)

    @property
    def t(self) -> Optional[float]:
        return self.info.get("t")

    @property
    def quantity(self) -> Optional[str]:
        return self.info.get("quantity")

    @property
    def value(self) -> Optional[float]:
        return self.info.get("value")

    @property
    def kind(self) -> Optional[str]:
        return self.info.get("kind")

    def __str__(self) -> str:
        return self.message

    def __repr__(self) -> str:
        if self.message == self.name:
            return f"Status({self.name!r})"
        return f"Status({self.name!r}: {self.message!r})"

    def __reduce__(self) -> Any:
        return (Status, (self.info,))


#: DOF names of a 6-DOF vehicle, in the order of eta.
DOF_NAMES_6 = ("x", "y", "z", "roll", "pitch", "yaw")


class ArrayAccess:
    """Named arrays as items and attributes (``obj["z1"]``, ``obj.z1``) from ``self.arrays``."""

    arrays: Dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def __getattr__(self, name: str) -> Any:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(
            f"{type(self).__name__!r} has no attribute or array {name!r}; arrays: "
            f"{sorted(arrays)}")

    def __dir__(self) -> list:
        """Attributes and the array names (so that completion offers ``r.eta``, ``r.z1``)."""
        return sorted(set(super().__dir__()) | set(self.__dict__.get("arrays", {})))

    def _column_names(self, name: str, width: int) -> list:
        return [f"{name}[{j}]" for j in range(width)]

    def to_dataframe(self) -> Any:
        """The logged arrays as a pandas DataFrame indexed by t (s): one column per component,
        named ``eta_x`` ... ``eta_yaw``, ``nu_u`` ... for the state and ``u_applied[3]`` (the
        0-based thruster index) for per-thruster arrays; 3-D arrays (rho_hat) are flattened
        as ``rho_hat[i][j]``. Needs pandas."""
        import pandas as pd

        arrays = self.__dict__.get("arrays", {})
        if "t" not in arrays:
            raise ValueError("no logged arrays (simulate with log=True)")
        cols: Dict[str, np.ndarray] = {}
        for name, a in arrays.items():
            if name == "t":
                continue
            a = np.asarray(a)
            if a.ndim == 1:
                cols[name] = a
            elif a.ndim == 2:
                for j, label in enumerate(self._column_names(name, a.shape[1])):
                    cols[label] = a[:, j]
            else:
                flat = a.reshape(a.shape[0], -1)
                for j in range(flat.shape[1]):
                    idx = np.unravel_index(j, a.shape[1:])
                    cols[name + "".join(f"[{i}]" for i in idx)] = flat[:, j]
        return pd.DataFrame(cols, index=pd.Index(np.asarray(arrays["t"]), name="t"))


class Result(ArrayAccess):
    """One run: arrays (``result.t``, ``result.eta``, ``result["z1"]`` ...), ``summary``
    metrics, and ``status`` ("finished", "diverged", "interrupted") with ``status_info``.

    Arrays (rows are control steps t_k = k T, state at the start of the step): t (s), eta,
    nu, eta_d (desired), eta_d_adj (Eq. 24), eta_R (Eq. 9), z1, z2, alpha, u_cmd (the law's u*),
    u (after constraint handling), u_applied (delivered by the thrusters), tau (N, N m),
    rho_hat (steps, 4, n), K (loss of effectiveness per thruster), current (NED, m/s), phi,
    alpha_dot, clip_acted (1 where u still left the Eq. 22 window and the thrusters' own
    saturation acted). Navigation (``docs/sensors.md``): eta_hat, nu_hat (the estimate every
    stage after navigation read; the measured state with perfect sensing), nav_error (steps,
    2n: eta_hat - eta with wrapped angles, then nu_hat - nu), nav_std (the filter's 1 sigma of
    the same), sensor_health (steps, 6: ahrs, gyro, dvl, depth, usbl, gnss in [0, 1], NaN for
    a sensor the kit lacks; absent with perfect sensing), z1_true (z1 on the true state: what
    the z1 metrics use; z1 is the law's own, on its estimate), thrust_scale_hat and
    current_hat (steps; steps, 3: the navigation filter's model-error fit, the thrust scale s,
    the nominal model's thrust acceleration being off by 1 + s, and the water current, NED,
    m/s; NaN without the fit; absent with perfect sensing). ``dir(result)`` lists them;
    ``result.to_dataframe()`` gives them as a table.

    Two summary metrics that read alike: ``in_region_after`` is True when the run finished and
    z1 was in the region at EVERY step with t >= t_transient (False when no step is after
    t_transient); ``time_to_enter`` (s, from t = 0, over the whole run) is the time after
    which z1 stays in the region to the end (NaN if it ends outside). With t_final >
    t_transient, ``time_to_enter <= t_transient`` implies ``in_region_after``; with t_final
    <= t_transient the *_after metrics are empty and ``simulate`` warns (MetricWarning).
    """

    def __init__(self, scenario: Scenario, summary: Dict[str, Any],
                 arrays: Optional[Dict[str, np.ndarray]]):
        self.scenario = scenario
        self.summary = dict(summary)
        self.status_info: Dict[str, Any] = dict(self.summary.pop("status"))
        self.arrays: Dict[str, np.ndarray] = dict(arrays or {})
        if not scenario.sensors.is_kit:
            # perfect sensing has no sensors, so no health (the core logs NaN)
            for name in ("sensor_health", "thrust_scale_hat", "current_hat"):
                self.arrays.pop(name, None)
        #: The thrusters' names in the vehicle file the run came from (figures label
        #: ``thruster 0 (T1)``), or None; set it for a scenario built from a VehicleModel.
        self.thruster_names: Optional[Tuple[str, ...]] = None

    @property
    def status(self) -> Status:
        """The status ("finished", "diverged", "interrupted"; compare it with those words),
        printed as its message: when and why a run stopped."""
        return Status(self.status_info)

    @property
    def finished(self) -> bool:
        return self.status == "finished"

    @property
    def dof_names(self) -> tuple:
        return DOF_NAMES_6 if self.scenario.n_dof == 6 else ("yaw",)

    def _column_names(self, name: str, width: int) -> list:
        dof = self.dof_names
        if width == len(dof) and name in ("eta", "eta_d", "eta_d_adj", "eta_R", "z1", "e"):
            return [f"{name}_{d}" for d in dof]
        if width == len(dof) and name in ("nu", "z2", "alpha", "alpha_dot", "tau"):
            nu = ("u", "v", "w", "p", "q", "r") if width == 6 else ("r",)
            return [f"{name}_{d}" for d in (dof if name == "tau" else nu)]
        if name == "current" and width == 3:
            return ["current_north", "current_east", "current_down"]
        return super()._column_names(name, width)

    def __repr__(self) -> str:
        return (f"Result({self.scenario.name!r}, {self.status_info['message']}, "
                f"{self.summary['steps']} steps)")

    def metrics(self) -> Dict[str, Any]:
        """Summary metrics as plain Python values (JSON-ready)."""
        out: Dict[str, Any] = {"name": self.scenario.name, "status": self.status.name,
                               "status_message": self.status_info.get("message")}
        for k, v in self.summary.items():
            out[k] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    def save(self, path: Union[str, Path]) -> Path:
        """Save arrays, summary, status and scenario to a ``.npz`` file (written atomically;
        ``.npz`` is added to a name without a suffix, another suffix is refused)."""
        path = _npz_path(path)
        meta = json.dumps({"scenario": self.scenario.to_dict(), "summary": self.metrics(),
                           "status": self.status_info,
                           "thruster_names": list(self.thruster_names or []) or None})

        def write(f: Any) -> None:
            np.savez_compressed(f, __meta__=np.array(meta), **self.arrays)

        _atomic.write_with(path, write)
        return path

    @classmethod
    def load(cls, path: Union[str, Path]) -> Result:
        """Read a result written by ``save``."""
        with np.load(Path(path), allow_pickle=False) as z:
            meta = json.loads(str(z["__meta__"]))
            arrays = {k: z[k] for k in z.files if k != "__meta__"}
        summary = {k: (np.asarray(v) if isinstance(v, list) else v)
                   for k, v in meta["summary"].items() if k not in ("name", "status",
                                                               "status_message")}
        summary["status"] = meta["status"]
        out = cls(Scenario.from_dict(meta["scenario"]), summary, arrays)
        names = meta.get("thruster_names")
        out.thruster_names = tuple(names) if names else None
        return out


def simulate(scenario: Union[Scenario, str, Path, Dict[str, Any]], log: bool = True,
             log_every: int = 1,
             controller: Optional[Callable[[float, Any], Any]] = None) -> Result:
    """Run one closed-loop scenario in the Rust core and return its :class:`Result`.

    `scenario` may be a Scenario, a paper scenario name (see ``auvftc.paper_scenario``), a TOML
    or JSON file, or a dict. With ``log=False`` only the summary metrics are kept;
    ``log_every=N`` keeps one log row in N (steps 0, N, 2N, ...: exactly those rows of the
    full log), the summary still computed on every step. The log is sized before the run:
    MemoryError (naming the bytes needed) if it cannot fit. The GIL is released while the
    core runs; Ctrl-C raises KeyboardInterrupt. Settings that leave a metric empty
    (t_final <= t_transient, a fault after the end) emit a MetricWarning.

    `controller`: your law instead of the scenario's, called each control step as
    ``controller(t, obs)`` (``obs``: ``.eta``, ``.nu``, ``.eta_d``, ``.e``, ``.u_prev`` ...;
    docs/your-controller.md). It returns thrust commands (N, one per thruster), a dict
    ``{"tau": wrench}`` for the scenario's allocator, or the ``ControlStep`` of
    ``auvftc.builtin_controller(scenario).step(obs)``. The loop, logs, metrics and status are
    the core's; the GIL is held (the callable needs it) and its exceptions propagate.
    """
    if int(log_every) < 1:
        raise _core.ParameterError(
            f"invalid parameter `log_every` = {log_every}: expected a number of steps >= 1")
    sc = scenario_from(scenario)
    names = _vehicle_thruster_names(scenario)
    sc.validate()  # a bad value is the error, not preceded by warnings about its metrics
    warn_metrics(sc)
    warn_sensing(sc)
    if controller is not None:
        if int(log_every) != 1:
            raise _core.ParameterError(
                f"invalid parameter `log_every` = {log_every}: expected 1 with a Python "
                "`controller` (its runs keep every step)")
        summary, arrays = _core.simulate_with_controller(sc.to_json(), controller, log)
        r = Result(sc, summary, arrays)
    else:
        summary, arrays = _core.simulate(sc.to_json(), log, int(log_every))
        r = Result(sc, summary, arrays)
    r.thruster_names = names
    return r


def _vehicle_thruster_names(source: Any) -> Optional[Tuple[str, ...]]:
    """The thruster names of a vehicle file given as the scenario, else None."""
    from . import vehicles

    if isinstance(source, (str, Path)) and vehicles.is_vehicle_file(source):
        return tuple(t.name for t in vehicles.load_vehicle(source).thrusters)
    return None


class OpenLoopResult(ArrayAccess):
    """An open-loop run (the plant alone): arrays t (s), eta, nu (state at the start of each
    step), tau (N, N m), u_cmd, u_applied (N, per thruster), K (loss of effectiveness),
    current (NED, m/s); ``x_final`` = [eta, nu] after the last step; ``status``."""

    def __init__(self, arrays: Dict[str, Any], config: Dict[str, Any]):
        arrays = dict(arrays)
        self.status_info: Dict[str, Any] = dict(arrays.pop("status"))
        self.x_final: np.ndarray = np.asarray(arrays.pop("x_final"))
        self.arrays: Dict[str, np.ndarray] = arrays
        self.config = config

    @property
    def status(self) -> Status:
        """The status, printed as its message (when and why a run stopped)."""
        return Status(self.status_info)

    def save(self, path: Union[str, Path]) -> Path:
        """Save to ``.npz`` (written atomically), with the configuration as JSON metadata."""
        path = _npz_path(path)
        meta = json.dumps({"config": self.config, "status": self.status_info})

        def write(f: Any) -> None:
            np.savez_compressed(f, __meta__=np.array(meta), x_final=self.x_final, **self.arrays)

        _atomic.write_with(path, write)
        return path


def simulate_open_loop(vehicle: Any, thrusters: Any, u_cmd: Any, eta0: Any, nu0: Any = (),
                       faults: Any = (), current: Any = None, dt: float = 0.01,
                       substeps: int = 1, seed: int = 0) -> OpenLoopResult:
    """The plant alone under a thrust-command sequence, in the Rust core.

    vehicle: ``Fossen6Vehicle`` or ``YawVehicle``; thrusters: ``Thrusters`` (B and limits: the
    thrusters saturate in amplitude and rate); u_cmd: (steps, thrusters) commands (N), one row
    per interval dt (s); eta0, nu0: initial state; faults: one profile per thruster; current:
    ``Current`` (default none). The GIL is released while the core runs.
    """
    from .scenario import Current, _check_finite_tree

    cur = current if current is not None else Current.none()
    cfg = {"vehicle": vehicle.to_dict(), "thrusters": thrusters.to_dict(),
           "faults": [p.to_dict() for p in faults], "current": cur.to_dict(),
           "eta0": [float(x) for x in eta0], "nu0": [float(x) for x in nu0], "dt": float(dt),
           "substeps": int(substeps), "seed": int(seed)}
    cfg["current"].pop("kind", None)
    _check_finite_tree(cfg, "")
    u = np.ascontiguousarray(np.asarray(u_cmd, dtype=float))
    if u.ndim != 2:
        raise _core.ParameterError(
            f"invalid parameter `u_cmd` = an array of shape {u.shape}: expected shape "
            f"(steps, {thrusters.count})")
    out = _core.open_loop(json.dumps(cfg), u)
    return OpenLoopResult(out, cfg)


__all__ = ["ArrayAccess", "DOF_NAMES_6", "OpenLoopResult", "Result", "Status", "simulate",
           "simulate_open_loop"]
