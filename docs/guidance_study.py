"""The far-start study of docs/guidance.md: 1,000 starts around the ellipse, the robust pipeline
against the paper's form.

    python docs/guidance_study.py [n_runs] [seed]

Start x, y uniform in +-20 m, z in +-5 m (around the path's start), yaw in (-pi, pi], roll and
pitch in +-0.3 rad, body velocities in +-0.5 m/s; the paper's current; model factor 0.5-1.0;
200 s runs. In region = z1 (and e = eta - eta_d) inside eps1 at every step from 80 s, by when
the saturated reference has reached the path (the distribution of the time to enter is printed).
"""

from __future__ import annotations

import math
import sys

import numpy as np

import auvftc


def study(n: int = 1000, seed: int = 3):
    rng = np.random.default_rng(seed)
    base = auvftc.paper_scenario("ellipse-case1").replace(t_final=200.0, t_transient=80.0)
    out = {"robust": [], "paper": []}
    for _ in range(n):
        eta0 = (rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-5, 5),
                rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi))
        nu0 = tuple(rng.uniform(-0.5, 0.5, 6))
        sc = base.replace(eta0=tuple(float(x) for x in eta0), nu0=tuple(float(x) for x in nu0),
                          uncertainty=float(rng.uniform(0.5, 1.0)),
                          seed=int(rng.integers(0, 2**31)))
        for form, s in (("robust", sc.robust()), ("paper", sc)):
            r = auvftc.simulate(s, log=False)
            sm = r.summary
            out[form].append((r.status, r.status_info.get("kind"), sm["in_region_after"],
                              sm["e_in_region_after"], sm["time_to_enter"],
                              sm["e_time_to_enter"], sm["max_abs_u_cmd"]))
    return out


def report(out) -> str:
    lines = ["| pipeline | runs | diverged (numerical / physical) | z1 in region | e in region |"
             " e enters: median / p95 / max (s) | max u_cmd (N) |", "|---|---|---|---|---|---|---|"]
    for form, rows in out.items():
        n = len(rows)
        num = sum(1 for r in rows if r[1] == "numerical")
        phy = sum(1 for r in rows if r[1] == "physical")
        z1 = sum(1 for r in rows if r[2]) / n
        e = sum(1 for r in rows if r[3]) / n
        te = np.array([r[5] for r in rows], dtype=float)
        te = te[np.isfinite(te)]
        tes = (f"{np.median(te):.1f} / {np.percentile(te, 95):.1f} / {te.max():.1f}"
               if len(te) else "-")
        umax = max(r[6] for r in rows)
        lines.append(f"| {form} | {n} | {num} / {phy} | {100 * z1:.1f} % | {100 * e:.1f} % | "
                     f"{tes} | {umax:.3g} |")
    return "\n".join(lines)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    print(report(study(n, seed)))
