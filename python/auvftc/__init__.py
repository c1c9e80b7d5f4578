"""auvftc: fault-tolerant control and simulation of autonomous underwater vehicles.

A Rust core (6-DOF Fossen plant, thruster faults and saturation, Gauss-Markov current, the
backstepping adaptive region-tracking fault-tolerant controller of the paper and comparison
controllers) with a thin Python face: scenarios, fault models, results, plots, reports.

Conventions: eta = [x, y, z, phi, theta, psi] in the earth frame (NED, m; ZYX Euler angles,
rad), nu = [u, v, w, p, q, r] in the body frame (m/s, rad/s), thrust in N, time in s.
Thrusters are numbered from 0 (``scenario.with_fault(4, ...)``, "thruster 4" in plots and
the command line).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence, Union

from . import _core
from . import named as named  # installs the scenario names (`base = "..."`, bare names)
from ._core import InternalError, ParameterError, ScenarioError, SingularityError, UnsupportedError
from .faults import (
    ConstantLoss,
    Eq26,
    Eq27,
    FaultProfile,
    Intermittent,
    NoFault,
    Stuck,
    TotalFailure,
)
from .paper import PAPER_MAX_ABS_Z1, PAPER_SCENARIOS, paper_scenario
from .plant import Plant, VecPlant, builtin_controller, monte_carlo_with_controller
from .results import OpenLoopResult, Result, Status, simulate, simulate_open_loop
from .scenario import (
    Allocation,
    AttitudeLimits,
    Backstepping,
    ComputedTorque,
    Constant,
    Current,
    Ellipse,
    FaultEstimation,
    FeasibilityWarning,
    FigureEight,
    Fossen6Vehicle,
    Guidance,
    MetricWarning,
    RegionPotential,
    Sampled,
    Scenario,
    Thrusters,
    Waypoints,
    YawExp,
    YawTwoStep,
    YawVehicle,
)
from .sensors import Bias, Dropout, Frozen, Outliers, SensorFaultProfile, Sensors, SensorWarning

if TYPE_CHECKING:  # pragma: no cover
    from .montecarlo import Dispersion

__version__ = _core.__version__



def plot(result: Result, out: Union[str, Path, None] = None, prefix: Union[str, None] = None,
         kinds: Union[str, Sequence[str], None] = None,
         pyplot: Union[bool, None] = None) -> list:
    """Plot a result like the paper's figures: with `out` write PNGs there and return their
    paths, else return the Figures (made by pyplot when it is imported, or with
    ``pyplot=True``, so ``plt.show()`` shows them). kinds: None (the paper's four), "all"
    (adds state, error, current) or a list. See ``auvftc.plots.plot_result``."""
    from .plots import plot_result

    return plot_result(result, out=out, prefix=prefix, kinds=kinds, pyplot=pyplot)


def monte_carlo(scenario: Union[Scenario, str, Path, dict],
                dispersions: Union[Iterable[Dispersion], None] = None,
                n_runs: int = 100, seed: int = 0, threads: Union[int, None] = None,
                client: Any = None,
                progress: Union[bool, Callable[[int, int], None]] = True,
                as_dataframe: bool = False, chunk_size: Union[int, None] = None,
                log_indices: Union[Sequence[int], None] = None, log_every: int = 1,
                store: Union[str, Path, None] = None, load: bool = True) -> Any:
    """Monte Carlo study: `n_runs` runs of `scenario` under `dispersions`
    (``auvftc.montecarlo.Uniform``/``Normal``/``Choice``), seeded `seed`; `store` a folder
    that keeps every finished shard (a rerun resumes). See ``auvftc.montecarlo.monte_carlo``
    for every argument."""
    from .montecarlo import monte_carlo as _mc

    return _mc(scenario, dispersions, n_runs=n_runs, seed=seed, threads=threads,
               client=client, progress=progress, as_dataframe=as_dataframe,
               chunk_size=chunk_size, log_indices=log_indices, log_every=log_every,
               store=store, load=load)


__all__ = [
    "Allocation", "AttitudeLimits", "FaultEstimation", "Guidance",
    "Backstepping", "ComputedTorque", "Constant", "ConstantLoss", "Current", "Ellipse", "Eq26",
    "Eq27", "FaultProfile", "FigureEight", "Fossen6Vehicle", "Intermittent", "InternalError",
    "MetricWarning", "FeasibilityWarning",
    "NoFault", "OpenLoopResult", "PAPER_MAX_ABS_Z1", "PAPER_SCENARIOS", "ParameterError",
    "RegionPotential",
    "Result", "Sampled", "Status", "Scenario", "ScenarioError", "SingularityError", "Stuck",
    "Thrusters",
    "TotalFailure", "UnsupportedError", "Waypoints", "YawExp", "YawTwoStep", "YawVehicle",
    "monte_carlo",
    "paper_scenario", "plot", "simulate", "simulate_open_loop",
    "Plant", "VecPlant", "builtin_controller", "monte_carlo_with_controller",
    "Sensors", "SensorWarning", "SensorFaultProfile", "Dropout", "Frozen", "Bias", "Outliers",
]
