//! The recorder: the one home of the summary metrics and the log rows of a closed-loop run.
//! The loop hands it every stage's signals once per control interval ([`StepSignals`]); it
//! accumulates the metrics online (no allocation per step) and writes the log rows, and only
//! it sees both the plant's true state and the navigation estimate. Tracking metrics (z1, e)
//! are computed on the true state; the navigation error η̂ − η, ν̂ − ν has its own.

use super::log::Log;
use super::status::{AttitudeLimits, Status};
use crate::control::ControlOutput;
use crate::estimation::FaultEstimate;
use crate::guidance::wrap_error;
use crate::navigation::NavEstimate;
use crate::plant::PlantState;
use nalgebra::{SVector, Vector3};
use serde::Serialize;

// Every field after `status` is a metric: `summary_metrics!` declares the struct as written and
// derives `Summary::METRICS` / `Summary::metrics()` from the fields (Monte Carlo tables follow).
crate::metrics::summary_metrics! {
/// Summary metrics of one closed-loop run (the unit of Monte Carlo output).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub status: Status,
    /// Steps simulated.
    pub steps: usize,
    /// max |z1_i| over t ≥ t_transient, per DOF.
    pub max_abs_z1_after: Vec<f64>,
    /// The region the metrics are measured against, per DOF.
    pub region: Vec<f64>,
    /// Fraction of steps with t ≥ t_transient and every |z1_i| ≤ region_i.
    pub in_region_fraction: f64,
    /// Finished and in the region at every step after t_transient.
    pub in_region_after: bool,
    /// Time (s) after which z1 stays in the region to the end (NaN if it ends outside).
    pub time_to_enter: f64,
    /// ∫ Σ |u_applied,i|^{3/2} dt (N^{3/2}·s): proportional to thruster electric energy for
    /// propellers in the bollard regime.
    pub energy_abs32: f64,
    /// ∫ Σ u_applied,i² dt (N²·s).
    pub energy_sq: f64,
    /// max |u*| (the law's output before constraint handling), N.
    pub max_abs_u_cmd: f64,
    /// max |u| (after the controller's constraint handling), N.
    pub max_abs_u: f64,
    /// max |u_applied|, N.
    pub max_abs_u_applied: f64,
    /// Steps where u (after constraint handling) still violated the amplitude/rate window of
    /// Eq. 22, i.e. the thrusters' own saturation had to act (by more than 1e-6 N).
    pub u_limit_violations: usize,
    /// Steps where u* was outside the window (the constraint handling acted).
    pub constraint_active_steps: usize,
    /// max |e_i| over t ≥ t_transient, e = η − η_d (angles as smallest signed angles), per DOF:
    /// the error a user of the vehicle sees.
    pub max_abs_e_after: Vec<f64>,
    /// Fraction of steps with t ≥ t_transient and every |e_i| ≤ region_i.
    pub e_in_region_fraction: f64,
    /// Finished and e in the region at every step after t_transient.
    pub e_in_region_after: bool,
    /// Time (s) after which e stays in the region to the end (NaN if it ends outside).
    pub e_time_to_enter: f64,
    /// The first fault onset (s); NaN for a healthy run.
    pub fault_onset: f64,
    /// Start of the recovery window: max(t_transient, fault_onset + recovery_window), or
    /// t_transient for a healthy run (s).
    pub recovery_from: f64,
    /// Finished and z1 in the region at every step from `recovery_from`.
    pub z1_recovered: bool,
    /// Finished and e in the region at every step from `recovery_from`.
    pub e_recovered: bool,
    /// Steps where the allocator could not deliver the demanded wrench.
    pub degraded_steps: usize,
    /// max over steps and DOF of |unattainable_i| / capacity_i.
    pub max_unattainable: f64,
    /// RMS over the run of the navigation error η̂ − η per DOF (angles wrapped; m, rad);
    /// zeros with perfect sensing.
    pub nav_error_rms: Vec<f64>,
    /// max over the run of |η̂ − η| per DOF.
    pub max_abs_nav_error: Vec<f64>,
    /// RMS over the run of ν̂ − ν per DOF (m/s, rad/s).
    pub nu_nav_error_rms: Vec<f64>,
    /// Steps where some thruster's applied thrust sat on the edge of its amplitude/rate
    /// window (Eq. 22, within 1e-9 N): the thrusters at their limit.
    pub saturated_steps: usize,
    /// max over the run of |roll| as the smallest signed angle (rad); NaN without roll.
    pub max_abs_roll: f64,
    /// max over the run of |pitch| (rad); NaN without pitch.
    pub max_abs_pitch: f64,
    /// The first time (s) the attitude left its range (the run capsized), NaN if it never
    /// did. Every success flag above requires NaN here.
    pub capsize_time: f64,
    /// The lowest rank of B_eff, the thrusters the allocator believed working, over the run
    /// (N while every DOF stayed actuated; the paper's allocator is never told: N).
    pub min_rank: usize,
    /// The first time (s) that rank fell below N (the number of controlled DOFs of an
    /// under-actuated vehicle): some combination of the DOFs could no longer be actuated. NaN
    /// if it never did.
    pub rank_loss_time: f64,
    /// Per DOF, the first time (s) the allocator gave it up after a rank loss (no demand, no
    /// adaptation; [`crate::allocation::RANK_LOSS_PREFERENCE`] says which go first), NaN for a
    /// DOF never given up.
    pub given_up_time: Vec<f64>,
    /// Per DOF, the first time (s) from t_transient on that a passive DOF's |e| exceeded its
    /// range (`thrusters.passive_range`), NaN for a DOF that never did, has no range or is
    /// controlled. Every success flag above requires NaN for every DOF.
    pub passive_exceeded_time: Vec<f64>,
}
}

/// Running metrics of one error signal against the region: max after t_transient, in-region
/// counts, last time outside, and whether it stayed inside through the recovery window.
#[derive(Clone, Copy)]
struct RegionMetric<const N: usize> {
    max_after: SVector<f64, N>,
    in_count: usize,
    last_outside: f64,
    recovery_ok: bool,
}

impl<const N: usize> RegionMetric<N> {
    fn new() -> Self {
        RegionMetric {
            max_after: SVector::zeros(),
            in_count: 0,
            last_outside: f64::NEG_INFINITY,
            recovery_ok: true,
        }
    }
    #[inline]
    fn add(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        region: &SVector<f64, N>,
        after: bool,
        rec: bool,
    ) {
        let inside = (0..N).all(|i| x[i].abs() <= region[i]);
        if !inside {
            self.last_outside = t;
            if rec {
                self.recovery_ok = false;
            }
        }
        if after {
            if inside {
                self.in_count += 1;
            }
            self.max_after = self.max_after.zip_map(x, |m, z| m.max(z.abs()));
        }
    }
    fn time_to_enter(&self, finished: bool, t_end: f64, dt: f64) -> f64 {
        if !finished || self.last_outside >= t_end - dt * 1.5 {
            f64::NAN
        } else if self.last_outside == f64::NEG_INFINITY {
            0.0
        } else {
            self.last_outside + dt
        }
    }
    fn max_vec(&self, after_count: usize) -> Vec<f64> {
        if after_count > 0 {
            self.max_after.iter().cloned().collect()
        } else {
            vec![f64::NAN; N]
        }
    }
}

/// Every signal of one control interval that the recorder reads.
pub struct StepSignals<'a, const N: usize, const M: usize> {
    /// Control time (s).
    pub t: f64,
    /// The plant's true state at t.
    pub truth: &'a PlantState<N>,
    /// The navigation estimate at t (what the law read).
    pub nav: &'a NavEstimate<N>,
    /// η_d(t).
    pub eta_d: &'a SVector<f64, N>,
    /// The law's output and the allocation.
    pub out: &'a ControlOutput<N, M>,
    /// The thrust the thrusters applied (N).
    pub applied: &'a SVector<f64, M>,
    /// The wrench delivered to the plant (N, N·m).
    pub tau: &'a SVector<f64, N>,
    /// Loss of effectiveness K(t) per thruster.
    pub k: &'a SVector<f64, M>,
    /// Earth-frame current (m/s).
    pub current: &'a Vector3<f64>,
    /// The amplitude/rate window of Eq. 22 at t (lo, hi).
    pub window: (&'a SVector<f64, M>, &'a SVector<f64, M>),
    /// The fault estimate the allocator used.
    pub estimate: &'a FaultEstimate<M>,
    /// The rank of B_eff for that estimate.
    pub rank: usize,
    /// The DOFs the allocator served ([`crate::allocation::Allocation::active`]).
    pub active: &'a [bool; N],
}

/// Online metrics and log of one run.
pub struct Recorder<const N: usize, const M: usize> {
    log: Option<Log>,
    log_every: usize,
    region: SVector<f64, N>,
    capacity: SVector<f64, N>,
    t_transient: f64,
    recovery_from: f64,
    fault_onset: f64,
    dt: f64,
    /// Whether the law read the true state (perfect sensing without noise): then its z1 is the
    /// true z1 to the bit.
    exact: bool,
    z1m: RegionMetric<N>,
    em: RegionMetric<N>,
    after_count: usize,
    e32: f64,
    e2: f64,
    max_cmd: f64,
    max_u: f64,
    max_app: f64,
    viol: usize,
    active: usize,
    degraded_steps: usize,
    max_unatt: f64,
    nav_sq: SVector<f64, N>,
    nav_max: SVector<f64, N>,
    nu_sq: SVector<f64, N>,
    count: usize,
    saturated: usize,
    attitude: AttitudeLimits,
    max_roll: f64,
    max_pitch: f64,
    capsize_time: f64,
    min_rank: usize,
    rank_loss_time: f64,
    /// The rank with every thruster working (the number of controlled DOFs).
    full_rank: usize,
    /// The region the metrics judge: the region, +∞ on passive DOFs.
    judged: SVector<f64, N>,
    controlled: [bool; N],
    given_up_time: SVector<f64, N>,
    /// The range of each passive DOF (+∞: none), and when it was first exceeded.
    passive_range: SVector<f64, N>,
    passive_exceeded: SVector<f64, N>,
}

impl<const N: usize, const M: usize> Recorder<N, M> {
    /// A recorder writing one log row in `log_every` into `log` (if any), measuring against
    /// `region` from `t_transient`, with the recovery window from `recovery_from`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        log: Option<Log>,
        log_every: usize,
        region: SVector<f64, N>,
        capacity: SVector<f64, N>,
        t_transient: f64,
        fault_onset: f64,
        recovery_from: f64,
        dt: f64,
        exact: bool,
        attitude: AttitudeLimits,
    ) -> Self {
        Recorder {
            log,
            log_every: log_every.max(1),
            region,
            capacity,
            t_transient,
            recovery_from,
            fault_onset,
            dt,
            exact,
            z1m: RegionMetric::new(),
            em: RegionMetric::new(),
            after_count: 0,
            e32: 0.0,
            e2: 0.0,
            max_cmd: 0.0,
            max_u: 0.0,
            max_app: 0.0,
            viol: 0,
            active: 0,
            degraded_steps: 0,
            max_unatt: 0.0,
            nav_sq: SVector::zeros(),
            nav_max: SVector::zeros(),
            nu_sq: SVector::zeros(),
            count: 0,
            saturated: 0,
            attitude,
            max_roll: 0.0,
            max_pitch: 0.0,
            capsize_time: f64::NAN,
            min_rank: N,
            rank_loss_time: f64::NAN,
            full_rank: N,
            judged: region,
            controlled: [true; N],
            given_up_time: SVector::repeat(f64::NAN),
            passive_range: SVector::repeat(f64::INFINITY),
            passive_exceeded: SVector::repeat(f64::NAN),
        }
    }

    /// The range of each passive DOF (m, rad; +∞ for none): from t_transient on, a passive
    /// DOF's |e| beyond it fails the run (`passive_exceeded_time`).
    pub fn with_passive_range(mut self, range: SVector<f64, N>) -> Self {
        self.passive_range = range;
        self
    }

    /// An under-actuated vehicle's controlled DOFs: rank losses count below their number
    /// instead of N, and a passive DOF is not judged against the region (it has the attitude
    /// limits, and no target).
    pub fn with_controlled(mut self, controlled: [bool; N]) -> Self {
        let n = controlled.iter().filter(|c| **c).count();
        self.full_rank = n;
        self.min_rank = n;
        self.controlled = controlled;
        self.judged = SVector::from_fn(|i, _| {
            if controlled[i] {
                self.region[i]
            } else {
                f64::INFINITY
            }
        });
        self
    }

    /// Record control interval `k`.
    #[inline]
    pub fn record(&mut self, k: usize, s: &StepSignals<'_, N, M>) {
        let (t, out, applied, dt) = (s.t, s.out, s.applied, self.dt);
        let (lo, hi) = s.window;
        let clip_acted = (0..M).any(|i| out.u[i] < lo[i] - 1e-6 || out.u[i] > hi[i] + 1e-6);
        if clip_acted {
            self.viol += 1;
        }
        if (0..M).any(|i| out.u_star[i] < lo[i] - 1e-9 || out.u_star[i] > hi[i] + 1e-9) {
            self.active += 1;
        }
        if out.degraded {
            self.degraded_steps += 1;
        }
        if (0..M).any(|i| applied[i] <= lo[i] + 1e-9 || applied[i] >= hi[i] - 1e-9) {
            self.saturated += 1;
        }
        for i in 0..N {
            self.max_unatt = self
                .max_unatt
                .max(out.unattainable[i].abs() / self.capacity[i]);
        }
        self.max_cmd = self.max_cmd.max(out.u_star.abs().max());
        self.max_u = self.max_u.max(out.u.abs().max());
        self.max_app = self.max_app.max(applied.abs().max());
        self.e32 += applied
            .iter()
            .map(|a| a.abs() * a.abs().sqrt())
            .sum::<f64>()
            * dt;
        self.e2 += applied.norm_squared() * dt;
        if s.rank < self.min_rank {
            self.min_rank = s.rank;
        }
        if s.rank < self.full_rank && self.rank_loss_time.is_nan() {
            self.rank_loss_time = t;
        }
        for i in 0..N {
            if !s.active[i] && self.controlled[i] && self.given_up_time[i].is_nan() {
                self.given_up_time[i] = t;
            }
        }
        let x = s.truth;
        if N == 6 {
            let (roll, pitch) = (crate::guidance::ssa(x.eta[3]).abs(), x.eta[4].abs());
            self.max_roll = self.max_roll.max(roll);
            self.max_pitch = self.max_pitch.max(pitch);
            // AttitudeLimits::exceeded, on the roll already wrapped
            let out = roll > self.attitude.max_roll || pitch > self.attitude.max_pitch;
            if out && self.capsize_time.is_nan() {
                self.capsize_time = t;
            }
        }
        let err = wrap_error(x.eta - s.eta_d, true);
        // the navigation error, and z1 on the true state: z1 + (η − η̂)
        let nav_err = wrap_error(s.nav.eta - x.eta, true);
        let nu_err = s.nav.nu - x.nu;
        let z1 = if self.exact {
            out.z1
        } else {
            wrap_error(out.z1 - nav_err, true)
        };
        self.nav_sq += nav_err.component_mul(&nav_err);
        self.nav_max = self.nav_max.zip_map(&nav_err, |m, e| m.max(e.abs()));
        self.nu_sq += nu_err.component_mul(&nu_err);
        self.count += 1;
        let after = t >= self.t_transient - 1e-9;
        let rec = t >= self.recovery_from - 1e-9;
        if after {
            self.after_count += 1;
            for i in 0..N {
                if err[i].abs() > self.passive_range[i] && self.passive_exceeded[i].is_nan() {
                    self.passive_exceeded[i] = t;
                }
            }
        }
        self.z1m.add(t, &z1, &self.judged, after, rec);
        self.em.add(t, &err, &self.judged, after, rec);
        if let Some(log) = self
            .log
            .as_mut()
            .filter(|_| k.is_multiple_of(self.log_every))
        {
            log.put(0, &[t]);
            log.put(1, x.eta.as_slice());
            log.put(2, x.nu.as_slice());
            log.put(3, s.eta_d.as_slice());
            log.put(4, out.eta_d_adj.as_slice());
            log.put(5, out.eta_r.as_slice());
            log.put(6, out.z1.as_slice());
            log.put(7, out.z2.as_slice());
            log.put(8, out.alpha.as_slice());
            log.put(9, out.alpha_dot.as_slice());
            log.put(10, out.u_star.as_slice());
            log.put(11, out.u.as_slice());
            log.put(12, applied.as_slice());
            log.put(13, s.tau.as_slice());
            for r in &out.rho_hat {
                log.put(14, r.as_slice());
            }
            log.put(15, s.k.as_slice());
            log.put(16, s.current.as_slice());
            log.put(17, &[out.phi]);
            log.put(18, &[if clip_acted { 1.0 } else { 0.0 }]);
            log.put(19, err.as_slice());
            log.put(20, out.tau.as_slice());
            log.put(21, out.unattainable.as_slice());
            log.put(22, &[if out.degraded { 1.0 } else { 0.0 }]);
            log.put(23, s.estimate.k_hat().as_slice());
            log.put(24, s.estimate.stuck_thrust.as_slice());
            log.put(25, s.nav.eta.as_slice());
            log.put(26, s.nav.nu.as_slice());
            log.put(27, nav_err.as_slice());
            log.put(27, nu_err.as_slice());
            log.put(28, s.nav.eta_std.as_slice());
            log.put(28, s.nav.nu_std.as_slice());
            log.put(29, &s.nav.health);
            log.put(30, z1.as_slice());
            log.put(31, &[s.nav.thrust_scale]);
            log.put(32, s.nav.current.as_slice());
            log.len += 1;
        }
    }

    /// The rank with every thruster working.
    pub fn full_rank(&self) -> usize {
        self.full_rank
    }

    /// The first rank loss of the believed working thrusters so far, as (t, lowest rank).
    pub fn rank_loss(&self) -> Option<(f64, usize)> {
        self.rank_loss_time
            .is_finite()
            .then_some((self.rank_loss_time, self.min_rank))
    }

    /// The summary of a run that ended with `status` after `steps` of `n_steps` intervals,
    /// and the log.
    pub fn finish(self, status: Status, steps: usize, n_steps: usize) -> (Summary, Option<Log>) {
        let dt = self.dt;
        let (mut max_roll, mut max_pitch) = (self.max_roll, self.max_pitch);
        let capsize_time = match &status {
            // the state that stopped the run (at t, after the last recorded step)
            Status::Capsized {
                t, quantity, value, ..
            } => {
                if quantity == "roll" {
                    max_roll = max_roll.max(value.abs());
                } else {
                    max_pitch = max_pitch.max(value.abs());
                }
                if self.capsize_time.is_nan() {
                    *t
                } else {
                    self.capsize_time
                }
            }
            _ => self.capsize_time,
        };
        let finished = status == Status::Finished;
        // success needs the run finished, upright throughout, and every passive DOF in its
        // range
        let ok =
            finished && capsize_time.is_nan() && self.passive_exceeded.iter().all(|t| t.is_nan());
        let t_end = n_steps as f64 * dt;
        let after_count = self.after_count;
        let frac = |c: usize| {
            if after_count > 0 {
                c as f64 / after_count as f64
            } else {
                f64::NAN
            }
        };
        let rms = |sq: &SVector<f64, N>| -> Vec<f64> {
            sq.iter()
                .map(|s| (s / self.count.max(1) as f64).sqrt())
                .collect()
        };
        let (z1m, em, recovery_from) = (&self.z1m, &self.em, self.recovery_from);
        let summary = Summary {
            steps,
            max_abs_z1_after: z1m.max_vec(after_count),
            region: self.region.iter().cloned().collect(),
            in_region_fraction: frac(z1m.in_count),
            in_region_after: ok && after_count > 0 && z1m.in_count == after_count,
            time_to_enter: z1m.time_to_enter(finished, t_end, dt),
            energy_abs32: self.e32,
            energy_sq: self.e2,
            max_abs_u_cmd: self.max_cmd,
            max_abs_u: self.max_u,
            max_abs_u_applied: self.max_app,
            u_limit_violations: self.viol,
            constraint_active_steps: self.active,
            max_abs_e_after: em.max_vec(after_count),
            e_in_region_fraction: frac(em.in_count),
            e_in_region_after: ok && after_count > 0 && em.in_count == after_count,
            e_time_to_enter: em.time_to_enter(finished, t_end, dt),
            fault_onset: if self.fault_onset.is_finite() {
                self.fault_onset
            } else {
                f64::NAN
            },
            recovery_from,
            z1_recovered: ok && recovery_from < t_end && z1m.recovery_ok,
            e_recovered: ok && recovery_from < t_end && em.recovery_ok,
            degraded_steps: self.degraded_steps,
            max_unattainable: self.max_unatt,
            nav_error_rms: rms(&self.nav_sq),
            max_abs_nav_error: self.nav_max.iter().cloned().collect(),
            nu_nav_error_rms: rms(&self.nu_sq),
            saturated_steps: self.saturated,
            max_abs_roll: if N == 6 { max_roll } else { f64::NAN },
            max_abs_pitch: if N == 6 { max_pitch } else { f64::NAN },
            capsize_time,
            min_rank: self.min_rank,
            rank_loss_time: self.rank_loss_time,
            given_up_time: self.given_up_time.iter().cloned().collect(),
            passive_exceeded_time: self.passive_exceeded.iter().cloned().collect(),
            status,
        };
        (summary, self.log)
    }
}
