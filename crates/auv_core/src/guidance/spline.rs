//! Cubic splines for paths given as samples or waypoints: C² piecewise cubics through knots
//! (t_k, y_k), one per DOF, with analytic first and second derivatives. Evaluation finds the
//! segment by binary search (O(log n)) and allocates nothing.
//!
//! The slopes at the knots solve the usual tridiagonal system (de Boor, *A Practical Guide to
//! Splines*, ch. IV; the formulation of SciPy's `CubicSpline`), by Gaussian elimination with
//! partial pivoting (the not-a-knot end rows are not diagonally dominant); each segment is then
//! the cubic Hermite polynomial of its end values and slopes.

use crate::error::{AuvError, Result};

/// What closes the spline's system at its two ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndCondition {
    /// The first two and the last two segments are each one cubic (a continuous third
    /// derivative at the second and the second-to-last knot): a cubic is reproduced exactly.
    /// Three knots: the parabola through them; two: the straight line.
    NotAKnot,
    /// Zero velocity at both ends (clamped): the path starts and stops at rest.
    ZeroVelocity,
}

/// A C² cubic spline through `n ≥ 2` knots in `dof` dimensions. Segment k, for
/// t in [t_k, t_{k+1}], s = t − t_k: y_i(t) = c0 + c1 s + c2 s² + c3 s³.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    dof: usize,
    /// Coefficients, segment-major: `coef[k * dof + i]` = [c0, c1, c2, c3] of DOF i on segment k.
    coef: Vec<[f64; 4]>,
}

impl CubicSpline {
    /// Fit through `rows[k]` (one value per DOF) at strictly increasing finite times `t[k]` (s).
    /// Errs (naming `what`) on fewer than two knots, rows of unequal length, times not
    /// strictly increasing, or a non-finite value.
    /// `t_name`, `v_name`: the parameters' names in errors (e.g. `trajectory.t`).
    pub fn fit(
        t: &[f64],
        rows: &[Vec<f64>],
        end: EndCondition,
        t_name: &str,
        v_name: &str,
    ) -> Result<Self> {
        let n = t.len();
        if n < 2 || rows.len() != n {
            return Err(AuvError::invalid(
                v_name,
                format!("{n} times for {} rows", rows.len()),
                "at least 2 points, as many times as rows",
            ));
        }
        let dof = rows[0].len();
        for (k, r) in rows.iter().enumerate() {
            if r.len() != dof {
                return Err(AuvError::invalid(
                    format!("{v_name}[{k}]"),
                    format!("{} values", r.len()),
                    format!("{dof} values, as in the first row"),
                ));
            }
            if let Some(i) = r.iter().position(|x| !x.is_finite()) {
                return Err(AuvError::invalid(
                    format!("{v_name}[{k}][{i}]"),
                    r[i],
                    "a finite number",
                ));
            }
        }
        for k in 1..n {
            if !(t[k].is_finite() && t[k - 1].is_finite() && t[k] > t[k - 1]) {
                return Err(AuvError::invalid(
                    format!("{t_name}[{k}]"),
                    t[k],
                    "finite, strictly increasing times",
                ));
            }
        }
        let dx: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let mut coef = vec![[0.0; 4]; (n - 1) * dof];
        let mut w = Work {
            dl: vec![0.0; n - 1],
            d: vec![0.0; n],
            du: vec![0.0; n - 1],
            b: vec![0.0; n],
        };
        let mut m = vec![0.0; n - 1];
        for i in 0..dof {
            for k in 0..n - 1 {
                m[k] = (rows[k + 1][i] - rows[k][i]) / dx[k];
            }
            w.slopes(t, &dx, &m, end);
            let s = &w.b;
            for k in 0..n - 1 {
                let (h, s0, s1) = (dx[k], s[k], s[k + 1]);
                coef[k * dof + i] = [
                    rows[k][i],
                    s0,
                    (3.0 * m[k] - 2.0 * s0 - s1) / h,
                    (s0 + s1 - 2.0 * m[k]) / (h * h),
                ];
            }
        }
        Ok(CubicSpline {
            t: t.to_vec(),
            dof,
            coef,
        })
    }

    /// Number of DOF.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The knots' times (s).
    pub fn knots(&self) -> &[f64] {
        &self.t
    }

    /// First and last knot times (s).
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// The segment holding `t` and the offset into it (s); `None` outside [t_0, t_{n−1}].
    #[inline]
    fn segment(&self, t: f64) -> Option<(usize, f64)> {
        let n = self.t.len();
        if !(t >= self.t[0] && t <= self.t[n - 1]) {
            return None;
        }
        // t_k <= t < t_{k+1}, the last segment closed at its end
        let k = (self.t.partition_point(|&x| x <= t) - 1).min(n - 2);
        Some((k, t - self.t[k]))
    }

    /// Value, velocity and acceleration at `t` into `pos`, `vel`, `acc` (each of length
    /// `dof`). Outside the knots' span the end value is held (velocity and acceleration 0).
    #[inline]
    pub fn eval(&self, t: f64, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
        match self.segment(t) {
            Some((k, s)) => {
                let c = &self.coef[k * self.dof..(k + 1) * self.dof];
                for i in 0..self.dof {
                    let [c0, c1, c2, c3] = c[i];
                    pos[i] = c0 + s * (c1 + s * (c2 + s * c3));
                    vel[i] = c1 + s * (2.0 * c2 + s * 3.0 * c3);
                    acc[i] = 2.0 * c2 + 6.0 * c3 * s;
                }
            }
            None => {
                self.hold(t, pos);
                vel[..self.dof].fill(0.0);
                acc[..self.dof].fill(0.0);
            }
        }
    }

    /// Value only at `t` (held outside the span).
    #[inline]
    pub fn value(&self, t: f64, pos: &mut [f64]) {
        match self.segment(t) {
            Some((k, s)) => {
                let c = &self.coef[k * self.dof..(k + 1) * self.dof];
                for (p, &[c0, c1, c2, c3]) in pos.iter_mut().zip(c) {
                    *p = c0 + s * (c1 + s * (c2 + s * c3));
                }
            }
            None => self.hold(t, pos),
        }
    }

    fn hold(&self, t: f64, pos: &mut [f64]) {
        let n = self.t.len();
        let (k, s) = if t < self.t[0] || t.is_nan() {
            (0, 0.0)
        } else {
            (n - 2, self.t[n - 1] - self.t[n - 2])
        };
        let c = &self.coef[k * self.dof..(k + 1) * self.dof];
        for (p, &[c0, c1, c2, c3]) in pos.iter_mut().zip(c) {
            *p = c0 + s * (c1 + s * (c2 + s * c3));
        }
    }

    /// The largest |velocity| and |acceleration| per DOF over [`lo`, `hi`] (s), exactly (the
    /// velocity of a segment is a quadratic: its ends and its vertex; the acceleration is
    /// linear: its ends), maxed into `v` and `a`. Outside the span the path is held (0).
    pub fn envelope(&self, lo: f64, hi: f64, v: &mut [f64], a: &mut [f64]) {
        for k in 0..self.t.len() - 1 {
            let (s0, s1) = (
                (lo.max(self.t[k]) - self.t[k]).max(0.0),
                hi.min(self.t[k + 1]) - self.t[k],
            );
            if s1 < s0 {
                continue;
            }
            for i in 0..self.dof {
                let [_, c1, c2, c3] = self.coef[k * self.dof + i];
                let vel = |s: f64| c1 + s * (2.0 * c2 + s * 3.0 * c3);
                let mut top = vel(s0).abs().max(vel(s1).abs());
                if c3 != 0.0 {
                    let sv = -c2 / (3.0 * c3);
                    if sv > s0 && sv < s1 {
                        top = top.max(vel(sv).abs());
                    }
                }
                v[i] = v[i].max(top);
                let acc = |s: f64| (2.0 * c2 + 6.0 * c3 * s).abs();
                a[i] = a[i].max(acc(s0).max(acc(s1)));
            }
        }
    }
}

/// The tridiagonal system of the knot slopes (sub-, main, super-diagonal, right-hand side).
struct Work {
    dl: Vec<f64>,
    d: Vec<f64>,
    du: Vec<f64>,
    b: Vec<f64>,
}

impl Work {
    /// The knot slopes of one DOF into `b`: secants `m` over intervals `dx` of knots `t`.
    fn slopes(&mut self, t: &[f64], dx: &[f64], m: &[f64], end: EndCondition) {
        let Work { dl, d, du, b } = self;
        let n = t.len();
        if n == 2 {
            let s = match end {
                EndCondition::NotAKnot => m[0],
                EndCondition::ZeroVelocity => 0.0,
            };
            b[0] = s;
            b[1] = s;
            return;
        }
        if n == 3 && end == EndCondition::NotAKnot {
            // the parabola through the three points: p'(x) = m0 + c (2x − t0 − t1)
            let c = (m[1] - m[0]) / (t[2] - t[0]);
            for k in 0..3 {
                b[k] = m[0] + c * (2.0 * t[k] - t[0] - t[1]);
            }
            return;
        }
        for k in 1..n - 1 {
            dl[k - 1] = dx[k];
            d[k] = 2.0 * (dx[k - 1] + dx[k]);
            du[k] = dx[k - 1];
            b[k] = 3.0 * (dx[k] * m[k - 1] + dx[k - 1] * m[k]);
        }
        match end {
            EndCondition::NotAKnot => {
                let w = t[2] - t[0];
                d[0] = dx[1];
                du[0] = w;
                b[0] = ((dx[0] + 2.0 * w) * dx[1] * m[0] + dx[0] * dx[0] * m[1]) / w;
                let w = t[n - 1] - t[n - 3];
                dl[n - 2] = w;
                d[n - 1] = dx[n - 3];
                b[n - 1] = (dx[n - 2] * dx[n - 2] * m[n - 3]
                    + (2.0 * w + dx[n - 2]) * dx[n - 3] * m[n - 2])
                    / w;
            }
            EndCondition::ZeroVelocity => {
                d[0] = 1.0;
                du[0] = 0.0;
                b[0] = 0.0;
                dl[n - 2] = 0.0;
                d[n - 1] = 1.0;
                b[n - 1] = 0.0;
            }
        }
        solve_tridiagonal(dl, d, du, b);
    }
}

/// Solve A x = b in place (b becomes x) for tridiagonal A: sub-diagonal `dl` (A[k+1][k]),
/// diagonal `d`, super-diagonal `du` (A[k][k+1]); Gaussian elimination with partial pivoting
/// (LAPACK's `dgtsv`; `dl` then holds the second super-diagonal of U). A must be nonsingular
/// (the spline systems on distinct knots are).
fn solve_tridiagonal(dl: &mut [f64], d: &mut [f64], du: &mut [f64], b: &mut [f64]) {
    let n = d.len();
    for k in 0..n - 1 {
        if d[k].abs() >= dl[k].abs() {
            let f = dl[k] / d[k];
            d[k + 1] -= f * du[k];
            b[k + 1] -= f * b[k];
            dl[k] = 0.0;
        } else {
            // swap rows k and k+1
            let f = d[k] / dl[k];
            d[k] = dl[k];
            let tmp = d[k + 1];
            d[k + 1] = du[k] - f * tmp;
            if k + 2 < n {
                dl[k] = du[k + 1];
                du[k + 1] = -f * dl[k];
            } else {
                dl[k] = 0.0;
            }
            du[k] = tmp;
            let bk = b[k];
            b[k] = b[k + 1];
            b[k + 1] = bk - f * b[k + 1];
        }
    }
    b[n - 1] /= d[n - 1];
    if n > 1 {
        b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2];
    }
    for k in (0..n.saturating_sub(2)).rev() {
        b[k] = (b[k] - du[k] * b[k + 1] - dl[k] * b[k + 2]) / d[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval1(s: &CubicSpline, t: f64) -> (f64, f64, f64) {
        let (mut p, mut v, mut a) = ([0.0], [0.0], [0.0]);
        s.eval(t, &mut p, &mut v, &mut a);
        (p[0], v[0], a[0])
    }

    /// Irregular knots: spacing 0.05–0.35 s, an arbitrary phase.
    fn knots() -> Vec<f64> {
        let mut t = vec![0.037];
        for k in 0..40 {
            t.push(t[k] + 0.05 + 0.3 * ((k as f64 * 1.7).sin() * 0.5 + 0.5));
        }
        t
    }

    /// A cubic sampled at irregular knots is reproduced exactly by the not-a-knot spline,
    /// value, velocity and acceleration, between the knots too.
    #[test]
    fn not_a_knot_reproduces_a_cubic() {
        let f = |t: f64| {
            (
                1.5 - 0.7 * t + 0.3 * t * t - 0.02 * t * t * t,
                -0.7 + 0.6 * t - 0.06 * t * t,
                0.6 - 0.12 * t,
            )
        };
        let t = knots();
        let rows: Vec<Vec<f64>> = t.iter().map(|&x| vec![f(x).0]).collect();
        let s = CubicSpline::fit(&t, &rows, EndCondition::NotAKnot, "t", "p").unwrap();
        for j in 0..=1000 {
            let x = t[0] + (t[t.len() - 1] - t[0]) * j as f64 / 1000.0;
            let (p, v, a) = eval1(&s, x);
            let (pe, ve, ae) = f(x);
            assert!((p - pe).abs() < 1e-10, "t {x}: {p} vs {pe}");
            assert!((v - ve).abs() < 1e-9, "t {x}: {v} vs {ve}");
            assert!((a - ae).abs() < 1e-8, "t {x}: {a} vs {ae}");
        }
    }

    /// Three knots: the parabola through them; two: the line; both for every time in between.
    #[test]
    fn few_knots_give_the_parabola_and_the_line() {
        let t = [0.0, 0.4, 1.5];
        let f = |x: f64| 2.0 - x + 0.8 * x * x;
        let rows: Vec<Vec<f64>> = t.iter().map(|&x| vec![f(x)]).collect();
        let s = CubicSpline::fit(&t, &rows, EndCondition::NotAKnot, "t", "p").unwrap();
        for x in [0.1, 0.4, 0.9, 1.5] {
            let (p, v, a) = eval1(&s, x);
            assert!((p - f(x)).abs() < 1e-12 && (v - (-1.0 + 1.6 * x)).abs() < 1e-12);
            assert!((a - 1.6).abs() < 1e-11, "{a}");
        }
        let s = CubicSpline::fit(
            &[1.0, 3.0],
            &[vec![1.0], vec![5.0]],
            EndCondition::NotAKnot,
            "t",
            "p",
        )
        .unwrap();
        assert_eq!(eval1(&s, 2.0), (3.0, 2.0, 0.0));
    }

    /// C² at every knot on arbitrary data (left and right limits of value, velocity,
    /// acceleration agree), and the analytic derivatives are those of the polynomial
    /// (central differences of the value, and of the velocity).
    #[test]
    fn c2_at_knots_and_analytic_derivatives() {
        let t = knots();
        let rows: Vec<Vec<f64>> = t
            .iter()
            .enumerate()
            .map(|(k, &x)| vec![(3.0 * x).sin() + 0.1 * (k % 3) as f64, x.cos()])
            .collect();
        for end in [EndCondition::NotAKnot, EndCondition::ZeroVelocity] {
            let s = CubicSpline::fit(&t, &rows, end, "t", "p").unwrap();
            let at = |x: f64| {
                let (mut p, mut v, mut a) = ([0.0; 2], [0.0; 2], [0.0; 2]);
                s.eval(x, &mut p, &mut v, &mut a);
                (p, v, a)
            };
            for (k, &x) in t.iter().enumerate() {
                let (p, _, _) = at(x);
                assert!((p[0] - rows[k][0]).abs() < 1e-12 && (p[1] - rows[k][1]).abs() < 1e-12);
                if k == 0 || k == t.len() - 1 {
                    continue;
                }
                // the segment on the left, evaluated at its right end
                let c = &s.coef[(k - 1) * 2..k * 2];
                let h = x - t[k - 1];
                for i in 0..2 {
                    let [c0, c1, c2, c3] = c[i];
                    let left = (
                        c0 + h * (c1 + h * (c2 + h * c3)),
                        c1 + h * (2.0 * c2 + h * 3.0 * c3),
                        2.0 * c2 + 6.0 * c3 * h,
                    );
                    let (p, v, a) = at(x);
                    let scale = 1.0 + a[i].abs();
                    assert!((left.0 - p[i]).abs() < 1e-11, "{end:?} knot {k}: value");
                    assert!((left.1 - v[i]).abs() < 1e-10, "{end:?} knot {k}: velocity");
                    assert!(
                        (left.2 - a[i]).abs() < 1e-8 * scale,
                        "{end:?} knot {k}: accel"
                    );
                }
            }
            let hh = 1e-5;
            for j in 1..200 {
                let x = t[0] + (t[t.len() - 1] - t[0]) * j as f64 / 200.0 + 1.3e-4;
                let (_, v, a) = at(x);
                let (pp, vp, _) = at(x + hh);
                let (pm, vm, _) = at(x - hh);
                for i in 0..2 {
                    assert!(
                        (v[i] - (pp[i] - pm[i]) / (2.0 * hh)).abs() < 1e-6,
                        "v at {x}"
                    );
                    assert!(
                        (a[i] - (vp[i] - vm[i]) / (2.0 * hh)).abs() < 1e-5,
                        "a at {x}"
                    );
                }
            }
        }
    }

    /// The zero-velocity ends start and stop at rest; outside the span the ends are held.
    #[test]
    fn zero_velocity_ends_and_hold() {
        let t = [0.0, 2.0, 5.0, 6.0];
        let rows = vec![vec![0.0], vec![3.0], vec![-1.0], vec![2.0]];
        let s = CubicSpline::fit(&t, &rows, EndCondition::ZeroVelocity, "t", "p").unwrap();
        assert_eq!(eval1(&s, 0.0).1, 0.0);
        assert!(eval1(&s, 6.0).1.abs() < 1e-12);
        assert!(eval1(&s, 1.0).1.abs() > 0.5);
        assert_eq!(eval1(&s, -3.0), (0.0, 0.0, 0.0));
        let (p, v, a) = eval1(&s, 9.0);
        assert!((p - 2.0).abs() < 1e-12 && v == 0.0 && a == 0.0);
        // two points at rest at both ends: the smoothstep 3u² − 2u³
        let s = CubicSpline::fit(
            &[0.0, 2.0],
            &[vec![1.0], vec![3.0]],
            EndCondition::ZeroVelocity,
            "t",
            "p",
        )
        .unwrap();
        let (p, v, a) = eval1(&s, 0.5);
        let u: f64 = 0.25;
        assert!((p - (1.0 + 2.0 * (3.0 * u * u - 2.0 * u * u * u))).abs() < 1e-12);
        assert!((v - 2.0 * 6.0 * u * (1.0 - u) / 2.0).abs() < 1e-12);
        assert!((a - 2.0 * (6.0 - 12.0 * u) / 4.0).abs() < 1e-12);
    }

    /// The envelope is the maximum over a dense sampling (to the sampling's resolution), never
    /// below it, and counts only [lo, hi].
    #[test]
    fn envelope_is_the_true_maximum() {
        let t = knots();
        let rows: Vec<Vec<f64>> = t.iter().map(|&x| vec![(2.0 * x).sin() * 3.0]).collect();
        let s = CubicSpline::fit(&t, &rows, EndCondition::NotAKnot, "t", "p").unwrap();
        let (lo, hi) = (1.0, 6.0);
        let (mut v, mut a) = ([0.0], [0.0]);
        s.envelope(lo, hi, &mut v, &mut a);
        let (mut vs, mut as_) = (0.0f64, 0.0f64);
        for j in 0..=200_000 {
            let x = lo + (hi - lo) * j as f64 / 200_000.0;
            let (_, vv, aa) = eval1(&s, x);
            vs = vs.max(vv.abs());
            as_ = as_.max(aa.abs());
        }
        assert!(v[0] >= vs - 1e-12 && v[0] - vs < 1e-6, "{} vs {vs}", v[0]);
        assert!(
            a[0] >= as_ - 1e-12 && a[0] - as_ < 1e-3,
            "{} vs {as_}",
            a[0]
        );
        // about the sine's own: 6 m/s, 12 m/s² (the knots are 0.05–0.35 s apart)
        assert!(
            (v[0] - 6.0).abs() < 0.05 && (a[0] - 12.0).abs() < 0.6,
            "{v:?} {a:?}"
        );
    }

    #[test]
    fn fit_rejects_bad_input_naming_it() {
        let e = |t: &[f64], r: Vec<Vec<f64>>| {
            CubicSpline::fit(
                t,
                &r,
                EndCondition::NotAKnot,
                "trajectory.t",
                "trajectory.values",
            )
            .unwrap_err()
            .to_string()
        };
        assert!(e(&[0.0], vec![vec![1.0]]).contains("at least 2 points"));
        assert!(e(&[0.0, 0.0], vec![vec![1.0], vec![2.0]]).contains("trajectory.t[1]"));
        assert!(e(&[0.0, 1.0], vec![vec![1.0], vec![f64::NAN]]).contains("trajectory.values[1][0]"));
        assert!(e(&[0.0, 1.0], vec![vec![1.0], vec![2.0, 3.0]]).contains("trajectory.values[1]"));
    }

    /// The pivoting solver on a system whose first pivot is small against its sub-diagonal.
    #[test]
    fn tridiagonal_solver_pivots() {
        // A = [[1e-12, 1, 0], [1, 1, 1], [0, 2, 3]], x = [1, 2, 3]
        let (mut dl, mut d, mut du) = ([1.0, 2.0], [1e-12, 1.0, 3.0], [1.0, 1.0]);
        let mut b = [1e-12 + 2.0, 6.0, 13.0];
        solve_tridiagonal(&mut dl, &mut d, &mut du, &mut b);
        for (x, want) in b.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - want).abs() < 1e-10, "{b:?}");
        }
    }
}
