"""The figures README.md and docs/montecarlo.md state about the comparison controllers and the
Monte Carlo study, recomputed and compared with the text: if a run or the text changes, this
fails. The numbers are read out of the documents, not typed here."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import auvftc
from auvftc.montecarlo import Uniform

ROOT = Path(__file__).resolve().parents[1]


def _text(name: str) -> str:
    """The document with every run of whitespace collapsed to one space."""
    return re.sub(r"\s+", " ", (ROOT / name).read_text(encoding="utf-8"))


def _number(text: str, pattern: str) -> float:
    m = re.search(pattern, text)
    assert m, f"no match for {pattern!r}"
    return float(m.group(1))


def _ratios(name: str, key: str) -> np.ndarray:
    """max |z1| (or |e|) after t_transient, per DOF, as a fraction of the region."""
    r = auvftc.simulate(name, log=False)
    assert r.finished, r.status_info
    return np.asarray(r.summary[key]) / np.asarray(r.scenario.metric_region)


COMPARE = [f"compare-{traj}-{ctrl}{calm}" for ctrl in ("ours", "rpf")
           for traj in ("ellipse", "eight") for calm in ("", "-calm")]


@pytest.fixture(scope="module")
def comparison() -> dict[str, dict[str, np.ndarray]]:
    return {n: {"z1": _ratios(n, "max_abs_z1_after"), "e": _ratios(n, "max_abs_e_after")}
            for n in COMPARE}


def test_readme_region_potential_figures(comparison):
    """README, §5.1.3: ours holds the region on z1 in all four runs; the RPF controller leaves it
    in all four, also without current (x up to 113 % of eps1); scored on e, ours leaves it in
    three of four (x up to 197 % on the ellipse), worse than the RPF on the ellipse and
    slightly better on the figure of eight."""
    txt = _text("README.md")
    assert "ours holds the region in all four comparison runs" in txt
    assert "region-potential controller leaves it in all four" in txt
    ours = [n for n in COMPARE if "-ours" in n]
    rpf = [n for n in COMPARE if "-rpf" in n]
    assert all(comparison[n]["z1"].max() <= 1.0 for n in ours)
    assert all(comparison[n]["z1"].max() > 1.0 for n in rpf)
    calm_x = max(comparison[n]["z1"][0] for n in rpf if n.endswith("-calm"))
    # the worst DOF of the calm RPF runs is x
    assert all(comparison[n]["z1"].argmax() == 0 for n in rpf if n.endswith("-calm"))
    stated = _number(txt, r"also without current \(x up to (\d+) % of ε1\)")
    assert round(100 * calm_x) == stated, (100 * calm_x, stated)
    # scored on eta - eta_d
    assert "ours leaves the region in three of the four runs" in txt
    assert sum(comparison[n]["e"].max() > 1.0 for n in ours) == 3
    ellipse_x = max(comparison[n]["e"][0] for n in ours if "ellipse" in n)
    stated = _number(txt, r"\(x up to (\d+) % of ε1 on the ellipse")
    assert round(100 * ellipse_x) == stated, (100 * ellipse_x, stated)
    assert "worse than the region-potential controller on the ellipse and slightly better on " \
        "the figure of eight" in txt
    for calm in ("", "-calm"):
        ell = {c: comparison[f"compare-ellipse-{c}{calm}"]["e"].max() for c in ("ours", "rpf")}
        assert ell["ours"] > ell["rpf"]
        eight = {c: comparison[f"compare-eight-{c}{calm}"]["e"].max() for c in ("ours", "rpf")}
        assert 0.0 < eight["rpf"] - eight["ours"] < 0.5 * eight["rpf"]   # "slightly" better


def test_readme_energy_saving_against_computed_torque():
    """README: region tracking saves "≈ 2 % of ∫Σ|u|^{3/2} against the computed-torque
    baseline", and "the current adds 54 %" of ellipse-case1's thrust energy."""
    txt = _text("README.md")
    ours = auvftc.simulate("ellipse-case1", log=False)
    base = auvftc.simulate("precise-ellipse-case1", log=False)
    assert ours.finished and base.finished
    assert base.scenario.controller.KIND == "computed_torque"
    e_ours, e_base = ours.summary["energy_abs32"], base.summary["energy_abs32"]
    saving = 100.0 * (e_base - e_ours) / e_base
    stated = _number(txt, r"≈ (\d+) % of ∫Σ\|u\|\^\{3/2\} against the computed-torque baseline")
    assert round(saving) == stated and saving > 0, (saving, stated)
    calm = auvftc.simulate(ours.scenario.replace(current=auvftc.Current.none()), log=False)
    share = 100.0 * (1.0 - calm.summary["energy_abs32"] / e_ours)
    stated = _number(txt, r"The current adds (\d+) % of `ellipse-case1`'s thrust energy")
    assert round(share) == stated, (share, stated)


def _table_row(txt: str, label: str) -> list[str]:
    m = re.search(r"\| " + re.escape(label) + r" \|((?: [^|]+ \|){6})", txt)
    assert m, label
    return [c.strip() for c in m.group(1).split("|")[:-1]]


@pytest.mark.slow
def test_montecarlo_uncertainty_table_and_never_diverged_claim():
    """docs/montecarlo.md, "The paper's controller across uncertainty factors": re-run the
    2 x 6 x 200 runs (seed 7) and compare each cell of the table, then the sentence "never
    diverged over the 1 200 runs and held the region in every one" (about 50 s on 2 cores)."""
    txt = _text("docs/montecarlo.md")
    factors = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    assert [float(c) for c in _table_row(txt, "uncertainty factor")] == list(factors)
    base = auvftc.paper_scenario("ellipse-case2")
    disp = [Uniform("faults[*].onset", 10.0, 60.0), Uniform("current.w_mean", -2.5, -0.5)]
    total_runs = total_diverged = 0
    held_all = True
    for fc in ("applied_bound", "literal"):
        got: dict[str, list[str]] = {"diverged": [], "success rate": [], "energy": [],
                                     "p95": [], "t_div": []}
        for u in factors:
            sc = base.replace(uncertainty=u,
                              controller=base.controller.replace(fault_compensation=fc))
            mc = auvftc.monte_carlo(sc, disp, n_runs=200, seed=7, progress=False)
            s = mc.summary()
            n_div = s["counts"]["diverged"]
            got["diverged"].append(f"{n_div} / 200")
            got["success rate"].append(f"{100 * s['success_rate']:g} %")
            if fc == "applied_bound":
                total_runs += 200
                total_diverged += n_div
                held_all &= s["success_rate"] == 1.0
                got["energy"].append(f"{s['metrics']['energy_abs32']['median']:,.0f}"
                                     .replace(",", " "))
                got["p95"].append(f"{s['metrics']['max_abs_z1_after_x']['p95']:.3f}")
            else:
                t = np.asarray(mc.diverged_t, dtype=float)
                t = t[np.isfinite(t)]
                got["t_div"].append(f"{np.median(t):.1f}" if t.size else "–")
        assert got["diverged"] == _table_row(txt, f"`{fc}`: diverged"), (fc, got["diverged"])
        assert got["success rate"] == _table_row(txt, f"`{fc}`: success rate"), fc
        if fc == "applied_bound":
            assert got["energy"] == _table_row(
                txt, "`applied_bound`: median energy ∫Σ\\|u\\|^1.5 dt (N^1.5·s)")
            assert got["p95"] == _table_row(txt, "`applied_bound`: p95 max \\|z1_x\\| (m)")
        else:
            assert got["t_div"] == _table_row(txt, "`literal`: median time of divergence (s)")
    m = re.search(r"never diverged over the ([\d ]+) runs", txt)
    assert m
    stated = int(m.group(1).replace(" ", ""))
    assert total_runs == stated == 1200 and total_diverged == 0 and held_all
    assert "and held the region in every one" in txt
