//! # auv_core
//!
//! Fault-tolerant control and simulation of autonomous underwater vehicles: the system of
//! "Backstepping Based Adaptive Region Tracking Fault Tolerant Control for Autonomous Underwater
//! Vehicles" (J. Navigation, 2017). Equation numbers in the docs are the paper's.
//!
//! Conventions: η = [x, y, z, φ, θ, ψ] in the earth frame (NED, m; ZYX Euler angles, rad);
//! ν = [u, v, w, p, q, r] in the body frame (m/s, rad/s); τ in N and N·m; SI units throughout.
//!
//! One module per concept: [`kinematics`], [`vehicle`], [`thrusters`], [`faults`],
//! [`current`], [`reference`], [`lyapunov`], [`controller`], [`integrator`], [`plant`],
//! [`trajectory`], [`sim`], [`config`], [`montecarlo`].

pub mod config;
pub mod controller;
pub mod current;
pub mod error;
pub mod faults;
pub mod integrator;
pub mod kinematics;
pub mod lyapunov;
pub mod montecarlo;
pub mod plant;
pub mod reference;
pub mod sim;
pub mod thrusters;
pub mod trajectory;
pub mod vehicle;

pub use error::{AuvError, Result};
