"""Evolving faults with each fault estimator (docs/ftc.md, "Evolving faults"):

    python docs/evolving_faults_study.py [runs] [seed] [--families F,...] [--estimators E,...]

``runs`` growing draws and runs // 3 of each other family; ``--families growing`` and
``--estimators motion,thruster_feedback`` restrict the study (the draws stay those of the full
study: every family is drawn, in order, from the same stream); ``thruster_feedback_probed`` is
thruster feedback with the null-space probe of ``motion`` (``excitation`` 0.1).

Three families on ``ellipse-case1`` with the robust guidance (120 s), each draw with the model
factor U(0.5, 1.0) and the paper's current (a fresh current seed):

- growing: an Eq. 27 loss, final U(0.5, 1.0), tau U(10, 60) s, on any thruster (0-7), from an
  onset U(10, 60) s;
- eq26: the Eq. 26 loss (0-0.3, time-varying) on any thruster from an onset U(10, 60) s;
- concurrent: a growing loss (as above) on one thruster, then a total failure of a thruster of
  the other group (horizontal 0-3 / vertical 4-7, so that ODIN keeps rank 6) 3-15 s later,
  while the vehicle still recovers from the first;
- intermittent: a loss k U(0.3, 1.0) during the first duty U(0.2, 0.8) of every period
  U(2, 20) s, on any thruster, from an onset U(10, 60) s (drawn from a stream of its own, so
  that the other families' draws for a seed are those of the three-family study).

Success = finished, upright, and z1 and e inside the region from onset + 15 s (from the second
onset + 15 s for "concurrent") to the end. Healthy blamed = k_hat > 0.3 for over 1 s on a
thruster whose true loss is 0 over the whole run. k_hat error = |k_hat - k| of the first
faulty thruster at onset + 15 s; for "intermittent" against its k (the worst case, which
``motion`` holds: docs/ftc.md). The ORACLE knows the true faults: an upper bound.
"""

from __future__ import annotations

from multiprocessing import Pool

import numpy as np

import auvftc
from auvftc import Eq26, Eq27, Intermittent, TotalFailure

ESTIMATORS = {"motion": "motion", "thruster_feedback": "thruster_feedback",
              "thruster_feedback, probed (excitation 0.1)": "thruster_feedback_probed",
              "ORACLE (true faults, upper bound)": "oracle"}

FAMILIES = ("growing", "eq26", "concurrent", "intermittent")


def draws(n: int, seed: int):
    """n draws per family: (family, index, scenario fields, faults) -- the same draws for
    every estimator."""
    rng = np.random.default_rng(seed)
    out = []
    for fam in FAMILIES[:3]:
        m = n if fam == "growing" else max(1, n // 3)
        for i in range(m):
            th = int(rng.integers(0, 8))
            onset = float(rng.uniform(10, 60))
            unc = float(rng.uniform(0.5, 1.0))
            cur = int(rng.integers(0, 2**31))
            final, tau = float(rng.uniform(0.5, 1.0)), float(rng.uniform(10, 60))
            faults = [(th, Eq26(onset=onset) if fam == "eq26" else
                       Eq27(onset=onset, final=final, tau=tau))]
            window = 15.0
            if fam == "concurrent":
                other = int(rng.integers(4, 8)) if th < 4 else int(rng.integers(0, 4))
                dt2 = float(rng.uniform(3, 15))
                faults.append((other, TotalFailure(onset=onset + dt2)))
                window = dt2 + 15.0
            out.append((fam, i, {"uncertainty": unc, "seed": cur,
                                 "recovery_window": window}, faults, onset))
    rng = np.random.default_rng([seed, 4])
    for i in range(max(1, n // 3)):
        th = int(rng.integers(0, 8))
        onset = float(rng.uniform(10, 60))
        unc = float(rng.uniform(0.5, 1.0))
        cur = int(rng.integers(0, 2**31))
        p = Intermittent(onset=onset, period=float(rng.uniform(2, 20)),
                         duty=float(rng.uniform(0.2, 0.8)), k_loss=float(rng.uniform(0.3, 1.0)))
        out.append(("intermittent", i, {"uncertainty": unc, "seed": cur,
                                        "recovery_window": 15.0}, [(th, p)], onset))
    return out


def _sibling(name: str):
    """A study script of this folder as a module (docs/ is not a package)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


#: The false-alarm measure of docs/ftc.md's detection study: the longest run of True.
_ftc = _sibling("ftc_studies")
longest_run = _ftc.longest_run
#: The estimator settings behind a key of ESTIMATORS that is not a plain kind.
SETTINGS = {"thruster_feedback_probed": _ftc.PROBED}


def one(job):
    est, (fam, i, fields, faults, onset) = job
    sc = auvftc.paper_scenario("ellipse-case1").robust(SETTINGS.get(est, est)).replace(
        t_final=120.0, **fields)
    for th, p in faults:
        sc = sc.with_fault(th, p)
    r = auvftc.simulate(sc)
    sm = r.summary
    ok = bool(r.finished and sm["z1_recovered"] and sm["e_recovered"])
    steps = int(round(1.0 / sc.dt))
    faulty = {th for th, _ in faults}
    blamed = any(longest_run(r.k_hat[:, j] > 0.3) > steps for j in range(r.k_hat.shape[1])
                 if j not in faulty and np.all(r.K[:, j] == 0.0))
    k = int(np.searchsorted(r.t, onset + 15.0))
    th0, p0 = faults[0]
    if k >= len(r.t):
        err = np.inf
    else:
        k_ref = p0.k_loss if isinstance(p0, Intermittent) else r.K[k, th0]
        err = abs(r.k_hat[k, th0] - k_ref)
    return est, fam, ok, r.status.startswith("diverged"), r.status.startswith("capsized"), \
        blamed, err


def study(n: int = 120, seed: int = 2412, threads: int = 2, families=FAMILIES,
          estimators=None):
    estimators = tuple(ESTIMATORS.values()) if estimators is None else estimators
    jobs = [(est, d) for est in estimators for d in draws(n, seed) if d[0] in families]
    with Pool(threads) as pool:
        res = pool.map(one, jobs, chunksize=4)
    table = {}
    for est, fam, ok, div, cap, blamed, err in res:
        t = table.setdefault((est, fam), [0, 0, 0, 0, 0, []])
        t[0] += 1
        t[1] += ok
        t[2] += div
        t[3] += cap
        t[4] += blamed
        t[5].append(err)
    return table


def to_markdown(table, families=FAMILIES) -> str:
    lines = ["| estimator | faults | runs | success | diverged / capsized | healthy blamed | "
             "abs(k_hat - k) at onset + 15 s: <= 0.1 / median |", "|---|---|---|---|---|---|---|"]
    for label, est in ESTIMATORS.items():
        for fam in families:
            if (est, fam) not in table:
                continue
            n, ok, div, cap, bl, err = table[(est, fam)]
            err = np.array(err)
            lines.append(f"| {label} | {fam} | {n} | {100 * ok / n:.1f} % | {div} / {cap} | "
                         f"{bl} ({100 * bl / n:.1f} %) | {100 * np.mean(err <= 0.1):.1f} % / "
                         f"{np.median(err):.3f} |")
    return "\n".join(lines)


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="?", type=int, default=120)
    ap.add_argument("seed", nargs="?", type=int, default=2412)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--estimators", default=",".join(ESTIMATORS.values()))
    a = ap.parse_args()
    fams = tuple(f for f in FAMILIES if f in a.families.split(","))
    ests = tuple(e for e in ESTIMATORS.values() if e in a.estimators.split(","))
    print(to_markdown(study(a.runs, a.seed, families=fams, estimators=ests), fams))


if __name__ == "__main__":
    main()
