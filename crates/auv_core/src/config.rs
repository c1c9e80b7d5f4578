//! Scenario descriptions as data (serde: JSON from Python, or TOML read by Python) and their
//! validated construction into simulations. Dispatches the DOF/thruster counts to the
//! fixed-size types of the core: 6-DOF Fossen vehicles with 6, 7 or 8 thrusters, 1-DOF yaw
//! models with 1 or 2.

use crate::actuation::dynamics::{ThrusterDynamics, ThrusterDynamicsConfig};
use crate::actuation::faults::{FaultProfile, FaultSet};
use crate::actuation::thrusters::{ThrusterArray, ThrusterLimits};
use crate::allocation::{Allocation, AllocationConfig};
use crate::control::backstepping::{Backstepping, BacksteppingSettings};
use crate::control::computed_torque::{ComputedTorque, ComputedTorqueSettings};
use crate::control::rpf::{Rpf, RpfSettings};
use crate::control::Controller;
use crate::environment::current::{CurrentParams, GaussMarkovCurrent};
use crate::error::{check_finite, check_non_negative, check_positive, check_vec, AuvError, Result};
use crate::estimation::{FaultEstimationConfig, FaultEstimator};
use crate::guidance::reference::PathEnvelope;
use crate::guidance::trajectory::Trajectory;
use crate::guidance::{GuidanceConfig, ReferenceKind};
use crate::navigation::{NavFilter, Navigation};
use crate::plant::PlantState;
use crate::sensing::{Sensing, SensingConfig, SensorFault, SensorKit};
use crate::sim::{self, ClosedLoop, DivergenceLimits, Log, Status, Summary};
use crate::vehicle::{Fossen6, Fossen6Params, Vehicle, Yaw1, Yaw1Params};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A vehicle model.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[allow(clippy::large_enum_variant)] // parsed once per scenario, never in a loop
pub enum VehicleConfig {
    /// 6-DOF Fossen model (Eq. 1).
    Fossen6(Fossen6Params),
    /// 1-DOF yaw model (Eq. 28).
    Yaw1(Yaw1Params),
}

impl VehicleConfig {
    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        match self {
            VehicleConfig::Fossen6(_) => 6,
            VehicleConfig::Yaw1(_) => 1,
        }
    }
}

/// Thruster matrix B (rows = DOF) and limits per thruster.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ThrusterConfig {
    /// B, one row per DOF, one column per thruster.
    pub b: Vec<Vec<f64>>,
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
    pub rate_min: Vec<f64>,
    pub rate_max: Vec<f64>,
    /// Dynamics between command and delivered thrust (absent: none, the paper's).
    #[serde(default, skip_serializing_if = "ThrusterDynamicsConfig::is_none")]
    pub dynamics: ThrusterDynamicsConfig,
    /// The DOFs the law and the allocator act on, by name ("surge", "sway", "heave", "roll",
    /// "pitch", "yaw"; "yaw" for a 1-DOF model), or `["auto"]`: those B spans
    /// ([`crate::actuation::thrusters::spanned_dofs`]). Empty (the default): every DOF, and B
    /// must have full row rank.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub controlled_dofs: Vec<String>,
    /// The range of a passive DOF, by name: the largest |e| = |η − η_d| it may take from
    /// t_transient on (m for surge, sway and heave; degrees for roll, pitch and yaw) before the
    /// run fails (the summary's `passive_exceeded_time`). Absent DOFs: no range (roll and
    /// pitch still have the attitude limits).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub passive_range: BTreeMap<String, f64>,
}

impl ThrusterConfig {
    /// Number of thrusters (columns of B).
    pub fn count(&self) -> usize {
        self.b.first().map_or(0, |r| r.len())
    }
}

/// A controller and its settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerConfig {
    /// The paper's controller.
    Backstepping(BacksteppingSettings),
    /// Region potential function (comparison, §5.1.3).
    Rpf(RpfSettings),
    /// Computed-torque precise-tracking baseline.
    ComputedTorque(ComputedTorqueSettings),
}

fn default_dt() -> f64 {
    0.01
}
fn default_substeps() -> usize {
    1
}
fn default_uncertainty() -> f64 {
    0.7
}

/// Accepted range of `uncertainty` (nominal model = uncertainty × true model): an order of
/// magnitude either way. A nominal model 10 times too light or too heavy is already not a model
/// of the vehicle (the paper uses 0.7, its Beaver 2 runs 0.8); outside it the run is nonsense.
pub const UNCERTAINTY_MIN: f64 = 0.1;
/// Upper end of the accepted `uncertainty` range.
pub const UNCERTAINTY_MAX: f64 = 10.0;
fn default_t_transient() -> f64 {
    10.0
}
fn default_recovery_window() -> f64 {
    15.0
}

/// A whole closed-loop scenario.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    #[serde(default)]
    pub name: String,
    pub vehicle: VehicleConfig,
    pub thrusters: ThrusterConfig,
    /// One fault profile per thruster (empty: all healthy).
    #[serde(default)]
    pub faults: Vec<FaultProfile>,
    #[serde(default = "CurrentParams::none")]
    pub current: CurrentParams,
    pub controller: ControllerConfig,
    pub trajectory: Trajectory,
    /// η(0) (m, rad).
    pub eta0: Vec<f64>,
    /// ν(0) (m/s, rad/s); empty: at rest.
    #[serde(default)]
    pub nu0: Vec<f64>,
    /// Control interval T (s).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Horizon (s).
    pub t_final: f64,
    /// RK4 steps of the plant per control interval.
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Nominal model = `uncertainty` × true model (0.7: the paper's 30 % uncertainty, see
    /// docs/model.md), in [`UNCERTAINTY_MIN`, `UNCERTAINTY_MAX`] = [0.1, 10].
    #[serde(default = "default_uncertainty")]
    pub uncertainty: f64,
    /// Seed of the random streams (current, noise).
    #[serde(default)]
    pub seed: u64,
    /// Standard deviation of the measurement noise on η (per DOF; empty: none).
    #[serde(default)]
    pub eta_noise_std: Vec<f64>,
    /// Region the metrics use (per DOF); empty: the controller's ε1 (or ε).
    #[serde(default)]
    pub region: Vec<f64>,
    /// Metrics (max |z1|, in-region) count from this time (s).
    #[serde(default = "default_t_transient")]
    pub t_transient: f64,
    /// The allocator (absent: the paper's).
    #[serde(default)]
    pub allocation: AllocationConfig,
    /// Fault estimation feeding the allocator (absent: none, the paper's).
    #[serde(default)]
    pub fault_estimation: FaultEstimationConfig,
    /// Guidance settings (absent: the paper's form).
    #[serde(default)]
    pub guidance: GuidanceConfig,
    /// Recovery window after the first fault onset (s): the `*_recovered` metrics hold from
    /// onset + this to the end.
    #[serde(default = "default_recovery_window")]
    pub recovery_window: f64,
    /// How the vehicle senses its state (absent: perfect, the paper's).
    #[serde(default)]
    pub sensors: SensingConfig,
    /// Sensor faults (a kit's sensors only).
    #[serde(default)]
    pub sensor_faults: Vec<SensorFault>,
    /// The attitude range past which the vehicle counts as capsized (6 DOF only).
    #[serde(default)]
    pub attitude_limits: AttitudeLimitsConfig,
}

fn default_max_attitude_deg() -> f64 {
    sim::DEFAULT_MAX_ATTITUDE_DEG
}
fn default_true() -> bool {
    true
}

/// The attitude range of a scenario in degrees, as users write it (see
/// [`sim::AttitudeLimits`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AttitudeLimitsConfig {
    /// |roll| bound (deg), in (0, 180]; 180 never triggers on roll.
    #[serde(default = "default_max_attitude_deg")]
    pub max_roll: f64,
    /// |pitch| bound (deg), in (0, 89] (the Euler-angle singularity at 90° stops a run anyway).
    #[serde(default = "default_max_attitude_deg")]
    pub max_pitch: f64,
    /// Stop the run at the first capsize (status "capsized"); false: run on and record the
    /// time in the summary's `capsize_time`.
    #[serde(default = "default_true")]
    pub stop: bool,
}

impl Default for AttitudeLimitsConfig {
    fn default() -> Self {
        AttitudeLimitsConfig {
            max_roll: default_max_attitude_deg(),
            max_pitch: default_max_attitude_deg(),
            stop: true,
        }
    }
}

impl AttitudeLimitsConfig {
    /// The limits in radians, after checking the ranges.
    pub fn build(&self) -> Result<sim::AttitudeLimits> {
        for (name, v, hi) in [
            ("attitude_limits.max_roll", self.max_roll, 180.0),
            ("attitude_limits.max_pitch", self.max_pitch, 89.0),
        ] {
            if !(v > 0.0 && v <= hi) {
                return Err(AuvError::invalid(
                    name,
                    v,
                    format!("an angle in degrees in (0, {hi}]"),
                ));
            }
        }
        Ok(sim::AttitudeLimits {
            max_roll: self.max_roll.to_radians(),
            max_pitch: self.max_pitch.to_radians(),
            stop: self.stop,
        })
    }
}

/// Parse a scenario from JSON; errors name the field path (into the tagged vehicle and
/// controller tables too).
pub fn parse_scenario(json: &str) -> Result<ScenarioConfig> {
    let v: serde_json::Value =
        serde_json::from_str(json).map_err(|e| AuvError::Parse(format!("not valid JSON: {e}")))?;
    serde_path_to_error::deserialize::<_, ScenarioConfig>(&v).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        refine_error(&v, &path).unwrap_or_else(|| AuvError::Parse(format!("at `{path}`: {inner}")))
    })
}

/// serde loses the path inside internally tagged enums: parse the variant's table alone.
fn refine_error(v: &serde_json::Value, path: &str) -> Option<AuvError> {
    fn inner<T: serde::de::DeserializeOwned>(
        field: &str,
        table: &serde_json::Value,
    ) -> Option<AuvError> {
        let mut t = table.clone();
        t.as_object_mut()?.remove("kind");
        match serde_path_to_error::deserialize::<_, T>(&t) {
            Ok(_) => None,
            Err(e) => {
                let p = e.path().to_string();
                Some(AuvError::Parse(format!(
                    "at `{field}.{p}`: {}",
                    e.into_inner()
                )))
            }
        }
    }
    let table = v.get(path)?;
    let kind = table.get("kind")?.as_str()?;
    match (path, kind) {
        ("controller", "backstepping") => inner::<BacksteppingSettings>(path, table),
        ("controller", "rpf") => inner::<RpfSettings>(path, table),
        ("controller", "computed_torque") => inner::<ComputedTorqueSettings>(path, table),
        ("vehicle", "fossen6") => inner::<Fossen6Params>(path, table),
        ("vehicle", "yaw1") => inner::<Yaw1Params>(path, table),
        _ => None,
    }
}

/// The one dispatch from a vehicle config and a thruster count to the core's fixed sizes: binds
/// the built vehicle to `$v` and the DOF and thruster counts to the consts `$n`, `$m` (usable as
/// const generic arguments) in `$body`; 6-DOF Fossen vehicles take 4 to 8 thrusters, 1-DOF
/// yaw models 1 or 2. Every size-generic entry point goes through it.
macro_rules! each_size {
    ($vehicle:expr, $count:expr, |$v:ident, $n:ident, $m:ident| $body:expr) => {{
        let count: usize = $count;
        match $vehicle {
            VehicleConfig::Fossen6(p) => {
                let $v = Fossen6::new(p.clone())?;
                match count {
                    4 => {
                        const $n: usize = 6;
                        const $m: usize = 4;
                        $body
                    }
                    5 => {
                        const $n: usize = 6;
                        const $m: usize = 5;
                        $body
                    }
                    6 => {
                        const $n: usize = 6;
                        const $m: usize = 6;
                        $body
                    }
                    7 => {
                        const $n: usize = 6;
                        const $m: usize = 7;
                        $body
                    }
                    8 => {
                        const $n: usize = 6;
                        const $m: usize = 8;
                        $body
                    }
                    _ => Err(AuvError::invalid(
                        "thrusters.b",
                        format!("{count} thrusters"),
                        "4 to 8 thrusters for a 6-DOF vehicle (with fewer than 6 the vehicle is under-actuated: `thrusters.controlled_dofs`)",
                    )),
                }
            }
            VehicleConfig::Yaw1(p) => {
                let $v = Yaw1::new(p.clone())?;
                match count {
                    1 => {
                        const $n: usize = 1;
                        const $m: usize = 1;
                        $body
                    }
                    2 => {
                        const $n: usize = 1;
                        const $m: usize = 2;
                        $body
                    }
                    _ => Err(AuvError::invalid(
                        "thrusters.b",
                        format!("{count} thrusters"),
                        "1 or 2 thrusters for a 1-DOF yaw model",
                    )),
                }
            }
        }
    }};
}

/// A simulation ready to run, of one of the supported sizes.
#[allow(clippy::large_enum_variant)] // one per run, built once: boxing buys nothing
pub enum AnySim {
    F6T4(ClosedLoop<6, 4, Fossen6>),
    F6T5(ClosedLoop<6, 5, Fossen6>),
    F6T6(ClosedLoop<6, 6, Fossen6>),
    F6T7(ClosedLoop<6, 7, Fossen6>),
    F6T8(ClosedLoop<6, 8, Fossen6>),
    Y1T1(ClosedLoop<1, 1, Yaw1>),
    Y1T2(ClosedLoop<1, 2, Yaw1>),
}

macro_rules! any_sim_from {
    ($($variant:ident: $n:literal, $m:literal, $v:ty;)*) => {
        $(impl From<ClosedLoop<$n, $m, $v>> for AnySim {
            fn from(s: ClosedLoop<$n, $m, $v>) -> Self {
                AnySim::$variant(s)
            }
        })*
    };
}

any_sim_from! {
    F6T4: 6, 4, Fossen6;
    F6T5: 6, 5, Fossen6;
    F6T6: 6, 6, Fossen6;
    F6T7: 6, 7, Fossen6;
    F6T8: 6, 8, Fossen6;
    Y1T1: 1, 1, Yaw1;
    Y1T2: 1, 2, Yaw1;
}

macro_rules! each_sim {
    ($self:expr, $s:ident => $body:expr) => {
        match $self {
            AnySim::F6T4($s) => $body,
            AnySim::F6T5($s) => $body,
            AnySim::F6T6($s) => $body,
            AnySim::F6T7($s) => $body,
            AnySim::F6T8($s) => $body,
            AnySim::Y1T1($s) => $body,
            AnySim::Y1T2($s) => $body,
        }
    };
}

impl AnySim {
    /// Run; see [`ClosedLoop::run`].
    pub fn run(
        &mut self,
        want_log: bool,
        interrupt: &dyn Fn() -> bool,
    ) -> Result<(Summary, Option<Log>)> {
        each_sim!(self, s => s.run(want_log, interrupt))
    }
    /// Run keeping one log row in `log_every` (0: no log); see [`ClosedLoop::run_logged`].
    pub fn run_logged(
        &mut self,
        log_every: usize,
        interrupt: &dyn Fn() -> bool,
    ) -> Result<(Summary, Option<Log>)> {
        each_sim!(self, s => s.run_logged(log_every, interrupt))
    }
    /// Rows of a log keeping one step in `log_every`.
    pub fn log_rows(&self, log_every: usize) -> usize {
        each_sim!(self, s => s.log_rows(log_every))
    }
    /// Number of control intervals.
    pub fn n_steps(&self) -> usize {
        each_sim!(self, s => s.n_steps())
    }
    /// See [`ClosedLoop::replay_controller`].
    pub fn replay_controller(
        &mut self,
        t: &[f64],
        eta: &[f64],
        nu: &[f64],
        u_prev: &[f64],
    ) -> Result<Log> {
        each_sim!(self, s => s.replay_controller(t, eta, nu, u_prev))
    }
    /// (DOF, thrusters).
    pub fn dims(&self) -> (usize, usize) {
        match self {
            AnySim::F6T6(_) => (6, 6),
            AnySim::F6T4(_) => (6, 4),
            AnySim::F6T5(_) => (6, 5),
            AnySim::F6T7(_) => (6, 7),
            AnySim::F6T8(_) => (6, 8),
            AnySim::Y1T1(_) => (1, 1),
            AnySim::Y1T2(_) => (1, 2),
        }
    }
}

/// Vehicles that can host the 6-DOF comparison controller.
pub trait MakeRpf<const N: usize, const M: usize>: Vehicle<N> + Sized + 'static {
    fn make_rpf(
        s: &RpfSettings,
        nominal: Self,
        thr: ThrusterArray<N, M>,
        traj: &Trajectory,
        dt: f64,
    ) -> Result<Box<dyn Controller<N, M, Self>>>;
}

impl<const M: usize> MakeRpf<6, M> for Fossen6 {
    fn make_rpf(
        s: &RpfSettings,
        nominal: Self,
        thr: ThrusterArray<6, M>,
        traj: &Trajectory,
        dt: f64,
    ) -> Result<Box<dyn Controller<6, M, Self>>> {
        Ok(Box::new(Rpf::new(
            s.clone(),
            nominal,
            thr,
            traj.clone(),
            dt,
        )?))
    }
}

impl<const M: usize> MakeRpf<1, M> for Yaw1 {
    fn make_rpf(
        _: &RpfSettings,
        _: Self,
        _: ThrusterArray<1, M>,
        _: &Trajectory,
        _: f64,
    ) -> Result<Box<dyn Controller<1, M, Self>>> {
        Err(AuvError::Unsupported("the region-potential-function controller needs a 6-DOF vehicle (its regressor has 13 parameters); this vehicle is 1-DOF".into()))
    }
}

/// Build the thruster array of N DOF and M thrusters from its config.
pub fn build_thrusters<const N: usize, const M: usize>(
    c: &ThrusterConfig,
) -> Result<ThrusterArray<N, M>> {
    if c.b.len() != N {
        return Err(AuvError::invalid(
            "thrusters.b",
            format!("{} rows", c.b.len()),
            format!("{N} rows (one per DOF)"),
        ));
    }
    let mut b = SMatrix::<f64, N, M>::zeros();
    for (i, row) in c.b.iter().enumerate() {
        check_vec(&format!("thrusters.b[{i}]"), row, M)?;
        for j in 0..M {
            b[(i, j)] = row[j];
        }
    }
    let v = |name: &str, x: &Vec<f64>| -> Result<SVector<f64, M>> {
        check_vec(name, x, M)?;
        Ok(SVector::from_column_slice(x))
    };
    let limits = ThrusterLimits::new(
        v("thrusters.u_min", &c.u_min)?,
        v("thrusters.u_max", &c.u_max)?,
        v("thrusters.rate_min", &c.rate_min)?,
        v("thrusters.rate_max", &c.rate_max)?,
    )?;
    match controlled_dofs::<N, M>(&c.controlled_dofs, &b)? {
        None => ThrusterArray::new(b, limits),
        Some(sel) => ThrusterArray::with_controlled(b, limits, sel),
    }
}

/// The time constant (s) of the motion estimator's smoothing with `sensors`:
/// [`crate::estimation::motion::NAV_SMOOTHING_PERIODS`] periods of the kit's velocity aid (the
/// DVL), or without one of its fastest position aid (USBL, GNSS); 0 with perfect sensing or
/// with no aid at all.
pub fn motion_smoothing(sensors: &SensingConfig) -> f64 {
    let SensingConfig::Kit(kit) = sensors else {
        return 0.0;
    };
    kit.velocity_aid_period().map_or(0.0, |p| {
        crate::estimation::motion::NAV_SMOOTHING_PERIODS * p
    })
}

/// The range of each passive DOF from `thrusters.passive_range` (m; angles in rad), +∞ where
/// none is given. A name must be a DOF the vehicle leaves passive (`controlled`: the DOFs
/// the thrusters act on) and its range a number > 0.
pub fn passive_range<const N: usize>(
    given: &BTreeMap<String, f64>,
    controlled: &[bool; N],
) -> Result<SVector<f64, N>> {
    use crate::actuation::thrusters::DOF_NAMES;
    let mut range = SVector::<f64, N>::repeat(f64::INFINITY);
    let dof = |i: usize| if N == 6 { DOF_NAMES[i] } else { "yaw" };
    let passive: Vec<&str> = (0..N).filter(|i| !controlled[*i]).map(dof).collect();
    for (name, v) in given {
        let Some(i) = (0..N).find(|i| !controlled[*i] && dof(*i) == name) else {
            return Err(AuvError::invalid(
                "thrusters.passive_range",
                name,
                format!("a passive DOF of this vehicle, one of {passive:?} (the others are controlled and judged by the region)"),
            ));
        };
        if v.is_nan() || *v <= 0.0 {
            return Err(AuvError::invalid(
                format!("thrusters.passive_range.{name}"),
                v,
                "a range > 0 (m for surge, sway, heave; degrees for angles)",
            ));
        }
        range[i] = if crate::guidance::is_angle(N, i) {
            v.to_radians()
        } else {
            *v
        };
    }
    Ok(range)
}

/// The controlled-DOF selection of `thrusters.controlled_dofs` (None: every DOF).
fn controlled_dofs<const N: usize, const M: usize>(
    names: &[String],
    b: &SMatrix<f64, N, M>,
) -> Result<Option<[bool; N]>> {
    use crate::actuation::thrusters::{spanned_dofs, DOF_NAMES};
    if names.is_empty() {
        return Ok(None);
    }
    let expected = if N == 6 {
        format!("[\"auto\"] or DOF names from {DOF_NAMES:?}, each once")
    } else {
        "[\"auto\"] or [\"yaw\"]".to_string()
    };
    if names.len() == 1 && names[0] == "auto" {
        crate::actuation::thrusters::check_b_finite(b)?;
        return Ok(Some(spanned_dofs(b)));
    }
    let mut sel = [false; N];
    for n in names {
        let i = if N == 6 {
            DOF_NAMES.iter().position(|d| d == n)
        } else {
            (n == "yaw").then_some(0)
        };
        match i {
            Some(i) if !sel[i] => sel[i] = true,
            _ => {
                return Err(AuvError::invalid(
                    "thrusters.controlled_dofs",
                    format!("{names:?}"),
                    expected,
                ))
            }
        }
    }
    Ok(Some(sel))
}

/// Build the fault set (empty list: healthy).
pub fn build_faults<const M: usize>(list: &[FaultProfile]) -> Result<FaultSet<M>> {
    if list.is_empty() {
        Ok(FaultSet::healthy())
    } else {
        FaultSet::from_slice(list)
    }
}

fn vec_or<const N: usize>(
    name: &str,
    v: &[f64],
    default: SVector<f64, N>,
) -> Result<SVector<f64, N>> {
    if v.is_empty() {
        Ok(default)
    } else {
        check_vec(name, v, N)?;
        Ok(SVector::from_column_slice(v))
    }
}

fn build_typed<const N: usize, const M: usize, V: Vehicle<N> + MakeRpf<N, M>>(
    c: &ScenarioConfig,
    plant: V,
) -> Result<ClosedLoop<N, M, V>> {
    check_positive("dt", c.dt)?;
    check_positive("t_final", c.t_final)?;
    if c.t_final / c.dt > 1e9 {
        return Err(AuvError::invalid(
            "t_final",
            c.t_final,
            "at most 1e9 control intervals",
        ));
    }
    if c.substeps == 0 || c.substeps > 1000 {
        return Err(AuvError::invalid(
            "substeps",
            c.substeps,
            "an integer in 1..=1000",
        ));
    }
    if !(UNCERTAINTY_MIN..=UNCERTAINTY_MAX).contains(&c.uncertainty) {
        return Err(AuvError::invalid(
            "uncertainty",
            c.uncertainty,
            format!(
                "a number in [{UNCERTAINTY_MIN}, {UNCERTAINTY_MAX}] (nominal model = uncertainty x true model: within an order of magnitude of the true one)"
            ),
        ));
    }
    check_finite("t_transient", c.t_transient)?;
    let thrusters = build_thrusters::<N, M>(&c.thrusters)?;
    let passive_range = passive_range::<N>(&c.thrusters.passive_range, &thrusters.controlled)?;
    let faults = build_faults::<M>(&c.faults)?.within_limits(&thrusters.limits);
    c.trajectory.validate(N, c.t_final, c.dt)?;
    check_vec("eta0", &c.eta0, N)?;
    let eta0 = SVector::<f64, N>::from_column_slice(&c.eta0);
    if N == 6 && eta0[4].cos().abs() < 1e-3 {
        return Err(AuvError::invalid(
            "eta0[4]",
            eta0[4],
            "a pitch angle away from ±pi/2 (Euler ZYX singularity)",
        ));
    }
    let attitude = c.attitude_limits.build()?;
    if let Some((q, v, lim)) = attitude.exceeded(&eta0) {
        return Err(AuvError::invalid(
            format!("eta0[{}]", if q == "roll" { 3 } else { 4 }),
            format!("{:.1}° of {q}", v.to_degrees()),
            format!(
                "an initial attitude inside attitude_limits (|{q}| <= {:.1}°)",
                lim.to_degrees()
            ),
        ));
    }
    let nu0 = vec_or::<N>("nu0", &c.nu0, SVector::zeros())?;
    let noise = vec_or::<N>("eta_noise_std", &c.eta_noise_std, SVector::zeros())?;
    for i in 0..N {
        if noise[i] < 0.0 {
            return Err(AuvError::invalid(
                format!("eta_noise_std[{i}]"),
                noise[i],
                "a standard deviation >= 0",
            ));
        }
    }
    check_non_negative("recovery_window", c.recovery_window)?;
    c.guidance.validate(N)?;
    let nominal = plant.scaled(c.uncertainty)?;
    let mut allocation = Allocation::new(c.allocation.clone(), thrusters.clone())?;
    // the angles the restoring moment holds (in the controller's model): ĝ(η) at rest grows
    // with a small tilt
    allocation.set_restoring(std::array::from_fn(|i| {
        crate::guidance::is_angle(N, i) && N == 6 && i != 5 && {
            let mut eta = SVector::<f64, N>::zeros();
            eta[i] = 0.1;
            let z = SVector::<f64, N>::zeros();
            nominal.forces(&eta, &z, &z)[i] > 0.0
        }
    }));
    c.fault_estimation.validate(c.dt)?;
    allocation.set_excitation(c.fault_estimation.excitation(), c.dt);
    let capacity = allocation.believed_capacity();
    let mut estimator = FaultEstimator::new(
        &c.fault_estimation,
        &nominal,
        &thrusters,
        capacity,
        c.dt,
        c.seed,
    )?;
    if let FaultEstimator::Motion(m) = &mut estimator {
        m.set_smoothing(motion_smoothing(&c.sensors), c.dt);
    }
    let g = &c.guidance;
    let path = if g.reference == ReferenceKind::Saturated {
        PathEnvelope::of(&c.trajectory, c.t_final)
    } else {
        PathEnvelope {
            v: SVector::zeros(),
            a: SVector::zeros(),
        }
    };
    let (controller, default_region): (Box<dyn Controller<N, M, V>>, Vec<f64>) = match &c.controller
    {
        ControllerConfig::Backstepping(s) => (
            Box::new(
                Backstepping::new(s.clone(), nominal, thrusters.clone(), c.dt)?
                    .with_guidance(g, &capacity, &path),
            ),
            s.eps1.clone(),
        ),
        ControllerConfig::ComputedTorque(s) => {
            let r = match c.region.is_empty() {
                true => vec![f64::INFINITY; N],
                false => c.region.clone(),
            };
            (
                Box::new(
                    ComputedTorque::new(s.clone(), nominal, thrusters.clone(), c.dt)?
                        .with_guidance(g, &capacity, &path),
                ),
                r,
            )
        }
        ControllerConfig::Rpf(s) => (
            V::make_rpf(s, nominal, thrusters.clone(), &c.trajectory, c.dt)?,
            s.eps.clone(),
        ),
    };
    let region = if c.region.is_empty() {
        default_region
    } else {
        c.region.clone()
    };
    if region.len() != N {
        return Err(AuvError::invalid(
            "region",
            format!("{} values", region.len()),
            format!("{N} values"),
        ));
    }
    let current = GaussMarkovCurrent::new(c.current.clone(), c.seed)?;
    let dynamics = ThrusterDynamics::<M>::new(&c.thrusters.dynamics, c.dt)?;
    let (sensing, navigation) = build_sensing::<N, V>(c, &noise, &plant)?;
    Ok(ClosedLoop {
        exact_sensing: !c.sensors.is_kit() && noise.iter().all(|s| *s == 0.0),
        seed: c.seed,
        sensing,
        navigation,
        plant,
        dynamics_expected: dynamics.clone(),
        dynamics,
        controller,
        allocation,
        estimator,
        desired_derivatives: g.reference == ReferenceKind::Saturated,
        recovery_window: c.recovery_window,
        thrusters,
        faults,
        current,
        trajectory: c.trajectory.clone(),
        dt: c.dt,
        substeps: c.substeps,
        t_final: c.t_final,
        x0: PlantState { eta: eta0, nu: nu0 },
        region: SVector::from_column_slice(&region),
        t_transient: c.t_transient,
        limits: DivergenceLimits::default(),
        attitude,
        passive_range,
    })
}

/// The sensing and navigation stages of a scenario: perfect sensing with `eta_noise_std`, or a
/// kit (6-DOF vehicles only) with its filter on the nominal model.
pub fn build_sensing<const N: usize, V: Vehicle<N>>(
    c: &ScenarioConfig,
    noise: &SVector<f64, N>,
    plant: &V,
) -> Result<(Sensing<N>, Navigation<N, V>)> {
    match &c.sensors {
        SensingConfig::Perfect => {
            if !c.sensor_faults.is_empty() {
                return Err(AuvError::invalid(
                    "sensor_faults",
                    format!("{} faults", c.sensor_faults.len()),
                    "no sensor faults with perfect sensing (give the scenario a sensor kit, \
                     `sensors`)",
                ));
            }
            Ok((
                Sensing::Perfect {
                    eta_noise_std: *noise,
                    rng: sim::noise_rng(c.seed),
                },
                Navigation::PassThrough,
            ))
        }
        SensingConfig::Kit(kit) => {
            if N != 6 {
                return Err(AuvError::Unsupported(format!(
                    "a sensor kit needs a 6-DOF vehicle; this vehicle has {N} DOF (use \
                     sensors = \"perfect\")"
                )));
            }
            if noise.iter().any(|s| *s != 0.0) {
                return Err(AuvError::invalid(
                    "eta_noise_std",
                    format!("{:?}", noise.as_slice()),
                    "no eta_noise_std with a sensor kit (the kit's sensors carry the noise)",
                ));
            }
            kit.validate(c.dt, (f64::NEG_INFINITY, f64::INFINITY))?;
            let sensing = SensorKit::new(kit, &c.sensor_faults, c.dt, c.seed)?;
            let nominal = plant.scaled(c.uncertainty)?;
            Ok((
                Sensing::Kit(Box::new(sensing)),
                Navigation::Filter(Box::new(NavFilter::new(kit, nominal, c.dt))),
            ))
        }
    }
}

/// Sentences about a scenario's sensing that are legal but probably not meant (a DVL that
/// never has bottom lock along the path), for `simulate` to emit as warnings.
pub fn sensing_warnings(c: &ScenarioConfig) -> Result<Vec<String>> {
    match &c.sensors {
        SensingConfig::Perfect => Ok(Vec::new()),
        SensingConfig::Kit(_) if c.vehicle.dof() != 6 => Ok(Vec::new()),
        SensingConfig::Kit(kit) => {
            // the path's depth range, sampled at 1 s and at the start
            let n = c.t_final.max(0.0).ceil() as usize;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            if c.eta0.len() == 6 {
                lo = c.eta0[2];
                hi = c.eta0[2];
            }
            for k in 0..=n.min(100_000) {
                let e: SVector<f64, 6> = c.trajectory.eval(k as f64);
                lo = lo.min(e[2]);
                hi = hi.max(e[2]);
            }
            kit.validate(c.dt, (lo, hi))
        }
    }
}

/// Validate a scenario and build its simulation.
pub fn build(c: &ScenarioConfig) -> Result<AnySim> {
    each_size!(&c.vehicle, c.thrusters.count(), |v, N, M| Ok(AnySim::from(
        build_typed::<N, M, _>(c, v)?
    )))
}

/// Run a scenario; the seed of the config is used.
pub fn run_scenario(
    c: &ScenarioConfig,
    want_log: bool,
    interrupt: &dyn Fn() -> bool,
) -> Result<(Summary, Option<Log>)> {
    run_scenario_logged(c, usize::from(want_log), interrupt)
}

/// Run a scenario keeping one log row in `log_every` (0: no log); the log is sized first
/// (an error, not an abort, if it does not fit in memory).
pub fn run_scenario_logged(
    c: &ScenarioConfig,
    log_every: usize,
    interrupt: &dyn Fn() -> bool,
) -> Result<(Summary, Option<Log>)> {
    let mut s = build(c)?;
    s.run_logged(log_every, interrupt)
}

/// An open-loop run (plant only) as data.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopConfig {
    pub vehicle: VehicleConfig,
    pub thrusters: ThrusterConfig,
    #[serde(default)]
    pub faults: Vec<FaultProfile>,
    #[serde(default = "CurrentParams::none")]
    pub current: CurrentParams,
    pub eta0: Vec<f64>,
    #[serde(default)]
    pub nu0: Vec<f64>,
    #[serde(default = "default_dt")]
    pub dt: f64,
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    #[serde(default)]
    pub seed: u64,
}

/// Parse an open-loop config from JSON.
pub fn parse_open_loop(json: &str) -> Result<OpenLoopConfig> {
    let de = &mut serde_json::Deserializer::from_str(json);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        AuvError::Parse(format!("at `{path}`: {}", e.into_inner()))
    })
}

fn open_typed<const N: usize, const M: usize, V: Vehicle<N>>(
    c: &OpenLoopConfig,
    v: V,
    u_cmd: &[f64],
) -> Result<(Log, Vec<f64>, Status)> {
    check_positive("dt", c.dt)?;
    if c.substeps == 0 || c.substeps > 1000 {
        return Err(AuvError::invalid(
            "substeps",
            c.substeps,
            "an integer in 1..=1000",
        ));
    }
    let thr = build_thrusters::<N, M>(&c.thrusters)?;
    let faults = build_faults::<M>(&c.faults)?.within_limits(&thr.limits);
    check_vec("eta0", &c.eta0, N)?;
    let eta0 = SVector::<f64, N>::from_column_slice(&c.eta0);
    if N == 6 && eta0[4].cos().abs() < 1e-3 {
        return Err(AuvError::invalid(
            "eta0[4]",
            eta0[4],
            "a pitch angle away from ±pi/2 (Euler ZYX singularity)",
        ));
    }
    let nu0 = vec_or::<N>("nu0", &c.nu0, SVector::zeros())?;
    for (i, x) in u_cmd.iter().enumerate() {
        if !x.is_finite() {
            check_finite(&format!("u_cmd[{}][{}]", i / M, i % M), *x)?;
        }
    }
    let mut cur = GaussMarkovCurrent::new(c.current.clone(), c.seed)?;
    let mut dynamics = ThrusterDynamics::<M>::new(&c.thrusters.dynamics, c.dt)?;
    let (log, x, st) = sim::open_loop(
        &v,
        &thr,
        dynamics.as_mut(),
        &faults,
        &mut cur,
        PlantState { eta: eta0, nu: nu0 },
        u_cmd,
        c.dt,
        c.substeps,
    )?;
    let mut xf: Vec<f64> = x.eta.iter().cloned().collect();
    xf.extend(x.nu.iter());
    Ok((log, xf, st))
}

/// Run the open-loop plant: `u_cmd` is row-major (steps × thrusters).
pub fn run_open_loop(c: &OpenLoopConfig, u_cmd: &[f64]) -> Result<(Log, Vec<f64>, Status)> {
    each_size!(&c.vehicle, c.thrusters.count(), |v, N, M| open_typed::<
        N,
        M,
        _,
    >(c, v, u_cmd))
}

/// ẋ = [η̇, ν̇] of Eq. 1 for one state (single derivative evaluation, for cross-checks).
pub fn plant_derivative(
    vehicle: &VehicleConfig,
    eta: &[f64],
    nu: &[f64],
    tau: &[f64],
    vc_earth: &[f64; 3],
) -> Result<Vec<f64>> {
    fn typed<const N: usize, V: Vehicle<N>>(
        v: &V,
        eta: &[f64],
        nu: &[f64],
        tau: &[f64],
        vc: &[f64; 3],
    ) -> Result<Vec<f64>> {
        check_vec("eta", eta, N)?;
        check_vec("nu", nu, N)?;
        check_vec("tau", tau, N)?;
        let x = PlantState {
            eta: SVector::<f64, N>::from_column_slice(eta),
            nu: SVector::from_column_slice(nu),
        };
        let d = crate::plant::derivative(
            v,
            &x,
            &SVector::from_column_slice(tau),
            &nalgebra::Vector3::from(*vc),
        )?;
        let mut out: Vec<f64> = d.eta.iter().cloned().collect();
        out.extend(d.nu.iter());
        // a finite state can still overflow f64 (e.g. |nu| ~ 1e200 squared in the damping):
        // that is an error naming the state, never an inf or NaN handed back
        if let Some(i) = out.iter().position(|x| !x.is_finite()) {
            let part = if i < N { "eta_dot" } else { "nu_dot" };
            return Err(AuvError::invalid(
                "nu",
                format!("{nu:?} (with eta = {eta:?}, tau = {tau:?})"),
                format!(
                    "a state whose derivative is finite in float64 ({part}[{}] = {}: the \
                     magnitudes overflow)",
                    i % N,
                    out[i]
                ),
            ));
        }
        Ok(out)
    }
    match vehicle {
        VehicleConfig::Fossen6(p) => typed(&Fossen6::new(p.clone())?, eta, nu, tau, vc_earth),
        VehicleConfig::Yaw1(p) => typed(&Yaw1::new(p.clone())?, eta, nu, tau, vc_earth),
    }
}

/// The presets of the core as JSON: vehicles (`odin`, `beaver2`), thruster matrices and the
/// paper's controller settings, so that Python reads them from the one place they are defined.
pub fn presets_json() -> String {
    use crate::control::backstepping::BacksteppingSettings as Bs;
    let odin_b = crate::actuation::thrusters::odin_b();
    let b_rows: Vec<Vec<f64>> = (0..6)
        .map(|i| (0..8).map(|j| odin_b[(i, j)]).collect())
        .collect();
    let bb = crate::actuation::thrusters::beaver2_b();
    serde_json::json!({
        "vehicles": {
            "odin": VehicleConfig::Fossen6(Fossen6Params::odin()),
            "beaver2": VehicleConfig::Yaw1(Yaw1Params::beaver2()),
        },
        "thrusters": {
            "odin": {"b": b_rows, "u_min": vec![-200.0; 8], "u_max": vec![200.0; 8], "rate_min": vec![-100.0; 8], "rate_max": vec![100.0; 8]},
            "beaver2": {"b": [[bb[0], bb[1]]], "u_min": vec![-30.0; 2], "u_max": vec![30.0; 2], "rate_min": vec![-60.0; 2], "rate_max": vec![60.0; 2]},
        },
        "controllers": {
            "backstepping_odin": ControllerConfig::Backstepping(Bs::odin()),
            "backstepping_beaver2": ControllerConfig::Backstepping(Bs::beaver2()),
            "rpf_odin": ControllerConfig::Rpf(RpfSettings::paper()),
            "computed_torque_odin": ControllerConfig::ComputedTorque(ComputedTorqueSettings::critically_damped(6, 1.5)),
            "computed_torque_beaver2": ControllerConfig::ComputedTorque(ComputedTorqueSettings::critically_damped(1, 1.5)),
        },
        "current": CurrentParams::default(),
        "attitude_limits": AttitudeLimitsConfig::default(),
        // the thrust sensor's default noise, a share of the thrusters' mean range
        "thrust_noise_share": crate::estimation::THRUST_NOISE_SHARE,
        // the paper's trajectories (the defaults of the Python dataclasses), keyed by kind
        "trajectories": {
            "ellipse": Trajectory::paper_ellipse(),
            "eight": Trajectory::paper_eight(),
            "yaw_exp": Trajectory::paper_yaw_exp(),
            "yaw_two_step": Trajectory::paper_yaw_two_step(),
        },
        // the paper's form and the recommended beyond-the-paper settings of the pipeline
        "pipeline": {
            "paper": {
                "allocation": AllocationConfig::Paper,
                "fault_estimation": FaultEstimationConfig::None,
                "guidance": GuidanceConfig::default(),
            },
            "robust": {
                "allocation": AllocationConfig::constrained(),
                "fault_estimation": FaultEstimationConfig::thruster_feedback(),
                "guidance": GuidanceConfig::robust(),
            },
        },
    })
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kit(dvl: f64, usbl: f64, gnss: f64) -> SensingConfig {
        let dvl = format!(
            r#"{{"rate": {dvl}, "latency": 0.0, "std_fixed": 0.01, "std_proportional": 0.0,
                "max_velocity": 3.0, "min_altitude": 0.1, "max_altitude": 100.0,
                "dropout_probability": 0.0}}"#
        );
        let usbl = format!(
            r#"{{"rate": {usbl}, "latency": 0.0, "std_fixed": 0.1, "std_slant": 0.0,
                "outlier_probability": 0.0, "outlier_std": 1.0}}"#
        );
        let gnss = format!(r#"{{"rate": {gnss}, "latency": 0.0, "std": 1.0, "max_depth": 1.0}}"#);
        serde_json::from_str(&format!(
            r#"{{"kind": "kit", "dvl": {dvl}, "usbl": {usbl}, "gnss": {gnss}}}"#
        ))
        .unwrap()
    }

    /// The motion estimator's smoothing with a kit is two periods of its velocity aid: the
    /// DVL's (8 Hz: 0.25 s), without a DVL the fastest position aid's (USBL 2 Hz beside GNSS
    /// 1 Hz: 1 s); none with perfect sensing or without any aid.
    #[test]
    fn motion_smoothing_is_two_periods_of_the_velocity_aid() {
        assert_eq!(motion_smoothing(&SensingConfig::Perfect), 0.0);
        assert!((motion_smoothing(&kit(8.0, 1.0, 0.0)) - 0.25).abs() < 1e-12);
        assert!((motion_smoothing(&kit(0.0, 2.0, 1.0)) - 1.0).abs() < 1e-12);
        assert_eq!(motion_smoothing(&kit(0.0, 0.0, 0.0)), 0.0);
    }
}
