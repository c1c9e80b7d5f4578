"""Under-actuated vehicles: a B of rank < 6 is controlled on the DOFs it spans, the others
are left to their restoring moments (docs/vehicles.md, "Under-actuated vehicles")."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import auvftc
from auvftc import _core, simulate, vehicles
from auvftc._toml import loads

TOML = Path(vehicles.__file__).parent / "bluerov2.toml"


@pytest.fixture(scope="module")
def rov() -> vehicles.VehicleModel:
    return vehicles.load_vehicle("bluerov2")


def test_the_standard_bluerov2_controls_five_dofs(rov: vehicles.VehicleModel) -> None:
    assert np.linalg.matrix_rank(rov.b) == 5
    assert rov.controlled_dofs == ("surge", "sway", "heave", "roll", "yaw")
    assert rov.passive_dofs == ("pitch",)
    assert rov.thruster_set().to_dict()["controlled_dofs"] == list(rov.controlled_dofs)
    # a fully actuated vehicle keeps the scenario form of before (no field)
    heavy = vehicles.load_vehicle("bluerov2_heavy")
    assert heavy.controlled_dofs == ()
    assert "controlled_dofs" not in heavy.thruster_set().to_dict()
    assert _core.spanned_dofs(heavy.b.tolist()) == list(vehicles.DOF_NAMES)


def test_controlled_dofs_are_validated() -> None:
    d = loads(TOML.read_text())
    # naming them in the file: the same selection
    d["controlled_dofs"] = ["yaw", "surge", "sway", "heave", "roll"]
    v = vehicles.vehicle_from_dict(d, "bluerov2.toml")
    assert v.controlled_dofs == ("surge", "sway", "heave", "roll", "yaw")
    # fewer is allowed (surge, heave, yaw only)
    d["controlled_dofs"] = ["surge", "heave", "yaw"]
    assert vehicles.vehicle_from_dict(d, "x").passive_dofs == ("sway", "roll", "pitch")
    for bad in (["surge", "sway", "heave", "roll", "pitch", "yaw"], ["surge", "surge"],
                ["forward"], [], "surge"):
        d["controlled_dofs"] = bad
        with pytest.raises(auvftc.ScenarioError, match="controlled_dofs"):
            vehicles.vehicle_from_dict(d, "x")
    # the core refuses a selection B cannot serve, naming the field
    sc = vehicles.ellipse_scenario("bluerov2")
    thr = sc.thrusters.replace(controlled_dofs=("surge", "sway", "heave", "roll", "pitch",
                                                "yaw"))
    with pytest.raises(auvftc.ParameterError, match="thrusters.B"):
        simulate(sc.replace(thrusters=thr, t_final=1.0))
    thr = sc.thrusters.replace(controlled_dofs=("surge", "forward"))
    with pytest.raises(auvftc.ParameterError, match="thrusters.controlled_dofs"):
        simulate(sc.replace(thrusters=thr, t_final=1.0))


def test_usable_surge_thrust_is_the_passive_restoring_limit(rov: vehicles.VehicleModel) -> None:
    # closed form: W BG sin(15 deg) / c, c the pitch moment per newton of surge that B_S+ makes
    rows = [0, 1, 2, 3, 5]
    u = np.linalg.pinv(rov.b[rows]) @ np.eye(5)[0]
    c = abs(rov.b[4] @ u)
    assert c == pytest.approx(0.085, rel=0.05)  # the horizontal thrusters' 8.5 cm arm
    want = 112.8 * 0.02 * math.sin(math.radians(15.0)) / c
    assert rov.usable_surge_thrust() == pytest.approx(want, rel=1e-9)
    assert vehicles.PASSIVE_TILT_DEG == 15.0
    assert rov.usable_surge_thrust() == pytest.approx(6.87, abs=0.01)  # the docs' figure
    # fully actuated: the thrust capacity
    heavy = vehicles.load_vehicle("bluerov2_heavy")
    assert heavy.usable_surge_thrust() == pytest.approx(heavy.thrust_capacity()[0])


def test_the_scaled_ellipse_is_tracked_on_the_controlled_dofs(rov: vehicles.VehicleModel
                                                              ) -> None:
    sc = vehicles.ellipse_scenario(rov)
    for s in (sc, sc.paper_form()):
        r = simulate(s)
        assert r.status == "finished", r.status
        assert r.summary["e_in_region_after"], s.name
        after = r.t >= s.t_transient
        eps = np.asarray(s.controller.eps1)
        ratio = np.abs(r.e[after]).max(axis=0) / eps
        assert (ratio[[0, 1, 2, 3, 5]] < 1.0).all(), ratio
        # pitch is passive: held by the restoring moment near its start (10 deg), not driven
        assert math.degrees(r.summary["max_abs_pitch"]) < 15.0
        assert r.summary["min_rank"] == 5


def test_a_horizontal_thruster_lost_is_recovered_and_a_vertical_one_gives_up_roll(
        rov: vehicles.VehicleModel) -> None:
    r = simulate(vehicles.ellipse_scenario(rov, lost=0))
    assert r.status == "finished" and r.summary["e_in_region_after"]
    assert r.summary["min_rank"] == 5 and np.isnan(r.summary["given_up_time"]).all()
    sc = vehicles.ellipse_scenario(rov, lost=4)
    s = simulate(sc, log=False).summary
    # one vertical thruster left: heave and roll no longer separately (rank 4 of 5); roll is
    # held by the restoring moment, so it is the DOF given up (heave is not), and the vehicle
    # recovers on every DOF, roll included
    assert s["min_rank"] == 4 and math.isfinite(s["rank_loss_time"])
    g = s["given_up_time"]
    assert g[3] == s["rank_loss_time"] and np.isnan(np.delete(g, 3)).all()
    assert s["e_recovered"] and s["z1_recovered"]
    assert math.degrees(s["max_abs_roll"]) < 10.5


def test_the_mission_speed_sets_the_passive_pitch(monkeypatch: pytest.MonkeyPatch) -> None:
    """The scaled mission's speed follows the usable surge thrust: at the default 15 deg the
    pitch stays at its start (10 deg); scaled to the whole restoring moment (90 deg) the
    ellipse runs at 0.385 instead of 0.179 m/s and the vehicle pitches past 60 deg."""
    seen = {}
    for tilt in (15.0, 45.0, 90.0):
        monkeypatch.setattr(vehicles, "PASSIVE_TILT_DEG", tilt)
        sc = vehicles.ellipse_scenario("bluerov2")
        r = simulate(sc, log=False)
        seen[tilt] = (sc.trajectory.a * sc.trajectory.omega, r.status.name,
                      math.degrees(r.summary["max_abs_pitch"]))
    assert seen[15.0][0] == pytest.approx(0.179, abs=5e-4) and seen[15.0][1] == "finished"
    assert seen[15.0][2] < 10.5
    assert seen[45.0][1] == "finished" and 30.0 < seen[45.0][2] < 50.0
    assert seen[90.0][0] == pytest.approx(0.385, abs=5e-4) and seen[90.0][1] == "capsized"


def _four_thruster_rov() -> vehicles.VehicleModel:
    """The standard BlueROV2's body with four thrusters: two aft pushing forward (surge, yaw),
    two vertical on the sides (heave, roll); sway and pitch are passive."""
    d = loads(TOML.read_text())
    d["name"] = "Four-thruster ROV"
    d["thrusters"] = [
        {"name": "port", "position": [-0.15, -0.1, 0.0], "direction": [1.0, 0.0, 0.0]},
        {"name": "starboard", "position": [-0.15, 0.1, 0.0], "direction": [1.0, 0.0, 0.0]},
        {"name": "vert_port", "position": [0.0, -0.11, 0.0], "direction": [0.0, 0.0, -1.0]},
        {"name": "vert_starboard", "position": [0.0, 0.11, 0.0], "direction": [0.0, 0.0, -1.0]},
    ]
    return vehicles.vehicle_from_dict(d, "four.toml")


def test_a_four_thruster_rov_holds_a_setpoint_on_its_four_dofs() -> None:
    rov = _four_thruster_rov()
    assert rov.controlled_dofs == ("surge", "heave", "roll", "yaw")
    sc = vehicles.ellipse_scenario(rov).replace(
        trajectory=auvftc.Constant(value=(0.3, 0.0, 0.2, 0.0, 0.0, 0.3)), eta0=[0.0] * 6,
        t_final=120.0, t_transient=60.0)
    for s in (sc, sc.paper_form()):
        r = simulate(s)
        assert r.status == "finished", r.status
        assert r.summary["e_in_region_after"], np.abs(r.e[r.t >= 60.0]).max(axis=0)
        assert r.summary["min_rank"] == 4
    assert sc.n_thrusters == 4


def test_a_passive_dof_out_of_its_range_fails_the_run() -> None:
    """``thrusters.passive_range``: from t_transient on, a passive DOF whose |e| exceeds its
    range (m; deg for angles) fails the run at the first such step, which the summary's
    ``passive_exceeded_time`` gives per DOF; 5 % above the largest |e| the run succeeds."""
    rov = _four_thruster_rov()
    sc = vehicles.ellipse_scenario(rov).replace(
        trajectory=auvftc.Constant(value=(0.3, 0.0, 0.2, 0.0, 0.0, 0.3)), eta0=[0.0] * 6,
        t_final=120.0, t_transient=60.0)
    free = simulate(sc)
    after = free.t >= 60.0 - 1e-9
    sway = float(np.abs(free.e[after, 1]).max())
    pitch = math.degrees(float(np.abs(free.e[after, 4]).max()))
    assert free.summary["e_recovered"] and sway > 1e-3 and pitch > 1e-2
    for name, i, worst in (("sway", 1, sway), ("pitch", 4, pitch)):
        ok = simulate(sc.replace(thrusters=sc.thrusters.replace(
            passive_range={name: 1.05 * worst})))
        assert ok.summary["e_recovered"] and np.isnan(ok.summary["passive_exceeded_time"]).all()
        bad = simulate(sc.replace(thrusters=sc.thrusters.replace(
            passive_range={name: 0.95 * worst})))
        s = bad.summary
        assert bad.status == "finished"
        assert not s["e_recovered"] and not s["z1_recovered"] and not s["e_in_region_after"]
        e = np.abs(bad.e[:, i]) if i < 3 else np.degrees(np.abs(bad.e[:, i]))
        first = float(bad.t[np.flatnonzero(after & (e > 0.95 * worst))[0]])
        assert s["passive_exceeded_time"][i] == first, name
        assert np.isnan(np.delete(s["passive_exceeded_time"], i)).all()
    # a controlled DOF has the region, not a range; a range must be > 0
    for bad_range, field in (({"surge": 1.0}, "thrusters.passive_range"),
                             ({"sway": 0.0}, "thrusters.passive_range.sway")):
        with pytest.raises(auvftc.ParameterError, match=field):
            simulate(sc.replace(thrusters=sc.thrusters.replace(passive_range=bad_range),
                                t_final=1.0))
    # the vehicle file's form, checked where it is read
    d = loads(TOML.read_text())
    d["passive_range"] = {"pitch": 20.0}
    assert vehicles.vehicle_from_dict(d, "x").thruster_set().to_dict()["passive_range"] == {
        "pitch": 20.0}
    for bad in ({"surge": 1.0}, {"pitch": -1.0}, {"pitch": True}, [1.0]):
        d["passive_range"] = bad
        with pytest.raises(auvftc.ScenarioError, match="passive_range"):
            vehicles.vehicle_from_dict(d, "x")
