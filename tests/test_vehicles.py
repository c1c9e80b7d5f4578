"""Vehicles from files: the presets against their published numbers, the thruster geometry,
an independent BlueROV2 model, thruster dynamics, and the scaled closed loop."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import auvftc
from auvftc import _core, vehicles
from auvftc.scenario import ThrusterDynamics, Thrusters

SQ = 1.0 / math.sqrt(2.0)


def _xdot(model, eta, nu, tau):
    return np.asarray(_core.plant_derivative(json.dumps(model.vehicle.to_dict()),
                                             np.asarray(eta, float), np.asarray(nu, float),
                                             np.asarray(tau, float), np.zeros(3)))


def _forces(model, eta, nu):
    """C(nu) nu + D(nu) nu + g(eta) = tau - M nu_dot, from the core's derivative at tau = 0."""
    v = model.vehicle
    m = _mass(v)
    return -m @ _xdot(model, eta, nu, np.zeros(6))[6:]


def _mass(v):
    s = _skew(v.r_g)
    mrb = np.block([[v.mass * np.eye(3), -v.mass * s], [v.mass * s, np.array(v.inertia)]])
    return mrb + np.array(v.added_mass)


def _skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], dtype=float)


# ----------------------------------------------------------------------------------------------
# Published numbers


def test_bluerov2_heavy_is_table_a1():
    m = vehicles.load_vehicle("bluerov2_heavy")
    v = m.vehicle
    assert v.mass == 13.5
    assert v.weight == pytest.approx(13.5 * 9.82, rel=1e-12)
    assert v.buoyancy == pytest.approx(1000 * 9.82 * 0.0134, rel=1e-12)
    assert np.allclose(np.diag(v.inertia), [0.26, 0.23, 0.37])
    assert np.allclose(np.diag(v.added_mass), [6.36, 7.12, 18.68, 0.189, 0.135, 0.222])
    assert v.d_lin == (13.7, 0.0, 33.0, 0.0, 0.8, 0.0)
    assert v.d_quad == (141.0, 217.0, 190.0, 1.19, 0.47, 1.5)
    assert v.r_b == (0.0, 0.0, -0.01)
    # F(+-1) of the T200 curve (Eq. 18) sets the limits: +-30.4 N
    assert m.thrusters[0].u_max == pytest.approx(30.4, abs=1e-12)
    assert m.thrusters[0].u_min == pytest.approx(-30.4, abs=1e-12)
    # Eq. 19 as printed
    assert m.dynamics.den == (1.0, 89.0, 9258.0, 108700.0)
    assert m.dynamics.num == (6136.0, 108700.0)


def test_rexrov_is_uuv_simulator_in_fossens_frame():
    m = vehicles.load_vehicle("rexrov")
    v = m.vehicle
    assert v.mass == 1862.87
    assert v.weight == pytest.approx(1862.87 * 9.81, rel=1e-12)
    assert v.buoyancy == pytest.approx(1028 * 9.81 * 1.83826, rel=1e-12)
    # FLU -> FRD: Ixy, Ixz change sign, Iyz does not
    assert np.allclose(v.inertia, [[525.39, -1.44, -33.41], [-1.44, 794.20, 2.6],
                                   [-33.41, 2.6, 691.23]])
    ma = np.array(v.added_mass)
    assert np.allclose(ma, ma.T)
    assert ma[0, 0] == 779.79 and ma[2, 2] == 3659.9
    # coupling surge-heave -103.32 (FLU) changes sign between a kept and a flipped axis
    assert ma[0, 2] == pytest.approx(103.32) and ma[0, 4] == pytest.approx(165.54)
    assert ma[2, 5] == pytest.approx(0.5 * (10.774 + 10.775))
    assert v.d_lin == (74.82, 69.48, 728.4, 268.8, 309.77, 105.0)
    assert v.r_b == (0.0, 0.0, -0.3)     # 0.3 m above the centre of gravity
    assert m.dynamics == ThrusterDynamics.first_order(0.05)
    assert all(t.u_max == 2000.0 and t.u_min == -2000.0 for t in m.thrusters)


def test_bluerov2_heavy_every_dynamics_field_is_table_a1():
    """Every number of the loaded BlueROV2 Heavy that enters the dynamics, typed here from
    von Benzon et al. (2022), Table A1 and Eq. 18-19 (not read from the TOML): the full
    matrices, so that an off-diagonal or a sign is pinned too."""
    m = vehicles.load_vehicle("bluerov2_heavy")
    v = m.vehicle.to_dict()
    assert v["mass"] == 13.5
    assert v["r_g"] == [0.0, 0.0, 0.0]          # origin at the centre of gravity
    assert v["r_b"] == [0.0, 0.0, -0.01]        # CB 1 cm above CG (z down)
    np.testing.assert_array_equal(v["inertia"], np.diag([0.26, 0.23, 0.37]))
    np.testing.assert_array_equal(v["added_mass"],
                                  np.diag([6.36, 7.12, 18.68, 0.189, 0.135, 0.222]))
    assert v["d_lin"] == [13.7, 0.0, 33.0, 0.0, 0.8, 0.0]
    assert v["d_quad"] == [141.0, 217.0, 190.0, 1.19, 0.47, 1.5]
    assert v["weight"] == pytest.approx(13.5 * 9.82, rel=1e-15)          # m g, g = 9.82
    assert v["buoyancy"] == pytest.approx(1000.0 * 9.82 * 0.0134, rel=1e-15)  # rho g V
    th = m.thruster_set().to_dict()
    # Eq. 18 at V = +-1: -140.3 + 389.9 - 404.1 + 176.0 + 8.9 = 30.4 N, on all 8 thrusters
    f1 = -140.3 + 389.9 - 404.1 + 176.0 + 8.9
    assert np.allclose(th["u_max"], [f1] * 8, rtol=1e-13) and \
        np.allclose(th["u_min"], [-f1] * 8, rtol=1e-13)
    # no published rate limit: the full range 2 x 30.4 N in 20 ms (our assumption)
    assert th["rate_max"] == [3040.0] * 8 and th["rate_min"] == [-3040.0] * 8
    assert th["dynamics"] == {"kind": "transfer_function", "num": [6136.0, 108700.0],
                              "den": [1.0, 89.0, 9258.0, 108700.0]}


# UUV Simulator 0.6.13, uuv_descriptions/urdf/rexrov_base.xacro and rexrov.gazebo.xacro, typed
# in ROS's frame (x forward, y left, z up), as printed
REXROV_INERTIA_FLU = [[525.39, 1.44, 33.41], [1.44, 794.20, 2.6], [33.41, 2.6, 691.23]]
REXROV_ADDED_MASS_FLU = [
    [779.79, -6.8773, -103.32, 8.5426, -165.54, -7.8033],
    [-6.8773, 1222.0, 51.29, 409.44, -5.8488, 62.726],
    [-103.32, 51.29, 3659.9, 6.1112, -386.42, 10.774],
    [8.5426, 409.44, 6.1112, 534.9, -10.027, 21.019],
    [-165.54, -5.8488, -386.42, -10.027, 842.69, -1.1162],
    [-7.8033, 62.726, 10.775, 21.019, -1.1162, 224.32]]


def test_rexrov_every_dynamics_field_is_uuv_simulator():
    """Every number of the loaded RexROV that enters the dynamics against UUV Simulator 0.6.13
    typed here in its frame and turned into Fossen's by the rotation diag(1, -1, -1) (pi about
    x): M' = F M F with F = diag(1, -1, -1, 1, -1, -1); the printed added mass is symmetric to
    print precision (10.774 / 10.775), so the symmetric part is used."""
    m = vehicles.load_vehicle("rexrov")
    v = m.vehicle.to_dict()
    f3 = np.diag([1.0, -1.0, -1.0])
    f6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
    ma = np.array(REXROV_ADDED_MASS_FLU)
    assert v["mass"] == 1862.87
    assert v["r_g"] == [0.0, 0.0, 0.0]
    assert np.allclose(v["r_b"], f3 @ [0.0, 0.0, 0.3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(v["inertia"], f3 @ np.array(REXROV_INERTIA_FLU) @ f3,
                               rtol=1e-15, atol=0)
    np.testing.assert_allclose(v["added_mass"], f6 @ (0.5 * (ma + ma.T)) @ f6, rtol=1e-14,
                               atol=1e-12)
    # the gazebo file prints the damping derivatives (negative): -74.82 ... and -748.22 ...
    assert v["d_lin"] == [74.82, 69.48, 728.4, 268.8, 309.77, 105.0]
    assert v["d_quad"] == [748.22, 992.53, 1821.01, 672.0, 774.44, 523.27]
    assert v["weight"] == pytest.approx(1862.87 * 9.81, rel=1e-15)
    assert v["buoyancy"] == pytest.approx(1028.0 * 9.81 * 1.83826, rel=1e-15)
    th = m.thruster_set().to_dict()
    assert th["u_max"] == [2000.0] * 8 and th["u_min"] == [-2000.0] * 8   # max_thrust
    assert th["rate_max"] == [40000.0] * 8 and th["rate_min"] == [-40000.0] * 8   # ours
    assert th["dynamics"] == {"kind": "first_order", "time_constant": 0.05}


@pytest.mark.parametrize("name", ["bluerov2_heavy", "rexrov"])
def test_weight_and_buoyancy_enter_heave_as_published(name):
    m = vehicles.load_vehicle(name)
    f = _forces(m, np.zeros(6), np.zeros(6))
    # g(eta) at rest, level: heave component -(W - B)
    assert f[2] == pytest.approx(-(m.vehicle.weight - m.vehicle.buoyancy), rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("name,z_b", [("bluerov2_heavy", -0.01), ("rexrov", -0.3)])
def test_righting_moment_at_small_roll_and_pitch(name, z_b):
    m = vehicles.load_vehicle(name)
    b = m.vehicle.buoyancy
    for dof, angle in ((3, 0.02), (4, -0.03)):
        eta = np.zeros(6)
        eta[dof] = angle
        f = _forces(m, eta, np.zeros(6))
        # Fossen (2011) Eq. 4.6 with r_g = 0: K = -z_b B cos(theta) sin(phi),
        # M = -z_b B sin(theta); positive on the left of Eq. 1: it opposes the angle
        want = -z_b * b * math.sin(angle)
        assert f[dof] == pytest.approx(want, rel=1e-9)
        assert np.sign(f[dof]) == np.sign(angle)
        # and the vehicle accelerates back
        xd = _xdot(m, eta, np.zeros(6), [0, 0, m.vehicle.weight - m.vehicle.buoyancy, 0, 0, 0])
        assert np.sign(xd[6 + dof]) == -np.sign(angle)


@pytest.mark.parametrize("name", ["bluerov2_heavy", "rexrov"])
@pytest.mark.parametrize("dof", [0, 1, 2])
def test_steady_speed_is_the_root_of_the_damping_polynomial(name, dof):
    """At the positive root u* of d_lin u + d_quad u^2 = F, a constant force F on one DOF is in
    balance with damping (and, in heave, with W - B)."""
    m = vehicles.load_vehicle(name)
    v = m.vehicle
    force = 0.4 * float(m.thrust_capacity()[dof])
    offset = (v.weight - v.buoyancy) if dof == 2 else 0.0
    u = m.steady_speed(dof, force + offset)
    assert v.d_lin[dof] * u + v.d_quad[dof] * u * u == pytest.approx(force + offset, rel=1e-12)
    nu = np.zeros(6)
    nu[dof] = u
    f = _forces(m, np.zeros(6), nu)
    assert f[dof] == pytest.approx(force, rel=1e-9)


def test_bluerov2_surge_speed_settles_at_the_root_in_a_run():
    """Open loop: a constant pure-surge wrench through B+ (thrusters' dynamics and limits in
    the loop) drives the decoupled BlueROV2 to the root; Table 4's 0.72 m/s at full thrust."""
    m = vehicles.load_vehicle("bluerov2_heavy")
    thr = m.thruster_set()
    force = 40.0
    # heave holds the vehicle's weight in water, W - B = 0.98 N, so that it stays level
    u = np.linalg.pinv(m.b) @ np.array([force, 0, -(m.vehicle.weight - m.vehicle.buoyancy),
                                        0, 0, 0])
    steps = 4000
    r = auvftc.simulate_open_loop(m.vehicle, thr, np.tile(u, (steps, 1)), eta0=np.zeros(6),
                                  dt=0.01)
    speed = r.arrays["nu"][-1, 0] if hasattr(r, "arrays") else r.nu[-1, 0]
    # to 1e-3: the Munk moment (Z_wdot - X_udot) u w of the start leaves a pitch of 0.5 deg,
    # which tilts the thrust (the exact balance is test_steady_speed_is_the_root_...)
    assert speed == pytest.approx(m.steady_speed(0, force), rel=1e-3)
    assert abs(r.arrays["eta"][-1, 4]) < 0.01
    # full surge capacity: the speed the benchmark's Table 4 gives (0.72 m/s with 30 N)
    assert m.max_surge_speed() == pytest.approx(0.72, abs=0.025)


# ----------------------------------------------------------------------------------------------
# Thruster geometry


def _j3(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def test_bluerov2_b_columns_are_the_table_a1_geometry():
    """Each column of B is [eps_i; r_i x eps_i] of Table A1 (Eq. 15), typed here from the
    table, with beta_3 = 3 pi / 2 (the table's 3 pi / 4 gives a 90 deg direction)."""
    m = vehicles.load_vehicle("bluerov2_heavy")
    cols = []
    for a, bta in zip((0, 5.05, 1.91, math.pi), (0, math.pi / 2, 3 * math.pi / 2, math.pi)):
        r = _j3(a) @ [0.156, 0.111, 0.085]
        e = _j3(bta) @ [SQ, -SQ, 0]
        cols.append(np.r_[e, np.cross(r, e)])
    for g in (0, 4.15, 1.01, math.pi):
        r = _j3(g) @ [0.120, 0.218, 0]
        e = np.array([0, 0, -1.0])
        cols.append(np.r_[e, np.cross(r, e)])
    assert np.allclose(m.b, np.column_stack(cols), atol=1e-12)


def test_bluerov2_b_against_the_benchmark_simulators_tam():
    """The benchmark simulator's TAM (ROV_App, as published): the horizontal columns agree in
    X, Y, N; it drops the roll/pitch moments of the horizontal thrusters' 8.5 cm height, and
    its vertical columns are ours up to order and sign (a spin-direction convention)."""
    tam = np.array([
        [SQ, SQ, -SQ, -SQ, 0, 0, 0, 0],
        [-SQ, SQ, -SQ, SQ, 0, 0, 0, 0],
        [0, 0, 0, 0, -1, 1, 1, -1],
        [0, 0, 0, 0, 0.218, 0.218, -0.218, -0.218],
        [0, 0, 0, 0, 0.12, -0.12, 0.12, -0.12],
        [-0.1888, 0.1888, 0.1888, -0.1888, 0, 0, 0, 0]])
    b = vehicles.load_vehicle("bluerov2_heavy").b
    assert np.allclose(b[[0, 1, 5], :4], tam[[0, 1, 5], :4], atol=2e-3)
    assert np.allclose(np.abs(b[3:5, :4]), 0.085 * SQ, atol=1e-3)   # kept by us
    ours = {tuple(np.round(c, 2)) for c in b[:, 4:].T}
    theirs = {tuple(np.round(s * c, 2)) for c in tam[:, 4:].T for s in (1, -1)}
    assert ours <= theirs


def test_rexrov_b_is_uuv_simulators_tam_in_fossens_frame():
    """UUV Simulator's TAM.yaml for RexROV (ROS frame), rows Y, Z, M, N negated."""
    tam = np.array([
        [0.15974268848446743, 0.15974268848446743, -0.1597424266785477, -0.1597424266785477,
         0.7071068613706476, 0.7071068613706476, -0.7071065406341925, -0.7071065406341925],
        [-0.2136101154609486, 0.2136101154609486, -0.21360976537047976, 0.21360976537047976,
         0.7071067010024383, -0.7071067010024383, 0.7071070217388206, -0.7071070217388206],
        [0.9637701967007046, 0.9637701967007046, 0.9637703176884092, 0.9637703176884092,
         0, 0, 0, 0],
        [0.4352320257020549, -0.4352320257020549, 0.43523188102298654, -0.43523188102298654,
         -0.09121676442931455, 0.09121676442931455, -0.09121680580430785, 0.09121680580430785],
        [0.9430934973994073, 0.9430934973994073, -0.9430934667380183, -0.9430934667380183,
         0.09121678511681354, 0.09121678511681354, -0.09121674374181084, -0.09121674374181084],
        [0.13688862492470316, -0.13688862492470316, -0.1368884005748274, 0.1368884005748274,
         -0.6487987634902757, 0.6487987634902757, 0.6487987335687417, -0.6487987335687417]])
    flip = np.diag([1, -1, -1, 1, -1, -1])
    assert np.allclose(vehicles.load_vehicle("rexrov").b, flip @ tam, atol=1e-6)


def test_odin_geometry_reproduces_the_printed_matrix():
    """The paper's §5.1 matrix, typed here (s = sin pi/4, R = 0.381 m, R_z = 0.508 m)."""
    s, r, rz = SQ, 0.381, 0.508
    printed = np.array([
        [s, -s, -s, s, 0, 0, 0, 0],
        [s, s, -s, -s, 0, 0, 0, 0],
        [0, 0, 0, 0, -1, -1, -1, -1],
        [0, 0, 0, 0, r * s, r * s, -r * s, -r * s],
        [0, 0, 0, 0, r * s, -r * s, -r * s, r * s],
        [rz, -rz, rz, -rz, 0, 0, 0, 0]])
    m = vehicles.load_vehicle("odin")
    assert np.allclose(m.b, printed, atol=1e-11)
    assert np.allclose(np.array(auvftc.Thrusters.odin().b), printed, atol=1e-15)


# ----------------------------------------------------------------------------------------------
# An independent BlueROV2 model (Fossen 2011, typed from Table A1)


def _bluerov2_plain(eta, nu, tau):
    """Eq. 1 for the BlueROV2 Heavy from Table A1 alone: diagonal M_RB + M_A, C_RB and C_A of
    Fossen (2011) Eq. 3.56 / 6.43 written out, linear + quadratic damping, restoring forces
    Eq. 4.6, kinematics Eq. 2.40."""
    m, g, rho, vol = 13.5, 9.82, 1000.0, 0.0134
    ix, iy, iz = 0.26, 0.23, 0.37
    xa, ya, za, ka, ma_, na = 6.36, 7.12, 18.68, 0.189, 0.135, 0.222
    dl = np.array([13.7, 0, 33.0, 0, 0.8, 0])
    dq = np.array([141.0, 217.0, 190.0, 1.19, 0.47, 1.5])
    zb = -0.01
    w, b = m * g, rho * g * vol
    u, v, wv, p, q, r = nu
    phi, th, psi = eta[3:]
    mm = np.diag([m + xa, m + ya, m + za, ix + ka, iy + ma_, iz + na])
    crb = np.array([
        [0, 0, 0, 0, m * wv, -m * v],
        [0, 0, 0, -m * wv, 0, m * u],
        [0, 0, 0, m * v, -m * u, 0],
        [0, m * wv, -m * v, 0, iz * r, -iy * q],
        [-m * wv, 0, m * u, -iz * r, 0, ix * p],
        [m * v, -m * u, 0, iy * q, -ix * p, 0]])
    ca = np.array([
        [0, 0, 0, 0, za * wv, -ya * v],
        [0, 0, 0, -za * wv, 0, xa * u],
        [0, 0, 0, ya * v, -xa * u, 0],
        [0, za * wv, -ya * v, 0, na * r, -ma_ * q],
        [-za * wv, 0, xa * u, -na * r, 0, ka * p],
        [ya * v, -xa * u, 0, ma_ * q, -ka * p, 0]])
    d = np.diag(dl + dq * np.abs(nu))
    cth, sth, cph, sph = math.cos(th), math.sin(th), math.cos(phi), math.sin(phi)
    geta = np.array([
        (w - b) * sth,
        -(w - b) * cth * sph,
        -(w - b) * cth * cph,
        -zb * b * cth * sph,
        -zb * b * sth,
        0.0])
    nudot = np.linalg.solve(mm, tau - (crb + ca) @ nu - d @ nu - geta)
    cps, sps, tth = math.cos(psi), math.sin(psi), math.tan(th)
    r1 = np.array([[cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth],
                   [sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph],
                   [-sth, cth * sph, cth * cph]])
    t = np.array([[1, sph * tth, cph * tth], [0, cph, -sph], [0, sph / cth, cph / cth]])
    return np.r_[r1 @ nu[:3], t @ nu[3:], nudot]


def test_bluerov2_derivative_equals_an_independent_implementation():
    m = vehicles.load_vehicle("bluerov2_heavy")
    rng = np.random.default_rng(7)
    for _ in range(200):
        eta = np.r_[rng.uniform(-5, 5, 3), rng.uniform(-0.8, 0.8, 2), rng.uniform(-3, 3)]
        nu = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-1.5, 1.5, 3)]
        tau = rng.uniform(-60, 60, 6)
        want = _bluerov2_plain(eta, nu, tau)
        got = _xdot(m, eta, nu, tau)
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


# ----------------------------------------------------------------------------------------------
# Thruster dynamics in the loop


def _one_thruster(dynamics, amp=1e3, rate=1e6):
    """Six thrusters, one per DOF (B = I)."""
    return Thrusters(b=np.eye(6).tolist(), u_min=[-amp] * 6, u_max=[amp] * 6,
                     rate_min=[-rate] * 6, rate_max=[rate] * 6, dynamics=dynamics)


def test_first_order_lag_delivers_the_closed_form_mean():
    """u_applied of interval k = command x (1 - tau/T e^{-kT/tau} (1 - e^{-T/tau}))."""
    tau, dt, cmd = 0.05, 0.01, 100.0
    thr = _one_thruster(ThrusterDynamics.first_order(tau))
    veh = auvftc.Fossen6Vehicle.odin()
    u = np.tile([cmd, 0.0, 0.0, 0.0, 0.0, 0.0], (60, 1))
    r = auvftc.simulate_open_loop(veh, thr, u, eta0=np.zeros(6), dt=dt)
    got = r.arrays["u_applied"][:, 0]
    k = np.arange(60)
    want = cmd * (1 - tau / dt * np.exp(-k * dt / tau) * (1 - np.exp(-dt / tau)))
    assert np.allclose(got, want, rtol=1e-10)


def test_dynamics_output_still_saturates_and_faults_act_after():
    thr = _one_thruster(ThrusterDynamics.first_order(0.05), amp=50.0, rate=200.0)
    veh = auvftc.Fossen6Vehicle.odin()
    u = np.tile([1e4, -1e4, 0, 0, 0, 0], (300, 1))
    r = auvftc.simulate_open_loop(veh, thr, u, eta0=np.zeros(6), dt=0.01,
                                  faults=[auvftc.NoFault(), auvftc.Stuck(onset=1.0, value=7.0)]
                                  + [auvftc.NoFault()] * 4)
    a = r.arrays["u_applied"]
    assert np.abs(a).max() <= 50.0 + 1e-12
    assert np.abs(np.diff(a[:, 0])).max() <= 200.0 * 0.01 + 1e-9
    assert a[-1, 0] == pytest.approx(50.0)
    assert np.all(a[r.arrays["t"] >= 1.0, 1] == 7.0)


def test_a_fast_lag_tends_to_no_dynamics_and_bad_models_are_refused():
    """In the closed loop a lag of 1 us delivers what no dynamics deliver, up to its interval
    mean's shortfall tau/T = 1e-4 of the thrust; a lag of 0.5 s visibly does not (the paper
    path without dynamics is pinned by the golden test)."""
    sc = auvftc.paper_scenario("ellipse-case1").replace(t_final=5.0)
    a = auvftc.simulate(sc).arrays["u_applied"]

    def lagged(tau: float) -> np.ndarray:
        return auvftc.simulate(sc.replace(thrusters=sc.thrusters.replace(
            dynamics=ThrusterDynamics.first_order(tau)))).arrays["u_applied"]

    assert np.abs(lagged(1e-6) - a).max() < 2e-4 * np.abs(a).max()
    assert np.abs(lagged(0.5) - a).max() > 1.0
    bad = sc.replace(thrusters=sc.thrusters.replace(dynamics=ThrusterDynamics(
        kind="transfer_function", den=(1.0, 1.0, 1.0, 2.0))))
    with pytest.raises(auvftc.ParameterError, match=r"thrusters\.dynamics\.den.*stable"):
        auvftc.simulate(bad)
    gain2 = sc.replace(thrusters=sc.thrusters.replace(dynamics=ThrusterDynamics(
        kind="transfer_function", den=(1.0, 1.0), num=(2.0,))))
    with pytest.raises(auvftc.ParameterError, match="unit DC gain"):
        auvftc.simulate(gain2)


# ----------------------------------------------------------------------------------------------
# Vehicle files, scaling rule, closed loop


def test_scaling_rule_is_identity_on_odin():
    st = vehicles.scaled_settings(vehicles.load_vehicle("odin"))
    assert st["similarity"].length == pytest.approx(1.0)
    assert st["similarity"].speed == pytest.approx(1.0)
    base = auvftc.paper_scenario("ellipse-case1")
    c = st["controller"]
    for f in ("eps1", "eps2", "sigma", "gamma", "g1", "g2", "omega_n"):
        assert np.allclose(np.array(getattr(c, f)), np.array(getattr(base.controller, f)))
    assert st["trajectory"] == base.trajectory
    assert st["t_final"] == pytest.approx(100.0)


def test_thrust_feedback_by_name_gets_a_noise_relative_to_the_thrusters():
    # a noise left out is 0.5 % of the thrusters' mean range, for the scaled scenarios and for
    # an estimator named by a user alike: on the Heavy's 30.4 N thrusters the same run to the
    # bit as 0.152 N written out. With ODIN's absolute 1 N this fault-free run declared
    # healthy thrusters lost (k_hat > 0.5 in 12 of 12 seeds, 5 capsized)
    sc = vehicles.ellipse_scenario(vehicles.load_vehicle("bluerov2_heavy")).replace(
        t_final=60.0)
    assert sc.fault_estimation.noise_std is None
    assert auvftc.scenario.presets()["thrust_noise_share"] == 0.005
    by_name = auvftc.simulate(sc.robust("thruster_feedback"))
    written = auvftc.simulate(sc.replace(fault_estimation=auvftc.FaultEstimation(
        kind="thruster_feedback", noise_std=0.005 * 30.39999999999994)))
    for c in ("eta", "u", "k_hat"):
        assert np.array_equal(by_name[c], written[c]), c
    assert by_name.status == "finished" and np.max(by_name.k_hat) < 0.5
    one_newton = auvftc.simulate(sc.replace(
        fault_estimation=auvftc.FaultEstimation(kind="thruster_feedback", noise_std=1.0)))
    assert np.max(one_newton.k_hat) > 0.5  # what the old absolute default did


@pytest.mark.parametrize("name", sorted(vehicles.VEHICLE_SCENARIOS))
def test_vehicle_scenarios_finish_in_region(name):
    """The scaled ellipse on BlueROV2 Heavy and RexROV, healthy and with a horizontal
    thruster lost (robust pipeline): z1 and e in the region from t_transient to the end."""
    sc = auvftc.named.resolve(name)
    assert name in auvftc.named.names()
    r = auvftc.simulate(sc)
    s = r.summary
    assert r.status == "finished"
    assert s["in_region_after"] and s["e_in_region_after"], (s["max_abs_z1_after"],
                                                            s["max_abs_e_after"])
    if "lost" in name:
        i = [k for k, f in enumerate(sc.faults) if f.to_dict()["kind"] == "total"][0]
        assert r.arrays["k_hat"][-1, i] > 0.7      # the estimator found it
        assert np.abs(r.arrays["u_applied"]).max() <= max(sc.thrusters.u_max) + 1e-9


def test_the_named_scenario_table_is_what_the_runs_give():
    """docs/vehicles.md, "The named scenarios": every number of its table, from the runs."""
    import re

    doc = (Path(__file__).resolve().parents[1] / "docs" / "vehicles.md").read_text("utf-8")
    rows = re.findall(
        r"^\| ((?:bluerov2(?:-standard)?|rexrov)-ellipse\S*) ([^|]*)\| ([^|]+) \| ([^|]+) \|$",
        doc, re.M)
    assert sorted(r[0] for r in rows) == sorted(vehicles.VEHICLE_SCENARIOS)
    for name, _, z1_text, region in rows:
        sc = auvftc.paper_scenario(name)
        r = auvftc.simulate(sc)
        z1 = [float(x) for x in re.findall(r"\d+\.\d+", z1_text)]
        assert z1 == [round(float(v), 3) for v in r.summary["max_abs_z1_after"]], name
        ok = r.summary["in_region_after"] and r.summary["e_in_region_after"]
        assert region.startswith("yes") == bool(ok), name
        m = re.search(r"k̂(\S) = (\d\.\d\d)", region)
        if m:
            i = "₀₁₂₃₄₅₆₇".index(m.group(1))
            assert sc.faults[i].KIND == "total", name
            assert float(m.group(2)) == round(float(r.arrays["k_hat"][-1, i]), 2), name


def test_paper_form_on_bluerov2_with_a_lost_thruster_is_reported_not_hidden():
    """Without estimation and reconfiguration the lost thruster costs the region (the number
    the docs give beside the robust one)."""
    sc = auvftc.named.resolve("bluerov2-ellipse-thruster0-lost").paper_form()
    s = auvftc.simulate(sc).summary
    assert not (s["in_region_after"] and s["e_in_region_after"])


def test_a_vehicle_file_runs_from_the_command_line(tmp_path):
    src = Path(vehicles.__file__).parent / "bluerov2_heavy.toml"
    mine = tmp_path / "my_vehicle.toml"
    mine.write_text(src.read_text(encoding="utf-8").replace('name = "BlueROV2 Heavy"',
                                                             'name = "My ROV"'))
    p = subprocess.run([sys.executable, "-c", "import sys; from auvftc.cli import main; "
                        "sys.exit(main())", "simulate", str(mine), "--no-plot", "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "finished" in p.stdout
    assert list((tmp_path / "out").glob("my-rov-ellipse*.npz"))


def test_vehicle_file_errors_name_the_field(tmp_path):
    src = (Path(vehicles.__file__).parent / "bluerov2_heavy.toml").read_text(encoding="utf-8")
    cases = {
        'frame = "frd"': ('frame = "ned"', "`frame`"),
        "length = 0.457": ("length = -1.0", "`length`"),
        "mass = 13.5": ("mass = 13.5\nmasss = 1.0", "unknown field"),
    }
    for old, (new, msg) in cases.items():
        f = tmp_path / "v.toml"
        if old == "mass = 13.5":
            f.write_text(src.replace("[rigid_body]", "masss = 1.0\n[rigid_body]", 1))
        else:
            f.write_text(src.replace(old, new, 1))
        with pytest.raises(auvftc.ScenarioError, match=msg):
            vehicles.load_vehicle(f)
    # every vertical thruster turned horizontal: B loses rank, and the vehicle is under-actuated
    # (docs/vehicles.md): heave is among its passive DOFs
    f = tmp_path / "flat.toml"
    f.write_text(src.replace("direction = [0.0, 0.0, -1.0]", "direction = [1.0, 0.0, 0.0]"))
    flat = vehicles.load_vehicle(f)
    assert "heave" in flat.passive_dofs and np.linalg.matrix_rank(flat.b) < 6
    f.write_text('controlled_dofs = ["heave"]\n'
                 + src.replace("direction = [0.0, 0.0, -1.0]", "direction = [1.0, 0.0, 0.0]"))
    with pytest.raises(auvftc.ScenarioError, match="cannot act on these separately"):
        vehicles.load_vehicle(f)
    with pytest.raises(auvftc.ScenarioError, match="no such file"):
        vehicles.load_vehicle(tmp_path / "missing.toml")


def test_vehicle_to_toml_round_trips():
    m = vehicles.load_vehicle("rexrov")
    text = vehicles.vehicle_to_toml(m)
    from auvftc import _toml as tomllib

    back = vehicles.vehicle_from_dict(tomllib.loads(text))
    assert np.allclose(back.b, m.b, atol=1e-12)
    assert back.vehicle == m.vehicle
    assert back.dynamics == m.dynamics
