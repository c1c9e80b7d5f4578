"""Monte Carlo engine: determinism (threads, shards, Dask), agreement with single simulations,
invalid and diverged runs, exports and the command line. Short horizons (12 s) throughout."""

from __future__ import annotations

import csv
import json
from typing import Any

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc.montecarlo import (
    Choice,
    MonteCarloResult,
    Normal,
    Uniform,
    describe,
    dispersions_to_list,
    monte_carlo,
    paper_faults_preset,
    parse_disperse,
    run_scenario,
)

T_FINAL = 12.0  # s: past the 10 s transient, so the region metrics are defined


@pytest.fixture(scope="module")
def scenario() -> auvftc.Scenario:
    """ellipse-case2 (Eq. 26 on thruster 1, thruster 5 failed, current), 12 s."""
    return auvftc.paper_scenario("ellipse-case2").replace(t_final=T_FINAL)


DISPERSIONS = [
    Uniform("uncertainty", 0.5, 1.0),
    Uniform("faults[0].onset", 2.0, 11.0),
    Normal("current.w_mean", -1.5, 0.5),
    Uniform("eta0[2]", -0.6, -0.2),
    Choice("faults[4]", [auvftc.TotalFailure(onset=3.0), auvftc.NoFault()]),
]


def assert_same(a: MonteCarloResult, b: MonteCarloResult) -> None:
    assert set(a.arrays) == set(b.arrays)
    for k in a.arrays:
        assert a.arrays[k].dtype == b.arrays[k].dtype, k
        np.testing.assert_array_equal(a.arrays[k], b.arrays[k], err_msg=k)
    assert a.messages == b.messages


@pytest.fixture(scope="module")
def local(scenario: auvftc.Scenario) -> MonteCarloResult:
    return monte_carlo(scenario, DISPERSIONS, n_runs=8, seed=11, threads=2, progress=False)


def test_same_seed_same_results_on_1_and_2_threads(scenario, local):
    one = monte_carlo(scenario, DISPERSIONS, n_runs=8, seed=11, threads=1, progress=False)
    assert_same(one, local)
    assert local.n_runs == 8
    np.testing.assert_array_equal(local.index, np.arange(8))
    assert local.samples.shape == (8, len(DISPERSIONS))
    assert local.max_abs_z1_after.shape == (8, 6)
    # a different seed gives different draws
    other = monte_carlo(scenario, DISPERSIONS, n_runs=8, seed=12, threads=2, progress=False)
    assert not np.array_equal(other.samples, local.samples)


def test_sharding_is_invisible(scenario, local):
    sharded = monte_carlo(scenario, DISPERSIONS, n_runs=8, seed=11, chunk_size=3,
                          progress=False)
    assert_same(sharded, local)
    tail = _core.monte_carlo(scenario.to_json(), json.dumps(dispersions_to_list(DISPERSIONS)),
                             3, 11, threads=1, start_index=5)
    np.testing.assert_array_equal(tail["energy_sq"], local.energy_sq[5:])
    np.testing.assert_array_equal(tail["samples"], local.samples[5:])


def test_dask_local_cluster_gives_the_local_result(scenario, local):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            res = monte_carlo(scenario, DISPERSIONS, n_runs=8, seed=11, client=client,
                              chunk_size=3, progress=False)
            assert_same(res, local)
            # an address works too (the default chunking)
            res2 = monte_carlo(scenario, DISPERSIONS, n_runs=8, seed=11,
                               client=cluster.scheduler_address, progress=False)
            assert_same(res2, local)


def test_dask_worker_processes_give_the_local_result_bit_for_bit(scenario, local):
    """Across process boundaries: the scenario and dispersions are pickled to two worker
    processes (each with its own hash seed and its own copy of the extension), their shards
    come back pickled; every column equals the in-process result to the bit."""
    import os

    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            pids = set(client.run(os.getpid).values())
            assert len(pids) == 2 and os.getpid() not in pids
            res = monte_carlo(scenario, DISPERSIONS, n_runs=8, seed=11, client=client,
                              chunk_size=3, progress=False)
            assert_same(res, local)


def _loop(scenario, dispersions, seed, n) -> list[Any]:
    out = []
    for i in range(n):
        sc, samples = run_scenario(scenario, dispersions, seed, i)
        out.append((samples, auvftc.simulate(sc, log=False)))
    return out


def test_matches_a_loop_of_single_simulations(scenario, local):
    loop = _loop(scenario, DISPERSIONS, 11, 8)
    for i, (samples, r) in enumerate(loop):
        np.testing.assert_array_equal(samples, local.samples[i])
        assert r.status == local.status[i]
        s = r.summary
        assert s["steps"] == local.steps[i]
        for k in ("in_region_fraction", "time_to_enter", "energy_abs32", "energy_sq",
                  "max_abs_u_cmd", "max_abs_u_applied"):
            np.testing.assert_array_equal(s[k], local.arrays[k][i], err_msg=k)
        for k in ("u_limit_violations", "constraint_active_steps", "in_region_after"):
            assert s[k] == local.arrays[k][i], k
        np.testing.assert_array_equal(s["max_abs_z1_after"], local.max_abs_z1_after[i])
    # the summary statistics are those of the loop
    summ = local.summary()
    fin = [r for _, r in loop if r.finished]
    for k in ("energy_abs32", "energy_sq", "in_region_fraction", "time_to_enter"):
        assert summ["metrics"][k] == describe([r.summary[k] for r in fin]), k
    z = np.array([r.summary["max_abs_z1_after"] for r in fin])
    assert summ["metrics"]["max_abs_z1_after_yaw"] == describe(z[:, 5])
    valid = [r for _, r in loop]
    assert local.success_rate == np.mean([r.summary["in_region_after"] for r in valid])
    assert summ["counts"]["finished"] == len(fin)


def test_the_perturbed_scenario_carries_the_draws(scenario):
    sc, samples = run_scenario(scenario, DISPERSIONS, 11, 3)
    assert sc.uncertainty == samples[0]
    assert sc.faults[0].onset == samples[1]
    assert sc.current.w_mean == samples[2]
    assert sc.eta0[2] == samples[3]
    assert sc.eta0[:2] == scenario.eta0[:2]
    assert type(sc.faults[4]).__name__ == ("TotalFailure" if samples[4] == 0 else "NoFault")
    assert sc.seed == _core.monte_carlo_run_seed(11, 3)


def test_no_dispersions_runs_differ_by_their_random_streams(scenario):
    r = monte_carlo(scenario, [], n_runs=3, seed=5, progress=False)
    assert r.samples.shape == (3, 0)
    assert len(set(r.energy_sq.tolist())) == 3
    base = scenario.replace(seed=_core.monte_carlo_run_seed(5, 2))
    assert auvftc.simulate(base, log=False).summary["energy_sq"] == r.energy_sq[2]


def test_invalid_values_are_counted_not_fatal(scenario):
    short = scenario.replace(t_final=1.0)
    r = monte_carlo(short, [Uniform("uncertainty", -1.0, 1.0)], n_runs=12, seed=2,
                    progress=False)
    c = r.counts
    assert c["invalid"] > 0 and c["finished"] > 0
    assert sum(c.values()) == 12
    bad = r.status == "invalid"
    np.testing.assert_array_equal(bad, r.samples[:, 0] <= 0)
    assert np.all(r.steps[bad] == 0) and np.all(np.isnan(r.energy_sq[bad]))
    i = int(np.flatnonzero(bad)[0])
    assert "uncertainty" in r.messages[i]
    with pytest.raises(auvftc.ParameterError):
        auvftc.simulate(run_scenario(short, [Uniform("uncertainty", -1.0, 1.0)], 2, i)[0])


def test_diverged_runs_are_counted_and_the_batch_goes_on(scenario):
    short = scenario.replace(t_final=1.0)
    r = monte_carlo(short, [Choice("nu0", [[60.0, 0, 0, 0, 0, 0], [0.0] * 6])], n_runs=10,
                    seed=1, progress=False)
    div = r.status == "diverged"
    assert 0 < div.sum() < 10
    np.testing.assert_array_equal(div, r.samples[:, 0] == 0)
    assert np.all(np.isfinite(r.diverged_t[div])) and np.all(np.isnan(r.diverged_t[~div]))
    assert r.divergence_rate == div.mean()
    assert r.messages[int(np.flatnonzero(div)[0])].startswith("diverged at t = ")


def test_bad_dispersions_fail_before_any_run(scenario):
    with pytest.raises(auvftc.ParameterError, match="w_meen"):
        monte_carlo(scenario, [Normal("current.w_meen", 0, 1)], n_runs=2, progress=False)
    with pytest.raises(auvftc.ParameterError, match="low <= high"):
        monte_carlo(scenario, [Uniform("uncertainty", 1, 0)], n_runs=2, progress=False)
    with pytest.raises(auvftc.ScenarioError):
        monte_carlo(scenario, [{"path": "seed", "dist": {"kind": "beta"}}], n_runs=2,
                    progress=False)


def test_progress_logs_and_wildcards(scenario):
    calls: list[tuple[int, int]] = []
    short = scenario.replace(t_final=1.0)
    r = monte_carlo(short, paper_faults_preset(short), n_runs=4, seed=3,
                    progress=lambda d, t: calls.append((d, t)), log_indices=[2])
    assert calls[-1] == (4, 4)
    assert list(r.logs) == [2]
    summary, log = r.logs[2]
    assert log["eta"].shape == (100, 6) and summary["steps"] == 100
    sc, s = run_scenario(short, paper_faults_preset(short), 3, 2)
    j = int(s[0])  # the chosen fault table is the failing thruster
    assert type(sc.faults[j]).__name__ == "Eq27"
    assert sc.faults[j].onset == s[1] and sc.faults[j].final == s[2]
    assert all(type(f).__name__ == "NoFault" for k, f in enumerate(sc.faults) if k != j)


def test_parse_disperse():
    assert parse_disperse("faults[0].onset=uniform:10:60") == Uniform(
        "faults[0].onset", 10, 60).to_dict()
    assert parse_disperse("eta0[2]=normal:-0.4:0.1")["dist"] == {
        "kind": "normal", "mean": -0.4, "std": 0.1}
    assert parse_disperse("controller.adjust=choice:true,false")["dist"]["values"] == [
        True, False]
    with pytest.raises(auvftc.ParameterError):
        parse_disperse("uncertainty=uniform:1")


def test_save_csv_npz_parquet_and_dataframe(local, tmp_path):
    p = local.save(tmp_path / "mc.csv")
    with open(p, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8
    assert float(rows[3]["energy_sq"]) == local.energy_sq[3]
    assert rows[3]["uncertainty"] == repr(float(local.samples[3, 0]))
    back = MonteCarloResult.load(local.save(tmp_path / "mc.npz"))
    assert_same(back, local)
    assert not list(tmp_path.glob(".*.tmp*"))
    pd = pytest.importorskip("pandas")
    df = local.to_dataframe()
    assert len(df) == 8 and df["energy_sq"].tolist() == local.energy_sq.tolist()
    pytest.importorskip("pyarrow")
    q = pd.read_parquet(local.save(tmp_path / "mc.parquet"))
    assert q["faults[0].onset"].tolist() == local.samples[:, 1].tolist()


def test_cli(tmp_path, capsys):
    from auvftc.cli import main

    out = tmp_path / "study.csv"
    rc = main(["montecarlo", "ellipse-case2", "--runs", "4", "--t-final", "2", "--seed", "1",
               "--preset", "paper-faults", "--disperse", "eta0[0]=uniform:0.3:0.5",
               "--out", str(out), "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "success rate" in text and "energy_abs32" in text
    assert out.exists() and out.with_suffix(".png").stat().st_size > 10_000
    with open(out, newline="") as f:
        assert len(list(csv.DictReader(f))) == 4
