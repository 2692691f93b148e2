"""The bounded measurement noise `noise_disc`: errors inside the disc, and filling it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from swarmspec.campaign import perturb
from swarmspec.simulation.disturbance import Disturbance, DisturbanceError

RADIUS = 0.01
ROBOTS = 3
UPDATES = 20_000


class _Still:
    """A controller stub: `Plant` only keeps it; `measure` is what is tested."""

    def __getattr__(self, name: str) -> Any:
        raise AssertionError(f"the plant asked the controller for {name}")


def _errors(disturbance: Disturbance) -> np.ndarray:
    """The measurement errors of UPDATES control updates of ROBOTS robots, (n, 2)."""
    plant = disturbance.plant(_Still(), 0.01, 1.0)
    true = np.arange(2 * ROBOTS, dtype=float).reshape(ROBOTS, 2)
    return np.concatenate([plant.measure(true) - true for _ in range(UPDATES)])


def test_noise_disc_stays_in_the_disc_and_fills_it() -> None:
    errors = _errors(Disturbance(noise_disc=RADIUS, seed=7))
    radius = np.linalg.norm(errors, axis=1)
    assert radius.max() <= RADIUS * (1 + 1e-12)
    # uniform in the disc: P(|e| <= s) = (s / r)^2, so E|e|^2 = r^2 / 2 (r^2 / 3 if the
    # distance were drawn uniformly instead, crowding the centre)
    assert np.mean(radius**2) == pytest.approx(RADIUS**2 / 2, rel=0.02)
    assert radius.max() > 0.999 * RADIUS  # reaches the rim
    assert np.mean(radius <= RADIUS / 2) == pytest.approx(0.25, abs=0.01)
    assert np.abs(errors.mean(axis=0)).max() < 0.02 * RADIUS  # no bias
    angles = np.arctan2(errors[:, 1], errors[:, 0])
    quadrants = np.histogram(angles, bins=4, range=(-np.pi, np.pi))[0] / len(angles)
    assert quadrants == pytest.approx([0.25] * 4, abs=0.01)  # every direction


def test_noise_disc_is_drawn_afresh_and_seeded() -> None:
    first = _errors(Disturbance(noise_disc=RADIUS, seed=7))
    assert np.array_equal(first, _errors(Disturbance(noise_disc=RADIUS, seed=7)))
    assert not np.array_equal(first, _errors(Disturbance(noise_disc=RADIUS, seed=8)))
    assert len({tuple(e) for e in first}) == len(first)  # a new error at every update


def test_noise_disc_is_a_perturbation_key() -> None:
    grid = perturb.parse(["noise_disc=0,0.005,0.01"])
    points = perturb.points(grid)
    assert [perturb.label(p) for p in points] == ["nominal", "noise_disc=0.005",
                                                  "noise_disc=0.01"]
    assert perturb.disturbance(points[2], 3) == Disturbance(noise_disc=0.01, seed=3)
    assert Disturbance(noise_disc=0.0).is_nominal
    with pytest.raises(DisturbanceError, match="noise_disc must be a number >= 0"):
        Disturbance(noise_disc=-0.01).check(0.01)
