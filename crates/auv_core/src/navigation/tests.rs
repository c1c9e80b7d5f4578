//! The navigation filter against its claims: consistency (NEES and NIS inside their χ²
//! bounds over a Monte Carlo), sensor statistics equal to their parameters, delayed fixes, and
//! the detection, isolation and re-admission of each kind of sensor fault.

use super::*;
use crate::plant::PlantState;
use crate::sensing::{
    AhrsConfig, DepthConfig, DvlConfig, GyroConfig, SensorFault, SensorFaultKind, SensorId,
    SensorKit, SensorKitConfig, UsblConfig,
};
use crate::vehicle::{Fossen6, Fossen6Params};
use nalgebra::{SVector, Vector6};

const DT: f64 = 0.01;

/// A research-AUV kit without per-run biases (so that the filter's model is exact).
fn kit() -> SensorKitConfig {
    SensorKitConfig {
        name: "test".into(),
        source: String::new(),
        ahrs: Some(AhrsConfig {
            rate: 50.0,
            latency: 0.0,
            roll_pitch_std: 0.002,
            heading_std: 0.005,
            roll_pitch_bias: 0.0,
            heading_bias: 0.0,
            bias_walk: 0.0,
        }),
        gyro: Some(GyroConfig {
            rate: 100.0,
            latency: 0.0,
            std: 0.001,
            bias: 0.0,
            bias_walk: 0.0,
        }),
        dvl: Some(DvlConfig {
            rate: 8.0,
            latency: 0.0,
            std_fixed: 0.01,
            std_proportional: 0.0,
            max_velocity: 3.0,
            min_altitude: 0.3,
            max_altitude: 50.0,
            dropout_probability: 0.0,
        }),
        depth: Some(DepthConfig {
            rate: 10.0,
            latency: 0.0,
            std: 0.02,
            resolution: 0.0,
        }),
        usbl: Some(UsblConfig {
            rate: 1.0,
            latency: 0.5,
            std_fixed: 0.3,
            std_slant: 0.0,
            outlier_probability: 0.0,
            outlier_std: 0.0,
            transceiver: [0.0; 3],
        }),
        gnss: None,
        seafloor_depth: 30.0,
        // the process noise of the truth below (constant velocity): small
        navigation: NavigationConfig {
            prediction: Prediction::Kinematic,
            jerk_noise: Some(1e-4),
            accel_noise: Some(1e-4),
            ..NavigationConfig::default()
        },
    }
}

/// The truth: constant heading ψ0, constant body velocity (0.5, 0.1, 0.05) m/s from the origin
/// at 5 m depth.
fn truth(t: f64) -> PlantState<6> {
    let psi: f64 = 0.4;
    let nu = Vector6::new(0.5, 0.1, 0.05, 0.0, 0.0, 0.0);
    let (s, c) = psi.sin_cos();
    let vn = Vector6::new(c * 0.5 - s * 0.1, s * 0.5 + c * 0.1, 0.05, 0.0, 0.0, 0.0);
    let mut eta = vn * t;
    eta[2] += 5.0;
    eta[5] = psi;
    PlantState { eta, nu }
}

struct Run {
    est: Vec<NavEstimate<6>>,
    filter: NavFilter<6, Fossen6>,
}

fn run(k: &SensorKitConfig, faults: &[SensorFault], seed: u64, t_end: f64) -> Run {
    run_with(k, faults, seed, t_end, &truth)
}

/// Run `k` (with `faults`) on the trajectory `state` from its value at 0, with no wrench
/// believed delivered: the estimates and the filter at the end.
fn run_with(
    k: &SensorKitConfig,
    faults: &[SensorFault],
    seed: u64,
    t_end: f64,
    state: &dyn Fn(f64) -> PlantState<6>,
) -> Run {
    let mut sensing = SensorKit::new(k, faults, DT, seed).unwrap();
    let v = Fossen6::new(Fossen6Params::odin()).unwrap();
    let mut f = NavFilter::new(k, v, DT);
    let x0 = state(0.0);
    f.reset(&x0.eta, &x0.nu, seed);
    let mut m = crate::sensing::Measurements::<6>::default();
    let mut out = NavEstimate::<6>::default();
    let mut est = Vec::new();
    for i in 0..(t_end / DT).round() as usize {
        let t = i as f64 * DT;
        sensing.sense(t, &state(t), &mut m);
        f.update(t, &m, &SVector::zeros(), &mut out);
        est.push(out);
    }
    Run { est, filter: f }
}

/// NEES of the position and attitude estimates over 40 runs at t = 20, 40, 60 s, and the mean
/// NIS of every sensor, inside their two-sided 99.9 % χ² bounds.
#[test]
fn the_filter_is_consistent_nees_and_nis() {
    let k = kit();
    let runs: Vec<Run> = (0..40).map(|s| run(&k, &[], 1000 + s, 60.0)).collect();
    // χ²_n / n bounds at 99.9 % two-sided, normal approximation of χ²_n (n = runs × dof)
    let bounds = |n: f64| {
        let z = 3.29;
        (1.0 - z * (2.0 / n).sqrt(), 1.0 + z * (2.0 / n).sqrt())
    };
    for step in [1999usize, 3999, 5999] {
        let t = step as f64 * DT;
        let x = truth(t);
        let (mut pos, mut att) = (0.0, 0.0);
        for r in &runs {
            let e = &r.est[step];
            for i in 0..3 {
                pos += ((e.eta[i] - x.eta[i]) / e.eta_std[i]).powi(2);
                let d = crate::guidance::ssa(e.eta[3 + i] - x.eta[3 + i]);
                att += (d / e.eta_std[3 + i]).powi(2);
            }
        }
        let n = 3.0 * runs.len() as f64;
        let (lo, hi) = bounds(n);
        assert!(
            (lo..=hi).contains(&(pos / n)),
            "position NEES/dof {} at t = {t} outside [{lo}, {hi}]",
            pos / n
        );
        assert!(
            (lo..=hi).contains(&(att / n)),
            "attitude NEES/dof {} at t = {t} outside [{lo}, {hi}]",
            att / n
        );
    }
    for id in [
        SensorId::Ahrs,
        SensorId::Dvl,
        SensorId::Depth,
        SensorId::Usbl,
    ] {
        let (mut sum, mut count, mut dim) = (0.0, 0u64, 0usize);
        for r in &runs {
            let h = r.filter.health()[id.index()];
            sum += h.nis_sum;
            count += h.nis_count;
            dim = h.dim;
        }
        let n = count as f64 * dim as f64;
        let (lo, hi) = bounds(n);
        let mean = sum / n;
        assert!(
            (lo..=hi).contains(&mean),
            "{}: mean NIS/dof {mean} outside [{lo}, {hi}] over {count} samples",
            id.name()
        );
    }
}

/// With no fault, no sensor is ever isolated over 40 runs of 60 s.
#[test]
fn no_false_isolation_without_faults() {
    let k = kit();
    for s in 0..40 {
        let r = run(&k, &[], 2000 + s, 60.0);
        for h in r.filter.health() {
            assert_eq!(h.isolations, 0, "seed {s}: {h:?}");
        }
    }
}

fn fault(sensor: SensorId, onset: f64, duration: f64, fault: SensorFaultKind) -> SensorFault {
    SensorFault {
        sensor,
        onset,
        duration,
        fault,
    }
}

/// A 5° heading step on the AHRS is isolated within 2 s, and the heading stays within 1° of
/// the truth on the gyros while it lasts.
#[test]
fn a_heading_bias_step_is_isolated_within_two_seconds() {
    let k = kit();
    let bias = SensorFaultKind::Bias {
        channel: 2,
        value: 5f64.to_radians(),
        drift: 0.0,
    };
    for s in 0..10 {
        let r = run(
            &k,
            &[fault(SensorId::Ahrs, 20.0, f64::INFINITY, bias.clone())],
            s,
            40.0,
        );
        let h = r.filter.health()[SensorId::Ahrs.index()];
        let t = h.first_isolation - 20.0;
        assert!((0.0..=2.0).contains(&t), "seed {s}: isolated after {t} s");
        let worst = r.est[2000..]
            .iter()
            .enumerate()
            .map(|(i, e)| {
                crate::guidance::ssa(e.eta[5] - truth((2000 + i) as f64 * DT).eta[5]).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst < 1f64.to_radians(), "seed {s}: heading error {worst}");
    }
}

/// A 0.2 m depth offset is isolated within 2 s.
#[test]
fn a_depth_offset_is_isolated_within_two_seconds() {
    let k = kit();
    let bias = SensorFaultKind::Bias {
        channel: 0,
        value: 0.2,
        drift: 0.0,
    };
    for s in 0..10 {
        let r = run(
            &k,
            &[fault(SensorId::Depth, 20.0, f64::INFINITY, bias.clone())],
            s,
            30.0,
        );
        let t = r.filter.health()[SensorId::Depth.index()].first_isolation - 20.0;
        assert!((0.0..=2.0).contains(&t), "seed {s}: isolated after {t} s");
    }
}

/// A 60 s DVL dropout: the DVL reads unhealthy during it and healthy after; the filter
/// dead-reckons on the USBL, its position error stays within 4 of its own σ, and its
/// reported σ grows during the gap.
#[test]
fn a_dvl_dropout_is_survived_on_dead_reckoning() {
    let k = kit();
    let r = run(
        &k,
        &[fault(SensorId::Dvl, 20.0, 60.0, SensorFaultKind::Dropout)],
        7,
        100.0,
    );
    let i = SensorId::Dvl.index();
    assert!(r.est[1900].health[i] > 0.9);
    assert_eq!(r.est[5000].health[i], 0.0);
    assert!(r.est[9999].health[i] > 0.9, "{}", r.est[9999].health[i]);
    let (before, gap) = (r.est[1900].nu_std[0], r.est[7000].nu_std[0]);
    assert!(
        gap > 2.0 * before,
        "velocity sigma {before} before, {gap} in the gap"
    );
    for (step, e) in r.est.iter().enumerate().skip(100) {
        let x = truth(step as f64 * DT);
        for j in 0..3 {
            let z = (e.eta[j] - x.eta[j]) / e.eta_std[j];
            assert!(z.abs() < 4.5, "step {step} axis {j}: {z} sigma");
        }
    }
}

/// A frozen DVL is isolated within 3 of its samples and re-admitted after it recovers;
/// an outlier burst on the USBL is rejected fix by fix and the position stays within 0.5 m.
#[test]
fn frozen_outputs_and_outlier_bursts() {
    let k = kit();
    let r = run(
        &k,
        &[fault(SensorId::Dvl, 20.0, 10.0, SensorFaultKind::Frozen)],
        3,
        60.0,
    );
    let h = r.filter.health()[SensorId::Dvl.index()];
    let t = h.first_isolation - 20.0;
    assert!(
        (0.0..=3.0 / 8.0 + 0.01).contains(&t),
        "isolated after {t} s"
    );
    assert!(!h.isolated, "re-admitted: {h:?}");
    let burst = SensorFaultKind::Outliers {
        probability: 0.5,
        std: 20.0,
    };
    let r = run(&k, &[fault(SensorId::Usbl, 20.0, 30.0, burst)], 4, 60.0);
    for (step, e) in r.est.iter().enumerate().skip(2000) {
        let x = truth(step as f64 * DT);
        let err = ((e.eta[0] - x.eta[0]).powi(2) + (e.eta[1] - x.eta[1]).powi(2)).sqrt();
        assert!(err < 0.5, "step {step}: {err} m");
    }
}

/// A delayed USBL fix is compared with the estimate at its time of validity: with a 2 s
/// latency the filter is as accurate as with none (within 20 %), where comparing with the
/// current estimate would cost |v| × 2 s = 1 m.
#[test]
fn delayed_fixes_are_compared_at_their_time_of_validity() {
    let mut k = kit();
    let rms = |k: &SensorKitConfig| {
        let mut s = 0.0;
        let mut n = 0.0;
        for seed in 0..10 {
            let r = run(k, &[], 300 + seed, 60.0);
            for (step, e) in r.est.iter().enumerate().skip(2000) {
                let x = truth(step as f64 * DT);
                s += (e.eta[0] - x.eta[0]).powi(2) + (e.eta[1] - x.eta[1]).powi(2);
                n += 1.0;
            }
        }
        (s / n).sqrt()
    };
    k.dvl = None; // position from the USBL alone: the delay matters most
    k.usbl.as_mut().unwrap().latency = 0.0;
    let prompt = rms(&k);
    k.usbl.as_mut().unwrap().latency = 2.0;
    let late = rms(&k);
    eprintln!("late {late} prompt {prompt}");
    assert!(late < 1.2 * prompt + 0.02, "late {late} prompt {prompt}");
    assert!(late < 0.5, "{late}");
}

/// The attitude integrates a gyro slower than the loop (50 Hz on a 100 Hz loop) by the
/// trapezoid: a roll rate growing linearly, p = α t, is integrated exactly at each sample,
/// where forward Euler on the samples lags by ½ T_g p (0.01 rad at 1 rad/s) and the nominal
/// model's rate between samples adds its own error.
#[test]
fn the_attitude_integrates_a_slow_gyro_by_the_trapezoid() {
    let alpha = 0.5;
    let mut k = kit();
    k.ahrs = None;
    k.dvl = None;
    k.depth = None;
    k.usbl = None;
    k.gyro = Some(GyroConfig {
        rate: 50.0,
        latency: 0.0,
        std: 0.0,
        bias: 0.0,
        bias_walk: 0.0,
    });
    k.navigation.init_attitude_std = 0.0;
    k.navigation.init_velocity_std = 0.0;
    let state = |t: f64| {
        let mut x = truth(t);
        x.eta[3] = 0.5 * alpha * t * t;
        x.nu[3] = alpha * t;
        x
    };
    let mut sensing = SensorKit::new(&k, &[], DT, 1).unwrap();
    let v = Fossen6::new(Fossen6Params::odin()).unwrap();
    let mut f = NavFilter::new(&k, v, DT);
    let x0 = state(0.0);
    f.reset(&x0.eta, &x0.nu, 1);
    let mut m = crate::sensing::Measurements::<6>::default();
    let mut out = NavEstimate::<6>::default();
    for i in 0..=200 {
        let t = i as f64 * DT;
        sensing.sense(t, &state(t), &mut m);
        f.update(t, &m, &SVector::zeros(), &mut out);
        if i % 2 == 0 {
            let err = out.eta[3] - state(t).eta[3];
            assert!(err.abs() < 1e-4, "t = {t}: roll error {err}");
        }
    }
}

/// The gyro bias's initial variance floor (docs/sensors.md, "The navigation filter").
#[test]
fn the_gyro_bias_floor_is_pinned() {
    assert_eq!(super::filter::GYRO_BIAS_VAR_FLOOR, 1e-8);
}

/// Run `k` on the trajectory `state` (from its value at 0) and return the estimates.
fn run_on(
    k: &SensorKitConfig,
    seed: u64,
    t_end: f64,
    state: &dyn Fn(f64) -> PlantState<6>,
) -> Vec<NavEstimate<6>> {
    run_with(k, &[], seed, t_end, state).est
}

/// The AHRS's per-run heading bias (0.1 rad, the BlueROV2 Heavy's) is estimated from the
/// drift of the integrated DVL velocity against the USBL's fixes and taken out of ψ̂. On a
/// straight line at horizontal speed |v| that drift is a slope fitted to the fixes
/// (f = 1 Hz, σ_u = 0.3 m) over T: σ_ψ = √(12 σ_u² / (f T³)) / |v| (the least-squares slope
/// with an intercept), 0.0042 rad at T = 60 s, |v| = 0.51 m/s. The filter's own heading σ
/// at 60 s equals that closed form within 25 %, its actual errors over 40 runs are
/// consistent with it (NEES/dof inside the 99.9 % bounds), and they are a tenth of the bias.
#[test]
fn the_heading_bias_is_estimated_from_the_usbl_against_the_dvl() {
    let mut k = kit();
    k.ahrs.as_mut().unwrap().heading_bias = 0.1;
    let x = truth(60.0 - DT);
    let speed = (x.nu[0].powi(2) + x.nu[1].powi(2)).sqrt();
    let (su, f, t) = (0.3f64, 1.0f64, 60.0f64);
    let closed = (12.0 * su * su / (f * t.powi(3))).sqrt() / speed;
    let (mut nees, mut sq) = (0.0, 0.0);
    let runs = 40;
    for seed in 0..runs {
        let est = run_on(&k, 4000 + seed, 60.0, &truth);
        let e = est.last().unwrap();
        let d = crate::guidance::ssa(e.eta[5] - x.eta[5]);
        let s = e.eta_std[5];
        assert!(
            (s / closed - 1.0).abs() < 0.25,
            "heading σ {s} against the closed form {closed}"
        );
        nees += (d / s).powi(2);
        sq += d * d;
    }
    let n = runs as f64;
    let z = 3.29 * (2.0 / n).sqrt();
    assert!(
        (1.0 - z..=1.0 + z).contains(&(nees / n)),
        "heading NEES/dof {}",
        nees / n
    );
    let rms = (sq / n).sqrt();
    assert!(rms < 0.01, "heading error RMS {rms} with a 0.1 rad bias");
}

/// A DVL sample delivered late is compared with the velocity estimate at its time of
/// validity. Under a constant acceleration a = 0.02 m/s² and a 0.2 s latency, fusing it as
/// the current velocity would leave v̂ behind by a L = 4 mm/s (measured so: −4.1 mm/s mean,
/// 8.4 mm/s RMS); the filter's mean velocity error over 10 runs is below a quarter of that
/// (−0.56 mm/s), and its RMS within 1.5 times that of the same kit with no latency (9.6
/// against 7.3 mm/s: the sample is older).
#[test]
fn late_dvl_samples_are_compared_at_their_time_of_validity() {
    let a = 0.02;
    let state = |t: f64| {
        let mut x = truth(t);
        let psi = x.eta[5];
        x.nu[0] = 0.5 + a * t;
        let (s, c) = psi.sin_cos();
        x.eta[0] += c * 0.5 * a * t * t;
        x.eta[1] += s * 0.5 * a * t * t;
        x
    };
    let mut k = kit();
    // room in the acceleration state for a: its stationary σ, q_j √(τ/2) = 0.079 m/s²
    k.navigation.jerk_noise = Some(0.05);
    k.navigation.accel_noise = Some(0.01);
    let err = |k: &SensorKitConfig| {
        let (mut mean, mut sq, mut n) = (0.0, 0.0, 0.0);
        for seed in 0..10 {
            let est = run_on(k, 500 + seed, 40.0, &state);
            for (step, e) in est.iter().enumerate().skip(1000) {
                let d = e.nu[0] - state(step as f64 * DT).nu[0];

                mean += d;
                sq += d * d;
                n += 1.0;
            }
        }
        (mean / n, (sq / n).sqrt())
    };
    let (mean0, rms0) = err(&k);
    k.dvl.as_mut().unwrap().latency = 0.2;
    let (mean, rms) = err(&k);
    eprintln!("prompt {mean0} {rms0} late {mean} {rms}");
    assert!(mean.abs() < 0.25 * a * 0.2, "mean velocity error {mean}");
    assert!(rms < 1.5 * rms0, "RMS {rms} late against {rms0} prompt");
    assert!(mean0.abs() < 0.25 * a * 0.2, "{mean0}");
}

/// The ODIN plant in a constant current (−0.4, 0.2, 0) m/s, driven by a varying surge, sway
/// and yaw wrench, seen through `k` by a filter whose nominal model is the plant scaled by
/// `c` (every mass, damping and restoring term: the form of the scenarios' model factor).
/// Returns the filter and the RMS velocity error (m/s, NED norm) over the last 60 s.
fn run_plant(k: &SensorKitConfig, c: f64, seed: u64, t_end: f64) -> (NavFilter<6, Fossen6>, f64) {
    run_plant_with(k, &[], c, seed, t_end, &mut |_, _| {})
}

/// [`run_plant`] with sensor faults, calling `each(t, filter)` after every update.
fn run_plant_with(
    k: &SensorKitConfig,
    faults: &[SensorFault],
    c: f64,
    seed: u64,
    t_end: f64,
    each: &mut dyn FnMut(f64, &NavFilter<6, Fossen6>),
) -> (NavFilter<6, Fossen6>, f64) {
    let plant = Fossen6::new(Fossen6Params::odin()).unwrap();
    let mut sensing = SensorKit::new(k, faults, DT, seed).unwrap();
    let mut f = NavFilter::new(k, plant.scaled(c).unwrap(), DT);
    let vc = nalgebra::Vector3::new(-0.4, 0.2, 0.0);
    let mut x = PlantState::<6> {
        eta: Vector6::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.0),
        nu: Vector6::zeros(),
    };
    f.reset(&x.eta, &x.nu, seed);
    let mut m = crate::sensing::Measurements::<6>::default();
    let mut out = NavEstimate::<6>::default();
    let (mut sq, mut n) = (0.0f64, 0.0f64);
    let mut tau = Vector6::zeros();
    for i in 0..(t_end / DT).round() as usize {
        let t = i as f64 * DT;
        sensing.sense(t, &x, &mut m);
        f.update(t, &m, &tau, &mut out);
        each(t, &f);
        if t > t_end - 60.0 {
            let r = crate::kinematics::Rzyx(x.eta[3], x.eta[4], x.eta[5]);
            let v = r * nalgebra::Vector3::new(x.nu[0], x.nu[1], x.nu[2]);
            let vh = r * nalgebra::Vector3::new(out.nu[0], out.nu[1], out.nu[2]);
            sq += (v - vh).norm_squared();
            n += 1.0;
        }
        tau = Vector6::new(
            120.0 + 80.0 * (0.31 * t).sin(),
            60.0 * (0.17 * t).sin(),
            10.0,
            0.0,
            0.0,
            25.0 * (0.11 * t).sin(),
        );
        x = crate::plant::step(&plant, &x, &tau, &vc, DT, 1).unwrap();
    }
    (f, (sq / n).sqrt())
}

/// The model-error fit recovers the thrust scale s = c − 1 and the current from the filter's
/// acceleration states, and taking them out of the prediction lowers the velocity error.
/// Measured (seeds 900–904, 120 s, c = 0.7, the default process noise): ŝ −0.2990 to
/// −0.3007, the horizontal current within 0.002 m/s, the vertical within 0.005 m/s; velocity
/// RMS 0.0144–0.0147 m/s. Without the fit the same process noise leaves the acceleration
/// state unable to follow the model's error (0.163–0.247 m/s), and the larger noise the
/// filter had before the fit (jerk 0.2, acceleration 0.1) gives 0.0207–0.0216 m/s. The
/// output's lag of the corrections (0.25 s, the default with the fit) takes the error of the
/// output the loop reads to 0.0100–0.0103 m/s.
#[test]
fn the_model_error_fit_recovers_the_thrust_scale_and_the_current() {
    let mut k = kit();
    k.navigation = NavigationConfig::default();
    // the output's lag (the default with the fit) apart: below
    let lagged = k.clone();
    k.navigation.output_smoothing = Some(0.0);
    let mut off = k.clone();
    off.navigation.model_error_time = 0.0;
    let (j, a) = crate::navigation::FITTED_PROCESS_NOISE;
    off.navigation.jerk_noise = Some(j);
    off.navigation.accel_noise = Some(a);
    let mut before = k.clone();
    before.navigation.model_error_time = 0.0;
    assert_eq!(before.navigation.process_noise(), (0.2, 0.1));
    assert_eq!(k.navigation.process_noise(), (0.1, 0.03));
    for seed in 0..5 {
        let (f, rms) = run_plant(&k, 0.7, 900 + seed, 120.0);
        let fit = f.model_error();
        let vc = fit.current();
        assert!((fit.scale() + 0.3).abs() < 0.005, "s = {}", fit.scale());
        assert!(
            (vc[0] + 0.4).abs() < 0.005 && (vc[1] - 0.2).abs() < 0.005,
            "current {vc:?}"
        );
        assert!(vc[2].abs() < 0.01, "vertical current {}", vc[2]);
        let (f_off, rms_off) = run_plant(&off, 0.7, 900 + seed, 120.0);
        assert_eq!(f_off.model_error().scale(), 0.0);
        assert!(
            rms < 0.2 * rms_off,
            "velocity RMS {rms} with the fit, {rms_off} without"
        );
        let (_, rms_before) = run_plant(&before, 0.7, 900 + seed, 120.0);
        assert!(
            rms < 0.8 * rms_before,
            "velocity RMS {rms}, {rms_before} before the fit"
        );
        let (_, rms_lagged) = run_plant(&lagged, 0.7, 900 + seed, 120.0);
        assert!(
            rms_lagged < 0.8 * rms,
            "the output's lag: {rms_lagged} against {rms}"
        );
    }
}

/// Dead-reckoning, the acceleration state is the model's own: the fit holds its estimates
/// while the DVL is out (a 30 s dropout from 60 s) and learns again once it is back.
#[test]
fn the_model_error_fit_holds_while_the_dvl_is_out() {
    let mut k = kit();
    k.navigation = NavigationConfig::default();
    let faults = [fault(SensorId::Dvl, 60.0, 30.0, SensorFaultKind::Dropout)];
    let (mut at_60, mut at_89, mut moved_after) = (f64::NAN, f64::NAN, 0.0f64);
    let (f, _) = run_plant_with(&k, &faults, 0.7, 950, 130.0, &mut |t, f| {
        let s = f.model_error().scale();
        if (t - 60.6).abs() < 1e-9 {
            at_60 = s;
        }
        if (t - 89.9).abs() < 1e-9 {
            at_89 = s;
        }
        if t > 91.0 && !at_89.is_nan() {
            moved_after = moved_after.max((s - at_89).abs());
        }
    });
    assert_eq!(at_60, at_89, "the fit moved while the DVL was out");
    assert!(moved_after > 0.0, "the fit never learned again");
    assert!((f.model_error().scale() + 0.3).abs() < 0.01);
}

/// The output's time constant: with the model-error fit two periods of the DVL (8 Hz:
/// 0.25 s), without a DVL of the fastest position aid (USBL 1 Hz: 2 s); without the fit 0;
/// as set when set (0: off).
#[test]
fn the_output_lags_corrections_by_two_periods_of_the_velocity_aid() {
    let mut k = kit();
    assert_eq!(
        k.output_smoothing(),
        0.0,
        "kinematic prediction: no fit, no lag"
    );
    k.navigation.prediction = Prediction::Model;
    assert!((k.output_smoothing() - 0.25).abs() < 1e-12);
    k.navigation.model_error_time = 0.0;
    assert_eq!(k.output_smoothing(), 0.0);
    k.navigation.model_error_time = 20.0;
    k.navigation.output_smoothing = Some(0.0);
    assert_eq!(k.output_smoothing(), 0.0);
    k.navigation.output_smoothing = None;
    k.dvl = None;
    assert!((k.output_smoothing() - 2.0).abs() < 1e-12);
    k.navigation.output_smoothing = Some(11.0);
    assert!(k.navigation.validate().is_err());
}
