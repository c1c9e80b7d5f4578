"""Fingerprints of every paper scenario's full log and summary, for the bit-identity test.

``python tests/golden.py`` rewrites ``tests/data/paper_golden.json`` (only do this on purpose: the
file records the paper scenarios' results before the beyond-the-paper pipeline was added, and
``test_paper_bit_identical.py`` checks every later change against it).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Dict

import numpy as np

import auvftc
from auvftc import paper

GOLDEN = Path(__file__).parent / "data" / "paper_golden.json"

#: Columns of the log that existed when the golden file was made (new columns are ignored).
COLUMNS = ("t", "eta", "nu", "eta_d", "eta_d_adj", "eta_R", "z1", "z2", "alpha", "alpha_dot",
           "u_cmd", "u", "u_applied", "tau", "rho_hat", "K", "current", "phi", "clip_acted")
#: Summary fields that existed when the golden file was made.
SUMMARY = ("steps", "max_abs_z1_after", "in_region_fraction", "in_region_after",
           "time_to_enter", "energy_abs32", "energy_sq", "max_abs_u_cmd", "max_abs_u",
           "max_abs_u_applied", "u_limit_violations", "constraint_active_steps")


def golden_scenarios() -> Dict[str, auvftc.Scenario]:
    """Every paper scenario, plus the literal and no-compensation variants of Tables 1-2."""
    out = {name: paper.paper_scenario(name) for name in paper.PAPER_SCENARIOS}
    for name in paper.PAPER_MAX_ABS_Z1:
        sc = paper.paper_scenario(name)
        for fc in ("literal", "off"):
            out[f"{name}/{fc}"] = sc.replace(controller=sc.controller.replace(
                fault_compensation=fc))
    return out


def fingerprint(sc: auvftc.Scenario) -> Dict[str, str]:
    r = auvftc.simulate(sc)
    fp = {c: hashlib.sha256(np.ascontiguousarray(r[c], dtype=np.float64).tobytes()).hexdigest()
          for c in COLUMNS}
    summ = {k: np.asarray(r.summary[k], dtype=np.float64).tolist() for k in SUMMARY}
    fp["summary"] = hashlib.sha256(json.dumps(summ).encode()).hexdigest()
    fp["status"] = r.status_info["message"]
    return fp


if __name__ == "__main__":
    data = {name: fingerprint(sc) for name, sc in golden_scenarios().items()}
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(data)} fingerprints to {GOLDEN}")
