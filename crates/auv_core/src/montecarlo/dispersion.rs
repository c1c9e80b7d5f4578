//! The distributions of the dispersions and their sampling.

use super::path::Seg;
use crate::error::{AuvError, Result};
use rand::RngCore;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, StandardNormal};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Scenario fields that hold integers: a uniform/normal draw on them is rounded.
pub(super) const INTEGER_FIELDS: [&str; 3] = ["seed", "substeps", "power"];

/// A distribution of one dispersion.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Dist {
    /// Uniform on [low, high).
    Uniform { low: f64, high: f64 },
    /// Gaussian N(mean, std²).
    Normal { mean: f64, std: f64 },
    /// One of `values` (any JSON: numbers, booleans, strings, whole tables), equally likely.
    Choice { values: Vec<Value> },
}

impl Dist {
    pub(super) fn validate(&self, name: &str) -> Result<()> {
        match self {
            Dist::Uniform { low, high } => {
                if !(low.is_finite() && high.is_finite() && low <= high) {
                    return Err(AuvError::invalid(
                        format!("{name}.low/high"),
                        format!("[{low}, {high}]"),
                        "finite bounds with low <= high",
                    ));
                }
            }
            Dist::Normal { mean, std } => {
                if !(mean.is_finite() && std.is_finite() && *std >= 0.0) {
                    return Err(AuvError::invalid(
                        format!("{name}.mean/std"),
                        format!("N({mean}, {std}^2)"),
                        "a finite mean and a finite std >= 0",
                    ));
                }
            }
            Dist::Choice { values } => {
                if values.is_empty() {
                    return Err(AuvError::invalid(
                        format!("{name}.values"),
                        "[]",
                        "at least one value",
                    ));
                }
            }
        }
        Ok(())
    }

    /// A representative value (used to check that later paths resolve).
    pub(super) fn representative(&self) -> Value {
        match self {
            Dist::Uniform { low, high } => Value::from(0.5 * (low + high)),
            Dist::Normal { mean, .. } => Value::from(*mean),
            Dist::Choice { values } => values[0].clone(),
        }
    }
}

/// One declared dispersion: where and how a scenario parameter is randomised.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Dispersion {
    /// Path into the scenario's JSON form, e.g. `faults[0].onset`, `eta0[2]`, `faults[*].final`.
    pub path: String,
    /// Its distribution.
    pub dist: Dist,
}

/// Parse a JSON list of dispersions; errors name the element.
pub fn parse_dispersions(json: &str) -> Result<Vec<Dispersion>> {
    let de = &mut serde_json::Deserializer::from_str(json);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        AuvError::Parse(format!("dispersions at `{path}`: {}", e.into_inner()))
    })
}

/// A dispersion ready to apply.
#[derive(Clone, Debug)]
pub(super) struct Compiled {
    pub(super) path: String,
    pub(super) segs: Vec<Seg>,
    pub(super) dist: Dist,
    pub(super) integer: bool,
}

impl Compiled {
    /// Draw from `rng`: (value to write, value to record).
    pub(super) fn draw(&self, rng: &mut ChaCha8Rng) -> (Value, f64) {
        let num = |x: f64| -> (Value, f64) {
            if self.integer && x.is_finite() {
                let r = x.round();
                if (0.0..1.8e19).contains(&r) {
                    (Value::from(r as u64), r)
                } else {
                    (Value::from(r as i64), r)
                }
            } else {
                (Value::from(x), x)
            }
        };
        match &self.dist {
            Dist::Uniform { low, high } => num(low + (high - low) * unit_f64(rng)),
            Dist::Normal { mean, std } => {
                let z: f64 = StandardNormal.sample(rng);
                num(mean + std * z)
            }
            Dist::Choice { values } => {
                let k = below(rng, values.len());
                let v = values[k].clone();
                let rec = match &v {
                    Value::Number(n) => n.as_f64().unwrap_or(k as f64),
                    Value::Bool(b) => f64::from(u8::from(*b)),
                    _ => k as f64,
                };
                (v, rec)
            }
        }
    }
}

/// Uniform in [0, 1) with 53 random bits (portable).
fn unit_f64(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform index in 0..n (multiply-shift; portable).
fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}
