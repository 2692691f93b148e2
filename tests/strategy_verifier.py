"""An independent check of an explicit strategy, without omega or BDDs.

`verify(mission, strategy)` walks the Mealy machine over its reachable
(node, inputs the node was entered with) pairs, listing every input valuation
(so it is for small input spaces), and returns a list of problems (empty when
the strategy is correct):

- every admissible start (start cells x initial valuations allowed by the
  fixed input values and the initial assumptions) has an initial node, in the
  start formation, and satisfies the initial guarantees;
- from every node, a next valuation has a successor exactly when it keeps
  every safety assumption; the successor was entered with that valuation;
- every move is an edge of the DFTS, and keeps every safety guarantee
  (evaluated over (state, inputs, next state, next inputs));
- liveness: no cycle of the strategy graph visits every environment liveness
  assumption but misses some system liveness guarantee. Checked exactly: for
  each guarantee G, remove the nodes where G holds; no non-trivial strongly
  connected component of what is left may contain, for every environment
  liveness assumption, a node where it holds (such a component holds a cycle
  through all of them, which the environment can force while meeting its
  assumptions, and which never visits G).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import networkx as nx

from swarmspec import formula as fm
from swarmspec.abstraction.dfts import build as build_dfts
from swarmspec.mission import ClauseKind, Mission
from swarmspec.synthesis.strategy import NOT_ADMISSIBLE, Strategy

State = tuple[tuple[int, int], str]


def holds(f: fm.Formula, mission: Mission, state: State, values: Mapping[str, fm.Value],
          nstate: State | None = None, nvalues: Mapping[str, fm.Value] | None = None) -> bool:
    """Truth of a clause body; `next` switches to (nstate, nvalues)."""
    if isinstance(f, fm.Const):
        return f.value
    if isinstance(f, fm.Atom):
        if f.kind == "region":
            return state[0] in mission.region(f.name).cells
        if f.kind == "formation":
            return state[1] == f.name
        return values[f.name] is True
    if isinstance(f, fm.Compare):
        return (values[f.name] == f.value) == (f.op == "==")
    if isinstance(f, fm.Not):
        return not holds(f.operand, mission, state, values, nstate, nvalues)
    if isinstance(f, fm.Next):
        assert nstate is not None and nvalues is not None, "next in a state formula"
        return holds(f.operand, mission, nstate, nvalues)
    assert not isinstance(f, (fm.Always, fm.Eventually))
    a = holds(f.left, mission, state, values, nstate, nvalues)
    b = holds(f.right, mission, state, values, nstate, nvalues)
    if isinstance(f, fm.And):
        return a and b
    if isinstance(f, fm.Or):
        return a or b
    if isinstance(f, fm.Implies):
        return (not a) or b
    return a == b


def verify(mission: Mission, strategy: Strategy, max_problems: int = 10) -> list[str]:
    """Walk every reachable (node, inputs it was entered with) pair of the strategy."""
    problems: list[str] = []
    dfts = build_dfts(mission)
    names = [i.name for i in mission.inputs]
    if tuple(names) != strategy.input_names:
        return [f"input order {strategy.input_names} != {names}"]
    domains = [i.domain for i in mission.inputs]
    valuations = list(itertools.product(*(range(len(d)) for d in domains)))
    vals = {v: dict(zip(names, (d[k] for d, k in zip(domains, v, strict=True)), strict=True))
            for v in valuations}
    env_safety = [c.body for c in mission.assumptions if c.kind is ClauseKind.SAFETY]
    sys_safety = [c.body for c in mission.guarantees if c.kind is ClauseKind.SAFETY]
    init_assume = [c.body for c in mission.assumptions if c.kind is ClauseKind.INIT]
    init_guar = [c.body for c in mission.guarantees if c.kind is ClauseKind.INIT]
    env_live = [c.body for c in mission.assumptions if c.kind is ClauseKind.LIVENESS]
    sys_live = [c.body for c in mission.guarantees if c.kind is ClauseKind.LIVENESS]

    # initial nodes
    f0 = mission.start.formation
    pairs: list[tuple[int, tuple[int, ...]]] = []
    for cell in mission.start.cells:
        for v in valuations:
            values = vals[v]
            node = strategy.initial_node(cell, v)
            admissible = not any(i.initial is not None and values[i.name] != i.initial
                                 for i in mission.inputs) and all(
                holds(a, mission, (cell, f0), values) for a in init_assume)
            if not admissible:
                if node is not None:
                    problems.append(f"initial node for inadmissible start {cell} {values}")
                continue
            if node is None:
                problems.append(f"no initial node for start {cell} valuation {values}")
                continue
            if strategy.outputs[node] != (cell, f0):
                problems.append(f"initial node {node} is {strategy.outputs[node]}")
            if not all(holds(g, mission, (cell, f0), values) for g in init_guar):
                problems.append(f"an initial guarantee fails at start {cell} {values}")
            pairs.append((node, v))

    # transitions, over the reachable (node, entered valuation) pairs
    graph = nx.DiGraph()
    seen = set(pairs)
    graph.add_nodes_from(pairs)
    while pairs:
        n, v = pairs.pop()
        state, values = strategy.outputs[n], vals[v]
        for w in valuations:
            nvalues = vals[w]
            admissible = all(holds(a, mission, state, values, state, nvalues)
                             for a in env_safety)
            m = strategy.next_node(n, v, w)
            if not admissible:
                if m != NOT_ADMISSIBLE:
                    problems.append(f"node {n}: successor for inadmissible valuation {nvalues}")
                continue
            if m == NOT_ADMISSIBLE or not 0 <= m < strategy.size:
                problems.append(f"node {n} {state}: no successor for admissible {nvalues}")
                continue
            nstate = strategy.outputs[m]
            if not dfts.has_edge(state, nstate):
                problems.append(f"node {n}: {state} -> {nstate} is not a DFTS edge")
            for g in sys_safety:
                if not holds(g, mission, state, values, nstate, nvalues):
                    problems.append(f"node {n}: {state} -> {nstate} breaks {fm.to_text(g)}")
            graph.add_edge((n, v), (m, w))
            if (m, w) not in seen:
                seen.add((m, w))
                pairs.append((m, w))
        if len(problems) >= max_problems:
            return problems

    # liveness
    def true_at(f: fm.Formula, pair: tuple[int, tuple[int, ...]]) -> bool:
        return holds(f, mission, strategy.outputs[pair[0]], vals[pair[1]])

    env_sets = [{p for p in graph if true_at(j, p)} for j in env_live]
    for g in sys_live:
        rest = graph.subgraph([p for p in graph if not true_at(g, p)])
        for comp in nx.strongly_connected_components(rest):
            nontrivial = len(comp) > 1 or any(rest.has_edge(p, p) for p in comp)
            if nontrivial and all(comp & s for s in env_sets):
                problems.append(f"a cycle through nodes {sorted(comp)[:5]}... meets every "
                                f"assumption but never visits {fm.to_text(g)}")
                break
    return problems


def verify_walks(mission: Mission, strategy: Strategy, walks: int = 20, steps: int = 200,
                 seed: int = 0) -> list[str]:
    """A sampled check for input spaces too large to list: random runs of the strategy in
    which the environment picks admissible inputs (and now and then tries an inadmissible
    one); every move must be a DFTS edge that keeps the safety guarantees, every admissible
    choice must have a successor and every inadmissible one none. (No liveness check.)"""
    import random

    rng = random.Random(seed)
    problems: list[str] = []
    dfts = build_dfts(mission)
    names = [i.name for i in mission.inputs]
    domains = [i.domain for i in mission.inputs]
    env_safety = [c.body for c in mission.assumptions if c.kind is ClauseKind.SAFETY]
    sys_safety = [c.body for c in mission.guarantees if c.kind is ClauseKind.SAFETY]

    def values(v: tuple[int, ...]) -> dict[str, fm.Value]:
        return dict(zip(names, (d[k] for d, k in zip(domains, v, strict=True)), strict=True))

    for _ in range(walks):
        cell = rng.choice(sorted(mission.start.cells))
        starts = strategy.initial_valuations(cell)
        if not starts:
            continue
        v = rng.choice(starts)
        node = strategy.initial_node(cell, v)
        assert node is not None
        for _ in range(steps):
            state = strategy.outputs[node]
            w = tuple(rng.randrange(len(d)) for d in domains)
            admissible = all(holds(a, mission, state, values(v), state, values(w))
                             for a in env_safety)
            m = strategy.next_node(node, v, w)
            if admissible != (m != NOT_ADMISSIBLE):
                problems.append(f"node {node}: admissible {admissible} for {values(w)}, "
                                f"successor {m}")
                break
            if not admissible:
                choices = strategy.admissible(node, v)
                if not choices:
                    break
                w = rng.choice(choices)
                m = strategy.next_node(node, v, w)
            nstate = strategy.outputs[m]
            if not dfts.has_edge(state, nstate):
                problems.append(f"node {node}: {state} -> {nstate} is not a DFTS edge")
            for g in sys_safety:
                if not holds(g, mission, state, values(v), nstate, values(w)):
                    problems.append(f"node {node}: {state} -> {nstate} breaks {fm.to_text(g)}")
            node, v = m, w
            if problems:
                return problems
    return problems
