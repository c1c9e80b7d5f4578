"""Studies of docs/ftc.md beside the single-fault sweep (which is ``auvftc ftc-sweep``):

    python docs/ftc_studies.py detection [runs]   # false alarms and isolation times
    python docs/ftc_studies.py double [runs]      # rank-preserving double total failures
    python docs/ftc_studies.py vehicles [runs] [estimator]
                                      # false alarms and isolation times on BlueROV2 Heavy and
                                      # RexROV (motion; thruster_feedback[_probed])
"""

from __future__ import annotations

import sys

import numpy as np

import auvftc
from auvftc import TotalFailure
from auvftc.ftc_sweep import CONFIGS, MAIN


def double(runs_per_pair: int = 3, seed: int = 13):
    """Rank-preserving double total failures: ODIN keeps rank 6 only when one horizontal
    (0-3) and one vertical (4-7) thruster fail, 16 pairs; the second 0-20 s after the first."""
    base = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=140.0)
    out = {}
    for cname in MAIN:
        cfg = CONFIGS[cname]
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


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in a 1-D boolean array."""
    best = run = 0
    for v in mask:
        run = run + 1 if v else 0
        best = max(best, run)
    return best


#: Estimators of the detection study: name -> fault_estimation ("motion" probes at 10 % of
#: the limits by default, "thruster_feedback" only when asked; the last row turns motion's
#: probe off).
#: Thruster feedback with the motion estimator's null-space probe (off by default for it).
PROBED = auvftc.FaultEstimation(kind="thruster_feedback", excitation=0.1)

DETECTORS = {"thruster_feedback": "thruster_feedback",
             "thruster_feedback, probed (excitation 0.1)": PROBED,
             "motion": "motion",
             "motion without the probe (excitation=0)":
                 auvftc.FaultEstimation(kind="motion", excitation=0.0)}


def detection_runs(base, n: int, seed: int, time_scale: float = 1.0):
    """n draws of (model factor 0.5-1.0, current seed) on `base`: a fault-free run (a false
    alarm is k_hat > 0.3 on some thruster for over 1 s), then a total failure of a random
    thruster at a random onset in 10-90 s x `time_scale` (isolation: k_hat > 0.8).
    Returns (false-alarm rate, isolation times (s, inf if never), failed thrusters)."""
    rng = np.random.default_rng(seed)
    fa, iso, who = 0, [], []
    for _ in range(n):
        sc = base.replace(uncertainty=float(rng.uniform(0.5, 1.0)),
                          seed=int(rng.integers(0, 2**31)))
        r = auvftc.simulate(sc)
        steps = int(round(1.0 / sc.dt))
        fa += any(longest_run(r.k_hat[:, j] > 0.3) > steps for j in range(r.k_hat.shape[1]))
        th, onset = int(rng.integers(0, 8)), float(rng.uniform(10, 90)) * time_scale
        r = auvftc.simulate(sc.with_fault(th, TotalFailure(onset=onset)))
        k = int(np.searchsorted(r.t, onset))
        hit = np.where(r.k_hat[k:, th] > 0.8)[0]
        iso.append(hit[0] * sc.dt if len(hit) else np.inf)
        who.append(th)
    return fa / n, np.array(iso), np.array(who)


def detection(n: int = 200, seed: int = 5):
    """False alarms on fault-free runs and isolation times of total failures, per estimator
    (`detection_runs` on ellipse-case1 with the robust guidance, 120 s).
    Returns {name: (false-alarm rate, isolation times (s, inf if never), failed thrusters)}."""
    base = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=120.0)
    return {name: detection_runs(base.replace(fault_estimation=est), n, seed)
            for name, est in DETECTORS.items()}


#: Estimators of `vehicle_detection` by name (thruster feedback with the scaled noise, which
#: is its default; "_probed": with the null-space probe).
VEHICLE_DETECTORS = {"motion": "motion", "thruster_feedback": "thruster_feedback",
                     "thruster_feedback_probed": PROBED}


def vehicle_detection(n: int = 100, seed: int = 5, estimator: str = "motion"):
    """`estimator` (a key of VEHICLE_DETECTORS; `motion` with its defaults) on the preset
    vehicles' scaled ellipse (docs/vehicles.md), `detection_runs` with the onsets scaled to the
    vehicle's time. Returns {vehicle: (false-alarm rate, isolation times (s, inf if never),
    time scale)}."""
    from auvftc import vehicles

    out = {}
    for name in ("bluerov2_heavy", "rexrov"):
        m = vehicles.load_vehicle(name)
        ts = vehicles.scaled_settings(m)["similarity"].time
        base = vehicles.ellipse_scenario(m).replace(
            t_final=120.0 * ts, allocation="constrained",
            fault_estimation=VEHICLE_DETECTORS[estimator])
        fa, iso, _ = detection_runs(base, n, seed, ts)
        out[m.name] = (fa, iso, ts)
    return out


def detection_table(out) -> str:
    lines = ["| estimator | failed thrusters | fault-free runs with a false alarm | isolation of "
             "a total failure: median / p95 / never |", "|---|---|---|---|"]
    for est, (fa, iso, who) in out.items():
        for label, grp in (("all", np.ones(len(who), bool)), ("horizontal 0-3", who < 4),
                           ("vertical 4-7", who >= 4)):
            x = iso[grp]
            fin = x[np.isfinite(x)]
            times = (f"{np.median(fin):.2f} s / {np.percentile(fin, 95):.2f} s" if len(fin)
                     else "– / –")
            lines.append(f"| {est} | {label} | {100 * fa:.1f} % | {times} / "
                         f"{np.count_nonzero(~np.isfinite(x))} of {len(x)} |")
    return "\n".join(lines)


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "double":
        n = int(sys.argv[2]) if len(sys.argv) > 2 else 3
        print("| configuration | success | diverged | runs |\n|---|---|---|---|")
        for cname, (ok, div, m) in double(n).items():
            print(f"| {cname} | {100 * ok / m:.1f} % | {100 * div / m:.1f} % | {m} |")
        return
    if len(sys.argv) > 1 and sys.argv[1] == "vehicles":
        # python docs/ftc_studies.py vehicles [runs] [motion|thruster_feedback|..._probed]
        n = int(sys.argv[2]) if len(sys.argv) > 2 else 100
        est = sys.argv[3] if len(sys.argv) > 3 else "motion"
        print(f"{est}:\n| vehicle | fault-free runs with a false alarm | isolation of a total "
              "failure: median / p95 / never |\n|---|---|---|")
        for v, (fa, iso, _) in vehicle_detection(n, estimator=est).items():
            fin = iso[np.isfinite(iso)]
            print(f"| {v} | {100 * fa:.1f} % of {n} | {np.median(fin):.2f} s / "
                  f"{np.percentile(fin, 95):.2f} s / {np.count_nonzero(~np.isfinite(iso))} |")
        return
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    print(detection_table(detection(n)))


if __name__ == "__main__":
    main()
