//! Small fixed-size Kalman filter channels and the χ² gate (Bar-Shalom, Li & Kirubarajan 2001,
//! §5.2 and §5.4): prediction x⁺ = F x + u, P⁺ = F P Fᵀ + Q; scalar measurement update with the
//! innovation y = z − h·x, S = hᵀ P h + r, gain K = P h / S, and the Joseph form
//! P = (I − K hᵀ) P (I − K hᵀ)ᵀ + K r Kᵀ (symmetric and positive whatever the rounding).

use nalgebra::{SMatrix, SVector};

/// An S-state channel, e.g. [position, velocity, DVL velocity bias] or [angle, gyro bias].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kf<const S: usize> {
    pub x: SVector<f64, S>,
    pub p: SMatrix<f64, S, S>,
}

/// A two-state channel.
pub type Kf2 = Kf<2>;
/// A three-state channel.
pub type Kf3 = Kf<3>;

/// The innovation of a scalar measurement: y and its variance S.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Innovation {
    pub y: f64,
    pub s: f64,
}

impl Innovation {
    /// The normalised innovation squared y²/S (χ² with one degree of freedom when the filter is
    /// consistent).
    #[inline]
    pub fn nis(&self) -> f64 {
        self.y * self.y / self.s
    }
    /// y/√S (N(0, 1) when the filter is consistent).
    #[inline]
    pub fn normalised(&self) -> f64 {
        self.y / self.s.sqrt()
    }
}

impl<const S: usize> Kf<S> {
    /// A channel at `x` with diagonal covariance `var`.
    pub fn new(x: SVector<f64, S>, var: SVector<f64, S>) -> Self {
        Kf {
            x,
            p: SMatrix::from_diagonal(&var),
        }
    }

    /// x ← F x + u, P ← F P Fᵀ + Q.
    #[inline]
    pub fn predict(&mut self, f: &SMatrix<f64, S, S>, u: &SVector<f64, S>, q: &SMatrix<f64, S, S>) {
        self.x = f * self.x + u;
        self.p = f * self.p * f.transpose() + q;
    }

    /// The innovation of a measurement z of h·x with noise variance r; `wrap` maps y to the
    /// smallest signed angle.
    #[inline]
    pub fn innovation(&self, h: &SVector<f64, S>, z: f64, r: f64, wrap: bool) -> Innovation {
        let mut y = z - h.dot(&self.x);
        if wrap {
            y = crate::guidance::ssa(y);
        }
        Innovation {
            y,
            s: (self.p * h).dot(h) + r,
        }
    }

    /// The innovation variance and the state–measurement covariance of a measurement
    /// z = H x(t − L) + n (variance r) of the state L earlier, written as a measurement of the
    /// current state through h = F_Lᵀ⁻¹ Hᵀ (F_L the transition over the lag): with no other
    /// measurement fused during the lag, x(t) = F_L x(t − L) + w (Cov w = Q_L, the lag's
    /// accumulated process noise), so Cov(x(t), z) = F_L P(t − L) Hᵀ = (P − Q_L) h and
    /// S = hᵀ (P − Q_L) h + r (the exact update of a delayed measurement: Larsen et al. 1998;
    /// Bar-Shalom 2002, the one-step-lag out-of-sequence update). Adding hᵀ Q_L h to r
    /// instead counts the lag's noise twice. None when P − Q_L is not positive semi-definite
    /// (a measurement fused during the lag made P smaller than the lag's noise): the exact
    /// form does not apply.
    #[inline]
    pub fn delayed_covariance(
        &self,
        h: &SVector<f64, S>,
        r: f64,
        q_lag: &SMatrix<f64, S, S>,
    ) -> Option<(f64, SVector<f64, S>)> {
        let pm = self.p - q_lag;
        // positive semi-definite up to rounding: Cholesky of pm + ε I
        let eps = 1e-15 * (1.0 + self.p.trace());
        (pm + SMatrix::<f64, S, S>::identity() * eps).cholesky()?;
        let c = pm * h;
        Some((h.dot(&c) + r, c))
    }

    /// Apply an innovation `inn` whose state–measurement covariance is `c` (from
    /// [`Self::delayed_covariance`]): x += c y / S, P −= c cᵀ / S (symmetrised).
    #[inline]
    pub fn update_with_covariance(&mut self, c: &SVector<f64, S>, inn: &Innovation) {
        self.x += c * (inn.y / inn.s);
        self.p -= c * c.transpose() / inn.s;
        self.p = (self.p + self.p.transpose()) * 0.5;
    }

    /// Apply an innovation `inn` of h·x with noise variance r (Joseph form).
    #[inline]
    pub fn update(&mut self, h: &SVector<f64, S>, inn: &Innovation, r: f64) {
        let k = self.p * h / inn.s;
        self.x += k * inn.y;
        let a = SMatrix::<f64, S, S>::identity() - k * h.transpose();
        self.p = a * self.p * a.transpose() + k * k.transpose() * r;
    }
}

/// A one-state channel (an angular rate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kf1 {
    pub x: f64,
    pub p: f64,
}

impl Kf1 {
    #[inline]
    pub fn predict(&mut self, u: f64, q: f64) {
        self.x += u;
        self.p += q;
    }
    #[inline]
    pub fn innovation(&self, z: f64, r: f64) -> Innovation {
        Innovation {
            y: z - self.x,
            s: self.p + r,
        }
    }
    #[inline]
    pub fn update(&mut self, inn: &Innovation) {
        let k = self.p / inn.s;
        self.x += k * inn.y;
        self.p *= 1.0 - k;
    }
}

/// Inverse of the standard normal CDF (Acklam's rational approximation, relative error below
/// 1.2e-9 on (0, 1)).
#[allow(clippy::excessive_precision)] // the published coefficients, as printed
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.383577518672690e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-03,
        3.224671290700398e-01,
        2.445134137142996e+00,
        3.754408661907416e+00,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The complementary error function (Numerical Recipes' Chebyshev fit, relative error below
/// 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// The χ² CDF with 3 degrees of freedom: erf(√(x/2)) − √(2x/π) e^{−x/2}.
pub fn chi2_3_cdf(x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    1.0 - erfc((x / 2.0).sqrt()) - (2.0 * x / std::f64::consts::PI).sqrt() * (-x / 2.0).exp()
}

/// The χ² quantile with `k` degrees of freedom at probability `p`: exact for k = 1
/// (z²_{(1+p)/2}), k = 2 (−2 ln(1 − p)) and k = 3 (the closed-form CDF, bisected);
/// Wilson–Hilferty beyond.
pub fn chi2_quantile(k: usize, p: f64) -> f64 {
    match k {
        1 => normal_quantile(0.5 + 0.5 * p).powi(2),
        2 => -2.0 * (1.0 - p).ln(),
        3 => {
            let (mut lo, mut hi) = (0.0, 200.0);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if chi2_3_cdf(mid) < p {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        }
        _ => {
            let k = k as f64;
            let z = normal_quantile(p);
            let c = 2.0 / (9.0 * k);
            k * (1.0 - c + z * c.sqrt()).powi(3)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    #[test]
    fn chi2_quantiles_match_the_tables() {
        // Abramowitz & Stegun Table 26.8 / any chi-square table
        assert!((chi2_quantile(1, 0.999) - 10.828).abs() < 1e-3);
        assert!((chi2_quantile(1, 0.99) - 6.635).abs() < 1e-3);
        assert!((chi2_quantile(2, 0.999) - 13.816).abs() < 1e-3);
        assert!((chi2_quantile(3, 0.999) - 16.266).abs() < 1e-3);
        assert!((chi2_quantile(3, 0.95) - 7.815).abs() < 1e-3);
        assert!((chi2_quantile(4, 0.999) - 18.467).abs() < 0.3);
        assert!((normal_quantile(0.975) - 1.959964).abs() < 1e-6);
        assert!((normal_quantile(0.001) + 3.090232).abs() < 1e-6);
    }

    /// A constant-velocity channel observed in position equals the textbook filter computed by
    /// hand (the matrices written out), step by step.
    #[test]
    fn kf2_equals_the_closed_form_filter() {
        let (dt, q, r) = (0.1f64, 0.04, 0.25);
        let f = Matrix2::new(1.0, dt, 0.0, 1.0);
        let qm = Matrix2::new(dt.powi(3) / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt) * q;
        let h = Vector2::new(1.0, 0.0);
        let mut kf = Kf2::new(Vector2::new(0.0, 1.0), Vector2::new(1.0, 0.5));
        // by hand
        let (mut x0, mut x1) = (0.0f64, 1.0f64);
        let (mut p00, mut p01, mut p11) = (1.0f64, 0.0f64, 0.5f64);
        let zs = [0.3, 0.1, 0.45, 0.2, 0.7, 0.65, 0.9, 0.8];
        for z in zs {
            kf.predict(&f, &Vector2::zeros(), &qm);
            x0 += dt * x1;
            let (a00, a01, a11) = (
                p00 + 2.0 * dt * p01 + dt * dt * p11 + q * dt.powi(3) / 3.0,
                p01 + dt * p11 + q * dt * dt / 2.0,
                p11 + q * dt,
            );
            let inn = kf.innovation(&h, z, r, false);
            kf.update(&h, &inn, r);
            let s = a00 + r;
            let (k0, k1) = (a00 / s, a01 / s);
            let y = z - x0;
            x0 += k0 * y;
            x1 += k1 * y;
            p00 = (1.0 - k0) * a00;
            p01 = (1.0 - k0) * a01;
            p11 = a11 - k1 * a01;
            assert!((inn.s - s).abs() < 1e-12);
            assert!((kf.x[0] - x0).abs() < 1e-12 && (kf.x[1] - x1).abs() < 1e-12);
            assert!((kf.p[(0, 0)] - p00).abs() < 1e-12);
            assert!((kf.p[(0, 1)] - p01).abs() < 1e-12 && (kf.p[(1, 0)] - p01).abs() < 1e-12);
            assert!((kf.p[(1, 1)] - p11).abs() < 1e-12);
        }
    }

    /// A measurement of the state L steps back, fused through `delayed_covariance`, equals
    /// the stochastic-cloning filter written out by hand: the joint state [x(t), x(t − L)]
    /// with covariance [[P_t, F_L P_f], [P_f F_Lᵀ, P_f]], measured through [0, H].
    #[test]
    fn the_delayed_update_equals_the_cloned_state_filter() {
        let (dt, q, r) = (0.1f64, 0.04, 0.0025);
        let f = Matrix2::new(1.0, dt, 0.0, 0.95);
        let qm = Matrix2::new(dt.powi(3) / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt) * q;
        let hh = Vector2::new(0.0, 1.0); // a velocity of the past
        let pf = Matrix2::new(0.3, 0.05, 0.05, 0.2);
        let xf = Vector2::new(1.0, 0.5);
        for lag in 1..6usize {
            // propagate over the lag without measurements
            let (mut fl, mut ql) = (Matrix2::identity(), Matrix2::zeros());
            for _ in 0..lag {
                fl = f * fl;
                ql = f * ql * f.transpose() + qm;
            }
            let pt = fl * pf * fl.transpose() + ql;
            let xt = fl * xf;
            let z = 0.9;
            // by hand: the cloned state's gain on x(t) and its covariance
            let cov_tz = fl * pf * hh;
            let s = hh.dot(&(pf * hh)) + r;
            let y = z - hh.dot(&xf);
            let x_hand = xt + cov_tz * (y / s);
            let p_hand = pt - cov_tz * cov_tz.transpose() / s;
            // the channel: a measurement of x(t) through h = F_L⁻ᵀ Hᵀ
            let h = fl.transpose().try_inverse().unwrap() * hh;
            let mut kf = Kf2 { x: xt, p: pt };
            let (s2, c) = kf.delayed_covariance(&h, r, &ql).unwrap();
            assert!((s2 - s).abs() < 1e-12, "lag {lag}: S {s2} against {s}");
            // the same innovation: h·x(t) = H x(t − L)
            assert!((h.dot(&xt) - hh.dot(&xf)).abs() < 1e-12);
            kf.update_with_covariance(&c, &Innovation { y, s: s2 });
            assert!((kf.x - x_hand).norm() < 1e-12, "lag {lag}");
            assert!((kf.p - p_hand).norm() < 1e-12, "lag {lag}");
            // counting the lag's noise in r instead: a different (larger) S
            let s_add = kf_sum(&pt, &h) + r + h.dot(&(ql * h));
            assert!(s_add > s + 1e-6);
        }
        // P − Q_L not positive: refused
        let kf = Kf2::new(Vector2::zeros(), Vector2::new(1e-4, 1e-4));
        assert!(kf
            .delayed_covariance(&hh, r, &Matrix2::new(1e-3, 0.0, 0.0, 1e-3))
            .is_none());
    }

    fn kf_sum(p: &Matrix2<f64>, h: &Vector2<f64>) -> f64 {
        h.dot(&(p * h))
    }

    /// The scalar channel converges to the closed-form steady state of the random walk
    /// observed in white noise: P⁻ = (q + √(q² + 4 q r)) / 2.
    #[test]
    fn kf1_reaches_the_riccati_steady_state() {
        let (q, r) = (1e-4, 4e-4);
        let mut kf = Kf1 { x: 0.0, p: 1.0 };
        for _ in 0..10_000 {
            kf.predict(0.0, q);
            let inn = kf.innovation(0.0, r);
            kf.update(&inn);
        }
        let p_prior = (q + (q * q + 4.0 * q * r).sqrt()) / 2.0;
        let p_post = p_prior * r / (p_prior + r);
        assert!((kf.p - p_post).abs() < 1e-15, "{} {}", kf.p, p_post);
    }
}
