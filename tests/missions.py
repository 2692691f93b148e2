"""Random small missions for the tests (maps 3x3..5x5, regions, inputs, GR(1) clauses).

`random_mission_text(seed)` is deterministic in `seed`; `random_missions(n)`
yields (seed, Mission) for the first `n` seeds whose text passes the front end.
"""

from __future__ import annotations

import random
from collections.abc import Iterator

from swarmspec.frontend import load_text
from swarmspec.mission import Mission

FORMATIONS = {
    "line": "(-0.35, 0) (0, 0) (0.35, 0)",
    "column": "(0, -0.35) (0, 0) (0, 0.35)",
    "tri": "(0, 0.3) (-0.26, -0.15) (0.26, -0.15)",
    "wide": "(-0.5, 0) (0, 0) (0.5, 0)",
}


def _state_formula(rng: random.Random, state_atoms: list[str], input_atoms: list[str],
                   depth: int = 2) -> str:
    atoms = state_atoms + input_atoms
    if depth == 0 or rng.random() < 0.35:
        a = rng.choice(atoms)
        return f"!{a}" if rng.random() < 0.3 else a
    op = rng.choice(["&", "|", "->"])
    return (f"({_state_formula(rng, state_atoms, input_atoms, depth - 1)} {op} "
            f"{_state_formula(rng, state_atoms, input_atoms, depth - 1)})")


def random_mission_text(seed: int) -> str:
    rng = random.Random(seed)
    cols, rows = rng.randint(3, 5), rng.randint(3, 5)
    cells = [(c, r) for r in range(rows) for c in range(cols)]
    obstacles = set(rng.sample(cells, rng.randint(0, len(cells) // 4)))
    free = [c for c in cells if c not in obstacles]
    home = rng.choice(free)
    obstacles.discard(home)
    goal = rng.choice(free)
    glyph = {home: "H"}
    if goal != home:
        glyph[goal] = "G"
    lines = []
    for r in reversed(range(rows)):
        lines.append("  " + " ".join(glyph.get((c, r), "#" if (c, r) in obstacles else ".")
                                      for c in range(cols)))
    forms = rng.sample(sorted(FORMATIONS), rng.randint(1, 3))
    regions = ["home"] + (["goal"] if goal != home else [])
    extra = []
    if rng.random() < 0.6:
        c1, r1 = rng.randint(0, cols - 1), rng.randint(0, rows - 1)
        c2, r2 = rng.randint(c1, cols - 1), rng.randint(r1, rows - 1)
        extra.append(f"region zone = rect ({c1},{r1}) .. ({c2},{r2})")
        regions.append("zone")
    only = []
    if len(forms) > 1 and "zone" in regions and rng.random() < 0.5:
        only.append(f"only {', '.join(rng.sample(forms, len(forms) - 1))} in zone")
    inputs, input_atoms, input_decls = [], [], []
    if rng.random() < 0.7:
        init = rng.choice([" = true", " = false", ""])
        input_decls.append(f"input alarm : bool{init}")
        inputs.append("alarm")
        input_atoms.append("alarm")
    if rng.random() < 0.4:
        init = rng.choice([" = idle", ""])
        input_decls.append(f"input mode : {{idle, search, rescue}}{init}")
        inputs.append("mode")
        input_atoms += ["mode == idle", "mode == search", "mode != rescue"]
    state_atoms = regions + forms
    start_form = rng.choice(forms)
    start = f"start home {start_form}"
    if "zone" in regions and rng.random() < 0.3:
        start = f"start zone {start_form}"  # every cell of the zone must be winning
    clauses = []
    next_inputs = [a for a in input_atoms]
    for _ in range(rng.randint(0, 2)):
        if not next_inputs:
            break
        p = _state_formula(rng, state_atoms, input_atoms, 1)
        q = rng.choice(next_inputs)
        q = f"!({q})" if rng.random() < 0.5 else f"({q})"
        clauses.append(f"assume always ({p} -> next {q})")
    if input_atoms and rng.random() < 0.3:
        clauses.append(f"assume always eventually {rng.choice(input_atoms)}")
    for _ in range(rng.randint(0, 2)):
        p = _state_formula(rng, state_atoms, input_atoms, 1)
        q = _state_formula(rng, state_atoms, [], 1)
        clauses.append(f"guarantee always ({p} -> next {q})")
    for _ in range(rng.randint(1, 3)):
        liveness = _state_formula(rng, state_atoms, input_atoms)
        clauses.append(f"guarantee always eventually {liveness}")
    if rng.random() < 0.15:
        clauses.append(f"guarantee {_state_formula(rng, state_atoms, input_atoms, 1)}")
    if rng.random() < 0.15 and input_atoms:
        clauses.append(f"assume {_state_formula(rng, [], input_atoms, 1)}")
    # G is in the legend even when the goal is the home cell (and no cell shows G): this
    # line used to test the last liveness formula, which the loop above had stored in
    # `goal`, against `home`, and a formula never equals a cell
    legend = ["  H = home", "  G = goal"]
    form_lines = [f"formation {f} = {FORMATIONS[f]}" for f in forms]
    return "\n".join([
        f"mission random_{seed}",
        f"workspace {cols} x {rows} cell 1.0",
        "map", *lines, "end",
        "legend", *legend, "end",
        *extra,
        "swarm", "  robots 3", "  radius 0.1", "  separation 0.3", "  max_speed 5.0", "end",
        *form_lines, *only, *input_decls, start, *clauses, "",
    ])


def random_missions(count: int, first_seed: int = 0) -> Iterator[tuple[int, Mission]]:
    seed, made = first_seed, 0
    while made < count:
        result = load_text(random_mission_text(seed), f"random_{seed}.swarm")
        if result.ok and result.mission is not None:
            made += 1
            yield seed, result.mission
        seed += 1
        if seed > first_seed + 20 * count:
            raise RuntimeError("the random mission generator produces too few valid missions")


# --- layout: the same mission written differently, and missions compared spans aside -----

def relayout(text: str, rng: random.Random, *, comments: bool = False) -> str:
    """`text` with other spaces between its tokens, other indentation and packed or spread
    map rows; with `comments`, also comments and blank lines wherever they are allowed.

    The tokens are the front end's own (`frontend.tokens`), so the result parses to the same
    statements; tests check that with the resolver rather than take it on trust.
    """
    from swarmspec.frontend.tokens import MAP_BLOCK, NEWLINE, lex

    lexed = lex(text)
    assert lexed is not None, "relayout needs a text that parses"
    out: list[str] = []
    previous = ""
    for token in lexed.tokens:
        if token.kind == NEWLINE:
            if comments and rng.random() < 0.3:
                out.append(rng.choice([" ", "   ", "\t"]) + "# " + rng.choice(["why", "", "x = 1"]))
            out.append("\n" * (rng.choice([1, 1, 1, 2, 3]) if comments else 1))
            if comments and rng.random() < 0.15:
                out.append(rng.choice(["", "    "]) + "# a comment line\n")
            previous = "\n"
            continue
        out.append(_space(previous, token.text, rng))
        out.append(_map_text(token.text, rng) if token.kind == MAP_BLOCK else token.text)
        previous = token.text
    return "".join(out)


def _space(previous: str, text: str, rng: random.Random) -> str:
    if previous in ("", "\n"):
        return rng.choice(["", "", " ", "  ", "\t"])
    word = previous[-1].isalnum() or previous[-1] in "_." or text[0].isalnum() or text[0] in "_."
    return rng.choice([" ", "  ", "\t", " \t "] + ([] if word else ["", ""]))


def _map_text(block: str, rng: random.Random) -> str:
    lines = block.split("\n")
    rows = []
    for row in lines[1:-1]:
        glyphs = "".join(row.split())
        sep = rng.choice(["", " ", "  "])
        rows.append(rng.choice(["", "  ", "\t"]) + sep.join(glyphs))
    return "\n".join([lines[0], *rows, lines[-1]])


def layout_free(value: object) -> object:
    """`value` (a Mission, or anything in one) with what records the layout taken out: every
    span, the source hash, and the spaces in clause texts."""
    import dataclasses

    from swarmspec.diagnostics import Span

    if isinstance(value, Span):
        return None
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {}
        for f in dataclasses.fields(value):
            item = getattr(value, f.name)
            if f.name == "source_sha256":
                continue
            if f.name == "text" and isinstance(item, str):
                item = "".join(item.split())
            out[f.name] = layout_free(item)
        return (type(value).__name__, out)
    if isinstance(value, (tuple, list)):
        return tuple(layout_free(v) for v in value)
    if isinstance(value, frozenset):
        return frozenset(layout_free(v) for v in value)
    if isinstance(value, dict):
        return {k: layout_free(v) for k, v in value.items()}
    return value


GATE_MAP = """mission gate
workspace 5 x 3 cell 1.0
map
  . . # . .
  H . . . G
  . . # . .
end
legend
  H = home
  G = goal
end
region gate = cells (2,1)
swarm
  robots 3
  radius 0.05
  separation 0.3
  max_speed 5.0
end
formation column = (0, -0.35) (0, 0) (0, 0.35)
formation line = (-0.35, 0) (0, 0) (0.35, 0)
input open : bool
input mode : {calm, busy, alarm}
start home line
"""
"""A 5 x 3 map whose middle column is a gate, with a bool input `open` and an enum `mode`:
the declarations of the gate missions of several tests, which add their own clauses."""


SMALL_MAP = """\
mission m
workspace 4 x 3 cell 1.0
map
  . . . G
  . # # .
  H . . .
end
legend
  H = home
  G = goal
end
"""
"""A 4 x 3 map with a wall, `home` and `goal`: the head of the small missions of several
tests, which add their own swarm, formations, inputs and clauses."""
