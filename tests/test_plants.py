"""The plants a closed loop flies on (`simulation/plants.py`, `simulation/crazyflie.py`): the
ideal one is today's loop bit for bit, the lag is the exact first-order response, the
Crazyflie model flies, and the monitor judges actual motion by the plant's envelope."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from runs import good_run, paper_mission

from swarmspec import monitor, record
from swarmspec.campaign.summary import reproduce
from swarmspec.cli import main
from swarmspec.frontend import load
from swarmspec.mission import Mission
from swarmspec.record import PlantInfo
from swarmspec.simulation.contract import ControllerModule
from swarmspec.simulation.disturbance import Disturbance
from swarmspec.simulation.plants import IDEAL, LagPlant, PlantError, PlantSpec
from swarmspec.simulation.simulate import RandomEnvironment, simulate

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_case.swarm"
HAS_CRAZYFLOW = importlib.util.find_spec("crazyflow") is not None


@pytest.fixture(scope="module")
def paper(paper_controller: tuple[Mission, ControllerModule]
          ) -> tuple[Mission, ControllerModule]:
    return paper_controller


def test_ideal_plant_is_x_plus_dt_u_bit_for_bit(
        paper: tuple[Mission, ControllerModule]) -> None:
    mission, module = paper
    run = simulate(module, mission, RandomEnvironment(seed=2), duration=5.0, dt=0.01,
                   plant=IDEAL)
    x, u = run.positions, run.velocities
    assert np.array_equal(x[1:], x[:-1] + 0.01 * u[:-1])  # today's loop, exactly
    assert run.actual_velocities is not None
    assert np.array_equal(run.actual_velocities, u)
    assert run.plant == PlantInfo()
    again = simulate(module, mission, RandomEnvironment(seed=2), duration=5.0, dt=0.01)
    assert np.array_equal(again.positions, x) and again.word == run.word


def test_ideal_plant_under_a_disturbance_moves_as_the_disturbance_did(
        paper: tuple[Mission, ControllerModule]) -> None:
    mission, module = paper
    dt, levels = 0.01, Disturbance(actuation=0.1, actuation_abs=0.02, lag=0.05, seed=5)
    run = simulate(module, mission, RandomEnvironment(seed=5), duration=5.0, dt=dt,
                   disturbance=levels)
    # the disturbance's own actuators, replayed on the recorded commands: the same bits
    actuators = levels.plant(module.Controller(), dt, mission.params.max_speed)
    x = run.positions[0]
    for k in range(len(run.times) - 1):
        actuators.command(run.velocities[k])
        x = actuators.move(x, run.velocities[k])
        assert np.array_equal(x, run.positions[k + 1]), k


def test_lag_plant_is_the_analytic_first_order_step_response() -> None:
    tau, dt, u = 0.2, 0.01, np.array([[1.5, -0.5], [0.0, 2.0]])
    plant = LagPlant(tau, dt)
    x0 = np.array([[1.0, 2.0], [3.0, 4.0]])
    x = plant.start(x0)
    for k in range(1, 301):
        x, before = plant.move(x, u)
        t = k * dt
        v_before = u * -math.expm1(-(t - dt) / tau)  # v(t) = u (1 - e^(-t/tau)), from rest
        np.testing.assert_allclose(before, v_before, rtol=0, atol=1e-12)
        expected = x0 + u * (t + tau * math.expm1(-t / tau))  # x0 + u (t - tau (1 - e^..))
        np.testing.assert_allclose(x, expected, rtol=0, atol=1e-12)


def test_lag_plant_never_outruns_its_commands() -> None:
    """Its velocity is a convex combination of commands: the envelope is max_speed itself."""
    rng = np.random.default_rng(1)
    plant = LagPlant(0.1, 0.05)
    x = plant.start(np.zeros((4, 2)))
    for _ in range(200):
        u = rng.normal(size=(4, 2))
        u /= np.maximum(1.0, np.linalg.norm(u, axis=1))[:, None]  # |u| <= 1
        y, v = plant.move(x, u)
        assert np.all(np.linalg.norm(v, axis=1) <= 1 + 1e-12)
        assert np.all(np.linalg.norm(y - x, axis=1) <= 0.05 * (1 + 1e-12))
        x = y
    assert plant.info.speed_overshoot == 0.0


def test_lag_plant_takes_tau_from_the_mission_or_the_option() -> None:
    mission = paper_mission()
    assert mission.params.velocity_lag == 0.0  # the paper case declares none
    with pytest.raises(PlantError, match="velocity_lag.*--lag SECONDS"):
        PlantSpec("lag").build(mission, 0.01)
    lagged = replace(mission, params=replace(mission.params, velocity_lag=0.25))
    assert PlantSpec("lag").tau(lagged) == 0.25
    assert PlantSpec("lag", 0.3).tau(mission) == 0.3
    assert "--plant lag" in (PlantSpec("ideal", 0.3).problem(0.01) or "")


def test_monitor_holds_commands_to_max_speed_and_motion_to_the_envelope() -> None:
    mission = paper_mission()
    run = good_run(mission)
    top = mission.params.max_speed
    fast = np.zeros_like(run.positions)
    fast[len(fast) // 2, 0] = (1.2 * top, 0.0)  # one sample 20 % over max_speed
    overshooting = replace(run, actual_velocities=fast)
    kinds = {f.kind for f in monitor.check(mission, overshooting).failures()}
    assert "motion" in kinds  # the ideal plant promises max_speed
    crazyflie = replace(overshooting, plant=PlantInfo("crazyflie", 0.4))
    report = monitor.check(mission, crazyflie)
    assert "motion" not in {f.kind for f in report.failures()}
    assert report.stats["max_actual_speed"] == pytest.approx(1.2 * top)
    beyond = replace(crazyflie, actual_velocities=fast * 1.25)  # 1.5 max_speed
    assert "motion" in {f.kind for f in monitor.check(mission, beyond).failures()}
    commands = run.velocities.copy()
    commands[3, 1] = (1.01 * top, 0.0)  # a command over max_speed: whatever the plant
    assert "speed" in {f.kind for f in monitor.check(
        mission, replace(crazyflie, velocities=commands)).failures()}


def test_the_record_keeps_both_velocities_and_the_plant(tmp_path: Path) -> None:
    mission = paper_mission()
    run = replace(good_run(mission), plant=PlantInfo("lag", 0.0, (("tau_s", 0.2),)))
    run = replace(run, actual_velocities=run.velocities * 0.5)
    record.save(run, tmp_path)
    back = record.load(tmp_path)
    assert back.plant == run.plant
    assert back.actual_velocities is not None
    np.testing.assert_array_equal(back.actual_velocities, run.actual_velocities)
    assert json.loads((tmp_path / "run.json").read_text())["plant"]["name"] == "lag"


def test_simulate_lag_from_the_command_line(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = main(["simulate", str(PAPER), "--plant", "lag", "--lag", "0.2", "--duration", "4",
                 "--out", str(out)])
    assert code in (0, 1, 3), capsys.readouterr().err
    run = record.load(out)
    assert run.plant.name == "lag" and dict(run.plant.parameters) == {"tau_s": 0.2}
    assert run.actual_velocities is not None
    assert not np.array_equal(run.actual_velocities, run.velocities)  # the lag shows


@pytest.mark.parametrize("argv, message", [
    (["--plant", "lag", "--lag", "0"], "argument --lag: must be > 0"),
    (["--lag", "0.2"], "--lag is the time constant of --plant lag"),
    (["--plant", "crazyflie", "--dt", "0.005"], "whole multiple of 0.01 s"),
    (["--plant", "segway"], "argument --plant: invalid choice"),
])
def test_bad_plant_options_are_one_message(capsys: pytest.CaptureFixture[str],
                                           argv: list[str], message: str) -> None:
    try:
        code = main(["simulate", str(PAPER), *argv])
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    if "whole multiple" in message and not HAS_CRAZYFLOW:
        message = "install swarmspec[crazyflie]"
    assert code == 2 and message in err and "Traceback" not in err, err


@pytest.mark.parametrize("command", ["simulate", "campaign"])
def test_crazyflie_without_crazyflow_is_a_clean_error(tmp_path: Path, command: str) -> None:
    hide = ("import sys; sys.modules['crazyflow'] = None; from swarmspec.cli import main; "
            f"sys.exit(main([{command!r}, {str(PAPER)!r}, '--plant', 'crazyflie', "
            f"'--out', {str(tmp_path / 'out')!r}]))")
    done = subprocess.run([sys.executable, "-c", hide], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120, check=False,
                          env={**os.environ, "SWARMSPEC_HOME": str(tmp_path / "home")})
    assert done.returncode == 2, done.stderr
    assert "install swarmspec[crazyflie]" in done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()  # refused before any work


@pytest.mark.slow  # starts the Crazyflie model: ~20 s of import, build and JIT on CPU
@pytest.mark.skipif(not HAS_CRAZYFLOW, reason="the extra swarmspec[crazyflie] is not installed")
def test_crazyflie_flies_the_paper_case(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    out = tmp_path / "run"
    code = main(["simulate", str(PAPER), "--plant", "crazyflie", "--duration", "4",
                 "--inputs", str(ROOT / "specs" / "scenarios" / "paper_case.json"),
                 "--out", str(out)])
    assert code in (0, 1, 3), capsys.readouterr().err  # the monitor's verdict, not a crash
    run = record.load(out)
    assert run.plant.name == "crazyflie" and run.plant.speed_overshoot > 0
    assert run.actual_velocities is not None
    assert run.actual_velocities.shape == run.velocities.shape
    # the drones flew: they are not ideal integrators, and they made for the first target
    assert not np.allclose(run.actual_velocities, run.velocities)
    mission = load(PAPER).mission
    assert mission is not None
    target = run.word[1]
    assert target.cell != run.word[0].cell and target.time_reached is not None
    centre = (np.asarray(target.cell) + 0.5) * mission.grid.cell_size
    there = int(np.searchsorted(run.times, target.time_reached))
    before = np.linalg.norm(run.positions[0].mean(axis=0) - centre)
    after = np.linalg.norm(run.positions[there].mean(axis=0) - centre)
    assert after <= mission.params.goal_tolerance < before, (before, after)
    assert np.linalg.norm(run.actual_velocities, axis=2).max() > 0.5
    assert list(cwd.iterdir()) == []  # no MUJOCO_LOG.TXT, nothing else in the user's folder
    report = json.loads((out / "report.json").read_text())
    assert report  # the monitor judged it


def test_a_campaign_names_its_plant_and_repeats_a_run_on_it() -> None:
    line = {"file": "m.swarm", "seed": 7, "duration_s": 60.0, "dt_s": 0.01,
            "perturbation": {}, "plant": PlantSpec("lag", 0.2).to_json()}
    assert reproduce(line).endswith("--plant lag --lag 0.2")
    assert "--plant" not in reproduce({**line, "plant": None})
    assert IDEAL.to_json() is None and IDEAL.cli_args() == []  # records read as before
    assert PlantSpec("crazyflie").cli_args() == ["--plant", "crazyflie"]


@pytest.mark.slow  # 60 simulated seconds on the Crazyflie model: about a minute on CPU
@pytest.mark.skipif(not HAS_CRAZYFLOW, reason="the extra swarmspec[crazyflie] is not installed")
def test_the_crazyflie_model_declared_flies_the_paper_case_clean(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 23: with the Crazyflie's model declared (velocity_lag 0.2, max_accel 7) the
    paper case flies 60 s with the paper's scenario on crazyflow and the monitor is clean:
    separation, obstacles, every move within settle_time (the ideal-model controller comes
    to 0.175 m and a 57.7 s limit cycle there). Nothing is tuned for the run."""
    out = tmp_path / "run"
    code = main(["simulate", str(ROOT / "specs" / "paper_case_crazyflie.swarm"),
                 "--plant", "crazyflie", "--duration", "60",
                 "--inputs", str(ROOT / "specs" / "scenarios" / "paper_case.json"),
                 "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    report = json.loads((out / "report.json").read_text())
    checks = {c["check"]: c["result"] for c in report["monitor"]["checks"]}
    assert all(checks[name] == "ok" for name in ("separation", "obstacles", "settle",
                                                  "speed", "motion")), printed
    run = record.load(out)
    assert len(run.word) > 20  # it did the mission, it did not park
