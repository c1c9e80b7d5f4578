"""Every summary metric recomputed from its definition on the logged arrays.

The runs use the backstepping law, whose z1 = eta - eta_R (the reference model's state) is not
the tracking error e = eta - eta_d: a metric of one fed the other (or any metric accumulated
from the wrong signal, at the wrong steps, or with the wrong weight) differs from its
recomputation. One run per pipeline: the paper's form, ``robust()`` (constrained allocation,
thruster feedback, lag-free reference) and ``robust("motion")``, each with a thruster failing
at 20 s so that the fault and recovery metrics are defined, and the degraded steps non-zero.
The metrics are accumulated on every control step, and the log keeps every step, so the
recomputation is exact up to the order of floating-point sums.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvftc
from auvftc import TotalFailure

T_FINAL = 60.0
ONSET = 20.0


def _pipelines():
    base = auvftc.paper_scenario("ellipse-case1").replace(t_final=T_FINAL)
    return {"paper": base, "robust": base.robust(), "motion": base.robust("motion"),
            "kit": base.robust().with_sensors("odin")}


@pytest.fixture(scope="module", params=["paper", "robust", "motion", "kit"])
def run(request):
    sc = _pipelines()[request.param].with_fault(1, TotalFailure(onset=ONSET))
    r = auvftc.simulate(sc)
    assert r.finished, r.status_info
    return request.param, sc, r


def _ssa(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def _time_to_enter(t: np.ndarray, inside: np.ndarray, dt: float, t_end: float) -> float:
    """The time after which the signal stays in the region to the end: the step after the
    last one outside (0 if never outside, NaN if it ends outside)."""
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        return 0.0
    last = t[outside[-1]]
    return math.nan if last >= t_end - 1.5 * dt else last + dt


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_the_log_is_the_whole_run_and_z1_is_not_e(run):
    name, sc, r = run
    s = r.summary
    assert s["steps"] == len(r.t) == round(T_FINAL / sc.dt)
    assert np.allclose(r.t, np.arange(len(r.t)) * sc.dt, rtol=0, atol=1e-9)
    # e is eta - eta_d with the angles as smallest signed angles
    e = r.eta - r.eta_d
    e[:, 3:] = _ssa(e[:, 3:])
    assert np.allclose(r.e, e, rtol=0, atol=1e-12)
    # the paper's z1 is eta - eta_R; on every pipeline it differs from e after t_transient
    if name == "paper":
        assert np.array_equal(r.z1, r.eta - r.eta_R)
    after = r.t >= sc.t_transient - 1e-9
    assert np.abs(r.z1[after] - r.e[after]).max() > 1e-3, name


def test_region_metrics_of_z1_and_e(run):
    name, sc, r = run
    s = r.summary
    dt, t_end = sc.dt, len(r.t) * sc.dt
    region = np.asarray(s["region"])
    # the region is the law's: eps1 of the backstepping controller when the scenario has none
    want = sc.region if len(sc.region) else sc.controller.eps1
    assert np.array_equal(region, np.asarray(want, dtype=float))
    after = r.t >= sc.t_transient - 1e-9
    recovery_from = max(sc.t_transient, ONSET + sc.recovery_window)
    assert s["fault_onset"] == ONSET and s["recovery_from"] == recovery_from
    rec = r.t >= recovery_from - 1e-9
    # the z1 metrics are on the true state: z1_true (= z1 when the law reads the truth)
    if name != "kit":
        assert np.array_equal(r.z1_true, r.z1)
    for sig, prefix in ((r.z1_true, ""), (r.e, "e_")):
        label = "z1" if prefix == "" else "e"
        inside = np.all(np.abs(sig) <= region, axis=1)
        mx = s["max_abs_z1_after"] if label == "z1" else s["max_abs_e_after"]
        assert np.array_equal(np.asarray(mx), np.abs(sig[after]).max(axis=0)), (name, label)
        assert _same(s[f"{prefix}in_region_fraction"], inside[after].mean()), (name, label)
        assert s[f"{prefix}in_region_after"] == bool(inside[after].all()), (name, label)
        assert _same(s[f"{prefix}time_to_enter"], _time_to_enter(r.t, inside, dt, t_end)), (
            name, label, s[f"{prefix}time_to_enter"])
        assert s[f"{label}_recovered"] == bool(inside[rec].all()), (name, label)


def test_thrust_metrics(run):
    name, sc, r = run
    s = r.summary
    dt = sc.dt
    ua = r.u_applied
    assert _same(s["energy_abs32"], float((np.abs(ua) ** 1.5).sum() * dt)), name
    assert _same(s["energy_sq"], float((ua ** 2).sum() * dt)), name
    assert s["max_abs_u_cmd"] == np.abs(r.u_cmd).max()
    assert s["max_abs_u"] == np.abs(r.u).max()
    assert s["max_abs_u_applied"] == np.abs(ua).max()
    # the window of Eq. 22 at each step, from the thrust applied at the step before (0 at
    # the start): where u* left it the constraint handling acted; where u still left it by
    # more than 1e-6 N, the thrusters' own saturation had to act
    th = sc.thrusters
    prev = np.vstack([np.zeros((1, ua.shape[1])), ua[:-1]])
    lo = np.maximum(np.asarray(th.u_min), prev + np.asarray(th.rate_min) * dt)
    hi = np.minimum(np.asarray(th.u_max), prev + np.asarray(th.rate_max) * dt)
    active = np.any((r.u_cmd < lo - 1e-9) | (r.u_cmd > hi + 1e-9), axis=1)
    violated = np.any((r.u < lo - 1e-6) | (r.u > hi + 1e-6), axis=1)
    assert s["constraint_active_steps"] == int(active.sum()) > 0, name
    assert s["u_limit_violations"] == int(violated.sum()), name
    assert np.array_equal(r.clip_acted.ravel() != 0, violated)


def test_allocation_metrics(run):
    name, sc, r = run
    s = r.summary
    degraded = r.degraded.ravel() != 0
    assert s["degraded_steps"] == int(degraded.sum()) > 0, name
    # capacity per DOF: sum_j |B_ij| max(|u_min,j|, u_max,j)
    th = sc.thrusters
    u_ref = np.maximum(np.abs(np.asarray(th.u_min)), np.asarray(th.u_max))
    capacity = np.abs(np.asarray(th.b)) @ u_ref
    share = np.abs(r.unattainable) / capacity
    assert _same(s["max_unattainable"], float(share.max())), name
    # degraded: a component beyond 1e-6 of its capacity
    assert np.array_equal(degraded, np.any(share > 1e-6, axis=1)), name
    # unattainable is the demand less what the commands deliver with the believed faults;
    # in the paper's form (no estimate) that is tau_demand - B u
    if name == "paper":
        got = r.tau_demand - r.u @ np.asarray(th.b).T
        assert np.allclose(r.unattainable, got, rtol=0, atol=1e-9)


def test_navigation_and_saturation_metrics(run):
    name, sc, r = run
    s = r.summary
    nav, nu = r.nav_error[:, :6], r.nav_error[:, 6:]
    assert np.allclose(s["nav_error_rms"], np.sqrt(np.mean(nav**2, axis=0)), rtol=1e-12, atol=0)
    assert np.array_equal(s["max_abs_nav_error"], np.abs(nav).max(axis=0))
    assert np.allclose(s["nu_nav_error_rms"], np.sqrt(np.mean(nu**2, axis=0)), rtol=1e-12,
                       atol=0)
    if name == "kit":
        assert np.all(np.asarray(s["nav_error_rms"]) > 0)
    else:
        assert np.all(np.asarray(s["nav_error_rms"]) == 0)
    lim = sc.thrusters
    u, dt = r.u_applied, sc.dt
    prev = np.vstack([np.zeros(u.shape[1]), u[:-1]])
    lo = np.maximum(np.asarray(lim.u_min), prev + np.asarray(lim.rate_min) * dt)
    hi = np.minimum(np.asarray(lim.u_max), prev + np.asarray(lim.rate_max) * dt)
    at = ((u <= lo + 1e-9) | (u >= hi - 1e-9)).any(axis=1)
    assert s["saturated_steps"] == int(at.sum()), name


def test_attitude_metrics(run):
    name, sc, r = run
    s = r.summary
    assert _same(s["max_abs_roll"], float(np.abs(_ssa(r.eta[:, 3])).max())), name
    assert s["max_abs_pitch"] == np.abs(r.eta[:, 4]).max(), name
    assert math.isnan(s["capsize_time"]), name  # these runs stay upright
    # one thruster of eight lost: ODIN keeps every DOF actuated
    assert s["min_rank"] == 6 and math.isnan(s["rank_loss_time"]), name
    assert s["given_up_time"].shape == (6,) and np.isnan(s["given_up_time"]).all(), name
    # a fully actuated vehicle has no passive DOF, so no range to leave
    assert np.isnan(s["passive_exceeded_time"]).all(), name


def _rolled(stop: bool) -> auvftc.Result:
    """A run commanded to roll to 67°: it settles near 63°, past the default ±60°."""
    sc = _pipelines()["robust"].replace(
        trajectory=auvftc.Constant(value=(0, 0, 0, math.radians(67.0), 0, 0)), t_final=20.0,
        attitude_limits=auvftc.AttitudeLimits(stop=stop))
    return auvftc.simulate(sc)


def test_capsize_time_is_the_first_step_past_the_range():
    r = _rolled(stop=False)
    assert r.finished
    s = r.summary
    past = np.abs(_ssa(r.eta[:, 3])) > math.radians(60.0)
    first = float(r.t[np.flatnonzero(past)[0]])
    assert s["capsize_time"] == first
    assert _same(s["max_abs_roll"], float(np.abs(_ssa(r.eta[:, 3])).max()))
    assert s["max_abs_roll"] > math.radians(60.0)
    # a capsize anywhere in the run is never a success, even with e in the region
    assert not s["e_in_region_after"] and not s["in_region_after"]
    assert not s["e_recovered"] and not s["z1_recovered"]
    stopped = _rolled(stop=True)
    assert stopped.status == "capsized" and stopped.status.quantity == "roll"
    # the check follows the integration step: the run stops one interval after the last
    # logged state inside the range, at the state that left it
    assert stopped.status.t == pytest.approx(first, abs=1e-9)
    assert stopped.summary["capsize_time"] == stopped.status.t
    assert abs(stopped.status.value) > math.radians(60.0) >= np.abs(
        _ssa(stopped.eta[:, 3])).max()
    assert stopped.summary["max_abs_roll"] == abs(stopped.status.value)


def test_every_summary_metric_is_checked(run):
    """A metric added to the summary must be added to these checks."""
    _, _, r = run
    checked = {
        "steps", "region", "max_abs_z1_after", "in_region_fraction", "in_region_after",
        "time_to_enter", "z1_recovered", "max_abs_e_after", "e_in_region_fraction",
        "e_in_region_after", "e_time_to_enter", "e_recovered", "fault_onset", "recovery_from",
        "energy_abs32", "energy_sq", "max_abs_u_cmd", "max_abs_u", "max_abs_u_applied",
        "constraint_active_steps", "u_limit_violations", "degraded_steps", "max_unattainable",
        "nav_error_rms", "max_abs_nav_error", "nu_nav_error_rms", "saturated_steps",
        "max_abs_roll", "max_abs_pitch", "capsize_time", "min_rank", "rank_loss_time",
        "given_up_time", "passive_exceeded_time",
    }
    assert set(r.summary) == checked
