"""Sensing and navigation from Python: kits, sensor faults, the estimate the loop reads, metrics
on the true state, errors that name the parameter."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import auvftc
from auvftc import sensors as S


@pytest.fixture(scope="module")
def robust_kit_run():
    sc = auvftc.paper_scenario("ellipse-case1").robust().with_sensors("odin").replace(
        t_final=40.0)
    return sc, auvftc.simulate(sc)


def test_every_preset_kit_loads_with_every_field():
    assert S.kit_names() == ["bluerov2_heavy", "odin", "rexrov"]
    for name in S.kit_names():
        k = auvftc.Sensors.preset(name)
        assert k.is_kit and k.name and k.source
        for s in S.SENSORS:
            table = getattr(k, s)
            assert table is not None, (name, s)
            assert set(table) >= set(S.FIELDS[s]) - {"transceiver"}, (name, s)
        # the core accepts it
        auvftc.paper_scenario("ellipse-case1").robust().with_sensors(k).validate()


def test_perfect_sensing_is_the_default_and_reads_the_truth():
    sc = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=5.0)
    assert sc.sensors == auvftc.Sensors.perfect()
    r = auvftc.simulate(sc)
    np.testing.assert_array_equal(r.eta_hat, r.eta)
    np.testing.assert_array_equal(r.nu_hat, r.nu)
    np.testing.assert_array_equal(r.nav_error, 0.0)
    np.testing.assert_array_equal(r.z1_true, r.z1)
    assert "sensor_health" not in r.arrays
    assert r.summary["nav_error_rms"].tolist() == [0.0] * 6


def test_the_loop_reads_the_estimate_and_the_metrics_the_truth(robust_kit_run):
    sc, r = robust_kit_run
    # the estimate is not the truth, and nav_error is exactly their difference
    assert np.abs(r.eta_hat - r.eta).max() > 1e-3
    d = r.eta_hat - r.eta
    d[:, 3:] = (d[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(r.nav_error[:, :6], d, atol=1e-12)
    np.testing.assert_allclose(r.nav_error[:, 6:], r.nu_hat - r.nu, atol=1e-12)
    # z1_true = z1 (the law's, on eta_hat) + (eta - eta_hat)
    z = r.z1 - r.nav_error[:, :6]
    z[:, 3:] = (z[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(r.z1_true, z, atol=1e-12)
    after = r.t >= sc.t_transient - 1e-9
    np.testing.assert_allclose(r.summary["max_abs_z1_after"],
                               np.abs(r.z1_true[after]).max(axis=0), rtol=0, atol=0)
    np.testing.assert_allclose(r.summary["max_abs_e_after"], np.abs(r.e[after]).max(axis=0),
                               rtol=0, atol=0)
    # the navigation metrics are the log's
    np.testing.assert_allclose(r.summary["nav_error_rms"],
                               np.sqrt(np.mean(r.nav_error[:, :6] ** 2, axis=0)), rtol=1e-12)
    np.testing.assert_allclose(r.summary["max_abs_nav_error"],
                               np.abs(r.nav_error[:, :6]).max(axis=0), rtol=0, atol=0)
    np.testing.assert_allclose(r.summary["nu_nav_error_rms"],
                               np.sqrt(np.mean(r.nav_error[:, 6:] ** 2, axis=0)), rtol=1e-12)
    # the ODIN kit has no GNSS (NaN health), every present sensor stayed healthy
    assert np.isnan(r.sensor_health[:, 5]).all()
    assert (r.sensor_health[:, :5] > 0.5).mean() > 0.95


def test_sensor_faults_are_injected_and_the_filter_isolates_them():
    base = auvftc.paper_scenario("ellipse-case1").robust().with_sensors("odin").replace(
        t_final=30.0)
    heading = base.with_sensor_fault("ahrs", auvftc.Bias(onset=15.0, value=math.radians(8),
                                                          channel="heading"))
    r = auvftc.simulate(heading)
    k = int(round(15.0 / base.dt))
    assert r.sensor_health[k - 10, 0] > 0.5
    # isolated within 2 s of the onset, and the heading estimate stays off the biased AHRS
    assert (r.sensor_health[k:k + 200, 0] == 0.0).any()
    assert np.abs(r.nav_error[k + 300:, 5]).max() < math.radians(4)
    # a 3 s DVL dropout: isolated within 0.5 s, re-admitted, and the vehicle stays upright
    # (a 5 s dropout rolls it past 60° on dead reckoning: docs/sensors.md)
    drop = base.with_sensor_fault("dvl", auvftc.Dropout(onset=10.0, duration=3.0))
    r = auvftc.simulate(drop)
    assert (r.sensor_health[1050:1300, 2] == 0.0).all()
    assert r.sensor_health[-1, 2] > 0.5
    assert r.status == "finished" and math.isnan(r.summary["capsize_time"])


def test_toml_sensors_table_and_sensor_faults(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('base = "ellipse-case1"\nt_final = 5.0\n'
                 '[sensors]\npreset = "odin"\nseafloor_depth = 40.0\n'
                 '[sensors.dvl]\nrate = 4.0\n'
                 '[[sensor_faults]]\nsensor = "depth"\nkind = "bias"\nonset = 2.0\n'
                 'value = 0.3\n')
    sc = auvftc.Scenario.from_toml(p)
    assert sc.sensors.dvl["rate"] == 4.0 and sc.sensors.dvl["std_fixed"] > 0
    assert sc.sensors.seafloor_depth == 40.0
    assert sc.sensor_faults == ({"sensor": "depth", "kind": "bias", "onset": 2.0,
                                 "value": 0.3, "channel": 0, "drift": 0.0},)
    back = auvftc.Scenario.from_json(sc.to_json())
    assert back.sensors == sc.sensors and back.sensor_faults == sc.sensor_faults
    assert auvftc.simulate(sc).status == "finished"


def test_scaled_multiplies_every_noise_figure_and_nothing_else():
    k = auvftc.Sensors.preset("bluerov2_heavy")
    z = k.scaled(0.0)
    for s in S.SENSORS:
        for f, v in getattr(k, s).items():
            want = 0.0 if f in S.NOISE_FIELDS[s] else v
            assert getattr(z, s)[f] == want, (s, f)
    two = k.scaled(2.0)
    assert two.dvl["std_fixed"] == 2 * k.dvl["std_fixed"]
    assert two.dvl["rate"] == k.dvl["rate"]


@pytest.mark.parametrize("change, needle", [
    (dict(dvl={"std_fixed": -0.1}), "sensors.dvl.std_fixed"),
    (dict(dvl={"rate": 500.0}), "sensors.dvl.rate"),
    (dict(usbl={"latency": 9.0}), "sensors.usbl.latency"),
    (dict(usbl={"outlier_probability": 2.0}), "sensors.usbl.outlier_probability"),
    (dict(navigation={"gate": 1.5}), "sensors.navigation.gate"),
    (dict(navigation={"model_error_time": 0.5}), "sensors.navigation.model_error_time"),
    (dict(navigation={"model_error_time": -1.0}), "sensors.navigation.model_error_time"),
    (dict(navigation={"output_smoothing": 20.0}), "sensors.navigation.output_smoothing"),
])
def test_bad_sensor_settings_are_named_errors(change, needle):
    sc = auvftc.paper_scenario("ellipse-case1").with_sensors(
        auvftc.Sensors.preset("odin").updated(**change))
    with pytest.raises(auvftc.ParameterError, match=needle.replace(".", r"\.")):
        sc.validate()


def test_bad_names_and_profiles_say_what_was_expected():
    sc = auvftc.paper_scenario("ellipse-case1")
    with pytest.raises(auvftc.ParameterError, match="odin"):
        sc.with_sensors("odn")
    with pytest.raises(auvftc.ParameterError, match="dvl"):
        sc.with_sensors("odin").with_sensor_fault("dlv", auvftc.Dropout(onset=1.0))
    with pytest.raises(auvftc.ParameterError, match="heading"):
        sc.with_sensors("odin").with_sensor_fault("ahrs", auvftc.Bias(onset=1.0, value=0.1,
                                                                      channel="yaw"))
    with pytest.raises(auvftc.ScenarioError, match="did you mean"):
        auvftc.Sensors.preset("odin").updated(dvl={"std_fixd": 0.1})
    with pytest.raises(auvftc.ParameterError, match="sensor_faults"):
        sc.with_sensor_fault("dvl", auvftc.Dropout(onset=1.0)).validate()
    yaw = auvftc.paper_scenario("beaver-yaw1-eq26")
    with pytest.raises(auvftc.UnsupportedError, match="6-DOF"):
        yaw.with_sensors("odin").validate()


def test_a_dvl_that_never_locks_warns():
    sc = auvftc.paper_scenario("ellipse-case1").replace(t_final=2.0).with_sensors(
        auvftc.Sensors.preset("odin").updated(seafloor_depth=500.0))
    with pytest.warns(auvftc.SensorWarning, match="never has bottom lock"):
        auvftc.simulate(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("error", auvftc.SensorWarning)
        auvftc.simulate(sc.with_sensors("odin"))


def _health_zero_episodes(r):
    """Per present sensor, how often its health fell to exactly 0 (an isolation or a silence:
    the health window's fraction of fused samples never reaches 0 otherwise)."""
    out = {}
    for j, name in enumerate(("ahrs", "gyro", "dvl", "depth", "usbl", "gnss")):
        h = r.sensor_health[:, j]
        if np.isnan(h).all():
            continue
        z = h == 0.0
        out[name] = int(np.sum(z & ~np.r_[False, z[:-1]]))
    return out


@pytest.mark.parametrize("vehicle", ["bluerov2_heavy", "rexrov"])
def test_each_preset_vehicle_with_its_own_kit_isolates_no_sensor_through_the_start(vehicle):
    # Before the attitude channel integrated the gyro samples by the trapezoid and took the
    # AHRS's unseen bias into its process noise, the AHRS of both kits was isolated within
    # 1.3 s of the start (RexROV 0.34 s, BlueROV2 Heavy 1.22 s) and never re-admitted, and the
    # depth sensor and USBL followed (docs/sensors.md). Later isolations remain (RexROV's AHRS
    # at about 25 s, docs/sensors.md): this run covers the start's manoeuvre, 20 s.
    from auvftc import vehicles

    sc = vehicles.ellipse_scenario(vehicle).with_sensors(auvftc.Sensors.preset(vehicle))
    for seed in (0, 1):
        r = auvftc.simulate(sc.replace(t_final=20.0, seed=seed))
        assert r.status == "finished"
        episodes = _health_zero_episodes(r)
        assert set(episodes) == {"ahrs", "gyro", "dvl", "depth", "usbl"}
        assert all(n == 0 for n in episodes.values()), (seed, episodes)
        # the attitude estimate stays within a few AHRS bias sigmas of the truth
        kit = auvftc.Sensors.preset(vehicle).ahrs
        bound = 5 * max(kit["roll_pitch_bias"], kit["roll_pitch_std"])
        assert np.abs(r.nav_error[200:, 3:5]).max() < bound, seed


@pytest.mark.slow
def test_rexrov_with_its_own_kit_keeps_e_in_region():
    # docs/sensors.md, "Each preset vehicle with its own kit": 0 % before, 100 % after
    from auvftc import vehicles
    from auvftc.montecarlo import Uniform

    sc = vehicles.ellipse_scenario("rexrov").with_sensors(auvftc.Sensors.preset("rexrov"))
    res = auvftc.monte_carlo(sc, [Uniform("uncertainty", 0.5, 1.0)], n_runs=20, seed=11,
                             progress=False)
    assert res.to_dataframe().e_in_region_after.mean() >= 0.95


def test_a_large_per_run_ahrs_bias_is_not_rejected_at_the_start():
    # The attitude channel tracks the AHRS's angle, Θ + b: its initial covariance holds the
    # AHRS's per-run bias variance. Without it the BlueROV2 Heavy's 0.1 rad heading bias
    # (seeds 7, 12, 13) failed the gate on the first five samples and isolated the AHRS at
    # 0.08 s for the whole run.
    from auvftc import vehicles

    sc = vehicles.ellipse_scenario("bluerov2_heavy").with_sensors(
        auvftc.Sensors.preset("bluerov2_heavy"))
    for seed in (7, 12, 13):
        r = auvftc.simulate(sc.replace(t_final=5.0, seed=seed))
        assert (r.sensor_health[:, 0] > 0.5).all(), seed


def test_the_model_error_fit_estimates_the_thrust_scale_and_the_current():
    """The navigation filter's model-error fit, in the closed loop: the nominal model is the
    plant scaled by c = 0.6 (every mass, damping and restoring term), so the thrust scale is
    s = c - 1 = -0.4; the paper's current is -0.49 m/s north in the mean. Measured (seed
    2027): s_hat -0.420 to -0.398 and the north current -0.491 to -0.458 m/s over 40-100 s.
    Off (model_error_time = 0) the arrays are NaN; with perfect sensing they are absent."""
    sc = auvftc.paper_scenario("ellipse-case1").robust().with_sensors("odin").replace(
        seed=2027, uncertainty=0.6)
    r = auvftc.simulate(sc)
    late = r.t > 40.0
    s = r.thrust_scale_hat[late]
    assert np.all(np.abs(s - (0.6 - 1.0)) < 0.03), (s.min(), s.max())
    vc = r.current_hat[late]
    true_mean = r.current[r.t > 10.0].mean(axis=0)
    assert abs(true_mean[0] + 0.49) < 0.02
    np.testing.assert_allclose(vc.mean(axis=0), true_mean, atol=0.03)
    assert np.all(np.abs(vc[:, 1:]) < 0.06)
    off = auvftc.simulate(sc.replace(t_final=5.0).with_sensors(
        auvftc.Sensors.preset("odin").updated(navigation={"model_error_time": 0.0})))
    assert np.isnan(off.thrust_scale_hat).all() and np.isnan(off.current_hat).all()
    perfect = auvftc.simulate(auvftc.paper_scenario("ellipse-case1").replace(t_final=1.0))
    assert "current_hat" not in perfect.arrays and "thrust_scale_hat" not in perfect.arrays
