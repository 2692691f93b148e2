"""The explicit strategy: a Mealy machine over abstract states whose moves read the inputs
through shared decision tables.

Produced by synthesis (`extract.py`), consumed by the code generator, the
simulator, graph export and the strategy verifier. Plain data, no BDDs.

A node is a reachable pair (abstract state, goal being pursued). At the end
of an abstract step the environment picks the next input valuation; the
controller follows `moves[node]`, a *reference* (see `controller.program`):
a node, NOT_ADMISSIBLE (the inputs break a safety assumption), or a choice
that tests one input, as the node was entered with it (ENTERED) or as it is
now (NEW), and goes on with the reference for its value. Only the inputs that
matter at a node are tested, so the tables do not grow as 2^k per node for k
bool inputs. `starts` gives the reference over the initial inputs per start
cell.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmspec.controller.program import ENTERED as ENTERED
from swarmspec.controller.program import NEW as NEW
from swarmspec.controller.program import NOT_ADMISSIBLE as NOT_ADMISSIBLE
from swarmspec.controller.program import (
    Cell,
    Choice,
    State,
    Valuation,
    admissible,
    choice_index,
    follow,
)
from swarmspec.formula import Value


@dataclass(frozen=True)
class Strategy:
    input_names: tuple[str, ...]
    input_domains: tuple[tuple[Value, ...], ...]

    outputs: tuple[State, ...]
    """Node -> the abstract state it holds."""

    goals: tuple[int, ...]
    """Node -> index of the liveness guarantee being pursued (0 if there is none)."""

    moves: tuple[int, ...]
    """Node -> the reference its move follows."""

    choices: tuple[Choice, ...]
    """The decision table the references point into."""

    starts: tuple[tuple[Cell, int], ...]
    """(start cell, reference over the initial inputs), sorted by cell."""

    @property
    def size(self) -> int:
        return len(self.outputs)

    def valuation(self, values: dict[str, Value]) -> Valuation:
        """Input name -> value, as indices into the domains."""
        return tuple(d.index(values[n]) for n, d in zip(self.input_names, self.input_domains,
                                                         strict=True))

    def values(self, valuation: Valuation) -> dict[str, Value]:
        return {n: d[v] for n, d, v in zip(self.input_names, self.input_domains, valuation,
                                           strict=True)}

    def start_ref(self, cell: Cell) -> int:
        return next((ref for c, ref in self.starts if c == cell), NOT_ADMISSIBLE)

    def initial_node(self, cell: Cell, valuation: Valuation) -> int | None:
        node = follow(self.choices, self.start_ref(cell), None, valuation)
        return None if node == NOT_ADMISSIBLE else node

    def next_node(self, node: int, entered: Valuation, valuation: Valuation) -> int:
        return follow(self.choices, self.moves[node], entered, valuation)

    def admissible(self, node: int, entered: Valuation) -> list[Valuation]:
        """The new inputs with a successor from `node` (entered with `entered`)."""
        return admissible(self.choices, self.moves[node], entered, self.input_domains)

    def initial_valuations(self, cell: Cell) -> list[Valuation]:
        """The initial inputs with a start node in `cell`."""
        return admissible(self.choices, self.start_ref(cell), None, self.input_domains)

    @property
    def initial(self) -> tuple[tuple[Cell, int], ...]:
        """(start cell, node) for every node some admissible start begins in."""
        out: list[tuple[Cell, int]] = []
        for cell, ref in self.starts:
            for node in self.targets(ref):
                out.append((cell, node))
        return tuple(out)

    def targets(self, ref: int) -> tuple[int, ...]:
        """The nodes a reference can lead to, in the order the table lists them."""
        seen: dict[int, None] = {}
        stack = [ref]
        done: set[int] = set()
        while stack:
            r = stack.pop()
            if r in done:
                continue
            done.add(r)
            if r >= 0:
                seen[r] = None
            elif (index := choice_index(r)) is not None:
                stack.extend(reversed(self.choices[index][2]))
        return tuple(seen)

    def successors(self, node: int) -> tuple[int, ...]:
        """The nodes `node` can move to."""
        return self.targets(self.moves[node])
