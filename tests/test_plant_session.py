"""Bring your own controller: the stateful plant, Python controllers in the closed loop, the
built-in law from Python, the Rust example controller, Monte Carlo with a Python controller."""

from __future__ import annotations

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc.faults import Eq27, TotalFailure


def short(name: str = "ellipse-case2", t_final: float = 20.0, **kw) -> auvftc.Scenario:
    return auvftc.paper_scenario(name).replace(t_final=t_final, **kw)


def noisy_faulty() -> auvftc.Scenario:
    """Current, measurement noise and faults early: every stream and state of the plant acts."""
    sc = short(t_final=8.0, eta_noise_std=(0.01, 0.01, 0.01, 0.001, 0.001, 0.002))
    sc = sc.with_fault(0, Eq27(onset=2.0, final=0.5, tau=2.0)).with_fault(4, TotalFailure(3.0))
    return sc


def test_builtin_callable_is_bit_identical_to_the_builtin_run():
    for sc in (noisy_faulty(), noisy_faulty().robust()):
        ref = auvftc.simulate(sc)
        law = auvftc.builtin_controller(sc)
        calls = []

        def f(t, obs, law=law, calls=calls):
            calls.append(t)
            return law.step(obs)

        got = auvftc.simulate(sc, controller=f)
        assert len(calls) == ref.summary["steps"]
        assert set(got.arrays) == set(ref.arrays)
        for k, v in ref.arrays.items():
            assert np.array_equal(got.arrays[k], v, equal_nan=True), k
        for k, v in ref.summary.items():
            assert np.array_equal(np.asarray(got.summary[k]), np.asarray(v), equal_nan=True), k
        assert got.status_info == ref.status_info


def test_plant_driven_by_the_builtin_law_reproduces_the_closed_loop():
    """The plant keeps every state the closed loop keeps: driving it step by step with the
    scenario's own law gives the closed loop's trajectory to the bit."""
    sc = noisy_faulty()
    ref = auvftc.simulate(sc)
    plant = auvftc.Plant(sc)
    law = auvftc.builtin_controller(sc)
    s = plant.state
    u_prev = np.zeros(plant.n_thrusters)
    etas = []
    for _ in range(ref.summary["steps"]):
        etas.append(s.eta.copy())
        obs = _core.Observation(float(s.t), s.eta_meas, s.nu, s.eta_d, u_prev)
        s = plant.step(law.step(obs).u)
        u_prev = s.u_applied
    assert np.array_equal(np.array(etas), ref.eta)


def test_a_plant_with_a_sensor_kit_gives_the_filter_estimate_of_the_closed_loop():
    """With a sensor kit the session runs the kit and the navigation filter after every
    interval, as the closed loop does: driven by the commands of a closed-loop run (the paper's
    allocator, no fault estimate, so the filter's model input is B times the expected thrust in
    both), its eta_hat and nu_hat are the run's to the bit, eta_meas is eta_hat, and neither is
    the true state. A reset with another seed draws other biases and filter errors."""
    sc = short("ellipse-case1", t_final=10.0).with_sensors("odin")
    ref = auvftc.simulate(sc)
    plant = auvftc.Plant(sc)
    s = plant.state
    eta_hat, nu_hat = [s.eta_hat.copy()], [s.nu_hat.copy()]
    for u in ref.u[:-1]:
        s = plant.step(u)
        eta_hat.append(s.eta_hat.copy())
        nu_hat.append(s.nu_hat.copy())
        assert np.array_equal(s.eta_meas, s.eta_hat)
    assert np.array_equal(np.array(eta_hat), ref.eta_hat)
    assert np.array_equal(np.array(nu_hat), ref.nu_hat)
    assert np.abs(np.array(nu_hat) - ref.nu).max() > 1e-4
    first = plant.reset(sc.seed + 1).eta_hat.copy()
    assert not np.array_equal(first, ref.eta_hat[0])
    assert np.array_equal(plant.reset().eta_hat, ref.eta_hat[0])
    # the Gymnasium observation's velocities are the estimate too (perfect sensing: the true ν)
    vp = auvftc.VecPlant([sc])
    vp.reset(0, sc.seed)
    obs = vp._v.observe(0, [200.0] * 8)
    assert np.array_equal(obs[12:18], plant.state.nu_hat.astype(np.float32))


def test_step_n_and_checkpoints():
    sc = noisy_faulty()
    rng = np.random.default_rng(1)
    u = rng.uniform(-80, 80, size=(300, 8))
    a = auvftc.Plant(sc)
    rows = a.step_n(u)
    b = auvftc.Plant(sc)
    for k in range(300):
        s = b.step(u[k])
        assert np.array_equal(s.data, rows.data[k])
        if k == 99:
            cp = b.get_state()
    # restore the checkpoint at step 100 and replay: the same end state (faults, current and
    # noise streams, thruster rate state all restored)
    end = b.state.data.copy()
    b.set_state(cp)
    assert float(b.state.t) == pytest.approx(1.0)
    again = b.step_n(u[100:])
    assert np.array_equal(again.data[-1], end)
    # the fault is visible in K, the current and the noise act
    assert rows.K[-1, 0] > 0.1 and rows.K[10, 0] == 0.0
    assert np.any(rows.current != 0) and not np.array_equal(rows.eta_meas, rows.eta)
    # reset with another seed changes the random streams, with the same one restores them
    a.reset(sc.seed)
    assert np.array_equal(a.step_n(u).data, rows.data)
    a.reset(sc.seed + 1)
    assert not np.array_equal(a.step_n(u).current, rows.current)


def test_thruster_rate_state_is_kept_between_calls():
    """The complaint that motivated it: one interval per call of simulate_open_loop restarted
    the rate limit. The plant ramps by rate*T per step and then holds the commanded thrust."""
    plant = auvftc.Plant(short())
    for _ in range(300):
        s = plant.step(np.full(8, 150.0))
    assert np.all(s.u_applied == 150.0)


def pd_depth(target: float):
    """A hand-written PD depth controller: heave force from the depth error, through the
    allocator as a body wrench."""
    def f(t, obs):
        e_z = obs.eta[2] - target
        tau = np.zeros(6)
        tau[2] = -300.0 * e_z - 250.0 * obs.nu[2]
        return {"tau": tau}
    return f


def depth_scenario(t_final: float = 60.0) -> auvftc.Scenario:
    return short(t_final=t_final, trajectory=auvftc.Constant(value=(0, 0, 5.0, 0, 0, 0)),
                 eta0=(0, 0, 0, 0, 0, 0), faults=(), current=auvftc.Current.none())


def test_pd_depth_example_reaches_its_target_in_simulate_and_with_a_plant():
    sc = depth_scenario()
    r = auvftc.simulate(sc, controller=pd_depth(5.0))
    assert r.finished
    assert abs(r.eta[-1, 2] - 5.0) < 0.05, r.eta[-1, 2]
    assert np.all(r.arrays["tau_demand"][:, [0, 1, 3, 4, 5]] == 0)
    # the same law around a Plant: thrust commands from B+ of the wrench
    plant = auvftc.Plant(sc)
    bpinv = np.linalg.pinv(np.asarray(sc.thrusters.b))
    s = plant.state
    for _ in range(6000):
        tau = np.zeros(6)
        tau[2] = -300.0 * (s.eta[2] - 5.0) - 250.0 * s.nu[2]
        s = plant.step(bpinv @ tau)
    assert abs(s.eta[2] - 5.0) < 0.05, s.eta[2]


def test_thrust_commands_and_errors_from_the_callable():
    sc = short(t_final=1.0)
    r = auvftc.simulate(sc, controller=lambda t, obs: np.full(8, 3.0))
    assert np.all(r.u_cmd == 3.0) and r.u_applied[-1, 0] == 3.0
    # z1 of a law without reference model is e = eta - eta_d
    assert np.array_equal(r.z1, r.e)

    class Boom(RuntimeError):
        pass

    def bad(t, obs):
        if t > 0.5:
            raise Boom("mine")
        return np.zeros(8)

    with pytest.raises(Boom, match="mine"):
        auvftc.simulate(sc, controller=bad)
    with pytest.raises(auvftc.ParameterError, match="8 thrust commands"):
        auvftc.simulate(sc, controller=lambda t, obs: np.zeros(3))
    with pytest.raises(TypeError, match="without `tau` or `u`"):
        auvftc.simulate(sc, controller=lambda t, obs: {"x": 1})
    with pytest.raises(TypeError, match="callable"):
        auvftc.simulate(sc, controller=3)


def test_plant_errors_name_the_parameter():
    plant = auvftc.Plant(short(t_final=1.0))
    with pytest.raises(auvftc.ParameterError, match="u_cmd"):
        plant.step(np.zeros(3))
    with pytest.raises(auvftc.ParameterError, match=r"u_cmd\[2\]"):
        plant.step(np.array([0, 0, np.nan, 0, 0, 0, 0, 0.0]))
    with pytest.raises(auvftc.ParameterError, match="u_block"):
        plant.step_n(np.zeros((4, 3)))
    yaw = auvftc.Plant(short("beaver-yaw1-eq26", t_final=1.0))
    with pytest.raises(auvftc.ParameterError, match="checkpoint"):
        plant.set_state(yaw.get_state())


def test_vec_plant_equals_single_plants():
    scs = [noisy_faulty().replace(seed=s) for s in (1, 2, 3)]
    v = auvftc.VecPlant(scs)
    singles = [auvftc.Plant(s) for s in scs]
    rng = np.random.default_rng(0)
    for _ in range(50):
        u = rng.uniform(-50, 50, size=(3, 8))
        states, ok = v.step(u)
        assert ok.all()
        for i, p in enumerate(singles):
            assert np.array_equal(states.data[i], p.step(u[i]).data)
    r = v.reset(1, 9)
    assert float(r.t) == 0.0


def test_rust_example_controller_in_simulate_and_monte_carlo():
    sc = short(t_final=30.0)
    summary, log = _core._simulate_example_controller(sc.to_json())
    assert summary["status"]["status"] == "finished"
    assert np.all(summary["max_abs_e_after"][:3] < 0.3)
    builtin = auvftc.simulate(sc, log=False)
    assert not np.array_equal(summary["max_abs_e_after"], builtin.summary["max_abs_e_after"])
    import json

    from auvftc.montecarlo import dispersions_to_list, paper_faults_preset

    dj = json.dumps(dispersions_to_list(paper_faults_preset(sc)))
    mc = _core._monte_carlo_example_controller(sc.to_json(), dj, 4, 5, threads=1)
    assert list(mc["index"]) == [0, 1, 2, 3]
    # run 2 of the batch is the example controller on run 2's perturbed scenario
    js, _ = _core.monte_carlo_scenario(sc.to_json(), dj, 5, 2)
    s2, _ = _core._simulate_example_controller(js, False)
    assert mc["energy_sq"][2] == s2["energy_sq"]


def _delegate(sc):
    law = auvftc.builtin_controller(sc)
    return lambda t, obs: law.step(obs)


def test_monte_carlo_with_a_python_controller_matches_the_builtin_batch():
    import json

    from auvftc.montecarlo import dispersions_to_list, paper_faults_preset

    sc = short(t_final=5.0)
    disp = paper_faults_preset(sc)
    runs = auvftc.monte_carlo_with_controller(sc, disp, 3, 7, _delegate, processes=0)
    ref = _core.monte_carlo(sc.to_json(), json.dumps(dispersions_to_list(disp)), 3, 7)
    assert [r["index"] for r in runs] == [0, 1, 2]
    for i, r in enumerate(runs):
        assert r["energy_sq"] == ref["energy_sq"][i]
        assert np.array_equal(r["max_abs_z1_after"], ref["max_abs_z1_after"][i], equal_nan=True)
        assert np.array_equal(r["samples"], ref["samples"][i])


@pytest.mark.slow
def test_monte_carlo_with_a_python_controller_in_processes():
    sc = short(t_final=2.0)
    from auvftc.montecarlo import paper_faults_preset

    a = auvftc.monte_carlo_with_controller(sc, paper_faults_preset(sc), 4, 3, _delegate,
                                           processes=0)
    b = auvftc.monte_carlo_with_controller(sc, paper_faults_preset(sc), 4, 3, _delegate,
                                           processes=2)
    assert [x["energy_sq"] for x in a] == [x["energy_sq"] for x in b]


def test_a_wrench_goes_through_the_fault_tolerant_allocator():
    sc = depth_scenario(t_final=5.0).robust()
    tau = np.array([20.0, 0, 40.0, 0, 0, 5.0])
    r = auvftc.simulate(sc, controller=lambda t, obs: {"tau": tau})
    assert np.array_equal(r.arrays["tau_demand"][-1], tau)
    b = np.asarray(sc.thrusters.b)
    # attainable: the constrained allocator delivers it (after the rate-limited ramp)
    assert np.allclose(b @ r.u[-1], tau, atol=1e-2)
    assert not r.arrays["degraded"][-1]


def test_step_n_releases_the_gil():
    import threading

    plant = auvftc.Plant(short(t_final=1.0))
    block = np.zeros((200_000, 8))
    done = threading.Event()

    def work():
        plant.step_n(block)
        done.set()

    th = threading.Thread(target=work)
    th.start()
    spins = 0
    while not done.is_set():
        spins += 1
    th.join()
    # the main thread kept running while the core stepped 200 000 intervals (~0.1 s)
    assert spins > 1000, spins
