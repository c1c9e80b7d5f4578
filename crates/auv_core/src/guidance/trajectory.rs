//! Desired trajectories η_d(t): the paper's ellipse and figure eight (§5.1), the yaw references
//! of Eq. 29 and Eq. 30 (§5.2), a constant set-point, and a user's path, given as samples
//! (a C² cubic spline through them by default, or linear interpolation) or as waypoints (a C²
//! cubic spline at rest at both ends, timed by a speed profile or given times). A user's path
//! is held constant outside its time span. Positions in m (NED), angles in rad.

use super::is_angle;
use super::spline::{CubicSpline, EndCondition};
use crate::error::{check_finite, check_positive, AuvError, Result};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

// The paper's values (§5.1, Eq. 29–30), the defaults of the trajectories' fields.
fn ellipse_a() -> f64 {
    6.0
}
fn ellipse_b() -> f64 {
    3.0
}
fn eight_a() -> f64 {
    4.0
}
fn eight_b() -> f64 {
    2.0
}
fn ellipse_omega() -> f64 {
    0.15
}
fn eight_omega() -> f64 {
    0.1
}
fn yaw_rate() -> f64 {
    0.1
}
fn path_z_ratio() -> f64 {
    -0.2
}
fn yaw_exp_amplitude() -> f64 {
    0.75 * PI
}
fn yaw_two_step_a1() -> f64 {
    0.45 * PI
}
fn yaw_two_step_a2() -> f64 {
    0.3 * PI
}
fn yaw_two_step_t_switch() -> f64 {
    50.0
}

/// A desired trajectory (the input η_d of the reference model, Eq. 9).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Trajectory {
    /// x_d = a(1 − cos ωt), y_d = b sin ωt, z_d = z_ratio · x_d, angles 0 (§5.1.1: 6, 3, 0.15, −0.2).
    Ellipse {
        #[serde(default = "ellipse_a")]
        a: f64,
        #[serde(default = "ellipse_b")]
        b: f64,
        #[serde(default = "ellipse_omega")]
        omega: f64,
        #[serde(default = "path_z_ratio")]
        z_ratio: f64,
    },
    /// x_d = a(1 − cos ωt), y_d = b sin 2ωt, z_d = z_ratio · x_d (§5.1.2: 4, 2, 0.1, −0.2).
    Eight {
        #[serde(default = "eight_a")]
        a: f64,
        #[serde(default = "eight_b")]
        b: f64,
        #[serde(default = "eight_omega")]
        omega: f64,
        #[serde(default = "path_z_ratio")]
        z_ratio: f64,
    },
    /// Eq. 29: ψ_d = amplitude (1 − exp(−rate t)) (0.75π, 0.1).
    YawExp {
        #[serde(default = "yaw_exp_amplitude")]
        amplitude: f64,
        #[serde(default = "yaw_rate")]
        rate: f64,
    },
    /// Eq. 30: ψ_d = a1 (1 − e^{−rate t}) up to t_switch, then a1 + a2 (1 − e^{−rate (t − t_switch)}).
    YawTwoStep {
        #[serde(default = "yaw_two_step_a1")]
        a1: f64,
        #[serde(default = "yaw_two_step_a2")]
        a2: f64,
        #[serde(default = "yaw_two_step_t_switch")]
        t_switch: f64,
        #[serde(default = "yaw_rate")]
        rate: f64,
    },
    /// A constant set-point.
    Constant { value: Vec<f64> },
    /// Samples `values[i]` (one row of DOF values) at strictly increasing times `t[i]` (s),
    /// joined as [`SampledPath::interpolation`] says (a cubic spline by default).
    Sampled(SampledPath),
    /// Waypoints `points[i]` (one row of DOF values), passed at rest at the first and the last
    /// and joined by a C² cubic spline, timed by a cruise `speed` (and `accel`) or by `times`.
    Waypoints(WaypointPath),
}

/// How the samples of a [`Trajectory::Sampled`] are joined.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// A C² cubic spline through the samples (not-a-knot ends: a cubic sampled at any spacing
    /// is reproduced exactly), with analytic velocity and acceleration; angle samples are
    /// unwrapped first (no jump of 2π between neighbours).
    #[default]
    Cubic,
    /// Straight segments between the samples, derivatives by central differences (±1 ms):
    /// the slope of each segment and a pulse of acceleration at each knot. Angles as given.
    Linear,
}

/// The fields of [`Trajectory::Sampled`] as written (JSON, TOML).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SampledSpec {
    /// Sample times (s), strictly increasing.
    pub t: Vec<f64>,
    /// One row of DOF values per time (m, rad).
    pub values: Vec<Vec<f64>>,
    /// How the samples are joined.
    #[serde(default)]
    pub interpolation: Interpolation,
}

/// A sampled path: its spec and, for the cubic form, the spline fitted once when it is built.
#[derive(Clone, Serialize, Deserialize)]
#[serde(from = "SampledSpec", into = "SampledSpec")]
pub struct SampledPath {
    spec: SampledSpec,
    fit: Option<Arc<CubicSpline>>,
}

impl From<SampledSpec> for SampledPath {
    fn from(spec: SampledSpec) -> Self {
        let fit = match spec.interpolation {
            Interpolation::Cubic => sampled_fit(&spec).ok().map(Arc::new),
            Interpolation::Linear => None,
        };
        SampledPath { spec, fit }
    }
}

impl From<SampledPath> for SampledSpec {
    fn from(p: SampledPath) -> Self {
        p.spec
    }
}

impl PartialEq for SampledPath {
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec
    }
}

impl std::fmt::Debug for SampledPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.spec.fmt(f)
    }
}

impl SampledPath {
    /// Samples `values[i]` at times `t[i]` (s), joined by `interpolation`.
    pub fn new(t: Vec<f64>, values: Vec<Vec<f64>>, interpolation: Interpolation) -> Self {
        SampledSpec {
            t,
            values,
            interpolation,
        }
        .into()
    }

    /// The path as written.
    pub fn spec(&self) -> &SampledSpec {
        &self.spec
    }

    /// The fitted spline (cubic form with valid samples), else `None`.
    pub fn spline(&self) -> Option<&CubicSpline> {
        self.fit.as_deref()
    }
}

/// Rows with the angle DOFs (roll, pitch, yaw of a 6-DOF path; the 1-DOF yaw) unwrapped: each
/// within π of its predecessor, by whole turns.
fn unwrapped(values: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out = values.to_vec();
    let n = out.first().map_or(0, |r| r.len());
    for i in (0..n).filter(|&i| is_angle(n, i)) {
        for k in 1..out.len() {
            if out[k].len() == n && out[k - 1].len() == n {
                let step = out[k][i] - out[k - 1][i];
                out[k][i] = out[k - 1][i] + super::ssa(step);
            }
        }
    }
    out
}

fn sampled_fit(spec: &SampledSpec) -> Result<CubicSpline> {
    CubicSpline::fit(
        &spec.t,
        &unwrapped(&spec.values),
        EndCondition::NotAKnot,
        "trajectory.t",
        "trajectory.values",
    )
}

/// The fields of [`Trajectory::Waypoints`] as written (JSON, TOML): `points` and exactly one
/// of `speed` and `times`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WaypointSpec {
    /// One row of DOF values per waypoint (m, rad), at least two.
    pub points: Vec<Vec<f64>>,
    /// Cruise speed (m/s; rad/s for a 1-DOF yaw path). The waypoints are timed along their
    /// chord lengths (the distance between the positions x, y, z of a 6-DOF path; the angle
    /// of a 1-DOF one) by a trapezoidal speed profile from t = 0: from rest up to `speed` at
    /// `accel`, cruise, and down to rest at the last waypoint (see [`profile_time`]).
    #[serde(default)]
    pub speed: Option<f64>,
    /// The profile's acceleration (m/s²; rad/s²), with `speed`.
    #[serde(default = "waypoint_accel")]
    pub accel: f64,
    /// Or the times (s) at which the waypoints are passed, strictly increasing.
    #[serde(default)]
    pub times: Option<Vec<f64>>,
}

/// The default acceleration of the waypoints' speed profile (m/s²): 0.05, about the derived
/// a_max of ODIN (2.5 % of a horizontal DOF's capacity over its mass).
pub const WAYPOINT_ACCEL: f64 = 0.05;

fn waypoint_accel() -> f64 {
    WAYPOINT_ACCEL
}

/// When a trapezoidal speed profile over a path of length `total` (from rest, up to `speed`
/// at `accel`, cruise, down to rest at `accel` at the end; a triangle when the path is too
/// short to reach `speed`) has covered the distance `s` (s).
pub fn profile_time(s: f64, total: f64, speed: f64, accel: f64) -> f64 {
    let ramp = (speed * speed / (2.0 * accel)).min(0.5 * total); // distance to reach the top
    let top = (2.0 * accel * ramp).sqrt();
    let t_ramp = top / accel;
    let t_total = 2.0 * t_ramp + (total - 2.0 * ramp) / top;
    if s <= ramp {
        (2.0 * s.max(0.0) / accel).sqrt()
    } else if s <= total - ramp {
        t_ramp + (s - ramp) / top
    } else {
        t_total - (2.0 * (total - s).max(0.0) / accel).sqrt()
    }
}

/// A waypoint path: its spec, the times of its waypoints and the spline through them.
#[derive(Clone, Serialize, Deserialize)]
#[serde(from = "WaypointSpec", into = "WaypointSpec")]
pub struct WaypointPath {
    spec: WaypointSpec,
    fit: Option<Arc<CubicSpline>>,
}

impl From<WaypointSpec> for WaypointPath {
    fn from(spec: WaypointSpec) -> Self {
        let fit = waypoint_fit(&spec).ok().map(Arc::new);
        WaypointPath { spec, fit }
    }
}

impl From<WaypointPath> for WaypointSpec {
    fn from(p: WaypointPath) -> Self {
        p.spec
    }
}

impl PartialEq for WaypointPath {
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec
    }
}

impl std::fmt::Debug for WaypointPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.spec.fmt(f)
    }
}

impl WaypointPath {
    /// Waypoints timed by a cruise speed (m/s) and the default acceleration.
    pub fn with_speed(points: Vec<Vec<f64>>, speed: f64) -> Self {
        WaypointSpec {
            points,
            speed: Some(speed),
            accel: WAYPOINT_ACCEL,
            times: None,
        }
        .into()
    }

    /// Waypoints passed at `times` (s).
    pub fn with_times(points: Vec<Vec<f64>>, times: Vec<f64>) -> Self {
        WaypointSpec {
            points,
            speed: None,
            accel: WAYPOINT_ACCEL,
            times: Some(times),
        }
        .into()
    }

    /// The path as written.
    pub fn spec(&self) -> &WaypointSpec {
        &self.spec
    }

    /// The spline through the waypoints (valid spec), else `None`.
    pub fn spline(&self) -> Option<&CubicSpline> {
        self.fit.as_deref()
    }

    /// The times (s) at which the waypoints are passed.
    pub fn times(&self) -> Result<Vec<f64>> {
        waypoint_times(&self.spec, &unwrapped(&self.spec.points))
    }
}

/// The waypoints' times: `times` as given, or from t = 0 each leg's chord length over `speed`.
fn waypoint_times(spec: &WaypointSpec, points: &[Vec<f64>]) -> Result<Vec<f64>> {
    let n = points.len();
    if n < 2 {
        return Err(AuvError::invalid(
            "trajectory.points",
            format!("{n} waypoints"),
            "at least 2 waypoints",
        ));
    }
    let dof = points[0].len();
    if let Some(k) = points.iter().position(|r| r.len() != dof) {
        return Err(AuvError::invalid(
            format!("trajectory.points[{k}]"),
            format!("{} values", points[k].len()),
            format!("{dof} values, as in points[0]"),
        ));
    }
    match (spec.speed, &spec.times) {
        (Some(v), None) => {
            check_positive("trajectory.speed", v)?;
            check_positive("trajectory.accel", spec.accel)?;
            let pos = if dof == 6 { 0..3 } else { 0..dof };
            let mut s = Vec::with_capacity(n);
            s.push(0.0);
            for k in 1..n {
                let len = pos
                    .clone()
                    .map(|i| (points[k][i] - points[k - 1][i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if !len.is_finite() || len <= 0.0 {
                    return Err(AuvError::invalid(
                        format!("trajectory.points[{k}]"),
                        format!("{:?}", spec.points[k]),
                        format!(
                            "a position other than points[{}]'s (a leg of length > 0), or \
                             `times` instead of `speed`",
                            k - 1
                        ),
                    ));
                }
                s.push(s[k - 1] + len);
            }
            let total = s[n - 1];
            Ok(s.iter()
                .map(|&x| profile_time(x, total, v, spec.accel))
                .collect())
        }
        (None, Some(t)) => {
            if t.len() != n {
                return Err(AuvError::invalid(
                    "trajectory.times",
                    format!("{} times for {n} waypoints", t.len()),
                    "one time per waypoint",
                ));
            }
            Ok(t.clone())
        }
        _ => Err(AuvError::invalid(
            "trajectory.speed",
            format!("speed {:?} and times {:?}", spec.speed, spec.times),
            "exactly one of `speed` (m/s) and `times` (s)",
        )),
    }
}

fn waypoint_fit(spec: &WaypointSpec) -> Result<CubicSpline> {
    let points = unwrapped(&spec.points);
    let t = waypoint_times(spec, &points)?;
    CubicSpline::fit(
        &t,
        &points,
        EndCondition::ZeroVelocity,
        "trajectory.times",
        "trajectory.points",
    )
}

impl Trajectory {
    /// The paper's ellipse (§5.1.1): a = 6 m, b = 3 m, ω = 0.15 rad/s, z_ratio = −0.2.
    pub fn paper_ellipse() -> Self {
        Trajectory::Ellipse {
            a: ellipse_a(),
            b: ellipse_b(),
            omega: ellipse_omega(),
            z_ratio: path_z_ratio(),
        }
    }

    /// The paper's figure eight (§5.1.2): a = 4 m, b = 2 m, ω = 0.1 rad/s, z_ratio = −0.2.
    pub fn paper_eight() -> Self {
        Trajectory::Eight {
            a: eight_a(),
            b: eight_b(),
            omega: eight_omega(),
            z_ratio: path_z_ratio(),
        }
    }

    /// The paper's Eq. 29 yaw reference: amplitude 0.75π rad, rate 0.1 1/s.
    pub fn paper_yaw_exp() -> Self {
        Trajectory::YawExp {
            amplitude: yaw_exp_amplitude(),
            rate: yaw_rate(),
        }
    }

    /// The paper's Eq. 30 yaw reference: a1 = 0.45π, a2 = 0.3π rad, t_switch = 50 s, rate 0.1 1/s.
    pub fn paper_yaw_two_step() -> Self {
        Trajectory::YawTwoStep {
            a1: yaw_two_step_a1(),
            a2: yaw_two_step_a2(),
            t_switch: yaw_two_step_t_switch(),
            rate: yaw_rate(),
        }
    }

    /// Number of DOF it describes.
    pub fn dof(&self) -> usize {
        match self {
            Trajectory::Ellipse { .. } | Trajectory::Eight { .. } => 6,
            Trajectory::YawExp { .. } | Trajectory::YawTwoStep { .. } => 1,
            Trajectory::Constant { value } => value.len(),
            Trajectory::Sampled(p) => p.spec.values.first().map_or(0, |r| r.len()),
            Trajectory::Waypoints(p) => p.spec.points.first().map_or(0, |r| r.len()),
        }
    }

    /// The spline a user's smooth path (cubic samples, waypoints) is evaluated on; `None` for
    /// the analytic trajectories, linear samples and an invalid path.
    pub fn spline(&self) -> Option<&CubicSpline> {
        match self {
            Trajectory::Sampled(p) => p.spline(),
            Trajectory::Waypoints(p) => p.spline(),
            _ => None,
        }
    }

    /// Validate the parameters and that η_d is finite at every control instant of [0, t_final].
    pub fn validate(&self, n_dof: usize, t_final: f64, dt: f64) -> Result<()> {
        if self.dof() != n_dof {
            return Err(AuvError::invalid(
                "trajectory",
                format!("a {}-DOF trajectory", self.dof()),
                format!("a {n_dof}-DOF trajectory for this vehicle"),
            ));
        }
        if let Trajectory::Sampled(p) = self {
            let SampledSpec {
                t,
                values,
                interpolation,
            } = &p.spec;
            if t.len() != values.len() || t.is_empty() {
                return Err(AuvError::invalid(
                    "trajectory.t",
                    format!("{} times for {} rows", t.len(), values.len()),
                    "as many times as rows of values, at least one",
                ));
            }
            if *interpolation == Interpolation::Cubic && t.len() < 2 {
                return Err(AuvError::invalid(
                    "trajectory.t",
                    "1 sample",
                    "at least 2 samples for the cubic spline (or interpolation = \"linear\")",
                ));
            }
            for (i, w) in t.windows(2).enumerate() {
                if w[1].is_nan() || w[1] <= w[0] {
                    return Err(AuvError::invalid(
                        format!("trajectory.t[{}]", i + 1),
                        w[1],
                        "strictly increasing times",
                    ));
                }
            }
            for (i, row) in values.iter().enumerate() {
                if row.len() != n_dof {
                    return Err(AuvError::invalid(
                        format!("trajectory.values[{i}]"),
                        format!("{} values", row.len()),
                        format!("{n_dof} values"),
                    ));
                }
            }
            for (i, x) in t.iter().enumerate() {
                check_finite(&format!("trajectory.t[{i}]"), *x)?;
            }
            for (i, row) in values.iter().enumerate() {
                for (j, x) in row.iter().enumerate() {
                    check_finite(&format!("trajectory.values[{i}][{j}]"), *x)?;
                }
            }
            if *interpolation == Interpolation::Cubic {
                sampled_fit(&p.spec)?;
            }
        }
        if let Trajectory::Waypoints(p) = self {
            let w = &p.spec;
            for (i, row) in w.points.iter().enumerate() {
                if row.len() != n_dof {
                    return Err(AuvError::invalid(
                        format!("trajectory.points[{i}]"),
                        format!("{} values", row.len()),
                        format!("{n_dof} values"),
                    ));
                }
                for (j, x) in row.iter().enumerate() {
                    check_finite(&format!("trajectory.points[{i}][{j}]"), *x)?;
                }
            }
            if let Some(v) = w.speed {
                check_positive("trajectory.speed", v)?;
                check_positive("trajectory.accel", w.accel)?;
            }
            if let Some(t) = &w.times {
                for (i, x) in t.iter().enumerate() {
                    check_finite(&format!("trajectory.times[{i}]"), *x)?;
                }
                for (i, p) in t.windows(2).enumerate() {
                    if p[1] <= p[0] {
                        return Err(AuvError::invalid(
                            format!("trajectory.times[{}]", i + 1),
                            p[1],
                            "strictly increasing times",
                        ));
                    }
                }
            }
            waypoint_fit(w)?;
        }
        // η_d is finite at every instant of [0, t_end] iff it is at a few instants, whatever
        // the horizon (O(1), not O(t_final / dt)): every kind is bounded by its values at the
        // ends of its monotone pieces, or (ellipse, eight) by its parameters.
        let t_end = (t_final / dt).round() * dt;
        let mut out = vec![0.0; n_dof];
        let mut at = |t: f64| -> Result<()> {
            self.eval_into(t, &mut out);
            match out.iter().position(|x| !x.is_finite()) {
                Some(i) => check_finite(&format!("trajectory(t={t:.3})[{i}]"), out[i]),
                None => Ok(()),
            }
        };
        at(0.0)?;
        at(t_end)?;
        match self {
            Trajectory::Ellipse {
                a,
                b,
                omega,
                z_ratio,
            }
            | Trajectory::Eight {
                a,
                b,
                omega,
                z_ratio,
            } => {
                // |x_d| <= 2|a|, |y_d| <= |b|, |z_d| <= 2|a z_ratio|, phase <= 2|omega| t_end
                let bounds = [
                    ("trajectory.a", 2.0 * a.abs()),
                    ("trajectory.b", b.abs()),
                    ("trajectory.z_ratio", 2.0 * (a * z_ratio).abs()),
                    ("trajectory.omega", 2.0 * (omega * t_end).abs()),
                ];
                for (name, x) in bounds {
                    if !x.is_finite() {
                        return Err(AuvError::invalid(
                            name,
                            x,
                            "parameters that keep eta_d finite over [0, t_final]",
                        ));
                    }
                }
            }
            Trajectory::YawTwoStep { t_switch, .. } if *t_switch > 0.0 && *t_switch < t_end => {
                at(*t_switch)?;
                at(t_switch + dt.min(t_end - t_switch))?;
            }
            _ => {}
        }
        Ok(())
    }

    /// η_d(t) into `out` (length = dof()).
    pub fn eval_into(&self, t: f64, out: &mut [f64]) {
        match self {
            Trajectory::Ellipse {
                a,
                b,
                omega,
                z_ratio,
            } => {
                let x = a * (1.0 - (omega * t).cos());
                out[..6].copy_from_slice(&[x, b * (omega * t).sin(), z_ratio * x, 0.0, 0.0, 0.0]);
            }
            Trajectory::Eight {
                a,
                b,
                omega,
                z_ratio,
            } => {
                let x = a * (1.0 - (omega * t).cos());
                out[..6].copy_from_slice(&[
                    x,
                    b * (2.0 * omega * t).sin(),
                    z_ratio * x,
                    0.0,
                    0.0,
                    0.0,
                ]);
            }
            Trajectory::YawExp { amplitude, rate } => {
                out[0] = amplitude * (1.0 - (-rate * t).exp())
            }
            Trajectory::YawTwoStep {
                a1,
                a2,
                t_switch,
                rate,
            } => {
                out[0] = if t <= *t_switch {
                    a1 * (1.0 - (-rate * t).exp())
                } else {
                    a1 + a2 * (1.0 - (-rate * (t - t_switch)).exp())
                }
            }
            Trajectory::Constant { value } => out.copy_from_slice(value),
            Trajectory::Sampled(p) if p.spec.interpolation == Interpolation::Linear => {
                let (ts, values) = (&p.spec.t, &p.spec.values);
                let n = ts.len();
                if t <= ts[0] {
                    out.copy_from_slice(&values[0]);
                } else if t >= ts[n - 1] {
                    out.copy_from_slice(&values[n - 1]);
                } else {
                    let j = ts.partition_point(|&x| x <= t); // ts[j-1] <= t < ts[j]
                    let (t0, t1) = (ts[j - 1], ts[j]);
                    let w = (t - t0) / (t1 - t0);
                    for (i, o) in out.iter_mut().enumerate() {
                        *o = values[j - 1][i] * (1.0 - w) + values[j][i] * w;
                    }
                }
            }
            Trajectory::Sampled(_) | Trajectory::Waypoints(_) => match self.spline() {
                Some(s) => s.value(t, out),
                None => out.fill(f64::NAN),
            },
        }
    }

    /// η_d(t) as a fixed-size vector.
    #[inline]
    pub fn eval<const N: usize>(&self, t: f64) -> SVector<f64, N> {
        let mut v = SVector::<f64, N>::zeros();
        self.eval_into(t, v.as_mut_slice());
        v
    }

    /// (η̇_d(t), η̈_d(t)): analytic for a user's smooth path (the spline's own derivatives,
    /// zero outside its span); by central differences over ±[`DERIV_STEP`] for the analytic
    /// trajectories (exact to ~1e-6) and for linear samples (the slope of their segments, and
    /// a short acceleration pulse at each knot, which the saturated reference model bounds).
    #[inline]
    pub fn derivs<const N: usize>(
        &self,
        t: f64,
        at_t: &SVector<f64, N>,
    ) -> (SVector<f64, N>, SVector<f64, N>) {
        if let Some(s) = self.spline() {
            let (mut p, mut v, mut a) = (
                SVector::<f64, N>::zeros(),
                SVector::<f64, N>::zeros(),
                SVector::<f64, N>::zeros(),
            );
            s.eval(t, p.as_mut_slice(), v.as_mut_slice(), a.as_mut_slice());
            return (v, a);
        }
        let h = DERIV_STEP;
        let (p, m) = (self.eval::<N>(t + h), self.eval::<N>(t - h));
        ((p - m) / (2.0 * h), (p - at_t * 2.0 + m) / (h * h))
    }
}

/// Step (s) of the central differences in [`Trajectory::derivs`].
pub const DERIV_STEP: f64 = 1e-3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_constructors_are_the_serde_defaults() {
        for (kind, t) in [
            ("ellipse", Trajectory::paper_ellipse()),
            ("eight", Trajectory::paper_eight()),
            ("yaw_exp", Trajectory::paper_yaw_exp()),
            ("yaw_two_step", Trajectory::paper_yaw_two_step()),
        ] {
            let d: Trajectory = serde_json::from_str(&format!(r#"{{"kind": "{kind}"}}"#)).unwrap();
            assert_eq!(d, t, "{kind}");
        }
    }

    #[test]
    fn paper_trajectories() {
        let e = Trajectory::Ellipse {
            a: 6.0,
            b: 3.0,
            omega: 0.15,
            z_ratio: -0.2,
        };
        let v: SVector<f64, 6> = e.eval(10.0);
        assert!((v[0] - 6.0 * (1.0 - 1.5f64.cos())).abs() < 1e-12);
        assert!((v[2] + 0.2 * v[0]).abs() < 1e-12);
        let y: Trajectory = serde_json::from_str(r#"{"kind": "yaw_two_step"}"#).unwrap();
        let a: SVector<f64, 1> = y.eval(50.0);
        let b: SVector<f64, 1> = y.eval(50.0 + 1e-9);
        // Eq. 30 as printed steps by 0.45π e^{-5} ≈ 0.0095 rad at t_switch
        assert!((b[0] - a[0] - 0.45 * PI * (-5.0f64).exp()).abs() < 1e-8);
        assert!((a[0] - 0.45 * PI * (1.0 - (-5.0f64).exp())).abs() < 1e-12);
    }

    /// The derivatives of linear samples are central differences over ±1 ms: at a knot where
    /// the slope goes from 0 to 1, η̇_d = ½ and η̈_d = 1/h = 1000 s⁻¹ (the pulse the saturated
    /// reference bounds); more than 1 ms from the knot, the segment's slope and no acceleration.
    #[test]
    fn derivatives_are_central_differences_over_a_millisecond() {
        let s = Trajectory::Sampled(SampledPath::new(
            vec![0.0, 1.0, 3.0],
            vec![vec![0.0], vec![0.0], vec![2.0]],
            Interpolation::Linear,
        ));
        let d = |t: f64| s.derivs::<1>(t, &s.eval::<1>(t));
        let (v, a) = d(1.0);
        assert!((v[0] - 0.5).abs() < 1e-9, "{v}");
        assert!((a[0] - 1000.0).abs() < 1e-6, "{a}");
        for t in [0.9985, 1.0015, 2.0] {
            let (v, a) = d(t);
            let slope = if t < 1.0 { 0.0 } else { 1.0 };
            assert!(
                (v[0] - slope).abs() < 1e-9 && a[0].abs() < 1e-6,
                "t {t}: {v} {a}"
            );
        }
    }

    #[test]
    fn linear_samples_interpolate_and_validate() {
        let s = Trajectory::Sampled(SampledPath::new(
            vec![0.0, 1.0, 3.0],
            vec![vec![0.0], vec![1.0], vec![-1.0]],
            Interpolation::Linear,
        ));
        let v: SVector<f64, 1> = s.eval(2.0);
        assert!((v[0] - 0.0).abs() < 1e-12);
        let v: SVector<f64, 1> = s.eval(0.5);
        assert!((v[0] - 0.5).abs() < 1e-12);
        let v: SVector<f64, 1> = s.eval(9.0);
        assert_eq!(v[0], -1.0);
        assert!(s.validate(1, 5.0, 0.01).is_ok());
        let bad = Trajectory::Sampled(SampledPath::new(
            vec![0.0, 0.0],
            vec![vec![0.0], vec![1.0]],
            Interpolation::Linear,
        ));
        assert!(bad
            .validate(1, 1.0, 0.1)
            .unwrap_err()
            .to_string()
            .contains("trajectory.t[1]"));
        let nan = Trajectory::Constant {
            value: vec![f64::NAN],
        };
        assert!(nan.validate(1, 1.0, 0.1).is_err());
        assert!(Trajectory::Ellipse {
            a: 6.0,
            b: 3.0,
            omega: 0.15,
            z_ratio: -0.2
        }
        .validate(1, 1.0, 0.1)
        .is_err());
    }

    fn at<const N: usize>(tr: &Trajectory, t: f64) -> [SVector<f64, N>; 3] {
        let p: SVector<f64, N> = tr.eval(t);
        let (v, a) = tr.derivs::<N>(t, &p);
        [p, v, a]
    }

    /// The paper's ellipse sampled every 0.1 s from an off-grid phase (t0 = 0.037 s): the
    /// default (cubic) interpolation gives η_d, η̇_d, η̈_d of the analytic ellipse to the
    /// spline's O(h⁴), O(h³), O(h²) (6 · 0.15⁴ · 0.1⁴ ≈ 3e-7 m, …), inside the span; the
    /// linear form's acceleration is a pulse of ~|Δslope|/2 ms at each knot.
    #[test]
    fn sampled_ellipse_matches_the_analytic_one() {
        let e = Trajectory::paper_ellipse();
        let t: Vec<f64> = (0..1200).map(|k| 0.037 + 0.1 * k as f64).collect();
        let values: Vec<Vec<f64>> = t
            .iter()
            .map(|&x| e.eval::<6>(x).as_slice().to_vec())
            .collect();
        let spec: Trajectory = serde_json::from_value(serde_json::json!({
            "kind": "sampled", "t": t, "values": values
        }))
        .unwrap();
        assert!(spec.spline().is_some(), "cubic is the default");
        let (mut dp, mut dv, mut da) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..5000 {
            let x = 0.5 + k as f64 * 0.0233;
            let [p, v, a] = at::<6>(&spec, x);
            let [pe, ve, ae] = at::<6>(&e, x);
            dp = dp.max((p - pe).amax());
            dv = dv.max((v - ve).amax());
            da = da.max((a - ae).amax());
        }
        assert!(dp < 1e-6 && dv < 1e-5 && da < 1e-3, "{dp} {dv} {da}");
        let lin = Trajectory::Sampled(SampledPath::new(t, values, Interpolation::Linear));
        let [_, _, a] = at::<6>(&lin, 0.037 + 0.1 * 50.0);
        assert!(a.amax() > 0.5, "linear: the knot's pulse {a}");
    }

    /// Samples of a yaw that crosses ±π are unwrapped before the fit: the spline turns
    /// smoothly through π instead of swinging back by 2π.
    #[test]
    fn angle_samples_are_unwrapped() {
        let t: Vec<f64> = (0..40).map(|k| k as f64 * 0.5).collect();
        let values: Vec<Vec<f64>> = t
            .iter()
            .map(|&x| vec![super::super::ssa(2.5 + 0.1 * x)])
            .collect();
        let s = Trajectory::Sampled(SampledPath::new(t, values, Interpolation::Cubic));
        for k in 0..400 {
            let x = k as f64 * 0.047;
            let [p, v, _] = at::<1>(&s, x);
            assert!((p[0] - (2.5 + 0.1 * x)).abs() < 1e-9, "t {x}: {p}");
            assert!((v[0] - 0.1).abs() < 1e-9, "t {x}: {v}");
        }
    }

    /// Waypoints with a cruise speed: the legs are timed along their chord lengths (x, y, z)
    /// by the trapezoidal profile (0.05 m/s² up to the speed, down at the end);
    /// the path passes every waypoint at its time, at rest at both ends, and is held beyond.
    #[test]
    fn waypoints_are_timed_by_chord_length_and_start_and_stop_at_rest() {
        let pts = vec![
            vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            vec![3.0, 4.0, 0.0, 0.0, 0.0, 1.0],
            vec![3.0, 4.0, 2.0, 0.0, 0.0, 1.0],
            vec![0.0, 0.0, 2.0, 0.0, 0.0, -0.5],
        ];
        let w = WaypointPath::with_speed(pts.clone(), 0.5);
        let times = w.times().unwrap();
        // legs of 5, 2 and 5 m (12 m); the profile reaches 0.5 m/s after 10 s and 2.5 m, and
        // brakes from 9.5 m: the second waypoint at 10 + 2.5 / 0.5 s, the third 3 s later,
        // the last 10 s after the braking starts
        let want = [0.0, 15.0, 19.0, 34.0];
        for (t, w) in times.iter().zip(want) {
            assert!((t - w).abs() < 1e-12, "{times:?}");
        }
        assert!((profile_time(1.0, 12.0, 0.5, 0.05) - 40f64.sqrt()).abs() < 1e-12);
        // too short to reach the speed: a triangle, 2 √(L / a)
        assert!((profile_time(1.0, 1.0, 0.5, 0.05) - 2.0 * 20f64.sqrt()).abs() < 1e-12);
        let tr = Trajectory::Waypoints(w);
        assert!(tr.validate(6, 30.0, 0.01).is_ok());
        for (k, &x) in times.iter().enumerate() {
            let [p, v, _] = at::<6>(&tr, x);
            for i in 0..6 {
                assert!((p[i] - pts[k][i]).abs() < 1e-12, "waypoint {k}: {p}");
            }
            if k == 0 || k == 3 {
                assert!(v.amax() < 1e-12, "at rest at waypoint {k}: {v}");
            }
        }
        let [p, v, a] = at::<6>(&tr, 40.0);
        assert!((p[1]).abs() < 1e-12 && v.amax() == 0.0 && a.amax() == 0.0);
        // the same by times
        let by_t = Trajectory::Waypoints(WaypointPath::with_times(pts, times));
        assert_eq!(at::<6>(&by_t, 7.3), at::<6>(&tr, 7.3));
    }

    /// Every bad input is refused naming the parameter and what was expected.
    #[test]
    fn user_paths_validate_naming_the_parameter() {
        let err = |tr: Trajectory, n: usize| tr.validate(n, 10.0, 0.01).unwrap_err().to_string();
        let one = Trajectory::Sampled(SampledPath::new(
            vec![0.0],
            vec![vec![1.0]],
            Interpolation::Cubic,
        ));
        assert!(err(one, 1).contains("at least 2 samples"));
        let back = Trajectory::Sampled(SampledPath::new(
            vec![0.0, 1.0, 0.5],
            vec![vec![1.0]; 3],
            Interpolation::Cubic,
        ));
        assert!(err(back, 1).contains("trajectory.t[2]"));
        let nan = Trajectory::Sampled(SampledPath::new(
            vec![0.0, 1.0],
            vec![vec![1.0], vec![f64::NAN]],
            Interpolation::Cubic,
        ));
        assert!(err(nan, 1).contains("trajectory.values[1][0]"));
        let pts = vec![vec![0.0], vec![1.0]];
        assert!(err(
            Trajectory::Waypoints(WaypointPath::with_speed(pts.clone(), 0.0)),
            1
        )
        .contains("trajectory.speed"));
        assert!(err(
            Trajectory::Waypoints(WaypointPath::with_speed(vec![vec![0.0]], 1.0)),
            1
        )
        .contains("at least 2 waypoints"));
        assert!(err(
            Trajectory::Waypoints(WaypointPath::with_speed(vec![vec![0.0]; 2], 1.0)),
            1
        )
        .contains("trajectory.points[1]"));
        assert!(err(
            Trajectory::Waypoints(WaypointPath::with_times(pts.clone(), vec![1.0, 1.0])),
            1
        )
        .contains("trajectory.times[1]"));
        let both: Trajectory = serde_json::from_value(serde_json::json!({
            "kind": "waypoints", "points": pts, "speed": 1.0, "times": [0.0, 1.0]
        }))
        .unwrap();
        assert!(err(both, 1).contains("exactly one of"));
        let unknown = serde_json::from_value::<Trajectory>(serde_json::json!({
            "kind": "sampled", "t": [0.0, 1.0], "values": [[0.0], [1.0]], "interp": "cubic"
        }));
        assert!(unknown.is_err());
    }

    /// The JSON form round-trips, `interpolation` defaults to cubic, and serialising writes
    /// the spec only (no fitted coefficients).
    #[test]
    fn user_paths_round_trip_through_json() {
        let s = Trajectory::Sampled(SampledPath::new(
            vec![0.0, 1.0, 2.0],
            vec![vec![0.0], vec![1.0], vec![0.0]],
            Interpolation::Cubic,
        ));
        let j = serde_json::to_value(&s).unwrap();
        assert_eq!(
            j,
            serde_json::json!({"kind": "sampled", "t": [0.0, 1.0, 2.0],
                               "values": [[0.0], [1.0], [0.0]], "interpolation": "cubic"})
        );
        let back: Trajectory = serde_json::from_value(j).unwrap();
        assert_eq!(back, s);
        assert!(back.spline().is_some());
        let w = Trajectory::Waypoints(WaypointPath::with_speed(vec![vec![0.0], vec![1.0]], 0.2));
        let back: Trajectory = serde_json::from_str(&serde_json::to_string(&w).unwrap()).unwrap();
        assert_eq!(back, w);
    }
}
