//! The plant: a [`Vehicle`] driven by thrusters through B (I − K) and pushed by the current,
//! integrated by RK4 with τ and the earth-frame current held over each control interval.

use crate::error::Result;
use crate::integrator::{rk4, OdeState};
use crate::vehicle::Vehicle;
use nalgebra::{SVector, Vector3};

/// Plant state: η (earth frame: m, rad) and ν (body frame: m/s, rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState<const N: usize> {
    pub eta: SVector<f64, N>,
    pub nu: SVector<f64, N>,
}

impl<const N: usize> OdeState for PlantState<N> {
    #[inline]
    fn axpy(&self, h: f64, d: &Self) -> Self {
        PlantState {
            eta: self.eta + d.eta * h,
            nu: self.nu + d.nu * h,
        }
    }
}

/// ẋ of Eq. 1: η̇ = J(η) ν, M ν̇ = τ − C_RB(ν)ν − C_A(ν_r)ν_r − D(ν_r)ν_r − g(η),
/// ν_r = ν − ν_c with ν_c the earth-frame current `vc_earth` rotated into the body frame.
#[inline]
pub fn derivative<const N: usize, V: Vehicle<N>>(
    v: &V,
    x: &PlantState<N>,
    tau: &SVector<f64, N>,
    vc_earth: &Vector3<f64>,
) -> Result<PlantState<N>> {
    let (eta_dot, nu_dot) = v.state_derivative(&x.eta, &x.nu, tau, vc_earth)?;
    Ok(PlantState {
        eta: eta_dot,
        nu: nu_dot,
    })
}

/// Advance the plant over `dt` in `substeps` RK4 steps with τ and the current held.
#[inline]
pub fn step<const N: usize, V: Vehicle<N>>(
    v: &V,
    x: &PlantState<N>,
    tau: &SVector<f64, N>,
    vc_earth: &Vector3<f64>,
    dt: f64,
    substeps: usize,
) -> Result<PlantState<N>> {
    let h = dt / substeps as f64;
    let mut s = *x;
    for _ in 0..substeps {
        s = rk4(|y| derivative(v, y, tau, vc_earth), &s, h)?;
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::{Fossen6, Fossen6Params};
    use nalgebra::Vector6;

    #[test]
    fn unforced_undamped_plant_conserves_kinetic_energy() {
        let mut p = Fossen6Params::odin();
        p.d_lin = [0.0; 6];
        p.d_quad = [0.0; 6];
        p.weight = 0.0;
        p.buoyancy = 0.0;
        p.r_g = [0.02, -0.01, 0.05]; // off-diagonal M_RB couples the DOF
        let v = Fossen6::new(p).unwrap();
        let mut x = PlantState {
            eta: Vector6::new(0.0, 0.0, 0.0, 0.1, -0.2, 0.3),
            nu: Vector6::new(0.5, -0.3, 0.2, 0.3, -0.2, 0.4),
        };
        let e0 = v.kinetic_energy(&x.nu);
        for _ in 0..1000 {
            x = step(&v, &x, &Vector6::zeros(), &Vector3::zeros(), 0.01, 1).unwrap();
        }
        let e1 = v.kinetic_energy(&x.nu);
        assert!(
            ((e1 - e0) / e0).abs() < 1e-8,
            "relative drift {}",
            (e1 - e0) / e0
        );
    }

    /// A vehicle without any symmetry: anisotropic inertia with products of inertia, an offset
    /// centre of gravity and a fully coupled added-mass matrix (numbers of our choosing).
    fn asymmetric_params() -> Fossen6Params {
        let mut p = Fossen6Params::odin();
        p.mass = 80.0;
        p.r_g = [0.03, -0.02, 0.06];
        p.r_b = [-0.01, 0.015, -0.02];
        p.inertia = [[4.0, -0.3, 0.2], [-0.3, 6.0, 0.4], [0.2, 0.4, 8.0]];
        let mut ma = [[0.0; 6]; 6];
        let diag = [30.0, 55.0, 70.0, 1.5, 2.5, 3.5];
        for (i, d) in diag.into_iter().enumerate() {
            ma[i][i] = d;
        }
        for &(i, j, x) in &[
            (0, 1, 4.0),
            (0, 2, -3.0),
            (1, 2, 2.0),
            (0, 4, 2.5),
            (1, 5, -3.0),
            (2, 3, 1.5),
            (3, 4, 0.3),
            (4, 5, -0.2),
        ] {
            ma[i][j] = x;
            ma[j][i] = x;
        }
        p.added_mass = ma;
        p.d_lin = [0.0; 6];
        p.d_quad = [0.0; 6];
        p.weight = 0.0;
        p.buoyancy = 0.0;
        p
    }

    /// Potential energy of weight and buoyancy (NED, z down): U = −(W − B) z − e₃ᵀ R (W r_g − B r_b).
    fn potential(p: &Fossen6Params, eta: &Vector6<f64>) -> f64 {
        let r = crate::kinematics::Rzyx(eta[3], eta[4], eta[5]);
        let lever = Vector3::from(p.r_g) * p.weight - Vector3::from(p.r_b) * p.buoyancy;
        -(p.weight - p.buoyancy) * eta[2] - (r * lever)[2]
    }

    /// Earth-frame linear impulse P = R p₁ and angular impulse about the earth origin
    /// H = R p₂ + x × R p₁ of body and fluid, with (p₁, p₂) = M ν (Kirchhoff).
    fn impulses(v: &Fossen6, x: &PlantState<6>) -> (Vector3<f64>, Vector3<f64>) {
        let r = crate::kinematics::Rzyx(x.eta[3], x.eta[4], x.eta[5]);
        let p = v.mass() * x.nu;
        let p1 = r * Vector3::new(p[0], p[1], p[2]);
        let p2 = r * Vector3::new(p[3], p[4], p[5]);
        let pos = Vector3::new(x.eta[0], x.eta[1], x.eta[2]);
        (p1, p2 + pos.cross(&p1))
    }

    fn tumbling_start() -> PlantState<6> {
        PlantState {
            eta: Vector6::new(1.0, -2.0, 3.0, 0.2, -0.1, 0.5),
            nu: Vector6::new(0.6, -0.4, 0.3, 0.25, -0.2, 0.45),
        }
    }

    /// Free motion of an asymmetric vehicle in an ideal fluid (no damping, thrust, current or
    /// gravity): the energy ½νᵀMν and the earth-frame impulses P and H are constants of motion.
    /// Energy alone cannot see the sign of C (νᵀCν = 0 for C and −C alike); the impulses can:
    /// with C → −C, dP/dt = 2 R (ν₂ × p₁) instead of 0.
    #[test]
    fn free_asymmetric_vehicle_conserves_energy_and_impulses() {
        let v = Fossen6::new(asymmetric_params()).unwrap();
        let mut x = tumbling_start();
        let e0 = v.kinetic_energy(&x.nu);
        let (p0, h0) = impulses(&v, &x);
        let mut max_drift = [0.0f64; 3];
        for _ in 0..2000 {
            x = step(&v, &x, &Vector6::zeros(), &Vector3::zeros(), 0.005, 1).unwrap();
            let (p, h) = impulses(&v, &x);
            max_drift[0] = max_drift[0].max(((v.kinetic_energy(&x.nu) - e0) / e0).abs());
            max_drift[1] = max_drift[1].max((p - p0).norm() / p0.norm());
            max_drift[2] = max_drift[2].max((h - h0).norm() / h0.norm());
        }
        // the motion is not trivial: every velocity changed
        let d = x.nu - tumbling_start().nu;
        assert!(d.iter().all(|z| z.abs() > 1e-3), "{d:?}");
        eprintln!("relative drifts (energy, P, H): {max_drift:?}");
        assert!(max_drift[0] < 1e-9, "energy drift {:e}", max_drift[0]);
        assert!(
            max_drift[1] < 1e-6,
            "linear impulse drift {:e}",
            max_drift[1]
        );
        assert!(
            max_drift[2] < 1e-6,
            "angular impulse drift {:e}",
            max_drift[2]
        );
    }

    /// With weight ≠ buoyancy and r_g ≠ r_b the restoring forces g(η) are conservative: the
    /// total energy ½νᵀMν + U(η) of the undamped, unforced plant is constant.
    #[test]
    fn undamped_plant_with_restoring_forces_conserves_total_energy() {
        let mut p = asymmetric_params();
        p.weight = 80.0 * 9.81;
        p.buoyancy = 80.0 * 9.81 + 15.0;
        let v = Fossen6::new(p.clone()).unwrap();
        let mut x = tumbling_start();
        let energy = |x: &PlantState<6>| v.kinetic_energy(&x.nu) + potential(&p, &x.eta);
        let e0 = energy(&x);
        let scale = v.kinetic_energy(&x.nu);
        let mut max_drift = 0.0f64;
        for _ in 0..2000 {
            x = step(&v, &x, &Vector6::zeros(), &Vector3::zeros(), 0.005, 1).unwrap();
            max_drift = max_drift.max(((energy(&x) - e0) / scale).abs());
        }
        // potential and kinetic energy were exchanged, by much more than the tolerance
        assert!((v.kinetic_energy(&x.nu) - scale).abs() / scale > 1e-2);
        eprintln!("relative total-energy drift: {max_drift:e}");
        assert!(max_drift < 1e-8, "energy drift {max_drift:e}");
    }

    /// Per instant, on random states of the asymmetric vehicle with damping, restoring forces
    /// and thrust: νᵀC(ν)ν = 0, the power balance νᵀMν̇ + dU/dt = −νᵀD(ν)ν + νᵀτ (dU/dt by
    /// central differences along η̇), and the earth-frame impulse rate R(Mν̇)₁ + Ṙp₁ equals the
    /// external force R(τ − Dν − g)₁ (Ṙ = R S(ν₂)).
    #[test]
    fn power_and_impulse_balance_on_random_states() {
        let mut p = asymmetric_params();
        p.d_lin = [20.0, 30.0, 25.0, 4.0, 5.0, 6.0];
        p.d_quad = [50.0, 60.0, 70.0, 8.0, 9.0, 10.0];
        p.weight = 80.0 * 9.81;
        p.buoyancy = 80.0 * 9.81 + 15.0;
        let v = Fossen6::new(p.clone()).unwrap();
        let mut rnd = crate::testing::xorshift(0x2545_f491_4f6c_dd1du64);
        for _ in 0..200 {
            let eta = Vector6::from_fn(|i, _| {
                if i < 3 {
                    rnd(-5.0, 5.0)
                } else {
                    rnd(-1.2, 1.2)
                }
            });
            let nu = Vector6::from_fn(|i, _| {
                if i < 3 {
                    rnd(-1.5, 1.5)
                } else {
                    rnd(-0.8, 0.8)
                }
            });
            let tau = Vector6::from_fn(|_, _| rnd(-50.0, 50.0));
            let x = PlantState { eta, nu };
            let dx = derivative(&v, &x, &tau, &Vector3::zeros()).unwrap();
            let c = v.c_rb(&nu) + v.c_a(&nu);
            assert!(nu.dot(&(c * nu)).abs() < 1e-9);
            let dnu = v.d(&nu) * nu;
            let h = 1e-5;
            let du = (potential(&p, &(eta + dx.eta * h)) - potential(&p, &(eta - dx.eta * h)))
                / (2.0 * h);
            let power = nu.dot(&(v.mass() * dx.nu)) + du;
            let expected = -nu.dot(&dnu) + nu.dot(&tau);
            assert!(
                (power - expected).abs() < 1e-6 * (1.0 + expected.abs()),
                "power {power} expected {expected}"
            );
            let r = crate::kinematics::Rzyx(eta[3], eta[4], eta[5]);
            let mnd = v.mass() * dx.nu;
            let pm = v.mass() * nu;
            let omega = Vector3::new(nu[3], nu[4], nu[5]);
            let p1 = Vector3::new(pm[0], pm[1], pm[2]);
            let rate = r * Vector3::new(mnd[0], mnd[1], mnd[2]) + r * omega.cross(&p1);
            let ext = tau - dnu - v.gvect(&eta);
            let force = r * Vector3::new(ext[0], ext[1], ext[2]);
            assert!(
                (rate - force).norm() < 1e-9 * (1.0 + force.norm()),
                "{rate:?} vs {force:?}"
            );
        }
    }

    /// `step` over dt in n substeps is n RK4 steps of dt/n, and the held τ and current enter.
    #[test]
    fn substeps_split_the_interval() {
        let v = Fossen6::odin();
        let x0 = tumbling_start();
        let tau = Vector6::new(5.0, -3.0, 2.0, 0.5, -0.4, 0.3);
        let vc = Vector3::new(0.2, -0.1, 0.05);
        let once = step(&v, &x0, &tau, &vc, 0.2, 4).unwrap();
        let mut x = x0;
        for _ in 0..4 {
            x = rk4(|y| derivative(&v, y, &tau, &vc), &x, 0.05).unwrap();
        }
        assert_eq!(once, x);
        // four substeps differ from one RK4 step over the whole interval
        let coarse = step(&v, &x0, &tau, &vc, 0.2, 1).unwrap();
        assert!((coarse.nu - once.nu).norm() > 1e-9);
        let without = step(&v, &x0, &Vector6::zeros(), &Vector3::zeros(), 0.2, 4).unwrap();
        assert!((without.nu - once.nu).norm() > 1e-3);
    }

    #[test]
    fn neutrally_buoyant_vehicle_at_rest_stays_at_rest() {
        let mut p = Fossen6Params::odin();
        p.buoyancy = p.weight;
        let v = Fossen6::new(p).unwrap();
        let x0 = PlantState {
            eta: Vector6::new(1.0, 2.0, 3.0, 0.0, 0.0, 0.7),
            nu: Vector6::zeros(),
        };
        let mut x = x0;
        for _ in 0..1000 {
            x = step(&v, &x, &Vector6::zeros(), &Vector3::zeros(), 0.01, 1).unwrap();
        }
        assert!((x.eta - x0.eta).norm() < 1e-12 && x.nu.norm() < 1e-12);
    }

    #[test]
    fn damped_rolled_vehicle_rights_itself() {
        let v = Fossen6::odin();
        let mut x = PlantState {
            eta: Vector6::new(0.0, 0.0, 0.0, 0.4, -0.3, 0.0),
            nu: Vector6::zeros(),
        };
        for _ in 0..6000 {
            x = step(
                &v,
                &x,
                &Vector6::new(0.0, 0.0, -10.0, 0.0, 0.0, 0.0),
                &Vector3::zeros(),
                0.01,
                1,
            )
            .unwrap();
        }
        assert!(
            x.eta[3].abs() < 0.01 && x.eta[4].abs() < 0.01,
            "{:?}",
            x.eta
        );
    }
}
