"""Plain numpy oracle of the AUV plant and its controllers (``auvftc.oracle``): the paper's
backstepping controller, the region-potential comparison controller and the computed-torque
baseline.

This module is deliberately simple, readable and slow. It implements the same equations as the
Rust core (``crates/auv_core``) so the tests can compare the two, and it is the baseline of the
performance benchmarks. It imports nothing from the rest of the ``auvftc`` package: only numpy and
the Python standard library.

Conventions
-----------
* ``eta = [x, y, z, phi, theta, psi]``: position (m) in the NED earth frame and ZYX Euler angles
  (rad).
* ``nu = [u, v, w, p, q, r]``: body-frame linear (m/s) and angular (rad/s) velocity.
* Plant (Fossen 2011): ``eta_dot = J(eta) nu`` and
  ``M nu_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau``, ``nu_r = nu - nu_c``.
* Thrusters: ``tau = B (I - K) u_applied`` with ``K = diag(k_ii)``, ``k_ii`` in [0, 1] (Eq. 4).
* SI units throughout: N, N m, kg, kg m^2, s.

Equation numbers refer to the paper "Backstepping Based Adaptive Region Tracking Fault Tolerant
Control for Autonomous Underwater Vehicles" (Journal of Navigation, 2017).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "BacksteppingController",
    "ComputedTorqueController",
    "Fossen6",
    "J",
    "J_dot",
    "J_inv",
    "P_pieces",
    "RegionPotentialController",
    "Rzyx",
    "Tzyx",
    "Yaw1",
    "beaver2",
    "beaver2_B",
    "beaver2_limits",
    "eight",
    "ellipse",
    "fault_k",
    "fault_stuck",
    "m2c",
    "odin",
    "odin_B",
    "odin_limits",
    "rk4_step",
    "saturate",
    "sgn_eps",
    "sgn_eps_dot",
    "simulate_closed_loop",
    "simulate_open_loop",
    "skew",
    "trajectory_derivatives",
    "yaw1",
    "yaw2",
]

Array = np.ndarray

# --------------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------------

_COS_THETA_MIN = 1e-9


def skew(a: Sequence[float] | Array) -> Array:
    """Skew-symmetric 3x3 matrix with ``skew(a) @ b == cross(a, b)``."""
    a = np.asarray(a, dtype=float)
    return np.array(
        [
            [0.0, -a[2], a[1]],
            [a[2], 0.0, -a[0]],
            [-a[1], a[0], 0.0],
        ]
    )


def Rzyx(phi: float, theta: float, psi: float) -> Array:
    """Rotation matrix body -> NED, ``Rz(psi) @ Ry(theta) @ Rx(phi)`` (angles in rad)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cphi, -sphi], [0.0, sphi, cphi]])
    ry = np.array([[cth, 0.0, sth], [0.0, 1.0, 0.0], [-sth, 0.0, cth]])
    rz = np.array([[cpsi, -spsi, 0.0], [spsi, cpsi, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _check_cos_theta(theta: float) -> float:
    """Return cos(theta); raise ValueError near the Euler singularity theta = +-90 deg."""
    cth = math.cos(theta)
    if abs(cth) < _COS_THETA_MIN:
        raise ValueError(
            f"Euler-angle singularity: |cos(theta)| = {abs(cth):.3e} < {_COS_THETA_MIN:g} "
            f"(theta = {theta!r} rad); T_theta(phi, theta) is not defined at theta = +-pi/2"
        )
    return cth


def Tzyx(phi: float, theta: float) -> Array:
    """Euler-angle rate matrix: ``[phi_dot, theta_dot, psi_dot] = Tzyx(phi, theta) @ [p, q, r]``.

    Raises ValueError if |cos(theta)| < 1e-9.
    """
    cth = _check_cos_theta(theta)
    sphi, cphi = math.sin(phi), math.cos(phi)
    tth = math.sin(theta) / cth
    return np.array(
        [
            [1.0, sphi * tth, cphi * tth],
            [0.0, cphi, -sphi],
            [0.0, sphi / cth, cphi / cth],
        ]
    )


def _Tzyx_inv(phi: float, theta: float) -> Array:
    """Analytic inverse of Tzyx (defined everywhere, no singularity)."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    return np.array(
        [
            [1.0, 0.0, -sth],
            [0.0, cphi, cth * sphi],
            [0.0, -sphi, cth * cphi],
        ]
    )


def J(eta: Sequence[float] | Array) -> Array:
    """6x6 kinematic transformation ``blockdiag(Rzyx, Tzyx)`` with ``eta_dot = J(eta) @ nu``."""
    eta = np.asarray(eta, dtype=float)
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(eta[3], eta[4], eta[5])
    out[3:, 3:] = Tzyx(eta[3], eta[4])
    return out


def J_inv(eta: Sequence[float] | Array) -> Array:
    """Inverse of J: ``blockdiag(Rzyx^T, Tzyx^-1)`` with the analytic, nonsingular Tzyx^-1."""
    eta = np.asarray(eta, dtype=float)
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(eta[3], eta[4], eta[5]).T
    out[3:, 3:] = _Tzyx_inv(eta[3], eta[4])
    return out


def J_dot(eta: Sequence[float] | Array, nu: Sequence[float] | Array) -> Array:
    """Time derivative of J(eta) along the motion, ``blockdiag(R @ skew(omega), T_dot)``.

    ``omega = nu[3:]`` (rad/s); ``T_dot = dT/dphi * phi_dot + dT/dtheta * theta_dot`` with
    ``[phi_dot, theta_dot, psi_dot] = Tzyx @ omega``; partial derivatives are analytic.
    """
    eta = np.asarray(eta, dtype=float)
    nu = np.asarray(nu, dtype=float)
    phi, theta, psi = eta[3], eta[4], eta[5]
    omega = nu[3:]
    cth = _check_cos_theta(theta)
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth = math.sin(theta)
    tth = sth / cth
    c2 = cth * cth

    t = Tzyx(phi, theta)
    ang_rates = t @ omega
    phi_dot, theta_dot = ang_rates[0], ang_rates[1]

    dT_dphi = np.array(
        [
            [0.0, cphi * tth, -sphi * tth],
            [0.0, -sphi, -cphi],
            [0.0, cphi / cth, -sphi / cth],
        ]
    )
    dT_dtheta = np.array(
        [
            [0.0, sphi / c2, cphi / c2],
            [0.0, 0.0, 0.0],
            [0.0, sphi * sth / c2, cphi * sth / c2],
        ]
    )
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(phi, theta, psi) @ skew(omega)
    out[3:, 3:] = dT_dphi * phi_dot + dT_dtheta * theta_dot
    return out


# --------------------------------------------------------------------------------------------
# Kinetics helpers
# --------------------------------------------------------------------------------------------


def m2c(M: Array, nu: Sequence[float] | Array) -> Array:
    """Coriolis-centripetal matrix from a symmetric 6x6 inertia matrix (Fossen 2011, Thm 3.2).

    ``a = M11 nu1 + M12 nu2``, ``b = M21 nu1 + M22 nu2``,
    ``C = [[0, -skew(a)], [-skew(a), -skew(b)]]``. Units: M in kg / kg m / kg m^2, nu in SI.
    """
    M = np.asarray(M, dtype=float)
    nu = np.asarray(nu, dtype=float)
    nu1, nu2 = nu[:3], nu[3:]
    a = M[:3, :3] @ nu1 + M[:3, 3:] @ nu2
    b = M[3:, :3] @ nu1 + M[3:, 3:] @ nu2
    sa = skew(a)
    out = np.zeros((6, 6))
    out[:3, 3:] = -sa
    out[3:, :3] = -sa
    out[3:, 3:] = -skew(b)
    return out


def rk4_step(f: Callable[[Array], Array], x: Array, dt: float) -> Array:
    """One classic fourth-order Runge-Kutta step of ``x_dot = f(x)`` over ``dt`` (s)."""
    x = np.asarray(x, dtype=float)
    k1 = np.asarray(f(x), dtype=float)
    k2 = np.asarray(f(x + 0.5 * dt * k1), dtype=float)
    k3 = np.asarray(f(x + 0.5 * dt * k2), dtype=float)
    k4 = np.asarray(f(x + dt * k3), dtype=float)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


# --------------------------------------------------------------------------------------------
# 6-DOF vehicle
# --------------------------------------------------------------------------------------------

_FOSSEN6_KEYS = (
    "mass",
    "r_g",
    "r_b",
    "inertia",
    "added_mass",
    "d_lin",
    "d_quad",
    "weight",
    "buoyancy",
)


class Fossen6:
    """6-DOF Fossen AUV model.

    Parameters (dict ``p``, exact keys):
      ``mass`` m [kg]; ``r_g`` [3] CG w.r.t. CO in body axes [m]; ``r_b`` [3] CB [m];
      ``inertia`` 3x3 I_o about CO [kg m^2]; ``added_mass`` 6x6 M_A; ``d_lin`` [6] linear damping
      [N s/m, N m s/rad]; ``d_quad`` [6] quadratic damping [N s^2/m^2, N m s^2/rad^2];
      ``weight`` W [N]; ``buoyancy`` B [N].

    State ``x = [eta(6), nu(6)]``.
    """

    n_dof: int = 6
    n_state: int = 12

    def __init__(self, p: dict[str, Any]) -> None:
        missing = [k for k in _FOSSEN6_KEYS if k not in p]
        if missing:
            raise KeyError(f"Fossen6 parameters missing keys: {missing}")
        self.p: dict[str, Any] = copy.deepcopy(dict(p))
        self.m = float(p["mass"])
        self.r_g = np.asarray(p["r_g"], dtype=float).reshape(3)
        self.r_b = np.asarray(p["r_b"], dtype=float).reshape(3)
        self.I_o = np.asarray(p["inertia"], dtype=float).reshape(3, 3)
        self.M_A = np.asarray(p["added_mass"], dtype=float).reshape(6, 6)
        self.d_lin = np.asarray(p["d_lin"], dtype=float).reshape(6)
        self.d_quad = np.asarray(p["d_quad"], dtype=float).reshape(6)
        self.W = float(p["weight"])
        self.B = float(p["buoyancy"])

        s_rg = skew(self.r_g)
        m_rb = np.zeros((6, 6))
        m_rb[:3, :3] = self.m * np.eye(3)
        m_rb[:3, 3:] = -self.m * s_rg
        m_rb[3:, :3] = self.m * s_rg
        m_rb[3:, 3:] = self.I_o
        self.M_RB = m_rb
        self.M = m_rb + self.M_A

    # --- matrices -------------------------------------------------------------------------
    def mass_matrix(self) -> Array:
        """Total inertia matrix M = M_RB + M_A (6x6)."""
        return self.M.copy()

    def C_RB(self, nu: Array) -> Array:
        """Rigid-body Coriolis matrix ``m2c(M_RB, nu)``."""
        return m2c(self.M_RB, nu)

    def C_A(self, nu_r: Array) -> Array:
        """Added-mass Coriolis matrix ``m2c(M_A, nu_r)``."""
        return m2c(self.M_A, nu_r)

    def D(self, nu_r: Array) -> Array:
        """Damping matrix ``diag(d_lin + d_quad * |nu_r|)``."""
        return np.diag(self.d_lin + self.d_quad * np.abs(np.asarray(nu_r, dtype=float)))

    def gvect(self, eta: Array) -> Array:
        """Restoring forces and moments g(eta) [N, N m] (Fossen 2011 eq. 4.6)."""
        phi, theta = float(eta[3]), float(eta[4])
        sphi, cphi = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(theta), math.cos(theta)
        W, B = self.W, self.B
        xg, yg, zg = self.r_g
        xb, yb, zb = self.r_b
        return np.array(
            [
                (W - B) * sth,
                -(W - B) * cth * sphi,
                -(W - B) * cth * cphi,
                -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi,
                (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi,
                -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth,
            ]
        )

    # --- kinematics (delegates, so Fossen6 and Yaw1 offer the same interface) --------------
    def J(self, eta: Array) -> Array:
        """Kinematic transformation J(eta) (6x6)."""
        return J(eta)

    def J_inv(self, eta: Array) -> Array:
        """Inverse kinematic transformation J(eta)^-1 (6x6)."""
        return J_inv(eta)

    def J_dot(self, eta: Array, nu: Array) -> Array:
        """Time derivative of J along the motion (6x6)."""
        return J_dot(eta, nu)

    # --- dynamics -------------------------------------------------------------------------
    def nu_dot(self, eta: Array, nu: Array, tau: Array, nu_c: Array) -> Array:
        """Body acceleration [m/s^2, rad/s^2] for wrench tau [N, N m] and body current nu_c."""
        eta = np.asarray(eta, dtype=float)
        nu = np.asarray(nu, dtype=float)
        nu_r = nu - np.asarray(nu_c, dtype=float)
        rhs = (
            np.asarray(tau, dtype=float)
            - self.C_RB(nu) @ nu
            - self.C_A(nu_r) @ nu_r
            - self.D(nu_r) @ nu_r
            - self.gvect(eta)
        )
        return np.linalg.solve(self.M, rhs)

    def n_body(self, eta: Array, nu: Array) -> Array:
        """``C_RB(nu) nu + C_A(nu) nu + D(nu) nu + g(eta)`` (no current; used by the controller)."""
        eta = np.asarray(eta, dtype=float)
        nu = np.asarray(nu, dtype=float)
        return self.C_RB(nu) @ nu + self.C_A(nu) @ nu + self.D(nu) @ nu + self.gvect(eta)

    def derivative(self, x: Array, tau: Array, vc_earth: Array | None = None) -> Array:
        """State derivative of ``x = [eta, nu]`` (12,).

        ``vc_earth``: NED current velocity (3,) [m/s]; rotated into the body frame with the
        attitude of ``x``; no angular current.
        """
        x = np.asarray(x, dtype=float)
        eta, nu = x[:6], x[6:]
        nu_c = np.zeros(6)
        if vc_earth is not None:
            nu_c[:3] = Rzyx(eta[3], eta[4], eta[5]).T @ np.asarray(vc_earth, dtype=float)
        return np.concatenate([J(eta) @ nu, self.nu_dot(eta, nu, tau, nu_c)])

    def scaled(self, factor: float) -> Fossen6:
        """Copy with mass, inertia, added mass, damping, W and B multiplied by ``factor``."""
        p = copy.deepcopy(self.p)
        f = float(factor)
        p["mass"] = self.m * f
        p["inertia"] = (self.I_o * f).tolist()
        p["added_mass"] = (self.M_A * f).tolist()
        p["d_lin"] = (self.d_lin * f).tolist()
        p["d_quad"] = (self.d_quad * f).tolist()
        p["weight"] = self.W * f
        p["buoyancy"] = self.B * f
        p["r_g"] = self.r_g.tolist()
        p["r_b"] = self.r_b.tolist()
        return Fossen6(p)


def odin() -> dict[str, Any]:
    """ODIN-like sphere parameters (docs/model.md): plain Python lists/floats, SI units.

    The paper (§5.1) gives no ODIN parameters; it refers to Podder and Sarkar (2001), which is
    not available to us. These are the sphere of docs/model.md, typed here on their own (not
    read from the core): m = 125 kg, r = 0.31 m, rho = 1025 kg/m^3, W = m g (g = 9.81 m/s^2),
    B = W + 10 N, r_g = [0, 0, 0.05] m, I_o = diag(5, 5, 5) kg m^2, M_A = diag(a, a, a, 0.5,
    0.5, 0.5) with a = rho (4/3) pi r^3 / 2 (a sphere's potential-flow added mass),
    D_lin = diag(20, 20, 20, 5, 5, 5), D_quad = diag(c, c, c, 10, 10, 10) with
    c = rho C_d pi r^2 / 2, C_d = 0.5. tests/test_presets.py compares them field by field with
    the core's preset.
    """
    m = 125.0
    r = 0.31
    rho = 1025.0
    W = m * 9.81
    B = W + 10.0
    a = 0.5 * rho * (4.0 / 3.0) * math.pi * r**3
    c = 0.5 * rho * 0.5 * math.pi * r**2
    return {
        "mass": m,
        "r_g": [0.0, 0.0, 0.05],
        "r_b": [0.0, 0.0, 0.0],
        "inertia": np.diag([5.0, 5.0, 5.0]).tolist(),
        "added_mass": np.diag([a, a, a, 0.5, 0.5, 0.5]).tolist(),
        "d_lin": [20.0, 20.0, 20.0, 5.0, 5.0, 5.0],
        "d_quad": [c, c, c, 10.0, 10.0, 10.0],
        "weight": W,
        "buoyancy": B,
    }


# --------------------------------------------------------------------------------------------
# 1-DOF yaw model (Beaver 2, Eq. 28)
# --------------------------------------------------------------------------------------------


class Yaw1:
    """1-DOF yaw model ``M r_dot + D1 r + D2 r|r| + g = tau`` (Eq. 28).

    Parameters (dict): ``inertia`` M_psi [kg m^2], ``d_lin`` D1 [N m s/rad],
    ``d_quad`` D2 [N m s^2/rad^2], ``restoring`` g_psi [N m]. State ``x = [psi, r]``.
    """

    n_dof: int = 1
    n_state: int = 2

    def __init__(self, p: dict[str, Any]) -> None:
        missing = [k for k in ("inertia", "d_lin", "d_quad", "restoring") if k not in p]
        if missing:
            raise KeyError(f"Yaw1 parameters missing keys: {missing}")
        self.p: dict[str, Any] = dict(p)
        self.Mpsi = float(p["inertia"])
        self.D1 = float(p["d_lin"])
        self.D2 = float(p["d_quad"])
        self.g = float(p["restoring"])
        self.M = np.array([[self.Mpsi]])

    def mass_matrix(self) -> Array:
        """1x1 inertia matrix [[M_psi]]."""
        return self.M.copy()

    def J(self, eta: Array) -> Array:
        """Identity kinematics [[1]]."""
        return np.array([[1.0]])

    def J_inv(self, eta: Array) -> Array:
        """Identity kinematics [[1]]."""
        return np.array([[1.0]])

    def J_dot(self, eta: Array, nu: Array) -> Array:
        """Zero [[0]]."""
        return np.array([[0.0]])

    def n_body(self, eta: Array, nu: Array) -> Array:
        """``[D1 r + D2 r|r| + g]`` [N m]."""
        r = float(np.asarray(nu, dtype=float).reshape(-1)[0])
        return np.array([self.D1 * r + self.D2 * r * abs(r) + self.g])

    def derivative(self, x: Array, tau: Array, vc_earth: Array | None = None) -> Array:
        """``[r, (tau - D1 r - D2 r|r| - g) / M]``; the current is ignored."""
        x = np.asarray(x, dtype=float)
        r = x[1]
        t = float(np.asarray(tau, dtype=float).reshape(-1)[0])
        return np.array([r, (t - self.D1 * r - self.D2 * r * abs(r) - self.g) / self.Mpsi])

    def scaled(self, factor: float) -> Yaw1:
        """Copy with all four parameters multiplied by ``factor``."""
        f = float(factor)
        return Yaw1(
            {
                "inertia": self.Mpsi * f,
                "d_lin": self.D1 * f,
                "d_quad": self.D2 * f,
                "restoring": self.g * f,
            }
        )


def beaver2() -> dict[str, float]:
    """Beaver 2 yaw parameters of Eq. 28, as printed in §5.2 of the paper (Zhang et al. 2015):
    M_psi = 22.0753 kg m^2, D_psi1 = 4.4458 N m s/rad, D_psi2 = 15.4308 N m s^2/rad^2,
    g_psi = 0.5828 N m."""
    return {"inertia": 22.0753, "d_lin": 4.4458, "d_quad": 15.4308, "restoring": 0.5828}


def beaver2_B() -> Array:
    """Beaver 2 thruster matrix (1x2) [m], §5.2 of the paper: B = [-0.74, 0.74]."""
    return np.array([[-0.74, 0.74]])


def beaver2_limits() -> dict[str, Array]:
    """Beaver 2's thruster limits: +-30 N ("a maximum thrust of approximately 30N", §5.2);
    the rate +-60 N/s is not in the paper (docs/model.md: our assumption)."""
    return {"u_min": np.full(2, -30.0), "u_max": np.full(2, 30.0),
            "rate_min": np.full(2, -60.0), "rate_max": np.full(2, 60.0)}


# --------------------------------------------------------------------------------------------
# Thrusters and faults
# --------------------------------------------------------------------------------------------


def odin_limits() -> dict[str, Array]:
    """ODIN's thruster limits, §5.1 of the paper: u_max = 200, u_min = -200 N,
    gamma_max = 100, gamma_min = -100 N/s, for each of the 8 thrusters."""
    return {"u_min": np.full(8, -200.0), "u_max": np.full(8, 200.0),
            "rate_min": np.full(8, -100.0), "rate_max": np.full(8, 100.0)}


def odin_B() -> Array:
    """ODIN thruster distribution matrix (6x8), §5.1 of the paper (s = sin(pi/4), R = 0.381 m,
    R_z = 0.508 m). The printed last row lists only seven entries, ``R_z -R_z R_z -R_z 0 0 0``;
    the eighth is the zero of a vertical thruster, like the three before it."""
    s = math.sin(math.pi / 4.0)
    R = 0.381
    Rz = 0.508
    return np.array(
        [
            [s, -s, -s, s, 0.0, 0.0, 0.0, 0.0],
            [s, s, -s, -s, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, -1.0, -1.0, -1.0, -1.0],
            [0.0, 0.0, 0.0, 0.0, R * s, R * s, -R * s, -R * s],
            [0.0, 0.0, 0.0, 0.0, R * s, -R * s, -R * s, R * s],
            [Rz, -Rz, Rz, -Rz, 0.0, 0.0, 0.0, 0.0],
        ]
    )


def saturate(
    u: Array,
    u_prev: Array,
    dt: float,
    u_min: Array,
    u_max: Array,
    rate_min: Array,
    rate_max: Array,
) -> Array:
    """Amplitude and rate limited thrust [N] (also the window of Eq. 22).

    ``lo = max(u_min, u_prev + dt*rate_min)``, ``hi = min(u_max, u_prev + dt*rate_max)``,
    result ``min(max(u, lo), hi)``, elementwise. Rates in N/s, dt in s.
    """
    u = np.asarray(u, dtype=float)
    u_prev = np.asarray(u_prev, dtype=float)
    lo = np.maximum(np.asarray(u_min, dtype=float), u_prev + dt * np.asarray(rate_min, dtype=float))
    hi = np.minimum(np.asarray(u_max, dtype=float), u_prev + dt * np.asarray(rate_max, dtype=float))
    return np.minimum(np.maximum(u, lo), hi)


def _window(u_prev: Array, dt: float, limits: dict[str, Any]) -> tuple[Array, Array]:
    """(lo, hi) of Eq. 22 for the given limits dict."""
    u_prev = np.asarray(u_prev, dtype=float)
    lo = np.maximum(
        np.asarray(limits["u_min"], dtype=float),
        u_prev + dt * np.asarray(limits["rate_min"], dtype=float),
    )
    hi = np.minimum(
        np.asarray(limits["u_max"], dtype=float),
        u_prev + dt * np.asarray(limits["rate_max"], dtype=float),
    )
    return lo, hi


def _saturate_limits(u: Array, u_prev: Array, dt: float, limits: dict[str, Any]) -> Array:
    return saturate(
        u,
        u_prev,
        dt,
        limits["u_min"],
        limits["u_max"],
        limits["rate_min"],
        limits["rate_max"],
    )


def fault_k(profile: dict[str, Any] | None, t: float) -> float:
    """Loss of effectiveness k_ii(t) in [0, 1] of one thruster (Eq. 4, 26, 27 and extras).

    ``profile["kind"]``: ``none``; ``eq26`` (onset=20 s); ``eq27`` (onset=20 s, final=0.5,
    tau=10 s); ``total`` (onset); ``constant`` (onset, k); ``intermittent`` (onset, period [s],
    duty in [0, 1], k); ``stuck`` (onset, value [N]: k = 0, the output is forced instead, see
    :func:`fault_stuck`). Onsets without a stated default default to 0 s.
    """
    if profile is None:
        return 0.0
    kind = profile.get("kind", "none")
    t = float(t)
    if kind == "none":
        k = 0.0
    elif kind == "eq26":
        t0 = float(profile.get("onset", 20.0))
        if t < t0:
            k = 0.0
        elif t < t0 + 30.0:
            k = 0.29 / 30.0 * (t - t0) + 0.01 * math.sin(math.pi / 5.0 * (t - t0))
        else:
            k = 0.29 + 0.01 * math.sin(math.pi / 10.0 * (t - t0 - 30.0))
    elif kind == "eq27":
        t0 = float(profile.get("onset", 20.0))
        final = float(profile.get("final", 0.5))
        tau = float(profile.get("tau", 10.0))
        k = 0.0 if t < t0 else final * (1.0 - math.exp(-(t - t0) / tau))
    elif kind == "total":
        t0 = float(profile.get("onset", 0.0))
        k = 1.0 if t >= t0 else 0.0
    elif kind == "constant":
        t0 = float(profile.get("onset", 0.0))
        k = float(profile["k"]) if t >= t0 else 0.0
    elif kind == "intermittent":
        t0 = float(profile.get("onset", 0.0))
        period = float(profile["period"])
        duty = float(profile["duty"])
        if t >= t0 and math.fmod(t - t0, period) < duty * period:
            k = float(profile["k"])
        else:
            k = 0.0
    elif kind == "stuck":
        k = 0.0
    else:
        raise ValueError(f"unknown fault kind {kind!r}")
    return min(max(k, 0.0), 1.0)


def fault_stuck(profile: dict[str, Any] | None, t: float) -> float | None:
    """Forced output [N] of a stuck thruster at time t (s), or None if it is not stuck."""
    if profile is None or profile.get("kind") != "stuck":
        return None
    t0 = float(profile.get("onset", 0.0))
    return float(profile["value"]) if float(t) >= t0 else None


def _apply_faults(
    a: Array, faults: Sequence[dict[str, Any] | None] | None, t: float, m: int
) -> tuple[Array, Array]:
    """Stuck override on the saturated output a, and the K diagonal at time t."""
    a = np.array(a, dtype=float)
    kdiag = np.zeros(m)
    if faults is None:
        return a, kdiag
    if len(faults) != m:
        raise ValueError(f"faults: expected {m} profiles (one per thruster), got {len(faults)}")
    for i, prof in enumerate(faults):
        stuck = fault_stuck(prof, t)
        if stuck is not None:
            a[i] = stuck
        kdiag[i] = fault_k(prof, t)
    return a, kdiag


def _vc_rows(vc_earth: Array | None, n_steps: int) -> Array:
    if vc_earth is None:
        return np.zeros((n_steps, 3))
    vc = np.asarray(vc_earth, dtype=float)
    if vc.shape != (n_steps, 3):
        raise ValueError(f"vc_earth: expected shape ({n_steps}, 3), got {vc.shape}")
    return vc


# --------------------------------------------------------------------------------------------
# Open-loop simulation
# --------------------------------------------------------------------------------------------


def simulate_open_loop(
    plant: Fossen6 | Yaw1,
    x0: Array,
    u_cmd: Array,
    dt: float,
    B: Array,
    limits: dict[str, Any],
    faults: Sequence[dict[str, Any] | None] | None,
    vc_earth: Array | None,
    substeps: int = 1,
) -> dict[str, Array]:
    """Simulate the plant under a commanded thrust sequence.

    ``u_cmd`` (N, m) [N], one row per step ``t_k = k*dt``; thrust is saturated (amplitude and
    rate, previous applied output a_{-1} = 0), stuck faults override, ``tau = B ((1-K) a)``, and
    the state is advanced by ``substeps`` RK4 steps of ``dt/substeps`` with tau and the current
    held. Returns t (N,), x (N, n) before each step, u_applied (N, m), tau (N, n_dof), K (N, m),
    x_final (n,).
    """
    B = np.asarray(B, dtype=float)
    u_cmd = np.asarray(u_cmd, dtype=float)
    n_steps, m = u_cmd.shape
    if B.shape[1] != m:
        raise ValueError(f"B has {B.shape[1]} columns but u_cmd has {m}")
    vc = _vc_rows(vc_earth, n_steps)
    x = np.asarray(x0, dtype=float).copy()
    h = dt / substeps

    t_log = np.zeros(n_steps)
    x_log = np.zeros((n_steps, x.size))
    a_log = np.zeros((n_steps, m))
    tau_log = np.zeros((n_steps, B.shape[0]))
    k_log = np.zeros((n_steps, m))

    a_prev = np.zeros(m)
    for k in range(n_steps):
        t_k = k * dt
        a = _saturate_limits(u_cmd[k], a_prev, dt, limits)
        a, kdiag = _apply_faults(a, faults, t_k, m)
        tau = B @ ((1.0 - kdiag) * a)

        t_log[k] = t_k
        x_log[k] = x
        a_log[k] = a
        tau_log[k] = tau
        k_log[k] = kdiag

        vc_k = vc[k]

        def f(xx: Array, tau: Array = tau, vc_k: Array = vc_k) -> Array:
            return plant.derivative(xx, tau, vc_k)

        for _ in range(substeps):
            x = rk4_step(f, x, h)
        a_prev = a

    return {
        "t": t_log,
        "x": x_log,
        "u_applied": a_log,
        "tau": tau_log,
        "K": k_log,
        "x_final": x,
    }


# --------------------------------------------------------------------------------------------
# Piecewise Lyapunov pieces (Eq. 3) and sgn_eps (Eq. 13)
# --------------------------------------------------------------------------------------------


def P_pieces(z: Array, eps: Array, k: float) -> tuple[Array, Array, Array, Array]:
    """``(P0, P1, P2, P3)`` of Eq. 3, elementwise, each DOF with its own eps.

    ``d = |z| - eps``; for ``|z| >= eps``: ``P_n = exp(k d) d^n / n!``; else all zero.
    (No overflow guard: exp overflows to inf past d ~ 709/k and the caller reports it.)
    """
    z = np.asarray(z, dtype=float)
    eps = np.asarray(eps, dtype=float)
    d = np.abs(z) - eps
    outside = np.abs(z) >= eps
    e = np.where(outside, np.exp(k * np.where(outside, d, 0.0)), 0.0)
    p0 = e
    p1 = np.where(outside, e * d, 0.0)
    p2 = np.where(outside, e * d * d / 2.0, 0.0)
    p3 = np.where(outside, e * d * d * d / 6.0, 0.0)
    return p0, p1, p2, p3


def sgn_eps(z: Array, eps: Array) -> Array:
    """Smooth sign of Eq. 13: sign(z) for |z| >= eps, else sin(pi/2 cos(pi/2 (z-eps)/eps))."""
    z = np.asarray(z, dtype=float)
    eps = np.asarray(eps, dtype=float)
    th = 0.5 * math.pi * (z - eps) / eps
    inner = np.sin(0.5 * math.pi * np.cos(th))
    return np.where(np.abs(z) >= eps, np.sign(z), inner)


def sgn_eps_dot(z: Array, eps: Array) -> Array:
    """d sgn_eps / dz: 0 for |z| >= eps, else cos(pi/2 cos th)(pi/2)(-sin th)(pi/(2 eps))."""
    z = np.asarray(z, dtype=float)
    eps = np.asarray(eps, dtype=float)
    th = 0.5 * math.pi * (z - eps) / eps
    inner = (
        np.cos(0.5 * math.pi * np.cos(th)) * (0.5 * math.pi) * (-np.sin(th)) * (math.pi / (2 * eps))
    )
    return np.where(np.abs(z) >= eps, 0.0, inner)


# --------------------------------------------------------------------------------------------
# Backstepping adaptive region-tracking fault-tolerant controller
# --------------------------------------------------------------------------------------------


def _vec(v: Any, n: int, name: str) -> Array:
    """Broadcast a scalar or length-n sequence to an (n,) float array."""
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    a = a.reshape(-1)
    if a.size != n:
        raise ValueError(f"{name}: expected a scalar or {n} values, got {a.size}")
    return a.copy()


class _Law:
    """What the three controllers below share: the nominal model, B (n x m) and its
    pseudo-inverse B+ = B^T (B B^T)^-1, the control interval dt [s] and the thruster limits."""

    def __init__(self, nominal: Fossen6 | Yaw1, B: Array, dt: float,
                 limits: dict[str, Any]) -> None:
        self.nominal = nominal
        n = int(nominal.n_dof)
        self.n = n
        self.B = np.asarray(B, dtype=float)
        if self.B.ndim != 2 or self.B.shape[0] != n:
            raise ValueError(f"B: expected shape ({n}, m), got {self.B.shape}")
        self.m = self.B.shape[1]
        self.B_pinv = self.B.T @ np.linalg.inv(self.B @ self.B.T)
        self.dt = float(dt)
        self.limits = limits


class BacksteppingController(_Law):
    """Backstepping region-tracking FTC (Eq. 3, 9, 10, 13, 15, 19, 20, 22, 24).

    ``settings`` keys: ``eps1`` (n) [m or rad], ``eps2`` (n) [m/s or rad/s], ``g1``, ``g2``, ``k``
    (scalars), ``sigma`` (n), ``omega_n`` [rad/s], ``xi``, ``Gamma`` (4 arrays of n: diagonals of
    Gamma0..Gamma3), ``adjust`` (bool, Eq. 24 on/off). Scalars are accepted where a vector is
    expected. ``nominal`` is the controller's model (Fossen6 or Yaw1), ``B`` (n x m) the thruster
    matrix, ``dt`` the control interval T [s], ``limits`` the thruster limits dict (u_min, u_max,
    rate_min, rate_max). ``eta_d0`` initialises eta_R; if None, the first ``step`` does.
    """

    def __init__(
        self,
        settings: dict[str, Any],
        nominal: Fossen6 | Yaw1,
        B: Array,
        dt: float,
        limits: dict[str, Any],
        eta_d0: Array | None = None,
    ) -> None:
        super().__init__(nominal, B, dt, limits)
        n = self.n
        s = settings
        self.eps1 = _vec(s["eps1"], n, "eps1")
        self.eps2 = _vec(s["eps2"], n, "eps2")
        self.g1 = float(s["g1"])
        self.g2 = float(s["g2"])
        self.k = float(s["k"])
        self.sigma = _vec(s["sigma"], n, "sigma")
        self.omega_n = float(s["omega_n"])
        self.xi = float(s["xi"])
        gam = s["Gamma"]
        if len(gam) != 4:
            raise ValueError("Gamma: expected 4 diagonals (Gamma0..Gamma3)")
        self.Gamma = [_vec(g, n, f"Gamma[{i}]") for i, g in enumerate(gam)]
        self.adjust = bool(s.get("adjust", True))
        # "literal": Eq. 19c/20d as printed; "applied_bound": the documented fix
        # (docs/divergence.md); "off": no fault compensation
        self.fault_compensation = str(s.get("fault_compensation", "applied_bound"))
        if self.fault_compensation not in ("literal", "applied_bound", "off"):
            raise ValueError(f"fault_compensation: unknown {self.fault_compensation!r}")
        self.rho3_max = float(s.get("rho3_max", 1.0))
        self.rho3_leak = float(s.get("rho3_leak", 0.0))
        self._psi = np.zeros(n)
        self._phi_eta = np.zeros(n)

        self.Mhat = nominal.mass_matrix()
        self.Minv_hat = np.linalg.inv(self.Mhat)

        self.rho = np.zeros((4, n))
        self.eta_R = np.zeros(n)
        self.eta_R_dot = np.zeros(n)
        self.initialised = False
        if eta_d0 is not None:
            self.reset(eta_d0)

    def reset(self, eta_d0: Array) -> None:
        """eta_R = eta_d0, eta_R_dot = 0, rho_hat = 0."""
        self.eta_R = np.asarray(eta_d0, dtype=float).reshape(self.n).copy()
        self.eta_R_dot = np.zeros(self.n)
        self.rho = np.zeros((4, self.n))
        self.initialised = True

    def _law(
        self,
        eta: Array,
        nu: Array,
        eta_dot: Array,
        z1_dot: Array,
        fp: Array,
        z2: Array,
        eta_R_ddot: Array,
    ) -> tuple[Array, float, dict[str, Array]]:
        """Control law Eq. 19a-c for a given reference acceleration; returns (u, phi, parts)."""
        nom = self.nominal
        Jm = nom.J(eta)
        Jinv = nom.J_inv(eta)
        alpha_dot = fp * z1_dot + eta_R_ddot
        _, p1z2, _, _ = P_pieces(z2, self.eps2, self.k)
        s2 = sgn_eps(z2, self.eps2)
        a = alpha_dot - (self.g2 + 1.0) * p1z2 * s2
        tau_b = self.Mhat @ (Jinv @ (a - nom.J_dot(eta, nu) @ nu)) + nom.n_body(eta, nu)
        phi = float(np.linalg.norm(Jinv.T @ tau_b))
        u0 = self.B_pinv @ tau_b
        speed = float(np.linalg.norm(eta_dot))
        rho0, rho1, rho2, rho3 = self.rho
        u1 = -self.B_pinv @ (self.Mhat @ (Jinv @ ((rho0 + rho1 * speed + rho2 * speed**2) * s2)))
        if self.fault_compensation == "literal":
            u2 = -(self.B_pinv @ (Jm.T @ (rho3 * s2))) * phi
        elif self.fault_compensation == "applied_bound":
            u2 = -(self.B_pinv @ (Jm.T @ (rho3 * self._phi_eta * self._psi)))
        else:
            u2 = np.zeros(self.m)
        parts = {"u0": u0, "u1": u1, "u2": u2, "tau_b": tau_b, "alpha_dot": alpha_dot}
        return u0 + u1 + u2, phi, parts

    def step(self, t: float, eta: Array, nu: Array, eta_d: Array, u_prev: Array) -> dict[str, Any]:
        """One control interval at time t [s].

        ``u_prev`` is the previous APPLIED thrust (zeros at k = 0). Returns u_star, u, z1, z2,
        alpha, eta_R, eta_R_dot, eta_d_adj, rho (4 x n), phi (values used at this step, before
        the updates), plus shift, phi_star and the final law's parts u0, u1, u2.
        """
        n = self.n
        eta = np.asarray(eta, dtype=float).reshape(n)
        nu = np.asarray(nu, dtype=float).reshape(n)
        eta_d = np.asarray(eta_d, dtype=float).reshape(n)
        u_prev = np.asarray(u_prev, dtype=float).reshape(self.m)
        if not self.initialised:
            self.reset(eta_d)
        nom = self.nominal
        k = self.k
        w2 = self.omega_n**2

        # 1. errors (Eq. 10)
        Jm = nom.J(eta)
        eta_dot = Jm @ nu
        z1 = eta - self.eta_R
        z1_dot = eta_dot - self.eta_R_dot

        # 2. virtual control (Eq. 15) and its derivative w.r.t. z1
        _, P1, P2, P3 = P_pieces(z1, self.eps1, k)
        s1 = sgn_eps(z1, self.eps1)
        s1p = sgn_eps_dot(z1, self.eps1)
        A = k * P3 + P2
        Ap = (k * k * P3 + 2.0 * k * P2 + P1) * np.sign(z1)
        c1 = self.g1 + 0.25
        es = self.eps2 + self.sigma
        f = -c1 * A * s1 - es * s1
        fp = -c1 * (Ap * s1 + A * s1p) - es * s1p
        alpha = f + self.eta_R_dot
        z2 = eta_dot - alpha

        # fix "applied_bound": direction psi(z2) and the bound of the wrench a thruster loss can
        # remove, phi_i = sum_j |B_ij| |u_prev_j| (body) mapped by |J^-T|
        d2 = np.abs(z2) - self.eps2
        sig = np.maximum(self.sigma, 1e-6)
        self._psi = np.sign(z2) * np.tanh(np.maximum(d2, 0.0) / sig)
        adapt_drive = np.tanh(np.maximum(d2 - 0.5 * sig, 0.0) / sig)
        self._phi_eta = np.abs(nom.J_inv(eta).T) @ (np.abs(self.B) @ np.abs(u_prev))

        # 3. reference acceleration (Eq. 9, raw eta_d)
        eta_R_ddot = w2 * (eta_d - self.eta_R) - 2.0 * self.xi * self.omega_n * self.eta_R_dot

        # 5. unconstrained law
        u_star, phi_star, parts = self._law(eta, nu, eta_dot, z1_dot, fp, z2, eta_R_ddot)

        # 6. constraint transfer (Eq. 22)
        lo, hi = _window(u_prev, self.dt, self.limits)
        u_clip = np.minimum(np.maximum(u_star, lo), hi)

        # 7. desired-trajectory adjustment (Eq. 24)
        if self.adjust:
            shift = Jm @ (self.Minv_hat @ (self.B @ (u_clip - u_star))) / w2
            eta_d_adj = eta_d + shift
            u, phi, parts = self._law(eta, nu, eta_dot, z1_dot, fp, z2, eta_R_ddot + w2 * shift)
        else:
            shift = np.zeros(n)
            eta_d_adj = eta_d.copy()
            u, phi = u_star, phi_star

        out = {
            "u_star": u_star,
            "u": u,
            "z1": z1,
            "z2": z2,
            "alpha": alpha,
            "eta_R": self.eta_R.copy(),
            "eta_R_dot": self.eta_R_dot.copy(),
            "eta_d_adj": eta_d_adj,
            "rho": self.rho.copy(),
            "phi": phi,
            "phi_star": phi_star,
            "shift": shift,
            "u0": parts["u0"],
            "u1": parts["u1"],
            "u2": parts["u2"],
        }

        # 8. adaptive laws (Eq. 20), explicit Euler, final phi and z2
        _, p1z2, p2z2, _ = P_pieces(z2, self.eps2, k)
        G = k * p2z2 + p1z2
        speed = float(np.linalg.norm(eta_dot))
        dt = self.dt
        g0, g1, g2, g3 = self.Gamma
        minv_eta = Jm @ self.Minv_hat @ Jm.T
        new_rho = self.rho.copy()
        new_rho[0] = self.rho[0] + dt * g0 * G
        new_rho[1] = self.rho[1] + dt * g1 * G * speed
        new_rho[2] = self.rho[2] + dt * g2 * G * speed**2
        if self.fault_compensation == "literal":
            new_rho[3] = self.rho[3] + dt * g3 * (minv_eta @ G) * phi
        elif self.fault_compensation == "applied_bound":
            drive = adapt_drive * self._phi_eta * np.diag(minv_eta)
            r3 = self.rho[3] + dt * (g3 * drive - self.rho3_leak * self.rho[3])
            new_rho[3] = np.clip(r3, 0.0, self.rho3_max)
        self.rho = new_rho

        # 9. reference model (Eq. 9), one RK4 step with eta_d_adj held
        xi, wn = self.xi, self.omega_n

        def ref(y: Array) -> Array:
            pos, vel = y[:n], y[n:]
            return np.concatenate([vel, w2 * (eta_d_adj - pos) - 2.0 * xi * wn * vel])

        y = rk4_step(ref, np.concatenate([self.eta_R, self.eta_R_dot]), dt)
        self.eta_R = y[:n].copy()
        self.eta_R_dot = y[n:].copy()
        return out


# --------------------------------------------------------------------------------------------
# Comparison controllers: region potential function (§5.1.3) and computed torque
# --------------------------------------------------------------------------------------------


def trajectory_derivatives(
    trajectory: Callable[[float], Array], t: float, h: float = 1e-3
) -> tuple[Array, Array, Array]:
    """``(eta_d, eta_d_dot, eta_d_ddot)`` at t [s] by central differences of step h [s].

    At t < h (no sample before 0) the first and second derivatives are the one-sided forward
    differences ``(x(t+h) - x(t)) / h`` and ``(x(t+2h) - 2 x(t+h) + x(t)) / h^2``. This is the
    region-potential controller's reading of the desired motion (the paper gives none).
    """
    p = np.asarray(trajectory(t), dtype=float)
    pp = np.asarray(trajectory(t + h), dtype=float)
    t_m = max(t - h, 0.0)
    if t - t_m < h:
        ppp = np.asarray(trajectory(t + 2.0 * h), dtype=float)
        return p, (pp - p) / h, (ppp - 2.0 * pp + p) / (h * h)
    pm = np.asarray(trajectory(t_m), dtype=float)
    return p, (pp - pm) / (2.0 * h), (pp - 2.0 * p + pm) / (h * h)


class RegionPotentialController(_Law):
    """Region-potential-function controller (Li et al. 2010; Ismail et al. 2014), §5.1.3.

    With the tracking error ``d_eta = eta - eta_d`` and the region ``f_i = d_eta_i^2 - eps_i^2
    <= 0``, the potential ``P = sum_i kp_i / N max(0, f_i)^N`` has the gradient (region error)
    ``dXi_i = dP/d d_eta_i = 2 kp_i d_eta_i max(0, f_i)^(N-1)``. Reference velocity
    ``eta_r_dot = eta_d_dot - a dXi`` and its rate ``eta_r_ddot = eta_d_ddot - a dXi_dot`` with
    ``dXi_dot_i = 2 kp_i [f^(N-1) + 2 (N-1) d_eta_i^2 f^(N-2)] d_eta_dot_i`` outside the region;
    body-frame ``nu_r = J^-1 eta_r_dot``, ``nu_r_dot = J^-1 (eta_r_ddot - J_dot nu_r)``, sliding
    vector ``s = nu - nu_r``; law ``tau = -K_v s - J^T dXi + Y theta_hat``, adaptation
    ``theta_hat <- theta_hat - T L_d Y^T s`` (explicit Euler, after the law), thrust
    ``u* = B+ tau`` clipped to the window of Eq. 22.

    The regressor Y (6 x 13) of a vehicle with diagonal inertia: ``Y = [diag(nu_r_dot),
    diag(nu_r), (sin th, -cos th sin phi, -cos th cos phi, 0, 0, 0)^T]`` for ``theta = [m_11..
    m_66, d_1..d_6, W - B]``. ``theta_hat(0)`` is read off the nominal model: the diagonal of
    M, the slope ``(n_i(1e-6 e_i) - n_i(0)) / 1e-6`` of the nominal ``C nu + D nu + g`` at rest
    (the linear damping, plus 1e-6 d_quad), and ``W - B = -g_3(0)``.

    ``settings``: ``eps`` (6) [m, rad], ``kp``, ``kv`` (6), ``ld`` (13), ``power`` N (int >= 2),
    ``a`` (the gain of dXi in eta_r_dot). ``trajectory(t)`` gives eta_d [m, rad].
    """

    def __init__(
        self,
        settings: dict[str, Any],
        nominal: Fossen6,
        B: Array,
        dt: float,
        limits: dict[str, Any],
        trajectory: Callable[[float], Array],
    ) -> None:
        super().__init__(nominal, B, dt, limits)
        self.trajectory = trajectory
        self.eps = _vec(settings["eps"], 6, "eps")
        self.kp = _vec(settings["kp"], 6, "kp")
        self.kv = _vec(settings["kv"], 6, "kv")
        self.ld = _vec(settings["ld"], 13, "ld")
        self.power = int(settings["power"])
        self.a = float(settings["a"])
        z = np.zeros(6)
        g0 = nominal.n_body(z, z)
        theta = np.zeros(13)
        m = nominal.mass_matrix()
        for i in range(6):
            e = np.zeros(6)
            e[i] = 1e-6
            theta[i] = m[i, i]
            theta[6 + i] = (nominal.n_body(z, e)[i] - g0[i]) / 1e-6
        theta[12] = -g0[2]
        self.theta_hat = theta

    def region_error(self, d_eta: Array, d_eta_dot: Array) -> tuple[Array, Array]:
        """``(dXi, dXi_dot)``: gradient of the region potential and its rate along d_eta_dot."""
        n = self.power
        f = d_eta**2 - self.eps**2
        out = f > 0.0
        fp = np.where(out, f, 0.0)
        xi = np.where(out, 2.0 * self.kp * d_eta * fp ** (n - 1), 0.0)
        dxi = 2.0 * self.kp * (fp ** (n - 1) + 2.0 * (n - 1) * d_eta**2 * fp ** (n - 2))
        return xi, np.where(out, dxi * d_eta_dot, 0.0)

    def step(self, t: float, eta: Array, nu: Array, u_prev: Array) -> dict[str, Any]:
        """One control interval at t [s]; returns tau, u_star, u, z1 (= d_eta), z2 (= s),
        alpha (= eta_r_dot), theta_hat (before the update) and Y."""
        eta = np.asarray(eta, dtype=float)
        nu = np.asarray(nu, dtype=float)
        nom = self.nominal
        eta_d, eta_d_dot, eta_d_ddot = trajectory_derivatives(self.trajectory, t)
        Jm, Jinv, Jd = nom.J(eta), nom.J_inv(eta), nom.J_dot(eta, nu)
        d_eta = eta - eta_d
        d_eta_dot = Jm @ nu - eta_d_dot
        xi, xi_dot = self.region_error(d_eta, d_eta_dot)
        eta_r_dot = eta_d_dot - self.a * xi
        eta_r_ddot = eta_d_ddot - self.a * xi_dot
        nu_r = Jinv @ eta_r_dot
        nu_r_dot = Jinv @ (eta_r_ddot - Jd @ nu_r)
        s = nu - nu_r
        phi, theta = eta[3], eta[4]
        Y = np.zeros((6, 13))
        Y[:, :6] = np.diag(nu_r_dot)
        Y[:, 6:12] = np.diag(nu_r)
        Y[:3, 12] = [math.sin(theta), -math.cos(theta) * math.sin(phi),
                     -math.cos(theta) * math.cos(phi)]
        tau = -self.kv * s - Jm.T @ xi + Y @ self.theta_hat
        u_star = self.B_pinv @ tau
        lo, hi = _window(u_prev, self.dt, self.limits)
        out = {"tau": tau, "u_star": u_star, "u": np.minimum(np.maximum(u_star, lo), hi),
               "z1": d_eta, "z2": s, "alpha": eta_r_dot, "eta_d": eta_d,
               "theta_hat": self.theta_hat.copy(), "Y": Y}
        self.theta_hat = self.theta_hat - self.dt * self.ld * (Y.T @ s)
        return out


class ComputedTorqueController(_Law):
    """Computed torque with PD feedback on the paper's reference model (Eq. 9).

    ``e = eta - eta_R``, ``e_dot = J nu - eta_R_dot``, ``a = eta_R_ddot - K_d e_dot - K_p e``
    with Eq. 9's ``eta_R_ddot = omega_n^2 (eta_d - eta_R) - 2 xi omega_n eta_R_dot``;
    ``tau = M_hat J^-1 (a - J_dot nu) + C_hat(nu) nu + D_hat(nu) nu + g_hat(eta)`` (Fossen 2011,
    the inverse dynamics in the body frame: J^-1 (eta_ddot - J_dot nu) = nu_dot), ``u* = B+
    tau`` clipped to the window of Eq. 22; eta_R starts at rest on eta_d(0) and advances by one
    RK4 step of Eq. 9 with eta_d held. ``settings``: ``kp`` [1/s^2], ``kd`` [1/s] (n),
    ``omega_n`` [rad/s], ``xi``.
    """

    def __init__(
        self,
        settings: dict[str, Any],
        nominal: Fossen6 | Yaw1,
        B: Array,
        dt: float,
        limits: dict[str, Any],
    ) -> None:
        super().__init__(nominal, B, dt, limits)
        n = self.n
        self.kp = _vec(settings["kp"], n, "kp")
        self.kd = _vec(settings["kd"], n, "kd")
        self.omega_n = float(settings["omega_n"])
        self.xi = float(settings["xi"])
        self.eta_R: Array | None = None
        self.eta_R_dot = np.zeros(n)

    def _ref_accel(self, eta_d: Array, pos: Array, vel: Array) -> Array:
        w = self.omega_n
        return w * w * (eta_d - pos) - 2.0 * self.xi * w * vel

    def step(self, t: float, eta: Array, nu: Array, eta_d: Array, u_prev: Array) -> dict[str, Any]:
        """One control interval at t [s]; returns tau, u_star, u, z1 (= e), z2 (= e_dot),
        alpha (= eta_R_dot), eta_R (values used at this step)."""
        n = self.n
        eta = np.asarray(eta, dtype=float).reshape(n)
        nu = np.asarray(nu, dtype=float).reshape(n)
        eta_d = np.asarray(eta_d, dtype=float).reshape(n)
        if self.eta_R is None:
            self.eta_R = eta_d.copy()
            self.eta_R_dot = np.zeros(n)
        nom = self.nominal
        Jm = nom.J(eta)
        e = eta - self.eta_R
        e_dot = Jm @ nu - self.eta_R_dot
        a = self._ref_accel(eta_d, self.eta_R, self.eta_R_dot) - self.kd * e_dot - self.kp * e
        tau = nom.mass_matrix() @ (nom.J_inv(eta) @ (a - nom.J_dot(eta, nu) @ nu)) + \
            nom.n_body(eta, nu)
        u_star = self.B_pinv @ tau
        lo, hi = _window(u_prev, self.dt, self.limits)
        out = {"tau": tau, "u_star": u_star, "u": np.minimum(np.maximum(u_star, lo), hi),
               "z1": e, "z2": e_dot, "alpha": self.eta_R_dot.copy(), "eta_R": self.eta_R.copy()}

        def ref(y: Array) -> Array:
            return np.concatenate([y[n:], self._ref_accel(eta_d, y[:n], y[n:])])

        y = rk4_step(ref, np.concatenate([self.eta_R, self.eta_R_dot]), self.dt)
        self.eta_R, self.eta_R_dot = y[:n].copy(), y[n:].copy()
        return out


def simulate_closed_loop(
    plant: Fossen6 | Yaw1,
    nominal: Fossen6 | Yaw1,
    controller_settings: dict[str, Any],
    trajectory: Callable[[float], Array],
    x0: Array,
    dt: float,
    t_final: float,
    limits: dict[str, Any],
    B: Array,
    faults: Sequence[dict[str, Any] | None] | None,
    vc_earth: Array | None,
    substeps: int = 1,
) -> dict[str, Array]:
    """Closed loop: controller every dt [s] (zero-order hold), RK4 plant with ``substeps``.

    N = round(t_final/dt) steps, t_k = k dt. vc_earth: (N, 3) NED current [m/s] or None (zeros).
    Returns arrays over k: t, eta, nu (state before the step), eta_R, eta_d, eta_d_adj, z1, z2,
    alpha, u_star, u (controller output), u_applied (after the thrusters' clip and stuck
    faults), tau, rho (N, 4, n), phi, K; and x_final. Raises FloatingPointError, naming the
    step, time and quantity, if a non-finite value appears.
    """
    B = np.asarray(B, dtype=float)
    n = int(plant.n_dof)
    m = B.shape[1]
    n_steps = round(t_final / dt)
    vc = _vc_rows(vc_earth, n_steps)
    ctrl = BacksteppingController(
        controller_settings, nominal, B, dt, limits, eta_d0=trajectory(0.0)
    )
    x = np.asarray(x0, dtype=float).copy()
    h = dt / substeps

    log: dict[str, Array] = {
        "t": np.zeros(n_steps),
        "eta": np.zeros((n_steps, n)),
        "nu": np.zeros((n_steps, n)),
        "eta_R": np.zeros((n_steps, n)),
        "eta_d": np.zeros((n_steps, n)),
        "eta_d_adj": np.zeros((n_steps, n)),
        "z1": np.zeros((n_steps, n)),
        "z2": np.zeros((n_steps, n)),
        "alpha": np.zeros((n_steps, n)),
        "u_star": np.zeros((n_steps, m)),
        "u": np.zeros((n_steps, m)),
        "u_applied": np.zeros((n_steps, m)),
        "tau": np.zeros((n_steps, n)),
        "rho": np.zeros((n_steps, 4, n)),
        "phi": np.zeros(n_steps),
        "K": np.zeros((n_steps, m)),
    }

    a_prev = np.zeros(m)
    for k in range(n_steps):
        t_k = k * dt
        eta, nu = x[:n], x[n:]
        eta_d = np.asarray(trajectory(t_k), dtype=float)
        out = ctrl.step(t_k, eta, nu, eta_d, a_prev)
        for name in ("u_star", "u", "z2"):
            if not np.all(np.isfinite(out[name])):
                raise FloatingPointError(
                    f"closed loop diverged at step {k} (t = {t_k:.4f} s): non-finite {name}; "
                    f"eta = {eta.tolist()}, nu = {nu.tolist()}"
                )
        a = _saturate_limits(out["u"], a_prev, dt, limits)
        a, kdiag = _apply_faults(a, faults, t_k, m)
        tau = B @ ((1.0 - kdiag) * a)

        log["t"][k] = t_k
        log["eta"][k] = eta
        log["nu"][k] = nu
        log["eta_R"][k] = out["eta_R"]
        log["eta_d"][k] = eta_d
        log["eta_d_adj"][k] = out["eta_d_adj"]
        log["z1"][k] = out["z1"]
        log["z2"][k] = out["z2"]
        log["alpha"][k] = out["alpha"]
        log["u_star"][k] = out["u_star"]
        log["u"][k] = out["u"]
        log["u_applied"][k] = a
        log["tau"][k] = tau
        log["rho"][k] = out["rho"]
        log["phi"][k] = out["phi"]
        log["K"][k] = kdiag

        vc_k = vc[k]

        def f(xx: Array, tau: Array = tau, vc_k: Array = vc_k) -> Array:
            return plant.derivative(xx, tau, vc_k)

        for _ in range(substeps):
            x = rk4_step(f, x, h)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(
                f"closed loop diverged at step {k} (t = {t_k:.4f} s): non-finite plant state "
                f"after the step; state before = {np.concatenate([eta, nu]).tolist()}"
            )
        a_prev = a

    log["x_final"] = x
    return log


# --------------------------------------------------------------------------------------------
# Desired trajectories
# --------------------------------------------------------------------------------------------


def ellipse(t: float) -> Array:
    """Ellipse: x = 6(1 - cos 0.15t), y = 3 sin 0.15t, z = -0.2x [m]; angles 0."""
    x = 6.0 * (1.0 - math.cos(0.15 * t))
    y = 3.0 * math.sin(0.15 * t)
    return np.array([x, y, -0.2 * x, 0.0, 0.0, 0.0])


def eight(t: float) -> Array:
    """Figure eight: x = 4(1 - cos 0.1t), y = 2 sin 0.2t, z = -0.2x [m]; angles 0."""
    x = 4.0 * (1.0 - math.cos(0.1 * t))
    y = 2.0 * math.sin(0.2 * t)
    return np.array([x, y, -0.2 * x, 0.0, 0.0, 0.0])


def yaw1(t: float) -> Array:
    """Beaver 2 yaw demand psi_d1 = 0.75 pi (1 - exp(-0.1t)) [rad]."""
    return np.array([0.75 * math.pi * (1.0 - math.exp(-0.1 * t))])


def yaw2(t: float) -> Array:
    """Beaver 2 yaw demand psi_d2 [rad]: 0.45pi(1-e^{-0.1t}), then +0.3pi(1-e^{-0.1(t-50)})."""
    if t <= 50.0:
        return np.array([0.45 * math.pi * (1.0 - math.exp(-0.1 * t))])
    return np.array([0.45 * math.pi + 0.3 * math.pi * (1.0 - math.exp(-0.1 * (t - 50.0)))])
