//! The comparison controller of §5.1.3: region tracking by a region potential function
//! (Li et al. 2010; Ismail et al. 2014), with an adaptive regressor term.
//!
//! Region f_i(Δη) = Δη_i² − ε_i² ≤ 0, Δη = η − η_d; potential P = Σ k_pi/N [max(0, f_i)]^N;
//! region error ΔΞ = ∂P/∂Δη, ΔΞ_i = 2 k_pi Δη_i [max(0, f_i)]^{N−1}; reference velocity
//! η̇_r = η̇_d − a ΔΞ; sliding vector s = ν − J⁻¹ η̇_r (body frame);
//! τ = −K_v s − J^T ΔΞ + Y θ̂, θ̂̇ = −L_d Y^T s.
//!
//! The 13 parameters θ of the regressor Y (6 × 13), for a vehicle with diagonal inertia:
//! θ = [m_11..m_66 (rigid body + added mass), d_1..d_6 (linear damping), W − B];
//! Y = [diag(ν̇_r), diag(ν_r), (sθ, −cθ sφ, −cθ cφ, 0, 0, 0)], with ν_r = J⁻¹ η̇_r and
//! ν̇_r = J⁻¹ (η̈_r − J̇ ν_r). θ̂(0) is read off the nominal model. The thrust is u = B⁺ τ.

use super::{ControlOutput, Controller};
use crate::actuation::thrusters::ThrusterArray;
use crate::allocation::Allocation;
use crate::error::{check_non_negative, check_positive, check_vec, AuvError, Result};
use crate::guidance::reference::Desired;
use crate::guidance::trajectory::Trajectory;
use crate::vehicle::Vehicle;
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Number of adapted parameters of the 6-DOF regressor.
pub const N_PARAMS: usize = 13;

fn default_power() -> u32 {
    2
}
fn default_a() -> f64 {
    1e-3
}

/// Settings of the region-potential-function controller (paper's gains in [`RpfSettings::paper`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RpfSettings {
    /// ε: the region (m, rad).
    pub eps: Vec<f64>,
    /// K_p diagonal (the potential's gains k_pi).
    pub kp: Vec<f64>,
    /// K_v diagonal.
    pub kv: Vec<f64>,
    /// L_d diagonal (13 entries).
    pub ld: Vec<f64>,
    /// The potential's power N ≥ 2.
    #[serde(default = "default_power")]
    pub power: u32,
    /// a of η̇_r = η̇_d − a ΔΞ (not given in the paper; 1e-3 keeps a 0.1 m excursion's demand
    /// near 0.1 m/s with K_p = 2500).
    #[serde(default = "default_a")]
    pub a: f64,
}

impl RpfSettings {
    /// §5.1.3: K_p = 500 diag(5,5,5,3,3,3), K_v = diag(500,500,500,30,30,30), L_d = 20 I_13.
    pub fn paper() -> Self {
        RpfSettings {
            eps: vec![0.3, 0.3, 0.3, 0.15, 0.15, 0.15],
            kp: [5.0, 5.0, 5.0, 3.0, 3.0, 3.0]
                .iter()
                .map(|x| 500.0 * x)
                .collect(),
            kv: vec![500.0, 500.0, 500.0, 30.0, 30.0, 30.0],
            ld: vec![20.0; N_PARAMS],
            power: 2,
            a: 1e-3,
        }
    }

    /// Validate for 6 DOF.
    pub fn validate(&self, n: usize) -> Result<()> {
        if n != 6 {
            return Err(AuvError::Unsupported(format!("the region-potential-function controller is 6-DOF (its regressor has {N_PARAMS} parameters); this vehicle has {n} DOF")));
        }
        check_vec("controller.eps", &self.eps, n)?;
        check_vec("controller.kp", &self.kp, n)?;
        check_vec("controller.kv", &self.kv, n)?;
        check_vec("controller.ld", &self.ld, N_PARAMS)?;
        for i in 0..n {
            check_positive(&format!("controller.eps[{i}]"), self.eps[i])?;
            check_non_negative(&format!("controller.kp[{i}]"), self.kp[i])?;
            check_non_negative(&format!("controller.kv[{i}]"), self.kv[i])?;
        }
        for (i, x) in self.ld.iter().enumerate() {
            check_non_negative(&format!("controller.ld[{i}]"), *x)?;
        }
        if self.power < 2 {
            return Err(AuvError::invalid(
                "controller.power",
                self.power,
                "an integer >= 2",
            ));
        }
        check_positive("controller.a", self.a)
    }
}

/// The region-potential-function controller for 6 DOF and M thrusters.
#[derive(Clone, Debug)]
pub struct Rpf<const M: usize, V: Vehicle<6>> {
    pub settings: RpfSettings,
    pub nominal: V,
    pub thrusters: ThrusterArray<6, M>,
    pub trajectory: Trajectory,
    pub dt: f64,
    pub theta_hat: SVector<f64, N_PARAMS>,
    eps: SVector<f64, 6>,
    kp: SVector<f64, 6>,
    kv: SVector<f64, 6>,
    ld: SVector<f64, N_PARAMS>,
}

impl<const M: usize, V: Vehicle<6>> Rpf<M, V> {
    /// Build; θ̂(0) from the nominal model's diagonal inertia, linear damping (measured as the
    /// slope of D̂ at ν = 0) and W − B.
    pub fn new(
        settings: RpfSettings,
        nominal: V,
        thrusters: ThrusterArray<6, M>,
        trajectory: Trajectory,
        dt: f64,
    ) -> Result<Self> {
        settings.validate(6)?;
        check_positive("dt", dt)?;
        let v6 = |x: &Vec<f64>| SVector::<f64, 6>::from_column_slice(x);
        let mut theta = SVector::<f64, N_PARAMS>::zeros();
        let m = nominal.mass();
        let z = SVector::<f64, 6>::zeros();
        let g0 = nominal.forces(&z, &z, &z);
        for i in 0..6 {
            theta[i] = m[(i, i)];
            let mut e = z;
            e[i] = 1e-6;
            theta[6 + i] = (nominal.forces(&z, &e, &e)[i] - g0[i]) / 1e-6;
        }
        // g(0) = [0, 0, −(W − B), ...]: heave component is −(W − B)
        theta[12] = -g0[2];
        Ok(Rpf {
            eps: v6(&settings.eps),
            kp: v6(&settings.kp),
            kv: v6(&settings.kv),
            ld: SVector::from_column_slice(&settings.ld),
            theta_hat: theta,
            settings,
            nominal,
            thrusters,
            trajectory,
            dt,
        })
    }

    /// ΔΞ and its time derivative along Δη̇.
    fn region_error(
        &self,
        de: &SVector<f64, 6>,
        de_dot: &SVector<f64, 6>,
    ) -> (SVector<f64, 6>, SVector<f64, 6>) {
        let n = self.settings.power as i32;
        let mut xi = SVector::<f64, 6>::zeros();
        let mut xi_dot = SVector::<f64, 6>::zeros();
        for i in 0..6 {
            let f = de[i] * de[i] - self.eps[i] * self.eps[i];
            if f > 0.0 {
                let fn1 = f.powi(n - 1);
                xi[i] = 2.0 * self.kp[i] * de[i] * fn1;
                let d =
                    2.0 * self.kp[i] * (fn1 + de[i] * (n - 1) as f64 * f.powi(n - 2) * 2.0 * de[i]);
                xi_dot[i] = d * de_dot[i];
            }
        }
        (xi, xi_dot)
    }
}

/// η_d, η̇_d, η̈_d by central differences of the trajectory (h = 1e-3 s).
pub fn trajectory_derivatives<const N: usize>(
    tr: &Trajectory,
    t: f64,
) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
    let h = 1e-3;
    let p = tr.eval::<N>(t);
    let pp = tr.eval::<N>(t + h);
    let pm = tr.eval::<N>((t - h).max(0.0));
    let hm = t - (t - h).max(0.0);
    if hm < h {
        // one-sided at t = 0
        let ppp = tr.eval::<N>(t + 2.0 * h);
        return (p, (pp - p) / h, (ppp - pp * 2.0 + p) / (h * h));
    }
    (p, (pp - pm) / (2.0 * h), (pp - p * 2.0 + pm) / (h * h))
}

impl<const M: usize, V: Vehicle<6>> Controller<6, M, V> for Rpf<M, V> {
    fn step(
        &mut self,
        t: f64,
        eta: &SVector<f64, 6>,
        nu: &SVector<f64, 6>,
        _desired: &Desired<6>,
        u_prev: &SVector<f64, M>,
        alloc: &mut Allocation<6, M>,
        out: &mut ControlOutput<6, M>,
    ) -> Result<()> {
        let (eta_d, eta_d_dot, eta_d_ddot) = trajectory_derivatives::<6>(&self.trajectory, t);
        let j = self.nominal.J(eta)?;
        let j_inv = self.nominal.J_inv(eta);
        let j_dot = self.nominal.J_dot(eta, nu)?;
        let eta_dot = j * nu;
        let de = eta - eta_d;
        let de_dot = eta_dot - eta_d_dot;
        let (xi, xi_dot) = self.region_error(&de, &de_dot);
        let a = self.settings.a;
        let eta_r_dot = eta_d_dot - xi * a;
        let eta_r_ddot = eta_d_ddot - xi_dot * a;
        let nu_ref = j_inv * eta_r_dot;
        let nu_ref_dot = j_inv * (eta_r_ddot - j_dot * nu_ref);
        let s = nu - nu_ref;
        let mut y = SMatrix::<f64, 6, N_PARAMS>::zeros();
        let (sphi, cphi) = eta[3].sin_cos();
        let (sth, cth) = eta[4].sin_cos();
        for i in 0..6 {
            y[(i, i)] = nu_ref_dot[i];
            y[(i, 6 + i)] = nu_ref[i];
        }
        y[(0, 12)] = sth;
        y[(1, 12)] = -cth * sphi;
        y[(2, 12)] = -cth * cphi;
        let tau = -self.kv.component_mul(&s) - j.transpose() * xi + y * self.theta_hat;
        let (lo, hi) = self.thrusters.limits.window(u_prev, self.dt);
        let al = alloc.allocate(&tau, &lo, &hi);
        out.set_allocation(&tau, &al);
        out.z1 = de;
        out.z2 = s;
        out.alpha = eta_r_dot;
        out.eta_r = eta_d;
        out.eta_d_adj = eta_d;
        out.rho_hat = [SVector::zeros(); 4];
        out.phi = tau.norm();
        self.theta_hat -= self.ld.component_mul(&(y.transpose() * s)) * self.dt;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuation::thrusters::{odin_b, ThrusterLimits};
    use crate::allocation::AllocationConfig;
    use crate::vehicle::Fossen6;

    /// §5.1.3's gains, typed: K_p = 500 diag(5,5,5,3,3,3), K_v = diag(500,500,500,30,30,30),
    /// L_d = 20 I₁₃; N = 2 and a = 1e-3 (ours).
    #[test]
    fn paper_gains_are_the_printed_values() {
        let s = RpfSettings::paper();
        assert_eq!(s.kp, vec![2500.0, 2500.0, 2500.0, 1500.0, 1500.0, 1500.0]);
        assert_eq!(s.kv, vec![500.0, 500.0, 500.0, 30.0, 30.0, 30.0]);
        assert_eq!(s.ld, vec![20.0; 13]);
        assert_eq!(s.eps, vec![0.3, 0.3, 0.3, 0.15, 0.15, 0.15]);
        assert_eq!((s.power, s.a), (2, 1e-3));
        assert!(s.validate(6).is_ok());
        assert!(s.validate(1).is_err());
        for (field, e) in [
            (
                "controller.power",
                RpfSettings {
                    power: 1,
                    ..s.clone()
                },
            ),
            (
                "controller.a",
                RpfSettings {
                    a: 0.0,
                    ..s.clone()
                },
            ),
            ("controller.ld[3]", {
                let mut b = s.clone();
                b.ld[3] = -1.0;
                b
            }),
            ("controller.eps[1]", {
                let mut b = s.clone();
                b.eps[1] = 0.0;
                b
            }),
            ("controller.kv[5]", {
                let mut b = s.clone();
                b.kv[5] = -1.0;
                b
            }),
        ] {
            let msg = e.validate(6).unwrap_err().to_string();
            assert!(msg.contains(field), "{msg}");
        }
    }

    /// Omitted `power` and `a` take their defaults, N = 2 and a = 1e-3.
    #[test]
    fn settings_defaults_when_omitted() {
        let j = r#"{"eps": [0.3, 0.3, 0.3, 0.15, 0.15, 0.15],
                   "kp": [2500, 2500, 2500, 1500, 1500, 1500],
                   "kv": [500, 500, 500, 30, 30, 30], "ld": [20, 20, 20, 20, 20, 20, 20,
                   20, 20, 20, 20, 20, 20]}"#;
        let s: RpfSettings = serde_json::from_str(j).unwrap();
        assert_eq!(s, RpfSettings::paper());
    }

    /// The ellipse's derivatives by central differences against the analytic ones
    /// (x = 6(1 − cos ωt), y = 3 sin ωt, z = −0.2 x, ω = 0.15), one-sided at t = 0.
    #[test]
    fn trajectory_derivatives_match_the_analytic_ellipse() {
        let tr = Trajectory::paper_ellipse();
        let w: f64 = 0.15;
        for t in [0.0, 7.3] {
            let (p, v, a) = trajectory_derivatives::<6>(&tr, t);
            let (s, c) = (w * t).sin_cos();
            let x = [6.0 * (1.0 - c), 3.0 * s, -1.2 * (1.0 - c)];
            let xd = [6.0 * w * s, 3.0 * w * c, -1.2 * w * s];
            let xdd = [6.0 * w * w * c, -3.0 * w * w * s, -1.2 * w * w * c];
            // O(h²) centred, O(h) one-sided at t = 0 (h = 1 ms)
            let tol = if t == 0.0 { 1e-4 } else { 1e-6 };
            for i in 0..3 {
                assert!((p[i] - x[i]).abs() < 1e-12);
                assert!(
                    (v[i] - xd[i]).abs() < tol,
                    "t {t} v{i} {} vs {}",
                    v[i],
                    xd[i]
                );
                assert!(
                    (a[i] - xdd[i]).abs() < 1e-4,
                    "t {t} a{i} {} vs {}",
                    a[i],
                    xdd[i]
                );
            }
            assert_eq!((p[3], v[4], a[5]), (0.0, 0.0, 0.0));
        }
    }

    /// P = Σ k_p/N max(0, Δη² − ε²)^N and its gradient ΔΞ, typed again.
    fn potential(kp: &[f64], eps: &[f64], n: i32, de: &SVector<f64, 6>) -> f64 {
        (0..6)
            .map(|i| kp[i] / n as f64 * (de[i] * de[i] - eps[i] * eps[i]).max(0.0).powi(n))
            .sum()
    }
    fn region_error(kp: &[f64], eps: &[f64], n: i32, de: &SVector<f64, 6>) -> SVector<f64, 6> {
        SVector::from_fn(|i, _| {
            2.0 * kp[i] * de[i] * (de[i] * de[i] - eps[i] * eps[i]).max(0.0).powi(n - 1)
        })
    }

    /// θ̂(0) read off the nominal ODIN (× 0.7): M̂ diagonal, D̂_lin and W − B; and one step at
    /// a fixed state against the closed form of §5.1.3 (ΔΞ checked as ∇P by differences,
    /// ΔΞ̇ and J̇ by central differences, J⁻¹ by LU inversion), N = 3 to exercise the power.
    #[test]
    fn one_step_matches_the_closed_form() {
        let arr = ThrusterArray::new(odin_b(), ThrusterLimits::symmetric(1e6, 1e9).unwrap());
        let nominal = Fossen6::odin().scaled(0.7).unwrap();
        let st = RpfSettings {
            power: 3,
            ..RpfSettings::paper()
        };
        let tr = Trajectory::paper_ellipse();
        let mut c = Rpf::new(st.clone(), nominal.clone(), arr.unwrap(), tr.clone(), 0.05).unwrap();
        let m11 = 0.7 * (125.0 + 63.953_977_61);
        let theta0 = [
            m11, m11, m11, 3.85, 3.85, 3.85, 14.0, 14.0, 14.0, 3.5, 3.5, 3.5, -7.0,
        ];
        for (i, x) in theta0.iter().enumerate() {
            assert!(
                (c.theta_hat[i] - x).abs() < 1e-4 * x.abs(),
                "theta[{i}] {}",
                c.theta_hat[i]
            );
        }
        let theta = SVector::<f64, 13>::from_fn(|i, _| 1.0 + 0.1 * i as f64) + c.theta_hat;
        c.theta_hat = theta;
        let t = 7.3;
        let (eta_d, eta_d_dot, eta_d_ddot) = trajectory_derivatives::<6>(&tr, t);
        let eta = eta_d + SVector::from([0.5, -0.1, 0.4, 0.2, -0.05, -0.3]);
        let nu = SVector::<f64, 6>::from([0.3, -0.2, 0.1, 0.05, -0.08, 0.1]);
        let mut alloc = Allocation::new(AllocationConfig::Paper, c.thrusters.clone()).unwrap();
        let mut out = ControlOutput::default();
        let u0 = SVector::<f64, 8>::zeros();
        c.step(t, &eta, &nu, &Desired::default(), &u0, &mut alloc, &mut out)
            .unwrap();

        let (kp, eps, n) = (&st.kp, &st.eps, 3);
        let j = nominal.J(&eta).unwrap();
        let j_inv = j.try_inverse().unwrap();
        let eta_dot = j * nu;
        let h = 1e-6;
        let j_dot = (nominal.J(&(eta + eta_dot * h)).unwrap()
            - nominal.J(&(eta - eta_dot * h)).unwrap())
            / (2.0 * h);
        let de = eta - eta_d;
        let de_dot = eta_dot - eta_d_dot;
        let xi = region_error(kp, eps, n, &de);
        let grad = SVector::<f64, 6>::from_fn(|i, _| {
            let mut e = SVector::<f64, 6>::zeros();
            e[i] = 1e-6;
            (potential(kp, eps, n, &(de + e)) - potential(kp, eps, n, &(de - e))) / 2e-6
        });
        assert!((xi - grad).norm() < 1e-5 * xi.norm(), "{xi:?} vs {grad:?}");
        assert!(xi.iter().filter(|x| **x == 0.0).count() >= 2 && xi.norm() > 1.0);
        let xi_dot = (region_error(kp, eps, n, &(de + de_dot * h))
            - region_error(kp, eps, n, &(de - de_dot * h)))
            / (2.0 * h);
        let eta_r_dot = eta_d_dot - xi * st.a;
        let eta_r_ddot = eta_d_ddot - xi_dot * st.a;
        let nu_r = j_inv * eta_r_dot;
        let nu_r_dot = j_inv * (eta_r_ddot - j_dot * nu_r);
        let s = nu - nu_r;
        let mut y = SMatrix::<f64, 6, 13>::zeros();
        for i in 0..6 {
            y[(i, i)] = nu_r_dot[i];
            y[(i, 6 + i)] = nu_r[i];
        }
        let (ph, th) = (eta[3], eta[4]);
        y[(0, 12)] = th.sin();
        y[(1, 12)] = -th.cos() * ph.sin();
        y[(2, 12)] = -th.cos() * ph.cos();
        let kv = SVector::<f64, 6>::from_column_slice(&st.kv);
        let tau = -kv.component_mul(&s) - j.transpose() * xi + y * theta;
        assert!(
            (out.tau - tau).norm() < 1e-6 * tau.norm(),
            "{:?} vs {tau:?}",
            out.tau
        );
        assert!((out.z2 - s).norm() < 1e-9 && (out.z1 - de).norm() < 1e-12);
        assert!((out.alpha - eta_r_dot).norm() < 1e-9);
        assert_eq!((out.eta_r, out.eta_d_adj), (eta_d, eta_d));
        assert!((out.phi - out.tau.norm()).abs() < 1e-9);
        let ld = SVector::<f64, 13>::from_column_slice(&st.ld);
        let theta_next = theta - ld.component_mul(&(y.transpose() * s)) * 0.05;
        assert!((c.theta_hat - theta_next).norm() < 1e-7 * theta_next.norm());
    }
}
