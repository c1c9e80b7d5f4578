//! Thruster fault estimation from the vehicle's motion alone, by a bank of single-fault
//! hypotheses on the residual of the nominal model.
//!
//! Over each control interval [t_k, t_k+T] the nominal model (the controller's M̂, Ĉ, D̂, ĝ)
//! gives the wrench that explains the measured motion,
//!
//! τ̂_k = M̂ (ν_{k+1} − ν_k)/T + ½ (n̂(η_k, ν_k, ν_r,k) + n̂(η_{k+1}, ν_{k+1}, ν_r,k+1)),
//! n̂ = Ĉ_RB(ν)ν + Ĉ_A(ν_r)ν_r + D̂(ν_r)ν_r + ĝ(η),  ν_r = ν − R(η)ᵀ v̂_c,
//!
//! (the trapezoid average of Eq. 1 over the interval) with v̂_c the estimated earth-frame
//! current. With every thruster as currently believed (effectiveness êᵢ, stuck thrust sᵢ), it
//! should be τ̂ ≈ f (Σᵢ êᵢ bᵢ ūᵢ + Σ_stuck bᵢ sᵢ) + d, with ūᵢ the expected thrust, f a scalar
//! model scale (a nominal model f × the true one scales every wrench it infers) and d a slow
//! bias for what the model still misses (low-pass, `bias_window`, 20 s by default).
//!
//! The scale f and the current v̂_c are fitted together by recursive Gauss–Newton (memory
//! [`FIT_MEMORY`] × `window`, in practice the whole run: the paper's current and the model
//! error are stationary, and a short memory let an unseen fault's signature drift into f). The
//! residual is linear in f and, through the drag, nonlinear in v̂_c; its Jacobian in v̂_c is
//! taken by finite differences at the interval's end. Without the current in the model, the
//! current's drag (about 30 N on ODIN in the paper's 0.5 m/s current) changes with the
//! vehicle's speed along its path and looks like a thruster's loss to the hypotheses below.
//!
//! The residual r = W(τ̂ − f(…) − d), W the capacity normalisation, is then tested against one
//! hypothesis per thruster: "thruster i lost a fraction kᵢ of its thrust and adds a constant
//! vᵢ", r ≈ −kᵢ φᵢ + vᵢ ψᵢ with φᵢ = W f bᵢ ūᵢ, ψᵢ = W f bᵢ, fitted by forgetting least squares
//! (`window`) with small ridges (absolute on k, relative on v), and against its nested "stuck"
//! form (k = 1, a constant v), taken when it explains nearly as much ([`STUCK_PREFERENCE`]):
//! with a slowly varying command the general fit cannot tell a stuck thruster from a partial
//! loss plus an offset. A third nested form, the pure loss (k ∈ [0, 1], v = 0), is preferred
//! to both when it explains as much: at a steady command "stuck at (1 − k) ū" explains a
//! partial loss exactly as well, and taking it declared a partially failed thruster lost. A
//! latched partial thruster's effectiveness is refitted from the thrust it delivers
//! ([`REFIT_DELAY`], [`IDLE_REFIT`], [`REFIT_RIDGE`]), so a drifting loss is followed both
//! ways. The hypotheses differ by the direction bᵢ of each thruster's column,
//! so a fault is isolated from the direction of the residual even when the thrusters'
//! commands move together (a joint fit of every effectiveness needs them to vary
//! independently, which a law-driven allocation does not do: that earlier design flagged
//! healthy thrusters in every run). A thruster is isolated when its hypothesis explains most
//! of the residual energy (≥ [`ISOLATE_SHARE`]), clearly more than any other (≥
//! [`ISOLATE_MARGIN`] ×), or a smaller share ([`CLEAR_SHARE`]) but far more than any other
//! ([`CLEAR_MARGIN`] ×: a small fault under a large model error), with a loss above 0.5, for
//! [`PERSIST`] s. While a hypothesis is
//! suspicious the scale, the current and the bias are not adapted, so that they do not absorb
//! the fault's signature first. The thruster is then latched (effectiveness 1 − kᵢ; a partial
//! loss stays under test and can deepen; a lost one starts as delivering nothing, what it still
//! delivers is then tracked, and over 10 % of its limit it counts as stuck; the bias keeps no
//! component along a latched thruster's column),
//! the hypotheses restart after a refractory period ([`REFRACTORY`]), and a second fault is
//! isolated the same way on top of the first. Within the refractory period, from
//! [`DEEPEN_DELAY`] s on, the thruster just latched with a partial loss can be isolated again,
//! deeper, at a lower share ([`DEEPEN_SHARE`]): a total failure is often first isolated as a
//! partial loss, while the window still holds samples from before the onset. Losses below 0.5 are left to the law's adaptive
//! bounds (the paper's regime).
//!
//! Beside the bank, a fast test ([`FAST_RATIO`], [`FAST_COS2`], [`FAST_PERSIST`]) isolates a
//! large step at once, from the direction of single intervals' residuals: a thruster that
//! fails or sticks far from its command cannot wait for the bank's window (on ODIN a 112 N
//! step turns the vehicle by 7 rad/s²).
//!
//! Sources: the residual / parity-space approach to actuator fault isolation with a bank of
//! hypotheses (Gertler 1998, *Fault Detection and Diagnosis in Engineering Systems*; Blanke et
//! al. 2016, *Diagnosis and Fault-Tolerant Control*, ch. 6); RLS with exponential forgetting
//! (Ljung & Söderström 1983); thruster fault accommodation for over-actuated vehicles
//! (Omerdic & Roberts 2004; Johansen & Fossen 2013 §4).

use super::{FaultEstimate, STUCK_FRACTION};
use crate::navigation::NavEstimate;
use crate::plant::PlantState;
use crate::vehicle::Vehicle;
use nalgebra::{Matrix4, SMatrix, SVector, Vector3, Vector4};

/// Share of the residual energy a hypothesis must explain to isolate its thruster.
pub const ISOLATE_SHARE: f64 = 0.5;
/// Time (s) after an isolation before a thruster latched with a partial loss can be
/// isolated again with a deeper one, inside the refractory period. A total failure is often
/// first seen as a partial loss: the window then still mixes samples from before the onset.
pub const DEEPEN_DELAY: f64 = 0.5;
/// Share of the residual energy that isolates a deeper loss of a thruster already latched
/// with a partial one (the thruster is known; only the depth is in question).
pub const DEEPEN_SHARE: f64 = 0.3;
/// A hypothesis that explains at least [`CLEAR_SHARE`] of the residual energy and
/// [`CLEAR_MARGIN`] × more than any other also isolates its thruster: a small fault (a vertical
/// thruster carrying a few newtons, seen through the probe) leaves most of the residual to the
/// model error, but no other thruster's column explains it.
pub const CLEAR_SHARE: f64 = 0.3;
/// See [`CLEAR_SHARE`].
pub const CLEAR_MARGIN: f64 = 8.0;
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
/// The stuck hypothesis (k = 1) is taken when it explains this share of what the general
/// (k, v) fit explains.
pub const STUCK_PREFERENCE: f64 = 0.9;
/// No isolation before this time (s): the scale and the current settle.
pub const WARMUP: f64 = 3.0;
/// Fast isolation of a large step: the residual's energy must exceed this many times its
/// running mean ([`FAST_MEMORY`])...
pub const FAST_RATIO: f64 = 25.0;
/// ... and point along one thruster's (normalised) column: cos² ≥ this ...
pub const FAST_COS2: f64 = 0.9;
/// ... with every other column at cos² ≤ this ...
pub const FAST_OTHER_COS2: f64 = 0.5;
/// ... for this long (s).
pub const FAST_PERSIST: f64 = 0.05;
/// Memory (s) of the residual's running mean energy (fault-free intervals only).
pub const FAST_MEMORY: f64 = 10.0;
/// With a sensor kit, the time constant of the smoothing of τ̂ and ū
/// ([`MotionEstimator::set_smoothing`]) in periods of the kit's velocity aid (the DVL; without
/// one, the fastest position aid): each correction of ν̂ is spread over two of its periods
/// instead of being read as one interval's acceleration. ODIN's kit (DVL at 8 Hz): 0.25 s.
pub const NAV_SMOOTHING_PERIODS: f64 = 2.0;
/// Memory of the scale and current fit, in units of `window`.
pub const FIT_MEMORY: f64 = 1000.0;
/// Largest current the estimator believes, per earth axis (m/s).
pub const MAX_CURRENT: f64 = 3.0;
/// Time (s) after an isolation before a latched partial thruster's effectiveness is refitted
/// from its own delivered thrust (the window then holds the samples after the isolation).
pub const REFIT_DELAY: f64 = 1.0;
/// A latched partial thruster is refitted only while its expected thrust's RMS over the
/// window is at least this fraction of its limit (below, its data say little of it).
pub const IDLE_REFIT: f64 = 0.05;
/// Ridge of the refit towards the current belief, per sample of the window (fractions of the
/// limit squared).
pub const REFIT_RIDGE: f64 = 1e-3;
/// Relative ridge of the constant v of each hypothesis (a share of its own ψψ): an absolute
/// ridge comparable to ψψ (about 1e-4 over a 1 s window) shrank a stuck thruster's v to a
/// fraction of its thrust and let k take its place.
const RIDGE_V: f64 = 1e-2;
/// Ridge weight of the loss k of each hypothesis fit (normalised units × samples).
const RIDGE: f64 = 1e-4;

/// Forgetting sums of one hypothesis: `[φφ, φψ, ψψ, rφ, rψ]`.
type Sums = [f64; 5];

/// A state the motion estimator reads: η and ν.
pub trait MotionState<const N: usize> {
    fn eta(&self) -> &SVector<f64, N>;
    fn nu(&self) -> &SVector<f64, N>;
}

/// The filter's own estimate, before the output's lag: the estimator smooths τ̂ and ū alike
/// itself (`set_smoothing`), and a lag on ν̂ alone would break that match (0.5 % false alarms
/// in 1,000 fault-free runs of the ODIN kit against 0, docs/sensors.md).
#[allow(clippy::misnamed_getters)] // η and ν of the filter, on purpose (above)
impl<const N: usize> MotionState<N> for NavEstimate<N> {
    #[inline]
    fn eta(&self) -> &SVector<f64, N> {
        &self.eta_filter
    }
    #[inline]
    fn nu(&self) -> &SVector<f64, N> {
        &self.nu_filter
    }
}

impl<const N: usize> MotionState<N> for PlantState<N> {
    #[inline]
    fn eta(&self) -> &SVector<f64, N> {
        &self.eta
    }
    #[inline]
    fn nu(&self) -> &SVector<f64, N> {
        &self.nu
    }
}

/// The motion-based estimator's state.
#[derive(Clone, Debug)]
pub struct MotionEstimator<const N: usize, const M: usize, V: Vehicle<N>> {
    nominal: V,
    b: SMatrix<f64, N, M>,
    /// 1 / thrust capacity per DOF (normalisation W).
    w: SVector<f64, N>,
    u_ref: SVector<f64, M>,
    f: f64,
    /// Estimated earth-frame current (m/s).
    vc: Vector3<f64>,
    /// Forgetting normal equations of the (f, v̂_c) fit: A θ = b.
    fit_a: Matrix4<f64>,
    fit_b: Vector4<f64>,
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
    /// Time (s) of the last isolation (−∞ before the first): no other thruster is isolated
    /// for [`REFRACTORY`] s after it, and none at all for [`DEEPEN_DELAY`] s.
    isolated_at: f64,
    /// What each lost thruster still delivers (N), tracked after isolation.
    track: SVector<f64, M>,
    /// Forgetting sums `[Σx², Σxy]` of a latched partial thruster's refit (x = ūᵢ, y its
    /// delivered thrust from the residual, both over its limit).
    refit: [[f64; 2]; M],
    /// Running mean of |r|² over fault-free intervals, and its forgetting factor.
    rr_mean: f64,
    lambda_rr: f64,
    /// The thruster the fast test points at, for how long (s), and the sum and count of its
    /// per-interval delivered thrust ēᵢūᵢ + rᵀψᵢ/ψᵢᵀψᵢ (N) meanwhile.
    fast_on: usize,
    fast_time: f64,
    fast_sum: f64,
    fast_n: usize,
    /// A fault is suspected: the scale and the bias are held.
    suspect: bool,
    suspect_time: f64,
    /// Gain per interval of the first-order smoothing of τ̂ and ū (0: none, the default; see
    /// [`MotionEstimator::set_smoothing`]).
    smooth: f64,
    tau_s: Option<SVector<f64, N>>,
    ubar_s: SVector<f64, M>,
    pub estimate: FaultEstimate<M>,
}

/// The bank's isolation condition for the best hypothesis, which explains `e` of the residual
/// energy `s_rr` with a loss `k`, the second best `second`: a share of the energy
/// ([`ISOLATE_SHARE`], or [`DEEPEN_SHARE`] for a thruster already `latched` with a partial
/// loss) and [`ISOLATE_MARGIN`] × the second, or [`CLEAR_SHARE`] and [`CLEAR_MARGIN`] × the
/// second; and a loss of at least [`ISOLATE_LOSS`].
#[inline]
fn isolates(e: f64, second: f64, s_rr: f64, k: f64, latched: bool) -> bool {
    let share = if latched { DEEPEN_SHARE } else { ISOLATE_SHARE };
    let explains = (e >= share * s_rr && e >= ISOLATE_MARGIN * second)
        || (e >= CLEAR_SHARE * s_rr && e >= CLEAR_MARGIN * second);
    explains && k >= ISOLATE_LOSS
}

/// A fault is suspected (the scale, the current and the bias are held) while the best
/// hypothesis explains [`HOLD_SHARE`] of the residual energy `s_rr` with a loss `k` of at least
/// [`HOLD_LOSS`], for at most [`MAX_HOLD`] s (`held_for`: how long it has been suspected).
#[inline]
fn suspects(e: f64, s_rr: f64, k: f64, held_for: f64) -> bool {
    e >= HOLD_SHARE * s_rr && k >= HOLD_LOSS && held_for < MAX_HOLD
}

/// The fast test's size condition: this interval's residual energy `rr` is at least
/// [`FAST_RATIO`] × its running mean `rr_mean`.
#[inline]
fn is_large(rr: f64, rr_mean: f64) -> bool {
    rr >= FAST_RATIO * rr_mean
}

/// The fast test's direction condition: the residual's cos² with the best thruster's column is
/// at least [`FAST_COS2`], with the second best's at most [`FAST_OTHER_COS2`].
#[inline]
fn along_one_column(best_cos2: f64, second_cos2: f64) -> bool {
    best_cos2 >= FAST_COS2 && second_cos2 <= FAST_OTHER_COS2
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
            vc: Vector3::zeros(),
            fit_a: Matrix4::zeros(),
            fit_b: Vector4::zeros(),
            d: SVector::zeros(),
            hyp: [[0.0; 5]; M],
            s_rr: 0.0,
            latched: [false; M],
            held: [0.0; M],
            lambda: (-dt / window).exp(),
            lambda_f: (-dt / (FIT_MEMORY * window)).exp(),
            bias_rate: (dt / bias_window).min(1.0),
            warmup: WARMUP,
            n_prev: None,
            track: SVector::zeros(),
            refit: [[0.0; 2]; M],
            rr_mean: 0.0,
            lambda_rr: (-dt / FAST_MEMORY).exp(),
            fast_on: usize::MAX,
            fast_time: 0.0,
            fast_sum: 0.0,
            fast_n: 0,
            isolated_at: f64::NEG_INFINITY,
            suspect: false,
            suspect_time: 0.0,
            smooth: 0.0,
            tau_s: None,
            ubar_s: SVector::zeros(),
            estimate: FaultEstimate::healthy(),
        }
    }

    /// Smooth the wrench τ̂ inferred from the motion, and the expected thrust ū alike, by a
    /// first-order filter of `time_constant` (s) before the fit and the tests (0: none).
    ///
    /// With a sensor kit the estimator reads the navigation filter's ν̂, which the filter
    /// corrects at each velocity aid's sample (the DVL's ping): differenced over one control
    /// interval, a correction of a few mm/s is an acceleration of tenths of m/s², hundreds of
    /// newtons on ODIN, every ping. That noise filled the residual's energy, so a total
    /// failure explained too small a share of it and was never isolated (0 of 30 with the ODIN
    /// kit; the vehicle capsized in 7). The same linear filter on both sides of
    /// τ̂ ≈ f Σ êᵢ bᵢ ūᵢ + d keeps every hypothesis exact (a filter commutes with the
    /// constant columns bᵢ), so the fit is the same fit on smoothed data (the "filtered
    /// regressors" of system identification: Ljung 1999, *System Identification*, §7.4).
    /// The loop sets `time_constant` to [`NAV_SMOOTHING_PERIODS`] periods of the kit's
    /// velocity aid; perfect sensing keeps none (the paper's streams, to the bit).
    pub fn set_smoothing(&mut self, time_constant: f64, dt: f64) {
        self.smooth = if time_constant > 0.0 {
            1.0 - (-dt / time_constant).exp()
        } else {
            0.0
        };
    }

    /// One interval from `x0` (at t) to `x1` (at `t1` = t + dt) under the expected thrust
    /// `ubar`.
    /// In the closed loop `x0`, `x1` are the navigation estimates ([`NavEstimate`]); tests may
    /// hand it the plant's states.
    pub fn update<S: MotionState<N>>(
        &mut self,
        t1: f64,
        x0: &S,
        x1: &S,
        ubar: &SVector<f64, M>,
        dt: f64,
    ) {
        // n̂ at the interval's end, and (unless a fault is suspected, below) at the current
        // moved by DV along each axis for the Jacobian: one set of trigonometric functions
        const DV: f64 = 1e-4;
        let nom = &self.nominal;
        let (n1, n_dv) = if self.suspect {
            (
                nom.forces_in_currents(x1.eta(), x1.nu(), &[self.vc])[0],
                None,
            )
        } else {
            let mut vs = [self.vc; 4];
            for (j, v) in vs[1..].iter_mut().enumerate() {
                v[j] += DV;
            }
            let [n1, a, b, c] = nom.forces_in_currents(x1.eta(), x1.nu(), &vs);
            (n1, Some([a, b, c]))
        };
        let n0 = match self.n_prev {
            Some(n) => n,
            None => nom.forces_in_currents(x0.eta(), x0.nu(), &[self.vc])[0],
        };
        self.n_prev = Some(n1);
        let tau_hat = self.nominal.mass() * ((x1.nu() - x0.nu()) / dt) + (n0 + n1) * 0.5;
        if !tau_hat.iter().all(|x| x.is_finite()) {
            return;
        }
        // with a kit, τ̂ and ū through the same first-order filter (set_smoothing), started at
        // the first interval's values
        let ubar_in = ubar;
        let (tau_hat, ubar_v) = if self.smooth > 0.0 {
            let a = self.smooth;
            let ts = match self.tau_s {
                Some(ts) => {
                    self.ubar_s += (ubar_in - self.ubar_s) * a;
                    ts + (tau_hat - ts) * a
                }
                None => {
                    self.ubar_s = *ubar_in;
                    tau_hat
                }
            };
            self.tau_s = Some(ts);
            (ts, self.ubar_s)
        } else {
            (tau_hat, *ubar_in)
        };
        let ubar = &ubar_v;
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
        // (the scale and the current are not adapted while a fault is suspected, so that they
        // do not absorb its signature before it is isolated)
        if let Some(n_dv) = n_dv {
            // residual r(θ) = W (τ̂(v̂_c) − d − f g), θ = (f, v̂_c); Jacobian [−W g, W ∂τ̂/∂v̂_c]
            // (∂τ̂/∂v̂_c: the trapezoid's ½ (∂n̂₀ + ∂n̂₁), taken as ∂n̂₁ at the interval's end)
            let mut jac = SMatrix::<f64, N, 4>::zeros();
            jac.set_column(0, &(-g.component_mul(&self.w)));
            for (j, nj) in n_dv.iter().enumerate() {
                jac.set_column(1 + j, &((nj - n1) / DV).component_mul(&self.w));
            }
            let r = (tau_hat - self.d - g * self.f).component_mul(&self.w);
            let theta = Vector4::new(self.f, self.vc[0], self.vc[1], self.vc[2]);
            let lf = self.lambda_f;
            self.fit_a = self.fit_a * lf + jac.transpose() * jac;
            self.fit_b = self.fit_b * lf + jac.transpose() * (jac * theta - r);
            // weak prior towards f = 1, v̂_c = 0 (it also keeps the fit defined without
            // excitation, and v̂_c at 0 on a vehicle without current terms)
            let prior = Matrix4::from_diagonal(&Vector4::new(1e-2, 1e-3, 1e-3, 1e-3));
            let rhs = self.fit_b + Vector4::new(1e-2, 0.0, 0.0, 0.0);
            if let Some(sol) = (self.fit_a + prior).cholesky().map(|c| c.solve(&rhs)) {
                if sol.iter().all(|x| x.is_finite()) {
                    self.f = sol[0].clamp(0.2, 5.0);
                    for j in 0..3 {
                        self.vc[j] = sol[1 + j].clamp(-MAX_CURRENT, MAX_CURRENT);
                    }
                }
            }
        }
        let model = g * self.f + self.d;
        let r = (tau_hat - model).component_mul(&self.w);
        let l = self.lambda;
        self.s_rr = l * self.s_rr + r.dot(&r);
        if self.fast_step(t1, &r, ubar, dt) {
            return;
        }
        // the hypothesis bank
        let mut best = (usize::MAX, 0.0f64, 0.0, 0.0);
        let mut second = 0.0f64;
        for i in 0..M {
            let psi = self.b.column(i).component_mul(&self.w) * self.f;
            if self.latched[i]
                && (self.estimate.effectiveness[i] < super::LOST || self.estimate.stuck[i])
            {
                // keep following what a lost thruster still delivers (LMS on rᵀψ over
                // `window`): a failed one settles at 0, a stuck one at its thrust
                let pp = psi.dot(&psi).max(1e-12);
                let v = self.track[i] + r.dot(&psi) / pp * (1.0 - l);
                self.track[i] = v;
                let stuck = v.abs() > STUCK_FRACTION * self.u_ref[i];
                self.estimate.stuck[i] = stuck;
                self.estimate.effectiveness[i] = 0.0;
                self.estimate.stuck_thrust[i] = if stuck { v } else { 0.0 };
                continue;
            }
            // (a thruster latched with a partial loss stays under test: "it lost a further
            // fraction k of what it is believed to deliver", so a loss first seen as partial,
            // e.g. a total failure isolated while the thruster carried little, can deepen)
            let phi = psi * (ubar[i] * self.estimate.effectiveness[i]);
            if self.latched[i] {
                // and its effectiveness is refitted: the thrust it delivers in this interval,
                // êᵢūᵢ + rᵀψᵢ/ψᵢᵀψᵢ, on its expected thrust ūᵢ (forgetting over `window`,
                // normalised by its limit, a ridge towards the current belief), so that a
                // loss that drifts (Eq. 26, 27) is followed both ways instead of being held at
                // the depth it had when it was isolated
                let pp = psi.dot(&psi).max(1e-12);
                let x = ubar[i] / self.u_ref[i];
                let y = self.estimate.effectiveness[i] * x + r.dot(&psi) / pp / self.u_ref[i];
                let ts = &mut self.refit[i];
                ts[0] = l * ts[0] + x * x;
                ts[1] = l * ts[1] + x * y;
                let n_eff = 1.0 / (1.0 - l).max(1e-12);
                if t1 >= self.isolated_at + REFIT_DELAY
                    && ts[0] >= (IDLE_REFIT * IDLE_REFIT) * n_eff
                {
                    let e0 = self.estimate.effectiveness[i];
                    let rho = REFIT_RIDGE * n_eff;
                    let a = ((ts[1] + rho * e0) / (ts[0] + rho)).clamp(0.0, 1.0);
                    if a < super::LOST {
                        self.track[i] = 0.0;
                        self.estimate.effectiveness[i] = 0.0;
                    } else {
                        self.estimate.effectiveness[i] = a;
                    }
                }
            }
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
            let (a11, a12, a22) = (h[0] + RIDGE, h[1], h[2] * (1.0 + RIDGE_V) + 1e-300);
            let det = a11 * a22 - a12 * a12;
            if det <= 1e-300 {
                continue;
            }
            let mk = (a22 * h[3] - a12 * h[4]) / det;
            let v = (a11 * h[4] - a12 * h[3]) / det;
            let mut explained = mk * h[3] + v * h[4];
            let mut fit = (-mk, v);
            // the nested "stuck" hypothesis (k = 1, a constant v): r + φ ≈ v ψ. When it
            // explains nearly as much, it is the answer: with a slowly varying command the
            // general fit cannot tell a stuck thruster from a partial loss plus an offset, and
            // its ridge then shrinks k below the isolation threshold.
            let vs = (h[4] + h[1]) / a22;
            let stuck_explained = -2.0 * h[3] - h[0] + vs * (h[4] + h[1]);
            // the nested "partial loss" hypothesis (a loss k ∈ [0, 1], no constant): r ≈ −k φ.
            // At a steady command the stuck fit's thrust vs is then (1 − k) × the believed
            // thrust, and the data cannot tell the two apart; a thrust that still follows its
            // command's sign, and is smaller, is the simpler reading. Without it a partial,
            // slowly varying loss (Eq. 26's 0.29 on a loaded thruster) was read as stuck,
            // k = 1, and its thruster left the allocation for good.
            let kl = -h[3] / (h[0] + RIDGE);
            let loss_explained = kl * -h[3];
            if (0.0..=1.0).contains(&kl) && loss_explained >= STUCK_PREFERENCE * explained {
                explained = loss_explained;
                fit = (kl, 0.0);
            } else if stuck_explained > 0.0 && stuck_explained >= STUCK_PREFERENCE * explained {
                explained = stuck_explained;
                fit = (1.0, vs);
            }
            if explained > best.1 {
                second = best.1;
                best = (i, explained, fit.0, fit.1);
            } else if explained > second {
                second = explained;
            }
        }
        let (i, e, k, _) = best;
        if !self.suspect {
            self.d += (tau_hat - model) * self.bias_rate;
            // what a latched thruster delivers is explained by its tracked thrust alone: the
            // bias keeps no component along its (normalised) column, else the two would share
            // a stuck thruster's constant wrench and the tracked thrust would settle short
            let mut dw = self.d.component_mul(&self.w);
            for j in 0..M {
                if self.latched[j] {
                    let c = self.b.column(j).component_mul(&self.w);
                    let cc = c.dot(&c);
                    if cc > 1e-300 {
                        dw -= c * (dw.dot(&c) / cc);
                    }
                }
            }
            self.d = dw.component_div(&self.w);
        }
        self.suspect = t1 >= self.warmup && suspects(e, self.s_rr, k, self.suspect_time);
        self.suspect_time = if self.suspect {
            self.suspect_time + dt
        } else {
            0.0
        };
        if t1 < self.warmup || t1 < self.isolated_at + DEEPEN_DELAY || M < 2 {
            return;
        }
        // within the refractory period only a thruster latched with a partial loss can be
        // isolated again, deeper (see [`DEEPEN_DELAY`])
        let refractory = t1 < self.isolated_at + REFRACTORY;
        let mut isolate = None;
        for j in 0..M {
            let cond = j == i
                && (!refractory || self.latched[j])
                && isolates(e, second, self.s_rr, k, self.latched[j]);
            self.held[j] = if cond { self.held[j] + dt } else { 0.0 };
            if self.held[j] >= PERSIST {
                isolate = Some(j);
            }
        }
        if let Some(j) = isolate {
            let k = k.min(1.0);
            // A lost thruster starts as delivering nothing; what it still delivers (a stuck
            // thrust) is then tracked from the residual. The fit's v at this moment mixes the
            // samples before and after the onset, and taking it as a stuck thrust put a
            // phantom wrench of tens of newtons into the allocation (the vehicle spun).
            let remaining = self.estimate.effectiveness[j] * (1.0 - k);
            let lost = k > 0.8 || remaining < super::LOST;
            self.latched[j] = true;
            self.track[j] = 0.0;
            self.refit[j] = [0.0; 2];
            self.estimate.effectiveness[j] = if lost { 0.0 } else { remaining };
            self.estimate.stuck[j] = false;
            self.estimate.stuck_thrust[j] = 0.0;
            // fresh hypotheses on top of the new belief; no other thruster is isolated during
            // the transient that the reconfiguration itself causes
            self.isolated_at = t1;
            self.hyp = [[0.0; 5]; M];
            self.s_rr = 0.0;
            self.held = [0.0; M];
        }
    }

    /// The fast test for a large step (a thruster that fails or sticks far from its
    /// command): the residual r of this interval is ≥ [`FAST_RATIO`] × its running mean energy
    /// and points along one thruster's column (cos² ≥ [`FAST_COS2`], every other column ≤
    /// [`FAST_OTHER_COS2`]) for [`FAST_PERSIST`] s. The hypothesis bank needs its 1 s window
    /// to fill and the 2.5× margin; a 112 N step on one of ODIN's horizontal thrusters
    /// turns the vehicle by 7 rad/s² meanwhile. The thruster is then latched as lost, starting
    /// from the thrust it delivered over those intervals (stuck if over 10 % of its limit),
    /// and tracked as a lost thruster is. Returns true when it isolated.
    fn fast_step(&mut self, t1: f64, r: &SVector<f64, N>, ubar: &SVector<f64, M>, dt: f64) -> bool {
        let rr = r.dot(r);
        let armed = t1 >= self.warmup
            && t1 >= self.isolated_at + REFRACTORY
            && M >= 2
            && self.rr_mean > 0.0;
        let mut best = (usize::MAX, 0.0f64, 0.0f64);
        let mut second = 0.0f64;
        if armed && is_large(rr, self.rr_mean) {
            for i in 0..M {
                if self.latched[i] {
                    continue;
                }
                let psi = self.b.column(i).component_mul(&self.w) * self.f;
                let pp = psi.dot(&psi);
                if pp <= 1e-300 {
                    continue;
                }
                let rp = r.dot(&psi);
                let c2 = rp * rp / (pp * rr);
                if c2 > best.1 {
                    second = best.1;
                    best = (i, c2, self.estimate.effectiveness[i] * ubar[i] + rp / pp);
                } else if c2 > second {
                    second = c2;
                }
            }
        }
        let hit = best.0 != usize::MAX && along_one_column(best.1, second);
        if !hit {
            if !self.suspect && t1 >= self.warmup {
                let lr = if self.rr_mean > 0.0 {
                    self.lambda_rr
                } else {
                    0.0
                };
                self.rr_mean = lr * self.rr_mean + (1.0 - lr) * rr;
            }
            self.fast_on = usize::MAX;
            self.fast_time = 0.0;
            self.fast_sum = 0.0;
            self.fast_n = 0;
            return false;
        }
        if best.0 != self.fast_on {
            self.fast_on = best.0;
            self.fast_time = 0.0;
            self.fast_sum = 0.0;
            self.fast_n = 0;
        }
        self.fast_time += dt;
        self.fast_sum += best.2;
        self.fast_n += 1;
        if self.fast_time + 1e-9 < FAST_PERSIST {
            return false;
        }
        let j = best.0;
        let v0 = self.fast_sum / self.fast_n as f64;
        let stuck = v0.abs() > STUCK_FRACTION * self.u_ref[j];
        self.latched[j] = true;
        self.track[j] = if stuck { v0 } else { 0.0 };
        self.estimate.effectiveness[j] = 0.0;
        self.estimate.stuck[j] = stuck;
        self.estimate.stuck_thrust[j] = self.track[j];
        self.isolated_at = t1;
        self.hyp = [[0.0; 5]; M];
        self.s_rr = 0.0;
        self.held = [0.0; M];
        self.suspect = false;
        self.suspect_time = 0.0;
        self.fast_on = usize::MAX;
        self.fast_time = 0.0;
        self.fast_sum = 0.0;
        self.fast_n = 0;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With a sensor kit the estimator reads the filter's estimate, not the lagged output.
    #[test]
    fn the_estimator_reads_the_filter_not_the_lagged_output() {
        let mut e = NavEstimate::<6>::default();
        e.eta[0] = 1.0;
        e.nu[0] = 1.0;
        e.eta_filter[0] = 2.0;
        e.nu_filter[0] = 3.0;
        assert_eq!(MotionState::eta(&e)[0], 2.0);
        assert_eq!(MotionState::nu(&e)[0], 3.0);
    }
    use crate::actuation::thrusters::odin_b;
    use crate::plant;
    use crate::vehicle::Fossen6;
    use nalgebra::{SVector, Vector3};

    const DT: f64 = 0.01;

    /// ODIN in open loop, the nominal model exact and no current: each thruster commanded
    /// its share of the net buoyancy (10 N up, so the vertical ones push down) plus a sinusoid
    /// of its own frequency and amplitude `amp`, about a mean `mean` (N).
    /// `delivered(t, ū)` is what the thrusters give.
    /// A disturbance wrench that no model explains (`dist` N and N·m, sinusoids at 0.9–1.9 Hz
    /// along every DOF) stands for the model error: without it any fault is a large step
    /// against a zero residual, and only the fast test would ever isolate.
    /// Returns the estimate after every interval.
    fn run(
        t_end: f64,
        amp: [f64; 8],
        mean: [f64; 8],
        dist: f64,
        delivered: impl Fn(f64, &SVector<f64, 8>) -> SVector<f64, 8>,
    ) -> Vec<(f64, FaultEstimate<8>)> {
        run_with(t_end, amp, mean, dist, 1.0, Vector3::zeros(), delivered).0
    }

    /// [`run`] with the estimator's nominal model at `scale` × the true one (every mass,
    /// damping and restoring term) and a constant earth-frame current `current` (m/s) in the
    /// plant; also returns the estimator.
    #[allow(clippy::type_complexity)]
    fn run_with(
        t_end: f64,
        amp: [f64; 8],
        mean: [f64; 8],
        dist: f64,
        scale: f64,
        current: Vector3<f64>,
        delivered: impl Fn(f64, &SVector<f64, 8>) -> SVector<f64, 8>,
    ) -> (Vec<(f64, FaultEstimate<8>)>, MotionEstimator<6, 8, Fossen6>) {
        let v = Fossen6::odin();
        let mut p = crate::vehicle::Fossen6Params::odin();
        p.mass *= scale;
        p.inertia = p.inertia.map(|r| r.map(|x| x * scale));
        p.added_mass = p.added_mass.map(|r| r.map(|x| x * scale));
        p.d_lin = p.d_lin.map(|x| x * scale);
        p.d_quad = p.d_quad.map(|x| x * scale);
        p.weight *= scale;
        p.buoyancy *= scale;
        let nominal = Fossen6::new(p).unwrap();
        let b = odin_b();
        let u_ref = SVector::<f64, 8>::repeat(200.0);
        let capacity = SVector::<f64, 6>::from_fn(|i, _| {
            (0..8).map(|j| b[(i, j)].abs() * u_ref[j]).sum::<f64>()
        });
        let mut est = MotionEstimator::new(nominal, b, capacity, u_ref, 1.0, 20.0, DT);
        let hover = b.pseudo_inverse(1e-12).unwrap()
            * SVector::<f64, 6>::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0);
        let mut x = plant::PlantState {
            eta: SVector::zeros(),
            nu: SVector::zeros(),
        };
        let mut out = Vec::new();
        let n = (t_end / DT).round() as usize;
        for k in 0..n {
            let t = k as f64 * DT;
            let ubar = SVector::<f64, 8>::from_fn(|j, _| {
                let f = 0.13 + 0.07 * j as f64;
                hover[j] + mean[j] + amp[j] * (std::f64::consts::TAU * f * t).sin()
            });
            let w = SVector::<f64, 6>::from_fn(|i, _| {
                let f = 0.9 + 0.2 * i as f64;
                dist * (std::f64::consts::TAU * f * t + i as f64).sin()
            });
            let tau = b * delivered(t, &ubar) + w;
            let x1 = plant::step(&v, &x, &tau, &current, DT, 1).unwrap();
            est.update(t + DT, &x, &x1, &ubar, DT);
            out.push((t + DT, est.estimate));
            x = x1;
        }
        (out, est)
    }

    fn first(log: &[(f64, FaultEstimate<8>)], p: impl Fn(&FaultEstimate<8>) -> bool) -> f64 {
        log.iter()
            .find(|(_, e)| p(e))
            .map_or(f64::INFINITY, |(t, _)| *t)
    }

    /// The smoothing is a first-order filter of its time constant on τ̂ and ū alike: its gain
    /// per interval is 1 − exp(−T/τ) (0.25 s at T = 0.01 s: 0.0392), none at 0 (the default).
    /// What it does with a kit is measured in tests/test_sensing.py.
    #[test]
    fn smoothing_gain_is_that_of_a_first_order_filter() {
        let mut m = MotionEstimator::<6, 8, Fossen6>::new(
            Fossen6::odin(),
            odin_b(),
            SVector::repeat(400.0),
            SVector::repeat(200.0),
            1.0,
            20.0,
            DT,
        );
        assert_eq!(m.smooth, 0.0);
        m.set_smoothing(0.25, DT);
        assert!((m.smooth - (1.0 - (-0.04f64).exp())).abs() < 1e-15);
        assert!((m.smooth - 0.0392).abs() < 1e-4);
        m.set_smoothing(0.0, DT);
        assert_eq!(m.smooth, 0.0);
    }

    #[test]
    fn fault_free_stays_healthy_and_a_total_failure_is_isolated() {
        let amp = [40.0, 35.0, 30.0, 45.0, 20.0, 25.0, 15.0, 30.0];
        let log = run(20.0, amp, [0.0; 8], 3.0, |_, u| *u);
        assert!(
            log.iter().all(|(_, e)| e.k_hat().max() < 1e-12),
            "a false alarm"
        );
        // thruster 2 fails at 10 s
        let log = run(20.0, amp, [0.0; 8], 3.0, |t, u| {
            let mut d = *u;
            if t >= 10.0 {
                d[2] = 0.0;
            }
            d
        });
        let t_iso = first(&log, |e| e.effectiveness[2] < LOST_FOR_TESTS);
        assert!((10.0..12.0).contains(&t_iso), "isolated at {t_iso}");
        let end = log.last().unwrap().1;
        assert!(!end.stuck[2] && end.effectiveness[2] == 0.0, "{end:?}");
        for j in (0..8).filter(|&j| j != 2) {
            assert!(end.k_hat()[j] < 1e-12, "thruster {j}: {end:?}");
        }
    }

    #[test]
    fn a_partial_isolation_deepens_within_the_refractory_period() {
        // thruster 5 loses 60 % at 10 s, then fails completely at 13 s, within the 5 s
        // refractory period after the first isolation: the thruster latched with a partial
        // loss is isolated again, deeper, once DEEPEN_DELAY has passed (the refractory period
        // holds only the other thrusters). Measured: 0.45 at 11.98 s, lost 0.8 s after 13 s.
        let amp = [40.0, 35.0, 30.0, 45.0, 20.0, 40.0, 15.0, 30.0];
        let log = run(20.0, amp, [0.0; 8], 3.0, |t, u| {
            let mut d = *u;
            if t >= 13.0 {
                d[5] = 0.0;
            } else if t >= 10.0 {
                d[5] *= 0.4;
            }
            d
        });
        let partial = first(&log, |e| e.effectiveness[5] < 0.9);
        let eff_partial = log
            .iter()
            .find(|(t, _)| *t >= partial)
            .unwrap()
            .1
            .effectiveness[5];
        assert!(
            (10.0..13.0).contains(&partial),
            "first isolation at {partial}"
        );
        assert!(
            (0.25..0.55).contains(&eff_partial),
            "partial loss {eff_partial}"
        );
        let lost = first(&log, |e| e.effectiveness[5] < LOST_FOR_TESTS);
        assert!(
            (13.0..partial + REFRACTORY).contains(&lost) && lost >= partial + DEEPEN_DELAY,
            "lost at {lost}, partial at {partial}"
        );
        let end = log.last().unwrap().1;
        for j in (0..8).filter(|&j| j != 5) {
            assert!(end.k_hat()[j] < 1e-12, "thruster {j}: {end:?}");
        }
    }

    #[test]
    fn a_large_step_is_isolated_by_the_fast_test_from_the_thrust_it_delivers() {
        // thruster 2 sticks at +50 N while commanded about −40 N (a 90 N step; thrusters 0
        // and 1 carry +40 N so that the vehicle does not drift away) under a small
        // disturbance: the fast test isolates it within 0.1 s, stuck, starting from the
        // thrust it delivered over those intervals (the bank would wait for its window, and
        // start a lost thruster at 0 N)
        let amp = [10.0, 8.0, 5.0, 12.0, 6.0, 7.0, 5.0, 9.0];
        let mean = [20.0, 20.0, -40.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let log = run(14.0, amp, mean, 1.0, |t, u| {
            let mut d = *u;
            if t >= 10.0 {
                d[2] = 50.0;
            }
            d
        });
        let t_iso = first(&log, |e| e.effectiveness[2] < LOST_FOR_TESTS);
        // after five intervals in a row that point at it (FAST_PERSIST = 0.05 s at T = 0.01 s),
        // counted from the first interval with the step
        let k0 = (0..).find(|&k| k as f64 * DT >= 10.0).unwrap();
        let want = (k0 + 5) as f64 * DT;
        assert!(
            (t_iso - want).abs() < 0.5 * DT,
            "isolated at {t_iso}, not {want}"
        );
        let at = log.iter().find(|(t, _)| *t >= t_iso).unwrap().1;
        assert!(
            at.stuck[2] && (at.stuck_thrust[2] - 50.0).abs() < 10.0,
            "{at:?}"
        );
        let end = log.last().unwrap().1;
        assert!(
            end.stuck[2] && (end.stuck_thrust[2] - 50.0).abs() < 3.0,
            "{end:?}"
        );
        for j in (0..8).filter(|&j| j != 2) {
            assert!(end.k_hat()[j] < 1e-12, "thruster {j}: {end:?}");
        }
    }

    /// A partial loss on a loaded thruster at a nearly steady command (thruster 2 at about
    /// −40 N ± 5 N) drifting up to 0.29 (Eq. 26's depth): at a steady command the "stuck"
    /// fit (k = 1, a constant thrust of about −28 N) explains it as well as the loss does,
    /// and it used to be taken, so the thruster was declared lost (k̂ = 1) and left the
    /// allocation. The thrust still follows its command's sign and is smaller, so the loss
    /// is the reading: k̂ stays below 0.5 (a loss this small is left to the law, or tracked
    /// if isolated), thruster 2 is never stuck, and no other thruster is blamed.
    #[test]
    fn a_steady_partial_loss_is_not_read_as_stuck() {
        let amp = [10.0, 8.0, 5.0, 12.0, 6.0, 7.0, 5.0, 9.0];
        let mean = [20.0, 20.0, -40.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let log = run(40.0, amp, mean, 1.0, |t, u| {
            let mut d = *u;
            d[2] *= 1.0 - 0.29 * ((t - 5.0) / 10.0).clamp(0.0, 1.0);
            d
        });
        for (t, e) in &log {
            assert!(!e.stuck[2] && e.k_hat()[2] < 0.5, "t {t}: {e:?}");
            for j in (0..8).filter(|&j| j != 2) {
                assert!(e.k_hat()[j] < 1e-12, "t {t}, thruster {j}: {e:?}");
            }
        }
    }

    /// A loss that keeps growing after its isolation (thruster 5, Eq. 27's form: 0.6 (1 −
    /// e^{−(t−5)/8})) is followed: the isolated thruster's effectiveness is refitted from the
    /// thrust it delivers, so 10 s after the onset and at the end k̂ is within 0.1 of the true
    /// loss, neither held at its depth at isolation nor read as a total loss, and no other
    /// thruster is blamed. Before the refit it was held at the depth of its isolation, and
    /// deepened only in steps of half the remaining effectiveness.
    #[test]
    fn a_growing_partial_loss_is_tracked_not_latched() {
        let amp = [40.0, 35.0, 30.0, 45.0, 20.0, 40.0, 15.0, 30.0];
        let k_true = |t: f64| {
            if t < 5.0 {
                0.0
            } else {
                0.6 * (1.0 - (-(t - 5.0) / 8.0).exp())
            }
        };
        let log = run(40.0, amp, [0.0; 8], 3.0, |t, u| {
            let mut d = *u;
            d[5] *= 1.0 - k_true(t);
            d
        });
        let at = |t0: f64| log.iter().find(|(t, _)| *t >= t0).unwrap().1;
        for t0 in [25.0, 39.9] {
            let e = at(t0);
            let err = (e.k_hat()[5] - k_true(t0)).abs();
            assert!(
                err < 0.1 && !e.stuck[5],
                "t {t0}: k̂ {e:?} vs {}",
                k_true(t0)
            );
        }
        for (t, e) in &log {
            for j in (0..8).filter(|&j| j != 5) {
                assert!(e.k_hat()[j] < 1e-12, "t {t}, thruster {j}: {e:?}");
            }
        }
    }

    /// Nothing is isolated in the first 3 s (`WARMUP`), and the fast test is armed from then
    /// on: the large step of the test above at 3.2 s is isolated after its five intervals; at
    /// 2.9 s, not before 3 s (the running mean then starts on the faulty residual, and the
    /// step is left to the bank).
    #[test]
    fn nothing_is_isolated_during_the_warmup_and_the_fast_test_is_armed_after_it() {
        let amp = [10.0, 8.0, 5.0, 12.0, 6.0, 7.0, 5.0, 9.0];
        let mean = [20.0, 20.0, -40.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for onset in [3.2, 2.9] {
            let log = run(4.0, amp, mean, 1.0, |t, u| {
                let mut d = *u;
                if t >= onset {
                    d[2] = 50.0;
                }
                d
            });
            let t_iso = first(&log, |e| e.effectiveness[2] < LOST_FOR_TESTS);
            assert!(t_iso >= 3.0, "onset {onset}: isolated at {t_iso}");
            if onset == 3.2 {
                let k0 = (0..).find(|&k| k as f64 * DT >= onset).unwrap();
                let want = (k0 + 5) as f64 * DT;
                assert!(
                    (t_iso - want).abs() < 0.5 * DT,
                    "isolated at {t_iso}, not {want}"
                );
            }
        }
    }

    #[test]
    fn the_model_scale_and_the_current_are_fitted_without_a_false_alarm() {
        // the nominal model at 0.7 × the true one and a 0.3 m/s current (its drag changes with
        // the vehicle's speed): f and v̂_c converge to them, and no thruster is flagged
        let amp = [40.0, 35.0, 30.0, 45.0, 20.0, 25.0, 15.0, 30.0];
        let vc = Vector3::new(0.3, -0.2, 0.0);
        let (log, est) = run_with(40.0, amp, [0.0; 8], 1.0, 0.7, vc, |_, u| *u);
        assert!(
            log.iter().all(|(_, e)| e.k_hat().max() < 1e-12),
            "a false alarm"
        );
        assert!((est.f - 0.7).abs() < 0.005, "f = {}", est.f);
        assert!((est.vc - vc).norm() < 0.01, "v_c = {:?}", est.vc);
        // with a healthy model and no current, they stay at 1 and 0
        let (_, est) = run_with(20.0, amp, [0.0; 8], 1.0, 1.0, Vector3::zeros(), |_, u| *u);
        assert!(
            (est.f - 1.0).abs() < 0.01 && est.vc.norm() < 0.02,
            "{} {:?}",
            est.f,
            est.vc
        );
    }

    /// The bank's isolation rule at its boundaries, 4 % on either side of each constant (a
    /// constant moved by 10 % flips one of these): the share of the residual energy (0.5; 0.3
    /// for a thruster latched with a partial loss), the margin over the second best (2.5 ×),
    /// the clear path (0.3 of the energy and 8 × the second) and the smallest loss (0.5).
    #[test]
    fn the_isolation_rule_at_its_boundaries() {
        let s_rr = 1.0;
        let (lo, hi) = (0.96, 1.04);
        // the share: with a clear margin (3 ×, below the clear path's 8 ×)
        for (share, latched) in [(0.5, false), (0.3, true)] {
            let e = share * hi;
            assert!(isolates(e, e / 3.0, s_rr, 0.9, latched), "{share}");
            let e = share * lo;
            assert!(!isolates(e, e / 3.0, s_rr, 0.9, latched), "{share}");
        }
        // the margin over the second best, at 0.6 of the energy
        assert!(isolates(0.6, 0.6 / (2.5 * hi), s_rr, 0.9, false));
        assert!(!isolates(0.6, 0.6 / (2.5 * lo), s_rr, 0.9, false));
        // the clear path: below the share, far more than any other
        assert!(isolates(0.3 * hi, 0.3 * hi / 9.0, s_rr, 0.9, false));
        assert!(!isolates(0.3 * lo, 0.3 * lo / 9.0, s_rr, 0.9, false));
        assert!(isolates(0.4, 0.4 / (8.0 * hi), s_rr, 0.9, false));
        assert!(!isolates(0.4, 0.4 / (8.0 * lo), s_rr, 0.9, false));
        // the loss
        assert!(isolates(0.9, 0.0, s_rr, 0.5 * hi, false));
        assert!(!isolates(0.9, 0.0, s_rr, 0.5 * lo, false));
        assert!(!isolates(0.9, 0.0, s_rr, 0.5 * lo, true));
    }

    /// The hold at its boundaries: 0.3 of the energy, a loss of 0.3, at most 3 s.
    #[test]
    fn the_hold_rule_at_its_boundaries() {
        let (lo, hi) = (0.96, 1.04);
        assert!(suspects(0.3 * hi, 1.0, 0.9, 0.0));
        assert!(!suspects(0.3 * lo, 1.0, 0.9, 0.0));
        assert!(suspects(0.9, 1.0, 0.3 * hi, 0.0));
        assert!(!suspects(0.9, 1.0, 0.3 * lo, 0.0));
        assert!(suspects(0.9, 1.0, 0.9, 3.0 * lo));
        assert!(!suspects(0.9, 1.0, 0.9, 3.0 * hi));
    }

    /// The fast test at its boundaries: 25 × the running mean energy, cos² ≥ 0.9 with the
    /// best column and ≤ 0.5 with the second.
    #[test]
    fn the_fast_test_at_its_boundaries() {
        let (lo, hi) = (0.96, 1.04);
        assert!(is_large(25.0 * hi, 1.0) && !is_large(25.0 * lo, 1.0));
        assert!(along_one_column(0.9 * hi, 0.0) && !along_one_column(0.9 * lo, 0.0));
        assert!(along_one_column(0.99, 0.5 * lo) && !along_one_column(0.99, 0.5 * hi));
    }

    const LOST_FOR_TESTS: f64 = super::super::LOST;
}
