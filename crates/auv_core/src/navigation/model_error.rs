//! The navigation filter's model-error fit: the thrust scale and the water current, estimated
//! by recursive least squares from the acceleration state of the filter's translation channels.
//!
//! The filter predicts the NED acceleration from the nominal model, a_m = R(Θ̂)(ν̇_m + ω × v),
//! and carries what the model gets wrong in a white-jerk acceleration state â per NED axis
//! ([`super::filter`]). Two of the model's errors have a known form, and this fit takes them
//! out of the prediction so that â (and the process noise it needs) is left with the rest:
//!
//! - **Thrust scale.** A nominal model whose inertia, damping and restoring terms are off by a
//!   common factor c (M̂ = cM, …) predicts ν̇_m − ν̇ = (1 − c) M̂⁻¹τ exactly (docs/sensors.md):
//!   an error proportional to the thrust acceleration g = R (M̂⁻¹τ)₁..₃, whose coefficient
//!   s = c − 1 is one number per run. It also covers a thrust coefficient off by a factor.
//! - **Current.** The DVL measures the velocity over ground; the model's drag acts on the
//!   velocity through the water, ν_r = ν − Rᵀ v_c. A current v_c (NED, slowly varying) changes
//!   the predicted acceleration by ≈ A v_c, A = ∂a_m/∂v_c (3 × 3, from the model by forward
//!   differences). Fossen 2021 §8.3 (the current as an irrotational, slowly varying velocity)
//!   and §13.4 (estimated beside the vehicle's state in the observer).
//!
//! The parameters θ = [s, v_cN, v_cE, v_cD] are fitted to y = â + Φ θ̂ (the whole error the
//! filter believes, the acceleration state plus the part θ̂ already explains) with the
//! regressor Φ = [g | A] (3 × 4): recursive least squares with exponential forgetting (Ljung
//! & Söderström 1983, §2.6; Åström & Wittenmark 2008, §2.2), Λ ← λΛ + ΦᵀΦ, ξ ← λξ + Φᵀy,
//! θ̂ = (Λ + Λ₀)⁻¹ ξ, with λ = 1 − dt/T (memory T = `model_error_time`) and a ridge Λ₀ that
//! keeps an unexcited parameter at 0 (the prior of [`RIDGE_REGRESSOR`]). When θ̂ moves, â
//! is moved by −Φ Δθ̂ so that the filter's total predicted acceleration does not jump.
//!
//! The fit is a separate estimator beside the Kalman filter (the two-stage, bias-separated
//! form: Friedland 1969), not states of it: the filter keeps its per-axis channels, and the
//! fit costs a 4 × 4 solve per interval and three model evaluations every
//! [`JACOBIAN_EVERY`] intervals.

use nalgebra::{Matrix3, Matrix4, SMatrix, Vector3, Vector4};

/// The ridge's prior, as a regressor magnitude (m/s² per unit of the parameter): a parameter
/// is trusted once its regressor has been larger than this over the memory T. Λ₀ = (T/dt)
/// RIDGE_REGRESSOR² on each parameter.
pub const RIDGE_REGRESSOR: f64 = 0.02;
/// The thrust scale s = c − 1 is held inside ±MAX_SCALE (a model off by more than 90 % in
/// scale is not one this fit is for).
pub const MAX_SCALE: f64 = 0.9;
/// The current estimate is held inside this speed (m/s).
pub const MAX_CURRENT: f64 = 3.0;
/// The current's Jacobian A is computed again every this many control intervals (it changes
/// with the heading and the speed through the water, slowly on the loop's scale). It does not
/// matter to the estimates: on the filter's test of the fit (5 seeds, 120 s) every interval
/// (1) or every 11th instead of every 10th moves ŝ by under 2e-5, the current by under 6e-4
/// m/s and the velocity error by under 1e-6 m/s.
pub const JACOBIAN_EVERY: u32 = 10;
/// Step of the forward differences of A (m/s).
pub const JACOBIAN_STEP: f64 = 1e-3;

/// The fit's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelErrorFit {
    /// λ = 1 − dt/T (0: the fit is off).
    lambda: f64,
    /// Λ₀'s diagonal value, (T/dt) RIDGE_REGRESSOR².
    ridge: f64,
    /// Λ and ξ.
    info: Matrix4<f64>,
    xi: Vector4<f64>,
    /// θ̂ = [s, v_cN, v_cE, v_cD].
    theta: Vector4<f64>,
    /// The regressor of the last prediction, Φ = [g | A].
    phi: SMatrix<f64, 3, 4>,
    /// Intervals since A was computed.
    since_jacobian: u32,
}

impl ModelErrorFit {
    /// A fit with memory `time` (s; 0 turns it off) for a loop of interval `dt` (s).
    pub fn new(time: f64, dt: f64) -> Self {
        let on = time > 0.0;
        ModelErrorFit {
            lambda: if on { 1.0 - dt / time } else { 0.0 },
            ridge: if on {
                time / dt * RIDGE_REGRESSOR * RIDGE_REGRESSOR
            } else {
                0.0
            },
            info: Matrix4::zeros(),
            xi: Vector4::zeros(),
            theta: Vector4::zeros(),
            phi: SMatrix::zeros(),
            since_jacobian: JACOBIAN_EVERY,
        }
    }

    /// Whether the fit runs.
    #[inline]
    pub fn on(&self) -> bool {
        self.lambda > 0.0
    }

    /// Forget everything (a new run).
    pub fn reset(&mut self) {
        *self = ModelErrorFit {
            info: Matrix4::zeros(),
            xi: Vector4::zeros(),
            theta: Vector4::zeros(),
            phi: SMatrix::zeros(),
            since_jacobian: JACOBIAN_EVERY,
            ..*self
        };
    }

    /// The estimated thrust scale s = c − 1 (the model's thrust acceleration is off by 1 + s).
    #[inline]
    pub fn scale(&self) -> f64 {
        self.theta[0]
    }

    /// The estimated current, NED (m/s).
    #[inline]
    pub fn current(&self) -> Vector3<f64> {
        Vector3::new(self.theta[1], self.theta[2], self.theta[3])
    }

    /// Whether A is due this interval (the caller then evaluates the model and calls
    /// [`Self::set_jacobian`]).
    #[inline]
    pub fn jacobian_due(&mut self) -> bool {
        self.since_jacobian += 1;
        self.since_jacobian >= JACOBIAN_EVERY
    }

    /// Store A = ∂a_m/∂v_c (NED, 1/s).
    #[inline]
    pub fn set_jacobian(&mut self, a: &Matrix3<f64>) {
        self.since_jacobian = 0;
        self.phi.fixed_view_mut::<3, 3>(0, 1).copy_from(a);
    }

    /// The correction the prediction adds for the thrust scale, s g, and store g (the NED
    /// thrust acceleration R (M̂⁻¹τ)₁..₃ of this interval, m/s²). The current enters the
    /// prediction through the model itself ([`Self::current`]).
    #[inline]
    pub fn thrust_correction(&mut self, g: &Vector3<f64>) -> Vector3<f64> {
        self.phi.set_column(0, g);
        g * self.theta[0]
    }

    /// One step of the fit after the interval's measurement updates, with the filter's
    /// acceleration state `a` (NED, m/s²): returns the shift to add to `a`, −Φ Δθ̂, so that the
    /// total predicted acceleration stays as it was.
    pub fn update(&mut self, a: &Vector3<f64>) -> Vector3<f64> {
        if !self.on() {
            return Vector3::zeros();
        }
        let y = a + self.phi * self.theta;
        let pt = self.phi.transpose();
        self.info = self.info * self.lambda + pt * self.phi;
        self.xi = self.xi * self.lambda + pt * y;
        let lhs = self.info + Matrix4::identity() * self.ridge;
        let Some(ch) = lhs.cholesky() else {
            return Vector3::zeros();
        };
        let mut th = ch.solve(&self.xi);
        if !th.iter().all(|x| x.is_finite()) {
            return Vector3::zeros();
        }
        th[0] = th[0].clamp(-MAX_SCALE, MAX_SCALE);
        let c = Vector3::new(th[1], th[2], th[3]);
        let n = c.norm();
        if n > MAX_CURRENT {
            let k = MAX_CURRENT / n;
            for i in 1..4 {
                th[i] *= k;
            }
        }
        let shift = -(self.phi * (th - self.theta));
        self.theta = th;
        shift
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear regression with known parameters: the fit recovers them, and moving the
    /// estimate never moves the total predicted acceleration.
    #[test]
    fn recovers_a_thrust_scale_and_a_current() {
        let dt = 0.01;
        let mut f = ModelErrorFit::new(20.0, dt);
        let truth = Vector4::new(-0.3, -0.5, 0.1, 0.0);
        let mut a_state = Vector3::zeros();
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let psi: f64 = 0.2 * t;
            // a heading that turns, and a damping-like Jacobian A = −R diag(0.4, 0.6, 0.8) Rᵀ
            let r = crate::kinematics::Rzyx(0.0, 0.0, psi);
            let a = -r * Matrix3::from_diagonal(&Vector3::new(0.4, 0.6, 0.8)) * r.transpose();
            if f.jacobian_due() {
                f.set_jacobian(&a);
            }
            let g = Vector3::new(0.3 * (0.7 * t).sin(), 0.2 * (0.3 * t).cos(), 0.1);
            let explained = f.thrust_correction(&g) + a * f.current();
            // the filter's acceleration state converges on what the prediction leaves out
            let err = truth[0] * g + a * Vector3::new(truth[1], truth[2], truth[3]);
            a_state += (err - explained - a_state) * 0.2;
            let total = a_state + f.phi * f.theta;
            a_state += f.update(&a_state);
            // the fit's step moves the estimate, never the total predicted acceleration
            assert!((a_state + f.phi * f.theta - total).norm() < 1e-12);
        }
        assert!((f.scale() - truth[0]).abs() < 0.01, "s = {}", f.scale());
        let c = f.current();
        assert!((c[0] - truth[1]).abs() < 0.01, "v_cN = {}", c[0]);
        assert!((c[1] - truth[2]).abs() < 0.01, "v_cE = {}", c[1]);
        assert!(c[2].abs() < 0.01, "v_cD = {}", c[2]);
    }

    /// Feed the fit a constant thrust regressor `g` (A = 0) whose error is s* g, the
    /// acceleration state holding exactly what θ̂ leaves out, for `t` seconds from `s0`
    /// (held long before): the estimate of s.
    fn scalar_run(g: f64, s0: f64, s_true: f64, t: f64) -> f64 {
        let dt = 0.01;
        // the default memory (`navigation.model_error_time`)
        let memory = crate::navigation::NavigationConfig::default().model_error_time;
        let mut f = ModelErrorFit::new(memory, dt);
        let gv = Vector3::new(g, 0.0, 0.0);
        for k in 0..(400.0 / dt + t / dt) as usize {
            let s = if (k as f64) * dt < 400.0 { s0 } else { s_true };
            f.thrust_correction(&gv);
            let a = gv * s - f.phi * f.theta;
            f.update(&a);
        }
        f.scale()
    }

    /// The ridge: with a regressor equal to RIDGE_REGRESSOR the data and the prior weigh the
    /// same, θ̂ = s*/2 (g²/(g² + R²) s*); RIDGE_REGRESSOR 10 % larger gives 0.452 s*.
    #[test]
    fn the_ridge_halves_an_estimate_whose_regressor_is_at_its_prior() {
        let s = scalar_run(RIDGE_REGRESSOR, -0.5, -0.5, 0.0);
        assert!((s + 0.25).abs() < 0.003, "s = {s}");
        // far above the prior the estimate is the truth
        let s = scalar_run(100.0 * RIDGE_REGRESSOR, -0.5, -0.5, 0.0);
        assert!((s + 0.5).abs() < 1e-3, "s = {s}");
    }

    /// The memory T: after a step of the truth the estimate has moved 1 − e^{−1} of the way
    /// in T = 20 s (exponential forgetting, λ = 1 − dt/T); T 10 % longer gives 0.597.
    #[test]
    fn the_memory_is_the_forgetting_time() {
        let s = scalar_run(100.0 * RIDGE_REGRESSOR, 0.0, -0.4, 20.0);
        let moved = s / -0.4;
        assert!(
            (moved - (1.0 - (-1.0f64).exp())).abs() < 0.01,
            "moved {moved}"
        );
    }

    /// A reset forgets everything: the fit is a new one (a new run of the same loop).
    #[test]
    fn a_reset_fit_is_a_new_fit() {
        let dt = 0.01;
        let mut f = ModelErrorFit::new(20.0, dt);
        f.set_jacobian(&Matrix3::identity());
        for _ in 0..500 {
            f.thrust_correction(&Vector3::new(0.3, 0.1, 0.0));
            f.update(&Vector3::new(0.05, -0.02, 0.01));
        }
        assert!(f.scale() != 0.0 && f.current().norm() > 0.0);
        f.reset();
        assert_eq!(f, ModelErrorFit::new(20.0, dt));
    }

    /// The current's Jacobian is due on the first interval and then every JACOBIAN_EVERY.
    #[test]
    fn the_jacobian_is_due_every_tenth_interval() {
        let mut f = ModelErrorFit::new(20.0, 0.01);
        let mut due = Vec::new();
        for k in 0..25 {
            if f.jacobian_due() {
                due.push(k);
                f.set_jacobian(&Matrix3::identity());
            }
        }
        assert_eq!(due, vec![0, 10, 20]);
    }

    /// The estimates are held inside their ranges, and the fit off stays at 0.
    #[test]
    fn the_estimates_are_held_inside_their_ranges() {
        assert!((scalar_run(1.0, -1.5, -1.5, 0.0) + MAX_SCALE).abs() < 1e-12);
        let mut f = ModelErrorFit::new(20.0, 0.01);
        let a = Matrix3::identity();
        f.set_jacobian(&a);
        for _ in 0..20_000 {
            f.thrust_correction(&Vector3::zeros());
            let y = Vector3::new(10.0, 0.0, 0.0) - a * f.current();
            f.update(&y);
        }
        assert!(
            (f.current().norm() - MAX_CURRENT).abs() < 1e-9,
            "{:?}",
            f.current()
        );
        let mut off = ModelErrorFit::new(0.0, 0.01);
        assert!(!off.on());
        assert_eq!(off.update(&Vector3::new(1.0, 2.0, 3.0)), Vector3::zeros());
    }
}
