"""The region-potential comparison controller (§5.1.3, control/rpf.rs) and the computed-torque
baseline (control/computed_torque.rs) against their numpy oracles, step by step.

As for the backstepping controller (tests/test_controller.py): the core runs the scenario, its
controller is replayed on the recorded measurements (``_core.replay_controller``), and the
oracle's controller, built on the oracle's own ODIN, thruster matrix and limits, is fed the
same measurements. Every output agrees to 1e-9 (relative to the output's size) at every step
of a run with the faults of case 2 (thruster 1 by Eq. 26, thruster 5 lost, both from 20 s)
and, for the region-potential controller, the current from 50 s.
"""

from __future__ import annotations

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc import oracle as ref

CASE2_FAULTS = (auvftc.Eq26(onset=20.0), auvftc.NoFault(), auvftc.NoFault(), auvftc.NoFault(),
                auvftc.TotalFailure(onset=20.0), auvftc.NoFault(), auvftc.NoFault(),
                auvftc.NoFault())


def _run_and_replay(sc: auvftc.Scenario):
    run = auvftc.simulate(sc)
    assert run.finished, run.status_info
    u_prev = np.vstack([np.zeros(sc.n_thrusters), run.u_applied[:-1]])
    rep = _core.replay_controller(sc.to_json(), run.t, run.eta, run.nu, u_prev)
    # the replay is the run's controller: same commands to the bit
    np.testing.assert_array_equal(rep["u_cmd"], run.u_cmd)
    # the faults act in the run (the controller sees them through eta, nu and u_prev)
    assert np.any(run.K[:, 4] == 1.0) and run.K[:, 0].max() > 0.05
    return run, u_prev, rep


def _close(got, want, what, k):
    want = np.asarray(want, dtype=float)
    tol = 1e-9 * (1.0 + np.max(np.abs(want)))
    assert np.max(np.abs(np.asarray(got) - want)) <= tol, (what, k, got, want)


def _oracle_odin(sc):
    return ref.Fossen6(ref.odin()).scaled(sc.uncertainty), ref.odin_B(), ref.odin_limits()


def test_region_potential_controller_steps_match_the_oracle_through_faults_and_current():
    sc = auvftc.paper_scenario("compare-ellipse-rpf").replace(
        faults=CASE2_FAULTS, t_final=60.0, eta_noise_std=())
    assert sc.current.enabled and sc.current.onset == 50.0
    run, u_prev, rep = _run_and_replay(sc)
    assert np.any(np.abs(run.current[run.t >= 50.0]) > 0)
    c = sc.controller
    nominal, b, limits = _oracle_odin(sc)
    ctrl = ref.RegionPotentialController(
        {"eps": c.eps, "kp": c.kp, "kv": c.kv, "ld": c.ld, "power": c.power, "a": c.a},
        nominal, b, sc.dt, limits, ref.ellipse)
    outside = 0
    for k in range(len(run.t)):
        o = ctrl.step(run.t[k], run.eta[k], run.nu[k], u_prev[k])
        for key_o, key_c in (("u_star", "u_cmd"), ("u", "u"), ("z1", "z1"), ("z2", "z2"),
                             ("alpha", "alpha"), ("tau", "tau_demand"), ("eta_d", "eta_R")):
            _close(rep[key_c][k], o[key_o], key_o, k)
        outside += bool(np.any(np.abs(o["z1"]) > np.asarray(c.eps)))
    # the potential's branch (outside the region) is exercised, not only the inside
    assert outside > 100, outside
    # theta_hat moved away from its start: the adaptation is compared, not just the start
    assert np.linalg.norm(ctrl.theta_hat - ref.RegionPotentialController(
        {"eps": c.eps, "kp": c.kp, "kv": c.kv, "ld": c.ld, "power": c.power, "a": c.a},
        nominal, b, sc.dt, limits, ref.ellipse).theta_hat) > 1e-3


def test_trajectory_derivatives_reading_is_close_to_the_analytic_one():
    """The controller's differences (h = 1e-3 s) against the ellipse's analytic derivatives:
    x_d = 6 (1 - cos 0.15 t) gives x_d' = 0.9 sin 0.15 t, x_d'' = 0.135 cos 0.15 t.

    The core's test for "no sample before 0", t - max(t - h, 0) < h, is also true where the
    subtraction rounds down (at 43 % of the steps t_k = k 0.01 s of a 100 s run), which then
    use the one-sided forward differences: errors O(h) (h x_d''/2 = 7e-5 m/s, h times the
    third derivative = 2e-5 m/s^2) instead of O(h^2). The oracle reads them the same way, so
    the step comparison holds to 1e-9; here the reading is bounded by the one-sided error."""
    for t in (0.0, 3.3, 20.0, 57.1):
        _, d1, d2 = ref.trajectory_derivatives(ref.ellipse, t)
        w = 0.15
        want1 = np.array([6 * w * np.sin(w * t), 3 * w * np.cos(w * t), -0.2 * 6 * w *
                          np.sin(w * t), 0, 0, 0])
        want2 = np.array([6 * w * w * np.cos(w * t), -3 * w * w * np.sin(w * t),
                          -0.2 * 6 * w * w * np.cos(w * t), 0, 0, 0])
        np.testing.assert_allclose(d1, want1, rtol=0, atol=1e-4)
        np.testing.assert_allclose(d2, want2, rtol=0, atol=1e-4)


@pytest.mark.parametrize("trajectory", ["ellipse", "eight"])
def test_computed_torque_steps_match_the_oracle_through_faults(trajectory):
    sc = auvftc.paper_scenario("precise-ellipse-case1").replace(
        faults=CASE2_FAULTS, t_final=40.0, eta_noise_std=(),
        current=auvftc.Current.paper(onset=0.0))
    if trajectory == "eight":
        sc = sc.replace(trajectory=auvftc.FigureEight())
    run, u_prev, rep = _run_and_replay(sc)
    c = sc.controller
    nominal, b, limits = _oracle_odin(sc)
    ctrl = ref.ComputedTorqueController(
        {"kp": c.kp, "kd": c.kd, "omega_n": c.omega_n, "xi": c.xi}, nominal, b, sc.dt, limits)
    traj = {"ellipse": ref.ellipse, "eight": ref.eight}[trajectory]
    clipped = 0
    for k in range(len(run.t)):
        o = ctrl.step(run.t[k], run.eta[k], run.nu[k], traj(run.t[k]), u_prev[k])
        for key_o, key_c in (("u_star", "u_cmd"), ("u", "u"), ("z1", "z1"), ("z2", "z2"),
                             ("alpha", "alpha"), ("eta_R", "eta_R"), ("tau", "tau_demand")):
            _close(rep[key_c][k], o[key_o], key_o, k)
        clipped += bool(np.any(o["u"] != o["u_star"]))
    # the window of Eq. 22 acts on some steps: the clip is compared too
    assert clipped > 10, clipped
