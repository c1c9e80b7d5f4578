//! Thruster fault estimation from the vehicle's motion alone, by a bank of single-fault
//! hypotheses on the residual of the nominal model.
//!
//! Over each control interval [t_k, t_k+T] the nominal model (the controller's M̂, Ĉ, D̂, ĝ)
//! gives the wrench that explains the measured motion,
//!
//! τ̂_k = M̂ (ν_{k+1} − ν_k)/T + ½ (n̂(η_k, ν_k) + n̂(η_{k+1}, ν_{k+1})),  n̂ = Ĉ(ν)ν + D̂(ν)ν + ĝ(η),
//!
//! (the trapezoid average of Eq. 1 over the interval). With every thruster as currently
//! believed (effectiveness êᵢ, stuck thrust sᵢ), it should be
//! τ̂ ≈ f (Σᵢ êᵢ bᵢ ūᵢ + Σ_stuck bᵢ sᵢ) + d, with ūᵢ the expected thrust, f a scalar model scale
//! (a nominal model f × the true one scales every wrench it infers; fitted by forgetting least
//! squares over 20 × `window`) and d a bias
//! for what the model misses (the current's drag; low-pass, `bias_window`). The residual
//! r = W(τ̂ − f(…) − d), W the capacity normalisation, is then tested against one hypothesis per
//! thruster: "thruster i lost a fraction kᵢ of its thrust and adds a constant vᵢ",
//! r ≈ −kᵢ φᵢ + vᵢ ψᵢ with φᵢ = W f bᵢ ūᵢ, ψᵢ = W f bᵢ, fitted by forgetting least squares
//! (`window`) with a small ridge prior. The hypotheses differ by the direction bᵢ of each
//! thruster's column, so a fault is isolated from the direction of the residual even when the
//! thrusters' commands move together (a joint fit of every effectiveness needs them to vary
//! independently, which a law-driven allocation does not do: that earlier design flagged
//! healthy thrusters in every run). A thruster is isolated when its hypothesis explains most of
//! the residual energy (≥ [`ISOLATE_SHARE`]), clearly more than any other (≥
//! [`ISOLATE_MARGIN`] ×), with a loss above 0.5, for [`PERSIST`] s. While a hypothesis is
//! suspicious the scale and the bias are not adapted, so that they do not absorb the fault's
//! signature first. The thruster is then latched (effectiveness 1 − kᵢ; once lost, what it still
//! delivers is tracked, and over 10 % of its limit it counts as stuck), the hypotheses restart
//! after a refractory period ([`REFRACTORY`]), and a second fault is isolated the same way on
//! top of the first. Losses below 0.5 are left to the law's adaptive bounds (the paper's
//! regime).
//!
//! Sources: the residual / parity-space approach to actuator fault isolation with a bank of
//! hypotheses (Gertler 1998, *Fault Detection and Diagnosis in Engineering Systems*; Blanke et
//! al. 2016, *Diagnosis and Fault-Tolerant Control*, ch. 6); RLS with exponential forgetting
//! (Ljung & Söderström 1983); thruster fault accommodation for over-actuated vehicles
//! (Omerdic & Roberts 2004; Johansen & Fossen 2013 §4).

use super::{FaultEstimate, STUCK_FRACTION};
use crate::plant::PlantState;
use crate::vehicle::Vehicle;
use nalgebra::{SMatrix, SVector};

/// Share of the residual energy a hypothesis must explain to isolate its thruster.
pub const ISOLATE_SHARE: f64 = 0.5;
/// Factor by which the best hypothesis must explain more than the second best.
pub const ISOLATE_MARGIN: f64 = 2.5;
/// Smallest loss that is isolated (smaller ones are left to the law).
pub const ISOLATE_LOSS: f64 = 0.5;
/// Time (s) the isolation condition must hold.
pub const PERSIST: f64 = 0.1;
/// A hypothesis explaining this share of the residual with a loss above [`HOLD_LOSS`] holds
/// the adaptation of the scale and the bias.
pub const HOLD_SHARE: f64 = 0.3;
/// See [`HOLD_SHARE`].
pub const HOLD_LOSS: f64 = 0.3;
/// Longest hold (s): a suspicion that neither isolates nor clears within it is let go.
pub const MAX_HOLD: f64 = 3.0;
/// Time (s) after an isolation during which no other thruster is isolated: the allocator's
/// reconfiguration moves the vehicle, and the residual of that transient is not a fault.
pub const REFRACTORY: f64 = 5.0;
/// Ridge weight of each hypothesis fit (normalised units × samples).
const RIDGE: f64 = 1e-4;

/// Forgetting sums of one hypothesis: `[φφ, φψ, ψψ, rφ, rψ]`.
type Sums = [f64; 5];

/// The motion-based estimator's state.
#[derive(Clone, Debug)]
pub struct MotionEstimator<const N: usize, const M: usize, V: Vehicle<N>> {
    nominal: V,
    b: SMatrix<f64, N, M>,
    /// 1 / thrust capacity per DOF (normalisation W).
    w: SVector<f64, N>,
    u_ref: SVector<f64, M>,
    f: f64,
    /// Forgetting sums of the scale fit: `[xx, xy]`.
    f_sums: [f64; 2],
    d: SVector<f64, N>,
    hyp: [Sums; M],
    s_rr: f64,
    latched: [bool; M],
    /// Time the isolation condition has held, per thruster (s).
    held: [f64; M],
    lambda: f64,
    lambda_f: f64,
    bias_rate: f64,
    warmup: f64,
    n_prev: Option<SVector<f64, N>>,
    /// No isolation before this time (s): the refractory period after the last one.
    quiet_until: f64,
    /// What each lost thruster still delivers (N), tracked after isolation.
    track: SVector<f64, M>,
    /// A fault is suspected: the scale and the bias are held.
    suspect: bool,
    suspect_time: f64,
    pub estimate: FaultEstimate<M>,
}

impl<const N: usize, const M: usize, V: Vehicle<N>> MotionEstimator<N, M, V> {
    /// `nominal`: the controller's model; `b`: the thruster matrix; `capacity` per DOF;
    /// `u_ref` per thruster (N); time constants in s.
    pub fn new(
        nominal: V,
        b: SMatrix<f64, N, M>,
        capacity: SVector<f64, N>,
        u_ref: SVector<f64, M>,
        window: f64,
        bias_window: f64,
        dt: f64,
    ) -> Self {
        MotionEstimator {
            nominal,
            b,
            w: capacity.map(|c| 1.0 / c.max(1e-9)),
            u_ref,
            f: 1.0,
            f_sums: [0.0; 2],
            d: SVector::zeros(),
            hyp: [[0.0; 5]; M],
            s_rr: 0.0,
            latched: [false; M],
            held: [0.0; M],
            lambda: (-dt / window).exp(),
            lambda_f: (-dt / (20.0 * window)).exp(),
            bias_rate: (dt / bias_window).min(1.0),
            warmup: 1.5 * bias_window,
            n_prev: None,
            track: SVector::zeros(),
            quiet_until: 0.0,
            suspect: false,
            suspect_time: 0.0,
            estimate: FaultEstimate::healthy(),
        }
    }

    /// One interval from `x0` (at t) to `x1` (at `t1` = t + dt) under the expected thrust
    /// `ubar`.
    pub fn update(
        &mut self,
        t1: f64,
        x0: &PlantState<N>,
        x1: &PlantState<N>,
        ubar: &SVector<f64, M>,
        dt: f64,
    ) {
        let n0 = match self.n_prev {
            Some(n) => n,
            None => self.nominal.forces(&x0.eta, &x0.nu, &x0.nu),
        };
        let n1 = self.nominal.forces(&x1.eta, &x1.nu, &x1.nu);
        self.n_prev = Some(n1);
        let tau_hat = self.nominal.mass() * ((x1.nu - x0.nu) / dt) + (n0 + n1) * 0.5;
        if !tau_hat.iter().all(|x| x.is_finite()) {
            return;
        }
        // the wrench the thrusters deliver as currently believed
        let est = &self.estimate;
        let mut g = SVector::<f64, N>::zeros();
        for i in 0..M {
            let col = self.b.column(i);
            if est.stuck[i] {
                g += col * est.stuck_thrust[i];
            } else {
                g += col * (est.effectiveness[i] * ubar[i]);
            }
        }
        // model scale f (slow): W(τ̂ − d) ≈ f W g, with a prior towards 1
        let (x, y) = (
            g.component_mul(&self.w),
            (tau_hat - self.d).component_mul(&self.w),
        );
        // (the scale and the bias are not adapted while a fault is suspected, so that they do
        // not absorb its signature before it is isolated)
        if !self.suspect {
            let lf = self.lambda_f;
            self.f_sums[0] = lf * self.f_sums[0] + x.dot(&x);
            self.f_sums[1] = lf * self.f_sums[1] + x.dot(&y);
            self.f = ((self.f_sums[1] + 1e-2) / (self.f_sums[0] + 1e-2)).clamp(0.2, 5.0);
        }
        let model = g * self.f + self.d;
        let r = (tau_hat - model).component_mul(&self.w);
        let l = self.lambda;
        self.s_rr = l * self.s_rr + r.dot(&r);
        // the hypothesis bank
        let mut best = (usize::MAX, 0.0f64, 0.0, 0.0);
        let mut second = 0.0f64;
        for i in 0..M {
            let psi = self.b.column(i).component_mul(&self.w) * self.f;
            if self.latched[i] {
                if self.estimate.effectiveness[i] < super::LOST || self.estimate.stuck[i] {
                    // keep following what a lost thruster still delivers (LMS on rᵀψ over
                    // `window`): a failed one settles at 0, a stuck one at its thrust
                    let pp = psi.dot(&psi).max(1e-12);
                    let v = self.track[i] + r.dot(&psi) / pp * (1.0 - l);
                    self.track[i] = v;
                    let stuck = v.abs() > STUCK_FRACTION * self.u_ref[i];
                    self.estimate.stuck[i] = stuck;
                    self.estimate.effectiveness[i] = 0.0;
                    self.estimate.stuck_thrust[i] = if stuck { v } else { 0.0 };
                }
                continue;
            }
            let phi = psi * ubar[i];
            let h = &mut self.hyp[i];
            for (k, v) in [
                phi.dot(&phi),
                phi.dot(&psi),
                psi.dot(&psi),
                r.dot(&phi),
                r.dot(&psi),
            ]
            .into_iter()
            .enumerate()
            {
                h[k] = l * h[k] + v;
            }
            // [φφ + ρ, φψ; φψ, ψψ + ρ] [−k; v] = [rφ; rψ]
            let (a11, a12, a22) = (h[0] + RIDGE, h[1], h[2] + RIDGE);
            let det = a11 * a22 - a12 * a12;
            if det <= 1e-300 {
                continue;
            }
            let mk = (a22 * h[3] - a12 * h[4]) / det;
            let v = (a11 * h[4] - a12 * h[3]) / det;
            let explained = mk * h[3] + v * h[4];
            if explained > best.1 {
                second = best.1;
                best = (i, explained, -mk, v);
            } else if explained > second {
                second = explained;
            }
        }
        let (i, e, k, v) = best;
        if !self.suspect {
            self.d += (tau_hat - model) * self.bias_rate;
        }
        self.suspect = t1 >= self.warmup
            && e >= HOLD_SHARE * self.s_rr
            && k >= HOLD_LOSS
            && self.suspect_time < MAX_HOLD;
        self.suspect_time = if self.suspect {
            self.suspect_time + dt
        } else {
            0.0
        };
        if t1 < self.warmup || t1 < self.quiet_until || M < 2 {
            return;
        }
        let mut isolate = None;
        for j in 0..M {
            let cond = j == i
                && e >= ISOLATE_SHARE * self.s_rr
                && e >= ISOLATE_MARGIN * second
                && k >= ISOLATE_LOSS;
            self.held[j] = if cond { self.held[j] + dt } else { 0.0 };
            if self.held[j] >= PERSIST {
                isolate = Some(j);
            }
        }
        if let Some(j) = isolate {
            let k = k.min(1.0);
            // v is in the units of ψ's thrust (N), scaled by f through ψ
            let thrust = v;
            let stuck = k > 0.8 && thrust.abs() > STUCK_FRACTION * self.u_ref[j];
            self.latched[j] = true;
            self.track[j] = if stuck { thrust } else { 0.0 };
            self.estimate.effectiveness[j] = if stuck { 0.0 } else { 1.0 - k };
            self.estimate.stuck[j] = stuck;
            self.estimate.stuck_thrust[j] = if stuck { thrust } else { 0.0 };
            // fresh hypotheses on top of the new belief, after the transient that the
            // reconfiguration itself causes
            self.quiet_until = t1 + REFRACTORY;
            // fresh hypotheses on top of the new belief
            self.hyp = [[0.0; 5]; M];
            self.s_rr = 0.0;
            self.held = [0.0; M];
        }
    }
}
