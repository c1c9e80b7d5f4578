"""Bring your own controller: the scenario's plant as a stateful object, the scenario's own
law callable from Python, and Monte Carlo with a Python controller.

- :class:`Plant` (``auvftc.Plant(scenario)``): ``reset(seed)``, ``step(u_cmd)``,
  ``step_n(u_block)``, ``get_state()`` / ``set_state()``. Every internal state (thruster rate
  and dynamics, faults, current, noise streams, the reference model giving z1) is kept between
  calls; one step is exactly one control interval of the core's closed loop. The GIL is
  released around every call into the core.
- :class:`VecPlant`: N plants stepped in one call (the vectorized Gymnasium environment's
  engine).
- :func:`builtin_controller`: the scenario's own control law, stepped on the observation a
  controller callable receives in ``simulate(scenario, controller=f)``.
- :func:`monte_carlo_with_controller`: a Monte Carlo study whose runs close the loop with a
  Python controller, in worker *processes* (the GIL serializes Python controllers, so threads
  give no speed-up).

Conventions as everywhere in auvftc: eta = [x, y, z, phi, theta, psi] (NED, m, rad), nu body
velocities (m/s, rad/s), thrust in N, time in s.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _core
from .named import scenario_from
from .scenario import Scenario

ScenarioLike = Union[Scenario, str, Dict[str, Any]]


def _slices(columns: Sequence[tuple]) -> Dict[str, slice]:
    out: Dict[str, slice] = {}
    at = 0
    for name, width in columns:
        out[name] = slice(at, at + width)
        at += width
    return out


def _wrap_angles(e: np.ndarray, n_dof: int) -> np.ndarray:
    """Angle components (roll, pitch, yaw; the 1-DOF yaw) as smallest signed angles."""
    e = np.array(e, dtype=float, copy=True)
    idx = slice(3, 6) if n_dof == 6 else slice(0, 1)
    e[..., idx] = (e[..., idx] + np.pi) % (2 * np.pi) - np.pi
    return e


class PlantState:
    """A plant's state as named views of one flat array (rows if 2-D: one per interval).

    Attributes: ``t`` (s), ``eta``, ``nu`` (the true state), ``eta_meas`` (η with the
    scenario's measurement noise; with a sensor kit the filter's η̂), ``eta_d`` (η_d(t)),
    ``eta_r`` (η_R of the reference model, Eq. 9), ``tau`` (N, N m, delivered over the last
    interval), ``u_applied`` (N per thruster, after dynamics, saturation and stuck faults),
    ``K`` (loss of effectiveness), ``current`` (NED, m/s), ``eta_hat`` and ``nu_hat`` (what a
    controller may read: with a sensor kit the navigation filter's estimates, fed the wrench
    the commands were expected to deliver; with perfect sensing ``eta_meas`` and the true ν);
    and derived ``z1`` = η − η_R and ``e`` = η − η_d (angles wrapped, on the true state).
    ``data`` is the raw array.
    """

    __slots__ = ("data", "_sl", "n_dof")

    def __init__(self, data: np.ndarray, slices: Dict[str, slice], n_dof: int):
        self.data = data
        self._sl = slices
        self.n_dof = n_dof

    def __getattr__(self, name: str) -> Any:
        sl = object.__getattribute__(self, "_sl")
        if name in sl:
            v = self.data[..., sl[name]]
            return v[..., 0] if name == "t" else v
        raise AttributeError(name)

    @property
    def z1(self) -> np.ndarray:
        return self.eta - self.eta_r

    @property
    def e(self) -> np.ndarray:
        return _wrap_angles(self.eta - self.eta_d, self.n_dof)

    def __len__(self) -> int:
        return 1 if self.data.ndim == 1 else int(self.data.shape[0])

    def __repr__(self) -> str:
        t = np.atleast_1d(self.t)
        return f"PlantState({len(self)} row(s), t = {t[0]:.3f} .. {t[-1]:.3f} s)"


class Plant:
    """The plant of `scenario` (its controller is ignored), stepped one control interval per
    call by your controller. ``reset(seed)`` (default: the scenario's seed) restarts at t = 0
    with that seed's current and noise streams; ``step(u_cmd)`` applies thrust commands (N,
    one per thruster) for one interval T = ``dt`` and returns the new :class:`PlantState`;
    ``step_n(u_block)`` applies many intervals in one call. After a divergence (``status``
    "diverged"), ``step`` raises until ``reset``.
    """

    def __init__(self, scenario: ScenarioLike, seed: Optional[int] = None):
        self.scenario = scenario_from(scenario)
        self._s = _core.PlantSession(self.scenario.to_json())
        self.n_dof, self.n_thrusters = self._s.dims
        self.dt: float = self._s.dt
        self._sl = _slices(self._s.columns)
        self.state = self.reset(seed)

    def reset(self, seed: Optional[int] = None) -> PlantState:
        """Back to t = 0 with the random streams of `seed` (None: the scenario's seed)."""
        s = self.scenario.seed if seed is None else int(seed)
        self.state = PlantState(self._s.reset(s), self._sl, self.n_dof)
        return self.state

    def step(self, u_cmd: Any) -> PlantState:
        """One interval under thrust commands `u_cmd` (N, shape (n_thrusters,))."""
        data, _ = self._s.step(np.ascontiguousarray(u_cmd, dtype=float))
        self.state = PlantState(data, self._sl, self.n_dof)
        return self.state

    def step_n(self, u_block: Any) -> PlantState:
        """Many intervals: `u_block` (k, n_thrusters) commands; the states after each interval
        as rows (fewer than k if the plant diverged)."""
        u = np.ascontiguousarray(u_block, dtype=float)
        if u.ndim != 2:
            raise _core.ParameterError(
                f"invalid parameter `u_block` = an array of shape {u.shape}: expected shape "
                f"(intervals, {self.n_thrusters})")
        rows = self._s.step_n(u)
        if len(rows):
            self.state = PlantState(rows[-1], self._sl, self.n_dof)
        return PlantState(rows, self._sl, self.n_dof)

    @property
    def status(self) -> Dict[str, Any]:
        """The status dict (status, message, and t, quantity, value, kind if diverged)."""
        return self._s.status

    @property
    def diverged(self) -> bool:
        return self._s.status["status"] == "diverged"

    def get_state(self) -> Any:
        """A checkpoint of every internal state (``_core.PlantCheckpoint``)."""
        return self._s.get_state()

    def set_state(self, checkpoint: Any) -> PlantState:
        """Restore a checkpoint of this plant (or of a plant of the same dimensions)."""
        self._s.set_state(checkpoint)
        self.state = PlantState(self._s.state(), self._sl, self.n_dof)
        return self.state

    def __repr__(self) -> str:
        return (f"Plant({self.scenario.name!r}, {self.n_dof} DOF, {self.n_thrusters} "
                f"thrusters, t = {float(self.state.t):.3f} s)")


class VecPlant:
    """N plants (one per scenario, all of the same dimensions) stepped in one call into the
    core: ``step(u)`` with u (N, n_thrusters) returns (states (N rows), ok (N,) bool); a
    diverged plant keeps its state and reports ok = False until ``reset(i, ...)``."""

    def __init__(self, scenarios: Iterable[ScenarioLike]):
        self.scenarios = [scenario_from(s) for s in scenarios]
        self._v = _core.VecPlantSession([s.to_json() for s in self.scenarios])
        self.n_dof, self.n_thrusters = self._v.dims
        self._sl = _slices(self._v.columns)
        self.dt = float(self.scenarios[0].dt)

    def __len__(self) -> int:
        return len(self.scenarios)

    def reset(self, i: int, seed: int, scenario: Optional[ScenarioLike] = None
              ) -> PlantState:
        """Restart plant `i` with `seed`'s streams, on a new `scenario` if given (JSON string
        or scenario)."""
        js = None
        if scenario is not None:
            js = scenario if isinstance(scenario, str) else scenario_from(scenario).to_json()
        return PlantState(self._v.reset(int(i), int(seed), js), self._sl, self.n_dof)

    def step(self, u: Any) -> tuple:
        """One interval of every plant: (states, ok)."""
        data, ok = self._v.step(np.ascontiguousarray(u, dtype=float))
        return PlantState(data, self._sl, self.n_dof), ok

    def states(self) -> PlantState:
        return PlantState(self._v.states(), self._sl, self.n_dof)

    def status(self, i: int) -> Dict[str, Any]:
        return self._v.status(int(i))


def builtin_controller(scenario: ScenarioLike) -> Any:
    """The scenario's own control law and allocator (``_core.BuiltinController``):
    ``step(obs)`` returns a ``ControlStep`` (``.u``, ``.tau``, ``.z1`` ...). A controller
    callable that returns it hands the built-in law's whole output to the loop, so

    >>> law = builtin_controller(sc)
    >>> simulate(sc, controller=lambda t, obs: law.step(obs))   # doctest: +SKIP

    is bit-identical to ``simulate(sc)``. ``reset()`` restarts the law (use one per run)."""
    return _core.BuiltinController(scenario_from(scenario).to_json())


def _run_one(args: tuple) -> Dict[str, Any]:
    """One Monte Carlo run with a Python controller (in a worker process)."""
    from .results import simulate

    index, js, samples, factory = args
    sc = Scenario.from_json(js)
    try:
        r = simulate(sc, log=False, controller=factory(sc))
    except (ValueError, NotImplementedError) as exc:  # the perturbed scenario is invalid
        return {"index": index, "status": "invalid", "status_message": str(exc),
                "samples": samples}
    m = r.metrics()
    m.update(index=index, samples=samples)
    return m


def monte_carlo_with_controller(scenario: ScenarioLike, dispersions: Any, n_runs: int,
                                seed: int, controller_factory: Callable[[Scenario], Any],
                                processes: Optional[int] = None, start_index: int = 0
                                ) -> List[Dict[str, Any]]:
    """Monte Carlo with a Python controller: run i simulates the perturbed scenario of
    ``auvftc.monte_carlo`` (same seed, same index: the same scenario and random streams) with
    the law ``controller_factory(scenario_i)`` (a callable ``f(t, obs)``, made in the worker).

    Runs go to `processes` worker processes (None: one per core; 0: in this process). Threads
    would not help: the controller holds the GIL at every step. `controller_factory` must be
    picklable (a module-level function). Returns one dict per run: index, status,
    status_message, samples (one value per dispersion) and every summary metric, in index
    order. Dask users: submit ``auvftc.plant._run_one`` on the same tuples.
    """
    from .montecarlo import dispersions_to_list

    sj = scenario_from(scenario).to_json()
    dj = json.dumps(dispersions_to_list(dispersions))
    tasks = []
    for i in range(int(start_index), int(start_index) + int(n_runs)):
        js, samples = _core.monte_carlo_scenario(sj, dj, int(seed), i)
        tasks.append((i, js, list(samples), controller_factory))
    if processes == 0:
        return [_run_one(t) for t in tasks]
    import concurrent.futures as cf
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=processes, mp_context=ctx) as ex:
        return list(ex.map(_run_one, tasks))


__all__ = ["Plant", "PlantState", "VecPlant", "builtin_controller",
           "monte_carlo_with_controller"]
