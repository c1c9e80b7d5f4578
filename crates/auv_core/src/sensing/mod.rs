//! Sensing: what the vehicle measures of its true state, stage one of the control interval.
//!
//! - [`SensingConfig::Perfect`] (the paper's): the loop reads the true ν and the true η, plus the
//!   scenario's white noise on η (`eta_noise_std`) if any.
//! - [`SensingConfig::Kit`]: a navigation kit ([`SensorKitConfig`]): AHRS, rate gyros, DVL,
//!   depth sensor, USBL and GNSS, each with its own rate and latency on the control clock
//!   ([`clock::SampleClock`]), noise and biases ([`sensors`]), and the scenario's sensor faults
//!   ([`faults`]). Its samples go to the navigation filter ([`crate::navigation`]).
//!
//! The stage writes [`Measurements`]; it is the only stage besides the actuators and the
//! integrator that reads the plant's state.

pub mod clock;
pub mod faults;
pub mod sensors;

pub use clock::{Sample, SampleClock};
pub use faults::{SensorFault, SensorFaultKind, SensorId, N_SENSORS};
pub use sensors::{AhrsConfig, DepthConfig, DvlConfig, GnssConfig, GyroConfig, UsblConfig};

use crate::error::{AuvError, Result};
use crate::navigation::NavigationConfig;
use crate::plant::PlantState;
use nalgebra::{SVector, Vector1, Vector2, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use sensors::{n3, walk};
use serde::{Deserialize, Serialize};

fn default_seafloor() -> f64 {
    20.0
}

/// A navigation kit: each sensor absent (`None`, or rate 0) or present with its figures.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorKitConfig {
    /// The kit's name (for reports).
    #[serde(default)]
    pub name: String,
    /// Where its figures come from (docs/sensors.md).
    #[serde(default)]
    pub source: String,
    #[serde(default)]
    pub ahrs: Option<AhrsConfig>,
    #[serde(default)]
    pub gyro: Option<GyroConfig>,
    #[serde(default)]
    pub dvl: Option<DvlConfig>,
    #[serde(default)]
    pub depth: Option<DepthConfig>,
    #[serde(default)]
    pub usbl: Option<UsblConfig>,
    #[serde(default)]
    pub gnss: Option<GnssConfig>,
    /// NED depth of a flat seafloor (m): the DVL's altitude is seafloor_depth − z.
    #[serde(default = "default_seafloor")]
    pub seafloor_depth: f64,
    /// The navigation filter's settings.
    #[serde(default)]
    pub navigation: NavigationConfig,
}

/// How the loop senses the vehicle.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[allow(clippy::large_enum_variant)] // parsed once per scenario
pub enum SensingConfig {
    /// The true state (plus `eta_noise_std` on η): the paper's.
    #[default]
    Perfect,
    /// A navigation kit and its filter.
    Kit(SensorKitConfig),
}

impl SensingConfig {
    /// Whether a navigation kit is on.
    pub fn is_kit(&self) -> bool {
        matches!(self, SensingConfig::Kit(_))
    }
}

impl SensorKitConfig {
    fn present(rate: f64) -> bool {
        rate > 0.0
    }

    /// The period (s) of the kit's velocity aid: its DVL's, or without one its fastest
    /// position aid's (USBL, GNSS); None without any aid. The smoothing of the motion
    /// estimator and of the navigation output are set in these periods.
    pub fn velocity_aid_period(&self) -> Option<f64> {
        let dvl = self.dvl.as_ref().map_or(0.0, |d| d.rate);
        let rate = if dvl > 0.0 {
            dvl
        } else {
            let usbl = self.usbl.as_ref().map_or(0.0, |u| u.rate);
            let gnss = self.gnss.as_ref().map_or(0.0, |g| g.rate);
            usbl.max(gnss)
        };
        (rate > 0.0).then(|| 1.0 / rate)
    }

    /// The navigation output's time constant (s): `navigation.output_smoothing`, else, with
    /// the model-error fit on, [`crate::navigation::output::OUTPUT_SMOOTHING_PERIODS`] periods
    /// of the velocity aid (0 without one). Without the fit (`kinematic` prediction, or
    /// `model_error_time` 0) the corrections are systematic (the prediction misses the
    /// model's error), a lag would bias the output, and the default is 0.
    pub fn output_smoothing(&self) -> f64 {
        self.navigation.output_smoothing.unwrap_or_else(|| {
            if !self.navigation.fits_model_error() {
                return 0.0;
            }
            self.velocity_aid_period().map_or(0.0, |p| {
                crate::navigation::output::OUTPUT_SMOOTHING_PERIODS * p
            })
        })
    }

    /// Check every figure (named errors) and the rates and latencies against the control
    /// interval `dt` and the filter's delay horizon. Returns warnings (sentences) for settings
    /// that are legal but leave a sensor silent, e.g. a DVL whose altitude range never
    /// contains the vehicle's.
    pub fn validate(&self, dt: f64, depth_range: (f64, f64)) -> Result<Vec<String>> {
        self.navigation.validate()?;
        let h = self.navigation.delay_horizon;
        let mut warnings = Vec::new();
        if let Some(a) = &self.ahrs {
            a.validate("sensors.ahrs")?;
            if Self::present(a.rate) {
                SampleClock::<3>::new("sensors.ahrs", a.rate, a.latency, dt, h)?;
            }
        }
        if let Some(g) = &self.gyro {
            g.validate("sensors.gyro")?;
            if Self::present(g.rate) {
                SampleClock::<3>::new("sensors.gyro", g.rate, g.latency, dt, h)?;
            }
        }
        if let Some(d) = &self.dvl {
            d.validate("sensors.dvl")?;
            if Self::present(d.rate) {
                SampleClock::<3>::new("sensors.dvl", d.rate, d.latency, dt, h)?;
                if !self.seafloor_depth.is_finite() {
                    return Err(AuvError::invalid(
                        "sensors.seafloor_depth",
                        self.seafloor_depth,
                        "a finite NED depth of the seafloor (m)",
                    ));
                }
                // the altitudes the path spans: [seafloor - deepest, seafloor - shallowest]
                let (alt_lo, alt_hi) = (
                    self.seafloor_depth - depth_range.1,
                    self.seafloor_depth - depth_range.0,
                );
                if alt_hi < d.min_altitude || alt_lo > d.max_altitude {
                    warnings.push(format!(
                        "the DVL never has bottom lock: its altitude range is [{}, {}] m and \
                         the vehicle stays {:.2}-{:.2} m above the seafloor (sensors.seafloor_depth = {} m); \
                         the filter dead-reckons without it",
                        d.min_altitude, d.max_altitude, alt_lo, alt_hi, self.seafloor_depth
                    ));
                }
            }
        }
        if let Some(d) = &self.depth {
            d.validate("sensors.depth")?;
            if Self::present(d.rate) {
                SampleClock::<1>::new("sensors.depth", d.rate, d.latency, dt, h)?;
            }
        }
        if let Some(u) = &self.usbl {
            u.validate("sensors.usbl")?;
            if Self::present(u.rate) {
                SampleClock::<3>::new("sensors.usbl", u.rate, u.latency, dt, h)?;
            }
        }
        if let Some(g) = &self.gnss {
            g.validate("sensors.gnss")?;
            if Self::present(g.rate) {
                SampleClock::<2>::new("sensors.gnss", g.rate, g.latency, dt, h)?;
            }
        }
        Ok(warnings)
    }
}

/// What the sensors delivered this control interval (each `None` when nothing arrived).
#[derive(Clone, Copy, Debug, Default)]
pub struct Measurements<const N: usize> {
    /// Perfect sensing: η (with `eta_noise_std`) and ν.
    pub state: Option<(SVector<f64, N>, SVector<f64, N>)>,
    /// Roll, pitch, heading (rad).
    pub ahrs: Option<Sample<3>>,
    /// p, q, r (rad/s).
    pub gyro: Option<Sample<3>>,
    /// Body velocity over ground (m/s).
    pub dvl: Option<Sample<3>>,
    /// Depth (m).
    pub depth: Option<Sample<1>>,
    /// NED position (m).
    pub usbl: Option<Sample<3>>,
    /// North, east (m).
    pub gnss: Option<Sample<2>>,
}

/// One sensor of a kit at run time: its figures, clock, bias and faults.
#[derive(Clone, Debug)]
struct Channel<C, const D: usize> {
    cfg: C,
    clock: SampleClock<D>,
    bias: SVector<f64, D>,
    /// The last value output before a `frozen` fault.
    last: SVector<f64, D>,
}

/// The kit at run time.
#[derive(Clone, Debug)]
pub struct SensorKit {
    ahrs: Option<Channel<AhrsConfig, 3>>,
    gyro: Option<Channel<GyroConfig, 3>>,
    dvl: Option<Channel<DvlConfig, 3>>,
    depth: Option<Channel<DepthConfig, 1>>,
    usbl: Option<Channel<UsblConfig, 3>>,
    gnss: Option<Channel<GnssConfig, 2>>,
    seafloor_depth: f64,
    faults: Vec<SensorFault>,
    rng: ChaCha8Rng,
    seed: u64,
}

fn channel<C: Clone, const D: usize>(
    name: &str,
    cfg: &Option<C>,
    rate: impl Fn(&C) -> (f64, f64),
    dt: f64,
    horizon: f64,
) -> Result<Option<Channel<C, D>>> {
    match cfg {
        Some(c) if rate(c).0 > 0.0 => {
            let (r, l) = rate(c);
            Ok(Some(Channel {
                cfg: c.clone(),
                clock: SampleClock::new(name, r, l, dt, horizon)?,
                bias: SVector::zeros(),
                last: SVector::zeros(),
            }))
        }
        _ => Ok(None),
    }
}

/// The fault acting on `sensor` at `t`, if any (the first listed wins).
#[inline]
fn fault_of(faults: &[SensorFault], sensor: SensorId, t: f64) -> Option<&SensorFault> {
    faults.iter().find(|f| f.sensor == sensor && f.active(t))
}

/// Apply the active fault of `sensor` to a fresh sample: `None` drops it.
#[inline]
fn faulty<const D: usize>(
    faults: &[SensorFault],
    sensor: SensorId,
    t: f64,
    mut s: Sample<D>,
    last: &mut SVector<f64, D>,
    rng: &mut ChaCha8Rng,
) -> Option<Sample<D>> {
    let Some(fault) = fault_of(faults, sensor, t) else {
        *last = s.value;
        return Some(s);
    };
    match &fault.fault {
        SensorFaultKind::Dropout => None,
        SensorFaultKind::Frozen => {
            s.value = *last;
            Some(s)
        }
        SensorFaultKind::Bias {
            channel,
            value,
            drift,
        } => {
            s.value[*channel] += value + drift * (t - fault.onset);
            Some(s)
        }
        SensorFaultKind::Outliers { probability, std } => {
            if rng.random::<f64>() < *probability {
                for i in 0..D {
                    let n: f64 = StandardNormal.sample(rng);
                    s.value[i] += std * n;
                }
            }
            *last = s.value;
            Some(s)
        }
    }
}

#[inline]
fn wrap(a: f64) -> f64 {
    crate::guidance::ssa(a)
}

impl SensorKit {
    /// The kit of `c` for a loop of interval `dt`, with the scenario's sensor faults, drawing
    /// its noise and biases from the run's `seed`.
    pub fn new(c: &SensorKitConfig, faults: &[SensorFault], dt: f64, seed: u64) -> Result<Self> {
        let h = c.navigation.delay_horizon;
        for (i, f) in faults.iter().enumerate() {
            f.validate(&format!("sensor_faults[{i}]"))?;
        }
        let mut k = SensorKit {
            ahrs: channel("sensors.ahrs", &c.ahrs, |a| (a.rate, a.latency), dt, h)?,
            gyro: channel("sensors.gyro", &c.gyro, |a| (a.rate, a.latency), dt, h)?,
            dvl: channel("sensors.dvl", &c.dvl, |a| (a.rate, a.latency), dt, h)?,
            depth: channel("sensors.depth", &c.depth, |a| (a.rate, a.latency), dt, h)?,
            usbl: channel("sensors.usbl", &c.usbl, |a| (a.rate, a.latency), dt, h)?,
            gnss: channel("sensors.gnss", &c.gnss, |a| (a.rate, a.latency), dt, h)?,
            seafloor_depth: c.seafloor_depth,
            faults: faults.to_vec(),
            rng: crate::seeds::rng(seed, crate::seeds::SENSORS),
            seed,
        };
        k.reset(seed);
        Ok(k)
    }

    /// Back to t = 0 with fresh per-run biases drawn from `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.rng = crate::seeds::rng(seed, crate::seeds::SENSORS);
        let rng = &mut self.rng;
        if let Some(a) = self.ahrs.as_mut() {
            a.clock.reset();
            a.bias = a.cfg.draw_bias(rng);
        }
        if let Some(g) = self.gyro.as_mut() {
            g.clock.reset();
            g.bias = n3(rng) * g.cfg.bias;
        }
        if let Some(c) = self.dvl.as_mut() {
            c.clock.reset();
        }
        if let Some(c) = self.depth.as_mut() {
            c.clock.reset();
        }
        if let Some(c) = self.usbl.as_mut() {
            c.clock.reset();
        }
        if let Some(c) = self.gnss.as_mut() {
            c.clock.reset();
        }
    }

    /// Sample the true state `x` at control time `t` (6-DOF: η = [x, y, z, φ, θ, ψ]) and write
    /// what is delivered at `t` into `out`.
    pub fn sense<const N: usize>(&mut self, t: f64, x: &PlantState<N>, out: &mut Measurements<N>) {
        debug_assert!(N == 6, "sensor kits are for 6-DOF vehicles");
        let eta = &x.eta;
        let nu = &x.nu;
        let p = Vector3::new(eta[0], eta[1], eta[2]);
        let v = Vector3::new(nu[0], nu[1], nu[2]);
        let f = &self.faults;
        let rng = &mut self.rng;
        *out = Measurements::default();
        if let Some(a) = self.ahrs.as_mut() {
            if a.clock.due(t) {
                let h = a.clock.period();
                walk(&mut a.bias, a.cfg.bias_walk, h, rng);
                let std = a.cfg.std3();
                let n = n3(rng);
                let mut value =
                    Vector3::new(eta[3], eta[4], eta[5]) + a.bias + std.component_mul(&n);
                value[2] = wrap(value[2]);
                let s = Sample { t, value, std };
                if let Some(mut s) = faulty(f, SensorId::Ahrs, t, s, &mut a.last, rng) {
                    s.value[2] = wrap(s.value[2]);
                    a.clock.push(s);
                }
            }
            out.ahrs = a.clock.deliver(t);
        }
        if let Some(g) = self.gyro.as_mut() {
            if g.clock.due(t) {
                let h = g.clock.period();
                walk(&mut g.bias, g.cfg.bias_walk, h, rng);
                let std = Vector3::repeat(g.cfg.std);
                let value = Vector3::new(nu[3], nu[4], nu[5]) + g.bias + n3(rng) * g.cfg.std;
                let s = Sample { t, value, std };
                if let Some(s) = faulty(f, SensorId::Gyro, t, s, &mut g.last, rng) {
                    g.clock.push(s);
                }
            }
            out.gyro = g.clock.deliver(t);
        }
        if let Some(d) = self.dvl.as_mut() {
            if d.clock.due(t) {
                let speed = v.norm();
                let sd = d.cfg.std_at(speed);
                let n = n3(rng);
                let drop: f64 = rng.random();
                let altitude = self.seafloor_depth - p[2];
                if d.cfg.locks(altitude, speed) && drop >= d.cfg.dropout_probability {
                    let s = Sample {
                        t,
                        value: v + n * sd,
                        std: Vector3::repeat(sd),
                    };
                    if let Some(s) = faulty(f, SensorId::Dvl, t, s, &mut d.last, rng) {
                        d.clock.push(s);
                    }
                }
            }
            out.dvl = d.clock.deliver(t);
        }
        if let Some(d) = self.depth.as_mut() {
            if d.clock.due(t) {
                let n: f64 = StandardNormal.sample(rng);
                let s = Sample {
                    t,
                    value: Vector1::new(d.cfg.measure(p[2], n)),
                    std: Vector1::new(d.cfg.total_std()),
                };
                if let Some(s) = faulty(f, SensorId::Depth, t, s, &mut d.last, rng) {
                    d.clock.push(s);
                }
            }
            out.depth = d.clock.deliver(t);
        }
        if let Some(u) = self.usbl.as_mut() {
            if u.clock.due(t) {
                let tr = Vector3::from(u.cfg.transceiver);
                let sd = u.cfg.std_at((p - tr).norm());
                let mut value = p + n3(rng) * sd;
                let o: f64 = rng.random();
                if o < u.cfg.outlier_probability {
                    value += n3(rng) * u.cfg.outlier_std;
                }
                let s = Sample {
                    t,
                    value,
                    std: Vector3::repeat(sd),
                };
                if let Some(s) = faulty(f, SensorId::Usbl, t, s, &mut u.last, rng) {
                    u.clock.push(s);
                }
            }
            out.usbl = u.clock.deliver(t);
        }
        if let Some(g) = self.gnss.as_mut() {
            if g.clock.due(t) && p[2] <= g.cfg.max_depth {
                let n = n3(rng);
                let s = Sample {
                    t,
                    value: Vector2::new(p[0] + g.cfg.std * n[0], p[1] + g.cfg.std * n[1]),
                    std: Vector2::repeat(g.cfg.std),
                };
                if let Some(s) = faulty(f, SensorId::Gnss, t, s, &mut g.last, rng) {
                    g.clock.push(s);
                }
            }
            out.gnss = g.clock.deliver(t);
        }
    }
}

/// The sensing stage of the loop.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Sensing<const N: usize> {
    /// The true state, with white noise `eta_noise_std` on η (the paper's).
    Perfect {
        eta_noise_std: SVector<f64, N>,
        rng: ChaCha8Rng,
    },
    /// A navigation kit.
    Kit(Box<SensorKit>),
}

impl<const N: usize> Sensing<N> {
    /// Back to t = 0 with the random streams of `seed`: the η noise's (perfect sensing), or
    /// the kit's per-run biases and sample clocks.
    pub fn reset(&mut self, seed: u64) {
        match self {
            Sensing::Perfect { rng, .. } => *rng = crate::sim::noise_rng(seed),
            Sensing::Kit(k) => k.reset(seed),
        }
    }

    /// Measure the true state `x` at control time `t` into `out`.
    #[inline]
    pub fn sense(&mut self, t: f64, x: &PlantState<N>, out: &mut Measurements<N>) {
        match self {
            Sensing::Perfect { eta_noise_std, rng } => {
                let mut eta = x.eta;
                if eta_noise_std.iter().any(|s| *s > 0.0) {
                    for i in 0..N {
                        let n: f64 = StandardNormal.sample(rng);
                        eta[i] += eta_noise_std[i] * n;
                    }
                }
                out.state = Some((eta, x.nu));
            }
            Sensing::Kit(k) => k.sense(t, x, out),
        }
    }
}
