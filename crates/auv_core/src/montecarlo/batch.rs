//! Running a batch: the per-run record, the options and controls, the results.

use super::dispersion::{parse_dispersions, Compiled, Dispersion, Dist, INTEGER_FIELDS};
use super::path::{parse_path, set_at, Seg};
use super::seeding::{run_rng, run_seed};
use crate::config::{self, ScenarioConfig};
use crate::error::{AuvError, Result};
use crate::metrics::{MetricKind, MetricValue};
use crate::sim::{DivergenceKind, Log, Status, Summary};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Largest number of DOF a record holds (6-DOF vehicles; 1-DOF ones use the first entry).
pub const MAX_DOF: usize = 6;

/// How a Monte Carlo run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum RunStatus {
    /// Reached t_final.
    Finished = 0,
    /// A state or command left its range (see the run's message).
    Diverged = 1,
    /// The perturbed scenario did not validate (see the run's message); not run.
    Invalid = 2,
    /// Stopped (or not started) because the batch was cancelled.
    Interrupted = 3,
    /// A bug in the core (a panic) during this run.
    Error = 4,
    /// The vehicle's attitude left its range (see the run's message and `capsize_time`).
    Capsized = 5,
}

impl RunStatus {
    /// Names in the order of the codes.
    pub const NAMES: [&'static str; 6] = [
        "finished",
        "diverged",
        "invalid",
        "interrupted",
        "error",
        "capsized",
    ];

    /// The name of the status.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// f64 slots a metric of `kind` takes in a [`RunRecord`]: [`MAX_DOF`] for a per-DOF vector,
/// else 1.
pub const fn metric_slots(kind: MetricKind) -> usize {
    match kind {
        MetricKind::PerDof => MAX_DOF,
        MetricKind::Scalar | MetricKind::Count | MetricKind::Flag => 1,
    }
}

/// Number of metrics of a record: those of [`Summary::METRICS`].
pub const N_METRICS: usize = Summary::METRICS.len();

/// The slot layout, computed once (at compile time) from the summary's description: the
/// offset of each metric in [`RunRecord::metrics`], and the number of slots.
const LAYOUT: ([usize; N_METRICS], usize) = {
    let mut off = [0; N_METRICS];
    let mut at = 0;
    let mut j = 0;
    while j < N_METRICS {
        off[j] = at;
        at += metric_slots(Summary::METRICS[j].1);
        j += 1;
    }
    (off, at)
};

/// Offset of each metric of [`Summary::METRICS`] in [`RunRecord::metrics`]: back to back in
/// the summary's order.
pub const METRIC_OFFSETS: [usize; N_METRICS] = LAYOUT.0;

/// f64 slots of the metrics of a record.
pub const METRIC_SLOTS: usize = LAYOUT.1;

/// The metrics of a run that did not run: NaN, except counts 0 and flags false.
const EMPTY_METRICS: [f64; METRIC_SLOTS] = {
    let mut m = [f64::NAN; METRIC_SLOTS];
    let mut j = 0;
    while j < N_METRICS {
        if matches!(Summary::METRICS[j].1, MetricKind::Count | MetricKind::Flag) {
            m[METRIC_OFFSETS[j]] = 0.0;
        }
        j += 1;
    }
    m
};

/// Names of the divergence kinds, indexed by [`RunRecord::diverged_kind_code`].
pub const DIVERGED_KIND_NAMES: [&str; 3] = ["none", "numerical", "physical"];

/// The summary of one run: fixed size (no heap), the unit of Monte Carlo output. It carries
/// every metric of [`Summary`], whatever they are, in f64 slots laid out by
/// [`METRIC_OFFSETS`]; NaN (counts 0, flags false) for runs that did not run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunRecord {
    /// Run index within the whole study.
    pub index: u64,
    pub status: RunStatus,
    /// Time (s) of divergence (NaN unless diverged).
    pub diverged_t: f64,
    /// What diverged (None unless diverged).
    pub diverged_kind: Option<DivergenceKind>,
    /// The metrics of [`Summary::METRICS`], metric `j` at `METRIC_OFFSETS[j]`: a scalar as
    /// is, a count as a float (exact below 2^53), a flag as 0 or 1, a per-DOF vector in
    /// [`MAX_DOF`] slots (the first `n_dof` used, NaN after). Read them with
    /// [`RunRecord::value`] or [`RunRecord::get`].
    pub metrics: [f64; METRIC_SLOTS],
}

impl RunRecord {
    fn empty(index: u64, status: RunStatus) -> Self {
        RunRecord {
            index,
            status,
            diverged_t: f64::NAN,
            diverged_kind: None,
            metrics: EMPTY_METRICS,
        }
    }

    fn from_summary(index: u64, s: &Summary) -> (Self, Option<String>) {
        let (status, diverged_t, diverged_kind, msg) = match &s.status {
            Status::Finished => (RunStatus::Finished, f64::NAN, None, None),
            Status::Diverged { t, kind, .. } => (
                RunStatus::Diverged,
                *t,
                Some(*kind),
                Some(s.status.message()),
            ),
            Status::Capsized { .. } => (
                RunStatus::Capsized,
                f64::NAN,
                None,
                Some(s.status.message()),
            ),
            Status::Interrupted { .. } => (RunStatus::Interrupted, f64::NAN, None, None),
        };
        let mut metrics = [f64::NAN; METRIC_SLOTS];
        for ((_, v), &off) in s.metrics().zip(&METRIC_OFFSETS) {
            match v {
                MetricValue::Scalar(x) => metrics[off] = x,
                MetricValue::Count(c) => metrics[off] = c as f64,
                MetricValue::Flag(b) => metrics[off] = f64::from(u8::from(b)),
                MetricValue::PerDof(a) => {
                    debug_assert!(a.len() <= MAX_DOF, "{} DOF", a.len());
                    for (d, x) in metrics[off..off + MAX_DOF].iter_mut().zip(a) {
                        *d = *x;
                    }
                }
            }
        }
        let r = RunRecord {
            index,
            status,
            diverged_t,
            diverged_kind,
            metrics,
        };
        (r, msg)
    }

    /// The slots of metric `j` of [`Summary::METRICS`] (one, or [`MAX_DOF`] for a per-DOF one).
    pub fn slots(&self, j: usize) -> &[f64] {
        let off = METRIC_OFFSETS[j];
        &self.metrics[off..off + metric_slots(Summary::METRICS[j].1)]
    }

    /// Metric `j` of [`Summary::METRICS`] (a per-DOF vector with its [`MAX_DOF`] slots).
    pub fn value(&self, j: usize) -> MetricValue<'_> {
        let x = self.slots(j);
        match Summary::METRICS[j].1 {
            MetricKind::Scalar => MetricValue::Scalar(x[0]),
            MetricKind::Count => MetricValue::Count(x[0] as u64),
            MetricKind::Flag => MetricValue::Flag(x[0] != 0.0),
            MetricKind::PerDof => MetricValue::PerDof(x),
        }
    }

    /// A metric by name.
    pub fn get(&self, name: &str) -> Option<MetricValue<'_>> {
        Summary::METRICS
            .iter()
            .position(|m| m.0 == name)
            .map(|j| self.value(j))
    }

    /// 0 (none), 1 (numerical) or 2 (physical): an index into [`DIVERGED_KIND_NAMES`].
    pub fn diverged_kind_code(&self) -> u8 {
        match self.diverged_kind {
            None => 0,
            Some(DivergenceKind::Numerical) => 1,
            Some(DivergenceKind::Physical) => 2,
        }
    }
}

/// Options of a batch run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Worker threads (None: rayon's default, one per core).
    pub threads: Option<usize>,
    /// Keep the full log of these run indices (those within the batch's range).
    pub log_indices: Vec<u64>,
    /// Keep one log row in `log_every` in those logs (0 or 1: every step).
    pub log_every: usize,
}

/// The ways out of a Monte Carlo table too large for memory, for the error message.
pub const TABLE_HINT: &str = "run the study into a store (monte_carlo(..., store=DIR), \
     records stream to disk shard by shard) or run fewer runs per call (chunk_size)";

/// Shared controls of a running batch: set `cancel` to stop it (runs in flight stop within
/// 2000 steps, the rest are recorded as interrupted); `done` counts finished runs.
#[derive(Debug, Default)]
pub struct Control {
    pub cancel: AtomicBool,
    pub done: AtomicUsize,
}

/// The output of a batch: records in index order.
#[derive(Debug, Default)]
pub struct BatchResult {
    pub records: Vec<RunRecord>,
    /// Sampled dispersion values, row-major (runs × dispersions): the value written for
    /// uniform/normal (rounded for integer fields); for choice the chosen value if it is a
    /// number (booleans 0/1), else its index in `values`.
    pub samples: Vec<f64>,
    /// (index, message) of the runs that did not finish (invalid, diverged, error), in order.
    pub messages: Vec<(u64, String)>,
    /// Full logs of the runs asked for: (index, summary, log), in index order.
    pub logs: Vec<(u64, Summary, Log)>,
    /// DOF of the base scenario (entries of the per-DOF metrics that are used).
    pub n_dof: usize,
    /// Whether the batch was cancelled.
    pub cancelled: bool,
}

impl BatchResult {
    /// Number of runs with each status, in the order of [`RunStatus::NAMES`].
    pub fn counts(&self) -> [usize; 5] {
        let mut c = [0; 5];
        for r in &self.records {
            c[r.status as usize] += 1;
        }
        c
    }
}

/// What one run produces.
#[derive(Debug)]
pub struct RunOutput {
    pub record: RunRecord,
    /// Sampled dispersion values (see [`BatchResult::samples`]).
    pub samples: Vec<f64>,
    /// Why the run did not finish (invalid, diverged, error).
    pub message: Option<String>,
    /// Summary and log, if asked.
    pub log: Option<(Summary, Log)>,
}

/// Changes a run's built simulation before it runs, given its (perturbed) scenario: e.g.
/// replaces the controller by one written in Rust (`Sync`: the runs share it across threads).
pub type Customize = dyn Fn(&ScenarioConfig, &mut config::AnySim) -> Result<()> + Sync;

/// A scenario template and its dispersions, validated.
#[derive(Clone, Debug)]
pub struct Batch {
    template: Value,
    dispersions: Vec<Compiled>,
    /// Seed of the study.
    pub seed: u64,
    /// DOF of the base scenario.
    pub n_dof: usize,
    /// Control steps and thrusters of the base scenario (size a requested per-run log).
    n_steps: usize,
    n_thrusters: usize,
}

impl Batch {
    /// Validate the base scenario (it must build) and the dispersions (distributions, and
    /// paths that resolve in the base scenario after the earlier dispersions are applied).
    pub fn new(scenario_json: &str, dispersions: &[Dispersion], seed: u64) -> Result<Batch> {
        let cfg = config::parse_scenario(scenario_json)?;
        let base = config::build(&cfg)?;
        let (n_steps, n_thrusters) = (base.n_steps(), base.dims().1);
        // The canonical form (every field present, defaults filled in) if it reads back the
        // same; else the JSON as given (e.g. non-finite numbers, which JSON cannot hold).
        let canonical = serde_json::to_value(&cfg).ok().filter(|v| {
            serde_json::from_value::<ScenarioConfig>(v.clone()).ok() == Some(cfg.clone())
        });
        let template = match canonical {
            Some(v) => v,
            None => serde_json::from_str(scenario_json)
                .map_err(|e| AuvError::Parse(format!("scenario: {e}")))?,
        };
        let mut probe = template.clone();
        let mut compiled = Vec::with_capacity(dispersions.len());
        for (k, d) in dispersions.iter().enumerate() {
            let name = format!("dispersions[{k}]");
            d.dist.validate(&name)?;
            let segs = parse_path(&d.path)?;
            set_at(&mut probe, &segs, 0, &segs, &d.dist.representative(), false)
                .map_err(|why| AuvError::invalid(format!("{name}.path"), &d.path, why))?;
            let integer = matches!(segs.last(), Some(Seg::Key(k)) if INTEGER_FIELDS.contains(&k.as_str()))
                && !matches!(d.dist, Dist::Choice { .. });
            compiled.push(Compiled {
                path: d.path.clone(),
                segs,
                dist: d.dist.clone(),
                integer,
            });
        }
        Ok(Batch {
            template,
            dispersions: compiled,
            seed,
            n_dof: cfg.vehicle.dof(),
            n_steps,
            n_thrusters,
        })
    }

    /// Bytes `run(start_index, n_runs, opts, ..)` needs up front: (the records and samples,
    /// the requested logs, sized by the base scenario's horizon).
    pub fn bytes_needed(&self, start_index: u64, n_runs: usize, opts: &RunOptions) -> (u128, u128) {
        use crate::memory::bytes;
        let row = std::mem::size_of::<RunRecord>() + 8 * self.dispersions.len();
        let end = start_index.saturating_add(n_runs as u64);
        let mut li = opts.log_indices.clone();
        li.sort_unstable();
        li.dedup();
        let n_logs = li.iter().filter(|&&i| i >= start_index && i < end).count();
        let rows = self.n_steps.div_ceil(opts.log_every.max(1));
        let log = Log::bytes(
            &crate::sim::closed_loop_columns(self.n_dof, self.n_thrusters),
            rows,
        );
        (
            bytes(n_runs as u128, row as u128),
            bytes(n_logs as u128, log),
        )
    }

    /// Check, before any run, that the requested logs and `copies` copies of the records of
    /// `run(start_index, n_runs, opts, ..)` fit in memory ([`crate::memory::check`]).
    pub fn check_memory(
        &self,
        start_index: u64,
        n_runs: usize,
        opts: &RunOptions,
        copies: u128,
    ) -> Result<()> {
        let (records, logs) = self.bytes_needed(start_index, n_runs, opts);
        if logs > 0 {
            crate::memory::check(
                "the requested per-run logs",
                logs,
                "ask for fewer log_indices, keep one row in N with log_every=N, or shorten \
                 t_final",
            )?;
        }
        crate::memory::check(
            &format!("the records of {n_runs} runs and the requested logs"),
            records.saturating_mul(copies).saturating_add(logs),
            TABLE_HINT,
        )
    }

    /// Number of dispersions.
    pub fn n_dispersions(&self) -> usize {
        self.dispersions.len()
    }

    /// Paths of the dispersions, in order.
    pub fn paths(&self) -> Vec<String> {
        self.dispersions.iter().map(|d| d.path.clone()).collect()
    }

    /// The perturbed scenario of run `index` as JSON, and its sampled values. Errs only if a
    /// path does not resolve (e.g. after a choice changed the structure); the scenario itself
    /// may still be invalid.
    pub fn scenario_value(&self, index: u64) -> (std::result::Result<Value, String>, Vec<f64>) {
        let mut v = self.template.clone();
        if let Value::Object(m) = &mut v {
            m.insert("seed".into(), Value::from(run_seed(self.seed, index)));
        }
        let mut rng = run_rng(self.seed, index);
        let mut samples = Vec::with_capacity(self.dispersions.len());
        let mut err = None;
        for d in &self.dispersions {
            let (val, rec) = d.draw(&mut rng);
            samples.push(rec);
            if err.is_none() {
                if let Err(why) = set_at(&mut v, &d.segs, 0, &d.segs, &val, false) {
                    err = Some(format!("dispersion `{}`: {why}", d.path));
                }
            }
        }
        match err {
            Some(e) => (Err(e), samples),
            None => (Ok(v), samples),
        }
    }

    /// The perturbed scenario of run `index` as a JSON string (see [`Batch::scenario_value`]).
    pub fn scenario_json(&self, index: u64) -> Result<(String, Vec<f64>)> {
        let (v, s) = self.scenario_value(index);
        let v = v.map_err(|why| AuvError::invalid("dispersion path", index, why))?;
        Ok((v.to_string(), s))
    }

    /// Run one index (with its log if `want_log`).
    pub fn run_one(&self, index: u64, want_log: bool, interrupt: &dyn Fn() -> bool) -> RunOutput {
        self.run_one_logged(index, usize::from(want_log), interrupt, None)
    }

    /// Run one index keeping one log row in `log_every` (0: no log), with the built
    /// simulation passed through `customize` before it runs (e.g. to put in a controller
    /// written in Rust); an error of `customize` records the run as invalid with its message.
    pub fn run_one_logged(
        &self,
        index: u64,
        log_every: usize,
        interrupt: &dyn Fn() -> bool,
        customize: Option<&Customize>,
    ) -> RunOutput {
        let (v, samples) = self.scenario_value(index);
        let cfg = v.and_then(|v| {
            serde_path_to_error::deserialize::<_, ScenarioConfig>(v).map_err(|e| {
                let path = e.path().to_string();
                format!("could not read scenario: at `{path}`: {}", e.into_inner())
            })
        });
        let built = cfg.and_then(|c| {
            let mut sim = config::build(&c).map_err(|e| e.to_string())?;
            if let Some(f) = customize {
                f(&c, &mut sim).map_err(|e| e.to_string())?;
            }
            Ok(sim)
        });
        match built {
            Ok(sim) => self.run_built(index, sim, samples, log_every, interrupt),
            Err(msg) => RunOutput {
                record: RunRecord::empty(index, RunStatus::Invalid),
                samples,
                message: Some(msg),
                log: None,
            },
        }
    }

    fn run_built(
        &self,
        index: u64,
        mut sim: config::AnySim,
        samples: Vec<f64>,
        log_every: usize,
        interrupt: &dyn Fn() -> bool,
    ) -> RunOutput {
        let (summary, log) = match sim.run_logged(log_every, interrupt) {
            Ok(r) => r,
            // the only error of a built run: its requested log does not fit in memory
            Err(e) => {
                return RunOutput {
                    record: RunRecord::empty(index, RunStatus::Error),
                    samples,
                    message: Some(e.to_string()),
                    log: None,
                }
            }
        };
        let (rec, msg) = RunRecord::from_summary(index, &summary);
        RunOutput {
            record: rec,
            samples,
            message: msg,
            log: log.map(|l| (summary, l)),
        }
    }

    /// Run indices `start_index .. start_index + n_runs` in parallel.
    pub fn run(
        &self,
        start_index: u64,
        n_runs: usize,
        opts: &RunOptions,
        control: &Control,
    ) -> Result<BatchResult> {
        self.run_with(start_index, n_runs, opts, control, None)
    }

    /// [`Batch::run`], each run's simulation passed through `customize` (see
    /// [`Batch::run_one_logged`]) before it runs.
    pub fn run_with(
        &self,
        start_index: u64,
        n_runs: usize,
        opts: &RunOptions,
        control: &Control,
        customize: Option<&Customize>,
    ) -> Result<BatchResult> {
        if opts.threads == Some(0) {
            return Err(AuvError::invalid("threads", 0, "a number of threads >= 1"));
        }
        if start_index.checked_add(n_runs as u64).is_none() {
            return Err(AuvError::invalid(
                "start_index",
                start_index,
                "start_index + n_runs < 2^64",
            ));
        }
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(t) = opts.threads {
            builder = builder.num_threads(t);
        }
        let pool = builder
            .build()
            .map_err(|e| AuvError::Unsupported(format!("cannot start the thread pool: {e}")))?;
        self.check_memory(start_index, n_runs, opts, 1)?;
        let logs = Mutex::new(Vec::new());
        let interrupt = || control.cancel.load(Ordering::Relaxed);
        let one = |k: usize| {
            let index = start_index + k as u64;
            if control.cancel.load(Ordering::Relaxed) {
                let samples = self.scenario_value(index).1;
                return (
                    RunRecord::empty(index, RunStatus::Interrupted),
                    samples,
                    None,
                );
            }
            let log_every = match opts.log_indices.contains(&index) {
                true => opts.log_every.max(1),
                false => 0,
            };
            let out = catch_unwind(AssertUnwindSafe(|| {
                self.run_one_logged(index, log_every, &interrupt, customize)
            }));
            control.done.fetch_add(1, Ordering::Relaxed);
            match out {
                Ok(RunOutput {
                    record: rec,
                    samples,
                    message: msg,
                    log,
                }) => {
                    if let Some((s, l)) = log {
                        logs.lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .push((index, s, l));
                    }
                    (rec, samples, msg)
                }
                Err(p) => {
                    let what = crate::error::panic_message(p.as_ref());
                    let samples = self.scenario_value(index).1;
                    (
                        RunRecord::empty(index, RunStatus::Error),
                        samples,
                        Some(format!("internal error in auvftc core: {what}")),
                    )
                }
            }
        };
        // results are written in place: memory is the records (and samples) themselves
        let nd = self.dispersions.len();
        let what = format!("the records of {n_runs} runs");
        let mut records = crate::memory::vec_with_capacity(n_runs, &what, TABLE_HINT)?;
        records.resize(n_runs, RunRecord::empty(0, RunStatus::Interrupted));
        let mut samples = crate::memory::vec_with_capacity(n_runs * nd, &what, TABLE_HINT)?;
        samples.resize(n_runs * nd, 0.0);
        let messages = Mutex::new(Vec::new());
        let work = |k: usize, rec: &mut RunRecord, smp: &mut [f64]| {
            let (r, s, m) = one(k);
            *rec = r;
            smp.copy_from_slice(&s);
            if let Some(m) = m {
                messages
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push((r.index, m));
            }
        };
        pool.install(|| {
            if nd == 0 {
                records
                    .par_iter_mut()
                    .enumerate()
                    .with_max_len(1)
                    .for_each(|(k, rec)| work(k, rec, &mut []));
            } else {
                records
                    .par_iter_mut()
                    .zip(samples.par_chunks_mut(nd))
                    .enumerate()
                    .with_max_len(1)
                    .for_each(|(k, (rec, smp))| work(k, rec, smp));
            }
        });
        let mut messages = messages.into_inner().unwrap_or_else(|e| e.into_inner());
        messages.sort_by_key(|m| m.0);
        let mut res = BatchResult {
            records,
            samples,
            messages,
            logs: Vec::new(),
            n_dof: self.n_dof,
            cancelled: control.cancel.load(Ordering::Relaxed),
        };
        let mut logs = logs.into_inner().unwrap_or_else(|e| e.into_inner());
        logs.sort_by_key(|l| l.0);
        res.logs = logs;
        Ok(res)
    }
}

/// Parse, validate and run a batch: the one-call entry point.
pub fn monte_carlo(
    scenario_json: &str,
    dispersions_json: &str,
    seed: u64,
    start_index: u64,
    n_runs: usize,
    opts: &RunOptions,
    control: &Control,
) -> Result<BatchResult> {
    let d = parse_dispersions(dispersions_json)?;
    Batch::new(scenario_json, &d, seed)?.run(start_index, n_runs, opts, control)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A short 6-DOF ODIN scenario: the paper's controller on the ellipse, Eq. 27 fault on
    /// thruster 0 and current, 3 s.
    fn scenario(t_final: f64) -> String {
        let p: Value = serde_json::from_str(&config::presets_json()).unwrap();
        let mut faults = vec![json!({"kind": "none"}); 8];
        faults[0] = json!({"kind": "eq27", "onset": 1.0, "final": 0.5, "tau": 10.0});
        json!({
            "name": "mc-test",
            "vehicle": p["vehicles"]["odin"],
            "thrusters": p["thrusters"]["odin"],
            "controller": p["controllers"]["backstepping_odin"],
            "trajectory": {"kind": "ellipse", "a": 6.0, "b": 3.0, "omega": 0.15, "z_ratio": -0.2},
            "eta0": [0.4, 0.4, -0.4, 0.17, 0.17, 0.35],
            "faults": faults,
            "current": p["current"],
            "t_final": t_final,
            "t_transient": 1.0,
            "seed": 7
        })
        .to_string()
    }

    fn disp() -> Vec<Dispersion> {
        serde_json::from_value(json!([
            {"path": "uncertainty", "dist": {"kind": "uniform", "low": 0.5, "high": 1.0}},
            {"path": "faults[0].onset", "dist": {"kind": "normal", "mean": 1.5, "std": 0.5}},
            {"path": "current.w_mean", "dist": {"kind": "choice", "values": [-1.0, -2.0]}},
            {"path": "eta0[2]", "dist": {"kind": "uniform", "low": -0.5, "high": 0.0}},
        ]))
        .unwrap()
    }

    fn bits(r: &BatchResult) -> Vec<u64> {
        let mut v = Vec::new();
        for x in &r.records {
            v.extend([x.index, x.status as u64, u64::from(x.diverged_kind_code())]);
            v.push(x.diverged_t.to_bits());
            v.extend(x.metrics.iter().map(|f| f.to_bits()));
        }
        v.extend(r.samples.iter().map(|f| f.to_bits()));
        v
    }

    /// A scalar or count metric of a record.
    fn num(r: &RunRecord, name: &str) -> f64 {
        match r.get(name) {
            Some(MetricValue::Scalar(x)) => x,
            Some(MetricValue::Count(c)) => c as f64,
            other => panic!("{name}: {other:?}"),
        }
    }

    fn run(b: &Batch, start: u64, n: usize, threads: usize) -> BatchResult {
        let opts = RunOptions {
            threads: Some(threads),
            log_indices: vec![],
            log_every: 1,
        };
        b.run(start, n, &opts, &Control::default()).unwrap()
    }

    #[test]
    fn thread_count_invariance() {
        let b = Batch::new(&scenario(2.0), &disp(), 42).unwrap();
        let one = run(&b, 0, 6, 1);
        let two = run(&b, 0, 6, 2);
        assert_eq!(one.records.len(), 6);
        assert_eq!(bits(&one), bits(&two));
    }

    #[test]
    fn sharding_invariance() {
        let b = Batch::new(&scenario(1.0), &disp(), 3).unwrap();
        let all = run(&b, 0, 10, 2);
        let mut a = run(&b, 0, 5, 1);
        let c = run(&b, 5, 5, 2);
        a.records.extend(c.records);
        a.samples.extend(c.samples);
        assert_eq!(bits(&all), bits(&a));
        assert_eq!(
            all.records.iter().map(|r| r.index).collect::<Vec<_>>(),
            (0..10).collect::<Vec<u64>>()
        );
    }

    #[test]
    fn dispersions_hit_the_right_fields() {
        let b = Batch::new(&scenario(1.0), &disp(), 9).unwrap();
        for i in 0..20 {
            let (v, s) = b.scenario_value(i);
            let v = v.unwrap();
            assert_eq!(v["uncertainty"].as_f64().unwrap(), s[0]);
            assert!((0.5..1.0).contains(&s[0]));
            assert_eq!(v["faults"][0]["onset"].as_f64().unwrap(), s[1]);
            assert_eq!(v["faults"][0]["kind"], "eq27");
            assert_eq!(v["faults"][0]["final"].as_f64().unwrap(), 0.5);
            assert_eq!(v["current"]["w_mean"].as_f64().unwrap(), s[2]);
            assert!(s[2] == -1.0 || s[2] == -2.0);
            assert_eq!(v["eta0"][2].as_f64().unwrap(), s[3]);
            assert_eq!(v["eta0"][1].as_f64().unwrap(), 0.4);
            assert_eq!(v["current"]["mu"].as_f64().unwrap(), 3.0);
            assert_eq!(v["seed"].as_u64().unwrap(), run_seed(9, i));
            // the rest is the base scenario
            let c: ScenarioConfig = serde_json::from_value(v).unwrap();
            assert_eq!(c.t_final, 1.0);
        }
        // the draws differ between runs
        let (_, s0) = b.scenario_value(0);
        let (_, s1) = b.scenario_value(1);
        assert_ne!(s0[0], s1[0]);
    }

    #[test]
    fn wildcard_choice_of_tables_and_integer_fields() {
        let mut one_fault = vec![json!({"kind": "none"}); 8];
        one_fault[3] = json!({"kind": "total", "onset": 0.0});
        let d: Vec<Dispersion> = serde_json::from_value(json!([
            {"path": "faults", "dist": {"kind": "choice", "values": [one_fault]}},
            {"path": "faults[*].onset", "dist": {"kind": "uniform", "low": 0.2, "high": 0.4}},
            {"path": "faults[5]", "dist": {"kind": "choice", "values": [{"kind": "stuck", "onset": 0.1, "value": 5.0}]}},
            {"path": "substeps", "dist": {"kind": "uniform", "low": 1.0, "high": 3.0}},
            {"path": "seed", "dist": {"kind": "choice", "values": [11]}},
        ]))
        .unwrap();
        let b = Batch::new(&scenario(1.0), &d, 1).unwrap();
        let (v, s) = b.scenario_value(4);
        let v = v.unwrap();
        assert_eq!(v["faults"][3]["kind"], "total");
        assert_eq!(v["faults"][3]["onset"].as_f64().unwrap(), s[1]);
        assert_eq!(v["faults"][0]["kind"], "none");
        assert!(v["faults"][0].get("onset").is_none());
        assert_eq!(v["faults"][5]["kind"], "stuck");
        assert_eq!(s[2], 0.0); // choice of a table records its index
        assert!(v["substeps"].is_u64());
        assert_eq!(v["substeps"].as_u64().unwrap() as f64, s[3]);
        assert_eq!(v["seed"].as_u64().unwrap(), 11);
        let r = run(&b, 0, 2, 1);
        assert!(r
            .records
            .iter()
            .all(|x| x.status != RunStatus::Invalid && num(x, "steps") > 0.0));
    }

    #[test]
    fn no_dispersions_runs_differ_by_seed_only() {
        let b = Batch::new(&scenario(1.0), &[], 5).unwrap();
        let r = run(&b, 0, 3, 2);
        assert_eq!(r.samples.len(), 0);
        assert!(r.records.iter().all(|x| x.status == RunStatus::Finished));
        // different current streams give different energies
        assert_ne!(
            num(&r.records[0], "energy_sq"),
            num(&r.records[1], "energy_sq")
        );
        // and run i equals a plain simulation of the base scenario with run_seed(5, i)
        let mut c = config::parse_scenario(&scenario(1.0)).unwrap();
        c.seed = run_seed(5, 1);
        let (s, _) = config::run_scenario(&c, false, &|| false).unwrap();
        assert_eq!(
            s.energy_sq.to_bits(),
            num(&r.records[1], "energy_sq").to_bits()
        );
    }

    #[test]
    fn invalid_values_are_recorded_not_fatal() {
        let d: Vec<Dispersion> = serde_json::from_value(json!([
            {"path": "uncertainty", "dist": {"kind": "uniform", "low": -1.0, "high": 1.0}},
        ]))
        .unwrap();
        let b = Batch::new(&scenario(0.5), &d, 2).unwrap();
        let r = run(&b, 0, 16, 2);
        let c = r.counts();
        assert!(c[RunStatus::Invalid as usize] > 0);
        assert!(c[RunStatus::Finished as usize] > 0);
        assert_eq!(c.iter().sum::<usize>(), 16);
        for (rec, s) in r.records.iter().zip(&r.samples) {
            assert_eq!(rec.status == RunStatus::Invalid, *s <= 0.0);
        }
        let (i, m) = &r.messages[0];
        assert_eq!(r.records[*i as usize].status, RunStatus::Invalid);
        assert!(m.contains("uncertainty"), "{m}");
    }

    #[test]
    fn bad_paths_and_distributions_fail_up_front() {
        let bad = |d: Value| {
            let d: Vec<Dispersion> = serde_json::from_value(d).unwrap();
            Batch::new(&scenario(1.0), &d, 0).unwrap_err().to_string()
        };
        let e = bad(
            json!([{"path": "current.w_meen", "dist": {"kind": "normal", "mean": 0.0, "std": 1.0}}]),
        );
        assert!(e.contains("w_meen") && e.contains("w_mean"), "{e}");
        let e =
            bad(json!([{"path": "eta0[6]", "dist": {"kind": "normal", "mean": 0.0, "std": 1.0}}]));
        assert!(e.contains("6 elements"), "{e}");
        let e =
            bad(json!([{"path": "eta0", "dist": {"kind": "uniform", "low": 1.0, "high": 0.0}}]));
        assert!(e.contains("low <= high"), "{e}");
        let e = bad(json!([{"path": "x]", "dist": {"kind": "choice", "values": [1]}}]));
        assert!(e.contains("dispersion path"), "{e}");
        assert!(parse_dispersions(r#"[{"path": "seed", "dist": {"kind": "beta"}}]"#).is_err());
    }

    #[test]
    fn logs_only_for_indices_asked_and_cancel() {
        let b = Batch::new(&scenario(0.5), &disp(), 1).unwrap();
        let opts = RunOptions {
            threads: Some(2),
            log_indices: vec![2, 99],
            log_every: 1,
        };
        let ctl = Control::default();
        let r = b.run(0, 4, &opts, &ctl).unwrap();
        assert_eq!(ctl.done.load(Ordering::Relaxed), 4);
        assert_eq!(r.logs.len(), 1);
        assert_eq!(r.logs[0].0, 2);
        assert_eq!(r.logs[0].2.len as f64, num(&r.records[2], "steps"));
        let ctl = Control::default();
        ctl.cancel.store(true, Ordering::Relaxed);
        let r = b.run(0, 4, &opts, &ctl).unwrap();
        assert!(r.cancelled);
        assert!(r.records.iter().all(|x| x.status == RunStatus::Interrupted));
    }

    #[test]
    fn the_scenario_json_reads_back_exactly() {
        // a run is reproducible from its JSON (e.g. through Python's `simulate`): needs
        // correctly rounded float parsing (serde_json's `float_roundtrip`)
        let b = Batch::new(&scenario(1.0), &disp(), 17).unwrap();
        for i in 0..300 {
            let (v, _) = b.scenario_value(i);
            let direct: ScenarioConfig = serde_json::from_value(v.unwrap()).unwrap();
            let (js, _) = b.scenario_json(i).unwrap();
            assert_eq!(config::parse_scenario(&js).unwrap(), direct, "run {i}");
        }
    }

    /// The record's value of a metric equals the summary's (per-DOF: padded with NaN).
    fn same_metric(rec: MetricValue<'_>, sum: MetricValue<'_>) -> bool {
        match (rec, sum) {
            (MetricValue::Scalar(a), MetricValue::Scalar(b)) => a.to_bits() == b.to_bits(),
            (MetricValue::Count(a), MetricValue::Count(b)) => a == b,
            (MetricValue::Flag(a), MetricValue::Flag(b)) => a == b,
            (MetricValue::PerDof(a), MetricValue::PerDof(b)) => {
                a.len() == MAX_DOF
                    && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
                    && a[b.len()..].iter().all(|x| x.is_nan())
            }
            _ => false,
        }
    }

    #[test]
    fn records_carry_every_summary_metric() {
        let b = Batch::new(&scenario(2.0), &disp(), 8).unwrap();
        for i in 0..4 {
            let out = b.run_one(i, true, &|| false);
            let (s, _) = out.log.unwrap();
            assert_eq!(s.metrics().count(), N_METRICS);
            for (j, (name, v)) in s.metrics().enumerate() {
                assert!(same_metric(out.record.value(j), v), "run {i}: {name}");
                assert!(same_metric(out.record.get(name).unwrap(), v), "{name}");
            }
            assert_eq!(out.record.status, RunStatus::Finished);
            assert_eq!(out.record.diverged_kind, None);
        }
        // the layout: per-DOF metrics take MAX_DOF slots, the rest one, back to back
        let mut at = 0;
        for (j, (_, kind)) in Summary::METRICS.iter().enumerate() {
            assert_eq!(METRIC_OFFSETS[j], at);
            at += if *kind == MetricKind::PerDof {
                MAX_DOF
            } else {
                1
            };
        }
        assert_eq!(at, METRIC_SLOTS);
        // a run that did not run: NaN, counts 0, flags false
        let e = RunRecord::empty(3, RunStatus::Invalid);
        for j in 0..N_METRICS {
            match e.value(j) {
                MetricValue::Scalar(x) => assert!(x.is_nan()),
                MetricValue::Count(c) => assert_eq!(c, 0),
                MetricValue::Flag(f) => assert!(!f),
                MetricValue::PerDof(a) => assert!(a.iter().all(|x| x.is_nan())),
            }
        }
    }

    #[test]
    fn the_divergence_kind_is_recorded() {
        let d: Vec<Dispersion> = serde_json::from_value(json!([
            {"path": "nu0", "dist": {"kind": "choice", "values": [[60.0, 0, 0, 0, 0, 0], [0.0, 0, 0, 0, 0, 0]]}},
        ]))
        .unwrap();
        let b = Batch::new(&scenario(0.5), &d, 1).unwrap();
        let r = run(&b, 0, 8, 2);
        let mut seen = [0; 3];
        for (rec, s) in r.records.iter().zip(&r.samples) {
            let code = rec.diverged_kind_code();
            seen[code as usize] += 1;
            if *s == 0.0 {
                // the first choice (a table: its index is recorded), 60 m/s
                assert_eq!(rec.status, RunStatus::Diverged);
                assert!(rec.diverged_t.is_finite() && code > 0);
                // the kind is the single run's
                let (sm, _) = b.run_one(rec.index, true, &|| false).log.unwrap();
                let Status::Diverged { kind, .. } = sm.status else {
                    panic!("{:?}", sm.status)
                };
                assert_eq!(rec.diverged_kind, Some(kind));
                assert_eq!(DIVERGED_KIND_NAMES[code as usize], kind.name());
            } else {
                assert_eq!((rec.status, code), (RunStatus::Finished, 0));
                assert_eq!(rec.diverged_kind, None);
            }
        }
        assert!(seen[0] > 0 && seen[1] + seen[2] > 0, "{seen:?}");
        for k in [DivergenceKind::Numerical, DivergenceKind::Physical] {
            let rec = RunRecord {
                diverged_kind: Some(k),
                ..RunRecord::empty(0, RunStatus::Diverged)
            };
            assert_eq!(
                DIVERGED_KIND_NAMES[rec.diverged_kind_code() as usize],
                k.name()
            );
        }
    }
}
