//! Kinematics of Eq. 1: η̇ = J(η) ν, with η = [x, y, z, φ, θ, ψ] in the earth frame (NED,
//! ZYX Euler angles, rad) and ν = [u, v, w, p, q, r] in the body frame. Fossen (2011) §2.2.

use crate::error::{AuvError, Result};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// |cos θ| below which `Tzyx` is treated as singular (θ within ≈ 5.7e-5° of ±90°).
pub const COS_THETA_MIN: f64 = 1e-6;

/// Skew-symmetric matrix S(a) with S(a) b = a × b (Fossen 2011, Eq. 2.9).
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// Rotation matrix body → NED, R_zyx(φ, θ, ψ) = R_z(ψ) R_y(θ) R_x(φ) (Fossen 2011, Eq. 2.18).
#[allow(non_snake_case)]
#[inline]
pub fn Rzyx(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    Trig::of_angles(phi, theta, psi).rzyx()
}

/// Angular-velocity transformation T_θ(φ, θ): [φ̇, θ̇, ψ̇] = T ω (Fossen 2011, Eq. 2.29).
/// Singular at θ = ±90°: returns [`AuvError::Singular`] there.
#[allow(non_snake_case)]
#[inline]
pub fn Tzyx(phi: f64, theta: f64) -> Result<Matrix3<f64>> {
    Trig::of_angles(phi, theta, 0.0).tzyx(theta)
}

/// Inverse of `Tzyx`, defined everywhere: ω = T⁻¹ [φ̇, θ̇, ψ̇] (Fossen 2011, Eq. 2.28).
#[allow(non_snake_case)]
#[inline]
pub fn Tzyx_inv(phi: f64, theta: f64) -> Matrix3<f64> {
    Trig::of_angles(phi, theta, 0.0).tzyx_inv()
}

#[inline]
fn block_diag(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix6<f64> {
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(a);
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(b);
    j
}

/// J(η) = diag(R_zyx, T_θ) (Eq. 1; Fossen 2011, Eq. 2.40).
#[allow(non_snake_case)]
pub fn J(eta: &Vector6<f64>) -> Result<Matrix6<f64>> {
    let t = Tzyx(eta[3], eta[4])?;
    Ok(block_diag(&Rzyx(eta[3], eta[4], eta[5]), &t))
}

/// J(η)⁻¹ = diag(R_zyxᵀ, T_θ⁻¹), defined for every attitude.
#[allow(non_snake_case)]
pub fn J_inv(eta: &Vector6<f64>) -> Matrix6<f64> {
    block_diag(
        &Rzyx(eta[3], eta[4], eta[5]).transpose(),
        &Tzyx_inv(eta[3], eta[4]),
    )
}

/// J̇(η, ν) = diag(R S(ω), Ṫ_θ), with Ṫ = ∂T/∂φ φ̇ + ∂T/∂θ θ̇ and [φ̇, θ̇, ψ̇] = T ω.
#[allow(non_snake_case)]
pub fn J_dot(eta: &Vector6<f64>, nu: &Vector6<f64>) -> Result<Matrix6<f64>> {
    let tr = Trig::of(eta);
    let t = tr.tzyx(eta[4])?;
    let omega = Vector3::new(nu[3], nu[4], nu[5]);
    let r_dot = tr.rzyx() * skew(&omega);
    Ok(block_diag(&r_dot, &tr.tzyx_dot(&(t * omega))))
}

/// sin/cos of the Euler angles, computed once and shared by R, T, T⁻¹, J̇ and g(η).
#[derive(Clone, Copy, Debug)]
pub struct Trig {
    pub sphi: f64,
    pub cphi: f64,
    pub sth: f64,
    pub cth: f64,
    pub spsi: f64,
    pub cpsi: f64,
}

impl Trig {
    /// From η = [.., φ, θ, ψ].
    #[inline]
    pub fn of(eta: &Vector6<f64>) -> Self {
        Self::of_angles(eta[3], eta[4], eta[5])
    }

    /// From the three angles (rad).
    #[inline]
    pub fn of_angles(phi: f64, theta: f64, psi: f64) -> Self {
        let (sphi, cphi) = phi.sin_cos();
        let (sth, cth) = theta.sin_cos();
        let (spsi, cpsi) = psi.sin_cos();
        Trig {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        }
    }

    /// Ṫ_θ = ∂T/∂φ φ̇ + ∂T/∂θ θ̇ for the Euler-angle rates `rates` = [φ̇, θ̇, ψ̇].
    #[inline]
    pub fn tzyx_dot(&self, rates: &Vector3<f64>) -> Matrix3<f64> {
        let (sphi, cphi, sth, cth) = (self.sphi, self.cphi, self.sth, self.cth);
        let tth = sth / cth;
        let c2 = cth * cth;
        let dt_dphi = Matrix3::new(
            0.0,
            cphi * tth,
            -sphi * tth,
            0.0,
            -sphi,
            -cphi,
            0.0,
            cphi / cth,
            -sphi / cth,
        );
        let dt_dtheta = Matrix3::new(
            0.0,
            sphi / c2,
            cphi / c2,
            0.0,
            0.0,
            0.0,
            0.0,
            sphi * sth / c2,
            cphi * sth / c2,
        );
        dt_dphi * rates[0] + dt_dtheta * rates[1]
    }

    /// R_zyx (same as [`Rzyx`]).
    #[inline]
    pub fn rzyx(&self) -> Matrix3<f64> {
        let Trig {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        } = *self;
        Matrix3::new(
            cpsi * cth,
            -spsi * cphi + cpsi * sth * sphi,
            spsi * sphi + cpsi * cphi * sth,
            spsi * cth,
            cpsi * cphi + sphi * sth * spsi,
            -cpsi * sphi + sth * spsi * cphi,
            -sth,
            cth * sphi,
            cth * cphi,
        )
    }

    /// T_θ (same as [`Tzyx`]), an error at the singularity.
    #[inline]
    pub fn tzyx(&self, theta: f64) -> Result<Matrix3<f64>> {
        let (sphi, cphi, sth, cth) = (self.sphi, self.cphi, self.sth, self.cth);
        if cth.abs() < COS_THETA_MIN || !cth.is_finite() {
            return Err(AuvError::Singular {
                theta,
                margin: COS_THETA_MIN,
            });
        }
        let tth = sth / cth;
        Ok(Matrix3::new(
            1.0,
            sphi * tth,
            cphi * tth,
            0.0,
            cphi,
            -sphi,
            0.0,
            sphi / cth,
            cphi / cth,
        ))
    }

    /// T_θ⁻¹ (same as [`Tzyx_inv`]).
    #[inline]
    pub fn tzyx_inv(&self) -> Matrix3<f64> {
        let (sphi, cphi, sth, cth) = (self.sphi, self.cphi, self.sth, self.cth);
        Matrix3::new(
            1.0,
            0.0,
            -sth,
            0.0,
            cphi,
            cth * sphi,
            0.0,
            -sphi,
            cth * cphi,
        )
    }
}

/// J, J⁻¹ and J̇ν from one evaluation of the trigonometric functions (the controller's
/// per-step kinematics).
#[allow(non_snake_case)]
pub fn J_all(
    eta: &Vector6<f64>,
    nu: &Vector6<f64>,
) -> Result<(Matrix6<f64>, Matrix6<f64>, Vector6<f64>)> {
    J_all_trig(&Trig::of(eta), eta, nu)
}

/// [`J_all`] from the trigonometric functions `tr` of η (shared with g(η)).
#[allow(non_snake_case)]
#[inline]
pub fn J_all_trig(
    tr: &Trig,
    eta: &Vector6<f64>,
    nu: &Vector6<f64>,
) -> Result<(Matrix6<f64>, Matrix6<f64>, Vector6<f64>)> {
    let r = tr.rzyx();
    let t = tr.tzyx(eta[4])?;
    let j = block_diag(&r, &t);
    let j_inv = block_diag(&r.transpose(), &tr.tzyx_inv());
    let omega = Vector3::new(nu[3], nu[4], nu[5]);
    let t_dot = tr.tzyx_dot(&(t * omega));
    let v1 = Vector3::new(nu[0], nu[1], nu[2]);
    // J̇ν = [R S(ω) v1, Ṫ ω]
    let top = r * omega.cross(&v1);
    let bot = t_dot * omega;
    Ok((
        j,
        j_inv,
        Vector6::new(top[0], top[1], top[2], bot[0], bot[1], bot[2]),
    ))
}

/// R_zyx = R_z(ψ) R_y(θ) R_x(φ), composed from the elementary rotations typed out (Fossen
/// 2011, §2.2): the tests' independent rotation.
#[cfg(test)]
pub(crate) fn rotation_by_hand(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    let (s, c) = (f64::sin, f64::cos);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, c(phi), -s(phi), 0.0, s(phi), c(phi));
    let ry = Matrix3::new(
        c(theta),
        0.0,
        s(theta),
        0.0,
        1.0,
        0.0,
        -s(theta),
        0.0,
        c(theta),
    );
    let rz = Matrix3::new(c(psi), -s(psi), 0.0, s(psi), c(psi), 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn eta_of(phi: f64, theta: f64, psi: f64) -> Vector6<f64> {
        Vector6::new(1.0, -2.0, 3.0, phi, theta, psi)
    }

    proptest! {
        #[test]
        fn rotation_is_orthogonal(phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -6.0f64..6.0) {
            let r = Rzyx(phi, theta, psi);
            let i = r.transpose() * r;
            prop_assert!((i - Matrix3::identity()).norm() < 1e-12);
            prop_assert!((r.determinant() - 1.0).abs() < 1e-12);
        }

        #[test]
        fn j_times_j_inv_is_identity(phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -6.0f64..6.0) {
            let eta = eta_of(phi, theta, psi);
            let prod = J(&eta).unwrap() * J_inv(&eta);
            prop_assert!((prod - Matrix6::identity()).norm() < 1e-9);
        }

        #[test]
        fn j_dot_matches_finite_differences(
            phi in -1.5f64..1.5, theta in -1.2f64..1.2, psi in -3.0f64..3.0,
            p in -1.0f64..1.0, q in -1.0f64..1.0, r in -1.0f64..1.0,
        ) {
            let eta = eta_of(phi, theta, psi);
            let nu = Vector6::new(0.3, -0.2, 0.1, p, q, r);
            let h = 1e-6;
            let eta_dot = J(&eta).unwrap() * nu;
            let jp = J(&(eta + eta_dot * h)).unwrap();
            let jm = J(&(eta - eta_dot * h)).unwrap();
            let fd = (jp - jm) / (2.0 * h);
            let an = J_dot(&eta, &nu).unwrap();
            prop_assert!((fd - an).norm() < 1e-6 * (1.0 + an.norm()), "fd {fd} an {an}");
        }
    }

    #[test]
    fn j_all_matches_the_separate_functions() {
        let eta = eta_of(0.3, -0.4, 1.2);
        let nu = Vector6::new(0.3, -0.2, 0.1, 0.2, -0.5, 0.4);
        let (j, ji, jdn) = J_all(&eta, &nu).unwrap();
        assert_relative_eq!(j, J(&eta).unwrap(), epsilon = 1e-14);
        assert_relative_eq!(ji, J_inv(&eta), epsilon = 1e-14);
        assert_relative_eq!(jdn, J_dot(&eta, &nu).unwrap() * nu, epsilon = 1e-13);
    }

    /// R_zyx = R_z(ψ) R_y(θ) R_x(φ) from the elementary rotations, and T_θ of Fossen (2011),
    /// Eq. 2.29, typed: [[1, sφ tθ, cφ tθ], [0, cφ, −sφ], [0, sφ/cθ, cφ/cθ]]; J = diag(R, T).
    #[test]
    fn rotation_and_t_by_hand() {
        let (s, c) = (f64::sin, f64::cos);
        for (phi, theta, psi) in [(0.3, -0.4, 1.2), (-2.5, 1.1, -0.6), (0.0, 0.0, 2.0)] {
            let r = rotation_by_hand(phi, theta, psi);
            assert_relative_eq!(Rzyx(phi, theta, psi), r, epsilon = 1e-14);
            let t = Matrix3::new(
                1.0,
                s(phi) * theta.tan(),
                c(phi) * theta.tan(),
                0.0,
                c(phi),
                -s(phi),
                0.0,
                s(phi) / c(theta),
                c(phi) / c(theta),
            );
            assert_relative_eq!(Tzyx(phi, theta).unwrap(), t, epsilon = 1e-13);
            assert_relative_eq!(
                Tzyx_inv(phi, theta),
                t.try_inverse().unwrap(),
                epsilon = 1e-12
            );
            let eta = eta_of(phi, theta, psi);
            let j = J(&eta).unwrap();
            assert_relative_eq!(j.fixed_view::<3, 3>(0, 0).into_owned(), r, epsilon = 1e-14);
            assert_relative_eq!(j.fixed_view::<3, 3>(3, 3).into_owned(), t, epsilon = 1e-13);
            assert_eq!(
                j.fixed_view::<3, 3>(0, 3).norm() + j.fixed_view::<3, 3>(3, 0).norm(),
                0.0
            );
            assert_relative_eq!(J_inv(&eta), j.try_inverse().unwrap(), epsilon = 1e-12);
        }
    }

    #[test]
    fn skew_is_cross_product() {
        let a = Vector3::new(1.0, 2.0, 3.0);
        let b = Vector3::new(-0.5, 0.25, 4.0);
        assert_relative_eq!(skew(&a) * b, a.cross(&b), epsilon = 1e-14);
    }

    #[test]
    fn tzyx_singular_at_90_degrees() {
        let err = Tzyx(0.1, std::f64::consts::FRAC_PI_2).unwrap_err();
        assert!(matches!(err, AuvError::Singular { .. }));
        assert!(J(&eta_of(0.0, -std::f64::consts::FRAC_PI_2, 0.0)).is_err());
        assert!(Tzyx(0.1, 1.55).is_ok());
    }

    #[test]
    fn tzyx_inverse() {
        let t = Tzyx(0.4, -0.7).unwrap();
        assert_relative_eq!(
            t * Tzyx_inv(0.4, -0.7),
            Matrix3::identity(),
            epsilon = 1e-12
        );
    }
}
