//! Fixed-step classic Runge–Kutta (RK4) for states that support x + h·dx.

/// A state an explicit integrator can advance: `axpy(h, d)` = self + h·d.
pub trait OdeState: Copy {
    fn axpy(&self, h: f64, d: &Self) -> Self;
}

/// One classic RK4 step of size `h` for ẋ = f(x) (f may fail, e.g. at a kinematic singularity).
#[inline]
pub fn rk4<S: OdeState, E>(f: impl Fn(&S) -> Result<S, E>, x: &S, h: f64) -> Result<S, E> {
    let k1 = f(x)?;
    let k2 = f(&x.axpy(h / 2.0, &k1))?;
    let k3 = f(&x.axpy(h / 2.0, &k2))?;
    let k4 = f(&x.axpy(h, &k3))?;
    Ok(x.axpy(h / 6.0, &k1)
        .axpy(h / 3.0, &k2)
        .axpy(h / 3.0, &k3)
        .axpy(h / 6.0, &k4))
}

impl<const N: usize> OdeState for nalgebra::SVector<f64, N> {
    #[inline]
    fn axpy(&self, h: f64, d: &Self) -> Self {
        self + d * h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn fourth_order_on_harmonic_oscillator() {
        // x'' = -x; global error of RK4 scales as h^4
        let f = |x: &Vector2<f64>| -> Result<Vector2<f64>, ()> { Ok(Vector2::new(x[1], -x[0])) };
        let err = |h: f64| {
            let n = (1.0 / h).round() as usize;
            let mut x = Vector2::new(1.0, 0.0);
            for _ in 0..n {
                x = rk4(f, &x, h).unwrap();
            }
            (x[0] - 1.0f64.cos()).abs()
        };
        let ratio = err(0.1) / err(0.05);
        assert!((ratio - 16.0).abs() < 1.5, "ratio {ratio}");
    }
}
