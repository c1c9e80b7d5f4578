//! Box-constrained weighted least-squares allocation by the active-set method of Härkegård
//! (2002, "Efficient active set algorithms for solving constrained least squares problems in
//! aircraft control allocation", IEEE CDC; `wls_alloc` in the QCAT toolbox):
//!
//! min_u ‖W_v (B u − v)‖² + ε ‖W_u u‖²   subject to   u_lo ≤ u ≤ u_hi,
//!
//! written as the strictly convex QP ½ uᵀH u − cᵀu with H = Bᵀ W_v² B + ε W_u² and
//! c = Bᵀ W_v² v. Each iteration solves the equality-constrained problem on the free variables
//! (an M×M Cholesky of H with the bound rows replaced by identity rows: fixed size, no
//! allocation), then either steps to the first blocking bound and adds it to the working set,
//! or, when the step is feasible, drops the bound with the most negative Lagrange multiplier
//! λ_i = −s_i (H u − c)_i (s_i = −1 at a lower, +1 at an upper bound). It stops when every
//! multiplier is non-negative: the KKT conditions of the QP, so the solution is its global
//! minimum. Warm start: the previous solution and working set, which between control steps
//! usually are already optimal (one iteration).

use nalgebra::{SMatrix, SVector};

/// Penalty factor on the thrust of a lost thruster: drives its command to zero.
const LOST_PENALTY: f64 = 1e6;

/// The bound variables of a working set as a bit mask.
#[inline]
fn mask<const M: usize>(ws: &[i8; M]) -> u64 {
    ws.iter()
        .enumerate()
        .fold(0u64, |m, (i, w)| if *w != 0 { m | (1 << i) } else { m })
}

/// The lower Cholesky factor L (H = L Lᵀ) of a symmetric positive definite matrix, by
/// nalgebra's `Cholesky::new` operation for operation: column j updated by an axpy with each
/// earlier column k (L_ij ← (−L_jk) L_ik + L_ij for i ≥ j), then its diagonal's square root and
/// the division of the entries below it; None where nalgebra gives None (a diagonal that is
/// zero, negative or NaN). The same bits, without the generic views. Only the lower triangle
/// is the factor (the upper one keeps H's entries, as nalgebra's).
#[inline]
fn cholesky<const M: usize>(mut a: SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    let m = a.as_mut_slice();
    for j in 0..M {
        // column j (rows j..) and the earlier columns, as contiguous slices
        let (left, right) = m.split_at_mut(j * M);
        let col_j = &mut right[j..M];
        for k in 0..j {
            let col_k = &left[k * M + j..k * M + M];
            let f = -col_k[0];
            axpy(col_j, f, col_k);
        }
        let d = col_j[0];
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let s = d.sqrt();
        col_j[0] = s;
        for x in &mut col_j[1..] {
            *x /= s;
        }
    }
    Some(a)
}

/// y ← a x + y entrywise, as nalgebra's axpy computes it ((a x_i)·1 + 1·y_i: the same bits).
#[inline(always)]
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// x with L Lᵀ x = `b` for the factor of [`cholesky`], by nalgebra's `Cholesky::solve`
/// operation for operation: forward substitution by axpy (b_k ← (−c) L_ki + b_k), then back
/// substitution with nalgebra's dot product (eight accumulators over each run of eight, then
/// the rest in order, from +0).
#[inline]
fn cholesky_solve<const M: usize>(l: &SMatrix<f64, M, M>, b: &SVector<f64, M>) -> SVector<f64, M> {
    let mut x = *b;
    let l = l.as_slice();
    let xs = x.as_mut_slice();
    for i in 0..M {
        let c = xs[i] / l[i * M + i];
        xs[i] = c;
        axpy(&mut xs[i + 1..M], -c, &l[i * M + i + 1..i * M + M]);
    }
    for i in (0..M).rev() {
        let col = &l[i * M + i + 1..i * M + M];
        let rest = &xs[i + 1..M];
        let len = M - i - 1;
        let mut acc = [0.0f64; 8];
        let mut res = 0.0f64;
        let mut r = 0;
        while len - r >= 8 {
            for (q, a) in acc.iter_mut().enumerate() {
                *a += col[r + q] * rest[r + q];
            }
            r += 8;
        }
        res += acc[0] + acc[4];
        res += acc[1] + acc[5];
        res += acc[2] + acc[6];
        res += acc[3] + acc[7];
        for k in r..len {
            res += col[k] * rest[k];
        }
        xs[i] = (xs[i] - res) / l[i * M + i];
    }
    x
}

/// The minimum of ½ uᵀHu − cᵀu with the variables of the working set `ws` (≠ 0) held at their
/// values in `u`: H with those rows and columns replaced by identity rows, solved by Cholesky
/// (fixed size, no allocation). None if H is not positive definite. The factor depends only on
/// H and which variables are bound: `cache` keeps the last one (mask, factor), so that a step
/// whose working set is the previous step's (the usual case) solves without factorising.
#[inline]
fn equality_optimum<const M: usize>(
    h: &SMatrix<f64, M, M>,
    c: &SVector<f64, M>,
    ws: &[i8; M],
    u: &SVector<f64, M>,
    cache: &mut Option<(u64, SMatrix<f64, M, M>)>,
) -> Option<SVector<f64, M>> {
    let bound = mask(ws);
    let mut rhs = *c;
    if bound != 0 {
        for i in 0..M {
            if ws[i] != 0 {
                rhs -= h.column(i) * u[i];
            }
        }
        for i in 0..M {
            if ws[i] != 0 {
                rhs[i] = u[i];
            }
        }
    }
    if !matches!(cache, Some((m, _)) if *m == bound) {
        let mut hm = *h;
        for i in 0..M {
            if ws[i] != 0 {
                hm.row_mut(i).fill(0.0);
                hm.column_mut(i).fill(0.0);
                hm[(i, i)] = 1.0;
            }
        }
        *cache = Some((bound, cholesky(hm)?));
    }
    cache.as_ref().map(|(_, l)| cholesky_solve(l, &rhs))
}

/// max |x_i| of a slice of finite numbers: the value nalgebra's `abs().max()` and a fold
/// with `f64::max` give (the maximum does not depend on the order; for finite entries
/// `if a > m { a } else { m }` is `f64::max`, without its NaN handling).
#[inline]
fn abs_max(x: &[f64]) -> f64 {
    x[1..]
        .iter()
        .fold(x[0].abs(), |m, v| if v.abs() > m { v.abs() } else { m })
}

/// W B_effᵀ (B_eff W B_effᵀ + λI)⁻¹ with W = diag(`eff`) and λ = `ridge` × the largest
/// diagonal of B_eff W B_effᵀ (at least 1e-300); zero if that matrix is not positive
/// definite. G = B_eff W B_effᵀ + λI is symmetric positive definite, so the result, whose
/// transpose is G⁻¹ (B_eff W), is solved from G's Cholesky factor one column of B_eff W per
/// thruster instead of forming G⁻¹ by LU and multiplying: the same matrix to rounding (the
/// test checks it against the LU form to 1e-8 of its largest entry; 1.0e-9 the largest
/// seen). G itself is written out in nalgebra's order (the bits of `bw * b_eff.transpose()`
/// and `+ I λ`).
#[inline]
pub fn weighted_pinv<const N: usize, const M: usize>(
    b_eff: &SMatrix<f64, N, M>,
    eff: &SVector<f64, M>,
    ridge: f64,
) -> SMatrix<f64, M, N> {
    // B_eff diag(ê) (a diagonal product: no M×M matrix)
    let mut bw = SMatrix::<f64, N, M>::zeros();
    for j in 0..M {
        for i in 0..N {
            bw[(i, j)] = b_eff[(i, j)] * eff[j];
        }
    }
    // column k of G0 = Σ_j bw_·j B_eff,kj
    let mut g = SMatrix::<f64, N, N>::zeros();
    for k in 0..N {
        let b0 = b_eff[(k, 0)];
        for i in 0..N {
            g[(i, k)] = bw[(i, 0)] * b0;
        }
        for j in 1..M {
            let bkj = b_eff[(k, j)];
            for i in 0..N {
                g[(i, k)] += bw[(i, j)] * bkj;
            }
        }
    }
    let lam = ridge * g.diagonal().max().max(1e-300);
    for k in 0..N {
        for i in 0..N {
            g[(i, k)] += if i == k { lam } else { 0.0 * lam };
        }
    }
    let Some(l) = cholesky(g) else {
        return SMatrix::zeros();
    };
    // row j of the pseudo-inverse: (G⁻¹ (B_eff W)_·j)ᵀ (G symmetric)
    let mut p = SMatrix::<f64, M, N>::zeros();
    for j in 0..M {
        let x = cholesky_solve(&l, &bw.column(j).into_owned());
        for i in 0..N {
            p[(j, i)] = x[i];
        }
    }
    p
}

/// [`weighted_pinv`] as it was formed before (nalgebra's LU inverse of G and the product
/// W B_effᵀ G⁻¹): the reference of its test.
#[cfg(test)]
fn weighted_pinv_lu<const N: usize, const M: usize>(
    b_eff: &SMatrix<f64, N, M>,
    eff: &SVector<f64, M>,
    ridge: f64,
) -> SMatrix<f64, M, N> {
    let bw = SMatrix::<f64, N, M>::from_fn(|i, j| b_eff[(i, j)] * eff[j]);
    let g0 = bw * b_eff.transpose();
    let lam = ridge * g0.diagonal().max().max(1e-300);
    let g = g0 + SMatrix::<f64, N, N>::identity() * lam;
    match g.try_inverse() {
        Some(gi) => bw.transpose() * gi,
        None => SMatrix::zeros(),
    }
}

/// Solver state: the problem matrices (rebuilt when B_eff changes) and the warm start.
#[derive(Clone, Debug)]
pub struct Wls<const N: usize, const M: usize> {
    wv2: SVector<f64, N>,
    wu2: SVector<f64, M>,
    eps: f64,
    max_iter: usize,
    h: SMatrix<f64, M, M>,
    /// max |H_ij| (the multipliers' tolerance), computed with H.
    h_abs_max: f64,
    /// The Cholesky factor of the last working set's reduced H (see `equality_optimum`).
    factor: Option<(u64, SMatrix<f64, M, M>)>,
    bt_wv2: SMatrix<f64, M, N>,
    /// Working set: −1 at the lower bound, +1 at the upper, 0 free.
    ws: [i8; M],
    u: SVector<f64, M>,
}

impl<const N: usize, const M: usize> Wls<N, M> {
    /// W_v = diag(`wv`), W_u = diag(`wu`) (1/N), ε = `eps`, at most `max_iter` iterations.
    pub fn new(wv: SVector<f64, N>, wu: SVector<f64, M>, eps: f64, max_iter: usize) -> Self {
        Wls {
            wv2: wv.component_mul(&wv),
            wu2: wu.component_mul(&wu),
            eps,
            max_iter,
            h: SMatrix::identity(),
            h_abs_max: 1.0,
            factor: None,
            bt_wv2: SMatrix::zeros(),
            ws: [0; M],
            u: SVector::zeros(),
        }
    }

    /// Set B (= B_eff); thrusters with effectiveness 0 get a large thrust penalty. The product
    /// H = (Bᵀ W_v²) B is written out in nalgebra's order (column k of H accumulated over i
    /// in ascending order from its first term, H_jk = Σ_i (Bᵀ W_v²)_ji B_ik), so the bits are
    /// those of `bt_wv2 * b`, in loops over contiguous columns the compiler can vectorise.
    pub fn set_b(&mut self, b: &SMatrix<f64, N, M>, eff: &SVector<f64, M>) {
        for i in 0..N {
            for j in 0..M {
                self.bt_wv2[(j, i)] = b[(i, j)] * self.wv2[i];
            }
        }
        let bt = &self.bt_wv2;
        let h = &mut self.h;
        for k in 0..M {
            let b0 = b[(0, k)];
            for j in 0..M {
                h[(j, k)] = bt[(j, 0)] * b0;
            }
            for i in 1..N {
                let bik = b[(i, k)];
                for j in 0..M {
                    h[(j, k)] += bt[(j, i)] * bik;
                }
            }
        }
        for j in 0..M {
            let pen = if eff[j] == 0.0 { LOST_PENALTY } else { 1.0 };
            h[(j, j)] += self.eps * self.wu2[j] * pen;
        }
        self.h_abs_max = abs_max(h.as_slice());
        self.factor = None;
    }

    /// Solve for the demand `v` within [lo, hi]; returns the solution and the iterations used.
    pub fn solve(
        &mut self,
        v: &SVector<f64, N>,
        lo: &SVector<f64, M>,
        hi: &SVector<f64, M>,
    ) -> (SVector<f64, M>, usize) {
        let c = self.bt_wv2 * v;
        self.solve_c(&c, lo, hi)
    }

    /// As [`Wls::solve`] with a desired thrust `u_d` in the regulariser,
    /// min ‖W_v (B u − v)‖² + ε ‖W_u (u − u_d)‖² (Härkegård 2002, Eq. 4; `wls_alloc`'s `ud`):
    /// with u_d in the null space of B and the window wide enough, the solution is the
    /// minimum-norm one plus u_d, and the wrench is unchanged.
    pub fn solve_toward(
        &mut self,
        v: &SVector<f64, N>,
        u_d: &SVector<f64, M>,
        lo: &SVector<f64, M>,
        hi: &SVector<f64, M>,
    ) -> (SVector<f64, M>, usize) {
        let c = self.bt_wv2 * v + u_d.component_mul(&self.wu2) * self.eps;
        self.solve_c(&c, lo, hi)
    }

    /// The active-set iterations for the linear term `c` of the QP.
    fn solve_c(
        &mut self,
        c: &SVector<f64, M>,
        lo: &SVector<f64, M>,
        hi: &SVector<f64, M>,
    ) -> (SVector<f64, M>, usize) {
        assert!(M <= 64, "the working-set mask holds 64 thrusters");
        let c = *c;
        let h = &self.h;
        let mut u = self.u;
        let mut ws = self.ws;
        for i in 0..M {
            if hi[i] <= lo[i] {
                ws[i] = -1;
            }
            u[i] = match ws[i] {
                -1 => lo[i],
                1 => hi[i],
                _ => u[i].clamp(lo[i], hi[i]),
            };
        }
        let g_tol = 1e-12 * (c.abs().max() + self.h_abs_max);
        let mut iters = 0;
        for it in 1..=self.max_iter {
            iters = it;
            let Some(uo) = equality_optimum(h, &c, &ws, &u, &mut self.factor) else {
                break;
            };
            let p = uo - u;
            let mut alpha = 1.0;
            let mut block: Option<(usize, i8)> = None;
            for i in 0..M {
                if ws[i] != 0 {
                    continue;
                }
                let tol = 1e-12 * (1.0 + lo[i].abs().max(hi[i].abs()));
                if uo[i] > hi[i] + tol && p[i] > 0.0 {
                    let a = (hi[i] - u[i]) / p[i];
                    if a < alpha {
                        alpha = a;
                        block = Some((i, 1));
                    }
                } else if uo[i] < lo[i] - tol && p[i] < 0.0 {
                    let a = (lo[i] - u[i]) / p[i];
                    if a < alpha {
                        alpha = a;
                        block = Some((i, -1));
                    }
                }
            }
            match block {
                None => {
                    u = uo.zip_zip_map(lo, hi, |x, l, hh| x.max(l).min(hh));
                    let g = h * u - c;
                    let mut worst: Option<(usize, f64)> = None;
                    for i in 0..M {
                        if ws[i] != 0 && hi[i] > lo[i] {
                            let lam = -(ws[i] as f64) * g[i];
                            if lam < -g_tol && worst.is_none_or(|(_, w)| lam < w) {
                                worst = Some((i, lam));
                            }
                        }
                    }
                    match worst {
                        Some((i, _)) => ws[i] = 0,
                        None => break,
                    }
                }
                Some((j, dir)) => {
                    u += p * alpha.max(0.0);
                    ws[j] = dir;
                    u[j] = if dir > 0 { hi[j] } else { lo[j] };
                    u = u.zip_zip_map(lo, hi, |x, l, hh| x.max(l).min(hh));
                }
            }
        }
        self.u = u;
        self.ws = ws;
        (u, iters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cost<const N: usize, const M: usize>(
        s: &Wls<N, M>,
        b: &SMatrix<f64, N, M>,
        v: &SVector<f64, N>,
        u: &SVector<f64, M>,
    ) -> f64 {
        let r = b * u - v;
        r.component_mul(&r).dot(&s.wv2) + s.eps * u.component_mul(u).dot(&s.wu2)
    }

    /// The exact optimum by enumeration of every working set (3^M): for each, the
    /// equality-constrained optimum; the feasible one of least cost is the QP's minimum.
    fn brute<const N: usize, const M: usize>(
        s: &Wls<N, M>,
        b: &SMatrix<f64, N, M>,
        v: &SVector<f64, N>,
        lo: &SVector<f64, M>,
        hi: &SVector<f64, M>,
    ) -> SVector<f64, M> {
        let c = s.bt_wv2 * v;
        let mut best = (f64::INFINITY, SVector::zeros());
        for code in 0..3usize.pow(M as u32) {
            let mut k = code;
            let mut fixed = SVector::<f64, M>::zeros();
            let mut ws = [0i8; M];
            for i in 0..M {
                ws[i] = (k % 3) as i8 - 1;
                k /= 3;
                fixed[i] = match ws[i] {
                    -1 => lo[i],
                    1 => hi[i],
                    _ => 0.0,
                };
            }
            let u = equality_optimum(&s.h, &c, &ws, &fixed, &mut None).unwrap();
            if (0..M).all(|i| u[i] >= lo[i] - 1e-9 && u[i] <= hi[i] + 1e-9) {
                let j = cost(s, b, v, &u);
                if j < best.0 {
                    best = (j, u);
                }
            }
        }
        best.1
    }

    /// [`cholesky`] and [`cholesky_solve`] are nalgebra's `Cholesky::new` and `solve` to the
    /// bit (also where nalgebra's factorisation fails), for sizes below and above the eight
    /// accumulators of nalgebra's dot product, on reduced matrices as the solver forms them.
    #[test]
    fn written_out_cholesky_gives_nalgebras_bits() {
        fn check<const M: usize>(rng: &mut ChaCha8Rng) {
            for case in 0..200 {
                let a = SMatrix::<f64, M, M>::from_fn(|_, _| rng.random_range(-1.0..1.0));
                let mut h = a * a.transpose() + SMatrix::identity() * 1e-6;
                if case % 3 == 0 {
                    let i = rng.random_range(0..M);
                    h.row_mut(i).fill(0.0);
                    h.column_mut(i).fill(0.0);
                    h[(i, i)] = 1.0;
                }
                if case % 17 == 0 {
                    // not positive definite
                    h[(M - 1, M - 1)] = -1.0;
                }
                let b = SVector::<f64, M>::from_fn(|_, _| rng.random_range(-5.0..5.0));
                let mine = cholesky(h);
                let theirs = nalgebra::Cholesky::new(h);
                assert_eq!(mine.is_some(), theirs.is_some(), "case {case}");
                if let (Some(l), Some(ch)) = (mine, theirs) {
                    let want = ch.l();
                    assert_eq!(l.lower_triangle().map(f64::to_bits), want.map(f64::to_bits));
                    let x = cholesky_solve(&l, &b);
                    assert_eq!(x.map(f64::to_bits), ch.solve(&b).map(f64::to_bits));
                }
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        check::<6>(&mut rng);
        check::<8>(&mut rng);
        check::<12>(&mut rng);
        check::<20>(&mut rng);
    }

    /// The factor kept from the previous step gives the same bits as factorising afresh, over
    /// sequences of steps whose working sets change and repeat.
    #[test]
    fn cached_factor_gives_the_same_bits_as_a_fresh_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut reused = 0;
        for _ in 0..50 {
            let b = SMatrix::<f64, 3, 6>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let wv = SVector::<f64, 3>::from_fn(|_, _| rng.random_range(0.5..2.0));
            let mut cached = Wls::new(wv, SVector::repeat(0.01), 1e-4, 100);
            cached.set_b(&b, &SVector::repeat(1.0));
            let mut fresh = cached.clone();
            let (lo, hi) = (SVector::repeat(-100.0), SVector::repeat(100.0));
            for _ in 0..20 {
                let v = SVector::<f64, 3>::from_fn(|_, _| rng.random_range(-300.0..300.0));
                reused += usize::from(
                    cached
                        .factor
                        .as_ref()
                        .is_some_and(|(m, _)| *m == mask(&cached.ws)),
                );
                let (uc, ic) = cached.solve(&v, &lo, &hi);
                fresh.factor = None;
                let (uf, ifr) = fresh.solve(&v, &lo, &hi);
                assert_eq!(uc.map(f64::to_bits), uf.map(f64::to_bits));
                assert_eq!((ic, cached.ws), (ifr, fresh.ws));
            }
        }
        assert!(reused > 100, "the factor was reused {reused} times");
    }

    /// The written-out products of the rebuild (the solver's H and max |H|) are nalgebra's
    /// forms to the bit, and the weighted pseudo-inverse by Cholesky is the LU form's to
    /// 1e-8 of its largest entry, over sequences in which the
    /// effectiveness of some thrusters moves (exact zeros of both signs in B, lost thrusters
    /// and a passive row included).
    #[test]
    fn written_out_products_give_the_same_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut worst = 0.0f64;
        let bits = |m: &SMatrix<f64, 8, 8>| m.map(f64::to_bits);
        for case in 0..100 {
            let mut b = SMatrix::<f64, 6, 8>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            // zeros as in ODIN's B (vertical and horizontal thrusters) and a passive row
            for j in 0..8 {
                for i in 0..6 {
                    if rng.random_range(0.0..1.0) < 0.3 {
                        b[(i, j)] = if rng.random_range(0.0..1.0) < 0.5 {
                            0.0
                        } else {
                            -0.0
                        };
                    }
                }
            }
            if case % 4 == 0 {
                b.row_mut(5).fill(0.0);
            }
            let wv = SVector::<f64, 6>::from_fn(|_, _| rng.random_range(0.001..0.1));
            let mut inc = Wls::new(wv, SVector::repeat(0.005), 1e-9, 100);
            let mut eff = SVector::<f64, 8>::repeat(1.0);
            let mut b_eff = b;
            inc.set_b(&b_eff, &eff);
            for _ in 0..10 {
                for j in 0..8 {
                    if rng.random_range(0.0..1.0) < 0.3 {
                        let e: f64 = rng.random_range(0.0..1.2);
                        eff[j] = if e < 0.2 { 0.0 } else { e.min(1.0) };
                        for i in 0..6 {
                            b_eff[(i, j)] = b[(i, j)] * eff[j];
                        }
                    }
                }
                inc.set_b(&b_eff, &eff);
                let mut full = Wls::new(wv, SVector::repeat(0.005), 1e-9, 100);
                full.set_b(&b_eff, &eff);
                // the full rebuild as it was written: nalgebra's product
                let bt = SMatrix::<f64, 8, 6>::from_fn(|j, i| b_eff[(i, j)] * full.wv2[i]);
                let mut h = bt * b_eff;
                for j in 0..8 {
                    let pen = if eff[j] == 0.0 { LOST_PENALTY } else { 1.0 };
                    h[(j, j)] += full.eps * full.wu2[j] * pen;
                }
                assert_eq!(bits(&inc.h), bits(&h));
                assert_eq!(bits(&full.h), bits(&h));
                assert_eq!(inc.h_abs_max.to_bits(), h.abs().max().to_bits());
                assert_eq!(inc.bt_wv2.map(f64::to_bits), bt.map(f64::to_bits));
                // the weighted pseudo-inverse by Cholesky is the LU form's to rounding: 1e-8
                // of its largest entry (G's condition is up to 1/RANK_RIDGE = 1e7)
                let want = weighted_pinv_lu(&b_eff, &eff, 1e-7);
                let got = weighted_pinv(&b_eff, &eff, 1e-7);
                let d = (got - want).abs().max();
                assert!(d <= 1e-8 * want.abs().max(), "case {case}: {d:e}");
                worst = worst.max(d / want.abs().max());
            }
        }
        eprintln!("weighted_pinv: largest relative difference to the LU form {worst:e}");
    }

    #[test]
    fn active_set_matches_the_enumerated_optimum_on_random_problems() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut max_iter_seen = 0;
        for case in 0..200 {
            let b = SMatrix::<f64, 3, 6>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let wv = SVector::<f64, 3>::from_fn(|_, _| rng.random_range(0.5..2.0));
            let mut s = Wls::new(wv, SVector::repeat(0.01), 1e-4, 100);
            s.set_b(&b, &SVector::repeat(1.0));
            let mut prev_u = SVector::<f64, 6>::zeros();
            for _ in 0..3 {
                // a sequence of steps: the warm start carries over
                let v = SVector::<f64, 3>::from_fn(|_, _| rng.random_range(-300.0..300.0));
                let lo = prev_u.map(|p: f64| (p - 40.0).max(-100.0));
                let hi = prev_u.map(|p: f64| (p + 40.0).min(100.0));
                let (u, it) = s.solve(&v, &lo, &hi);
                max_iter_seen = max_iter_seen.max(it);
                let want = brute(&s, &b, &v, &lo, &hi);
                let (jg, jw) = (cost(&s, &b, &v, &u), cost(&s, &b, &v, &want));
                assert!(
                    jg <= jw * (1.0 + 1e-9) + 1e-9,
                    "case {case}: cost {jg} > optimum {jw}\n{u}\n{want}"
                );
                assert!((0..6).all(|i| u[i] >= lo[i] && u[i] <= hi[i]), "limits");
                prev_u = u;
            }
        }
        assert!(max_iter_seen < 100, "hit the iteration limit");
    }

    #[test]
    fn warm_start_converges_in_one_iteration_when_nothing_changes() {
        let b = SMatrix::<f64, 2, 4>::new(1.0, 0.5, -0.3, 0.2, 0.1, 1.0, 0.4, -1.0);
        let mut s = Wls::new(SVector::repeat(1.0), SVector::repeat(0.01), 1e-6, 100);
        s.set_b(&b, &SVector::repeat(1.0));
        let v = SVector::<f64, 2>::new(500.0, -50.0);
        let (lo, hi) = (SVector::repeat(-100.0), SVector::repeat(100.0));
        let (u1, it1) = s.solve(&v, &lo, &hi);
        let (u2, it2) = s.solve(&v, &lo, &hi);
        assert!(it1 > 1);
        assert_eq!(it2, 1);
        assert!((u1 - u2).norm() < 1e-12);
    }
}
