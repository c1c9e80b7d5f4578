"""The far-start study of docs/guidance.md: 1,000 starts around the ellipse, the robust pipeline
against the paper's form.

    python docs/guidance_study.py [n_runs] [seed] [figure.png]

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
            dist = float(np.hypot(np.hypot(eta0[0], eta0[1]), eta0[2]))
            out[form].append((r.status, r.status_info.get("kind"), sm["in_region_after"],
                              sm["e_in_region_after"], sm["time_to_enter"],
                              sm["e_time_to_enter"], sm["max_abs_u_cmd"], dist,
                              float(r.status_info.get("t", np.nan))))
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


def figure(out, path: str) -> None:
    """Start distance vs the time e enters the region (robust) and vs the time the paper's
    form stopped (its blow-ups), side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    rb = np.array([(r[7], r[5]) for r in out["robust"]], dtype=float)
    a.scatter(rb[:, 0], rb[:, 1], s=6, color="C2")
    a.set_xlabel("start distance from the path's start (m)")
    a.set_ylabel("time e = eta - eta_d enters the region (s)")
    a.set_title(f"robust(): {np.mean([r[3] for r in out['robust']]) * 100:.1f} % in region "
                f"on z1 and e, {sum(r[0] == 'diverged' for r in out['robust'])} diverged",
                fontsize=9)
    a.grid(alpha=0.3)
    pp = np.array([(r[7], r[8]) for r in out["paper"]], dtype=float)
    b.scatter(pp[:, 0], pp[:, 1], s=6, color="C3")
    b.set_yscale("symlog", linthresh=0.01)
    b.set_xlabel("start distance from the path's start (m)")
    b.set_ylabel("time the run stopped (s)")
    b.set_title(f"paper's form: {sum(r[1] == 'numerical' for r in out['paper'])} numerical "
                f"blow-ups of {len(out['paper'])}", fontsize=9)
    b.grid(alpha=0.3)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    res = study(n, seed)
    print(report(res))
    if len(sys.argv) > 3:
        figure(res, sys.argv[3])
        print(f"\nfigure: {sys.argv[3]}")
