"""Attitude is a verdict: a run whose roll or pitch leaves the scenario's ``attitude_limits``
has capsized, is never a success, and Monte Carlo counts it apart from divergences."""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc.montecarlo import Choice, monte_carlo

BASE = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=20.0)


def _roll_to(deg: float, limits: auvftc.AttitudeLimits | None = None) -> auvftc.Result:
    """The robust pipeline commanded to hold roll at `deg`: it settles about 4° short of it
    (61° -> 57.1°, 67° -> 63.1°), with no other motion."""
    sc = BASE.replace(trajectory=auvftc.Constant(value=(0, 0, 0, math.radians(deg), 0, 0)))
    if limits is not None:
        sc = sc.replace(attitude_limits=limits)
    return auvftc.simulate(sc, log=False)


def test_the_default_range_is_60_degrees_either_way():
    assert auvftc.AttitudeLimits() == auvftc.AttitudeLimits(max_roll=60.0, max_pitch=60.0,
                                                            stop=True)
    assert BASE.attitude_limits == auvftc.AttitudeLimits()
    # 57° of roll is upright, 63° capsized ...
    upright, over = _roll_to(61.0), _roll_to(67.0)
    assert upright.status == "finished"
    assert 54.0 < math.degrees(upright.summary["max_abs_roll"]) < 60.0
    assert over.status == "capsized" and over.status.quantity == "roll"
    assert over.status.info["limit"] == pytest.approx(math.radians(60.0))
    assert over.status.value > math.radians(60.0)
    # ... and a 10 % move of the default either way changes one of the two verdicts
    assert _roll_to(61.0, auvftc.AttitudeLimits(max_roll=54.0)).status == "capsized"
    assert _roll_to(67.0, auvftc.AttitudeLimits(max_roll=66.0)).status == "finished"


def test_pitch_has_its_own_limit():
    sc = BASE.replace(trajectory=auvftc.Constant(value=(0, 0, 0, 0, math.radians(40.0), 0)))
    assert auvftc.simulate(sc, log=False).status == "finished"
    tight = auvftc.simulate(sc.replace(attitude_limits=auvftc.AttitudeLimits(max_pitch=30.0)),
                            log=False)
    assert tight.status == "capsized" and tight.status.quantity == "pitch"
    assert "pitch" in str(tight.status) and "±30.0°" in str(tight.status)


def test_a_turn_over_is_caught_on_its_way_round():
    # roll is judged as the smallest signed angle: 350° is -10°, upright
    sc = BASE.replace(eta0=(0, 0, 0, math.radians(350.0), 0, 0), t_final=5.0)
    r = auvftc.simulate(sc, log=False)
    assert r.status == "finished"
    assert math.degrees(r.summary["max_abs_roll"]) == pytest.approx(10.0, abs=1e-6)
    # a vehicle spun about its x axis at 3 rad/s crosses ±60° within a second, while the law
    # brakes it
    spun = BASE.replace(nu0=(0, 0, 0, 3.0, 0, 0), t_final=5.0)
    r = auvftc.simulate(spun, log=False)
    assert r.status == "capsized" and r.status.t < 1.0, r.status


def test_flagged_capsizes_run_on_and_never_succeed():
    r = _roll_to(67.0, auvftc.AttitudeLimits(stop=False))
    s = r.summary
    assert r.status == "finished" and r.finished
    assert math.isfinite(s["capsize_time"]) and 0.0 < s["capsize_time"] < 20.0
    assert not (s["in_region_after"] or s["e_in_region_after"] or s["z1_recovered"]
                or s["e_recovered"])


def test_limits_are_validated_at_the_boundary():
    for field, value in (("max_roll", 0.0), ("max_roll", 181.0), ("max_pitch", 90.0),
                         ("max_pitch", -5.0)):
        sc = BASE.replace(attitude_limits=auvftc.AttitudeLimits(**{field: value}))
        with pytest.raises(auvftc.ParameterError, match=f"attitude_limits.{field}"):
            sc.validate()
    with pytest.raises(auvftc.ParameterError, match=r"eta0\[4\].*attitude_limits"):
        BASE.replace(eta0=(0, 0, 0, 0, math.radians(65.0), 0)).validate()
    with pytest.raises(auvftc.ParameterError, match="attitude_limits"):
        BASE.replace(attitude_limits=45.0)


def test_toml_form(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('base = "ellipse-case1"\n[attitude_limits]\nmax_roll = 45.0\nstop = false\n')
    sc = auvftc.Scenario.from_toml(p)
    assert sc.attitude_limits == auvftc.AttitudeLimits(max_roll=45.0, max_pitch=60.0,
                                                       stop=False)
    assert auvftc.Scenario.from_dict(auvftc._toml.loads(sc.to_toml())) == sc
    p.write_text('base = "ellipse-case1"\n[attitude_limits]\nmax_rol = 45.0\n')
    with pytest.raises(auvftc.ScenarioError, match="max_rol"):
        auvftc.Scenario.from_toml(p)


def test_a_rank_loss_gives_up_position_and_keeps_the_attitude():
    two = BASE.replace(t_final=100.0).with_fault(2, auvftc.TotalFailure(onset=30.0)).with_fault(
        3, auvftc.TotalFailure(onset=40.0))
    r = auvftc.simulate(two)
    s = r.summary
    # thrusters 2 and 3 (horizontal) lost: surge and yaw share one direction, rank 5; the
    # estimate declares the second loss within 0.2 s of its onset, and the allocator gives up
    # surge then (roll, pitch, yaw, heave, sway kept): the vehicle stays upright and keeps
    # every other DOF in its region, where it used to capsize at 44.23 s (pitch 60.1 deg)
    assert s["min_rank"] == 5 and 40.0 < s["rank_loss_time"] < 40.2
    assert s["given_up_time"][0] == s["rank_loss_time"]
    assert np.isnan(s["given_up_time"][1:]).all()
    assert r.status == "finished" and math.isnan(s["capsize_time"])
    assert math.degrees(max(s["max_abs_roll"], s["max_abs_pitch"])) < 10.5
    after = r.t >= 55.0
    ratio = np.abs(r.e[after]).max(axis=0) / np.asarray(two.controller.eps1)
    assert (ratio[1:] < 1.0).all() and ratio[0] > 10.0, ratio
    assert not s["e_recovered"]  # surge is given up, and the verdict says so
    # the paper's allocator is never told: no rank loss, nothing given up, and it capsizes
    p = auvftc.simulate(two.paper_form(), log=False)
    assert p.summary["min_rank"] == 6 and math.isnan(p.summary["rank_loss_time"])
    assert np.isnan(p.summary["given_up_time"]).all()
    assert p.status == "capsized" and "note" not in p.status.info


def test_a_diagonal_pair_lost_gives_up_surge_and_sway_and_stays_upright():
    # thrusters 1 and 3 lost at 40 s and 49 s: the two left (0 and 2) push surge and sway in a
    # fixed proportion. Sway is given up (outside the span), and surge with it: serving surge
    # would push sway as hard (docs/verdicts.md, "Rank loss"). With surge kept this draw
    # capsized (roll past 60 deg, 2 s after the second loss); now it finishes with the attitude
    # near its start.
    two = BASE.replace(t_final=100.0, uncertainty=0.95, seed=1705089873,
                       recovery_window=24.0).with_fault(
        1, auvftc.TotalFailure(onset=40.0)).with_fault(3, auvftc.TotalFailure(onset=49.0))
    r = auvftc.simulate(two)
    s = r.summary
    assert s["min_rank"] == 5 and 49.0 < s["rank_loss_time"] < 49.2
    assert s["given_up_time"][0] == s["given_up_time"][1] == s["rank_loss_time"]
    assert np.isnan(s["given_up_time"][2:]).all()
    assert r.status == "finished"
    assert math.degrees(max(s["max_abs_roll"], s["max_abs_pitch"])) < 10.5
    # heave and the attitude stay in their region once the transient of the loss is over
    after = r.t >= 49.0 + two.recovery_window
    ratio = np.abs(r.e[after]).max(axis=0) / np.asarray(two.controller.eps1)
    assert (ratio[2:] < 1.0).all(), ratio


def test_monte_carlo_counts_capsizes_apart_from_divergences():
    sc = BASE.replace(trajectory=auvftc.Constant(value=(0, 0, 0, 0, 0, 0)), t_final=5.0,
                      nu0=(0.0,) * 6)
    study = monte_carlo(sc, [Choice("nu0[3]", [0.0, 3.0])], n_runs=12, seed=3, threads=2,
                        progress=False)
    spun = np.asarray(study.samples[:, 0]) == 3.0
    assert spun.any() and (~spun).any()
    assert list(study.status[spun]) == ["capsized"] * int(spun.sum())
    assert study.counts["capsized"] == int(spun.sum())
    assert study.capsize_rate == spun.mean()
    assert study.divergence_rate == 0.0
    assert study.success_rate <= 1.0 - spun.mean()
    assert "capsized" in _core.MONTE_CARLO_STATUS_NAMES


def test_a_plant_session_ends_at_a_capsize():
    # no thrust: from 55° of roll at 3 rad/s the vehicle rolls on past 60° before the
    # damping stops it (from 10° it peaks near 31°)
    p = auvftc.Plant(BASE.replace(eta0=(0, 0, 0, math.radians(55.0), 0, 0),
                                  nu0=(0, 0, 0, 3.0, 0, 0)))
    zero = np.zeros(BASE.n_thrusters)
    alive = True
    for _ in range(300):
        p.step(zero)
        if p.status["status"] != "finished":
            alive = False
            break
    assert not alive
    assert p.status["status"] == "capsized" and p.status["quantity"] == "roll"


def test_the_capsize_study_claims_hold_on_fresh_draws():
    """docs/verdicts.md, on 8 fresh draws per case (the doc's table: 200 per case): losing two
    of ODIN's horizontal thrusters no longer capsizes it (the allocator gives up the lost
    direction and keeps the attitude) and is still no success (that position is given up), one
    of eight never capsizes, and the widest range reproduces the old verdict (no capsize status
    at all)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "capsize_study.py"
    spec = importlib.util.spec_from_file_location("capsize_study", path)
    assert spec is not None and spec.loader is not None
    C = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(C)
    out = C.study(runs=8, seed=7)
    two, single = out["odin-two-horizontal-lost"], out["odin-single-fault"]
    assert sum(r["new_status"] == "capsized" for r in two) == 0
    assert not any(r["new_success"] for r in two)
    assert all(r["new_status"] != "capsized" and r["new_success"] for r in single)
    assert all(r["old_status"] != "capsized" for rows in out.values() for r in rows)
    rex = out["rexrov-far-start-fault"]
    # a capsize is never a success; an upright recovered run is one under both verdicts
    for r in rex:
        assert not (r["new_status"] == "capsized" and r["new_success"])
        assert r["new_success"] == (r["old_success"] and r["new_status"] != "capsized")
    assert "| `odin-two-horizontal-lost` | 200 |" in (
        path.parent / "verdicts.md").read_text(encoding="utf-8")
