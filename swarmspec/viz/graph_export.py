"""DOT and JSON views of the DFTS and of a strategy (`swarmspec graph`).

The JSON forms are stable: keys sorted, nodes numbered in a fixed order,
lists sorted; they are documented in docs/semantics.md.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from typing import Any

from swarmspec.abstraction.dfts import Dfts
from swarmspec.abstraction.feasibility import FailureReason
from swarmspec.controller.program import State, choice_index
from swarmspec.mission import Mission
from swarmspec.synthesis.strategy import ENTERED, NEW, NOT_ADMISSIBLE, Strategy

JSON_VERSION = 1
"""Version of the DFTS JSON."""
STRATEGY_JSON_VERSION = 2
"""Version of the strategy JSON (2: moves read the inputs through decision tables)."""


PrunedEdge = tuple[State, State, str, FailureReason]
"""(from state, to state, action, the QP stage's reason)."""


def dfts_data(dfts: Dfts, pruned: Sequence[PrunedEdge] | None = None) -> dict[str, Any]:
    """The DFTS as data; with `pruned`, also the moves the QP stage dropped
    (`pruned_edges`, between states that exist)."""
    grid = dfts.mission.grid
    states = sorted(dfts.states(), key=lambda s: (s[0][1], s[0][0],
                                                  dfts.formations.index(s[1])))
    ids = {s: i for i, s in enumerate(states)}
    nodes = [{"id": i, "cell": list(cell), "formation": f,
              "center": [round(v, 9) for v in grid.center(cell)],
              "labels": list(dfts.labels((cell, f)))} for i, (cell, f) in enumerate(states)]
    edges = [{"from": ids[s], "to": ids[t], "action": a}
             for s in states for a, t in dfts.successors(s)]
    data = {"kind": "dfts", "version": JSON_VERSION, "mission": dfts.mission.name,
            "columns": grid.columns, "rows": grid.rows, "cell_size": grid.cell_size,
            "formations": {f.name: [list(o) for o in f.offsets]
                           for f in dfts.mission.formations},
            "states": nodes, "edges": edges}
    if pruned is not None:
        data["pruned_edges"] = [{"from": ids[a], "to": ids[b], "action": action,
                                 "reason": reason}
                                for a, b, action, reason in pruned if a in ids and b in ids]
    return data


def strategy_data(mission: Mission, strategy: Strategy) -> dict[str, Any]:
    nodes = [{"id": i, "cell": list(strategy.outputs[i][0]), "formation": strategy.outputs[i][1],
              "goal": strategy.goals[i], "move": strategy.moves[i],
              "successors": list(strategy.successors(i))} for i in range(strategy.size)]
    return {"kind": "strategy", "version": STRATEGY_JSON_VERSION, "mission": mission.name,
            "inputs": list(strategy.input_names),
            "domains": [list(d) for d in strategy.input_domains],
            "not_admissible": NOT_ADMISSIBLE, "entered": ENTERED, "new": NEW,
            "starts": [{"cell": list(c), "ref": ref} for c, ref in strategy.starts],
            "choices": [[k, when, list(children)] for k, when, children in strategy.choices],
            "nodes": nodes}


def paths(strategy: Strategy, ref: int, tests: tuple[str, ...] = ()
          ) -> Iterator[tuple[int, tuple[str, ...]]]:
    """(target, the tests on the way) for every path of a reference's decision diagram;
    `x` is an input as the node was entered with it, `x'` its new value."""
    index = choice_index(ref)
    if index is None:  # a node or NOT_ADMISSIBLE
        yield ref, tests
        return
    k, when, children = strategy.choices[index]
    name = strategy.input_names[k] + ("'" if when == NEW else "")
    for value, child in zip(strategy.input_domains[k], children, strict=True):
        yield from paths(strategy, child, (*tests, f"{name}={value}"))


def to_json(data: dict[str, Any]) -> str:
    return json.dumps(data, sort_keys=True, indent=1)


def _q(text: str) -> str:
    return '"' + text.replace('"', '\\"') + '"'


def dfts_dot(dfts: Dfts, pruned: Sequence[PrunedEdge] | None = None) -> str:
    """DOT text; pruned moves (with `pruned`) are dashed red edges labelled with the QP
    stage's reason."""
    data = dfts_data(dfts, pruned)
    lines = [f"digraph {_q('dfts ' + data['mission'])} {{", "  node [shape=box];"]
    for n in data["states"]:
        label = f"({n['cell'][0]},{n['cell'][1]}) {n['formation']}\\n{' '.join(n['labels'])}"
        lines.append(f"  s{n['id']} [label={_q(label)}];")
    for e in data["edges"]:
        if e["from"] != e["to"]:
            lines.append(f"  s{e['from']} -> s{e['to']} [label={_q(e['action'])}];")
    for e in data.get("pruned_edges", []):
        label = f"{e['action']} (pruned: {e['reason']})"
        lines.append(f"  s{e['from']} -> s{e['to']} [label={_q(label)}, style=dashed, "
                     "color=red, fontcolor=red];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def strategy_dot(mission: Mission, strategy: Strategy, max_labels: int = 4) -> str:
    """Nodes and moves; each edge is labelled with the input tests that lead along it (or
    their number, beyond `max_labels`)."""
    lines = [f"digraph {_q('strategy ' + mission.name)} {{", "  node [shape=box];"]
    inits = {n for _, n in strategy.initial}
    for i in range(strategy.size):
        (c, r), f = strategy.outputs[i]
        label = f"{i}: ({c},{r}) {f}\\ngoal {strategy.goals[i]}"
        style = ", peripheries=2" if i in inits else ""
        lines.append(f"  n{i} [label={_q(label)}{style}];")
    for i in range(strategy.size):
        cases: dict[int, list[str]] = {}
        for target, tests in paths(strategy, strategy.moves[i]):
            if target != NOT_ADMISSIBLE:
                cases.setdefault(target, []).append(" & ".join(tests) or "always")
        for j, texts in cases.items():
            text = " | ".join(texts) if len(texts) <= max_labels else f"{len(texts)} cases"
            lines.append(f"  n{i} -> n{j} [label={_q(text)}];")
    lines.append("}")
    return "\n".join(lines) + "\n"
