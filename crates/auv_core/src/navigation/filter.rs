//! The navigation filter of a sensor kit: a Kalman filter of η̂, ν̂, the gyro biases and the
//! DVL's attitude-induced velocity bias, run every control interval, with χ² innovation gates,
//! delayed fixes and sensor fault detection, isolation and re-admission.
//!
//! **Structure** (a loosely coupled, decoupled-channel filter; Fossen 2021 §13.3–13.4, Farrell
//! 2008 ch. 7): the error covariance is kept block-diagonal in nine small channels,
//! - attitude, per Euler angle j: [Θ_j, b_j] with Θ̇ = T(Θ̂) ω̂ (Fossen Eq. 2.41) and the gyro
//!   bias b_j a random walk, fused with the AHRS angle;
//! - angular rate, per body axis: ω_j, predicted from the nominal model's ν̇ (or held), fused
//!   with the gyro less its bias (its large process noise makes it follow the gyro; the model
//!   bridges the samples and gates the outliers);
//! - translation, per NED axis i: [p_i, v_i, a_i, b_i]: the acceleration a_i is a
//!   constant-acceleration state driven by white jerk (Bar-Shalom et al. 2001 §6.3.3), added to
//!   the nominal model's NED acceleration R(Θ̂)(ν̇ + ω̂ × v) under the wrench the allocator
//!   believes delivered (`model` prediction, the default) or alone (`kinematic`). b_i is
//!   what the AHRS's per-run attitude bias does to the DVL velocity rotated to NED by the
//!   AHRS's attitude: on the north and east axes the heading bias δψ itself (rad), seen
//!   through the measured velocity (the DVL row [0, 1, 0, ∓v_E/N], `dvl_row`),
//!   a constant the USBL's fixes observe; the two axes' estimates, combined, are taken out of
//!   the heading the filter outputs. On the down axis a velocity bias, first-order
//!   Gauss–Markov with the roll/pitch bias's variance seen through [v]×. Fused with the DVL
//!   (v + b, at the sample's time of validity), the depth, USBL and GNSS fixes (p).
//!
//! **Output** ([`super::output`]): the estimate the loop reads takes the measurement
//! corrections of position and velocity in by a first-order lag (two periods of the DVL by
//! default) while the prediction's motion passes at once.
//!
//! **Model error** ([`super::model_error`]): the thrust scale and the water current are fitted
//! by recursive least squares to the acceleration states and taken out of the prediction
//! (the current through the model's relative velocity), so that the acceleration state
//! carries only what has no known form.
//!
//! The cross-covariances between channels are neglected; the attitude estimate's own error is
//! added to the DVL's noise ([v]× P_Θ [v]×ᵀ). The filter costs about 3 k instructions per
//! control step (docs/sensors.md, "Cost", has the current figures); a full 16-state EKF's
//! F P Fᵀ alone is 2 · 16³ ≈ 8 k multiply-adds. The tests check the
//! consistency the decoupling keeps (NEES and NIS inside their χ² bounds over a Monte Carlo,
//! `navigation::tests`).
//!
//! **Delayed fixes** (a USBL's latency): a fix of time t_f = t − L is a measurement of the
//! current state through the model run back over the lag, h = [1, −L, L²/2, 0], with the
//! lag's process noise added to its variance. Its innovation is taken against the estimate at
//! t_f (kept over `delay_horizon`) moved by every correction made since, carried back to t_f
//! through the motion (running sums, O(1)), so overlapping fixes in flight are not counted
//! twice. A DVL sample (latency of a few intervals) is compared with v̂(t_f) the same way and
//! fused exactly through Cov(x, z) = (P − Q_L) h ([`super::kalman::Kf::delayed_covariance`]):
//! fusing it as the current velocity left the BlueROV2 Heavy's v̂ 3–5 mm/s off along its path
//! (its 4 ms latency is one control interval, in which the thrust answers the ping).
//!
//! **Sensor faults** (Gustafsson 2000 ch. 3; Blanke et al. 2016 ch. 7): each sensor's
//! measurement vector is gated on its joint normalised innovation squared (χ² of its
//! dimension). A sensor is isolated (excluded from the fusion) on a CUSUM alarm of its
//! normalised innovations (bias steps and drifts), five gate rejections in a row (outlier
//! bursts) or three bit-identical samples of a noisy sensor (a frozen output; twenty for the
//! quantised depth); the filter dead-reckons without it and re-admits it after
//! `readmit_after` seconds of innovations inside the gate with the CUSUM below half its
//! threshold. A present sensor that stops delivering (dropout, lost bottom lock) is reported
//! unhealthy after `silence`. Health per sensor, in [0, 1]: 0 while isolated or silent, else
//! the fraction of its recent samples fused (2 s exponential window).

use super::kalman::{chi2_quantile, Innovation, Kf, Kf1, Kf2};
use super::model_error::{ModelErrorFit, JACOBIAN_STEP};
use super::output::OutputSmoother;
use super::{NavEstimate, NavigationConfig, Prediction};
use crate::guidance::ssa;
use crate::kinematics::{Rzyx, Trig};
use crate::sensing::{Measurements, SensorId, SensorKitConfig, N_SENSORS};
use crate::vehicle::Vehicle;
use nalgebra::{Matrix2, Matrix3, Matrix4, SVector, Vector2, Vector3, Vector4};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Gate rejections in a row that isolate a sensor.
pub const REJECTIONS_TO_ISOLATE: u32 = 5;
/// Bit-identical samples in a row that isolate a sensor as frozen.
pub const FROZEN_SAMPLES: u32 = 3;
/// The same for the (quantised) depth sensor.
pub const FROZEN_DEPTH_SAMPLES: u32 = 20;
/// Time constant of the acceleration state's decay (s).
pub const ACCEL_TIME: f64 = 5.0;
/// Initial 1σ of the acceleration state (m/s²).
pub const INIT_ACCEL_STD: f64 = 0.1;
/// Smallest measurement variance the filter uses (units²): a noiseless sensor still leaves
/// room for the filter's own approximations (delayed fixes, decoupled channels).
pub const R_FLOOR: f64 = 1e-8;
/// Time constant of the vertical DVL velocity bias (s): it changes as the heading turns.
pub const DVL_BIAS_TIME: f64 = 10.0;
/// Time constant of the health's exponential window (s).
pub const HEALTH_WINDOW: f64 = 2.0;
/// Largest |normalised innovation| a CUSUM step takes (an outlier moves it by at most this).
pub const CUSUM_CLAMP: f64 = 4.0;
/// Added to the initial variance of each gyro bias state (rad²/s²; 1e-8, i.e. 1σ = 1e-4 rad/s
/// = 21 deg/h): room for a kit whose stated bias is optimistic.
pub const GYRO_BIAS_VAR_FLOOR: f64 = 1e-8;

/// What the filter knows of one sensor's behaviour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorHealth {
    /// In the kit.
    pub present: bool,
    /// Excluded from the fusion.
    pub isolated: bool,
    /// Fraction of recent samples fused (exponential window).
    pub fused: f64,
    /// Time of the last sample (s).
    pub last_sample: f64,
    /// Since when the innovations of an isolated sensor are consistent (s).
    pub consistent_since: f64,
    /// Times it was isolated.
    pub isolations: u32,
    /// Time of the first isolation (s; NaN: never).
    pub first_isolation: f64,
    /// Σ of the joint normalised innovation squared of its samples, and their number and
    /// dimension (the NIS consistency check: mean NIS = dimension for a consistent filter).
    pub nis_sum: f64,
    pub nis_count: u64,
    pub dim: usize,
    cusum_pos: [f64; 3],
    cusum_neg: [f64; 3],
    last_value: [f64; 3],
    repeats: u32,
    rejections: u32,
    period: f64,
    /// The health window's weight of one sample, 1 − exp(−period / HEALTH_WINDOW).
    alpha: f64,
}

impl SensorHealth {
    fn new(present: bool, rate: f64) -> Self {
        let period = if rate > 0.0 { 1.0 / rate } else { 1.0 };
        SensorHealth {
            present,
            isolated: false,
            fused: 1.0,
            last_sample: 0.0,
            consistent_since: 0.0,
            isolations: 0,
            first_isolation: f64::NAN,
            nis_sum: 0.0,
            nis_count: 0,
            dim: 0,
            cusum_pos: [0.0; 3],
            cusum_neg: [0.0; 3],
            last_value: [f64::NAN; 3],
            repeats: 0,
            rejections: 0,
            period,
            alpha: 1.0 - (-period / HEALTH_WINDOW).exp(),
        }
    }
    /// The health in [0, 1] (NaN: not in the kit).
    pub fn value(&self, t: f64, silence: f64) -> f64 {
        if !self.present {
            f64::NAN
        } else if self.isolated || t - self.last_sample > silence.max(3.0 * self.period) {
            0.0
        } else {
            self.fused
        }
    }
}

/// Running sums of one axis's corrections δx_c = [δp, δv, δa, δb] at times t_c: Σδp, Σδv,
/// Σδv t, Σδa, Σδa t, Σδa t². The corrections made between two times are the difference of
/// their sums, so a past estimate can be moved by them in O(1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sums {
    p: f64,
    v: f64,
    vt: f64,
    a: f64,
    at: f64,
    att: f64,
}

impl Sums {
    #[inline]
    fn add(&self, d: &Vector4<f64>, t: f64) -> Sums {
        Sums {
            p: self.p + d[0],
            v: self.v + d[1],
            vt: self.vt + d[1] * t,
            a: self.a + d[2],
            at: self.at + d[2] * t,
            att: self.att + d[2] * t * t,
        }
    }
    #[inline]
    fn minus(&self, o: &Sums) -> Sums {
        Sums {
            p: self.p - o.p,
            v: self.v - o.v,
            vt: self.vt - o.vt,
            a: self.a - o.a,
            at: self.at - o.at,
            att: self.att - o.att,
        }
    }
}

/// p̂ and v̂ after one interval's updates and the correction sums then, for delayed fixes and
/// delayed DVL samples.
#[derive(Clone, Copy, Debug)]
struct Past {
    t: f64,
    p: [f64; 3],
    v: [f64; 3],
    sums: [Sums; 3],
}

/// The filter.
#[derive(Clone, Debug)]
pub struct NavFilter<const N: usize, V: Vehicle<N>> {
    cfg: NavigationConfig,
    nominal: V,
    dt: f64,
    /// [p_i, v_i, a_i, b_i] per NED axis: position, velocity, the acceleration (with `model`
    /// prediction: the model's acceleration error), and the bias of the DVL velocity rotated
    /// to NED (the AHRS's attitude bias seen through the rotation).
    pos: [Kf<4>; 3],
    /// [Θ_j, b_j] per Euler angle / gyro axis.
    att: [Kf2; 3],
    /// ω_j per body axis.
    rate: [Kf1; 3],
    /// The gyros' white noise variance per sample, and the variance it adds to an angle per
    /// control interval (rad²).
    gyro_var: f64,
    gyro_angle_q: f64,
    gyro_bias_q: f64,
    /// The variance the AHRS's bias random walk adds to the angle it measures per control
    /// interval, σ_walk² dt (rad²): the attitude channel tracks the AHRS's angle Θ + b_AHRS.
    ahrs_walk_q: f64,
    /// The AHRS's white noise per angle as a continuous-time density, σ² T_AHRS (rad² s).
    ahrs_r_c: Vector3<f64>,
    /// ω̂ at the start of the interval (rad/s), for the trapezoidal attitude step.
    w_prev: Vector3<f64>,
    /// The gyros' sample period (s; 0: no gyros), and ω̂ (rad/s) and the time (s) of the last
    /// gyro sample fused: between samples the attitude holds that rate, and a new sample
    /// closes the trapezoid over the whole span since.
    gyro_period: f64,
    w_anchor: Vector3<f64>,
    t_anchor: f64,
    /// The initial variance of each gyro bias (rad²/s²): the kit's per-run bias, σ_b², plus
    /// [`GYRO_BIAS_VAR_FLOOR`].
    gyro_bias_var: f64,
    /// The AHRS's per-run bias variance per angle (rad²): errors the filter cannot observe.
    att_bias_var: Vector3<f64>,
    /// ω̇ process noise per control interval (rad²/s²).
    rate_q: f64,
    /// The linear channel's process noise per interval (without the bias's).
    pos_q: Matrix4<f64>,
    /// Each linear channel's transition and process noise of the last interval (for the
    /// delayed DVL samples' lag).
    last_fq: [(Matrix4<f64>, Matrix4<f64>); 3],
    /// χ² gates for 1, 2 and 3 degrees of freedom.
    gate: [f64; 4],
    /// p̂ after each interval's update, over the delay horizon.
    history: Vec<Past>,
    /// Running sums of the corrections δx the measurement updates made, per NED axis (see
    /// [`Sums`]), up to the last interval.
    sums: [Sums; 3],
    /// The linear channels' state after this interval's prediction (before its updates).
    predicted: [Vector4<f64>; 3],
    /// Where the next entry goes.
    hist_next: usize,
    hist_len: usize,
    health: [SensorHealth; N_SENSORS],
    /// Whether each sensor has white noise (a frozen output is then visible).
    noisy: [bool; N_SENSORS],
    started: bool,
    /// The trigonometric functions of the last attitude estimate they were needed for (its
    /// bits, and them): the prediction, the DVL's rotation and the output read the same Θ̂
    /// from one interval's output to the next one's DVL update.
    trig: ([u64; 3], Trig),
    /// The same for the AHRS's attitude (the DVL's rotation), which differs from the
    /// estimate's by the heading bias.
    trig_ahrs: ([u64; 3], Trig),
    /// The thrust scale and the current fitted to the acceleration state ([`ModelErrorFit`];
    /// off unless [`NavigationConfig::fits_model_error`]).
    fit: ModelErrorFit,
    /// The output the loop reads: the estimate with its corrections lagged ([`OutputSmoother`]).
    output: OutputSmoother,
}

#[inline]
fn v2(a: f64, b: f64) -> Vector2<f64> {
    Vector2::new(a, b)
}

const H_FIRST: Vector2<f64> = Vector2::new(1.0, 0.0);
/// A position fix of [p, v, a, b].
const H_POSITION: Vector4<f64> = Vector4::new(1.0, 0.0, 0.0, 0.0);
/// The DVL measures v + b.
const H_VELOCITY: Vector4<f64> = Vector4::new(0.0, 1.0, 0.0, 1.0);

impl<const N: usize, V: Vehicle<N>> NavFilter<N, V> {
    /// The filter of kit `kit` with the nominal model `nominal` for a loop of interval `dt`.
    pub fn new(kit: &SensorKitConfig, nominal: V, dt: f64) -> Self {
        let cfg = kit.navigation.clone();
        let (gyro_var, gyro_angle_q, gyro_bias_q) = match &kit.gyro {
            Some(g) if g.rate > 0.0 => (
                g.std * g.std,
                // white rate noise σ² per sample at `rate` integrates to σ²/rate per second
                g.std * g.std / g.rate * dt,
                g.bias_walk * g.bias_walk * dt,
            ),
            _ => (0.0, 0.0, 0.0),
        };
        // white jerk of spectral density q_j (the constant-acceleration model, Bar-Shalom et
        // al. 2001 §6.3.3)
        let (jerk, accel) = cfg.process_noise();
        let qj = jerk * jerk;
        let (d2, d3, d4, d5) = (dt * dt, dt.powi(3), dt.powi(4), dt.powi(5));
        #[rustfmt::skip]
        let pos_q = Matrix4::new(
            d5 / 20.0, d4 / 8.0, d3 / 6.0, 0.0,
            d4 / 8.0,  d3 / 3.0, d2 / 2.0, 0.0,
            d3 / 6.0,  d2 / 2.0, dt,       0.0,
            0.0,       0.0,      0.0,      0.0,
        ) * qj;
        // plus white acceleration of spectral density q_a on [p, v]: the velocity never
        // becomes more certain than the manoeuvres allow
        let qa = accel * accel;
        #[rustfmt::skip]
        let pos_q = pos_q + Matrix4::new(
            d3 / 3.0, d2 / 2.0, 0.0, 0.0,
            d2 / 2.0, dt,       0.0, 0.0,
            0.0,      0.0,      0.0, 0.0,
            0.0,      0.0,      0.0, 0.0,
        ) * qa;
        let rate_of = |r: Option<f64>| r.unwrap_or(0.0);
        let rates = [
            rate_of(kit.ahrs.as_ref().map(|c| c.rate)),
            rate_of(kit.gyro.as_ref().map(|c| c.rate)),
            rate_of(kit.dvl.as_ref().map(|c| c.rate)),
            rate_of(kit.depth.as_ref().map(|c| c.rate)),
            rate_of(kit.usbl.as_ref().map(|c| c.rate)),
            rate_of(kit.gnss.as_ref().map(|c| c.rate)),
        ];
        let health = std::array::from_fn(|i| SensorHealth::new(rates[i] > 0.0, rates[i]));
        let noisy = [
            kit.ahrs
                .as_ref()
                .is_some_and(|c| c.roll_pitch_std > 0.0 && c.heading_std > 0.0),
            kit.gyro.as_ref().is_some_and(|c| c.std > 0.0),
            kit.dvl.as_ref().is_some_and(|c| c.std_fixed > 0.0),
            kit.depth.as_ref().is_some_and(|c| c.std > 0.0),
            kit.usbl
                .as_ref()
                .is_some_and(|c| c.std_fixed > 0.0 || c.std_slant > 0.0),
            kit.gnss.as_ref().is_some_and(|c| c.std > 0.0),
        ];
        let cap = (cfg.delay_horizon / dt).ceil() as usize + 2;
        let p = cfg.gate;
        let gate = [
            0.0,
            chi2_quantile(1, p),
            chi2_quantile(2, p),
            chi2_quantile(3, p),
        ];
        let att_bias_var = match &kit.ahrs {
            Some(a) if a.rate > 0.0 => Vector3::new(
                a.roll_pitch_bias.powi(2),
                a.roll_pitch_bias.powi(2),
                a.heading_bias.powi(2),
            ),
            _ => Vector3::zeros(),
        };
        let fit = ModelErrorFit::new(
            if cfg.fits_model_error() {
                cfg.model_error_time
            } else {
                0.0
            },
            dt,
        );
        let tau_out = kit.output_smoothing();
        NavFilter {
            output: OutputSmoother::new(tau_out, dt),
            att_bias_var,
            rate_q: cfg.ang_accel_noise * cfg.ang_accel_noise * dt,
            cfg,
            nominal,
            dt,
            pos: [Kf::new(Vector4::zeros(), Vector4::zeros()); 3],
            att: [Kf2::new(Vector2::zeros(), Vector2::zeros()); 3],
            rate: [Kf1 { x: 0.0, p: 0.0 }; 3],
            gyro_var,
            gyro_angle_q,
            gyro_bias_q,
            ahrs_walk_q: match &kit.ahrs {
                Some(a) if a.rate > 0.0 => a.bias_walk * a.bias_walk * dt,
                _ => 0.0,
            },
            ahrs_r_c: match &kit.ahrs {
                Some(a) if a.rate > 0.0 => a.std3().map(|s| (s * s).max(R_FLOOR) / a.rate),
                _ => Vector3::zeros(),
            },
            w_prev: Vector3::zeros(),
            gyro_period: match &kit.gyro {
                Some(g) if g.rate > 0.0 => 1.0 / g.rate,
                _ => 0.0,
            },
            w_anchor: Vector3::zeros(),
            t_anchor: 0.0,
            gyro_bias_var: kit.gyro.as_ref().map_or(0.0, |g| g.bias * g.bias) + GYRO_BIAS_VAR_FLOOR,
            pos_q,
            last_fq: [(Matrix4::identity(), pos_q); 3],
            gate,
            history: vec![
                Past {
                    t: 0.0,
                    p: [0.0; 3],
                    v: [0.0; 3],
                    sums: [Sums::default(); 3],
                };
                cap
            ],
            sums: [Sums::default(); 3],
            predicted: [Vector4::zeros(); 3],
            hist_next: 0,
            hist_len: 0,
            health,
            noisy,
            started: false,
            trig: ([f64::NAN.to_bits(); 3], Trig::of_angles(0.0, 0.0, 0.0)),
            trig_ahrs: ([f64::NAN.to_bits(); 3], Trig::of_angles(0.0, 0.0, 0.0)),
            fit,
        }
    }

    /// Start at the true state with an error drawn from the initial covariance.
    pub fn reset(&mut self, eta0: &SVector<f64, N>, nu0: &SVector<f64, N>, seed: u64) {
        let mut rng = crate::seeds::rng(seed, crate::seeds::NAV_INIT);
        let n = |rng: &mut ChaCha8Rng| -> f64 { StandardNormal.sample(rng) };
        let c = &self.cfg;
        let (sp, sa, sv) = (
            c.init_position_std,
            c.init_attitude_std,
            c.init_velocity_std,
        );
        let r = Rzyx(eta0[3], eta0[4], eta0[5]);
        let v_ned = r * Vector3::new(nu0[0], nu0[1], nu0[2]);
        let b_var = self.gyro_bias_var;
        for i in 0..3 {
            self.pos[i] = Kf::new(
                Vector4::new(
                    eta0[i] + sp * n(&mut rng),
                    v_ned[i] + sv * n(&mut rng),
                    0.0,
                    0.0,
                ),
                // the horizontal axes' fourth state is the AHRS's heading bias (rad)
                Vector4::new(
                    sp * sp,
                    sv * sv,
                    INIT_ACCEL_STD.powi(2),
                    if i < 2 {
                        self.att_bias_var[2].max(1e-8)
                    } else {
                        1e-8
                    },
                ),
            );
            // the channel tracks the AHRS's angle Θ + b_AHRS: its start, drawn about the true
            // Θ, is off by the AHRS's per-run bias too (σ_b² added), else a bias beyond the
            // gate (the BlueROV2 Heavy's 0.1 rad heading bias against σ 0.01 rad) rejects the
            // first five samples and isolates the AHRS at once
            self.att[i] = Kf2::new(
                v2(eta0[3 + i] + sa * n(&mut rng), 0.0),
                v2(sa * sa + self.att_bias_var[i], b_var),
            );
            self.rate[i] = Kf1 {
                x: nu0[3 + i] + sv * 0.1 * n(&mut rng),
                p: (sv * 0.1).powi(2),
            };
        }
        for h in self.health.iter_mut() {
            *h = SensorHealth::new(h.present, 1.0 / h.period);
        }
        self.hist_next = 0;
        self.hist_len = 0;
        self.sums = [Sums::default(); 3];
        self.started = false;
        self.fit.reset();
    }

    /// Per-sensor health records.
    pub fn health(&self) -> &[SensorHealth; N_SENSORS] {
        &self.health
    }

    /// The model-error fit (the thrust scale and the current it estimates).
    pub fn model_error(&self) -> &ModelErrorFit {
        &self.fit
    }

    #[inline]
    fn theta(&self) -> Vector3<f64> {
        Vector3::new(self.att[0].x[0], self.att[1].x[0], self.att[2].x[0])
    }

    /// The AHRS's heading bias as the two horizontal channels estimate it (rad), and its
    /// variance: the two channels' estimates of the same constant combined by their inverse
    /// variances, x = (x_N P_E + x_E P_N) / (P_N + P_E), P = P_N P_E / (P_N + P_E).
    #[inline]
    pub fn heading_bias(&self) -> (f64, f64) {
        let (xn, pn) = (self.pos[0].x[3], self.pos[0].p[(3, 3)]);
        let (xe, pe) = (self.pos[1].x[3], self.pos[1].p[(3, 3)]);
        let s = pn + pe;
        if s > 0.0 {
            ((xn * pe + xe * pn) / s, pn * pe / s)
        } else {
            (0.5 * (xn + xe), 0.0)
        }
    }

    /// Θ̂ with the estimated AHRS heading bias taken out: the vehicle's attitude, where
    /// [`Self::theta`] is the AHRS's (Θ + b_AHRS).
    #[inline]
    fn theta_true(&self) -> Vector3<f64> {
        let mut th = self.theta();
        th[2] = ssa(th[2] - self.heading_bias().0);
        th
    }

    /// sin/cos of Θ̂ (computed again only when Θ̂ changed since the last call).
    #[inline]
    fn trig_of(&mut self, th: &Vector3<f64>) -> Trig {
        cached_trig(&mut self.trig, th)
    }

    /// [`Self::trig_of`] for the AHRS's attitude (its own cache).
    #[inline]
    fn trig_ahrs_of(&mut self, th: &Vector3<f64>) -> Trig {
        cached_trig(&mut self.trig_ahrs, th)
    }

    /// Propagate the translation and rate channels over one control interval with the wrench
    /// `tau` believed delivered (the attitude follows in [`Self::predict_attitude`]).
    fn predict(&mut self, tau: &SVector<f64, N>) {
        let dt = self.dt;
        // the true attitude: the model's body velocity and its acceleration's rotation to NED
        // need R(Θ), not R(Θ + b_AHRS)
        let th = self.theta_true();
        let tr = self.trig_of(&th);
        let r = tr.rzyx();
        let v_ned = Vector3::new(self.pos[0].x[1], self.pos[1].x[1], self.pos[2].x[1]);
        let v_b = r.transpose() * v_ned;
        let w = Vector3::new(self.rate[0].x, self.rate[1].x, self.rate[2].x);
        let mut thrust = Vector3::zeros();
        let nu_dot = match self.cfg.prediction {
            Prediction::Model => {
                let mut eta = SVector::<f64, N>::zeros();
                let mut nu = SVector::<f64, N>::zeros();
                for i in 0..3 {
                    eta[i] = self.pos[i].x[0];
                    eta[3 + i] = th[i];
                    nu[i] = v_b[i];
                    nu[3 + i] = w[i];
                }
                // the water current the fit estimates, in the body frame
                let nu_c_of = |vc: &Vector3<f64>| {
                    let vb = r.transpose() * vc;
                    let mut nu_c = SVector::<f64, N>::zeros();
                    for i in 0..3 {
                        nu_c[i] = vb[i];
                    }
                    nu_c
                };
                let vc = self.fit.current();
                // (Θ̂'s sin/cos from the rotation above)
                let a = self.nominal.nu_dot_trig(&eta, &nu, tau, &nu_c_of(&vc), &tr);
                if !a.iter().all(|x| x.is_finite()) {
                    SVector::zeros()
                } else {
                    if self.fit.on() {
                        let ga = self.nominal.mass_inv() * tau;
                        thrust = self
                            .fit
                            .thrust_correction(&(r * Vector3::new(ga[0], ga[1], ga[2])));
                        if self.fit.jacobian_due() {
                            // A = ∂a_m/∂v_c by forward differences (the ω × v term cancels)
                            let mut jac = Matrix3::zeros();
                            for k in 0..3 {
                                let mut v = vc;
                                v[k] += JACOBIAN_STEP;
                                let ak =
                                    self.nominal.nu_dot_trig(&eta, &nu, tau, &nu_c_of(&v), &tr);
                                let d = Vector3::new(ak[0] - a[0], ak[1] - a[1], ak[2] - a[2]);
                                jac.set_column(k, &(r * d / JACOBIAN_STEP));
                            }
                            if jac.iter().all(|x| x.is_finite()) {
                                self.fit.set_jacobian(&jac);
                            }
                        }
                    }
                    a
                }
            }
            Prediction::Kinematic => SVector::zeros(),
        };
        // plus the thrust scale's correction s g of the model-error fit
        let a_ned = r * (Vector3::new(nu_dot[0], nu_dot[1], nu_dot[2]) + w.cross(&v_b)) + thrust;
        // the vertical DVL bias: first-order Gauss–Markov, time constant DVL_BIAS_TIME, its
        // variance that of the AHRS's roll/pitch bias seen through the rotation
        // (Σ_k S_Dk² σ²_bias,k, S = [v]×); the horizontal axes' fourth state is the AHRS's
        // heading bias, a constant walking with the AHRS's bias walk (see [`Self::dvl_row`])
        let phi = 1.0 - dt / DVL_BIAS_TIME;
        // the acceleration state decays (first-order Gauss–Markov, ACCEL_TIME): without
        // velocity aiding the prediction falls back on the model instead of a drifting a
        let psi = 1.0 - dt / ACCEL_TIME;
        #[rustfmt::skip]
        let mut f = Matrix4::new(
            1.0, dt,  0.5 * dt * dt, 0.0,
            0.0, 1.0, dt,            0.0,
            0.0, 0.0, psi,           0.0,
            0.0, 0.0, 0.0,           1.0,
        );
        for i in 0..3 {
            let mut q = self.pos_q;
            if i < 2 {
                f[(3, 3)] = 1.0;
                q[(3, 3)] = self.ahrs_walk_q;
            } else {
                // S_D = [−v_E, v_N, 0]
                let var_b = v_ned[1] * v_ned[1] * self.att_bias_var[0]
                    + v_ned[0] * v_ned[0] * self.att_bias_var[1];
                f[(3, 3)] = phi;
                q[(3, 3)] = 2.0 * var_b * dt / DVL_BIAS_TIME;
            }
            let u = Vector4::new(0.5 * a_ned[i] * dt * dt, a_ned[i] * dt, 0.0, 0.0);
            self.pos[i].predict(&f, &u, &q);
            self.last_fq[i] = (f, q);
            self.rate[i].predict(nu_dot[3 + i] * dt, self.rate_q);
        }
        self.w_prev = w;
    }

    /// Propagate the attitude channels over the interval, after this interval's gyro sample is
    /// fused: Θ̇ = T(Θ̂) ω (Fossen Eq. 2.41) integrated by the trapezoidal rule,
    /// Θ⁺ = Θ + T(Θ̂) ½(ω̂_k + ω̂_{k+1}) dt, with ω̂_k the rate the interval started from and
    /// ω̂_{k+1} the rate channel's now. The forward-Euler step Θ + T ω̂_k dt leaves a local error
    /// ½ T ω̇ dt² whose sum is a lag of half a step's rotation, ½ dt |ω| (5e-4 rad at 0.1 rad/s
    /// and dt = 0.01 s): three σ of a 0.00017 rad AHRS, which the CUSUM then reads as a fault.
    /// The trapezoid's local error is T ω̈ dt³ / 12 (Hairer, Nørsett & Wanner 1993, §II.7).
    ///
    /// A gyro slower than the loop leaves steps whose ω̂ is the nominal model's bridge; its
    /// error (a 30 % model error during a manoeuvre: ~1e-3 rad/s per step) would be integrated
    /// into Θ̂ and read by the AHRS as a gyro bias. So with gyros the attitude integrates their
    /// samples only: between two samples it holds ω̂ of the last one, and the next one (time
    /// t, span Δ = t − t_a since the last, ω̂_a then) adds the trapezoid's remainder,
    /// ω_step = ω̂_a + ½ (ω̂ − ω̂_a) Δ / dt; a gyro silent or excluded for longer than its period
    /// falls back on the per-step trapezoid of the rate channel. `gyro_fused`: this
    /// interval's gyro sample was fused.
    fn predict_attitude(&mut self, t: f64, gyro_fused: bool) {
        let dt = self.dt;
        let th = self.theta();
        let tr = self.trig_of(&th);
        let w_now = Vector3::new(self.rate[0].x, self.rate[1].x, self.rate[2].x);
        let w = if self.gyro_period > 0.0 && gyro_fused {
            let span = (t - self.t_anchor).max(dt);
            let w = self.w_anchor + (w_now - self.w_anchor) * (0.5 * span / dt);
            self.w_anchor = w_now;
            self.t_anchor = t;
            w
        } else if self.gyro_period > 0.0 && t - self.t_anchor < self.gyro_period + 0.5 * dt {
            self.w_anchor
        } else {
            self.w_anchor = w_now;
            self.t_anchor = t;
            0.5 * (self.w_prev + w_now)
        };
        // the bias enters the angle through T's diagonal
        let (sp, cp) = (tr.sphi, tr.cphi);
        let (st, ct) = (tr.sth, tr.cth);
        let ct = if ct.abs() < 1e-3 {
            1e-3f64.copysign(ct)
        } else {
            ct
        };
        let tt = st / ct;
        let theta_dot = Vector3::new(
            w[0] + sp * tt * w[1] + cp * tt * w[2],
            cp * w[1] - sp * w[2],
            sp / ct * w[1] + cp / ct * w[2],
        );
        let t_diag = [1.0, cp, cp / ct];
        // with gyros the angle integrates their noise; without, the model's rate error; and
        // the AHRS's bias walks (the angle the channel tracks is the AHRS's, Θ + b_AHRS)
        let angle_q = if self.gyro_var > 0.0 {
            self.gyro_angle_q
        } else {
            self.rate_q * dt * dt
        } + self.ahrs_walk_q;
        // The channel integrates T(Θ̂) ω with Θ̂ ≈ Θ + b_AHRS, the AHRS's angle, whose true rate
        // is T(Θ) ω: a rate error e = ∂(T ω)/∂Θ · b_AHRS that the filter cannot see (T does
        // not depend on ψ, so only the roll and pitch biases enter). With a = cφ q − sφ r,
        // b = sφ q + cφ r: ∂/∂φ = [tθ a, −b, a/cθ], ∂/∂θ = [b/cθ², 0, b sθ/cθ²], and
        // e_j² = σ_rp² (∂_φ_j² + ∂_θ_j²). A constant e drifts the angle by e τ over the
        // filter's time constant τ = √(R_c/Q_c) (R_c = R T_AHRS, Q_c = q/dt, the white-noise
        // equivalents); the filter's own σ, √(Q_c R_c), covers that drift when
        // Q_c ≥ e^{4/3} R_c^{1/3}: the floor of the angle's process noise.
        let a = cp * w[1] - sp * w[2];
        let b = sp * w[1] + cp * w[2];
        let d_phi = [tt * a, -b, a / ct];
        let d_theta = [b / (ct * ct), 0.0, b * st / (ct * ct)];
        for j in 0..3 {
            let e2 = self.att_bias_var[0] * (d_phi[j] * d_phi[j] + d_theta[j] * d_theta[j]);
            let q_floor = if e2 > 0.0 {
                dt * e2.powf(2.0 / 3.0) * self.ahrs_r_c[j].cbrt()
            } else {
                0.0
            };
            let qa = Matrix2::new(angle_q.max(q_floor), 0.0, 0.0, self.gyro_bias_q);
            let fa = Matrix2::new(1.0, -dt * t_diag[j], 0.0, 1.0);
            // the rate channel already holds ω − b̂: the angle moves by T ω̂ dt
            let u = v2(theta_dot[j] * dt, 0.0);
            let x_before = self.att[j].x;
            self.att[j].predict(&fa, &u, &qa);
            // F's bias column models the covariance only; the mean uses ω̂
            self.att[j].x = x_before + u;
        }
        self.att[2].x[0] = ssa(self.att[2].x[0]);
    }

    /// The DVL's measurement row of NED axis `i` and the variance (m²/s²) of the part of its
    /// attitude-bias error the row does not model, for the measured NED velocity `z`
    /// (= R(Θ̂) v_DVL, Θ̂ the AHRS's attitude) and S = [z]×.
    ///
    /// An attitude error δθ (NED rotation vector) rotates the velocity: z = v − S δθ to first
    /// order (Farrell 2008, §11.2; Groves 2013, Eq. 14.49 for a DVL's misalignment). The
    /// AHRS's heading bias δψ is a rotation about the D axis, so z_N = v_N − z_E δψ and
    /// z_E = v_E + z_N δψ: a constant (it walks with the AHRS's bias walk) seen through a
    /// known regressor. The horizontal channels hold it as their fourth state,
    /// h = [0, 1, 0, −z_E] and [0, 1, 0, z_N], and the USBL's fixes observe it from the
    /// drift of the integrated DVL velocity. The roll/pitch biases' part (through S_N3 = −v_D,
    /// S_E3 = v_D; 4e-4 m/s for 0.5° at 0.05 m/s) is added to the noise; the vertical axis
    /// keeps its velocity bias state (h = [0, 1, 0, 1]).
    #[inline]
    fn dvl_row(&self, i: usize, z: &Vector3<f64>, sk: &Matrix3<f64>) -> (Vector4<f64>, f64) {
        match i {
            0 => (
                Vector4::new(0.0, 1.0, 0.0, -z[1]),
                sk[(0, 1)] * sk[(0, 1)] * self.att_bias_var[1],
            ),
            1 => (
                Vector4::new(0.0, 1.0, 0.0, z[0]),
                sk[(1, 0)] * sk[(1, 0)] * self.att_bias_var[0],
            ),
            _ => (H_VELOCITY, 0.0),
        }
    }

    /// A DVL sample of time t_f = t − L (its latency rounded up to the control grid) on NED
    /// axis `i`: `h` its row at t_f, `y_past` the measured velocity less v̂(t_f) moved by
    /// every correction since (as the delayed fixes), `r` its noise. The sample measures the
    /// current state through h_L = F_Lᵀ⁻¹ h, F_L = F^n over the lag's n intervals, and its
    /// lag's process noise Q_L = Σ_{j<n} F^j Q F^jᵀ is that of the last interval's F, Q
    /// (fixed over a lag of a few intervals). Fused exactly, through Cov(x, z) = (P − Q_L) h_L
    /// ([`super::kalman::Kf::delayed_covariance`]); where a fix fused during the lag makes
    /// P − Q_L indefinite, Q_L's share h_Lᵀ Q_L h_L is added to the noise instead (the delayed
    /// fixes' conservative form). Returns the row, the innovation and the covariance (None: the
    /// conservative form, fused by the Joseph update with noise r + h_Lᵀ Q_L h_L).
    fn delayed_dvl_row(
        &self,
        i: usize,
        lag: f64,
        h: &Vector4<f64>,
        y_past: f64,
        r: f64,
    ) -> (Vector4<f64>, Innovation, Option<Vector4<f64>>) {
        let n = ((lag / self.dt).round() as usize).max(1);
        let (f, q) = &self.last_fq[i];
        let (mut fl, mut ql) = (Matrix4::identity(), Matrix4::zeros());
        for _ in 0..n {
            fl = f * fl;
            ql = f * ql * f.transpose() + q;
        }
        let hl = match fl.transpose().try_inverse() {
            Some(m) => m * h,
            None => *h,
        };
        // the bias state is constant over the lag's handful of intervals: its share of the
        // innovation is today's
        let y = y_past - h[3] * self.pos[i].x[3];
        match self.pos[i].delayed_covariance(&hl, r, &ql) {
            Some((s, c)) => (hl, Innovation { y, s }, Some(c)),
            None => {
                let s = (self.pos[i].p * hl).dot(&hl) + r + hl.dot(&(ql * hl));
                (hl, Innovation { y, s }, None)
            }
        }
    }

    /// Gate, CUSUM and fault logic of one sensor's measurement vector (innovations `inn`,
    /// `k` of them, raw `value` for the frozen test); whether to fuse it.
    fn judge(&mut self, id: SensorId, t: f64, inn: &[Innovation], value: &[f64]) -> bool {
        let k = inn.len();
        let noisy = self.noisy[id.index()];
        let gate = self.gate[k.min(3)];
        let c = &self.cfg;
        let h = &mut self.health[id.index()];
        h.last_sample = t;
        let nis: f64 = inn.iter().map(|i| i.nis()).sum();
        let inside = nis <= gate;
        h.nis_sum += nis;
        h.nis_count += 1;
        h.dim = k;
        // frozen: the same bits again
        let same = value
            .iter()
            .zip(h.last_value.iter())
            .all(|(a, b)| a.to_bits() == b.to_bits());
        h.repeats = if same { h.repeats + 1 } else { 0 };
        for (i, v) in value.iter().enumerate() {
            h.last_value[i] = *v;
        }
        // a quantised depth repeats by nature at low speed: it needs a longer run of repeats
        let needed = if id == SensorId::Depth {
            FROZEN_DEPTH_SAMPLES
        } else {
            FROZEN_SAMPLES
        };
        // a noiseless sensor repeats by nature: only a noisy one can be seen to freeze
        let frozen = noisy && h.repeats + 1 >= needed;
        let mut alarm = false;
        for (i, n) in inn.iter().enumerate() {
            let z = n.normalised().clamp(-CUSUM_CLAMP, CUSUM_CLAMP);
            h.cusum_pos[i] = (h.cusum_pos[i] + z - c.cusum_drift).max(0.0);
            h.cusum_neg[i] = (h.cusum_neg[i] - z - c.cusum_drift).max(0.0);
            alarm |= h.cusum_pos[i] > c.cusum_threshold || h.cusum_neg[i] > c.cusum_threshold;
        }
        h.rejections = if inside { 0 } else { h.rejections + 1 };
        let bad = alarm || frozen || h.rejections >= REJECTIONS_TO_ISOLATE;
        let fuse = if h.isolated {
            let calm = inside
                && !frozen
                && h.cusum_pos[..k]
                    .iter()
                    .chain(h.cusum_neg[..k].iter())
                    .all(|g| *g < 0.5 * c.cusum_threshold);
            if !calm {
                h.consistent_since = t;
            } else if t - h.consistent_since >= c.readmit_after {
                h.isolated = false;
                h.cusum_pos = [0.0; 3];
                h.cusum_neg = [0.0; 3];
            }
            // the CUSUM of an isolated sensor restarts so that it can calm down
            if alarm {
                h.cusum_pos = [0.0; 3];
                h.cusum_neg = [0.0; 3];
            }
            false
        } else if bad {
            h.isolated = true;
            h.isolations += 1;
            if h.first_isolation.is_nan() {
                h.first_isolation = t;
            }
            h.consistent_since = t;
            h.cusum_pos = [0.0; 3];
            h.cusum_neg = [0.0; 3];
            false
        } else {
            inside
        };
        h.fused += h.alpha * (f64::from(u8::from(fuse)) - h.fused);
        fuse
    }

    /// p̂ at time `t` (the nearest interval) with every correction made since applied to it,
    /// or None for a fix of the current interval.
    fn past(&self, t: f64, now: f64) -> Option<(f64, Vector3<f64>)> {
        self.past_state(t, now).map(|(l, p, _)| (l, p))
    }

    /// p̂ and v̂ at time `t` (the nearest interval) with every correction made since carried
    /// back to it, and the lag; None for a sample of the current interval.
    fn past_state(&self, t: f64, now: f64) -> Option<(f64, Vector3<f64>, Vector3<f64>)> {
        let back = ((now - t) / self.dt).round();
        if back <= 0.0 || self.hist_len == 0 {
            return None;
        }
        let back = (back as usize).min(self.hist_len);
        let cap = self.history.len();
        // the newest entry (the last interval's) is one before `hist_next`
        let idx = (self.hist_next + cap - back) % cap;
        let h = &self.history[idx];
        // the corrections made after t_fix, carried back to t_fix through the motion:
        // δp(t_fix) = Σ δp_c − δv_c (t_c − t_fix) + ½ δa_c (t_c − t_fix)²
        // δv(t_fix) = Σ δv_c − δa_c (t_c − t_fix)
        let mut p = Vector3::from(h.p);
        let mut v = Vector3::from(h.v);
        for i in 0..3 {
            let now_sums = self.sums[i].add(&(self.pos[i].x - self.predicted[i]), now);
            let d = now_sums.minus(&h.sums[i]);
            let tf = h.t;
            p[i] += d.p - (d.vt - tf * d.v) + 0.5 * (d.att - 2.0 * tf * d.at + tf * tf * d.a);
            v[i] += d.v - (d.at - tf * d.a);
        }
        Some((now - h.t, p, v))
    }

    /// The measurement row and innovation of a fix `z` of NED axis `i` (noise variance `r`)
    /// taken `past` = (lag L, p̂ then as the current estimate has it). A delayed fix is a
    /// measurement of the current state through the model run back over the lag,
    /// h = [1, −L, L²/2, 0], with the process noise of the lag added to its variance; its
    /// innovation is taken against the past estimate moved by every later correction, which
    /// also holds the known inputs over the lag.
    fn fix_row(
        &self,
        i: usize,
        past: &Option<(f64, Vector3<f64>)>,
        z: f64,
        r: f64,
    ) -> (Vector4<f64>, Innovation, f64) {
        match past {
            None => (
                H_POSITION,
                self.pos[i].innovation(&H_POSITION, z, r, false),
                r,
            ),
            Some((lag, p)) => {
                let l = *lag;
                let h = Vector4::new(1.0, -l, 0.5 * l * l, 0.0);
                let (jerk, accel) = self.cfg.process_noise();
                let (qj, qa) = (jerk * jerk, accel * accel);
                let r_eff = r + qj * l.powi(5) / 20.0 + qa * l.powi(3) / 3.0;
                let s = (self.pos[i].p * h).dot(&h) + r_eff;
                (h, Innovation { y: z - p[i], s }, r_eff)
            }
        }
    }

    /// Fuse a position fix of the first `k` NED axes taken at `t_fix` (delayed if earlier).
    fn fuse_position(&mut self, id: SensorId, now: f64, t_fix: f64, z: &[f64], std: &[f64]) {
        let past = self.past(t_fix, now);
        let mut rows = [(H_POSITION, Innovation { y: 0.0, s: 1.0 }, 0.0); 3];
        let mut inn = [Innovation { y: 0.0, s: 1.0 }; 3];
        let k = z.len();
        for i in 0..k {
            rows[i] = self.fix_row(i, &past, z[i], (std[i] * std[i]).max(R_FLOOR));
            inn[i] = rows[i].1;
        }
        if self.judge(id, now, &inn[..k], z) {
            for (i, (h, inn, r)) in rows.iter().enumerate().take(k) {
                self.pos[i].update(h, inn, *r);
            }
        }
    }

    /// One control interval: predict, fuse what arrived, write the estimate.
    pub fn update(
        &mut self,
        t: f64,
        m: &Measurements<N>,
        tau: &SVector<f64, N>,
        out: &mut NavEstimate<N>,
    ) {
        let started = self.started;
        if started {
            self.predict(tau);
        }
        self.started = true;
        self.predicted = [self.pos[0].x, self.pos[1].x, self.pos[2].x];
        let mut gyro_fused = false;
        if let Some(g) = m.gyro {
            let mut inn = [Innovation { y: 0.0, s: 1.0 }; 3];
            for (j, inn) in inn.iter_mut().enumerate() {
                let r = self.gyro_var.max(R_FLOOR) + self.att[j].p[(1, 1)];
                *inn = self.rate[j].innovation(g.value[j] - self.att[j].x[1], r);
            }
            if self.judge(SensorId::Gyro, t, &inn, g.value.as_slice()) {
                for (j, inn) in inn.iter().enumerate() {
                    self.rate[j].update(inn);
                }
                gyro_fused = true;
            }
        }
        if started {
            self.predict_attitude(t, gyro_fused);
        } else {
            self.w_anchor = Vector3::new(self.rate[0].x, self.rate[1].x, self.rate[2].x);
            self.t_anchor = t;
        }
        if let Some(a) = m.ahrs {
            let mut inn = [Innovation { y: 0.0, s: 1.0 }; 3];
            for (j, inn) in inn.iter_mut().enumerate() {
                let r = (a.std[j] * a.std[j]).max(R_FLOOR);
                *inn = self.att[j].innovation(&H_FIRST, a.value[j], r, true);
            }
            if self.judge(SensorId::Ahrs, t, &inn, a.value.as_slice()) {
                for (j, inn) in inn.iter().enumerate() {
                    self.att[j].update(&H_FIRST, inn, (a.std[j] * a.std[j]).max(R_FLOOR));
                }
                self.att[2].x[0] = ssa(self.att[2].x[0]);
            }
        }
        if let Some(d) = m.dvl {
            // rotated by the AHRS's attitude, whose heading bias the horizontal channels hold
            let th = self.theta();
            let r = self.trig_ahrs_of(&th).rzyx();
            let v_ned = r * d.value;
            // an attitude error δθ rotates the measured velocity by δv = −[v]× δθ: per NED
            // axis, Σ_k S_ik² P_θk with S = [v_ned]× (the AHRS's per-run bias is the b state)
            let var = Vector3::from_fn(|k, _| self.att[k].p[(0, 0)]);
            let sk = crate::kinematics::skew(&v_ned);
            let mut inn = [Innovation { y: 0.0, s: 1.0 }; 3];
            let mut rv = [0.0; 3];
            let mut hv = [H_VELOCITY; 3];
            let mut cov: [Option<Vector4<f64>>; 3] = [None; 3];
            let past = self.past_state(d.t, t);
            for i in 0..3 {
                let extra: f64 = (0..3).map(|k| sk[(i, k)] * sk[(i, k)] * var[k]).sum();
                let (h, unmodelled) = self.dvl_row(i, &v_ned, &sk);
                rv[i] = (d.std[i] * d.std[i]).max(R_FLOOR) + extra + unmodelled;
                (hv[i], inn[i], cov[i]) = match &past {
                    None => (h, self.pos[i].innovation(&h, v_ned[i], rv[i], false), None),
                    Some((l, _, vp)) => self.delayed_dvl_row(i, *l, &h, v_ned[i] - vp[i], rv[i]),
                };
            }
            if self.judge(SensorId::Dvl, t, &inn, d.value.as_slice()) {
                for i in 0..3 {
                    match &cov[i] {
                        Some(c) => self.pos[i].update_with_covariance(c, &inn[i]),
                        None => self.pos[i].update(&hv[i], &inn[i], rv[i]),
                    }
                }
            }
        }
        if let Some(d) = m.depth {
            let r = (d.std[0] * d.std[0]).max(R_FLOOR);
            let z = [d.value[0]];
            let past = self.past(d.t, t);
            let (h, inn, r) = self.fix_row(2, &past, d.value[0], r);
            if self.judge(SensorId::Depth, t, &[inn], &z) {
                self.pos[2].update(&h, &inn, r);
            }
        }
        if let Some(u) = m.usbl {
            self.fuse_position(SensorId::Usbl, t, u.t, u.value.as_slice(), u.std.as_slice());
        }
        if let Some(g) = m.gnss {
            self.fuse_position(SensorId::Gnss, t, g.t, g.value.as_slice(), g.std.as_slice());
        }
        // history of p̂ for the delayed fixes
        let cap = self.history.len();
        for i in 0..3 {
            self.sums[i] = self.sums[i].add(&(self.pos[i].x - self.predicted[i]), t);
        }
        self.history[self.hist_next] = Past {
            t,
            p: [self.pos[0].x[0], self.pos[1].x[0], self.pos[2].x[0]],
            v: [self.pos[0].x[1], self.pos[1].x[1], self.pos[2].x[1]],
            sums: self.sums,
        };
        self.hist_next = (self.hist_next + 1) % cap;
        self.hist_len = (self.hist_len + 1).min(cap);
        // the model-error fit on the updated acceleration state, while the DVL aids the
        // velocity (dead-reckoning, the acceleration state is the model's own and the fit
        // would learn it back); its shift keeps the total predicted acceleration, so it is
        // not a measurement's correction (not in the sums)
        if started
            && self.fit.on()
            && self.health[SensorId::Dvl as usize].value(t, self.cfg.silence) > 0.0
        {
            let a = Vector3::new(self.pos[0].x[2], self.pos[1].x[2], self.pos[2].x[2]);
            let shift = self.fit.update(&a);
            for i in 0..3 {
                self.pos[i].x[2] += shift[i];
            }
        }
        let pv = |x: &Vector4<f64>| [x[0], x[1]];
        self.output.step(
            !started,
            &self.predicted.map(|x| pv(&x)),
            &[pv(&self.pos[0].x), pv(&self.pos[1].x), pv(&self.pos[2].x)],
        );
        let th = self.theta_true();
        let r = self.trig_of(&th).rzyx();
        self.write(t, &th, &r, out);
    }

    /// Write the estimate (Θ̂ and R(Θ̂) given).
    fn write(&self, t: f64, th: &Vector3<f64>, r: &Matrix3<f64>, out: &mut NavEstimate<N>) {
        let o = [self.output.get(0), self.output.get(1), self.output.get(2)];
        let v_ned = Vector3::new(o[0][1], o[1][1], o[2][1]);
        let v_b = r.transpose() * v_ned;
        let var_ned = Vector3::new(
            self.pos[0].p[(1, 1)],
            self.pos[1].p[(1, 1)],
            self.pos[2].p[(1, 1)],
        );
        let v_filter =
            r.transpose() * Vector3::new(self.pos[0].x[1], self.pos[1].x[1], self.pos[2].x[1]);
        for i in 0..3 {
            out.eta_filter[i] = self.pos[i].x[0];
            out.eta_filter[3 + i] = th[i];
            out.nu_filter[i] = v_filter[i];
            out.nu_filter[3 + i] = self.rate[i].x;
            out.eta[i] = o[i][0];
            out.eta[3 + i] = th[i];
            out.nu[i] = v_b[i];
            out.nu[3 + i] = self.rate[i].x;
            out.eta_std[i] = self.pos[i].p[(0, 0)].sqrt();
            out.eta_std[3 + i] = self.att[i].p[(0, 0)].sqrt();
            if i == 2 {
                out.eta_std[5] = (self.att[2].p[(0, 0)] + self.heading_bias().1).sqrt();
            }
            // diag(Rᵀ diag(var) R)
            let mut s = 0.0;
            for k in 0..3 {
                s += r[(k, i)] * r[(k, i)] * var_ned[k];
            }
            out.nu_std[i] = s.sqrt();
            out.nu_std[3 + i] = self.rate[i].p.sqrt();
        }
        for (i, h) in self.health.iter().enumerate() {
            out.health[i] = h.value(t, self.cfg.silence);
        }
        if self.fit.on() {
            out.thrust_scale = self.fit.scale();
            out.current = self.fit.current();
        }
    }
}

/// sin/cos of the angles `th` from `cache`, computed again only when `th` changed (to the bit)
/// since the cache was filled.
#[inline]
fn cached_trig(cache: &mut ([u64; 3], Trig), th: &Vector3<f64>) -> Trig {
    let bits = [th[0].to_bits(), th[1].to_bits(), th[2].to_bits()];
    if bits != cache.0 {
        *cache = (bits, Trig::of_angles(th[0], th[1], th[2]));
    }
    cache.1
}
