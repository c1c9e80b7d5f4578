//! The reference model of Eq. 9: a second-order filter per DOF,
//! η̈_R = ω_n² (η_d − η_R) − 2 ξ ω_n η̇_R, with η_R(0) = η_d(0), η̇_R(0) = 0; and its
//! saturated, lag-free form ([`ReferenceKind::Saturated`]) after Fossen (2021), Handbook of
//! Marine Craft Hydrodynamics and Motion Control, 2nd ed., §12.1 (velocity-saturated reference
//! models), with feedforward of the desired velocity and acceleration.

use super::{wrap_error, GuidanceConfig, ReferenceKind};
use crate::allocation::Allocation;
use crate::vehicle::Vehicle;
use nalgebra::SVector;

/// η_d and its first two time derivatives (zeros where not needed).
#[derive(Clone, Copy, Debug)]
pub struct Desired<const N: usize> {
    pub eta: SVector<f64, N>,
    pub eta_dot: SVector<f64, N>,
    pub eta_ddot: SVector<f64, N>,
}

impl<const N: usize> Default for Desired<N> {
    fn default() -> Self {
        Desired {
            eta: SVector::zeros(),
            eta_dot: SVector::zeros(),
            eta_ddot: SVector::zeros(),
        }
    }
}

/// Share of a DOF's thrust capacity the nominal drag may take at the derived v_max.
pub const VELOCITY_SHARE: f64 = 0.1;
/// Share of a DOF's thrust capacity the derived a_max may take (over the nominal M_ii).
pub const ACCELERATION_SHARE: f64 = 0.025;
/// The derived angular a_max is at most this × the angular v_max (1/s).
pub const TURN_RATE: f64 = 0.6;
/// Share of the path's top speed the floor of the derived v_max adds for catching up with the
/// path, healthy thrusters: v_max,i ≥ (1 + 0.25) |η̇_d,i|max + 0.05.
pub const PATH_MARGIN: f64 = 0.25;
/// The same share once the allocator believes a thruster lost: v_max,i ≥ |η̇_d,i|max + 0.05.
/// The approach then closes on the path at ≥ 0.05 m/s where the path is fastest (faster
/// elsewhere) instead of at 25 % of its speed: on RexROV the 25 % floor (1.36 m/s in surge)
/// is above the speed its thrusters afford (1.10 m/s healthy, 0.98 m/s with a horizontal
/// thruster lost), and a horizontal thruster lost at that speed capsized 37 of 200 far
/// starts (`docs/verdicts.md`).
pub const PATH_MARGIN_AFTER_FAULT: f64 = 0.0;

/// Limits of the saturated reference derived from the vehicle and the path: v_max,i is the
/// larger of the speed at which the nominal model's drag in DOF i takes [`VELOCITY_SHARE`] of the
/// DOF's thrust capacity and (1 + `path_margin`) × the path's own top speed + 0.05
/// (`path_margin`: [`PATH_MARGIN`] for the healthy thrusters, [`PATH_MARGIN_AFTER_FAULT`] for
/// the ones the allocator believes left); a_max,i the larger of
/// [`ACCELERATION_SHARE`] of the capacity over the nominal M_ii and 2 × the path's top
/// acceleration + 0.02. For a 6-DOF vehicle the angular limits are further capped so that the
/// Coriolis force m ω v of turning at ω_max while moving at the translational v_max takes at
/// most the velocity share of the weakest translational capacity, and a_max,rot ≤
/// [`TURN_RATE`] ω_max. Small shares on purpose: the thrusters' rate limits, the current and a
/// nominal model that may be half the true one must still leave the law room to follow
/// (`docs/guidance.md` has the study that set them). `path_v`, `path_a`: the path's top
/// |η̇_d|, |η̈_d| per DOF; `capacity` in N, N·m (Σ_j |B_ij| u_ref,j over the thrusters
/// counted); the limits in m/s, rad/s and m/s², rad/s².
pub fn derived_limits<const N: usize, V: Vehicle<N>>(
    nominal: &V,
    capacity: &SVector<f64, N>,
    path_v: &SVector<f64, N>,
    path_a: &SVector<f64, N>,
    path_margin: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let zero = SVector::<f64, N>::zeros();
    let g0 = nominal.forces(&zero, &zero, &zero);
    let m = nominal.mass();
    let mut v_max = SVector::<f64, N>::zeros();
    let mut a_max = SVector::<f64, N>::zeros();
    for i in 0..N {
        let f = VELOCITY_SHARE * capacity[i];
        let drag = |v: f64| {
            let mut nu = zero;
            nu[i] = v;
            (nominal.forces(&zero, &nu, &nu) - g0)[i]
        };
        // bisection on the monotone drag curve, in (0, 20] m/s or rad/s
        let (mut lo, mut hi) = (0.0, 20.0);
        if drag(hi) <= f {
            lo = hi;
        } else {
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if drag(mid) < f {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
        }
        v_max[i] = lo.max((1.0 + path_margin) * path_v[i] + 0.05);
        a_max[i] = (ACCELERATION_SHARE * capacity[i] / m[(i, i)]).max(2.0 * path_a[i] + 0.02);
    }
    if N == 6 {
        // turning: the Coriolis force m ω v of a turn at ω_max while moving at the translational
        // v_max may take at most the velocity share of the weakest translational capacity, and
        // ω_max is reached in no less than 1/TURN_RATE s
        let (mut fmin, mut mv) = (f64::INFINITY, 0.0f64);
        for i in 0..3 {
            fmin = fmin.min(capacity[i]);
            mv = mv.max(m[(i, i)] * v_max[i]);
        }
        let w = VELOCITY_SHARE * fmin / mv.max(1e-9);
        for i in 3..6 {
            v_max[i] = v_max[i].min(w).max(1.25 * path_v[i] + 0.02);
            a_max[i] = a_max[i].min(w * TURN_RATE).max(2.0 * path_a[i] + 0.01);
        }
    }
    (v_max, a_max)
}

/// Share of a_max the saturated reference plans to brake with (the rest is left for the path's
/// own acceleration).
pub const BRAKING_SHARE: f64 = 0.5;

/// The velocity that closes a position error `e` with gain `k` (1/s) near zero and, farther
/// out, no faster than braking at `a` allows: k e for |e| ≤ a/k², else
/// sign(e) √(2a(|e| − a/(2k²))) (C¹ at the junction). The "square-root controller" of
/// multicopter position control (e.g. ArduPilot's `sqrt_controller`); without it a reference
/// whose acceleration saturates overshoots a far target and rings around it.
#[inline]
pub fn sqrt_controller(e: f64, k: f64, a: f64) -> f64 {
    SqrtController::new(k, a).eval(e, k)
}

/// [`sqrt_controller`] with its constants for one (k, a) formed once: the same operations on
/// e, so the same bits.
#[derive(Clone, Copy, Debug)]
struct SqrtController {
    /// a/k² (the end of the linear part); NaN when a is not a finite positive number (then the
    /// law is k e everywhere).
    lin: f64,
    /// 2a and ½ a/k².
    two_a: f64,
    half_lin: f64,
}

impl SqrtController {
    #[inline]
    fn new(k: f64, a: f64) -> Self {
        if a.is_nan() || a <= 0.0 || a.is_infinite() {
            return SqrtController {
                lin: f64::NAN,
                two_a: f64::NAN,
                half_lin: f64::NAN,
            };
        }
        let lin = a / (k * k);
        SqrtController {
            lin,
            two_a: 2.0 * a,
            half_lin: 0.5 * lin,
        }
    }

    #[inline]
    fn eval(&self, e: f64, k: f64) -> f64 {
        if self.lin.is_nan() || e.abs() <= self.lin {
            k * e
        } else {
            e.signum() * (self.two_a * (e.abs() - self.half_lin)).sqrt()
        }
    }
}

/// The constants of the saturated reference's law for its current limits.
#[derive(Clone, Copy, Debug)]
struct SatConstants<const N: usize> {
    /// k = ω_n/(2ξ) of the square-root controller, and the velocity loop's gain 2ξω_n.
    k: f64,
    gain: f64,
    sqrt: [SqrtController; N],
}

/// The path's top speed and acceleration per DOF (|η̇_d|, |η̈_d| over the horizon).
#[derive(Clone, Copy, Debug)]
pub struct PathEnvelope<const N: usize> {
    pub v: SVector<f64, N>,
    pub a: SVector<f64, N>,
}

impl<const N: usize> PathEnvelope<N> {
    /// The envelope of `traj` over [0, t_final]: for a user's smooth path (cubic samples,
    /// waypoints) the exact maxima of its spline's derivatives; otherwise sampled (at most
    /// 20 000 points, at least every 0.05 s where the horizon allows).
    pub fn of(traj: &super::trajectory::Trajectory, t_final: f64) -> Self {
        let mut env = PathEnvelope::<N> {
            v: SVector::zeros(),
            a: SVector::zeros(),
        };
        if let Some(s) = traj.spline() {
            s.envelope(0.0, t_final, env.v.as_mut_slice(), env.a.as_mut_slice());
            return env;
        }
        let n = ((t_final / 0.05).ceil() as usize).clamp(1, 20_000);
        for k in 0..=n {
            let t = t_final * k as f64 / n as f64;
            let p: SVector<f64, N> = traj.eval(t);
            let (v, a) = traj.derivs::<N>(t, &p);
            for i in 0..N {
                env.v[i] = env.v[i].max(v[i].abs());
                env.a[i] = env.a[i].max(a[i].abs());
            }
        }
        env
    }
}

/// State (η_R, η̇_R) and parameters (ω_n in rad/s, ξ) of Eq. 9, and the form and limits of
/// the saturated model.
#[derive(Clone, Debug)]
pub struct ReferenceModel<const N: usize> {
    pub omega_n: f64,
    pub xi: f64,
    pub eta_r: SVector<f64, N>,
    pub eta_r_dot: SVector<f64, N>,
    pub kind: ReferenceKind,
    /// Velocity and acceleration limits (saturated form).
    pub v_max: SVector<f64, N>,
    pub a_max: SVector<f64, N>,
    /// Angle errors η_d − η_R as smallest signed angles.
    pub wrap_angles: bool,
    /// Re-derive the limits from the thrust the allocator believes available (None: fixed).
    pub fault_aware: Option<FaultAwareLimits<N>>,
}

/// What the saturated reference's derived limits were derived from, kept to derive them again
/// ([`derived_limits`]) when the set of thrusters the allocator believes lost changes
/// ([`ReferenceModel::follow_believed_thrust`]).
#[derive(Clone, Copy, Debug)]
pub struct FaultAwareLimits<const N: usize> {
    /// The path's top speed and acceleration.
    pub path: PathEnvelope<N>,
    /// The limits of the healthy thrusters (m/s, rad/s; m/s², rad/s²), restored when no
    /// thruster is believed lost.
    pub healthy_v_max: SVector<f64, N>,
    pub healthy_a_max: SVector<f64, N>,
    /// v_max, a_max given by hand: kept, not derived again.
    pub manual_v_max: bool,
    pub manual_a_max: bool,
    /// The thrusters believed lost the limits are derived for (bit j: thruster j).
    pub lost_mask: u64,
}

impl<const N: usize> ReferenceModel<N> {
    /// Start at rest on `eta_d0`.
    pub fn new(omega_n: f64, xi: f64, eta_d0: SVector<f64, N>) -> Self {
        ReferenceModel {
            omega_n,
            xi,
            eta_r: eta_d0,
            eta_r_dot: SVector::zeros(),
            kind: ReferenceKind::Paper,
            v_max: SVector::repeat(f64::INFINITY),
            a_max: SVector::repeat(f64::INFINITY),
            wrap_angles: false,
            fault_aware: None,
        }
    }

    /// Take the form, limits and angle wrapping of `g`; derived limits come from the
    /// controller's `nominal` model and the thrust `capacity` per DOF.
    pub fn configure<V: Vehicle<N>>(
        &mut self,
        g: &GuidanceConfig,
        nominal: &V,
        capacity: &SVector<f64, N>,
        path: &PathEnvelope<N>,
    ) {
        self.kind = g.reference;
        self.wrap_angles = g.wrap_angles;
        self.fault_aware = None;
        if g.reference == ReferenceKind::Saturated {
            let (v, a) = derived_limits(nominal, capacity, &path.v, &path.a, PATH_MARGIN);
            self.v_max = if g.v_max.is_empty() {
                v
            } else {
                SVector::from_column_slice(&g.v_max)
            };
            self.a_max = if g.a_max.is_empty() {
                a
            } else {
                SVector::from_column_slice(&g.a_max)
            };
            if g.fault_aware_limits && (g.v_max.is_empty() || g.a_max.is_empty()) {
                self.fault_aware = Some(FaultAwareLimits {
                    path: *path,
                    healthy_v_max: self.v_max,
                    healthy_a_max: self.a_max,
                    manual_v_max: !g.v_max.is_empty(),
                    manual_a_max: !g.a_max.is_empty(),
                    lost_mask: 0,
                });
            }
        }
    }

    /// The fault-aware approach: when the set of thrusters the allocator believes lost
    /// ([`Allocation::lost_mask`], from the fault estimate, not the true faults) differs from
    /// the one the limits were derived for, derive v_max, a_max again by [`derived_limits`]
    /// from the capacity of the thrusters believed to work ([`Allocation::believed_capacity`])
    /// with the catch-up margin [`PATH_MARGIN_AFTER_FAULT`]; the healthy limits again when none
    /// is believed lost. Otherwise one comparison: no allocation, nothing derived per step.
    /// Limits given by hand are kept. No effect without `guidance.fault_aware_limits` or in
    /// the paper's form.
    #[inline]
    pub fn follow_believed_thrust<const M: usize, V: Vehicle<N>>(
        &mut self,
        nominal: &V,
        alloc: &Allocation<N, M>,
    ) {
        let Some(f) = self.fault_aware.as_mut() else {
            return;
        };
        let mask = alloc.lost_mask();
        if mask == f.lost_mask {
            return;
        }
        f.lost_mask = mask;
        let (v, a) = if mask == 0 {
            (f.healthy_v_max, f.healthy_a_max)
        } else {
            derived_limits(
                nominal,
                &alloc.believed_capacity(),
                &f.path.v,
                &f.path.a,
                PATH_MARGIN_AFTER_FAULT,
            )
        };
        if !f.manual_v_max {
            self.v_max = v;
        }
        if !f.manual_a_max {
            self.a_max = a;
        }
    }

    /// The same model restarted at (η_R, η̇_R) = (`eta_r`, `eta_r_dot`), keeping its form.
    pub fn restart(&mut self, eta_r: SVector<f64, N>, eta_r_dot: SVector<f64, N>) {
        self.eta_r = eta_r;
        self.eta_r_dot = eta_r_dot;
    }

    /// η̈_R for the desired motion `d` (η'_d with its derivatives): Eq. 9 for the paper's
    /// form (`d.eta` only), the saturated lag-free law otherwise.
    #[inline]
    pub fn accel_for(&self, d: &Desired<N>) -> SVector<f64, N> {
        match self.kind {
            ReferenceKind::Paper => self.accel(&d.eta),
            ReferenceKind::Saturated => self.accel_sat(&self.eta_r, &self.eta_r_dot, d),
        }
    }

    /// Advance by `dt` with `d` held (RK4).
    #[inline]
    pub fn step_for(&mut self, d: &Desired<N>, dt: f64) {
        match self.kind {
            ReferenceKind::Paper => self.step(&d.eta, dt),
            ReferenceKind::Saturated => {
                let (x, v) = (self.eta_r, self.eta_r_dot);
                let c = self.sat_constants();
                let k1v = self.accel_sat_with(&c, &x, &v, d);
                let (x2, v2) = (x + v * (dt / 2.0), v + k1v * (dt / 2.0));
                let k2v = self.accel_sat_with(&c, &x2, &v2, d);
                let (x3, v3) = (x + v2 * (dt / 2.0), v + k2v * (dt / 2.0));
                let k3v = self.accel_sat_with(&c, &x3, &v3, d);
                let (x4, v4) = (x + v3 * dt, v + k3v * dt);
                let k4v = self.accel_sat_with(&c, &x4, &v4, d);
                self.eta_r = x + (v + v2 * 2.0 + v3 * 2.0 + v4) * (dt / 6.0);
                self.eta_r_dot = v + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
            }
        }
    }

    /// The error η_d − η_R as the reference sees it (wrapped angles if asked).
    #[inline]
    pub fn error(&self, eta_d: &SVector<f64, N>, x: &SVector<f64, N>) -> SVector<f64, N> {
        wrap_error(eta_d - x, self.wrap_angles)
    }

    /// The constants of [`ReferenceModel::accel_sat`] for the current limits, formed once per
    /// evaluation of the reference (four RK4 stages share them).
    #[inline]
    fn sat_constants(&self) -> SatConstants<N> {
        let (wn, xi) = (self.omega_n, self.xi);
        let k = wn / (2.0 * xi);
        SatConstants {
            k,
            gain: 2.0 * xi * wn,
            sqrt: std::array::from_fn(|i| SqrtController::new(k, BRAKING_SHARE * self.a_max[i])),
        }
    }

    #[inline]
    fn accel_sat(
        &self,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        d: &Desired<N>,
    ) -> SVector<f64, N> {
        self.accel_sat_with(&self.sat_constants(), x, v, d)
    }

    /// The saturated lag-free law with its constants `c` ([`ReferenceModel::sat_constants`]).
    #[inline]
    fn accel_sat_with(
        &self,
        c: &SatConstants<N>,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        d: &Desired<N>,
    ) -> SVector<f64, N> {
        let e = self.error(&d.eta, x);
        SVector::from_fn(|i, _| {
            let fb = c.sqrt[i].eval(e[i], c.k);
            let vs = (d.eta_dot[i] + fb).clamp(-self.v_max[i], self.v_max[i]);
            (d.eta_ddot[i] + c.gain * (vs - v[i])).clamp(-self.a_max[i], self.a_max[i])
        })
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
    use crate::guidance::ssa;
    use nalgebra::Vector1;

    fn saturated(v: f64, a: f64) -> ReferenceModel<1> {
        let mut r = ReferenceModel::new(3.0, 0.7, Vector1::new(0.0));
        r.kind = ReferenceKind::Saturated;
        r.v_max = Vector1::new(v);
        r.a_max = Vector1::new(a);
        r
    }

    #[test]
    fn saturated_reference_tracks_a_ramp_without_lag() {
        // η_d = 0.5 t: the paper's form lags by 2ξ/ω_n · 0.5 m/s; the lag-free form does not
        let mut paper = ReferenceModel::new(3.0, 0.7, Vector1::new(0.0));
        let mut sat = saturated(10.0, 10.0);
        let dt = 0.01;
        for k in 0..3000 {
            let t = k as f64 * dt;
            let d = Desired {
                eta: Vector1::new(0.5 * t),
                eta_dot: Vector1::new(0.5),
                eta_ddot: Vector1::new(0.0),
            };
            paper.step_for(&d, dt);
            sat.step_for(&d, dt);
        }
        let want = 0.5 * 30.0;
        // (both see η_d held over each interval: half an interval of extra lag, 0.0025 m)
        let lag_paper = want - paper.eta_r[0];
        let lag_sat = want - sat.eta_r[0];
        assert!(
            (lag_paper - 2.0 * 0.7 / 3.0 * 0.5).abs() < 5e-3,
            "{lag_paper}"
        );
        assert!(lag_sat.abs() < 5e-3, "{lag_sat}");
    }

    /// On the desired path (η_R = η_d, η̇_R = η̇_d) the lag-free reference accelerates with
    /// it: η̈_R = η̈_d exactly, the feedforward of the desired acceleration.
    #[test]
    fn saturated_reference_on_the_path_accelerates_with_it() {
        let mut r = saturated(10.0, 10.0);
        for (x, v, a) in [(0.3, 0.2, 0.1), (-2.0, -0.5, 0.35), (1.0, 0.0, -0.2)] {
            r.restart(Vector1::new(x), Vector1::new(v));
            let d = Desired {
                eta: Vector1::new(x),
                eta_dot: Vector1::new(v),
                eta_ddot: Vector1::new(a),
            };
            assert_eq!(r.accel_for(&d)[0], a, "η̈_d = {a}");
        }
    }

    /// A parabola η_d = 0.05 t², η̈_d = 0.1 m/s²: with the feedforward of η̈_d the lag-free
    /// form lags only by η_d held over each interval (as on a ramp of the same speed, about
    /// ½ T η̇_d); without it the velocity loop (gain 2ξω_n) would need a steady error
    /// k e = η̈_d/(2ξω_n), k = ω_n/(2ξ): a further 0.1/(4.2 · 2.143) = 0.0111 m.
    #[test]
    fn saturated_reference_tracks_a_parabola_without_lag() {
        let (dt, t0, t_end) = (0.01f64, 10.0f64, 20.0f64);
        // η_d(t) = ½ acc (t − t0)² + v0 (t − t0), followed from its own state at t0 (no
        // start-up transient); the lag at t_end
        let lag_of = |acc: f64, v0: f64| {
            let mut r = saturated(100.0, 100.0);
            r.restart(Vector1::new(0.0), Vector1::new(v0));
            let n = ((t_end - t0) / dt).round() as usize;
            for k in 0..n {
                let s = k as f64 * dt;
                let d = Desired {
                    eta: Vector1::new(0.5 * acc * s * s + v0 * s),
                    eta_dot: Vector1::new(v0 + acc * s),
                    eta_ddot: Vector1::new(acc),
                };
                r.step_for(&d, dt);
            }
            let s = t_end - t0;
            0.5 * acc * s * s + v0 * s - r.eta_r[0]
        };
        // the parabola reaches 1.5 m/s at t_end; the hold's lag, ½ T η̇_d, is measured on
        // the ramp of that speed (η̈_d = 0)
        let parabola = lag_of(0.1, 0.5);
        let ramp = lag_of(0.0, 1.5);
        let (wn, xi) = (3.0f64, 0.7f64);
        let without = 0.1 / (2.0 * xi * wn) / (wn / (2.0 * xi));
        assert!((without - 0.0111).abs() < 1e-4);
        assert!((ramp - 0.5 * dt * 1.5).abs() < 1e-3, "ramp lag {ramp}");
        assert!(
            (parabola - ramp).abs() < 0.1 * without,
            "lag {parabola} on the parabola, {ramp} on the ramp"
        );
    }

    /// Far from the target the lag-free form commands the braking speed of the
    /// square-root controller at half a_max (`BRAKING_SHARE`): at rest on that speed,
    /// √(2 · ½ a_max (|e| − ½ ½a_max/k²)), its acceleration is 0.
    #[test]
    fn far_from_the_target_the_speed_is_that_of_braking_at_half_a_max() {
        let (wn, xi, a_max) = (3.0f64, 0.7f64, 0.4f64);
        let k = wn / (2.0 * xi);
        let mut r = saturated(100.0, a_max);
        let e = 20.0;
        let a = 0.5 * a_max;
        let v = (2.0 * a * (e - 0.5 * a / (k * k))).sqrt();
        r.restart(Vector1::new(0.0), Vector1::new(v));
        let d = Desired {
            eta: Vector1::new(e),
            ..Default::default()
        };
        let acc = r.accel_for(&d)[0];
        assert!(acc.abs() < 1e-12, "η̈_R = {acc}");
        // and the speed it brakes to at e is below a_max's own: 10 % more or less of a_max
        // moves the commanded speed by about 5 %, here 0.1 m/s, and η̈_R by 2ξω_n × that
        for s in [0.9, 1.1] {
            let v_other = (2.0 * s * a * (e - 0.5 * s * a / (k * k))).sqrt();
            assert!((v_other - v).abs() > 0.05, "{v_other} vs {v}");
        }
        assert!(sqrt_controller(e, k, a) == v);
    }

    /// The derived limits of ODIN (200 N thrusters), by their definitions, for a path slow
    /// enough that its own floors do not bind: in surge, sway and heave the nominal drag at
    /// v_max is 0.1 of the DOF's capacity and a_max is 0.025 of it over M_ii; for the angles
    /// v_max is the smaller of the drag speed and the turn rate w whose Coriolis force
    /// M_ii ω v_max takes 0.1 of the weakest translational capacity, and a_max the smaller of
    /// 0.025 of the capacity over M_ii and 0.6 w.
    #[test]
    fn derived_limits_follow_their_definitions_on_odin() {
        use crate::vehicle::Fossen6;
        let v = Fossen6::odin();
        let b = crate::actuation::thrusters::odin_b();
        let cap = SVector::<f64, 6>::from_fn(|i, _| (0..8).map(|j| b[(i, j)].abs() * 200.0).sum());
        let slow = SVector::<f64, 6>::repeat(1e-3);
        let (v_max, a_max) = derived_limits(&v, &cap, &slow, &slow, PATH_MARGIN);
        let zero = SVector::<f64, 6>::zeros();
        let g0 = v.forces(&zero, &zero, &zero);
        let drag = |i: usize, s: f64| {
            let mut nu = zero;
            nu[i] = s;
            (v.forces(&zero, &nu, &nu) - g0)[i]
        };
        let m = v.mass().diagonal();
        let mut mv = 0.0f64;
        for i in 0..3 {
            let d = drag(i, v_max[i]);
            assert!(
                (d - 0.1 * cap[i]).abs() < 1e-9 * cap[i],
                "DOF {i}: drag {d}"
            );
            assert_eq!(a_max[i], 0.025 * cap[i] / m[i]);
            mv = mv.max(m[i] * v_max[i]);
        }
        let w = 0.1 * cap[0].min(cap[1]).min(cap[2]) / mv;
        let mut turn_rate_binds = false;
        for i in 3..6 {
            // the drag speed, where it is below w, else w
            if v_max[i] < w {
                let d = drag(i, v_max[i]);
                assert!(
                    (d - 0.1 * cap[i]).abs() < 1e-9 * cap[i],
                    "DOF {i}: drag {d}"
                );
            } else {
                assert_eq!(v_max[i], w, "DOF {i}");
            }
            let a = 0.025 * cap[i] / m[i];
            assert_eq!(a_max[i], a.min(0.6 * w), "DOF {i}");
            turn_rate_binds |= 0.6 * w < a;
        }
        assert!(
            turn_rate_binds,
            "the turn rate limits no angle: it is not tested here"
        );
        // and no limit sits on the path's floor (1.25 |η̇_d| + 0.05, 2 |η̈_d| + 0.02)
        assert!(v_max.min() > 0.1 && a_max.min() > 0.05, "{v_max} {a_max}");
    }

    /// The fault-aware approach on ODIN's ellipse: when the allocator believes thruster 0 lost,
    /// the limits are [`derived_limits`] of the capacity without it and no catch-up margin;
    /// while the believed set stays, nothing changes; back to the healthy limits when the
    /// thruster is believed back. Off (or in the paper's form) the limits never move.
    #[test]
    fn the_limits_follow_the_thrusters_the_allocator_believes_left() {
        use crate::actuation::thrusters::{odin_b, ThrusterArray, ThrusterLimits};
        use crate::allocation::{capacity_without, AllocationConfig};
        use crate::guidance::trajectory::Trajectory;
        use crate::vehicle::Fossen6;
        let v = Fossen6::odin();
        let arr =
            ThrusterArray::new(odin_b(), ThrusterLimits::symmetric(200.0, 100.0).unwrap()).unwrap();
        let mut alloc = Allocation::new(AllocationConfig::constrained(), arr.clone()).unwrap();
        let path = PathEnvelope::<6>::of(&Trajectory::paper_ellipse(), 100.0);
        let mut r = ReferenceModel::new(1.0, 0.9, SVector::zeros());
        r.configure(&GuidanceConfig::robust(), &v, &alloc.capacity, &path);
        let (v0, a0) = (r.v_max, r.a_max);
        let (want_v0, want_a0) = derived_limits(&v, &alloc.capacity, &path.v, &path.a, 0.25);
        assert_eq!((v0, a0), (want_v0, want_a0));
        let (lo, hi) = (SVector::<f64, 8>::repeat(-200.0), SVector::repeat(200.0));
        let tau = SVector::<f64, 6>::zeros();
        alloc.estimate.effectiveness[0] = 0.0;
        r.follow_believed_thrust(&v, &alloc); // not yet allocated: the set is still empty
        assert_eq!(r.v_max, v0);
        alloc.allocate(&tau, &lo, &hi);
        assert_eq!(alloc.lost_mask(), 1);
        r.follow_believed_thrust(&v, &alloc);
        let cap = capacity_without(&arr, 1);
        assert!(cap[0] < alloc.capacity[0]);
        let (want_v, want_a) = derived_limits(&v, &cap, &path.v, &path.a, 0.0);
        assert_eq!((r.v_max, r.a_max), (want_v, want_a));
        assert!(
            (0..6).all(|i| r.v_max[i] <= v0[i]) && r.v_max != v0,
            "{} vs {v0}",
            r.v_max
        );
        // the same set: the limits are kept (set by hand here to see that)
        r.v_max[0] = 7.0;
        r.follow_believed_thrust(&v, &alloc);
        assert_eq!(r.v_max[0], 7.0);
        alloc.estimate.effectiveness[0] = 1.0;
        alloc.allocate(&tau, &lo, &hi);
        r.follow_believed_thrust(&v, &alloc);
        assert_eq!((r.v_max, r.a_max), (v0, a0));
        // off, and the paper's form: fixed
        for g in [
            GuidanceConfig {
                fault_aware_limits: false,
                ..GuidanceConfig::robust()
            },
            GuidanceConfig::default(),
        ] {
            r.configure(&g, &v, &alloc.capacity, &path);
            let before = (r.v_max, r.a_max);
            alloc.estimate.effectiveness[0] = 0.0;
            alloc.allocate(&tau, &lo, &hi);
            r.follow_believed_thrust(&v, &alloc);
            assert_eq!((r.v_max, r.a_max), before);
            alloc.estimate.effectiveness[0] = 1.0;
            alloc.allocate(&tau, &lo, &hi);
        }
    }

    #[test]
    fn saturated_reference_respects_its_limits_far_away() {
        let mut r = saturated(0.8, 0.3);
        let d = Desired {
            eta: Vector1::new(100.0),
            ..Default::default()
        };
        let (mut vmax, mut amax, mut top) = (0.0f64, 0.0f64, 0.0f64);
        let dt = 0.01;
        for _ in 0..20000 {
            let a = r.accel_for(&d);
            amax = amax.max(a[0].abs());
            r.step_for(&d, dt);
            vmax = vmax.max(r.eta_r_dot[0].abs());
            top = top.max(r.eta_r[0]);
        }
        assert!(top <= 100.0 + 0.02, "overshoot to {top}"); // within 2 cm of a 100 m step
        assert!(vmax <= 0.8 + 1e-9 && amax <= 0.3 + 1e-12, "{vmax} {amax}");
        assert!((r.eta_r[0] - 100.0).abs() < 1e-3, "{}", r.eta_r[0]);
    }

    #[test]
    fn wrapped_heading_error_takes_the_short_way() {
        let mut r = saturated(1.0, 1.0);
        r.wrap_angles = true;
        r.restart(Vector1::new(350f64.to_radians()), Vector1::new(0.0));
        let d = Desired::default(); // heading 0
        for _ in 0..2000 {
            r.step_for(&d, 0.01);
        }
        // reached 360° (= 0°), not back down through 180°
        assert!(
            (ssa(r.eta_r[0])).abs() < 1e-3 && r.eta_r[0] > 6.0,
            "{}",
            r.eta_r[0]
        );
    }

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

    /// The paper's ellipse given as samples 0.1 s apart: with the cubic spline the path's
    /// envelope (top |η̇_d|, |η̈_d| over [0, 100 s]) is the analytic ellipse's to 0.2 %,
    /// whatever the phase of the samples, and so are the derived limits. Linear samples read
    /// on the envelope's 0.05 s grid give an acceleration of ~0 (knots off the grid, phase
    /// 0.037 s) or ~100× the true one (knots on it: the ±1 ms pulse).
    #[test]
    fn a_sampled_path_has_the_envelope_of_its_analytic_form() {
        use crate::guidance::trajectory::{Interpolation, SampledPath, Trajectory};
        use crate::vehicle::Fossen6;
        let e = Trajectory::paper_ellipse();
        let want = PathEnvelope::<6>::of(&e, 100.0);
        let sampled = |t0: f64, how: Interpolation| {
            let t: Vec<f64> = (0..1100).map(|k| t0 + 0.1 * k as f64).collect();
            let v = t
                .iter()
                .map(|&x| e.eval::<6>(x).as_slice().to_vec())
                .collect();
            Trajectory::Sampled(SampledPath::new(t, v, how))
        };
        let v = Fossen6::odin();
        let b = crate::actuation::thrusters::odin_b();
        let cap = SVector::<f64, 6>::from_fn(|i, _| (0..8).map(|j| b[(i, j)].abs() * 200.0).sum());
        let (vw, aw) = derived_limits(&v, &cap, &want.v, &want.a, PATH_MARGIN);
        for t0 in [0.0, 0.037] {
            let got = PathEnvelope::<6>::of(&sampled(t0, Interpolation::Cubic), 100.0);
            for i in 0..3 {
                assert!(
                    (got.v[i] - want.v[i]).abs() < 2e-3 * want.v[i],
                    "t0 {t0} DOF {i}: v {} vs {}",
                    got.v[i],
                    want.v[i]
                );
                assert!(
                    (got.a[i] - want.a[i]).abs() < 2e-3 * want.a[i],
                    "t0 {t0} DOF {i}: a {} vs {}",
                    got.a[i],
                    want.a[i]
                );
            }
            let (vg, ag) = derived_limits(&v, &cap, &got.v, &got.a, PATH_MARGIN);
            assert!(
                (vg - vw).amax() < 2e-3 && (ag - aw).amax() < 2e-3,
                "{vg} {ag}"
            );
        }
        // the ellipse's own: a ω = 0.9 m/s, a ω² = 0.135 m/s² in x
        assert!((want.v[0] - 0.9).abs() < 1e-3 && (want.a[0] - 0.135).abs() < 1e-3);
        let off = PathEnvelope::<6>::of(&sampled(0.037, Interpolation::Linear), 100.0);
        let on = PathEnvelope::<6>::of(&sampled(0.0, Interpolation::Linear), 100.0);
        assert!(off.a[0] < 1e-6, "{}", off.a[0]);
        assert!(on.a[0] > 50.0 * want.a[0], "{}", on.a[0]);
    }
}
