"""The studies of docs/sensors.md: the robust pipeline on measured states.

    python docs/sensing_study.py fault-free [N]     # each kit, ellipse-case1, N runs (200)
    python docs/sensing_study.py sources [N]        # which sensor's noise costs what (40)
    python docs/sensing_study.py noise [N]          # ODIN kit scaled 0..3x (100 per level)
    python docs/sensing_study.py sensor-faults [N]  # each fault kind on each sensor (20)
    python docs/sensing_study.py prediction [N]     # model vs kinematic prediction (100)
    python docs/sensing_study.py model-error [N]    # the model-error fit and the output lag (200)
    python docs/sensing_study.py fault-sweep [N]    # single-fault sweep, N runs a cell (5)
    python docs/sensing_study.py vehicles [N]       # BlueROV2 Heavy, RexROV with own kits (50)
    python docs/sensing_study.py isolations [N]     # sensors isolated in fault-free runs (50)
    python docs/sensing_study.py detection [N]      # thruster-fault detection on the ODIN kit
                                                    # (1000; docs/ftc_studies.py's draws, seed 5)

A third argument sets the study seed (default 2026), e.g. `vehicles 100 7`.

Every study: ellipse-case1 with robust() (constrained allocation, thruster feedback, robust
guidance), model factor U(0.5, 1.0), the paper's current, fresh seeds (study seed 2026).
Success is the true e = eta - eta_d inside the region at every step from t_transient; the
table also gives the z1 rate, divergences, the fraction of steps with a thruster on the edge
of its amplitude/rate window (saturated), `degraded`, and the mean RMS navigation error.
"""

from __future__ import annotations

import math
import sys
from typing import Dict

import numpy as np

import auvftc
from auvftc.montecarlo import Uniform

SEED = 2026


def base(kit: auvftc.Sensors) -> auvftc.Scenario:
    return auvftc.paper_scenario("ellipse-case1").robust().with_sensors(kit)


def row(name: str, sc: auvftc.Scenario, n: int) -> Dict[str, float]:
    res = auvftc.monte_carlo(sc, [Uniform("uncertainty", 0.5, 1.0)], n_runs=n, seed=SEED,
                             progress=False)
    df = res.to_dataframe()
    nav = df[[c for c in df.columns if c.startswith("nav_error_rms_")]].mean().values
    nu = df[[c for c in df.columns if c.startswith("nu_nav_error_rms_")]].mean().values
    out = {
        "runs": n,
        "e": float(df.e_in_region_after.mean()),
        "z1": float(df.in_region_after.mean()),
        "diverged": int((df.status == "diverged").sum()),
        "capsized": int((df.status == "capsized").sum()),
        "saturated": float(np.mean(df.saturated_steps / df.steps)),
        "degraded": float(np.mean(df.degraded_steps / df.steps)),
        "pos_rms": float(np.sqrt(np.sum(nav[:3] ** 2))),
        "att_rms_deg": float(math.degrees(np.sqrt(np.sum(nav[3:] ** 2)))),
        "vel_rms": float(np.sqrt(np.sum(nu[:3] ** 2))),
    }
    print(f"| {name} | {n} | {out['e']:.1%} | {out['z1']:.1%} | {out['diverged']} | "
          f"{out['capsized']} | "
          f"{out['saturated']:.1%} | {out['degraded']:.1%} | {out['pos_rms']:.3f} | "
          f"{out['att_rms_deg']:.2f} | {out['vel_rms']:.4f} |", flush=True)
    return out


HEADER = ("| configuration | runs | e in region | z1 in region | diverged | capsized | "
          "saturated steps | degraded steps | position RMS (m) | attitude RMS (deg) | "
          "velocity RMS (m/s) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|")


SENSOR_NAMES = ("ahrs", "gyro", "dvl", "depth", "usbl", "gnss")


def isolations(name: str, sc: auvftc.Scenario, n: int) -> None:
    """Fault-free runs of `sc` (model factor U(0.5, 1.0) drawn from the study seed): per sensor,
    the runs in which its health fell to 0 at least once and the number of such episodes (an
    isolation, or a silence: a DVL losing three pings in a row), and the fraction of the run
    it spent at 0."""
    rng = np.random.default_rng(SEED)
    runs = {s: 0 for s in SENSOR_NAMES}
    episodes = {s: 0 for s in SENSOR_NAMES}
    zero = {s: 0.0 for s in SENSOR_NAMES}
    for i in range(n):
        r = auvftc.simulate(sc.replace(seed=SEED + i, uncertainty=float(rng.uniform(0.5, 1.0))))
        for j, s in enumerate(SENSOR_NAMES):
            h = r.sensor_health[:, j]
            if np.isnan(h).all():
                continue
            z = h == 0.0
            k = int(np.sum(z & ~np.r_[False, z[:-1]]))
            runs[s] += k > 0
            episodes[s] += k
            zero[s] += float(np.mean(z)) / n
    present = [s for j, s in enumerate(SENSOR_NAMES) if not np.isnan(r.sensor_health[:, j]).all()]
    cells = " | ".join(f"{runs[s]} / {episodes[s]} / {zero[s]:.1%}" for s in present)
    print(f"| {name} | {n} | {cells} |", flush=True)


def fault_sweep(runs: int) -> None:
    """The single-fault sweep (``auvftc ftc-sweep``: every thruster x fault kind, onset
    10-90 s of 120 s) with perfect sensing and with the ODIN kit, for the two estimators and
    the ORACLE (true faults: an upper bound, not a result)."""
    from auvftc.ftc_sweep import sweep

    configs = ["constrained + thruster_feedback", "constrained + motion",
               "constrained + ORACLE (true faults, upper bound)"]
    b = auvftc.paper_scenario("ellipse-case1").robust().replace(t_final=120.0)
    for label, sc in (("perfect sensing", b), ("ODIN kit", b.with_sensors("odin"))):
        res = sweep(runs_per_cell=runs, seed=SEED, base=sc, configs=configs, progress=False)
        print(f"\n{label}:\n\n{res.to_markdown()}", flush=True)


def main(argv: list) -> None:
    global SEED
    study = argv[1] if len(argv) > 1 else "fault-free"
    if len(argv) > 3:
        SEED = int(argv[3])
    if study == "isolations":
        n = int(argv[2]) if len(argv) > 2 else 50
        print(f"seed {SEED}; per sensor: runs with an isolation / episodes / time at health 0\n")
        print("| configuration | runs | ahrs | gyro | dvl | depth | usbl |\n"
              "|---|---|---|---|---|---|---|")
        from auvftc import vehicles

        isolations("odin kit (ellipse-case1)", base(auvftc.Sensors.preset("odin")), n)
        for v in ("bluerov2_heavy", "rexrov"):
            isolations(f"{v}, its own kit", vehicles.ellipse_scenario(v).with_sensors(
                auvftc.Sensors.preset(v)), n)
        return
    if study == "detection":
        # docs/ftc.md's detection study (false alarms on fault-free runs, isolation of one
        # total failure) on the ODIN kit, each estimator; its draws (seed 5), not SEED
        import importlib.util
        from pathlib import Path

        spec = importlib.util.spec_from_file_location(
            "ftc_studies", Path(__file__).with_name("ftc_studies.py"))
        assert spec is not None and spec.loader is not None
        F = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(F)
        n = int(argv[2]) if len(argv) > 2 else 1000
        kit = auvftc.paper_scenario("ellipse-case1").robust().replace(
            t_final=120.0).with_sensors("odin")
        print(F.detection_table({f"{k}, ODIN kit": F.detection_runs(
            kit.replace(fault_estimation=e), n, 5) for k, e in F.DETECTORS.items()
            if "without" not in k}))
        return
    if study != "fault-sweep":
        print(HEADER)
    if study == "fault-free":
        n = int(argv[2]) if len(argv) > 2 else 200
        row("perfect sensing", auvftc.paper_scenario("ellipse-case1").robust(), n)
        for k in auvftc.sensors.kit_names():
            row(f"{k} kit", base(auvftc.Sensors.preset(k)), n)
    elif study == "sources":
        n = int(argv[2]) if len(argv) > 2 else 40
        kit = auvftc.Sensors.preset("odin")
        row("odin kit", base(kit), n)
        for s in auvftc.sensors.SENSORS:
            if getattr(kit, s) and getattr(kit, s)["rate"] > 0:
                zero = {f: 0.0 for f in auvftc.sensors.NOISE_FIELDS[s]}
                row(f"odin, {s} noiseless", base(kit.updated(**{s: zero})), n)
        row("odin, every sensor noiseless", base(kit.scaled(0.0)), n)
        row("odin noiseless, DVL at 100 Hz", base(kit.scaled(0.0).updated(
            dvl={"rate": 100.0, "latency": 0.0})), n)
    elif study == "noise":
        n = int(argv[2]) if len(argv) > 2 else 100
        kit = auvftc.Sensors.preset("odin")
        for f in (0.0, 0.5, 1.0, 1.5, 2.0, 3.0):
            row(f"odin x {f:g}", base(kit.scaled(f)), n)
    elif study == "sensor-faults":
        n = int(argv[2]) if len(argv) > 2 else 20
        kit = auvftc.Sensors.preset("odin")
        faults = {
            "dropout 60 s": auvftc.Dropout(onset=30.0, duration=60.0),
            "frozen 20 s": auvftc.Frozen(onset=30.0, duration=20.0),
            "bias": None,
            "outliers 20 s": auvftc.Outliers(onset=30.0, duration=20.0, probability=0.3, std=2.0),
        }
        bias = {"ahrs": math.radians(5), "gyro": 0.01, "dvl": 0.1, "depth": 0.2, "usbl": 2.0}
        for s in ("ahrs", "gyro", "dvl", "depth", "usbl"):
            for fname, prof in faults.items():
                if prof is None:
                    ch = 2 if s in ("ahrs", "gyro") else 0
                    prof = auvftc.Bias(onset=30.0, value=bias[s], channel=ch)
                    fname = f"bias {bias[s]:g} on channel {ch}"
                row(f"{s}: {fname}", base(kit).with_sensor_fault(s, prof), n)
    elif study == "vehicles":
        # each preset vehicle's own scaled ellipse with its own kit (robust(), 30 % model error)
        from auvftc import vehicles

        n = int(argv[2]) if len(argv) > 2 else 50
        for v in ("bluerov2_heavy", "rexrov"):
            sc = vehicles.ellipse_scenario(v)
            kit = auvftc.Sensors.preset(v)
            row(f"{v}, perfect sensing", sc, n)
            row(f"{v}, its own kit", sc.with_sensors(kit), n)
            row(f"{v}, its own kit noiseless", sc.with_sensors(kit.scaled(0.0)), n)
    elif study == "model-error":
        # the navigation filter's model-error fit (thrust scale and current) and the output's
        # lag of the corrections, step by step: the filter before the fit (fit off, jerk 0.2,
        # acceleration noise 0.1, no lag), the fit with that process noise, the fit with the
        # lower noise it allows (jerk 0.1, acceleration 0.03), and the default (that with the
        # output's lag); each kit on ODIN's ellipse, then each preset vehicle on its own
        # scaled ellipse and kit
        from auvftc import vehicles

        n = int(argv[2]) if len(argv) > 2 else 200
        steps = [
            (", before the fit", {"model_error_time": 0.0, "jerk_noise": 0.2,
                                  "accel_noise": 0.1, "output_smoothing": 0.0}),
            (", the fit, the earlier process noise", {"jerk_noise": 0.2, "accel_noise": 0.1,
                                                     "output_smoothing": 0.0}),
            (", the fit, no output lag", {"output_smoothing": 0.0}),
            ("", {}),
        ]
        cases = [(f"{k} kit", base, auvftc.Sensors.preset(k)) for k in auvftc.sensors.kit_names()]
        cases += [(f"{v}, its own kit", vehicles.ellipse_scenario(v).with_sensors,
                   auvftc.Sensors.preset(v)) for v in ("bluerov2_heavy", "rexrov")]
        for name, make, kit in cases:
            for suffix, nav in steps:
                row(f"{name}{suffix}", make(kit.updated(navigation=nav) if nav else kit), n)
    elif study == "fault-sweep":
        fault_sweep(int(argv[2]) if len(argv) > 2 else 5)
    elif study == "prediction":
        n = int(argv[2]) if len(argv) > 2 else 100
        kit = auvftc.Sensors.preset("odin")
        for p in ("model", "kinematic"):
            row(f"odin, {p} prediction", base(kit.updated(navigation={"prediction": p})), n)
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
