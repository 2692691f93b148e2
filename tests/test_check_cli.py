"""`swarmspec check` and `swarmspec graph`: output, exit codes, stable JSON."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarmspec.cli import main
from swarmspec.cli.check import ProgressLine

ROOT = Path(__file__).resolve().parent.parent


def test_check_paper_case_realizable(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "specs/paper_case.swarm"]) == 0
    out = capsys.readouterr().out
    assert "specs/paper_case.swarm: realizable (bdd back end)" in out
    # the authors' map, no `only` rule: horizon fits all 20 free cells, vertical the 12 not
    # under an obstacle or the top edge, the triangle the 2 beside the goal; all 140
    # geometric edges: the controller carries every one out from its worst-case starts
    assert "transition system: 34 states, 140 edges" in out
    assert "moves dropped" not in out
    # issue 11: the switches that re-assign robots to slots, and those only that carries out
    assert "8 formation switches re-assign robots to slots; 0 of them" in out
    assert "strategy: 29 nodes" in out
    assert "cross-check with the explicit game: agreed" in out
    assert "fixpoint" in out


@pytest.mark.slow  # whole checks
@pytest.mark.parametrize("name, line, text", [
    ("walled_goal", 32, "guarantee always eventually goal"),
    ("forbidden_formation", 34, "guarantee always eventually (goal & triangle)"),
    ("battery_drain", 38, "guarantee always eventually (goal & battery)"),
])
def test_check_unrealizable_names_culprit(capsys: pytest.CaptureFixture[str], name: str, line: int,
                                          text: str) -> None:
    path = f"specs/unrealizable/{name}.swarm"
    assert main(["check", path]) == 1
    out = capsys.readouterr().out
    assert f"{path}: unrealizable" in out
    assert "a liveness guarantee below cannot be met" in out
    assert f"    {path}:{line}:1: {text}\n" in out


def test_check_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--format", "json", "specs/unrealizable/walled_goal.swarm"]) == 1
    document = json.loads(capsys.readouterr().out)  # one document (tests/test_cli_json.py)
    report = document["result"]
    assert document["exit_code"] == 1 and report["realizable"] is False
    assert report["explanation"]["kind"] == "liveness"
    assert report["explanation"]["core"] == [{
        "file": "specs/unrealizable/walled_goal.swarm", "line": 32, "column": 1,
        "text": "always eventually goal"}]


@pytest.mark.slow  # whole checks
def test_check_tulip_backend(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--backend", "tulip", "specs/paper_case.swarm"]) == 0
    assert "realizable (tulip back end)" in capsys.readouterr().out


def test_check_missing_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "no/such/file.swarm"]) == 2


def test_graph_dfts_json_is_stable(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["graph", "specs/paper_case.swarm", "--what", "dfts", "--format", "json"]) == 0
    first = capsys.readouterr().out
    assert main(["graph", "specs/paper_case.swarm", "--what", "dfts", "--format", "json"]) == 0
    assert capsys.readouterr().out == first
    data = json.loads(first)["result"]["graph"]
    assert data["kind"] == "dfts" and len(data["states"]) == 34 and len(data["edges"]) == 140
    assert data["states"][0] == {"id": 0, "cell": [0, 0], "formation": "horizon",
                                 "center": [0.5, 0.5], "labels": ["home", "horizon"]}


def test_graph_strategy_dot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "s.dot"
    assert main(["graph", "specs/paper_case.swarm", "--what", "strategy", "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith('digraph "strategy paper_case" {')
    assert 'n0 [label="0: (0,0) vertical\\ngoal 0", peripheries=2];' in text
    assert "n1 -> n2 [label=\"battery=False & battery'=False | battery=True\"];" in text


def test_graph_strategy_of_unrealizable(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["graph", "specs/unrealizable/walled_goal.swarm", "--what", "strategy"]) == 1


@pytest.mark.slow  # whole checks
def test_check_says_when_dropped_moves_are_the_cause(capsys: pytest.CaptureFixture[str],
                                                     tmp_path: Path) -> None:
    """Issue 10: an unrealizable verdict caused by the feasibility stage names the goal the
    start lost, the reason (too slow), the settle_time the moves need, and the fix."""
    text = (ROOT / "specs" / "warehouse_2m.swarm").read_text("utf-8")
    spec = tmp_path / "warehouse_fast.swarm"
    spec.write_text(text.replace("settle_time 4.0", "settle_time 1.0"), "utf-8")
    assert main(["check", str(spec)]) == 1
    out = capsys.readouterr().out
    assert "the dropped moves are the cause: the start can no longer reach 'goal'" in out
    found = re.search(r"a 2\.15 m move at 2 m/s .* it needs settle_time >= (\d\.\d\d) s, the "
                      r"mission sets 1 s", out)
    assert found and 1.0 < float(found.group(1)) < 1.5, out
    assert f"fix: set settle_time >= {found.group(1)} or max_speed >= " in out
    assert main(["check", str(spec), "--format", "json"]) == 1
    data = json.loads(capsys.readouterr().out)["result"]
    assert data["pruning"]["reason"] == "slow" and data["pruning"]["unreachable"] == ["goal"]
    assert data["pruned_moves"] > 0


def test_check_json_reports_stages_memory_and_the_cross_check(capsys: pytest.CaptureFixture[str]
                                                             ) -> None:
    assert main(["check", "--format", "json", "specs/paper_case.swarm"]) == 0
    report = json.loads(capsys.readouterr().out)["result"]
    assert set(report["timings"]) == {"front end", "dfts", "qp feasibility", "verify",
                                      "bdd game", "fixpoint", "cross-check", "strategy"}
    assert all(v >= 0 for v in report["timings"].values())
    assert report["total_seconds"] >= sum(report["timings"].values()) - 0.01
    assert report["peak_memory_mb"] > 10
    assert report["cross_check"] == "agreed"


@pytest.mark.slow  # whole checks
def test_check_says_when_it_skipped_the_cross_check(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "specs/paper_signals.swarm"]) == 0
    out = capsys.readouterr().out
    assert ("cross-check with the explicit game: skipped: the explicit game would have "
            "46137344 states x valuations^2, more than 2000") in out


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_shown_on_a_terminal_and_erased() -> None:
    stream = _Terminal()
    with ProgressLine(stream, delay=0.0, every=0.01) as progress:
        progress("fixpoint", "iteration 1, goal 2 of 2, layer 40")
        time.sleep(0.1)
    text = stream.getvalue()
    assert "\rswarmspec check: fixpoint: iteration 1, goal 2 of 2, layer 40 (0 s)" in text
    assert text.endswith("\r")  # the line is blanked at the end


def test_no_progress_off_a_terminal_or_on_short_runs() -> None:
    for stream, delay in ((io.StringIO(), 0.0), (_Terminal(), 60.0)):
        with ProgressLine(stream, delay=delay, every=0.01) as progress:
            progress("fixpoint", "layer 1")
            time.sleep(0.05)
        assert stream.getvalue() == ""


@pytest.mark.slow  # whole checks
def test_check_imports_only_what_it_needs() -> None:
    """No code generator, plotting, TuLiP, omega or networkx in `check` (start-up time).
    scipy it needs: the feasibility stage assigns robots to formation slots with scipy's
    linear_sum_assignment, as the controller does (issue 11), once a switch re-shuffles."""
    code = ("import sys\nfrom swarmspec.cli import main\n"
            "main(['check', 'specs/paper_case.swarm'])\n"
            "heavy = {'jinja2', 'matplotlib', 'tulip', 'omega', 'networkx', 'PIL'}\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_explicit_back_end_refuses_a_game_it_would_have_to_list(capsys: pytest.CaptureFixture[str]
                                                               ) -> None:
    assert main(["check", "--backend", "explicit", "specs/paper_signals.swarm"]) == 2
    err = capsys.readouterr().err
    assert ("error: the explicit back end cannot run: the explicit game would have "
            "46,137,344 states x valuations^2, more than 20,000,000") in err


@pytest.mark.slow  # whole checks
@pytest.mark.parametrize("name", ["slow_robots_need_963_s", "settle_time_beyond_its_range"])
def test_fuzzed_missions_whose_fix_is_beyond_the_search(name: str,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    """Found by benchmarks/fuzz.py: the settle-time explanation bisected up to 963 s of
    simulated moves (check took 96 s), or to a settle_time above its 3,600 s maximum, whose
    QpParams refused it (a ValueError traceback out of check)."""
    path = Path(__file__).parent / "fuzz_found" / f"{name}.swarm"
    assert main(["check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "too slow" in out and "even settle_time 120 s, the longest tried, is not enough" in out


def test_check_time_line_adds_up(capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 26: the stages summed to 0.7 s of a 4.2 s total. Every second of the total is
    a stage or "other" now (the stages are rounded to 1 ms each)."""
    assert main(["check", "specs/unrealizable/start_breaks_safety.swarm"]) == 1
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("  time: "))
    stages, total = line.removeprefix("  time: ").split("; total ")
    seconds = [float(part.rsplit(" ", 2)[-2]) for part in stages.split(", ")]
    assert "diagnose" in stages  # the reason class, found after synthesis
    assert sum(seconds) == pytest.approx(float(total.removesuffix(" s")),
                                         abs=0.001 * len(seconds) + 0.001)


def test_check_quiet_leaves_out_infos(capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 26: I701 on `always !obstacle` printed five lines on every run."""
    assert main(["check", "specs/unrealizable/start_breaks_safety.swarm"]) == 1
    assert main(["check", "--quiet", "specs/paper_case.swarm"]) == 0
    captured = capsys.readouterr()
    assert "I701" not in captured.err and "realizable" in captured.out


@pytest.mark.parametrize("command", ["lint", "fmt", "check", "explain", "compile", "graph",
                                     "simulate", "demo"])
def test_every_command_that_reads_a_mission_takes_stdin_filename(command: str) -> None:
    """Issue 26: `--stdin-filename` was on lint, check and fmt only; `--quiet` is on all
    of them that print diagnostics."""
    from swarmspec.cli import build_parser

    args = build_parser([command]).parse_args([command, "--stdin-filename", "a.swarm", "-"])
    assert args.stdin_filename == "a.swarm"
    if command != "fmt":
        assert build_parser([command]).parse_args([command, "-q", "-"]).quiet


def test_compile_stdin_is_named_by_stdin_filename(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 26: `compile -` named its source `-`, and `compile --stdin-filename a.swarm -`
    failed with argparse's message."""
    text = Path("specs/paper_case.swarm").read_bytes()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text)))
    out = tmp_path / "ctl.py"
    assert main(["compile", "--stdin-filename", "a.swarm", "-q", "-", "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith(f"a.swarm: wrote {out}") and "I701" not in captured.err
    assert 'SOURCE_FILE = "a.swarm"' in out.read_text("utf-8")


def test_play_refuses_a_mission_on_stdin(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["play", "-"]) == 2
    assert "play reads your moves from standard input" in capsys.readouterr().err


# --- issue 24: a settle_time suggestion that holds when written -----------------------------

SETTLE_FIX = re.compile(r"fix: set settle_time >= ([0-9.]+)")


def _too_slow(tmp_path: Path, source: str, old: str, value: str) -> Path:
    text = (ROOT / source).read_text("utf-8")
    assert old in text
    path = tmp_path / Path(source).name
    path.write_text(text.replace(old, value, 1), "utf-8")
    return path


@pytest.mark.slow  # two or three whole checks per mission
@pytest.mark.parametrize("source, old, value", [
    ("specs/paper_case.swarm", "settle_time 4.0", "settle_time 0.3"),
    ("specs/paper_case.swarm", "settle_time 4.0", "settle_time 0.34"),
    ("specs/unrealizable/slow_robots.swarm", "settle_time 2.0", "settle_time 2.0"),
    ("specs/corridor_slow.swarm", "max_speed 0.6",
     "max_speed 0.6\nend\ncontrol\n  settle_time 1.0"),
])
def test_the_suggested_settle_time_makes_the_mission_realizable(
        source: str, old: str, value: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 24: written as `check` prints it, the suggestion is realizable; before, the
    paper case at 0.34 s asked for 0.35, and at 0.35 for 0.36 (another kind of move)."""
    mission = _too_slow(tmp_path, source, old, value)
    assert main(["check", str(mission)]) == 1
    found = SETTLE_FIX.search(capsys.readouterr().out)
    assert found is not None
    text = mission.read_text("utf-8")
    written = re.sub(r"settle_time [0-9.]+", f"settle_time {found.group(1)}", text)
    if written == text:  # the mission left settle_time at its default
        written = text.rstrip("\n") + f"\n\ncontrol\n  settle_time {found.group(1)}\nend\n"
    mission.write_text(written, "utf-8")
    assert main(["check", str(mission)]) == 0, capsys.readouterr().out


def test_the_fix_search_stops_at_its_budget(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """A 25-robot unrealizable mission spent 220-259 s in the settle-time search (issue 25):
    the search has a budget, and past it the explanation says so and still gives a fix."""
    from swarmspec.abstraction import pruning, timing

    monkeypatch.setattr(timing, "MAX_FIX_SEARCH_SECONDS", 0.0)
    monkeypatch.setattr(pruning, "MAX_FIX_SEARCH_SECONDS", 0.0)
    mission = _too_slow(tmp_path, "specs/paper_case.swarm", "settle_time 4.0", "settle_time 0.3")
    started = time.monotonic()
    assert main(["check", str(mission)]) == 1
    out = capsys.readouterr().out
    assert "that fixes it stopped after 0 s" in out, out
    assert "fix: a longer settle_time or a higher max_speed (the search ran out of time)" in out
    assert time.monotonic() - started < 60
