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
