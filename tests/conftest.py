"""Shared helpers: convert package scenarios into the numpy reference's inputs."""

from __future__ import annotations

from typing import Any, Dict, Tuple

import numpy as np
import pytest

import auvftc
from auvftc import oracle as ref


def ref_paper_vehicle(sc: Any) -> Any:
    """The oracle's OWN plant for a paper scenario (not the core's preset): ODIN
    (``oracle.odin()``) for the 6-DOF runs, Beaver 2 (``oracle.beaver2()``) scaled by
    1 / BEAVER_UNCERTAINTY as ``paper._beaver`` builds its true plant, for the yaw runs."""
    from auvftc.paper import BEAVER_UNCERTAINTY

    if sc.vehicle.KIND == "fossen6":
        return ref.Fossen6(ref.odin())
    return ref.Yaw1(ref.beaver2()).scaled(1.0 / BEAVER_UNCERTAINTY)


def ref_paper_thrusters(sc: Any) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
    """The oracle's OWN thruster matrix and limits for a paper scenario's vehicle."""
    if sc.vehicle.KIND == "fossen6":
        return ref.odin_B(), ref.odin_limits()
    return ref.beaver2_B(), ref.beaver2_limits()


def ref_settings(ctrl: auvftc.Backstepping) -> Dict[str, Any]:
    return {"eps1": ctrl.eps1, "eps2": ctrl.eps2, "g1": ctrl.g1, "g2": ctrl.g2, "k": ctrl.k,
            "sigma": ctrl.sigma, "omega_n": ctrl.omega_n, "xi": ctrl.xi,
            "Gamma": [list(g) for g in ctrl.gamma], "adjust": ctrl.adjust,
            "fault_compensation": ctrl.fault_compensation, "rho3_max": ctrl.rho3_max,
            "rho3_leak": ctrl.rho3_leak}


def ref_trajectory(tr: Any):
    return {"ellipse": ref.ellipse, "eight": ref.eight, "yaw_exp": ref.yaw1,
            "yaw_two_step": ref.yaw2}[tr.KIND]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
