//! Control allocation: the body wrench τ a control law demands → one thrust command per
//! thruster, within the thrusters' amplitude and rate limits, given what is known of their
//! faults (Johansen & Fossen 2013, "Control allocation — A survey", Automatica 49:1087–1103).
//!
//! Four allocators, selected per scenario ([`AllocationConfig`]):
//!
//! - `paper`: the paper's path, u = B⁺τ with the constraint transfer of Eq. 22 (and, in the
//!   backstepping law, the desired-trajectory adjustment of Eq. 24). Blind to faults.
//! - `pseudo_inverse`: u = B⁺(τ − τ_stuck), clipped to the window of Eq. 22.
//! - `weighted`: the effectiveness-weighted pseudo-inverse of B_eff = B diag(ê) with the lost
//!   thrusters' columns removed, u = W B_effᵀ (B_eff W B_effᵀ)⁻¹ (τ − τ_stuck), W = diag(ê),
//!   clipped to the window (recomputed only when the estimate changes).
//! - `constrained`: min ‖W_v (B_eff u − (τ − τ_stuck))‖² + ε ‖W_u u‖² subject to the window
//!   u_lo ≤ u ≤ u_hi exactly (amplitude and rate, Eq. 21–22), solved by Härkegård's active-set
//!   method for weighted least squares (Härkegård 2002, "Efficient active set algorithms for
//!   solving constrained least squares problems in aircraft control allocation", IEEE CDC;
//!   the `wls_alloc` of QCAT), warm-started from the previous step's solution and working
//!   set ([`wls`]).
//!
//! Every allocator reports the part of the demand it could not deliver (`unattainable`, in the
//! wrench's units) and a `degraded` flag; a thruster estimated stuck contributes its estimated
//! thrust as a known wrench τ_stuck = Σ b_i s_i.

pub mod wls;

use crate::actuation::thrusters::ThrusterArray;
use crate::error::{check_non_negative, check_positive, AuvError, Result};
use crate::estimation::FaultEstimate;
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Effectiveness below which a thruster is treated as lost: its column leaves B_eff and its
/// command is driven to zero.
pub const LOST_EFFECTIVENESS: f64 = 0.2;
/// Weight of the attitude components (roll, pitch, yaw) of the wrench error, relative to
/// position, in the constrained allocator's default W_v: when the demand cannot be met, the
/// attitude is kept and the position given up first (a vehicle that keeps its attitude can
/// recover its position; one that rolls over or spins cannot).
pub const ATTITUDE_PRIORITY: f64 = 10.0;
/// The order in which the allocator keeps DOFs when the thrusters believed working no longer
/// span all the controlled ones (rank loss), for a vehicle without restoring moments: roll,
/// pitch, yaw, then heave, surge, sway. The DOFs left out are given up — no demand, no
/// adaptation — instead of being fought for at the cost of the attitude: a vehicle that keeps
/// its attitude can be recovered, one that rolls over cannot. A roll or pitch that the plant's
/// restoring moment holds (centre of gravity below the centre of buoyancy) is kept last
/// instead ([`Allocation::set_restoring`]): given up, it stays near level by itself, while a
/// given-up position or heading drifts. Indices into
/// [`crate::actuation::thrusters::DOF_NAMES`].
pub const RANK_LOSS_PREFERENCE: [usize; 6] = [3, 4, 5, 2, 0, 1];
/// Ridge of the weighted pseudo-inverse, relative to the largest diagonal of B_eff W B_effᵀ.
pub const RANK_RIDGE: f64 = 1e-7;
/// Lowest frequency of the probing signal (Hz).
pub const PROBE_F0: f64 = 0.25;
/// Frequency step between thrusters of the probing signal (Hz).
pub const PROBE_DF: f64 = 0.05;
/// Time constant (s) of each thruster's load |u*ⱼ| low-pass, which the probe tops up.
pub const PROBE_LOAD_WINDOW: f64 = 2.0;

fn default_regularization() -> f64 {
    1e-9
}
fn default_max_iterations() -> usize {
    100
}

/// Which allocator maps the law's wrench to thrust commands, and its settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AllocationConfig {
    /// The paper: B⁺ with Eq. 22 (and Eq. 24 in the backstepping law); blind to faults.
    #[default]
    Paper,
    /// B⁺ of the healthy thrusters, minus the estimated stuck wrench, clipped to the window.
    PseudoInverse,
    /// Effectiveness-weighted pseudo-inverse, lost columns removed, clipped to the window.
    Weighted,
    /// Box-constrained weighted least squares by an active-set method.
    Constrained {
        /// W_v: weight of each wrench component's error (per DOF; empty: 1 / the DOF's thrust
        /// capacity Σ_j |B_ij| max(|u_min,j|, u_max,j), so that errors are compared as
        /// fractions of what the thrusters can do, × [`ATTITUDE_PRIORITY`] for the angles).
        #[serde(default)]
        wrench_weights: Vec<f64>,
        /// ε: weight of the thrust norm ‖u / u_ref‖² against the wrench error (dimensionless;
        /// small: the wrench comes first).
        #[serde(default = "default_regularization")]
        regularization: f64,
        /// Iteration limit of the active-set method (each iteration adds or drops one bound).
        #[serde(default = "default_max_iterations")]
        max_iterations: usize,
    },
}

impl AllocationConfig {
    /// The name used in scenarios and logs.
    pub fn name(&self) -> &'static str {
        match self {
            AllocationConfig::Paper => "paper",
            AllocationConfig::PseudoInverse => "pseudo_inverse",
            AllocationConfig::Weighted => "weighted",
            AllocationConfig::Constrained { .. } => "constrained",
        }
    }

    /// The constrained allocator with its default settings.
    pub fn constrained() -> Self {
        AllocationConfig::Constrained {
            wrench_weights: vec![],
            regularization: default_regularization(),
            max_iterations: default_max_iterations(),
        }
    }
}

/// What the allocator made of one demand.
#[derive(Clone, Copy, Debug)]
pub struct AllocationOutput<const N: usize, const M: usize> {
    /// The thrust commands (N), inside the window for every allocator but `paper`'s
    /// backstepping path (whose Eq. 24 output the thrusters clip).
    pub u: SVector<f64, M>,
    /// The unconstrained solution (B⁺ or the weighted pseudo-inverse of the demand; for
    /// `constrained`, the same weighted pseudo-inverse before the limits).
    pub u_star: SVector<f64, M>,
    /// τ − τ_stuck − B_eff u: the part of the demand the commands do not deliver (N, N·m),
    /// as far as the allocator knows the faults.
    pub unattainable: SVector<f64, N>,
    /// True when the demand was not attainable within the limits (a component of
    /// `unattainable` above 1e-6 of its DOF's capacity).
    pub degraded: bool,
    /// Active-set iterations (constrained), 0 otherwise.
    pub iterations: usize,
}

impl<const N: usize, const M: usize> Default for AllocationOutput<N, M> {
    fn default() -> Self {
        AllocationOutput {
            u: SVector::zeros(),
            u_star: SVector::zeros(),
            unattainable: SVector::zeros(),
            degraded: false,
            iterations: 0,
        }
    }
}

/// The allocator of a closed loop: the thruster layout, the latest fault estimate and the
/// allocator's warm-start state. One per simulation; constants computed once.
#[derive(Clone, Debug)]
pub struct Allocation<const N: usize, const M: usize> {
    pub config: AllocationConfig,
    pub thrusters: ThrusterArray<N, M>,
    /// The fault estimate the next allocation uses (written by the simulation loop).
    pub estimate: FaultEstimate<M>,
    /// Thrust capacity per DOF, Σ_j |B_ij| max(|u_min,j|, u_max,j) (N, N·m).
    pub capacity: SVector<f64, N>,
    b_eff: SMatrix<f64, N, M>,
    /// Weighted pseudo-inverse of B_eff (weighted allocator).
    pinv_eff: SMatrix<f64, M, N>,
    /// Known wrench of the stuck thrusters.
    tau_stuck: SVector<f64, N>,
    wls: wls::Wls<N, M>,
    /// The effectiveness B_eff was built for (recomputed when it moves by > 1e-3).
    built_for: SVector<f64, M>,
    /// Probing signal: amplitude per thruster (N), 0 for none.
    excitation: SVector<f64, M>,
    /// Low-pass of each thruster's demanded thrust |u*ⱼ| (N), and its rate per step.
    load: SVector<f64, M>,
    load_rate: f64,
    /// Projector onto the null space of B_eff, lost thrusters' rows zeroed.
    null_proj: SMatrix<f64, M, M>,
    dt: f64,
    step: u64,
    /// Share of the probe used at the last step (pseudo-inverse and weighted allocators).
    sigma: f64,
    /// Thrusters believed lost (bit j: thruster j), the set [`Allocation::rank`] was computed
    /// for.
    lost_mask: u64,
    rank: usize,
    /// The DOFs served now: the controlled ones, or after a rank loss those of them kept in
    /// the order of `keep_order`.
    active: [bool; N],
    /// The DOFs the plant's restoring moment holds ([`Allocation::set_restoring`]).
    restoring: [bool; N],
}

impl<const N: usize, const M: usize> Allocation<N, M> {
    /// Validate the settings for this thruster array.
    pub fn new(config: AllocationConfig, thrusters: ThrusterArray<N, M>) -> Result<Self> {
        let b = thrusters.b;
        let lim = &thrusters.limits;
        let u_ref = SVector::<f64, M>::from_fn(|j, _| lim.u_min[j].abs().max(lim.u_max[j]));
        let capacity = capacity_without(&thrusters, 0);
        let ctrl = thrusters.controlled;
        // a passive DOF (under-actuated vehicle) has no weight: its error is not the allocator's
        let prio = |i: usize| {
            if !ctrl[i] {
                0.0
            } else if crate::guidance::is_angle(N, i) {
                ATTITUDE_PRIORITY
            } else {
                1.0
            }
        };
        let (mut wv, mut eps, mut iters) = (
            SVector::<f64, N>::from_fn(|i, _| if ctrl[i] { prio(i) / capacity[i] } else { 0.0 }),
            default_regularization(),
            default_max_iterations(),
        );
        if let AllocationConfig::Constrained {
            wrench_weights,
            regularization,
            max_iterations,
        } = &config
        {
            if !wrench_weights.is_empty() {
                if wrench_weights.len() != N {
                    return Err(AuvError::invalid(
                        "allocation.wrench_weights",
                        format!("{} values", wrench_weights.len()),
                        format!("{N} weights (one per DOF) or none"),
                    ));
                }
                for (i, w) in wrench_weights.iter().enumerate() {
                    check_positive(&format!("allocation.wrench_weights[{i}]"), *w)?;
                }
                wv = SVector::from_column_slice(wrench_weights);
            }
            check_non_negative("allocation.regularization", *regularization)?;
            if *regularization > 1.0 {
                return Err(AuvError::invalid(
                    "allocation.regularization",
                    *regularization,
                    "a number in [0, 1] (the wrench error must dominate the thrust norm)",
                ));
            }
            if *max_iterations == 0 || *max_iterations > 10_000 {
                return Err(AuvError::invalid(
                    "allocation.max_iterations",
                    *max_iterations,
                    "an integer in 1..=10000",
                ));
            }
            (eps, iters) = (*regularization, *max_iterations);
        }
        let wls = wls::Wls::new(wv, u_ref.map(|u| 1.0 / u), eps.max(1e-12), iters);
        let full_rank = thrusters.n_controlled();
        let mut a = Allocation {
            config,
            estimate: FaultEstimate::healthy(),
            capacity,
            b_eff: controlled_rows(&b, &ctrl),
            pinv_eff: thrusters.b_pinv,
            tau_stuck: SVector::zeros(),
            wls,
            built_for: SVector::repeat(f64::NAN),
            excitation: SVector::zeros(),
            load: SVector::zeros(),
            load_rate: 1.0,
            null_proj: SMatrix::zeros(),
            dt: 1.0,
            step: 0,
            sigma: 0.0,
            lost_mask: 0,
            rank: full_rank,
            active: ctrl,
            restoring: [false; N],
            thrusters,
        };
        a.refresh();
        Ok(a)
    }

    /// Add a probing signal of up to `fraction` × each thruster's limit to every allocation:
    /// a sum of sinusoids at distinct low frequencies ([`PROBE_F0`] + i [`PROBE_DF`] Hz for
    /// thruster i, slow enough to use a small part of the thrusters' rate limits) projected
    /// onto the null space of the healthy thrusters' B_eff, so that it produces no wrench while
    /// every thruster is as believed, and excites the fault estimator. Thruster i's sinusoid
    /// tops up its load: its amplitude is the full one less the low-pass
    /// ([`PROBE_LOAD_WINDOW`]) of its demanded thrust |u*ᵢ|, and 0 once the load exceeds it. A
    /// loaded thruster's loss is seen in its own thrust; a lightly loaded one's is not, without
    /// the probe. Ignored by `paper`. `dt` is the control interval (s).
    pub fn set_excitation(&mut self, fraction: f64, dt: f64) {
        let lim = &self.thrusters.limits;
        self.excitation = SVector::from_fn(|j, _| fraction * lim.u_min[j].abs().min(lim.u_max[j]));
        self.dt = dt;
        self.load_rate = (dt / PROBE_LOAD_WINDOW).min(1.0);
        self.built_for = SVector::repeat(f64::NAN);
        self.refresh();
    }

    /// Which DOFs the plant's restoring moment holds by itself (for a 6-DOF vehicle: roll
    /// and pitch when the centre of gravity is below the centre of buoyancy): on a rank loss
    /// they are given up before position and heading ([`RANK_LOSS_PREFERENCE`]).
    pub fn set_restoring(&mut self, restoring: [bool; N]) {
        self.restoring = restoring;
    }

    /// [`RANK_LOSS_PREFERENCE`] with the restoring-held angles moved last.
    fn keep_order(&self) -> [usize; 6] {
        let mut order = RANK_LOSS_PREFERENCE;
        if N == 6 {
            let held = |i: &usize| self.restoring[*i];
            let (first, last): (Vec<usize>, Vec<usize>) =
                RANK_LOSS_PREFERENCE.iter().partition(|i| !held(i));
            for (k, i) in first.iter().chain(last.iter()).enumerate() {
                order[k] = *i;
            }
        }
        order
    }

    /// The probing signal at the current step (N).
    fn probe(&self) -> SVector<f64, M> {
        let t = self.step as f64 * self.dt;
        let s = SVector::<f64, M>::from_fn(|j, _| {
            let f = PROBE_F0 + PROBE_DF * j as f64;
            let a = (self.excitation[j] - self.load[j]).max(0.0);
            a * (std::f64::consts::TAU * f * t).sin()
        });
        self.null_proj * s
    }

    /// The rank of B_eff on the controlled DOFs, the thrusters believed to work (≤
    /// [`Allocation::full_rank`]): below it, some combination of the controlled DOFs can no
    /// longer be actuated (what the allocator was told; the paper's allocator is never told
    /// of a fault).
    #[inline]
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The DOFs the allocator serves now (the law acts on these only): the controlled DOFs,
    /// fewer after a rank loss ([`RANK_LOSS_PREFERENCE`]). Updated when the believed lost set
    /// changes, at the allocation after the fault estimate that changed it.
    #[inline]
    pub fn active(&self) -> &[bool; N] {
        &self.active
    }

    /// The rank with every thruster working: the number of controlled DOFs (N unless the
    /// vehicle is under-actuated).
    #[inline]
    pub fn full_rank(&self) -> usize {
        self.thrusters.n_controlled()
    }

    /// The thrusters believed lost (bit j: thruster j; stuck ones included, their column is out
    /// of B_eff), as of the last allocation: the set [`Allocation::rank`] is computed for.
    #[inline]
    pub fn lost_mask(&self) -> u64 {
        self.lost_mask
    }

    /// Thrust capacity per DOF of the thrusters believed to work ([`Allocation::capacity`]
    /// without the [`Allocation::lost_mask`] ones) (N, N·m), as the guidance's derived limits
    /// and the estimator's normalisation use it: a passive DOF of an under-actuated vehicle
    /// takes the largest controlled capacity (its own, possibly 0, would bound the guidance
    /// of every DOF through the weakest translational one, and its reference is not tracked).
    pub fn believed_capacity(&self) -> SVector<f64, N> {
        let c = capacity_without(&self.thrusters, self.lost_mask);
        let ctrl = &self.thrusters.controlled;
        if !self.thrusters.is_underactuated() {
            return c;
        }
        let top = (0..N)
            .filter(|i| ctrl[*i])
            .map(|i| c[i])
            .fold(0.0, f64::max);
        SVector::from_fn(|i, _| if ctrl[i] { c[i] } else { top })
    }

    /// True for the paper's allocator (B⁺ with Eq. 22/24).
    #[inline]
    pub fn is_paper(&self) -> bool {
        matches!(self.config, AllocationConfig::Paper)
    }

    /// Rebuild B_eff, the weighted pseudo-inverse and τ_stuck from the estimate when it moved.
    fn refresh(&mut self) {
        let est = &self.estimate;
        let eff = SVector::<f64, M>::from_fn(|j, _| {
            let e = est.effectiveness[j];
            if est.stuck[j] || e < LOST_EFFECTIVENESS {
                0.0
            } else {
                e.min(1.0)
            }
        });
        let ctrl = self.thrusters.controlled;
        let b = &self.thrusters.b;
        self.tau_stuck = SVector::zeros();
        for j in 0..M {
            if est.stuck[j] {
                self.tau_stuck += b.column(j) * est.stuck_thrust[j];
            }
        }
        // the rank changes only when a thruster is declared lost or back: an SVD then only
        let mask = (0..M.min(64)).fold(0u64, |m, j| m | (u64::from(eff[j] == 0.0) << j));
        if mask != self.lost_mask {
            self.lost_mask = mask;
            let working = SMatrix::<f64, N, M>::from_fn(|i, j| {
                if eff[j] == 0.0 || !ctrl[i] {
                    0.0
                } else {
                    b[(i, j)]
                }
            });
            self.rank = if mask == 0 {
                self.thrusters.n_controlled()
            } else {
                rank_of(&working)
            };
            self.active = if self.rank < self.thrusters.n_controlled() && N == 6 {
                use crate::actuation::thrusters::{drop_dragging_dofs, spanned_dofs_in_order};
                let order = self.keep_order();
                let kept = spanned_dofs_in_order(&working, &order, &ctrl);
                drop_dragging_dofs(&working, kept, &ctrl, &order, &self.restoring)
            } else {
                ctrl
            };
            // the rows served changed: rebuild B_eff whatever the effectiveness did
            self.built_for = SVector::repeat(f64::NAN);
        }
        let ctrl = self.active;
        // the largest |change|, as nalgebra's `abs().max()` folds it (f64::max from the first
        // component), without the temporary vector
        let d = |j: usize| (eff[j] - self.built_for[j]).abs();
        if (1..M).fold(d(0), |m, j| m.max(d(j))) <= 1e-3 {
            return;
        }
        self.built_for = eff;
        // (the passive DOFs' rows are zero: the allocator neither serves nor counts them)
        self.b_eff = SMatrix::from_fn(|i, j| if ctrl[i] { b[(i, j)] * eff[j] } else { 0.0 });
        // W B_effᵀ (B_eff W B_effᵀ + λI)⁻¹ with W = diag(ê): the weighted minimum-norm
        // inverse while B_eff has full rank. λ = RANK_RIDGE × the largest diagonal of
        // B_eff W B_effᵀ bounds the gain (≤ 1/(2√λ)) in directions the remaining thrusters can
        // barely act in: with λ = 1e-9 absolute, an unattainable demand became 1e6 N commands
        self.pinv_eff = wls::weighted_pinv(&self.b_eff, &eff, RANK_RIDGE);
        self.wls.set_b(&self.b_eff, &eff);
        if self.excitation.iter().any(|e| *e > 0.0) {
            let mut p = SMatrix::<f64, M, M>::identity() - self.pinv_eff * self.b_eff;
            for j in 0..M {
                if eff[j] == 0.0 {
                    p.row_mut(j).fill(0.0);
                }
            }
            self.null_proj = p;
        }
    }

    /// Allocate the demand `tau` (N, N·m) within the window [lo, hi] (N) of Eq. 22.
    pub fn allocate(
        &mut self,
        tau: &SVector<f64, N>,
        lo: &SVector<f64, M>,
        hi: &SVector<f64, M>,
    ) -> AllocationOutput<N, M> {
        let clip = |u: &SVector<f64, M>| u.zip_zip_map(lo, hi, |x, l, h| x.max(l).min(h));
        let probing = !self.is_paper() && self.excitation.iter().any(|e| *e > 0.0);
        let (u_star, mut u, iterations) = match self.config {
            AllocationConfig::Paper => {
                let u_star = self.thrusters.b_pinv * tau;
                (u_star, clip(&u_star), 0)
            }
            AllocationConfig::PseudoInverse => {
                self.refresh();
                let u_star = self.thrusters.b_pinv * (tau - self.tau_stuck);
                (u_star, clip(&u_star), 0)
            }
            AllocationConfig::Weighted => {
                self.refresh();
                let u_star = self.pinv_eff * (tau - self.tau_stuck);
                (u_star, clip(&u_star), 0)
            }
            AllocationConfig::Constrained { .. } => {
                self.refresh();
                let v = tau - self.tau_stuck;
                let u_star = self.pinv_eff * v;
                // the probe is the solver's desired thrust: it is followed where the window
                // leaves room, and the wrench is kept first
                let (u, it) = if probing {
                    self.wls.solve_toward(&v, &self.probe(), lo, hi)
                } else {
                    self.wls.solve(&v, lo, hi)
                };
                (u_star, u, it)
            }
        };
        if probing {
            if !matches!(self.config, AllocationConfig::Constrained { .. }) {
                // u = u* + σ p with the largest σ ∈ [0, 1] that keeps u* + σ p in the window
                // (each thruster's bounds give an interval of σ): p is in the null space of
                // B_eff, so the wrench is that of u*. Without such a σ (u* itself outside the
                // window), the previous σ, clipped. (Clipping u* + p instead turned the probe
                // into a wrench of up to 4 N a step, which the closed loop amplified.)
                let p = self.probe();
                let (mut a, mut b) = (0.0f64, 1.0f64);
                for j in 0..M {
                    let (l, h) = (lo[j] - u_star[j], hi[j] - u_star[j]);
                    if p[j].abs() < 1e-12 {
                        if l > 1e-9 || h < -1e-9 {
                            (a, b) = (1.0, 0.0);
                        }
                    } else {
                        let (x, y) = (l / p[j], h / p[j]);
                        a = a.max(x.min(y));
                        b = b.min(x.max(y));
                    }
                }
                if a <= b {
                    self.sigma = b;
                }
                u = clip(&(u_star + p * self.sigma));
            }
            self.load += (u_star.abs() - self.load) * self.load_rate;
            self.step += 1;
        }
        let delivered = if self.is_paper() {
            self.thrusters.b * u
        } else {
            self.b_eff * u + self.tau_stuck
        };
        let mut unattainable = tau - delivered;
        if self.active.iter().any(|a| !*a) {
            // a passive or given-up DOF's wrench is not demanded of the thrusters
            for i in 0..N {
                if !self.active[i] {
                    unattainable[i] = 0.0;
                }
            }
        }
        let degraded = (0..N).any(|i| unattainable[i].abs() > 1e-6 * self.capacity[i]);
        AllocationOutput {
            u,
            u_star,
            unattainable,
            degraded,
            iterations,
        }
    }
}

/// `b` with the rows of the passive DOFs (`controlled[i]` false) zeroed.
fn controlled_rows<const N: usize, const M: usize>(
    b: &SMatrix<f64, N, M>,
    controlled: &[bool; N],
) -> SMatrix<f64, N, M> {
    SMatrix::from_fn(|i, j| if controlled[i] { b[(i, j)] } else { 0.0 })
}

/// Thrust capacity per DOF, Σ_j |B_ij| max(|u_min,j|, u_max,j) over the thrusters not in
/// `lost` (bit j: thruster j) (N, N·m).
pub fn capacity_without<const N: usize, const M: usize>(
    thrusters: &ThrusterArray<N, M>,
    lost: u64,
) -> SVector<f64, N> {
    let (b, lim) = (&thrusters.b, &thrusters.limits);
    SVector::<f64, N>::from_fn(|i, _| {
        (0..M)
            .filter(|&j| j >= 64 || lost & (1u64 << j) == 0)
            .map(|j| b[(i, j)].abs() * lim.u_min[j].abs().max(lim.u_max[j]))
            .sum::<f64>()
    })
}

/// The numerical rank of `b`: singular values above 1e-10 × the largest (the tolerance of
/// [`ThrusterArray::new`]).
pub fn rank_of<const N: usize, const M: usize>(b: &SMatrix<f64, N, M>) -> usize {
    let bd = nalgebra::DMatrix::from_column_slice(N, M, b.as_slice());
    let sv = bd.svd(false, false).singular_values;
    let smax = sv.max().max(1e-300);
    sv.iter().filter(|s| **s > 1e-10 * smax).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuation::thrusters::{odin_b, ThrusterLimits};

    fn odin(cfg: AllocationConfig) -> Allocation<6, 8> {
        let arr =
            ThrusterArray::new(odin_b(), ThrusterLimits::symmetric(200.0, 100.0).unwrap()).unwrap();
        Allocation::new(cfg, arr).unwrap()
    }

    /// The null-space projector of a healthy B by hand: P = I − Bᵀ(BBᵀ + λI)⁻¹B with
    /// λ = 1e-7 max diag BBᵀ (the ridge of the weighted pseudo-inverse).
    fn null_projector(b: &SMatrix<f64, 6, 8>) -> SMatrix<f64, 8, 8> {
        let g = b * b.transpose();
        let lam = 1e-7 * g.diagonal().max();
        let pinv = b.transpose()
            * (g + SMatrix::<f64, 6, 6>::identity() * lam)
                .try_inverse()
                .unwrap();
        SMatrix::<f64, 8, 8>::identity() - pinv * b
    }

    /// The names used in scenarios and logs, and the constrained allocator's defaults
    /// (ε = 1e-9, 100 iterations) when a scenario leaves them out.
    #[test]
    fn names_and_defaults() {
        let names: Vec<&str> = [
            AllocationConfig::Paper,
            AllocationConfig::PseudoInverse,
            AllocationConfig::Weighted,
            AllocationConfig::constrained(),
        ]
        .iter()
        .map(|c| c.name())
        .collect();
        assert_eq!(
            names,
            ["paper", "pseudo_inverse", "weighted", "constrained"]
        );
        let c: AllocationConfig = serde_json::from_str(r#"{"kind": "constrained"}"#).unwrap();
        assert_eq!(
            c,
            AllocationConfig::Constrained {
                wrench_weights: vec![],
                regularization: 1e-9,
                max_iterations: 100
            }
        );
        assert_eq!(c, AllocationConfig::constrained());
        assert_eq!(AllocationConfig::default(), AllocationConfig::Paper);
        assert!(odin(AllocationConfig::Paper).is_paper());
        assert!(!odin(AllocationConfig::Weighted).is_paper());
    }

    #[test]
    fn every_allocator_delivers_an_attainable_wrench_exactly() {
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        for cfg in [
            AllocationConfig::Paper,
            AllocationConfig::PseudoInverse,
            AllocationConfig::Weighted,
            AllocationConfig::constrained(),
        ] {
            let name = cfg.name();
            let mut a = odin(cfg);
            let out = a.allocate(&tau, &lo, &hi);
            let got = a.thrusters.b * out.u;
            assert!(
                (got - tau).norm() < 1e-6 * tau.norm(),
                "{name}: {got} vs {tau}"
            );
            assert!(!out.degraded, "{name}");
        }
    }

    #[test]
    fn lost_thruster_is_not_used_and_the_wrench_still_delivered() {
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        for cfg in [AllocationConfig::Weighted, AllocationConfig::constrained()] {
            let name = cfg.name();
            let mut a = odin(cfg);
            a.estimate.effectiveness[2] = 0.0;
            let out = a.allocate(&tau, &lo, &hi);
            assert!(out.u[2].abs() < 1e-6, "{name}: {}", out.u[2]);
            let mut b = a.thrusters.b;
            b.column_mut(2).fill(0.0);
            assert!((b * out.u - tau).norm() < 1e-5 * tau.norm(), "{name}");
        }
    }

    #[test]
    fn stuck_thrust_is_a_known_wrench() {
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let mut a = odin(AllocationConfig::constrained());
        a.estimate.stuck[5] = true;
        a.estimate.stuck_thrust[5] = 50.0;
        let out = a.allocate(&tau, &lo, &hi);
        let mut u = out.u;
        u[5] = 50.0;
        assert!((a.thrusters.b * u - tau).norm() < 1e-5 * tau.norm());
    }

    /// The pseudo-inverse allocator subtracts the known wrench of a stuck thruster:
    /// u* = B⁺ (τ − b₅ u₅,stuck).
    #[test]
    fn pseudo_inverse_subtracts_the_stuck_wrench() {
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let mut a = odin(AllocationConfig::PseudoInverse);
        a.estimate.stuck[5] = true;
        a.estimate.stuck_thrust[5] = 50.0;
        let out = a.allocate(&tau, &lo, &hi);
        let b = a.thrusters.b;
        let b_pinv = b.transpose() * (b * b.transpose()).try_inverse().unwrap();
        let expected = b_pinv * (tau - b.column(5) * 50.0);
        assert!((out.u_star - expected).norm() < 1e-9 * expected.norm());
        assert!((out.u - expected).norm() < 1e-9 * expected.norm());
        // the weighted allocator too, with the stuck thruster's column removed: the healthy
        // seven deliver τ − b₅ · 50 N (ODIN keeps rank 6 without thruster 5)
        let mut w = odin(AllocationConfig::Weighted);
        w.estimate.stuck[5] = true;
        w.estimate.stuck_thrust[5] = 50.0;
        let out = w.allocate(&tau, &lo, &hi);
        assert_eq!(out.u[5], 0.0);
        let mut u = out.u;
        u[5] = 50.0;
        assert!(
            (b * u - tau).norm() < 1e-5 * tau.norm(),
            "{:?}",
            b * u - tau
        );
        assert!(!out.degraded && out.unattainable.norm() < 1e-5 * tau.norm());
    }

    /// A thruster counts as lost below an effectiveness of 0.2 (`LOST_EFFECTIVENESS`), not at it.
    #[test]
    fn lost_below_the_effectiveness_threshold() {
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        for (e, lost) in [(0.2, false), (0.199, true)] {
            let mut a = odin(AllocationConfig::Weighted);
            a.estimate.effectiveness[3] = e;
            let out = a.allocate(&tau, &lo, &hi);
            assert_eq!(out.u[3] == 0.0, lost, "effectiveness {e}: {:?}", out.u);
        }
    }

    /// B_eff and the weighted pseudo-inverse are rebuilt when an effectiveness moves by more
    /// than 1e-3, and only then: thruster 3's estimate at 1 − 1.05e-3 changes the answer, at
    /// 1 − 0.95e-3 the healthy matrices are kept (the same answer to the last bit).
    #[test]
    fn the_allocator_is_rebuilt_when_the_estimate_moves_by_a_thousandth() {
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let healthy = odin(AllocationConfig::Weighted)
            .allocate(&tau, &lo, &hi)
            .u_star;
        for (moved, rebuilt) in [(1.05e-3, true), (0.95e-3, false)] {
            let mut a = odin(AllocationConfig::Weighted);
            a.estimate.effectiveness[3] = 1.0 - moved;
            let u = a.allocate(&tau, &lo, &hi).u_star;
            if rebuilt {
                assert!((u - healthy).norm() > 1e-6, "{moved}: not rebuilt");
            } else {
                assert_eq!(u, healthy, "{moved}: rebuilt");
            }
        }
    }

    /// The probing signal, by hand: s_j = a_j sin(2π (0.07 + 0.029 j) t + 1.3 j) with
    /// a_j = fraction · min(|u_min,j|, u_max,j), t = k T at the k-th allocation, projected onto
    /// the null space of B (healthy: P = I − Bᵀ(BBᵀ + λI)⁻¹B, λ = 1e-7 max diag BBᵀ): the
    /// commands change, the wrench does not. The paper's allocator ignores it.
    #[test]
    fn probing_signal_is_the_projected_sum_of_sinusoids() {
        let lim = ThrusterLimits::new(
            SVector::repeat(-150.0),
            SVector::repeat(200.0),
            SVector::repeat(-100.0),
            SVector::repeat(100.0),
        )
        .unwrap();
        let arr = ThrusterArray::new(odin_b(), lim).unwrap();
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-1e3), SVector::repeat(1e3));
        let b = arr.b;
        let proj = null_projector(&b);
        let mut plain = Allocation::new(AllocationConfig::Weighted, arr.clone()).unwrap();
        let mut a = Allocation::new(AllocationConfig::Weighted, arr.clone()).unwrap();
        a.set_excitation(0.1, 0.05);
        // each thruster's load: the low-pass (2 s, 0.05 s steps) of its demanded |u*ⱼ|
        let mut load = SVector::<f64, 8>::zeros();
        for k in 0..4 {
            // 0.25 + 0.05 j Hz from zero at t = 0, amplitude 15 N (10 % of the smaller
            // limit) less the load (a wide window: the whole probe is added)
            let t = k as f64 * 0.05;
            let s = SVector::<f64, 8>::from_fn(|j, _| {
                let f = 0.25 + 0.05 * j as f64;
                (15.0 - load[j]).max(0.0) * (std::f64::consts::TAU * f * t).sin()
            });
            let out = a.allocate(&tau, &lo, &hi);
            let base = plain.allocate(&tau, &lo, &hi);
            load += (base.u_star.abs() - load) * (0.05 / 2.0);
            let probe = out.u - base.u;
            if k == 0 {
                assert!(probe.norm() < 1e-12, "the probe starts at zero: {probe:?}");
                continue;
            }
            assert!(
                (probe - proj * s).norm() < 1e-9,
                "k {k}: {probe:?} vs {:?}",
                proj * s
            );
            assert!(probe.norm() > 1.0);
            // no wrench, up to the ridge λ of the weighted pseudo-inverse
            let w = (b * probe).norm();
            assert!(w < 1e-5 * s.norm(), "the probe adds a wrench {w:e}");
            assert!(!out.degraded);
        }
        // the paper's allocator ignores the probe (at every step: the probe is 0 at t = 0)
        let mut p = Allocation::new(AllocationConfig::Paper, arr).unwrap();
        p.set_excitation(0.1, 0.05);
        let b_pinv = b.transpose() * (b * b.transpose()).try_inverse().unwrap();
        for _ in 0..5 {
            let out = p.allocate(&tau, &lo, &hi);
            assert!((out.u - b_pinv * tau).norm() < 1e-9);
        }
    }

    #[test]
    fn the_probe_tops_up_a_lightly_loaded_thruster_and_leaves_a_loaded_one() {
        // a demand that loads the horizontal thrusters (1-4) with about 35 N each and leaves
        // the vertical ones (5-8) idle: once the load has settled, the horizontal sinusoids
        // are gone (load ≥ 20 N, the full amplitude) and the vertical ones are whole
        let tau = SVector::<f64, 6>::from_column_slice(&[100.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let (lo, hi) = (SVector::repeat(-1e3), SVector::repeat(1e3));
        let mut plain = odin(AllocationConfig::Weighted);
        let mut a = odin(AllocationConfig::Weighted);
        a.set_excitation(0.1, 0.05);
        let b = a.thrusters.b;
        let ustar = plain.allocate(&tau, &lo, &hi).u_star;
        assert!(ustar.rows(0, 4).abs().min() > 30.0 && ustar.rows(4, 4).abs().max() < 1e-9);
        let proj = null_projector(&b);
        let mut largest = 0.0f64;
        for k in 0..2000 {
            let d = a.allocate(&tau, &lo, &hi).u - plain.allocate(&tau, &lo, &hi).u;
            if k < 1000 {
                continue; // the load settles (40 s against its 2 s time constant)
            }
            let t = k as f64 * 0.05;
            let s = SVector::<f64, 8>::from_fn(|j, _| {
                let f = 0.25 + 0.05 * j as f64;
                if j < 4 {
                    0.0
                } else {
                    20.0 * (std::f64::consts::TAU * f * t).sin()
                }
            });
            assert!(
                (d - proj * s).norm() < 1e-6,
                "k {k}: {d:?} vs {:?}",
                proj * s
            );
            largest = largest.max(d.rows(4, 4).norm());
        }
        assert!(
            largest > 5.0,
            "the idle thrusters are not probed: {largest}"
        );
    }

    #[test]
    fn a_thruster_the_probe_cannot_move_decides_whether_the_probe_is_used() {
        // pseudo-inverse: u* = B⁺τ still uses thruster 2, which the probe leaves alone once
        // it is believed lost. Inside its window the probe is added (no wrench); outside it
        // no share of the probe helps, so none is used and u is u* clipped.
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        for inside in [true, false] {
            let mut plain = odin(AllocationConfig::PseudoInverse);
            let mut a = odin(AllocationConfig::PseudoInverse);
            a.set_excitation(0.1, 0.05);
            for al in [&mut plain, &mut a] {
                al.estimate.effectiveness[2] = 0.0;
            }
            let (mut lo, mut hi) = (SVector::repeat(-1e3), SVector::repeat(1e3));
            if !inside {
                (lo[2], hi[2]) = (-500.0, -500.0);
            }
            let mut largest = 0.0f64;
            for _ in 0..20 {
                let (o, q) = (a.allocate(&tau, &lo, &hi), plain.allocate(&tau, &lo, &hi));
                let d = o.u - q.u;
                assert!(
                    (a.thrusters.b * d).norm() < 1e-4,
                    "inside {inside}: a wrench"
                );
                largest = largest.max(d.norm());
            }
            if inside {
                assert!(largest > 1.0, "the probe is not used: {largest}");
            } else {
                assert!(largest < 1e-12, "the probe is used: {largest}");
            }
        }
    }

    #[test]
    fn the_probe_follows_the_estimate_and_leaves_a_lost_thruster_alone() {
        // the projector is rebuilt with B_eff: once thruster 2 is believed lost, the probe
        // neither commands it nor makes a wrench with the others
        let tau = SVector::<f64, 6>::from_column_slice(&[30.0, -20.0, 15.0, 2.0, -3.0, 8.0]);
        let (lo, hi) = (SVector::repeat(-1e3), SVector::repeat(1e3));
        let mut plain = odin(AllocationConfig::Weighted);
        let mut a = odin(AllocationConfig::Weighted);
        a.set_excitation(0.1, 0.05);
        plain.allocate(&tau, &lo, &hi);
        a.allocate(&tau, &lo, &hi);
        for al in [&mut plain, &mut a] {
            al.estimate.effectiveness[2] = 0.0;
        }
        let mut b_eff = a.thrusters.b;
        b_eff.column_mut(2).fill(0.0);
        let mut largest = 0.0f64;
        for _ in 0..20 {
            let probe = a.allocate(&tau, &lo, &hi).u - plain.allocate(&tau, &lo, &hi).u;
            assert!(
                probe[2].abs() < 1e-12,
                "the lost thruster is probed: {probe:?}"
            );
            assert!((b_eff * probe).norm() < 1e-4, "a wrench: {}", b_eff * probe);
            largest = largest.max(probe.norm());
        }
        assert!(largest > 1.0, "no probe: {largest}");
    }

    #[test]
    fn unattainable_demand_is_flagged_and_limits_hold() {
        let tau = SVector::<f64, 6>::from_column_slice(&[2000.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let mut a = odin(AllocationConfig::constrained());
        let out = a.allocate(&tau, &lo, &hi);
        assert!(out.degraded);
        assert!(out
            .u
            .iter()
            .all(|u| (-200.0 - 1e-9..=200.0 + 1e-9).contains(u)));
        // the best surge ODIN can do: four horizontal thrusters at ±200 N, 4·200·sin45°
        let got = a.thrusters.b * out.u;
        assert!(
            (got[0] - 800.0 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-3,
            "{got}"
        );
        assert!((out.unattainable[0] - (2000.0 - got[0])).abs() < 1e-9);
    }

    #[test]
    fn a_rank_deficient_estimate_gives_up_a_dof_with_bounded_commands() {
        // two horizontal thrusters believed lost (0 and 1): surge, sway and yaw from the two
        // left, the rank of B_eff drops to 5. The allocator gives up the DOF it can no longer
        // serve: ODIN's roll and pitch are held by its restoring moment, so they are kept last;
        // of yaw, heave, surge, sway the greedy choice keeps yaw and heave, drops surge (the two
        // thrusters left make surge and yaw in a fixed proportion) and keeps sway. u* is then the minimum-norm answer on the five rows kept, B_S⁺ τ_S (the ridge of
        // the weighted pseudo-inverse only bounds the gain near a lost direction: with an
        // absolute ridge of 1e-9 a demand out of reach gave 1e6 N commands), and the given-up
        // row is neither served nor counted unattainable
        let tau = SVector::<f64, 6>::from_column_slice(&[300.0, -200.0, 15.0, 2.0, -3.0, 80.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let mut b_eff = odin_b();
        b_eff.column_mut(0).fill(0.0);
        b_eff.column_mut(1).fill(0.0);
        assert_eq!(b_eff.svd(true, true).rank(1e-9), 5);
        let kept = [false, true, true, true, true, true];
        let mut b_s = b_eff;
        b_s.row_mut(0).fill(0.0);
        let want = b_s.pseudo_inverse(1e-9).unwrap() * tau;
        for cfg in [AllocationConfig::Weighted, AllocationConfig::constrained()] {
            let name = cfg.name();
            let mut a = odin(cfg);
            a.set_restoring([false, false, false, true, true, false]);
            a.estimate.effectiveness[0] = 0.0;
            a.estimate.effectiveness[1] = 0.0;
            let out = a.allocate(&tau, &lo, &hi);
            assert_eq!(a.active(), &kept, "{name}");
            assert!(
                (out.u_star - want).norm() < 1e-6 * want.norm(),
                "{name}: {} vs {want}",
                out.u_star
            );
            assert!(out.u.iter().all(|u| (-200.0..=200.0).contains(u)), "{name}");
            assert!(out.u[0] == 0.0 && out.u[1] == 0.0, "{name}: {}", out.u);
            assert_eq!(out.unattainable[0], 0.0, "{name}");
            assert_eq!(a.rank(), 5, "{name}");
        }
        // without restoring moments the angles are kept first: the same five here (roll and
        // pitch come from the vertical thrusters), chosen in another order
        let mut b = odin(AllocationConfig::constrained());
        b.estimate.effectiveness[0] = 0.0;
        b.estimate.effectiveness[1] = 0.0;
        b.allocate(&tau, &lo, &hi);
        assert_eq!(b.active(), &kept);
        // the healthy set again: every DOF served
        let mut a = odin(AllocationConfig::constrained());
        a.estimate.effectiveness[0] = 0.0;
        a.estimate.effectiveness[1] = 0.0;
        a.allocate(&tau, &lo, &hi);
        a.estimate.effectiveness[0] = 1.0;
        a.estimate.effectiveness[1] = 1.0;
        a.allocate(&tau, &lo, &hi);
        assert_eq!((a.active(), a.rank()), (&[true; 6], 6));
    }

    #[test]
    fn a_diagonal_pair_lost_gives_up_surge_and_sway_together() {
        // thrusters 1 and 3 lost: 0 and 2 are left, and they push surge and sway in a fixed
        // proportion (X = Y) and yaw apart. The span keeps yaw and heave, then surge, and
        // gives up sway; serving surge would push the given-up sway as hard (c = 1 ≥
        // DRAG_SHARE), so surge is given up too. The attitude and heave stay.
        let tau = SVector::<f64, 6>::from_column_slice(&[150.0, 10.0, 15.0, 2.0, -3.0, 20.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        for (lost, kept) in [
            ([1, 3], [false, false, true, true, true, true]),
            ([0, 2], [false, false, true, true, true, true]),
            // an adjacent pair (0 and 1): surge goes with yaw; yaw is attitude and is kept
            // although serving it drags surge, and sway drags nothing
            ([0, 1], [false, true, true, true, true, true]),
        ] {
            let mut a = odin(AllocationConfig::constrained());
            a.set_restoring([false, false, false, true, true, false]);
            for j in lost {
                a.estimate.effectiveness[j] = 0.0;
            }
            let out = a.allocate(&tau, &lo, &hi);
            assert_eq!(a.active(), &kept, "lost {lost:?}");
            assert_eq!(a.rank(), 5, "lost {lost:?}");
            for (i, k) in kept.iter().enumerate() {
                if !k {
                    assert_eq!(out.unattainable[i], 0.0, "lost {lost:?}, DOF {i}");
                }
            }
            // neither surge nor sway is pushed for the diagonal pairs: the two thrusters left
            // only turn the vehicle (X = a (u0 - u2) = 0 for 1 and 3 lost)
            if !kept[0] && !kept[1] {
                let x = (a.thrusters.b * out.u)[0];
                assert!(x.abs() < 1e-6, "lost {lost:?}: X = {x}");
            }
        }
    }

    #[test]
    fn the_rank_follows_the_believed_lost_set() {
        let mut a = odin(AllocationConfig::constrained());
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let tau = SVector::<f64, 6>::zeros();
        assert_eq!(a.rank(), 6);
        // one horizontal and one vertical thruster lost: ODIN keeps rank 6
        a.estimate.effectiveness[2] = 0.0;
        a.estimate.effectiveness[5] = 0.0;
        a.allocate(&tau, &lo, &hi);
        assert_eq!(a.rank(), 6);
        // below the effectiveness threshold counts as lost; just above it does not
        a.estimate.effectiveness[3] = LOST_EFFECTIVENESS * 0.99;
        a.allocate(&tau, &lo, &hi);
        assert_eq!(a.rank(), 5);
        a.estimate.effectiveness[3] = LOST_EFFECTIVENESS * 1.01;
        a.allocate(&tau, &lo, &hi);
        assert_eq!(a.rank(), 6);
        // three vertical thrusters lost: heave, roll and pitch from one, rank 4
        let mut a = odin(AllocationConfig::Weighted);
        for j in 4..7 {
            a.estimate.effectiveness[j] = 0.0;
        }
        a.allocate(&tau, &lo, &hi);
        assert_eq!(a.rank(), 4);
        // the paper's allocator is never told
        let mut p = odin(AllocationConfig::Paper);
        p.estimate.effectiveness[0] = 0.0;
        p.allocate(&tau, &lo, &hi);
        assert_eq!(p.rank(), 6);
        assert_eq!(rank_of(&odin_b()), 6);
    }

    #[test]
    fn the_probe_moves_the_thrusters_but_not_the_wrench_inside_the_rate_window() {
        // 60 s of steps at T = 0.01 s with ODIN's rate limit (100 N/s: 1 N per step): the
        // window is narrow, the probe (5 % of 200 N, 0.25–0.6 Hz) must fit in it or shrink.
        // Clipping u + probe to the window (the earlier form) turned the probe into a wrench
        // of up to 4 N in one step, and the closed loop amplified it.
        let tau = |k: usize| {
            let t = k as f64 * 0.01;
            SVector::<f64, 6>::from_column_slice(&[
                40.0 * (0.2 * t).sin(),
                -20.0 + 5.0 * (0.1 * t).cos(),
                15.0,
                1.0,
                -2.0,
                6.0 * (0.3 * t).sin(),
            ])
        };
        for cfg in [AllocationConfig::Weighted, AllocationConfig::constrained()] {
            let name = cfg.name();
            let mut plain = odin(cfg.clone());
            let mut probed = odin(cfg);
            probed.set_excitation(0.05, 0.01);
            let lim = ThrusterLimits::symmetric(200.0, 100.0).unwrap();
            let (mut up, mut uq) = (SVector::<f64, 8>::zeros(), SVector::<f64, 8>::zeros());
            let mut largest_difference = 0.0f64;
            for k in 0..6000 {
                let (lo, hi) = lim.window(&uq, 0.01);
                let out = probed.allocate(&tau(k), &lo, &hi);
                assert!(
                    (0..8).all(|i| out.u[i] >= lo[i] - 1e-9 && out.u[i] <= hi[i] + 1e-9),
                    "{name}: window"
                );
                uq = out.u;
                let (lo, hi) = lim.window(&up, 0.01);
                up = plain.allocate(&tau(k), &lo, &hi).u;
                if k > 300 {
                    // what the allocator without the probe misses, and no more
                    let b = &probed.thrusters.b;
                    let (eq, ep) = ((b * uq - tau(k)).norm(), (b * up - tau(k)).norm());
                    assert!(eq < ep + 1e-4, "{name} step {k}: wrench error {eq} vs {ep}");
                }
                largest_difference = largest_difference.max((uq - up).abs().max());
            }
            assert!(
                largest_difference > 5.0,
                "{name}: the probe moved the thrusters by {largest_difference} N only"
            );
        }
    }

    /// ODIN's thrust capacity per DOF by hand, Σ_j |B_ij| max(|u_min,j|, u_max,j), for
    /// limits [−100, 200] N: the larger bound counts.
    #[test]
    fn capacity_is_the_column_sum_of_the_larger_limit() {
        let lim = ThrusterLimits::new(
            SVector::repeat(-100.0),
            SVector::repeat(200.0),
            SVector::repeat(-100.0),
            SVector::repeat(100.0),
        )
        .unwrap();
        let a = Allocation::new(
            AllocationConfig::constrained(),
            ThrusterArray::new(odin_b(), lim).unwrap(),
        )
        .unwrap();
        let b = odin_b();
        for i in 0..6 {
            let want: f64 = (0..8).map(|j| b[(i, j)].abs() * 200.0).sum();
            assert!(
                (a.capacity[i] - want).abs() < 1e-9,
                "DOF {i}: {}",
                a.capacity[i]
            );
        }
        // surge: four horizontal thrusters at 45°, 4 · 200 · sin 45°
        assert!((a.capacity[0] - 800.0 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
    }

    /// The default W_v of the constrained allocator is diag(p_i / capacity_i) with p = 10 for
    /// roll, pitch and yaw and 1 for surge, sway and heave (`ATTITUDE_PRIORITY`): on a demand
    /// it cannot meet (surge 2000 N, yaw 60 N·m; ODIN's surge capacity is 566 N, and surge and
    /// yaw share the horizontal thrusters) its answer is the one with those weights written
    /// out, and it gives up surge to keep yaw: the yaw shortfall is far below the one with
    /// equal weights.
    #[test]
    fn attitude_is_weighted_ten_times_position_when_the_demand_is_unattainable() {
        let tau = SVector::<f64, 6>::from_column_slice(&[2000.0, 0.0, 0.0, 0.0, 0.0, 60.0]);
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let b = odin_b();
        let cap = SVector::<f64, 6>::from_fn(|i, _| (0..8).map(|j| b[(i, j)].abs() * 200.0).sum());
        let weighted = |p: [f64; 6]| AllocationConfig::Constrained {
            wrench_weights: (0..6).map(|i| p[i] / cap[i]).collect(),
            regularization: 1e-9,
            max_iterations: 100,
        };
        let default = odin(AllocationConfig::constrained()).allocate(&tau, &lo, &hi);
        let by_hand = odin(weighted([1.0, 1.0, 1.0, 10.0, 10.0, 10.0])).allocate(&tau, &lo, &hi);
        let equal = odin(weighted([1.0; 6])).allocate(&tau, &lo, &hi);
        assert!(default.degraded && equal.degraded);
        assert!(
            (default.u - by_hand.u).norm() < 1e-9,
            "the default weights are not 10:1\n{}\n{}",
            default.u,
            by_hand.u
        );
        // the priority matters here: 9:1 and 11:1 give other answers
        for p in [9.0, 11.0] {
            let other = odin(weighted([1.0, 1.0, 1.0, p, p, p])).allocate(&tau, &lo, &hi);
            assert!((other.u - by_hand.u).norm() > 1e-3, "priority {p}");
        }
        let (yaw_default, yaw_equal) = (default.unattainable[5].abs(), equal.unattainable[5].abs());
        assert!(
            yaw_default < 0.25 * yaw_equal && yaw_equal > 50.0,
            "yaw shortfall {yaw_default} with priority, {yaw_equal} without"
        );
        // and surge is what is given up
        assert!(default.unattainable[0] > equal.unattainable[0]);
    }

    /// `degraded` is set when a component of the demand is out of reach by more than 1e-6 of
    /// its DOF's capacity, not below: surge beyond ODIN's 565.7 N (its capacity, four thrusters
    /// at 200 N and 45°) by 0.95e-6, 1.05e-6 of it, and by 0.01 N; every allocator.
    #[test]
    fn degraded_is_set_one_millionth_of_capacity_beyond_reach() {
        let (lo, hi) = (SVector::repeat(-200.0), SVector::repeat(200.0));
        let cap = 800.0 * std::f64::consts::FRAC_1_SQRT_2;
        for cfg in [
            AllocationConfig::Paper,
            AllocationConfig::PseudoInverse,
            AllocationConfig::Weighted,
            AllocationConfig::constrained(),
        ] {
            let name = cfg.name();
            for (beyond, degraded) in [
                (0.0, false),
                (0.95e-6 * cap, false),
                (1.05e-6 * cap, true),
                (0.01, true),
            ] {
                let mut a = odin(cfg.clone());
                let tau =
                    SVector::<f64, 6>::from_column_slice(&[cap + beyond, 0.0, 0.0, 0.0, 0.0, 0.0]);
                let out = a.allocate(&tau, &lo, &hi);
                // beyond reach the four horizontal thrusters are at 200 N and what is missing
                // is what lies beyond; at the capacity itself the weighted pseudo-inverse's
                // ridge (1e-7) and the regularisation leave a shortfall below 0.25e-6 of it
                let missing = out.unattainable[0];
                if beyond > 0.0 {
                    assert!(
                        (missing - beyond).abs() < 1e-9,
                        "{name} {beyond}: unattainable {}",
                        out.unattainable
                    );
                } else {
                    assert!((0.0..0.25e-6 * cap).contains(&missing), "{name}: {missing}");
                }
                assert!(out.unattainable.rows(1, 5).norm() < 1e-9, "{name}");
                assert_eq!(out.degraded, degraded, "{name}, {beyond} N beyond reach");
            }
        }
    }

    #[test]
    fn bad_settings_are_rejected() {
        let arr =
            ThrusterArray::new(odin_b(), ThrusterLimits::symmetric(200.0, 100.0).unwrap()).unwrap();
        let e = Allocation::new(
            AllocationConfig::Constrained {
                wrench_weights: vec![1.0; 3],
                regularization: 1e-9,
                max_iterations: 10,
            },
            arr,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("allocation.wrench_weights"), "{e}");
    }
}
