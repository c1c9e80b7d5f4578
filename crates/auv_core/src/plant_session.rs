//! A stateful plant session: the scenario's plant stepped one control interval per call, for
//! controllers that live outside the core (a Python loop, a reinforcement-learning agent).
//!
//! [`PlantSession`] keeps every internal state between calls: the plant state (η, ν), the
//! thrusters' previous delivered thrust (rate limit) and their dynamics, the faults (a function
//! of the session's time), the Gauss–Markov current's stream, the measurement-noise stream and
//! the reference model that gives z1. One [`PlantSession::step`] runs exactly the per-interval
//! pieces of [`crate::sim::ClosedLoop::run`], in the same order: thruster dynamics, amplitude
//! and rate saturation, stuck thrusters, loss of effectiveness K, the current sample, RK4, the
//! divergence checks; then the next η measurement. So a controller driving a session sees what
//! it would see inside the closed loop (the same random streams, drawn in the same order).
//!
//! Sessions are built from a whole scenario (its controller is ignored), validated by the same
//! code as the closed loop ([`crate::config::build`]). [`AnyPlant`] holds a session of any of
//! the core's sizes; it is `Clone`, which is the checkpoint (`get_state` / `set_state`).

use crate::actuation::dynamics::ThrusterDynamics;
use crate::actuation::faults::FaultSet;
use crate::actuation::thrusters::ThrusterArray;
use crate::config::{self, AnySim, ControllerConfig, ScenarioConfig};
use crate::environment::current::{CurrentParams, GaussMarkovCurrent};
use crate::error::{AuvError, Result};
use crate::guidance::reference::ReferenceModel;
use crate::guidance::trajectory::Trajectory;
use crate::plant::{self, PlantState};
use crate::sim::{self, ClosedLoop, DivergenceLimits, Status};
use crate::vehicle::Vehicle;
use nalgebra::{SVector, Vector3};

/// ω_n (rad/s) and ξ of the reference model giving η_R when the scenario's controller has
/// none (the paper's ODIN values).
const DEFAULT_REFERENCE: (f64, f64) = (0.5, 1.0);

/// Columns of a session's flat state vector, (name, width) in order: t (s), η, ν, the
/// measured η (with the scenario's noise), η_d(t), η_R(t) (the reference model of Eq. 9, so
/// z1 = η − η_R), τ (N, N·m, delivered over the last interval), the applied thrust per
/// thruster (N), K (loss of effectiveness per thruster at the start of the last interval), the
/// earth-frame current (m/s) of the last interval; η̂ and ν̂, what a controller may read: the
/// navigation filter's estimate with a sensor kit, η with the scenario's noise and the true ν
/// with perfect sensing (`eta_meas` is η̂ too: the column of before, kept for the code that
/// reads it).
pub fn state_columns(n: usize, m: usize) -> Vec<(&'static str, usize)> {
    vec![
        ("t", 1),
        ("eta", n),
        ("nu", n),
        ("eta_meas", n),
        ("eta_d", n),
        ("eta_r", n),
        ("tau", n),
        ("u_applied", m),
        ("K", m),
        ("current", 3),
        ("eta_hat", n),
        ("nu_hat", n),
    ]
}

/// Width of the flat state vector of an `n`-DOF, `m`-thruster session.
pub fn state_width(n: usize, m: usize) -> usize {
    state_columns(n, m).iter().map(|c| c.1).sum()
}

/// The scenario's plant, stepped by an outside controller.
#[derive(Clone, Debug)]
pub struct PlantSession<const N: usize, const M: usize, V: Vehicle<N>> {
    pub vehicle: V,
    pub thrusters: ThrusterArray<N, M>,
    dynamics: Option<ThrusterDynamics<M>>,
    pub faults: FaultSet<M>,
    current_params: CurrentParams,
    current: GaussMarkovCurrent,
    pub trajectory: Trajectory,
    reference: ReferenceModel<N>,
    pub dt: f64,
    pub substeps: usize,
    pub x0: PlantState<N>,
    pub limits: DivergenceLimits,
    /// The attitude range past which the vehicle has capsized (the step ends the episode when
    /// `attitude.stop`).
    pub attitude: sim::AttitudeLimits,
    // the running state
    x: PlantState<N>,
    /// Control intervals done.
    k: u64,
    status: Status,
    applied: SVector<f64, M>,
    kdiag: SVector<f64, M>,
    tau: SVector<f64, N>,
    vc: Vector3<f64>,
    /// The closed loop's sensing and navigation stages (a kit and its filter; perfect sensing
    /// passes η with `eta_noise_std` and the true ν through), run after every interval.
    sensing: crate::sensing::Sensing<N>,
    navigation: crate::navigation::Navigation<N, V>,
    meas: crate::sensing::Measurements<N>,
    nav: crate::navigation::NavEstimate<N>,
    /// The thrust the commands would deliver without a fault (the filter's model input, the
    /// closed loop's expected thrust), and the thruster dynamics run on the commands for it.
    dynamics_expected: Option<ThrusterDynamics<M>>,
    u_expected: SVector<f64, M>,
    seed: u64,
}

impl<const N: usize, const M: usize, V: Vehicle<N>> PlantSession<N, M, V> {
    /// The plant of a built closed loop (its controller, allocator and estimator dropped),
    /// reset with the scenario's seed.
    pub fn from_closed_loop(cl: ClosedLoop<N, M, V>, c: &ScenarioConfig) -> Self {
        let (wn, xi) = match &c.controller {
            ControllerConfig::Backstepping(s) => (s.omega_n, s.xi),
            _ => DEFAULT_REFERENCE,
        };
        let eta_d0: SVector<f64, N> = cl.trajectory.eval(0.0);
        let mut s = PlantSession {
            vehicle: cl.plant,
            thrusters: cl.thrusters,
            dynamics: cl.dynamics,
            faults: cl.faults,
            current_params: c.current.clone(),
            current: cl.current,
            trajectory: cl.trajectory,
            reference: ReferenceModel::new(wn, xi, eta_d0),
            dt: cl.dt,
            substeps: cl.substeps,
            x0: cl.x0,
            limits: cl.limits,
            attitude: cl.attitude,
            x: cl.x0,
            k: 0,
            status: Status::Finished,
            applied: SVector::zeros(),
            kdiag: SVector::zeros(),
            tau: SVector::zeros(),
            vc: Vector3::zeros(),
            sensing: cl.sensing,
            navigation: cl.navigation,
            meas: Default::default(),
            nav: Default::default(),
            dynamics_expected: cl.dynamics_expected,
            u_expected: SVector::zeros(),
            seed: c.seed,
        };
        s.restart();
        s
    }

    /// Back to t = 0 at the scenario's initial state with the random streams (current, noise)
    /// of `seed`.
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        self.current = GaussMarkovCurrent::new(self.current_params.clone(), seed)?;
        self.sensing.reset(seed);
        self.seed = seed;
        self.restart();
        Ok(())
    }

    fn restart(&mut self) {
        if let Some(d) = self.dynamics.as_mut() {
            d.reset();
        }
        self.x = self.x0;
        self.k = 0;
        self.status = Status::Finished;
        self.applied = SVector::zeros();
        self.kdiag = self.faults.k(0.0);
        self.tau = SVector::zeros();
        self.vc = Vector3::zeros();
        let eta_d0: SVector<f64, N> = self.trajectory.eval(0.0);
        self.reference.restart(eta_d0, SVector::zeros());
        if let Some(d) = self.dynamics_expected.as_mut() {
            d.reset();
        }
        self.u_expected = SVector::zeros();
        self.navigation.reset(&self.x0.eta, &self.x0.nu, self.seed);
        self.measure();
    }

    /// Sense the state at t and update the navigation stage with the wrench the commands were
    /// expected to deliver over the last interval (B ū), as the closed loop does (its order:
    /// one η noise draw per DOF per interval, only when some noise is set).
    fn measure(&mut self) {
        let t = self.t();
        self.sensing.sense(t, &self.x, &mut self.meas);
        let tau = self.thrusters.b * self.u_expected;
        self.navigation.update(t, &self.meas, &tau, &mut self.nav);
    }

    /// Time now (s): intervals done × T, as the closed loop counts it.
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// Intervals done.
    pub fn steps(&self) -> u64 {
        self.k
    }

    /// `Finished` while the plant is within its ranges, else how it diverged.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The plant state now.
    pub fn state(&self) -> &PlantState<N> {
        &self.x
    }

    /// Apply the thrust commands `u_cmd` (N, one per thruster) over one interval T. Returns
    /// false (and keeps the state at the last good step) if the plant diverged on this step;
    /// errs if a command is not finite or the session has already diverged.
    pub fn step(&mut self, u_cmd: &SVector<f64, M>) -> Result<bool> {
        if self.status != Status::Finished {
            return Err(AuvError::invalid(
                "step",
                self.status.message(),
                "a plant that has not diverged (call reset first)",
            ));
        }
        if let Some(i) = u_cmd.iter().position(|x| !x.is_finite()) {
            return Err(AuvError::invalid(
                format!("u_cmd[{i}]"),
                u_cmd[i],
                "a finite thrust command (N)",
            ));
        }
        let t = self.t();
        let dt = self.dt;
        let lim = &self.thrusters.limits;
        let mut applied = match self.dynamics.as_mut() {
            None => lim.saturate(u_cmd, &self.applied, dt),
            Some(d) => {
                let lagged = d.step(&lim.clip_amplitude(u_cmd));
                lim.saturate(&lagged, &self.applied, dt)
            }
        };
        self.faults.apply_stuck(t, &mut applied);
        let kdiag = self.faults.k(t);
        let delivered = applied - applied.component_mul(&kdiag);
        let tau = self.thrusters.b * delivered;
        let vc = self.current.sample(t, dt);
        let eta_d: SVector<f64, N> = self.trajectory.eval(t);
        match plant::step(&self.vehicle, &self.x, &tau, &vc, dt, self.substeps) {
            Ok(nx) => self.x = nx,
            Err(e) => {
                self.status = sim::diverged_from_error(t + dt, &e, &self.x.eta);
                return Ok(false);
            }
        }
        self.reference.step(&eta_d, dt);
        self.u_expected = match self.dynamics_expected.as_mut() {
            None => lim.saturate(u_cmd, &self.u_expected, dt),
            Some(d) => {
                let lagged = d.step(&lim.clip_amplitude(u_cmd));
                lim.saturate(&lagged, &self.u_expected, dt)
            }
        };
        self.applied = applied;
        self.kdiag = kdiag;
        self.tau = tau;
        self.vc = vc;
        self.k += 1;
        if let Some(s) = sim::check_state(&self.limits, &self.x, self.t()) {
            self.status = s;
            return Ok(false);
        }
        if self.attitude.stop {
            if let Some(s) = self.attitude.check(&self.x.eta, self.t()) {
                self.status = s;
                return Ok(false);
            }
        }
        self.measure();
        Ok(true)
    }

    /// Write the flat state (see [`state_columns`]) into `out` (length [`state_width`]).
    pub fn write_state(&self, out: &mut [f64]) {
        let eta_d: SVector<f64, N> = self.trajectory.eval(self.t());
        let mut at = 0;
        let mut put = |x: &[f64]| {
            out[at..at + x.len()].copy_from_slice(x);
            at += x.len();
        };
        put(&[self.t()]);
        put(self.x.eta.as_slice());
        put(self.x.nu.as_slice());
        put(self.nav.eta.as_slice());
        put(eta_d.as_slice());
        put(self.reference.eta_r.as_slice());
        put(self.tau.as_slice());
        put(self.applied.as_slice());
        put(self.kdiag.as_slice());
        put(self.vc.as_slice());
        put(self.nav.eta.as_slice());
        put(self.nav.nu.as_slice());
    }
}

/// A plant session of one of the core's sizes.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum AnyPlant {
    F6T4(PlantSession<6, 4, crate::vehicle::Fossen6>),
    F6T5(PlantSession<6, 5, crate::vehicle::Fossen6>),
    F6T6(PlantSession<6, 6, crate::vehicle::Fossen6>),
    F6T7(PlantSession<6, 7, crate::vehicle::Fossen6>),
    F6T8(PlantSession<6, 8, crate::vehicle::Fossen6>),
    Y1T1(PlantSession<1, 1, crate::vehicle::Yaw1>),
    Y1T2(PlantSession<1, 2, crate::vehicle::Yaw1>),
}

macro_rules! each_plant {
    ($self:expr, $s:ident => $body:expr) => {
        match $self {
            AnyPlant::F6T4($s) => $body,
            AnyPlant::F6T5($s) => $body,
            AnyPlant::F6T6($s) => $body,
            AnyPlant::F6T7($s) => $body,
            AnyPlant::F6T8($s) => $body,
            AnyPlant::Y1T1($s) => $body,
            AnyPlant::Y1T2($s) => $body,
        }
    };
}

impl AnyPlant {
    /// Validate a scenario (as [`crate::config::build`] does) and make its plant session.
    pub fn new(c: &ScenarioConfig) -> Result<Self> {
        Ok(match config::build(c)? {
            AnySim::F6T4(s) => AnyPlant::F6T4(PlantSession::from_closed_loop(s, c)),
            AnySim::F6T5(s) => AnyPlant::F6T5(PlantSession::from_closed_loop(s, c)),
            AnySim::F6T6(s) => AnyPlant::F6T6(PlantSession::from_closed_loop(s, c)),
            AnySim::F6T7(s) => AnyPlant::F6T7(PlantSession::from_closed_loop(s, c)),
            AnySim::F6T8(s) => AnyPlant::F6T8(PlantSession::from_closed_loop(s, c)),
            AnySim::Y1T1(s) => AnyPlant::Y1T1(PlantSession::from_closed_loop(s, c)),
            AnySim::Y1T2(s) => AnyPlant::Y1T2(PlantSession::from_closed_loop(s, c)),
        })
    }

    /// (DOF, thrusters).
    pub fn dims(&self) -> (usize, usize) {
        match self {
            AnyPlant::F6T4(_) => (6, 4),
            AnyPlant::F6T5(_) => (6, 5),
            AnyPlant::F6T6(_) => (6, 6),
            AnyPlant::F6T7(_) => (6, 7),
            AnyPlant::F6T8(_) => (6, 8),
            AnyPlant::Y1T1(_) => (1, 1),
            AnyPlant::Y1T2(_) => (1, 2),
        }
    }

    /// Length of the flat state.
    pub fn width(&self) -> usize {
        let (n, m) = self.dims();
        state_width(n, m)
    }

    /// See [`PlantSession::reset`].
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        each_plant!(self, s => s.reset(seed))
    }

    /// See [`PlantSession::status`].
    pub fn status(&self) -> &Status {
        each_plant!(self, s => s.status())
    }

    /// See [`PlantSession::t`].
    pub fn t(&self) -> f64 {
        each_plant!(self, s => s.t())
    }

    /// Control interval T (s).
    pub fn dt(&self) -> f64 {
        each_plant!(self, s => s.dt)
    }

    /// See [`PlantSession::write_state`].
    pub fn write_state(&self, out: &mut [f64]) {
        each_plant!(self, s => s.write_state(out))
    }

    /// One interval under `u_cmd` (length = thrusters); see [`PlantSession::step`].
    pub fn step(&mut self, u_cmd: &[f64]) -> Result<bool> {
        let m = self.dims().1;
        if u_cmd.len() != m {
            return Err(AuvError::invalid(
                "u_cmd",
                format!("{} values", u_cmd.len()),
                format!("{m} thrust commands (N), one per thruster"),
            ));
        }
        each_plant!(self, s => s.step(&SVector::from_column_slice(u_cmd)))
    }

    /// Many intervals: `u_block` is row-major (intervals × thrusters); the state after each
    /// interval is written to the rows of `out` (intervals × width). Stops at a divergence;
    /// returns the number of intervals done.
    pub fn step_n(&mut self, u_block: &[f64], out: &mut [f64]) -> Result<usize> {
        let m = self.dims().1;
        let w = self.width();
        if !u_block.len().is_multiple_of(m) || out.len() != u_block.len() / m * w {
            return Err(AuvError::invalid(
                "u_block",
                format!("{} values", u_block.len()),
                format!("rows of {m} thrust commands (N)"),
            ));
        }
        for (k, (u, row)) in u_block
            .chunks_exact(m)
            .zip(out.chunks_exact_mut(w))
            .enumerate()
        {
            let ok = self.step(u)?;
            self.write_state(row);
            if !ok {
                return Ok(k + 1);
            }
        }
        Ok(u_block.len() / m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> ScenarioConfig {
        let p: serde_json::Value = serde_json::from_str(&config::presets_json()).unwrap();
        let v = serde_json::json!({
            "vehicle": p["vehicles"]["odin"], "thrusters": p["thrusters"]["odin"],
            "controller": p["controllers"]["backstepping_odin"],
            "trajectory": p["trajectories"]["ellipse"],
            "current": p["current"],
            "eta0": [0.4, 0.4, -0.4, 0.17, 0.17, 0.35], "t_final": 5.0, "seed": 3,
            "eta_noise_std": [0.01, 0.01, 0.01, 0.0, 0.0, 0.0],
            "faults": [{"kind": "total", "onset": 0.5}, {"kind": "none"}, {"kind": "none"},
                       {"kind": "none"}, {"kind": "none"}, {"kind": "none"},
                       {"kind": "none"}, {"kind": "none"}]
        });
        config::parse_scenario(&v.to_string()).unwrap()
    }

    #[test]
    fn step_n_equals_steps_and_checkpoints_restore() {
        let c = scenario();
        let mut a = AnyPlant::new(&c).unwrap();
        let mut b = a.clone();
        let w = a.width();
        let u: Vec<f64> = (0..100 * 8)
            .map(|i| ((i * 7919) % 200) as f64 - 100.0)
            .collect();
        let mut rows = vec![0.0; 100 * w];
        assert_eq!(b.step_n(&u, &mut rows).unwrap(), 100);
        let mut row = vec![0.0; w];
        let mut check = None;
        for k in 0..100 {
            if k == 40 {
                check = Some(a.clone());
            }
            assert!(a.step(&u[k * 8..(k + 1) * 8]).unwrap());
            a.write_state(&mut row);
            assert_eq!(row, rows[k * w..(k + 1) * w]);
        }
        // from the checkpoint at step 40 the same 60 steps reproduce the end state
        let mut c40 = check.unwrap();
        let mut tail = vec![0.0; 60 * w];
        c40.step_n(&u[40 * 8..], &mut tail).unwrap();
        assert_eq!(tail[59 * w..], rows[99 * w..]);
        // the fault acts: K of thruster 0 is 1 after its onset
        let k_col = 1 + 6 * 6 + 8;
        assert_eq!(rows[99 * w + k_col], 1.0);
        assert_eq!(rows[10 * w + k_col], 0.0);
        // reset restarts the streams
        a.reset(3).unwrap();
        a.step_n(&u, &mut rows.clone()).unwrap();
        a.write_state(&mut row);
        assert_eq!(row, rows[99 * w..]);
    }

    #[test]
    fn divergence_stops_the_session_and_errors_name_the_parameter() {
        let c = scenario();
        let mut a = AnyPlant::new(&c).unwrap();
        let e = a.step(&[f64::NAN; 8]).unwrap_err().to_string();
        assert!(e.contains("u_cmd[0]"), "{e}");
        let e = a.step(&[0.0; 3]).unwrap_err().to_string();
        assert!(e.contains("u_cmd"), "{e}");
        if let AnyPlant::F6T8(s) = &mut a {
            s.limits.max_velocity = 1e-3;
        }
        let mut n = 0;
        while a.step(&[200.0; 8]).unwrap() {
            n += 1;
            assert!(n < 1000);
        }
        assert_eq!(a.status().name(), "diverged");
        assert!(a.step(&[0.0; 8]).is_err());
    }
}
