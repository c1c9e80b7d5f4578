//! A precise-tracking baseline: computed torque with PD feedback on the paper's reference
//! model (Eq. 9), τ = M̂ J⁻¹ (η̈_R − K_d ė − K_p e − J̇ ν) + Ĉ_RB(ν)ν + Ĉ_A(ν)ν + D̂(ν)ν + ĝ(η),
//! e = η − η_R, u = B⁺ τ clipped to the window of Eq. 22. It drives the error towards zero
//! instead of into a region, so the energy the region idea saves can be measured against it.

use super::{ControlOutput, Controller};
use crate::actuation::thrusters::ThrusterArray;
use crate::allocation::Allocation;
use crate::error::{check_non_negative, check_positive, check_vec, Result};
use crate::guidance::reference::{Desired, PathEnvelope, ReferenceModel};
use crate::guidance::{wrap_error, GuidanceConfig, ReferenceStart};
use crate::vehicle::Vehicle;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// Gains of the computed-torque baseline.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ComputedTorqueSettings {
    /// K_p diagonal (1/s²).
    pub kp: Vec<f64>,
    /// K_d diagonal (1/s).
    pub kd: Vec<f64>,
    /// ω_n of the reference model (rad/s).
    pub omega_n: f64,
    /// ξ of the reference model.
    pub xi: f64,
}

impl ComputedTorqueSettings {
    /// Closed-loop error bandwidth ω_c with critical damping: K_p = ω_c², K_d = 2 ω_c.
    pub fn critically_damped(n: usize, omega_c: f64) -> Self {
        ComputedTorqueSettings {
            kp: vec![omega_c * omega_c; n],
            kd: vec![2.0 * omega_c; n],
            omega_n: 3.0,
            xi: 0.7,
        }
    }

    /// Validate for `n` DOF.
    pub fn validate(&self, n: usize) -> Result<()> {
        check_vec("controller.kp", &self.kp, n)?;
        check_vec("controller.kd", &self.kd, n)?;
        for i in 0..n {
            check_non_negative(&format!("controller.kp[{i}]"), self.kp[i])?;
            check_non_negative(&format!("controller.kd[{i}]"), self.kd[i])?;
        }
        check_positive("controller.omega_n", self.omega_n)?;
        check_positive("controller.xi", self.xi)
    }
}

/// The computed-torque PD baseline.
#[derive(Clone, Debug)]
pub struct ComputedTorque<const N: usize, const M: usize, V: Vehicle<N>> {
    pub nominal: V,
    pub thrusters: ThrusterArray<N, M>,
    pub dt: f64,
    kp: SVector<f64, N>,
    kd: SVector<f64, N>,
    pub reference: ReferenceModel<N>,
    start: ReferenceStart,
    started: bool,
}

impl<const N: usize, const M: usize, V: Vehicle<N>> ComputedTorque<N, M, V> {
    /// Build from validated settings.
    pub fn new(
        settings: ComputedTorqueSettings,
        nominal: V,
        thrusters: ThrusterArray<N, M>,
        dt: f64,
    ) -> Result<Self> {
        settings.validate(N)?;
        check_positive("dt", dt)?;
        Ok(ComputedTorque {
            kp: SVector::from_column_slice(&settings.kp),
            kd: SVector::from_column_slice(&settings.kd),
            reference: ReferenceModel::new(settings.omega_n, settings.xi, SVector::zeros()),
            start: ReferenceStart::Desired,
            started: false,
            nominal,
            thrusters,
            dt,
        })
    }
}

impl<const N: usize, const M: usize, V: Vehicle<N>> ComputedTorque<N, M, V> {
    /// Use the guidance `g` (reference form, start, angle wrapping); `capacity` per DOF.
    pub fn with_guidance(
        mut self,
        g: &GuidanceConfig,
        capacity: &SVector<f64, N>,
        path: &PathEnvelope<N>,
    ) -> Self {
        self.reference.configure(g, &self.nominal, capacity, path);
        self.start = g.start;
        self
    }
}

impl<const N: usize, const M: usize, V: Vehicle<N>> Controller<N, M, V>
    for ComputedTorque<N, M, V>
{
    fn step(
        &mut self,
        _t: f64,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
        desired: &Desired<N>,
        u_prev: &SVector<f64, M>,
        alloc: &mut Allocation<N, M>,
        out: &mut ControlOutput<N, M>,
    ) -> Result<()> {
        let eta_d = &desired.eta;
        let j = self.nominal.J(eta)?;
        if !self.started {
            match self.start {
                ReferenceStart::Desired => self.reference.restart(*eta_d, SVector::zeros()),
                ReferenceStart::Measured => self.reference.restart(*eta, j * nu),
            }
            self.started = true;
        }
        let j_inv = self.nominal.J_inv(eta);
        let j_dot_nu = self.nominal.J_dot(eta, nu)? * nu;
        let e = wrap_error(eta - self.reference.eta_r, self.reference.wrap_angles);
        let e_dot = j * nu - self.reference.eta_r_dot;
        let a = self.reference.accel_for(desired)
            - self.kd.component_mul(&e_dot)
            - self.kp.component_mul(&e);
        let tau = self.nominal.mass() * (j_inv * (a - j_dot_nu)) + self.nominal.forces(eta, nu, nu);
        let (lo, hi) = self.thrusters.limits.window(u_prev, self.dt);
        let al = alloc.allocate(&tau, &lo, &hi);
        out.set_allocation(&tau, &al);
        out.z1 = e;
        out.z2 = e_dot;
        out.alpha = self.reference.eta_r_dot;
        out.eta_r = self.reference.eta_r;
        out.eta_d_adj = *eta_d;
        out.rho_hat = [SVector::zeros(); 4];
        out.phi = tau.norm();
        self.reference.step_for(desired, self.dt);
        Ok(())
    }
}
