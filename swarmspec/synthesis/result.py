"""What synthesis returns: a verdict, a strategy or an explanation, sizes and timings."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from swarmspec.mission import Clause
from swarmspec.synthesis.strategy import Strategy


class InternalError(RuntimeError):
    """The two encodings of the game disagree: a bug in swarmspec."""


class GameTooLarge(ValueError):
    """The explicit back end was asked for a game it would have to list in full."""


@dataclass(frozen=True)
class Explanation:
    kind: str
    """'start-missing', 'init-guarantee', 'safety', 'liveness' or 'no-start'."""
    message: str
    core: tuple[Clause, ...] = ()
    """A minimal set of guarantees that is already unrealizable."""


@dataclass(frozen=True)
class SynthesisResult:
    realizable: bool
    strategy: Strategy | None
    states: int
    edges: int
    timings: dict[str, float] = field(default_factory=dict)
    explanation: Explanation | None = None
    backend: str = "bdd"
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def strategy_nodes(self) -> int:
        if self.strategy is not None:
            return self.strategy.size
        return int(self.details.get("tulip_strategy_nodes", 0))
