//! The paper's controller (§3–4): backstepping on the piecewise Lyapunov functions of Eq. 11 and
//! Eq. 16, adaptive bound estimation (Eq. 20), constraint transfer (Eq. 22) and the
//! desired-trajectory adjustment (Eq. 24). Generic over N DOF and M thrusters so that the same
//! code serves the 6-DOF ODIN and the 1-DOF Beaver 2 yaw model.
//!
//! Everything is computed in the body frame: J^T M̂_η = M̂ J^{-1} and
//! J^T [C_RBη η̇ + C_Aη η̇ + D_η η̇ + g_η + M̂_η a] = M̂ J^{-1}(a − J̇ ν) + Ĉ_RB(ν)ν + Ĉ_A(ν)ν + D̂(ν)ν + ĝ(η),
//! so no 6×6 inversion is done in the loop (M̂⁻¹ and B⁺ are computed once).

use super::{ControlOutput, Controller};
use crate::actuation::thrusters::ThrusterArray;
use crate::allocation::Allocation;
use crate::error::{check_non_negative, check_positive, check_vec, AuvError, Result};
use crate::guidance::reference::{Desired, PathEnvelope, ReferenceModel};
use crate::guidance::{soft_clamp, wrap_error, GuidanceConfig, ReferenceStart};
use crate::lyapunov::{p_all, sgn_eps, sgn_eps_and_derivative};
use crate::vehicle::Vehicle;
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// How the fault-compensation term u2 (Eq. 19c) and its adaptive law (Eq. 20d) are formed.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum FaultCompensation {
    /// Eq. 19c/20d as printed: ρ̂3 ⊙ sgn(z2) scaled by φ = ‖[·]‖, the norm of the whole
    /// earth-frame wrench, and ρ̂̇3 = Γ3 M̂_η⁻¹ (kP2 + P1) φ.
    Literal,
    /// The documented fix (docs/divergence.md). The wrench a loss of effectiveness removes is
    /// B K u, so per DOF it is bounded by L φ_i with φ_i = Σ_j |B_ij| |u_j(t−T)| (body frame,
    /// the units of DOF i, bounded by the thruster limits, so it cannot grow with α̇), mapped
    /// to the earth frame by |J^{-T}|. The direction sgn_ε2(z2) (slope π²/(4ε2) at z2 = 0)
    /// is replaced by ψ(z2) = sign(z2) tanh(max(0, |z2| − ε2)/σ): zero inside ε2, saturated
    /// before ε2 + 2σ: u2 = −B⁺ J^T (ρ̂3 ⊙ φ_η ⊙ ψ(z2)). Adaptive law with a dead zone of
    /// ε2 + σ/2 (so that ρ̂3 stops growing once the compensation holds z2 inside ε2 + σ/2, where
    /// Eq. 15's margin σ still brings z1 into ε1) and a bounded drive:
    /// ρ̂̇3_i = Γ3_i tanh(max(0, |z2_i| − ε2_i − σ_i/2)/σ_i) φ_η,i (M̂_η⁻¹)_ii − σ3 ρ̂3_i,
    /// projected onto [0, ρ3_max] (ρ3 = L/(1−L); 1 allows L ≤ 0.5).
    #[default]
    AppliedBound,
    /// No fault compensation (u2 = 0, Γ3 unused).
    Off,
}

fn default_adjust() -> bool {
    true
}
fn default_rho3_max() -> f64 {
    1.0
}
fn default_rho3_leak() -> f64 {
    0.0
}

/// Settings of the backstepping controller (vectors per DOF; the paper's ODIN values in
/// [`BacksteppingSettings::odin`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BacksteppingSettings {
    /// ε1: the desired tracking-error region of z1 (m, rad), Eq. 11.
    pub eps1: Vec<f64>,
    /// ε2: the region of z2 (m/s, rad/s), Eq. 16.
    pub eps2: Vec<f64>,
    /// g1 (c1 for Beaver 2), Eq. 15.
    pub g1: f64,
    /// g2 (c2), Eq. 19a.
    pub g2: f64,
    /// k, the exponential rate of P (Eq. 3).
    pub k: f64,
    /// σ (m/s, rad/s), Eq. 15.
    pub sigma: Vec<f64>,
    /// ω_n (rad/s) of the reference model (Eq. 9).
    pub omega_n: f64,
    /// ξ of the reference model.
    pub xi: f64,
    /// Diagonals of Γ0..Γ3 (Eq. 20).
    pub gamma: [Vec<f64>; 4],
    /// The desired-trajectory adjustment of Eq. 24.
    #[serde(default = "default_adjust")]
    pub adjust: bool,
    /// Form of u2 and Eq. 20d.
    #[serde(default)]
    pub fault_compensation: FaultCompensation,
    /// Upper bound of ρ̂3 for [`FaultCompensation::AppliedBound`] (ρ3 = L/(1−L); 1 allows L ≤ 0.5).
    #[serde(default = "default_rho3_max")]
    pub rho3_max: f64,
    /// Leakage σ3 (1/s) of ρ̂3 for [`FaultCompensation::AppliedBound`].
    #[serde(default = "default_rho3_leak")]
    pub rho3_leak: f64,
}

impl BacksteppingSettings {
    /// The paper's ODIN gains (§5.1, with the ε1 entry lost in print restored; docs/model.md).
    pub fn odin() -> Self {
        let g = vec![0.5, 0.5, 0.5, 0.05, 0.05, 0.05];
        BacksteppingSettings {
            eps1: vec![0.3, 0.3, 0.3, 0.15, 0.15, 0.15],
            eps2: vec![0.5, 0.5, 0.5, 0.25, 0.25, 0.25],
            g1: 2.0,
            g2: 5.0,
            k: 1.0,
            sigma: vec![0.1; 6],
            omega_n: 3.0,
            xi: 0.7,
            gamma: [g.clone(), g.clone(), g.clone(), g],
            adjust: true,
            fault_compensation: FaultCompensation::default(),
            rho3_max: 1.0,
            rho3_leak: 0.0,
        }
    }

    /// The paper's Beaver 2 gains (§5.2).
    pub fn beaver2() -> Self {
        BacksteppingSettings {
            eps1: vec![0.1],
            eps2: vec![0.3],
            g1: 2.0,
            g2: 5.0,
            k: 1.0,
            sigma: vec![0.1],
            omega_n: 3.0,
            xi: 0.7,
            gamma: [vec![0.001], vec![0.001], vec![0.001], vec![0.005]],
            adjust: true,
            fault_compensation: FaultCompensation::default(),
            rho3_max: 1.0,
            rho3_leak: 0.0,
        }
    }

    /// Validate for `n` DOF: ε > 0, σ ≥ 0, gains > 0, Γ ≥ 0.
    pub fn validate(&self, n: usize) -> Result<()> {
        check_vec("controller.eps1", &self.eps1, n)?;
        check_vec("controller.eps2", &self.eps2, n)?;
        check_vec("controller.sigma", &self.sigma, n)?;
        for i in 0..n {
            check_positive(&format!("controller.eps1[{i}]"), self.eps1[i])?;
            check_positive(&format!("controller.eps2[{i}]"), self.eps2[i])?;
            check_non_negative(&format!("controller.sigma[{i}]"), self.sigma[i])?;
        }
        check_positive("controller.g1", self.g1)?;
        check_positive("controller.g2", self.g2)?;
        check_positive("controller.k", self.k)?;
        check_positive("controller.omega_n", self.omega_n)?;
        check_positive("controller.xi", self.xi)?;
        for (j, g) in self.gamma.iter().enumerate() {
            check_vec(&format!("controller.gamma[{j}]"), g, n)?;
            for (i, x) in g.iter().enumerate() {
                check_non_negative(&format!("controller.gamma[{j}][{i}]"), *x)?;
            }
        }
        check_positive("controller.rho3_max", self.rho3_max)?;
        check_non_negative("controller.rho3_leak", self.rho3_leak)?;
        if self.k * self.eps1.iter().cloned().fold(0.0, f64::max) > 50.0 {
            return Err(AuvError::invalid(
                "controller.k",
                self.k,
                "k * eps1 <= 50 (exp(k(|z|-eps)) overflows otherwise)",
            ));
        }
        Ok(())
    }
}

/// The backstepping adaptive region-tracking fault-tolerant controller.
#[derive(Clone, Debug)]
pub struct Backstepping<const N: usize, const M: usize, V: Vehicle<N>> {
    pub nominal: V,
    pub thrusters: ThrusterArray<N, M>,
    pub dt: f64,
    eps1: SVector<f64, N>,
    eps2: SVector<f64, N>,
    sigma: SVector<f64, N>,
    gamma: [SVector<f64, N>; 4],
    pub settings: BacksteppingSettings,
    pub reference: ReferenceModel<N>,
    pub rho_hat: [SVector<f64, N>; 4],
    /// M̂⁻¹ B, computed once (Eq. 24).
    minv_b: SMatrix<f64, N, M>,
    /// |B| entrywise, computed once (φ of AppliedBound).
    b_abs: SMatrix<f64, N, M>,
    started: bool,
    /// Where η_R starts (guidance).
    start: ReferenceStart,
    /// z1, z2 through the tube's soft clamp (guidance).
    tube: bool,
}

/// A x for an N×N matrix A given by its entries `a(i, k)`. For N = 6, A must be block
/// diagonal with off-diagonal 3×3 blocks of zeros (J and J⁻¹ of Eq. 1, their transposes and
/// |·|), whose products are not formed: 18 multiplications and 12 additions instead of 36
/// and 30, the values of the dense product (whose extra terms are zeros) for finite x; a
/// non-finite entry of x stays in its own block.
#[inline(always)]
fn block_mul<const N: usize>(
    a: impl Fn(usize, usize) -> f64,
    x: &SVector<f64, N>,
) -> SVector<f64, N> {
    let mut y = SVector::<f64, N>::zeros();
    if N != 6 {
        for i in 0..N {
            let mut s = a(i, 0) * x[0];
            for k in 1..N {
                s += a(i, k) * x[k];
            }
            y[i] = s;
        }
        return y;
    }
    for i in 0..3 {
        y[i] = (a(i, 0) * x[0] + a(i, 1) * x[1]) + a(i, 2) * x[2];
    }
    for i in 3..6 {
        y[i] = (a(i, 3) * x[3] + a(i, 4) * x[4]) + a(i, 5) * x[5];
    }
    y
}

/// J x for J (or J⁻¹) of Eq. 1 ([`block_mul`]).
#[inline(always)]
fn jmul<const N: usize>(j: &SMatrix<f64, N, N>, x: &SVector<f64, N>) -> SVector<f64, N> {
    debug_assert!(is_block_diagonal(j));
    block_mul(|i, k| j[(i, k)], x)
}

/// Jᵀ x for J (or J⁻¹) of Eq. 1 ([`block_mul`]).
#[inline(always)]
fn jtmul<const N: usize>(j: &SMatrix<f64, N, N>, x: &SVector<f64, N>) -> SVector<f64, N> {
    debug_assert!(is_block_diagonal(j));
    block_mul(|i, k| j[(k, i)], x)
}

/// The diagonal of J A Jᵀ for J of Eq. 1 (block diagonal, [`block_mul`]) and a symmetric
/// or general A: (J A Jᵀ)_ii = J_i· A J_i·ᵀ with J_i· nonzero in its own block only, so for
/// N = 6 each entry takes A's diagonal 3×3 block of that row (9 + 3 multiplications per
/// entry instead of J A by columns and a dot product of full rows).
#[inline(always)]
fn j_a_jt_diag<const N: usize>(j: &SMatrix<f64, N, N>, a: &SMatrix<f64, N, N>) -> SVector<f64, N> {
    let mut d = SVector::<f64, N>::zeros();
    if N != 6 {
        let ja = j * a;
        for i in 0..N {
            d[i] = ja.row(i).dot(&j.row(i));
        }
        return d;
    }
    for i in 0..6 {
        let o = if i < 3 { 0 } else { 3 };
        let mut r = 0.0;
        for l in 0..3 {
            let al = (a[(o, o + l)] * j[(i, o)] + a[(o + 1, o + l)] * j[(i, o + 1)])
                + a[(o + 2, o + l)] * j[(i, o + 2)];
            r += j[(i, o + l)] * al;
        }
        d[i] = r;
    }
    d
}

/// tanh x, without the call for x = +0 (inside the dead zones, most DOFs at most steps):
/// tanh(+0) = +0, the same bits.
#[inline(always)]
fn tanh0(x: f64) -> f64 {
    if x.to_bits() == 0 {
        x
    } else {
        x.tanh()
    }
}

/// Whether the off-diagonal 3×3 blocks of a 6×6 matrix are +0 (any other size: true).
fn is_block_diagonal<const N: usize>(j: &SMatrix<f64, N, N>) -> bool {
    N != 6 || (0..3).all(|i| (3..6).all(|k| j[(i, k)].to_bits() == 0 && j[(k, i)].to_bits() == 0))
}

/// Per-step quantities the law is evaluated with (twice when Eq. 24 is on).
struct Terms<'a, const N: usize> {
    /// ψ(z2) of AppliedBound.
    psi: SVector<f64, N>,
    /// sgn_ε2(z2).
    s2: SVector<f64, N>,
    /// P1(z2).
    p1z2: SVector<f64, N>,
    /// Earth-frame bound of the wrench a thruster loss can remove (AppliedBound).
    phi_eta: SVector<f64, N>,
    /// J and J⁻¹ (borrowed: no copy of the two matrices per step).
    j: &'a SMatrix<f64, N, N>,
    j_inv: &'a SMatrix<f64, N, N>,
    j_dot_nu: SVector<f64, N>,
    /// Ĉ_RB(ν)ν + Ĉ_A(ν)ν + D̂(ν)ν + ĝ(η).
    n_hat: SVector<f64, N>,
    eta_dot_norm: f64,
}

/// Intermediate quantities of one evaluation of the law.
#[derive(Clone, Copy)]
struct Law<const N: usize, const M: usize> {
    /// B⁺ applied to each part, as the paper writes it (u0 + u1 + u2).
    u: SVector<f64, M>,
    /// The body wrench τ0 + τ1 + τ2 (for the other allocators).
    tau: SVector<f64, N>,
    phi: f64,
}

impl<const N: usize, const M: usize, V: Vehicle<N>> Backstepping<N, M, V> {
    /// Build from validated settings; `nominal` is the controller's model (M̂, Ĉ, D̂, ĝ).
    pub fn new(
        settings: BacksteppingSettings,
        nominal: V,
        thrusters: ThrusterArray<N, M>,
        dt: f64,
    ) -> Result<Self> {
        settings.validate(N)?;
        check_positive("dt", dt)?;
        let v = |x: &Vec<f64>| SVector::<f64, N>::from_column_slice(x);
        let minv_b = nominal.mass_inv() * thrusters.b;
        Ok(Backstepping {
            eps1: v(&settings.eps1),
            eps2: v(&settings.eps2),
            sigma: v(&settings.sigma),
            gamma: std::array::from_fn(|j| v(&settings.gamma[j])),
            reference: ReferenceModel::new(settings.omega_n, settings.xi, SVector::zeros()),
            rho_hat: [SVector::zeros(); 4],
            minv_b,
            b_abs: thrusters.b.abs(),
            started: false,
            start: ReferenceStart::Desired,
            tube: false,
            nominal,
            thrusters,
            dt,
            settings,
        })
    }

    /// Use the guidance `g` (reference form and limits, start, angle wrapping, tube);
    /// `capacity` is the thrust capacity per DOF (for the derived limits).
    pub fn with_guidance(
        mut self,
        g: &GuidanceConfig,
        capacity: &SVector<f64, N>,
        path: &PathEnvelope<N>,
    ) -> Self {
        self.reference.configure(g, &self.nominal, capacity, path);
        self.start = g.start;
        self.tube = g.tube;
        self
    }

    /// Reset the internal state (reference model at rest on `eta_d0`, ρ̂ = 0).
    pub fn reset(&mut self, eta_d0: &SVector<f64, N>) {
        self.reference.restart(*eta_d0, SVector::zeros());
        self.rho_hat = [SVector::zeros(); 4];
        self.started = true;
    }

    /// The parts of Eq. 19b–c that do not depend on α̇ (u1, u2 and their wrenches w1, w2),
    /// computed once per step: the law is evaluated twice when Eq. 24 is on.
    #[inline]
    fn law_bounds(&self, tm: &Terms<'_, N>) -> Bounds<N, M> {
        let (s2, j, j_inv, eta_dot_norm) = (&tm.s2, tm.j, tm.j_inv, tm.eta_dot_norm);
        let b_pinv = &self.thrusters.b_pinv;
        let m_hat = self.nominal.mass();
        // Eq. 19b: −B⁺ J^T M̂_η (ρ̂0 + ρ̂1‖η̇‖ + ρ̂2‖η̇‖²) ⊙ sgn(z2), J^T M̂_η = M̂ J⁻¹
        let r = &self.rho_hat;
        let bound =
            (r[0] + r[1] * eta_dot_norm + r[2] * (eta_dot_norm * eta_dot_norm)).component_mul(s2);
        let w1 = m_hat * jmul(j_inv, &bound);
        let u1 = -(b_pinv * w1);
        // Eq. 19c (Literal: scaled by φ of the α̇ it is evaluated with, in `law`)
        let (u2, w2) = match self.settings.fault_compensation {
            FaultCompensation::Literal => {
                let w = jtmul(j, &r[3].component_mul(s2));
                (-(b_pinv * w), w)
            }
            FaultCompensation::AppliedBound => {
                let w = jtmul(j, &r[3].component_mul(&tm.phi_eta).component_mul(&tm.psi));
                (-(b_pinv * w), w)
            }
            FaultCompensation::Off => (SVector::zeros(), SVector::zeros()),
        };
        Bounds { u1, w1, u2, w2 }
    }

    /// Eq. 19a–c for a given α̇ (through η̈_R): returns u = u0 + u1 + u2 and φ, with u1, u2 of
    /// [`Backstepping::law_bounds`].
    #[inline]
    fn law(&self, alpha_dot: &SVector<f64, N>, tm: &Terms<'_, N>, bd: &Bounds<N, M>) -> Law<N, M> {
        let (s2, j_inv) = (&tm.s2, tm.j_inv);
        let st = &self.settings;
        let b_pinv = &self.thrusters.b_pinv;
        let m_hat = self.nominal.mass();
        // a = α̇ − (g2 + 1) P1(z2) sgn(z2)
        let a = alpha_dot - tm.p1z2.component_mul(s2) * (st.g2 + 1.0);
        // τ_b = J^T [·] of Eq. 19a (body frame)
        let tau_b = m_hat * jmul(j_inv, &(a - tm.j_dot_nu)) + tm.n_hat;
        let w = jtmul(j_inv, &tau_b);
        let phi = w.norm();
        let u0 = b_pinv * tau_b;
        let (u2, w2) = match st.fault_compensation {
            FaultCompensation::Literal => (bd.u2 * phi, bd.w2 * phi),
            _ => (bd.u2, bd.w2),
        };
        Law {
            u: u0 + bd.u1 + u2,
            tau: tau_b - bd.w1 - w2,
            phi,
        }
    }
}

/// The α̇-independent parts of the law (Eq. 19b–c).
struct Bounds<const N: usize, const M: usize> {
    u1: SVector<f64, M>,
    w1: SVector<f64, N>,
    /// u2 and w2 (for Literal: before the factor φ).
    u2: SVector<f64, M>,
    w2: SVector<f64, N>,
}

impl<const N: usize, const M: usize, V: Vehicle<N>> Controller<N, M, V> for Backstepping<N, M, V> {
    fn step(
        &mut self,
        _t: f64,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
        desired: &Desired<N>,
        u_prev: &SVector<f64, M>,
        alloc: &mut Allocation<N, M>,
        out: &mut ControlOutput<N, M>,
    ) -> Result<()> {
        let eta_d = &desired.eta;
        self.reference.follow_believed_thrust(&self.nominal, alloc);
        let first = !self.started;
        if first {
            self.reset(eta_d);
        }
        let (j, j_inv, j_dot_nu, n_hat) = self.nominal.J_all_forces(eta, nu)?;
        if first && self.start == ReferenceStart::Measured {
            self.reference.restart(*eta, jmul(&j, nu));
        }
        let st = &self.settings;
        let (k, g1) = (st.k, st.g1);
        let eta_dot = jmul(&j, nu);
        let eta_dot_norm = eta_dot.norm();
        let eta_r = self.reference.eta_r;
        let eta_r_dot = self.reference.eta_r_dot;
        // Eq. 10
        let z1 = wrap_error(eta - eta_r, self.reference.wrap_angles);
        let z1_dot = eta_dot - eta_r_dot;
        // Eq. 15 and its derivative df/dz1 (elementwise)
        let mut f = SVector::<f64, N>::zeros();
        let mut fp = SVector::<f64, N>::zeros();
        for i in 0..N {
            // the tube (guidance): the law sees z1 through a soft clamp at 2ε1..3ε1
            let (zl, dz) = if self.tube {
                soft_clamp(z1[i], 2.0 * self.eps1[i], self.eps1[i])
            } else {
                (z1[i], 1.0)
            };
            let [p0, p1, p2, p3] = p_all(zl, self.eps1[i], k);
            let _ = p0;
            let (s1, s1p) = sgn_eps_and_derivative(zl, self.eps1[i]);
            let a = k * p3 + p2;
            let ap = (k * k * p3 + 2.0 * k * p2 + p1) * zl.signum();
            let c = self.eps2[i] + self.sigma[i];
            f[i] = -(g1 + 0.25) * a * s1 - c * s1;
            fp[i] = (-(g1 + 0.25) * (ap * s1 + a * s1p) - c * s1p) * dz;
        }
        let alpha = f + eta_r_dot;
        let z2 = eta_dot - alpha;
        // the tube for z2 (2ε2..3ε2); identity for the paper
        let z2l = if self.tube {
            SVector::<f64, N>::from_fn(|i, _| soft_clamp(z2[i], 2.0 * self.eps2[i], self.eps2[i]).0)
        } else {
            z2
        };
        let mut s2 = SVector::<f64, N>::zeros();
        let mut p1z2 = SVector::<f64, N>::zeros();
        let mut g = SVector::<f64, N>::zeros();
        for i in 0..N {
            let [_, p1, p2, _] = p_all(z2l[i], self.eps2[i], k);
            s2[i] = sgn_eps(z2l[i], self.eps2[i]);
            p1z2[i] = p1;
            g[i] = k * p2 + p1;
        }
        // AppliedBound: direction ψ(z2), adaptation drive with the ε2 + σ/2 dead zone, and the
        // per-DOF bound of the wrench a loss of effectiveness can remove
        let mut psi = SVector::<f64, N>::zeros();
        let mut g_adapt = SVector::<f64, N>::zeros();
        for i in 0..N {
            let d = z2l[i].abs() - self.eps2[i];
            let sig = self.sigma[i].max(1e-6);
            psi[i] = z2l[i].signum() * tanh0(d.max(0.0) / sig);
            g_adapt[i] = tanh0((d - 0.5 * sig).max(0.0) / sig);
        }
        let active = *alloc.active();
        if active.iter().any(|a| !*a) {
            // a passive DOF (under-actuated vehicle) or one given up after a rank loss: no
            // correction, no adaptation; the allocator drops its row of τ
            for i in 0..N {
                if !active[i] {
                    (f[i], fp[i], s2[i], p1z2[i], g[i], psi[i], g_adapt[i]) =
                        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
                }
            }
        }
        let phi_eta = if st.fault_compensation == FaultCompensation::AppliedBound {
            let b_abs = &self.b_abs;
            let u_abs = u_prev.abs();
            let phi_b = SVector::<f64, N>::from_fn(|i, _| {
                (0..M).map(|jj| b_abs[(i, jj)] * u_abs[jj]).sum()
            });
            // |J⁻ᵀ| φ_b
            block_mul(|i, k| j_inv[(k, i)].abs(), &phi_b)
        } else {
            SVector::zeros()
        };
        let terms = Terms {
            psi,
            s2,
            p1z2,
            phi_eta,
            j: &j,
            j_inv: &j_inv,
            j_dot_nu,
            n_hat,
            eta_dot_norm,
        };
        // Eq. 9 with the raw η_d, then α̇ = df/dt + η̈_R
        let eta_r_ddot = self.reference.accel_for(desired);
        let fz = fp.component_mul(&z1_dot);
        let bounds = self.law_bounds(&terms);
        let law_star = self.law(&(fz + eta_r_ddot), &terms, &bounds);
        let (lo, hi) = self.thrusters.limits.window(u_prev, self.dt);
        let mut alpha_dot = fz + eta_r_ddot;
        let wn2 = st.omega_n * st.omega_n;
        let (u_star, u_final, phi_final, eta_d_adj, unattainable, degraded) = if alloc.is_paper() {
            let u_star = law_star.u;
            // Eq. 22: the single constraint window from the previous applied thrust
            let u_clip = u_star.zip_zip_map(&lo, &hi, |x, l, h| x.max(l).min(h));
            let lost = self.thrusters.b * (u_star - u_clip);
            let degraded = lost.iter().any(|x| *x != 0.0);
            // without a clipped thruster (about 99 % of the paper's steps) the shift is zero and
            // the second evaluation would repeat the first: skipped (the same values; only the
            // sign of a zero sum can differ from adding the zero shift)
            let (law_final, eta_d_adj) = if st.adjust && u_clip != u_star {
                // Eq. 24: η'_d = η_d + (ω_n² J^T M̂_η)⁻¹ B u*(δ(u*) − 1) = η_d + J M̂⁻¹ B (clip(u*) − u*) / ω_n²
                let shift_acc = jmul(&j, &(self.minv_b * (u_clip - u_star)));
                let eta_d_adj = eta_d + shift_acc / wn2;
                alpha_dot += shift_acc;
                let law = self.law(&(fz + eta_r_ddot + shift_acc), &terms, &bounds);
                (law, eta_d_adj)
            } else {
                (law_star, *eta_d)
            };
            (
                u_star,
                law_final.u,
                law_final.phi,
                eta_d_adj,
                lost,
                degraded,
            )
        } else {
            // the shared allocator; Eq. 24 from the wrench it could not deliver (re-evaluating
            // the law with the shifted α̇ would demand exactly the delivered wrench)
            let al = alloc.allocate(&law_star.tau, &lo, &hi);
            let eta_d_adj = if st.adjust {
                let shift_acc = jmul(&j, &(self.nominal.mass_inv() * (-al.unattainable)));
                alpha_dot += shift_acc;
                eta_d + shift_acc / wn2
            } else {
                *eta_d
            };
            (
                al.u_star,
                al.u,
                law_star.phi,
                eta_d_adj,
                al.unattainable,
                al.degraded,
            )
        };
        // report what was used this step
        out.u_star = u_star;
        out.u = u_final;
        out.tau = law_star.tau;
        out.unattainable = unattainable;
        out.degraded = degraded;
        out.z1 = z1;
        out.z2 = z2;
        out.alpha = alpha;
        out.alpha_dot = alpha_dot;
        out.eta_r = eta_r;
        out.eta_d_adj = eta_d_adj;
        out.rho_hat = self.rho_hat;
        out.phi = phi_final;
        // Eq. 20a–d, explicit Euler over T. Beyond the paper (any allocator but the paper's):
        // no adaptation while the allocator could not deliver the demand, since an error that
        // comes from the thrusters' limits is not an uncertainty the bounds should grow for
        // (adaptive-law anti-windup)
        if !alloc.is_paper() && degraded {
            self.reference.step_for(
                &Desired {
                    eta: eta_d_adj,
                    ..*desired
                },
                self.dt,
            );
            return Ok(());
        }
        let dt = self.dt;
        let gm = &self.gamma;
        self.rho_hat[0] += gm[0].component_mul(&g) * dt;
        self.rho_hat[1] += gm[1].component_mul(&g) * (dt * eta_dot_norm);
        self.rho_hat[2] += gm[2].component_mul(&g) * (dt * eta_dot_norm * eta_dot_norm);
        match st.fault_compensation {
            FaultCompensation::Literal => {
                // Γ3 M̂_η⁻¹ (kP2 + P1) φ with M̂_η⁻¹ = J M̂⁻¹ J^T
                let minv_eta_g = jmul(&j, &(self.nominal.mass_inv() * jtmul(&j, &g)));
                self.rho_hat[3] += gm[3].component_mul(&minv_eta_g) * (dt * phi_final);
            }
            FaultCompensation::AppliedBound => {
                // only the diagonal of M̂_η⁻¹ = J M̂⁻¹ J^T is needed: (J M̂⁻¹ J^T)_ii = J_i· M̂⁻¹ J_i·^T
                let m_eta_inv = j_a_jt_diag(&j, self.nominal.mass_inv());
                for i in 0..N {
                    let drive = g_adapt[i] * phi_eta[i] * m_eta_inv[i];
                    let r = self.rho_hat[3][i]
                        + dt * (gm[3][i] * drive - st.rho3_leak * self.rho_hat[3][i]);
                    self.rho_hat[3][i] = r.clamp(0.0, st.rho3_max);
                }
            }
            FaultCompensation::Off => {}
        }
        // Eq. 9 driven by η'_d over one interval
        self.reference.step_for(
            &Desired {
                eta: eta_d_adj,
                ..*desired
            },
            dt,
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuation::thrusters::{beaver2_b, odin_b, ThrusterLimits};
    use crate::allocation::AllocationConfig;
    use crate::vehicle::{Fossen6, Yaw1};

    /// The law's block products of J and J⁻¹ ([`block_mul`]) give nalgebra's dense products,
    /// J x, Jᵀ x and |J⁻ᵀ| x, to rounding (1e-15 of the products' scale) for random attitudes
    /// and vectors and for the level attitude (exact zeros in J); an infinity or NaN in x
    /// reaches every row of its block; the diagonal of J M̂⁻¹ Jᵀ ([`j_a_jt_diag`]) is that of
    /// the dense product to rounding, for M̂⁻¹ and for a general (asymmetric) matrix. A
    /// product with a wrong index is off by far more.
    #[test]
    fn block_products_give_the_dense_products() {
        let v = Fossen6::odin();
        let mut rnd = crate::testing::xorshift(0x2545_f491_4f6c_dd1du64);
        let close = |a: &SVector<f64, 6>, b: &SVector<f64, 6>, scale: f64| {
            (0..6).all(|i| (a[i] - b[i]).abs() <= 1e-15 * scale)
        };
        for case in 0..2000 {
            let eta = if case % 10 == 0 {
                SVector::<f64, 6>::zeros()
            } else {
                SVector::<f64, 6>::from_fn(|i, _| {
                    if i < 3 {
                        rnd(-5.0, 5.0)
                    } else {
                        rnd(-1.2, 1.2)
                    }
                })
            };
            let nu = SVector::<f64, 6>::from_fn(|_, _| rnd(-1.0, 1.0));
            let (j, j_inv, _, _) = v.J_all_forces(&eta, &nu).unwrap();
            assert!(is_block_diagonal(&j) && is_block_diagonal(&j_inv));
            let x = SVector::<f64, 6>::from_fn(|_, _| rnd(-3.0, 3.0));
            for m in [&j, &j_inv] {
                let scale = m.abs().max() * x.amax();
                assert!(close(&jmul(m, &x), &(m * x), scale), "{case}: J x {x}");
                assert!(
                    close(&jtmul(m, &x), &(m.transpose() * x), scale),
                    "{case}: Jᵀ x {x}"
                );
                let abs_t = block_mul(|i, k| m[(k, i)].abs(), &x);
                assert!(
                    close(&abs_t, &(m.transpose().abs() * x), scale),
                    "{case}: |Jᵀ| x {x}"
                );
                // a non-finite entry reaches its block's rows
                let mut xn = x;
                xn[case % 6] = if case % 3 == 0 {
                    f64::NAN
                } else {
                    f64::INFINITY
                };
                let y = jmul(m, &xn);
                let blk = if case % 6 < 3 { 0..3 } else { 3..6 };
                assert!(blk
                    .clone()
                    .all(|i| !y[i].is_finite() || m[(i, case % 6)] == 0.0));
            }
            let minv = v.mass_inv();
            let general = SMatrix::<f64, 6, 6>::from_fn(|_, _| rnd(-2.0, 2.0));
            for a in [minv, &general] {
                let want = (j * a * j.transpose()).diagonal();
                let scale = a.abs().max() * j.abs().max().powi(2);
                assert!(
                    close(&j_a_jt_diag(&j, a), &want, 6.0 * scale),
                    "{case}: J A Jᵀ"
                );
            }
        }
        // a wrong formula is far off: the transpose's product instead of the product
        let (j, _, _, _) = v
            .J_all_forces(
                &SVector::<f64, 6>::new(0.0, 0.0, 0.0, 0.3, -0.2, 1.0),
                &SVector::zeros(),
            )
            .unwrap();
        let x = SVector::<f64, 6>::new(1.0, -2.0, 0.5, 0.3, 0.1, -0.4);
        assert!((jmul(&j, &x) - j.transpose() * x).amax() > 0.1);
        assert!((jmul(&j, &x) - j * x).amax() < 1e-15);
        // another size: the dense product itself
        let a = SMatrix::<f64, 1, 1>::new(-0.7);
        let x = SVector::<f64, 1>::new(-0.0);
        assert_eq!(jmul(&a, &x)[0].to_bits(), (a * x)[0].to_bits());
        let d = j_a_jt_diag(&a, &SMatrix::<f64, 1, 1>::new(2.0));
        assert!((d[0] - 0.98).abs() < 1e-15);
    }

    /// P_n(z) of Eq. 3, typed again: e^{k(|z|−ε)} (|z|−ε)ⁿ / n! outside the region, 0 inside.
    fn p(n: i32, z: f64, eps: f64, k: f64) -> f64 {
        let d = z.abs() - eps;
        if d < 0.0 {
            0.0
        } else {
            (k * d).exp() * d.powi(n) / [1.0, 1.0, 2.0, 6.0][n as usize]
        }
    }

    /// sgn_ε(z) of Eq. 13, typed again.
    fn sgn(z: f64, eps: f64) -> f64 {
        if z.abs() >= eps {
            z.signum()
        } else {
            let pi2 = std::f64::consts::FRAC_PI_2;
            (pi2 * (pi2 * (z - eps) / eps).cos()).sin()
        }
    }

    /// A fixed controller state: measured η, ν, the reference (η_R, η̇_R), η_d, ρ̂, u(t−T).
    struct Fixed<const N: usize, const M: usize> {
        eta: SVector<f64, N>,
        nu: SVector<f64, N>,
        eta_r: SVector<f64, N>,
        eta_r_dot: SVector<f64, N>,
        eta_d: SVector<f64, N>,
        rho: [SVector<f64, N>; 4],
        u_prev: SVector<f64, M>,
    }

    /// What the law must give at a fixed state.
    struct Expected<const N: usize, const M: usize> {
        u: SVector<f64, M>,
        tau: SVector<f64, N>,
        bracket: SVector<f64, N>,
        z1: SVector<f64, N>,
        z2: SVector<f64, N>,
        alpha_dot: SVector<f64, N>,
        rho_next: [SVector<f64, N>; 4],
    }

    /// Eq. 9, 10, 13, 15, 19a–c (u2 and Eq. 20d in the default AppliedBound form) and 20a–c,
    /// written in the earth frame as the paper prints them, from other parts than the code's
    /// body-frame form: u0 = B⁺ Jᵀ [N_η + M̂_η α̇ − (g2 + 1) M̂_η P1(z2) sgn(z2)] with
    /// M̂_η = J⁻ᵀ M̂ J⁻¹ and Ĉ_η η̇ + D̂_η η̇ + ĝ_η = J⁻ᵀ [n̂(η, ν) − M̂ J⁻¹ J̇ ν] (Fossen 2011,
    /// §7.5), J⁻¹ and B⁺ = Bᵀ(BBᵀ)⁻¹ by LU inversion, J̇ and df/dz1 of Eq. 15 by central
    /// differences.
    fn closed_form<const N: usize, const M: usize, V: Vehicle<N>>(
        c: &Backstepping<N, M, V>,
        x: &Fixed<N, M>,
    ) -> Expected<N, M> {
        let st = &c.settings;
        let k = st.k;
        let v = &c.nominal;
        let m_hat = *v.mass();
        let b = c.thrusters.b;
        let b_pinv = b.transpose() * (b * b.transpose()).try_inverse().unwrap();
        let j = v.J(&x.eta).unwrap();
        let j_inv = j.try_inverse().unwrap();
        let eta_dot = j * x.nu;
        let h = 1e-6;
        let j_dot = (v.J(&(x.eta + eta_dot * h)).unwrap() - v.J(&(x.eta - eta_dot * h)).unwrap())
            / (2.0 * h);
        let m_eta = j_inv.transpose() * m_hat * j_inv;
        let n_eta =
            j_inv.transpose() * (v.forces(&x.eta, &x.nu, &x.nu) - m_hat * j_inv * j_dot * x.nu);
        // Eq. 15 per DOF: f(z1) = −(g1 + ¼)(kP3 + P2) sgn_ε1 − (ε2 + σ) sgn_ε1
        // the tube (guidance): the law sees z1 and z2 through the soft clamp s(z) =
        // sign(z)(a + w tanh((|z| − a)/w)) beyond a = 2ε, w = ε (typed again)
        let clamp = |z: f64, e: f64| {
            if !c.tube || z.abs() <= 2.0 * e {
                z
            } else {
                z.signum() * (2.0 * e + e * ((z.abs() - 2.0 * e) / e).tanh())
            }
        };
        let f = |i: usize, z: f64| {
            let e1 = st.eps1[i];
            let z = clamp(z, e1);
            let s1 = sgn(z, e1);
            -(st.g1 + 0.25) * (k * p(3, z, e1, k) + p(2, z, e1, k)) * s1
                - (st.eps2[i] + st.sigma[i]) * s1
        };
        let z1 = x.eta - x.eta_r;
        let z1_dot = eta_dot - x.eta_r_dot;
        let alpha = SVector::<f64, N>::from_fn(|i, _| f(i, z1[i])) + x.eta_r_dot;
        let z2 = eta_dot - alpha;
        let hz = 1e-7;
        let fp =
            SVector::<f64, N>::from_fn(|i, _| (f(i, z1[i] + hz) - f(i, z1[i] - hz)) / (2.0 * hz));
        let wn = st.omega_n;
        let eta_r_ddot = (x.eta_d - x.eta_r) * (wn * wn) - x.eta_r_dot * (2.0 * st.xi * wn);
        let alpha_dot = fp.component_mul(&z1_dot) + eta_r_ddot;
        let z2l = SVector::<f64, N>::from_fn(|i, _| clamp(z2[i], st.eps2[i]));
        let s2 = SVector::<f64, N>::from_fn(|i, _| sgn(z2l[i], st.eps2[i]));
        let p1 = SVector::<f64, N>::from_fn(|i, _| p(1, z2l[i], st.eps2[i], k));
        let p2 = SVector::<f64, N>::from_fn(|i, _| p(2, z2l[i], st.eps2[i], k));
        let bracket = n_eta + m_eta * (alpha_dot - (st.g2 + 1.0) * p1.component_mul(&s2));
        let u0 = b_pinv * j.transpose() * bracket;
        let nd = eta_dot.norm();
        let r = &x.rho;
        let bound = (r[0] + r[1] * nd + r[2] * (nd * nd)).component_mul(&s2);
        let w1 = j.transpose() * m_eta * bound;
        // u2, AppliedBound: φ_b,i = Σ_j |B_ij| |u_j(t−T)|, φ_η = |J⁻ᵀ| φ_b,
        // ψ = sign(z2) tanh(max(0, |z2| − ε2)/σ)
        let phi_b = SVector::<f64, N>::from_fn(|i, _| {
            (0..M).map(|jj| b[(i, jj)].abs() * x.u_prev[jj].abs()).sum()
        });
        let phi_eta = j_inv.transpose().abs() * phi_b;
        let psi = SVector::<f64, N>::from_fn(|i, _| {
            z2l[i].signum() * ((z2l[i].abs() - st.eps2[i]).max(0.0) / st.sigma[i]).tanh()
        });
        let phi = bracket.norm();
        let w2 = match st.fault_compensation {
            FaultCompensation::AppliedBound => {
                j.transpose() * r[3].component_mul(&phi_eta).component_mul(&psi)
            }
            // Eq. 19c as printed: −B⁺ Jᵀ ρ̂3 ‖[·]‖ sgn(z2)
            FaultCompensation::Literal => j.transpose() * r[3].component_mul(&s2) * phi,
            FaultCompensation::Off => SVector::zeros(),
        };
        let u = u0 - b_pinv * w1 - b_pinv * w2;
        let tau = j.transpose() * bracket - w1 - w2;
        // Eq. 20a–c (explicit Euler over T) and Eq. 20d (AppliedBound)
        let gk = p2 * k + p1;
        let (t, gm) = (c.dt, &st.gamma);
        let mut rho_next = x.rho;
        // Eq. 20d as printed: Γ3 M̂_η⁻¹ (kP2 + P1) ‖[·]‖, M̂_η⁻¹ = J M̂⁻¹ Jᵀ
        let m_eta_inv = m_eta.try_inverse().unwrap();
        let literal3 = r[3]
            + SVector::<f64, N>::from_column_slice(&gm[3]).component_mul(&(m_eta_inv * gk))
                * (t * phi);
        for i in 0..N {
            rho_next[0][i] += gm[0][i] * gk[i] * t;
            rho_next[1][i] += gm[1][i] * gk[i] * t * nd;
            rho_next[2][i] += gm[2][i] * gk[i] * t * nd * nd;
            let m_eta_inv_ii = (j * m_hat.try_inverse().unwrap() * j.transpose())[(i, i)];
            let drive = ((z2l[i].abs() - st.eps2[i] - 0.5 * st.sigma[i]).max(0.0) / st.sigma[i])
                .tanh()
                * phi_eta[i]
                * m_eta_inv_ii;
            rho_next[3][i] = match st.fault_compensation {
                FaultCompensation::AppliedBound => (r[3][i]
                    + t * (gm[3][i] * drive - st.rho3_leak * r[3][i]))
                    .clamp(0.0, st.rho3_max),
                FaultCompensation::Literal => literal3[i],
                FaultCompensation::Off => r[3][i],
            };
        }
        Expected {
            u,
            tau,
            bracket,
            z1,
            z2,
            alpha_dot,
            rho_next,
        }
    }

    /// Run one step of the controller from the fixed state; returns its output.
    fn one_step<const N: usize, const M: usize, V: Vehicle<N>>(
        c: &mut Backstepping<N, M, V>,
        x: &Fixed<N, M>,
    ) -> ControlOutput<N, M> {
        let mut alloc = Allocation::new(AllocationConfig::Paper, c.thrusters.clone()).unwrap();
        one_step_with(c, x, &mut alloc)
    }

    /// [`one_step`] through the allocator `alloc`.
    fn one_step_with<const N: usize, const M: usize, V: Vehicle<N>>(
        c: &mut Backstepping<N, M, V>,
        x: &Fixed<N, M>,
        alloc: &mut Allocation<N, M>,
    ) -> ControlOutput<N, M> {
        c.reset(&x.eta_d);
        c.reference.restart(x.eta_r, x.eta_r_dot);
        c.rho_hat = x.rho;
        let mut out = ControlOutput::default();
        let desired = Desired {
            eta: x.eta_d,
            ..Default::default()
        };
        c.step(0.0, &x.eta, &x.nu, &desired, &x.u_prev, alloc, &mut out)
            .unwrap();
        out
    }

    fn assert_close<const R: usize>(
        what: &str,
        a: &SVector<f64, R>,
        b: &SVector<f64, R>,
        tol: f64,
    ) {
        let err = (a - b).norm();
        assert!(
            err <= tol * (1.0 + b.norm()),
            "{what}: got {a:?}, expected {b:?} (error {err:e})"
        );
    }

    fn odin_fixed() -> Fixed<6, 8> {
        Fixed {
            eta: SVector::from([0.5, 0.1, 0.25, 0.2, -0.15, 0.4]),
            nu: SVector::from([0.3, -0.2, 0.1, 0.05, -0.08, 0.1]),
            eta_r: SVector::from([0.1, 0.2, -0.1, 0.0, 0.02, 0.1]),
            eta_r_dot: SVector::from([0.05, -0.02, 0.01, 0.0, 0.01, -0.02]),
            eta_d: SVector::from([0.3, 0.1, 0.0, 0.05, 0.0, 0.2]),
            rho: [
                SVector::from([0.1, 0.2, 0.3, 0.01, 0.02, 0.03]),
                SVector::from([0.05, 0.04, 0.03, 0.02, 0.01, 0.005]),
                SVector::from([0.02, 0.01, 0.03, 0.004, 0.002, 0.001]),
                SVector::from([0.3, 0.2, 0.1, 0.25, 0.15, 0.05]),
            ],
            u_prev: SVector::from([10.0, -5.0, 3.0, 8.0, -2.0, 4.0, -6.0, 1.0]),
        }
    }

    fn odin_controller(amp: f64, rate: f64) -> Backstepping<6, 8, Fossen6> {
        let arr = ThrusterArray::new(odin_b(), ThrusterLimits::symmetric(amp, rate).unwrap());
        let nominal = Fossen6::odin().scaled(0.7).unwrap();
        Backstepping::new(BacksteppingSettings::odin(), nominal, arr.unwrap(), 0.05).unwrap()
    }

    /// ODIN at a fixed state with z1 and z2 outside their regions in most DOF (inside in some),
    /// limits wide enough that Eq. 22 does not clip: the controller's u, τ, z1, z2, α̇, φ and
    /// the adapted ρ̂ equal the closed form of Eq. 9–20 (catches e.g. (g2 + 1) → g2 in Eq. 19a).
    #[test]
    fn odin_law_matches_the_earth_frame_closed_form() {
        let mut c = odin_controller(1e6, 1e9);
        let x = odin_fixed();
        let e = closed_form(&c, &x);
        // the state exercises both branches of Eq. 3 and Eq. 13
        let inside1 = (0..6)
            .filter(|&i| e.z1[i].abs() < c.settings.eps1[i])
            .count();
        let inside2 = (0..6)
            .filter(|&i| e.z2[i].abs() < c.settings.eps2[i])
            .count();
        assert!(
            (1..6).contains(&inside1) && (1..6).contains(&inside2),
            "{inside1} {inside2}"
        );
        let out = one_step(&mut c, &x);
        assert_close("z1", &out.z1, &e.z1, 1e-12);
        assert_close("z2", &out.z2, &e.z2, 1e-12);
        assert_close("alpha_dot", &out.alpha_dot, &e.alpha_dot, 1e-6);
        assert_close("u*", &out.u_star, &e.u, 1e-6);
        assert_close("u", &out.u, &e.u, 1e-6);
        assert_close("tau", &out.tau, &e.tau, 1e-6);
        assert!((out.phi - e.bracket.norm()).abs() < 1e-6 * e.bracket.norm());
        for (i, (got, exp)) in c.rho_hat.iter().zip(&e.rho_next).enumerate() {
            assert_close(&format!("rho_hat[{i}]"), got, exp, 1e-9);
        }
        assert!(e.rho_next[3] != x.rho[3], "Eq. 20d drove ρ̂3");
        assert!(
            out.rho_hat == x.rho,
            "the output reports the ρ̂ used this step"
        );
    }

    /// With tight limits, Eq. 22 clips u* to the window and Eq. 24 shifts η_d by
    /// J M̂⁻¹ B (clip(u*) − u*) / ω_n²; the law evaluated at the shifted α̇ gives
    /// u = u* + B⁺ B (clip(u*) − u*).
    #[test]
    fn odin_adjustment_of_eq24_matches_the_closed_form() {
        let mut c = odin_controller(12.0, 40.0);
        let x = odin_fixed();
        let e = closed_form(&c, &x);
        let (lo, hi) = c.thrusters.limits.window(&x.u_prev, c.dt);
        let clip = e.u.zip_zip_map(&lo, &hi, |u, l, h| u.max(l).min(h));
        assert!((clip - e.u).norm() > 1.0, "the window clips");
        let out = one_step(&mut c, &x);
        let b = c.thrusters.b;
        let b_pinv = b.transpose() * (b * b.transpose()).try_inverse().unwrap();
        let shift = c.nominal.J(&x.eta).unwrap()
            * (c.nominal.mass().try_inverse().unwrap() * (b * (clip - e.u)));
        let wn2 = c.settings.omega_n * c.settings.omega_n;
        assert_close("u*", &out.u_star, &e.u, 1e-6);
        assert_close("u", &out.u, &(e.u + b_pinv * b * (clip - e.u)), 1e-6);
        assert_close("eta_d'", &out.eta_d_adj, &(x.eta_d + shift / wn2), 1e-9);
        assert_close("alpha_dot", &out.alpha_dot, &(e.alpha_dot + shift), 1e-6);
        assert_close("unattainable", &out.unattainable, &(b * (e.u - clip)), 1e-6);
        assert!(out.degraded);
        // Eq. 9 is driven by η'_d over the interval, not by η_d
        let mut r = ReferenceModel::new(c.settings.omega_n, c.settings.xi, x.eta_r);
        r.restart(x.eta_r, x.eta_r_dot);
        let mut r_unadjusted = r.clone();
        r.step(&out.eta_d_adj, c.dt);
        r_unadjusted.step(&x.eta_d, c.dt);
        assert_close("eta_R(t+T)", &c.reference.eta_r, &r.eta_r, 1e-12);
        assert_close(
            "eta_R_dot(t+T)",
            &c.reference.eta_r_dot,
            &r.eta_r_dot,
            1e-12,
        );
        assert!((r.eta_r_dot - r_unadjusted.eta_r_dot).norm() > 1e-6);
    }

    /// Any other allocator: the law's wrench τ goes to it; with wide limits u = B⁺τ (the
    /// pseudo-inverse of the healthy array) and ρ̂ adapts; with tight limits the demand is
    /// degraded, Eq. 24 shifts η_d by the undelivered wrench J M̂⁻¹(−τ_lost)/ω_n², and ρ̂ is
    /// held (anti-windup).
    #[test]
    fn other_allocators_get_the_laws_wrench_and_hold_rho_when_degraded() {
        let x = odin_fixed();
        let mut c = odin_controller(1e6, 1e9);
        let e = closed_form(&c, &x);
        let mut alloc =
            Allocation::new(AllocationConfig::PseudoInverse, c.thrusters.clone()).unwrap();
        let out = one_step_with(&mut c, &x, &mut alloc);
        assert!(!out.degraded);
        assert_close("tau", &out.tau, &e.tau, 1e-6);
        assert_close("u", &out.u, &e.u, 1e-6);
        assert_close("eta_d'", &out.eta_d_adj, &x.eta_d, 1e-12);
        for (got, exp) in c.rho_hat.iter().zip(&e.rho_next) {
            assert_close("rho_hat", got, exp, 1e-9);
        }
        let mut c = odin_controller(12.0, 40.0);
        let mut alloc =
            Allocation::new(AllocationConfig::PseudoInverse, c.thrusters.clone()).unwrap();
        let out = one_step_with(&mut c, &x, &mut alloc);
        assert!(out.degraded && out.unattainable.norm() > 1.0);
        assert_close("tau", &out.tau, &e.tau, 1e-6);
        let shift = c.nominal.J(&x.eta).unwrap()
            * (c.nominal.mass().try_inverse().unwrap() * (-out.unattainable));
        let wn2 = c.settings.omega_n * c.settings.omega_n;
        assert_close("eta_d'", &out.eta_d_adj, &(x.eta_d + shift / wn2), 1e-9);
        assert_close("alpha_dot", &out.alpha_dot, &(e.alpha_dot + shift), 1e-6);
        assert!(c.rho_hat == x.rho, "no adaptation while degraded");
        let mut r = ReferenceModel::new(c.settings.omega_n, c.settings.xi, x.eta_r);
        r.restart(x.eta_r, x.eta_r_dot);
        r.step(&out.eta_d_adj, c.dt);
        assert_close(
            "eta_R_dot(t+T)",
            &c.reference.eta_r_dot,
            &r.eta_r_dot,
            1e-12,
        );
    }

    /// Beaver 2 (1 DOF, J = 1, B = [−0.74, 0.74]) at a fixed state outside both regions.
    #[test]
    fn beaver2_law_matches_the_closed_form() {
        let arr = ThrusterArray::new(beaver2_b(), ThrusterLimits::symmetric(1e6, 1e9).unwrap());
        let nominal = Yaw1::beaver2().scaled(0.7).unwrap();
        let mut c =
            Backstepping::new(BacksteppingSettings::beaver2(), nominal, arr.unwrap(), 0.1).unwrap();
        let x = Fixed::<1, 2> {
            eta: SVector::from([0.5]),
            nu: SVector::from([0.2]),
            eta_r: SVector::from([0.25]),
            eta_r_dot: SVector::from([0.05]),
            eta_d: SVector::from([0.6]),
            rho: [
                SVector::from([0.1]),
                SVector::from([0.2]),
                SVector::from([0.3]),
                SVector::from([0.4]),
            ],
            u_prev: SVector::from([3.0, -2.0]),
        };
        let e = closed_form(&c, &x);
        assert!(e.z1[0].abs() > 0.1 && e.z2[0].abs() > 0.3);
        let out = one_step(&mut c, &x);
        assert_close("u", &out.u, &e.u, 1e-6);
        assert_close("tau", &out.tau, &e.tau, 1e-6);
        for (got, exp) in c.rho_hat.iter().zip(&e.rho_next) {
            assert_close("rho_hat", got, exp, 1e-9);
        }
    }

    /// The same closed form with Eq. 19c/20d as printed (Literal), without fault compensation
    /// (Off), through the guidance tube (z1, z2 soft-clamped beyond 2ε), and with k ≠ 1, with a
    /// leak on ρ̂3.
    #[test]
    fn odin_law_variants_match_the_closed_form() {
        let x = Fixed {
            eta: odin_fixed().eta + SVector::from([0.4, 0.0, 0.3, 0.2, 0.0, 0.0]),
            ..odin_fixed()
        };
        for (comp, tube, k) in [
            (FaultCompensation::Literal, false, 1.0),
            (FaultCompensation::Off, false, 1.0),
            (FaultCompensation::AppliedBound, true, 1.0),
            (FaultCompensation::Literal, true, 1.0),
            // k ≠ 1: k² and 2k of Eq. 15's derivative are not 1 and 2
            (FaultCompensation::AppliedBound, false, 1.7),
        ] {
            let mut c = odin_controller(1e6, 1e9);
            c.settings.fault_compensation = comp;
            c.settings.k = k;
            c.settings.rho3_leak = 0.3;
            c.tube = tube;
            let e = closed_form(&c, &x);
            if tube {
                let clamped = (0..6)
                    .filter(|&i| e.z1[i].abs() > 2.0 * c.settings.eps1[i])
                    .count();
                let clamped2 = (0..6)
                    .filter(|&i| e.z2[i].abs() > 2.0 * c.settings.eps2[i])
                    .count();
                assert!(clamped >= 1 && clamped2 >= 1, "{clamped} {clamped2}");
            }
            let out = one_step(&mut c, &x);
            let what = format!("{comp:?} tube {tube} k {k}");
            assert_close(&format!("{what}: z2"), &out.z2, &e.z2, 1e-12);
            assert_close(
                &format!("{what}: alpha_dot"),
                &out.alpha_dot,
                &e.alpha_dot,
                1e-6,
            );
            assert_close(&format!("{what}: u"), &out.u, &e.u, 1e-6);
            assert_close(&format!("{what}: tau"), &out.tau, &e.tau, 1e-6);
            for (got, exp) in c.rho_hat.iter().zip(&e.rho_next) {
                assert_close(&format!("{what}: rho_hat"), got, exp, 1e-9);
            }
        }
    }

    /// A fresh controller starts η_R at η_d, at rest (ReferenceStart::Desired), or at the
    /// measured η with η̇_R = Jν (Measured), on its first step only.
    #[test]
    fn reference_starts_where_the_guidance_says() {
        let x = odin_fixed();
        let desired = Desired {
            eta: x.eta_d,
            ..Default::default()
        };
        for start in [ReferenceStart::Desired, ReferenceStart::Measured] {
            let mut c = odin_controller(1e6, 1e9);
            c.start = start;
            let mut alloc = Allocation::new(AllocationConfig::Paper, c.thrusters.clone()).unwrap();
            let mut out = ControlOutput::default();
            c.step(
                0.0, &x.eta, &x.nu, &desired, &x.u_prev, &mut alloc, &mut out,
            )
            .unwrap();
            let (r0, rd0) = match start {
                ReferenceStart::Desired => (x.eta_d, SVector::zeros()),
                ReferenceStart::Measured => (x.eta, c.nominal.J(&x.eta).unwrap() * x.nu),
            };
            assert_close("eta_R(0)", &out.eta_r, &r0, 1e-15);
            assert_close("z1", &out.z1, &(x.eta - r0), 1e-15);
            assert!(out.rho_hat == [SVector::<f64, 6>::zeros(); 4]);
            // η̇_R(0) enters α (Eq. 15): z2 = η̇ − f(z1) − η̇_R
            let e = closed_form(
                &c,
                &Fixed {
                    eta_r: r0,
                    eta_r_dot: rd0,
                    rho: [SVector::zeros(); 4],
                    ..odin_fixed()
                },
            );
            assert_close("z2", &out.z2, &e.z2, 1e-12);
            // the second step does not restart: η_R moved by one interval of Eq. 9
            let r1 = c.reference.eta_r;
            c.step(
                0.05, &x.eta, &x.nu, &desired, &x.u_prev, &mut alloc, &mut out,
            )
            .unwrap();
            assert_eq!(out.eta_r, r1);
        }
    }

    /// The gains of §5.1 (ODIN; ε1 has five printed entries, the lost one restored as 0.3) and
    /// §5.2 (Beaver 2), typed from the paper.
    #[test]
    fn paper_gains_are_the_printed_values() {
        let o = BacksteppingSettings::odin();
        assert_eq!(o.eps1, vec![0.3, 0.3, 0.3, 0.15, 0.15, 0.15]);
        assert_eq!(o.eps2, vec![0.5, 0.5, 0.5, 0.25, 0.25, 0.25]);
        assert_eq!(
            (o.g1, o.g2, o.k, o.omega_n, o.xi),
            (2.0, 5.0, 1.0, 3.0, 0.7)
        );
        assert_eq!(o.sigma, vec![0.1; 6]);
        for g in &o.gamma {
            assert_eq!(g, &vec![0.5, 0.5, 0.5, 0.05, 0.05, 0.05]);
        }
        let b = BacksteppingSettings::beaver2();
        assert_eq!(
            (b.eps1.clone(), b.eps2.clone(), b.sigma.clone()),
            (vec![0.1], vec![0.3], vec![0.1])
        );
        assert_eq!(
            (b.g1, b.g2, b.k, b.omega_n, b.xi),
            (2.0, 5.0, 1.0, 3.0, 0.7)
        );
        assert_eq!(
            b.gamma,
            [vec![0.001], vec![0.001], vec![0.001], vec![0.005]]
        );
        for s in [&o, &b] {
            assert!(s.adjust);
            assert_eq!(s.fault_compensation, FaultCompensation::AppliedBound);
            assert_eq!((s.rho3_max, s.rho3_leak), (1.0, 0.0));
        }
    }

    /// Omitted optional fields take the documented defaults.
    #[test]
    fn settings_defaults_when_omitted() {
        let j = r#"{"eps1": [0.1], "eps2": [0.3], "g1": 2, "g2": 5, "k": 1, "sigma": [0.1],
                   "omega_n": 3, "xi": 0.7, "gamma": [[0.001], [0.001], [0.001], [0.005]]}"#;
        let s: BacksteppingSettings = serde_json::from_str(j).unwrap();
        assert_eq!(s, BacksteppingSettings::beaver2());
    }

    #[test]
    fn validation_names_each_setting() {
        let ok = BacksteppingSettings::beaver2();
        assert!(ok.validate(1).is_ok());
        assert!(ok
            .validate(2)
            .unwrap_err()
            .to_string()
            .contains("controller.eps1"));
        let cases: Vec<(&str, BacksteppingSettings)> = vec![
            (
                "controller.eps1[0]",
                BacksteppingSettings {
                    eps1: vec![0.0],
                    ..ok.clone()
                },
            ),
            (
                "controller.eps2[0]",
                BacksteppingSettings {
                    eps2: vec![-1.0],
                    ..ok.clone()
                },
            ),
            (
                "controller.sigma[0]",
                BacksteppingSettings {
                    sigma: vec![-0.1],
                    ..ok.clone()
                },
            ),
            (
                "controller.g1",
                BacksteppingSettings {
                    g1: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "controller.g2",
                BacksteppingSettings {
                    g2: -1.0,
                    ..ok.clone()
                },
            ),
            (
                "controller.k",
                BacksteppingSettings {
                    k: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "controller.omega_n",
                BacksteppingSettings {
                    omega_n: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "controller.xi",
                BacksteppingSettings {
                    xi: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "controller.rho3_max",
                BacksteppingSettings {
                    rho3_max: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "controller.rho3_leak",
                BacksteppingSettings {
                    rho3_leak: -1.0,
                    ..ok.clone()
                },
            ),
            (
                "controller.sigma",
                BacksteppingSettings {
                    sigma: vec![],
                    ..ok.clone()
                },
            ),
            (
                "controller.eps2",
                BacksteppingSettings {
                    eps2: vec![0.1, 0.2],
                    ..ok.clone()
                },
            ),
            ("controller.gamma[2]", {
                let mut s = ok.clone();
                s.gamma[2] = vec![];
                s
            }),
            ("controller.gamma[3][0]", {
                let mut s = ok.clone();
                s.gamma[3] = vec![-0.1];
                s
            }),
            // exp(k(|z| − ε)) would overflow: k ε1 ≤ 50
            (
                "controller.k",
                BacksteppingSettings {
                    k: 500.001,
                    ..ok.clone()
                },
            ),
        ];
        for (name, s) in cases {
            let e = s.validate(1).unwrap_err().to_string();
            assert!(e.contains(&format!("`{name}`")), "{name}: {e}");
        }
        // the limit itself is allowed: k ε1 = 50
        assert!(BacksteppingSettings {
            k: 500.0,
            ..ok.clone()
        }
        .validate(1)
        .is_ok());
        assert!(BacksteppingSettings {
            sigma: vec![0.0],
            ..ok
        }
        .validate(1)
        .is_ok());
        let arr =
            ThrusterArray::new(beaver2_b(), ThrusterLimits::symmetric(1.0, 1.0).unwrap()).unwrap();
        let e = Backstepping::new(BacksteppingSettings::beaver2(), Yaw1::beaver2(), arr, 0.0);
        assert!(e.unwrap_err().to_string().contains("`dt`"));
    }
}
