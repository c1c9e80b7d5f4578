"""Shared helpers: convert package scenarios into the numpy reference's inputs."""

from __future__ import annotations

from typing import Any, Dict

import numpy as np
import pytest

import auvftc
from auvftc import oracle as ref


def ref_plant(vehicle: Any) -> Any:
    """The reference plant of a package vehicle."""
    d = vehicle.to_dict()
    kind = d.pop("kind")
    return ref.Fossen6(d) if kind == "fossen6" else ref.Yaw1(d)


def ref_limits(th: auvftc.Thrusters) -> Dict[str, np.ndarray]:
    return {k: np.asarray(getattr(th, k), dtype=float)
            for k in ("u_min", "u_max", "rate_min", "rate_max")}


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
