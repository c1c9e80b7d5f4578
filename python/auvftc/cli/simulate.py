"""``auvftc simulate SCENARIO``: run one scenario and save its result."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any, Dict

from ..results import Result, simulate
from .output import check_out_dir, info, print_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="a scenario name (`auvftc scenarios` lists them, e.g. "
                                    "ellipse-case2) or a TOML/JSON file")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--t-final", type=float, default=None, help="override the horizon (s)")
    p.add_argument("--no-plot", action="store_true", help="do not write the figures")
    p.add_argument("--log-every", type=int, default=1, metavar="N",
                   help="keep one log row in N (default: 1, every step)")
    p.add_argument("--json", action="store_true",
                   help="print every summary metric as JSON on stdout (NaN as null); every "
                        "other line goes to stderr")


def _fmt(v: Any, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.4g}{unit}"


def human_summary(r: Result) -> str:
    """A few lines for a person: status; e = eta - eta_d (the tracking error) first, then
    z1 = eta - eta_R (the error to the reference model), per DOF and against the region;
    thrust."""
    m: Dict[str, Any] = r.metrics()
    sc = r.scenario
    lines = [f"{sc.name}: {r.status_info.get('message', r.status)} ({m['steps']} steps)"]
    dof = r.dof_names
    units = ["m"] * 3 + ["rad"] * 3 if len(dof) == 6 else ["rad"]
    after = f"after t_transient = {sc.t_transient:g} s"

    def per_dof(values: Any) -> str:
        return ", ".join(f"{d} {_fmt(v, ' ' + u)}" for d, v, u in zip(dof, values or [], units))

    def yes(key: str) -> str:
        return "yes" if m.get(key) else "no"

    if "max_abs_e_after" in m:
        lines.append(f"  max |e| (e = eta - eta_d) {after}: {per_dof(m['max_abs_e_after'])}")
        lines.append(f"  e in region at every step {after}: {yes('e_in_region_after')}")
    lines.append(f"  max |z1| (z1 = eta - eta_R) {after}: {per_dof(m.get('max_abs_z1_after'))}")
    lines.append(f"  z1 in region at every step {after}: {yes('in_region_after')}; stays in "
                 f"region from t = {_fmt(m.get('time_to_enter'), ' s')} (from the start)")
    if len(dof) == 6:
        lim = sc.attitude_limits
        cap = m.get("capsize_time")
        when = (f"capsized at t = {cap:.2f} s" if isinstance(cap, float) and math.isfinite(cap)
                else "upright throughout")
        lines.append(f"  attitude: max |roll| {math.degrees(m['max_abs_roll']):.1f}°, max |pitch| "
                     f"{math.degrees(m['max_abs_pitch']):.1f}° (range ±{lim.max_roll:g}° roll, "
                     f"±{lim.max_pitch:g}° pitch): {when}")
        ctrl = tuple(sc.thrusters.controlled_dofs)
        if ctrl == ("auto",):
            lines.append("  controlled DOFs: those the thrusters span (auto)")
        elif ctrl:
            from ..vehicles import DOF_NAMES

            passive = [d for d in DOF_NAMES if d not in ctrl]
            lines.append(f"  controlled DOFs: {', '.join(ctrl)}; passive (not judged against "
                         f"the region): {', '.join(passive) or 'none'}")
        given = m.get("given_up_time")
        if given is not None and any(math.isfinite(float(x)) for x in given):
            names = ", ".join(f"{d} at t = {float(x):.2f} s" for d, x in zip(dof, given)
                              if math.isfinite(float(x)))
            lines.append(f"  the working thrusters' rank fell to {m.get('min_rank')}: gave up "
                         f"{names}, kept the attitude")
        out_of_range = m.get("passive_exceeded_time")
        if out_of_range is not None and any(math.isfinite(float(x)) for x in out_of_range):
            names = ", ".join(f"{d} at t = {float(x):.2f} s" for d, x in zip(dof, out_of_range)
                              if math.isfinite(float(x)))
            lines.append(f"  passive DOF out of its range (thrusters.passive_range): {names}")
    lines.append(f"  max |u_applied| {_fmt(m.get('max_abs_u_applied'), ' N')}, energy "
                 f"{_fmt(m.get('energy_abs32'), ' N^1.5 s')}")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from ..named import scenario_from

    out = check_out_dir(args.out)  # before the run, not after it
    from ..results import _vehicle_thruster_names

    sc = scenario_from(args.scenario)
    if args.t_final is not None:
        sc = sc.replace(t_final=args.t_final)
    r = simulate(sc, log_every=args.log_every)
    r.thruster_names = _vehicle_thruster_names(args.scenario)  # the figures use them
    path = r.save(out / f"{sc.name}.npz")
    if args.json:
        print_json(r.metrics())
    else:
        sys.stdout.write(human_summary(r))
    info(f"saved {path}")
    if not args.no_plot:
        from ..plots import plot_result

        for f in plot_result(r, out=out, kinds="all"):
            info(f"saved {f}")
    return 0 if r.finished else 1
