"""The motion estimator on the navigation filter's estimates (docs/sensors.md, "The single-fault
sweep on measured states"): with a sensor kit it smooths the wrench it infers from ν̂ over two
periods of the kit's DVL (`NAV_SMOOTHING_PERIODS`), so the filter's corrections at each ping are
not read as faults."""

from __future__ import annotations

import numpy as np

import auvftc


def test_motion_isolates_a_total_failure_from_the_odin_kit_estimates() -> None:
    # Without the smoothing, 0 of 30 total failures of a random thruster were isolated with the
    # ODIN kit (7 capsized); these 8 are isolated within 0.5-1.2 s.
    base = auvftc.paper_scenario("ellipse-case1").robust("motion").replace(
        t_final=70.0, uncertainty=0.75).with_sensors("odin")
    recovered = 0
    for seed in (1, 2, 3, 4):
        for th in (0, 2):
            r = auvftc.simulate(base.replace(seed=seed).with_fault(
                th, auvftc.TotalFailure(onset=40.0)))
            assert r.status == "finished", (seed, th, r.status)
            hit = np.flatnonzero(r.k_hat[:, th] > 0.8)
            assert len(hit) and r.t[hit[0]] - 40.0 < 2.0, (seed, th)
            # no other thruster is blamed
            assert np.delete(r.k_hat, th, axis=1).max() < 0.3, (seed, th)
            recovered += bool(r.summary["e_recovered"])
    assert recovered >= 7, recovered


def test_fault_free_runs_on_the_kit_raise_no_alarm() -> None:
    base = auvftc.paper_scenario("ellipse-case1").robust("motion").replace(
        t_final=120.0).with_sensors("odin")
    for seed in range(5):
        r = auvftc.simulate(base.replace(seed=seed, uncertainty=0.5 + 0.1 * seed))
        assert r.k_hat.max() < 0.3, seed
