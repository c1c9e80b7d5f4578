"""Evolving faults with the motion estimator (docs/ftc.md, "Evolving faults")."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

import auvftc


def test_readme_example_holds_with_the_motion_estimator():
    """ellipse-case2 (Eq. 26 on thruster 0, thruster 4 failed at 20 s) plus thruster 3 failed
    at 30 s: with ``robust("motion")`` it finishes with z1 and e recovered, and thruster 0's
    partial loss (at most 0.3) is never read as a total one (it was k_hat = 1 at 61 s, the
    vehicle then capsized at 80.5 s)."""
    sc = auvftc.paper_scenario("ellipse-case2").with_fault(3, auvftc.TotalFailure(onset=30.0))
    r = auvftc.simulate(sc.robust("motion"))
    assert r.finished, r.status
    assert r.summary["z1_recovered"] and r.summary["e_recovered"]
    assert r.k_hat[:, 0].max() < 0.5
    after = r.t >= 35.0
    assert np.all(r.k_hat[after, 3] == 1.0) and np.all(r.k_hat[after, 4] == 1.0)


def _study():
    path = Path(__file__).resolve().parent.parent / "docs" / "evolving_faults_study.py"
    spec = importlib.util.spec_from_file_location("evolving_faults_study", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_small_fresh_seed_study_succeeds_without_blaming_a_healthy_thruster():
    """The study's claim on a few fresh draws (seed 77, not the documented 2412): with
    ``motion`` every growing, Eq. 26, concurrent and intermittent run succeeds, none diverges
    or capsizes, and no healthy thruster is blamed."""
    study = _study()
    jobs = [("motion", d) for d in study.draws(6, 77)]
    assert sorted({d[0] for _, d in jobs}) == sorted(study.FAMILIES)
    for job in jobs:
        est, fam, ok, div, cap, blamed, _ = study.one(job)
        assert ok and not div and not cap and not blamed, (fam, job[1])


def test_the_probe_lets_thrust_feedback_read_a_small_loss_on_a_lightly_loaded_thruster():
    """A growing loss on vertical thruster 4, which carries a few newtons of its 200 N: at
    onset + 15 s the thrust it lost is below the 1 N sensor noise, and thruster feedback
    without the probe leaves k_hat at 0 (0.22 off the true loss). With the null-space probe
    (``excitation=0.1``, the motion estimator's default) the thruster carries the probe's
    thrust, the loss shows in its measurement, and k_hat is within 0.05; both runs succeed."""
    sc = auvftc.paper_scenario("ellipse-case1").replace(
        t_final=120.0, uncertainty=0.775, seed=1556667897).with_fault(
        4, auvftc.Eq27(onset=45.7, final=0.73, tau=42.4))
    k = None
    errs = {}
    for exc in (0.0, 0.1):
        r = auvftc.simulate(sc.robust(auvftc.FaultEstimation(kind="thruster_feedback",
                                                             excitation=exc)))
        assert r.finished and r.summary["z1_recovered"] and r.summary["e_recovered"], exc
        k = int(np.searchsorted(r.t, 45.7 + 15.0))
        errs[exc] = abs(r.k_hat[k, 4] - r.K[k, 4])
        healthy = [j for j in range(8) if j != 4]
        assert r.k_hat[:, healthy].max() < 0.3, exc
    assert r.K[k, 4] > 0.2  # the loss is well under way
    assert errs[0.0] > 0.15 and errs[0.1] < 0.05, errs
