//! Thruster dynamics between the command and the delivered thrust.
//!
//! Each thruster follows the same strictly proper linear model of unit DC gain, order 1 to 3,
//!
//! ```text
//!     u_d(s)/u_c(s) = (c_{n-1} s^{n-1} + … + c_0) / (s^n + a_{n-1} s^{n-1} + … + a_0),  c_0 = a_0
//! ```
//!
//! in controllable canonical form ẋ = A x + b u_c, u_d = c x (c = (c_0, …, c_{n-1})). The
//! BlueROV2's T200 model of von Benzon et al. (2022, Eq. 19) is
//! (6136 s + 108700) / (s³ + 89 s² + 9258 s + 108700). The command is held over a
//! control interval T (zero-order hold, as the allocator outputs it). The model is discretised
//! exactly once, by the matrix exponential of the augmented system (Van Loan 1978,
//! "Computing integrals involving the matrix exponential", IEEE TAC 23(3)):
//!
//! ```text
//!     d/dt [x; q; u_c] = [[A, 0, b], [I, 0, 0], [0, 0, 0]] [x; q; u_c],   q = ∫ x dt
//! ```
//!
//! which gives x(T) = Φ x(0) + Γ u_c and the interval's mean thrust
//! ū_d = c (Φ₁ x(0) + Γ₁ u_c) / T: the plant integrates with that mean over the interval, so
//! the lag is neither anticipated (end value) nor delayed (start value).
//!
//! The command is clipped to the amplitude limits before it enters the model (a motor cannot be
//! driven past its maximum) and the model's output goes through the amplitude and rate
//! saturation of Eq. 21 like any delivered thrust; faults act after that. A first-order lag
//! (UUV Simulator's `FirstOrder` thruster dynamics, time constant τ: a_0 = 1/τ) is the common
//! case; the paper's scenarios have no thruster dynamics.

use crate::error::{check_finite, check_positive, AuvError, Result};
use nalgebra::{DMatrix, Matrix3, SVector, Vector3};
use serde::{Deserialize, Serialize};

/// The thruster dynamics of a scenario.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ThrusterDynamicsConfig {
    /// Delivered thrust = command (after saturation), the paper's model.
    #[default]
    None,
    /// First-order lag τ u̇_d + u_d = u_c, `time_constant` τ in s.
    FirstOrder { time_constant: f64 },
    /// A transfer function num(s)/den(s), coefficients highest power first, order n = 1..3
    /// (`den` has n + 1 coefficients), strictly proper (`num` has at most n; empty: the
    /// constant den[n], no zeros), unit DC gain (num's constant = den's constant, within
    /// 1e-9 relative), all poles in the open left half-plane.
    TransferFunction {
        den: Vec<f64>,
        #[serde(default)]
        num: Vec<f64>,
    },
}

impl ThrusterDynamicsConfig {
    /// Whether the delivered thrust follows the command at once.
    pub fn is_none(&self) -> bool {
        matches!(self, ThrusterDynamicsConfig::None)
    }

    /// The monic denominator [1, a_{n-1}, …, a_0] and the numerator (c_0, …, c_{n-1}) (lowest
    /// power first, scaled by the same factor), validated; None without dynamics.
    fn canonical(&self) -> Result<Option<(Vec<f64>, Vec<f64>)>> {
        match self {
            ThrusterDynamicsConfig::None => Ok(None),
            ThrusterDynamicsConfig::FirstOrder { time_constant } => {
                check_positive("thrusters.dynamics.time_constant", *time_constant)?;
                Ok(Some((
                    vec![1.0, 1.0 / time_constant],
                    vec![1.0 / time_constant],
                )))
            }
            ThrusterDynamicsConfig::TransferFunction { den, num } => {
                let name = "thrusters.dynamics.den";
                if !(2..=4).contains(&den.len()) {
                    return Err(AuvError::invalid(
                        name,
                        format!("{} coefficients", den.len()),
                        "2 to 4 coefficients (order 1 to 3), highest power first",
                    ));
                }
                for (i, a) in den.iter().enumerate() {
                    check_finite(&format!("{name}[{i}]"), *a)?;
                }
                if den[0] == 0.0 {
                    return Err(AuvError::invalid(
                        format!("{name}[0]"),
                        "0",
                        "a non-zero leading coefficient",
                    ));
                }
                let monic: Vec<f64> = den.iter().map(|a| a / den[0]).collect();
                // Routh–Hurwitz for n ≤ 3: every coefficient > 0, and a2 a1 > a0 for n = 3.
                let stable = monic.iter().all(|a| *a > 0.0)
                    && (monic.len() < 4 || monic[1] * monic[2] > monic[3]);
                if !stable {
                    return Err(AuvError::invalid(
                        name,
                        format!("{den:?}"),
                        "a stable denominator (every pole in the open left half-plane; for n = 3, a2 a1 > a0 with all a_k > 0)",
                    ));
                }
                let n = den.len() - 1;
                let nname = "thrusters.dynamics.num";
                if num.len() > n {
                    return Err(AuvError::invalid(
                        nname,
                        format!("{} coefficients", num.len()),
                        format!("at most {n} (a strictly proper model: fewer zeros than poles)"),
                    ));
                }
                for (i, c) in num.iter().enumerate() {
                    check_finite(&format!("{nname}[{i}]"), *c)?;
                }
                let mut c: Vec<f64> = num.iter().rev().map(|x| x / den[0]).collect();
                if c.is_empty() {
                    c.push(monic[n]);
                }
                c.resize(n, 0.0);
                if (c[0] - monic[n]).abs() > 1e-9 * monic[n].abs() {
                    return Err(AuvError::invalid(
                        nname,
                        format!("{num:?} (DC gain {})", c[0] / monic[n]),
                        "a unit DC gain: num's constant term equal to den's",
                    ));
                }
                Ok(Some((monic, c)))
            }
        }
    }
}

/// The discretised dynamics of one thruster model, shared by all thrusters of an array, and the
/// state of each thruster. Fixed-size (order padded to 3 with states that never reach the
/// output); nothing is allocated per step.
#[derive(Clone, Debug)]
pub struct ThrusterDynamics<const M: usize> {
    phi: Matrix3<f64>,
    gamma: Vector3<f64>,
    /// c Φ₁ / T and c Γ₁ / T: the interval's mean output.
    mean_x: Vector3<f64>,
    mean_u: f64,
    /// The output row c.
    c: Vector3<f64>,
    x: [Vector3<f64>; M],
}

impl<const M: usize> ThrusterDynamics<M> {
    /// Discretise `cfg` at the control interval `dt` (s); None when there are no dynamics.
    pub fn new(cfg: &ThrusterDynamicsConfig, dt: f64) -> Result<Option<Self>> {
        let Some((den, num)) = cfg.canonical()? else {
            return Ok(None);
        };
        let n = den.len() - 1;
        // controllable canonical form, padded to 3 states: x' = A x + b u, y = a0 x_0
        let mut a = Matrix3::<f64>::zeros();
        for i in 0..n - 1 {
            a[(i, i + 1)] = 1.0;
        }
        for j in 0..n {
            a[(n - 1, j)] = -den[n - j];
        }
        for i in n..3 {
            a[(i, i)] = -1.0; // padding states: decoupled, never excited
        }
        let mut b = Vector3::<f64>::zeros();
        b[n - 1] = 1.0;
        let mut c = Vector3::<f64>::zeros();
        for (j, cj) in num.iter().enumerate() {
            c[j] = *cj;
        }
        // Van Loan: exp of the 7×7 augmented matrix [[A, 0, b], [I, 0, 0], [0, 0, 0]] T
        let mut h = DMatrix::<f64>::zeros(7, 7);
        for i in 0..3 {
            for j in 0..3 {
                h[(i, j)] = a[(i, j)] * dt;
            }
            h[(i, 6)] = b[i] * dt;
            h[(3 + i, i)] = dt;
        }
        let e = h.exp();
        let mut phi = Matrix3::zeros();
        let mut phi1 = Matrix3::zeros();
        let (mut gamma, mut gamma1) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..3 {
            for j in 0..3 {
                phi[(i, j)] = e[(i, j)];
                phi1[(i, j)] = e[(3 + i, j)];
            }
            gamma[i] = e[(i, 6)];
            gamma1[i] = e[(3 + i, 6)];
        }
        if !(phi.iter().all(|v| v.is_finite()) && gamma1.iter().all(|v| v.is_finite())) {
            return Err(AuvError::invalid(
                "thrusters.dynamics",
                format!("{cfg:?} at T = {dt} s"),
                "dynamics whose discretisation is finite",
            ));
        }
        Ok(Some(ThrusterDynamics {
            phi,
            gamma,
            mean_x: phi1.transpose() * c / dt,
            mean_u: c.dot(&gamma1) / dt,
            c,
            x: [Vector3::zeros(); M],
        }))
    }

    /// Every thruster at rest.
    pub fn reset(&mut self) {
        self.x = [Vector3::zeros(); M];
    }

    /// Advance one control interval under the (already amplitude-clipped) command `u_c`;
    /// returns the mean delivered thrust over the interval, before saturation.
    #[inline]
    pub fn step(&mut self, u_c: &SVector<f64, M>) -> SVector<f64, M> {
        SVector::from_fn(|i, _| {
            let u = if u_c[i].is_nan() { 0.0 } else { u_c[i] };
            let xi = self.x[i];
            let mean = self.mean_x.dot(&xi) + self.mean_u * u;
            self.x[i] = self.phi * xi + self.gamma * u;
            mean
        })
    }

    /// The thrust each thruster delivers now (end of the last interval), N: c x.
    pub fn output(&self) -> SVector<f64, M> {
        SVector::from_fn(|i, _| self.c.dot(&self.x[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn step_response<const M: usize>(d: &mut ThrusterDynamics<M>, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| d.step(&SVector::<f64, M>::repeat(1.0))[0])
            .collect()
    }

    #[test]
    fn none_is_none() {
        assert!(
            ThrusterDynamics::<2>::new(&ThrusterDynamicsConfig::None, 0.01)
                .unwrap()
                .is_none()
        );
        assert!(ThrusterDynamicsConfig::None.is_none());
        assert!(!ThrusterDynamicsConfig::FirstOrder { time_constant: 0.1 }.is_none());
    }

    /// The unit DC gain is checked to 1e-9 relative to den's constant term: the T200 model with
    /// num's constant off by 5e-10 relative passes, by 2e-9 it is rejected.
    #[test]
    fn dc_gain_tolerance_is_relative() {
        let tf = |c0: f64| ThrusterDynamicsConfig::TransferFunction {
            den: vec![1.0, 89.0, 9258.0, 108700.0],
            num: vec![6136.0, c0],
        };
        assert!(ThrusterDynamics::<1>::new(&tf(108700.0 * (1.0 + 5e-10)), 0.05).is_ok());
        let e = ThrusterDynamics::<1>::new(&tf(108700.0 * (1.0 + 2e-9)), 0.05).unwrap_err();
        assert!(e.to_string().contains("thrusters.dynamics.num"), "{e}");
    }

    #[test]
    fn first_order_mean_is_the_closed_form() {
        // mean of 1 − e^{−t/τ} over [kT, (k+1)T] = 1 − τ/T e^{−kT/τ} (1 − e^{−T/τ})
        let (tau, dt) = (0.05, 0.01);
        let cfg = ThrusterDynamicsConfig::FirstOrder { time_constant: tau };
        let mut d = ThrusterDynamics::<1>::new(&cfg, dt).unwrap().unwrap();
        for (k, y) in step_response(&mut d, 50).into_iter().enumerate() {
            let kt = k as f64 * dt;
            let want = 1.0 - tau / dt * (-kt / tau).exp() * (1.0 - (-dt / tau).exp());
            assert_relative_eq!(y, want, epsilon = 1e-12);
        }
        // the end-of-interval output after 50 steps: 1 − e^{−0.5/0.05}
        assert_relative_eq!(d.output()[0], 1.0 - (-10.0f64).exp(), epsilon = 1e-12);
    }

    /// A command of 40 N from rest gives 40 × the unit closed form (the model is linear: the
    /// mean over [0, T] is 40 (1 − τ/T (1 − e^{−T/τ}))), and `reset` brings every thruster
    /// back to rest.
    #[test]
    fn first_order_scales_with_the_command_and_resets() {
        let (tau, dt) = (0.05, 0.01);
        let cfg = ThrusterDynamicsConfig::FirstOrder { time_constant: tau };
        let mut d = ThrusterDynamics::<2>::new(&cfg, dt).unwrap().unwrap();
        let first = d.step(&SVector::from([40.0, -10.0]));
        let unit = 1.0 - tau / dt * (1.0 - (-dt / tau).exp());
        assert_relative_eq!(first[0], 40.0 * unit, epsilon = 1e-12);
        assert_relative_eq!(first[1], -10.0 * unit, epsilon = 1e-12);
        assert!(d.output()[0] > 1.0);
        d.reset();
        assert_eq!(d.output(), SVector::<f64, 2>::zeros());
        assert_relative_eq!(
            d.step(&SVector::from([40.0, -10.0]))[0],
            40.0 * unit,
            epsilon = 1e-12
        );
    }

    #[test]
    fn first_order_equals_its_transfer_function() {
        let dt = 0.02;
        let a = ThrusterDynamicsConfig::FirstOrder { time_constant: 0.2 };
        let b = ThrusterDynamicsConfig::TransferFunction {
            den: vec![0.2, 1.0],
            num: vec![],
        };
        let mut da = ThrusterDynamics::<1>::new(&a, dt).unwrap().unwrap();
        let mut db = ThrusterDynamics::<1>::new(&b, dt).unwrap().unwrap();
        for (x, y) in step_response(&mut da, 40)
            .into_iter()
            .zip(step_response(&mut db, 40))
        {
            assert_relative_eq!(x, y, epsilon = 1e-13);
        }
    }

    #[test]
    fn third_order_with_real_poles_matches_the_partial_fractions() {
        // G = 6 / ((s+1)(s+2)(s+3)) = 6/(s³ + 6s² + 11s + 6); step response
        // y(t) = 1 − 3e^{−t} + 3e^{−2t} − e^{−3t}, its mean over an interval in closed form.
        let dt = 0.1;
        let cfg = ThrusterDynamicsConfig::TransferFunction {
            den: vec![1.0, 6.0, 11.0, 6.0],
            num: vec![],
        };
        let mut d = ThrusterDynamics::<1>::new(&cfg, dt).unwrap().unwrap();
        let integral =
            |t: f64| t + 3.0 * (-t).exp() - 1.5 * (-2.0 * t).exp() + (-3.0 * t).exp() / 3.0;
        for (k, y) in step_response(&mut d, 80).into_iter().enumerate() {
            let t0 = k as f64 * dt;
            let want = (integral(t0 + dt) - integral(t0)) / dt;
            assert_relative_eq!(y, want, epsilon = 1e-10);
        }
        let t: f64 = 8.0;
        let want = 1.0 - 3.0 * (-t).exp() + 3.0 * (-2.0 * t).exp() - (-3.0 * t).exp();
        assert_relative_eq!(d.output()[0], want, epsilon = 1e-10);
    }

    #[test]
    fn a_zero_is_honoured() {
        // G = (3s + 6)/((s+1)(s+2)(s+3)) = 3/((s+1)(s+3)): step response
        // 1 − 1.5 e^{−t} + 0.5 e^{−3t}, mean over an interval in closed form
        let dt = 0.05;
        let cfg = ThrusterDynamicsConfig::TransferFunction {
            den: vec![1.0, 6.0, 11.0, 6.0],
            num: vec![3.0, 6.0],
        };
        let mut d = ThrusterDynamics::<1>::new(&cfg, dt).unwrap().unwrap();
        let integral = |t: f64| t + 1.5 * (-t).exp() - (-3.0 * t).exp() / 6.0;
        for (k, y) in step_response(&mut d, 100).into_iter().enumerate() {
            let t0 = k as f64 * dt;
            assert_relative_eq!(y, (integral(t0 + dt) - integral(t0)) / dt, epsilon = 1e-10);
        }
    }

    #[test]
    fn the_t200_model_settles_to_unit_gain() {
        let cfg = ThrusterDynamicsConfig::TransferFunction {
            den: vec![1.0, 89.0, 9258.0, 108700.0],
            num: vec![6136.0, 108700.0],
        };
        let mut d = ThrusterDynamics::<2>::new(&cfg, 0.01).unwrap().unwrap();
        let y = step_response(&mut d, 200);
        assert_relative_eq!(*y.last().unwrap(), 1.0, epsilon = 1e-9);
        assert!(y[0] > 0.0 && y[0] < 0.5, "{}", y[0]);
    }

    #[test]
    fn invalid_models_are_rejected_with_their_parameter() {
        let bad = [
            ThrusterDynamicsConfig::FirstOrder { time_constant: 0.0 },
            ThrusterDynamicsConfig::TransferFunction {
                den: vec![1.0],
                num: vec![],
            },
            ThrusterDynamicsConfig::TransferFunction {
                den: vec![1.0, -1.0],
                num: vec![],
            },
            // s³ + s² + s + 2: a2 a1 = 1 < a0 = 2, unstable
            ThrusterDynamicsConfig::TransferFunction {
                den: vec![1.0, 1.0, 1.0, 2.0],
                num: vec![],
            },
            // DC gain 2
            ThrusterDynamicsConfig::TransferFunction {
                den: vec![1.0, 1.0],
                num: vec![2.0],
            },
            // not strictly proper
            ThrusterDynamicsConfig::TransferFunction {
                den: vec![1.0, 1.0],
                num: vec![1.0, 1.0],
            },
        ];
        for c in bad {
            let e = ThrusterDynamics::<1>::new(&c, 0.01)
                .unwrap_err()
                .to_string();
            assert!(e.contains("thrusters.dynamics"), "{e}");
        }
    }
}
