//! Navigation: the measurements of [`crate::sensing`] turned into the estimate every later
//! stage reads, η̂ and ν̂ ([`NavEstimate`]), stage two of the control interval.
//!
//! - [`Navigation::PassThrough`]: perfect sensing; the estimate is the measured state.
//! - [`Navigation::Filter`]: the kit's Kalman filter ([`filter::NavFilter`]).
//!
//! The estimate is its own type: a stage that takes a [`NavEstimate`] cannot read the plant's
//! [`crate::plant::PlantState`].

pub mod filter;
pub mod kalman;
pub mod model_error;
pub mod output;
#[cfg(test)]
mod tests;

pub use filter::{NavFilter, SensorHealth};

use crate::error::{AuvError, Result};
use crate::sensing::{Measurements, N_SENSORS};
use crate::vehicle::Vehicle;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// How the filter predicts between measurements.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Prediction {
    /// From the nominal vehicle model and the wrench the allocator believes delivered; the
    /// acceleration state absorbs the model's error (the default).
    #[default]
    Model,
    /// Kinematics only: constant body velocity, the acceleration state as a random walk.
    Kinematic,
}

/// The acceleration state's process noise when the model-error fit carries the model's known
/// errors (`model` prediction with `model_error_time` > 0): jerk (m/s^{5/2}) and white
/// acceleration (m/s^{3/2}).
pub const FITTED_PROCESS_NOISE: (f64, f64) = (0.1, 0.03);
/// The same when the acceleration state carries the whole error alone (`kinematic`
/// prediction, or the fit off): without the fit the lower noise leaves the velocity 0.16–0.25
/// m/s off (`navigation::tests::the_model_error_fit_recovers_the_thrust_scale_and_the_current`)
/// and the kinematic prediction capsizes 97 of 100 runs of the ODIN kit's study.
pub const UNFITTED_PROCESS_NOISE: (f64, f64) = (0.2, 0.1);
fn default_ang_accel_noise() -> f64 {
    0.5
}
fn default_model_error_time() -> f64 {
    20.0
}
fn default_horizon() -> f64 {
    5.0
}
fn default_gate() -> f64 {
    0.999
}
fn default_init_position() -> f64 {
    0.1
}
fn default_init_attitude() -> f64 {
    0.01
}
fn default_init_velocity() -> f64 {
    0.02
}
fn default_cusum_drift() -> f64 {
    1.0
}
fn default_cusum_threshold() -> f64 {
    12.0
}
fn default_readmit_after() -> f64 {
    5.0
}
fn default_silence() -> f64 {
    0.5
}

/// The navigation filter's settings (defaults in parentheses; docs/sensors.md).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NavigationConfig {
    /// Prediction model (`model`).
    #[serde(default)]
    pub prediction: Prediction,
    /// √ of the spectral density of the white jerk driving each NED axis's acceleration state
    /// (m/s^{5/2}): with `model` prediction that state is the model's acceleration error less
    /// what the model-error fit explains. None: 0.1 with the fit on, 0.2 without it or with
    /// `kinematic` prediction ([`Self::process_noise`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jerk_noise: Option<f64>,
    /// √ of the spectral density of a white acceleration on each NED axis's velocity
    /// (m/s^{3/2}), beside the jerk. None: 0.03 with the fit on, 0.1 without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_noise: Option<f64>,
    /// The same for the angular acceleration (rad/s^{3/2}; 0.5): large, so that the rate follows
    /// the gyros and the model only bridges their samples and gates their outliers.
    #[serde(default = "default_ang_accel_noise")]
    pub ang_accel_noise: f64,
    /// Memory of the model-error fit (s; 20): the thrust scale and the water current fitted by
    /// recursive least squares to the acceleration state ([`model_error`]), with `model`
    /// prediction; 0 leaves the acceleration state alone to carry the model's error.
    #[serde(default = "default_model_error_time")]
    pub model_error_time: f64,
    /// Time constant (s) with which the output takes in the filter's measurement corrections
    /// ([`output`]); None: [`output::OUTPUT_SMOOTHING_PERIODS`] periods of the kit's velocity
    /// aid (0.25 s for ODIN's 8 Hz DVL); 0: the output is the filter's estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_smoothing: Option<f64>,
    /// Oldest measurement the filter can still fuse (s; 5): a sensor's latency must be within it.
    #[serde(default = "default_horizon")]
    pub delay_horizon: f64,
    /// Probability of the χ² innovation gate (0.999): a measurement whose normalised
    /// innovation squared exceeds the χ² quantile of its dimension is rejected.
    #[serde(default = "default_gate")]
    pub gate: f64,
    /// Initial 1σ of the position (m; 0.1), attitude (rad; 0.01) and velocity (m/s, rad/s;
    /// 0.02); the initial error is drawn from them.
    #[serde(default = "default_init_position")]
    pub init_position_std: f64,
    #[serde(default = "default_init_attitude")]
    pub init_attitude_std: f64,
    #[serde(default = "default_init_velocity")]
    pub init_velocity_std: f64,
    /// CUSUM of the normalised innovations for bias steps (Gustafsson 2000, §3.5): drift κ
    /// (1.0) and alarm threshold h (12) in units of σ.
    #[serde(default = "default_cusum_drift")]
    pub cusum_drift: f64,
    #[serde(default = "default_cusum_threshold")]
    pub cusum_threshold: f64,
    /// An isolated sensor is re-admitted after this long (s; 5) of consistent innovations.
    #[serde(default = "default_readmit_after")]
    pub readmit_after: f64,
    /// A present sensor silent for this long (s; 0.5, or 3 of its periods if longer) is
    /// reported unhealthy.
    #[serde(default = "default_silence")]
    pub silence: f64,
}

impl Default for NavigationConfig {
    fn default() -> Self {
        NavigationConfig {
            prediction: Prediction::default(),
            jerk_noise: None,
            accel_noise: None,
            ang_accel_noise: default_ang_accel_noise(),
            model_error_time: default_model_error_time(),
            output_smoothing: None,
            delay_horizon: default_horizon(),
            gate: default_gate(),
            init_position_std: default_init_position(),
            init_attitude_std: default_init_attitude(),
            init_velocity_std: default_init_velocity(),
            cusum_drift: default_cusum_drift(),
            cusum_threshold: default_cusum_threshold(),
            readmit_after: default_readmit_after(),
            silence: default_silence(),
        }
    }
}

impl NavigationConfig {
    /// Whether the model-error fit runs (`model` prediction and `model_error_time` > 0).
    pub fn fits_model_error(&self) -> bool {
        self.prediction == Prediction::Model && self.model_error_time > 0.0
    }

    /// The acceleration state's process noise (jerk m/s^{5/2}, acceleration m/s^{3/2}): the
    /// settings, else [`FITTED_PROCESS_NOISE`] with the fit and [`UNFITTED_PROCESS_NOISE`]
    /// without it.
    pub fn process_noise(&self) -> (f64, f64) {
        let d = if self.fits_model_error() {
            FITTED_PROCESS_NOISE
        } else {
            UNFITTED_PROCESS_NOISE
        };
        (
            self.jerk_noise.unwrap_or(d.0),
            self.accel_noise.unwrap_or(d.1),
        )
    }

    /// Named errors for out-of-range settings.
    pub fn validate(&self) -> Result<()> {
        let p = "sensors.navigation";
        crate::sensing::sensors::check_figures(
            p,
            &[
                ("jerk_noise", self.process_noise().0),
                ("accel_noise", self.process_noise().1),
                ("ang_accel_noise", self.ang_accel_noise),
                ("init_position_std", self.init_position_std),
                ("init_attitude_std", self.init_attitude_std),
                ("init_velocity_std", self.init_velocity_std),
                ("cusum_drift", self.cusum_drift),
                ("readmit_after", self.readmit_after),
                ("silence", self.silence),
            ],
        )?;
        if !(self.delay_horizon > 0.0 && self.delay_horizon <= 60.0) {
            return Err(AuvError::invalid(
                format!("{p}.delay_horizon"),
                self.delay_horizon,
                "a horizon in (0, 60] s",
            ));
        }
        if !(self.model_error_time == 0.0
            || (self.model_error_time >= 1.0 && self.model_error_time <= 1000.0))
        {
            return Err(AuvError::invalid(
                format!("{p}.model_error_time"),
                self.model_error_time,
                "0 (off) or a memory in [1, 1000] s",
            ));
        }
        if let Some(tau) = self.output_smoothing {
            if !(tau.is_finite() && (0.0..=10.0).contains(&tau)) {
                return Err(AuvError::invalid(
                    format!("{p}.output_smoothing"),
                    tau,
                    "0 (off) or a time constant in (0, 10] s",
                ));
            }
        }
        if !(self.gate > 0.5 && self.gate < 1.0) {
            return Err(AuvError::invalid(
                format!("{p}.gate"),
                self.gate,
                "a probability in (0.5, 1), e.g. 0.999",
            ));
        }
        if !(self.cusum_threshold > 0.0 && self.cusum_threshold.is_finite()) {
            return Err(AuvError::invalid(
                format!("{p}.cusum_threshold"),
                self.cusum_threshold,
                "a threshold > 0 (in σ)",
            ));
        }
        Ok(())
    }
}

/// The navigation estimate: what every stage after navigation reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavEstimate<const N: usize> {
    /// η̂ (m, rad).
    pub eta: SVector<f64, N>,
    /// ν̂ (m/s, rad/s).
    pub nu: SVector<f64, N>,
    /// The filter's own estimate before the output's lag of its corrections ([`output`]): what
    /// the motion-based fault estimator reads, which smooths its regressors itself (equal to
    /// `eta`, `nu` with perfect sensing or with the lag off).
    pub eta_filter: SVector<f64, N>,
    pub nu_filter: SVector<f64, N>,
    /// 1σ of η̂ from the filter's covariance (zeros for perfect sensing).
    pub eta_std: SVector<f64, N>,
    /// 1σ of ν̂.
    pub nu_std: SVector<f64, N>,
    /// Per-sensor health in [0, 1] ([`crate::sensing::SensorId::ALL`] order; NaN: absent).
    pub health: [f64; N_SENSORS],
    /// The model-error fit's estimates ([`model_error`]): the thrust scale s (the nominal
    /// model's thrust acceleration is off by 1 + s) and the water current, NED (m/s); NaN
    /// without a fit (perfect sensing, `kinematic` prediction, `model_error_time` 0).
    pub thrust_scale: f64,
    pub current: nalgebra::Vector3<f64>,
}

impl<const N: usize> Default for NavEstimate<N> {
    fn default() -> Self {
        NavEstimate {
            eta: SVector::zeros(),
            nu: SVector::zeros(),
            eta_filter: SVector::zeros(),
            nu_filter: SVector::zeros(),
            eta_std: SVector::zeros(),
            nu_std: SVector::zeros(),
            health: [f64::NAN; N_SENSORS],
            thrust_scale: f64::NAN,
            current: nalgebra::Vector3::repeat(f64::NAN),
        }
    }
}

/// The navigation stage of the loop.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Navigation<const N: usize, V: Vehicle<N>> {
    /// The measured state is the estimate (perfect sensing).
    PassThrough,
    /// The kit's filter.
    Filter(Box<NavFilter<N, V>>),
}

impl<const N: usize, V: Vehicle<N>> Navigation<N, V> {
    /// The estimate at control time `t` from the measurements `m` delivered at `t` and the
    /// wrench `tau` believed delivered over the last interval (N, N·m).
    #[inline]
    pub fn update(
        &mut self,
        t: f64,
        m: &Measurements<N>,
        tau: &SVector<f64, N>,
        out: &mut NavEstimate<N>,
    ) {
        match self {
            Navigation::PassThrough => {
                if let Some((eta, nu)) = m.state {
                    out.eta = eta;
                    out.nu = nu;
                    out.eta_filter = eta;
                    out.nu_filter = nu;
                }
            }
            Navigation::Filter(f) => f.update(t, m, tau, out),
        }
    }

    /// Start a run at the true initial state `eta0`, `nu0` (the filter draws its initial error
    /// from its initial covariance with `seed`).
    pub fn reset(&mut self, eta0: &SVector<f64, N>, nu0: &SVector<f64, N>, seed: u64) {
        if let Navigation::Filter(f) = self {
            f.reset(eta0, nu0, seed);
        }
    }
}
