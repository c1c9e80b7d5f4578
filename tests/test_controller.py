"""The paper's controller in the closed loop (issue 3): cross-checks against the numpy reference
and the paper's claims on its own scenarios."""

from __future__ import annotations

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc import oracle as ref
from conftest import ref_paper_thrusters, ref_paper_vehicle, ref_settings, ref_trajectory

TABLE_RUNS = ["ellipse-case1", "ellipse-case2", "ellipse-case3", "ellipse-case2-small",
              "eight-case2", "eight-case2-small"]


def _reference_controller(sc: auvftc.Scenario) -> ref.BacksteppingController:
    """The oracle's controller on the oracle's OWN vehicle and thrusters (not the core's)."""
    nominal = ref_paper_vehicle(sc).scaled(sc.uncertainty)
    b, limits = ref_paper_thrusters(sc)
    return ref.BacksteppingController(ref_settings(sc.controller), nominal, b, sc.dt, limits,
                                      eta_d0=ref_trajectory(sc.trajectory)(0.0))


@pytest.mark.parametrize("variant", ["applied_bound", "literal", "off"])
@pytest.mark.parametrize("name", ["ellipse-case2", "beaver-yaw1-eq27"])
def test_controller_steps_match_reference(name, variant):
    """Feed the same measured states to the Rust and the numpy controller: every output agrees
    to 1e-9 at every step of a 30 s run, the faults from 20 s included (the adaptive states
    and the Eq. 24 adjustment too)."""
    sc = auvftc.paper_scenario(name)
    sc = sc.replace(controller=sc.controller.replace(fault_compensation=variant), t_final=30.0,
                    eta_noise_std=())
    run = auvftc.simulate(sc)
    assert len(run.t) == 3000 and any(f.to_dict()["kind"] != "none" for f in sc.faults)
    checked = set(range(len(run.t)))
    u_prev = np.vstack([np.zeros(sc.n_thrusters), run.u_applied[:-1]])
    # replay every step (the controller state evolves through all of them)
    rep = _core.replay_controller(sc.to_json(), run.t, run.eta, run.nu, u_prev)
    np.testing.assert_allclose(rep["u_cmd"], run.u_cmd, rtol=1e-12, atol=1e-12)
    ctrl = _reference_controller(sc)
    traj = ref_trajectory(sc.trajectory)
    outs = []
    for k in range(len(run.t)):
        o = ctrl.step(run.t[k], run.eta[k], run.nu[k], traj(run.t[k]), u_prev[k])
        if k in checked:
            outs.append((k, o))
    assert len(outs) == len(run.t)
    for k, o in outs:
        for key_r, key_p in (("u_star", "u_cmd"), ("u", "u"), ("z1", "z1"), ("z2", "z2"),
                             ("alpha", "alpha"), ("eta_R", "eta_R"), ("eta_d_adj", "eta_d_adj")):
            want, got = np.asarray(o[key_r]), rep[key_p][k]
            tol = 1e-9 * (1.0 + np.max(np.abs(want)))
            assert np.max(np.abs(got - want)) <= tol, (k, key_r, got, want)
        np.testing.assert_allclose(rep["rho_hat"][k], o["rho"], rtol=1e-9, atol=1e-12)
        assert abs(rep["phi"][k] - o["phi"]) <= 1e-9 * (1 + abs(o["phi"]))


def test_closed_loop_matches_reference_over_the_whole_run():
    """The whole closed loop, the oracle on its own ODIN and thrusters, over the whole 100 s
    of ellipse case 2: the thruster-1 fault (Eq. 26, ramp to 50 s then sine) and the loss of
    thruster 5 from 20 s. Measured: 1.5e-14 relative in eta, 1e-11 N in u_applied."""
    sc = auvftc.paper_scenario("ellipse-case2")
    assert sc.t_final == 100.0
    run = auvftc.simulate(sc)
    plant = ref_paper_vehicle(sc)
    b, limits = ref_paper_thrusters(sc)
    want = ref.simulate_closed_loop(
        plant, plant.scaled(sc.uncertainty), ref_settings(sc.controller),
        ref_trajectory(sc.trajectory), np.concatenate([sc.eta0, np.zeros(6)]), sc.dt,
        sc.t_final, limits, b, [p.to_dict() for p in sc.faults], run.current)
    assert np.any(want["K"][:, 4] == 1.0) and np.any(want["K"][:, 0] > 0.05)
    assert len(run.t) == len(want["t"]) == 10000
    scale = np.max(np.abs(want["eta"]), axis=0) + 1e-3
    assert np.max(np.abs(run.eta - want["eta"]) / scale) < 1e-10
    np.testing.assert_allclose(run.u_applied, want["u_applied"], rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(run.z1, want["z1"], rtol=0, atol=1e-9)


def test_beaver2_closed_loop_matches_reference_over_the_whole_run():
    """Beaver 2 (Eq. 28), the oracle on its own yaw model and B = [-0.74, 0.74], over the whole
    100 s of beaver-yaw1-eq27 (thruster 1 loses effectiveness by Eq. 27 from 20 s); without the
    compass noise, which the oracle does not model."""
    sc = auvftc.paper_scenario("beaver-yaw1-eq27").replace(eta_noise_std=())
    run = auvftc.simulate(sc)
    plant = ref_paper_vehicle(sc)
    b, limits = ref_paper_thrusters(sc)
    want = ref.simulate_closed_loop(
        plant, plant.scaled(sc.uncertainty), ref_settings(sc.controller),
        ref_trajectory(sc.trajectory), np.array([sc.eta0[0], 0.0]), sc.dt, sc.t_final, limits,
        b, [p.to_dict() for p in sc.faults], None)
    assert len(run.t) == len(want["t"]) and run.t[-1] >= 99.0
    assert want["K"][:, 0].max() > 0.4
    np.testing.assert_allclose(run.eta, want["eta"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(run.u_applied, want["u_applied"], rtol=1e-9, atol=1e-9)


def test_ellipse_case1_reaches_region_after_10s_and_holds_it_to_100s():
    r = auvftc.simulate("ellipse-case1")
    assert r.finished
    eps = np.array(r.scenario.controller.eps1)
    after = r.t >= 10.0
    assert r.t[-1] >= 99.9
    assert np.all(np.abs(r.z1[after]) <= eps), np.max(np.abs(r.z1[after]), axis=0)
    # it started outside: the region is reached, not given
    assert np.any(np.abs(r.z1[0]) > eps)
    # the thrusters' limits are never exceeded
    assert np.all(np.abs(r.u_applied) <= 200 + 1e-9)
    assert np.all(np.abs(np.diff(r.u_applied, axis=0)) <= 100 * 0.01 + 1e-9)


@pytest.mark.parametrize("name", TABLE_RUNS)
def test_paper_runs_stay_in_region_despite_faults(name):
    r = auvftc.simulate(name, log=False)
    assert r.finished, r.status_info
    assert r.summary["in_region_after"], r.summary["max_abs_z1_after"]


@pytest.mark.parametrize("name", ["ellipse-case2", "ellipse-case3", "eight-case2"])
def test_commanded_thrust_respects_eq22(name):
    """The paper's second claim: with the Eq. 24 adjustment, u respects the window of Eq. 22.
    B+B != I for ODIN, so the final clip still acts sometimes: we measure how often."""
    r = auvftc.simulate(name)
    sc = r.scenario
    u_prev = np.vstack([np.zeros(8), r.u_applied[:-1]])
    lo = np.maximum(np.array(sc.thrusters.u_min), u_prev + sc.dt * np.array(sc.thrusters.rate_min))
    hi = np.minimum(np.array(sc.thrusters.u_max), u_prev + sc.dt * np.array(sc.thrusters.rate_max))
    outside_u = np.any((r.u < lo - 1e-6) | (r.u > hi + 1e-6), axis=1)
    outside_star = np.any((r.u_cmd < lo - 1e-9) | (r.u_cmd > hi + 1e-9), axis=1)
    assert outside_u.sum() == r.summary["u_limit_violations"]
    np.testing.assert_array_equal(outside_u, r.clip_acted > 0)
    assert outside_star.sum() == r.summary["constraint_active_steps"]
    # the adjustment leaves the final clip acting on a small fraction of the steps ...
    assert outside_u.mean() < 0.05
    # ... and what is left is exactly the part of the correction that B+ B cannot pass:
    # u - clip(u*) = (I - B+ B)(u* - clip(u*)) (the fix's u2 does not depend on alpha_dot)
    B = np.array(sc.thrusters.b)
    P = np.linalg.pinv(B) @ B
    clip_star = np.clip(r.u_cmd, lo, hi)
    np.testing.assert_allclose(r.u - clip_star, (r.u_cmd - clip_star) @ (np.eye(8) - P).T,
                               atol=1e-8)
    # the adjustment removes almost all of the violation of the law's raw output
    excess_u = np.linalg.norm(r.u - np.clip(r.u, lo, hi), axis=1).sum()
    excess_star = np.linalg.norm(r.u_cmd - clip_star, axis=1).sum()
    assert excess_u < 0.05 * excess_star, (excess_u, excess_star)  # measured: 0.3-0.4 %


def test_literal_variant_diverges_with_a_clear_status():
    """Eq. 19c/20d read literally diverge on ellipse case 2 with eps1 = 0.1/0.05
    (docs/divergence.md)."""
    sc = auvftc.paper_scenario("ellipse-case2-small")
    lit = auvftc.simulate(sc.replace(controller=sc.controller.replace(
        fault_compensation="literal")))
    assert lit.status == "diverged"
    info = lit.status_info
    assert 2.0 < info["t"] < 10.0 and "u_cmd" in info["quantity"]
    assert "diverged at t =" in info["message"]
    # the arrays stop where the run stopped, nothing is filled with NaN
    assert len(lit.t) < 1000 and np.all(np.isfinite(lit.u_cmd))
    fixed = auvftc.simulate(sc, log=False)
    assert fixed.finished and fixed.summary["in_region_after"]


def test_true_model_as_nominal_no_current_no_limits():
    """With the true model as nominal, no current and no limits, z2 settles in its region
    (up to sigma) and z1 reaches eps1."""
    sc = auvftc.paper_scenario("ellipse-case1").replace(
        uncertainty=1.0, current=auvftc.Current.none(),
        thrusters=auvftc.Thrusters.odin().with_limits(1e6, 1e7), t_final=60.0)
    r = auvftc.simulate(sc)
    assert r.finished
    c = sc.controller
    after = r.t >= 10.0
    assert np.all(np.abs(r.z1[after]) <= np.array(c.eps1))
    assert np.all(np.abs(r.z2[r.t >= 20.0]) <= np.array(c.eps2) + np.array(c.sigma))


def test_fault_compensation_is_needed():
    """Without the fault term yaw leaves its region under the thruster-1 fault
    (docs/divergence.md)."""
    sc = auvftc.paper_scenario("ellipse-case2")
    off = auvftc.simulate(sc.replace(controller=sc.controller.replace(fault_compensation="off")),
                          log=False)
    assert not off.summary["in_region_after"]
    assert off.summary["max_abs_z1_after"][5] > 0.15
