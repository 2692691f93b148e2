"""swarmspec campaign: perturbation models, seeding, the record and --resume, the summary, and
the same per-run results serially, on a LocalCluster and on a scheduler and worker started as
separate processes."""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import sysconfig
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarmspec import files, monitor, pipeline
from swarmspec.campaign import perturb
from swarmspec.campaign.execute import ExecuteError, OnDask, Serial
from swarmspec.campaign.run import Campaign, run
from swarmspec.campaign.spec import Target, plan, run_seed
from swarmspec.campaign.store import FILE, Store, StoreError
from swarmspec.campaign.summary import render, summarize
from swarmspec.campaign.worker import UNREPEATABLE
from swarmspec.cli import main
from swarmspec.simulation.disturbance import Disturbance, DisturbanceError
from swarmspec.simulation.simulate import RandomEnvironment, load_module, simulate

ROOT = Path(__file__).resolve().parent.parent
PAPER = "specs/paper_case.swarm"
DURATION = 4.0
POINTS: list[perturb.Levels] = [(), (("noise", 0.01),)]


@pytest.fixture(scope="module")
def target() -> Target:
    checked = pipeline.lint_file(ROOT / PAPER)
    result = pipeline.synthesize(checked)
    assert checked.mission is not None and result.strategy is not None
    return pipeline.campaign_target(checked.mission, result.strategy, PAPER)


@pytest.fixture(scope="module")
def serial_lines(target: Target) -> list[dict[str, Any]]:
    specs = plan([target], POINTS, 3, 11, duration=DURATION, dt=0.01)
    return list(Serial().stream([target], specs))


def comparable(lines: Sequence[dict[str, Any]]) -> dict[tuple[str, int], str]:
    """Per run (point, index): its line without what depends on where and how fast it ran."""
    return {(ln["point"], ln["run"]): json.dumps({k: v for k, v in ln.items()
                                                   if k not in UNREPEATABLE},
                                                  sort_keys=True) for ln in lines}


# -- perturbation options -------------------------------------------------------------------

def test_perturb_lists_ranges_and_grid() -> None:
    grid = perturb.parse(["rate=50,25", "noise=0:0.01:0.005"])
    assert grid == {"noise": (0.0, 0.005, 0.01), "rate": (50.0, 25.0)}  # KEYS order
    points = perturb.points(grid)
    assert len(points) == 6
    assert points[0] == (("rate", 50.0),)  # noise = 0 is nominal and left out
    assert perturb.label(points[-1]) == "noise=0.01 rate=25"
    assert perturb.points({}) == [()] and perturb.label(()) == "nominal"
    assert perturb.normal([("speed", 1.0), ("lag", 0.0)]) == ()


@pytest.mark.parametrize(("option", "message"), [
    ("nosie=0.1", "unknown perturbation 'nosie'; did you mean 'noise'?"),
    ("noise", "write KEY=VALUE"),
    ("noise=abc", "'abc' is not a number"),
    ("noise=0:1", "a range is START:STOP:STEP"),
    ("noise=1:0:0.1", "STEP > 0 and STOP >= START"),
    ("noise=", "give a level"),
])
def test_perturb_errors_say_what_to_write(option: str, message: str) -> None:
    with pytest.raises(perturb.PerturbError, match=message.replace("?", r"\?")):
        perturb.parse([option])


def test_levels_equal_to_six_digits_get_labels_of_their_own() -> None:
    """`:g` labels merged 0.1000001 and 0.1000002 into one point of the summary."""
    grid = perturb.parse(["noise=0.1000001,0.1000002", "rate=50"])
    labels = [perturb.label(p) for p in perturb.points(grid)]
    assert labels == ["noise=0.1000001 rate=50", "noise=0.1000002 rate=50"]
    assert perturb.label((("lag", 0.05),)) == "lag=0.05"  # short where that is exact
    lines = [{"file": "m", "point": label, "mission": "m", "run": 0, "seed": 1,
              "verdict": "pass", "perturbation": dict(p), "duration_s": 4.0, "dt_s": 0.01}
             for label, p in zip(labels, perturb.points(grid), strict=True)]
    groups = summarize(lines, [("m", label) for label in labels])
    assert [g.point for g in groups] == labels


def test_a_range_too_fine_to_count_is_a_clean_error() -> None:
    with pytest.raises(perturb.PerturbError, match="too many levels; at most 1000"):
        perturb.parse(["noise=0:1:1e-320"])
    with pytest.raises(perturb.PerturbError, match="1,112 levels; at most 1000"):
        perturb.parse(["noise=0:1:0.0009"])


def test_perturb_levels_are_checked_against_dt() -> None:
    perturb.check((("rate", 25.0),), 0.01)
    with pytest.raises(perturb.PerturbError, match="not a whole number of dt = 0.01 s"):
        perturb.check((("rate", 30.0),), 0.01)
    with pytest.raises(perturb.PerturbError, match="noise must be a number >= 0"):
        perturb.check((("noise", -1.0),), 0.01)
    with pytest.raises(DisturbanceError, match="speed must be a number > 0"):
        Disturbance(speed=0.0).check(0.01)


def test_seeds_are_deterministic_and_distinct() -> None:
    seeds = [run_seed(5, i) for i in range(200)]
    assert seeds == [run_seed(5, i) for i in range(200)]
    assert len(set(seeds)) == 200 and seeds[:3] != [run_seed(6, i) for i in range(3)]


# -- the disturbed loop ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def module(target: Target, tmp_path_factory: pytest.TempPathFactory) -> Any:
    path = tmp_path_factory.mktemp("module") / f"{target.module_name}.py"
    path.write_text(target.module_text, encoding="utf-8")
    return load_module(path)


def _run(module: Any, target: Target, disturbance: Disturbance | None, seed: int = 1) -> Any:
    return simulate(module, target.mission, RandomEnvironment(seed), duration=DURATION,
                    dt=0.01, disturbance=disturbance)


@pytest.mark.slow  # campaign runs
def test_the_zero_disturbance_is_the_nominal_loop(module: Any, target: Target) -> None:
    nominal = _run(module, target, None)
    zero = _run(module, target, Disturbance(seed=99))
    assert np.array_equal(nominal.positions, zero.positions)


def test_noise_is_seeded(module: Any, target: Target) -> None:
    a = _run(module, target, Disturbance(noise=0.01, seed=3))
    b = _run(module, target, Disturbance(noise=0.01, seed=3))
    c = _run(module, target, Disturbance(noise=0.01, seed=4))
    assert np.array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, c.positions)
    assert not np.array_equal(a.positions, _run(module, target, None).positions)


def test_rate_holds_each_command(module: Any, target: Target) -> None:
    run = _run(module, target, Disturbance(rate=20.0))  # every 5 samples at dt = 0.01
    u = run.velocities
    assert all(np.array_equal(u[k], u[k - k % 5]) for k in range(len(u)))
    assert not np.array_equal(u[0], u[5])
    assert run.qp_solves == len(u) // 5


def test_speed_and_lag_limit_how_the_robots_move(module: Any, target: Target) -> None:
    max_speed = target.mission.params.max_speed
    slow = _run(module, target, Disturbance(speed=0.2))
    moved = np.linalg.norm(np.diff(slow.positions, axis=0), axis=2) / 0.01
    assert moved.max() <= 0.2 * max_speed * (1 + 1e-9)
    assert np.linalg.norm(slow.velocities, axis=2).max() > 0.2 * max_speed  # commanded faster
    lagged = _run(module, target, Disturbance(lag=0.1))
    first = np.linalg.norm(lagged.positions[1] - lagged.positions[0], axis=1) / 0.01
    commanded = np.linalg.norm(lagged.velocities[0], axis=1)
    assert np.allclose(first, (1 - np.exp(-0.1)) * commanded)  # from rest, one step of lag


def test_actuation_noise_moves_robots_off_the_command(module: Any, target: Target) -> None:
    run = _run(module, target, Disturbance(actuation=0.2, actuation_abs=0.05, seed=2))
    moved = np.diff(run.positions, axis=0) / 0.01
    assert not np.allclose(moved, run.velocities[:-1])


# -- executing on Dask ----------------------------------------------------------------------

@pytest.mark.slow  # starts Dask (a cluster or subprocesses)
def test_a_local_cluster_gives_the_serial_results(target: Target,
                                                  serial_lines: list[dict[str, Any]]) -> None:
    specs = plan([target], POINTS, 3, 11, duration=DURATION, dt=0.01)
    with OnDask(workers=2) as cluster:
        assert cluster.workers == 2 and not cluster.shipped
        lines = list(cluster.stream([target], specs))
        pids = {ln["worker"] for ln in lines}
    assert comparable(lines) == comparable(serial_lines)
    assert len(pids) >= 1 and all(str(os.getpid()) not in p.split(":")[1] for p in pids)
    assert {ln["verdict"] for ln in serial_lines if ln["point"] == "nominal"} == {"pass"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def _process(args: list[str], log: Path, **kwargs: Any) -> Iterator[subprocess.Popen[bytes]]:
    with log.open("wb") as out:
        proc = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True, **kwargs)
    try:
        yield proc
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.mark.slow  # starts Dask (a cluster or subprocesses)
def test_a_scheduler_and_a_worker_without_swarmspec_give_the_serial_results(
        target: Target, serial_lines: list[dict[str, Any]], tmp_path: Path) -> None:
    """`dask scheduler` and `dask worker` as their own processes on 127.0.0.1; the worker's
    Python has swarmspec's dependencies but not swarmspec (no site, so no editable install),
    so the campaign has to ship it."""
    address = f"tcp://127.0.0.1:{_free_port()}"
    port = address.rsplit(":", 1)[1]
    worker_env = {**os.environ, "PYTHONPATH": sysconfig.get_paths()["purelib"]}
    with _process([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                   "--port", port, "--no-dashboard"], tmp_path / "scheduler.log"), \
            _process([sys.executable, "-S", "-m", "dask", "worker", address, "--host",
                      "127.0.0.1", "--nthreads", "1", "--no-dashboard", "--local-directory",
                      str(tmp_path / "worker")], tmp_path / "worker.log", env=worker_env,
                     cwd=tmp_path):
        specs = plan([target], POINTS, 3, 11, duration=DURATION, dt=0.01)
        with OnDask(scheduler=address, connect_timeout=30) as cluster:
            assert cluster.shipped  # the worker could not import swarmspec itself
            lines = list(cluster.stream([target], specs))
            where = cluster._client.run(lambda: __import__("swarmspec").__file__)
    assert comparable(lines) == comparable(serial_lines)
    assert all(".zip" in path for path in where.values())


@pytest.mark.slow  # campaign runs
def test_an_unreachable_scheduler_is_a_clear_error_and_writes_nothing(
        target: Target, tmp_path: Path) -> None:
    nowhere = OnDask(scheduler=f"tcp://127.0.0.1:{_free_port()}", connect_timeout=1)
    with pytest.raises(ExecuteError, match="cannot reach a Dask scheduler at .*dask scheduler"):
        run(_campaign(target), tmp_path / "c", nowhere)
    assert not (tmp_path / "c").exists()  # so the same command can simply be run again


# -- the record, --resume and the summary ---------------------------------------------------

def _campaign(target: Target, runs: int = 3) -> Campaign:
    return Campaign((target,), runs, 11, DURATION, 0.01, {"noise": (0.0, 0.01)})


@pytest.mark.slow  # campaign runs
def test_a_record_is_not_overwritten_nor_resumed_as_another_campaign(
        target: Target, tmp_path: Path) -> None:
    outcome = run(_campaign(target), tmp_path, Serial(), draw=False)
    assert outcome.ran == 6 and outcome.resumed == 0
    with pytest.raises(StoreError, match="already holds a campaign; pass --resume"):
        Store(tmp_path, _campaign(target).header(), resume=False)
    other = Campaign((target,), 3, 12, DURATION, 0.01, {"noise": (0.0, 0.01)})
    with pytest.raises(StoreError, match="seed: 11 then, 12 now"):
        Store(tmp_path, other.header(), resume=True)
    with Store(tmp_path, _campaign(target, runs=4).header(), resume=True) as more:
        assert more.changed == ("runs: 3 then, 4 now",)  # more runs of the same campaign
    again = run(_campaign(target), tmp_path, Serial(), resume=True, draw=False)
    assert again.ran == 0 and again.resumed == 6 and again.groups == outcome.groups


@pytest.mark.slow  # campaign runs
def test_resume_drops_a_line_cut_off_by_a_kill(target: Target, tmp_path: Path) -> None:
    run(_campaign(target), tmp_path, Serial(), draw=False)
    path = tmp_path / FILE
    lines = path.read_text("utf-8").splitlines(keepends=True)
    path.write_text("".join(lines[:4]) + lines[4][:40], encoding="utf-8")  # header + 3 + cut
    outcome = run(_campaign(target), tmp_path, Serial(), resume=True, draw=False)
    assert (outcome.resumed, outcome.ran) == (3, 3)
    assert path.read_text("utf-8").splitlines(keepends=True)[:4] == lines[:4]
    assert comparable([json.loads(x) for x in path.read_text("utf-8").splitlines()[1:]]) == \
        comparable([json.loads(x) for x in lines[1:]])


@pytest.mark.slow  # starts Dask (a cluster or subprocesses)
def test_killed_campaign_resumes_without_rerunning(tmp_path: Path) -> None:
    out = tmp_path / "c"
    command = [sys.executable, "-c", "import sys; from swarmspec.cli import main; "
               "sys.exit(main())", "campaign", PAPER, "--runs", "40",
               "--duration", "4", "--workers", "0", "--out", str(out), "--no-figures"]
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    record = out / FILE
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if record.exists() and len(record.read_bytes().splitlines()) > 4:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert record.exists(), "the campaign never started"
    before = record.read_bytes()
    done = len(before[:before.rfind(b"\n") + 1].splitlines()) - 1
    assert 3 <= done < 40, "the campaign was killed mid-way"
    finished = subprocess.run([*command, "--resume"], cwd=ROOT, capture_output=True,
                              text=True, timeout=300)
    assert finished.returncode == 0, finished.stderr
    assert f"{40 - done} run(s) on this process" in finished.stdout
    assert f"{done} already recorded" in finished.stdout
    after = record.read_bytes()
    assert after.startswith(before[:before.rfind(b"\n") + 1])  # the finished lines are kept
    runs = [json.loads(x)["run"] for x in after.splitlines()[1:]]
    assert sorted(runs) == list(range(40))


@pytest.mark.slow  # campaign runs
def test_summary_counts_failures_and_prints_commands_that_repeat_them(
        target: Target, serial_lines: list[dict[str, Any]], tmp_path: Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    groups = summarize(serial_lines, [(PAPER, "nominal"), (PAPER, "noise=0.01")])
    nominal, noisy = groups
    assert (nominal.runs, nominal.clean, nominal.reproduce) == (3, 3, ())
    assert noisy.clean < 3 and noisy.failures and len(noisy.reproduce) == 3 - noisy.clean
    worst = noisy.worst["min_separation"]
    assert worst.value == min(ln["min_separation"] for ln in serial_lines
                              if ln["point"] == "noise=0.01")
    text = render(groups)
    assert "paper_case  noise=0.01" in text and f"({worst.seed})" in text
    # the printed command repeats the failing run alone, with the same result
    command = shlex.split(noisy.reproduce[0])
    line = next(ln for ln in serial_lines if ln["point"] == "noise=0.01"
                and ln["verdict"] == "fail")
    assert command[:2] == ["swarmspec", "simulate"] and str(line["seed"]) in command
    monkeypatch.chdir(ROOT)
    capsys.readouterr()
    assert main([*command[1:], "--out", str(tmp_path / "alone")]) == 1
    report = json.loads((tmp_path / "alone" / "report.json").read_text("utf-8"))
    assert report["monitor"]["stats"]["min_separation"] == line["min_separation"]
    assert monitor.FAILURE in {f["severity"] for f in report["monitor"]["findings"]}


@pytest.mark.slow  # starts Dask (a cluster or subprocesses)
def test_campaign_command_end_to_end(tmp_path: Path, repo_root: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    code = main(["campaign", PAPER, "specs/corridor.swarm", "--runs", "2", "--duration", "4",
                 "--workers", "0", "--perturb", "noise=0,0.02", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 1  # noise of 2 cm breaks the paper case (the switch to horizon at 2.4 s)
    assert "2 mission(s) x 2 perturbation point(s) x 2 run(s) = 8 runs" in printed
    assert "repeat one alone with" in printed and "--perturb noise=0.02" in printed
    assert {p.name for p in out.iterdir()} == {FILE, "summary.json", "summary.txt",
                                               "distributions.png", "failure_rate.png",
                                               files.MANIFEST}
    summary = json.loads((out / "summary.json").read_text("utf-8"))
    assert [(g["mission"], g["point"]) for g in summary] == [
        ("paper_case", "nominal"), ("paper_case", "noise=0.02"),
        ("corridor", "nominal"), ("corridor", "noise=0.02")]
    assert all(g["runs"] == 2 for g in summary)
    # the share of control steps under the fixed-time certificate, from each run's QP modes
    assert all(0 < g["certified_share"] <= 1 for g in summary)


def test_campaign_command_refuses_bad_options(repo_root: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["campaign", PAPER, "--perturb", "rate=30"]) == 2
    assert "rate 30 Hz is not a whole number of dt = 0.01 s steps" in capsys.readouterr().err
    assert main(["campaign", PAPER, "--runs", "0"]) == 2
    assert main(["simulate", PAPER, "--perturb", "noise=0,0.1"]) == 2
    assert "a grid of levels is for 'swarmspec campaign'" in capsys.readouterr().err
    assert main(["campaign", PAPER, PAPER]) == 2
    assert f"{PAPER} is given twice" in capsys.readouterr().err


@pytest.mark.slow  # campaign runs
@given(st.dictionaries(st.sampled_from(perturb.KEYS),
                       st.lists(st.floats(0.001, 100.0), min_size=1, max_size=4, unique=True),
                       max_size=3))
def test_every_grid_point_is_spelled_back_by_its_options(grid: dict[str, list[float]]) -> None:
    """What `parse` reads from written levels is what was written, and each point's
    `--perturb` options (as the summary prints them) read back as that point."""
    options = [f"{k}={','.join(repr(v) for v in vs)}" for k, vs in grid.items()]
    parsed = perturb.parse(options)
    assert parsed == {k: tuple(grid[k]) for k in perturb.KEYS if k in grid}
    for point in perturb.points(parsed):
        args = perturb.cli_args(point)
        again = perturb.points(perturb.parse(args[1::2]))
        assert again == [point]
