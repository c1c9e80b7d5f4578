//! Thrusters: the thruster (allocation) matrix B of τ = B u, its pseudo-inverse B⁺ (computed
//! once), and the amplitude and rate limits of Eq. 21 that the thrusters physically impose
//! whatever they are commanded. With a zero-order hold at the control interval T, a thruster
//! moves by at most T·γ per interval: the window of Eq. 22.

use crate::error::{check_finite, check_positive, AuvError, Result};
use nalgebra::{DMatrix, SMatrix, SVector};

/// Amplitude (N) and rate (N/s) limits per thruster, Eq. 21: u_min ≤ u ≤ u_max,
/// γ_min ≤ u̇ ≤ γ_max.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterLimits<const M: usize> {
    pub u_min: SVector<f64, M>,
    pub u_max: SVector<f64, M>,
    pub rate_min: SVector<f64, M>,
    pub rate_max: SVector<f64, M>,
}

impl<const M: usize> ThrusterLimits<M> {
    /// Validate: finite, u_min < u_max, γ_min < 0 < γ_max (a thruster that cannot move in one
    /// direction is a fault, not a limit), 0 ∈ [u_min, u_max] (thrusters start at rest).
    pub fn new(
        u_min: SVector<f64, M>,
        u_max: SVector<f64, M>,
        rate_min: SVector<f64, M>,
        rate_max: SVector<f64, M>,
    ) -> Result<Self> {
        for i in 0..M {
            check_finite(&format!("thrusters.u_min[{i}]"), u_min[i])?;
            check_finite(&format!("thrusters.u_max[{i}]"), u_max[i])?;
            if !(u_min[i] <= 0.0 && u_max[i] >= 0.0 && u_min[i] < u_max[i]) {
                return Err(AuvError::invalid(
                    format!("thrusters.u_min[{i}]/u_max[{i}]"),
                    format!("[{}, {}]", u_min[i], u_max[i]),
                    "u_min <= 0 <= u_max and u_min < u_max",
                ));
            }
            check_positive(&format!("thrusters.rate_max[{i}]"), rate_max[i])?;
            check_positive(&format!("thrusters.rate_min[{i}] (negated)"), -rate_min[i])?;
        }
        Ok(ThrusterLimits {
            u_min,
            u_max,
            rate_min,
            rate_max,
        })
    }

    /// Symmetric limits ±`amp` (N) and ±`rate` (N/s) on every thruster.
    pub fn symmetric(amp: f64, rate: f64) -> Result<Self> {
        Self::new(
            SVector::repeat(-amp),
            SVector::repeat(amp),
            SVector::repeat(-rate),
            SVector::repeat(rate),
        )
    }

    /// The window of Eq. 22 after a previous output `prev` and an interval `dt` (s):
    /// u_lo = max(u_min, prev + T γ_min), u_hi = min(u_max, prev + T γ_max).
    #[inline]
    pub fn window(&self, prev: &SVector<f64, M>, dt: f64) -> (SVector<f64, M>, SVector<f64, M>) {
        let lo = self.u_min.zip_map(&(prev + self.rate_min * dt), f64::max);
        let hi = self.u_max.zip_map(&(prev + self.rate_max * dt), f64::min);
        (lo, hi)
    }

    /// `u` clipped to the amplitude limits u_min..u_max (NaN stays NaN).
    #[inline]
    pub fn clip_amplitude(&self, u: &SVector<f64, M>) -> SVector<f64, M> {
        SVector::from_fn(|i, _| u[i].max(self.u_min[i]).min(self.u_max[i]))
    }

    /// What the thrusters deliver when commanded `u` after delivering `prev`: `u` clipped to the
    /// window of Eq. 22 (amplitude and rate saturation). NaN commands deliver the previous value.
    #[inline]
    pub fn saturate(
        &self,
        u: &SVector<f64, M>,
        prev: &SVector<f64, M>,
        dt: f64,
    ) -> SVector<f64, M> {
        let (lo, hi) = self.window(prev, dt);
        SVector::from_fn(|i, _| {
            let x = u[i];
            if x.is_nan() {
                // (max/min, not clamp: clamp panics when lo > hi, a previous output outside
                // the amplitude limits by more than one step's rate)
                prev[i].max(lo[i]).min(hi[i])
            } else {
                x.max(lo[i]).min(hi[i])
            }
        })
    }
}

/// The thruster matrix B (N×M: DOF × thrusters, τ = B u) with B⁺ = Bᵀ(B Bᵀ)⁻¹.
#[derive(Clone, Debug)]
pub struct ThrusterArray<const N: usize, const M: usize> {
    pub b: SMatrix<f64, N, M>,
    pub b_pinv: SMatrix<f64, M, N>,
    pub limits: ThrusterLimits<M>,
}

impl<const N: usize, const M: usize> ThrusterArray<N, M> {
    /// Validate B (finite, full row rank N so that every DOF can be actuated) and compute B⁺.
    pub fn new(b: SMatrix<f64, N, M>, limits: ThrusterLimits<M>) -> Result<Self> {
        for i in 0..N {
            for j in 0..M {
                check_finite(&format!("thrusters.B[{i}][{j}]"), b[(i, j)])?;
            }
        }
        let bd = DMatrix::from_column_slice(N, M, b.as_slice());
        let sv = bd.clone().svd(false, false).singular_values;
        let smax = sv.max();
        let rank = sv.iter().filter(|s| **s > 1e-10 * smax.max(1e-300)).count();
        if rank < N {
            return Err(AuvError::invalid(
                "thrusters.B",
                format!("a {N}x{M} matrix of rank {rank}"),
                format!("full row rank {N}: with rank {rank} only {rank} of the {N} DOF can be actuated independently, and B+ B != I cannot be inverted"),
            ));
        }
        let bbt = &bd * bd.transpose();
        let inv = bbt
            .try_inverse()
            .ok_or_else(|| AuvError::invalid("thrusters.B", "B B^T singular", "full row rank"))?;
        let pinv = bd.transpose() * inv;
        let b_pinv = SMatrix::<f64, M, N>::from_column_slice(pinv.as_slice());
        Ok(ThrusterArray { b, b_pinv, limits })
    }
}

/// ODIN's thruster matrix as printed in §5.1 (s = sin π/4, R = 0.381 m, R_z = 0.508 m).
pub fn odin_b() -> SMatrix<f64, 6, 8> {
    let s = std::f64::consts::FRAC_PI_4.sin();
    let (r, rz) = (0.381, 0.508);
    SMatrix::<f64, 6, 8>::from_row_slice(&[
        s,
        -s,
        -s,
        s,
        0.0,
        0.0,
        0.0,
        0.0, //
        s,
        s,
        -s,
        -s,
        0.0,
        0.0,
        0.0,
        0.0, //
        0.0,
        0.0,
        0.0,
        0.0,
        -1.0,
        -1.0,
        -1.0,
        -1.0, //
        0.0,
        0.0,
        0.0,
        0.0,
        r * s,
        r * s,
        -r * s,
        -r * s, //
        0.0,
        0.0,
        0.0,
        0.0,
        r * s,
        -r * s,
        -r * s,
        r * s, //
        rz,
        -rz,
        rz,
        -rz,
        0.0,
        0.0,
        0.0,
        0.0,
    ])
}

/// Beaver 2's two yaw thrusters, B = [−0.74, 0.74] (§5.2).
pub fn beaver2_b() -> SMatrix<f64, 1, 2> {
    SMatrix::<f64, 1, 2>::new(-0.74, 0.74)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn odin_pinv() {
        let arr =
            ThrusterArray::new(odin_b(), ThrusterLimits::symmetric(200.0, 100.0).unwrap()).unwrap();
        assert_relative_eq!(
            arr.b * arr.b_pinv,
            SMatrix::<f64, 6, 6>::identity(),
            epsilon = 1e-12
        );
        // B⁺B is a projection of rank 6, not the identity (8 thrusters)
        let p = arr.b_pinv * arr.b;
        assert_relative_eq!(p * p, p, epsilon = 1e-12);
        assert!((p - SMatrix::<f64, 8, 8>::identity()).norm() > 0.5);
    }

    /// The thruster matrix printed in the paper's §5.1, typed as a literal: s = sin(π/4) =
    /// 0.7071067812, R s = 0.381 · s = 0.2694076836, R_z = 0.508 (the printed 6th row has seven
    /// entries; the eighth, a vertical thruster's yaw arm, is 0 as in rows 1–2).
    #[test]
    #[allow(clippy::approx_constant)] // sin(π/4) typed from the paper on purpose, not computed
    fn odin_b_is_the_printed_matrix() {
        let (s, rs, rz) = (0.707_106_781_2, 0.269_407_683_6, 0.508);
        #[rustfmt::skip]
        let printed = SMatrix::<f64, 6, 8>::from_row_slice(&[
            s,   -s,  -s,  s,   0.0,  0.0,  0.0,  0.0,
            s,   s,   -s,  -s,  0.0,  0.0,  0.0,  0.0,
            0.0, 0.0, 0.0, 0.0, -1.0, -1.0, -1.0, -1.0,
            0.0, 0.0, 0.0, 0.0, rs,   rs,   -rs,  -rs,
            0.0, 0.0, 0.0, 0.0, rs,   -rs,  -rs,  rs,
            rz,  -rz, rz,  -rz, 0.0,  0.0,  0.0,  0.0,
        ]);
        assert_relative_eq!(odin_b(), printed, epsilon = 1e-10);
        // §5.2: Beaver 2's B = [−0.74, 0.74]
        assert_eq!(beaver2_b(), SMatrix::<f64, 1, 2>::new(-0.74, 0.74));
    }

    #[test]
    fn rank_deficient_b_is_rejected() {
        let mut b = odin_b();
        b.row_mut(5).fill(0.0);
        let e =
            ThrusterArray::new(b, ThrusterLimits::symmetric(200.0, 100.0).unwrap()).unwrap_err();
        assert!(e.to_string().contains("rank 5"), "{e}");
    }

    /// Eq. 22's window, the amplitude clip and the saturation, by hand, with asymmetric limits.
    #[test]
    fn window_clip_and_saturate_closed_forms() {
        let v = |a: [f64; 3]| SVector::<f64, 3>::from(a);
        let lim = ThrusterLimits::<3>::new(
            v([-10.0, -5.0, -1.0]),
            v([20.0, 5.0, 1.0]),
            v([-4.0, -100.0, -2.0]),
            v([8.0, 100.0, 2.0]),
        )
        .unwrap();
        let prev = v([15.0, 0.0, 0.5]);
        // lo = max(u_min, prev + T γ_min), hi = min(u_max, prev + T γ_max), T = 0.5
        let (lo, hi) = lim.window(&prev, 0.5);
        assert_eq!(lo, v([13.0, -5.0, -0.5]));
        assert_eq!(hi, v([19.0, 5.0, 1.0]));
        assert_eq!(
            lim.clip_amplitude(&v([30.0, -7.0, 0.3])),
            v([20.0, -5.0, 0.3])
        );
        assert_eq!(
            lim.saturate(&v([30.0, -7.0, f64::NAN]), &prev, 0.5),
            v([19.0, -5.0, 0.5])
        );
        assert_eq!(
            lim.saturate(&v([14.0, 2.0, -3.0]), &prev, 0.5),
            v([14.0, 2.0, -0.5])
        );
        // a previous output beyond the amplitude limit by more than a step's rate (lo > hi):
        // a NaN command keeps to the amplitude limit instead of panicking
        let far = v([30.0, 0.0, 0.5]);
        let (lo, hi) = lim.window(&far, 0.5);
        assert!(lo[0] > hi[0]);
        assert_eq!(
            lim.saturate(&v([f64::NAN, 0.0, 0.0]), &far, 0.5),
            v([20.0, 0.0, 0.0])
        );
    }

    #[test]
    fn validation_names_the_limit_or_entry() {
        let v = |a: [f64; 2]| SVector::<f64, 2>::from(a);
        let msg = |r: Result<ThrusterLimits<2>>| r.unwrap_err().to_string();
        let (lo, hi, rl, rh) = (
            v([-1.0, -1.0]),
            v([1.0, 1.0]),
            v([-1.0, -1.0]),
            v([1.0, 1.0]),
        );
        assert!(ThrusterLimits::new(lo, hi, rl, rh).is_ok());
        let e = msg(ThrusterLimits::new(v([-1.0, 0.5]), hi, rl, rh));
        assert!(e.contains("thrusters.u_min[1]/u_max[1]"), "{e}");
        let e = msg(ThrusterLimits::new(lo, v([1.0, -0.5]), rl, rh));
        assert!(e.contains("thrusters.u_min[1]/u_max[1]"), "{e}");
        let e = msg(ThrusterLimits::new(v([0.0, -1.0]), v([0.0, 1.0]), rl, rh));
        assert!(e.contains("thrusters.u_min[0]/u_max[0]"), "{e}");
        let e = msg(ThrusterLimits::new(lo, v([f64::NAN, 1.0]), rl, rh));
        assert!(e.contains("thrusters.u_max[0]"), "{e}");
        let e = msg(ThrusterLimits::new(v([-1.0, f64::INFINITY]), hi, rl, rh));
        assert!(e.contains("thrusters.u_min[1]"), "{e}");
        let e = msg(ThrusterLimits::new(lo, hi, rl, v([1.0, 0.0])));
        assert!(e.contains("thrusters.rate_max[1]"), "{e}");
        let e = msg(ThrusterLimits::new(lo, hi, v([-1.0, 0.5]), rh));
        assert!(e.contains("thrusters.rate_min[1]"), "{e}");
        let mut b = odin_b();
        b[(1, 2)] = f64::NAN;
        let lim = ThrusterLimits::symmetric(200.0, 100.0).unwrap();
        let e = ThrusterArray::new(b, lim).unwrap_err().to_string();
        assert!(e.contains("thrusters.B[1][2]"), "{e}");
        // symmetric limits are ±amp, ±rate
        let s = ThrusterLimits::<2>::symmetric(3.0, 4.0).unwrap();
        assert_eq!(
            (s.u_min, s.u_max, s.rate_min, s.rate_max),
            (v([-3.0; 2]), v([3.0; 2]), v([-4.0; 2]), v([4.0; 2]))
        );
    }

    #[test]
    fn limits_validation() {
        let e = ThrusterLimits::<2>::symmetric(200.0, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("rate_max"), "{e}");
        assert!(ThrusterLimits::<2>::symmetric(-1.0, 1.0).is_err());
    }

    proptest! {
        #[test]
        fn saturation_respects_amplitude_and_rate(
            cmds in proptest::collection::vec(proptest::collection::vec(-1e4f64..1e4, 2), 1..200),
            dt in 1e-3f64..0.5,
        ) {
            let lim = ThrusterLimits::<2>::symmetric(30.0, 60.0).unwrap();
            let mut prev = SVector::<f64, 2>::zeros();
            for c in cmds {
                let u = SVector::<f64, 2>::from_column_slice(&c);
                let a = lim.saturate(&u, &prev, dt);
                for i in 0..2 {
                    prop_assert!(a[i].abs() <= 30.0);
                    prop_assert!((a[i] - prev[i]).abs() <= 60.0 * dt * (1.0 + 1e-12));
                }
                prev = a;
            }
        }
    }
}
