"""report.md and the printed tables: the prose and tables stated from the entries."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .entries import DOF6, stall_bound
from .plan import (
    COMPARISON_CURRENT_ONSET,
    COMPARISONS,
    DIAGNOSTICS,
    PRECISE_BASELINE,
    PRECISE_PARTNER,
    TABLE1,
    TABLE2,
    TABLE_RUNS,
)

#: Factor beyond which ours and the paper's value are marked "*" (either way).
RATIO_MARK = 2.0


def _g(x: Any, digits: int = 3) -> str:
    """A compact number (3 significant digits), '—' for a missing value."""
    if x is None:
        return "—"
    x = float(x)
    if not math.isfinite(x):
        return "—"
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def _pct(a: Any, b: Any) -> str:
    if a is None or b in (None, 0):
        return "—"
    return f"{100.0 * float(a) / float(b):.1f} %"


def _mark(ours: Any, paper: Any) -> str:
    if ours is None or not paper:
        return ""
    r = float(ours) / float(paper)
    return "*" if (r > RATIO_MARK or r < 1.0 / RATIO_MARK) else ""


def _region_text(region: Sequence[Any] | None) -> str:
    if not region:
        return "—"
    vals = [_g(x, 2) for x in region]
    if len(vals) == 6 and len(set(vals[:3])) == 1 and len(set(vals[3:])) == 1:
        return f"{vals[0]}/{vals[3]}"
    return "/".join(vals)


def _table_entries(entries: Sequence[dict[str, Any]],
                   table: Sequence[str]) -> list[dict[str, Any]]:
    by_base: list[dict[str, Any]] = []
    for base in table:
        by_base.extend(e for e in entries
                       if e["base"] == base and e["role"] in ("paper", "literal"))
    return by_base


def _variant(e: dict[str, Any]) -> str:
    fc = e.get("fault_compensation")
    if e["role"] == "literal":
        return "literal"
    return {"applied_bound": "fix", "literal": "literal", "off": "no u2"}.get(fc, str(fc))


def tables_text(entries: Sequence[dict[str, Any]]) -> str:
    """Tables 1-2 as plain text: max |z1| after 10 s, ours / paper per DOF (* factor > 2)."""
    lines: list[str] = []
    for title, table in (("Table 1. Ellipse", TABLE1), ("Table 2. Figure of eight", TABLE2)):
        rows = _table_entries(entries, table)
        if not rows:
            continue
        lines.append(f"{title}: max |z1| after 10 s, ours / paper "
                     f"(* = differ by more than x{RATIO_MARK:g}); m and rad")
        head = f"{'run':<28}{'variant':<9}{'status':<10}{'in':<5}{'region':<10}" + "".join(
            f"{d:<21}" for d in DOF6)
        lines.append(head)
        lines.append("-" * len(head))
        for e in rows:
            paper = e["paper_max_abs_z1"] or [None] * 6
            cells = []
            for o, p in zip(e["max_abs_z1_after_10s"], paper):
                cells.append(f"{_g(o) + ' / ' + _g(p) + _mark(o, p):<21}")
            status = e["status"] if e["status"] != "diverged" else \
                f"div@{_g(e.get('stopped_at'), 3)}s"
            lines.append(f"{e['name']:<28}{_variant(e):<9}{status:<10}"
                         f"{'yes' if e['in_region_after_10s'] else 'NO':<5}"
                         f"{_region_text(e['region']):<10}" + "".join(cells))
        lines.append("")
    return "\n".join(lines)


def _md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A markdown table; "|" inside a cell is escaped."""
    def cell(c: Any) -> str:
        return str(c).replace("|", "\\|")

    out = ["| " + " | ".join(cell(h) for h in header) + " |",
           "|" + "|".join(" --- " for _ in header) + "|"]
    out.extend("| " + " | ".join(cell(c) for c in row) + " |" for row in rows)
    return "\n".join(out)


# ----------------------------------------------------------------------------------------------
# report sections


def _by_name(entries: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    return {e["name"]: e for e in entries}


def _md_tables(entries: Sequence[dict[str, Any]]) -> str:
    parts: list[str] = []
    for title, table in (("Table 1 — ellipse", TABLE1), ("Table 2 — figure of eight", TABLE2)):
        rows = _table_entries(entries, table)
        if not rows:
            continue
        md_rows = []
        for e in rows:
            paper = e["paper_max_abs_z1"] or [None] * 6
            star = " \\*"
            cells = [f"{_g(o)} / {_g(p)}{star if _mark(o, p) else ''}"
                     for o, p in zip(e["max_abs_z1_after_10s"], paper)]
            md_rows.append([f"`{e['name']}`", _variant(e), _short_status(e),
                            "yes" if e["in_region_after_10s"] else "**no**",
                            _region_text(e["region"])] + cells)
        parts.append(f"### {title}\n\n" + _md_table(
            ["run", "variant", "status", "in region after 10 s", "region ε1"] + list(DOF6),
            md_rows))
    return "\n\n".join(parts)


def _short_status(e: dict[str, Any]) -> str:
    if e["status"] == "diverged":
        return f"diverged at {_g(e.get('stopped_at'))} s"
    return str(e["status"])


def _table_claim(entries: Sequence[dict[str, Any]]) -> tuple[bool, list[str]]:
    """Every proposed-controller (as defined) run of Tables 1-2 finished in its region?"""
    bad = []
    for e in entries:
        if e["role"] == "paper" and e["base"] in TABLE_RUNS and (
                e["status"] != "finished" or not e["in_region_after_10s"]):
            bad.append(f"`{e['name']}` ({_short_status(e)}, in region after 10 s: "
                           f"{'yes' if e['in_region_after_10s'] else 'no'})")
    return (not bad), bad


def _range(vals: Sequence[Any]) -> str:
    v = [float(x) for x in vals if x is not None]
    if not v:
        return "—"
    return _g(min(v)) if min(v) == max(v) else f"{_g(min(v))}–{_g(max(v))}"


def _both_errors(entries: Sequence[dict[str, Any]]) -> str:
    """The table of max |z1| and max |e| after 10 s for every 6-DOF paper run."""
    rows: list[list[str]] = []
    for e in entries:
        if e["role"] != "paper" or len(e["max_abs_z1_after_10s"]) != 6:
            continue
        ee = e.get("max_abs_e_after_10s", [None] * 6)
        rows.append([f"`{e['name']}`", "z1"] + [_g(v) for v in e["max_abs_z1_after_10s"]]
                    + ["yes" if e["in_region_after_10s"] else "no"])
        rows.append(["", "e"] + [_g(v) for v in ee]
                    + ["yes" if e.get("e_in_region_after_10s") else "no"])
    return _md_table(["run", "error"] + list(DOF6) + ["in region"], rows)


def _position_text(entries: Sequence[dict[str, Any]]) -> str:
    """Which position DOFs agree with the paper within RATIO_MARK, and which do not."""
    agree, differ = [], []
    for e in entries:
        if e["role"] != "paper" or e["base"] not in TABLE_RUNS or not e["paper_max_abs_z1"]:
            continue
        for i in range(3):
            o, p = e["max_abs_z1_after_10s"][i], e["paper_max_abs_z1"][i]
            (differ if _mark(o, p) else agree).append((e["name"], DOF6[i], o, p))
    if not differ:
        return "; every x, y, z maximum is within a factor of 2 of the paper's"
    dofs = sorted({d for _, d, _, _ in differ}, key=DOF6.index)
    ok = sorted({d for _, d, _, _ in agree} - set(dofs), key=DOF6.index)
    smaller = all(o is not None and o < p for _, _, o, p in differ)
    runs = list(dict.fromkeys(n for n, *_ in differ))
    text = "; "
    if ok:
        verb = "agrees" if len(ok) == 1 else "agree"
        text += f"{', '.join(ok)} {verb} with the paper's within a factor of 2 in every run; "
    verb = "differs" if len(dofs) == 1 else "differ"
    text += f"{', '.join(dofs)} {verb} in " + ", ".join(f"`{n}`" for n in runs)
    if smaller:
        text += (", where ours is smaller: an error that rests nearer the centre of the region "
                 "(see the literal column for the same run with Eq. 19c/20d)")
    return text


def _differences(entries: Sequence[dict[str, Any]]) -> str:
    """Where ours and the paper's differ by more than RATIO_MARK, with the evidence."""
    by = _by_name(entries)
    rows = []
    flagged_dofs: dict[str, list[float]] = {}
    for e in entries:
        if e["role"] != "paper" or e["base"] not in TABLE_RUNS or not e["paper_max_abs_z1"]:
            continue
        z2in = e.get("z2_inside_eps2_fraction_after_10s") or [None] * 6
        stall = e.get("stall_bound") or [None] * 6
        lit = by.get(e["name"] + "-literal")
        lit_v = lit["max_abs_z1_after_10s"] if lit is not None else [None] * 6
        for i, (o, p) in enumerate(zip(e["max_abs_z1_after_10s"], e["paper_max_abs_z1"])):
            if not _mark(o, p):
                continue
            ratio = float(o) / float(p)
            flagged_dofs.setdefault(DOF6[i], []).append(ratio)
            rows.append([f"`{e['name']}`", DOF6[i], _g(o), _g(p), f"{ratio:.3g}",
                         _pct(o, e["region"][i]), _pct(z2in[i], 1.0), _g(stall[i]),
                         ("not run" if lit is None else _g(lit_v[i])
                          if lit["status"] == "finished" else _short_status(lit))])
    if not rows:
        return "Every value of our Tables 1–2 is within a factor of 2 of the paper's."
    text = [
        "Rows of Tables 1–2 (proposed controller, as defined) where ours and the paper's "
        f"differ by more than a factor of {RATIO_MARK:g}. *ours/ε1*: how much of the region "
        "the error uses; *z2 in ε2*: share of the steps after 10 s with |z2| ≤ ε2 in that DOF "
        "(there P₁,ε2(z2) = 0: no z2 feedback, and ρ̂0..ρ̂2 do not adapt); *rest bound*: the "
        "|z1| below which α's pull (ε2 + σ)·|sgn_ε1(z1)| (Eq. 13, 15) is smaller than ε2, so "
        "that z1 can rest there while z2 stays in its region (indicative); *literal*: the "
        "same run with Eq. 19c/20d as printed.",
        "",
        _md_table(["run", "DOF", "ours", "paper", "ours/paper", "ours/ε1", "z2 in ε2",
                   "rest bound", "literal"], rows),
        "",
        "Flagged: " + ", ".join(f"{d} ({len(v)} runs, ×{min(v):.2g}–{max(v):.2g})"
                                for d, v in flagged_dofs.items()) + ".",
        "",
    ]
    inside = all(r[5] != "—" and float(r[5].split()[0]) <= 100.0 for r in rows)
    why: list[str] = []
    # positions: ours and the paper's against the rest bound, per region size
    pos_lines = []
    for big in (True, False):
        runs = [e for e in entries if e["role"] == "paper" and e["base"] in TABLE_RUNS
                and e["region"] and (e["region"][0] >= 0.2) == big]
        if not runs:
            continue
        ours = [v for e in runs for v in e["max_abs_z1_after_10s"][:3]]
        paper = [v for e in runs for v in (e["paper_max_abs_z1"] or [])[:3]]
        bound = [(e.get("stall_bound") or [None])[0] for e in runs]
        pos_lines.append(f"ε1 = {_g(runs[0]['region'][0])} m: ours {_range(ours)} m, the "
                         f"paper's {_range(paper)} m, rest bound {_range(bound)} m")
    why.append(
        "**Why.** " + ("Every flagged value is inside its region" if inside else
                       "Not every flagged value is inside its region (see the table)") +
        ": these are differences in *where the error rests inside the region*, which a region "
        "controller leaves to the plant and the disturbances. Inside the region the law is "
        "nearly passive by design: P_{n,ε1}(z1) = 0, α keeps only the bounded pull "
        "−(ε2 + σ)·sgn_ε1(z1), and while |z2| < ε2 there is no z2 feedback and no adaptation "
        "of ρ̂0..ρ̂2. The position maxima are of the order of the rest bound in our runs and "
        "in the paper's alike (" + "; ".join(pos_lines) + ")" + _position_text(entries)
        + ".")
    why.append(
        "The angles are where the plants differ. The paper takes ODIN's parameters from "
        "Podder and Sarkar (2001), which we do not have; we use the ODIN-like sphere of "
        "docs/model.md, whose centre of gravity is 0.05 m below the origin: its restoring "
        "moment (W·z_g ≈ 61 N·m/rad, of which the 70 % nominal model cancels 70 %) and the "
        "rigid-body coupling m·z_g between surge/sway acceleration and roll/pitch act on every "
        "turn of the trajectory and in the current, and the thruster-1 fault of cases 2–3 "
        "adds a yaw moment (thrusters 1–4 make the yaw moment). The paper's ≤ 0.005 rad "
        "(1.5e-6 rad in yaw for case 1) is consistent with a vehicle whose angles are hardly "
        "disturbed and a law that keeps removing the angle errors inside the region, as the "
        "literal u2 does below.")
    diag = {k: by.get(f"diag-{PRECISE_PARTNER}-{k}") for k in DIAGNOSTICS}
    case1 = by.get(PRECISE_PARTNER)
    ang = slice(3, 6)

    def angles(e: dict[str, Any] | None) -> str:
        if e is None or e["status"] != "finished":
            return "not run" if e is None else _short_status(e)
        return ", ".join(f"{d} {_g(v)}" for d, v in
                         zip(DOF6[ang], e["max_abs_z1_after_10s"][ang]))

    def amax(e: dict[str, Any] | None) -> float | None:
        if e is None or e["status"] != "finished":
            return None
        return max(float(v or 0.0) for v in e["max_abs_z1_after_10s"][ang])

    if case1 is not None:
        lit1 = by.get(PRECISE_PARTNER + "-literal")
        why.append(
            f"The diagnostic runs of `{PRECISE_PARTNER}` (not in the paper; same seed) show "
            "what sets our angle errors. Max |z1| after 10 s (rad) — as defined: "
            f"{angles(case1)}; literal: {angles(lit1)}; without current: "
            f"{angles(diag['calm'])}; r_g = 0: {angles(diag['rg0'])}; r_g = 0 without u2 "
            f"(`off`): {angles(diag['rg0-off'])}; r_g = 0, literal: "
            f"{angles(diag['rg0-literal'])}; region shrunk to 0.1 ε1: "
            f"{angles(diag['eps1x0.1'])}. The rest bound for ε1 = 0.15 rad is "
            f"{_g(stall_bound(0.15, 0.25, 0.1))} rad.")
        a_fix, a_off, a_lit = amax(diag["rg0"]), amax(diag["rg0-off"]), \
            amax(diag["rg0-literal"])
        if a_lit is not None and a_fix is not None and a_lit < 0.1 * a_fix and \
                case1.get("fault_compensation") == "applied_bound":
            off_txt = (f" and the law without u2 ({_g(a_off)} rad)" if a_off is not None
                       else "")
            why.append(
                "With the centre of gravity at the origin the literal law drives the angle "
                f"errors to zero ({_g(a_lit)} rad), while the fix ({_g(a_fix)} rad){off_txt} "
                "leave them where the transient from the initial π/18, π/18, π/9 put them, "
                "near the rest bound: the literal u2 (Eq. 19c) multiplies sgn_ε2(z2), which "
                "is not zero inside ε2 (slope π²/(4ε2) at 0), so it is an extra feedback "
                "inside the region; the fix's direction ψ(z2) is zero inside ε2 and adds "
                "none. With r_g = 0.05 m the CG offset keeps disturbing roll and pitch in "
                "either variant. The literal form is also the one that can diverge (next "
                "section; docs/divergence.md traces it to u2 and Eq. 20d).")
    why.append(
        "Shrinking the region shrinks these errors with it (last diagnostic): they are the "
        "freedom the region gives the controller, not a failure to hold it.")
    return "\n".join(text) + "\n" + "\n\n".join(why)


def _comparison(entries: Sequence[dict[str, Any]]) -> tuple[str, list[str]]:
    """§5.1.3 stated from the runs; returns (markdown, plain lines for stdout)."""
    by = _by_name(entries)
    md: list[str] = []
    plain: list[str] = []
    rows = []
    verdict: dict[tuple[str, str, str], bool | None] = {}
    detail: dict[tuple[str, str, str], str] = {}
    for traj, fig in COMPARISONS:
        for ctrl, label in (("ours", "proposed (ours)"), ("rpf", "region potential (RPF)")):
            for calm in (True, False):
                name = f"compare-{traj}-{ctrl}" + ("-calm" if calm else "")
                e = by.get(name)
                cond = "no current" if calm else f"current from {COMPARISON_CURRENT_ONSET:g} s"
                if e is None:
                    verdict[(traj, ctrl, "calm" if calm else "current")] = None
                    continue
                held = e["status"] == "finished" and e["in_region_after_10s"]
                verdict[(traj, ctrl, "calm" if calm else "current")] = held
                worst_i, worst = None, -1.0
                for i, (v, eps) in enumerate(zip(e["max_abs_z1_after_10s"], e["region"])):
                    if v is not None and eps and v / eps > worst:
                        worst_i, worst = i, v / eps
                worst_txt = (f"{DOF6[worst_i]} {_g(e['max_abs_z1_after_10s'][worst_i])} "
                             f"({100 * worst:.0f} % of ε1)" if worst_i is not None else "—")
                outside = e.get("in_region_fraction_after_10s")
                if worst_i is not None:
                    detail[(traj, ctrl, "calm" if calm else "current")] = (
                        f"max {DOF6[worst_i]} {100 * worst:.0f} % of ε1" +
                        ("" if outside is None or held else
                         f", outside {100 * (1 - outside):.1f} % of the time after 10 s"))
                rows.append([f"{traj} ({fig})", label, cond, _short_status(e),
                             "yes" if held else "**no**", worst_txt,
                             "—" if outside is None else f"{100 * (1 - outside):.1f} %",
                             e.get("paper_claim") or "—"])
    if not rows:
        return "No comparison run was selected.", []
    md.append(_md_table(["trajectory", "controller", "condition", "status",
                         "holds the region after 10 s", "worst DOF (max |z1| after 10 s)",
                         "time outside after 10 s", "paper"], rows))
    md.append("")
    for traj, fig in COMPARISONS:
        v = {k[1:]: val for k, val in verdict.items() if k[0] == traj}
        if all(x is None for x in v.values()):
            continue

        def said(key: tuple[str, str], traj: str = traj,
                 v: dict[tuple[str, ...], bool | None] = v) -> str:
            x = v[key]
            if x is None:
                return "not run"
            d = detail.get((traj, *key))
            return ("holds the region" if x else "leaves the region") + (f" ({d})" if d else "")

        line = (f"{traj} ({fig}): ours {said(('ours', 'calm'))} without current and "
                f"{said(('ours', 'current'))} with current; the RPF controller "
                f"{said(('rpf', 'calm'))} without current and "
                f"{said(('rpf', 'current'))} with current.")
        paper_pattern = {("ours", "calm"): True, ("ours", "current"): True,
                         ("rpf", "calm"): True, ("rpf", "current"): False}
        diffs = [k for k, x in v.items() if x is not None and x != paper_pattern[k]]
        names = {"ours": "ours", "rpf": "the RPF controller"}
        conds = {"calm": "without current", "current": "with current"}
        if any(x is None for x in v.values()):
            line += " (Not all four runs were selected; no verdict against the paper.)"
        elif not diffs:
            line += " This is the paper's finding."
        else:
            line += " The paper found that only the RPF controller leaves the region, and " \
                    "only under current; not reproduced for " + ", ".join(
                        f"{names[c]} {conds[w]} (paper: "
                        f"{'holds' if paper_pattern[(c, w)] else 'leaves'}, ours: "
                        f"{'holds' if v[(c, w)] else 'leaves'})" for c, w in diffs) + "."
        md.append(f"- {line}")
        plain.append(line)
    md.append("")
    md.append(
        "Both controllers run with the paper's gains (RPF: K_p = 500·diag(5,5,5,3,3,3), "
        "K_v = diag(500,500,500,30,30,30), L_d = 20·I₁₃; the paper does not give the potential's "
        "power N = 2 nor a = 10⁻³ in η̇_r = η̇_d − a·ΔΞ, which are ours), from "
        "η0 = [0.04, 0.04, −0.04, π/360, π/360, π/180], without faults; neither is tuned. "
        "The RPF's z1 is η − η_d (it has no reference model), ours η − η_R. "
        "How the RPF behaves is visible in `figures/compare-*-calm.png`: its potential is "
        "flat inside the region and its gradient 2k_p Δη (Δη² − ε²) starts from zero at the "
        "boundary, so the error drifts to the boundary under the 30 % model error and rides "
        "on it, pushed back only once it is outside; a steady push (the current) holds it "
        "outside. Ours keeps a pull −(ε2 + σ)·sgn_ε1(z1) towards the centre inside the region "
        "and an adaptive bound on the lumped uncertainty, and its errors stay well inside. "
        "Both leave the yaw error at its initial π/180 (inside the region nothing asks to "
        "remove it).")
    return "\n".join(md), plain


def _literal_vs_fix(entries: Sequence[dict[str, Any]]) -> str:
    by = _by_name(entries)
    rows = []
    for base in TABLE_RUNS:
        fix = by.get(base)
        lit = by.get(base + "-literal")
        if fix is None:
            continue
        if lit is None and fix.get("fault_compensation") == "literal":
            lit, fix = fix, None
        def cells(e: dict[str, Any] | None) -> list[str]:
            if e is None:
                return ["not run", "—", "—"]
            q = e.get("stopped_quantity") or "—"
            return [_short_status(e), q if e["status"] == "diverged" else "—",
                    "yes" if e["in_region_after_10s"] else "no"]
        rows.append([f"`{base}`"] + cells(fix) + cells(lit))
    if not rows:
        return "No run of Tables 1–2 was selected."
    n_div = sum(1 for base in TABLE_RUNS if (by.get(base + "-literal") or {}).get("status")
                == "diverged")
    return (
        "The fault-compensation term u2 (Eq. 19c) and its adaptive law (Eq. 20d) as printed "
        "scale ρ̂3 by the norm of the whole 6-D wrench (newtons and newton-metres mixed) and "
        "can diverge (docs/divergence.md); the default is the documented fix `applied_bound` "
        "(`Backstepping.fault_compensation`). Both are run; a diverged run stops with the time "
        "and the quantity that left its range.\n\n"
        + _md_table(["run", "fix: status", "fix: quantity", "fix: in region",
                     "literal: status", "literal: quantity", "literal: in region"], rows)
        + f"\n\n{n_div} of the literal runs diverged.")


def _energy(entries: Sequence[dict[str, Any]]) -> tuple[str, list[str]]:
    by = _by_name(entries)
    rows = []
    for e in entries:
        note = "" if e["status"] == "finished" else f" (stopped at {_g(e.get('t_end'))} s)"
        rows.append([f"`{e['name']}`", e.get("controller") or "—",
                     _short_status(e) + note, _g(e["energy_abs32"], 4), _g(e["energy_sq"], 4),
                     _g(e.get("max_abs_u_applied"))])
    md = [
        ("Thrust energy of the applied thrust over each run: E₃/₂ = ∫Σ|u_i|^{3/2} dt "
        "(N^{3/2}·s; proportional to propeller power in the bollard regime) and "
        "E₂ = ∫Σu_i² dt (N²·s). The paper claims that region tracking saves energy but does "
        "not measure it. A run that stopped early integrates only up to where it stopped."),
        "",
        _md_table(["run", "controller", "status", "E₃/₂ (N^1.5 s)", "E₂ (N² s)",
                   "max |u_applied| (N)"], rows),
        "",
    ]
    plain: list[str] = []
    savings: list[float] = []
    ours = by.get(PRECISE_PARTNER)

    def rms_pos(e: dict[str, Any]) -> str:
        v = e.get("rms_z1_after_10s") or []
        if len(v) < 3 or any(x is None for x in v[:3]):
            return "—"
        return f"{math.sqrt(sum(x * x for x in v[:3])):.3g} m"

    for other_name, what in ((PRECISE_BASELINE, ("the precise-tracking baseline (computed "
                              "torque with PD on the reference model, ω_c = 1.5 rad/s)")),
                             (f"diag-{PRECISE_PARTNER}-eps1x0.1", ("the same backstepping "
                              "controller with its region shrunk to 0.1 ε1"))):
        other = by.get(other_name)
        if ours is None or other is None or ours["energy_abs32"] is None \
                or other["energy_abs32"] is None:
            continue
        stopped = [e for e in (ours, other) if e["status"] != "finished"]
        if stopped:
            line = (f"Energy of `{PRECISE_PARTNER}` against {what} (`{other_name}`): not "
                    "comparable, " + "; ".join(f"`{e['name']}` {_short_status(e)}"
                                               for e in stopped) + ".")
            md.append(f"- {line}")
            plain.append(line)
            continue
        s32 = 100.0 * (other["energy_abs32"] - ours["energy_abs32"]) / other["energy_abs32"]
        s2 = 100.0 * (other["energy_sq"] - ours["energy_sq"]) / other["energy_sq"]
        savings.append(s32)
        line = (f"Energy saved by region tracking (`{PRECISE_PARTNER}`) against {what} "
                f"(`{other_name}`): {s32:.1f} % of E3/2, {s2:.1f} % of E2. RMS position "
                f"error after 10 s: ours {rms_pos(ours)}, the other {rms_pos(other)}; "
                f"max |z1| after 10 s: ours "
                f"{', '.join(_g(x) for x in ours['max_abs_z1_after_10s'])}, the other "
                f"{', '.join(_g(x) for x in other['max_abs_z1_after_10s'])} "
                f"(in the paper's region after 10 s: "
                f"{'yes' if other['in_region_after_10s'] else 'no'}).")
        md.append(f"- {line}")
        plain.append(line)
    calm = by.get(f"diag-{PRECISE_PARTNER}-calm")
    if savings:
        md.append("")
        small = all(abs(x) < 5.0 for x in savings)
        verdict = ("In our runs region tracking saves next to nothing (|saving| < 5 % of "
                   "E3/2)" if small else "In our runs the saving is " +
                   ", ".join(f"{x:.1f} %" for x in savings) + " of E3/2")
        calm_txt = ""
        if calm is not None and ours is not None and calm["energy_abs32"] and \
                ours["energy_abs32"]:
            calm_txt = (f"; without current the same run spends {_g(calm['energy_abs32'], 4)} "
                        f"instead of {_g(ours['energy_abs32'], 4)} N^1.5 s")
        md.append(
            f"{verdict}. The thrust is dominated by following the trajectory against drag "
            f"and the current, which precise and region tracking must both pay{calm_txt}. "
            "The error-correction effort a region saves is a small part of it. The "
            "computed-torque baseline has no integral or adaptive action, so under the "
            "current it is less precise than region tracking in some DOFs (see its max |z1|): "
            "its energy is a baseline for the thrust, not for the precision; the shrunk-region "
            "run is the like-for-like precise baseline. The paper's energy claim is not "
            "supported by these runs.")
    return "\n".join(md), plain


def _constraints(entries: Sequence[dict[str, Any]]) -> str:
    rows = []
    worst: tuple[float, str] = (0.0, "")
    fracs_fix: list[float] = []
    n_viol = n_early = 0
    for e in entries:
        steps = e.get("steps")
        if not steps:
            continue
        frac = e["u_limit_violations"] / steps
        if frac > worst[0] and e["status"] == "finished":
            worst = (frac, e["name"])
        if e["role"] == "paper" and e["base"] in TABLE_RUNS and e["status"] == "finished":
            fracs_fix.append(100.0 * frac)
            n_viol += e["u_limit_violations"]
            n_early += e.get("u_limit_violations_first_5s") or 0
        lim = e.get("u_limit") or [None, None]
        rows.append([f"`{e['name']}`", e.get("controller") or "—", steps,
                     (f"{e.get('constraint_active_steps', 0)} "
                     f"({100 * e.get('constraint_active_steps', 0) / steps:.1f} %)"),
                     f"{e['u_limit_violations']} ({100 * frac:.2f} %)",
                     _g(e["max_abs_u_cmd"]), _g(e.get("max_abs_u")),
                     _g(e.get("max_abs_u_applied")), f"±{_g(lim[1])}"])
    any_clip = any(e.get("u_limit_violations") for e in entries)
    early = 100.0 * n_early / n_viol if n_viol else 0.0
    text = (
        "The paper claims that the outputs respect Eq. 22 (\"the control outputs do not "
        "violate the thruster constraints\", Theorem 2 (ii)). We record the law's u*, the "
        "controller's u after its constraint handling (Eq. 22 window + the desired-trajectory "
        "adjustment of Eq. 24) and the thrust the thrusters deliver after their own amplitude "
        "and rate saturation. *u* outside Eq. 22*: steps where the constraint handling had to "
        "act; *final clip acted*: steps where u still left the Eq. 22 window, so that the "
        "thrusters' saturation did the job.\n\n"
        + _md_table(["run", "controller", "steps", "u* outside Eq. 22", "final clip acted",
                     "max |u*| (N)", "max |u| (N)", "max |u_applied| (N)", "limit"], rows)
        + "\n\n")
    if any_clip:
        fix_txt = (f" (Tables 1–2, as defined: {min(fracs_fix):.2f}–{max(fracs_fix):.2f} % "
                   f"of the steps, {early:.0f} % of them in the first 5 s, where the initial "
                   "error meets the rate limit)" if fracs_fix else "")
        text += (
            f"The final clip still acted{fix_txt}; among finished runs at most "
            f"{100 * worst[0]:.2f} % of the steps, in `{worst[1]}`; a diverging run leaves "
            "the window at almost every step before it stops. For ODIN B⁺B ≠ I (8 "
            "thrusters, 6 DOF), so re-evaluating the law after the Eq. 24 shift does not "
            "give exactly clip(u*) (docs/model.md), and the Eq. 24 shift is fed through the "
            "reference model, whose state is what moves. "
            "The delivered thrust never exceeds the limits — the thrusters saturate "
            "physically — but the paper's claim that the controller's own output satisfies "
            "Eq. 22 holds only approximately. The RPF and computed-torque controllers clip u* "
            "to the Eq. 22 window themselves.")
    else:
        text += "The final clip never acted: the controllers' outputs respected Eq. 22."
    return text


def _beaver(entries: Sequence[dict[str, Any]]) -> str:
    rows = []
    never_left = []
    for e in entries:
        if not e["base"].startswith("beaver-") or e["role"] != "paper":
            continue
        reg = e["region"][0] if e["region"] else None
        first = (e.get("max_abs_z1_first_10s") or [None])[0]
        if first is not None and reg is not None and first <= reg:
            never_left.append(e["name"])
        rows.append([f"`{e['name']}`", _short_status(e), _g(reg),
                     _g(first), _g(e["max_abs_z1_after_10s"][0]),
                     _g((e.get("rms_z1_after_10s") or [None])[0]),
                     "yes" if e["in_region_after_10s"] else "**no**",
                     _g(e.get("time_to_enter")), _g(e.get("max_abs_u_applied")),
                     f"±{_g((e.get('u_limit') or [None, None])[1])}",
                     _g(e["energy_abs32"], 4)])
    if not rows:
        return "No Beaver 2 run was selected."
    text = (
        "**These are simulations, not pool experiments.** The paper's Figs. 8–10 come from "
        "Beaver 2 in a pool; we simulate its yaw model (Eq. 28) with the controller's model "
        "being the paper's identified model and the simulated plant 25 % heavier and more "
        "damped (nominal = 0.8 × plant), compass noise of 0.5° RMS (HMR3000), faults of "
        "Eq. 26/27 on thruster 1 from 20 s, thrust ±30 N, a rate limit of ±60 N/s (not given "
        "in the paper; ours). ψ_d1 = 0.75π(1 − e^{−0.1t}) (Eq. 29), ψ_d2 two-step (Eq. 30).\n\n"
        + _md_table(["run", "status", "ε1 (rad)", "max |z1| first 10 s", "max |z1| after 10 s",
                     "RMS |z1| after 10 s", "in region after 10 s", "time to enter (s)",
                     "max |u_applied| (N)", "limit", "E₃/₂"], rows))
    if never_left:
        text += (
            "\n\nThe paper's yaw errors start outside the region and enter it after about "
            f"10 s; ours never leave it ({', '.join(f'`{n}`' for n in never_left)}): the "
            "vehicle starts at ψ(0) = ψ_d(0) = 0 and z1 is measured against the reference "
            "model, which starts at η_d(0) with zero rate, so the initial error is zero and "
            "the smooth ψ_d is followed from the start. The steady offset inside the region "
            "and the thrust jitter come from the plant/model mismatch and the compass noise.")
    return text


def _figures_section(fig_paths: Sequence[Path], out: Path) -> str:
    if not fig_paths:
        return "Figures were not written (`--no-figures`)."
    rel = [p.relative_to(out).as_posix() for p in fig_paths]
    lines = [
        ("Per run, in `figures/`: `<name>-path.png` (3-D path with the desired trajectory; "
        "Beaver 2: yaw vs desired), `<name>-z1.png` (z1 per DOF, region ±ε1 shaded, 10 s "
        "mark), `<name>-thrust.png` (applied thrust per thruster with the amplitude limits; "
        "a zoom on the first 5 s with the law's u*, where the rate limit shapes the start), "
        "`<name>-fault.png` (fault profile). Comparisons (Figs. 5–6): "
        "`compare-<trajectory>-calm.png`, `compare-<trajectory>-current.png`."),
        "",
    ]
    for pick in ("compare-ellipse-current.png", "compare-ellipse-calm.png",
                 "ellipse-case2-path.png", "ellipse-case2-z1.png", "ellipse-case2-thrust.png"):
        if any(r.endswith("/" + pick) for r in rel):
            lines.append(f"![{pick}](figures/{pick})")
    lines.append("")
    lines.append(f"{len(rel)} figures written.")
    return "\n".join(lines)


def report_md(entries: Sequence[dict[str, Any]], fig_paths: Sequence[Path], out: Path,
              command: str, wall_s: float, notes: Sequence[str] = ()) -> str:
    """The report (markdown)."""
    from .. import __version__

    ok, bad = _table_claim(entries)
    comp_md, _ = _comparison(entries)
    energy_md, _ = _energy(entries)
    horizon = sorted({e["t_final"] for e in entries if e.get("t_final") is not None})
    table_runs = [e for e in entries if e["role"] == "paper" and e["base"] in TABLE_RUNS]
    parts = [
        "# Reproduction of §5 of the paper",
        "",
        (f"Generated by `{command}` (auvftc {__version__}); {len(entries)} runs, horizon "
        f"{', '.join(_g(h) for h in horizon)} s, {wall_s:.1f} s wall time. Every number below "
        "is read from the runs in `results.json`."),
        "",
        ("What differs from the paper before any run: ODIN's parameters (Podder and Sarkar "
        "2001) are not available, so the ODIN runs use the ODIN-like sphere of docs/model.md "
        "(m = 125 kg, r = 0.31 m, B = W + 10 N, r_g = [0, 0, 0.05] m) with the paper's "
        "thruster matrix; the controller's nominal model is 70 % of the true one; the current "
        "(Eq. 25) is one seeded realisation; Beaver 2's pool experiments are simulated. The "
        "paper's tables label their 4th and 5th angle columns \"Pitch Roll\"; we list them "
        "in the order of η, as printed (4th = roll, 5th = pitch)."),
    ]
    parts.extend(["", *[f"> {n}" for n in notes]] if notes else [])
    parts += [
        "",
        "## Tables 1–2: max |z1| after 10 s, ours / paper",
        "",
        ("Cells are ours / paper (m for x, y, z; rad for roll, pitch, yaw); \\* marks a factor "
        f"of more than {RATIO_MARK:g} either way. *fix*: the default fault compensation "
        "(`applied_bound`); *literal*: Eq. 19c/20d as printed."),
        "",
        _md_tables(entries) or "No run of Tables 1–2 was selected.",
        "",
    ]
    if table_runs:
        parts.append(
            "Every proposed-controller run of Tables 1–2 finishes and stays in its region "
            "after 10 s in every DOF." if ok else
            "**Not every proposed-controller run of Tables 1–2 finished in its region:** "
            + "; ".join(bad) + ".")
        tte = [e["time_to_enter"] for e in table_runs if e.get("time_to_enter") is not None]
        if tte:
            parts[-1] += (
                f" The errors enter the region for good after {_range(tte)} s (every DOF; "
                "`time_to_enter` in results.json); the paper reports about 10 s (Fig. 3) and "
                "about 5 s for the smaller region (Fig. 4).")
        parts += ["", "### Where ours differ by more than a factor of 2", "",
                  _differences(entries), ""]
    parts += [
        "## Both errors: z1 = η − η_R and e = η − η_d", "",
        "max |z1| and max |e| after 10 s per DOF (m, rad): the metrics of the paper's tables are "
        "on z1, the error from the lagging, adjusted reference η_R; e is the error from the "
        "desired path that a user of the vehicle sees (angles wrapped).", "",
        _both_errors(entries), "",
        "## §5.1.3: region-potential-function controller vs ours (Figs. 5–6)", "", comp_md, "",
        "## Literal Eq. 19c/20d vs the documented fix", "", _literal_vs_fix(entries), "",
        "## Energy", "", energy_md, "",
        "## Constraint handling (Eq. 22, 24)", "", _constraints(entries), "",
        "## Beaver 2 (§5.2, Figs. 8–10)", "", _beaver(entries), "",
        "## Diagnostic runs (not in the paper)", "",
        _md_table(["run", "purpose", "status"] + list(DOF6),
                  [[f"`{e['name']}`", e.get("purpose") or "", _short_status(e)]
                   + [_g(v) for v in e["max_abs_z1_after_10s"]]
                   for e in entries if e["role"] == "diagnostic"])
        if any(e["role"] == "diagnostic" for e in entries) else
        "None (they run when `ellipse-case1` is selected).",
        "",
        "## Figures", "", _figures_section(fig_paths, out), "",
    ]
    return "\n".join(parts)
