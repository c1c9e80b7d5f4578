"""Memory guards, decimated logs, up-front checks: a request sized by the user that cannot fit
raises MemoryError naming the bytes (sized before anything is allocated, never an abort);
``log_every=N`` keeps exactly every N-th row; validation does not step through the horizon;
a save format's missing dependency is reported before the study runs."""

from __future__ import annotations

import json
import re
import resource
import sys
import time

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc.montecarlo import Uniform, monte_carlo
from auvftc.montecarlo.result import check_save_path


def case2(t_final: float) -> auvftc.Scenario:
    return auvftc.paper_scenario("ellipse-case2").replace(t_final=t_final)


def row_bytes() -> int:
    """Bytes of one row of a closed-loop log of ellipse-case2 (every column, float64)."""
    log = auvftc.simulate(case2(0.02)).arrays
    # the core also logs sensor_health (6 columns) and the model-error fit's thrust_scale_hat
    # (1) and current_hat (3), NaN with perfect sensing: Result drops them
    dropped = {"sensor_health": len(auvftc.sensors.SENSORS), "thrust_scale_hat": 1,
               "current_hat": 3}
    assert not set(dropped) & set(log)
    return sum(8 * a[0].size for a in log.values()) + 8 * sum(dropped.values())


def bytes_in(msg: str) -> int:
    return int(re.search(r"needs (\d+) bytes", msg).group(1))


def test_a_log_too_large_is_a_memory_error_naming_the_bytes_not_an_abort():
    # the motivating case: 1e6 s at dt = 0.01 s, 10^8 rows (the eta column alone is 4.8 GB)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with pytest.raises(MemoryError) as e:
        auvftc.simulate(case2(1e6))
    # sized first: nothing simulated (the run would take minutes; a margin a loaded machine meets)
    assert time.perf_counter() - t0 < 5.0
    msg = str(e.value)
    assert bytes_in(msg) == 10**8 * row_bytes()
    assert "log=False" in msg and "log_every" in msg
    # nothing was allocated (maxrss in kB)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 100_000
    # the same scenario without the log runs (a shorter one here), and the interpreter lives
    assert auvftc.simulate(case2(1.0), log=False).finished


def test_the_limit_is_the_documented_one_and_decimation_fits_under_it(monkeypatch):
    need = 1000 * row_bytes()  # 10 s: 1000 rows
    monkeypatch.setenv("AUVFTC_MEMORY_LIMIT", str(need - 1))
    with pytest.raises(MemoryError, match="AUVFTC_MEMORY_LIMIT") as e:
        auvftc.simulate(case2(10.0))
    assert bytes_in(str(e.value)) == need
    r = auvftc.simulate(case2(10.0), log_every=10)  # a tenth of it fits
    assert r.t.shape == (100,)
    monkeypatch.setenv("AUVFTC_MEMORY_LIMIT", str(need))
    assert auvftc.simulate(case2(10.0)).t.shape == (1000,)


def test_monte_carlo_tables_and_requested_logs_are_sized_first(monkeypatch):
    sc, d = case2(0.5), [Uniform("uncertainty", 0.5, 1.0)]
    t0 = time.perf_counter()
    with pytest.raises(MemoryError, match=r"needs \d+ bytes.*store=") as e:
        monte_carlo(sc, d, n_runs=10**12, seed=0, progress=False)
    assert time.perf_counter() - t0 < 5.0  # sized first: no run (a loaded machine's margin)
    assert bytes_in(str(e.value)) > 10**12 * 100
    # the core's own guard (a direct call): the records of 10^12 runs
    with pytest.raises(MemoryError, match="store="):
        _core.monte_carlo(sc.to_json(), json.dumps([]), 10**12, 0)
    # a requested per-run log of a long horizon
    with pytest.raises(MemoryError, match="log_every"):
        monte_carlo(case2(1e7), d, n_runs=2, seed=0, progress=False, log_indices=[1])


def test_log_every_keeps_every_nth_row_exactly_and_the_same_summary():
    sc = case2(12.34)  # 1234 steps, past the transient and the fault onsets
    full = auvftc.simulate(sc)
    dec = auvftc.simulate(sc, log_every=10)
    assert set(dec.arrays) == set(full.arrays)
    for k, a in full.arrays.items():
        assert dec.arrays[k].shape[0] == 124, k  # rows 0, 10, ..., 1230
        np.testing.assert_array_equal(dec.arrays[k], a[::10], err_msg=k)
    assert dec.summary.keys() == full.summary.keys()
    for k, v in full.summary.items():
        np.testing.assert_array_equal(dec.summary[k], v, err_msg=k)
    assert dec.status_info == full.status_info
    with pytest.raises(auvftc.ParameterError, match="log_every"):
        auvftc.simulate(sc, log_every=0)
    # per-run logs of a study, decimated the same way
    mc = monte_carlo(case2(2.0), [], n_runs=3, seed=1, progress=False, log_indices=[1],
                     log_every=10)
    one = auvftc.simulate(auvftc.montecarlo.run_scenario(case2(2.0), [], 1, 1)[0])
    np.testing.assert_array_equal(mc.logs[1][1]["eta"], one.eta[::10])


def test_validation_cost_does_not_grow_with_the_horizon():
    for t_final in (1e3, 1e6, 1e7):  # 1e6 took 2.8 s when it stepped through the horizon
        t0 = time.perf_counter()
        case2(t_final).validate()
        # ~1 ms each; stepping through 1e7 s would take ~30 s: 1 s is a loaded machine's margin
        assert time.perf_counter() - t0 < 1.0, t_final
    # a reference that is not finite somewhere in the horizon is still refused
    yaw = auvftc.paper_scenario("beaver-yaw1-eq26")
    bad = yaw.replace(trajectory=auvftc.YawExp(rate=-1.0), t_final=1000.0)
    with pytest.raises(auvftc.ParameterError, match="trajectory"):
        bad.validate()
    yaw.replace(trajectory=auvftc.YawExp(rate=-1.0), t_final=100.0).validate()


def test_a_missing_format_dependency_is_reported_before_the_study(monkeypatch, tmp_path,
                                                                   capsys):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # a plain install: no pyarrow
    with pytest.raises(ModuleNotFoundError, match=r"auvftc\[parquet\]"):
        check_save_path(tmp_path / "x.parquet")
    ran: list[int] = []

    def never(*a, **k):  # the study must not start
        ran.append(1)
        raise AssertionError("the study ran")

    monkeypatch.setattr("auvftc.cli.montecarlo.monte_carlo", never)
    from auvftc.cli import main

    # the command line reports each as one `error:` line and exit status 2
    rc = main(["montecarlo", "ellipse-case2", "--runs", "2", "--out",
               str(tmp_path / "x.parquet"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "pip install 'auvftc[parquet]'" in err, err
    assert not ran
    rc = main(["montecarlo", "ellipse-case2", "--out", str(tmp_path / "x.xlsx"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "--out" in err, err
    (tmp_path / "fig.png").mkdir()  # the figure's name is taken by a folder
    rc = main(["montecarlo", "ellipse-case2", "--plot", str(tmp_path / "fig.png"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "--plot" in err, err
    assert not ran
    # csv and npz need nothing optional
    assert check_save_path(tmp_path / "sub" / "x.csv").suffix == ".csv"
    res = monte_carlo(case2(0.3), [], n_runs=2, seed=0, progress=False)
    with pytest.raises(ModuleNotFoundError, match=r"auvftc\[parquet\]"):
        res.save(tmp_path / "y.parquet")
    assert not (tmp_path / "y.parquet").exists()
