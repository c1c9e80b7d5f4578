//! The closed loop: one control interval runs the pipeline's stages in order (see the module
//! docs of [`crate::sim`]); the recorder owns the metrics and the log.

use super::log::{closed_loop_columns, Log};
use super::recorder::{Recorder, StepSignals, Summary};
use super::status::{
    attitude_context, check_state, diverged_from_error, first_bad, AttitudeLimits, DivergenceKind,
    DivergenceLimits, Status,
};
use crate::actuation::dynamics::ThrusterDynamics;
use crate::actuation::faults::FaultSet;
use crate::actuation::thrusters::ThrusterArray;
use crate::allocation::Allocation;
use crate::control::{ControlOutput, Controller};
use crate::environment::current::GaussMarkovCurrent;
use crate::error::{AuvError, Result};
use crate::estimation::FaultEstimator;
use crate::guidance::reference::Desired;
use crate::guidance::trajectory::Trajectory;
use crate::navigation::{NavEstimate, Navigation};
use crate::plant::{self, PlantState};
use crate::sensing::{Measurements, Sensing};
use crate::vehicle::Vehicle;
use nalgebra::SVector;
use rand_chacha::ChaCha8Rng;

/// Everything a closed-loop run needs.
pub struct ClosedLoop<const N: usize, const M: usize, V: Vehicle<N>> {
    pub plant: V,
    /// Stage 1: what the vehicle measures of its state.
    pub sensing: Sensing<N>,
    /// Stage 2: the estimate η̂, ν̂ every later stage reads.
    pub navigation: Navigation<N, V>,
    pub controller: Box<dyn Controller<N, M, V>>,
    /// The shared allocator (τ → thrust).
    pub allocation: Allocation<N, M>,
    /// Fault estimation feeding the allocator.
    pub estimator: FaultEstimator<N, M, V>,
    /// The guidance needs η̇_d and η̈_d (the lag-free reference).
    pub desired_derivatives: bool,
    /// Length of the recovery window after the first fault onset (s).
    pub recovery_window: f64,
    pub thrusters: ThrusterArray<N, M>,
    /// The thrusters' dynamics between command and delivered thrust (None: immediate).
    pub dynamics: Option<ThrusterDynamics<M>>,
    /// The same model run on the healthy commands: the thrust the allocator expects.
    pub dynamics_expected: Option<ThrusterDynamics<M>>,
    pub faults: FaultSet<M>,
    pub current: GaussMarkovCurrent,
    pub trajectory: Trajectory,
    pub dt: f64,
    pub substeps: usize,
    pub t_final: f64,
    pub x0: PlantState<N>,
    pub region: SVector<f64, N>,
    pub t_transient: f64,
    /// The run's seed (the filter's initial error is drawn from it).
    pub seed: u64,
    /// The law reads the true state exactly (perfect sensing, no noise).
    pub exact_sensing: bool,
    pub limits: DivergenceLimits,
    /// The attitude range past which the vehicle has capsized (a verdict, see
    /// [`AttitudeLimits`]).
    pub attitude: AttitudeLimits,
    /// The largest |e| a passive DOF may take from t_transient on (m, rad; +∞: no range).
    pub passive_range: SVector<f64, N>,
}

impl<const N: usize, const M: usize, V: Vehicle<N>> ClosedLoop<N, M, V> {
    /// Number of control intervals.
    pub fn n_steps(&self) -> usize {
        (self.t_final / self.dt).round() as usize
    }

    /// Run to t_final (or divergence / interruption). With `want_log`, every step is recorded
    /// (see [`ClosedLoop::run_logged`]).
    pub fn run(
        &mut self,
        want_log: bool,
        interrupt: &dyn Fn() -> bool,
    ) -> Result<(Summary, Option<Log>)> {
        self.run_logged(usize::from(want_log), interrupt)
    }

    /// Rows of a log that keeps one step in `log_every` (steps 0, N, 2N, ...).
    pub fn log_rows(&self, log_every: usize) -> usize {
        self.n_steps().div_ceil(log_every.max(1))
    }

    /// The wrench the loop believes the thrusters delivered: the expected thrust through the
    /// fault estimate (a stuck thruster at its estimated thrust).
    #[inline]
    fn believed_wrench(&self, u_expected: &SVector<f64, M>) -> SVector<f64, N> {
        let e = &self.allocation.estimate;
        let mut u = *u_expected;
        for i in 0..M {
            u[i] = if e.stuck[i] {
                e.stuck_thrust[i]
            } else {
                e.effectiveness[i] * u[i]
            };
        }
        self.thrusters.b * u
    }

    /// Run to t_final (or divergence / interruption), logging steps 0, N, 2N, ... for
    /// `log_every` = N >= 1 (0: no log); the summary metrics are computed on every step
    /// whatever N. The log is sized before the run: [`AuvError::OutOfMemory`] if it does not
    /// fit. `interrupt` is polled every 2000 steps; returning true stops the run.
    pub fn run_logged(
        &mut self,
        log_every: usize,
        interrupt: &dyn Fn() -> bool,
    ) -> Result<(Summary, Option<Log>)> {
        let n_steps = self.n_steps();
        let log = match log_every {
            0 => None,
            e => Some(Log::new(&closed_loop_columns(N, M), n_steps.div_ceil(e))?),
        };
        let dt = self.dt;
        let fault_onset = self.faults.first_onset();
        let recovery_from = if fault_onset.is_finite() {
            self.t_transient.max(fault_onset + self.recovery_window)
        } else {
            self.t_transient
        };
        let mut rec = Recorder::<N, M>::new(
            log,
            log_every,
            self.region,
            self.allocation.capacity,
            self.t_transient,
            fault_onset,
            recovery_from,
            dt,
            self.exact_sensing,
            self.attitude,
        )
        .with_controlled(self.thrusters.controlled)
        .with_passive_range(self.passive_range);
        let mut x = self.x0;
        // applied thrust (true), and the thrust the allocator expects from healthy thrusters
        let mut u_prev = SVector::<f64, M>::zeros();
        let mut u_expected = SVector::<f64, M>::zeros();
        let mut delivered = SVector::<f64, M>::zeros();
        for d in [self.dynamics.as_mut(), self.dynamics_expected.as_mut()]
            .into_iter()
            .flatten()
        {
            d.reset();
        }
        self.navigation.reset(&self.x0.eta, &self.x0.nu, self.seed);
        let paper_alloc = self.allocation.is_paper();
        let filtering = matches!(self.navigation, Navigation::Filter(_));
        let mut out = ControlOutput::<N, M>::default();
        let mut meas = Measurements::<N>::default();
        let mut nav = NavEstimate::<N>::default();
        let mut nav_prev = nav;
        let mut status = Status::Finished;
        let mut steps = 0;
        for k in 0..n_steps {
            let t = k as f64 * dt;
            if k % 2000 == 1999 && interrupt() {
                status = Status::Interrupted { t };
                break;
            }
            // sense → navigate
            self.sensing.sense(t, &x, &mut meas);
            let tau_belief = if filtering {
                self.believed_wrench(&u_expected)
            } else {
                SVector::zeros()
            };
            self.navigation.update(t, &meas, &tau_belief, &mut nav);
            // estimate faults over the last interval, from the estimates alone
            if k > 0 {
                if let Some(est) = self.estimator.update(
                    t,
                    &nav_prev,
                    &nav,
                    &u_expected,
                    &delivered,
                    &self.faults,
                    dt,
                ) {
                    self.allocation.estimate = *est;
                }
            }
            nav_prev = nav;
            // guide
            let eta_d: SVector<f64, N> = self.trajectory.eval(t);
            let mut desired = Desired {
                eta: eta_d,
                ..Default::default()
            };
            if self.desired_derivatives {
                (desired.eta_dot, desired.eta_ddot) = self.trajectory.derivs(t, &eta_d);
            }
            // control and allocate
            let u_prev_ctrl = if paper_alloc { u_prev } else { u_expected };
            if let Err(e) = self.controller.step(
                t,
                &nav.eta,
                &nav.nu,
                &desired,
                &u_prev_ctrl,
                &mut self.allocation,
                &mut out,
            ) {
                status = diverged_from_error(t, &e, &x.eta);
                break;
            }
            if let Some((i, v)) = first_bad(&out.u_star, self.limits.max_command) {
                status = Status::Diverged {
                    t,
                    quantity: format!("u_cmd[{i}] (thrust command, N){}", attitude_context(&x.eta)),
                    value: v,
                    kind: DivergenceKind::Numerical,
                };
                break;
            }
            if let Some((i, v)) = first_bad(&out.u, self.limits.max_command) {
                status = Status::Diverged {
                    t,
                    quantity: format!(
                        "u[{i}] (thrust after constraint handling, N){}",
                        attitude_context(&x.eta)
                    ),
                    value: v,
                    kind: DivergenceKind::Numerical,
                };
                break;
            }
            // actuate
            let mut applied = match self.dynamics.as_mut() {
                None => self.thrusters.limits.saturate(&out.u, &u_prev, dt),
                Some(d) => {
                    let lagged = d.step(&self.thrusters.limits.clip_amplitude(&out.u));
                    self.thrusters.limits.saturate(&lagged, &u_prev, dt)
                }
            };
            self.faults.apply_stuck(t, &mut applied);
            let kdiag = self.faults.k(t);
            delivered = applied - applied.component_mul(&kdiag);
            let tau = self.thrusters.b * delivered;
            let vc = self.current.sample(t, dt);
            // record
            let (lo, hi) = self.thrusters.limits.window(&u_prev, dt);
            rec.record(
                k,
                &StepSignals {
                    t,
                    truth: &x,
                    nav: &nav,
                    eta_d: &eta_d,
                    out: &out,
                    applied: &applied,
                    tau: &tau,
                    k: &kdiag,
                    current: &vc,
                    window: (&lo, &hi),
                    estimate: &self.allocation.estimate,
                    rank: self.allocation.rank(),
                    active: self.allocation.active(),
                },
            );
            steps = k + 1;
            // integrate
            match plant::step(&self.plant, &x, &tau, &vc, dt, self.substeps) {
                Ok(nx) => x = nx,
                Err(e) => {
                    status = diverged_from_error(t + dt, &e, &x.eta);
                    break;
                }
            }
            u_prev = applied;
            u_expected = match self.dynamics_expected.as_mut() {
                None => self.thrusters.limits.saturate(&out.u, &u_expected, dt),
                Some(d) => {
                    let lagged = d.step(&self.thrusters.limits.clip_amplitude(&out.u));
                    self.thrusters.limits.saturate(&lagged, &u_expected, dt)
                }
            };
            if let Some(s) = self.check_state(&x, t + dt) {
                status = s;
                break;
            }
            if self.attitude.stop {
                if let Some(mut s) = self.attitude.check(&x.eta, t + dt) {
                    if let (Status::Capsized { note, .. }, Some((t_loss, rank))) =
                        (&mut s, rec.rank_loss())
                    {
                        *note = rank_loss_note(rank, rec.full_rank(), t_loss);
                    }
                    status = s;
                    break;
                }
            }
        }
        Ok(rec.finish(status, steps, n_steps))
    }

    /// Feed the controller recorded measurements (t_k, η_k, ν_k, previous applied u_{k−1}) from
    /// its initial state and log what it outputs: for cross-checks against a reference
    /// implementation and for replaying experiments. Slices are row-major.
    pub fn replay_controller(
        &mut self,
        t: &[f64],
        eta: &[f64],
        nu: &[f64],
        u_prev: &[f64],
    ) -> Result<Log> {
        let n = t.len();
        if eta.len() != n * N || nu.len() != n * N || u_prev.len() != n * M {
            return Err(AuvError::invalid(
                "replay inputs",
                format!(
                    "{} times, {} eta, {} nu, {} u_prev values",
                    n,
                    eta.len(),
                    nu.len(),
                    u_prev.len()
                ),
                format!("rows of {N} (eta, nu) and {M} (u_prev) values, one per time"),
            ));
        }
        let mut log = Log::new(&closed_loop_columns(N, M), n)?;
        let mut out = ControlOutput::<N, M>::default();
        for k in 0..n {
            let e = SVector::<f64, N>::from_column_slice(&eta[k * N..(k + 1) * N]);
            let v = SVector::<f64, N>::from_column_slice(&nu[k * N..(k + 1) * N]);
            let up = SVector::<f64, M>::from_column_slice(&u_prev[k * M..(k + 1) * M]);
            let eta_d: SVector<f64, N> = self.trajectory.eval(t[k]);
            let mut desired = Desired {
                eta: eta_d,
                ..Default::default()
            };
            if self.desired_derivatives {
                (desired.eta_dot, desired.eta_ddot) = self.trajectory.derivs(t[k], &eta_d);
            }
            self.controller
                .step(t[k], &e, &v, &desired, &up, &mut self.allocation, &mut out)?;
            let cols: [&[f64]; 14] = [
                &[t[k]],
                e.as_slice(),
                v.as_slice(),
                eta_d.as_slice(),
                out.eta_d_adj.as_slice(),
                out.eta_r.as_slice(),
                out.z1.as_slice(),
                out.z2.as_slice(),
                out.alpha.as_slice(),
                out.alpha_dot.as_slice(),
                out.u_star.as_slice(),
                out.u.as_slice(),
                up.as_slice(),
                &[0.0; N],
            ];
            for (i, c) in cols.iter().enumerate() {
                log.put(i, c);
            }
            for r in &out.rho_hat {
                log.put(14, r.as_slice());
            }
            log.put(15, &[0.0; M]);
            log.put(16, &[0.0; 3]);
            log.put(17, &[out.phi]);
            log.put(18, &[0.0]);
            log.put(19, (e - eta_d).as_slice());
            log.put(20, out.tau.as_slice());
            log.put(21, out.unattainable.as_slice());
            log.put(22, &[if out.degraded { 1.0 } else { 0.0 }]);
            log.put(23, &[0.0; M]);
            log.put(24, &[0.0; M]);
            log.put(25, e.as_slice());
            log.put(26, v.as_slice());
            log.put(27, &[0.0; N]);
            log.put(27, &[0.0; N]);
            log.put(28, &[0.0; N]);
            log.put(28, &[0.0; N]);
            log.put(29, &[f64::NAN; crate::sensing::N_SENSORS]);
            log.put(30, out.z1.as_slice());
            log.put(31, &[f64::NAN]);
            log.put(32, &[f64::NAN; 3]);
            log.len += 1;
        }
        Ok(log)
    }

    fn check_state(&self, x: &PlantState<N>, t: f64) -> Option<Status> {
        check_state(&self.limits, x, t)
    }
}

/// The note a capsize after a rank loss carries: "after the working thrusters' rank fell to 4
/// of 5 at t = 12.34 s".
pub fn rank_loss_note(rank: usize, full_rank: usize, t_loss: f64) -> String {
    format!("after the working thrusters' rank fell to {rank} of {full_rank} at t = {t_loss:.2} s")
}

/// A fresh measurement-noise stream for `seed` (independent of the current's stream).
pub fn noise_rng(seed: u64) -> ChaCha8Rng {
    crate::seeds::rng(seed, crate::seeds::ETA_NOISE)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_rank_loss_note_names_the_rank_of_the_controlled_dofs() {
        assert_eq!(
            super::rank_loss_note(4, 5, 12.345),
            "after the working thrusters' rank fell to 4 of 5 at t = 12.35 s"
        );
    }
}
