"""The 6-DOF plant (issue 2): Rust against the numpy reference, open loop, boundary errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc import oracle as ref


def open_loop_config(**kw):
    veh = kw.pop("vehicle", auvftc.Fossen6Vehicle.odin())
    th = kw.pop("thrusters", auvftc.Thrusters.odin())
    cfg = {"vehicle": veh.to_dict(), "thrusters": th.to_dict(),
           "eta0": [0.4, 0.4, -0.4, math.pi / 18, math.pi / 18, math.pi / 9], "dt": 0.01}
    cfg.update(kw)
    return cfg


def test_derivative_matches_reference_on_random_states(rng):
    veh = auvftc.Fossen6Vehicle.odin()
    vj = json.dumps(veh.to_dict())
    plant = ref.Fossen6(ref.odin())     # the oracle's own ODIN, not the core's preset
    for _ in range(300):
        eta = np.concatenate([rng.normal(0, 5, 3), rng.uniform(-1.4, 1.4, 3)])
        nu = rng.normal(0, 1.0, 6)
        tau = rng.normal(0, 100, 6)
        vc = rng.normal(0, 0.5, 3)
        got = _core.plant_derivative(vj, eta, nu, tau, vc)
        want = plant.derivative(np.concatenate([eta, nu]), tau, vc)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_yaw_model_derivative_matches_reference():
    veh = auvftc.YawVehicle.beaver2()
    got = _core.plant_derivative(json.dumps(veh.to_dict()), np.array([0.3]), np.array([-0.7]),
                                 np.array([12.0]), np.zeros(3))
    want = ref.Yaw1(ref.beaver2()).derivative(np.array([0.3, -0.7]), np.array([12.0]))
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_open_loop_10s_matches_reference_with_faults_saturation_and_current(rng):
    n = 1000
    t = np.arange(n) * 0.01
    # smooth commands that push through the amplitude and rate limits
    u_cmd = np.stack([250 * np.sin(0.5 * t + i) + 30 * np.cos(3 * t * (i + 1)) for i in range(8)],
                     axis=1)
    faults = [{"kind": "eq26", "onset": 2.0}] + [{"kind": "none"}] * 3 + \
        [{"kind": "total", "onset": 5.0}, {"kind": "stuck", "onset": 7.0, "value": 40.0}] + \
        [{"kind": "none"}] * 2
    cfg = open_loop_config(faults=faults, current={"enabled": True}, seed=7)
    out = _core.open_loop(json.dumps(cfg), u_cmd)
    assert out["status"]["status"] == "finished"
    # the oracle's own ODIN, thruster matrix and limits (the core's come through cfg)
    want = ref.simulate_open_loop(ref.Fossen6(ref.odin()),
                                  np.array(cfg["eta0"] + [0.0] * 6), u_cmd, 0.01,
                                  ref.odin_B(), ref.odin_limits(), faults, out["current"])
    np.testing.assert_allclose(out["u_applied"], want["u_applied"], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(out["K"], want["K"], rtol=1e-12, atol=1e-15)
    x_rust = np.concatenate([out["eta"], out["nu"]], axis=1)
    scale = np.max(np.abs(want["x"]), axis=0) + 1e-3
    assert np.max(np.abs(x_rust - want["x"]) / scale) < 1e-6
    np.testing.assert_allclose(out["x_final"], want["x_final"], rtol=1e-6, atol=1e-8)
    # the thrusters never exceed amplitude or rate limits
    ua = out["u_applied"][:, :4]
    assert np.all(np.abs(ua) <= 200 + 1e-9)
    assert np.all(np.abs(np.diff(ua, axis=0)) <= 100 * 0.01 + 1e-9)
    assert np.all(out["u_applied"][700:, 5] == 40.0)  # stuck thruster
    assert np.any(np.abs(out["current"]) > 0)


def test_same_seed_bit_identical_current():
    cfg = open_loop_config(current={"enabled": True}, seed=3)
    u = np.zeros((300, 8))
    a = _core.open_loop(json.dumps(cfg), u)
    b = _core.open_loop(json.dumps(cfg), u)
    c = _core.open_loop(json.dumps(dict(cfg, seed=4)), u)
    assert np.array_equal(a["current"], b["current"]) and np.array_equal(a["eta"], b["eta"])
    assert not np.array_equal(a["current"], c["current"])


def _bad(cfg_changes=None, u=None, expect="", vehicle=None, thrusters=None):
    cfg = open_loop_config(**({} if vehicle is None else {"vehicle": vehicle}),
                           **({} if thrusters is None else {"thrusters": thrusters}))
    cfg.update(cfg_changes or {})
    with pytest.raises(ValueError) as e:
        _core.open_loop(json.dumps(cfg), np.zeros((10, 8)) if u is None else u)
    assert expect in str(e.value), str(e.value)
    return e.value


@pytest.mark.parametrize("case,expect", [
    ({"u": np.zeros((10, 7))}, "u_cmd"),
    ({"u": np.full((10, 8), np.nan)}, "u_cmd[0][0]"),
    ({"vehicle": auvftc.Fossen6Vehicle.odin().replace(mass=-1.0)}, "vehicle.mass"),
    ({"vehicle": auvftc.Fossen6Vehicle.odin().replace(
        added_mass=np.diag([-1e4, 0, 0, 0, 0, 0]).tolist())}, "positive definite"),
    ({"thrusters": auvftc.Thrusters.odin().with_limits(200, 0.0)}, "rate_max"),
    ({"cfg_changes": {"eta0": [0, 0, 0, 0, math.pi / 2, 0]}}, "eta0[4]"),
    ({"cfg_changes": {"eta0": [0, 0, 0]}}, "eta0"),
    ({"cfg_changes": {"dt": 0.0}}, "dt"),
])
def test_bad_input_raises_named_exception(case, expect):
    err = _bad(expect=expect, **case)
    assert isinstance(err, auvftc.ParameterError)


def test_nan_state_in_derivative_is_an_exception():
    vj = json.dumps(auvftc.Fossen6Vehicle.odin().to_dict())
    with pytest.raises(auvftc.ParameterError, match=r"eta\[1\]"):
        _core.plant_derivative(vj, np.array([0, np.nan, 0, 0, 0, 0.0]), np.zeros(6), np.zeros(6),
                               np.zeros(3))
    with pytest.raises(auvftc.SingularityError):
        _core.plant_derivative(vj, np.array([0, 0, 0, 0, math.pi / 2, 0.0]), np.zeros(6),
                               np.zeros(6), np.zeros(3))
    with pytest.raises(auvftc.ParameterError, match="tau"):
        _core.plant_derivative(vj, np.zeros(6), np.zeros(6), np.zeros(5), np.zeros(3))


def test_python_open_loop_wrapper_and_npz(tmp_path):
    u = np.full((200, 8), 50.0)
    r = auvftc.simulate_open_loop(auvftc.Fossen6Vehicle.odin(), auvftc.Thrusters.odin(), u,
                                  eta0=[0.0] * 6, faults=[auvftc.TotalFailure(onset=1.0)]
                                  + [auvftc.NoFault()] * 7, current=auvftc.Current(), seed=5)
    assert r.status == "finished"
    for name in ("t", "eta", "nu", "tau", "u_cmd", "u_applied", "K", "current"):
        assert len(r[name]) == 200
    assert r.K[150, 0] == 1.0 and r.K[50, 0] == 0.0
    assert r.x_final.shape == (12,)
    path = r.save(tmp_path / "ol")
    with np.load(path) as z:
        np.testing.assert_array_equal(z["eta"], r.eta)
    with pytest.raises(auvftc.ParameterError, match="u_cmd"):
        auvftc.simulate_open_loop(auvftc.Fossen6Vehicle.odin(), auvftc.Thrusters.odin(),
                                  np.zeros(8), eta0=[0.0] * 6)
