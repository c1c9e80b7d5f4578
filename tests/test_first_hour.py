"""The first hour, second pass: what a new user still tripped on, each fix checked
from the user's side (the public API, or the installed command in a subprocess)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import auvftc

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str, cwd: Path | None = None):
    """``auvftc ARGS`` in a subprocess, from the installed package: CompletedProcess."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    return subprocess.run([sys.executable, "-m", "auvftc", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def one_error_line(res) -> str:
    """A bad-input run's stderr: exactly one line ``error: ...``, exit 2, no traceback."""
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    return lines[0]


# -- 2. the tests exercise the installed package ---------------------------------------------

def test_no_test_puts_the_source_tree_on_the_path():
    """A test that sets PYTHONPATH (or sys.path) to ``python/`` imports the source tree, which
    has no compiled extension on a non-editable install."""
    bad = []
    for f in sorted((ROOT / "tests").glob("*.py")):
        if f.name == Path(__file__).name:  # this test's own patterns
            continue
        text = f.read_text(encoding="utf-8")
        if re.search(r"PYTHONPATH\s*[\"']?\s*[:=,]", text) or "sys.path.insert" in text:
            bad.append(f.name)
    assert bad == [], bad


def test_the_command_runs_the_package_this_interpreter_imports(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    p = subprocess.run([sys.executable, "-c", "import auvftc; print(auvftc.__file__)"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert Path(p.stdout.strip()).resolve() == Path(auvftc.__file__).resolve()
    assert cli("--version", cwd=tmp_path).returncode == 0


# -- 1. TOML on Python < 3.11 ------------------------------------------------------------------

def test_tomli_is_a_dependency_where_tomllib_is_missing():
    from auvftc import _toml

    meta = _toml.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert meta["requires-python"] == ">=3.9"
    assert 'tomli>=1.1; python_version < "3.11"' in meta["dependencies"]


def test_toml_files_load_without_tomllib(tmp_path):
    """Python 3.9/3.10 have no ``tomllib``: the package falls back to ``tomli`` (installed with
    the test extra, so that this path runs on 3.11 too)."""
    code = ("import sys; sys.modules['tomllib'] = None\n"
            "import auvftc, auvftc._toml as t\n"
            "from auvftc.vehicles import load_vehicle\n"
            "load_vehicle('bluerov2_heavy')\n"
            f"auvftc.Scenario.from_toml({str(ROOT / 'examples' / 'thruster3_stuck.toml')!r})\n"
            "print(t._toml.__name__)\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "tomli"
    res = cli("scenarios", cwd=tmp_path)
    assert res.returncode == 0, res.stderr


# -- the command line's one home ---------------------------------------------------------------

def test_every_command_is_a_module_of_the_cli_package():
    import ast

    from auvftc import cli

    pkg = ROOT / "python" / "auvftc"
    assert {m for m, _ in cli.SUBCOMMANDS.values()} == {
        f"auvftc.cli.{f.stem}" for f in (pkg / "cli").glob("*.py")
        if f.stem not in ("__init__", "__main__", "output")}
    # no command code (add_arguments / run(args) / argparse) outside auvftc/cli/
    outside = []
    for f in sorted(pkg.rglob("*.py")):
        if "cli" in f.relative_to(pkg).parts:
            continue
        tree = ast.parse(f.read_text(encoding="utf-8"))
        names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
        imports = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        if "add_arguments" in names or "argparse" in imports:
            outside.append(str(f.relative_to(pkg)))
    assert outside == [], outside
    for entry in (["-m", "auvftc", "--version"], ["-m", "auvftc.cli", "--version"]):
        p = subprocess.run([sys.executable, *entry], capture_output=True, text=True, timeout=60)
        assert p.returncode == 0 and p.stdout.startswith("auvftc "), (entry, p.stderr)



# -- 16. the status says when and why ----------------------------------------------------------

def _diverged() -> auvftc.Result:
    sc = auvftc.paper_scenario("ellipse-case2-small")
    return auvftc.simulate(sc.replace(controller=sc.controller.replace(
        fault_compensation="literal")))


def test_the_printed_status_says_when_and_why():
    import json
    import pickle

    r = _diverged()
    st = r.status
    assert st == "diverged" and st != "finished" and st in ("diverged", "interrupted")
    assert isinstance(st, str) and hash(st) == hash("diverged")
    assert str(st).startswith("diverged at t = 4.38 s: u_cmd[0]")  # print(r.status)
    assert "4.38 s" in repr(st) and "u_cmd[0]" in repr(st)
    assert st.t == 4.38 and st.kind == "numerical" and st.name == "diverged"
    assert type(st.name) is str
    assert json.dumps({"s": st}) == '{"s": "diverged"}'
    assert pickle.loads(pickle.dumps(st)) == "diverged"
    assert r.metrics()["status"] == "diverged" and type(r.metrics()["status"]) is str
    ok = auvftc.simulate(auvftc.paper_scenario("ellipse-case1").replace(t_final=1.0))
    assert ok.status == "finished" and str(ok.status) == "finished"


def test_a_gym_episode_that_ends_says_why():
    import pytest

    pytest.importorskip("gymnasium")
    import numpy as np

    from auvftc.gym_env import AuvEnv, AuvVecEnv

    sc = auvftc.paper_scenario("ellipse-case2").replace(t_final=100.0)
    env = AuvEnv(sc, max_error=[1.0] * 6)
    env.reset(seed=0)
    for _ in range(10000):
        _, _, term, trunc, info = env.step(np.ones(8, dtype=np.float32))
        if term or trunc:
            break
    assert term and info["status"] == "finished"
    assert re.match(r"terminated at t = \d+\.\d\d s: \|e\| of \w+ = .* > max_error 1$",
                    info["reason"]), info
    env = AuvEnv(sc.replace(t_final=0.05))
    env.reset(seed=0)
    info = {}
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(8, dtype=np.float32))
        assert ("reason" in info) == (term or trunc)
    assert trunc and info["reason"].startswith("truncated at t = 0.05 s")
    venv = AuvVecEnv(2, sc.replace(t_final=0.05))
    venv.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, infos = venv.step(np.zeros((2, 8), dtype=np.float32))
    assert list(infos["_reason"]) == [True, True]
    assert infos["reason"][0].startswith("truncated")


# -- 7. Monte Carlo: no rate without a step to judge, no silent rounding ---------------------

def test_a_study_too_short_to_judge_recovery_prints_na(tmp_path):
    import math

    import pytest

    from auvftc.montecarlo import monte_carlo

    sc = auvftc.paper_scenario("ellipse-case2").replace(t_final=30.0)  # recovery from 35 s
    with pytest.warns(auvftc.MetricWarning, match="recovered"):
        r = monte_carlo(sc, [], n_runs=2, progress=False)
    assert math.isnan(r.recovered_rate) and r.summary()["recovered_rate"] != 0.0
    res = cli("montecarlo", "ellipse-case2", "--t-final", "30", "--runs", "2", "--no-plot",
              cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert re.search(r"recovered rate .*: n/a$", res.stdout, re.M), res.stdout
    assert "0.0000" not in res.stdout.split("recovered rate")[1].splitlines()[0]
    # a study long enough keeps its rate
    ok = monte_carlo(sc.replace(t_final=40.0), [], n_runs=1, progress=False)
    assert ok.recovered_rate in (0.0, 1.0)


def test_n_runs_must_be_a_whole_number_of_runs_from_one():
    import pytest

    from auvftc.montecarlo import monte_carlo

    sc = auvftc.paper_scenario("ellipse-case1").replace(t_final=1.0)
    for bad, what in ((2.5, "integer"), (0, ">= 1"), (-3, ">= 1"), (True, "integer"),
                      ("2", "integer")):
        with pytest.raises(auvftc.ParameterError, match=rf"`n_runs` = .*{what}"):
            monte_carlo(sc, [], n_runs=bad, progress=False)
    import numpy as np

    assert monte_carlo(sc, [], n_runs=np.int64(1), progress=False).n_runs == 1


def test_a_result_saves_only_to_npz(tmp_path):
    import pytest

    r = auvftc.simulate(auvftc.paper_scenario("ellipse-case1").replace(t_final=0.5))
    with pytest.raises(auvftc.ParameterError, match=r"`path` = .*x\.mat.*\.npz"):
        r.save(tmp_path / "x.mat")
    assert not list(tmp_path.iterdir())  # nothing written, not x.npz
    assert r.save(tmp_path / "x") == tmp_path / "x.npz"
    assert r.save(tmp_path / "y.npz").exists()


# -- 14, 15. outputs and sizes checked first; one error line; nothing before it ---------------

def test_an_output_folder_that_is_a_file_is_refused_before_any_run(tmp_path):
    (tmp_path / "afile").write_text("x")
    for cmd in (["simulate", "ellipse-case1"], ["reproduce", "--only", "ellipse-case1"],
                ["ftc-sweep", "--runs", "1"]):
        res = cli(*cmd, "--out", "afile", cwd=tmp_path)
        assert "expected a folder, found a file" in one_error_line(res), cmd
        assert res.stdout == "", cmd  # nothing ran
    res = cli("simulate", "ellipse-case1", "--out", "afile/sub", cwd=tmp_path)
    assert "'afile' is a file" in one_error_line(res)


def test_bench_checks_its_json_path_before_measuring(tmp_path):
    (tmp_path / "afile").write_text("x")
    res = cli("bench", "--quick", "--json", "afile/x.json", cwd=tmp_path)
    assert "`--json` = 'afile/x.json'" in one_error_line(res)
    assert res.stdout == ""


def test_a_study_too_large_for_memory_is_one_error_line(tmp_path):
    res = cli("montecarlo", "ellipse-case1", "--runs", "1000000000000", "--no-plot",
              cwd=tmp_path)
    assert "not enough memory for the table of 1000000000000 runs" in one_error_line(res)


def test_a_bad_value_is_reported_without_warnings_first(tmp_path):
    import warnings

    import pytest

    res = cli("simulate", "ellipse-case1", "--t-final", "-3", cwd=tmp_path)
    assert "`t_final` = -3" in one_error_line(res)  # and no MetricWarning line before it
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a MetricWarning would raise first
        bad = auvftc.paper_scenario("ellipse-case1").replace(t_final=-3.0)
        with pytest.raises(auvftc.ParameterError, match="t_final"):
            auvftc.simulate(bad)
        from auvftc.montecarlo import monte_carlo

        with pytest.raises(auvftc.ParameterError, match="t_final"):
            monte_carlo(bad, [], n_runs=1, progress=False)


def test_an_unknown_scenario_to_print_writes_nothing_to_stdout(tmp_path):
    res = cli("scenarios", "--toml", "nosuch", cwd=tmp_path)
    assert "`name` = 'nosuch'" in one_error_line(res)
    assert res.stdout == ""


# -- 5. the text summary shows e first, then z1 ------------------------------------------------

def test_the_simulate_summary_shows_e_before_z1(tmp_path):
    res = cli("simulate", str(ROOT / "examples" / "thruster3_stuck.toml"), "--no-plot",
              "--out", "o", cwd=tmp_path)
    # the paper's form loses the vehicle: it rolls past ±60° and the run stops (exit 1)
    assert res.returncode == 1, res.stderr
    lines = res.stdout.splitlines()
    assert "capsized at t = 35.69 s: roll 60.4° left its range ±60.0°" in lines[0], lines[0]
    e = next(i for i, s in enumerate(lines) if s.startswith("  max |e|"))
    z1 = next(i for i, s in enumerate(lines) if s.startswith("  max |z1|"))
    assert e < z1
    assert re.search(r"roll 1\.0\d+ rad", lines[e]), lines[e]  # e is far outside in roll
    assert lines[e + 1].endswith(": no") and "z1 in region" in lines[z1 + 1]
    att = next(s for s in lines if s.startswith("  attitude:"))
    assert "max |roll| 60.4°" in att and att.endswith("capsized at t = 35.69 s"), att


# -- 4, 12. [[faults]]: no entry dropped; errors name the entry's position and `base` ---------

def _toml(tmp_path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_two_faults_for_one_thruster_are_refused(tmp_path):
    import pytest

    p = _toml(tmp_path, 'base = "ellipse-case1"\n'
                        '[[faults]]\nthruster = 3\nkind = "stuck"\nonset = 5.0\nvalue = 1.0\n'
                        '[[faults]]\nthruster = 3\nkind = "total"\nonset = 9.0\n')
    with pytest.raises(auvftc.ScenarioError,
                       match=r"`faults\[1\]\.thruster` = 3: thruster 3 already has a fault "
                             r"\(faults\[0\]\)"):
        auvftc.Scenario.from_toml(p)
    assert "already has a fault" in one_error_line(cli("simulate", str(p), cwd=tmp_path))


def test_faults_over_a_base_replace_only_the_listed_thrusters(tmp_path):
    base = auvftc.paper_scenario("ellipse-case2")  # eq26 on 0, total failure on 4
    p = _toml(tmp_path, 'base = "ellipse-case2"\n'
                        '[[faults]]\nthruster = 2\nkind = "stuck"\nonset = 5.0\nvalue = 1.0\n'
                        '[[faults]]\nthruster = 4\nkind = "none"\n')
    sc = auvftc.Scenario.from_toml(p)
    kinds = [f.KIND for f in sc.faults]
    assert kinds == ["eq26", "none", "stuck", "none", "none", "none", "none", "none"]
    assert sc.faults[0] == base.faults[0]
    # a full list (no `thruster` keys) still replaces them all
    sc = auvftc.Scenario.from_dict({"base": "ellipse-case2", "faults": [{"kind": "none"}] * 8})
    assert all(f.KIND == "none" for f in sc.faults)


def test_fault_errors_name_the_entry_and_an_unknown_base_names_base(tmp_path):
    import pytest

    p = _toml(tmp_path, 'base = "ellipse-case1"\n'
                        '[[faults]]\nthruster = 6\nkind = "stuk"\nonset = 5.0\n')
    with pytest.raises(auvftc.ScenarioError, match=r"`faults\[0\]\.kind` = 'stuk'.*`stuck`"):
        auvftc.Scenario.from_toml(p)
    p = _toml(tmp_path, 'base = "ellipse-case1"\n[[faults]]\nthruster = 1\nkind = "total"\n'
                        'onset = 1.0\n[[faults]]\nthruster = 9\nkind = "total"\nonset = 1.0\n')
    with pytest.raises(auvftc.ParameterError, match=r"`faults\[1\]\.thruster` = 9"):
        auvftc.Scenario.from_toml(p)
    # a bad value the core finds: the same convention, not the thruster index
    p = _toml(tmp_path, 'base = "ellipse-case1"\n'
                        '[[faults]]\nthruster = 2\nkind = "constant"\nonset = 1.0\nk = 3.0\n')
    with pytest.raises(auvftc.ParameterError,
                       match=r"`faults\[0\]\.k` = 3: .*\(the \[\[faults\]\] table of thruster 2\)"):
        auvftc.Scenario.from_toml(p)
    p = _toml(tmp_path, 'base = "ellipse-cas1"\n')
    with pytest.raises(auvftc.ParameterError,
                       match=r"`base` = 'ellipse-cas1'.*did you mean `ellipse-case1`"):
        auvftc.Scenario.from_toml(p)
    assert "`base` = 'ellipse-cas1'" in one_error_line(cli("simulate", str(p), cwd=tmp_path))


# -- 9. thrusters numbered from 0 in scenario names and sweep tables too ------------------------

def test_a_scenario_name_numbers_its_lost_thruster_from_0():
    import pytest

    from auvftc.named import names

    lost = [n for n in names() if "lost" in n]
    assert lost, names()
    for n in lost:
        i = int(re.search(r"thruster(\d+)-lost", n).group(1))
        sc = auvftc.paper_scenario(n)
        assert [k for k, f in enumerate(sc.faults) if f.KIND == "total"] == [i], n
    with pytest.warns(FutureWarning, match="'ellipse-thruster3-lost'"):
        assert auvftc.paper_scenario("ellipse-thruster4-lost").name == "ellipse-thruster3-lost"
    with pytest.warns(FutureWarning, match="bluerov2-ellipse-thruster0-lost"):
        auvftc.named.resolve("bluerov2-ellipse-t1-lost")


def test_the_sweep_table_groups_thrusters_from_0():
    from auvftc.ftc_sweep import KINDS, SweepResult

    res = SweepResult(1, 0)
    for t in range(8):
        for k in KINDS:
            res.cells[("c", t, k)] = {"runs": 1, "success": 1, "diverged": 0,
                                      "numerical": 0, "physical": 0, "max_u_cmd": 1.0}
    md = res.to_markdown()
    assert "| c | 0-3 |" in md and "| c | 4-7 |" in md and "1-4" not in md
    doc = (ROOT / "docs" / "ftc.md").read_text(encoding="utf-8")
    assert "| 1-4 |" not in doc and "| 5-8 |" not in doc


# -- 11, 17. one function for every listed name; `lost` takes an index or a name -------------

def test_lost_takes_an_index_or_a_thruster_name_and_names_lost_in_errors():
    import pytest

    from auvftc import vehicles

    rov = vehicles.load_vehicle("bluerov2_heavy")
    assert vehicles.ellipse_scenario(rov, lost="T1").faults[0].KIND == "total"
    assert vehicles.ellipse_scenario(rov, lost="t3").name.endswith("-thruster2-lost")
    for bad in (8, -1, "T9", 1.5, True):
        with pytest.raises(auvftc.ParameterError, match=r"`lost` = .*0\.\.7.*'T1'"):
            vehicles.ellipse_scenario(rov, lost=bad)


def test_every_listed_name_resolves_through_paper_scenario():
    from auvftc.named import names

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for n in ("bluerov2-ellipse", "rexrov-ellipse-thruster4-lost", "ellipse-thruster3-lost"):
        assert f"`{n}`" in readme
    for n in names():
        assert auvftc.paper_scenario(n).name == n


# -- 13. a vehicle file's typo is an unknown field; NaN is "not finite" ----------------------

def _vehicle_file(tmp_path, old: str, new: str) -> Path:
    from auvftc.vehicles import load_vehicle, vehicle_to_toml

    text = vehicle_to_toml(load_vehicle("bluerov2_heavy"))
    assert old in text
    p = tmp_path / "v.toml"
    p.write_text(text.replace(old, new, 1))
    return p


def test_a_typo_in_a_vehicle_file_is_an_unknown_field_with_a_suggestion(tmp_path):
    import pytest

    from auvftc.vehicles import load_vehicle

    p = _vehicle_file(tmp_path, "d_quad =", "d_quadr =")
    with pytest.raises(auvftc.ScenarioError,
                       match=r"unknown field `hydrodynamics\.d_quadr` \(did you mean `d_quad`\?\)"):
        load_vehicle(p)
    p = _vehicle_file(tmp_path, "mass =", "mas =")
    with pytest.raises(auvftc.ScenarioError, match=r"`rigid_body\.mas`.*`mass`"):
        load_vehicle(p)
    assert "d_quadr" in one_error_line(cli("simulate", str(_vehicle_file(
        tmp_path, "d_quad =", "d_quadr =")), "--no-plot", cwd=tmp_path))


def test_a_nan_in_a_vehicle_file_is_reported_as_not_finite(tmp_path):
    import pytest

    from auvftc.vehicles import load_vehicle

    p = _vehicle_file(tmp_path, "inertia = [[0.26,", "inertia = [[nan,")
    with pytest.raises(auvftc.ScenarioError,
                       match=r"`rigid_body\.inertia`\[0, 0\] = nan: expected finite numbers"):
        load_vehicle(p)
    p = _vehicle_file(tmp_path, "mass = ", "mass = nan #")
    with pytest.raises(auvftc.ScenarioError, match=r"`rigid_body\.mass` = nan: .*finite"):
        load_vehicle(p)


# -- 6. a vehicle that cannot lift its own weight is warned about ---------------------------

def test_a_vehicle_that_cannot_hold_its_weight_is_warned_about(tmp_path):
    import warnings

    import pytest

    from auvftc import vehicles

    p = _vehicle_file(tmp_path, "weight = 132.57", "weight = 523.6")  # 392 N net
    sc = vehicles.ellipse_scenario(vehicles.load_vehicle(p)).replace(t_final=1.0)
    assert len(sc.feasibility_warnings()) == 1
    with pytest.warns(auvftc.FeasibilityWarning,
                      match=r"cannot hold its net weight: W - B = 392 N .* at most 121\.6 N"):
        auvftc.simulate(sc)
    res = cli("simulate", str(p), "--t-final", "1", "--no-plot", cwd=tmp_path)
    assert "warning:" in res.stderr and "cannot hold its net weight" in res.stderr
    # the named scenarios are all feasible: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", auvftc.FeasibilityWarning)
        for n in auvftc.named.names():
            assert auvftc.paper_scenario(n).feasibility_warnings() == [], n


# -- 10. every command that takes a scenario takes a vehicle file -----------------------------

def test_montecarlo_takes_the_vehicle_file_simulate_takes(tmp_path):
    from auvftc.montecarlo import monte_carlo
    from auvftc.vehicles import load_vehicle, vehicle_to_toml

    p = tmp_path / "my_vehicle.toml"
    p.write_text(vehicle_to_toml(load_vehicle("bluerov2_heavy")))
    res = cli("montecarlo", str(p), "--runs", "2", "--t-final", "30", "--no-plot", "--quiet",
              cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("bluerov2-heavy-ellipse: 2 runs")
    assert monte_carlo(str(p), [], n_runs=1, progress=False).scenario.name == \
        "bluerov2-heavy-ellipse"
    assert auvftc.Plant(str(p)).n_thrusters == 8


# -- 18. ftc-sweep takes a scenario or a vehicle; its progress reads well in a log ------------

def test_ftc_sweep_takes_a_vehicle_file_and_logs_progress_by_lines(tmp_path):
    from auvftc.vehicles import load_vehicle, vehicle_to_toml

    p = tmp_path / "my_vehicle.toml"
    p.write_text(vehicle_to_toml(load_vehicle("bluerov2_heavy")))
    res = cli("ftc-sweep", str(p), "--runs", "1", "--config", "constrained + none", "--out",
              "sw", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "\r" not in res.stderr  # stderr is not a terminal: whole lines
    progress = [s for s in res.stderr.splitlines() if s.startswith("ftc-sweep [")]
    assert progress and progress[-1].split()[2] == "40/40", res.stderr
    assert "| constrained + none | 0-3 |" in res.stdout
    from auvftc.ftc_sweep import SweepResult

    sw = SweepResult.from_json((tmp_path / "sw" / "ftc_sweep.json").read_text())
    assert sw.n_thrusters == 8 and sw.runs_per_cell == 1


def test_the_sweep_heat_map_numbers_do_not_overlap(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from auvftc.ftc_sweep import CONFIGS, KINDS, SweepResult

    res = SweepResult(50, 0)
    for c in CONFIGS:
        for t in range(8):
            for k in KINDS:
                res.cells[(c, t, k)] = {"runs": 50, "success": 50, "diverged": 0,
                                        "numerical": 0, "physical": 0, "max_u_cmd": 1.0}
    figs = []
    # keep the figures heatmap closes (older matplotlib also calls close("all") on the way)
    monkeypatch.setattr(plt, "close", lambda f=None: figs.append(f) if hasattr(f, "canvas")
                        else None)
    res.heatmap(tmp_path / "h.png")
    fig = figs[0]
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.texts]  # not the colour bar
    assert len(panels) == len(CONFIGS)
    for ax in panels:
        boxes = [t.get_window_extent(r) for t in ax.texts]
        assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
        labels = [t.get_text() for t in ax.get_yticklabels()]
        assert labels in ([], [f"thruster {i}" for i in range(8)]), labels
    plt.close(fig)


# -- 8. figures: e is called e, and a clipped axis says so -----------------------------------

def _texts(fig) -> list:
    out = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [t.get_text() for t in ax.texts]
        leg = ax.get_legend()
        if leg is not None:
            out += [t.get_text() for t in leg.get_texts()]
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    return out


def test_a_law_without_reference_model_gets_e_labelled_as_e():
    import numpy as np

    from auvftc.plots import figure_z1

    sc = auvftc.paper_scenario("ellipse-case1").replace(t_final=2.0)
    r = auvftc.simulate(sc, controller=lambda t, obs: np.zeros(8))
    labels = [h.get_label() for ax in figure_z1(r).axes for h in ax.get_lines()]
    assert not any("eta_R" in s for s in labels), labels
    assert any("no reference model" in s for s in labels)
    built_in = [h.get_label() for ax in figure_z1(auvftc.simulate(sc)).axes
                for h in ax.get_lines()]
    assert any("eta_R" in s for s in built_in)


def test_a_clipped_error_axis_is_marked_with_the_largest_value():
    from auvftc.plots import figure_z1

    # the paper's form rolls past ±60° at 35.7 s; run on past the capsize, it drifts 16.7 m
    sc = auvftc.Scenario.from_toml(ROOT / "examples" / "thruster3_stuck.toml")
    r = auvftc.simulate(sc.replace(attitude_limits=auvftc.AttitudeLimits(stop=False)))
    texts = [t for t in _texts(figure_z1(r)) if "clipped" in t]
    assert texts and any(re.search(r"e clipped at ±0\.8 m \(max \|e\| = 16\.7 m\)", t)
                         for t in texts), texts


def test_a_path_faster_than_the_thrusters_can_follow_is_warned_about():
    import pytest

    sc = auvftc.paper_scenario("ellipse-case1").replace(t_final=1.0)
    fast = sc.replace(trajectory=sc.trajectory.replace(omega=4 * sc.trajectory.omega))
    (msg,) = fast.feasibility_warnings()
    assert re.search(r"path needs up to 1115 N in surge \(x\).* at most 565\.7 N", msg), msg
    with pytest.warns(auvftc.FeasibilityWarning, match="cannot be followed"):
        auvftc.simulate(fast)
    assert sc.feasibility_warnings() == []
    # twice the paper's speed still fits (and the run stays finite): no warning
    assert sc.replace(trajectory=sc.trajectory.replace(
        omega=2 * sc.trajectory.omega)).feasibility_warnings() == []


def test_figures_use_the_vehicle_files_thruster_names(tmp_path):
    from auvftc.plots import figure_fault, figure_thrust
    from auvftc.vehicles import load_vehicle, vehicle_to_toml

    p = tmp_path / "my_vehicle.toml"
    p.write_text(vehicle_to_toml(load_vehicle("bluerov2_heavy")))
    r = auvftc.simulate(str(p))
    assert r.thruster_names == ("T1", "T2", "T3", "T4", "T5", "T6", "T7", "T8")
    labels = [h.get_label() for h in figure_thrust(r).axes[0].get_lines()]
    assert "thruster 0 (T1)" in labels and "thruster 7 (T8)" in labels
    assert auvftc.Result.load(r.save(tmp_path / "r.npz")).thruster_names == r.thruster_names
    # a result without names: the index alone, as before
    sc = auvftc.named.scenario_from(str(p)).replace(t_final=1.0)
    plain = auvftc.simulate(sc.with_fault(2, auvftc.TotalFailure(onset=0.5)))
    assert plain.thruster_names is None
    labels = [h.get_label() for ax in figure_fault(plain).axes for h in ax.get_lines()]
    assert any(s.startswith("thruster 2: ") for s in labels), labels
    res = cli("simulate", str(p), "--t-final", "1", "--out", "o", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    names = auvftc.Result.load(tmp_path / "o" / "bluerov2-heavy-ellipse.npz").thruster_names
    assert names[0] == "T1"


def test_the_vehicle_study_page_is_what_its_json_gives():
    """docs/vehicle_study.md is written from docs/vehicle_study.json (`python
    docs/vehicle_study.py replot`), thrusters numbered from 0: the page and the data agree."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("vehicle_study",
                                                  ROOT / "docs" / "vehicle_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    data = json.loads((ROOT / "docs" / "vehicle_study.json").read_text(encoding="utf-8"))
    page = (ROOT / "docs" / "vehicle_study.md").read_text(encoding="utf-8")
    assert page == mod.markdown(data)
    assert "horizontal 0,1,2,3" in page and "horizontal 1,2,3,4" not in page
