"""Every paper scenario reproduces its stored results within 1e-9.

``tests/data/paper_reference.npz`` (written by ``tests/paper_reference.py``) pins the paper
scenarios' results from before the first change to the order of floating-point operations on
the paper's path. A change that alters that order (and so the bits checked by
``test_paper_bit_identical.py``, whose baseline is then regenerated) must keep the state
within ``STATE_TOL`` (absolute: m, rad, m/s, rad/s) of the stored samples, and the per-DOF
largest magnitude over every step (which moves by no more than the state does at some step)
as well. τ and u are held to ``FORCE_TOL`` relative to their largest magnitude.
"""

from __future__ import annotations

import numpy as np
import pytest
from paper_reference import COLUMNS, EVERY, REFERENCE

import auvftc
from golden import golden_scenarios

STATE_TOL = 1e-9
#: relative to the column's largest magnitude over the run (N, N m)
FORCE_TOL = 1e-9

_REF = np.load(REFERENCE)
_SCENARIOS = golden_scenarios()


def test_reference_covers_every_paper_scenario():
    want = {f"{n}/{k}" for n in _SCENARIOS
            for k in ("steps", *COLUMNS, *(f"max_abs/{c}" for c in COLUMNS))}
    assert set(_REF.files) == want


def largest_differences(name: str) -> dict[str, float]:
    """Largest absolute difference per column to the stored samples, and of the largest
    magnitudes (``max_abs/COLUMN``)."""
    r = auvftc.simulate(_SCENARIOS[name])
    assert len(np.asarray(r["t"])) == int(_REF[f"{name}/steps"])
    out = {}
    for c in COLUMNS:
        a = np.asarray(r[c], dtype=np.float64)
        out[c] = float(np.abs(a[::EVERY] - _REF[f"{name}/{c}"]).max())
        out[f"max_abs/{c}"] = float(np.abs(np.abs(a).max(axis=0)
                                           - _REF[f"{name}/max_abs/{c}"]).max())
    return out


@pytest.mark.parametrize("name", sorted(_SCENARIOS))
def test_paper_scenario_within_tolerance_of_reference(name):
    d = largest_differences(name)
    for c in ("eta", "nu"):
        assert d[c] <= STATE_TOL, f"{name}: {c} moved by {d[c]:.3e}"
        assert d[f"max_abs/{c}"] <= STATE_TOL, f"{name}: max |{c}| moved by {d[f'max_abs/{c}']:.3e}"
    for c in ("tau", "u"):
        scale = max(1.0, float(_REF[f"{name}/max_abs/{c}"].max()))
        assert d[c] <= FORCE_TOL * scale, f"{name}: {c} moved by {d[c]:.3e} (scale {scale:.3g})"


def test_tolerance_catches_a_moved_state():
    """The check fails for a change of the state above the tolerance: the paper scenario with
    its initial state moved by 1e-6 m."""
    name = sorted(_SCENARIOS)[0]
    sc = _SCENARIOS[name]
    eta0 = list(sc.eta0)
    eta0[0] += 1e-6
    r = auvftc.simulate(sc.replace(eta0=eta0))
    a = np.asarray(r["eta"], dtype=np.float64)
    assert np.abs(a[::EVERY] - _REF[f"{name}/eta"]).max() > STATE_TOL
