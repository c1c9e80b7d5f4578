//! Closed-loop tests of the paper's controller on the ODIN-like vehicle (Rust side).

use auv_core::actuation::faults::FaultProfile;
use auv_core::actuation::thrusters::odin_b;
use auv_core::config::{self, ControllerConfig, ScenarioConfig, ThrusterConfig, VehicleConfig};
use auv_core::control::backstepping::BacksteppingSettings;
use auv_core::environment::current::CurrentParams;
use auv_core::guidance::trajectory::Trajectory;
use auv_core::sim::Status;
use auv_core::vehicle::Fossen6Params;
use std::f64::consts::PI;

fn odin_scenario(t_final: f64) -> ScenarioConfig {
    let b = odin_b();
    ScenarioConfig {
        name: "test".into(),
        vehicle: VehicleConfig::Fossen6(Fossen6Params::odin()),
        thrusters: ThrusterConfig {
            b: (0..6)
                .map(|i| (0..8).map(|j| b[(i, j)]).collect())
                .collect(),
            u_min: vec![-200.0; 8],
            u_max: vec![200.0; 8],
            rate_min: vec![-100.0; 8],
            rate_max: vec![100.0; 8],
            dynamics: Default::default(),
            controlled_dofs: vec![],
            passive_range: Default::default(),
        },
        faults: vec![],
        current: CurrentParams::default(),
        controller: ControllerConfig::Backstepping(BacksteppingSettings::odin()),
        trajectory: Trajectory::Ellipse {
            a: 6.0,
            b: 3.0,
            omega: 0.15,
            z_ratio: -0.2,
        },
        eta0: vec![0.4, 0.4, -0.4, PI / 18.0, PI / 18.0, PI / 9.0],
        nu0: vec![],
        dt: 0.01,
        t_final,
        substeps: 1,
        uncertainty: 0.7,
        seed: 1,
        eta_noise_std: vec![],
        region: vec![],
        t_transient: 10.0,
        // the paper's form: B⁺ allocation, no estimation, Eq. 9 guidance
        allocation: Default::default(),
        fault_estimation: Default::default(),
        guidance: Default::default(),
        recovery_window: 15.0,
        sensors: Default::default(),
        sensor_faults: vec![],
        attitude_limits: Default::default(),
    }
}

/// The paper's case 2 faults from `onset` (s): Eq. 26 on thruster 1, thruster 5 failed.
fn case2_faults(onset: f64) -> Vec<FaultProfile> {
    let mut f = vec![FaultProfile::None; 8];
    f[0] = FaultProfile::Eq26 { onset };
    f[4] = FaultProfile::Total { onset };
    f
}

fn col<'a>(log: &'a auv_core::sim::Log, name: &str) -> (usize, &'a [f64]) {
    log.get(name).unwrap()
}

/// Worst and median relative error of the analytic α̇ against central differences of α.
fn alpha_dot_fd_error(dt: f64) -> (f64, f64) {
    let mut c = odin_scenario(30.0);
    c.dt = dt;
    c.faults = case2_faults(5.0);
    if let ControllerConfig::Backstepping(s) = &mut c.controller {
        // the Eq. 24 shift is held per interval, so alpha is only piecewise smooth with it on
        s.adjust = false;
    }
    let (summary, log) = config::run_scenario(&c, true, &|| false).unwrap();
    assert_eq!(summary.status, Status::Finished);
    let log = log.unwrap();
    let (n, alpha) = col(&log, "alpha");
    let (_, alpha_dot) = col(&log, "alpha_dot");
    let mut errs = Vec::new();
    for k in 1..log.len - 1 {
        for i in 0..n {
            let fd = (alpha[(k + 1) * n + i] - alpha[(k - 1) * n + i]) / (2.0 * dt);
            let an = alpha_dot[k * n + i];
            errs.push((fd - an).abs() / (1.0 + an.abs()));
        }
    }
    errs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    (*errs.last().unwrap(), errs[errs.len() / 2])
}

#[test]
fn alpha_dot_matches_finite_differences_along_a_trajectory() {
    // alpha is C1 in z1 (P3, P2 and sgn_eps are), but its second derivative jumps at |z1| = eps1
    // and with the zero-order-held thrust, so central differences converge at first order there
    let (worst, median) = alpha_dot_fd_error(0.01);
    let (worst_fine, median_fine) = alpha_dot_fd_error(0.0025);
    assert!(
        median < 2e-3 && median_fine < 5e-4,
        "median {median} {median_fine}"
    );
    assert!(
        worst < 0.06 && worst_fine < 0.015,
        "worst {worst} {worst_fine}"
    );
    assert!(
        worst / worst_fine > 3.0,
        "no convergence: {worst} -> {worst_fine}"
    );
}

#[test]
fn true_model_no_current_no_limits_reaches_the_regions() {
    let mut c = odin_scenario(60.0);
    c.uncertainty = 1.0;
    c.current = CurrentParams::none();
    c.thrusters.u_min = vec![-1e6; 8];
    c.thrusters.u_max = vec![1e6; 8];
    c.thrusters.rate_min = vec![-1e7; 8];
    c.thrusters.rate_max = vec![1e7; 8];
    let (summary, log) = config::run_scenario(&c, true, &|| false).unwrap();
    assert_eq!(summary.status, Status::Finished);
    assert!(summary.in_region_after, "{:?}", summary.max_abs_z1_after);
    let log = log.unwrap();
    let (n, z2) = col(&log, "z2");
    let (_, t) = col(&log, "t");
    let s = BacksteppingSettings::odin();
    for k in 0..log.len {
        if t[k] >= 20.0 {
            for i in 0..n {
                assert!(
                    z2[k * n + i].abs() <= s.eps2[i] + s.sigma[i],
                    "z2[{i}] = {} at t = {}",
                    z2[k * n + i],
                    t[k]
                );
            }
        }
    }
}

#[test]
fn literal_fault_term_diverges_and_the_run_says_when_and_why() {
    let mut c = odin_scenario(100.0);
    if let ControllerConfig::Backstepping(s) = &mut c.controller {
        s.fault_compensation = auv_core::control::backstepping::FaultCompensation::Literal;
        s.eps1 = vec![0.1, 0.1, 0.1, 0.05, 0.05, 0.05];
    }
    c.faults = case2_faults(20.0);
    let (summary, log) = config::run_scenario(&c, true, &|| false).unwrap();
    match &summary.status {
        Status::Diverged {
            t,
            quantity,
            value,
            kind,
        } => {
            assert_eq!(*kind, auv_core::sim::DivergenceKind::Numerical);
            assert!(*t < 20.0, "t = {t}");
            assert!(
                quantity.contains("u_cmd") || quantity.contains("nu"),
                "{quantity}"
            );
            assert!(value.abs() > 1e6 || !value.is_finite());
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    let log = log.unwrap();
    assert!(log.len < 2000);
    // every logged number is finite (the blow-up's row is not logged); sensor_health and the
    // model-error fit's estimates are NaN by definition without a kit (here: perfect sensing)
    let nan_without_kit = ["sensor_health", "thrust_scale_hat", "current_hat"];
    assert!(log
        .columns
        .iter()
        .filter(|(n, _, _)| !nan_without_kit.contains(n))
        .all(|(_, _, d)| d.iter().all(|x| x.is_finite())));
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let c = odin_scenario(20.0);
    let (_, a) = config::run_scenario(&c, true, &|| false).unwrap();
    let (_, b) = config::run_scenario(&c, true, &|| false).unwrap();
    let (a, b) = (a.unwrap(), b.unwrap());
    for ((na, _, da), (_, _, db)) in a.columns.iter().zip(b.columns.iter()) {
        assert!(
            da.iter()
                .zip(db.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{na}"
        );
    }
}

#[test]
fn interrupt_stops_the_run() {
    let c = odin_scenario(100.0);
    let (summary, _) = config::run_scenario(&c, false, &|| true).unwrap();
    assert!(matches!(summary.status, Status::Interrupted { .. }));
    assert!(summary.steps < 2001);
}

#[test]
fn scenario_json_roundtrip_and_named_errors() {
    let c = odin_scenario(10.0);
    let json = serde_json::to_string(&c).unwrap();
    assert_eq!(config::parse_scenario(&json).unwrap(), c);
    let bad = json.replace("\"g1\":2.0", "\"g1\":\"two\"");
    let e = config::parse_scenario(&bad).unwrap_err().to_string();
    assert!(e.contains("controller") && e.contains("g1"), "{e}");
    let mut c2 = c.clone();
    if let ControllerConfig::Backstepping(s) = &mut c2.controller {
        s.eps1[3] = -0.1;
    }
    let e = config::build(&c2).err().unwrap().to_string();
    assert!(e.contains("controller.eps1[3]"), "{e}");
}

#[test]
fn log_every_keeps_every_nth_row_and_the_same_summary() {
    let mut c = odin_scenario(3.05);
    c.faults = case2_faults(1.0);
    let (s1, full) = config::run_scenario(&c, true, &|| false).unwrap();
    let (s10, dec) = config::run_scenario_logged(&c, 10, &|| false).unwrap();
    let (full, dec) = (full.unwrap(), dec.unwrap());
    // 305 steps: rows 0, 10, ..., 300
    assert_eq!(full.len, 305);
    assert_eq!(dec.len, 31);
    for ((name, w, a), (name_d, w_d, b)) in full.columns.iter().zip(&dec.columns) {
        assert_eq!((name, w), (name_d, w_d));
        let every: Vec<u64> = a
            .chunks(*w)
            .step_by(10)
            .flatten()
            .map(|x| x.to_bits())
            .collect();
        let kept: Vec<u64> = b.iter().map(|x| x.to_bits()).collect();
        assert_eq!(every, kept, "column {name}");
    }
    assert_eq!(
        serde_json::to_string(&s1).unwrap(),
        serde_json::to_string(&s10).unwrap()
    );
}

#[test]
fn a_log_that_cannot_fit_is_an_error_before_the_run() {
    // 1e9 steps: a 6-DOF log of ~700 GB; sized before anything is allocated or simulated
    let mut c = odin_scenario(1e7);
    c.dt = 0.01;
    let t0 = std::time::Instant::now();
    let e = config::run_scenario(&c, true, &|| false).unwrap_err();
    assert!(t0.elapsed().as_secs_f64() < 1.0, "{:?}", t0.elapsed());
    let m = e.to_string();
    assert!(matches!(e, auv_core::AuvError::OutOfMemory { .. }), "{m}");
    let bytes = auv_core::sim::Log::bytes(&auv_core::sim::closed_loop_columns(6, 8), 1_000_000_000);
    assert!(
        m.contains(&bytes.to_string()) && m.contains("log=False"),
        "{m}"
    );
    assert!(m.contains("log_every"), "{m}");
}
