"""Stored results of every paper scenario, for the accuracy test.

``python tests/paper_reference.py`` writes ``tests/data/paper_reference.npz`` (only do this on
purpose: the file pins the paper scenarios' results of 2026-12-25, before the first change to
the order of floating-point operations on the paper's path, and ``test_paper_accuracy.py``
checks every later change against it; unlike ``paper_golden.json`` it is not rewritten when
such a change is made).

For every scenario of ``golden.golden_scenarios()`` the file holds, under ``NAME/COLUMN``,
every ``EVERY``-th sample (from the first) of ``eta``, ``nu`` (the state), ``tau`` and ``u``,
and under ``NAME/max_abs/COLUMN`` the largest magnitude over every step of each component of
those columns; ``NAME/steps`` is the number of logged samples.
"""

from __future__ import annotations

from pathlib import Path
from typing import Dict

import numpy as np

import auvftc
from golden import golden_scenarios

REFERENCE = Path(__file__).parent / "data" / "paper_reference.npz"

#: Logged columns stored: the state (eta: m, rad; nu: m/s, rad/s), the law's tau and the thrust.
COLUMNS = ("eta", "nu", "tau", "u")
#: Decimation of the stored samples (every 20th control step: 0.2 s at dt = 0.01 s).
EVERY = 20


def reference(sc: auvftc.Scenario) -> Dict[str, np.ndarray]:
    r = auvftc.simulate(sc)
    out: Dict[str, np.ndarray] = {}
    for c in COLUMNS:
        a = np.asarray(r[c], dtype=np.float64)
        out[c] = a[::EVERY].copy()
        out[f"max_abs/{c}"] = np.abs(a).max(axis=0)
    out["steps"] = np.asarray(len(np.asarray(r["t"])))
    return out


if __name__ == "__main__":
    data = {f"{name}/{k}": v for name, sc in golden_scenarios().items()
            for k, v in reference(sc).items()}
    REFERENCE.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(REFERENCE, **data)
    print(f"wrote {len(data)} arrays to {REFERENCE} ({REFERENCE.stat().st_size / 1e6:.2f} MB)")
