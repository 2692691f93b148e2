"""The generated controller module: determinism, embedding, lint, isolation, safety of names."""

from __future__ import annotations

import json
import py_compile
import subprocess
import sys
import sysconfig
from pathlib import Path

import jsonschema
import pytest
from goldens import assert_golden

from swarmspec.codegen import render as codegen
from swarmspec.codegen.emit import ModuleNameError, check_module_name, default_module_name
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission
from swarmspec.synthesis import synthesize
from swarmspec.synthesis.strategy import Strategy

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_case.swarm"
GOLDEN = ROOT / "tests" / "golden" / "codegen" / "paper_case.py"


def compiled(mission: Mission) -> Strategy:
    result = synthesize(mission)
    assert result.realizable and result.strategy is not None
    return result.strategy


@pytest.fixture(scope="module")
def paper() -> tuple[Mission, Strategy]:
    mission = load(PAPER).mission
    assert mission is not None
    return mission, compiled(mission)


def render(mission: Mission, strategy: Strategy, name: str = "paper_case",
           source: str = "specs/paper_case.swarm") -> str:
    return codegen.render_module(mission, strategy, module_name=name, source_file=source)


def test_compiling_twice_gives_identical_text(paper: tuple[Mission, Strategy]) -> None:
    mission = load(PAPER).mission
    assert mission is not None
    assert render(*paper) == render(mission, compiled(mission))


def test_paper_module_matches_golden(paper: tuple[Mission, Strategy],
                                     update_goldens: bool) -> None:
    assert_golden(GOLDEN, render(*paper), update_goldens, "generated module")


def test_module_embeds_the_library_code_verbatim(paper: tuple[Mission, Strategy]) -> None:
    text = render(*paper)
    for path in codegen.EMBEDDED:
        body = codegen.embedded_source(path).body
        assert body in text, f"{path.name} is not embedded verbatim"
        assert len(body.splitlines()) > 50


def test_embedded_library_code_imports_nothing_else() -> None:
    allowed = {"numpy", "casadi", "scipy", "swarmspec"}
    for path in codegen.EMBEDDED:
        for node in codegen.embedded_source(path).imports:
            modules = [a.name for a in node.names] if not hasattr(node, "module") or \
                node.module is None else [node.module]
            for module in modules:
                top = module.split(".")[0]
                assert top in sys.stdlib_module_names or top in allowed, (path, module)


def test_generated_module_is_lint_clean_and_compiles(tmp_path: Path,
                                                     paper: tuple[Mission, Strategy]) -> None:
    out = tmp_path / "paper_case.py"
    out.write_text(render(*paper), encoding="utf-8")
    py_compile.compile(str(out), doraise=True)
    ruff = Path(sys.executable).with_name("ruff")
    proc = subprocess.run([str(ruff), "check", "--no-cache", "--isolated", "--line-length",
                           "100", "--select", "E,F,W,I,B,UP", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


ISOLATED_RUN = """
import importlib.util, sys
assert importlib.util.find_spec("swarmspec") is None, "swarmspec must not be importable here"
import {name} as m
import numpy as np
ctl = m.Controller()
x = ctl.start_positions()
inputs = {inputs}
ctl.reset(x, inputs)
for _ in range(400):
    u = ctl.step(x, inputs)
    assert np.all(np.hypot(u[:, 0], u[:, 1]) <= ctl.params.max_speed + 1e-9)
    x = x + 0.01 * u
assert ctl.stats["abstract_steps"] >= 1, ctl.stats
assert ctl.stats["qp_failures"] == 0, ctl.stats
print("ok", ctl.state, ctl.stats["abstract_steps"])
"""


def run_isolated(module_dir: Path, name: str, inputs: dict[str, object]) -> str:
    """Run code in a Python that sees only the module's folder and site-packages (no .pth)."""
    site = sysconfig.get_paths()["purelib"]
    plat = sysconfig.get_paths()["platlib"]
    script = f"import sys; sys.path[:] = [{str(module_dir)!r}, {site!r}, {plat!r}] + " \
             f"[p for p in sys.path if p.endswith(('.zip', 'lib-dynload')) or " \
             f"p.rstrip('/').endswith('python3.11')]\n" + \
             ISOLATED_RUN.format(name=name, inputs=repr(inputs))
    proc = subprocess.run([sys.executable, "-I", "-S", "-c", script], capture_output=True,
                          text=True, cwd=module_dir, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def test_module_runs_where_swarmspec_is_not_installed(tmp_path: Path,
                                                      paper: tuple[Mission, Strategy]) -> None:
    (tmp_path / "paper_case.py").write_text(render(*paper), encoding="utf-8")
    assert run_isolated(tmp_path, "paper_case", {"battery": True}).startswith("ok")


HOSTILE = """
mission class
workspace 3 x 2 cell 1.0
map
  A . B
  . . .
end
legend
  A = __import__
  B = None
end
swarm
  robots 2
  radius 0.05
  separation 0.3
end
formation def = (-0.2, 0) (0.2, 0)
formation lambda = (0, -0.2) (0, 0.2)
input import : {yield, __class__, exec} = yield
input True_ : bool = true
start __import__ def
assume always (import == exec -> next import != exec)
guarantee always eventually None & lambda
guarantee always eventually __import__
guarantee always (import == exec -> def)
"""


@pytest.mark.slow  # compiles whole missions
def test_hostile_names_stay_inert_strings(tmp_path: Path) -> None:
    result = load_text(HOSTILE, "hostile.swarm")
    assert result.mission is not None, result.diagnostics
    mission = result.mission
    assert default_module_name(mission.name) == "class_mission"
    with pytest.raises(ModuleNameError, match="keyword"):
        check_module_name("class")
    strategy = compiled(mission)
    source = 'we"ird\n\'path\u2028"""\\.swarm'
    text = codegen.render_module(mission, strategy, module_name="class_mission",
                                 source_file=source)
    out = tmp_path / "class_mission.py"
    out.write_text(text, encoding="utf-8")
    py_compile.compile(str(out), doraise=True)
    assert text.isascii()
    namespace: dict[str, object] = {}
    exec(compile(text, str(out), "exec"), namespace)  # noqa: S102 - our own generated code
    assert namespace["SOURCE_FILE"] == source
    mission_literal = namespace["MISSION"]
    assert isinstance(mission_literal, dict)
    formations = mission_literal["formations"]
    assert set(formations) == {"def", "lambda"}
    assert mission_literal["inputs"]["import"] == ["yield", "__class__", "exec"]
    assert run_isolated(tmp_path, "class_mission",
                        {"import": "yield", "True_": True}).startswith("ok")


def test_module_name_rules() -> None:
    assert check_module_name("paper_case") == "paper_case"
    for bad in ("9lives", "has-dash", "", "match", "None", "numpy", "casadi", "os", "math",
                "json", "__init__", "__main__", "swarmspec"):
        with pytest.raises(ModuleNameError):
            check_module_name(bad)
    # a safe default for each name a mission may have (a .swarm name is an identifier)
    for name, safe in (("numpy", "numpy_mission"), ("__init__", "init_mission"),
                       ("_3d", "_3d"), ("match", "match_mission"), ("sys", "sys_mission")):
        assert default_module_name(name) == safe


def test_json_artifact_follows_its_schema(paper: tuple[Mission, Strategy]) -> None:
    mission, strategy = paper
    document = json.loads(codegen.render_json(mission, strategy, source_file="x.swarm"))
    schema = json.loads((ROOT / "docs" / "controller.schema.json").read_text("utf-8"))
    jsonschema.validate(document, schema)
    assert len(document["strategy"]["outputs"]) == strategy.size
    assert codegen.render_json(mission, strategy, source_file="x.swarm") == \
        codegen.render_json(mission, compiled(mission), source_file="x.swarm")


def test_the_header_records_no_command_as_the_docs_say(paper: tuple[Mission, Strategy]
                                                       ) -> None:
    """Issue 26: docs/controller.md said the header records the command, and elsewhere that
    it never does; the code never did."""
    from swarmspec import __version__

    header = [line for line in render(*paper).splitlines() if line.startswith("#")][0]
    assert header == (f"# Generated by swarmspec {__version__} from specs/paper_case.swarm. "
                      "Do not edit: recompile.")
    docs = (ROOT / "docs" / "controller.md").read_text("utf-8")
    assert "never a time or the command line" in docs
    assert "source file and command" not in docs


def test_assumptions_table_names_each_assumption(paper: tuple[Mission, Strategy]) -> None:
    """What `AssumptionViolation` quotes (issue 26): each init and safety assumption and each
    declared initial input value, with FILE:LINE:COLUMN in the header's file name."""
    rows = codegen.assumption_rows(paper[0], "specs/paper_case.swarm")
    assert [(kind, where) for kind, _, where, _ in rows] == [
        ("init", "specs/paper_case.swarm:50:1"), ("safety", "specs/paper_case.swarm:54:1"),
        ("safety", "specs/paper_case.swarm:55:1")]
