"""`swarmspec simulate` and `demo` arguments: every bad value is a message and exit code 2.

Reproductions of issue 12: `--dt nan` and `--duration inf` ended in tracebacks, a binary
`--inputs` file too, and `--duration 1e-9` exited 0 "satisfying the mission".
"""

from __future__ import annotations

from pathlib import Path

import pytest

from swarmspec.cli import main

ROOT = Path(__file__).resolve().parent.parent
PAPER = str(ROOT / "specs" / "paper_case.swarm")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("option, value, message", [
    ("--dt", "nan", "argument --dt: must be finite, not nan"),
    ("--duration", "inf", "argument --duration: must be finite, not inf"),
    ("--duration", "-3", "argument --duration: must be > 0 and <= 86,400, not -3"),
    ("--duration", "1e9", "argument --duration: must be > 0 and <= 86,400, not 1e9"),
    ("--dt", "0", "argument --dt: must be > 0 and <= 1, not 0"),
    ("--dt", "fast", "argument --dt: must be a number, not 'fast'"),
    ("--seed", "-1", "argument --seed: must be >= 0 and <= 4,294,967,295, not -1"),
    ("--seed", "1" * 400, "argument --seed: must be >= 0 and <= 4,294,967,295, not 111"),
    ("--seed", "2.5", "argument --seed: must be a whole number, not '2.5'"),
])
def test_argparse_refuses_values_out_of_range(capsys: pytest.CaptureFixture[str], option: str,
                                              value: str, message: str) -> None:
    code, err = run(capsys, "simulate", PAPER, option, value)
    assert code == 2
    assert message in err and "Traceback" not in err


def test_demo_duration_is_checked_too(capsys: pytest.CaptureFixture[str]) -> None:
    code, err = run(capsys, "demo", PAPER, "--duration", "nan")
    assert code == 2 and "argument --duration: must be finite, not nan" in err


@pytest.mark.parametrize("argv, message", [
    (("--duration", "1e-9", "--dt", "1e-9"), "--duration 1e-09 s is shorter than one abstract "
                                              "step (settle_time 4 s)"),
    (("--duration", "5", "--dt", "1"), None),  # fine so far: checked before synthesis
    (("--duration", "80000", "--dt", "0.001"), "is 80,000,000 steps; the limit is 1,000,000"),
])
def test_run_lengths_that_could_not_judge_the_mission(capsys: pytest.CaptureFixture[str],
                                                      argv: tuple[str, ...],
                                                      message: str | None,
                                                      monkeypatch: pytest.MonkeyPatch,
                                                      tmp_path: Path) -> None:
    from swarmspec import pipeline  # the module swarmspec.cli.simulate runs synthesis from

    def stop(checked: object) -> object:  # the checks pass: stop before synthesis
        raise RuntimeError("reached synthesis")

    monkeypatch.setattr(pipeline, "synthesize", stop)
    if message is None:
        with pytest.raises(RuntimeError, match="reached synthesis"):
            main(["simulate", PAPER, *argv, "--out", str(tmp_path)])
        return
    code, err = run(capsys, "simulate", PAPER, *argv, "--out", str(tmp_path))
    assert code == 2 and message in err


def test_a_mission_with_more_valuations_than_the_simulator_lists_is_refused(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """Thirteen bool inputs: `check` decides it in about a second (inputs are symbolic), but
    the simulator lists every valuation at every abstract step and ran for minutes."""
    text = Path(PAPER).read_text("utf-8").replace(
        "input battery : bool = true",
        "input battery : bool = true\n" + "".join(f"input s{k} : bool\n" for k in range(12)))
    spec = tmp_path / "sensors.swarm"
    spec.write_text(text, encoding="utf-8")
    code, err = run(capsys, "simulate", str(spec), "--out", str(tmp_path))
    assert code == 2, err
    assert "this mission has 8,192 (the limit is 4,096)" in err and "Traceback" not in err
    assert main(["check", str(spec)]) == 0


def test_a_bad_scenario_names_the_file_and_the_key(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    scenario = tmp_path / "s.json"
    scenario.write_text('{"initial": {"battery": true}, "event": []}', encoding="utf-8")
    code, err = run(capsys, "simulate", PAPER, "--inputs", str(scenario))
    assert code == 2
    assert f"error: {scenario}: unknown key 'event' (did you mean 'events'?)" in err
    scenario.write_bytes(b"\x83\x00binary")
    code, err = run(capsys, "simulate", PAPER, "--inputs", str(scenario))
    assert code == 2 and "not UTF-8" in err and "Traceback" not in err


@pytest.mark.parametrize("option, value", [("--duration", "nan"), ("--duration", "inf"),
                                           ("--dt", "nan"), ("--runs", "1e9"), ("--seed", "-1"),
                                           ("--workers", "-1")])
def test_campaign_arguments_are_checked_the_same_way(capsys: pytest.CaptureFixture[str],
                                                     option: str, value: str) -> None:
    """`--duration nan` passed `duration <= 0` and ended in a traceback in every run."""
    code, err = run(capsys, "campaign", PAPER, option, value)
    assert code == 2 and f"argument {option}: must be" in err and "Traceback" not in err


def test_a_campaign_run_shorter_than_one_step_is_refused(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, err = run(capsys, "campaign", PAPER, "--duration", "1", "--workers", "0")
    assert code == 2 and "shorter than one abstract step" in err


def test_modes_are_counted_per_solve_under_a_slower_control_rate(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """Issue 24: with --perturb rate the controller solves every 5th sample; the modes were
    counted per sample ("120 solves: 600 certified"), shares above 100 %."""
    import json
    import re

    out = tmp_path / "run"
    main(["simulate", "specs/paper_case.swarm", "--duration", "4", "--perturb", "rate=20",
          "--out", str(out)])
    printed = capsys.readouterr().out
    found = re.search(r"(\d+) solves: (\d+) certified, (\d+) uncertified, (\d+) fallback",
                      printed)
    assert found is not None, printed
    solves, *modes = (int(g) for g in found.groups())
    assert solves == 4 * 20 and sum(modes) == solves, printed  # 20 Hz for 4 s
    stats = json.loads((out / "report.json").read_text())["monitor"]["stats"]
    shares = [v for k, v in stats.items() if k.endswith("share")]
    assert shares and all(0.0 <= v <= 1.0 for v in shares), stats
