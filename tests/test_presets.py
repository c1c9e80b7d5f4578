"""The core's ODIN and Beaver 2 presets pinned by values typed independently of the core: the
numpy oracle's own presets (``oracle.odin``, ``oracle.odin_B``, ``oracle.beaver2``,
``oracle.beaver2_B`` and their limits) and the paper's printed numbers, field by field.

A wrong number in ``crates/auv_core/src/vehicle.rs`` or ``crates/auv_core/src/actuation/
thrusters.rs`` (e.g. ODIN's linear damping +10 %, or the yaw arm R_z of its thruster matrix
-10 %) fails here, on the quantity itself; the derivative and closed-loop cross-checks in
tests/test_plant.py and tests/test_controller.py build their oracle side from these presets too.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import auvftc
from auvftc import _core
from auvftc import oracle as ref

# the paper's §5.1 ODIN thruster matrix, typed in digits (s = sin(pi/4) = 0.70710678118654752,
# R s = 0.381 s = 0.26940768363207461, R_z = 0.508); the printed last row has seven entries,
# the eighth is the zero of a vertical thruster
S, RS, RZ = 0.70710678118654752, 0.26940768363207461, 0.508
ODIN_B_PRINTED = np.array([
    [S, -S, -S, S, 0, 0, 0, 0],
    [S, S, -S, -S, 0, 0, 0, 0],
    [0, 0, 0, 0, -1, -1, -1, -1],
    [0, 0, 0, 0, RS, RS, -RS, -RS],
    [0, 0, 0, 0, RS, -RS, -RS, RS],
    [RZ, -RZ, RZ, -RZ, 0, 0, 0, 0]], dtype=float)

FOSSEN6_FIELDS = ("mass", "r_g", "r_b", "inertia", "added_mass", "d_lin", "d_quad", "weight",
                  "buoyancy")


@pytest.mark.parametrize("field", FOSSEN6_FIELDS)
def test_core_odin_vehicle_equals_the_oracles_field_by_field(field):
    core = auvftc.Fossen6Vehicle.odin().to_dict()
    mine = ref.odin()
    np.testing.assert_allclose(np.asarray(core[field], float), np.asarray(mine[field], float),
                               rtol=1e-13, atol=0.0, err_msg=field)


def test_oracle_odin_is_the_documented_sphere():
    """The oracle's own ODIN against the numbers of docs/model.md, in digits."""
    p = ref.odin()
    assert p["mass"] == 125.0
    assert p["weight"] == pytest.approx(1226.25, rel=1e-15)
    assert p["buoyancy"] == pytest.approx(1236.25, rel=1e-15)
    ma = np.asarray(p["added_mass"])
    # a = 1025 (4/3) pi 0.31^3 / 2 = 63.954 kg; c = 1025 * 0.5 * pi 0.31^2 / 2 = 77.36 kg/m
    # (docs/model.md: "a ... = 63.95 kg", "c = 77.36 N s^2/m^2")
    assert ma[0, 0] == pytest.approx(63.954, abs=5e-4)
    assert np.count_nonzero(ma - np.diag(np.diag(ma))) == 0
    assert np.asarray(p["d_quad"])[0] == pytest.approx(77.36, abs=5e-3)
    assert list(p["d_lin"]) == [20.0, 20.0, 20.0, 5.0, 5.0, 5.0]
    assert list(p["r_g"]) == [0.0, 0.0, 0.05]


@pytest.mark.parametrize("field", ("inertia", "d_lin", "d_quad", "restoring"))
def test_core_beaver2_equals_the_oracle_and_eq28_as_printed(field):
    printed = {"inertia": 22.0753, "d_lin": 4.4458, "d_quad": 15.4308, "restoring": 0.5828}
    core = auvftc.YawVehicle.beaver2().to_dict()
    assert core[field] == ref.beaver2()[field] == printed[field]


def test_core_odin_thruster_matrix_is_the_printed_one_and_the_oracles():
    b = np.array(auvftc.Thrusters.odin().b)
    np.testing.assert_allclose(b, ODIN_B_PRINTED, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ref.odin_B(), ODIN_B_PRINTED, rtol=0, atol=1e-15)
    # the arms themselves, entry by entry: yaw arm R_z of the horizontal thrusters, roll and
    # pitch arm R s of the vertical ones
    assert np.array_equal(np.abs(b[5, :4]), [0.508] * 4)
    assert np.allclose(np.abs(b[3:5, 4:]), 0.381 * math.sin(math.pi / 4), rtol=1e-15, atol=0)


@pytest.mark.parametrize("preset,limits", [("odin", ref.odin_limits),
                                           ("beaver2", ref.beaver2_limits)])
def test_core_thruster_limits_equal_the_oracles(preset, limits):
    th = getattr(auvftc.Thrusters, preset)()
    for key, want in limits().items():
        assert np.array_equal(np.asarray(getattr(th, key), float), want), key


def test_core_beaver2_thruster_matrix_is_the_printed_one():
    assert np.array_equal(np.array(auvftc.Thrusters.beaver2().b), ref.beaver2_B())
    assert np.array_equal(ref.beaver2_B(), [[-0.74, 0.74]])


def test_odin_derivative_from_the_core_preset_equals_the_oracles_own_plant(rng):
    """The core's preset, through the core's derivative, against the oracle's own ODIN: a wrong
    number anywhere in M, C, D or g moves the acceleration."""
    vj = json.dumps(auvftc.Fossen6Vehicle.odin().to_dict())
    plant = ref.Fossen6(ref.odin())
    b_core, b_ref = np.array(auvftc.Thrusters.odin().b), ref.odin_B()
    for _ in range(50):
        eta = np.concatenate([rng.normal(0, 2, 3), rng.uniform(-0.8, 0.8, 3)])
        nu = rng.normal(0, 0.5, 6)
        u = rng.uniform(-200, 200, 8)
        got = _core.plant_derivative(vj, eta, nu, b_core @ u, np.zeros(3))
        want = plant.derivative(np.concatenate([eta, nu]), b_ref @ u)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


def test_beaver2_derivative_from_the_core_preset_equals_the_oracles_own_plant():
    vj = json.dumps(auvftc.YawVehicle.beaver2().to_dict())
    plant = ref.Yaw1(ref.beaver2())
    for psi, r, u1, u2 in ((0.3, -0.7, 12.0, -3.0), (-1.0, 0.2, 0.0, 30.0), (2.0, 1.5, -30, 30)):
        tau = ref.beaver2_B() @ np.array([u1, u2])
        got = _core.plant_derivative(vj, np.array([psi]), np.array([r]),
                                     np.array(auvftc.Thrusters.beaver2().b) @ [u1, u2],
                                     np.zeros(3))
        np.testing.assert_allclose(got, plant.derivative(np.array([psi, r]), tau), rtol=1e-13)
