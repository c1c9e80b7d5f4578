"""Paths from samples and waypoints (``auvftc.Sampled``, ``auvftc.Waypoints``).

The paper's ellipse given as samples (0.1 s apart, on and off the control grid) is tracked by
``robust()`` as well as the analytic ellipse; a sampled helix and a waypoint path are tracked
inside the region; every bad input is refused naming its parameter; the TOML form reads and
writes; the path figure shows the samples or waypoints.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvftc
from auvftc import ParameterError, ScenarioError

CASE1 = auvftc.paper_scenario("ellipse-case1")


def ellipse_samples(dt: float, t0: float, t_end: float) -> auvftc.Sampled:
    """The paper's ellipse (a 6 m, b 3 m, 0.15 rad/s, z = -0.2 x) sampled every `dt` s from
    `t0` (s) to past `t_end`."""
    tr = CASE1.trajectory
    t = t0 + dt * np.arange(int(math.ceil((t_end - t0) / dt)) + 2)
    x = tr.a * (1 - np.cos(tr.omega * t))
    z = np.zeros_like(t)
    return auvftc.Sampled(t, np.stack([x, tr.b * np.sin(tr.omega * t), tr.z_ratio * x,
                                       z, z, z], axis=1))


def summary(sc: auvftc.Scenario) -> dict:
    r = auvftc.simulate(sc, log=False)
    assert r.status.name == "finished", r.status_info
    return r.summary


@pytest.mark.parametrize("t0", [0.0, 0.037])
def test_a_sampled_ellipse_is_tracked_as_well_as_the_analytic_one(t0: float) -> None:
    """No fault, robust(): the samples (0.1 s apart, phase t0) give the analytic form's max |e|
    per DOF to 3 mm and the same in-region fraction; the old linear form, same samples, loses
    the path (on the grid: 0.5 % of the steps in region, |u_cmd| up to 26.7 kN)."""
    base = CASE1.robust()
    want = summary(base)
    got = summary(base.replace(trajectory=ellipse_samples(0.1, t0, base.t_final)))
    np.testing.assert_allclose(got["max_abs_e_after"], want["max_abs_e_after"], atol=3e-3)
    assert want["e_in_region_fraction"] == 1.0
    assert got["e_in_region_fraction"] == 1.0 and got["e_in_region_after"]
    assert got["max_abs_u_cmd"] < 1.05 * want["max_abs_u_cmd"]
    lin = auvftc.simulate(base.replace(trajectory=ellipse_samples(0.1, t0, base.t_final)
                                       .replace(interpolation="linear")), log=False)
    assert lin.summary["e_in_region_fraction"] < 0.5


def test_a_sampled_ellipse_with_a_fault_is_tracked_as_the_analytic_one() -> None:
    """ellipse-case1 with thruster 4 failed at 30 s (robust, 120 s): samples 0.1 s apart at
    phase 0.037 s recover as the analytic form does, to 5 mm of max |e| after recovery."""
    base = CASE1.robust().replace(t_final=120.0).with_fault(4, auvftc.TotalFailure(onset=30.0))
    want = summary(base)
    got = summary(base.replace(trajectory=ellipse_samples(0.1, 0.037, base.t_final)))
    np.testing.assert_allclose(got["max_abs_e_after"], want["max_abs_e_after"], atol=5e-3)
    assert got["e_recovered"] == want["e_recovered"] and got["z1_recovered"]


def helix(dt: float, t_end: float) -> auvftc.Sampled:
    """A descending helix: radius 5 m, 0.1 rad/s (0.5 m/s), 0.05 m/s down, heading along the
    path; the yaw samples wrapped to [-pi, pi) (they cross +-pi every lap)."""
    t = np.arange(0.0, t_end + 2 * dt, dt)
    w = 0.1
    yaw = (w * t + math.pi / 2 + math.pi) % (2 * math.pi) - math.pi
    z = np.zeros_like(t)
    return auvftc.Sampled(t, np.stack([5 * np.sin(w * t), 5 * (1 - np.cos(w * t)), 0.05 * t,
                                       z, z, yaw], axis=1))


@pytest.mark.parametrize("dt", [0.01, 0.1])
def test_a_sampled_helix_is_tracked_in_the_region(dt: float) -> None:
    """robust() on the sampled helix (with the yaw wrapped in the samples) stays in the
    region on e = eta - eta_d after the transient; with the old linear segments (no unwrap,
    a pulse at each sample) the same samples lose the vehicle (the pitch runs away: at 31 s
    for 0.01 s spacing, at 77 s for 0.1 s)."""
    sc = CASE1.robust().replace(trajectory=helix(dt, 100.0), name="helix")
    s = summary(sc)
    region = np.asarray(sc.metric_region)
    assert s["e_in_region_after"], s["max_abs_e_after"]
    assert np.all(np.asarray(s["max_abs_e_after"]) < 0.7 * region), s["max_abs_e_after"]
    assert s["max_abs_u_cmd"] < 200.0
    lin = auvftc.simulate(sc.replace(trajectory=sc.trajectory.replace(interpolation="linear")),
                          log=False)
    assert lin.status.name != "finished" and not lin.summary["e_in_region_after"], \
        lin.status_info


def lawnmower(speed: float) -> auvftc.Waypoints:
    """Three 12 m legs and two 4 m turns at 2 m depth, heading 0."""
    pts = [(0, 0, 2), (12, 0, 2), (12, 4, 2), (0, 4, 2), (0, 8, 2), (12, 8, 2)]
    return auvftc.Waypoints([(*p, 0.0, 0.0, 0.0) for p in pts], speed=speed)


def test_waypoints_are_timed_by_chord_length_and_tracked() -> None:
    """Legs of 12, 4, 12, 4, 12 m (44 m) at 0.4 m/s, 0.05 m/s^2: 8 s (1.6 m) up to speed,
    then 0.4 m/s, braking over the last 1.6 m: 118 s in all."""
    wp = lawnmower(0.4)
    assert wp.leg_times() == pytest.approx((0.0, 8 + 10.4 / 0.4, 8 + 14.4 / 0.4,
                                            8 + 26.4 / 0.4, 8 + 30.4 / 0.4, 118.0))
    sc = CASE1.robust().replace(trajectory=wp, eta0=(0.0, 0.0, 2.0, 0.0, 0.0, 0.0),
                                t_final=130.0, name="lawnmower")
    r = auvftc.simulate(sc)
    assert r.status.name == "finished"
    assert r.summary["e_in_region_after"], r.summary["max_abs_e_after"]
    # it passes each waypoint at its time and stops at the last one
    for tk, p in zip(wp.leg_times(), wp.points):
        k = int(round(tk / sc.dt))
        np.testing.assert_allclose(r.eta_d[k, :3], p[:3], atol=1e-9)
    np.testing.assert_allclose(r.eta_d[-1, :3], wp.points[-1][:3], atol=1e-12)
    # at rest at both ends; the profile holds at the waypoints, between them the spline's
    # speed: on the first 12 m leg a median 0.46 m/s, and up to 30 % above the cruise speed
    # where it rounds the right-angle turns
    v = np.linalg.norm(np.diff(r.eta_d[:, :3], axis=0), axis=1) / sc.dt
    assert v[0] < 0.01 and v[-1] == 0.0
    assert 0.4 < v.max() < 0.53
    assert 0.4 < np.median(v[(r.t[1:] > 10) & (r.t[1:] < 30)]) < 0.5


def test_waypoints_with_times_pass_at_those_times() -> None:
    pts = [(0, 0, 0, 0, 0, 0), (2, 0, 0, 0, 0, 0), (2, 2, 0, 0, 0, 1.0)]
    wp = auvftc.Waypoints(pts, times=(0.0, 10.0, 25.0))
    assert wp.leg_times() == (0.0, 10.0, 25.0)
    sc = CASE1.robust().replace(trajectory=wp, eta0=(0.0,) * 6, t_final=30.0)
    r = auvftc.simulate(sc)
    np.testing.assert_allclose(r.eta_d[1000], pts[1], atol=1e-12)
    np.testing.assert_allclose(r.eta_d[2500], pts[2], atol=1e-12)


def test_the_defaults_are_pinned() -> None:
    """A user's samples are cubic unless asked; linear stays selectable; the speed profile's
    acceleration is 0.05 m/s^2 (a 12 m leg at 0.4 m/s: 8 s to speed, 1.6 m)."""
    s = auvftc.Sampled((0.0, 1.0), ((0.0,), (1.0,)))
    assert s.interpolation == "cubic" and s.to_dict()["interpolation"] == "cubic"
    assert auvftc.scenario.INTERPOLATIONS == ("cubic", "linear")
    assert auvftc.scenario.WAYPOINT_ACCEL == 0.05
    assert auvftc.Waypoints([(0.0,) * 6, (12.0,) + (0.0,) * 5], speed=0.4).leg_times() == \
        pytest.approx((0.0, 2 * 8 + 8.8 / 0.4))
    assert lawnmower(0.44).leg_times()[1] == pytest.approx(
        0.44 / 0.05 + (12 - 0.44**2 / 0.1) / 0.44)
    assert "times" not in lawnmower(0.4).to_dict()


def test_samples_of_a_cubic_are_reproduced_between_them() -> None:
    """The core's spline through a cubic sampled at irregular times gives the cubic (a 1-DOF
    yaw scenario, paper's form, eta_d logged at every step)."""
    yaw = auvftc.paper_scenario("beaver-yaw1-eq26")
    t = np.cumsum(np.r_[0.0, 0.05 + 0.3 * np.abs(np.sin(np.arange(60)))])
    f = 0.2 + 0.05 * t - 0.004 * t**2 + 0.0001 * t**3
    sc = yaw.replace(trajectory=auvftc.Sampled(t, f[:, None]), t_final=float(t[-1]) - 0.1)
    r = auvftc.simulate(sc)
    want = 0.2 + 0.05 * r.t - 0.004 * r.t**2 + 0.0001 * r.t**3
    np.testing.assert_allclose(r.eta_d[:, 0], want, atol=1e-10)


BAD = {
    "one sample": (lambda: auvftc.Sampled((0.0,), ((1.0,),)), "at least 2"),
    "times not increasing": (lambda: auvftc.Sampled((0.0, 1.0, 1.0), ((0.0,),) * 3),
                             "trajectory.t[2]"),
    "times and rows": (lambda: auvftc.Sampled((0.0, 1.0, 2.0), ((0.0,),) * 2),
                       "3 times for 2 rows"),
    "nan value": (lambda: auvftc.Sampled((0.0, 1.0), ((0.0,), (math.nan,))),
                  "trajectory.values[1][0]"),
    "inf time": (lambda: auvftc.Sampled((0.0, math.inf), ((0.0,), (1.0,))), "trajectory.t[1]"),
    "ragged rows": (lambda: auvftc.Sampled((0.0, 1.0), ((0.0, 1.0), (1.0,))),
                    "trajectory.values[1]"),
    "interpolation": (lambda: auvftc.Sampled((0.0, 1.0), ((0.0,), (1.0,)),
                                             interpolation="spline"), "['cubic', 'linear']"),
    "one waypoint": (lambda: auvftc.Waypoints([(0.0,)], speed=1.0), "at least 2"),
    "speed zero": (lambda: auvftc.Waypoints([(0.0,), (1.0,)], speed=0.0),
                   "trajectory.speed"),
    "speed negative": (lambda: auvftc.Waypoints([(0.0,), (1.0,)], speed=-1.0), "> 0"),
    "accel zero": (lambda: auvftc.Waypoints([(0.0,), (1.0,)], speed=1.0, accel=0.0),
                   "trajectory.accel"),
    "speed and times": (lambda: auvftc.Waypoints([(0.0,), (1.0,)], speed=1.0, times=(0, 1)),
                        "exactly one of"),
    "neither": (lambda: auvftc.Waypoints([(0.0,), (1.0,)]), "exactly one of"),
    "repeated waypoint": (lambda: auvftc.Waypoints([(1.0,) * 6, (1.0,) * 6], speed=1.0),
                          "trajectory.points[1]"),
    "waypoint times": (lambda: auvftc.Waypoints([(0.0,), (1.0,)], times=(1.0, 0.5)),
                       "trajectory.times[1]"),
    "waypoint time count": (lambda: auvftc.Waypoints([(0.0,), (1.0,)], times=(0.0, 1.0, 2.0)),
                            "one time per waypoint"),
    "nan waypoint": (lambda: auvftc.Waypoints([(0.0,), (math.nan,)], speed=1.0),
                     "trajectory.points[1][0]"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_paths_are_refused_naming_the_parameter(case: str) -> None:
    build, text = BAD[case]
    with pytest.raises(ParameterError) as info:
        build()
    assert text in str(info.value), str(info.value)


def test_the_core_refuses_a_bad_path_from_json_naming_it() -> None:
    """The same checks in the core, for a scenario that reaches it without the Python classes
    (its JSON form)."""
    d = CASE1.to_dict()
    d["trajectory"] = {"kind": "waypoints", "points": [[0.0] * 6, [1.0] + [0.0] * 5],
                       "speed": -2.0}
    with pytest.raises(ParameterError, match="trajectory.speed"):
        auvftc._core.validate_scenario(__import__("json").dumps(d))
    d["trajectory"] = {"kind": "sampled", "t": [0.0, 2.0, 1.0], "values": [[0.0] * 6] * 3}
    with pytest.raises(ParameterError, match=r"trajectory.t\[2\]"):
        auvftc._core.validate_scenario(__import__("json").dumps(d))


def test_toml_forms_read_and_write(tmp_path) -> None:
    text = """
base = "ellipse-case1"
guidance = "robust"
t_final = 40.0

[trajectory]
kind = "waypoints"
points = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [6.0, 0.0, 1.0, 0.0, 0.0, 0.0],
          [6.0, 6.0, 1.0, 0.0, 0.0, 0.0]]
speed = 0.5
"""
    p = tmp_path / "wp.toml"
    p.write_text(text)
    sc = auvftc.Scenario.from_toml(p)
    assert isinstance(sc.trajectory, auvftc.Waypoints) and sc.trajectory.speed == 0.5
    # 10 s up to 0.5 m/s over 2.5 m, as long to stop: the chord length / 0.5 m/s + 10 s
    assert sc.trajectory.leg_times()[-1] == pytest.approx((math.hypot(6, 1) + 6) / 0.5 + 10)
    q = tmp_path / "back.toml"
    q.write_text(sc.to_toml())
    back = auvftc.Scenario.from_toml(q)
    assert back.trajectory == sc.trajectory
    lin = sc.replace(trajectory=auvftc.Sampled((0.0, 5.0), ((0.0,) * 6, (1.0,) + (0.0,) * 5),
                                               interpolation="linear"))
    q.write_text(lin.to_toml())
    assert auvftc.Scenario.from_toml(q).trajectory.interpolation == "linear"
    r = auvftc.simulate(sc)
    assert r.status.name == "finished" and r.summary["e_in_region_after"]
    bad = text.replace("speed = 0.5", "speed = 0.5\ntimes = [0.0, 1.0, 2.0]")
    p.write_text(bad)
    with pytest.raises((ParameterError, ScenarioError), match="exactly one of"):
        auvftc.Scenario.from_toml(p)


def test_the_path_figure_shows_samples_and_waypoints() -> None:
    from auvftc import plots

    samples = ellipse_samples(0.1, 0.037, 100.0)
    sc = CASE1.robust().replace(trajectory=samples, t_final=40.1)
    fig = plots.figure_path(auvftc.simulate(sc))
    # the 401 samples of the run's 40.1 s, at most MAX_SAMPLE_MARKERS (400) drawn: 1 in 2
    coll = [c for c in fig.axes[0].collections if c.get_label().startswith("samples")]
    assert len(coll) == 1, [c.get_label() for c in fig.axes[0].collections]
    assert coll[0].get_label() == f"samples ({len(samples.t)}, cubic), 1 in 2 drawn"
    assert len(coll[0].get_offsets()) == 201
    assert plots.MAX_SAMPLE_MARKERS == 400
    wp = lawnmower(0.4)
    sc = CASE1.robust().replace(trajectory=wp, eta0=(0.0, 0.0, 2.0, 0.0, 0.0, 0.0),
                                t_final=20.0)
    fig = plots.figure_path(auvftc.simulate(sc))
    coll = [c for c in fig.axes[0].collections if c.get_label() == "waypoints (6)"]
    assert len(coll) == 1 and len(coll[0].get_offsets()) == 6
    fig = plots.figure_path(auvftc.simulate(CASE1.replace(t_final=5.0)))
    assert not any("samples" in c.get_label() or "waypoints" in c.get_label()
                   for c in fig.axes[0].collections)
