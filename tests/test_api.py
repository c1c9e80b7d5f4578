"""The Python API: scenarios as data (replace, TOML, JSON), results (arrays, .npz), errors."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import auvftc

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_every_paper_scenario_is_valid_and_named():
    assert len(auvftc.PAPER_SCENARIOS) == len(set(auvftc.PAPER_SCENARIOS)) >= 20
    for name in auvftc.PAPER_SCENARIOS:
        sc = auvftc.paper_scenario(name)
        assert sc.name == name
        sc.validate()


def test_scenario_is_frozen_and_replace_changes_a_field():
    sc = auvftc.paper_scenario("ellipse-case1")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.t_final = 5.0  # type: ignore[misc]
    short = sc.replace(t_final=5.0)
    assert short.t_final == 5.0 and sc.t_final == 100.0
    assert dataclasses.replace(sc, seed=3).seed == 3
    assert auvftc.simulate(short, log=False).summary["steps"] == 500


def test_paper_defaults_come_from_the_core():
    c = auvftc.Backstepping()
    assert c.eps1 == (0.3, 0.3, 0.3, 0.15, 0.15, 0.15)
    assert c.eps2 == (0.5, 0.5, 0.5, 0.25, 0.25, 0.25)
    assert (c.g1, c.g2, c.k, c.omega_n, c.xi) == (2.0, 5.0, 1.0, 3.0, 0.7)
    assert c.gamma[3] == (0.5, 0.5, 0.5, 0.05, 0.05, 0.05)
    b = auvftc.Backstepping.beaver2()
    assert b.eps1 == (0.1,) and b.gamma[3] == (0.005,)
    v = auvftc.Fossen6Vehicle.odin()
    assert v.mass == 125.0 and math.isclose(v.buoyancy - v.weight, 10.0)
    assert auvftc.Thrusters.odin().count == 8


def test_json_and_toml_roundtrip():
    sc = auvftc.paper_scenario("ellipse-case3")
    assert auvftc.Scenario.from_json(sc.to_json()) == sc
    back = auvftc.Scenario.from_dict(auvftc._toml.loads(sc.to_toml()))
    assert back == sc


def test_example_toml_scenario_runs():
    sc = auvftc.Scenario.from_toml(EXAMPLES / "thruster3_stuck.toml")
    assert sc.name == "ellipse-thruster3-stuck" and sc.t_final == 60.0
    assert sc.controller.eps1[0] == 0.2 and sc.controller.g2 == 5.0  # merged with the base
    assert isinstance(sc.faults[2], auvftc.Stuck) and isinstance(sc.faults[0], auvftc.Eq27)
    assert sc.current.onset == 10.0 and sc.current.enabled
    r = auvftc.simulate(sc)
    # the paper's form holds z1 in its region but rolls the vehicle past ±60°: capsized
    assert r.status == "capsized" and r.status.quantity == "roll", r.status
    assert r.status.t == pytest.approx(35.69) and r.summary["capsize_time"] == r.status.t
    assert np.all(r.u_applied[r.t >= 30.0, 2] == 0.0)
    assert not r.summary["in_region_after"] and not r.summary["e_in_region_after"]
    assert np.all(r.current[r.t < 10.0] == 0.0)


def test_result_arrays_and_npz_roundtrip(tmp_path):
    r = auvftc.simulate(auvftc.paper_scenario("ellipse-case2").replace(t_final=5.0))
    n = len(r.t)
    assert n == 500 and r.eta.shape == (n, 6) and r.z1.shape == (n, 6)
    assert r.u_cmd.shape == (n, 8) and r.u_applied.shape == (n, 8) and r.rho_hat.shape == (n, 4, 6)
    assert r.status == "finished"
    path = r.save(tmp_path / "run")
    assert path.suffix == ".npz" and path.exists()
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary file left behind
    back = auvftc.Result.load(path)
    assert back.scenario == r.scenario and back.status == "finished"
    for k, v in r.arrays.items():
        np.testing.assert_array_equal(back[k], v)
    assert back.summary["energy_sq"] == r.summary["energy_sq"]


def test_yaw_results_are_2d_per_dof():
    r = auvftc.simulate(auvftc.paper_scenario("beaver-yaw1-eq26").replace(t_final=2.0))
    assert r.eta.shape == (200, 1) and r.u_applied.shape == (200, 2) and r.t.shape == (200,)


@pytest.mark.parametrize("change,exc,match", [
    ({"dt": -0.01}, auvftc.ParameterError, "`dt`"),
    ({"t_final": float("nan")}, auvftc.ParameterError, "`t_final`"),
    ({"eta0": (0.0, 0.0)}, auvftc.ParameterError, "eta0"),
    ({"uncertainty": 0.0}, auvftc.ParameterError, "uncertainty"),
    ({"substeps": 0}, auvftc.ParameterError, "substeps"),
])
def test_bad_scenario_fields_raise_named_errors(change, exc, match):
    sc = auvftc.paper_scenario("ellipse-case1").replace(**change)
    with pytest.raises(exc, match=match):
        auvftc.simulate(sc)


def test_unknown_paper_scenario_lists_the_names():
    with pytest.raises(auvftc.ParameterError, match="ellipse-case1"):
        auvftc.paper_scenario("ellipse-case9")


def test_bad_toml_is_a_scenario_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('base = "ellipse-case1"\n[controller]\ng1 = "two"\n')
    with pytest.raises(auvftc.ScenarioError, match="controller.g1"):
        auvftc.simulate(auvftc.Scenario.from_toml(p))
    p.write_text("name = [unclosed\n")
    with pytest.raises(auvftc.ScenarioError):
        auvftc.Scenario.from_toml(p)
