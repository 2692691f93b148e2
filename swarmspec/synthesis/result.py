"""What synthesis returns: a verdict, a strategy or an explanation, sizes and timings."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from swarmspec.mission import Clause
from swarmspec.synthesis.strategy import Strategy

if TYPE_CHECKING:  # the QP feasibility stage (casadi) is imported where it runs
    from swarmspec.abstraction.feasibility import Pruned
    from swarmspec.abstraction.pruning import Cause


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
class GameStats:
    """What the bdd and explicit back ends measured of the game they solved."""

    explicit_size: int
    """DFTS states x input valuations^2: what the explicit game enumerates."""
    bdd_nodes_dfts: int | None = None
    """BDD nodes of the DFTS relation (bdd back end; None before the game is built)."""
    fixpoint_rounds: int | None = None
    """Rounds over the goals until Z stopped narrowing (bdd back end)."""
    layers: tuple[int, ...] = ()
    """Per liveness guarantee, the number of Y layers at the fixpoint (bdd back end)."""
    cross_check: str | None = None
    """'agreed', 'off' or why it was skipped (bdd back end; None when it did not get that
    far)."""


@dataclass(frozen=True)
class TulipStats:
    """What the tulip back end reports besides its verdict."""

    strategy_nodes: int
    """States of TuLiP's Mealy machine, its initial state not counted (0 if none)."""


@dataclass(frozen=True)
class OmegaStats:
    """What the omega back end reports besides its verdict: BDD sizes in omega's manager."""

    transducer_nodes: int = 0
    """BDD nodes of the transducer's action (0 when none was built)."""
    action_nodes: int | None = None
    """BDD nodes of the system's action (None when no game was built: a start is missing)."""
    winning_nodes: int | None = None
    layers: tuple[int, ...] = ()
    """BDD nodes of each goal's winning iterate."""
    no_admissible_start: bool = False
    """Won vacuously: the initial assumptions exclude every start, no transducer is built."""


BackendStats = GameStats | TulipStats | OmegaStats
"""The record of the back end that ran."""


@dataclass(frozen=True)
class AbstractionStats:
    """What the QP feasibility stage and the refinement loop did to the abstraction."""

    pruned_moves: int
    """Geometrically possible moves dropped (not carried out within settle_time)."""
    feasibility_simulations: int
    feasibility_rounds: int
    """How many times the refinement loop synthesized again after dropping moves."""
    reshuffled_switches: int
    """Switches kept in which robots are re-assigned to slots."""
    recovered_switches: int
    """Of those, the switches the fixed numbering (robot i in slot i) would drop."""
    pruning: Cause | None = None
    """When the dropped moves are why the mission is unrealizable: which and the fix."""

    @staticmethod
    def of(pruned: Pruned, pruning: Cause | None = None) -> AbstractionStats:
        """The record of what the QP stage removed (`feasibility.Pruned`)."""
        return AbstractionStats(len(pruned.edges), pruned.simulations, pruned.rounds,
                                pruned.reshuffled, pruned.recovered, pruning)


@dataclass(frozen=True)
class SynthesisResult:
    realizable: bool
    strategy: Strategy | None
    states: int
    edges: int
    timings: dict[str, float] = field(default_factory=dict)
    explanation: Explanation | None = None
    backend: str = "bdd"
    stats: BackendStats | None = None
    """The back end's own record (None only for a result made by hand)."""
    abstraction: AbstractionStats | None = None
    """Written by `pipeline.synthesize`, which runs the QP stage; None from
    `synthesis.synthesize` alone."""

    @property
    def strategy_nodes(self) -> int:
        if self.strategy is not None:
            return self.strategy.size
        if isinstance(self.stats, TulipStats):
            return self.stats.strategy_nodes
        return 0

    @property
    def cross_check(self) -> str | None:
        """The bdd back end's cross-check with the explicit game (None: not reached)."""
        return self.stats.cross_check if isinstance(self.stats, GameStats) else None
