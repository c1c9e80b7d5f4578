"""Monte Carlo metrics come from the core's Summary description: every field of the single-run
summary is a per-run column, bit for bit; the rates agree with the columns; the divergence kind
is recorded. The tests loop over the summary's keys, so a new Summary field is checked with no
edit here."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc.montecarlo import (
    DIVERGED_KIND_NAMES,
    METRICS,
    Choice,
    MonteCarloResult,
    Normal,
    Uniform,
    monte_carlo,
    run_scenario,
)
from auvftc.scenario import ComputedTorque

T_FINAL = 40.0  # s: past the fault at ~20 s and its 15 s recovery window
SEED = 4
N_RUNS = 12

#: Studies: a paper scenario and its dispersions (uncertainty <= 0 is invalid: those runs are
#: recorded, not run).
CASES = {
    # 6 DOF: Eq. 26 on thruster 1 and thruster 5 failed at 20 s; the literal compensation
    # diverges
    "ellipse-case2-small": [
        Uniform("uncertainty", -0.3, 1.0),
        Uniform("faults[0].onset", 15.0, 25.0),
        Choice("controller.fault_compensation", ["applied_bound", "literal"]),
        Normal("current.w_mean", -1.5, 0.3),
    ],
    # 1 DOF (yaw): Eq. 26 at 20 s, z1 and e recover
    "beaver-yaw1-eq26": [
        Uniform("uncertainty", -0.3, 1.0),
        Uniform("faults[0].onset", 15.0, 25.0),
        Uniform("eta0[0]", -0.2, 0.2),
    ],
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request) -> tuple[auvftc.Scenario, list]:
    sc = auvftc.paper_scenario(request.param).replace(t_final=T_FINAL)
    return sc, CASES[request.param]


@pytest.fixture(scope="module")
def scenario(case) -> auvftc.Scenario:
    return case[0]


@pytest.fixture(scope="module")
def study(case) -> MonteCarloResult:
    sc, disp = case
    return monte_carlo(sc, disp, n_runs=N_RUNS, seed=SEED, threads=2, progress=False)


@pytest.fixture(scope="module")
def singles(case, study) -> dict[int, auvftc.Result]:
    """The single simulations of the study's valid runs, by index."""
    sc0, disp = case
    out = {}
    for i in range(N_RUNS):
        sc, _ = run_scenario(sc0, disp, SEED, i)
        if study.status[i] == "invalid":
            with pytest.raises(auvftc.ParameterError):
                auvftc.simulate(sc, log=False)
        else:
            out[i] = auvftc.simulate(sc, log=False)
    return out


def test_the_study_mixes_statuses(study):
    c = study.counts
    assert c["finished"] > 0 and c["invalid"] > 0, c
    if study.scenario.n_dof == 6:
        assert c["diverged"] > 0, c
    else:
        assert study.recovered_rate > 0 and study.e_success_rate > 0


def test_the_metrics_are_the_summary_fields(singles):
    keys = set(next(iter(singles.values())).summary)
    assert keys == set(METRICS) == {name for name, _ in _core.SUMMARY_METRICS}


def test_every_summary_field_matches_the_single_runs(study, singles):
    assert study.metric_kinds == METRICS
    for i, r in singles.items():
        assert r.status == study.status[i]
        for key, value in r.summary.items():
            col = study.arrays[key]
            assert col.shape[0] == N_RUNS, key
            np.testing.assert_array_equal(col[i], value, err_msg=f"run {i}: {key}")
            if isinstance(value, bool):
                assert col.dtype == np.bool_, key
            elif isinstance(value, int):
                assert np.issubdtype(col.dtype, np.integer), key
            elif isinstance(value, np.ndarray):
                assert col.shape == (N_RUNS, value.size), key
            else:
                assert col.dtype == np.float64, key
        info = r.status_info
        assert study.diverged_kind[i] == info.get("kind", "none")
        if r.status == "diverged":
            assert study.diverged_t[i] == info["t"]
        else:
            assert math.isnan(study.diverged_t[i])


def test_runs_that_did_not_run_hold_nan_zero_false(study):
    bad = study.status == "invalid"
    for key, kind in study.metric_kinds.items():
        x = study.arrays[key][bad]
        if kind == "bool":
            assert not x.any(), key
        elif kind == "count":
            assert np.all(x == 0), key
        else:
            assert np.all(np.isnan(x)), key
    assert np.all(study.diverged_kind[bad] == "none")


def test_every_summary_field_reaches_the_tables(study, singles, tmp_path):
    r = next(iter(singles.values()))
    dof = study.dof_names
    expected = []
    for key, value in r.summary.items():
        if isinstance(value, np.ndarray):
            expected += [f"{key}_{d}" for d in dof[: value.size]]
        else:
            expected.append(key)
    cols = study.columns()
    assert set(expected) <= set(study.metric_columns()) <= set(cols)
    assert set(expected) <= set(study.summary()["metrics"])
    assert {"diverged_t", "diverged_kind"} <= set(cols)
    with open(study.save(tmp_path / "mc.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    assert set(expected) | {"diverged_kind"} <= set(rows[0])
    for i, row in enumerate(rows):
        assert row["diverged_kind"] == study.diverged_kind[i]
    back = MonteCarloResult.load(study.save(tmp_path / "mc.npz"))
    assert back.metric_kinds == study.metric_kinds
    assert set(back.arrays) == set(study.arrays)
    for k, a in study.arrays.items():
        np.testing.assert_array_equal(back.arrays[k], a, err_msg=k)
    assert back.rates() == pytest.approx(study.rates(), nan_ok=True)
    pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    import pandas as pd

    q = pd.read_parquet(study.save(tmp_path / "mc.parquet"))
    assert set(expected) | {"diverged_kind"} <= set(q.columns)
    assert q["diverged_kind"].tolist() == study.diverged_kind.tolist()


def test_the_rates_follow_the_columns(study, singles):
    valid = np.isin(study.status, ["finished", "diverged", "capsized"])
    n = valid.sum()
    a = study.arrays

    def frac(hit: np.ndarray) -> float:
        return np.count_nonzero(hit & valid) / n

    assert study.success_rate == frac(a["in_region_after"])
    assert study.e_success_rate == frac(a["e_in_region_after"])
    assert study.recovered_rate == frac(a["z1_recovered"] & a["e_recovered"])
    assert study.divergence_rate == frac(study.status == "diverged")
    assert study.numerical_blowup_rate == frac(study.diverged_kind == "numerical")
    assert study.physical_divergence_rate == frac(study.diverged_kind == "physical")
    assert (study.numerical_blowup_rate + study.physical_divergence_rate
            == pytest.approx(study.divergence_rate))
    assert study.capsize_rate == frac((study.status == "capsized")
                                      | np.isfinite(a["capsize_time"]))
    # ... and so the single runs
    rs = list(singles.values())
    assert study.e_success_rate == np.mean([r.summary["e_in_region_after"] for r in rs])
    assert study.recovered_rate == np.mean(
        [r.summary["z1_recovered"] and r.summary["e_recovered"] for r in rs])
    assert study.numerical_blowup_rate == np.mean(
        [r.status_info.get("kind") == "numerical" for r in rs])
    assert study.capsize_rate == np.mean([r.status == "capsized" for r in rs])
    summ = study.summary()
    for k, v in study.rates().items():
        assert summ[k] == v, k


def test_a_literal_compensation_run_blows_up_numerically():
    sc = auvftc.paper_scenario("ellipse-case2-small")
    lit = sc.replace(controller=sc.controller.replace(fault_compensation="literal"))
    single = auvftc.simulate(lit, log=False)
    assert single.status_info["kind"] == "numerical"
    r = monte_carlo(lit, [], n_runs=2, seed=1, progress=False)
    assert r.status.tolist() == ["diverged", "diverged"]
    assert r.diverged_kind.tolist() == ["numerical", "numerical"]
    assert r["diverged_kind"].tolist() == ["numerical", "numerical"]
    assert r.numerical_blowup_rate == 1.0 and r.physical_divergence_rate == 0.0
    assert r.divergence_rate == 1.0 and r.recovered_rate == 0.0
    assert np.all(r.diverged_t > 0)
    assert r.columns()["diverged_kind"].tolist() == ["numerical", "numerical"]


def test_both_divergence_kinds_are_told_apart():
    sc = auvftc.paper_scenario("ellipse-case2-small")
    lit = sc.controller.replace(fault_compensation="literal")
    disp = [Choice("controller", [lit, ComputedTorque()]),
            Choice("eta0[0]", [0.4, 2e4])]  # 20 km: outside the physical range
    short = sc.replace(t_final=8.0)
    r = monte_carlo(short, disp, n_runs=16, seed=2, progress=False)
    for i in range(r.n_runs):
        sc, _ = run_scenario(short, disp, 2, i)
        info = auvftc.simulate(sc, log=False).status_info
        assert r.diverged_kind[i] == info.get("kind", "none"), i
    kinds = set(r.diverged_kind.tolist())
    assert {"numerical", "physical"} <= kinds, kinds
    assert set(DIVERGED_KIND_NAMES) == {"none", "numerical", "physical"}
    assert (r.numerical_blowup_rate + r.physical_divergence_rate
            == pytest.approx(r.divergence_rate))


def test_an_empty_study_has_every_column(scenario):
    # monte_carlo refuses n_runs=0; the table of no run is what its validation call returns
    empty = _core.monte_carlo(scenario.to_json(), "[]", 0, 0, threads=1)
    r = MonteCarloResult._from_core(scenario, [], 0, [empty], 0.0)
    assert r.metric_kinds == METRICS
    for key, kind in METRICS.items():
        a = r.arrays[key]
        assert a.shape == ((0, scenario.n_dof) if kind == "per_dof" else (0,)), key
        assert a.dtype == {"bool": np.bool_, "count": np.int64}.get(kind, np.float64), key
    assert r.diverged_kind.shape == (0,) and math.isnan(r.recovered_rate)
