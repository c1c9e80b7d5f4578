"""The single-fault sweep of docs/ftc.md: every thruster x fault kind, random onset and model
factor, the paper's current, for each estimation x allocation configuration.

    python docs/ftc_sweep.py [runs_per_thruster_and_kind] [seed] [heatmap.png]
    python docs/ftc_sweep.py detection [runs]

Success = finished, and z1 = eta - eta_R and e = eta - eta_d both inside the region at every step
from onset + 15 s (the recovery window) to the end. Prints a markdown table.
"""

from __future__ import annotations

import sys

import numpy as np

import auvftc
from auvftc import ConstantLoss, Stuck, TotalFailure

CONFIGS = {
    "paper + none (the paper)": {"allocation": "paper", "fault_estimation": "none",
                                 "guidance": "paper"},
    "constrained + none": {"allocation": "constrained", "fault_estimation": "none"},
    "constrained + motion": {"allocation": "constrained", "fault_estimation": "motion"},
    "constrained + thruster_feedback": {"allocation": "constrained",
                                        "fault_estimation": "thruster_feedback"},
    "constrained + ORACLE (true faults, upper bound)": {"allocation": "constrained",
                                                       "fault_estimation": "oracle"},
}


def faults(rng: np.random.Generator, onset: float):
    lim = 200.0
    return {
        "total": TotalFailure(onset=onset),
        "stuck 0": Stuck(onset=onset, value=0.0),
        "stuck +25%": Stuck(onset=onset, value=0.25 * lim),
        "stuck -25%": Stuck(onset=onset, value=-0.25 * lim),
        "loss 0.5-0.95": ConstantLoss(onset=onset, k_loss=float(rng.uniform(0.5, 0.95))),
    }


def sweep(runs_per_cell: int = 4, seed: int = 1):
    # 120 s: the recovery window of a fault at 90 s ends at 105 s
    base = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=120.0)
    out = {}
    for cname, cfg in CONFIGS.items():
        rng = np.random.default_rng(seed)
        cell = {}
        for th in range(8):
            for _ in range(runs_per_cell):
                onset = float(rng.uniform(10, 90))
                unc = float(rng.uniform(0.5, 1.0))
                s_run = int(rng.integers(0, 2**31))
                for kind, prof in faults(rng, onset).items():
                    sc = base.replace(uncertainty=unc, seed=s_run, **cfg).with_fault(th, prof)
                    r = auvftc.simulate(sc, log=False)
                    sm = r.summary
                    ok = r.finished and sm["z1_recovered"] and sm["e_recovered"]
                    div = r.status == "diverged"
                    for key in (("1-4" if th < 4 else "5-8", kind), (th, kind)):
                        c = cell.setdefault(key, [0, 0, 0, 0.0])
                        c[0] += ok
                        c[1] += div
                        c[2] += 1
                        c[3] = max(c[3], sm["max_abs_u_cmd"])
        out[cname] = cell
    return out


KINDS = ["total", "stuck 0", "stuck +25%", "stuck -25%", "loss 0.5-0.95"]


def heatmap(res, path: str) -> None:
    """Success rate per thruster (rows) and fault kind (columns), one panel per configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(res), figsize=(3.2 * len(res), 4.2), sharey=True,
                             constrained_layout=True)
    im = None
    for ax, (cname, cell) in zip(axes, res.items()):
        grid = np.array([[cell[(th, k)][0] / cell[(th, k)][2] for k in KINDS] for th in range(8)])
        im = ax.imshow(100 * grid, vmin=0, vmax=100, cmap="RdYlGn", aspect="auto")
        for th in range(8):
            for j in range(len(KINDS)):
                ax.text(j, th, f"{100 * grid[th, j]:.0f}", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(KINDS)), KINDS, rotation=60, fontsize=7)
        ax.set_title(cname.replace(" (", "\n("), fontsize=8)
    axes[0].set_yticks(range(8), [f"thruster {i + 1}" for i in range(8)], fontsize=7)
    fig.colorbar(im, ax=axes, label="success (%): z1 and e in region from onset + 15 s")
    fig.savefig(path, dpi=110)


def double(runs_per_pair: int = 3, seed: int = 13):
    """Rank-preserving double total failures: ODIN keeps rank 6 only when one horizontal
    (1-4) and one vertical (5-8) thruster fail, 16 pairs; the second 0-20 s after the first."""
    base = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=140.0)
    out = {}
    for cname, cfg in CONFIGS.items():
        if cfg.get("allocation") == "paper" or cfg.get("fault_estimation") == "none":
            continue
        rng = np.random.default_rng(seed)
        ok = div = n = 0
        for h in range(4):
            for v in range(4, 8):
                for _ in range(runs_per_pair):
                    t1 = float(rng.uniform(10, 70))
                    t2 = t1 + float(rng.uniform(0, 20))
                    first, second = (h, v) if rng.uniform() < 0.5 else (v, h)
                    # recovery window from the second onset: (t2 - t1) + 15 s after the first
                    sc = base.replace(uncertainty=float(rng.uniform(0.5, 1.0)),
                                      seed=int(rng.integers(0, 2**31)),
                                      recovery_window=t2 - t1 + 15.0, **cfg)
                    sc = sc.with_fault(first, TotalFailure(onset=t1)).with_fault(
                        second, TotalFailure(onset=t2))
                    r = auvftc.simulate(sc, log=False)
                    sm = r.summary
                    ok += bool(r.finished and sm["z1_recovered"] and sm["e_recovered"])
                    div += r.status == "diverged"
                    n += 1
        out[cname] = (ok, div, n)
    return out


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "double":
        n = int(sys.argv[2]) if len(sys.argv) > 2 else 3
        print("| configuration | success | diverged | runs |\n|---|---|---|---|")
        for cname, (ok, div, m) in double(n).items():
            print(f"| {cname} | {100 * ok / m:.1f} % | {100 * div / m:.1f} % | {m} |")
        return
    if len(sys.argv) > 1 and sys.argv[1] == "detection":
        n = int(sys.argv[2]) if len(sys.argv) > 2 else 200
        print(detection_table(detection(n)))
        return
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    res = sweep(n, seed)
    kinds = KINDS
    print("| configuration | thrusters | " + " | ".join(kinds) + " | all |")
    print("|---|---|" + "---|" * (len(kinds) + 1))
    for cname, cell in res.items():
        for grp in ("1-4", "5-8"):
            row, tot = [], [0, 0, 0]
            for k in kinds:
                ok, div, m, _ = cell[(grp, k)]
                tot = [tot[0] + ok, tot[1] + div, tot[2] + m]
                row.append(f"{100 * ok / m:.0f} % / {100 * div / m:.0f} %")
            row.append(f"{100 * tot[0] / tot[2]:.1f} % / {100 * tot[1] / tot[2]:.1f} %")
            print(f"| {cname} | {grp} | " + " | ".join(row) + " |")
    print(f"\nruns per cell: {n * 4} ({n} per thruster); max |u_cmd| per configuration:")
    for cname, cell in res.items():
        print(f"- {cname}: {max(c[3] for c in cell.values()):.3g} N")
    if len(sys.argv) > 3:
        heatmap(res, sys.argv[3])
        print(f"\nheat map: {sys.argv[3]}")


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in a 1-D boolean array."""
    best = run = 0
    for v in mask:
        run = run + 1 if v else 0
        best = max(best, run)
    return best


def detection(n: int = 200, seed: int = 5):
    """False alarms on fault-free runs and isolation times of total failures, per estimator:
    a false alarm is k_hat > 0.3 on some thruster for over 1 s; isolation is k_hat > 0.8."""
    base = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=120.0)
    out = {}
    for est in ("thruster_feedback", "motion"):
        rng = np.random.default_rng(seed)
        fa, iso = 0, []
        for _ in range(n):
            unc, s_run = float(rng.uniform(0.5, 1.0)), int(rng.integers(0, 2**31))
            sc = base.replace(uncertainty=unc, seed=s_run, fault_estimation=est)
            r = auvftc.simulate(sc)
            if any(longest_run(r.k_hat[:, j] > 0.3) > 100 for j in range(8)):
                fa += 1
            th, onset = int(rng.integers(0, 8)), float(rng.uniform(10, 90))
            r = auvftc.simulate(sc.with_fault(th, TotalFailure(onset=onset)))
            k = int(np.searchsorted(r.t, onset))
            hit = np.where(r.k_hat[k:, th] > 0.8)[0]
            iso.append(hit[0] * sc.dt if len(hit) else np.inf)
        out[est] = (fa / n, np.array(iso))
    return out


def detection_table(out) -> str:
    lines = ["| estimator | fault-free runs with a false alarm | isolation of a total failure: "
             "median / p95 / never |", "|---|---|---|"]
    for est, (fa, iso) in out.items():
        fin = iso[np.isfinite(iso)]
        lines.append(f"| {est} | {100 * fa:.1f} % | {np.median(fin):.2f} s / "
                     f"{np.percentile(fin, 95):.2f} s / {np.count_nonzero(~np.isfinite(iso))} "
                     f"of {len(iso)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
