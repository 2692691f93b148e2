"""Mission + strategy -> a standalone Python controller module (or a JSON artifact).

The module is rendered from `templates/controller.py.j2`. It carries the data
as literal tables and the code of the `controller` package verbatim (its
imports hoisted to the top), so one implementation of the QP and of the
strategy stepper serves both the library and every generated file.

Nothing from the .swarm file reaches the module except through `repr()` of
a plain literal, so names such as `__import__` or `class` are inert strings.
"""

from __future__ import annotations

import ast
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2

from swarmspec import __version__
from swarmspec import formula as fm
from swarmspec.controller.params import QP_SOLVERS
from swarmspec.diagnostics import Span
from swarmspec.mission import OBSTACLE, ClauseKind, Mission
from swarmspec.synthesis.strategy import ENTERED, NEW, NOT_ADMISSIBLE, Strategy

HERE = Path(__file__).resolve().parent
PACKAGE = HERE.parent
EMBEDDED = tuple(PACKAGE / "controller" / name
                 for name in ("params.py", "rows.py", "qp.py", "program.py", "runtime.py"))
"""Library files whose code the generated module carries, in this order."""

THIRD_PARTY = frozenset({"numpy", "casadi", "scipy"})
LINE_LENGTH = 100
JSON_FORMAT_VERSION = 2


# --- embedding library code ----------------------------------------------------

@dataclass(frozen=True)
class EmbeddedSource:
    """A library file split into its top-level imports and the code after them."""

    path: Path
    imports: tuple[ast.Import | ast.ImportFrom, ...]
    body: str


def embedded_source(path: Path) -> EmbeddedSource:
    text = path.read_text("utf-8")
    tree = ast.parse(text)
    imports = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    last = max((n.end_lineno or n.lineno) for n in imports) if imports else 0
    body = "\n".join(text.split("\n")[last:]).strip("\n") + "\n"
    own = tuple(n for n in imports
                if not (isinstance(n, ast.ImportFrom) and (n.module or "").startswith("swarmspec")))
    return EmbeddedSource(path, own, body)


def _import_block(sources: Iterable[EmbeddedSource]) -> str:
    """Merged imports in ruff/isort order: stdlib, then third party; plain before from."""
    plain: dict[str, set[str]] = {}
    from_names: dict[str, set[str]] = {}
    for source in sources:
        for node in source.imports:
            if isinstance(node, ast.Import):
                for alias in node.names:
                    plain.setdefault(alias.name, set()).add(alias.asname or "")
            else:
                names = from_names.setdefault(node.module or "", set())
                names.update(a.name if not a.asname else f"{a.name} as {a.asname}"
                             for a in node.names)

    def section(third_party: bool) -> list[str]:
        lines = []
        for module in sorted(m for m in plain if (m.split(".")[0] in THIRD_PARTY) == third_party):
            for alias in sorted(plain[module]):
                lines.append(f"import {module}" + (f" as {alias}" if alias else ""))
        for module in sorted(m for m in from_names
                             if (m.split(".")[0] in THIRD_PARTY) == third_party):
            lines.append(f"from {module} import {', '.join(sorted(from_names[module]))}")
        return lines

    return "\n".join(section(False)) + "\n\n" + "\n".join(section(True))


# --- literals --------------------------------------------------------------------

def literal(value: Any, indent: int = 0, head: int = 0) -> str:
    """Python source for a plain value: one line if it fits (after `head` characters on its
    line, such as a key, and a comma), else one item per line."""
    flat = _flat(value)
    if indent + head + len(flat) <= LINE_LENGTH - 1 or not isinstance(value,
                                                                     (dict, list, tuple)):
        return flat
    pad = " " * (indent + 4)
    if isinstance(value, dict):
        items = [f"{pad}{_flat(k)}: {literal(v, indent + 4, len(_flat(k)) + 2)},"
                 for k, v in value.items()]
        return "{\n" + "\n".join(items) + "\n" + " " * indent + "}"
    open_, close = ("[", "]") if isinstance(value, list) else ("(", ")")
    items = [f"{pad}{literal(v, indent + 4)}," for v in value]
    return open_ + "\n" + "\n".join(items) + "\n" + " " * indent + close


def _flat(value: Any) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_flat(k)}: {_flat(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_flat(v) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(_flat(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, float):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid, ASCII-only Python literal
    if value is None or isinstance(value, (bool, int)):
        return repr(value)
    raise TypeError(f"no literal for {type(value).__name__}")


def _rows(rows: Sequence[Sequence[Any]], comment: str = "node") -> str:
    """A table literal: one row per line, each labelled with its index."""
    lines = [f"    {_flat(tuple(row))},  # {comment} {k}" for k, row in enumerate(rows)]
    return "(\n" + "\n".join(lines) + "\n)" if lines else "()"


def _wrapped(values: Sequence[int], per_line: int = 16) -> str:
    """A tuple of ints, `per_line` to a line, each line labelled with its first index."""
    lines = []
    for k in range(0, len(values), per_line):
        chunk = ", ".join(str(v) for v in values[k:k + per_line])
        lines.append(f"    {chunk},  # node {k}")
    return "(\n" + "\n".join(lines) + "\n)" if lines else "()"


# --- the mission as data ---------------------------------------------------------------

def mission_dict(mission: Mission) -> dict[str, Any]:
    """The `MISSION` value of the controller contract (JSON-compatible)."""
    return {
        "name": mission.name,
        "grid": (mission.grid.columns, mission.grid.rows, mission.grid.cell_size),
        "regions": {r.name: [[c, row] for c, row in sorted(r.cells)] for r in mission.regions},
        "formations": {f.name: [[x, y] for x, y in f.offsets] for f in mission.formations},
        "inputs": {i.name: list(i.domain) for i in mission.inputs},
        "start": {"cells": [[c, r] for c, r in mission.start.cells],
                  "formation": mission.start.formation},
        "params": mission.qp_params(),
    }


def source_lines(mission: Mission) -> dict[str, int]:
    """Where each formation and clause of the module came from in the .swarm file."""
    lines = {f"formation {f.name}": f.span.line for f in mission.formations}
    for role, clauses in (("assume", mission.assumptions), ("guarantee", mission.guarantees)):
        for clause in clauses:
            lines[f"{role} {' '.join(clause.text.split())}"] = clause.span.line
    return lines


def expression(f: fm.Formula) -> tuple[Any, ...]:
    """A clause body as the nested tuples `controller.program.holds` evaluates."""
    if isinstance(f, fm.Const):
        return ("const", f.value)
    if isinstance(f, fm.Atom):
        return (f.kind, f.name)
    if isinstance(f, fm.Compare):
        equal = ("eq", f.name, f.value)
        return equal if f.op == "==" else ("not", equal)
    if isinstance(f, (fm.Not, fm.Next)):
        return ("not" if isinstance(f, fm.Not) else "next", expression(f.operand))
    if isinstance(f, (fm.And, fm.Or, fm.Implies, fm.Iff)):
        return (type(f).__name__.lower(), expression(f.left), expression(f.right))
    raise ValueError(f"no expression for {type(f).__name__} in a clause body")


def assumption_rows(mission: Mission, source_file: str
                    ) -> tuple[tuple[str, str, str, tuple[Any, ...]], ...]:
    """The module's `ASSUMPTIONS`: (kind, text, FILE:LINE:COLUMN, body) for each declared
    initial input value and each init or safety `assume` (what the controller checks new
    inputs against, to name the assumption they break); FILE is `source_file`, as the
    module's header names it."""

    def _where(span: Span) -> str:
        return f"{source_file}:{span.line}:{span.column}"

    rows = []
    for inp in mission.inputs:
        if inp.initial is None:
            continue
        body: tuple[Any, ...] = ("eq", inp.name, inp.initial) if not inp.is_bool else \
            ("input", inp.name) if inp.initial else ("not", ("input", inp.name))
        value = str(inp.initial).lower() if inp.is_bool else inp.initial
        rows.append(("init", f"input {inp.name} starts {value}", _where(inp.span), body))
    for clause in mission.assumptions:
        if clause.kind is not ClauseKind.LIVENESS:
            rows.append((clause.kind.value, " ".join(clause.text.split()), _where(clause.span),
                         expression(clause.body)))
    return tuple(rows)


@dataclass(frozen=True)
class Tables:
    """The strategy flattened into the integer tables of `controller.program.Program`."""

    outputs: tuple[tuple[int, int, int], ...]
    moves: tuple[int, ...]
    choices: tuple[tuple[int, int, tuple[int, ...]], ...]
    starts: tuple[tuple[int, int, int], ...]


def tables(mission: Mission, strategy: Strategy) -> Tables:
    index = {name: k for k, name in enumerate(mission.formation_names)}
    outputs = tuple((c, r, index[f]) for (c, r), f in strategy.outputs)
    starts = tuple(sorted((c, r, ref) for (c, r), ref in strategy.starts))
    return Tables(outputs, strategy.moves, strategy.choices, starts)


# --- rendering ---------------------------------------------------------------------------

def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(HERE / "templates")),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["literal"] = literal
    env.filters["rows"] = _rows
    env.filters["wrapped"] = _wrapped
    return env


def render_module(mission: Mission, strategy: Strategy, *, module_name: str,
                  source_file: str) -> str:
    """The complete text of the controller module (deterministic)."""
    sources = [embedded_source(p) for p in EMBEDDED]
    t = tables(mission, strategy)
    literal_mission = mission_dict(mission)
    # the module reads its obstacles from this region (Program.from_mission)
    assert literal_mission["regions"][OBSTACLE] == [[c, r] for c, r
                                                    in sorted(mission.grid.obstacles)]
    context = {
        "version": __version__,
        "module_name": module_name,
        "source_file": source_file,
        "source_comment": ascii(source_file)[1:-1],
        "mission_name": mission.name,
        "mission_literal": literal_mission,
        "source_lines": source_lines(mission),
        "assumptions": assumption_rows(mission, source_file),
        "sha256": mission.source_sha256,
        "imports": _import_block(sources),
        "embedded": [(p.path.relative_to(PACKAGE.parent).as_posix(), p.body) for p in sources],
        "tables": t,
        "nodes": len(t.outputs),
        "not_admissible": NOT_ADMISSIBLE,
        "entered": ENTERED,
        "new": NEW,
        "qp_solvers": QP_SOLVERS,  # the ones QpParams.validate accepts
    }
    return _environment().get_template("controller.py.j2").render(**context)


def render_json(mission: Mission, strategy: Strategy, *, source_file: str) -> str:
    """The strategy and parameters for non-Python consumers (docs/controller.md, "The JSON
    artifact")."""
    t = tables(mission, strategy)
    document = {
        "format": "swarmspec-controller",
        "format_version": JSON_FORMAT_VERSION,
        "swarmspec_version": __version__,
        "source_file": source_file,
        "source_sha256": mission.source_sha256,
        "mission": mission_dict(mission),
        "obstacles": [[c, r] for c, r in sorted(mission.grid.obstacles)],
        "strategy": {
            "formations": list(mission.formation_names),
            "inputs": [i.name for i in mission.inputs],
            "domains": [list(i.domain) for i in mission.inputs],
            "outputs": [list(o) for o in t.outputs],
            "moves": list(t.moves),
            "choices": [[k, when, list(children)] for k, when, children in t.choices],
            "starts": [{"cell": [c, r], "ref": ref} for c, r, ref in t.starts],
            "not_admissible": NOT_ADMISSIBLE,
            "entered": ENTERED,
            "new": NEW,
        },
    }
    return json.dumps(document, indent=1, sort_keys=True) + "\n"
