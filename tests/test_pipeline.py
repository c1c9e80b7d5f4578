"""The beyond-the-paper pipeline from the user's side: allocation, fault estimation, guidance,
the new metrics and statuses. The paper's form is checked bit for bit in
test_paper_bit_identical.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvftc
from auvftc import Allocation, FaultEstimation, Guidance, Stuck, TotalFailure


@pytest.fixture(scope="module")
def case1():
    return auvftc.paper_scenario("ellipse-case1")


def test_paper_scenarios_keep_the_paper_form(case1):
    assert case1.allocation == Allocation.paper()
    assert case1.fault_estimation == FaultEstimation.none()
    assert case1.guidance == Guidance.paper()
    rb = case1.robust()
    assert rb.allocation.kind == "constrained"
    assert rb.fault_estimation.kind == "thruster_feedback"
    assert case1.robust("motion").fault_estimation == FaultEstimation.motion()
    assert rb.guidance.reference == "saturated" and rb.guidance.tube
    assert rb.paper_form() == case1


def test_scenarios_built_from_scratch_get_the_robust_pipeline(case1, tmp_path):
    mine = auvftc.Scenario(name="mine", vehicle=case1.vehicle, thrusters=case1.thrusters,
                           controller=case1.controller, trajectory=case1.trajectory,
                           eta0=case1.eta0)
    assert (mine.allocation, mine.fault_estimation, mine.guidance) == (
        Allocation.robust(), FaultEstimation.robust(), Guidance.robust())
    d = case1.to_dict()
    for k in ("allocation", "fault_estimation", "guidance"):
        d.pop(k)
    assert auvftc.Scenario.from_dict(d).guidance == Guidance.robust()
    p = tmp_path / "derived.toml"
    p.write_text('base = "ellipse-case1"\nt_final = 20.0\n')
    derived = auvftc.Scenario.from_toml(p)
    assert derived.allocation == Allocation.paper() and derived.guidance == Guidance.paper()
    assert case1.replace(t_final=5.0).fault_estimation == FaultEstimation.none()


def test_names_tables_and_toml_round_trip(case1, tmp_path):
    sc = case1.replace(allocation="weighted", fault_estimation="oracle", guidance="robust")
    assert sc.allocation == Allocation(kind="weighted")
    assert sc.fault_estimation == FaultEstimation.oracle()
    assert sc.guidance == Guidance.robust()
    back = auvftc.Scenario.from_dict(sc.to_dict())
    assert back == sc
    p = tmp_path / "s.toml"
    p.write_text(sc.to_toml())
    assert auvftc.Scenario.from_toml(p) == sc
    fb = case1.replace(fault_estimation=FaultEstimation(kind="thruster_feedback", delay=0.1))
    assert auvftc.Scenario.from_dict(fb.to_dict()) == fb
    fb.validate()
    probed = case1.replace(fault_estimation=FaultEstimation(kind="thruster_feedback",
                                                            excitation=0.1))
    assert auvftc.Scenario.from_dict(probed.to_dict()) == probed
    probed.validate()


@pytest.mark.parametrize("change, name", [
    (dict(allocation="qp"), "allocation.kind"),
    (dict(fault_estimation="psychic"), "fault_estimation.kind"),
    (dict(guidance="fast"), "guidance"),
    (dict(fault_estimation=FaultEstimation(kind="motion", excitation=0.9)),
     "fault_estimation.excitation"),
    (dict(fault_estimation=FaultEstimation(kind="thruster_feedback", excitation=-0.1)),
     "fault_estimation.excitation"),
    (dict(fault_estimation=dict(kind="motion", delay=0.1)), "fault_estimation.delay"),
    (dict(allocation=Allocation(wrench_weights=[1.0, 2.0])), "allocation.wrench_weights"),
    (dict(guidance=Guidance(v_max=[1.0, -1.0, 1.0, 1.0, 1.0, 1.0])), "guidance.v_max[1]"),
])
def test_bad_pipeline_settings_name_the_field(case1, change, name):
    with pytest.raises((auvftc.ParameterError, auvftc.ScenarioError), match=name.replace(
            "[", r"\[").replace("]", r"\]")):
        case1.replace(**change).validate()


def test_new_log_columns_and_e_is_eta_minus_eta_d(case1):
    r = auvftc.simulate(case1.replace(t_final=5.0))
    n = len(r.t)
    for name, width in (("e", 6), ("tau_demand", 6), ("unattainable", 6), ("k_hat", 8),
                        ("stuck_hat", 8)):
        assert r[name].shape == (n, width), name
    assert r.degraded.shape == (n,)
    np.testing.assert_allclose(r.e, r.eta - r.eta_d, atol=1e-12)
    sm = r.summary
    assert math.isnan(sm["fault_onset"])
    assert sm["recovery_from"] == case1.t_transient


def test_oracle_constrained_survives_a_horizontal_thruster_loss(case1):
    """The paper's form loses the path (e > 20 m) after thruster 3 fails; with the true faults
    known (ORACLE, an upper bound) the constrained allocator keeps z1 and e in the region."""
    sc = case1.with_fault(2, TotalFailure(onset=30.0))
    paper = auvftc.simulate(sc, log=False).summary
    assert not paper["e_recovered"] and paper["max_abs_e_after"][0] > 5.0
    ftc = auvftc.simulate(sc.robust().replace(fault_estimation="oracle"), log=False).summary
    assert ftc["z1_recovered"] and ftc["e_recovered"], ftc
    assert ftc["fault_onset"] == 30.0 and ftc["recovery_from"] == 45.0


def test_thruster_feedback_isolates_a_failure_and_a_stuck_thruster(case1):
    for th, fault, stuck in ((2, TotalFailure(onset=30.0), 0.0), (5, Stuck(onset=30.0, value=50.0),
                                                                   50.0)):
        sc = case1.robust().replace(fault_estimation="thruster_feedback").with_fault(th, fault)
        r = auvftc.simulate(sc)
        k = np.searchsorted(r.t, 30.0)
        # isolated within 5 s (thruster 3 carries only ~5 N at the onset, so the fit takes
        # 3.4 s; then latched: no longer commanded, see docs/ftc.md); no false alarm before
        assert r.k_hat[k:k + 500, th].max() > 0.8
        assert r.k_hat[:k].max() < 0.3
        assert abs(r.stuck_hat[-1, th] - stuck) < 5.0
        assert r.summary["z1_recovered"] and r.summary["e_recovered"]


def test_constrained_allocation_respects_the_thrusters_window(case1):
    r = auvftc.simulate(case1.robust().replace(fault_estimation="oracle", t_final=30.0))
    u = r.u
    assert np.all(np.abs(u) <= 200.0 + 1e-9)
    du = np.diff(np.vstack([np.zeros(8), u]), axis=0)
    assert np.all(np.abs(du) <= 100.0 * case1.dt + 1e-9)
    assert r.summary["u_limit_violations"] == 0


def test_blow_up_is_told_apart_from_physical_divergence(case1):
    far = case1.replace(eta0=(1.4, 0.4, -0.4, math.pi / 18, math.pi / 18, math.pi / 9))
    r = auvftc.simulate(far, log=False)
    assert r.status == "diverged" and r.status_info["kind"] == "numerical"
    assert r.status_info["t"] < 0.05
    lit = auvftc.paper_scenario("ellipse-case2-small")
    lit = lit.replace(controller=lit.controller.replace(fault_compensation="literal"))
    info = auvftc.simulate(lit, log=False).status_info
    assert (info["status"], info["kind"]) == ("diverged", "numerical")
    assert 4.0 < info["t"] < 5.0 and info["quantity"].startswith("u_cmd")
    # a vehicle 20 km away is beyond the physical position range at once: physical, not numbers
    away = case1.robust().replace(eta0=(2e4, 0.0, 0.0, 0.0, 0.0, 0.0))
    info = auvftc.simulate(away, log=False).status_info
    assert (info["status"], info["kind"]) == ("diverged", "physical"), info
    assert "position" in info["quantity"]


def test_robust_guidance_starts_far_from_the_heading(case1):
    """eight-case2 from yaw 1.2 rad blows up on its first step in the paper's form; the robust
    guidance (reference from the measured state, wrapped angles, tube) reaches the region."""
    sc = auvftc.paper_scenario("eight-case2").replace(
        eta0=(0.4, 0.4, -0.4, math.pi / 18, math.pi / 18, 1.2))
    assert auvftc.simulate(sc, log=False).status_info["kind"] == "numerical"
    r = auvftc.simulate(sc.robust().replace(fault_estimation="oracle"), log=False).summary
    assert r["in_region_after"] and r["e_in_region_after"]
    # no thrust beyond the thrusters' reach is ever demanded (the paper's form demanded a
    # numerically divergent one on its first step), and the allocator keeps every command
    # inside the window of Eq. 22
    assert r["max_abs_u_cmd"] <= max(sc.thrusters.u_max)
    assert r["u_limit_violations"] == 0


def test_motion_estimator_no_false_alarm_and_isolates_a_stuck_vertical_thruster(case1):
    """From the motion alone: no thruster flagged on a fault-free run; a vertical thruster
    stuck at 50 N is isolated within 2 s, and what it delivers is tracked."""
    sc = case1.robust("motion")
    healthy = auvftc.simulate(sc.replace(t_final=60.0))
    assert healthy.k_hat.max() < 0.3
    r = auvftc.simulate(sc.replace(t_final=80.0).with_fault(5, Stuck(onset=40.0, value=50.0)))
    k = np.searchsorted(r.t, 40.0)
    assert r.k_hat[:k].max() < 0.3
    assert r.k_hat[k:k + 200, 5].max() > 0.8
    assert np.delete(r.k_hat[-1], 5).max() < 0.3
    assert r.stuck_hat[-1, 5] > 20.0
    assert r.summary["z1_recovered"]


@pytest.mark.parametrize("estimation", ["motion", "thruster_feedback"])
def test_a_large_stuck_step_is_isolated_at_once(case1, estimation):
    """Thruster 2 sticks at +50 N while it is commanded about -62 N: a 112 N step, some
    7 rad/s^2 in yaw on ODIN. It is isolated within 0.1 s, as stuck at its thrust: from the
    motion alone by the fast test (with the hypothesis bank alone it took 0.91 s, and the
    vehicle pitched past 89 deg 3 s after the onset), from the thrust measurement by the
    restarted window (before, the fit read it as healthy again 0.3 s after the onset, with a
    stuck thrust of -578 N in between). The heading stays within 0.6 rad (the ORACLE:
    0.50 rad), and both errors recover."""
    onset = 50.419398700491215
    sc = case1.robust(estimation).replace(t_final=80.0, uncertainty=0.7454393872002685,
                                          seed=1500046423)
    sc = sc.with_fault(2, Stuck(onset=onset, value=50.0))
    r = auvftc.simulate(sc)
    k = int(np.searchsorted(r.t, onset))
    assert r.status == "finished"
    assert r.k_hat[:k].max() < 0.3
    hit = np.flatnonzero(r.k_hat[k:, 2] > 0.8)
    assert len(hit) and hit[0] * sc.dt <= 0.1, hit[:1]
    assert 40.0 < r.stuck_hat[k + hit[0] + 1, 2] < 65.0
    assert abs(r.stuck_hat[-1, 2] - 50.0) < 3.0
    assert np.delete(r.k_hat[-1], 2).max() < 0.3
    assert np.abs(r.e[k:, 5]).max() < 0.6
    assert r.summary["z1_recovered"] and r.summary["e_recovered"]


def test_motion_probe_reveals_a_lightly_loaded_thruster_and_a_partial_isolation_deepens(case1):
    """Vertical thruster 8 (index 7) carries a few newtons when it fails. Without the probe
    (excitation=0) the failure is never seen in 20 s. With the default probe (10 % of the
    limits, topping up the thruster's load) it is first isolated as a partial loss, while the
    1 s window still mixes samples from before the onset, and deepened to a total loss
    0.5-1 s later; no other thruster is flagged and both errors recover."""
    onset, th = 67.89, 7
    sc = case1.robust("motion").replace(t_final=onset + 20.0, uncertainty=0.971,
                                        seed=1455008429)
    sc = sc.with_fault(th, TotalFailure(onset=onset))
    off = auvftc.simulate(sc.replace(fault_estimation=FaultEstimation(kind="motion",
                                                                      excitation=0.0)))
    assert off.k_hat.max() < 0.3
    r = auvftc.simulate(sc)
    k = int(np.searchsorted(r.t, onset))
    assert r.k_hat[:k].max() < 0.3
    kh = r.k_hat[k:, th]
    first, total = np.flatnonzero(kh > 0.3)[0], np.flatnonzero(kh > 0.8)[0]
    assert first * sc.dt <= 1.0 and kh[first] < 0.8, (first, kh[first])
    assert 0.5 <= (total - first) * sc.dt <= 1.0, (first, total)
    assert np.delete(r.k_hat[-1], th).max() < 0.3
    assert r.summary["z1_recovered"] and r.summary["e_recovered"]


def test_ftc_sweep_counts_and_writes_its_table(tmp_path):
    from auvftc.cli import main
    from auvftc.ftc_sweep import KINDS, sweep

    oracle = "constrained + ORACLE (true faults, upper bound)"
    res = sweep(1, seed=3, configs=[oracle], progress=False)
    assert len(res.cells) == 8 * len(KINDS)
    assert all(c["runs"] == 1 and c["success"] + c["diverged"] <= 1 for c in res.cells.values())
    assert res.rate(oracle, range(8)) >= 0.95 and res.max_u_cmd(oracle) < 1e6
    assert main(["ftc-sweep", "--runs", "1", "--out", str(tmp_path), "--config", oracle]) == 0
    for f in ("ftc_sweep.md", "ftc_sweep.json", "ftc_sweep.png"):
        assert (tmp_path / f).stat().st_size > 0


def test_ftc_sweep_draws_follow_the_configuration_not_the_selection(case1):
    """A configuration run alone gets the draws it gets beside others (its cell seeds follow
    its position in CONFIGS), so `--config X` reproduces X's row of the whole sweep; the
    default selection is MAIN, and every allocator x estimation is in CONFIGS."""
    from auvftc.ftc_sweep import CONFIGS, MAIN, sweep

    base = case1.robust().replace(t_final=12.0, recovery_window=2.0)
    fb, oracle = "weighted + thruster_feedback", "constrained + ORACLE (true faults, upper bound)"
    alone = sweep(1, seed=3, base=base, configs=[fb], progress=False, onset=(5.0, 9.0))
    both = sweep(1, seed=3, base=base, configs=[oracle, fb], progress=False, onset=(5.0, 9.0))
    assert alone.cells and all(both.cells[k] == v for k, v in alone.cells.items())
    assert MAIN[0] == "paper + none (the paper)" and set(MAIN) < set(CONFIGS)
    pairs = {(c["allocation"], c["fault_estimation"]) for c in CONFIGS.values()}
    assert {(a, e) for a in ("pseudo_inverse", "weighted", "constrained")
            for e in ("none", "motion", "thruster_feedback", "oracle")} <= pairs


def test_monte_carlo_disperses_over_the_pipeline(case1):
    from auvftc.montecarlo import Choice

    sc = case1.replace(t_final=15.0)
    mc = auvftc.monte_carlo(sc, [Choice("allocation", [{"kind": "paper"}, {"kind": "constrained"}]),
                                 Choice("fault_estimation", [{"kind": "none"},
                                                             {"kind": "thruster_feedback"}])],
                            n_runs=6, seed=1, progress=False)
    assert mc.counts["finished"] == 6
    picks = mc["samples"]
    assert set(picks[:, 0]) == {0.0, 1.0} and set(picks[:, 1]) <= {0.0, 1.0}
