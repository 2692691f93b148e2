"""The part of dd's BDD interface swarmspec calls, as protocols (after dd's `dd/_abc.py`).

`dd.cudd` carries no type information (a compiled module, untyped to mypy):
`bdd_game.cudd()` hands it on as a `Cudd`, and its managers and nodes are read through
`Manager` and `Node`. Only what swarmspec and its tests call is declared (omega's automata
hold nodes of the same kind, over a manager of their own).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from typing import Protocol


class Node(Protocol):
    """A BDD node (dd's `Function`): a Boolean function in one manager."""

    @property
    def bdd(self) -> Manager:
        """The manager the node belongs to."""

    def __invert__(self) -> Node: ...

    def __and__(self, other: Node) -> Node: ...

    def __or__(self, other: Node) -> Node: ...

    def equiv(self, other: Node) -> Node:
        """The function `self <=> other` (a node; `==` compares the functions)."""

    def __eq__(self, other: object) -> bool:
        """Whether both are the same function (nodes of one manager are canonical)."""

    def __ne__(self, other: object) -> bool: ...

    def __hash__(self) -> int: ...

    def __len__(self) -> int:
        """The number of BDD nodes reachable from this one."""


class Manager(Protocol):
    """A BDD manager (dd's `BDD`): the variables, the constants and the operations."""

    @property
    def vars(self) -> Collection[str]:
        """The declared variables (bit names)."""

    @property
    def true(self) -> Node: ...

    @property
    def false(self) -> Node: ...

    def configure(self, **kw: object) -> dict[str, object]:
        """Read the parameters (returned), then apply `kw` (e.g. `reordering=False`)."""

    def declare(self, *variables: str) -> None:
        """Add the variables, in order, below those already declared."""

    def var(self, var: str) -> Node: ...

    def level_of_var(self, var: str) -> int: ...

    def support(self, u: Node) -> set[str]:
        """The variables `u` depends on."""

    def let(self, definitions: Mapping[str, bool] | Mapping[str, str], u: Node) -> Node:
        """`u` with variables fixed to values, or renamed to other variables."""

    def exist(self, variables: Iterable[str], u: Node) -> Node: ...

    def count(self, u: Node, nvars: int | None = None) -> int:
        """The number of models of `u` over `nvars` variables (default: its support)."""

    def cube(self, dvars: Mapping[str, bool]) -> Node:
        """The conjunction of the literals in `dvars`."""

    def ite(self, g: Node, u: Node, v: Node) -> Node:
        """If `g` then `u` else `v`."""

    def copy(self, u: Node, other: Manager) -> Node:
        """`u` copied into the manager `other` (same variable names)."""


class Cudd(Protocol):
    """The `dd.cudd` module: its manager class and the fused quantifications."""

    def BDD(self, memory_estimate: int | None = None,
            initial_cache_size: int | None = None) -> Manager:
        """A new CUDD manager."""

    def and_exists(self, u: Node, v: Node, qvars: Iterable[str]) -> Node:
        """`exist qvars. u & v`, in one pass."""

    def or_forall(self, u: Node, v: Node, qvars: Iterable[str]) -> Node:
        """`forall qvars. u | v`, in one pass."""
