"""Performance figures of the Rust core, measured in one run on this machine (the ``auvftc
bench`` command: :mod:`auvftc.cli.bench`).

(a) open-loop 6-DOF RK4 plant steps/s, Rust (``_core.open_loop``) vs the numpy reference
    (``oracle.simulate_open_loop``), and the ratio;
(b) closed-loop 6-DOF steps/s (controller + RK4 plant + faults + current; one core), Rust
    ``simulate`` without log vs the numpy reference closed loop, and the ratio;
(c) Monte Carlo runs/s and steps/s of the 100 s ellipse scenario (``ellipse-case2`` under the
    ``paper-faults`` dispersions) on 1 thread and on every core, and the scaling ratio;
(d) peak resident memory (``getrusage`` maxrss) before and after a large batch, to show that
    it stays flat in the number of runs;
(e) Ctrl-C latency: from a SIGINT sent into a long simulation, Monte Carlo batch or bulk plant
    stepping to the KeyboardInterrupt reaching the caller (target < 0.25 s; the tests check
    only that Ctrl-C stops the call early, with a margin a loaded machine meets).

Every figure is the median of repeats. Targets (docs/model.md, "Performance targets"): closed
loop >= 200x the numpy reference and >= 500 000 steps/s on one core; Monte Carlo scaling >= 1.8x
on 2 cores.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from typing import Any, Callable

import numpy as np

from . import _core
from . import oracle as ref
from .montecarlo import dispersions_to_list, paper_faults_preset
from .scenario import Scenario

SCENARIO = "ellipse-case2"


def _median_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Median wall time (s) of `repeats` calls of `fn`, and the last call's value."""
    times = []
    out = None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _maxrss_mib() -> float:
    """Peak resident set size of this process (MiB); NaN where getrusage is unavailable."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not on Linux/macOS
        return float("nan")
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / 1024.0 if sys.platform != "darwin" else r / 2**20


def _ref_inputs(sc: Scenario) -> dict[str, Any]:
    """The numpy reference's inputs for a package scenario (ODIN, backstepping)."""
    vd = sc.vehicle.to_dict()
    vd.pop("kind")
    plant = ref.Fossen6(vd)
    th = sc.thrusters
    limits = {k: np.asarray(getattr(th, k), dtype=float)
              for k in ("u_min", "u_max", "rate_min", "rate_max")}
    c = sc.controller
    settings = {"eps1": c.eps1, "eps2": c.eps2, "g1": c.g1, "g2": c.g2, "k": c.k,
                "sigma": c.sigma, "omega_n": c.omega_n, "xi": c.xi,
                "Gamma": [list(g) for g in c.gamma], "adjust": c.adjust,
                "fault_compensation": c.fault_compensation, "rho3_max": c.rho3_max,
                "rho3_leak": c.rho3_leak}
    return {"plant": plant, "nominal": plant.scaled(sc.uncertainty), "settings": settings,
            "B": np.asarray(th.b, dtype=float), "limits": limits,
            "faults": [f.to_dict() for f in sc.faults] or None,
            "x0": np.concatenate([np.asarray(sc.eta0, float), np.zeros(6)])}


def _open_loop_json(sc: Scenario) -> str:
    d = sc.to_dict()
    keep = ("vehicle", "thrusters", "faults", "current", "eta0", "nu0", "dt", "substeps", "seed")
    return json.dumps({k: d[k] for k in keep})


def bench_open_loop(sc: Scenario, rust_steps: int, ref_steps: int, repeats: int
                    ) -> dict[str, float]:
    """(a) open-loop plant steps/s, Rust vs numpy (same inputs, current from Rust's run)."""
    rng = np.random.default_rng(0)
    m = sc.n_thrusters
    u = rng.uniform(-60.0, 60.0, size=(rust_steps, m))
    js = _open_loop_json(sc)
    t_rust, log = _median_time(lambda: _core.open_loop(js, u), repeats)
    ri = _ref_inputs(sc)
    vc = np.asarray(log["current"][:ref_steps])
    t_ref, _ = _median_time(lambda: ref.simulate_open_loop(
        ri["plant"], ri["x0"], u[:ref_steps], sc.dt, ri["B"], ri["limits"], ri["faults"], vc,
        sc.substeps), max(1, repeats // 2))
    rust = rust_steps / t_rust
    numpy_ = ref_steps / t_ref
    return {"rust_steps_per_s": rust, "numpy_steps_per_s": numpy_, "ratio": rust / numpy_,
            "rust_steps": rust_steps, "numpy_steps": ref_steps}


def bench_closed_loop(sc: Scenario, ref_seconds: float, repeats: int) -> dict[str, float]:
    """(b) closed-loop steps/s on one core: Rust simulate (no log) vs the numpy reference."""
    # 1000 s of simulated time (10^5 steps) per timed call: long enough that the machine's
    # noise averages out within a call and the per-call overhead (~0.6 ms) is negligible
    js = sc.replace(t_final=max(sc.t_final, 1000.0)).to_json()
    t_rust, out = _median_time(lambda: _core.simulate(js, False), 2 * repeats)
    steps = int(out[0]["steps"])
    # the reference gets the very current the Rust run sees
    log = _core.simulate(sc.replace(t_final=ref_seconds).to_json(), True)[1]
    ri = _ref_inputs(sc)
    n_ref = int(round(ref_seconds / sc.dt))
    t_ref, _ = _median_time(lambda: ref.simulate_closed_loop(
        ri["plant"], ri["nominal"], ri["settings"], ref.ellipse, ri["x0"], sc.dt, ref_seconds,
        ri["limits"], ri["B"], ri["faults"], np.asarray(log["current"][:n_ref]), sc.substeps),
        max(1, repeats // 2))
    rust = steps / t_rust
    numpy_ = n_ref / t_ref
    return {"rust_steps_per_s": rust, "numpy_steps_per_s": numpy_, "ratio": rust / numpy_,
            "rust_steps": steps, "numpy_steps": n_ref, "rust_run_s": t_rust}


#: The pipeline configurations timed beside the paper's closed loop (allocation, estimation).
PIPELINES = (("paper", "none"), ("constrained", "none"), ("constrained", "oracle"),
             ("constrained", "thruster_feedback"), ("constrained", "motion"))


def bench_pipelines(sc: Scenario, repeats: int) -> dict[str, float]:
    """(b') closed-loop steps/s per allocation + estimation configuration (robust guidance for
    all but the paper's), 1000 s runs without log, one core."""
    from .scenario import FaultEstimation, ThrusterDynamics

    def steps_per_s(s: Scenario) -> float:
        js = s.replace(t_final=max(sc.t_final, 1000.0)).to_json()
        t, res = _median_time(lambda: _core.simulate(js, False), repeats)
        return int(res[0]["steps"]) / t

    out = {f"{alloc}+{est}": steps_per_s(
        sc if alloc == "paper" else sc.robust().replace(allocation=alloc, fault_estimation=est))
        for alloc, est in PIPELINES}
    # the same with the BlueROV2's identified third-order thruster dynamics on every thruster
    dyn = ThrusterDynamics(kind="transfer_function", den=(1.0, 89.0, 9258.0, 108700.0),
                           num=(6136.0, 108700.0))
    out["constrained+thruster_feedback+3rd-order thruster dynamics"] = steps_per_s(
        sc.robust().replace(thrusters=sc.thrusters.replace(dynamics=dyn)))
    # "motion" probes at 10 % of the limits by default: the same without the probe
    out["constrained+motion without probe"] = steps_per_s(sc.robust().replace(
        allocation="constrained",
        fault_estimation=FaultEstimation(kind="motion", excitation=0.0)))
    # thruster feedback with the same probe (off by default for it)
    out["constrained+thruster_feedback with probe"] = steps_per_s(sc.robust(
        FaultEstimation(kind="thruster_feedback", excitation=0.1)))
    # sensing: the ODIN kit (AHRS, gyros, DVL, depth, USBL) and the navigation filter in the
    # loop, with each estimator (docs/sensors.md)
    out["constrained+thruster_feedback+odin sensors and filter"] = steps_per_s(
        sc.robust().with_sensors("odin"))
    out["constrained+motion+odin sensors and filter"] = steps_per_s(
        sc.robust("motion").with_sensors("odin"))
    return out


def bench_monte_carlo(sc: Scenario, n_runs: int, repeats: int) -> dict[str, Any]:
    """(c) Monte Carlo throughput on 1 thread and on every core, and the scaling."""
    sj = sc.to_json()
    dj = json.dumps(dispersions_to_list(paper_faults_preset(sc)))
    cores = os.cpu_count() or 1
    out: dict[str, Any] = {"scenario": sc.name, "t_final_s": sc.t_final, "n_runs": n_runs,
                           "cores": cores}
    # 1 thread and all cores alternate, so that a disturbance hits both alike
    times: dict[str, list[float]] = {"1_thread": [], "all_cores": []}
    steps = 0
    for _ in range(max(1, repeats)):
        for label, threads in (("1_thread", 1), ("all_cores", cores)):
            t0 = time.perf_counter()
            r = _core.monte_carlo(sj, dj, n_runs, 1, threads=threads)
            times[label].append(time.perf_counter() - t0)
            steps = int(np.sum(r["steps"]))
    for label, threads in (("1_thread", 1), ("all_cores", cores)):
        t = statistics.median(times[label])
        out[label] = {"threads": threads, "runs_per_s": n_runs / t, "steps_per_s": steps / t,
                      "wall_s": t}
    out["scaling"] = out["all_cores"]["runs_per_s"] / out["1_thread"]["runs_per_s"]
    return out


def bench_memory(sc: Scenario, small: int, large: int) -> dict[str, float]:
    """(d) peak RSS after a small batch, after a `large / small` times larger one, and after a
    second large one (1 s runs, no logs). Run first, so that the other parts' allocations do
    not hide growth."""
    short = sc.replace(t_final=1.0)
    sj = short.to_json()
    dj = json.dumps(dispersions_to_list(paper_faults_preset(short)))
    _core.monte_carlo(sj, dj, small, 2)
    before = _maxrss_mib()
    t0 = time.perf_counter()
    r = _core.monte_carlo(sj, dj, large, 2)
    wall = time.perf_counter() - t0
    after = _maxrss_mib()
    del r
    r = _core.monte_carlo(sj, dj, large, 3)
    again = _maxrss_mib()
    result_bytes = sum(v.nbytes for v in r.values() if isinstance(v, np.ndarray))
    full_log_rows = int(round(sc.t_final / sc.dt))
    log_width = sum(a.shape[1] if a.ndim == 2 else (a.shape[1] * a.shape[2] if a.ndim == 3
                                                    else 1)
                    for a in _core.simulate(short.to_json(), True)[1].values())
    return {"small_runs": small, "large_runs": large, "maxrss_before_mib": before,
            "maxrss_after_mib": after, "growth_mib": after - before,
            "maxrss_after_second_large_mib": again,
            "growth_bytes_per_extra_run": (after - before) * 2**20 / max(1, large - small),
            "result_arrays_mib": result_bytes / 2**20,
            "result_bytes_per_run": result_bytes / large,
            "full_log_mib_per_100s_run": full_log_rows * log_width * 8 / 2**20,
            "large_batch_wall_s": wall}


def latency_of_ctrl_c(call: Callable[[], Any], after: float = 0.3) -> float | None:
    """Send SIGINT to this process `after` seconds into `call()`; return the seconds from the
    signal to the KeyboardInterrupt reaching the caller, or None if `call` returned first."""
    import signal
    import threading

    # a process started in the background of a non-interactive shell inherits SIGINT ignored,
    # and then Python installs no KeyboardInterrupt handler: install it for the measurement
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    sent: list[float] = []

    def fire() -> None:
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(after, fire)
    try:
        timer.start()
        try:
            call()
        except KeyboardInterrupt:
            caught = time.perf_counter()
        else:
            return None
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    return caught - sent[0] if sent else None


def bench_ctrl_c(sc: Scenario, repeats: int) -> dict[str, float]:
    """(e) Ctrl-C latency (s, median of `repeats`): simulate, Monte Carlo, Plant.step_n."""
    from .montecarlo import Uniform, monte_carlo
    from .plant import Plant
    from .results import simulate

    if os.name != "posix":  # pragma: no cover - needs SIGINT
        return {}
    long = sc.replace(t_final=1e5)
    plant = Plant(sc)
    block = np.zeros((2_000_000, sc.n_thrusters))
    calls: dict[str, Callable[[], Any]] = {
        "simulate": lambda: simulate(long, log=False),
        "monte_carlo": lambda: monte_carlo(sc.replace(t_final=200.0),
                                           [Uniform("uncertainty", 0.5, 1.0)], n_runs=10_000,
                                           threads=os.cpu_count(), progress=False),
        "plant_step_n": lambda: plant.step_n(block),
    }
    out: dict[str, float] = {}
    for name, call in calls.items():
        got = [latency_of_ctrl_c(call) for _ in range(max(1, repeats))]
        out[name] = statistics.median(x for x in got if x is not None)
    return out


__all__ = ["bench_closed_loop", "bench_ctrl_c", "bench_memory", "bench_monte_carlo",
           "bench_open_loop", "bench_pipelines", "latency_of_ctrl_c"]
