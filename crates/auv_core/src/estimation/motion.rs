//! Thruster fault estimation from the vehicle's motion alone.
//!
//! Over each control interval [t_k, t_k+T] the nominal model (the controller's M̂, Ĉ, D̂, ĝ)
//! gives the wrench that explains the measured motion,
//!
//! τ̂_k = M̂ (ν_{k+1} − ν_k)/T + ½ (n̂(η_k, ν_k) + n̂(η_{k+1}, ν_{k+1})),  n̂ = Ĉ(ν)ν + D̂(ν)ν + ĝ(η),
//!
//! (the trapezoid average of Eq. 1 over the interval; no differentiation filter is needed with
//! the zero-order hold). It is modelled as τ̂ = Σᵢ θᵢ bᵢ ūᵢ + d: θᵢ the effectiveness of
//! thruster i as seen through the nominal model, ūᵢ its expected thrust, bᵢ its column of B,
//! d a bias (the current's drag, which the model cannot see, and model errors). The θᵢ are
//! fitted by recursive least squares with exponential forgetting (time constant `window`),
//! one scalar update per DOF with the DOF normalised by its thrust capacity, covariance
//! bounded (no forgetting while its trace exceeds a limit, so that an unexcited thruster does
//! not wind it up); d follows the residual with the slower time constant `bias_window`
//! (two time scales: a fault changes the fit fast, the bias slowly). This is the
//! residual-regression approach to actuator fault estimation (Ljung & Söderström 1983 for RLS
//! with forgetting; Omerdic & Roberts 2004 and Johansen & Fossen 2013 §4 on thruster fault
//! accommodation for over-actuated vehicles).
//!
//! A nominal model that is uniformly f × the true one makes every θᵢ ≈ f (1 − kᵢ); dividing
//! by θ_ref, the upper median of the θᵢ, gives êᵢ = 1 − k̂ᵢ free of f. This assumes fewer than
//! half the thrusters are faulty and that the model error is close to uniform; with one
//! thruster there is nothing to compare with and ê stays 1.
//!
//! A thruster that is lost (êᵢ < 0.2) and keeps delivering thrust shows as a step of the bias
//! along its column: the thrust is estimated as sᵢ = bᵢᵀW(d − d_iso)/(bᵢᵀWbᵢ θ_ref) with W the
//! capacity normalisation and d_iso a slow baseline of the bias (time constant 5 × bias_window)
//! when it was isolated; |sᵢ| above 10 % of its limit flags it stuck.
//!
//! Excitation: a thruster whose command hardly varies cannot be told apart from the bias
//! (ODIN's vertical thrusters mostly hold a constant heave force). The allocator therefore adds
//! a small probing signal in the null space of the healthy thrusters' B_eff
//! ([`crate::allocation::Allocation::set_excitation`]): it moves every thruster but no wrench,
//! unless a thruster is faulty, which is what makes it visible (active fault diagnosis in the
//! actuator null space). Once lost, a thruster is no longer commanded and so no longer excited: its
//! estimate stays lost (no recovery of intermittent faults).

use super::{FaultEstimate, LOST, STUCK_FRACTION};
use crate::plant::PlantState;
use crate::vehicle::Vehicle;
use nalgebra::{SMatrix, SVector};

/// Trace bound of the normalised covariance.
const P_MAX: f64 = 1e3;

/// The motion-based estimator's state.
#[derive(Clone, Debug)]
pub struct MotionEstimator<const N: usize, const M: usize, V: Vehicle<N>> {
    nominal: V,
    b: SMatrix<f64, N, M>,
    /// Thrust capacity per DOF (normalisation).
    scale: SVector<f64, N>,
    u_ref: SVector<f64, M>,
    theta: SVector<f64, M>,
    p: SMatrix<f64, M, M>,
    d: SVector<f64, N>,
    /// Slow baseline of d (5 × bias_window): what d was before a fault.
    d_base: SVector<f64, N>,
    d_iso: SMatrix<f64, N, M>,
    lost: [bool; M],
    lambda: f64,
    bias_rate: f64,
    warmup: f64,
    n_prev: Option<SVector<f64, N>>,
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
            scale: capacity.map(|c| c.max(1e-9)),
            u_ref,
            theta: SVector::repeat(1.0),
            p: SMatrix::identity() * 10.0,
            d: SVector::zeros(),
            d_base: SVector::zeros(),
            d_iso: SMatrix::zeros(),
            lost: [false; M],
            lambda: (-dt / window).exp(),
            bias_rate: (dt / bias_window).min(1.0),
            warmup: 1.5 * bias_window,
            n_prev: None,
            estimate: FaultEstimate::healthy(),
        }
    }

    /// The fitted θ (effectiveness through the nominal model) and bias d (N, N·m).
    pub fn fit(&self) -> (SVector<f64, M>, SVector<f64, N>) {
        (self.theta, self.d)
    }

    /// One interval from `x0` (at t) to `x1` (at t + dt) under the expected thrust `ubar`.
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
        let r = tau_hat - self.d;
        let mut p = self.p;
        for j in 0..N {
            let s = self.scale[j];
            let phi = SVector::<f64, M>::from_fn(|i, _| self.b[(j, i)] * ubar[i] / s);
            if phi.norm_squared() < 1e-12 {
                continue;
            }
            let pphi = p * phi;
            let den = 1.0 + phi.dot(&pphi);
            let g = pphi / den;
            let e = r[j] / s - phi.dot(&self.theta);
            self.theta += g * e;
            p -= g * pphi.transpose();
        }
        if p.trace() < P_MAX {
            p /= self.lambda;
        }
        // keep it symmetric
        self.p = (p + p.transpose()) * 0.5;
        let explained = self.b * self.theta.component_mul(ubar);
        self.d += (tau_hat - explained - self.d) * self.bias_rate;
        self.d_base += (self.d - self.d_base) * (self.bias_rate / 5.0);
        self.decide(t1);
    }

    fn decide(&mut self, t: f64) {
        if t < self.warmup || M < 2 {
            return;
        }
        let mut sorted = self.theta;
        sorted.as_mut_slice().sort_by(|a, b| a.total_cmp(b));
        let theta_ref = sorted[M / 2].max(1e-6);
        for i in 0..M {
            let eff = (self.theta[i] / theta_ref).clamp(0.0, 1.0);
            let lost = eff < LOST;
            if lost && !self.lost[i] {
                self.d_iso.set_column(i, &self.d_base);
            }
            self.lost[i] = lost;
            let mut stuck = false;
            let mut thrust = 0.0;
            if lost {
                let bi = self.b.column(i);
                let w = self.scale.map(|s| 1.0 / (s * s));
                let dd = self.d - self.d_iso.column(i);
                let num: f64 = (0..N).map(|j| bi[j] * w[j] * dd[j]).sum();
                let den: f64 = (0..N).map(|j| bi[j] * w[j] * bi[j]).sum();
                thrust = num / den.max(1e-300) / theta_ref;
                stuck = thrust.abs() > STUCK_FRACTION * self.u_ref[i];
            }
            self.estimate.effectiveness[i] = eff;
            self.estimate.stuck[i] = stuck;
            self.estimate.stuck_thrust[i] = if stuck { thrust } else { 0.0 };
        }
    }
}
