//! The reference model of Eq. 9: a critically-shaped second-order filter per DOF,
//! η̈_R = ω_n² (η_d − η_R) − 2 ξ ω_n η̇_R, with η_R(0) = η_d(0), η̇_R(0) = 0.

use nalgebra::SVector;

/// State (η_R, η̇_R) and parameters (ω_n in rad/s, ξ) of Eq. 9.
#[derive(Clone, Debug)]
pub struct ReferenceModel<const N: usize> {
    pub omega_n: f64,
    pub xi: f64,
    pub eta_r: SVector<f64, N>,
    pub eta_r_dot: SVector<f64, N>,
}

impl<const N: usize> ReferenceModel<N> {
    /// Start at rest on `eta_d0`.
    pub fn new(omega_n: f64, xi: f64, eta_d0: SVector<f64, N>) -> Self {
        ReferenceModel {
            omega_n,
            xi,
            eta_r: eta_d0,
            eta_r_dot: SVector::zeros(),
        }
    }

    /// η̈_R for the input `eta_d` (Eq. 9).
    #[inline]
    pub fn accel(&self, eta_d: &SVector<f64, N>) -> SVector<f64, N> {
        self.accel_at(&self.eta_r, &self.eta_r_dot, eta_d)
    }

    #[inline]
    fn accel_at(
        &self,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        eta_d: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        (eta_d - x) * (self.omega_n * self.omega_n) - v * (2.0 * self.xi * self.omega_n)
    }

    /// Advance by `dt` with `eta_d` held (one classic RK4 step of the linear system).
    #[inline]
    pub fn step(&mut self, eta_d: &SVector<f64, N>, dt: f64) {
        let (x, v) = (self.eta_r, self.eta_r_dot);
        let k1x = v;
        let k1v = self.accel_at(&x, &v, eta_d);
        let (x2, v2) = (x + k1x * (dt / 2.0), v + k1v * (dt / 2.0));
        let k2x = v2;
        let k2v = self.accel_at(&x2, &v2, eta_d);
        let (x3, v3) = (x + k2x * (dt / 2.0), v + k2v * (dt / 2.0));
        let k3x = v3;
        let k3v = self.accel_at(&x3, &v3, eta_d);
        let (x4, v4) = (x + k3x * dt, v + k3v * dt);
        let k4x = v4;
        let k4v = self.accel_at(&x4, &v4, eta_d);
        self.eta_r = x + (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (dt / 6.0);
        self.eta_r_dot = v + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn step_response_matches_closed_form() {
        // ξ = 0.7, ω_n = 3: unit step, compare with the analytic underdamped response
        let (wn, xi) = (3.0, 0.7);
        let mut r = ReferenceModel::new(wn, xi, Vector1::new(0.0));
        let dt = 0.01;
        let wd = wn * (1.0f64 - xi * xi).sqrt();
        for k in 1..=300 {
            r.step(&Vector1::new(1.0), dt);
            let t = k as f64 * dt;
            let exact =
                1.0 - (-xi * wn * t).exp() * ((wd * t).cos() + xi * wn / wd * (wd * t).sin());
            assert!((r.eta_r[0] - exact).abs() < 1e-8, "t={t}");
        }
    }
}
