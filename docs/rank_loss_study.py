"""What the pipeline does once faults leave the working thrusters short of a DOF (docs/verdicts.md,
"Rank loss"): the allocator keeps roll, pitch, yaw and heave first and gives up the DOFs it can
no longer serve; this study counts how the runs end, which DOF was given up, whether the kept
DOFs stay in their region, and the largest attitude.

Cases (fresh draws from `seed`):

- ``odin-two-horizontal-lost``: ODIN, the paper's ellipse, ``robust()``, two of its four
  horizontal thrusters lost (the draws of docs/capsize_study.py);
- ``bluerov2-vertical-lost``: the standard BlueROV2 (under-actuated, pitch passive) on its
  scaled ellipse with one of its two vertical thrusters lost at a uniform onset in the scaled
  10-60 s, model factor U(0.5, 1.0), a fresh current seed;
- ``heavy-two-horizontal-lost``, ``rexrov-two-horizontal-lost``: the ODIN case carried to
  BlueROV2 Heavy and RexROV (their scaled ellipse, ``robust()``, two of their four horizontal
  thrusters lost, onsets and spacing scaled by the similarity rule of docs/vehicles.md).

"Kept DOFs in region": the error e of every DOF neither given up nor passive inside the region
at every step from the first give-up + the scenario's recovery window to the end.

    python docs/rank_loss_study.py 200      # runs per case
"""

from __future__ import annotations

import importlib.util
import math
import sys
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable, Dict, List

import numpy as np

import auvftc
from auvftc import vehicles

HERE = Path(__file__).resolve().parent
DOFS = vehicles.DOF_NAMES


def _capsize_study() -> Any:
    spec = importlib.util.spec_from_file_location("capsize_study", HERE / "capsize_study.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _bluerov2_vertical(rng: np.random.Generator) -> auvftc.Scenario:
    m = vehicles.load_vehicle("bluerov2")
    ts = vehicles.similarity(m).time
    sc = vehicles.ellipse_scenario(m)
    j = int(rng.choice([4, 5]))
    return sc.replace(uncertainty=float(rng.uniform(0.5, 1.0)),
                      seed=int(rng.integers(0, 2**31))).with_fault(
        j, auvftc.TotalFailure(onset=float(rng.uniform(10.0, 60.0)) * ts))


#: The horizontal thrusters of the presets carried over from the ODIN case.
HORIZONTAL = {"bluerov2_heavy": (0, 1, 2, 3), "rexrov": (4, 5, 6, 7)}


def _two_horizontal(vehicle: str) -> Callable[[np.random.Generator], auvftc.Scenario]:
    def make(rng: np.random.Generator) -> auvftc.Scenario:
        m = vehicles.load_vehicle(vehicle)
        ts = vehicles.similarity(m).time
        a, b = (int(x) for x in rng.choice(HORIZONTAL[vehicle], size=2, replace=False))
        t1 = float(rng.uniform(10, 70)) * ts
        t2 = t1 + float(rng.uniform(0, 20)) * ts
        return vehicles.ellipse_scenario(m).replace(
            uncertainty=float(rng.uniform(0.5, 1.0)), seed=int(rng.integers(0, 2**31)),
            recovery_window=t2 - t1 + 15.0 * ts).with_fault(
            a, auvftc.TotalFailure(onset=t1)).with_fault(b, auvftc.TotalFailure(onset=t2))
    return make


def cases() -> Dict[str, Callable[[np.random.Generator], auvftc.Scenario]]:
    return {"odin-two-horizontal-lost": _capsize_study()._odin_two,
            "bluerov2-vertical-lost": _bluerov2_vertical,
            "heavy-two-horizontal-lost": _two_horizontal("bluerov2_heavy"),
            "rexrov-two-horizontal-lost": _two_horizontal("rexrov")}


def one(sc: auvftc.Scenario) -> Dict[str, Any]:
    r = auvftc.simulate(sc)
    s = r.summary
    g = np.asarray(s["given_up_time"], dtype=float)
    given = tuple(n for n, t in zip(DOFS, g) if np.isfinite(t))
    ctrl = sc.thrusters.controlled_dofs  # explicit names from the vehicle file, or ()
    passive = {n for n in DOFS if ctrl and n not in ctrl}
    kept = [i for i, n in enumerate(DOFS) if n not in given and n not in passive]
    kept_ok = False
    if given and r.finished:
        after = r.t >= float(np.nanmin(g)) + sc.recovery_window
        eps = np.asarray(sc.controller.eps1)
        kept_ok = bool(after.any() and (np.abs(r.e[after][:, kept]) <= eps[kept]).all())
    return {"status": r.status.name, "given_up": given, "kept_in_region": kept_ok,
            "min_rank": int(s["min_rank"]),
            "max_attitude_deg": math.degrees(max(float(s["max_abs_roll"]),
                                                 float(s["max_abs_pitch"])))}


def study(runs: int, seed: int = 20261222) -> Dict[str, List[Dict[str, Any]]]:
    out = {}
    for k, (name, make) in enumerate(cases().items()):
        rng = np.random.default_rng([seed, k])
        scs = [make(rng) for _ in range(runs)]
        with ThreadPoolExecutor(2) as pool:
            out[name] = list(pool.map(one, scs))
        print(f"[{name}: {runs} runs done]", file=sys.stderr)
    return out


def report(out: Dict[str, List[Dict[str, Any]]]) -> str:
    rows = ["| case | runs | finished | capsized | diverged | given up (runs) | kept DOFs in "
            "region | max attitude (deg): median / max |", "|---|---|---|---|---|---|---|---|"]
    for name, rs in out.items():
        st = Counter(r["status"] for r in rs)
        gu = Counter(", ".join(r["given_up"]) or "none" for r in rs)
        att = np.array([r["max_attitude_deg"] for r in rs])
        rows.append(
            f"| `{name}` | {len(rs)} | {st['finished']} | {st['capsized']} | {st['diverged']} | "
            + "; ".join(f"{k} {v}" for k, v in sorted(gu.items())) + f" | "
            f"{sum(r['kept_in_region'] for r in rs)} | {np.median(att):.1f} / {att.max():.1f} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(report(study(int(sys.argv[1]) if len(sys.argv) > 1 else 20)))
