"""Instructions per closed-loop control step, measured with callgrind (docs/performance.md).

For each pipeline, the whole process (interpreter start, import, scenario build, the run) is
run under ``valgrind --tool=callgrind`` twice: once simulating 5 s and once 65 s of
``ellipse-case2`` (log off, ``_core.simulate(json, False)``). The difference of the two
totals over the 6,000 extra control steps is the cost of one step, free of the start-up.

    PYTHONHASHSEED=0 python docs/perf_instructions.py                 # every pipeline
    PYTHONHASHSEED=0 python docs/perf_instructions.py paper robust    # some of them
    PYTHONHASHSEED=0 python docs/perf_instructions.py --stages paper  # + per-function costs

``--stages`` also runs ``callgrind_annotate`` on both outputs and prints the difference per
step of the exclusive cost per stage: per auv_core source file (inlined code keeps its own
file when the extension was built with line tables,
``CARGO_PROFILE_RELEASE_DEBUG=line-tables-only maturin develop --release``), the arithmetic of
nalgebra and core under the function it was inlined into, libm and the random number
generators apart. ``callgrind_annotate --inclusive=yes FILE`` on a kept output gives the
inclusive cost of the functions that were not inlined. Use the real
interpreter (not a pyenv shim: the shim's own start-up is measured otherwise). Outputs are kept
in ``--out`` (default ``/tmp/auvftc-callgrind``).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

SCENARIO = "ellipse-case2"
SHORT, LONG = 5.0, 65.0

#: pipeline name -> expression building the scenario from `sc` (the paper scenario)
PIPELINES = {
    "paper": "sc",
    "robust": "sc.robust()",
    "robust+odin": "sc.robust().with_sensors('odin')",
    "motion+odin": "sc.robust('motion').with_sensors('odin')",
    # the ODIN kit's filter without its model-error fit (docs/sensors.md)
    "robust+odin-nofit": "sc.robust().with_sensors(auvftc.Sensors.preset('odin').updated("
                         "navigation={'model_error_time': 0.0}))",
}

_CHILD = """
import auvftc
from auvftc import _core
sc = auvftc.paper_scenario({name!r})
s = ({expr}).replace(t_final={t_final!r})
summary = _core.simulate(s.to_json(), False)[0]
assert summary["status"]["status"] == "finished", summary["status"]
"""


def run_callgrind(pipeline: str, t_final: float, out: Path) -> Path:
    """Run one pipeline for `t_final` s under callgrind; return the output file."""
    out.mkdir(parents=True, exist_ok=True)
    f = out / f"{pipeline}-{int(t_final)}.cg"
    code = _CHILD.format(name=SCENARIO, expr=PIPELINES[pipeline], t_final=t_final)
    # one BLAS thread: numpy's idle worker threads would add their spinning to the count
    env = dict(os.environ, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1")
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={f}",
                    sys.executable, "-c", code], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return f


def total(f: Path) -> int:
    """Total instructions (Ir) of a callgrind output."""
    for line in f.read_text(errors="replace").splitlines():
        if line.startswith(("summary:", "totals:")):
            return int(line.split()[1])
    raise ValueError(f"no total in {f}")


SRC = Path(__file__).resolve().parent.parent / "crates" / "auv_core" / "src"
_LINE = re.compile(r"^\s*([\d,]+)\s+\([^)]*\)\s+(.*?)(?:\s+\[[^\]]*\])?$")


def _module_file(fn: str) -> str | None:
    """The auv_core source file of the innermost auv_core module named in `fn`."""
    m = re.search(r"auv_core::((?:\w+::)*\w+)", fn)
    if not m:
        return None
    parts = m.group(1).split("::")
    for n in range(len(parts), 0, -1):
        rel = "/".join(parts[:n])
        if (SRC / f"{rel}.rs").exists():
            return f"{rel}.rs"
        if (SRC / rel / "mod.rs").exists():
            return f"{rel}/mod.rs"
    return None


def stage_of(key: str) -> str:
    """The stage a "file:function" entry of callgrind_annotate belongs to: the auv_core source
    file its instructions come from (inlined code keeps its own file with line tables), else
    the auv_core module of the function it was inlined into (nalgebra and core arithmetic),
    else the library (libm, the random number generators)."""
    file, _, fn = key.partition(":")
    if "auv_core/src/" in file:
        return file.split("auv_core/src/", 1)[1]
    if "/math/" in file or "libm" in file or re.match(r"__\w+_fma$", fn):
        return "libm (sin, cos, exp, tanh)"
    if "rand_chacha" in file or "rand_distr" in file or "rand_core" in file:
        return "rng (rand_chacha, rand_distr)"
    mod = _module_file(fn)
    if mod:
        return mod
    if "nalgebra::" in fn:
        return "nalgebra, not inlined (products, LU)"
    if re.search(r"mem(cpy|move|set)", file + fn):
        return "libc memcpy, memset"
    if "auv_py" in file or "pyo3" in file:
        return "binding (auv_py, pyo3)"
    return "other (interpreter, libc)"


def self_costs(f: Path) -> dict[str, int]:
    """Exclusive Ir per stage (see stage_of) from callgrind_annotate."""
    txt = subprocess.run(["callgrind_annotate", "--threshold=100", "--auto=no", str(f)],
                         check=True, capture_output=True, text=True).stdout
    costs: dict[str, int] = {}
    started = False
    for line in txt.splitlines():
        if "file:function" in line:
            started = True
            continue
        if started and line.startswith("--") and costs:
            break
        m = _LINE.match(line) if started else None
        if m:
            stage = stage_of(m.group(2))
            costs[stage] = costs.get(stage, 0) + int(m.group(1).replace(",", ""))
    return costs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pipelines", nargs="*", help=f"some of {', '.join(PIPELINES)} (default all)")
    ap.add_argument("--stages", action="store_true", help="per-function costs per step")
    ap.add_argument("--out", type=Path, default=Path("/tmp/auvftc-callgrind"))
    a = ap.parse_args()
    unknown = [p for p in a.pipelines if p not in PIPELINES]
    if unknown:
        ap.error(f"unknown pipeline(s) {unknown}: choose from {list(PIPELINES)}")
    a.pipelines = a.pipelines or list(PIPELINES)
    steps = round((LONG - SHORT) / 0.01)
    print(f"{SCENARIO}, {LONG:g} s - {SHORT:g} s = {steps} steps, instructions per step")
    for p in a.pipelines:
        f_short = run_callgrind(p, SHORT, a.out)
        f_long = run_callgrind(p, LONG, a.out)
        per_step = (total(f_long) - total(f_short)) / steps
        print(f"{p:>14}: {per_step / 1000:7.2f} k", flush=True)
        if a.stages:
            c_short, c_long = self_costs(f_short), self_costs(f_long)
            diff = {k: (v - c_short.get(k, 0)) / steps for k, v in c_long.items()}
            for k, v in sorted(diff.items(), key=lambda kv: -kv[1]):
                if abs(v) >= 5.0:
                    print(f"{'':16}{v:7.0f}  {k}")


if __name__ == "__main__":
    main()
