"""The single-thruster fault sweep on the paper's ellipse given three ways (docs/guidance.md,
"Paths from samples and waypoints"):

- analytic: ``auvftc.Ellipse`` (a = 6 m, b = 3 m, 0.15 rad/s, z = -0.2 x);
- sampled: the same ellipse as ``auvftc.Sampled`` points 0.1 s apart from t0 = 0.037 s (off
  the 0.01 s control grid and the 0.05 s envelope grid), cubic spline (the default);
- waypoints: 24 points a lap on the same ellipse as ``auvftc.Waypoints`` at 0.7 m/s (the
  ellipse's mean speed is 0.69 m/s) and at 0.5 m/s, from rest at 0.05 m/s^2 (the default
  profile).

Every form runs the cells of ``auvftc ftc-sweep`` (every thruster x {total, stuck 0, stuck
+-25 %, loss 0.5-0.95}, onset uniform in 10-90 s, model factor uniform in 0.5-1.0, the paper's
current, 120 s) with the recommended pipeline (constrained allocation, thruster-feedback
estimation, robust guidance), the same draws for the three forms (paired runs). Success:
finished, and z1 and e inside the region at every step from onset + 15 s.

    python docs/path_study.py [runs_per_cell] [seed] [threads]    # defaults: 20, 2412, 1

20 runs a cell is 800 runs a form, 3,200 in all: 4-8 minutes on one core here.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Dict

import numpy as np

import auvftc
from auvftc.ftc_sweep import KINDS, _kind
from auvftc.montecarlo import Uniform, monte_carlo

T_FINAL = 120.0  # s: a fault at 90 s keeps its 15 s recovery window
SAMPLE_DT = 0.1  # s between samples
SAMPLE_T0 = 0.037  # s: the first sample, off every grid
PER_LAP = 24  # waypoints a lap
SPEEDS = (0.7, 0.5)  # m/s, the waypoints' cruise speeds


def base() -> auvftc.Scenario:
    """ellipse-case1 with the recommended pipeline, 120 s."""
    return auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=T_FINAL)


def _ellipse_rows(tr: auvftc.Ellipse, phase: np.ndarray) -> np.ndarray:
    x = tr.a * (1 - np.cos(phase))
    z = np.zeros_like(phase)
    return np.stack([x, tr.b * np.sin(phase), tr.z_ratio * x, z, z, z], axis=1)


def sampled(tr: auvftc.Ellipse) -> auvftc.Sampled:
    """The ellipse at SAMPLE_T0 + k SAMPLE_DT (s), past T_FINAL."""
    t = SAMPLE_T0 + SAMPLE_DT * np.arange(int((T_FINAL + 1.0) / SAMPLE_DT) + 2)
    return auvftc.Sampled(t, _ellipse_rows(tr, tr.omega * t))


def waypoints(tr: auvftc.Ellipse, speed: float) -> auvftc.Waypoints:
    """PER_LAP points a lap on the ellipse from its start at `speed` (m/s), enough that the
    path starts braking (at the default 0.05 m/s^2) only after T_FINAL."""
    k = int(T_FINAL * tr.omega / (2 * math.pi) * PER_LAP)
    while True:
        wp = auvftc.Waypoints(_ellipse_rows(tr, 2 * math.pi * np.arange(k) / PER_LAP),
                              speed=speed)
        if wp.leg_times()[-1] > T_FINAL + speed / wp.accel + 1.0:
            return wp
        k += 1


def forms() -> Dict[str, auvftc.Scenario]:
    b = base()
    out = {"analytic": b,
           f"sampled ({SAMPLE_DT:g} s from t0 = {SAMPLE_T0:g} s)":
               b.replace(trajectory=sampled(b.trajectory))}
    for v in SPEEDS:
        out[f"waypoints ({PER_LAP} a lap, {v:g} m/s)"] = b.replace(
            trajectory=waypoints(b.trajectory, v))
    return out


def run(runs_per_cell: int = 20, seed: int = 2412, threads: int = 1) -> Dict[str, dict]:
    """Per form: runs, successes, divergences (numerical, physical), capsizes (roll or pitch
    past the scenario's attitude limits), the per-run largest
    position error |e| (x, y, z; m, from t = 10 s) and the largest |u_cmd| (N)."""
    out: Dict[str, dict] = {}
    for name, sc0 in forms().items():
        limit = float(min(max(abs(a), b) for a, b in zip(sc0.thrusters.u_min,
                                                          sc0.thrusters.u_max)))
        acc = {"runs": 0, "success": 0, "diverged": 0, "numerical": 0, "physical": 0,
               "capsized": 0, "e": [], "u": 0.0, "ok": []}
        for th in range(sc0.n_thrusters):
            for ki, kind in enumerate(KINDS):
                prof, extra = _kind(kind, limit)
                sc = sc0.with_fault(th, prof)
                disp = [Uniform("uncertainty", 0.5, 1.0), Uniform("seed", 0, 2**31 - 1),
                        Uniform(f"faults[{th}].onset", 10.0, 90.0)]
                disp += [Uniform(f"faults[{th}].{p}", lo, hi) for p, lo, hi in extra]
                mc = monte_carlo(sc, disp, n_runs=runs_per_cell,
                                 seed=seed * 1_000_003 + th * len(KINDS) + ki,
                                 progress=False, threads=threads)
                ok = (mc["status"] == "finished") & mc["z1_recovered"] & mc["e_recovered"]
                acc["runs"] += runs_per_cell
                acc["success"] += int(np.count_nonzero(ok))
                acc["ok"].extend(ok.tolist())
                acc["diverged"] += int(np.count_nonzero(mc["status"] == "diverged"))
                acc["numerical"] += int(np.count_nonzero(mc["diverged_kind"] == "numerical"))
                acc["physical"] += int(np.count_nonzero(mc["diverged_kind"] == "physical"))
                acc["capsized"] += int(np.count_nonzero(mc["status"] == "capsized"))
                e = np.max(np.asarray(mc["max_abs_e_after"])[:, :3], axis=1)
                acc["e"].extend(e.tolist())
                acc["u"] = max(acc["u"], float(np.nanmax(mc["max_abs_u_cmd"])))
        out[name] = acc
    return out


def table(res: Dict[str, dict], runs_per_cell: int, seed: int) -> str:
    ref = np.array(next(iter(res.values()))["ok"])
    lines = ["| path | runs | success | diverged (numerical / physical) | capsized | "
             "max position \\|e\\| from 10 s: median / p95 / worst (m) | "
             "outcome differs from analytic (runs) | max \\|u_cmd\\| (N) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, a in res.items():
        e = np.asarray(a["e"], float)
        differ = int(np.count_nonzero(np.array(a["ok"]) != ref))
        lines.append(
            f"| {name} | {a['runs']} | {100 * a['success'] / a['runs']:.1f} % | "
            f"{a['diverged']} ({a['numerical']} / {a['physical']}) | {a['capsized']} | "
            f"{np.nanmedian(e):.3f} / {np.nanpercentile(e, 95):.3f} / {np.nanmax(e):.3f} | "
            f"{differ} | {a['u']:.0f} |")
    lines.append("")
    lines.append(f"{runs_per_cell} runs per thruster and fault kind (8 thrusters x "
                 f"{len(KINDS)} kinds), seed {seed}, the same draws for every path; "
                 "ellipse-case1, robust pipeline, 120 s.")
    return "\n".join(lines)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    s = int(sys.argv[2]) if len(sys.argv) > 2 else 2412
    th = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    t0 = time.perf_counter()
    res = run(n, s, th)
    print(table(res, n, s))
    print(f"\n({time.perf_counter() - t0:.0f} s on {th} thread(s))")
