//! The piecewise, (n−1)-times differentiable function P_{n,ε} of Eq. 3 and the smooth sign
//! function sgn_ε of Eq. 13, with their derivatives. Scalar functions; the controller applies
//! them elementwise, each DOF with its own ε.

use std::f64::consts::FRAC_PI_2;

/// Largest exponent k(|z|−ε) evaluated; beyond it exp() is clamped so that P stays finite
/// (exp(600) ≈ 3.8e260). A run that gets there has diverged and is stopped by the simulation.
pub const MAX_EXPONENT: f64 = 600.0;

const INV_FACTORIAL: [f64; 5] = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0];

/// exp(k(|z|−ε)) for |z| ≥ ε (the P_0 of dP_1/dz = (k P_1 + P_0) sign z), 0 inside the region.
#[inline]
pub fn p0(z: f64, eps: f64, k: f64) -> f64 {
    let d = z.abs() - eps;
    if d >= 0.0 {
        (k * d).min(MAX_EXPONENT).exp()
    } else {
        0.0
    }
}

/// P_{n,ε}(z) = exp(k(|z|−ε)) (|z|−ε)ⁿ / n! for |z| ≥ ε, else 0 (Eq. 3). `n` ≤ 4.
#[inline]
pub fn p(n: usize, z: f64, eps: f64, k: f64) -> f64 {
    let d = z.abs() - eps;
    if d >= 0.0 {
        (k * d).min(MAX_EXPONENT).exp() * d.powi(n as i32) * INV_FACTORIAL[n]
    } else {
        0.0
    }
}

/// All of P_0..P_3 at once (one exponential): `[P0, P1, P2, P3]`.
#[inline]
pub fn p_all(z: f64, eps: f64, k: f64) -> [f64; 4] {
    let d = z.abs() - eps;
    if d >= 0.0 {
        let e = (k * d).min(MAX_EXPONENT).exp();
        [e, e * d, e * d * d * 0.5, e * d * d * d / 6.0]
    } else {
        [0.0; 4]
    }
}

/// dP_{n,ε}/dz = (k P_n + P_{n−1}) sign(z) (text after Eq. 3; generalised derivative), n ≥ 1.
#[inline]
pub fn dp(n: usize, z: f64, eps: f64, k: f64) -> f64 {
    assert!(n >= 1, "dp needs n >= 1");
    let prev = if n == 1 {
        p0(z, eps, k)
    } else {
        p(n - 1, z, eps, k)
    };
    (k * p(n, z, eps, k) + prev) * z.signum()
}

/// sgn_ε(z) of Eq. 13: sign(z) for |z| ≥ ε, sin(π/2 · cos(π/2 · (z−ε)/ε)) inside.
#[inline]
pub fn sgn_eps(z: f64, eps: f64) -> f64 {
    if z.abs() >= eps {
        z.signum()
    } else {
        let th = FRAC_PI_2 * (z - eps) / eps;
        (FRAC_PI_2 * th.cos()).sin()
    }
}

/// d sgn_ε / dz: 0 for |z| ≥ ε, cos(π/2 cos θ) · (π/2)(−sin θ) · π/(2ε) inside, θ = π/2 (z−ε)/ε.
#[inline]
pub fn dsgn_eps(z: f64, eps: f64) -> f64 {
    if z.abs() >= eps {
        0.0
    } else {
        let th = FRAC_PI_2 * (z - eps) / eps;
        (FRAC_PI_2 * th.cos()).cos() * FRAC_PI_2 * (-th.sin()) * (FRAC_PI_2 / eps)
    }
}

/// (sgn_ε(z), d sgn_ε/dz) together, sharing the trigonometric functions (two sin_cos
/// instead of five calls): the controller's per-step form of Eq. 13.
#[inline]
pub fn sgn_eps_and_derivative(z: f64, eps: f64) -> (f64, f64) {
    if z.abs() >= eps {
        (z.signum(), 0.0)
    } else {
        let th = FRAC_PI_2 * (z - eps) / eps;
        let (s_th, c_th) = th.sin_cos();
        let (s_in, c_in) = (FRAC_PI_2 * c_th).sin_cos();
        (s_in, c_in * FRAC_PI_2 * (-s_th) * (FRAC_PI_2 / eps))
    }
}

/// V1 = Σᵢ P_{3,ε1,i}(z1,i) (Eq. 11): the first Lyapunov function of the backstepping design,
/// zero while z1 is inside its region.
pub fn v1(z1: &[f64], eps1: &[f64], k: f64) -> f64 {
    z1.iter().zip(eps1).map(|(z, e)| p(3, *z, *e, k)).sum()
}

/// V̇1 = Σᵢ dP3/dz(z1,i) ż1,i (Eq. 12, in vector form Eq. 14), with dP3/dz = (kP3 + P2) sign(z):
/// the term whose gradient kP3 + P2 the virtual control α of Eq. 15 is built on.
pub fn v1_dot(z1: &[f64], z1_dot: &[f64], eps1: &[f64], k: f64) -> f64 {
    (0..z1.len())
        .map(|i| dp(3, z1[i], eps1[i], k) * z1_dot[i])
        .sum()
}

/// V2 = V1 + Σᵢ P_{2,ε2,i}(z2,i) (Eq. 16).
pub fn v2(z1: &[f64], z2: &[f64], eps1: &[f64], eps2: &[f64], k: f64) -> f64 {
    v1(z1, eps1, k)
        + z2.iter()
            .zip(eps2)
            .map(|(z, e)| p(2, *z, *e, k))
            .sum::<f64>()
}

/// V̇2 = V̇1 + Σᵢ dP2/dz(z2,i) ż2,i (Eq. 17; Eq. 18 is this with the model of Eq. 7 substituted
/// for ż2), with dP2/dz = (kP2 + P1) sign(z): the term kP2 + P1 that drives the adaptive laws
/// of Eq. 20.
#[allow(clippy::too_many_arguments)]
pub fn v2_dot(
    z1: &[f64],
    z1_dot: &[f64],
    z2: &[f64],
    z2_dot: &[f64],
    eps1: &[f64],
    eps2: &[f64],
    k: f64,
) -> f64 {
    v1_dot(z1, z1_dot, eps1, k)
        + (0..z2.len())
            .map(|i| dp(2, z2[i], eps2[i], k) * z2_dot[i])
            .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn fd(f: impl Fn(f64) -> f64, z: f64, h: f64) -> f64 {
        (f(z + h) - f(z - h)) / (2.0 * h)
    }

    #[test]
    fn lyapunov_functions_vanish_in_the_region_and_their_rates_match_finite_differences() {
        let (eps1, eps2, k) = ([0.3, 0.15], [0.5, 0.25], 1.0);
        assert_eq!(v1(&[0.2, -0.1], &eps1, k), 0.0);
        assert_eq!(v2(&[0.2, -0.1], &[0.4, 0.2], &eps1, &eps2, k), 0.0);
        assert!(
            v1(&[0.5, 0.0], &eps1, k) > 0.0 && v2(&[0.0, 0.0], &[0.0, -0.6], &eps1, &eps2, k) > 0.0
        );
        // along z(t) = z0 + t ż: dV/dt at t = 0 against a central difference
        let (z1, z1d, z2, z2d) = ([0.7, -0.4], [-0.3, 0.8], [-0.9, 0.5], [0.6, 0.2]);
        let at = |t: f64| {
            let a = [z1[0] + t * z1d[0], z1[1] + t * z1d[1]];
            let b = [z2[0] + t * z2d[0], z2[1] + t * z2d[1]];
            (v1(&a, &eps1, k), v2(&a, &b, &eps1, &eps2, k))
        };
        let h = 1e-6;
        let (p1, p2) = at(h);
        let (m1, m2) = at(-h);
        let fd1 = (p1 - m1) / (2.0 * h);
        let fd2 = (p2 - m2) / (2.0 * h);
        assert!(
            (v1_dot(&z1, &z1d, &eps1, k) - fd1).abs() < 1e-6 * (1.0 + fd1.abs()),
            "{fd1}"
        );
        let an2 = v2_dot(&z1, &z1d, &z2, &z2d, &eps1, &eps2, k);
        assert!(
            (an2 - fd2).abs() < 1e-6 * (1.0 + fd2.abs()),
            "{an2} vs {fd2}"
        );
    }

    #[test]
    fn p_zero_inside_and_positive_outside() {
        for n in 1..=3 {
            assert_eq!(p(n, 0.29, 0.3, 1.0), 0.0);
            assert_eq!(p(n, -0.1, 0.3, 1.0), 0.0);
            assert!(p(n, 0.5, 0.3, 1.0) > 0.0);
            assert!(p(n, -0.5, 0.3, 1.0) > 0.0);
            assert_eq!(p(n, 0.5, 0.3, 1.0), p(n, -0.5, 0.3, 1.0));
        }
        assert!((p_all(0.7, 0.3, 2.0)[3] - p(3, 0.7, 0.3, 2.0)).abs() < 1e-15);
    }

    #[test]
    fn p_is_n_minus_1_times_differentiable_at_the_boundary() {
        // P_n and its derivatives up to order n-1 vanish on both sides of |z| = eps.
        let (eps, k, h) = (0.3, 1.0, 1e-5);
        for &side in &[1.0, -1.0] {
            let zb = side * eps;
            for n in 1..=3 {
                // value continuous
                assert!((p(n, zb + h, eps, k) - p(n, zb - h, eps, k)).abs() < 1e-4);
            }
            for n in 2..=3 {
                // first derivative continuous (n >= 2): one-sided FD on each side agree (both ~0)
                let out = (p(n, zb + side * 2.0 * h, eps, k) - p(n, zb + side * h, eps, k)) / h;
                let inn = (p(n, zb - side * h, eps, k) - p(n, zb - side * 2.0 * h, eps, k)) / h;
                assert!((out - inn).abs() < 1e-4, "n={n} out={out} in={inn}");
                assert!(dp(n, zb, eps, k).abs() < 1e-12);
            }
            // second derivative of P3 continuous: dp(3) is C1 across the boundary
            let d_out = fd(|z| dp(3, z, eps, k), zb + side * 3.0 * h, h);
            let d_in = fd(|z| dp(3, z, eps, k), zb - side * 3.0 * h, h);
            assert!((d_out - d_in).abs() < 1e-3, "P3'' out {d_out} in {d_in}");
            // P1 itself has a kink: derivative jumps from 0 to exp(0) = 1
            assert!((dp(1, zb + side * h, eps, k).abs() - 1.0).abs() < 1e-3);
        }
    }

    proptest! {
        #[test]
        fn dp_matches_finite_differences(z in -3.0f64..3.0, eps in 0.05f64..1.0, k in 0.1f64..3.0, n in 1usize..=3) {
            prop_assume!((z.abs() - eps).abs() > 1e-3);
            let num = fd(|x| p(n, x, eps, k), z, 1e-6);
            let an = dp(n, z, eps, k);
            prop_assert!((num - an).abs() < 1e-5 * (1.0 + an.abs()), "num {num} an {an}");
        }

        #[test]
        fn sgn_eps_bounded_odd_continuous(z in -2.0f64..2.0, eps in 0.01f64..1.0) {
            let s = sgn_eps(z, eps);
            prop_assert!(s.abs() <= 1.0 + 1e-15);
            prop_assert!((s + sgn_eps(-z, eps)).abs() < 1e-12);
            let h = 1e-9 * eps;
            prop_assert!((sgn_eps(z + h, eps) - s).abs() < 1e-6);
        }

        #[test]
        fn dsgn_matches_finite_differences(z in -0.99f64..0.99, eps in 0.05f64..1.0) {
            let zz = z * eps;
            let num = fd(|x| sgn_eps(x, eps), zz, 1e-7 * eps);
            let an = dsgn_eps(zz, eps);
            prop_assert!((num - an).abs() < 1e-5 * (1.0 + an.abs()) / eps, "num {num} an {an}");
        }

        #[test]
        fn p_never_overflows(z in -1e6f64..1e6, k in 0.1f64..10.0) {
            for n in 0..=3 {
                prop_assert!(p(n, z, 0.3, k).is_finite());
            }
        }
    }

    proptest! {
        #[test]
        fn combined_form_matches(z in -2.0f64..2.0, eps in 0.01f64..1.0) {
            let (s, d) = sgn_eps_and_derivative(z, eps);
            prop_assert!((s - sgn_eps(z, eps)).abs() < 1e-15);
            prop_assert!((d - dsgn_eps(z, eps)).abs() < 1e-12 * (1.0 + d.abs()));
        }
    }

    #[test]
    fn sgn_eps_limits() {
        let eps = 0.3;
        assert!((sgn_eps(eps - 1e-12, eps) - 1.0).abs() < 1e-9);
        assert!((sgn_eps(-eps + 1e-12, eps) + 1.0).abs() < 1e-9);
        assert_eq!(sgn_eps(eps, eps), 1.0);
        assert_eq!(sgn_eps(-eps, eps), -1.0);
        assert!(sgn_eps(0.0, eps).abs() < 1e-15);
        assert_eq!(sgn_eps(5.0, eps), 1.0);
        // the derivative vanishes at both edges, so sgn_eps is C1 across |z| = eps
        assert!(dsgn_eps(eps - 1e-12, eps).abs() < 1e-6);
        assert!(dsgn_eps(-eps + 1e-12, eps).abs() < 1e-6);
        assert!(dsgn_eps(0.0, eps) > 0.0);
    }
}
