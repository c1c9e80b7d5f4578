//! The navigation output: the estimate every later stage reads, with the filter's
//! measurement corrections taken in by a first-order lag while its prediction passes at once
//! (the output predictor of ArduPilot's EKF3, `AP_NavEKF3_Outputs.cpp`: the output state
//! follows the filter's motion and is pulled toward its estimate with a time constant).
//!
//! Per NED axis, with o the output [p, v], x⁻ the filter's prediction of the interval and x⁺
//! its estimate after the interval's measurements, and x⁺ₖ₋₁ the last estimate:
//!
//! o⁻ = oₖ₋₁ + (x⁻ₖ − x⁺ₖ₋₁)  (the prediction's increment: the model's motion, no lag),
//! oₖ = o⁻ + (dt/τ) (x⁺ₖ − o⁻)  (the correction, low-passed with time constant τ).
//!
//! A DVL ping or a USBL fix moves x⁺ in one step; the law then reads that step spread over τ
//! instead of answering it with a step of thrust. The lag is only on the corrections: with a
//! prediction that carries the model's known errors (`model_error`) they are the sensors'
//! noise, not a systematic error the lag would turn into a bias.

/// The default τ, in periods of the kit's velocity aid (its DVL's; 0.25 s at ODIN's 8 Hz):
/// the same two periods as the motion estimator's smoothing
/// ([`crate::estimation::motion::NAV_SMOOTHING_PERIODS`]).
pub const OUTPUT_SMOOTHING_PERIODS: f64 = 2.0;

/// The output's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputSmoother {
    /// dt/τ (0: off, the output is the estimate).
    alpha: f64,
    out: [[f64; 2]; 3],
    last: [[f64; 2]; 3],
}

impl OutputSmoother {
    /// Time constant `tau` (s; 0: off) on a loop of interval `dt` (s).
    pub fn new(tau: f64, dt: f64) -> Self {
        OutputSmoother {
            alpha: if tau > 0.0 { (dt / tau).min(1.0) } else { 0.0 },
            out: [[0.0; 2]; 3],
            last: [[0.0; 2]; 3],
        }
    }

    /// Whether the output lags the corrections.
    #[inline]
    pub fn on(&self) -> bool {
        self.alpha > 0.0
    }

    /// One interval: `predicted` is the filter's [p, v] per NED axis after its prediction,
    /// `estimate` after the interval's measurements; `first`: no prediction preceded (the
    /// output starts at the estimate).
    #[inline]
    pub fn step(&mut self, first: bool, predicted: &[[f64; 2]; 3], estimate: &[[f64; 2]; 3]) {
        for i in 0..3 {
            if first || !self.on() {
                self.out[i] = estimate[i];
            } else {
                for k in 0..2 {
                    let o = self.out[i][k] + (predicted[i][k] - self.last[i][k]);
                    self.out[i][k] = o + self.alpha * (estimate[i][k] - o);
                }
            }
            self.last[i] = estimate[i];
        }
    }

    /// The output [p, v] of NED axis `i` (m, m/s).
    #[inline]
    pub fn get(&self, i: usize) -> [f64; 2] {
        self.out[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filter's motion passes at once; a correction is taken in as a first-order lag of
    /// time constant τ: after τ, 1 − e^{−1} of it (to the discretisation, (1 − dt/τ)^{τ/dt}).
    #[test]
    fn corrections_lag_the_motion_does_not() {
        let (dt, tau) = (0.01, 0.25);
        let mut s = OutputSmoother::new(tau, dt);
        let x0 = [[1.0, 0.5]; 3];
        s.step(true, &x0, &x0);
        assert_eq!(s.get(0), [1.0, 0.5]);
        // the prediction moves p by v dt every interval, no measurement: the output follows
        let mut x = x0;
        for _ in 0..100 {
            for a in x.iter_mut() {
                a[0] += a[1] * dt;
            }
            s.step(false, &x, &x);
            assert!((s.get(1)[0] - x[1][0]).abs() < 1e-12 && s.get(1)[1] == x[1][1]);
        }
        // a correction of 0.1 m/s in one step (a ping): the output takes it in over τ
        let mut est = x;
        est[2][1] += 0.1;
        s.step(false, &x, &est);
        let n = (tau / dt).round() as usize;
        for _ in 1..n {
            s.step(false, &est, &est);
        }
        let taken = (s.get(2)[1] - x[2][1]) / 0.1;
        let expected = 1.0 - (1.0 - dt / tau).powi(n as i32);
        assert!(
            (taken - expected).abs() < 1e-9,
            "{taken} against {expected}"
        );
        assert!((taken - (1.0 - (-1.0f64).exp())).abs() < 0.01);
        // off: the output is the estimate
        let mut off = OutputSmoother::new(0.0, dt);
        off.step(false, &x, &est);
        assert_eq!(off.get(2), est[2]);
    }
}
