//! Fault estimation: per thruster, the effectiveness 1 − k̂ᵢ ∈ [0, 1] and whether it is stuck
//! (with its stuck thrust), for the allocator ([`crate::allocation`]).
//!
//! - `none`: the paper; every thruster is believed healthy.
//! - `oracle`: the true K(t) and stuck thrusts of the simulation. **An upper bound for studies,
//!   not an estimator**: no real vehicle knows its faults exactly.
//! - `thruster_feedback`: from each thruster's measured delivered thrust (e.g. RPM-derived),
//!   delayed and noisy as the [`ThrustSensor`] models it; per thruster a recursive least-squares
//!   fit y = aᵢ ū + cᵢ of the measurement on the expected thrust ū (delayed alike): aᵢ is the
//!   effectiveness, cᵢ the thrust of a thruster that no longer follows its command.
//! - `motion`: from the vehicle's motion alone ([`motion`]): the residual between the wrench the
//!   nominal model needs to explain the measured accelerations and the wrench the thrusters
//!   deliver as believed (with a fitted model scale and a slow bias for the current) is tested
//!   against one single-fault hypothesis per thruster; the thruster whose column explains it is
//!   isolated and latched.
//!
//! "Expected thrust" ū is the allocator's command passed through the healthy thrusters'
//! amplitude and rate limits: what the thrusters would deliver without a fault.

pub mod motion;

use crate::actuation::faults::FaultSet;
use crate::actuation::thrusters::ThrusterArray;
use crate::error::{check_non_negative, check_positive, Result};
use crate::navigation::NavEstimate;
use crate::seeds;
use crate::vehicle::Vehicle;
pub use motion::MotionEstimator;
use nalgebra::SVector;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Effectiveness below which a thruster counts as lost for stuck detection.
pub const LOST: f64 = 0.2;
/// A lost thruster whose estimated thrust exceeds this fraction of its limit is stuck.
pub const STUCK_FRACTION: f64 = 0.1;

/// Default standard deviation of the thrust measurement, as a share of the thrusters' mean
/// range max(|u_min|, u_max): 1 N on ODIN's 200 N (0.5 %), what an RPM-based thrust estimate
/// of a healthy thruster gives. A fixed 1 N default on a 30 N thruster (BlueROV2 Heavy) is 3.3 %
/// and reads as a fault: 12 false alarms in 12 fault-free runs.
pub const THRUST_NOISE_SHARE: f64 = 0.005;
fn default_delay() -> f64 {
    0.05
}
fn default_feedback_window() -> f64 {
    0.2
}
fn default_motion_window() -> f64 {
    1.0
}
fn default_bias_window() -> f64 {
    20.0
}
fn default_excitation() -> f64 {
    0.1
}

/// The thrust sensor's default noise (N) for thrusters of range `u_ref` (N):
/// [`THRUST_NOISE_SHARE`] × their mean range.
pub fn default_thrust_noise<const M: usize>(u_ref: &SVector<f64, M>) -> f64 {
    THRUST_NOISE_SHARE * (u_ref.sum() / M as f64)
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// Which fault estimator feeds the allocator, and its settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultEstimationConfig {
    /// The paper: no estimation.
    #[default]
    None,
    /// ORACLE: the true faults (an upper bound, not an estimator).
    Oracle,
    /// From the thrusters' measured delivered thrust.
    ThrusterFeedback {
        /// Standard deviation of the thrust measurement noise (N); `None` (left out):
        /// [`THRUST_NOISE_SHARE`] of the thrusters' mean range.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        noise_std: Option<f64>,
        /// Measurement delay (s), rounded to whole control intervals.
        #[serde(default = "default_delay")]
        delay: f64,
        /// Forgetting time constant of the fit (s).
        #[serde(default = "default_feedback_window")]
        window: f64,
        /// Amplitude of the null-space probing signal, as a fraction of each thruster's limit
        /// (default 0: none), as for `Motion`: a lightly loaded thruster's partial loss is then
        /// seen in its measured thrust.
        #[serde(default, skip_serializing_if = "is_zero")]
        excitation: f64,
    },
    /// From the vehicle's motion alone.
    Motion {
        /// Forgetting time constant of the effectiveness fit (s).
        #[serde(default = "default_motion_window")]
        window: f64,
        /// Time constant of the bias d (s); no isolation in the first 3 s while the scale and
        /// the current settle.
        #[serde(default = "default_bias_window")]
        bias_window: f64,
        /// Amplitude of the null-space probing signal, as a fraction of each thruster's limit
        /// (default 0.1; 0: none). Each thruster's share tops up its load (see
        /// [`crate::allocation::Allocation::set_excitation`] and `docs/ftc.md`).
        #[serde(default = "default_excitation")]
        excitation: f64,
    },
}

impl FaultEstimationConfig {
    /// The name used in scenarios and logs.
    pub fn name(&self) -> &'static str {
        match self {
            FaultEstimationConfig::None => "none",
            FaultEstimationConfig::Oracle => "oracle",
            FaultEstimationConfig::ThrusterFeedback { .. } => "thruster_feedback",
            FaultEstimationConfig::Motion { .. } => "motion",
        }
    }

    /// Amplitude of the probing signal the allocator should add (fraction of the limits).
    pub fn excitation(&self) -> f64 {
        match self {
            FaultEstimationConfig::Motion { excitation, .. }
            | FaultEstimationConfig::ThrusterFeedback { excitation, .. } => *excitation,
            _ => 0.0,
        }
    }

    /// The thruster-feedback estimator with its default settings (noise relative to the
    /// thrusters' range, [`THRUST_NOISE_SHARE`]; 0.05 s delay).
    pub fn thruster_feedback() -> Self {
        FaultEstimationConfig::ThrusterFeedback {
            noise_std: None,
            delay: default_delay(),
            window: default_feedback_window(),
            excitation: 0.0,
        }
    }

    /// The motion-based estimator with its default settings.
    pub fn motion() -> Self {
        FaultEstimationConfig::Motion {
            window: default_motion_window(),
            bias_window: default_bias_window(),
            excitation: default_excitation(),
        }
    }

    /// Validate (times > 0, noise ≥ 0) against the control interval `dt`.
    pub fn validate(&self, dt: f64) -> Result<()> {
        match *self {
            FaultEstimationConfig::None | FaultEstimationConfig::Oracle => Ok(()),
            FaultEstimationConfig::ThrusterFeedback {
                noise_std,
                delay,
                window,
                excitation,
            } => {
                if let Some(noise_std) = noise_std {
                    check_non_negative("fault_estimation.noise_std", noise_std)?;
                }
                check_excitation(excitation)?;
                check_non_negative("fault_estimation.delay", delay)?;
                if delay / dt > 10_000.0 {
                    return Err(crate::AuvError::invalid(
                        "fault_estimation.delay",
                        delay,
                        "at most 10000 control intervals",
                    ));
                }
                check_positive("fault_estimation.window", window)
            }
            FaultEstimationConfig::Motion {
                window,
                bias_window,
                excitation,
            } => {
                check_positive("fault_estimation.window", window)?;
                check_positive("fault_estimation.bias_window", bias_window)?;
                check_excitation(excitation)
            }
        }
    }
}

/// The probing signal's amplitude: a fraction of the thrust limit in [0, 0.5].
fn check_excitation(excitation: f64) -> Result<()> {
    if !(0.0..=0.5).contains(&excitation) {
        return Err(crate::AuvError::invalid(
            "fault_estimation.excitation",
            excitation,
            "a fraction of the thrust limit in [0, 0.5]",
        ));
    }
    Ok(())
}

/// What is believed of each thruster.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultEstimate<const M: usize> {
    /// 1 − k̂ᵢ ∈ [0, 1].
    pub effectiveness: SVector<f64, M>,
    /// The thruster delivers `stuck_thrust` whatever it is commanded.
    pub stuck: [bool; M],
    /// Estimated thrust of a stuck thruster (N); 0 otherwise.
    pub stuck_thrust: SVector<f64, M>,
}

impl<const M: usize> FaultEstimate<M> {
    /// Every thruster healthy.
    pub fn healthy() -> Self {
        FaultEstimate {
            effectiveness: SVector::repeat(1.0),
            stuck: [false; M],
            stuck_thrust: SVector::zeros(),
        }
    }

    /// k̂ = 1 − effectiveness (1 for a stuck thruster: it does not follow its command).
    pub fn k_hat(&self) -> SVector<f64, M> {
        SVector::from_fn(|i, _| {
            if self.stuck[i] {
                1.0
            } else {
                1.0 - self.effectiveness[i]
            }
        })
    }
}

/// The thrust sensor of `thruster_feedback`: the delivered thrust (1 − kᵢ) uᵢ delayed by a
/// whole number of control intervals, plus Gaussian noise. Part of the simulated plant.
#[derive(Clone, Debug)]
pub struct ThrustSensor<const M: usize> {
    line: Vec<SVector<f64, M>>,
    head: usize,
    noise_std: f64,
    rng: ChaCha8Rng,
}

impl<const M: usize> ThrustSensor<M> {
    /// A delay line of `delay_steps` intervals (allocated once).
    pub fn new(delay_steps: usize, noise_std: f64, rng: ChaCha8Rng) -> Self {
        ThrustSensor {
            line: vec![SVector::zeros(); delay_steps + 1],
            head: 0,
            noise_std,
            rng,
        }
    }

    /// Push the thrust delivered now; returns the measurement (delayed, noisy).
    pub fn measure(&mut self, delivered: &SVector<f64, M>) -> SVector<f64, M> {
        let n = self.line.len();
        self.line[self.head] = *delivered;
        self.head = (self.head + 1) % n;
        let old = self.line[self.head % n];
        let mut y = if n == 1 { *delivered } else { old };
        if self.noise_std > 0.0 {
            for i in 0..M {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                y[i] += self.noise_std * z;
            }
        }
        y
    }
}

/// Per-thruster least squares with exponential forgetting (time constant `window`) of the
/// measured thrust y on the expected thrust ū: y = a ū + c, a the effectiveness and c the
/// thrust of a thruster that no longer follows its command (the estimator of
/// `thruster_feedback`). A ridge prior of weight ρ keeps the fit defined while ū hardly varies;
/// with a varying command the data dominate it. The prior is the simplest fault that explains
/// the window's mean operating point (ū̄, ȳ): healthy, (a, c) = (1, 0), while ȳ is within
/// [`FEEDBACK_BAND`] (plus five standard errors of the noise) of ū̄; a partial loss (ȳ/ū̄, 0)
/// when ȳ lies between 0 and ū̄; otherwise stuck, (0, ȳ). With a prior always at "healthy", a
/// thruster stuck far from a slowly varying command was read as a healthy one with an offset
/// c, which the allocator ignores (ODIN's thruster 3 stuck at +50 N while commanded −62 N: one
/// sweep run diverged). A step (the measurement [`FEEDBACK_STEP`] off the believed delivered
/// thrust for [`FEEDBACK_STEP_SAMPLES`] samples) restarts the thruster's window: a window that
/// mixes samples from before and after a step fits a line through both, whose slope says
/// nothing (a stuck thruster was read as healthy again 0.3 s after its onset). The restarted
/// fit starts from the prior of the step's operating point. Units are normalised by the
/// thruster's limit.
///
/// That short fit cannot see a partial loss of a thruster whose command hardly varies over
/// its window and lies within the band: ODIN's vertical thrusters carry 2–6 N of their 200 N on
/// the paper's ellipse, and a loss of 0.68 of 4.4 N was read as a healthy thruster with an offset
/// of −3 N (k̂ = 0 for the whole run). The effectiveness of a thruster that still follows its
/// command (not stuck, not lost) is therefore the **trend filter**: a scalar Kalman filter on
/// the effectiveness a as a random walk (rate [`TREND_RATE`]) observed through y = a ū + noise
/// (Anderson & Moore 1979, *Optimal Filtering*, §3.1; for parameter tracking, Ljung & Gunnarsson
/// 1990, "Adaptation and tracking in system identification", Automatica 26(1)):
///
/// ```text
///     P ← P + σ_w² T,   K = P ū / (ū² P + σ_y²),   â ← â + K (y − â ū),   P ← (1 − K ū) P
/// ```
///
/// with σ_y the measurement noise over the limit. Its memory follows the information: a
/// thruster carrying 0.01 of its limit is averaged over σ_y √T / (σ_w |ū|) = 1.7 s, one carrying
/// half of it over 0.03 s, and while a command crosses zero the estimate is held instead of
/// being pulled to a prior. Its loss 1 − â is reported when it exceeds [`TREND_SIGNIFICANCE`]
/// √P; below, the short fit's effectiveness stands (a healthy thruster then reads exactly
/// healthy, as the allocator's delivered wrench needs). A step (above) or a loss (the short
/// fit below [`LOST`]) restarts it from the short fit with variance [`TREND_PRIOR_STD`]². A
/// constant offset of the measurement is read as a loss; the simulated sensor has none.
#[derive(Clone, Debug)]
pub struct FeedbackEstimator<const M: usize> {
    /// Expected thrust, delayed like the measurement.
    line: Vec<SVector<f64, M>>,
    head: usize,
    /// Forgetting sums per thruster: `[Σ1, Σū, Σū², Σy, Σyū]`.
    sums: [[f64; 5]; M],
    lambda: f64,
    u_ref: SVector<f64, M>,
    /// Healthy band of |ȳ − ū̄| per thruster (fraction of its limit).
    band: SVector<f64, M>,
    /// Step threshold per thruster (fraction of its limit), and the samples in a row past it.
    step: SVector<f64, M>,
    over: [u32; M],
    /// The trend filter per thruster: `[â, P]`.
    trend: [[f64; 2]; M],
    /// Its random walk's variance per interval, σ_w² T.
    trend_q: f64,
    /// Its measurement variance σ_y² per thruster (fractions of the limit squared).
    trend_r: SVector<f64, M>,
    /// The short fit's effectiveness (before the trend filter).
    short: SVector<f64, M>,
    pub estimate: FaultEstimate<M>,
}

/// Below this fraction of its limit, an isolated thruster's command carries no information.
const IDLE_FRACTION: f64 = 0.05;

/// Weight ρ of the feedback fit's prior, in (fraction of the limit)² × samples.
const FEEDBACK_PRIOR: f64 = 2e-3;

/// Largest |ȳ − ū̄| (fraction of the limit) of a healthy thruster's prior, beside the noise's
/// five standard errors over the window.
pub const FEEDBACK_BAND: f64 = 0.02;

/// The feedback fit's fast test: a measurement that departs from the believed delivered thrust
/// by more than this fraction of the limit (plus five noise standard deviations) ...
pub const FEEDBACK_STEP: f64 = 0.1;
/// ... in this many samples in a row restarts the thruster's window (see
/// [`FeedbackEstimator`]).
pub const FEEDBACK_STEP_SAMPLES: u32 = 1;

/// Rate σ_w of the trend filter's random walk (per √s, see [`FeedbackEstimator`]): a loss that
/// drifts by 0.1 in 10 s is one σ of the walk. Its lag on a loss growing at k̇ is k̇ times the
/// memory: the fastest loss of Eq. 27 in the studies (final 1, τ = 10 s) grows at 0.022 /s
/// 15 s after its onset, a lag of 0.04 on a thruster carrying 2 N of 200 N under 1 N of noise.
pub const TREND_RATE: f64 = 0.03;
/// Standard deviation of the trend filter's effectiveness when it (re)starts from the short
/// fit.
pub const TREND_PRIOR_STD: f64 = 0.1;
/// A loss of the trend filter is reported when it exceeds this many of its standard deviations
/// √P (a one-sided test at 0.13 %); below, the short fit's effectiveness stands.
pub const TREND_SIGNIFICANCE: f64 = 3.0;

/// The feedback fit of one thruster: min Σ λᵏ (y − a ū − c)² + ρ((a − a₀)² + (c − c₀)²) over
/// a ∈ [0, 1], from the forgetting sums `s` = [Σ1, Σū, Σū², Σy, Σyū]:
/// [Σū² + ρ, Σū; Σū, Σ1 + ρ] [a; c] = [Σyū + ρ a₀; Σy + ρ c₀], and with a outside [0, 1] the
/// least-squares c for a on its bound (the second normal equation, Σū a + (Σ1 + ρ) c = Σy + ρc₀).
/// The unconstrained c belongs to the unconstrained a: a window that straddles a stuck
/// thruster's onset fits a steep negative a, whose c was −578 N for a thruster stuck at +50 N.
fn ridge_fit(s: &[f64; 5], r: f64, a0: f64, c0: f64) -> (f64, f64) {
    let (h11, h12, h22) = (s[2] + r, s[1], s[0] + r);
    let (g1, g2) = (s[4] + r * a0, s[3] + r * c0);
    let det = h11 * h22 - h12 * h12;
    if det <= 1e-12 {
        return (1.0, 0.0);
    }
    let a = (h22 * g1 - h12 * g2) / det;
    if (0.0..=1.0).contains(&a) {
        (a, (h11 * g2 - h12 * g1) / det)
    } else {
        let a = a.clamp(0.0, 1.0);
        (a, (g2 - h12 * a) / h22)
    }
}

impl<const M: usize> FeedbackEstimator<M> {
    /// `noise_std` (N): the measurement's, for the healthy band.
    pub fn new(
        delay_steps: usize,
        window: f64,
        dt: f64,
        u_ref: SVector<f64, M>,
        noise_std: f64,
    ) -> Self {
        let lambda = (-dt / window).exp();
        // samples in the window: 1 / (1 − λ); the standard error of a mean over them
        let n_eff = 1.0 / (1.0 - lambda).max(1e-12);
        let band = u_ref.map(|r| FEEDBACK_BAND + 5.0 * noise_std / r / n_eff.sqrt());
        let step = u_ref.map(|r| FEEDBACK_STEP + 5.0 * noise_std / r);
        let trend_r = u_ref.map(|r| (noise_std / r).powi(2).max(1e-12));
        FeedbackEstimator {
            line: vec![SVector::zeros(); delay_steps + 1],
            head: 0,
            sums: [[0.0; 5]; M],
            lambda,
            u_ref,
            band,
            step,
            over: [0; M],
            trend: [[1.0, TREND_PRIOR_STD * TREND_PRIOR_STD]; M],
            trend_q: TREND_RATE * TREND_RATE * dt,
            trend_r,
            short: SVector::repeat(1.0),
            estimate: FaultEstimate::healthy(),
        }
    }

    /// One interval: `expected` thrust now, `measured` the sensor's output now.
    pub fn update(&mut self, expected: &SVector<f64, M>, measured: &SVector<f64, M>) {
        let n = self.line.len();
        self.line[self.head] = *expected;
        self.head = (self.head + 1) % n;
        let ubar = self.line[self.head % n];
        let l = self.lambda;
        let r = FEEDBACK_PRIOR;
        for i in 0..M {
            let (x, y) = (ubar[i] / self.u_ref[i], measured[i] / self.u_ref[i]);
            let e = &self.estimate;
            let believed = if e.stuck[i] {
                e.stuck_thrust[i] / self.u_ref[i]
            } else {
                e.effectiveness[i] * x
            };
            self.over[i] = if (y - believed).abs() > self.step[i] {
                self.over[i] + 1
            } else {
                0
            };
            if self.over[i] >= FEEDBACK_STEP_SAMPLES {
                self.sums[i] = [0.0; 5];
                self.trend[i][1] = f64::INFINITY;
                self.over[i] = 0;
            }
            let s = &mut self.sums[i];
            for (k, v) in [1.0, x, x * x, y, x * y].into_iter().enumerate() {
                s[k] = l * s[k] + v;
            }
            let latched = self.estimate.effectiveness[i];
            let (a, c) = if latched < LOST && x.abs() < IDLE_FRACTION {
                // an isolated thruster is no longer commanded: its data say nothing about a,
                // which stays latched (no recovery of an intermittent fault without a command),
                // but still give what it delivers, c = (Σy − a Σū) / (Σ1 + ρ)
                (latched, (s[3] - latched * s[1]) / (s[0] + r))
            } else {
                // the prior (a₀, c₀): the simplest fault that explains the mean operating point
                let (xm, ym) = (s[1] / s[0].max(1e-300), s[3] / s[0].max(1e-300));
                let (a0, c0) = if (ym - xm).abs() <= self.band[i] {
                    (1.0, 0.0)
                } else if xm.abs() > 1e-9 && (0.0..=1.0).contains(&(ym / xm)) {
                    (ym / xm, 0.0)
                } else {
                    (0.0, ym)
                };
                ridge_fit(s, r, a0, c0)
            };
            let short = a.clamp(0.0, 1.0);
            let c = c * self.u_ref[i];
            let stuck = short < LOST && c.abs() > STUCK_FRACTION * self.u_ref[i];
            self.short[i] = short;
            // a thruster that still follows its command: the trend fit (see the type's doc)
            let eff = if short < LOST {
                // (a lost or stuck thruster: the trend filter starts again from the short fit
                // when it follows its command again)
                self.trend[i] = [short, TREND_PRIOR_STD * TREND_PRIOR_STD];
                short
            } else {
                let tf = &mut self.trend[i];
                if !tf[1].is_finite() {
                    // restarted by a step: from the short fit of the step's operating point
                    *tf = [short, TREND_PRIOR_STD * TREND_PRIOR_STD];
                }
                let p = tf[1] + self.trend_q;
                let k = p * x / (x * x * p + self.trend_r[i]);
                tf[0] += k * (y - tf[0] * x);
                tf[1] = (1.0 - k * x) * p;
                // a loss is reported when it is significant, TREND_SIGNIFICANCE standard
                // deviations of the filter; otherwise the short fit stands (healthy within its
                // band). Clipping the estimate of a healthy thruster at 1 instead would bias it
                // low by about 0.4 σ, and the allocator would over-command every thruster.
                if 1.0 - tf[0] > TREND_SIGNIFICANCE * tf[1].sqrt() {
                    tf[0].clamp(0.0, 1.0)
                } else {
                    short
                }
            };
            self.estimate.effectiveness[i] = eff;
            self.estimate.stuck[i] = stuck;
            self.estimate.stuck_thrust[i] = if stuck { c } else { 0.0 };
        }
    }
}

/// The estimator of a closed loop (one per simulation).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // one per simulation, never in a collection
pub enum FaultEstimator<const N: usize, const M: usize, V: Vehicle<N>> {
    /// The paper: nothing is estimated.
    None,
    /// ORACLE: the simulation's true faults.
    Oracle(FaultEstimate<M>),
    /// Thrust sensor (plant side) and its fit.
    Feedback {
        sensor: ThrustSensor<M>,
        fit: FeedbackEstimator<M>,
    },
    /// From the motion alone.
    Motion(MotionEstimator<N, M, V>),
}

impl<const N: usize, const M: usize, V: Vehicle<N>> FaultEstimator<N, M, V> {
    /// Build for the controller's `nominal` model and the thruster array; `seed` drives the
    /// thrust sensor's noise.
    pub fn new(
        cfg: &FaultEstimationConfig,
        nominal: &V,
        thrusters: &ThrusterArray<N, M>,
        capacity: SVector<f64, N>,
        dt: f64,
        seed: u64,
    ) -> Result<Self> {
        cfg.validate(dt)?;
        let lim = &thrusters.limits;
        let u_ref = SVector::<f64, M>::from_fn(|j, _| lim.u_min[j].abs().max(lim.u_max[j]));
        Ok(match *cfg {
            FaultEstimationConfig::None => FaultEstimator::None,
            FaultEstimationConfig::Oracle => FaultEstimator::Oracle(FaultEstimate::healthy()),
            FaultEstimationConfig::ThrusterFeedback {
                noise_std,
                delay,
                window,
                ..
            } => {
                let d = (delay / dt).round() as usize;
                let noise_std = noise_std.unwrap_or_else(|| default_thrust_noise(&u_ref));
                FaultEstimator::Feedback {
                    sensor: ThrustSensor::new(d, noise_std, seeds::rng(seed, seeds::THRUST_SENSOR)),
                    fit: FeedbackEstimator::new(d, window, dt, u_ref, noise_std),
                }
            }
            FaultEstimationConfig::Motion {
                window,
                bias_window,
                ..
            } => FaultEstimator::Motion(MotionEstimator::new(
                nominal.clone(),
                thrusters.b,
                capacity,
                u_ref,
                window,
                bias_window,
                dt,
            )),
        })
    }

    /// After the plant moved from `x0` to `x1` (time `t1`) under the expected thrust `ubar`
    /// while the thrusters delivered `delivered` = (I − K) u_applied: the estimate for the
    /// next allocation (None for `none`).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        t1: f64,
        x0: &NavEstimate<N>,
        x1: &NavEstimate<N>,
        ubar: &SVector<f64, M>,
        delivered: &SVector<f64, M>,
        faults: &FaultSet<M>,
        dt: f64,
    ) -> Option<&FaultEstimate<M>> {
        match self {
            FaultEstimator::None => None,
            FaultEstimator::Oracle(e) => {
                let k = faults.k(t1);
                for i in 0..M {
                    let s = faults.profiles[i].stuck(t1);
                    e.stuck[i] = s.is_some();
                    e.stuck_thrust[i] = s.unwrap_or(0.0);
                    e.effectiveness[i] = if e.stuck[i] { 0.0 } else { 1.0 - k[i] };
                }
                Some(e)
            }
            FaultEstimator::Feedback { sensor, fit } => {
                let y = sensor.measure(delivered);
                fit.update(ubar, &y);
                Some(&fit.estimate)
            }
            FaultEstimator::Motion(m) => {
                m.update(t1, x0, x1, ubar, dt);
                Some(&m.estimate)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The defaults a scenario gets when it leaves a setting out, and the validation's bounds
    /// on both sides, each error naming its field.
    #[test]
    fn defaults_and_validation_bounds() {
        assert_eq!(
            FaultEstimationConfig::thruster_feedback(),
            FaultEstimationConfig::ThrusterFeedback {
                noise_std: None,
                delay: 0.05,
                window: 0.2,
                excitation: 0.0
            }
        );
        // left out, the noise is 0.5 % of the mean range: 1 N on ODIN's 200 N, 0.152 N on the
        // Heavy's 30.4 N, 10 N on RexROV's 2,000 N, the mean of mixed ranges
        assert_eq!(THRUST_NOISE_SHARE, 0.005);
        assert_eq!(default_thrust_noise(&SVector::<f64, 8>::repeat(200.0)), 1.0);
        assert_eq!(
            default_thrust_noise(&SVector::<f64, 8>::repeat(2000.0)),
            10.0
        );
        let mixed = SVector::<f64, 2>::new(100.0, 300.0);
        assert!((default_thrust_noise(&mixed) - 1.0).abs() < 1e-15);
        let motion = FaultEstimationConfig::motion();
        assert_eq!(
            motion,
            FaultEstimationConfig::Motion {
                window: 1.0,
                bias_window: 20.0,
                excitation: 0.1
            }
        );
        assert_eq!(motion.excitation(), 0.1);
        assert_eq!(FaultEstimationConfig::thruster_feedback().excitation(), 0.0);
        let err = |c: FaultEstimationConfig| c.validate(0.01).unwrap_err().to_string();
        let fb = |noise_std, delay, window| FaultEstimationConfig::ThrusterFeedback {
            noise_std: Some(noise_std),
            delay,
            window,
            excitation: 0.0,
        };
        let mo = |window, bias_window, excitation| FaultEstimationConfig::Motion {
            window,
            bias_window,
            excitation,
        };
        // 10,000 intervals of delay are allowed, 10,001 are not
        assert!(fb(0.0, 100.0, 0.2).validate(0.01).is_ok());
        assert!(err(fb(0.0, 100.01, 0.2)).contains("fault_estimation.delay"));
        assert!(err(fb(-1.0, 0.0, 0.2)).contains("fault_estimation.noise_std"));
        assert!(err(fb(1.0, -0.01, 0.2)).contains("fault_estimation.delay"));
        assert!(err(fb(1.0, 0.0, 0.0)).contains("fault_estimation.window"));
        for ok in [0.0, 0.1, 0.5] {
            assert!(mo(1.0, 20.0, ok).validate(0.01).is_ok(), "{ok}");
        }
        for bad in [-0.01, 0.51, f64::NAN] {
            assert!(err(mo(1.0, 20.0, bad)).contains("fault_estimation.excitation"));
            let probed = FaultEstimationConfig::ThrusterFeedback {
                noise_std: None,
                delay: 0.05,
                window: 0.2,
                excitation: bad,
            };
            assert!(err(probed).contains("fault_estimation.excitation"));
        }
        assert!(err(mo(0.0, 20.0, 0.1)).contains("fault_estimation.window"));
        assert!(err(mo(1.0, 0.0, 0.1)).contains("fault_estimation.bias_window"));
        // the serde defaults are the same
        let parsed: FaultEstimationConfig = serde_json::from_str(r#"{"kind": "motion"}"#).unwrap();
        assert_eq!(parsed, motion);
        let parsed: FaultEstimationConfig =
            serde_json::from_str(r#"{"kind": "thruster_feedback"}"#).unwrap();
        assert_eq!(parsed, FaultEstimationConfig::thruster_feedback());
    }

    #[test]
    fn sensor_delays_by_whole_intervals() {
        let mut s = ThrustSensor::<1>::new(3, 0.0, ChaCha8Rng::seed_from_u64(0));
        let ys: Vec<f64> = (1..=6)
            .map(|k| s.measure(&SVector::<f64, 1>::new(k as f64))[0])
            .collect();
        assert_eq!(ys, vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
        let mut s0 = ThrustSensor::<1>::new(0, 0.0, ChaCha8Rng::seed_from_u64(0));
        assert_eq!(s0.measure(&SVector::<f64, 1>::new(5.0))[0], 5.0);
    }

    /// Thruster 0 sticks at +50 N while commanded about −62 N (slowly varying): from the first
    /// measurement after the onset (0.05 s delay) it is stuck at its thrust, and stays so. With
    /// the window not restarted, a line through the samples before and after the step gave a
    /// steep negative slope, then (clamped) a stuck thrust of the wrong sign, then a healthy
    /// thruster with an offset. Thruster 1 stays healthy under the noise, with no reset. A
    /// partial loss at a steady command is taken as that loss (the prior of its operating
    /// point), not as an offset.
    #[test]
    fn feedback_takes_a_step_at_once_and_keeps_it() {
        let dt = 0.01;
        let u_ref = SVector::<f64, 3>::repeat(200.0);
        let (delay, onset) = (5, 300);
        let mut est = FeedbackEstimator::<3>::new(delay, 0.2, dt, u_ref, 1.0);
        let mut sensor = ThrustSensor::<3>::new(delay, 1.0, ChaCha8Rng::seed_from_u64(7));
        for k in 0..600 {
            let t = k as f64 * dt;
            let u =
                SVector::<f64, 3>::new(-62.0 + 2.0 * (0.3 * t).sin(), 40.0 * (0.9 * t).cos(), 60.0);
            let mut delivered = u;
            if k >= onset {
                delivered[0] = 50.0;
                delivered[2] = 0.5 * u[2];
            }
            let y = sensor.measure(&delivered);
            est.update(&u, &y);
            let e = est.estimate;
            if k >= onset + delay {
                assert!(
                    e.stuck[0] && (e.stuck_thrust[0] - 50.0).abs() < 4.0,
                    "k {k}: {e:?}"
                );
            } else {
                assert!(e.k_hat()[0] < 0.1, "k {k}: {e:?}");
            }
            assert!(e.k_hat()[1] < 0.1, "k {k}: {e:?}");
            if k >= onset + delay + 3 {
                assert!(
                    !e.stuck[2] && (e.effectiveness[2] - 0.5).abs() < 0.05,
                    "k {k}: {e:?}"
                );
            }
        }
    }

    /// The fit by hand: data on y = 0.5 − ū (slope −1) for ū in 0.2..0.4 give a = −1 without
    /// the bound; on it, a = 0 and c the mean of y, 0.2 (not the line's intercept 0.5); data on
    /// y = 0.3 ū + 0.1 are fitted exactly, the prior barely moving them.
    #[test]
    fn ridge_fit_by_hand() {
        let sums = |f: &dyn Fn(f64) -> f64| {
            let mut s = [0.0; 5];
            for k in 0..=20 {
                let x = 0.2 + 0.01 * k as f64;
                let y = f(x);
                for (i, v) in [1.0, x, x * x, y, x * y].into_iter().enumerate() {
                    s[i] += v;
                }
            }
            s
        };
        let (a, c) = ridge_fit(&sums(&|x| 0.5 - x), 1e-9, 1.0, 0.0);
        assert!(a == 0.0 && (c - 0.2).abs() < 1e-6, "{a} {c}");
        let (a, c) = ridge_fit(&sums(&|x| 0.3 * x + 0.1), 1e-9, 1.0, 0.0);
        assert!((a - 0.3).abs() < 1e-5 && (c - 0.1).abs() < 1e-5, "{a} {c}");
        // no data: the prior
        assert_eq!(ridge_fit(&[0.0; 5], 1.0, 0.4, 0.1), (0.4, 0.1));
    }

    /// A noise-free feedback estimator of one 200 N thruster (no delay, 0.2 s window, T = 0.01
    /// s): its band and step threshold are then FEEDBACK_BAND and FEEDBACK_STEP themselves.
    fn feedback_one() -> FeedbackEstimator<1> {
        FeedbackEstimator::<1>::new(0, 0.2, 0.01, SVector::repeat(200.0), 0.0)
    }

    /// Feed (command, delivered) in newtons; the estimate after each.
    fn feed(est: &mut FeedbackEstimator<1>, data: impl Iterator<Item = (f64, f64)>) {
        for (u, y) in data {
            est.update(&SVector::repeat(u), &SVector::repeat(y));
        }
    }

    /// The step test restarts the window when one measurement departs from the believed
    /// thrust by more than 0.1 of the limit (20 N), not less: after 2 s healthy at 100 N, one
    /// sample 20.8 N short is taken at once (the window holds it alone, effectiveness
    /// 79.2/100), one 19.2 N short is one sample among 20 (effectiveness above 0.95).
    #[test]
    fn feedback_step_threshold_is_a_tenth_of_the_limit_in_one_sample() {
        for (short, restarts) in [(0.104 * 200.0, true), (0.096 * 200.0, false)] {
            let mut est = feedback_one();
            feed(&mut est, (0..200).map(|_| (100.0, 100.0)));
            assert_eq!(est.estimate.effectiveness[0], 1.0);
            feed(&mut est, std::iter::once((100.0, 100.0 - short)));
            let e = est.short[0];
            if restarts {
                assert!((e - (100.0 - short) / 100.0).abs() < 1e-9, "{short} N: {e}");
            } else {
                assert!(e > 0.95, "{short} N: {e}");
            }
        }
    }

    /// The prior of a steady operating point: within 0.02 of the limit (4 N) of the command
    /// the thruster is believed healthy with an offset (the point of a ū + c = ȳ nearest
    /// (1, 0)); beyond it, a partial loss ȳ/ū with no offset. At a constant 100 N command
    /// the data cannot tell the two apart, so the prior decides.
    #[test]
    fn feedback_band_is_two_hundredths_of_the_limit() {
        let x = 0.5;
        for (short, beyond) in [(0.0208 * 200.0, true), (0.0192 * 200.0, false)] {
            let mut est = feedback_one();
            feed(&mut est, (0..300).map(|_| (100.0, 100.0 - short)));
            let e = est.short[0];
            let d = short / 200.0;
            // the reported effectiveness is the trend fit's ratio either way
            let ratio = (100.0 - short) / 100.0;
            assert!(
                (est.estimate.effectiveness[0] - ratio).abs() < 1e-6,
                "{short} N"
            );
            if beyond {
                assert!((e - (x - d) / x).abs() < 1e-9, "{short} N: {e}");
            } else {
                // the minimum-norm move of (a, c) from (1, 0) onto a x + c = x − d
                let want = 1.0 - d * x / (x * x + 1.0);
                assert!((e - want).abs() < 1e-4, "{short} N: {e} vs {want}");
            }
        }
    }

    /// The fit's ridge weight, 2e-3: on data y = 0.9 ū + 0.02 (fractions of the limit) with
    /// ū sweeping 0.2–0.4, inside the band and below the step threshold (no restart, prior
    /// (1, 0)), the estimate is [`ridge_fit`] of the forgetting sums with ρ = 2e-3, by hand.
    #[test]
    fn feedback_ridge_weight_by_hand() {
        let mut est = feedback_one();
        let lambda = (-0.01f64 / 0.2).exp();
        let mut s = [0.0; 5];
        for k in 0..400 {
            let x = 0.3 + 0.1 * (0.05 * k as f64).sin();
            let y = 0.9 * x + 0.02;
            est.update(&SVector::repeat(200.0 * x), &SVector::repeat(200.0 * y));
            for (i, v) in [1.0, x, x * x, y, x * y].into_iter().enumerate() {
                s[i] = lambda * s[i] + v;
            }
            let (xm, ym) = (s[1] / s[0], s[3] / s[0]);
            assert!((ym - xm).abs() <= 0.02, "outside the band at {k}");
        }
        let (a, c) = ridge_fit(&s, 2e-3, 1.0, 0.0);
        let got = est.short[0];
        assert!((got - a).abs() < 1e-12, "{got} vs {a} (c {c})");
        // and the prior moves it: without it the fit is the line itself
        assert!((a - 0.9).abs() > 1e-4, "{a}");
    }

    /// A lost thruster delivering more than 0.1 of its limit (20 N) whatever it is commanded
    /// is stuck: at 20.8 N it is, at 19.2 N it is lost and delivers what it still does.
    #[test]
    fn feedback_stuck_needs_a_tenth_of_the_limit() {
        for (c, stuck) in [(20.8, true), (19.2, false)] {
            let mut est = feedback_one();
            feed(
                &mut est,
                (0..400).map(|k| (100.0 * (0.5 * k as f64).sin(), c)),
            );
            let e = est.estimate;
            assert_eq!(e.stuck[0], stuck, "c {c}: {e:?}");
            assert!(e.effectiveness[0] < 2e-3, "c {c}: {e:?}");
            if stuck {
                assert!((e.stuck_thrust[0] - c).abs() < 0.1, "c {c}: {e:?}");
            }
        }
    }

    /// A thruster believed lost (effectiveness below 0.2) keeps its latched effectiveness
    /// while it is commanded less than 0.05 of its limit (10 N: its data say nothing about it),
    /// and is refitted above. After a total failure it delivers again what it is commanded, at
    /// a steady 10.4 N (refitted, healthy) or 9.6 N (still believed lost); after a partial
    /// loss to 0.19 (lost) or 0.21 (not lost), at a steady 4 N.
    #[test]
    fn feedback_idle_threshold_is_a_twentieth_of_the_limit_for_a_lost_thruster() {
        for (a, u, refitted) in [
            (0.0, 0.052 * 200.0, true),
            (0.0, 0.048 * 200.0, false),
            (0.19, 4.0, false),
            (0.21, 4.0, true),
        ] {
            let mut est = feedback_one();
            feed(
                &mut est,
                (0..300).map(|k| {
                    let u = 100.0 * (0.5 * k as f64).sin();
                    (u, a * u)
                }),
            );
            let latched = est.estimate.effectiveness[0];
            assert!((latched - a).abs() < 1e-3, "{:?}", est.estimate);
            feed(&mut est, (0..300).map(|_| (u, u)));
            let e = est.estimate.effectiveness[0];
            if refitted {
                assert!(e > 0.99, "a {a}, {u} N: {e}");
            } else {
                assert_eq!(e, latched, "a {a}, {u} N");
            }
        }
    }

    /// The trend filter's lag on a loss that grows at a constant rate is the closed form of a
    /// random-walk Kalman filter in steady state: prior variance P⁻ = (q + √(q² + 4qR/ū²))/2,
    /// gain g = ū²P⁻/(ū²P⁻ + R), lag (1 − g) k̇ T / g, with q = (0.03 /√s)² T, R = (1 N /
    /// 200 N)², ū = 4 N of 200 N, k̇ = 0.01 /s: 0.0083. The short fit alone reads this
    /// thruster as healthy (the band), which is why the trend filter exists.
    #[test]
    fn trend_filter_lag_on_a_ramp_is_the_closed_form() {
        let (dt, x, rate) = (0.01, 0.02, 0.01);
        let mut est = FeedbackEstimator::<1>::new(0, 0.2, dt, SVector::repeat(200.0), 1.0);
        let n = 3000;
        for k in 1..=n {
            let a = 1.0 - rate * k as f64 * dt;
            est.update(&SVector::repeat(200.0 * x), &SVector::repeat(200.0 * a * x));
        }
        let truth = 1.0 - rate * n as f64 * dt;
        let lag = est.estimate.effectiveness[0] - truth;
        let (q, r) = (0.03f64 * 0.03 * dt, (1.0f64 / 200.0).powi(2));
        let p = (q + (q * q + 4.0 * q * r / (x * x)).sqrt()) / 2.0;
        let g = x * x * p / (x * x * p + r);
        let want = (1.0 - g) * rate * dt / g;
        assert!((lag / want - 1.0).abs() < 0.01, "lag {lag} vs {want}");
        assert!((want - 0.0083).abs() < 1e-4, "{want}");
        assert!(est.short[0] > 0.95, "the short fit: {}", est.short[0]);
    }

    /// A steady loss is reported at 3.1 standard deviations of the trend filter and not at
    /// 2.9 (the short fit, healthy within its band, stands), with the filter's σ = √P in its
    /// steady state at 4 N of 200 N under 1 N of noise (0.027, the closed form of the lag test).
    #[test]
    fn trend_filter_reports_a_loss_beyond_three_sigma() {
        let (dt, x) = (0.01, 0.02);
        let (q, r) = (0.03f64 * 0.03 * dt, (1.0f64 / 200.0).powi(2));
        let p = (q + (q * q + 4.0 * q * r / (x * x)).sqrt()) / 2.0;
        let sigma = (p * r / (x * x * p + r)).sqrt();
        assert!((sigma - 0.0273).abs() < 1e-3, "{sigma}");
        for (z, reported) in [(3.1, true), (2.9, false)] {
            let a = 1.0 - z * sigma;
            let mut est = FeedbackEstimator::<1>::new(0, 0.2, dt, SVector::repeat(200.0), 1.0);
            feed(&mut est, (0..6000).map(|_| (200.0 * x, 200.0 * a * x)));
            assert!((est.trend[0][1].sqrt() / sigma - 1.0).abs() < 1e-6);
            let e = est.estimate.effectiveness[0];
            if reported {
                assert!((e - a).abs() < 1e-6, "{z} σ: {e} vs {a}");
            } else {
                assert_eq!(e, est.short[0], "{z} σ");
                assert!(e > a + 0.05, "{z} σ: {e}");
            }
        }
    }

    /// A restart of the trend filter (here a step's) starts it from the short fit with the
    /// variance 0.1²: one sample at 6 N of 200 N then moves it by the gain of that variance,
    /// p ū / (ū² p + R), p = 0.1² + q, by hand.
    #[test]
    fn trend_filter_restarts_from_the_short_fit_with_a_tenth() {
        let dt = 0.01;
        let mut est = FeedbackEstimator::<1>::new(0, 0.2, dt, SVector::repeat(200.0), 1.0);
        feed(&mut est, (0..300).map(|_| (6.0, 6.0)));
        est.trend[0][1] = f64::INFINITY;
        feed(&mut est, std::iter::once((6.0, 4.0)));
        let (x, y) = (0.03, 0.02);
        let short = est.short[0];
        let p = 0.1 * 0.1 + 0.03 * 0.03 * dt;
        let want = short + p * x * (y - short * x) / (x * x * p + (1.0f64 / 200.0).powi(2));
        let got = est.trend[0][0];
        assert!((got - want).abs() < 1e-9, "{got} vs {want} (short {short})");
        assert!(
            (got - short).abs() > 0.05,
            "the sample moved it: {got} {short}"
        );
        // a loss of 0.09 against a σ of 0.09 is not significant: the short fit stands
        assert!(est.trend[0][1].sqrt() > 0.08 && 1.0 - got < 3.0 * est.trend[0][1].sqrt());
        assert_eq!(est.estimate.effectiveness[0], short);
    }

    #[test]
    fn feedback_fit_finds_loss_and_stuck() {
        let dt = 0.01;
        let u_ref = SVector::<f64, 2>::repeat(200.0);
        let mut est = FeedbackEstimator::<2>::new(5, 0.5, dt, u_ref, 1.0);
        let mut sensor = ThrustSensor::<2>::new(5, 1.0, ChaCha8Rng::seed_from_u64(3));
        for k in 0..1000 {
            let t = k as f64 * dt;
            let u = SVector::<f64, 2>::new(80.0 * (0.7 * t).sin(), 60.0 * (1.1 * t).cos());
            // thruster 0 at 40 % effectiveness, thruster 1 stuck at 50 N
            let delivered = SVector::<f64, 2>::new(0.4 * u[0], 50.0);
            let y = sensor.measure(&delivered);
            est.update(&u, &y);
        }
        let e = est.estimate;
        assert!(
            (e.effectiveness[0] - 0.4).abs() < 0.05,
            "{}",
            e.effectiveness[0]
        );
        assert!(!e.stuck[0]);
        assert!(
            e.stuck[1] && (e.stuck_thrust[1] - 50.0).abs() < 3.0,
            "{e:?}"
        );
    }
}
