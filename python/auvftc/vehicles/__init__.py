"""Vehicles from files: a rigid body, its hydrodynamics and its thrusters' geometry in TOML.

A vehicle file (``docs/vehicles.md`` gives the format) holds Fossen's parameters and a list of
thrusters, each with a position r (m) and a thrust direction d (unit vector) in the body frame.
The thruster matrix is built from the geometry, column i = [d_i; r_i x d_i] (Fossen 2011,
Eq. 11.35), so a researcher brings the vehicle as it is built, not a matrix typed by hand.

The presets are files in this package: ``bluerov2_heavy`` (von Benzon et al. 2022),
``rexrov`` (UUV Simulator 0.6.13, after Berg 2012) and ``odin`` (the paper's printed matrix,
reproduced from a geometry). ``scaled_settings`` carries the paper's scenario, gains and
regions to another vehicle by dynamic similarity, and ``ellipse_scenario`` builds the
paper-like ellipse for a vehicle, healthy or with a thruster lost.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .. import _core
from ..faults import TotalFailure
from ..scenario import (
    Backstepping,
    Current,
    Ellipse,
    FaultEstimation,
    Fossen6Vehicle,
    Scenario,
    ThrusterDynamics,
    Thrusters,
)

Vec = Tuple[float, ...]

_DIR = Path(__file__).resolve().parent
#: The preset vehicle files shipped with auvftc.
PRESETS: Tuple[str, ...] = ("bluerov2_heavy", "bluerov2", "rexrov", "odin")

# ODIN's reference values for the similarity rule (the paper's vehicle).
_ODIN_LENGTH = 0.62


#: The steady tilt (deg) of a passive roll or pitch that sets an under-actuated vehicle's
#: usable surge thrust (``VehicleModel.usable_surge_thrust``): a quarter of the default attitude
#: limit of 60 deg, so that the mission's transients keep inside it.
PASSIVE_TILT_DEG = 15.0

#: The 6 DOF of Fossen's body frame, in the order of eta, nu and tau.
DOF_NAMES: Tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _err(path: str, msg: str) -> _core.ScenarioError:
    return _core.ScenarioError(f"could not read vehicle {path}: {msg}")


def _unknown(table: Dict[str, Any], known: Sequence[str], where: str, path: str) -> None:
    """ScenarioError naming the first unknown field of `table` (at `where`), with a "did you
    mean" and the accepted fields."""
    from ..faults import did_you_mean

    unknown = sorted(set(table) - set(known))
    if unknown:
        full = f"{where}.{unknown[0]}" if where else unknown[0]
        more = f" (and {unknown[1:]})" if len(unknown) > 1 else ""
        raise _err(path, f"unknown field `{full}`{more}{did_you_mean(unknown[0], list(known))}; "
                         f"expected some of {sorted(known)}")


def _number(x: Any, where: str, path: str) -> float:
    """`x` as a finite number, or ScenarioError naming `where`."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise _err(path, f"`{where}` = {x!r}: expected a number") from None
    if not math.isfinite(v):
        raise _err(path, f"`{where}` = {x!r}: expected a finite number")
    return v


def _vec(x: Any, n: int, where: str, path: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise _err(path, f"`{where}` = {x!r}: expected {n} finite numbers")
    return a


def _rzyx(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's and Fossen's ZYX convention)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), \
        math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _j3(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Thruster:
    """One thruster: `position` r (m) and unit `direction` d in Fossen's body frame; amplitude
    limits u_min..u_max (N) and rate limits rate_min..rate_max (N/s)."""

    name: str
    position: Vec
    direction: Vec
    u_min: float
    u_max: float
    rate_min: float
    rate_max: float

    @property
    def column(self) -> np.ndarray:
        """[d; r x d]: the wrench of a unit thrust (N, N m)."""
        r, d = np.asarray(self.position), np.asarray(self.direction)
        return np.concatenate([d, np.cross(r, d)])


@dataclass(frozen=True)
class VehicleModel:
    """A vehicle read from a file: the plant (``vehicle``), its thrusters, their dynamics and
    thrust curve, its characteristic `length` (m), the `source` of its numbers and the `path`
    of the file it was read from."""

    name: str
    source: str
    length: float
    vehicle: Fossen6Vehicle
    thrusters: Tuple[Thruster, ...]
    dynamics: ThrusterDynamics = field(default_factory=ThrusterDynamics)
    thrust_curve: Vec = ()
    path: str = ""
    #: The DOFs the thrusters control (names, in DOF order); empty: all 6. An under-actuated
    #: vehicle (B of rank < 6) leaves the others passive.
    controlled_dofs: Tuple[str, ...] = ()
    #: The range of each passive DOF that has one, as (name, range) pairs (m; deg for
    #: angles): ``Thrusters.passive_range``.
    passive_range: Tuple[Tuple[str, float], ...] = ()

    @property
    def b(self) -> np.ndarray:
        """The thruster matrix B (6 x M), built from the geometry."""
        return np.column_stack([t.column for t in self.thrusters])

    @property
    def passive_dofs(self) -> Tuple[str, ...]:
        """The DOFs left to the restoring moments (empty for a fully actuated vehicle)."""
        if not self.controlled_dofs:
            return ()
        return tuple(n for n in DOF_NAMES if n not in self.controlled_dofs)

    def thruster_set(self) -> Thrusters:
        """The scenario's ``Thrusters``: B, limits, dynamics and the controlled DOFs."""
        return Thrusters(b=self.b.tolist(), u_min=[t.u_min for t in self.thrusters],
                         u_max=[t.u_max for t in self.thrusters],
                         rate_min=[t.rate_min for t in self.thrusters],
                         rate_max=[t.rate_max for t in self.thrusters], dynamics=self.dynamics,
                         controlled_dofs=self.controlled_dofs, passive_range=self.passive_range)

    def thrust_capacity(self) -> np.ndarray:
        """Per DOF, the largest wrench component the thrusters can produce alone (N, N m):
        sum over thrusters of max(b_ij u_max_j, b_ij u_min_j)."""
        b = self.b
        hi = np.array([t.u_max for t in self.thrusters])
        lo = np.array([t.u_min for t in self.thrusters])
        return np.maximum(b * hi, b * lo).sum(axis=1)

    def steady_speed(self, dof: int, force: float) -> float:
        """The speed (m/s or rad/s) at which damping balances a constant `force` on `dof`: the
        positive root of d_lin v + d_quad v^2 = force."""
        dl, dq = self.vehicle.d_lin[dof], self.vehicle.d_quad[dof]
        if dq == 0.0:
            return force / dl
        return (-dl + math.sqrt(dl * dl + 4.0 * dq * force)) / (2.0 * dq)

    def max_surge_speed(self) -> float:
        """Steady surge speed at the usable surge thrust (m/s): the full capacity, or for an
        under-actuated vehicle ``usable_surge_thrust``."""
        return self.steady_speed(0, self.usable_surge_thrust())

    def usable_surge_thrust(self) -> float:
        """The surge force the vehicle can use (N): its thrust capacity, and for an
        under-actuated vehicle at most the force whose moment on each passive roll or pitch
        the restoring moment holds at ``PASSIVE_TILT_DEG`` in steady state,
        W BG sin(tilt) / |c|, with c the passive moment per newton of surge that the allocator
        (B_S+ on the controlled DOFs) makes (c = b_p B_S+ e_surge; BG the vertical distance of
        the centre of gravity below the centre of buoyancy; Fossen 2011, Eq. 4.6 for the
        restoring moment). A passive DOF without restoring moment leaves the capacity as is."""
        cap = float(self.thrust_capacity()[0])
        if not self.controlled_dofs or "surge" not in self.controlled_dofs:
            return cap
        b = self.b
        rows = [i for i, n in enumerate(DOF_NAMES) if n in self.controlled_dofs]
        bs_pinv = np.linalg.pinv(b[rows])
        e = np.zeros(len(rows))
        e[rows.index(0)] = 1.0
        u = bs_pinv @ e                      # thrust per newton of surge
        v = self.vehicle
        bg = float(v.r_g[2]) - float(v.r_b[2])
        w = float(v.weight) if v.weight else float(v.mass) * 9.81
        for p in ("roll", "pitch"):
            if p in self.controlled_dofs or bg <= 0.0:
                continue
            c = abs(float(b[DOF_NAMES.index(p)] @ u))
            if c > 1e-12:
                cap = min(cap, w * bg * math.sin(math.radians(PASSIVE_TILT_DEG)) / c)
        return cap


def _thrust_curve_limits(coeffs: Sequence[float], path: str) -> Tuple[float, float]:
    """F(-1), F(1) of a thrust curve F(V) (highest power first, V the normalised input in
    [-1, 1]): the thrust at full input either way, the thruster's amplitude limits (N).
    F(0) must be 0, F(-1) < 0 < F(1)."""
    p = np.poly1d(np.asarray(coeffs, dtype=float))
    if abs(p(0.0)) > 1e-9:
        raise _err(path, f"`thrust_curve`: F(0) = {p(0.0)}: expected 0 (no thrust at rest)")
    lo, hi = float(p(-1.0)), float(p(1.0))
    if not lo < 0.0 < hi:
        raise _err(path, f"`thrust_curve`: F(-1) = {lo}, F(1) = {hi}: expected F(-1) < 0 < F(1)")
    return lo, hi


def _thruster(t: Dict[str, Any], defaults: Dict[str, Any], flu: bool, i: int,
              path: str) -> Tuple[Thruster, Any, Any]:
    known = ("name", "position", "position_polar", "direction", "direction_polar", "rpy_deg",
             "u_min", "u_max", "rate", "rate_min", "rate_max", "dynamics", "thrust_curve")
    _unknown(t, known, f"thrusters[{i}]", path)
    d = {**defaults, **t}
    where = f"thrusters[{i}]"
    if "position" in d:
        r = _vec(d["position"], 3, f"{where}.position", path)
    elif "position_polar" in d:
        pp = d["position_polar"]
        xy = _vec(pp.get("radius_xy"), 2, f"{where}.position_polar.radius_xy", path)
        r = _j3(float(pp.get("angle", 0.0))) @ np.array([xy[0], xy[1], float(pp.get("z", 0.0))])
    else:
        raise _err(path, f"`{where}` needs `position` or `position_polar`")
    if "direction" in d:
        dv = _vec(d["direction"], 3, f"{where}.direction", path)
    elif "direction_polar" in d:
        dv = _j3(float(d["direction_polar"].get("angle", 0.0))) @ np.array(
            [1 / math.sqrt(2), -1 / math.sqrt(2), 0.0])
    elif "rpy_deg" in d:
        dv = _rzyx(np.radians(_vec(d["rpy_deg"], 3, f"{where}.rpy_deg", path)))[:, 0]
    else:
        raise _err(path, f"`{where}` needs `direction`, `direction_polar` or `rpy_deg`")
    nrm = float(np.linalg.norm(dv))
    if nrm < 1e-9:
        raise _err(path, f"`{where}.direction` is zero")
    dv = dv / nrm
    if flu:
        r = r * np.array([1.0, -1.0, -1.0])
        dv = dv * np.array([1.0, -1.0, -1.0])
    curve = d.get("thrust_curve")
    if curve is not None:
        lo, hi = _thrust_curve_limits(curve, path)
        d.setdefault("u_min", lo)
        d.setdefault("u_max", hi)
    for k in ("u_min", "u_max"):
        if k not in d:
            raise _err(path, f"`{where}` needs `{k}` (or a `thrust_curve`)")
    rate = d.get("rate")
    rmin, rmax = d.get("rate_min", -rate if rate is not None else None), d.get(
        "rate_max", rate)
    if rmin is None or rmax is None:
        raise _err(path, f"`{where}` needs `rate` or `rate_min` and `rate_max` (N/s)")
    th = Thruster(name=str(d.get("name", i)), position=tuple(r.tolist()),
                  direction=tuple(dv.tolist()), u_min=float(d["u_min"]), u_max=float(d["u_max"]),
                  rate_min=float(rmin), rate_max=float(rmax))
    return th, d.get("dynamics"), curve


def _matrix(x: Any, where: str, path: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        a = np.zeros((0, 1))  # not numbers (or ragged rows): the message below
    if a.ndim == 1:
        a = np.diag(a)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.size == 0:
        raise _err(path, f"`{where}`: expected a diagonal (list) or a square matrix of numbers")
    if not np.all(np.isfinite(a)):
        bad = tuple(int(k) for k in np.argwhere(~np.isfinite(a))[0])
        raise _err(path, f"`{where}`{list(bad)} = {a[bad]}: expected finite numbers")
    return a


def vehicle_from_dict(d: Dict[str, Any], path: str = "<table>") -> VehicleModel:
    """A ``VehicleModel`` from the table form of a vehicle file (see ``load_vehicle``)."""
    known = ("name", "source", "frame", "length", "rigid_body", "hydrodynamics", "thrusters",
             "thruster_defaults", "vehicle_preset", "controlled_dofs", "passive_range")
    _unknown(d, known, "", path)
    frame = d.get("frame", "frd")
    if frame not in ("frd", "flu"):
        raise _err(path, f"`frame` = {frame!r}: expected 'frd' (Fossen: x forward, y starboard, "
                         "z down) or 'flu' (ROS: x forward, y left, z up)")
    flu = frame == "flu"
    length = d.get("length")
    if not isinstance(length, (int, float)) or not length > 0:
        raise _err(path, f"`length` = {length!r}: expected the vehicle's characteristic length "
                         "(m) > 0")
    if "vehicle_preset" in d:
        if d["vehicle_preset"] != "odin":
            raise _err(path, f"`vehicle_preset` = {d['vehicle_preset']!r}: expected 'odin'")
        veh = Fossen6Vehicle.odin()
    else:
        veh = _fossen6(d, flu, path)
    rows = d.get("thrusters")
    if not isinstance(rows, list) or not rows:
        raise _err(path, "expected a list of `[[thrusters]]` tables")
    defaults = dict(d.get("thruster_defaults", {}))
    out = [_thruster(t, defaults, flu, i, path) for i, t in enumerate(rows)]
    dyns = {repr(x[1]) for x in out}
    if len(dyns) > 1:
        raise _err(path, "every thruster must have the same `dynamics` (one model per vehicle)")
    dyn = out[0][1]
    dynamics = ThrusterDynamics(**dyn) if isinstance(dyn, dict) else ThrusterDynamics()
    model = VehicleModel(name=str(d.get("name", "vehicle")), source=str(d.get("source", "")),
                         length=float(length), vehicle=veh, thrusters=tuple(x[0] for x in out),
                         dynamics=dynamics, thrust_curve=tuple(out[0][2] or ()), path=path)
    spanned = tuple(_core.spanned_dofs(model.b.tolist()))
    given = d.get("controlled_dofs")
    if given is None:
        ctrl = spanned
    else:
        if not isinstance(given, list) or not all(isinstance(x, str) for x in given) or \
                not given or len(set(given)) != len(given) or \
                any(x not in DOF_NAMES for x in given):
            raise _err(path, f"`controlled_dofs` = {given!r}: expected a list of distinct DOF "
                             f"names from {list(DOF_NAMES)}")
        ctrl = tuple(n for n in DOF_NAMES if n in given)
        if _core.spanned_dofs(_rows(model.b, ctrl)) != list(ctrl):
            raise _err(path, f"`controlled_dofs` = {given!r}: the thrusters' B (from their "
                             f"geometry) cannot act on these separately; it spans "
                             f"{list(spanned)}")
    if len(ctrl) < 6:
        model = dataclasses.replace(model, controlled_dofs=ctrl)
    pr = d.get("passive_range", {})
    passive = model.passive_dofs
    if not isinstance(pr, dict) or any(k not in passive for k in pr) or \
            any(isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0
                for v in pr.values()):
        raise _err(path, f"`passive_range` = {pr!r}: expected a table of ranges > 0 (m; deg "
                         f"for angles) of the passive DOFs {list(passive)}")
    if pr:
        model = dataclasses.replace(model, passive_range=tuple(
            sorted((k, float(v)) for k, v in pr.items())))
    return model


def _rows(b: np.ndarray, names: Sequence[str]) -> List[List[float]]:
    """B with the rows of the DOFs not in `names` zeroed (to test that `names` are spanned)."""
    return [list(b[i]) if n in names else [0.0] * b.shape[1] for i, n in enumerate(DOF_NAMES)]


def _fossen6(d: Dict[str, Any], flu: bool, path: str) -> Fossen6Vehicle:
    rb = dict(d.get("rigid_body", {}))
    hy = dict(d.get("hydrodynamics", {}))
    # a typo is an unknown field (did you mean ...), not a missing one
    _unknown(rb, ("mass", "g", "weight", "buoyancy", "volume", "rho", "inertia", "r_g", "r_b"),
             "rigid_body", path)
    _unknown(hy, ("added_mass", "d_lin", "d_quad"), "hydrodynamics", path)
    for k in ("mass", "inertia"):
        if k not in rb:
            raise _err(path, f"missing `rigid_body.{k}`")
    for k in ("added_mass", "d_lin", "d_quad"):
        if k not in hy:
            raise _err(path, f"missing `hydrodynamics.{k}`")
    m = _number(rb["mass"], "rigid_body.mass", path)
    g = _number(rb.get("g", 9.81), "rigid_body.g", path)
    weight = _number(rb.get("weight", m * g), "rigid_body.weight", path)
    if "buoyancy" in rb:
        buoy = _number(rb["buoyancy"], "rigid_body.buoyancy", path)
    elif "volume" in rb:
        buoy = (_number(rb.get("rho", 1025.0), "rigid_body.rho", path) * g
                * _number(rb["volume"], "rigid_body.volume", path))
    else:
        raise _err(path, "`rigid_body` needs `buoyancy` (N) or `volume` (m^3)")
    inertia = _matrix(rb["inertia"], "rigid_body.inertia", path)
    ma = _matrix(hy["added_mass"], "hydrodynamics.added_mass", path)
    if inertia.shape != (3, 3) or ma.shape != (6, 6):
        raise _err(path, "`inertia` must be 3x3 (or 3 values), `added_mass` 6x6 (or 6 values)")
    r_g = _vec(rb.get("r_g", [0, 0, 0]), 3, "rigid_body.r_g", path)
    r_b = _vec(rb.get("r_b", [0, 0, 0]), 3, "rigid_body.r_b", path)
    if flu:
        p3 = np.diag([1.0, -1.0, -1.0])
        p6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
        inertia, ma = p3 @ inertia @ p3, p6 @ ma @ p6
        r_g, r_b = p3 @ r_g, p3 @ r_b
    ma = 0.5 * (ma + ma.T)
    return Fossen6Vehicle(mass=m, r_g=r_g.tolist(), r_b=r_b.tolist(), inertia=inertia.tolist(),
                          added_mass=ma.tolist(),
                          d_lin=_vec(hy["d_lin"], 6, "hydrodynamics.d_lin", path).tolist(),
                          d_quad=_vec(hy["d_quad"], 6, "hydrodynamics.d_quad", path).tolist(),
                          weight=weight, buoyancy=buoy)


def load_vehicle(source: Union[str, Path]) -> VehicleModel:
    """A vehicle from a preset name (``PRESETS``) or a TOML file path."""
    from .. import _toml as tomllib
    name = str(source)
    p = _DIR / f"{name}.toml" if name in PRESETS else Path(name)
    if not p.exists():
        raise _core.ScenarioError(
            f"could not read vehicle {name}: no such file, and not a preset (one of "
            f"{list(PRESETS)})")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise _err(str(p), str(e)) from None
    return vehicle_from_dict(data, str(p))


def is_vehicle_file(path: Union[str, Path]) -> bool:
    """Whether `path` is a TOML vehicle file (thrusters with geometry, no controller)."""
    p = Path(str(path))
    if p.suffix.lower() != ".toml" or not p.exists():
        return False
    from .. import _toml as tomllib
    try:
        d = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        return False
    return isinstance(d.get("thrusters"), list) and "controller" not in d and "length" in d


# ----------------------------------------------------------------------------------------------
# Carrying the paper's settings to another vehicle


@dataclass(frozen=True)
class Similarity:
    """The scale factors of the rule: lengths x `length`, speeds x `speed`, times x
    `length / speed`; angles and dimensionless numbers unchanged."""

    length: float
    speed: float

    @property
    def time(self) -> float:
        return self.length / self.speed


def similarity(model: VehicleModel) -> Similarity:
    """The rule's scale factors from ODIN to `model`: length ratio of the characteristic
    lengths, speed ratio of the steady surge speeds at full thrust."""
    odin = load_vehicle("odin")
    return Similarity(length=model.length / _ODIN_LENGTH,
                      speed=model.max_surge_speed() / odin.max_surge_speed())


def _trans(values: Sequence[float], factor: float) -> List[float]:
    """`values` with the translational entries (x, y, z) multiplied by `factor`."""
    return [v * factor if i < 3 else v for i, v in enumerate(values)]


def scaled_settings(model: VehicleModel) -> Dict[str, Any]:
    """The paper's ellipse scenario (ellipse-case1's settings) carried to `model`
    (docs/vehicles.md). With s_L the ratio of characteristic lengths, s_V the ratio of steady
    surge speeds at full thrust and s_T = s_L / s_V:

    - the mission scales like the vehicle: translational lengths (eps1, the ellipse, the start
      offset) x s_L, translational speeds (eps2, sigma, the current) x s_V, mission times
      (the ellipse's period, horizon, t_transient, recovery window, fault onset, the current's
      correlation time) x s_T;
    - the controller's rates (g1, g2, k, omega_n) and every rotational quantity keep the
      paper's values: they are bandwidths and angles, which the thrusters reach on either
      vehicle (tested), not properties of the mission;
    - the adaptive gains scale with what they bound: Gamma_0 with an acceleration
      (s_V^2 / s_L), Gamma_1 with acceleration per speed and per speed (1 / s_L), Gamma_2 with
      acceleration per speed^2 per speed^2 (1 / (s_L s_V^2)), translational entries only;
    - the thrust sensor of the thruster-feedback estimator keeps the paper-case noise relative
      to the thruster's range (1 N on 200 N): the core's default for a ``noise_std`` left out
      (``presets()["thrust_noise_share"]``), so the scenario leaves it out.

    Returns the controller, trajectory, current, eta0, t_final, t_transient, recovery_window,
    fault_estimation, and the factors (``similarity``)."""
    s = similarity(model)
    base = Backstepping.odin()
    g = base.gamma
    acc = s.speed**2 / s.length  # an acceleration's factor, L T^-2
    ctrl = base.replace(
        eps1=_trans(base.eps1, s.length),
        eps2=_trans(base.eps2, s.speed),
        sigma=_trans(base.sigma, s.speed),
        gamma=[_trans(g[0], acc), _trans(g[1], 1.0 / s.length),
               _trans(g[2], 1.0 / (s.length * s.speed**2)), list(g[3])],
    )
    e = Ellipse()
    traj = Ellipse(a=e.a * s.length, b=e.b * s.length, omega=e.omega / s.time, z_ratio=e.z_ratio)
    c = Current.paper()
    # V_c' + mu V_c = w: mu [T^-1], w [L T^-2] (mean V_c = w_mean / mu scales with s_V), the
    # variance of w per step with its square.
    wf = s.speed / s.time  # = acc, written as the studies computed it (bit for bit)
    cur = c.replace(mu=c.mu / s.time, w_mean=c.w_mean * wf, w_var=c.w_var * wf**2,
                    onset=c.onset * s.time, v0=c.v0 * s.speed)
    eta0 = [0.4 * s.length, 0.4 * s.length, -0.4 * s.length, math.radians(10),
            math.radians(10), math.radians(20)]
    # the thrust sensor's noise is left to the core: 0.5 % of the thrusters' mean range
    fe = FaultEstimation.robust()
    return {"controller": ctrl, "trajectory": traj, "current": cur, "eta0": eta0,
            "t_final": 100.0 * s.time, "t_transient": 10.0 * s.time,
            "recovery_window": 15.0 * s.time, "fault_estimation": fe, "similarity": s}


def thruster_index(model: VehicleModel, thruster: Union[int, str], name: str = "thruster"
                   ) -> int:
    """The 0-based index of `thruster` on `model`: an index, or a thruster's name in the
    vehicle file (``"T1"``, case-insensitive). ParameterError naming `name` otherwise."""
    names = [t.name for t in model.thrusters]
    m = len(names)
    if isinstance(thruster, str):
        hits = [i for i, n in enumerate(names) if n.lower() == thruster.strip().lower()]
        if hits:
            return hits[0]
        from ..faults import did_you_mean

        raise _core.ParameterError(
            f"invalid parameter `{name}` = {thruster!r}: expected a thruster index in 0..{m - 1} "
            f"or a thruster name of {model.name}, one of {names}{did_you_mean(thruster, names)}")
    import numbers

    if isinstance(thruster, bool) or not isinstance(thruster, numbers.Integral) \
            or not 0 <= thruster < m:
        raise _core.ParameterError(
            f"invalid parameter `{name}` = {thruster!r}: expected a thruster index in 0..{m - 1} "
            f"(0-based) or a thruster name of {model.name}, one of {names}")
    return int(thruster)


def ellipse_scenario(model: Union[VehicleModel, str, Path],
                     lost: Optional[Union[int, str]] = None,
                     onset: Optional[float] = None, robust: bool = True) -> Scenario:
    """The paper-like ellipse scaled to `model` (``scaled_settings``), with the paper's current
    scaled alike and a 30 % model error; healthy, or thruster `lost` (a 0-based index or the
    thruster's name in the vehicle file, e.g. "T1") failing totally at `onset` (s; default 30 s
    scaled); its name then ends ``-thruster<index>-lost``. With `robust` (default) the
    recommended pipeline (``Scenario.robust()``, its thrust sensor's noise scaled to the
    thrusters' range), otherwise the paper's form."""
    m = model if isinstance(model, VehicleModel) else load_vehicle(model)
    st = scaled_settings(m)
    slug = m.name.lower().replace(" ", "-")
    sc = Scenario(name=f"{slug}-ellipse", vehicle=m.vehicle, thrusters=m.thruster_set(),
                  controller=st["controller"], trajectory=st["trajectory"], eta0=st["eta0"],
                  current=st["current"], t_final=st["t_final"], t_transient=st["t_transient"],
                  recovery_window=st["recovery_window"], uncertainty=0.7)
    if lost is not None:
        i = thruster_index(m, lost, "lost")
        t0 = 30.0 * st["similarity"].time if onset is None else float(onset)
        sc = sc.with_fault(i, TotalFailure(onset=t0)).replace(
            name=f"{slug}-ellipse-thruster{i}-lost")
    if not robust:
        return sc.paper_form()
    return sc.robust(fault_estimation=st["fault_estimation"])


def _named() -> Dict[str, Callable[[], Scenario]]:
    return {
        "bluerov2-ellipse": lambda: ellipse_scenario("bluerov2_heavy").replace(
            name="bluerov2-ellipse"),
        "bluerov2-ellipse-thruster0-lost": lambda: ellipse_scenario(
            "bluerov2_heavy", lost=0).replace(name="bluerov2-ellipse-thruster0-lost"),
        "bluerov2-standard-ellipse": lambda: ellipse_scenario("bluerov2").replace(
            name="bluerov2-standard-ellipse"),
        "bluerov2-standard-ellipse-thruster0-lost": lambda: ellipse_scenario(
            "bluerov2", lost=0).replace(name="bluerov2-standard-ellipse-thruster0-lost"),
        "rexrov-ellipse": lambda: ellipse_scenario("rexrov").replace(name="rexrov-ellipse"),
        "rexrov-ellipse-thruster4-lost": lambda: ellipse_scenario("rexrov", lost=4).replace(
            name="rexrov-ellipse-thruster4-lost"),
    }


#: Named scenarios on the preset vehicles (robust pipeline): the scaled ellipse, healthy and
#: with a horizontal thruster lost, named by its 0-based index as every thruster number of
#: auvftc (BlueROV2 thruster 0, its file's "T1"; RexROV thruster 4, its file's "thruster_4").
VEHICLE_SCENARIOS: Dict[str, Callable[[], Scenario]] = _named()


def vehicle_to_toml(model: VehicleModel) -> str:
    """A vehicle file for `model` with explicit positions and directions (Fossen's frame)."""
    v = model.vehicle
    lines = [f'name = "{model.name}"', f'source = "{model.source}"', 'frame = "frd"',
             f"length = {model.length!r}", "", "[rigid_body]", f"mass = {v.mass!r}",
             f"weight = {v.weight!r}", f"buoyancy = {v.buoyancy!r}",
             f"inertia = {[list(r) for r in v.inertia]!r}", f"r_g = {list(v.r_g)!r}",
             f"r_b = {list(v.r_b)!r}", "", "[hydrodynamics]",
             f"added_mass = {[list(r) for r in v.added_mass]!r}", f"d_lin = {list(v.d_lin)!r}",
             f"d_quad = {list(v.d_quad)!r}"]
    for t in model.thrusters:
        lines += ["", "[[thrusters]]", f'name = "{t.name}"', f"position = {list(t.position)!r}",
                  f"direction = {list(t.direction)!r}", f"u_min = {t.u_min!r}",
                  f"u_max = {t.u_max!r}", f"rate_min = {t.rate_min!r}",
                  f"rate_max = {t.rate_max!r}"]
        dd = model.dynamics.to_dict()
        if dd["kind"] != "none":
            inner = ", ".join(f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"'
                              for k, v in dd.items())
            lines.append(f"dynamics = {{ {inner} }}")
    return "\n".join(lines) + "\n"


__all__ = ["DOF_NAMES", "PRESETS", "Similarity", "Thruster", "VEHICLE_SCENARIOS", "VehicleModel",
           "ellipse_scenario", "is_vehicle_file", "load_vehicle", "scaled_settings",
           "similarity", "thruster_index", "vehicle_from_dict", "vehicle_to_toml"]
