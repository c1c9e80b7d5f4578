//! Simulation: the closed loop, whose control interval runs the pipeline's stages in order, and
//! the open loop (the plant under a recorded command sequence).
//!
//! One control interval of [`ClosedLoop`] is, in this order (the loop is the only place that
//! knows it): **sense** (the sensors sample the true state, [`crate::sensing`]) → **navigate**
//! (the navigation filter turns measurements into the estimate η̂, ν̂, [`crate::navigation`]) →
//! **estimate faults** (from the estimates of the last two intervals, [`crate::estimation`]) →
//! **guide** (η_d and its derivatives, [`crate::guidance`]) → **control** (a body wrench, then
//! allocation to thrust commands, [`crate::control`], [`crate::allocation`]) → **actuate**
//! (thruster dynamics, amplitude and rate saturation, faults, [`crate::actuation`]) → **record**
//! (metrics and the log, [`Recorder`]) → **integrate** (RK4 of the plant with the current).
//! Every stage after navigation reads the estimate ([`crate::navigation::NavEstimate`]), never
//! the plant's state ([`crate::plant::PlantState`]); only the sensors, the actuators, the
//! integrator and the recorder see the truth.

mod closed_loop;
mod log;
mod open_loop;
mod recorder;
mod status;

pub use closed_loop::{noise_rng, ClosedLoop};
pub use log::{closed_loop_columns, open_loop_columns, Log, LOG_HINT};
pub use open_loop::open_loop;
pub use recorder::{Recorder, StepSignals, Summary};
pub(crate) use status::{check_state, diverged_from_error};
pub use status::{
    AttitudeLimits, DivergenceKind, DivergenceLimits, Status, DEFAULT_MAX_ATTITUDE_DEG,
};
