"""Every mission in specs/, and the language contract's whole-file example verbatim
(tests/contract/, kept apart from specs/ because `fmt` lays specs out): compile through the
CLI, run the module in isolation, simulate 60 s with random admissible inputs, and let the
monitor judge the run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from test_codegen import run_isolated

from swarmspec import monitor
from swarmspec.cli import main
from swarmspec.frontend import load
from swarmspec.simulation.simulate import RandomEnvironment, import_file, load_module, simulate

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_case.swarm"
SPECS = sorted((ROOT / "specs").glob("*.swarm"))
CONTRACT_EXAMPLE = ROOT / "tests" / "contract" / "language_example.swarm"


def test_there_are_specs() -> None:
    assert len(SPECS) >= 4


def test_readme_shows_the_paper_case_as_written() -> None:
    spec = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
    body = spec[spec.index("mission paper_case"):]
    assert f"```\n{body}```\n" in (ROOT / "README.md").read_text("utf-8")


@pytest.mark.slow  # closed-loop runs of every spec
@pytest.mark.parametrize("spec", [*SPECS, CONTRACT_EXAMPLE], ids=lambda p: p.name)
def test_spec_compiles_runs_isolated_and_passes_the_monitor(spec: Path, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    mission = load(spec).mission
    assert mission is not None
    out = tmp_path / f"{mission.name}.py"
    assert main(["compile", str(spec), "-o", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    module = import_file(out)  # MISSION too, which the simulator does not read
    first = {name: values[0] for name, values in module.MISSION["inputs"].items()}
    admissible = [dict(zip(module.PROGRAM.input_names, module.PROGRAM.valuations[v],
                           strict=True)) for *_, v, _ in module.PROGRAM.initial]
    inputs = first if first in admissible else admissible[0]
    assert run_isolated(tmp_path, mission.name, inputs).startswith("ok")
    for seed in (0, 1):
        run = simulate(module, mission, RandomEnvironment(seed=seed), duration=60.0, dt=0.01)
        report = monitor.check(mission, run)
        assert report.ok, f"seed {seed}:\n{monitor.render_table(report)}"
        assert run.qp_failures == 0
        assert len(run.word) > 5


def test_compile_twice_is_byte_identical(tmp_path: Path) -> None:
    spec = ROOT / "specs" / "paper_case.swarm"
    out = tmp_path / "m.py"
    assert main(["compile", str(spec), "-o", str(out), "--name", "m"]) == 0
    first = out.read_bytes()
    out.unlink()
    assert main(["compile", str(spec), "-o", str(out), "--name", "m"]) == 0
    assert out.read_bytes() == first
    assert main(["compile", str(spec), "-o", str(tmp_path / "m.json"), "--format", "json"]) == 0


@pytest.mark.slow  # compiles and runs whole missions
def test_unrealizable_mission_writes_nothing(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    for spec in sorted((ROOT / "specs" / "unrealizable").glob("*.swarm")):
        out = tmp_path / f"{spec.stem}.py"
        assert main(["compile", str(spec), "-o", str(out)]) == 1
        assert not out.exists()
        err = capsys.readouterr().err
        assert "unrealizable" in err and "guarantee" in err, err


def test_bad_module_name_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = ROOT / "specs" / "paper_case.swarm"
    assert main(["compile", str(spec), "-o", str(tmp_path / "x.py"), "--name", "class"]) == 2
    assert "keyword" in capsys.readouterr().err


@pytest.mark.slow  # compiles and runs whole missions
def test_simulate_command_writes_the_run(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    spec = ROOT / "specs" / "paper_case.swarm"
    scenario = ROOT / "specs" / "scenarios" / "paper_case.json"
    out = tmp_path / "run"
    code = main(["simulate", str(spec), "--inputs", str(scenario), "--duration", "30",
                 "--out", str(out), "--plot"])
    assert code == 0, capsys.readouterr()
    for name in ("trajectory.npz", "trajectory.csv", "word.jsonl", "run.json", "report.json",
                 "run.png", "strip.png", "abstract.png"):
        assert (out / name).stat().st_size > 0, name
    assert main(["monitor", str(out)]) == 0
    assert "the run satisfies the mission" in capsys.readouterr().out


VACUOUS = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8").replace(
    "input battery : bool = true", "input battery : bool = true\nassume !battery")


def test_contradictory_initial_assumptions_are_flagged(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    spec = tmp_path / "vacuous.swarm"
    spec.write_text(VACUOUS, encoding="utf-8")
    assert main(["check", str(spec)]) == 1  # E610: the environment cannot keep it
    err = capsys.readouterr().err
    assert "error[E610]" in err and "declared initial value of 'battery'" in err
    out = tmp_path / "vacuous.py"  # compile runs no game-level lint: it still warns
    assert main(["compile", str(spec), "-o", str(out)]) == 0
    assert "holds only vacuously" in capsys.readouterr().err
    module = import_file(out)  # AssumptionViolation too, which the simulator does not read
    ctl = module.Controller()
    with pytest.raises(module.AssumptionViolation):
        ctl.reset(ctl.start_positions(), {"battery": True})
    mission = load(spec).mission
    assert mission is not None
    run = simulate(module, mission, RandomEnvironment(seed=0), duration=2.0, dt=0.01)
    report = monitor.check(mission, run)
    assert report.ok and report.assumption_broken_at == 0


# --- issue 12: module names, and the hint that says how to import the module -----------------

def follow_hint(output: str, cwd: Path) -> str:
    """Run the `use it:` line `compile` printed, in a fresh Python, from `cwd`."""
    (line,) = [x for x in output.splitlines() if x.strip().startswith("use it: ")]
    code = line.split("use it: ", 1)[1] + "; print(type(ctl).__name__, m.__name__)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=cwd, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


@pytest.mark.slow  # compiles and runs whole missions
@pytest.mark.parametrize("name, module", [("numpy", "numpy_mission"), ("casadi", "casadi_mission"),
                                          ("os", "os_mission"), ("__init__", "init_mission")])
def test_a_mission_named_like_a_module_compiles_to_an_importable_one(
        name: str, module: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Reproduction: a mission named numpy, casadi, os or __init__ compiled, then the module
    could not be imported the way the printed hint said."""
    spec = tmp_path / "m.swarm"
    spec.write_text(PAPER.read_text("utf-8").replace("mission paper_case", f"mission {name}"),
                    encoding="utf-8")
    assert main(["compile", str(spec)]) == 0
    out, err = capsys.readouterr()
    assert f"the module is named '{module}'" in err
    assert f"{module}.py" in out
    assert follow_hint(out, tmp_path) == f"Controller {module}"


def test_the_hint_follows_the_output_file(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """Reproduction: the compile hint ignored -o (`import paper_case` for robot/ctl.py)."""
    out = tmp_path / "robot" / "ctl.py"
    assert main(["compile", str(PAPER), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert follow_hint(printed, tmp_path) == "Controller ctl"
    assert "import ctl  # this file" in out.read_text("utf-8")
    assert main(["compile", str(PAPER), "-o", str(tmp_path / "json.py")]) == 0
    assert "note: 'import' cannot load this file: 'json' is a module of Python's standard " \
           "library" in capsys.readouterr().out


@pytest.mark.parametrize("bad, why", [("numpy", "a module the controller itself imports"),
                                      ("json", "standard library"), ("__main__", "special name"),
                                      ("my-ctl", "not a valid Python module name")])
def test_a_bad_name_option_is_refused_with_a_hint(bad: str, why: str, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", str(PAPER), "-o", str(tmp_path / "x.py"), "--name", bad]) == 2
    err = capsys.readouterr().err
    assert why in err and "choose another name with --name" in err
    assert not (tmp_path / "x.py").exists()


def test_compiles_to_two_folders_are_byte_identical(tmp_path: Path) -> None:
    """Issue 12: the header used to embed the command line, so builds differed by -o."""
    a, b = tmp_path / "a" / "ctl.py", tmp_path / "b" / "c" / "ctl.py"
    assert main(["compile", str(PAPER), "-o", str(a)]) == 0
    assert main(["compile", str(PAPER), "-o", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.slow  # closed-loop runs of every spec
def test_the_warehouse_of_issue_10_runs_clean_for_300_s(tmp_path: Path) -> None:
    """2 m cells at 2 m/s with settle_time 4: the paper's QP rows stopped the swarm for good
    at its second move; now every move is carried out, mostly under the certificate."""
    spec = ROOT / "specs" / "warehouse_2m.swarm"
    mission = load(spec).mission
    assert mission is not None
    out = tmp_path / "warehouse_2m.py"
    assert main(["compile", str(spec), "-o", str(out)]) == 0
    run = simulate(load_module(out), mission, RandomEnvironment(seed=0), duration=300.0,
                   dt=0.01)
    report = monitor.check(mission, run)
    assert report.ok, monitor.render_table(report)
    counts = run.qp_mode_counts()
    assert counts is not None and counts["stop"] == 0 and counts["fallback"] == 0
    assert counts["certified"] > 0.9 * run.qp_solves
    assert len(run.word) > 100


@pytest.mark.slow  # compiles and runs whole missions
def test_the_shaft_goal_of_issue_11_runs_clean_with_re_shuffled_robots(tmp_path: Path) -> None:
    """The goal admits only the triangle and the column and is reached through a column-only
    shaft; with the paper's rows and robot i in slot i it was unrealizable. Now it is
    realizable, the switches out of the goal hand the triangle's apex the column's top slot,
    and the run is collision-free."""
    spec = ROOT / "specs" / "shaft_goal.swarm"
    mission = load(spec).mission
    assert mission is not None
    out = tmp_path / "shaft_goal.py"
    assert main(["compile", str(spec), "-o", str(out)]) == 0
    run = simulate(load_module(out), mission, RandomEnvironment(seed=3), duration=60.0, dt=0.01)
    report = monitor.check(mission, run)
    assert report.ok, monitor.render_table(report)
    pairs = [(a, b) for a, b in zip(run.word, run.word[1:], strict=False)
             if a.formation == "triangle" and b.formation == "vertical"]
    assert pairs and all(a.assignment and b.assignment for a, b in pairs)
    assert all(b.assignment[a.assignment.index(0)] == 2 for a, b in pairs
               if a.assignment is not None and b.assignment is not None)  # all, as above
