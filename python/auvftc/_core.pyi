"""Type stubs of ``auvftc._core``, the pyo3 extension built from ``crates/auv_py``.

Scenarios arrive as JSON (built by :class:`auvftc.Scenario`), arrays as numpy arrays;
results leave as dicts of numpy arrays (``dict[str, Any]``). Every core error is raised as
one of the exception classes below; a Rust panic as :class:`InternalError`.
"""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class ParameterError(ValueError):
    """A parameter failed validation; the message names it, its value and what is expected."""

class ScenarioError(ValueError):
    """A scenario could not be read (syntax or type error at the named field)."""

class SingularityError(ArithmeticError):
    """The Euler-angle kinematics is singular (pitch at ±90°)."""

class UnsupportedError(NotImplementedError):
    """A combination the core does not provide."""

class InternalError(RuntimeError):
    """A bug in auvftc's core (a Rust panic), reported instead of aborting."""

MONTE_CARLO_STATUS_NAMES: Tuple[str, ...]
"""Names of the codes of ``monte_carlo(...)["status"]``."""

MONTE_CARLO_DIVERGED_KIND_NAMES: Tuple[str, ...]
"""Names of the codes of ``monte_carlo(...)["diverged_kind"]``: none, numerical, physical."""

SUMMARY_METRICS: Tuple[Tuple[str, str], ...]
"""The summary's metrics as (name, kind), kind "scalar", "count", "bool" or "per_dof"."""

def simulate(
    scenario_json: str, log: bool = True, log_every: int = 1
) -> Tuple[Dict[str, Any], Optional[Dict[str, np.ndarray]]]:
    """Run one closed-loop scenario: (summary, log or None), the log keeping one row in
    ``log_every``. MemoryError (bytes needed) if the log cannot fit. Ctrl-C raises
    KeyboardInterrupt."""

def validate_scenario(scenario_json: str) -> Tuple[int, int]:
    """(n_dof, n_thrusters); raise if the scenario is invalid."""

def sensing_warnings(scenario_json: str) -> List[str]:
    """Sentences about sensor settings that leave a sensor silent (a DVL that never locks)."""

def open_loop(config_json: str, u_cmd: npt.ArrayLike) -> Dict[str, Any]:
    """The plant alone under a (steps, thrusters) thrust-command sequence: dict of arrays,
    with ``x_final`` and ``status``."""

def plant_derivative(
    vehicle_json: str,
    eta: npt.ArrayLike,
    nu: npt.ArrayLike,
    tau: npt.ArrayLike,
    vc_earth: npt.ArrayLike,
) -> np.ndarray:
    """xdot (2n,) of the plant at (eta, nu) under tau and the NED current vc_earth (3,)."""

def replay_controller(
    scenario_json: str,
    t: npt.ArrayLike,
    eta: npt.ArrayLike,
    nu: npt.ArrayLike,
    u_prev: npt.ArrayLike,
) -> Dict[str, np.ndarray]:
    """The scenario's controller fed recorded measurements from its initial state."""

def spanned_dofs(b: Sequence[Sequence[float]]) -> List[str]: ...
def presets_json() -> str:
    """The core's presets (vehicles, thrusters, controller settings) as JSON."""

def monte_carlo(
    scenario_json: str,
    dispersions_json: str,
    n_runs: int,
    seed: int,
    threads: Optional[int] = None,
    start_index: int = 0,
    progress: Optional[Callable[[int, int], Any]] = None,
    log_indices: Optional[Sequence[int]] = None,
    log_every: int = 1,
) -> Dict[str, Any]:
    """Runs ``start_index .. start_index + n_runs`` of the study seeded ``seed``: dict of
    arrays, one row per run (index, status, diverged_t, diverged_kind, every summary metric,
    samples, paths, messages, logs, n_dof, metrics, ...)."""

def monte_carlo_scenario(
    scenario_json: str, dispersions_json: str, seed: int, index: int
) -> Tuple[str, List[float]]:
    """The perturbed scenario (JSON) of run ``index`` and the values sampled for it."""

def monte_carlo_run_seed(seed: int, index: int) -> int:
    """The scenario seed (current, noise) of run ``index``."""

def _panic_for_test() -> None:
    """Panics inside the core's guard: raises :class:`InternalError`."""

# ---- bring your own controller (docs/your-controller.md) ------------------------------------

class PlantCheckpoint:
    """A saved plant session (every internal state); restore with ``set_state``."""

    @property
    def t(self) -> float: ...

class PlantSession:
    """The scenario's plant (controller ignored), stepped one control interval per ``step``.
    The flat state's ``columns``: t, eta, nu, eta_meas, eta_d, eta_r, tau, u_applied, K,
    current, eta_hat, nu_hat."""

    def __init__(self, scenario_json: str) -> None: ...
    @property
    def dims(self) -> Tuple[int, int]: ...
    @property
    def columns(self) -> List[Tuple[str, int]]: ...
    @property
    def dt(self) -> float: ...
    @property
    def status(self) -> Dict[str, Any]: ...
    def reset(self, seed: int) -> np.ndarray: ...
    def state(self) -> np.ndarray: ...
    def step(self, u_cmd: npt.ArrayLike) -> Tuple[np.ndarray, bool]: ...
    def step_n(self, u_block: npt.ArrayLike) -> np.ndarray: ...
    def get_state(self) -> PlantCheckpoint: ...
    def set_state(self, checkpoint: PlantCheckpoint) -> None: ...

class VecPlantSession:
    """One plant per scenario (same dimensions), stepped together in one call."""

    def __init__(self, scenario_jsons: List[str]) -> None: ...
    def __len__(self) -> int: ...
    @property
    def dims(self) -> Tuple[int, int]: ...
    @property
    def columns(self) -> List[Tuple[str, int]]: ...
    def reset(self, i: int, seed: int, scenario_json: Optional[str] = None) -> np.ndarray: ...
    def step(self, u: npt.ArrayLike) -> Tuple[np.ndarray, np.ndarray]: ...
    def step_obs(
        self,
        actions: npt.ArrayLike,
        u_mid: Sequence[float],
        u_half: Sequence[float],
        u_scale: Sequence[float],
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def observe(self, i: int, u_scale: Sequence[float]) -> np.ndarray: ...
    def states(self) -> np.ndarray: ...
    def status(self, i: int) -> Dict[str, Any]: ...

class Observation:
    """What a controller receives at one step (all arrays float64 unless noted)."""

    def __init__(
        self,
        t: float,
        eta: Sequence[float],
        nu: Sequence[float],
        eta_d: Sequence[float],
        u_prev: Sequence[float],
        eta_d_dot: Optional[Sequence[float]] = None,
        eta_d_ddot: Optional[Sequence[float]] = None,
        effectiveness: Optional[Sequence[float]] = None,
        stuck: Optional[Sequence[bool]] = None,
        stuck_thrust: Optional[Sequence[float]] = None,
    ) -> None: ...
    t: float
    eta: np.ndarray
    nu: np.ndarray
    eta_d: np.ndarray
    eta_d_dot: np.ndarray
    eta_d_ddot: np.ndarray
    e: np.ndarray
    u_prev: np.ndarray
    effectiveness: np.ndarray
    stuck: np.ndarray
    stuck_thrust: np.ndarray

class ControlStep:
    """A built-in law's whole output for one step."""

    u: np.ndarray
    u_star: np.ndarray
    tau: np.ndarray
    z1: np.ndarray
    z2: np.ndarray
    eta_r: np.ndarray
    rho_hat: np.ndarray

class BuiltinController:
    """The scenario's own law and allocator, stepped from Python."""

    def __init__(self, scenario_json: str) -> None: ...
    def step(self, obs: Observation) -> ControlStep: ...
    def __call__(self, t: float, obs: Observation) -> ControlStep: ...
    def reset(self) -> None: ...

def simulate_with_controller(
    scenario_json: str, controller: Callable[[float, Observation], Any], log: bool = True
) -> Tuple[Dict[str, Any], Optional[Dict[str, np.ndarray]]]:
    """The closed loop with ``controller(t, obs)`` as its law: (summary, log or None)."""

def _simulate_example_controller(
    scenario_json: str, log: bool = True, omega: float = 1.5, zeta: float = 1.0
) -> Tuple[Dict[str, Any], Optional[Dict[str, np.ndarray]]]:
    """The scenario with the core's Rust example controller (ExamplePd)."""

def _monte_carlo_example_controller(
    scenario_json: str,
    dispersions_json: str,
    n_runs: int,
    seed: int,
    threads: Optional[int] = None,
    omega: float = 1.5,
    zeta: float = 1.0,
) -> Dict[str, Any]:
    """A Monte Carlo batch with every run's law the Rust example controller."""
