"""The capsize study of docs/verdicts.md: how many runs the attitude verdict takes away from
"finished" and from "success", on the cases where the old verdict scored capsizes as success.

    python docs/capsize_study.py [runs_per_case] [seed]

Cases (fresh draws from `seed`; each run twice: with the default ``attitude_limits`` (±60°,
stop), and with the range opened to its widest (roll 180°, pitch 89°, not stopping), which is
the verdict before attitude was judged):

- ``odin-two-horizontal-lost``: ODIN, the paper's ellipse, ``robust()``, two of the four
  horizontal thrusters (0-3) fail totally at U(10, 70) s, the second 0-20 s after the first;
  model factor U(0.5, 1.0); 100 s.
- ``rexrov-far-start-fault``: RexROV's scaled ellipse, ``robust()``, a start U(10, 40) m from the
  path's start in a random horizontal direction with a random heading, and one horizontal
  thruster failing totally at U(5, 40) s, during the approach.
- ``odin-single-fault`` (control): ODIN, ``robust()``, one thruster of eight failing at
  U(10, 70) s, where no capsize is expected.

Success (both verdicts) = recovered: finished with z1 and e in the region at every step from
the recovery window's start (``z1_recovered`` and ``e_recovered``), as in docs/ftc.md.
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable, Dict, List

import numpy as np

import auvftc
from auvftc import TotalFailure, vehicles

#: The widest range: no capsize is ever flagged (pitch 89° is the Euler-angle stop anyway).
OPEN = auvftc.AttitudeLimits(max_roll=180.0, max_pitch=89.0, stop=False)


def _odin_two(rng: np.random.Generator) -> auvftc.Scenario:
    base = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=100.0)
    a, b = (int(x) for x in rng.choice(4, size=2, replace=False))
    t1 = float(rng.uniform(10, 70))
    t2 = t1 + float(rng.uniform(0, 20))
    return base.replace(uncertainty=float(rng.uniform(0.5, 1.0)),
                        seed=int(rng.integers(0, 2**31)),
                        recovery_window=t2 - t1 + 15.0).with_fault(
        a, TotalFailure(onset=t1)).with_fault(b, TotalFailure(onset=t2))


def _odin_single(rng: np.random.Generator) -> auvftc.Scenario:
    base = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=100.0)
    return base.replace(uncertainty=float(rng.uniform(0.5, 1.0)),
                        seed=int(rng.integers(0, 2**31))).with_fault(
        int(rng.integers(0, 8)), TotalFailure(onset=float(rng.uniform(10, 70))))


def _rexrov_far(rng: np.random.Generator) -> auvftc.Scenario:
    m = vehicles.load_vehicle("rexrov")
    sc = vehicles.ellipse_scenario(m)
    d, ang = float(rng.uniform(10, 40)), float(rng.uniform(-math.pi, math.pi))
    e0 = list(sc.eta0)
    e0[0] += d * math.cos(ang)
    e0[1] += d * math.sin(ang)
    e0[5] = float(rng.uniform(-math.pi, math.pi))
    horizontal = [j for j in range(sc.n_thrusters)
                  if abs(sc.thrusters.b[2][j]) < 1e-9]
    j = int(rng.choice(horizontal))
    return sc.replace(eta0=tuple(e0), seed=int(rng.integers(0, 2**31)),
                      t_transient=max(sc.t_transient, 0.4 * sc.t_final)).with_fault(
        j, TotalFailure(onset=float(rng.uniform(5, 40))))


CASES: Dict[str, Callable[[np.random.Generator], auvftc.Scenario]] = {
    "odin-two-horizontal-lost": _odin_two,
    "rexrov-far-start-fault": _rexrov_far,
    "odin-single-fault": _odin_single,
}


def _ok(r: auvftc.Result) -> bool:
    return bool(r.finished and r.summary["z1_recovered"] and r.summary["e_recovered"])


def _one(sc: auvftc.Scenario) -> Dict[str, Any]:
    old = auvftc.simulate(sc.replace(attitude_limits=OPEN), log=False)
    new = auvftc.simulate(sc, log=False)
    s = old.summary
    return {"old_status": old.status.name, "new_status": new.status.name,
            "max_attitude_deg": math.degrees(max(float(s["max_abs_roll"]),
                                                 float(s["max_abs_pitch"]))),
            "old_success": _ok(old), "new_success": _ok(new)}


def study(runs: int = 30, seed: int = 20261221) -> Dict[str, List[Dict[str, Any]]]:
    out: Dict[str, List[Dict[str, Any]]] = {}
    for k, (name, make) in enumerate(CASES.items()):
        rng = np.random.default_rng([seed, k])
        scs = [make(rng) for _ in range(runs)]
        with ThreadPoolExecutor(2) as pool:
            out[name] = list(pool.map(_one, scs))
        print(f"[{name}: {runs} runs done]", file=sys.stderr, flush=True)
    return out


def report(out: Dict[str, List[Dict[str, Any]]]) -> str:
    lines = ["| case | runs | old: finished | old: success | new: capsized | new: diverged | "
             "new: success | capsized among old successes | max attitude of the capsized "
             "(deg) |", "|---|---|---|---|---|---|---|---|---|"]
    for name, rows in out.items():
        cap = [r for r in rows if r["new_status"] == "capsized"]
        att = (f"{min(r['max_attitude_deg'] for r in cap):.0f}–"
               f"{max(r['max_attitude_deg'] for r in cap):.0f}" if cap else "—")
        cells = [len(rows), sum(r["old_status"] == "finished" for r in rows),
                 sum(r["old_success"] for r in rows), len(cap),
                 sum(r["new_status"] == "diverged" for r in rows),
                 sum(r["new_success"] for r in rows), sum(r["old_success"] for r in cap)]
        lines.append(f"| `{name}` | " + " | ".join(str(c) for c in cells) + f" | {att} |")
    return "\n".join(lines)


if __name__ == "__main__":
    args = sys.argv[1:]
    runs = int(args[0]) if args else 30
    seed = int(args[1]) if len(args) > 1 else 20261221
    print(report(study(runs, seed)))
