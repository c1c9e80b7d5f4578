"""The report's conclusions are named predicates over the numbers (issue 11): every verdict of
a full reproduction agrees with the numbers it is computed from (re-read here independently
from results.json entries), a changed number changes the sentence, the §5.1.3 comparison is
scored both ways, the sensitivity study's stored table matches a rerun, and the docs state
divergence with its conditions."""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path

import pytest

import auvftc
from auvftc import reproduce
from auvftc.reproduce import sensitivity as S
from auvftc.reproduce import verdicts as V

ROOT = Path(__file__).resolve().parent.parent
#: the comparison operators, written out again (not imported from the module under test)
_OPS = {"<=": lambda a, b: a <= b, "<": lambda a, b: a < b, ">=": lambda a, b: a >= b,
        ">": lambda a, b: a > b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}


@pytest.fixture(scope="module")
def entries():
    """The results.json entries of a full (100 s) reproduction, without figures (~1 s)."""
    runs = reproduce.plan(auvftc.PAPER_SCENARIOS)
    reproduce.execute(runs, stream=open("/dev/null", "w"))  # noqa: SIM115
    return [reproduce.entry(r) for r in runs]


@pytest.fixture(scope="module")
def stored():
    got = S.load_stored()
    assert got is not None, "the stored sensitivity study is missing"
    return got[0]


def _reread(entries, source):
    """The number a check names, read from the entries by this test's own code."""
    name, key, i, rel = source
    e = {x["name"]: x for x in entries}[name]
    v = e[key] if i is None else e[key][i]
    if key == "status":
        return v
    if v is None:
        return None
    return float(v) / float(e["region"][i or 0]) if rel else float(v)


#: what the sentence must say when the predicate holds / does not hold (written here, not
#: taken from the module under test)
POLARITY = {
    r"compare-(ours|rpf)-(z1|e)-holds-region": ("holds the region", "leaves the region"),
    r"compare-ours-closer-to-path-than-rpf": ("stays closer", "Ours is worse in"),
    r"compare-paper-finding-on-(z1|e)": ("is reproduced", "is not reproduced"),
    r"tables-in-region": ("Every one of", "Not every"),
    r"literal-diverges-at-T-0.01": ("diverges on 1 of|diverges on [1-9]", "diverges on none"),
    r"energy-saving-below-5pct": ("do not support", "at least one saving"),
    r"literal-divergence-depends-on-T": ("depends on the control interval", "same number"),
    r"eq24-takes-part-in-literal-divergence": ("takes part", "does not reduce"),
    r"fix-holds-region-in-every-setting": ("in all", "it does not in"),
}


def contradictions(v: V.Verdict, entries=None) -> list[str]:
    """Why the verdict's sentence does not follow from its numbers (empty: it does)."""
    out = []
    oks = []
    for c in v.checks:
        val = c.value
        if entries is not None and c.source is not None and c.source[1] != "status":
            got = _reread(entries, c.source)
            if not (got is None and val is None) and (
                    got is None or val is None or not math.isclose(got, val, rel_tol=1e-12)):
                out.append(f"{c.what}: verdict uses {val}, results.json has {got}")
        ok = val is not None and not (isinstance(val, float) and math.isnan(val)) and \
            _OPS[c.op](float(val), float(c.bound))
        oks.append(ok)
    if not v.evaluable or not v.checks:
        return out
    holds = all(oks) if v.mode == "all" else any(oks)
    if v.holds != holds:
        out.append(f"holds = {v.holds}, the checks give {holds}")
    want = v.if_true if holds else v.if_false
    if v.sentence != want:
        out.append(f"the sentence is not the {'true' if holds else 'false'} one")
    for pat, (yes, no) in POLARITY.items():
        if re.fullmatch(pat, v.name) and not re.search(yes if holds else no, v.sentence):
            out.append(f"the sentence does not say {(yes if holds else no)!r}")
    return out


def test_every_verdict_follows_from_its_numbers(entries, stored):
    vs = V.entry_verdicts(entries) + V.sensitivity_verdicts(stored)
    assert len({v.name for v in vs}) == len(vs)
    for v in vs:
        assert v.holds is not None, v.name  # a full reproduction evaluates every verdict
        assert v.sentence and v.name in v.md()
        assert not contradictions(v, entries), (v.name, contradictions(v, entries))


def test_a_forged_verdict_is_caught(entries):
    """The checker above fails a verdict whose sentence contradicts its numbers."""
    v = V.v_compare_holds(entries, "ours", "max_abs_e_after_10s")
    forged = V.Verdict(v.name, v.checks, v.mode, if_true=v.if_false, if_false=v.if_true)
    assert contradictions(forged, entries)
    lying = V.Verdict(v.name, tuple(V.Check(c.what, 0.0, c.op, c.bound, c.source)
                                    for c in v.checks if c.source), "all", "x", "y")
    assert contradictions(lying, entries)  # numbers that are not those of results.json


def test_changing_a_number_changes_the_sentence(entries):
    before = V.v_compare_holds(entries, "ours", "max_abs_e_after_10s")
    changed = copy.deepcopy(entries)
    for e in changed:
        if e["base"].startswith("compare-") and "-ours" in e["base"]:
            e["max_abs_e_after_10s"] = [0.5 * r for r in e["region"]]
    after = V.v_compare_holds(changed, "ours", "max_abs_e_after_10s")
    assert before.holds is False and after.holds is True
    assert before.sentence != after.sentence
    assert "leaves the region" in before.sentence and "holds the region" in after.sentence
    assert "50 % of ε1" in after.sentence
    rep0 = reproduce.report_md(entries, [], Path("."), "test", 0.0)
    rep1 = reproduce.report_md(changed, [], Path("."), "test", 0.0)
    assert before.sentence in rep0 and after.sentence in rep1 and after.sentence not in rep0
    # a different energy: the energy verdict's numbers follow
    more = copy.deepcopy(entries)
    for e in more:
        if e["name"] == reproduce.PRECISE_PARTNER:
            e["energy_abs32"] *= 0.5
    assert V.v_energy(more).holds is False
    assert "do not support" not in V.v_energy(more).sentence


def test_report_states_every_verdict(entries, stored):
    rep = reproduce.report_md(entries, [], Path("."), "test", 0.0,
                              sensitivity={"rows": stored, "source": "stored", "figure": None})
    for v in V.entry_verdicts(entries) + V.sensitivity_verdicts(stored):
        assert v.md() in rep, v.name
    assert "The paper's energy claim is not supported by these runs." not in rep


def test_comparison_scored_both_ways(entries):
    by = {e["name"]: e for e in entries}
    md, _ = reproduce.report._comparison(entries)
    table = [ln for ln in md.splitlines() if ln.startswith("| ") and "Fig." in ln]
    assert len(table) == 8  # 2 trajectories x calm/current x 2 controllers
    for traj in ("ellipse", "eight"):
        for ctrl in ("ours", "rpf"):
            for sfx in ("", "-calm"):
                e = by[f"compare-{traj}-{ctrl}{sfx}"]
                assert len(e["max_abs_e_after_10s"]) == 6 and len(e["max_abs_z1_after_10s"]) == 6
                if ctrl == "rpf":  # no reference model: its z1 is e
                    assert e["max_abs_e_after_10s"] == pytest.approx(e["max_abs_z1_after_10s"])
    # ours on eta - eta_d: the lag of the reference model shows in x
    assert by["compare-ellipse-ours-calm"]["max_abs_e_after_10s"][0] > \
        by["compare-ellipse-ours-calm"]["max_abs_z1_after_10s"][0] + 0.2


def test_sensitivity_paper_cell_is_the_paper_scenario(entries):
    by = {e["name"]: e for e in entries}
    for run in ("ellipse-case2", "eight-case2-small"):
        sc = S.case_scenario(run, 0.01, "per-step", True, 0.7, "applied_bound")
        # the same scenario, but a capsize is flagged rather than stopping the run (the study
        # measures where the law itself diverges)
        assert sc.attitude_limits.stop is False
        assert sc.replace(attitude_limits=auvftc.AttitudeLimits()).to_dict() == \
            auvftc.paper_scenario(run).to_dict()
        assert sc.current.w_var == 1.0 and sc.current.noise == "per_step"
        row = S.run_case(S.Case(run, 0.01, "per-step", True, 0.7, "applied_bound"))
        assert row["max_z1_x"] == by[run]["max_abs_z1_after_10s"][0]


def test_noise_readings_scale_with_T():
    for T in S.T_VALUES:
        a = S.case_scenario("ellipse-case1", T, "per-step", True, 0.7, "literal")
        b = S.case_scenario("ellipse-case1", T, "white", True, 0.7, "literal")
        assert a.current.w_var * T == pytest.approx(S.PER_STEP_INTENSITY)   # intensity kept
        assert (b.current.noise, b.current.w_var) == ("white", 1.0)         # 1 / T per step
        assert a.dt == T and a.substeps * S.PLANT_STEP_MAX >= T - 1e-12
    with pytest.raises(ValueError, match="noise"):
        S.case_scenario("ellipse-case1", 0.01, "pink", True, 0.7, "literal")


def test_current_noise_option_is_validated():
    sc = auvftc.paper_scenario("ellipse-case1").replace(t_final=1.0)
    ok = auvftc.simulate(sc.replace(current=sc.current.replace(noise="white")), log=False)
    assert ok.status == "finished"
    with pytest.raises(auvftc.ScenarioError, match="noise|per_step|white"):
        auvftc.simulate(sc.replace(current=sc.current.replace(noise="pink")), log=False)


def test_stored_study_matches_a_rerun(stored):
    """A sample of the stored table, rerun now: the stored outcomes are not stale."""
    grid = [r for r in stored if r["T"] in (0.01, 0.02) and r["factor"] == 1.0 and r["adjust"]]
    seeds = [r for r in stored if r["seed"] != 2017 and r["run"] == "ellipse-case2"]
    sample = grid[:24] + seeds
    assert len(sample) == 24 + 18
    for r in sample:
        got = S.run_case(S.Case(r["run"], r["T"], r["noise"], r["adjust"], r["factor"],
                                r["variant"], None if r["seed"] == 2017 else r["seed"]))
        assert got["seed"] == r["seed"]
        assert S.outcome(got) == S.outcome(r), r
    assert len(S.grid(stored)) == len(S.cases())
    assert len(stored) == len(S.cases()) + len(S.seed_cases())


def test_sensitivity_csv_round_trip(stored):
    text = S.to_csv(stored, ["header line"])
    rows, header = S.from_csv(text)
    assert header == ["header line"] and len(rows) == len(stored)
    assert [S.outcome(r) for r in rows] == [S.outcome(r) for r in stored]


_CONDITION = re.compile(
    r"T = |T ∈|at T|settings|reading|Eq\. 24|factor|nominal|status|stops|may diverge|"
    r"depends|seed|`diverged`|diverged at t|divergence_rate|run that diverged|diverged run|"
    r"diverging run|0\.01 s|\| |"
    # a measured count or share of a study's runs (the study's settings are its section's)
    r"\d+(\.\d+)? ?%|\d+ of \d+|\d+ runs|\(\d+ of|NaN unless|per configuration|"
    r"degraded|rolls over|success / diverged|`diverged_t`|table below|every run")


def _sentences(text: str):
    for para in re.split(r"\n\s*\n", text):
        flat = " ".join(para.split())
        yield from re.split(r"(?<=[.;:])\s+(?=[A-Z`(*])", flat)


@pytest.mark.parametrize("doc", ["README.md"] + sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md")))
def test_divergence_claims_carry_their_conditions(doc):
    text = (ROOT / doc).read_text(encoding="utf-8")
    bare = []
    for s in _sentences(text):
        s2 = s.replace("divergence.md", "").replace("divergence_table.py", "")
        if re.search("diverg", s2, re.I) and not _CONDITION.search(s2) and not s.startswith("#"):
            bare.append(s)
    assert not bare, bare


def test_reproduce_sensitivity_flag(tmp_path, monkeypatch):
    """``--sensitivity`` runs the study (here a small subset) and the report shows it as run
    now; without the flag the report shows the stored study."""
    from auvftc import cli
    from auvftc.cli import reproduce as command

    small = S.cases(runs=("ellipse-case2-small",), t_values=(0.01,), adjusts=(True,),
                    factors=(0.7,))
    real = S.run_study
    monkeypatch.setattr(command.S, "run_study",
                        lambda threads=2: real(small, threads=threads, stream=False))
    rc = cli.main(["reproduce", "--out", str(tmp_path), "--only", "ellipse-case2-small",
                   "--no-figures", "--sensitivity"])
    assert rc == 0  # the fix holds (the literal variant does not set the exit status)
    rep = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "Run now (`--sensitivity`" in rep
    rows, _ = S.from_csv((tmp_path / "sensitivity.csv").read_text(encoding="utf-8"))
    assert [(r["variant"], r["noise"]) for r in rows] == [(c.variant, c.noise) for c in small]
    lit = [r for r in rows if r["variant"] == "literal" and r["noise"] == "per-step"]
    assert S.outcome(lit[0]).startswith("div")
    rc = cli.main(["reproduce", "--out", str(tmp_path / "b"), "--only", "ellipse-case2-small",
                   "--no-figures"])
    assert "Not run now" in (tmp_path / "b" / "report.md").read_text(encoding="utf-8")
