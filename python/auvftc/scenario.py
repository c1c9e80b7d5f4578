"""Scenario definitions: vehicles, thrusters, fault models, current, controllers, trajectories.

Every class is a frozen dataclass that serialises to the JSON the Rust core reads
(``to_dict``), so a scenario is data: build one in a few lines of Python, change a field with
``scenario.replace(...)`` (or ``dataclasses.replace``), or read one from a TOML file.

Conventions: eta = [x, y, z, phi, theta, psi] (earth frame, NED, metres; ZYX Euler angles,
radians); nu = [u, v, w, p, q, r] (body frame, m/s and rad/s); thrust in newtons.
Default values (ODIN-like vehicle, the paper's gains, current and trajectories) are read from the
Rust core's presets, where they are defined once.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

from . import _core
from .faults import FaultProfile, NoFault, as_profile, checked_init, did_you_mean, fault_from_dict
from .sensors import Sensors, as_sensors, sensor_fault

Vec = Tuple[float, ...]


class MetricWarning(UserWarning):
    """A setting leaves a metric empty or meaningless (e.g. t_final <= t_transient)."""


class FeasibilityWarning(UserWarning):
    """The thrusters cannot produce what the scenario needs (e.g. hold the net weight)."""


def warn_metrics(scenario: Scenario, stacklevel: int = 3) -> None:
    """Emit every ``scenario.metric_warnings()`` as a MetricWarning and every
    ``scenario.feasibility_warnings()`` as a FeasibilityWarning."""
    import warnings

    for msg in scenario.metric_warnings():
        warnings.warn(f"{scenario.name}: {msg}", MetricWarning, stacklevel=stacklevel)
    for msg in scenario.feasibility_warnings():
        warnings.warn(f"{scenario.name}: {msg}", FeasibilityWarning, stacklevel=stacklevel)


@cache
def presets() -> Dict[str, Any]:
    """The core's presets: vehicles, thruster sets, the paper's controller settings, current,
    the paper's trajectories."""
    return json.loads(_core.presets_json())


def _tup(x: Any) -> Any:
    """Lists (nested) to tuples, so that frozen dataclasses hold hashable values."""
    if isinstance(x, (list, tuple)):
        return tuple(_tup(v) for v in x)
    if hasattr(x, "tolist"):
        return _tup(x.tolist())
    return x


def _lists(x: Any) -> Any:
    if isinstance(x, (list, tuple)):
        return [_lists(v) for v in x]
    if hasattr(x, "tolist"):
        return x.tolist()
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return x.to_dict()  # type: ignore[union-attr]
    return x


class _Data:
    """Common behaviour: to_dict with the core's ``kind`` tag, replace()."""

    KIND: str = ""

    def to_dict(self) -> Dict[str, Any]:
        d: Dict[str, Any] = {"kind": self.KIND} if self.KIND else {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            d[f.name] = _lists(getattr(self, f.name))
        return d

    def replace(self, **changes: Any) -> Any:
        """A copy with `changes` applied (lists are stored as tuples). An unknown field raises
        ScenarioError with the accepted ones."""
        names = [f.name for f in dataclasses.fields(self)]  # type: ignore[arg-type]
        unknown = [k for k in changes if k not in names]
        if unknown:
            raise _core.ScenarioError(
                f"unknown field `{type(self).__name__}.{unknown[0]}` in replace(): expected "
                f"some of {names}{did_you_mean(unknown[0], names)}")
        return dataclasses.replace(self, **{k: _tup(v) for k, v in changes.items()})  # type: ignore[type-var]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            object.__setattr__(self, f.name, _tup(getattr(self, f.name)))


# ----------------------------------------------------------------------------------------------
# Vehicles


def _odin(key: str) -> Any:
    return _tup(presets()["vehicles"]["odin"][key])


def _beaver(key: str) -> Any:
    return presets()["vehicles"]["beaver2"][key]


@checked_init
@dataclass(frozen=True)
class Fossen6Vehicle(_Data):
    """6-DOF vehicle in Fossen's form (Eq. 1). Defaults: the ODIN-like sphere of docs/model.md.

    mass (kg); r_g, r_b (m, body frame, w.r.t. the origin CO); inertia I_o about CO (kg m^2,
    3x3); added_mass M_A (6x6); d_lin, d_quad (D(nu_r) = diag(d_lin + d_quad |nu_r|));
    weight W and buoyancy B (N).
    """

    KIND = "fossen6"
    mass: float = field(default_factory=lambda: _odin("mass"))
    r_g: Vec = field(default_factory=lambda: _odin("r_g"))
    r_b: Vec = field(default_factory=lambda: _odin("r_b"))
    inertia: Tuple[Vec, ...] = field(default_factory=lambda: _odin("inertia"))
    added_mass: Tuple[Vec, ...] = field(default_factory=lambda: _odin("added_mass"))
    d_lin: Vec = field(default_factory=lambda: _odin("d_lin"))
    d_quad: Vec = field(default_factory=lambda: _odin("d_quad"))
    weight: float = field(default_factory=lambda: _odin("weight"))
    buoyancy: float = field(default_factory=lambda: _odin("buoyancy"))

    n_dof = 6

    @classmethod
    def odin(cls) -> Fossen6Vehicle:
        """The ODIN-like preset (m = 125 kg sphere of radius 0.31 m, B = W + 10 N)."""
        return cls()

    def scaled(self, factor: float) -> Fossen6Vehicle:
        """Every inertial, damping and restoring parameter multiplied by `factor`."""
        f = float(factor)
        return self.replace(
            mass=self.mass * f,
            inertia=[[x * f for x in r] for r in self.inertia],
            added_mass=[[x * f for x in r] for r in self.added_mass],
            d_lin=[x * f for x in self.d_lin],
            d_quad=[x * f for x in self.d_quad],
            weight=self.weight * f,
            buoyancy=self.buoyancy * f,
        )


@checked_init
@dataclass(frozen=True)
class YawVehicle(_Data):
    """1-DOF yaw model (Eq. 28): M_psi r_dot + D_psi1 r + D_psi2 r|r| + g_psi = T_r.

    Defaults: Beaver 2 (M_psi = 22.0753 kg m^2, D_psi1 = 4.4458, D_psi2 = 15.4308, g_psi = 0.5828).
    """

    KIND = "yaw1"
    inertia: float = field(default_factory=lambda: _beaver("inertia"))
    d_lin: float = field(default_factory=lambda: _beaver("d_lin"))
    d_quad: float = field(default_factory=lambda: _beaver("d_quad"))
    restoring: float = field(default_factory=lambda: _beaver("restoring"))

    n_dof = 1

    @classmethod
    def beaver2(cls) -> YawVehicle:
        """Beaver 2's yaw model as identified by Zhang et al. (2015)."""
        return cls()

    def scaled(self, factor: float) -> YawVehicle:
        """Every parameter multiplied by `factor`."""
        f = float(factor)
        return self.replace(
            inertia=self.inertia * f,
            d_lin=self.d_lin * f,
            d_quad=self.d_quad * f,
            restoring=self.restoring * f,
        )


Vehicle = Union[Fossen6Vehicle, YawVehicle]


# ----------------------------------------------------------------------------------------------
# Thrusters


@checked_init
@dataclass(frozen=True)
class ThrusterDynamics(_Data):
    """Dynamics between a thruster's command and its delivered thrust (docs/vehicles.md).

    kind: "none" (delivered = command after saturation; the paper's), "first_order" (lag
    tau u_d' + u_d = u_c, ``time_constant`` tau in s) or "transfer_function" (num(s)/den(s),
    coefficients highest power first, order 1..3, strictly proper, unit DC gain, stable;
    ``num`` empty: no zeros). The command is clipped to the amplitude limits before the model;
    the model's output then goes through the amplitude and rate saturation, and faults act
    last.
    """

    kind: str = "none"
    time_constant: Optional[float] = None
    den: Vec = ()
    num: Vec = ()

    KINDS = ("none", "first_order", "transfer_function")

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_choice("thrusters.dynamics.kind", self.kind, self.KINDS)

    @classmethod
    def first_order(cls, time_constant: float) -> ThrusterDynamics:
        """A first-order lag of `time_constant` (s)."""
        return cls(kind="first_order", time_constant=float(time_constant))

    def to_dict(self) -> Dict[str, Any]:
        if self.kind == "first_order":
            return {"kind": "first_order", "time_constant": self.time_constant}
        if self.kind == "transfer_function":
            return {"kind": "transfer_function", "den": list(self.den), "num": list(self.num)}
        return {"kind": "none"}


@checked_init
@dataclass(frozen=True)
class Thrusters(_Data):
    """Thruster matrix B (rows: DOF, columns: thrusters; tau = B u) and limits per thruster:
    amplitude u_min..u_max (N) and rate rate_min..rate_max (N/s), Eq. 21; ``dynamics``
    (``ThrusterDynamics``) between command and delivered thrust, none by default."""

    b: Tuple[Vec, ...]
    u_min: Vec
    u_max: Vec
    rate_min: Vec
    rate_max: Vec
    dynamics: Optional[ThrusterDynamics] = None
    #: The DOFs the law and the allocator act on: names from ``auvftc.vehicles.DOF_NAMES``
    #: (surge, sway, heave, roll, pitch, yaw), or ``("auto",)``
    #: for those B spans; empty (default): all, and B must have full row rank. The others are
    #: passive (left to the restoring moments, judged by the attitude limits, not the region).
    controlled_dofs: Tuple[str, ...] = ()
    #: The range of a passive DOF, by name: the largest |e| = |eta - eta_d| it may take from
    #: t_transient on (m for surge, sway, heave; degrees for roll, pitch, yaw) before the run
    #: fails (``summary["passive_exceeded_time"]``). A mapping, stored as sorted (name, range)
    #: pairs; empty (default): no range (roll and pitch keep the attitude limits).
    passive_range: Tuple[Tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "controlled_dofs", tuple(self.controlled_dofs))
        pr = self.passive_range
        if isinstance(pr, dict):
            pr = pr.items()
        try:
            pairs = tuple(sorted((str(k), float(v)) for k, v in pr))
        except (TypeError, ValueError):
            raise _core.ScenarioError(
                f"invalid parameter `thrusters.passive_range` = {self.passive_range!r}: "
                "expected a mapping of DOF names to ranges (m, deg)") from None
        object.__setattr__(self, "passive_range", pairs)
        d = self.dynamics
        if d is None:
            d = ThrusterDynamics()
        elif isinstance(d, dict):
            d = ThrusterDynamics(**d)
        elif isinstance(d, str):
            d = ThrusterDynamics(kind=d)
        if not isinstance(d, ThrusterDynamics):
            raise _core.ParameterError(
                f"invalid parameter `thrusters.dynamics` = {d!r}: expected a ThrusterDynamics, "
                "a kind or a table")
        object.__setattr__(self, "dynamics", d)

    def to_dict(self) -> Dict[str, Any]:
        d = super().to_dict()
        if self.dynamics.kind == "none":
            d.pop("dynamics")
        if not self.controlled_dofs:
            d.pop("controlled_dofs")
        if self.passive_range:
            d["passive_range"] = dict(self.passive_range)
        else:
            d.pop("passive_range")
        return d

    @classmethod
    def preset(cls, name: str) -> Thrusters:
        return cls(**presets()["thrusters"][name])

    @classmethod
    def odin(cls) -> Thrusters:
        """ODIN's 8 thrusters (B as printed in §5.1), +-200 N, +-100 N/s."""
        return cls.preset("odin")

    @classmethod
    def beaver2(cls) -> Thrusters:
        """Beaver 2's two yaw thrusters, B = [-0.74, 0.74], +-30 N; rate +-60 N/s (not given in
        the paper; our assumption)."""
        return cls.preset("beaver2")

    @classmethod
    def symmetric(cls, b: Sequence[Sequence[float]], amplitude: float, rate: float) -> Thrusters:
        """Equal limits +-amplitude (N), +-rate (N/s) on every thruster."""
        m = len(b[0])
        return cls(b=b, u_min=[-amplitude] * m, u_max=[amplitude] * m, rate_min=[-rate] * m,
                   rate_max=[rate] * m)

    @property
    def count(self) -> int:
        return len(self.b[0])

    def with_limits(self, amplitude: float, rate: float) -> Thrusters:
        """The same B (and dynamics) with symmetric limits."""
        return Thrusters.symmetric(self.b, amplitude, rate).replace(dynamics=self.dynamics)


# ----------------------------------------------------------------------------------------------
# Current


def _current(key: str) -> Any:
    return presets()["current"][key]


@checked_init
@dataclass(frozen=True)
class Current(_Data):
    """Gauss-Markov current (Eq. 25): V_c' + mu V_c = w, w ~ N(w_mean, w_var) per control step
    (Euler); sideslip beta_c ~ N(0, beta_var_deg2) deg, attack alpha_c = alpha_ratio beta_c.
    Zero before `onset` (s). noise: how w_var is read, "per_step" (default: the variance of the
    draw made once per control interval T, (m/s^2)^2; intensity w_var T) or "white" (continuous
    white noise of intensity w_var, (m/s^2)^2 s; per-interval variance w_var / T).

    Fields and units: enabled (bool); mu (1/s); w_mean (m/s^2); w_var ((m/s^2)^2, or
    (m/s^2)^2 s for "white"); beta_var_deg2 (deg^2); alpha_ratio (dimensionless,
    alpha_c / beta_c); onset (s); v0 (m/s, the speed V_c at onset). The speed settles near
    w_mean / mu (the paper: -0.5 m/s), logged as ``result.current`` (NED components, m/s)."""

    enabled: bool = field(default_factory=lambda: _current("enabled"))
    mu: float = field(default_factory=lambda: _current("mu"))
    w_mean: float = field(default_factory=lambda: _current("w_mean"))
    w_var: float = field(default_factory=lambda: _current("w_var"))
    beta_var_deg2: float = field(default_factory=lambda: _current("beta_var_deg2"))
    alpha_ratio: float = field(default_factory=lambda: _current("alpha_ratio"))
    onset: float = field(default_factory=lambda: _current("onset"))
    v0: float = field(default_factory=lambda: _current("v0"))
    noise: str = field(default_factory=lambda: _current("noise"))

    @classmethod
    def none(cls) -> Current:
        """No current."""
        return cls(enabled=False)

    @classmethod
    def paper(cls, onset: float = 0.0) -> Current:
        """The paper's current (mu = 3, w ~ N(-1.5, 1), beta ~ N(0, 50 deg^2)) from `onset`."""
        return cls(onset=onset)


def _attitude(key: str) -> Any:
    return presets()["attitude_limits"][key]


@checked_init
@dataclass(frozen=True)
class AttitudeLimits(_Data):
    """The attitude a 6-DOF vehicle may take and still count as upright. Past |roll| >
    `max_roll` or |pitch| > `max_pitch` (deg; roll as the smallest signed angle, so a vehicle
    that turns over crosses it) the vehicle has capsized: with `stop` (the default) the run
    ends with status "capsized", saying when; otherwise it runs on and the summary's
    ``capsize_time`` (s) records when it first happened. Either way a capsized run is never a
    success (``in_region_after``, ``e_in_region_after``, ``*_recovered`` are False), and Monte
    Carlo counts capsizes apart from divergences (``capsize_rate``). The defaults (60°, 60°,
    stop) hold every paper scenario (they stay within 34°); set the vehicle's own range for a
    vehicle that may roll or pitch further by design."""

    max_roll: float = field(default_factory=lambda: _attitude("max_roll"))
    max_pitch: float = field(default_factory=lambda: _attitude("max_pitch"))
    stop: bool = field(default_factory=lambda: _attitude("stop"))


# ----------------------------------------------------------------------------------------------
# Controllers


def _ctrl(name: str, key: str) -> Any:
    return _tup(presets()["controllers"][name][key])


@checked_init
@dataclass(frozen=True)
class Backstepping(_Data):
    """The paper's backstepping adaptive region-tracking FTC (Eq. 15, 19, 20, 22, 24).

    eps1: region of z1 (m, rad); eps2: region of z2 (m/s, rad/s); g1, g2, k, sigma: gains of
    Eq. 15/19 and P (Eq. 3); omega_n (rad/s), xi: reference model (Eq. 9); gamma: diagonals of
    Gamma_0..Gamma_3 (Eq. 20); adjust: desired-trajectory adjustment (Eq. 24);
    fault_compensation: "applied_bound" (default: the documented fix, docs/divergence.md),
    "literal" (Eq. 19c/20d as printed; diverges on several paper runs at T = 0.01 s with the
    per-step current reading, depending on T and Eq. 24: docs/divergence.md) or "off"; rho3_max,
    rho3_leak: bound and leakage (1/s) of rho_hat_3 for "applied_bound". Defaults: the paper's
    ODIN values (§5.1).
    """

    KIND = "backstepping"
    eps1: Vec = field(default_factory=lambda: _ctrl("backstepping_odin", "eps1"))
    eps2: Vec = field(default_factory=lambda: _ctrl("backstepping_odin", "eps2"))
    g1: float = field(default_factory=lambda: _ctrl("backstepping_odin", "g1"))
    g2: float = field(default_factory=lambda: _ctrl("backstepping_odin", "g2"))
    k: float = field(default_factory=lambda: _ctrl("backstepping_odin", "k"))
    sigma: Vec = field(default_factory=lambda: _ctrl("backstepping_odin", "sigma"))
    omega_n: float = field(default_factory=lambda: _ctrl("backstepping_odin", "omega_n"))
    xi: float = field(default_factory=lambda: _ctrl("backstepping_odin", "xi"))
    gamma: Tuple[Vec, ...] = field(default_factory=lambda: _ctrl("backstepping_odin", "gamma"))
    adjust: bool = True
    fault_compensation: str = field(
        default_factory=lambda: _ctrl("backstepping_odin", "fault_compensation"))
    rho3_max: float = field(default_factory=lambda: _ctrl("backstepping_odin", "rho3_max"))
    rho3_leak: float = field(default_factory=lambda: _ctrl("backstepping_odin", "rho3_leak"))

    @classmethod
    def odin(cls) -> Backstepping:
        """The paper's ODIN gains (§5.1)."""
        return cls()

    @classmethod
    def beaver2(cls) -> Backstepping:
        """The paper's Beaver 2 gains (§5.2): eps1 = 0.1, eps2 = 0.3, c1 = 2, c2 = 5, ..."""
        d = dict(presets()["controllers"]["backstepping_beaver2"])
        d.pop("kind")
        return cls(**d)

    @property
    def region(self) -> Vec:
        return self.eps1


@checked_init
@dataclass(frozen=True)
class RegionPotential(_Data):
    """Region-potential-function controller (Li et al. 2010; Ismail et al. 2014), §5.1.3.

    eps: region (m, rad); kp, kv: K_p, K_v diagonals; ld: L_d diagonal (13 regressor
    parameters); power: N of the potential; a: gain of eta_r_dot = eta_d_dot - a dXi.
    Defaults: the paper's gains.
    """

    KIND = "rpf"
    eps: Vec = field(default_factory=lambda: _ctrl("rpf_odin", "eps"))
    kp: Vec = field(default_factory=lambda: _ctrl("rpf_odin", "kp"))
    kv: Vec = field(default_factory=lambda: _ctrl("rpf_odin", "kv"))
    ld: Vec = field(default_factory=lambda: _ctrl("rpf_odin", "ld"))
    power: int = field(default_factory=lambda: _ctrl("rpf_odin", "power"))
    a: float = field(default_factory=lambda: _ctrl("rpf_odin", "a"))

    @property
    def region(self) -> Vec:
        return self.eps


@checked_init
@dataclass(frozen=True)
class ComputedTorque(_Data):
    """Precise-tracking baseline: computed torque with PD feedback on the reference model.

    kp (1/s^2), kd (1/s) diagonals; omega_n, xi of the reference model.
    """

    KIND = "computed_torque"
    kp: Vec = field(default_factory=lambda: _ctrl("computed_torque_odin", "kp"))
    kd: Vec = field(default_factory=lambda: _ctrl("computed_torque_odin", "kd"))
    omega_n: float = 3.0
    xi: float = 0.7

    @classmethod
    def for_dof(cls, n: int, omega_c: float = 1.5) -> ComputedTorque:
        """Critically damped error dynamics of bandwidth omega_c (rad/s) on n DOF."""
        return cls(kp=[omega_c**2] * n, kd=[2 * omega_c] * n)

    @property
    def region(self) -> Vec:
        return ()


Controller = Union[Backstepping, RegionPotential, ComputedTorque]


# ----------------------------------------------------------------------------------------------
# Trajectories


def _traj(kind: str, key: str) -> Any:
    return presets()["trajectories"][kind][key]


@checked_init
@dataclass(frozen=True)
class Ellipse(_Data):
    """x_d = a(1 - cos wt), y_d = b sin wt, z_d = z_ratio x_d, angles 0 (§5.1.1)."""

    KIND = "ellipse"
    a: float = field(default_factory=lambda: _traj("ellipse", "a"))
    b: float = field(default_factory=lambda: _traj("ellipse", "b"))
    omega: float = field(default_factory=lambda: _traj("ellipse", "omega"))
    z_ratio: float = field(default_factory=lambda: _traj("ellipse", "z_ratio"))


@checked_init
@dataclass(frozen=True)
class FigureEight(_Data):
    """x_d = a(1 - cos wt), y_d = b sin 2wt, z_d = z_ratio x_d, angles 0 (§5.1.2)."""

    KIND = "eight"
    a: float = field(default_factory=lambda: _traj("eight", "a"))
    b: float = field(default_factory=lambda: _traj("eight", "b"))
    omega: float = field(default_factory=lambda: _traj("eight", "omega"))
    z_ratio: float = field(default_factory=lambda: _traj("eight", "z_ratio"))


@checked_init
@dataclass(frozen=True)
class YawExp(_Data):
    """Eq. 29: psi_d = amplitude (1 - exp(-rate t)) (rad)."""

    KIND = "yaw_exp"
    amplitude: float = field(default_factory=lambda: _traj("yaw_exp", "amplitude"))
    rate: float = field(default_factory=lambda: _traj("yaw_exp", "rate"))


@checked_init
@dataclass(frozen=True)
class YawTwoStep(_Data):
    """Eq. 30: a1 (1 - e^{-rate t}) up to t_switch, then a1 + a2 (1 - e^{-rate (t - t_switch)})."""

    KIND = "yaw_two_step"
    a1: float = field(default_factory=lambda: _traj("yaw_two_step", "a1"))
    a2: float = field(default_factory=lambda: _traj("yaw_two_step", "a2"))
    t_switch: float = field(default_factory=lambda: _traj("yaw_two_step", "t_switch"))
    rate: float = field(default_factory=lambda: _traj("yaw_two_step", "rate"))


@checked_init
@dataclass(frozen=True)
class Constant(_Data):
    """A constant set-point eta_d."""

    KIND = "constant"
    value: Vec = ()


#: How ``Sampled`` joins its samples (``docs/guidance.md``, "Paths from samples and
#: waypoints").
INTERPOLATIONS: Tuple[str, ...] = ("cubic", "linear")


def _real(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _check_times(name: str, t: Any, need: int) -> None:
    """`t`: at least `need` finite, strictly increasing numbers (s)."""
    if not isinstance(t, tuple) or not all(_real(x) for x in t):
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {t!r}: expected a list of times (s)")
    if len(t) < need:
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {list(t)!r}: expected at least {need} times")
    for i, x in enumerate(t):
        if not math.isfinite(x):
            raise _core.ParameterError(
                f"invalid parameter `{name}[{i}]` = {x}: expected a finite time (s)")
        if i and not x > t[i - 1]:
            raise _core.ParameterError(
                f"invalid parameter `{name}[{i}]` = {x}: expected strictly increasing times "
                f"(after {name}[{i - 1}] = {t[i - 1]})")


def _check_rows(name: str, rows: Any, need: int, what: str) -> None:
    """`rows`: at least `need` rows of finite numbers, all of the first row's length."""
    if not isinstance(rows, tuple) or not all(
            isinstance(r, tuple) and all(_real(x) for x in r) for r in rows):
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {rows!r}: expected a list of rows of numbers (one "
            "value per DOF: x, y, z (m), roll, pitch, yaw (rad); or the yaw of a 1-DOF model)")
    if len(rows) < need:
        raise _core.ParameterError(
            f"invalid parameter `{name}`: {len(rows)} {what}: expected at least {need}")
    for i, r in enumerate(rows):
        if len(r) != len(rows[0]):
            raise _core.ParameterError(
                f"invalid parameter `{name}[{i}]` = {list(r)!r}: expected {len(rows[0])} "
                f"values, as in {name}[0]")
        for j, x in enumerate(r):
            if not math.isfinite(x):
                raise _core.ParameterError(
                    f"invalid parameter `{name}[{i}][{j}]` = {x}: expected a finite number")


@checked_init
@dataclass(frozen=True)
class Sampled(_Data):
    """A user's trajectory: rows `values[i]` (one per DOF: m, rad) at strictly increasing
    times `t[i]` (s), at any spacing and phase, held outside [t[0], t[-1]].

    interpolation: "cubic" (default): a C² cubic spline through the samples (not-a-knot ends),
    with analytic velocity and acceleration, angle samples unwrapped first; "linear": straight
    segments, derivatives by central differences (an acceleration pulse at each sample; the
    behaviour before the spline, kept for whoever needs it). Cubic needs at least 2 samples.
    """

    KIND = "sampled"
    t: Vec = ()
    values: Tuple[Vec, ...] = ()
    interpolation: str = "cubic"

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_choice("trajectory.interpolation", self.interpolation, INTERPOLATIONS)
        need = 2 if self.interpolation == "cubic" else 1
        _check_rows("trajectory.values", self.values, 0, "rows")
        _check_times("trajectory.t", self.t, 0)
        if len(self.t) != len(self.values) or len(self.t) < need:
            raise _core.ParameterError(
                f"invalid parameter `trajectory.t` = {len(self.t)} times for "
                f"{len(self.values)} rows of values: expected as many times as rows, at least "
                f"{need}" + (" for the cubic spline (or interpolation='linear')"
                             if need == 2 else ""))
        _check_rows("trajectory.values", self.values, need, "rows")
        _check_times("trajectory.t", self.t, need)


#: The default acceleration of the waypoints' speed profile (m/s^2; the core's
#: ``WAYPOINT_ACCEL``): about ODIN's derived a_max.
WAYPOINT_ACCEL = 0.05


def profile_time(s: float, total: float, speed: float, accel: float) -> float:
    """When a trapezoidal speed profile over a path of length `total` (from rest up to `speed`
    at `accel`, cruise, down to rest at `accel` at the end; a triangle when the path is too
    short to reach `speed`) has covered the distance `s` (s; m, m/s, m/s^2)."""
    ramp = min(speed * speed / (2 * accel), 0.5 * total)
    top = math.sqrt(2 * accel * ramp)
    t_ramp = top / accel
    t_total = 2 * t_ramp + (total - 2 * ramp) / top
    if s <= ramp:
        return math.sqrt(2 * max(s, 0.0) / accel)
    if s <= total - ramp:
        return t_ramp + (s - ramp) / top
    return t_total - math.sqrt(2 * max(total - s, 0.0) / accel)


@checked_init
@dataclass(frozen=True)
class Waypoints(_Data):
    """A user's path through waypoints `points[i]` (one row per waypoint, one value per DOF:
    x, y, z (m), roll, pitch, yaw (rad); a 1-DOF model: the yaw), passed in order by a C²
    cubic spline that starts and stops at rest (zero velocity at the first and the last
    waypoint) and is held at the last one afterwards.

    Give exactly one of `speed`: the cruise speed (m/s; rad/s for a 1-DOF yaw path), the
    waypoints timed along their chord lengths (the distance between the x, y, z of a leg's
    ends) by a trapezoidal speed profile from t = 0: from rest up to `speed` at `accel`
    (m/s^2, default 0.05), cruise, and down to rest at the last waypoint; and `times`: when
    each waypoint is passed (s, strictly increasing). Angles are unwrapped first.
    """

    KIND = "waypoints"
    points: Tuple[Vec, ...] = ()
    speed: Optional[float] = None
    times: Optional[Vec] = None
    accel: float = WAYPOINT_ACCEL

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_rows("trajectory.points", self.points, 2, "waypoints")
        if (self.speed is None) == (self.times is None):
            raise _core.ParameterError(
                f"invalid parameter `trajectory.speed` = {self.speed!r} (times = "
                f"{self.times!r}): expected exactly one of `speed` (m/s) and `times` (s)")
        if self.speed is not None:
            for name, v in (("speed", self.speed), ("accel", self.accel)):
                if not _real(v) or not math.isfinite(v) or v <= 0:
                    raise _core.ParameterError(
                        f"invalid parameter `trajectory.{name}` = {v!r}: expected a number > 0 "
                        f"({'m/s' if name == 'speed' else 'm/s^2'})")
            for i, d in enumerate(self._legs(), start=1):
                if d == 0.0:
                    raise _core.ParameterError(
                        f"invalid parameter `trajectory.points[{i}]` = {list(self.points[i])!r}: "
                        f"expected a position other than points[{i - 1}]'s (a leg of length > "
                        "0), or `times` instead of `speed`")
        else:
            _check_times("trajectory.times", self.times, 2)
            if len(self.times) != len(self.points):  # type: ignore[arg-type]
                raise _core.ParameterError(
                    f"invalid parameter `trajectory.times`: {len(self.times)} times for "  # type: ignore[arg-type]
                    f"{len(self.points)} waypoints: expected one time per waypoint")

    def _legs(self) -> List[float]:
        """Chord length of each leg (m; rad for a 1-DOF yaw path, unwrapped)."""
        out = []
        for a, b in zip(self.points, self.points[1:]):
            if len(a) == 1:
                out.append(abs(math.remainder(b[0] - a[0], 2 * math.pi)))
            else:
                pos = slice(0, 3) if len(a) == 6 else slice(None)
                out.append(math.dist(a[pos], b[pos]))
        return out

    def to_dict(self) -> Dict[str, Any]:
        d = super().to_dict()
        return {k: v for k, v in d.items() if v is not None}

    def leg_times(self) -> Tuple[float, ...]:
        """When each waypoint is passed (s): `times`, or the speed profile's."""
        if self.times is not None:
            return tuple(float(x) for x in self.times)
        s = [0.0]
        for d in self._legs():
            s.append(s[-1] + d)
        return tuple(profile_time(x, s[-1], float(self.speed), float(self.accel))  # type: ignore[arg-type]
                     for x in s)


Trajectory = Union[Ellipse, FigureEight, YawExp, YawTwoStep, Constant, Sampled, Waypoints]

# ----------------------------------------------------------------------------------------------
# The beyond-the-paper pipeline: allocation, fault estimation, guidance


def _pipeline(form: str, key: str) -> Dict[str, Any]:
    return dict(presets()["pipeline"][form][key])


def _tagged(obj: Any, fields: Sequence[str]) -> Dict[str, Any]:
    d: Dict[str, Any] = {"kind": obj.kind}
    for f in fields:
        v = getattr(obj, f)
        if v is not None:
            d[f] = _lists(v)
    return d


@checked_init
@dataclass(frozen=True)
class Allocation(_Data):
    """How the law's body wrench becomes thrust commands (see ``docs/ftc.md``).

    kind: "paper" (B+ with the constraint transfer of Eq. 22 and the adjustment of Eq. 24;
    blind to faults), "pseudo_inverse" (B+ minus the estimated stuck wrench, clipped to the
    thrusters' window), "weighted" (effectiveness-weighted pseudo-inverse, lost thrusters
    removed) or "constrained" (weighted least squares under the amplitude and rate limits,
    active-set method). For "constrained": wrench_weights (per DOF; empty: 1 / the DOF's thrust
    capacity), regularization (weight of the thrust norm, dimensionless), max_iterations.
    ``Allocation()`` is the constrained allocator with the core's default settings.
    """

    kind: str = field(default_factory=lambda: _pipeline("robust", "allocation")["kind"])
    wrench_weights: Vec = ()
    regularization: float = field(
        default_factory=lambda: _pipeline("robust", "allocation")["regularization"])
    max_iterations: int = field(
        default_factory=lambda: _pipeline("robust", "allocation")["max_iterations"])

    KINDS = ("paper", "pseudo_inverse", "weighted", "constrained")

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_choice("allocation.kind", self.kind, self.KINDS)

    @classmethod
    def paper(cls) -> Allocation:
        """The paper's B+ path (every paper scenario)."""
        return cls(kind="paper")

    @classmethod
    def robust(cls) -> Allocation:
        """The recommended constrained allocator."""
        return cls()

    def to_dict(self) -> Dict[str, Any]:
        if self.kind == "constrained":
            return _tagged(self, ("wrench_weights", "regularization", "max_iterations"))
        return {"kind": self.kind}


@checked_init
@dataclass(frozen=True)
class FaultEstimation(_Data):
    """What the allocator knows of the thrusters' faults (see ``docs/ftc.md``).

    kind: "none" (the paper), "oracle" (the simulation's TRUE faults: an upper bound for
    studies, not an estimator), "thruster_feedback" (from each thruster's measured delivered
    thrust, with noise_std (N; default 0.5 % of the thrusters' mean range, 1 N on ODIN's
    200 N) and delay (s); window (s) of the fit; excitation: the probing signal below, default
    0 here) or "motion" (from the
    vehicle's motion alone, the current estimated with the model factor; window (s) of the
    hypotheses' fit, default 1; bias_window (s) of the slow bias, default 20; excitation:
    amplitude of the null-space probing signal as a fraction of the thrust limits, 0..0.5,
    default 0.1: 0.25-0.6 Hz sinusoids that move the thrusters and leave the wrench unchanged,
    each topping up its thruster's load, so that a thruster carrying little shows a failure;
    0 turns it off). None for a setting means the core's default. ``FaultEstimation()`` is
    the recommended "thruster_feedback" (it needs a measurement of each thruster's thrust,
    e.g. from its RPM; "motion" needs none; both keep all 2,000 runs of the ODIN
    single-fault sweep, see ``docs/ftc.md`` and ``docs/vehicles.md`` for RexROV).
    """

    kind: str = field(default_factory=lambda: _pipeline("robust", "fault_estimation")["kind"])
    window: Optional[float] = None
    bias_window: Optional[float] = None
    noise_std: Optional[float] = None
    delay: Optional[float] = None
    excitation: Optional[float] = None

    KINDS = ("none", "oracle", "thruster_feedback", "motion")

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_choice("fault_estimation.kind", self.kind, self.KINDS)
        allowed = {"none": (), "oracle": (),
                   "thruster_feedback": ("window", "noise_std", "delay", "excitation"),
                   "motion": ("window", "bias_window", "excitation")}[self.kind]
        for f in ("window", "bias_window", "noise_std", "delay", "excitation"):
            if getattr(self, f) is not None and f not in allowed:
                raise _core.ParameterError(
                    f"invalid parameter `fault_estimation.{f}` = {getattr(self, f)!r}: "
                    f"expected no {f} for kind {self.kind!r} (it takes {list(allowed)})")

    @classmethod
    def none(cls) -> FaultEstimation:
        """No estimation (the paper)."""
        return cls(kind="none")

    @classmethod
    def oracle(cls) -> FaultEstimation:
        """ORACLE: the true faults. For upper bounds only."""
        return cls(kind="oracle")

    @classmethod
    def robust(cls) -> FaultEstimation:
        """The recommended estimator (thruster feedback)."""
        return cls()

    @classmethod
    def motion(cls) -> FaultEstimation:
        """From the vehicle's motion alone (no thrust measurement)."""
        return cls(kind="motion")

    def to_dict(self) -> Dict[str, Any]:
        return _tagged(self, ("window", "bias_window", "noise_std", "delay", "excitation"))


@checked_init
@dataclass(frozen=True)
class Guidance(_Data):
    """Guidance settings (see ``docs/guidance.md``).

    reference: "paper" (Eq. 9: lags a moving path) or "saturated" (lag-free with feedforward
    of the path's velocity and acceleration, velocity and acceleration limits v_max, a_max per
    DOF, empty: derived from the thrusters and the drag); start: "desired" (the paper:
    eta_R(0) = eta_d(0)) or "measured" (eta_R(0) = eta(0)); wrap_angles: angle errors as
    smallest signed angles; tube: the law sees z1 and z2 through a soft clamp (2 eps .. 3 eps)
    so that it stays in range far from the region; fault_aware_limits: derive the saturated
    reference's v_max, a_max again from the thrusters the allocator believes left whenever
    that set changes (the fault-aware approach, ``docs/guidance.md``; off: the healthy
    thrusters' limits throughout). ``Guidance()`` is the robust form.
    """

    reference: str = field(default_factory=lambda: _pipeline("robust", "guidance")["reference"])
    v_max: Vec = ()
    a_max: Vec = ()
    start: str = field(default_factory=lambda: _pipeline("robust", "guidance")["start"])
    wrap_angles: bool = field(
        default_factory=lambda: _pipeline("robust", "guidance")["wrap_angles"])
    tube: bool = field(default_factory=lambda: _pipeline("robust", "guidance")["tube"])
    fault_aware_limits: bool = field(
        default_factory=lambda: _pipeline("robust", "guidance")["fault_aware_limits"])

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_choice("guidance.reference", self.reference, ("paper", "saturated"))
        _check_choice("guidance.start", self.start, ("desired", "measured"))

    @classmethod
    def paper(cls) -> Guidance:
        """The paper's form: Eq. 9 from eta_d(0) at rest, raw angle errors, no tube."""
        return cls(**{k: v for k, v in _pipeline("paper", "guidance").items()})

    @classmethod
    def robust(cls) -> Guidance:
        """Saturated lag-free reference from the measured state, wrapped angles, the tube."""
        return cls()


def _check_choice(name: str, value: Any, choices: Sequence[str]) -> None:
    if value not in choices:
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {value!r}: expected one of {list(choices)}")


def _pipeline_part(cls: type, value: Any, name: str) -> Any:
    """A pipeline setting from an object, a kind name or a table."""
    if isinstance(value, cls):
        return value
    if isinstance(value, str):
        if cls is Guidance:
            if value not in ("paper", "robust"):
                raise _core.ParameterError(
                    f"invalid parameter `{name}` = {value!r}: expected 'paper', 'robust' or a "
                    "Guidance")
            return getattr(Guidance, value)()
        if cls is Allocation and value == "constrained":
            return Allocation()
        return cls(kind=value)
    if isinstance(value, dict):
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(value) - known
        if unknown:
            raise _core.ScenarioError(
                f"could not read scenario: unknown field(s) {sorted(unknown)} in `{name}`; "
                f"expected some of {sorted(known)}")
        return _construct(cls, value, name)
    raise _core.ParameterError(
        f"invalid parameter `{name}` = {value!r}: expected a {cls.__name__}, a name or a table")


# ----------------------------------------------------------------------------------------------
# Named scenarios
#
# A name (``base = "ellipse-case1"`` in a table, or a bare name given to ``scenario_from``) is
# resolved by a function this module is given: it knows no names itself, so that the modules
# that define named scenarios (``auvftc.paper``) can import it without a cycle.
# ``auvftc.named`` installs the paper's scenarios as the default when the package is imported;
# every reader also takes a ``resolve`` argument that overrides it for one call.

#: Resolves a scenario name to a Scenario (raises ScenarioError for an unknown name).
NameResolver = Callable[[str], "Scenario"]

_default_resolver: Optional[NameResolver] = None


def set_name_resolver(resolve: Optional[NameResolver]) -> Optional[NameResolver]:
    """Install `resolve` as the default resolver of scenario names; return the previous one."""
    global _default_resolver
    previous, _default_resolver = _default_resolver, resolve
    return previous


def resolve_name(name: str, resolve: Optional[NameResolver] = None) -> Scenario:
    """The Scenario called `name`, by `resolve` or the installed default resolver."""
    fn = resolve if resolve is not None else _default_resolver
    if fn is None:
        raise _core.ScenarioError(
            f"could not read scenario: no resolver of scenario names for {name!r} "
            "(import auvftc, or pass `resolve`)")
    return fn(str(name))


# ----------------------------------------------------------------------------------------------
# Scenario


@checked_init
@dataclass(frozen=True)
class Scenario(_Data):
    """A closed-loop scenario.

    vehicle: the true plant; thrusters: B and limits; controller: its settings; trajectory:
    eta_d(t); eta0, nu0: initial state; faults: one profile per thruster (empty: healthy);
    current; dt: control interval T (s); t_final (s); substeps: RK4 steps per T; uncertainty:
    nominal model = uncertainty x true model; seed: random streams (current, noise);
    eta_noise_std: measurement noise on eta (per DOF); region: region for the metrics (empty:
    the controller's eps1/eps); t_transient: the metrics count from this time (s).

    The pipeline beyond the paper: allocation (``Allocation``), fault_estimation
    (``FaultEstimation``) and guidance (``Guidance``), each also given as a name
    (``sc.replace(allocation="constrained", fault_estimation="motion")``);
    recovery_window (s): the ``*_recovered`` metrics hold from the first fault onset + this.
    attitude_limits (``AttitudeLimits``): the roll and pitch range (deg) past which the
    vehicle has capsized (default ±60°, the run stops "capsized").
    A scenario you build gets the recommended, safe pipeline by default (``Allocation()``:
    constrained; ``FaultEstimation()``: thruster feedback; ``Guidance()``: robust), the same as
    ``scenario.robust()``; the paper's named scenarios (and TOML files whose ``base`` is one)
    keep the paper's form (``scenario.paper_form()``). ``docs/ftc.md`` and
    ``docs/guidance.md`` give the measured success rates.
    """

    name: str
    vehicle: Vehicle
    thrusters: Thrusters
    controller: Controller
    trajectory: Trajectory
    eta0: Vec
    nu0: Vec = ()
    faults: Tuple[FaultProfile, ...] = ()
    current: Current = field(default_factory=Current.none)
    dt: float = 0.01
    t_final: float = 100.0
    substeps: int = 1
    uncertainty: float = 0.7
    seed: int = 0
    eta_noise_std: Vec = ()
    region: Vec = ()
    t_transient: float = 10.0
    allocation: Allocation = field(default_factory=Allocation.robust)
    fault_estimation: FaultEstimation = field(default_factory=FaultEstimation.robust)
    guidance: Guidance = field(default_factory=Guidance.robust)
    recovery_window: float = 15.0
    sensors: Sensors = field(default_factory=Sensors.perfect)
    sensor_faults: Tuple[Dict[str, Any], ...] = ()
    attitude_limits: AttitudeLimits = field(default_factory=AttitudeLimits)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensors", as_sensors(self.sensors))
        if isinstance(self.attitude_limits, dict):
            object.__setattr__(self, "attitude_limits", _construct(
                AttitudeLimits, self.attitude_limits, "attitude_limits"))
        elif not isinstance(self.attitude_limits, AttitudeLimits):
            raise _core.ParameterError(
                f"invalid parameter `attitude_limits` = {self.attitude_limits!r}: expected an "
                "AttitudeLimits (e.g. auvftc.AttitudeLimits(max_roll=45.0)) or a table "
                "[attitude_limits] with some of max_roll, max_pitch (deg), stop")
        if not isinstance(self.sensor_faults, (list, tuple)):
            raise _core.ParameterError(
                f"invalid parameter `sensor_faults` = {self.sensor_faults!r}: expected a list "
                "of sensor faults (in TOML: [[sensor_faults]] tables with a `sensor`)")
        object.__setattr__(self, "sensor_faults", tuple(
            sensor_fault(d.get("sensor") if isinstance(d, dict) else None, d,
                         f"sensor_faults[{i}]")
            for i, d in enumerate(self.sensor_faults)))
        for f in ("eta0", "nu0", "eta_noise_std", "region", "faults"):
            object.__setattr__(self, f, _tup(getattr(self, f)))
        if not isinstance(self.faults, tuple):
            raise _core.ParameterError(
                f"invalid parameter `faults` = {self.faults!r}: expected a list of fault "
                "profiles, one per thruster (in TOML: [[faults]] tables)")
        object.__setattr__(self, "faults", tuple(
            as_profile(p, f"faults[{i}]") for i, p in enumerate(self.faults)))
        for f, table in (("vehicle", _VEHICLES), ("controller", _CONTROLLERS),
                         ("trajectory", _TRAJECTORIES)):
            v = getattr(self, f)
            if isinstance(v, dict):
                object.__setattr__(self, f, _build(v, table, f))
            elif not isinstance(v, tuple(table.values())):
                raise _core.ParameterError(
                    f"invalid parameter `{f}` = {v!r}: expected one of "
                    f"{[c.__name__ for c in table.values()]} (or a table with a `kind`)")
        if isinstance(self.thrusters, dict):
            object.__setattr__(self, "thrusters", _thrusters_from(self.thrusters))
        elif not isinstance(self.thrusters, Thrusters):
            raise _core.ParameterError(
                f"invalid parameter `thrusters` = {self.thrusters!r}: expected a Thrusters "
                "(e.g. auvftc.Thrusters.odin())")
        if isinstance(self.current, dict):
            object.__setattr__(self, "current", _construct(Current, self.current, "current"))
        elif not isinstance(self.current, Current):
            raise _core.ParameterError(
                f"invalid parameter `current` = {self.current!r}: expected a Current "
                "(e.g. auvftc.Current.paper())")
        for f, cls in (("allocation", Allocation), ("fault_estimation", FaultEstimation),
                       ("guidance", Guidance)):
            object.__setattr__(self, f, _pipeline_part(cls, getattr(self, f), f))
        _check_type("name", self.name, (str,), "a string")
        _check_type("seed", self.seed, (numbers.Integral,), "an integer >= 0")
        _check_type("substeps", self.substeps, (numbers.Integral,), "an integer")
        for f in ("dt", "t_final", "uncertainty", "t_transient", "recovery_window"):
            _check_type(f, getattr(self, f), (numbers.Real,), "a number")
        for f in ("eta0", "nu0", "eta_noise_std", "region"):
            v = getattr(self, f)
            if not isinstance(v, tuple) or not all(
                    isinstance(x, numbers.Real) and not isinstance(x, bool) for x in v):
                raise _core.ParameterError(
                    f"invalid parameter `{f}` = {v!r}: expected a list of numbers")
        if self.seed < 0:
            raise _core.ParameterError(
                f"invalid parameter `seed` = {self.seed}: expected an integer >= 0")

    @property
    def n_dof(self) -> int:
        return int(self.vehicle.n_dof)

    @property
    def n_thrusters(self) -> int:
        return self.thrusters.count

    @property
    def metric_region(self) -> Vec:
        """The region the metrics use."""
        return self.region or self.controller.region

    def robust(self, fault_estimation: Union[FaultEstimation, str, None] = None) -> Scenario:
        """A copy with the recommended beyond-the-paper pipeline: constrained allocation,
        fault estimation from thruster feedback (or `fault_estimation`, e.g. "motion") and
        robust guidance (saturated lag-free reference from the measured state, wrapped angles,
        the tube). ``docs/ftc.md`` and ``docs/guidance.md`` give what it achieves."""
        return self.replace(allocation=Allocation.robust(),
                            fault_estimation=(fault_estimation if fault_estimation is not None
                                              else FaultEstimation.robust()),
                            guidance=Guidance.robust())

    def paper_form(self) -> Scenario:
        """A copy with the paper's pipeline: B+ allocation, no estimation, Eq. 9 guidance."""
        return self.replace(allocation=Allocation.paper(), fault_estimation=FaultEstimation.none(),
                            guidance=Guidance.paper())

    def with_sensors(self, sensors: Union[Sensors, str, Dict[str, Any]]) -> Scenario:
        """A copy sensing with `sensors`: "perfect", a kit name (``auvftc.sensors.kit_names()``),
        a table or an ``auvftc.Sensors``. With a kit, every stage after navigation reads the
        filter's estimate; the metrics stay on the true state."""
        return self.replace(sensors=as_sensors(sensors))

    def with_sensor_fault(self, sensor: str, profile: Any) -> Scenario:
        """A copy with the sensor fault `profile` (``auvftc.Dropout``, ``Frozen``, ``Bias``,
        ``Outliers``, or its table) on `sensor` (one of ``auvftc.sensors.SENSORS``)."""
        d = sensor_fault(sensor, profile, f"sensor_faults[{len(self.sensor_faults)}]")
        return self.replace(sensor_faults=self.sensor_faults + (d,))

    def with_fault(self, thruster: int, profile: FaultProfile) -> Scenario:
        """A copy with `profile` (an instance, e.g. ``auvftc.Stuck(onset=30.0, value=0.0)``,
        or its table) on thruster `thruster` (0-based index, as everywhere in auvftc)."""
        m = self.n_thrusters
        if isinstance(thruster, bool) or not isinstance(thruster, numbers.Integral) \
                or not 0 <= thruster < m:
            raise _core.ParameterError(
                f"invalid parameter `thruster` = {thruster!r}: expected an index in 0..{m - 1}")
        profile = as_profile(profile, f"faults[{thruster}]")
        faults = list(self.faults) or [NoFault()] * m
        faults[thruster] = profile
        return self.replace(faults=tuple(faults))

    def __repr__(self) -> str:
        faults = [f"{i}: {p.describe()}" for i, p in enumerate(self.faults)
                  if not isinstance(p, NoFault)]
        cur = (f"current from {self.current.onset:g} s" if self.current.enabled
               else "no current")
        return (f"Scenario({self.name!r}, {type(self.vehicle).__name__}, "
                f"{self.n_thrusters} thrusters, {type(self.controller).__name__}, "
                f"{type(self.trajectory).__name__}, t_final={self.t_final:g} s, "
                f"dt={self.dt:g} s, faults=[{'; '.join(faults)}], {cur}, "
                f"allocation={self.allocation.kind!r}, sensors={self.sensors!r})")

    def full_repr(self) -> str:
        """Every field, as the dataclass would show it (``repr`` is the short form)."""
        inner = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in dataclasses.fields(self))
        return f"Scenario({inner})"

    def feasibility_warnings(self) -> List[str]:
        """What the thrusters cannot produce, as sentences (``simulate`` and ``monte_carlo``
        emit them as ``FeasibilityWarning``): a 6-DOF vehicle whose vertical thrust, every
        thruster at its limit, cannot hold its net weight W - B at rest, or an ellipse or
        figure of eight that needs more force than that to be followed."""
        import numpy as np

        v = self.vehicle
        if self.n_dof != 6 or not hasattr(v, "weight"):
            return []
        net = float(v.weight) - float(v.buoyancy)  # N, > 0: it sinks
        bz = np.asarray(self.thrusters.b, dtype=float)[2]
        lo, hi = np.asarray(self.thrusters.u_min, float), np.asarray(self.thrusters.u_max, float)
        up = -float(np.minimum(bz * lo, bz * hi).sum())  # N, the most thrust upwards (-z)
        down = float(np.maximum(bz * lo, bz * hi).sum())
        out: List[str] = []
        if net > up:
            out.append(
                f"the vehicle cannot hold its net weight: W - B = {net:.4g} N downwards, and "
                f"its thrusters give at most {up:.4g} N upwards (every one at its limit): it "
                "will sink; check the weight, buoyancy and thruster limits")
        elif -net > down:
            out.append(
                f"the vehicle cannot hold its net buoyancy: B - W = {-net:.4g} N upwards, and "
                f"its thrusters give at most {down:.4g} N downwards (every one at its limit): "
                "it will surface; check the weight, buoyancy and thruster limits")
        if not out:
            b = np.asarray(self.thrusters.b, dtype=float)
            out.extend(self._path_demand_warnings(net, b, lo, hi))
        return out

    def _path_demand_warnings(self, net: float, b: Any, lo: Any, hi: Any) -> List[str]:
        """An ellipse or figure-of-eight whose perfect tracking (zero attitude, no current)
        needs, in surge, sway or heave, more force than every thruster at its limit gives:
        (m + added mass) a + d_lin v + d_quad |v| v (+ the net weight in heave)."""
        import numpy as np

        tr, v = self.trajectory, self.vehicle
        if not isinstance(tr, (Ellipse, FigureEight)) or not tr.omega > 0:
            return []
        w = float(tr.omega)
        k = 2.0 if isinstance(tr, FigureEight) else 1.0
        t = np.linspace(0.0, 2.0 * np.pi / w, 721)
        vel = np.stack([tr.a * w * np.sin(w * t), tr.b * k * w * np.cos(k * w * t),
                        tr.z_ratio * tr.a * w * np.sin(w * t)])
        acc = np.stack([tr.a * w * w * np.cos(w * t), -tr.b * (k * w) ** 2 * np.sin(k * w * t),
                        tr.z_ratio * tr.a * w * w * np.cos(w * t)])
        mass = float(v.mass) + np.diag(np.asarray(v.added_mass, dtype=float))[:3]
        dl = np.asarray(v.d_lin, dtype=float)[:3, None]
        dq = np.asarray(v.d_quad, dtype=float)[:3, None]
        need = mass[:, None] * acc + dl * vel + dq * np.abs(vel) * vel
        need[2] -= net  # heave: the thrust also holds the net weight (down is +z)
        most = np.maximum(b * lo, b * hi).sum(axis=1)[:3]
        least = np.minimum(b * lo, b * hi).sum(axis=1)[:3]
        out: List[str] = []
        for i, dof in enumerate(("surge (x)", "sway (y)", "heave (z)")):
            worst = float(need[i].max()) if need[i].max() > most[i] else (
                float(need[i].min()) if need[i].min() < least[i] else None)
            if worst is not None:
                cap = most[i] if worst > 0 else least[i]
                out.append(
                    f"the path needs up to {abs(worst):.4g} N in {dof} (tracked perfectly, no "
                    f"current), and the thrusters give at most {abs(cap):.4g} N that way: it "
                    "cannot be followed; slow the trajectory (omega) or shrink it")
        return out

    def metric_warnings(self) -> List[str]:
        """Settings that leave a metric empty or meaningless, as sentences (``simulate`` and
        ``monte_carlo`` emit them as ``MetricWarning``)."""
        out: List[str] = []
        if self.t_final <= self.t_transient:
            out.append(
                f"t_final = {self.t_final:g} s <= t_transient = {self.t_transient:g} s: no "
                "step is after the transient, so the *_after metrics are empty "
                "(max_abs_z1_after NaN, in_region_after False, success rate 0); lower "
                "t_transient or lengthen the run")
        onsets = [p.onset_time for p in self.faults if p.onset_time is not None]
        if onsets and min(onsets) >= self.t_final:
            out.append(
                f"the first fault onset ({min(onsets):g} s) is at or after t_final = "
                f"{self.t_final:g} s: the run never sees its fault")
        elif onsets and min(onsets) + self.recovery_window >= self.t_final:
            out.append(
                f"first fault onset {min(onsets):g} s + recovery_window "
                f"{self.recovery_window:g} s >= t_final = {self.t_final:g} s: the *_recovered "
                "metrics have no step to judge")
        return out

    def to_dict(self) -> Dict[str, Any]:
        d: Dict[str, Any] = {}
        for f in dataclasses.fields(self):
            d[f.name] = _lists(getattr(self, f.name))
        d["faults"] = [p.to_dict() for p in self.faults]
        d["seed"] = int(self.seed)
        d["sensors"] = self.sensors.to_dict()
        d["sensor_faults"] = [dict(f) for f in self.sensor_faults]
        return d

    def to_json(self) -> str:
        """The JSON the Rust core reads. JSON has no NaN or infinity, so a non-finite number
        is reported here, with its field path, as the core would report it."""
        d = self.to_dict()
        _check_finite_tree(d, "")
        return json.dumps(d, allow_nan=False)

    def validate(self) -> Scenario:
        """Raise ParameterError/ScenarioError if the core would reject it; return self."""
        _core.validate_scenario(self.to_json())
        return self

    @classmethod
    def from_dict(cls, d: Dict[str, Any], resolve: Optional[NameResolver] = None) -> Scenario:
        """Build from the dict form (``to_dict``, JSON or TOML). A key ``base`` names a paper
        scenario to start from (resolved by `resolve`, default: the paper's names); the other
        keys override its fields (tables are merged).
        Anything malformed raises ScenarioError (or ParameterError for a bad value)."""
        try:
            return cls._from_dict(d, resolve)
        except (_core.ScenarioError, _core.ParameterError):
            raise
        except (TypeError, ValueError, AttributeError, KeyError, IndexError) as e:
            raise _core.ScenarioError(
                f"could not read scenario: {type(e).__name__}: {e}") from None

    @classmethod
    def _from_dict(cls, d: Dict[str, Any], resolve: Optional[NameResolver]) -> Scenario:
        if not isinstance(d, dict):
            raise _core.ScenarioError(
                f"could not read scenario: expected a table, got {type(d).__name__}")
        d = dict(d)
        base_name = d.pop("base", None)
        base_faults: Any = None
        if base_name is not None:
            if not isinstance(base_name, str):
                raise _core.ScenarioError(
                    f"could not read scenario: `base` = {base_name!r}: expected the name of a "
                    "scenario (a string)")
            try:
                base = resolve_name(base_name, resolve).to_dict()
            except (_core.ScenarioError, _core.ParameterError) as e:
                # the resolver names its argument `name`: in a file, the field is `base`
                raise type(e)(str(e).replace("parameter `name`", "parameter `base`")) from None
            base_faults = base.get("faults") or None
            d = _merge(base, d)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - known
        if unknown:
            first = sorted(unknown)[0]
            raise _core.ScenarioError(
                f"could not read scenario: unknown field(s) {sorted(unknown)}; "
                f"expected some of {sorted(known)}{did_you_mean(first, sorted(known))}")
        for req in ("vehicle", "thrusters", "controller", "trajectory", "eta0"):
            if req not in d:
                raise _core.ScenarioError(f"could not read scenario: missing field `{req}`")
        kw = dict(d)
        kw.setdefault("name", "scenario")
        kw["vehicle"] = _build(d["vehicle"], _VEHICLES, "vehicle")
        kw["thrusters"] = _thrusters_from(d["thrusters"])
        kw["controller"] = _build(d["controller"], _CONTROLLERS, "controller")
        kw["trajectory"] = _build(d["trajectory"], _TRAJECTORIES, "trajectory")
        if "current" in d:
            if not isinstance(d["current"], dict):
                raise _core.ScenarioError(
                    f"could not read scenario: `current` = {d['current']!r}: expected a table "
                    f"[current] with some of {[f.name for f in dataclasses.fields(Current)]}")
            cur = dict(d["current"])
            cur.pop("kind", None)
            kw["current"] = _construct(Current, cur, "current")
        if "faults" in d:
            m = kw["thrusters"].count
            # [[faults]] tables over a base: the base's faults stay, the listed thrusters' are
            # replaced (a full list, one per thruster, replaces them all)
            start = _faults_from(base_faults, m) if base_faults is not None else ()
            kw["faults"] = _faults_from(d["faults"], m, start)
        if "sensors" in d:
            kw["sensors"] = as_sensors(d["sensors"])
        for f, pc in (("allocation", Allocation), ("fault_estimation", FaultEstimation),
                      ("guidance", Guidance)):
            if f in d:
                kw[f] = _pipeline_part(pc, d[f], f)
        sc = cls(**kw)
        entries = _fault_entries(d.get("faults"))
        if entries:
            _check_fault_entries(sc, entries)
        return sc

    @classmethod
    def from_json(cls, text: str, resolve: Optional[NameResolver] = None) -> Scenario:
        return cls.from_dict(json.loads(text), resolve)

    @classmethod
    def from_toml(cls, path: Union[str, Path], resolve: Optional[NameResolver] = None) -> Scenario:
        """Read a scenario from a TOML file (same structure as ``to_dict``; ``base = "name"``
        starts from a paper scenario; faults as ``[[faults]]`` tables with a ``thruster``
        index or a full list)."""
        from . import _toml as tomllib
        text = Path(path).read_text(encoding="utf-8")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise _core.ScenarioError(f"could not read scenario {path}: {e}") from None
        return cls.from_dict(data, resolve)

    def to_toml(self) -> str:
        """The scenario as TOML text (readable by ``from_toml``)."""
        return _to_toml(self.to_dict())


def _check_type(name: str, value: Any, types: tuple, expected: str) -> None:
    if isinstance(value, bool) or not isinstance(value, types):
        raise _core.ParameterError(f"invalid parameter `{name}` = {value!r}: expected {expected}")


def _check_finite_tree(x: Any, path: str) -> None:
    if isinstance(x, float) and not math.isfinite(x):
        raise _core.ParameterError(
            f"invalid parameter `{path}` = {x}: expected a finite number")
    if isinstance(x, dict):
        for k, v in x.items():
            _check_finite_tree(v, f"{path}.{k}" if path else str(k))
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            _check_finite_tree(v, f"{path}[{i}]")


def _merge(base: Dict[str, Any], over: Dict[str, Any]) -> Dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            if "kind" in v and v["kind"] != out[k].get("kind"):
                out[k] = v
            else:
                out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


_VEHICLES = {"fossen6": Fossen6Vehicle, "yaw1": YawVehicle}
_CONTROLLERS = {"backstepping": Backstepping, "rpf": RegionPotential,
                "computed_torque": ComputedTorque}
_TRAJECTORIES = {c.KIND: c for c in (Ellipse, FigureEight, YawExp, YawTwoStep, Constant, Sampled,
                                     Waypoints)}


def _build(d: Any, table: Dict[str, type], what: str) -> Any:
    if dataclasses.is_dataclass(d):
        return d
    if not isinstance(d, dict) or "kind" not in d:
        raise _core.ScenarioError(
            f"could not read scenario: `{what}` must be a table with a `kind` "
            f"(one of {sorted(table)})")
    d = dict(d)
    kind = d.pop("kind")
    preset = d.pop("preset", None)
    if kind not in table:
        raise _core.ScenarioError(
            f"could not read scenario: `{what}.kind` = {kind!r}: expected one of {sorted(table)}")
    cls = table[kind]
    if preset is not None:
        presets_ = [n for n in ("odin", "beaver2") if hasattr(cls, n)]
        if str(preset) not in presets_:
            raise _core.ScenarioError(f"could not read scenario: `{what}.preset` = {preset!r}: "
                                      f"expected one of {presets_}")
        _check_fields(cls, d, what)
        return getattr(cls, str(preset))().replace(**d)
    return _construct(cls, d, what)


def _check_fields(cls: type, d: Dict[str, Any], path: str) -> None:
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in d if k not in names]
    if unknown:
        raise _core.ScenarioError(
            f"could not read scenario: unknown field `{path}.{unknown[0]}`: expected some of "
            f"{names}{did_you_mean(unknown[0], names)}")


def _construct(cls: type, d: Dict[str, Any], path: str) -> Any:
    """`cls(**d)` with unknown and missing fields reported under `path`."""
    _check_fields(cls, d, path)
    try:
        return cls(**d)
    except _core.ScenarioError as e:
        raise _core.ScenarioError(f"could not read scenario: `{path}`: {e}") from None
    except TypeError as e:
        raise _core.ScenarioError(f"could not read scenario: `{path}`: {e}") from None


def _thrusters_from(d: Any) -> Thrusters:
    if isinstance(d, Thrusters):
        return d
    if not isinstance(d, dict):
        raise _core.ScenarioError(
            f"could not read scenario: `thrusters` = {d!r}: expected a table with b, u_min, "
            "u_max, rate_min, rate_max or a preset")
    d = dict(d)
    preset = d.pop("preset", None)
    if preset is not None:
        names = sorted(presets()["thrusters"])
        if str(preset) not in names:
            raise _core.ScenarioError(
                f"could not read scenario: `thrusters.preset` = {preset!r}: expected one of "
                f"{names}")
        _check_fields(Thrusters, d, "thrusters")
        base = Thrusters.preset(str(preset))
        return base.replace(**d) if d else base
    return _construct(Thrusters, d, "thrusters")


def _fault_entries(lst: Any) -> Dict[int, int]:
    """Thruster index -> position in the file of ``[[faults]]`` tables (empty for a list of
    profiles, one per thruster, whose positions are the thruster indices)."""
    if not isinstance(lst, (list, tuple)) or not lst or not all(
            isinstance(x, dict) and "thruster" in x for x in lst):
        return {}
    return {int(x["thruster"]): n for n, x in enumerate(lst)}


def _check_fault_entries(sc: Scenario, entries: Dict[int, int]) -> None:
    """A bad value in a ``[[faults]]`` table, found by the core, named by the table's position
    in the file (``faults[0]``) rather than by the thruster's index; other errors are left to
    the run, as for any scenario read from a table."""
    import re

    try:
        _core.validate_scenario(sc.to_json())
    except _core.ParameterError as e:
        msg = str(e)
        m = re.search(r"`faults\[(\d+)\]", msg)
        if m and int(m.group(1)) in entries:
            n = entries[int(m.group(1))]
            raise _core.ParameterError(
                msg.replace(m.group(0), f"`faults[{n}]", 1)
                + f" (the [[faults]] table of thruster {m.group(1)})") from None
    except (_core.ScenarioError, _core.SingularityError, _core.UnsupportedError):
        pass


def _faults_from(lst: Any, m: int, start: Sequence[FaultProfile] = ()
                 ) -> Tuple[FaultProfile, ...]:
    """Profiles from a ``faults`` value: ``[[faults]]`` tables with a ``thruster`` index
    (applied over `start`, e.g. a base scenario's faults; two tables for one thruster are
    refused), or a full list, one per thruster. Errors name an entry by its position in the
    file, ``faults[n]``."""
    if isinstance(lst, dict):
        raise _core.ScenarioError(
            "could not read scenario: `faults` is a single table: write each fault as an "
            "array-of-tables entry [[faults]] (double brackets) with `thruster = INDEX` and "
            "`kind = ...`")
    if not isinstance(lst, (list, tuple)):
        raise _core.ScenarioError(
            f"could not read scenario: `faults` = {lst!r}: expected [[faults]] tables (or a "
            "list of fault tables, one per thruster)")
    if not lst:
        return ()
    items = list(lst)
    if all(isinstance(x, dict) and "thruster" in x for x in items):
        out: List[FaultProfile] = list(start)[:m] + [NoFault()] * (m - len(start))
        seen: Dict[int, int] = {}
        for n, x in enumerate(items):
            x = dict(x)
            i = x.pop("thruster")
            if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 0 <= i < m:
                raise _core.ParameterError(
                    f"invalid parameter `faults[{n}].thruster` = {i!r}: expected an index in "
                    f"0..{m - 1}")
            if int(i) in seen:
                raise _core.ScenarioError(
                    f"could not read scenario: `faults[{n}].thruster` = {i}: thruster {i} "
                    f"already has a fault (faults[{seen[int(i)]}]); write one [[faults]] table "
                    "per thruster (a fault that comes and goes is one kind: \"intermittent\")")
            seen[int(i)] = n
            out[int(i)] = fault_from_dict(x, f"faults[{n}]")
        return tuple(out)
    return tuple(as_profile(x, f"faults[{i}]") for i, x in enumerate(items))


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v)} to TOML")


def _to_toml(d: Dict[str, Any]) -> str:
    lines: List[str] = []
    tables: List[Tuple[str, Dict[str, Any]]] = []
    arrays: List[Tuple[str, List[Dict[str, Any]]]] = []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        elif isinstance(v, list) and not v:
            lines.append(f"{k} = []")
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for k, t in tables:
        lines.append(f"\n[{k}]")
        lines.extend(f"{kk} = {_toml_value(vv)}" for kk, vv in t.items())
    for k, arr in arrays:
        for i, t in enumerate(arr):
            lines.append(f"\n[[{k}]]")
            lines.append(f"thruster = {i}")
            lines.extend(f"{kk} = {_toml_value(vv)}" for kk, vv in t.items())
    return "\n".join(lines) + "\n"


def scenario_from(obj: Union[Scenario, str, Path, Dict[str, Any]],
                  resolve: Optional[NameResolver] = None) -> Scenario:
    """A Scenario from a Scenario, a scenario name (by `resolve`, default: the paper's
    names), a TOML/JSON path or a dict."""
    if isinstance(obj, Scenario):
        return obj
    if isinstance(obj, dict):
        return Scenario.from_dict(obj, resolve)
    if not isinstance(obj, (str, Path)):
        raise _core.ParameterError(
            f"invalid parameter `scenario` = {obj!r}: expected a Scenario, a scenario name, a "
            "TOML/JSON file or a table")
    p = Path(str(obj))
    looks_like_file = (p.suffix.lower() in (".toml", ".json") or isinstance(obj, Path)
                       or "/" in str(obj) or "\\" in str(obj))
    if looks_like_file and not p.exists():
        raise _core.ScenarioError(
            f"could not read scenario: the file {str(obj)!r} does not exist "
            f"(working directory {Path.cwd()})")
    if looks_like_file and p.is_dir():
        raise _core.ScenarioError(
            f"could not read scenario: {str(obj)!r} is a folder, not a TOML/JSON file")
    if p.suffix.lower() == ".json":
        try:
            text = p.read_text(encoding="utf-8")
            return Scenario.from_json(text, resolve)
        except json.JSONDecodeError as e:
            raise _core.ScenarioError(f"could not read scenario {p}: {e}") from None
    if looks_like_file:
        return Scenario.from_toml(p, resolve)
    try:
        return resolve_name(str(obj), resolve)
    except (_core.ParameterError, _core.ScenarioError) as e:
        raise type(e)(f"{e} (and no file of that name exists; `auvftc scenarios` lists the "
                      "names)") from None


__all__ = [
    "Allocation", "FaultEstimation", "Guidance", "MetricWarning", "warn_metrics",
    "Backstepping", "ComputedTorque", "Constant", "Controller", "Current", "Ellipse",
    "FigureEight", "Fossen6Vehicle", "RegionPotential", "Sampled", "Scenario", "Thrusters",
    "NameResolver", "ThrusterDynamics", "Trajectory", "Vehicle", "Waypoints", "YawExp",
    "YawTwoStep", "YawVehicle", "presets", "INTERPOLATIONS", "WAYPOINT_ACCEL", "profile_time",
    "resolve_name", "scenario_from", "set_name_resolver",
]
