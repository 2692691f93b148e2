"""Checks on the abstract word: letters s_0 s_1 ... with the inputs e_k read when s_k
was chosen.

  * record: the run record is well formed and belongs to the mission;
  * start, init: the `start` statement and the init guarantees on letter 0;
  * assumptions: init assumptions and declared initial input values on
    letter 0, safety assumptions on every transition. From the first
    transition whose inputs break an assumption on, a violated guarantee is
    reported with severity "excused" and does not fail the run (GR(1): no
    obligation);
  * safety: safety guarantees on every transition k -> k+1 (`next` refers to
    letter k+1; a body without `next` is checked on every letter);
  * only: the `only ... in ...` rules on every letter;
  * liveness: visits (reached letters where the body holds) and the longest
    gap, in steps and seconds, counting the stretch before the first and after
    the last visit.

Liveness with zero visits: `require_liveness=True` fails it, `False` only
reports it, and the default `None` fails it when the run has at least
`liveness_horizon(mission)` moves (letters whose abstract state differs from
the previous one, so that a controller re-choosing the state it is in does not
count; the horizon is the number of abstract states, free cells x formations:
a run that long without a visit cannot be excused as "too short"); shorter
runs get a warning. Liveness is never required when an assumption was broken
or a liveness assumption was never visited.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarmspec.mission import Clause, ClauseKind, Mission
from swarmspec.monitor.report import EXCUSED, FAILURE, WARNING, Findings, LivenessStat
from swarmspec.monitor.semantics import Atoms, has_next, holds, holds_where_defined
from swarmspec.record import Letter, Run


def liveness_horizon(mission: Mission) -> int:
    return len(mission.grid.free_cells()) * len(mission.formations)


def moves(word: Sequence[Letter]) -> int:
    """Letters whose (cell, formation) differs from the previous letter's."""
    return sum(1 for a, b in zip(word, word[1:], strict=False)
               if (a.cell, a.formation) != (b.cell, b.formation))


def _safety_violations(clause: Clause, atoms: Atoms, word: Sequence[Letter]) -> list[int]:
    """Steps k where the body fails (transition k -> k+1 if it has `next`, else letter k)."""
    primed = has_next(clause.body)
    last = len(word) - 1 if primed else len(word)
    bad = []
    for k in range(last):
        nxt = word[k + 1] if k + 1 < len(word) else None
        if not holds(clause.body, atoms, word[k], nxt):
            bad.append(k)
    return bad


def _letter_time(letter: Letter) -> float:
    return letter.time_reached if letter.time_reached is not None else letter.time_chosen


def _following(word: Sequence[Letter], letter: Letter) -> Letter | None:
    return word[letter.step + 1] if letter.step + 1 < len(word) else None


def _guarantee_failure(found: Findings, kind: str, step: int, message: str, time: float,
                       broken_at: int | None) -> None:
    """A violated guarantee: a failure, or excused once the inputs broke an assumption."""
    if broken_at is not None and step >= broken_at:
        found.add(kind, EXCUSED, message + " (after the inputs broke an assumption)", time,
                  step)
    else:
        found.add(kind, FAILURE, message, time, step)


# -- the record -----------------------------------------------------------------------

def check_record(mission: Mission, run: Run, found: Findings) -> bool:
    """False when the record is empty or malformed, so that the other checks would
    misread it."""
    if not run.word or len(run.times) == 0:
        found.add("record", FAILURE, "the run is empty (no letters or no samples)")
        found.row("record", "empty run")
        return False
    problems = _record_problems(mission, run)
    for p in problems:
        found.add("record", FAILURE, p)
    other = different_mission(mission, run)
    if other is not None:
        found.add("record", FAILURE, other)
    elif run.source_sha256 and mission.source_sha256 and run.source_sha256 != \
            mission.source_sha256:
        found.add("record", WARNING, "the run was recorded for a different version of the "
                                     "mission file (source_sha256 differs)")
    found.row("record", f"{len(run.word)} letters, {len(run.times)} samples, "
                        f"{run.duration:.2f} s")
    return not problems


def different_mission(mission: Mission, run: Run) -> str | None:
    """Why `mission` is not the one the run was recorded for, nor another version of its
    file (its robots, formations or inputs are not the run's), or None. A version that only
    moved regions or changed clauses is still checked, with a warning."""
    if not run.source_sha256 or run.source_sha256 == mission.source_sha256:
        return None
    robots = run.positions.shape[1] if run.positions.ndim == 3 else None
    differs = [what for what, recorded, given in (
        ("robots", robots, mission.params.robots),
        ("formations", run.formation_names, mission.formation_names),
        ("inputs", run.input_names, tuple(i.name for i in mission.inputs))) if recorded != given]
    if not differs:
        return None
    return (f"{mission.file} is not the mission this run was recorded for "
            f"({run.mission_file}): its {' and '.join(differs)} differ; give the run's "
            "mission with --mission FILE")


def _record_problems(mission: Mission, run: Run) -> list[str]:
    shape = run.positions.shape
    problems = []
    if len(shape) != 3 or shape[2] != 2 or shape[0] != len(run.times):
        problems.append(f"positions have shape {shape}, expected ({len(run.times)}, r, 2)")
    elif shape[1] != mission.params.robots:
        problems.append(f"the run has {shape[1]} robots, the mission {mission.params.robots}")
    if run.velocities.shape != run.positions.shape:
        problems.append(f"velocities have shape {run.velocities.shape}, positions {shape}")
    if len(run.times) > 1 and np.any(np.diff(run.times) <= 0):
        problems.append("sample times are not increasing")
    if not (np.all(np.isfinite(run.positions)) and np.all(np.isfinite(run.velocities))):
        problems.append("positions or velocities contain non-finite numbers")
    for k, letter in enumerate(run.word):
        if letter.step != k:
            problems.append(f"letter {k} has step number {letter.step}")
            break
    names = {i.name for i in mission.inputs}
    for letter in run.word:
        if set(letter.inputs) != names:
            problems.append(f"letter {letter.step} has inputs {sorted(letter.inputs)}, the "
                            f"mission {sorted(names)}")
            break
    unknown = {x.formation for x in run.word} - set(mission.formation_names)
    if unknown:
        problems.append(f"unknown formation(s) {', '.join(sorted(unknown))} in the word")
    return problems


# -- letter 0 -------------------------------------------------------------------------

def check_start(mission: Mission, run: Run, found: Findings) -> None:
    first, start = run.word[0], mission.start
    if first.cell not in start.cells:
        found.add("start", FAILURE, f"the run starts in cell {first.cell}; the mission starts "
                                    f"in {', '.join(map(str, start.cells))}", 0.0, 0)
    if first.formation != start.formation:
        found.add("start", FAILURE, f"the run starts in formation '{first.formation}'; the "
                                    f"mission starts in '{start.formation}'", 0.0, 0)
    found.row("start", f"cell {first.cell}, formation {first.formation}")


def check_init(mission: Mission, run: Run, found: Findings, broken_at: int | None) -> None:
    atoms = Atoms(mission)
    clauses = [c for c in mission.guarantees if c.kind is ClauseKind.INIT]
    for clause in clauses:
        if not holds(clause.body, atoms, run.word[0], None):
            _guarantee_failure(found, "init", 0, f"letter 0 breaks 'guarantee {clause.text}'",
                               0.0, broken_at)
    found.row("init", f"{len(clauses)} init guarantee(s) on letter 0")


# -- assumptions ----------------------------------------------------------------------

@dataclass(frozen=True)
class AssumptionBreak:
    step: int
    """The transition k -> k+1 (0 also for letter 0) whose inputs broke an assumption."""
    letter: int
    """The letter whose inputs broke it."""
    message: str


def assumption_breaks(mission: Mission, word: Sequence[Letter]
                      ) -> tuple[AssumptionBreak, ...]:
    """Every place the inputs break an assumption or a declared initial value, by step."""
    atoms = Atoms(mission)
    broken: list[AssumptionBreak] = []
    first = word[0]
    for inp in mission.inputs:
        if inp.initial is not None and first.inputs.get(inp.name) != inp.initial:
            broken.append(AssumptionBreak(0, 0, f"input '{inp.name}' starts as "
                                                f"{first.inputs.get(inp.name)!r}; the "
                                                f"mission declares {inp.initial!r}"))
    for clause in mission.assumptions:
        if clause.kind is ClauseKind.INIT and not holds(clause.body, atoms, first, None):
            broken.append(AssumptionBreak(0, 0, f"initial inputs {first.inputs} break "
                                                f"'assume {clause.text}'"))
        elif clause.kind is ClauseKind.SAFETY:
            for k in _safety_violations(clause, atoms, word):
                nxt = min(k + 1, len(word) - 1)
                broken.append(AssumptionBreak(k, nxt, f"inputs {word[nxt].inputs} of letter "
                                                      f"{nxt} break 'assume {clause.text}'"))
    broken.sort(key=lambda b: b.step)
    return tuple(broken)


def check_assumptions(mission: Mission, run: Run, found: Findings,
                      breaks: Sequence[AssumptionBreak]) -> None:
    word = run.word
    for b in breaks:
        found.add("assumptions", WARNING, b.message + " (no guarantee applies from here on)",
                  word[b.letter].time_chosen, b.step)
    # the recorder's own judgement, for consistency
    flagged = [x.step for x in word if not x.assumption_ok]
    mine = sorted({b.letter for b in breaks})
    if flagged and not breaks:
        found.add("assumptions", WARNING, f"the recorder flags letters {flagged[:5]} as "
                                          "breaking an assumption; the monitor finds none")
    if mine and not flagged and run.assumption_violations == 0:
        found.add("assumptions", WARNING, "the recorder flags no assumption violation; the "
                                          f"monitor finds some (letters {mine[:5]})")
    detail = (f"{len(mission.assumptions)} assumption(s) hold over {len(word)} letters"
              if not breaks else f"broken at step {breaks[0].step}: guarantees from there "
                                 "on are excused")
    found.row("assumptions", detail)


# -- every transition, every letter ---------------------------------------------------

def check_safety(mission: Mission, run: Run, found: Findings, broken_at: int | None) -> None:
    atoms, word = Atoms(mission), run.word
    clauses = [c for c in mission.guarantees if c.kind is ClauseKind.SAFETY]
    for clause in clauses:
        primed = has_next(clause.body)
        for k in _safety_violations(clause, atoms, word):
            if primed:
                a, b = word[k], word[k + 1]
                message = (f"step {k} -> {k + 1}, {a.cell} {a.formation} -> {b.cell} "
                           f"{b.formation}, breaks 'guarantee {clause.text}'")
                time = b.time_chosen
            else:
                a = word[k]
                message = (f"letter {k}, {a.cell} {a.formation} {a.inputs}, breaks "
                           f"'guarantee {clause.text}'")
                time = a.time_chosen
            _guarantee_failure(found, "safety", k, message, time, broken_at)
    found.row("safety", f"{len(clauses)} safety guarantee(s) over {len(word) - 1} steps")


def check_only(mission: Mission, run: Run, found: Findings) -> None:
    rules = mission.only
    for rule in rules:
        cells = mission.region(rule.region).cells
        for letter in run.word:
            if letter.cell in cells and letter.formation not in rule.formations:
                found.add("only", FAILURE, f"letter {letter.step} is in '{rule.region}' in "
                                           f"formation '{letter.formation}'; only "
                                           f"{', '.join(rule.formations)} allowed there",
                          letter.time_chosen, letter.step)
    found.row("only", f"{len(rules)} rule(s) on every letter")


# -- liveness -------------------------------------------------------------------------

def liveness_stats(mission: Mission, run: Run) -> tuple[LivenessStat, ...]:
    """Visits and longest gap of every liveness assumption, then every guarantee."""
    atoms, word = Atoms(mission), run.word
    reached = [x for x in word if x.time_reached is not None]
    stats = []
    for assumption, clauses in ((True, mission.assumptions), (False, mission.guarantees)):
        for clause in clauses:
            if clause.kind is not ClauseKind.LIVENESS:
                continue
            visits = [x for x in reached
                      if holds_where_defined(clause.body, atoms, x, _following(word, x))]
            # waits: from the start to the first visit, between visits, and the one at the end
            steps = np.diff([0, *[v.step for v in visits], len(word) - 1])
            waits = np.diff([0.0, *[_letter_time(v) for v in visits], run.duration])
            stats.append(LivenessStat(
                clause.text, assumption, len(visits), int(np.max(steps)), float(np.max(waits)),
                int(steps[-1]), float(waits[-1]),
                float(np.max(waits[:-1])) if visits else None))
    return tuple(stats)


def check_liveness(mission: Mission, run: Run, found: Findings, broken_at: int | None,
                   require_liveness: bool | None) -> tuple[LivenessStat, ...]:
    word = run.word
    stats = liveness_stats(mission, run)
    dead_assumption = [s for s in stats if s.assumption and s.visits == 0]
    steps = len(word) - 1
    moved = moves(word)
    horizon = liveness_horizon(mission)
    for s in stats:
        if s.assumption or s.visits:
            continue
        message = (f"'guarantee {s.text}' was never visited in {steps} steps "
                   f"({moved} moves)")
        required = require_liveness if require_liveness is not None else moved >= horizon
        if broken_at is not None:
            found.add("liveness", EXCUSED, message + " (the inputs broke an assumption)")
        elif dead_assumption:
            found.add("liveness", WARNING, message + " (a liveness assumption was never "
                                                     "met either: the swarm may be waiting "
                                                     "for the environment)")
        elif required:
            found.add("liveness", FAILURE, message)
        else:
            found.add("liveness", WARNING, message + f" (run too short to judge: fewer than "
                                                     f"{horizon} moves)")
    parts = [f"{s.text.removeprefix('always eventually ')}: {s.visits} visits, longest gap "
             f"{s.longest_gap_steps} steps / {s.longest_gap_seconds:.1f} s"
             for s in stats if not s.assumption]
    found.row("liveness", "; ".join(parts) if parts else "no liveness guarantees")
    return stats
