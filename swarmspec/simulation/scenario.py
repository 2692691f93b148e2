"""Scenario files: initial input values and timed events, validated before a run.

The format is a JSON Schema shipped with the package (`scenario.schema.json`); each file is
checked against it with the input names and domains of its mission filled in, so an unknown
key (`"event"` for `"events"`), a wrong type, a value outside an input's domain, or an
initial value that contradicts the mission is an error naming the file and the key, never
silently ignored or overridden.
"""

from __future__ import annotations

import difflib
import heapq
import json
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from swarmspec import files
from swarmspec import formula as fm
from swarmspec.formula import Value
from swarmspec.limits import MAX_FILE_BYTES, MAX_JSON_DEPTH, MAX_PROBLEMS
from swarmspec.mission import ClauseKind, Input, Mission
from swarmspec.source import SourceError, read_text

Inputs = dict[str, Value]



class ScenarioError(Exception):
    """The scenario file is unreadable or invalid; one line per problem, each naming the file
    and the key."""


def _closest(wanted: Inputs, admissible: Sequence[Inputs]) -> Inputs:
    """The admissible valuation that changes the fewest inputs (first one on ties)."""
    return min(admissible, key=lambda v: sum(v[k] != wanted.get(k) for k in v))


@dataclass
class ScenarioEnvironment:
    """Inputs from a scenario: initial values plus time-stamped events.

    An event `{"time": t, "set": {...}}` takes effect at the first abstract
    step at or after time t where the assumptions allow it. When the current
    values are not allowed (an assumption forces a change, e.g. the battery
    recharges at home), the allowed values closest to them are taken.
    """

    initial_values: Inputs
    events: list[tuple[float, Inputs]]
    file: str = ""
    lines: tuple[int, ...] = ()
    """The line of each of `events` in `file`, as loaded (for messages)."""

    def late(self, duration: float) -> list[str]:
        """A warning for each event after the run's end: it would never take effect."""
        return [f"{self.file}:{line}: warning: the event at t = {time:g} s comes after the "
                f"run's end ({duration:g} s) and is never applied; give a --duration of at "
                f"least {time:g} s, or drop the event"
                for (time, _), line in zip(self.events, self.lines, strict=False)
                if time > duration]

    def initial(self, admissible: Sequence[Inputs]) -> Inputs:
        return _closest(self.initial_values, admissible)

    def choose(self, time: float, current: Inputs, admissible: Sequence[Inputs]) -> Inputs:
        if self.events and self.events[0][0] <= time:
            wanted = {**current, **self.events[0][1]}
            if wanted in admissible:
                self.events.pop(0)
                return wanted
        return current if current in admissible else _closest(current, admissible)


@cache
def base_schema() -> dict[str, Any]:
    """The schema shipped with the package (`swarmspec/simulation/scenario.schema.json`)."""
    text = resources.files("swarmspec.simulation").joinpath("scenario.schema.json").read_text(
        "utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


def mission_schema(mission: Mission) -> dict[str, Any]:
    """The schema with `$defs/values` holding exactly the mission's inputs and domains."""
    schema: dict[str, Any] = json.loads(json.dumps(base_schema()))  # a deep copy
    schema["$defs"]["values"] = {
        "type": "object", "additionalProperties": False,
        "properties": {i.name: {"type": "boolean"} if i.is_bool else
                       {"enum": list(map(str, i.domain))}
                       for i in mission.inputs}}
    return schema



_TOKEN = re.compile(r'"(?:\\.|[^"\\])*"|[\[\]{}:\n]')


def _event_lines(text: str) -> list[int]:
    """The line of each element of the top-level `events` list of the valid JSON `text`, in
    file order (Python's parser gives no positions)."""
    lines: list[int] = []
    line, depth, key, previous, inside = 1, 0, None, "", False
    for match in _TOKEN.finditer(text):
        token = match.group()
        if token == "\n":
            line += 1
        elif token in "[{":
            depth += 1
            inside = inside or (depth == 2 and token == "[" and key == "events")
            if inside and depth == 3:
                lines.append(line)
        elif token in "]}":
            inside = inside and depth != 2
            depth -= 1
        elif token == ":" and depth == 1:
            key = json.loads(previous)
        previous = token  # (a string holds no raw line break in valid JSON)
    return lines


def _parse(text: str, name: str) -> object:
    """JSON with no duplicate keys, no NaN or Infinity (Python's json takes both) and at most
    MAX_JSON_DEPTH levels."""
    if files.too_deep(text, MAX_JSON_DEPTH):
        raise ScenarioError(f"{name}: not valid JSON for a scenario: lists and objects nested "
                            f"more than {MAX_JSON_DEPTH} levels deep")
    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        seen: dict[str, Any] = {}
        for key, value in items:
            if key in seen:
                raise ValueError(f"key '{key}' is given twice in one object")
            seen[key] = value
        return seen

    def constant(word: str) -> float:
        raise ValueError(f"{word} is not a number JSON allows")

    try:
        return json.loads(text, object_pairs_hook=pairs, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"{name}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") \
            from None
    except ValueError as exc:
        raise ScenarioError(f"{name}: not valid JSON: {exc}") from None


def _where(path: Iterable[object]) -> str:
    """A JSON path for messages: `events[0].set.battery`."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else f".{part}" if out else str(part)
    return out or "the scenario"


_JSON_TYPES = {bool: "true or false", int: "a number", float: "a number", str: "a string",
               list: "a list", dict: "an object", type(None): "null"}


def _problem(error: Any, mission: Mission) -> str:
    """One jsonschema error in words, naming the key (with a guess at what was meant)."""
    where, kind, value = _where(error.absolute_path), error.validator, error.instance
    if kind == "additionalProperties":
        allowed = list(error.schema.get("properties", {}))
        unknown = [k for k in value if k not in allowed]
        inputs = bool(error.absolute_path) and error.absolute_path[-1] in ("initial", "set")
        what = "input" if inputs else "key"
        parts = []
        for key in unknown:
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
            parts.append(f"unknown {what} '{key}'" + (f" (did you mean '{close[0]}'?)"
                                                      if close else ""))
        listing = (f"the mission's inputs are: {', '.join(allowed) or 'none'}" if inputs else
                   f"the keys are: {', '.join(k for k in allowed if k != '$schema')}")
        head = f"{where}: " if error.absolute_path else ""
        return f"{head}{', '.join(parts)}; {listing}"
    if kind == "enum":
        return (f"{where} must be one of {', '.join(map(str, error.validator_value))}, not "
                f"{json.dumps(value)}")
    if kind == "type":
        expected = error.validator_value
        words = (" or ".join(_JSON_TYPES[t] for t in (bool, str)) if isinstance(expected, list)
                 else {"boolean": "true or false", "number": "a number", "string": "a string",
                       "array": "a list", "object": "an object"}.get(expected, expected))
        found = json.dumps(value) if isinstance(value, (bool, int, float, str)) or value is None \
            else _JSON_TYPES.get(type(value), "that")
        return f"{where} must be {words}, not {found}"
    if kind == "required":
        missing = [k for k in error.validator_value if k not in value]
        return f"{where} needs '{missing[0]}'" + (
            " (seconds from the start of the run)" if missing[0] == "time" else "")
    if kind in ("minimum", "maximum"):
        sign = ">=" if kind == "minimum" else "<="
        return f"{where} must be {sign} {error.validator_value:g}, not {value:g}"
    if kind == "minProperties":
        return f"{where} sets no input"
    if kind == "maxItems":
        return f"{where} has more than {error.validator_value:,} events"
    return f"{where}: {error.message}"


def _validate(data: object, mission: Mission, name: str) -> None:
    from jsonschema import Draft202012Validator

    validator = Draft202012Validator(mission_schema(mission))
    # the first MAX_PROBLEMS only, never a list of all: each error keeps its part of the
    # document, and a 4 MB file of bad events peaked at 585 MB
    errors = heapq.nsmallest(MAX_PROBLEMS, validator.iter_errors(data),
                             key=lambda e: (len(e.absolute_path),
                                            [str(p) for p in e.absolute_path]))
    if errors:
        raise ScenarioError("\n".join(f"{name}: {_problem(e, mission)}" for e in errors))


def _fixed(inputs: Iterable[Input], initial: Inputs) -> dict[str, Value]:
    """The initial value of every input the scenario or the mission fixes."""
    fixed: dict[str, Value] = {}
    for i in inputs:
        value = initial.get(i.name, i.initial)
        if value is not None:
            fixed[i.name] = value
    return fixed


def _contradictions(mission: Mission, initial: Inputs, name: str) -> list[str]:
    """Initial values the mission rules out: another declared initial value, or an initial
    assumption that is false once every input it names is fixed."""
    problems = []
    for i in mission.inputs:
        if i.name in initial and i.initial is not None and initial[i.name] != i.initial:
            problems.append(f"{name}: initial.{i.name} is {json.dumps(initial[i.name])}, but the "
                            f"mission starts it at {json.dumps(i.initial)} ({i.span.file}:"
                            f"{i.span.line}); leave it out of 'initial' or change the mission")
    fixed = _fixed(mission.inputs, initial)

    def leaf(atom: fm.Atom | fm.Compare, primed: bool) -> bool:
        if isinstance(atom, fm.Compare):
            return (fixed[atom.name] == atom.value) == (atom.op == "==")
        return bool(fixed[atom.name])

    for clause in mission.assumptions:
        names = {a.name for a in fm.atoms(clause.body)}
        if clause.kind is ClauseKind.INIT and names & set(initial) and names <= set(fixed) \
                and not fm.evaluate(clause.body, leaf):
            keys = ", ".join(f"initial.{n}" for n in sorted(names & set(initial)))
            problems.append(f"{name}: {keys} contradicts the assumption "
                            f"'{' '.join(clause.text.split())}' ({clause.span.file}:"
                            f"{clause.span.line})")
    return problems


def load_scenario(path: Path, mission: Mission) -> ScenarioEnvironment:
    """Read and validate a scenario JSON file (format: `scenario.schema.json`)."""
    name = str(path)
    try:
        text = read_text(path, MAX_FILE_BYTES, "scenario")
    except SourceError as exc:
        raise ScenarioError(f"{exc} (cannot read the scenario)") from None
    data = _parse(text, name)
    _validate(data, mission, name)
    assert isinstance(data, dict)  # the schema says so
    initial: Inputs = dict(data.get("initial", {}))
    problems = _contradictions(mission, initial, name)
    if problems:
        raise ScenarioError("\n".join(problems[:MAX_PROBLEMS]))
    defaults = {i.name: (i.initial if i.initial is not None else i.domain[0])
                for i in mission.inputs}
    timed = sorted(((float(e["time"]), line, dict(e["set"])) for e, line in
                    zip(data.get("events", []), _event_lines(text), strict=True)),
                   key=lambda e: (e[0], e[1]))
    return ScenarioEnvironment({**defaults, **initial}, [(t, values) for t, _, values in timed],
                               name, tuple(line for _, line, _ in timed))
