"""The hand-made mutations of docs/mutation.md: each constant of allocation/,
estimation/, guidance/ and the fault profiles moved by +10 % and -10 %, and the six mutations of
the issue, applied one at a time to a copy of the repository and judged by the library's unit
tests (`cargo test -p auv_core --lib`).

Usage: python docs/mutate_by_hand.py [SUBSTRING ...] > outcomes.jsonl

Only mutations whose name contains one of the SUBSTRINGs are run (all without). The copy lives
in a temporary directory with its own target directory (the first build takes minutes, each
mutant then one incremental build, 20-60 s on two shared cores); the working tree is not
touched. One JSON line per mutant: its name, file, the tests that failed and whether it
compiled. The metric mutations of `sim.rs` are judged from Python
(`tests/test_metric_definitions.py` against an extension built from the mutated copy) and are
not in this list.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
A = "crates/auv_core/src/allocation/mod.rs"
W = "crates/auv_core/src/allocation/wls.rs"
E = "crates/auv_core/src/estimation/mod.rs"
MO = "crates/auv_core/src/estimation/motion.rs"
R = "crates/auv_core/src/guidance/reference.rs"
TR = "crates/auv_core/src/guidance/trajectory.rs"
F = "crates/auv_core/src/actuation/faults.rs"
TH = "crates/auv_core/src/actuation/thrusters.rs"


# Eq. 26 in `FaultProfile::k` (its tests repeat the formula, so the context is the code's)
RAMP = "s < 30.0 {\n                    0.29 / 30.0 * s + 0.01 * (PI / 5.0 * s).sin()"
PLATEAU = "0.29 + 0.01 * (PI / 10.0 * (s - 30.0))"


def eq26_ramp(slope: str, amp: str, div: str) -> str:
    return f"s < 30.0 {{\n                    {slope} / 30.0 * s + {amp} * (PI / {div} * s).sin()"


def const(f: str, name: str, v: str, up: str, dn: str, ty: str = "f64") -> list:
    return [[f"{name} +10%", f, f"const {name}: {ty} = {v};", f"const {name}: {ty} = {up};"],
            [f"{name} -10%", f, f"const {name}: {ty} = {v};", f"const {name}: {ty} = {dn};"]]


def default(f: str, name: str, v: str, up: str, dn: str, ty: str = "f64") -> list:
    o = f"fn {name}() -> {ty} {{\n    {v}\n}}"
    return [[f"{name} +10%", f, o, f"fn {name}() -> {ty} {{\n    {up}\n}}"],
            [f"{name} -10%", f, o, f"fn {name}() -> {ty} {{\n    {dn}\n}}"]]


def inline(name: str, f: str, old: str, up: str, dn: str) -> list:
    return [[f"{name} +10%", f, old, up], [f"{name} -10%", f, old, dn]]


MUTATIONS = [
    ["ISSUE attitude priority 10 -> 1", A, "const ATTITUDE_PRIORITY: f64 = 10.0;",
     "const ATTITUDE_PRIORITY: f64 = 1.0;"],
    ["ISSUE degraded 1e-6 -> 1e-4", A, "unattainable[i].abs() > 1e-6 * self.capacity[i]",
     "unattainable[i].abs() > 1e-4 * self.capacity[i]"],
    ["ISSUE isolation share 0.5 -> 0.55", MO, "const ISOLATE_SHARE: f64 = 0.5;",
     "const ISOLATE_SHARE: f64 = 0.55;"],
    ["ISSUE eta_ddot_d feedforward dropped", R,
     "(d.eta_ddot[i] + 2.0 * xi * wn * (vs - v[i]))", "(2.0 * xi * wn * (vs - v[i]))"],
    ["ISSUE stuck clamp u_min -> -u_max", F, "value.clamp(limits.u_min[i], limits.u_max[i])",
     "value.clamp(-limits.u_max[i], limits.u_max[i])"],
    # allocation
    *const(A, "ATTITUDE_PRIORITY", "10.0", "11.0", "9.0"),
    *inline("degraded 1e-6", A, "> 1e-6 * self.capacity[i]", "> 1.1e-6 * self.capacity[i]",
            "> 0.9e-6 * self.capacity[i]"),
    *const(A, "LOST_EFFECTIVENESS", "0.2", "0.22", "0.18"),
    *const(A, "RANK_RIDGE", "1e-7", "1.1e-7", "0.9e-7"),
    *const(A, "PROBE_F0", "0.25", "0.275", "0.225"),
    *const(A, "PROBE_DF", "0.05", "0.055", "0.045"),
    *const(A, "PROBE_LOAD_WINDOW", "2.0", "2.2", "1.8"),
    *default(A, "default_regularization", "1e-9", "1.1e-9", "0.9e-9"),
    *default(A, "default_max_iterations", "100", "110", "90", "usize"),
    *inline("refresh tolerance 1e-3", A, "(eff - self.built_for).abs().max() <= 1e-3",
            "(eff - self.built_for).abs().max() <= 1.1e-3",
            "(eff - self.built_for).abs().max() <= 0.9e-3"),
    *const(W, "LOST_PENALTY", "1e6", "1.1e6", "0.9e6"),
    # thruster-feedback estimation and the shared thresholds
    *const(E, "LOST", "0.2", "0.22", "0.18"),
    *const(E, "STUCK_FRACTION", "0.1", "0.11", "0.09"),
    *const(E, "IDLE_FRACTION", "0.05", "0.055", "0.045"),
    *const(E, "FEEDBACK_PRIOR", "2e-3", "2.2e-3", "1.8e-3"),
    *const(E, "FEEDBACK_BAND", "0.02", "0.022", "0.018"),
    *const(E, "FEEDBACK_STEP", "0.1", "0.11", "0.09"),
    ["FEEDBACK_STEP_SAMPLES 1 -> 2", E, "const FEEDBACK_STEP_SAMPLES: u32 = 1;",
     "const FEEDBACK_STEP_SAMPLES: u32 = 2;"],
    *const(E, "TREND_RATE", "0.03", "0.033", "0.027"),
    *const(E, "TREND_PRIOR_STD", "0.1", "0.11", "0.09"),
    *const(E, "TREND_SIGNIFICANCE", "3.0", "3.3", "2.7"),
    *const(MO, "NAV_SMOOTHING_PERIODS", "2.0", "2.2", "1.8"),
    *default(E, "default_noise", "1.0", "1.1", "0.9"),
    *default(E, "default_delay", "0.05", "0.055", "0.045"),
    *default(E, "default_feedback_window", "0.2", "0.22", "0.18"),
    *default(E, "default_motion_window", "1.0", "1.1", "0.9"),
    *default(E, "default_bias_window", "20.0", "22.0", "18.0"),
    *default(E, "default_excitation", "0.1", "0.11", "0.09"),
    # guidance
    *const(R, "VELOCITY_SHARE", "0.1", "0.11", "0.09"),
    *const(R, "ACCELERATION_SHARE", "0.025", "0.0275", "0.0225"),
    *const(R, "TURN_RATE", "0.6", "0.66", "0.54"),
    *const(R, "BRAKING_SHARE", "0.5", "0.55", "0.45"),
    *const(TR, "DERIV_STEP", "1e-3", "1.1e-3", "0.9e-3"),
    *const(R, "PATH_MARGIN", "0.25", "0.275", "0.225"),
    ["PATH_MARGIN_AFTER_FAULT 0 -> 0.025", R, "const PATH_MARGIN_AFTER_FAULT: f64 = 0.0;",
     "const PATH_MARGIN_AFTER_FAULT: f64 = 0.025;"],
    # under-actuated vehicles
    *const(TH, "SPAN_TOLERANCE", "1e-3", "1.1e-3", "0.9e-3"),
    *const(TH, "DRAG_SHARE", "0.5", "0.55", "0.45"),
    # motion estimation: the decision thresholds ...
    *const(MO, "ISOLATE_SHARE", "0.5", "0.55", "0.45"),
    *const(MO, "DEEPEN_SHARE", "0.3", "0.33", "0.27"),
    *const(MO, "CLEAR_SHARE", "0.3", "0.33", "0.27"),
    *const(MO, "CLEAR_MARGIN", "8.0", "8.8", "7.2"),
    *const(MO, "ISOLATE_MARGIN", "2.5", "2.75", "2.25"),
    *const(MO, "ISOLATE_LOSS", "0.5", "0.55", "0.45"),
    *const(MO, "HOLD_SHARE", "0.3", "0.33", "0.27"),
    *const(MO, "HOLD_LOSS", "0.3", "0.33", "0.27"),
    *const(MO, "MAX_HOLD", "3.0", "3.3", "2.7"),
    *const(MO, "FAST_RATIO", "25.0", "27.5", "22.5"),
    *const(MO, "FAST_COS2", "0.9", "0.99", "0.81"),
    *const(MO, "FAST_OTHER_COS2", "0.5", "0.55", "0.45"),
    # ... and its times, memories, ridges and limits
    *const(MO, "DEEPEN_DELAY", "0.5", "0.55", "0.45"),
    *const(MO, "PERSIST", "0.1", "0.11", "0.09"),
    *const(MO, "REFRACTORY", "5.0", "5.5", "4.5"),
    *const(MO, "STUCK_PREFERENCE", "0.9", "0.99", "0.81"),
    *const(MO, "WARMUP", "3.0", "3.3", "2.7"),
    *const(MO, "FAST_PERSIST", "0.05", "0.055", "0.045"),
    *const(MO, "FAST_MEMORY", "10.0", "11.0", "9.0"),
    *const(MO, "FIT_MEMORY", "1000.0", "1100.0", "900.0"),
    *const(MO, "MAX_CURRENT", "3.0", "3.3", "2.7"),
    *const(MO, "RIDGE_V", "1e-2", "1.1e-2", "0.9e-2"),
    *const(MO, "RIDGE", "1e-4", "1.1e-4", "0.9e-4"),
    *inline("motion lost k > 0.8", MO, "let lost = k > 0.8 ||", "let lost = k > 0.88 ||",
            "let lost = k > 0.72 ||"),
    # fault profiles
    *default(F, "default_onset", "20.0", "22.0", "18.0"),
    *default(F, "default_eq27_final", "0.5", "0.55", "0.45"),
    *default(F, "default_eq27_tau", "10.0", "11.0", "9.0"),
    *default(F, "default_constant_k", "0.5", "0.55", "0.45"),
    *default(F, "default_period", "10.0", "11.0", "9.0"),
    *default(F, "default_duty", "0.5", "0.55", "0.45"),
    *inline("Eq26 ramp 0.29/30", F, RAMP, eq26_ramp("0.319", "0.01", "5.0"),
            eq26_ramp("0.261", "0.01", "5.0")),
    *inline("Eq26 ramp sine 0.01", F, RAMP, eq26_ramp("0.29", "0.011", "5.0"),
            eq26_ramp("0.29", "0.009", "5.0")),
    ["Eq26 ramp sine pi/5 +10%", F, RAMP, eq26_ramp("0.29", "0.01", "4.5")],
    *inline("Eq26 ramp end 30", F, "} else if s < 30.0 {", "} else if s < 33.0 {",
            "} else if s < 27.0 {"),
    ["Eq26 plateau 0.29 +10%", F, PLATEAU, "0.319 + 0.01 * (PI / 10.0 * (s - 30.0))"],
    ["Eq26 plateau sine 0.01 -10%", F, PLATEAU, "0.29 + 0.009 * (PI / 10.0 * (s - 30.0))"],
    ["Eq26 plateau sine pi/10 +10%", F, PLATEAU, "0.29 + 0.01 * (PI / 9.0 * (s - 30.0))"],
]


def main(argv: list[str]) -> int:
    chosen = [m for m in MUTATIONS if not argv or any(a in m[0] for a in argv)]
    with tempfile.TemporaryDirectory(prefix="mutate-") as tmp:
        src = Path(tmp) / "src"
        shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns("target", ".git", "*.so"))
        env = dict(os.environ, CARGO_TARGET_DIR=str(Path(tmp) / "target"),
                   CARGO_PROFILE_TEST_OPT_LEVEL="1", CARGO_PROFILE_TEST_DEBUG="false")
        for name, f, old, new in chosen:
            path = src / f
            orig = path.read_text(encoding="utf-8")
            if orig.count(old) != 1:
                print(json.dumps({"name": name, "error": f"{orig.count(old)} matches"}), flush=True)
                continue
            path.write_text(orig.replace(old, new), encoding="utf-8")
            try:
                p = subprocess.run(["cargo", "test", "-q", "-p", "auv_core", "--lib"], cwd=src,
                                   env=env, capture_output=True, text=True)
            finally:
                path.write_text(orig, encoding="utf-8")
            txt = p.stdout + p.stderr
            failed = sorted(set(re.findall(r"^test (\S+) \.\.\. FAILED", txt, re.M))
                            | set(re.findall(r"^    (\S+)$", txt, re.M)))
            print(json.dumps({"name": name, "file": f, "compiled": "could not compile" not in txt,
                              "failed": failed}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
