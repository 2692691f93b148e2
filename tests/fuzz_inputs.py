"""Hostile inputs for the fuzzers: mutated specs, edge numbers, deep nesting, random bytes and
grammar-built missions. Each generator takes a `random.Random`, so the same seed gives the
same input: the suite draws the generator from Hypothesis (`st.randoms()`), and the long
campaign (`benchmarks/fuzz.py`) from a seeded stream.
"""

from __future__ import annotations

import random
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.swarm"))
SPEC_TEXTS = [p.read_text("utf-8") for p in SPECS]

TOKENS = [
    "mission", "workspace", "x", "cell", "map", "end", "legend", "region", "cells", "rect",
    "swarm", "formation", "only", "in", "input", "bool", "define", "start", "assume",
    "guarantee", "control", "robots", "radius", "separation", "mu", "settle_time",
    "always", "eventually", "next", "X", "G", "F", "[]", "<>", "!", "not", "&", "and", "|",
    "or", "->", "<->", "==", "!=", "=", "(", ")", "{", "}", ",", ":", "..", "#", ".", "true",
    "false", "home", "goal", "obstacle", "line", "battery", "class", "None", "__import__",
    "0", "1", "-0.35", "1e999", "3", "0.5", "H", "G", "\n", "\n", "\n", " ", " ", "\t", "\r\n",
    "\uff13", "\u0430", "\u2028", "\x00",
]

EDGE_NUMBERS = ["0", "-0", "-1", "1e-300", "1e300", "1e999", "-1e999", "0.001", "0.0009",
                "1000", "1000.0001", "3", "0.5", ".5", "5.", "256", "257", "100", "101", "1e5",
                "3600", "3600.1", "0.1", "0.09", "1e6", "1e6.5", "4294967296", "1000000"]

_NUMBER = re.compile(r"(?<![A-Za-z_0-9.])[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def _random_text(rng: random.Random, size: int) -> str:
    alphabet = "abcxyz_019 ()#.=,:{}&|!-<>\n\t\u00e9\u0430\uff13\u2028"
    return "".join(rng.choice(alphabet) for _ in range(size))


def mutate(rng: random.Random, text: str, mutations: int) -> str:
    """`text` with `mutations` random edits: deletions, insertions, replacements (of tokens
    or random characters), and duplicated, dropped or swapped lines."""
    for _ in range(mutations):
        op = rng.choice(["delete", "insert", "replace", "duplicate_line", "drop_line",
                         "swap_lines"])
        at = rng.randint(0, len(text))
        if op == "delete":
            text = text[:at] + text[at + rng.randint(1, 30):]
        elif op in ("insert", "replace"):
            payload = rng.choice(TOKENS) if rng.random() < 0.7 else _random_text(
                rng, rng.randint(0, 5))
            cut = at + (len(payload) if op == "replace" else 0)
            text = text[:at] + payload + text[cut:]
        else:
            lines = text.split("\n")
            k = rng.randrange(len(lines))
            if op == "duplicate_line":
                lines.insert(k, lines[k])
            elif op == "drop_line":
                del lines[k]
            else:
                j = rng.randrange(len(lines))
                lines[k], lines[j] = lines[j], lines[k]
            text = "\n".join(lines)
    return text


def mutated_spec(rng: random.Random) -> str:
    return mutate(rng, rng.choice(SPEC_TEXTS), rng.randint(1, 4))


def edge_numbers(rng: random.Random) -> str:
    """A spec with one to three of its numbers replaced by an edge value."""
    text = rng.choice(SPEC_TEXTS)
    for _ in range(rng.randint(1, 3)):
        found = list(_NUMBER.finditer(text))
        m = rng.choice(found)
        text = text[:m.start()] + rng.choice(EDGE_NUMBERS) + text[m.end():]
    return text


def deep_nesting(rng: random.Random) -> str:
    """A spec with one absurdly nested formula, region, define chain or block."""
    depth = rng.choice([50, 99, 100, 101, 200, 1_000, 10_000, 100_000])
    kind = rng.choice(["parens", "not", "next", "chain", "region", "defines", "regions",
                       "unclosed"])
    body = {
        "parens": "guarantee always " + "(" * depth + "home" + ")" * depth,
        "not": "guarantee always " + "!" * depth + "home",
        "next": "guarantee always (" + "next " * depth + "home)",
        "chain": "guarantee always " + " & ".join(["home"] * depth),
        "region": "region deep = " + "!" * depth + "home",
        "defines": "\n".join([f"define q{k} = q{k + 1} | home" for k in range(min(depth, 5000))]
                             + [f"define q{min(depth, 5000)} = home",
                                "guarantee always eventually q0"]),
        "regions": "\n".join([f"region z{k} = z{k + 1} | home" for k in range(min(depth, 5000))]
                             + [f"region z{min(depth, 5000)} = home"]),
        "unclosed": "guarantee always " + "(" * depth,
    }[kind]
    return rng.choice(SPEC_TEXTS) + body + "\n"


def random_bytes(rng: random.Random) -> bytes:
    size = rng.choice([0, 1, 10, 100, 1000, 5000])
    if rng.random() < 0.5:  # text-like bytes get further into the parser
        return _random_text(rng, size).encode("utf-8", "surrogatepass")
    return bytes(rng.randrange(256) for _ in range(size))


def _num(rng: random.Random, lo: float, hi: float, sane: bool) -> str:
    """A number for a mission: within [lo, hi] if `sane`, else often an edge value."""
    roll = rng.random()
    if sane or roll < 0.6:
        return f"{rng.uniform(lo, hi):.3g}"
    if roll < 0.9:
        return rng.choice(EDGE_NUMBERS)
    return repr(rng.uniform(-1e308, 1e308) * rng.choice([1, 1e-300]))


def _formations(rng: random.Random, robots: int, sane: bool) -> list[str]:
    lines = []
    for k in range(rng.randint(1, 3)):
        # sane: a line of robots 0.32 m apart (separation <= 0.3), turned by k x 90 degrees
        line = [(0.32 * (i - (robots - 1) / 2), 0.0) for i in range(robots)]
        offsets = " ".join(f"({x:.3g}, {y:.3g})" if k % 2 == 0 else f"({y:.3g}, {x:.3g})"
                           for x, y in line) if sane else \
            " ".join(f"({_num(rng, -0.3, 0.3, sane)}, {_num(rng, -0.3, 0.3, sane)})"
                     for _ in range(robots))
        lines.append(f"formation f{k} = {offsets}")
    return lines


_CONTROL = {"settle_time": (2, 6), "mu": (1.2, 3), "goal_tolerance": (0.05, 0.2),
            "formation_tolerance": (0.05, 0.2), "polygon_sides": (8, 24),
            "slack_weight": (0, 20), "max_barrier_rate": (5, 30)}


def grammar_mission(rng: random.Random, sane: bool = False) -> str:
    """A mission that follows the grammar, statement by statement: a random map, swarm,
    formations, inputs (up to 11; enumerated ones up to 6 values), a chain of doubling
    defines, and control keys; its numbers hostile unless `sane` (then most lint clean)."""
    columns, rows = rng.randint(1, 7), rng.randint(1, 5)
    grid = [[rng.choice(".....#") for _ in range(columns)] for _ in range(rows)]
    grid[-1][0], grid[0][-1] = "H", "G"
    robots = rng.randint(1, 3)
    shown_robots = robots if sane else rng.choice([robots, robots, 0, 1000])
    lines = ["mission fuzz", f"workspace {columns} x {rows} cell {_num(rng, 0.8, 3, sane)}",
             "map", *("  " + " ".join(row) for row in grid), "end",
             "legend", "  H = home", "  G = goal" if (columns, rows) != (1, 1) else "", "end",
             "swarm", f"  robots {shown_robots}", f"  radius {_num(rng, 0.01, 0.05, sane)}",
             f"  separation {_num(rng, 0.15, 0.3, sane)}",
             f"  max_speed {_num(rng, 1, 6, sane)}", "end", *_formations(rng, robots, sane)]
    for k in range(rng.randint(0, 4 if sane else 11)):
        size = rng.randint(1, 6)
        lines.append(f"input i{k} : bool" if size <= 2 else
                     f"input i{k} : {{{', '.join(f'v{j}' for j in range(size))}}}")
    depth = rng.randint(0, 11 if sane else 16)
    lines += ["define d0 = goal",
              *(f"define d{k} = d{k - 1} & d{k - 1}" for k in range(1, depth + 1)),
              "start home f0", f"guarantee always eventually d{depth}",
              "guarantee always !obstacle", "control"]
    for key in rng.sample(sorted(_CONTROL), rng.randint(0, 4)):
        value = _num(rng, *_CONTROL[key], sane)
        lines.append(f"  {key} {round(float(value)) if key == 'polygon_sides' and sane else value}")
    lines.append("end")
    return "\n".join(lines) + "\n"


def _many_robots(paper: str, robots: int) -> str:
    """The paper's mission with `robots` robots, each formation a line of them 0.3 m apart."""
    text = paper.replace("robots 3", f"robots {robots}")
    for name in ("horizon ", "vertical", "triangle"):
        start = text.index(f"formation {name}")
        end = text.index("\n", start)
        line = " ".join(f"({0.3 * (k - (robots - 1) / 2):.2f}, 0)" for k in range(robots))
        text = text[:start] + f"formation {name.strip()} = {line}" + text[end:]
    return text


def listed_cases() -> dict[str, str]:
    """The hostile inputs issue 12 lists, each once (by name)."""
    paper = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
    line = "(-0.35, 0) (0, 0) (0.35, 0)"
    doubling = "".join(f"define d{k} = d{k - 1} & d{k - 1}\n" for k in range(1, 26))
    return {
        "doubling defines, 25 levels": paper + "define d0 = home\n" + doubling
        + "guarantee always eventually d25\n",
        "cell 1e-300": paper.replace("cell 1.0", "cell 1e-300"),
        "cell 1e300": paper.replace("cell 1.0", "cell 1e300"),
        "offsets 1e300": paper.replace(line, "(-1e300, 0) (0, 0) (1e300, 0)"),
        "offsets 1e5": paper.replace(line, "(-1e5, 0) (0, 0) (1e5, 0)"),
        "polygon_sides 1000000": paper.replace("slack_weight 10", "slack_weight 10\n"
                                               "  polygon_sides 1000000"),
        "robots 1000": _many_robots(paper, 1000),
        "9 bool inputs": paper.replace("input battery : bool = true", "input battery : bool"
                                       " = true\n" + "".join(f"input b{k} : bool\n"
                                                             for k in range(8))),
        "12 bool inputs": paper.replace("input battery : bool = true", "input battery : bool"
                                        " = true\n" + "".join(f"input b{k} : bool\n"
                                                              for k in range(11))),
        "enum of 10,000 values": paper + "input e : {" + ", ".join(
            f"v{k}" for k in range(10_000)) + "}\n",
        "robots \uff13": paper.replace("robots 3", "robots \uff13"),
        "reserved enum value": paper + "input mode : {idle, always}\n",
        "syntax error and a semantic one": paper.replace("start home vertical",
                                                         "start home vertical\nworkspace oops")
        + "guarantee always eventually gaol\n",
        "comment in a map row": paper.replace("  # # . G .", "  # # . G .   # the goal"),
        "start region holding an obstacle": paper.replace(
            "start home vertical", "start both vertical") + "region both = home | obstacle\n",
    }
