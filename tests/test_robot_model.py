"""The declared robot model (issue 23): control_period, velocity_lag, position_noise, max_accel.

The closed-loop tests compile the paper case with and without a model declared, fly the
module on an independent plant of that model (docs/refinement.md, "The declared robot
model") and check the distance between robots 20 times per control period: the controller
built for the declared model keeps d_O, the one built for the ideal model does not (so the
test can fail).
"""

from __future__ import annotations

import importlib.util
import itertools
import math
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from swarmspec.controller.params import QpParams
from swarmspec.controller.qp import FormationQp

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_case.swarm"
SWARMSPEC = Path(sys.executable).with_name("swarmspec")
SEPARATION = 0.3


def test_barrier_rate_is_capped_by_the_period_and_the_lag() -> None:
    ideal = QpParams(robots=3)
    assert ideal.barrier_rate == ideal.max_barrier_rate == 20.0
    assert QpParams(robots=3, control_period=0.2).barrier_rate == pytest.approx(5.0)
    assert QpParams(robots=3, velocity_lag=0.2).barrier_rate == pytest.approx(1.25)
    assert QpParams(robots=3, max_barrier_rate=1.0, velocity_lag=0.2).barrier_rate == 1.0


def test_lag_gain_is_the_exact_first_order_step() -> None:
    p = QpParams(robots=1, velocity_lag=0.2, control_period=0.01)
    assert p.lag_gain == pytest.approx(1.0 - math.exp(-0.05))
    assert QpParams(robots=1).lag_gain == 1.0


def _pair_speed_towards(u: np.ndarray, x: np.ndarray) -> float:
    """How fast robots 0 and 1 close in along their line (positive: approaching)."""
    d = x[0] - x[1]
    return float(-(d @ (u[0] - u[1])) / np.linalg.norm(d))


def test_noise_rows_push_a_pair_measured_at_the_margin_apart() -> None:
    """At measured distance d_O + 2 noise the robust row asks the pair to separate (the
    ideal row lets it hold); far apart, both let the pair approach."""
    noise = 0.01
    x = np.array([[0.0, 0.0], [SEPARATION + 2 * noise, 0.0]])
    target = np.array([[0.2, 0.0], [-0.2, 0.0]])  # the formation pulls them together
    for params, separates in ((QpParams(robots=2), False),
                              (QpParams(robots=2, position_noise=noise), True)):
        result = FormationQp(params).solve(x, (0.16, 0.0), target)
        assert result.ok
        closing = _pair_speed_towards(result.u, x)
        assert (closing < -1e-3) if separates else (closing >= -1e-6), params.position_noise


def test_max_accel_bounds_the_change_of_command() -> None:
    params = QpParams(robots=1, max_accel=2.0, control_period=0.01)
    qp = FormationQp(params)
    previous = np.array([[0.5, 0.0]])
    result = qp.solve(np.array([[0.0, 0.0]]), (3.0, 3.0), np.zeros((1, 2)),
                      previous=previous)
    assert result.ok
    assert np.abs(result.u - previous).max() <= 2.0 * 0.01 + 1e-6
    free = FormationQp(QpParams(robots=1)).solve(np.array([[0.0, 0.0]]), (3.0, 3.0),
                                                 np.zeros((1, 2)))
    assert np.abs(free.u - previous).max() > 1.0  # without the bound it jumps


# --- closed loop on the declared plant ------------------------------------------------------

def _mission(tmp_path: Path, name: str, model: str) -> Path:
    text = PAPER.read_text("utf-8")
    anchor = "  max_speed 5.0"
    assert anchor in text
    path = tmp_path / f"{name}.swarm"
    path.write_text(text.replace(anchor, f"{anchor}\n{model}", 1), "utf-8")
    return path


def _compiled(mission: Path) -> ModuleType:
    out = mission.with_suffix(".py")
    done = subprocess.run([str(SWARMSPEC), "compile", str(mission), "-o", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=mission.parent)
    assert done.returncode == 0, done.stderr
    spec = importlib.util.spec_from_file_location(mission.stem, out)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fly(module: ModuleType, *, lag: float, period: float, noise: float,
         seconds: float = 60.0, seed: int = 0, outward: bool = True) -> tuple[float, int]:
    """Min distance between robots (checked 20 times a period) and abstract steps taken."""
    rng = np.random.default_rng(seed)
    ctl = module.Controller(on_assumption_violation="hold")
    x = ctl.start_positions()
    v = np.zeros_like(x)
    inputs = {"battery": True}
    ctl.reset(x, inputs)
    pairs = list(itertools.combinations(range(len(x)), 2))
    closest = math.inf
    fine = period / 20
    gain = -math.expm1(-fine / lag) if lag > 0 else 1.0
    for _ in range(int(round(seconds / period))):
        seen = x + _noise(x, noise, rng, outward)
        u = ctl.step(seen, inputs)
        for _ in range(20):
            if lag > 0:
                x = x + lag * gain * v + (fine - lag * gain) * u
                v = v + gain * (u - v)
            else:
                x = x + fine * u
            closest = min(closest, min(float(np.linalg.norm(x[i] - x[j])) for i, j in pairs))
    return closest, int(ctl.stats["abstract_steps"])


def _noise(x: np.ndarray, bound: float, rng: np.random.Generator,
           outward: bool) -> np.ndarray:
    """Measurement errors of norm <= bound: `outward`, the worst kind for separation (every
    robot seen 0.9 bound farther from the centroid than it is, so pairs look farther apart,
    plus a jitter within the rest of the bound); else uniform in the disc."""
    if bound <= 0:
        return np.zeros_like(x)
    if not outward:
        radius = bound * np.sqrt(rng.uniform(size=len(x)))
        angle = rng.uniform(0, 2 * math.pi, size=len(x))
        return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    out = x - x.mean(axis=0)
    out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
    jitter = rng.uniform(-1, 1, size=x.shape) * 0.1 * bound
    noise: np.ndarray = 0.9 * bound * out + jitter / math.sqrt(2)
    return noise


@pytest.fixture(scope="module")
def ideal(tmp_path_factory: pytest.TempPathFactory) -> ModuleType:
    return _compiled(_mission(tmp_path_factory.mktemp("ideal"), "ideal", ""))


CASES = {
    "lag": ("  velocity_lag 0.2", {"lag": 0.2, "period": 0.01, "noise": 0.0}),
    "period": ("  control_period 0.2", {"lag": 0.0, "period": 0.2, "noise": 0.0}),
    "noise": ("  position_noise 0.01", {"lag": 0.0, "period": 0.01, "noise": 0.01}),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_the_declared_model_keeps_the_robots_apart(case: str, ideal: ModuleType,
                                                   tmp_path: Path) -> None:
    model, plant = CASES[case]
    declared = _compiled(_mission(tmp_path, case, model))
    closest, steps = _fly(declared, **plant)  # type: ignore[arg-type]
    assert closest >= SEPARATION, (case, closest)
    assert steps >= 10  # it did the mission, it did not just stand still
    if case == "noise":
        # the paper's formations keep pairs 0.35 m apart, so 1 cm of noise seldom brings the
        # ideal controller's barrier into play (0.299-0.311 m over seeds): the declared one
        # is checked against noise of another shape instead
        closest, _ = _fly(declared, lag=0.0, period=0.01, noise=0.01, seed=1, outward=False)
        assert closest >= SEPARATION, (case, closest)
        return
    unaware, _ = _fly(ideal, **plant)  # type: ignore[arg-type]
    assert unaware < SEPARATION, (case, unaware)  # the model matters: the test can fail


def test_arrival_is_judged_with_the_tolerances_less_the_noise() -> None:
    p = QpParams(robots=3, position_noise=0.01, goal_tolerance=0.15, formation_tolerance=0.05)
    assert p.arrival_tolerances == pytest.approx((0.14, 0.03))
    assert QpParams(robots=3).arrival_tolerances == (0.15, 0.05)


@pytest.mark.slow  # compiles a mission and flies it 20 s
def test_under_declared_noise_every_measured_arrival_is_a_true_one(tmp_path: Path) -> None:
    """Issue 23's noise campaign: judged on the measured positions against the mission's own
    tolerances, 350 of 500 runs with 1 cm of noise 'arrived' with the true formation 0.052 m
    off (tolerance 0.05). With the tolerances less what the noise can hide, the monitor's
    arrival check (on the true positions) passes."""
    import json

    from swarmspec.cli import main

    mission = _mission(tmp_path, "noisy", "  position_noise 0.01")
    out = tmp_path / "run"
    for seed in ("2968811710", "7"):
        code = main(["simulate", str(mission), "--seed", seed, "--duration", "20",
                     "--perturb", "noise_disc=0.01", "--out", str(out)])
        assert code in (0, 3)  # satisfied or inconclusive (20 s): nothing failed
        checks = {c["check"]: c["result"]
                  for c in json.loads((out / "report.json").read_text())["monitor"]["checks"]}
        assert checks["arrival"] == "ok" and checks["separation"] == "ok", checks
