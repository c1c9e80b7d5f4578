//! How a run ends: its [`Status`] (finished, diverged — numerically or physically —,
//! capsized, or interrupted), the [`DivergenceLimits`] past which a run stops, the
//! [`AttitudeLimits`] past which a vehicle counts as capsized, and the checks the loops run
//! after every step.

use crate::error::AuvError;
use crate::plant::PlantState;
use nalgebra::SVector;
use serde::Serialize;

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    /// Reached t_final.
    Finished,
    /// Stopped at time `t` because `quantity` (with `value`) left its finite/physical range;
    /// `kind` says whether the numbers blew up or the vehicle left its physical range.
    Diverged {
        t: f64,
        quantity: String,
        value: f64,
        kind: DivergenceKind,
    },
    /// Stopped at time `t` because the vehicle's attitude left its physical range
    /// ([`AttitudeLimits`]): `quantity` is "roll" or "pitch", `value` its angle at `t` (rad,
    /// roll as the smallest signed angle) and `limit` the range it left (±rad).
    Capsized {
        t: f64,
        quantity: String,
        value: f64,
        limit: f64,
        /// What the pipeline knew that explains it (empty, or e.g. "after the working
        /// thrusters' rank fell to 5 of 6 at t = 46.64 s").
        note: String,
    },
    /// Stopped at time `t` on request (Ctrl-C).
    Interrupted { t: f64 },
}

/// What diverged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceKind {
    /// A number of the law or the model overflowed or became NaN (a numerical blow-up: the
    /// command exceeded `max_command`, the model could not be evaluated, a state is not
    /// finite).
    Numerical,
    /// The vehicle left its physical range (speed, position, pitch near the Euler
    /// singularity).
    Physical,
}

impl DivergenceKind {
    pub fn name(&self) -> &'static str {
        match self {
            DivergenceKind::Numerical => "numerical",
            DivergenceKind::Physical => "physical",
        }
    }
}

impl Status {
    /// "finished", "diverged", "capsized" or "interrupted".
    pub fn name(&self) -> &'static str {
        match self {
            Status::Finished => "finished",
            Status::Diverged { .. } => "diverged",
            Status::Capsized { .. } => "capsized",
            Status::Interrupted { .. } => "interrupted",
        }
    }

    /// A sentence for people.
    pub fn message(&self) -> String {
        match self {
            Status::Finished => "finished".into(),
            Status::Diverged {
                t, quantity, value, ..
            } => match quantity.split_once("; ") {
                // the quantity may carry context after "; " (the attitude at the time)
                Some((q, ctx)) => {
                    format!("diverged at t = {t:.2} s: {q} = {value:e} left its range ({ctx})")
                }
                None => format!("diverged at t = {t:.2} s: {quantity} = {value:e} left its range"),
            },
            Status::Capsized {
                t,
                quantity,
                value,
                limit,
                note,
            } => {
                let m = format!(
                    "capsized at t = {t:.2} s: {quantity} {:.1}° left its range ±{:.1}°",
                    value.to_degrees(),
                    limit.to_degrees()
                );
                if note.is_empty() {
                    m
                } else {
                    format!("{m} ({note})")
                }
            }
            Status::Interrupted { t } => format!("interrupted at t = {t:.2} s"),
        }
    }
}

/// The attitude a vehicle may take and still count as upright: past |roll| > `max_roll` or
/// |pitch| > `max_pitch` it has capsized (a verdict on the run, not a numerical limit). Roll
/// is measured as the smallest signed angle, so a vehicle that turns over crosses the range
/// on its way round. Only 6-DOF runs have an attitude.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AttitudeLimits {
    /// |φ| bound (rad); default 60°.
    pub max_roll: f64,
    /// |θ| bound (rad); default 60°.
    pub max_pitch: f64,
    /// Stop the run at the first capsize ([`Status::Capsized`]); otherwise the run goes on and
    /// the summary's `capsize_time` records when it first happened.
    pub stop: bool,
}

/// Default of [`AttitudeLimits::max_roll`] and [`AttitudeLimits::max_pitch`] (deg): beyond it
/// a hovering AUV or ROV has lost its upright attitude (the paper's runs stay within 34°).
pub const DEFAULT_MAX_ATTITUDE_DEG: f64 = 60.0;

impl Default for AttitudeLimits {
    fn default() -> Self {
        AttitudeLimits {
            max_roll: DEFAULT_MAX_ATTITUDE_DEG.to_radians(),
            max_pitch: DEFAULT_MAX_ATTITUDE_DEG.to_radians(),
            stop: true,
        }
    }
}

impl AttitudeLimits {
    /// The first attitude angle out of range at η, as (name, value, limit), or None (always
    /// None for a vehicle without roll and pitch).
    #[inline]
    pub fn exceeded<const N: usize>(
        &self,
        eta: &SVector<f64, N>,
    ) -> Option<(&'static str, f64, f64)> {
        if N != 6 {
            return None;
        }
        let roll = crate::guidance::ssa(eta[3]);
        if roll.abs() > self.max_roll {
            return Some(("roll", roll, self.max_roll));
        }
        if eta[4].abs() > self.max_pitch {
            return Some(("pitch", eta[4], self.max_pitch));
        }
        None
    }

    /// [`Status::Capsized`] at `t` if η is out of range.
    pub fn check<const N: usize>(&self, eta: &SVector<f64, N>, t: f64) -> Option<Status> {
        self.exceeded(eta)
            .map(|(q, value, limit)| Status::Capsized {
                t,
                quantity: q.into(),
                value,
                limit,
                note: String::new(),
            })
    }
}

/// Bounds past which a run is declared diverged (physical sanity, not control targets).
#[derive(Clone, Debug, Serialize)]
pub struct DivergenceLimits {
    /// |η position| (m).
    pub max_position: f64,
    /// |ν| components (m/s, rad/s).
    pub max_velocity: f64,
    /// |θ| (rad): the Euler-angle singularity is at π/2.
    pub max_pitch: f64,
    /// |u*| (N): the law's raw output.
    pub max_command: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        DivergenceLimits {
            max_position: 1e4,
            max_velocity: 50.0,
            max_pitch: 89.0_f64.to_radians(),
            max_command: 1e7,
        }
    }
}

pub(crate) fn first_bad<const N: usize>(x: &SVector<f64, N>, bound: f64) -> Option<(usize, f64)> {
    x.iter()
        .enumerate()
        .find(|(_, v)| v.is_nan() || v.abs() > bound)
        .map(|(i, v)| (i, *v))
}

/// The physical-range check after every step: finite state, speeds, position, and (6 DOF)
/// pitch away from the Euler-angle singularity.
pub(crate) fn check_state<const N: usize>(
    l: &DivergenceLimits,
    x: &PlantState<N>,
    t: f64,
) -> Option<Status> {
    for i in 0..N {
        let (e, v) = (x.eta[i], x.nu[i]);
        if !e.is_finite() {
            return Some(Status::Diverged {
                t,
                quantity: format!("eta[{i}]"),
                value: e,
                kind: DivergenceKind::Numerical,
            });
        }
        if v.is_nan() || v.abs() > l.max_velocity {
            return Some(Status::Diverged {
                t,
                quantity: format!("nu[{i}] (body velocity)"),
                value: v,
                kind: if v.is_nan() {
                    DivergenceKind::Numerical
                } else {
                    DivergenceKind::Physical
                },
            });
        }
    }
    if N == 6 {
        for i in 0..3 {
            if x.eta[i].abs() > l.max_position {
                return Some(Status::Diverged {
                    t,
                    quantity: format!("eta[{i}] (position, m)"),
                    value: x.eta[i],
                    kind: DivergenceKind::Physical,
                });
            }
        }
        if x.eta[4].abs() > l.max_pitch {
            return Some(Status::Diverged {
                t,
                quantity: "eta[4] (pitch theta near the Euler singularity at ±90°)".into(),
                value: x.eta[4],
                kind: DivergenceKind::Physical,
            });
        }
    }
    None
}

/// For a 6-DOF vehicle, the attitude when a command blew up (often the cause: the pitch runs
/// off towards the Euler singularity first), e.g. "; roll 3.1°, pitch -70.2°".
pub(crate) fn attitude_context<const N: usize>(eta: &SVector<f64, N>) -> String {
    if N == 6 {
        format!(
            "; roll {:.1}°, pitch {:.1}°",
            eta[3].to_degrees(),
            eta[4].to_degrees()
        )
    } else {
        String::new()
    }
}

pub(crate) fn diverged_from_error<const N: usize>(
    t: f64,
    e: &AuvError,
    eta: &SVector<f64, N>,
) -> Status {
    match e {
        AuvError::Singular { theta, .. } => Status::Diverged {
            t,
            quantity: "eta[4] (pitch at the Euler singularity)".into(),
            value: *theta,
            kind: DivergenceKind::Physical,
        },
        other => Status::Diverged {
            t,
            quantity: format!("model evaluation failed ({other})"),
            value: eta.norm(),
            kind: DivergenceKind::Numerical,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    fn eta(roll_deg: f64, pitch_deg: f64) -> Vector6<f64> {
        Vector6::new(
            0.0,
            0.0,
            0.0,
            roll_deg.to_radians(),
            pitch_deg.to_radians(),
            0.0,
        )
    }

    #[test]
    fn attitude_range_is_judged_on_the_smallest_signed_roll() {
        let l = AttitudeLimits::default();
        assert_eq!(l.max_roll, 60f64.to_radians());
        assert_eq!(l.max_pitch, 60f64.to_radians());
        assert!(l.exceeded(&eta(59.9, 59.9)).is_none());
        // 350° of accumulated roll is −10°: upright; 4,800° is 120°: over
        assert!(l.exceeded(&eta(350.0, 0.0)).is_none());
        let (q, v, lim) = l.exceeded(&eta(4800.0, 0.0)).unwrap();
        assert_eq!(q, "roll");
        assert!((v.to_degrees() - 120.0).abs() < 1e-9 && lim == l.max_roll);
        assert_eq!(l.exceeded(&eta(0.0, -60.1)).unwrap().0, "pitch");
        // roll is reported first when both are out
        assert_eq!(l.exceeded(&eta(70.0, 70.0)).unwrap().0, "roll");
        // a 1-DOF (yaw) vehicle has no attitude to judge
        let yaw = nalgebra::Vector1::new(10.0);
        assert!(l.exceeded(&yaw).is_none());
    }

    #[test]
    fn a_capsize_status_says_when_and_what() {
        let s = AttitudeLimits::default()
            .check(&eta(-61.0, 3.0), 41.2)
            .unwrap();
        assert_eq!(s.name(), "capsized");
        assert_eq!(
            s.message(),
            "capsized at t = 41.20 s: roll -61.0° left its range ±60.0°"
        );
    }
}
