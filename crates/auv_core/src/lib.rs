//! # auv_core
//!
//! Fault-tolerant control and simulation of autonomous underwater vehicles: the system of
//! "Backstepping Based Adaptive Region Tracking Fault Tolerant Control for Autonomous Underwater
//! Vehicles" (J. Navigation, 2017). Equation numbers in the docs are the paper's.
//!
//! Conventions: η = [x, y, z, φ, θ, ψ] in the earth frame (NED, m; ZYX Euler angles, rad);
//! ν = [u, v, w, p, q, r] in the body frame (m/s, rad/s); τ in N and N·m; SI units throughout.
//!
//! The modules follow the pipeline of one control interval:
//!
//! [`sensing`] (sensor models, their rates, latencies and faults) → [`navigation`] (the filter:
//! measurements → η̂, ν̂, sensor health) → [`guidance`] (trajectory, reference model) → [`control`] (laws that output a body wrench τ)
//! → [`allocation`] (τ → thrust commands within the thrusters' limits) → [`actuation`]
//! (thruster layout, faults, saturation) → [`vehicle`] and [`plant`] (Fossen's model, RK4 in
//! [`integrator`]), with [`environment`] (current) acting on the plant and [`estimation`]
//! (fault estimation) reading the loop's signals and feeding allocation. [`sim`] is the only
//! place that knows the order; [`plant_session`] steps the same plant from outside (a
//! controller in Python, a Gymnasium agent); [`montecarlo`] runs many simulations, its tables built from
//! [`metrics`] (the summary's metrics, described once); [`config`] turns scenario data into
//! typed simulations. The ground floor, maths with no model in it: [`kinematics`],
//! [`lyapunov`], [`integrator`], [`error`].

pub mod actuation;
pub mod allocation;
pub mod config;
pub mod control;
pub mod environment;
pub mod error;
pub mod estimation;
pub mod guidance;
pub mod integrator;
pub mod kinematics;
pub mod lyapunov;
pub mod memory;
pub mod metrics;
pub mod montecarlo;
pub mod navigation;
pub mod plant;
pub mod plant_session;
pub mod seeds;
pub mod sensing;
pub mod sim;
pub mod vehicle;

#[cfg(test)]
pub(crate) mod testing;

pub use error::{AuvError, Result};
