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

/// Names of the 6 DOF of Fossen's body frame, in the order of η, ν and τ (SNAME 1950).
pub const DOF_NAMES: [&str; 6] = ["surge", "sway", "heave", "roll", "pitch", "yaw"];

/// The order in which [`spanned_dofs`] takes DOFs for control when B does not span them all:
/// the horizontal plane and depth first (what a mission asks of a vehicle), yaw, then roll
/// and pitch, the DOFs an ROV's restoring moments (centre of gravity below the centre of
/// buoyancy) hold by themselves. Indices into [`DOF_NAMES`].
pub const CONTROL_PREFERENCE: [usize; 6] = [0, 1, 2, 5, 3, 4];

/// Relative tolerance of [`spanned_dofs`]: a DOF joins the controlled set only if the rows
/// of B chosen so far, each scaled to unit norm, keep their smallest singular value above
/// this share of the largest. A DOF the thrusters reach only through a near-coincidence of
/// the others' arms would need commands ~1/tolerance larger than its neighbours'.
pub const SPAN_TOLERANCE: f64 = 1e-3;

/// The rows of `b` in `rows`, each scaled to unit norm; `None` if one of them is zero.
fn unit_rows<const N: usize, const M: usize>(
    b: &SMatrix<f64, N, M>,
    rows: &[usize],
) -> Option<DMatrix<f64>> {
    let mut d = DMatrix::<f64>::zeros(rows.len(), M);
    for (r, &i) in rows.iter().enumerate() {
        let n = b.row(i).norm();
        if n == 0.0 {
            return None;
        }
        for j in 0..M {
            d[(r, j)] = b[(i, j)] / n;
        }
    }
    Some(d)
}

/// The smallest over the largest singular value of the rows of `b` in `rows`, each scaled to
/// unit norm (0 for a zero row).
fn row_conditioning<const N: usize, const M: usize>(b: &SMatrix<f64, N, M>, rows: &[usize]) -> f64 {
    let Some(d) = unit_rows(b, rows) else {
        return 0.0;
    };
    let sv = d.svd(false, false).singular_values;
    sv.min() / sv.max().max(1e-300)
}

/// The DOFs B can actuate independently, chosen greedily in the order of
/// [`CONTROL_PREFERENCE`] (for a 6-DOF vehicle; every DOF of a smaller model in order): a DOF
/// joins when the chosen rows of B stay independent to [`SPAN_TOLERANCE`]. The standard
/// BlueROV2 (four vectored horizontal thrusters, two vertical ones on the sides) controls
/// surge, sway, heave, yaw and roll; its pitch is left to the restoring moment.
pub fn spanned_dofs<const N: usize, const M: usize>(b: &SMatrix<f64, N, M>) -> [bool; N] {
    if N == 6 {
        spanned_dofs_in_order(b, &CONTROL_PREFERENCE, &[true; N])
    } else {
        spanned_dofs_in_order(b, &[0, 1, 2, 3, 4, 5][..N.min(6)], &[true; N])
    }
}

/// The DOFs among `allowed` that B actuates independently, taken greedily in `order` (indices;
/// those not allowed are skipped): a DOF joins when the chosen rows of B stay independent to
/// [`SPAN_TOLERANCE`].
pub fn spanned_dofs_in_order<const N: usize, const M: usize>(
    b: &SMatrix<f64, N, M>,
    order: &[usize],
    allowed: &[bool; N],
) -> [bool; N] {
    let mut chosen: Vec<usize> = Vec::with_capacity(N);
    for &i in order.iter().filter(|i| **i < N && allowed[**i]) {
        chosen.push(i);
        if row_conditioning(b, &chosen) <= SPAN_TOLERANCE {
            chosen.pop();
        }
    }
    std::array::from_fn(|i| chosen.contains(&i))
}

/// Share of its own push above which serving a kept translational DOF also pushes a given-up
/// DOF ([`drop_dragging_dofs`]). A given-up DOF's row of B (unit-scaled) lies in the span of
/// the kept rows, r_g = Σₖ cₖ rₖ, so the thrust that serves kept DOF k alone drives g with
/// cₖ times the same unit effort. Two diagonally opposite vectored thrusters left working push
/// surge and sway together (c = 1): serving surge then pushes sway as hard, and nobody
/// controls sway.
pub const DRAG_SHARE: f64 = 0.5;

/// After a rank loss: give up, in turn, each kept translational DOF (surge, sway, heave) whose
/// service drags a given-up DOF along ([`DRAG_SHARE`]), the last-kept first. `b` is B with
/// the lost columns zeroed; `kept` the DOFs [`spanned_dofs_in_order`] chose, in `order`;
/// `exempt` the DOFs a drag is harmless on (the restoring-held roll and pitch: a side effect on
/// them settles, one on a free position grows without bound). The attitude is never given up
/// here: the design keeps attitude and gives up position.
pub fn drop_dragging_dofs<const N: usize, const M: usize>(
    b: &SMatrix<f64, N, M>,
    kept: [bool; N],
    candidates: &[bool; N],
    order: &[usize],
    exempt: &[bool; N],
) -> [bool; N] {
    let mut kept = kept;
    if N != 6 {
        return kept;
    }
    'again: loop {
        let rows: Vec<usize> = order
            .iter()
            .copied()
            .filter(|i| *i < N && kept[*i])
            .collect();
        let given: Vec<usize> = (0..N)
            .filter(|g| candidates[*g] && !kept[*g] && !exempt[*g] && b.row(*g).norm() > 0.0)
            .collect();
        if given.is_empty() || rows.is_empty() {
            return kept;
        }
        let (Some(r), Some(g)) = (unit_rows(b, &rows), unit_rows(b, &given)) else {
            return kept;
        };
        let Some(gram_inv) = (&r * r.transpose()).try_inverse() else {
            return kept;
        };
        // column k of R⁺ = Rᵀ (R Rᵀ)⁻¹: the minimum-norm unit-effort thrust that serves kept
        // DOF k alone; row g of G R⁺: what it drives the given-up DOF g by (c_k of r_g)
        let drag = g * (r.transpose() * gram_inv);
        for (k, &i) in rows.iter().enumerate().rev() {
            if i < 3 && drag.column(k).amax() >= DRAG_SHARE {
                kept[i] = false;
                continue 'again;
            }
        }
        return kept;
    }
}

/// Every entry of B finite, or an error naming the first that is not (`thrusters.B[i][j]`).
pub fn check_b_finite<const N: usize, const M: usize>(b: &SMatrix<f64, N, M>) -> Result<()> {
    for i in 0..N {
        for j in 0..M {
            check_finite(&format!("thrusters.B[{i}][{j}]"), b[(i, j)])?;
        }
    }
    Ok(())
}

/// The thruster matrix B (N×M: DOF × thrusters, τ = B u), the DOFs the vehicle controls and
/// B⁺, the pseudo-inverse on them.
///
/// With every DOF controlled (the paper, and every vehicle whose B has full row rank),
/// B⁺ = Bᵀ(B Bᵀ)⁻¹. An under-actuated vehicle (B of rank < N) is controlled on a subset S of
/// its DOFs whose rows B_S have full row rank; the others are *passive*, left to the plant's
/// restoring moments, and B⁺ = B_Sᵀ(B_S B_Sᵀ)⁻¹ S ignores what a law demands of them (the
/// selection form of Fossen 2011, §12.3: allocation on the actuated subspace). The plant
/// always receives the full B u.
#[derive(Clone, Debug)]
pub struct ThrusterArray<const N: usize, const M: usize> {
    pub b: SMatrix<f64, N, M>,
    pub b_pinv: SMatrix<f64, M, N>,
    pub limits: ThrusterLimits<M>,
    /// Which DOFs the law and the allocator act on (all, unless the vehicle is
    /// under-actuated).
    pub controlled: [bool; N],
}

impl<const N: usize, const M: usize> ThrusterArray<N, M> {
    /// Validate B (finite, full row rank N so that every DOF can be actuated) and compute B⁺.
    pub fn new(b: SMatrix<f64, N, M>, limits: ThrusterLimits<M>) -> Result<Self> {
        check_b_finite(&b)?;
        let bd = DMatrix::from_column_slice(N, M, b.as_slice());
        let sv = bd.clone().svd(false, false).singular_values;
        let smax = sv.max();
        let rank = sv.iter().filter(|s| **s > 1e-10 * smax.max(1e-300)).count();
        if rank < N {
            return Err(AuvError::invalid(
                "thrusters.B",
                format!("a {N}x{M} matrix of rank {rank}"),
                format!("full row rank {N}: with rank {rank} only {rank} of the {N} DOF can be actuated independently; an under-actuated vehicle names the DOFs it controls in `thrusters.controlled_dofs` (or [\"auto\"])"),
            ));
        }
        let bbt = &bd * bd.transpose();
        let inv = bbt
            .try_inverse()
            .ok_or_else(|| AuvError::invalid("thrusters.B", "B B^T singular", "full row rank"))?;
        let pinv = bd.transpose() * inv;
        let b_pinv = SMatrix::<f64, M, N>::from_column_slice(pinv.as_slice());
        Ok(ThrusterArray {
            b,
            b_pinv,
            limits,
            controlled: [true; N],
        })
    }

    /// B controlled on the DOFs marked in `controlled` only (see the type's doc). All marked:
    /// [`ThrusterArray::new`], to the bit. Otherwise the marked rows of B must be independent
    /// (to [`SPAN_TOLERANCE`]) and at least one DOF marked.
    pub fn with_controlled(
        b: SMatrix<f64, N, M>,
        limits: ThrusterLimits<M>,
        controlled: [bool; N],
    ) -> Result<Self> {
        if controlled.iter().all(|c| *c) {
            return Self::new(b, limits);
        }
        check_b_finite(&b)?;
        let rows: Vec<usize> = (0..N).filter(|i| controlled[*i]).collect();
        let name = |i: usize| {
            if N == 6 {
                DOF_NAMES[i].to_string()
            } else {
                format!("DOF {i}")
            }
        };
        if rows.is_empty() {
            return Err(AuvError::invalid(
                "thrusters.controlled_dofs",
                "no DOF",
                "at least one DOF the thrusters act on",
            ));
        }
        if row_conditioning(&b, &rows) <= SPAN_TOLERANCE {
            let names: Vec<String> = rows.iter().map(|i| name(*i)).collect();
            let auto: Vec<String> = (0..N).filter(|i| spanned_dofs(&b)[*i]).map(name).collect();
            return Err(AuvError::invalid(
                "thrusters.controlled_dofs",
                format!("{names:?}"),
                format!("DOFs whose rows of B are independent (the thrusters cannot act on these separately); B spans {auto:?}"),
            ));
        }
        // B⁺ = B_Sᵀ (B_S B_Sᵀ)⁻¹ S, embedded in M×N (zero columns for the passive DOFs)
        let k = rows.len();
        let mut bs = DMatrix::<f64>::zeros(k, M);
        for (r, &i) in rows.iter().enumerate() {
            for j in 0..M {
                bs[(r, j)] = b[(i, j)];
            }
        }
        let inv = (&bs * bs.transpose()).try_inverse().ok_or_else(|| {
            AuvError::invalid(
                "thrusters.controlled_dofs",
                "B_S B_S^T singular",
                "full row rank",
            )
        })?;
        let ps = bs.transpose() * inv;
        let mut b_pinv = SMatrix::<f64, M, N>::zeros();
        for (r, &i) in rows.iter().enumerate() {
            for j in 0..M {
                b_pinv[(j, i)] = ps[(j, r)];
            }
        }
        Ok(ThrusterArray {
            b,
            b_pinv,
            limits,
            controlled,
        })
    }

    /// The number of controlled DOFs: the rank B has on them.
    #[inline]
    pub fn n_controlled(&self) -> usize {
        self.controlled.iter().filter(|c| **c).count()
    }

    /// True when some DOF is left passive.
    #[inline]
    pub fn is_underactuated(&self) -> bool {
        self.controlled.iter().any(|c| !*c)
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

    /// The standard BlueROV2's layout (four vectored horizontal thrusters 8.5 cm below the
    /// origin, two vertical ones on the sides): rank 5, pitch left passive; B⁺ on the other
    /// five is their right inverse and ignores the pitch row.
    fn bluerov2_standard_b() -> SMatrix<f64, 6, 6> {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let col = |r: [f64; 3], d: [f64; 3]| {
            let (r, d) = (nalgebra::Vector3::from(r), nalgebra::Vector3::from(d));
            let m = r.cross(&d);
            [d[0], d[1], d[2], m[0], m[1], m[2]]
        };
        let cols = [
            col([0.156, 0.111, 0.085], [s, -s, 0.0]),
            col([0.156, -0.111, 0.085], [s, s, 0.0]),
            col([-0.156, 0.111, 0.085], [-s, -s, 0.0]),
            col([-0.156, -0.111, 0.085], [-s, s, 0.0]),
            col([0.0025, 0.1105, 0.005], [0.0, 0.0, -1.0]),
            col([0.0025, -0.1105, 0.005], [0.0, 0.0, -1.0]),
        ];
        SMatrix::<f64, 6, 6>::from_fn(|i, j| cols[j][i])
    }

    #[test]
    fn an_under_actuated_b_is_controlled_on_the_dofs_it_spans() {
        let b = bluerov2_standard_b();
        let lim = ThrusterLimits::symmetric(30.0, 300.0).unwrap();
        let e = ThrusterArray::new(b, lim.clone()).unwrap_err().to_string();
        assert!(e.contains("rank 5") && e.contains("controlled_dofs"), "{e}");
        let sel = spanned_dofs(&b);
        assert_eq!(sel, [true, true, true, true, false, true]);
        let a = ThrusterArray::with_controlled(b, lim.clone(), sel).unwrap();
        assert_eq!((a.n_controlled(), a.is_underactuated()), (5, true));
        // B_S B⁺ = I on the controlled rows; the passive column of B⁺ is zero
        let p = b * a.b_pinv;
        for i in 0..6 {
            for k in 0..6 {
                let want = if sel[i] && i == k { 1.0 } else { 0.0 };
                if sel[i] {
                    assert!((p[(i, k)] - want).abs() < 1e-12, "({i},{k}) {}", p[(i, k)]);
                }
            }
            assert_eq!(a.b_pinv[(i, 4)], 0.0);
        }
        // all six cannot be controlled: refused, naming B
        let e = ThrusterArray::with_controlled(b, lim.clone(), [true; 6]).unwrap_err();
        assert!(e.to_string().contains("thrusters.B"), "{e}");
        let e = ThrusterArray::with_controlled(b, lim, [false; 6]).unwrap_err();
        assert!(e.to_string().contains("thrusters.controlled_dofs"), "{e}");
        // a full-rank B gets every DOF, and with_controlled(all) is new() to the bit
        assert_eq!(spanned_dofs(&odin_b()), [true; 6]);
        let l8 = ThrusterLimits::symmetric(200.0, 100.0).unwrap();
        let x = ThrusterArray::with_controlled(odin_b(), l8.clone(), [true; 6]).unwrap();
        let y = ThrusterArray::new(odin_b(), l8).unwrap();
        assert_eq!(x.b_pinv, y.b_pinv);
    }

    /// SPAN_TOLERANCE (1e-3): two unit rows at angle a have singular values √(1 ± cos a), a
    /// ratio of tan(a/2); a second DOF joins at tan(a/2) 5 % above 1e-3 and not 5 % below (the
    /// value typed here, so that moving the constant fails the test).
    #[test]
    fn the_span_tolerance_is_the_row_conditioning() {
        for (f, joins) in [(1.05, true), (0.95, false)] {
            let a = 2.0 * (f * 1e-3_f64).atan();
            let b = SMatrix::<f64, 2, 2>::new(1.0, 0.0, a.cos(), a.sin());
            assert_eq!(spanned_dofs(&b), [true, joins], "factor {f}");
        }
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

    #[test]
    fn a_kept_translation_is_given_up_when_it_drags_a_given_up_one() {
        // two thrusters; surge and yaw kept (rows orthonormal once unit-scaled), sway given
        // up, its unit row r_Y = cos θ r_X + sin θ r_N: serving surge alone drags sway by
        // cos θ. At 0.46 surge is kept, at 0.54 it is given up (DRAG_SHARE = 0.5 ± 8 %).
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let b_for = |c: f64| {
            let s = (1.0 - c * c).sqrt();
            let (rx, rn) = ([h, -h], [h, h]);
            SMatrix::<f64, 6, 2>::from_fn(|i, j| match i {
                0 => 2.0 * rx[j],
                1 => 3.0 * (c * rx[j] + s * rn[j]),
                5 => 0.5 * rn[j],
                _ => 0.0,
            })
        };
        let order = [5, 2, 0, 1, 3, 4];
        let kept = [true, false, false, false, false, true];
        let all = [true; 6];
        let none = [false; 6];
        let below = drop_dragging_dofs(&b_for(0.46), kept, &all, &order, &none);
        assert_eq!(below, kept);
        let above = drop_dragging_dofs(&b_for(0.54), kept, &all, &order, &none);
        assert_eq!(above, [false, false, false, false, false, true]);
        // a drag on an exempt DOF (a restoring-held angle) does not count
        let exempt = [false, true, false, false, false, false];
        let held = drop_dragging_dofs(&b_for(1.0), kept, &all, &order, &exempt);
        assert_eq!(held, kept);
        // yaw (attitude) is never given up here, whatever it drags
        let yaw_only = [false, false, false, false, false, true];
        assert_eq!(
            drop_dragging_dofs(&b_for(1.0), yaw_only, &all, &order, &none),
            yaw_only
        );
    }
}
