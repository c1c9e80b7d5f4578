//! Vehicle models: the 6-DOF Fossen model of Eq. 1 (M_RB, M_A, C_RB, C_A, D, g) and the 1-DOF
//! yaw model of Eq. 28 (Beaver 2). Both implement [`Vehicle`], the interface the plant
//! integrator and the model-based controllers use. Body-frame quantities, SI units.

use crate::error::{check_finite, check_non_negative, check_positive, AuvError, Result};
use crate::kinematics::{self, skew, Rzyx};
use nalgebra::{Cholesky, Matrix1, Matrix3, Matrix6, SMatrix, SVector, Vector1, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// What a vehicle model provides to the plant and to model-based controllers, for N DOF.
pub trait Vehicle<const N: usize>: Clone + Send + Sync {
    /// M = M_RB + M_A (kg, kg·m²), symmetric positive definite.
    fn mass(&self) -> &SMatrix<f64, N, N>;
    /// M⁻¹, computed once at construction.
    fn mass_inv(&self) -> &SMatrix<f64, N, N>;
    /// C_RB(ν)ν + C_A(ν_r)ν_r + D(ν_r)ν_r + g(η) (body frame, N and N·m), the left side of
    /// Eq. 1 without M ν̇.
    fn forces(
        &self,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
        nu_r: &SVector<f64, N>,
    ) -> SVector<f64, N>;
    /// J(η) of Eq. 1; an error at the Euler-angle singularity.
    #[allow(non_snake_case)]
    fn J(&self, eta: &SVector<f64, N>) -> Result<SMatrix<f64, N, N>>;
    /// J(η)⁻¹ (defined everywhere).
    #[allow(non_snake_case)]
    fn J_inv(&self, eta: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// J̇(η, ν).
    #[allow(non_snake_case)]
    fn J_dot(&self, eta: &SVector<f64, N>, nu: &SVector<f64, N>) -> Result<SMatrix<f64, N, N>>;
    /// Body-frame current velocity ν_c from an earth-frame (NED) linear current `vc_earth` (m/s).
    fn current_body(&self, eta: &SVector<f64, N>, vc_earth: &Vector3<f64>) -> SVector<f64, N>;
    /// A copy whose every inertial, damping and restoring parameter is multiplied by `factor`
    /// (the controller's nominal model, docs/model.md).
    fn scaled(&self, factor: f64) -> Result<Self>;
    /// ν̇ = M⁻¹ (τ − C_RB(ν)ν − C_A(ν_r)ν_r − D(ν_r)ν_r − g(η)), ν_r = ν − ν_c (Eq. 1).
    fn nu_dot(
        &self,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
        tau: &SVector<f64, N>,
        nu_c: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let nu_r = nu - nu_c;
        self.mass_inv() * (tau - self.forces(eta, nu, &nu_r))
    }
    /// [`Vehicle::nu_dot`] with the sin/cos of η's Euler angles given (`tr`, of η[3..6] for a
    /// 6-DOF vehicle; vehicles without them ignore it): the navigation filter's prediction,
    /// which has them from its rotation.
    fn nu_dot_trig(
        &self,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
        tau: &SVector<f64, N>,
        nu_c: &SVector<f64, N>,
        _tr: &kinematics::Trig,
    ) -> SVector<f64, N> {
        self.nu_dot(eta, nu, tau, nu_c)
    }
    /// (J, J⁻¹, J̇ν) at once; vehicles may share work between them.
    #[allow(non_snake_case)]
    fn J_all(
        &self,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
    ) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, N>, SVector<f64, N>)> {
        Ok((self.J(eta)?, self.J_inv(eta), self.J_dot(eta, nu)? * nu))
    }
    /// (J, J⁻¹, J̇ν, n̂) with n̂ = [`Vehicle::forces`](η, ν, ν): the model-based controller's
    /// per-step terms at once; vehicles may share work (the trigonometric functions).
    #[allow(non_snake_case, clippy::type_complexity)]
    fn J_all_forces(
        &self,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
    ) -> Result<(
        SMatrix<f64, N, N>,
        SMatrix<f64, N, N>,
        SVector<f64, N>,
        SVector<f64, N>,
    )> {
        let (j, j_inv, j_dot_nu) = self.J_all(eta, nu)?;
        Ok((j, j_inv, j_dot_nu, self.forces(eta, nu, nu)))
    }
    /// [`Vehicle::forces`](η, ν, ν − ν_c) for each earth-frame current of `vc_earth`
    /// (ν_c = [`Vehicle::current_body`]): the motion estimator's model and its Jacobian in
    /// the current at one state; vehicles may share work between them.
    fn forces_in_currents<const K: usize>(
        &self,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
        vc_earth: &[Vector3<f64>; K],
    ) -> [SVector<f64, N>; K] {
        std::array::from_fn(|k| {
            let nu_r = *nu - self.current_body(eta, &vc_earth[k]);
            self.forces(eta, nu, &nu_r)
        })
    }
    /// (η̇, ν̇) of Eq. 1 with the earth-frame current `vc_earth`; vehicles may share work.
    fn state_derivative(
        &self,
        eta: &SVector<f64, N>,
        nu: &SVector<f64, N>,
        tau: &SVector<f64, N>,
        vc_earth: &Vector3<f64>,
    ) -> Result<(SVector<f64, N>, SVector<f64, N>)> {
        let j = self.J(eta)?;
        let nu_c = self.current_body(eta, vc_earth);
        Ok((j * nu, self.nu_dot(eta, nu, tau, &nu_c)))
    }
    /// ½ νᵀ M ν (J), the kinetic energy including added mass.
    fn kinetic_energy(&self, nu: &SVector<f64, N>) -> f64 {
        0.5 * nu.dot(&(self.mass() * nu))
    }
}

/// Parameters of a 6-DOF vehicle in Fossen's form, body frame about the origin CO.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Fossen6Params {
    /// Mass m (kg).
    pub mass: f64,
    /// Centre of gravity r_g relative to CO (m, body frame).
    pub r_g: [f64; 3],
    /// Centre of buoyancy r_b relative to CO (m, body frame).
    pub r_b: [f64; 3],
    /// Inertia I_o about CO (kg·m²), row-major 3×3.
    pub inertia: [[f64; 3]; 3],
    /// Added-mass matrix M_A (kg, kg·m, kg·m²), row-major 6×6.
    pub added_mass: [[f64; 6]; 6],
    /// Linear damping diagonal D_lin (N·s/m, N·m·s/rad).
    pub d_lin: [f64; 6],
    /// Quadratic damping diagonal D_quad, D(ν_r) = diag(D_lin + D_quad |ν_r|).
    pub d_quad: [f64; 6],
    /// Weight W = m g (N).
    pub weight: f64,
    /// Buoyancy B (N).
    pub buoyancy: f64,
}

impl Fossen6Params {
    /// The ODIN-like sphere of docs/model.md (ODIN's published size and mass; Podder and Sarkar's
    /// table is not available): m = 125 kg, r = 0.31 m, ρ = 1025 kg/m³, B = W + 10 N.
    pub fn odin() -> Self {
        let (m, r, rho) = (125.0_f64, 0.31_f64, 1025.0_f64);
        let pi = std::f64::consts::PI;
        let a = 0.5 * rho * (4.0 / 3.0) * pi * r.powi(3);
        let c = 0.5 * rho * 0.5 * pi * r * r;
        let w = m * 9.81;
        let mut ma = [[0.0; 6]; 6];
        for (i, v) in [a, a, a, 0.5, 0.5, 0.5].into_iter().enumerate() {
            ma[i][i] = v;
        }
        Fossen6Params {
            mass: m,
            r_g: [0.0, 0.0, 0.05],
            r_b: [0.0; 3],
            inertia: [[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 5.0]],
            added_mass: ma,
            d_lin: [20.0, 20.0, 20.0, 5.0, 5.0, 5.0],
            d_quad: [c, c, c, 10.0, 10.0, 10.0],
            weight: w,
            buoyancy: w + 10.0,
        }
    }
}

/// M_RB of Fossen (2011), Eq. 3.44: [[m I, −m S(r_g)], [m S(r_g), I_o]].
pub fn m_rb(mass: f64, r_g: &Vector3<f64>, inertia: &Matrix3<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    let s = skew(r_g) * mass;
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * mass));
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-s));
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&s);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(inertia);
    m
}

/// Coriolis–centripetal matrix from a symmetric inertia matrix (Fossen 2011, Thm 3.2):
/// C(ν) = [[0, −S(M11ν1 + M12ν2)], [−S(M11ν1 + M12ν2), −S(M21ν1 + M22ν2)]]. Skew-symmetric.
pub fn m2c(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Matrix6<f64> {
    let (a, b) = m2c_ab(m, nu);
    let sa = skew(&a);
    let mut c = Matrix6::zeros();
    c.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-skew(&b)));
    c
}

/// M x for a 6×6 M, accumulated over the columns in order, y = ((M₀ x₀ + M₁ x₁) + …) + M₅ x₅
/// (Mⱼ the columns): the same operations in the same order as nalgebra's `m * x`, so the same
/// bits, without its generic loop (the plant evaluates three of these per RK4 stage).
#[inline(always)]
pub fn mul6(m: &Matrix6<f64>, x: &Vector6<f64>) -> Vector6<f64> {
    let c = m.as_slice();
    let mut y = [0.0f64; 6];
    for (i, yi) in y.iter_mut().enumerate() {
        *yi = c[i] * x[0];
    }
    for j in 1..6 {
        let col = &c[6 * j..6 * j + 6];
        for i in 0..6 {
            y[i] += col[i] * x[j];
        }
    }
    Vector6::from(y)
}

/// M x for a 6×6 M whose off-diagonal entries are +0 (`d` its diagonal): one product per
/// DOF, the dense product's values for finite x (its other terms are zeros; a non-finite x_j
/// stays in its own row).
#[inline(always)]
pub fn diag_mul6(d: &Vector6<f64>, x: &Vector6<f64>) -> Vector6<f64> {
    d.component_mul(x)
}

/// M_RB ν for M_RB = [[m I, −m S(r_g)], [m S(r_g), I_o]] (Eq. 3.44 of Fossen 2011) from
/// m, m r_g and I_o: [m ν₁ − (m r_g) × ν₂, (m r_g) × ν₁ + I_o ν₂], 24 multiplications
/// instead of the dense product's 36 (the same values to rounding).
#[inline(always)]
fn m_rb_mul(
    mass: f64,
    mr_g: &Vector3<f64>,
    inertia: &Matrix3<f64>,
    nu: &Vector6<f64>,
) -> Vector6<f64> {
    let nu1 = Vector3::new(nu[0], nu[1], nu[2]);
    let nu2 = Vector3::new(nu[3], nu[4], nu[5]);
    let top = nu1 * mass - mr_g.cross(&nu2);
    let bot = mr_g.cross(&nu1) + inertia * nu2;
    Vector6::new(top[0], top[1], top[2], bot[0], bot[1], bot[2])
}

#[inline(always)]
fn m2c_ab(m: &Matrix6<f64>, nu: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let mv = mul6(m, nu);
    (
        Vector3::new(mv[0], mv[1], mv[2]),
        Vector3::new(mv[3], mv[4], mv[5]),
    )
}

/// C(ν) ν from [`m2c`] without forming the matrix: [−a × ν2, −a × ν1 − b × ν2].
#[inline(always)]
pub fn m2c_times(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
    m2c_times_of(&mul6(m, nu), nu)
}

/// [`m2c_times`] from the product `mv` = M ν.
#[inline(always)]
fn m2c_times_of(mv: &Vector6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
    let a = Vector3::new(mv[0], mv[1], mv[2]);
    let b = Vector3::new(mv[3], mv[4], mv[5]);
    let nu1 = Vector3::new(nu[0], nu[1], nu[2]);
    let nu2 = Vector3::new(nu[3], nu[4], nu[5]);
    let top = -a.cross(&nu2);
    let bot = -a.cross(&nu1) - b.cross(&nu2);
    Vector6::new(top[0], top[1], top[2], bot[0], bot[1], bot[2])
}

/// Restoring forces and moments g(η) (Fossen 2011, Eq. 4.6), W weight, B buoyancy.
pub fn gvect(
    w: f64,
    b: f64,
    r_g: &Vector3<f64>,
    r_b: &Vector3<f64>,
    eta: &Vector6<f64>,
) -> Vector6<f64> {
    gvect_trig(w, b, r_g, r_b, &kinematics::Trig::of(eta))
}

/// [`gvect`] from precomputed sin/cos of the Euler angles.
#[inline]
pub fn gvect_trig(
    w: f64,
    b: f64,
    r_g: &Vector3<f64>,
    r_b: &Vector3<f64>,
    tr: &kinematics::Trig,
) -> Vector6<f64> {
    let (sphi, cphi, sth, cth) = (tr.sphi, tr.cphi, tr.sth, tr.cth);
    let (xg, yg, zg) = (r_g[0], r_g[1], r_g[2]);
    let (xb, yb, zb) = (r_b[0], r_b[1], r_b[2]);
    Vector6::new(
        (w - b) * sth,
        -(w - b) * cth * sphi,
        -(w - b) * cth * cphi,
        -(yg * w - yb * b) * cth * cphi + (zg * w - zb * b) * cth * sphi,
        (zg * w - zb * b) * sth + (xg * w - xb * b) * cth * cphi,
        -(xg * w - xb * b) * cth * sphi - (yg * w - yb * b) * sth,
    )
}

/// [`gvect_trig`] from its constant factors `c` = [W − B, x_g W − x_b B, y_g W − y_b B,
/// z_g W − z_b B] (formed once by [`Fossen6::new`] with the operations of `gvect_trig`): the
/// same bits.
#[inline(always)]
fn gvect_coef(c: &[f64; 4], tr: &kinematics::Trig) -> Vector6<f64> {
    let (sphi, cphi, sth, cth) = (tr.sphi, tr.cphi, tr.sth, tr.cth);
    let [wb, xgw, ygw, zgw] = *c;
    Vector6::new(
        wb * sth,
        -wb * cth * sphi,
        -wb * cth * cphi,
        -ygw * cth * cphi + zgw * cth * sphi,
        zgw * sth + xgw * cth * cphi,
        -xgw * cth * sphi - ygw * sth,
    )
}

/// Check a square matrix for finiteness, symmetry and positive definiteness.
pub fn check_spd<const N: usize>(name: &str, m: &SMatrix<f64, N, N>) -> Result<()> {
    for (i, x) in m.iter().enumerate() {
        check_finite(&format!("{name}[{}][{}]", i % N, i / N), *x)?;
    }
    let asym = (m - m.transpose()).abs().max();
    if asym > 1e-9 * (1.0 + m.abs().max()) {
        return Err(AuvError::invalid(
            name,
            format!("a matrix with asymmetry {asym:e}"),
            "a symmetric matrix",
        ));
    }
    if Cholesky::new(*m).is_none() {
        return Err(AuvError::invalid(
            name,
            "a matrix that is not positive definite",
            "a symmetric positive definite matrix",
        ));
    }
    Ok(())
}

/// The 6-DOF Fossen model of Eq. 1 with constants (M, M⁻¹) computed once.
#[derive(Clone, Debug)]
pub struct Fossen6 {
    /// The parameters it was built from.
    pub params: Fossen6Params,
    m_rb: Matrix6<f64>,
    m_a: Matrix6<f64>,
    m: Matrix6<f64>,
    m_inv: Matrix6<f64>,
    d_lin: Vector6<f64>,
    d_quad: Vector6<f64>,
    r_g: Vector3<f64>,
    r_b: Vector3<f64>,
    /// The constant factors of g(η) (Fossen 2011, Eq. 4.6), computed once:
    /// [W − B, x_g W − x_b B, y_g W − y_b B, z_g W − z_b B].
    g_coef: [f64; 4],
    /// M_A's diagonal when its off-diagonal entries are all +0 ([`diag_mul6`]).
    m_a_diag: Option<Vector6<f64>>,
    /// m r_g and I_o, for M_RB ν ([`m_rb_mul`]).
    mr_g: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl Fossen6 {
    /// Validate the parameters (finite, m > 0, damping ≥ 0, M_RB, M_A symmetric, M positive
    /// definite) and precompute M and M⁻¹.
    pub fn new(params: Fossen6Params) -> Result<Self> {
        let p = &params;
        check_positive("vehicle.mass", p.mass)?;
        check_non_negative("vehicle.weight", p.weight)?;
        check_non_negative("vehicle.buoyancy", p.buoyancy)?;
        for i in 0..3 {
            check_finite(&format!("vehicle.r_g[{i}]"), p.r_g[i])?;
            check_finite(&format!("vehicle.r_b[{i}]"), p.r_b[i])?;
        }
        for i in 0..6 {
            check_non_negative(&format!("vehicle.d_lin[{i}]"), p.d_lin[i])?;
            check_non_negative(&format!("vehicle.d_quad[{i}]"), p.d_quad[i])?;
        }
        let inertia = Matrix3::from_fn(|i, j| p.inertia[i][j]);
        check_spd("vehicle.inertia", &inertia)?;
        let m_a = Matrix6::from_fn(|i, j| p.added_mass[i][j]);
        for (i, x) in m_a.iter().enumerate() {
            check_finite(&format!("vehicle.added_mass[{}][{}]", i % 6, i / 6), *x)?;
        }
        if (m_a - m_a.transpose()).abs().max() > 1e-9 * (1.0 + m_a.abs().max()) {
            return Err(AuvError::invalid(
                "vehicle.added_mass",
                "an asymmetric matrix",
                "a symmetric matrix",
            ));
        }
        let r_g = Vector3::from(p.r_g);
        let r_b = Vector3::from(p.r_b);
        let m_rb = m_rb(p.mass, &r_g, &inertia);
        let m = m_rb + m_a;
        check_spd("vehicle.mass_matrix (M_RB + M_A)", &m)?;
        let m_inv = Cholesky::new(m)
            .expect("checked positive definite")
            .inverse();
        let (w, bu) = (p.weight, p.buoyancy);
        let g_coef = [
            w - bu,
            r_g[0] * w - r_b[0] * bu,
            r_g[1] * w - r_b[1] * bu,
            r_g[2] * w - r_b[2] * bu,
        ];
        let m_a_diag = (0..6)
            .all(|j| (0..6).all(|i| i == j || m_a[(i, j)].to_bits() == 0))
            .then(|| m_a.diagonal());
        Ok(Fossen6 {
            g_coef,
            m_a_diag,
            mr_g: r_g * p.mass,
            inertia,
            m_rb,
            m_a,
            m,
            m_inv,
            d_lin: Vector6::from(p.d_lin),
            d_quad: Vector6::from(p.d_quad),
            r_g,
            r_b,
            params,
        })
    }

    /// The ODIN-like preset ([`Fossen6Params::odin`]).
    pub fn odin() -> Self {
        Fossen6::new(Fossen6Params::odin()).expect("the ODIN preset is valid")
    }

    /// M_RB (Fossen 2011, Eq. 3.44).
    pub fn m_rb(&self) -> &Matrix6<f64> {
        &self.m_rb
    }

    /// M_A.
    pub fn m_a(&self) -> &Matrix6<f64> {
        &self.m_a
    }

    /// C_RB(ν) = m2c(M_RB, ν).
    pub fn c_rb(&self, nu: &Vector6<f64>) -> Matrix6<f64> {
        m2c(&self.m_rb, nu)
    }

    /// C_A(ν_r) = m2c(M_A, ν_r).
    pub fn c_a(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        m2c(&self.m_a, nu_r)
    }

    /// D(ν_r) = diag(D_lin + D_quad |ν_r|).
    pub fn d(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        Matrix6::from_diagonal(&(self.d_lin + self.d_quad.component_mul(&nu_r.abs())))
    }

    /// C_RB(ν)ν + C_A(ν_r)ν_r + D(ν_r)ν_r + g(η) with the trigonometric functions of η given.
    #[inline(always)]
    fn forces_trig(
        &self,
        tr: &kinematics::Trig,
        nu: &Vector6<f64>,
        nu_r: &Vector6<f64>,
    ) -> Vector6<f64> {
        let damping = (self.d_lin + self.d_quad.component_mul(&nu_r.abs())).component_mul(nu_r);
        let g = gvect_coef(&self.g_coef, tr);
        // M_A ν_r: diagonal for a sphere (ODIN), one product per DOF (the same bits)
        let ma_nu = match &self.m_a_diag {
            Some(d) => diag_mul6(d, nu_r),
            None => mul6(&self.m_a, nu_r),
        };
        let mrb_nu = m_rb_mul(self.params.mass, &self.mr_g, &self.inertia, nu);
        m2c_times_of(&mrb_nu, nu) + m2c_times_of(&ma_nu, nu_r) + damping + g
    }

    /// g(η) (Fossen 2011, Eq. 4.6).
    pub fn gvect(&self, eta: &Vector6<f64>) -> Vector6<f64> {
        gvect(
            self.params.weight,
            self.params.buoyancy,
            &self.r_g,
            &self.r_b,
            eta,
        )
    }
}

impl Vehicle<6> for Fossen6 {
    fn mass(&self) -> &Matrix6<f64> {
        &self.m
    }
    fn mass_inv(&self) -> &Matrix6<f64> {
        &self.m_inv
    }
    #[inline]
    fn forces(&self, eta: &Vector6<f64>, nu: &Vector6<f64>, nu_r: &Vector6<f64>) -> Vector6<f64> {
        // (state_derivative and J_all_forces share the trigonometric functions)
        self.forces_trig(&kinematics::Trig::of(eta), nu, nu_r)
    }
    fn nu_dot_trig(
        &self,
        _eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        nu_c: &Vector6<f64>,
        tr: &kinematics::Trig,
    ) -> Vector6<f64> {
        let nu_r = nu - nu_c;
        self.m_inv * (tau - self.forces_trig(tr, nu, &nu_r))
    }
    fn forces_in_currents<const K: usize>(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        vc_earth: &[Vector3<f64>; K],
    ) -> [Vector6<f64>; K] {
        let tr = kinematics::Trig::of(eta);
        let rt = tr.rzyx().transpose();
        std::array::from_fn(|k| {
            let v = rt * vc_earth[k];
            let nu_r = *nu - Vector6::new(v[0], v[1], v[2], 0.0, 0.0, 0.0);
            self.forces_trig(&tr, nu, &nu_r)
        })
    }
    #[inline]
    fn J_all_forces(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
    ) -> Result<(Matrix6<f64>, Matrix6<f64>, Vector6<f64>, Vector6<f64>)> {
        let tr = kinematics::Trig::of(eta);
        let (j, j_inv, j_dot_nu) = kinematics::J_all_trig(&tr, eta, nu)?;
        Ok((j, j_inv, j_dot_nu, self.forces_trig(&tr, nu, nu)))
    }
    fn J(&self, eta: &Vector6<f64>) -> Result<Matrix6<f64>> {
        kinematics::J(eta)
    }
    fn J_inv(&self, eta: &Vector6<f64>) -> Matrix6<f64> {
        kinematics::J_inv(eta)
    }
    fn J_dot(&self, eta: &Vector6<f64>, nu: &Vector6<f64>) -> Result<Matrix6<f64>> {
        kinematics::J_dot(eta, nu)
    }
    fn current_body(&self, eta: &Vector6<f64>, vc_earth: &Vector3<f64>) -> Vector6<f64> {
        let v = Rzyx(eta[3], eta[4], eta[5]).transpose() * vc_earth;
        Vector6::new(v[0], v[1], v[2], 0.0, 0.0, 0.0)
    }
    fn J_all(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
    ) -> Result<(Matrix6<f64>, Matrix6<f64>, Vector6<f64>)> {
        kinematics::J_all(eta, nu)
    }
    #[inline]
    fn state_derivative(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        vc_earth: &Vector3<f64>,
    ) -> Result<(Vector6<f64>, Vector6<f64>)> {
        // one evaluation of the trigonometric functions for J, the current and g(η)
        let tr = kinematics::Trig::of(eta);
        let r = tr.rzyx();
        let t = tr.tzyx(eta[4])?;
        let v1 = r * Vector3::new(nu[0], nu[1], nu[2]);
        let v2 = t * Vector3::new(nu[3], nu[4], nu[5]);
        let vc = r.transpose() * vc_earth;
        let nu_r = Vector6::new(
            nu[0] - vc[0],
            nu[1] - vc[1],
            nu[2] - vc[2],
            nu[3],
            nu[4],
            nu[5],
        );
        let f = self.forces_trig(&tr, nu, &nu_r);
        Ok((
            Vector6::new(v1[0], v1[1], v1[2], v2[0], v2[1], v2[2]),
            mul6(&self.m_inv, &(tau - f)),
        ))
    }
    fn scaled(&self, factor: f64) -> Result<Self> {
        check_positive("uncertainty (nominal/true factor)", factor)?;
        let mut p = self.params.clone();
        p.mass *= factor;
        p.weight *= factor;
        p.buoyancy *= factor;
        p.inertia.iter_mut().flatten().for_each(|x| *x *= factor);
        p.added_mass.iter_mut().flatten().for_each(|x| *x *= factor);
        p.d_lin.iter_mut().for_each(|x| *x *= factor);
        p.d_quad.iter_mut().for_each(|x| *x *= factor);
        Fossen6::new(p)
    }
}

/// Parameters of the 1-DOF yaw model of Eq. 28: M_ψ ṙ + D_ψ1 r + D_ψ2 r|r| + g_ψ = T_r.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Yaw1Params {
    /// M_ψ (kg·m²).
    pub inertia: f64,
    /// D_ψ1 (N·m·s/rad).
    pub d_lin: f64,
    /// D_ψ2 (N·m·s²/rad²).
    pub d_quad: f64,
    /// g_ψ (N·m), a constant restoring/bias moment.
    pub restoring: f64,
}

impl Yaw1Params {
    /// Beaver 2 (§5.2, Zhang et al. 2015): 22.0753, 4.4458, 15.4308, 0.5828.
    pub fn beaver2() -> Self {
        Yaw1Params {
            inertia: 22.0753,
            d_lin: 4.4458,
            d_quad: 15.4308,
            restoring: 0.5828,
        }
    }
}

/// The yaw model of Eq. 28 as a 1-DOF [`Vehicle`]: η = [ψ], ν = [r], J = 1.
#[derive(Clone, Debug)]
pub struct Yaw1 {
    /// The parameters it was built from.
    pub params: Yaw1Params,
    m: Matrix1<f64>,
    m_inv: Matrix1<f64>,
}

impl Yaw1 {
    /// Validate (M_ψ > 0, damping ≥ 0, finite g_ψ).
    pub fn new(params: Yaw1Params) -> Result<Self> {
        check_positive("vehicle.inertia", params.inertia)?;
        check_non_negative("vehicle.d_lin", params.d_lin)?;
        check_non_negative("vehicle.d_quad", params.d_quad)?;
        check_finite("vehicle.restoring", params.restoring)?;
        Ok(Yaw1 {
            m: Matrix1::new(params.inertia),
            m_inv: Matrix1::new(1.0 / params.inertia),
            params,
        })
    }

    /// Beaver 2 preset.
    pub fn beaver2() -> Self {
        Yaw1::new(Yaw1Params::beaver2()).expect("the Beaver 2 preset is valid")
    }
}

impl Vehicle<1> for Yaw1 {
    fn mass(&self) -> &Matrix1<f64> {
        &self.m
    }
    fn mass_inv(&self) -> &Matrix1<f64> {
        &self.m_inv
    }
    #[inline]
    fn forces(&self, _eta: &Vector1<f64>, _nu: &Vector1<f64>, nu_r: &Vector1<f64>) -> Vector1<f64> {
        let r = nu_r[0];
        let p = &self.params;
        Vector1::new(p.d_lin * r + p.d_quad * r * r.abs() + p.restoring)
    }
    fn J(&self, _eta: &Vector1<f64>) -> Result<Matrix1<f64>> {
        Ok(Matrix1::identity())
    }
    fn J_inv(&self, _eta: &Vector1<f64>) -> Matrix1<f64> {
        Matrix1::identity()
    }
    fn J_dot(&self, _eta: &Vector1<f64>, _nu: &Vector1<f64>) -> Result<Matrix1<f64>> {
        Ok(Matrix1::zeros())
    }
    fn current_body(&self, _eta: &Vector1<f64>, _vc: &Vector3<f64>) -> Vector1<f64> {
        Vector1::zeros()
    }
    fn scaled(&self, factor: f64) -> Result<Self> {
        check_positive("uncertainty (nominal/true factor)", factor)?;
        let p = &self.params;
        Yaw1::new(Yaw1Params {
            inertia: p.inertia * factor,
            d_lin: p.d_lin * factor,
            d_quad: p.d_quad * factor,
            restoring: p.restoring * factor,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// mul6 is nalgebra's M x to the bit, the diagonal and M_RB products the dense ones' values
    /// (to rounding for M_RB); the controller's and the motion estimator's shared
    /// trigonometry gives the bits of the separate calls.
    #[test]
    fn shared_forms_give_the_same_bits() {
        let v = Fossen6::new(Fossen6Params {
            r_g: [0.03, -0.02, 0.06],
            r_b: [-0.01, 0.015, -0.02],
            ..Fossen6Params::odin()
        })
        .unwrap();
        let mut rnd = crate::testing::xorshift(0x9e37_79b9_7f4a_7c15u64);
        let bits = |x: &Vector6<f64>| x.map(f64::to_bits);
        for _ in 0..200 {
            let m = Matrix6::from_fn(|_, _| rnd(-3.0, 3.0));
            let x = Vector6::from_fn(|_, _| rnd(-2.0, 2.0));
            assert_eq!(bits(&mul6(&m, &x)), bits(&(m * x)));
            // a diagonal M: the products alone where they are the dense sum, with zeros,
            // signed zeros and non-finite entries among x
            let d = Vector6::from_fn(|i, _| if i == 2 { 0.0 } else { rnd(-3.0, 3.0) });
            let mut xs = x;
            let specials = [0.0, -0.0, f64::INFINITY, f64::NAN, -1e-300];
            let k = (rnd(0.0, 6.0) as usize).min(5);
            xs[k] = specials[(rnd(0.0, 5.0) as usize).min(4)];
            for (dd, xx) in [(d, x), (d, xs), (Vector6::repeat(1.5), x)] {
                let m = Matrix6::from_diagonal(&dd);
                let (a, b) = (diag_mul6(&dd, &xx), mul6(&m, &xx));
                // the dense product's values for a finite x; a non-finite x_k in row k
                if xx.iter().all(|v| v.is_finite()) {
                    assert_eq!(a, b);
                } else {
                    assert!(!a[k].is_finite());
                }
            }
            // M_RB ν written out: the dense product to rounding
            let mrb = v.m_rb * x;
            let got = m_rb_mul(v.params.mass, &v.mr_g, &v.inertia, &x);
            assert!(
                (got - mrb).amax() <= 1e-14 * (1.0 + mrb.amax()),
                "{got} {mrb}"
            );
            // and the vehicle's M_A (ODIN's is diagonal) takes that path
            assert!(v.m_a_diag.is_some());
            let eta = Vector6::from_fn(|i, _| {
                if i < 3 {
                    rnd(-5.0, 5.0)
                } else {
                    rnd(-1.2, 1.2)
                }
            });
            let nu = Vector6::from_fn(|_, _| rnd(-1.0, 1.0));
            let (j, ji, jdn, n) = v.J_all_forces(&eta, &nu).unwrap();
            let (j2, ji2, jdn2) = v.J_all(&eta, &nu).unwrap();
            assert_eq!(j.map(f64::to_bits), j2.map(f64::to_bits));
            assert_eq!(ji.map(f64::to_bits), ji2.map(f64::to_bits));
            assert_eq!(bits(&jdn), bits(&jdn2));
            assert_eq!(bits(&n), bits(&v.forces(&eta, &nu, &nu)));
            // g(η) from the precomputed factors: the bits of the formula with W, B, r_g, r_b
            let p = &v.params;
            let want = gvect(p.weight, p.buoyancy, &v.r_g, &v.r_b, &eta);
            assert_eq!(
                bits(&gvect_coef(&v.g_coef, &kinematics::Trig::of(&eta))),
                bits(&want)
            );
            let vcs = [
                Vector3::new(rnd(-1.0, 1.0), rnd(-1.0, 1.0), rnd(-1.0, 1.0)),
                Vector3::new(rnd(-1.0, 1.0), rnd(-1.0, 1.0), rnd(-1.0, 1.0)),
            ];
            let tau = Vector6::from_fn(|_, _| rnd(-50.0, 50.0));
            let nu_c = v.current_body(&eta, &vcs[0]);
            let tr = kinematics::Trig::of(&eta);
            assert_eq!(
                bits(&v.nu_dot_trig(&eta, &nu, &tau, &nu_c, &tr)),
                bits(&v.nu_dot(&eta, &nu, &tau, &nu_c))
            );
            let got = v.forces_in_currents(&eta, &nu, &vcs);
            for (g, vc) in got.iter().zip(&vcs) {
                let nu_r = nu - v.current_body(&eta, vc);
                assert_eq!(bits(g), bits(&v.forces(&eta, &nu, &nu_r)));
            }
        }
    }
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn coriolis_is_skew_symmetric(u in -2.0f64..2.0, v in -2.0f64..2.0, w in -2.0f64..2.0,
                                      p in -1.0f64..1.0, q in -1.0f64..1.0, r in -1.0f64..1.0) {
            let veh = Fossen6::odin();
            let nu = Vector6::new(u, v, w, p, q, r);
            let c = veh.c_rb(&nu) + veh.c_a(&nu);
            prop_assert!((c + c.transpose()).norm() < 1e-10);
            // the matrix-free product agrees with the matrix
            prop_assert!((m2c_times(veh.m_rb(), &nu) - veh.c_rb(&nu) * nu).norm() < 1e-10);
            // νᵀ C(ν) ν = 0: Coriolis forces do no work
            prop_assert!(nu.dot(&(c * nu)).abs() < 1e-9);
        }
    }

    #[test]
    fn odin_values() {
        let v = Fossen6::odin();
        let a = 0.5 * 1025.0 * (4.0 / 3.0) * std::f64::consts::PI * 0.31f64.powi(3);
        assert_relative_eq!(v.mass()[(0, 0)], 125.0 + a, epsilon = 1e-9);
        assert_relative_eq!(v.mass()[(3, 3)], 5.5, epsilon = 1e-12);
        assert_relative_eq!(
            v.mass() * v.mass_inv(),
            Matrix6::identity(),
            epsilon = 1e-12
        );
        // positively buoyant by 10 N: at rest, level, the vehicle is pushed up (−z in NED)
        let g = v.gvect(&Vector6::zeros());
        assert_relative_eq!(g[2], 10.0, epsilon = 1e-9);
    }

    /// The ODIN-like preset pinned, value by value, to the table of docs/model.md §1 (the paper
    /// prints no ODIN parameters; §5.1 cites Podder & Sarkar 2001): literals typed from that
    /// table, with a = ½ρ(4/3)πr³ and c = ½ρ C_d πr² (ρ = 1025, r = 0.31, C_d = 0.5) evaluated
    /// by hand to 10 digits.
    #[test]
    fn odin_preset_is_the_documented_table() {
        let p = Fossen6Params::odin();
        let (a, c) = (63.953_977_61, 77.363_682_59);
        assert_eq!(p.mass, 125.0);
        assert_eq!(p.r_g, [0.0, 0.0, 0.05]);
        assert_eq!(p.r_b, [0.0, 0.0, 0.0]);
        assert_eq!(
            p.inertia,
            [[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 5.0]]
        );
        assert_eq!(p.d_lin, [20.0, 20.0, 20.0, 5.0, 5.0, 5.0]);
        for (i, x) in [c, c, c, 10.0, 10.0, 10.0].iter().enumerate() {
            assert_relative_eq!(p.d_quad[i], *x, max_relative = 1e-9);
        }
        let ma_diag = [a, a, a, 0.5, 0.5, 0.5];
        for (i, d) in ma_diag.iter().enumerate() {
            for j in 0..6 {
                let x = if i == j { *d } else { 0.0 };
                assert_relative_eq!(p.added_mass[i][j], x, max_relative = 1e-9);
            }
        }
        assert_eq!(p.weight, 1226.25);
        assert_eq!(p.buoyancy, 1236.25);
        // the resulting M of the same section: M_11 ≈ 188.95, M_44 = 5.5, m z_g = 6.25
        let v = Fossen6::new(p).unwrap();
        assert_relative_eq!(v.mass()[(0, 0)], 188.953_977_61, max_relative = 1e-9);
        assert_relative_eq!(v.mass()[(4, 4)], 5.5, max_relative = 1e-12);
        assert_relative_eq!(v.mass()[(0, 4)], 6.25, max_relative = 1e-12);
        assert_relative_eq!(v.mass()[(1, 3)], -6.25, max_relative = 1e-12);
    }

    /// Beaver 2's yaw model pinned to the paper's §5.2 (Eq. 28): M_ψ = 22.0753,
    /// D_ψ1 = 4.4458, D_ψ2 = 15.4308, g_ψ = 0.5828.
    #[test]
    fn beaver2_preset_is_the_printed_values() {
        assert_eq!(
            Yaw1Params::beaver2(),
            Yaw1Params {
                inertia: 22.0753,
                d_lin: 4.4458,
                d_quad: 15.4308,
                restoring: 0.5828,
            }
        );
    }

    use crate::kinematics::rotation_by_hand;

    /// A vehicle that drifts with a uniform current without rotating (ν₁ = ν_c = Rᵀ v_c,
    /// ν₂ = 0) feels no drag, no added-mass force and no Coriolis force (C_RB(ν)ν = 0 for
    /// ν₂ = 0): M ν̇ = τ − g(η). Both the trait's ν̇ and Fossen6's own state derivative.
    #[test]
    fn vehicle_drifting_with_the_current_feels_only_thrust_and_restoring_forces() {
        let v = Fossen6::odin();
        let vc = Vector3::new(0.4, -0.3, 0.1);
        let tau = Vector6::new(3.0, -2.0, 1.0, 0.3, -0.2, 0.1);
        for (phi, theta, psi) in [(0.3, -0.2, 1.1), (-0.5, 0.4, -2.0)] {
            let eta = Vector6::new(1.0, 2.0, -3.0, phi, theta, psi);
            let vb = rotation_by_hand(phi, theta, psi).transpose() * vc;
            let nu = Vector6::new(vb[0], vb[1], vb[2], 0.0, 0.0, 0.0);
            let nu_c = v.current_body(&eta, &vc);
            assert_relative_eq!(nu_c, nu, epsilon = 1e-12);
            let expected = v.mass_inv() * (tau - v.gvect(&eta));
            assert_relative_eq!(v.nu_dot(&eta, &nu, &tau, &nu_c), expected, epsilon = 1e-10);
            let (eta_dot, nu_dot) = v.state_derivative(&eta, &nu, &tau, &vc).unwrap();
            assert_relative_eq!(nu_dot, expected, epsilon = 1e-10);
            // η̇ = J ν: the body drifts with the earth-frame current
            assert_relative_eq!(
                eta_dot,
                Vector6::new(vc[0], vc[1], vc[2], 0.0, 0.0, 0.0),
                epsilon = 1e-12
            );
            // still water: the same motion is braked by drag
            let (_, still) = v
                .state_derivative(&eta, &nu, &tau, &Vector3::zeros())
                .unwrap();
            assert!((still - expected).norm() > 1e-3);
        }
    }

    /// The controller's form of the forces, by hand for a pure translation of ODIN (ν₂ = 0,
    /// diagonal M_A: no Coriolis term) at zero attitude: the drag D_lin u + D_quad u|u| on each
    /// translational DOF plus g(0) = (0, 0, B − W, 0, 0, 0); with a current, the drag acts on
    /// ν_r and agrees with the state derivative.
    #[test]
    fn forces_by_hand_for_a_translation() {
        let v = Fossen6::odin();
        let p = &v.params;
        let nu = Vector6::new(0.7, -0.4, 0.2, 0.0, 0.0, 0.0);
        let f = v.forces(&Vector6::zeros(), &nu, &nu);
        for i in 0..3 {
            let d = p.d_lin[i] * nu[i] + p.d_quad[i] * nu[i] * nu[i].abs();
            let g = if i == 2 { p.buoyancy - p.weight } else { 0.0 };
            assert_relative_eq!(f[i], d + g, epsilon = 1e-9);
        }
        for i in 3..6 {
            assert_relative_eq!(f[i], 0.0, epsilon = 1e-9);
        }
        // with a current: ν̇ of the state derivative = M⁻¹(τ − forces(η, ν, ν − ν_c))
        let eta = Vector6::new(0.0, 0.0, 0.0, 0.3, -0.2, 0.5);
        let nu = Vector6::new(0.7, -0.4, 0.2, 0.1, -0.3, 0.2);
        let vc = Vector3::new(0.3, 0.2, -0.1);
        let tau = Vector6::new(1.0, 2.0, 3.0, 0.1, 0.2, 0.3);
        let nu_r = nu - v.current_body(&eta, &vc);
        let (_, nd) = v.state_derivative(&eta, &nu, &tau, &vc).unwrap();
        assert_relative_eq!(
            nd,
            v.mass_inv() * (tau - v.forces(&eta, &nu, &nu_r)),
            epsilon = 1e-10
        );
    }

    /// The nominal model multiplies every inertial, damping and restoring parameter, and
    /// nothing else.
    #[test]
    fn scaled_multiplies_every_parameter() {
        let mut p = Fossen6Params::odin();
        p.added_mass[0][4] = 2.0;
        p.added_mass[4][0] = 2.0;
        p.inertia[0][1] = 0.3;
        p.inertia[1][0] = 0.3;
        let v = Fossen6::new(p.clone()).unwrap();
        let n = v.scaled(0.7).unwrap().params;
        assert_relative_eq!(n.mass, 0.7 * p.mass);
        assert_relative_eq!(n.weight, 0.7 * p.weight);
        assert_relative_eq!(n.buoyancy, 0.7 * p.buoyancy);
        assert_eq!((n.r_g, n.r_b), (p.r_g, p.r_b));
        for i in 0..6 {
            assert_relative_eq!(n.d_lin[i], 0.7 * p.d_lin[i]);
            assert_relative_eq!(n.d_quad[i], 0.7 * p.d_quad[i]);
            for j in 0..6 {
                assert_relative_eq!(n.added_mass[i][j], 0.7 * p.added_mass[i][j]);
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                assert_relative_eq!(n.inertia[i][j], 0.7 * p.inertia[i][j]);
            }
        }
        let y = Yaw1::beaver2().scaled(0.5).unwrap().params;
        assert_eq!(
            (y.inertia, y.d_lin, y.d_quad, y.restoring),
            (22.0753 * 0.5, 4.4458 * 0.5, 15.4308 * 0.5, 0.5828 * 0.5)
        );
        assert!(Yaw1::beaver2().scaled(-1.0).is_err());
    }

    /// Symmetry is checked to a tolerance relative to the largest entry, 1e-9 (1 + max|m|).
    #[test]
    fn symmetry_tolerance_is_relative() {
        let m = |a: f64| Matrix3::new(0.5, a, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.5);
        // threshold 1e-9 · 1.5: an asymmetry of 1.2e-9 passes, 1.6e-9 does not
        assert!(check_spd("m", &m(1.2e-9)).is_ok());
        let e = check_spd("m", &m(1.6e-9)).unwrap_err().to_string();
        assert!(e.contains("asymmetry"), "{e}");
        let e = check_spd(
            "m",
            &Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0),
        );
        assert!(e.unwrap_err().to_string().contains("positive definite"));
        let mut p = Fossen6Params::odin();
        p.added_mass[0][1] = 1.0;
        let e = Fossen6::new(p).unwrap_err().to_string();
        assert!(e.contains("vehicle.added_mass"), "{e}");
        type Edit = fn(&mut Fossen6Params);
        let cases: [(Edit, &str); 7] = [
            (|p: &mut Fossen6Params| p.weight = -1.0, "vehicle.weight"),
            (
                |p: &mut Fossen6Params| p.buoyancy = -1.0,
                "vehicle.buoyancy",
            ),
            (
                |p: &mut Fossen6Params| p.r_g[1] = f64::NAN,
                "vehicle.r_g[1]",
            ),
            (
                |p: &mut Fossen6Params| p.r_b[2] = f64::NAN,
                "vehicle.r_b[2]",
            ),
            (
                |p: &mut Fossen6Params| p.d_lin[4] = -1.0,
                "vehicle.d_lin[4]",
            ),
            (
                |p: &mut Fossen6Params| p.d_quad[5] = -1.0,
                "vehicle.d_quad[5]",
            ),
            (
                |p: &mut Fossen6Params| p.added_mass[2][3] = f64::NAN,
                "vehicle.added_mass[2][3]",
            ),
        ];
        for (f, name) in cases {
            let mut p = Fossen6Params::odin();
            f(&mut p);
            let e = Fossen6::new(p).unwrap_err().to_string();
            assert!(e.contains(&format!("`{name}`")), "{name}: {e}");
        }
        for (y, name) in [
            (
                Yaw1Params {
                    inertia: 0.0,
                    ..Yaw1Params::beaver2()
                },
                "vehicle.inertia",
            ),
            (
                Yaw1Params {
                    d_lin: -1.0,
                    ..Yaw1Params::beaver2()
                },
                "vehicle.d_lin",
            ),
            (
                Yaw1Params {
                    d_quad: -1.0,
                    ..Yaw1Params::beaver2()
                },
                "vehicle.d_quad",
            ),
            (
                Yaw1Params {
                    restoring: f64::NAN,
                    ..Yaw1Params::beaver2()
                },
                "vehicle.restoring",
            ),
        ] {
            let e = Yaw1::new(y).unwrap_err().to_string();
            assert!(e.contains(&format!("`{name}`")), "{name}: {e}");
        }
    }

    /// Beaver 2's yaw model by hand: M_ψ ṙ = T_r − D_ψ1 r − D_ψ2 r|r| − g_ψ (Eq. 28), J = 1.
    #[test]
    fn yaw_model_by_hand() {
        let y = Yaw1::beaver2();
        for r in [0.4, -0.7] {
            let (eta_dot, nu_dot) = y
                .state_derivative(
                    &Vector1::new(0.3),
                    &Vector1::new(r),
                    &Vector1::new(2.0),
                    &Vector3::new(1.0, 1.0, 0.0),
                )
                .unwrap();
            assert_relative_eq!(eta_dot[0], r);
            let expected = (2.0 - 4.4458 * r - 15.4308 * r * r.abs() - 0.5828) / 22.0753;
            assert_relative_eq!(nu_dot[0], expected, epsilon = 1e-12);
        }
        let z = Vector1::new(0.3);
        assert_eq!(y.J(&z).unwrap(), Matrix1::identity());
        assert_eq!(y.J_inv(&z), Matrix1::identity());
        assert_eq!(y.J_dot(&z, &z).unwrap(), Matrix1::zeros());
        assert_eq!(y.mass_inv()[0], 1.0 / 22.0753);
    }

    #[test]
    fn restoring_moments_right_the_vehicle() {
        let v = Fossen6::odin();
        // CG below CB (z_g > 0 in NED): a positive roll gives a positive g4, i.e. ν̇4 < 0
        for &ang in &[0.1, 0.5, -0.3] {
            let eta = Vector6::new(0.0, 0.0, 0.0, ang, 0.0, 0.0);
            let nd = v.nu_dot(
                &eta,
                &Vector6::zeros(),
                &Vector6::zeros(),
                &Vector6::zeros(),
            );
            assert!(nd[3] * ang < 0.0, "roll {ang}: p_dot {}", nd[3]);
            let eta = Vector6::new(0.0, 0.0, 0.0, 0.0, ang, 0.0);
            let nd = v.nu_dot(
                &eta,
                &Vector6::zeros(),
                &Vector6::zeros(),
                &Vector6::zeros(),
            );
            assert!(nd[4] * ang < 0.0, "pitch {ang}: q_dot {}", nd[4]);
        }
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut p = Fossen6Params::odin();
        p.mass = -1.0;
        let e = Fossen6::new(p).unwrap_err().to_string();
        assert!(e.contains("vehicle.mass"), "{e}");
        let mut p = Fossen6Params::odin();
        p.added_mass[0][0] = -1e4;
        let e = Fossen6::new(p).unwrap_err().to_string();
        assert!(e.contains("positive definite"), "{e}");
        let mut p = Fossen6Params::odin();
        p.inertia[0][1] = f64::NAN;
        assert!(Fossen6::new(p)
            .unwrap_err()
            .to_string()
            .contains("vehicle.inertia[0][1]"));
    }

    #[test]
    fn scaled_model() {
        let v = Fossen6::odin();
        let n = v.scaled(0.7).unwrap();
        assert_relative_eq!(n.mass(), &(v.mass() * 0.7), epsilon = 1e-9);
        assert!(v.scaled(0.0).is_err());
        let y = Yaw1::beaver2().scaled(0.5).unwrap();
        assert_relative_eq!(y.params.inertia, 22.0753 * 0.5);
    }
}
