import itertools

import numpy as np
import pytest

from legs_core.belief import HistogramBelief, ParticleBelief, entropy, max_belief, uniform_prior
from legs_core.config import BeliefConfig, LegsConfig
from legs_core.domain import Action, pack_pose
from legs_core.observation import (
    FanSensor,
    cell_points,
    fuse,
    gesture_cone,
    gesture_loglik,
    kappa_map,
    language_loglik,
)
from legs_core.world import Pose
from tests.conftest import corridor


def observation_sequence(
    world, cfg: LegsConfig, rng: np.random.Generator, n_looks: int = 6
) -> list[np.ndarray]:
    """Fused log-likelihood maps of a gesture, an utterance and a few looks, as a session sees them."""
    sensor = FanSensor(world, cfg.vision)
    points = cell_points(world)
    cone = gesture_cone(
        np.array([0.5, 0.5, 1.4]),
        {
            "eye": np.array([1.0, 0.9, -0.5]),
            "shoulder": np.array([1.0, 1.0, -0.6]),
            "elbow": np.array([1.0, 1.1, -0.7]),
        },
        cfg.gesture,
    )
    objects = np.array([world.cell_index(*o.cell) for o in world.objects])
    kappa = kappa_map(
        world.shape, {int(c): k for c, k in zip(objects, (0.9, 0.3, 0.8), strict=False)}, cfg.language
    )
    maps = [
        fuse(
            cfg.fusion,
            gesture=gesture_loglik(cone, points, world.shape),
            language=language_loglik(kappa, cfg.language),
        )
    ]
    for i in range(n_looks):
        pose = pack_pose(world, Pose(1 + i % 3, 1 + i % 2, i % 4))
        maps.append(fuse(cfg.fusion, vision=sensor.loglik(sensor.sample(pose, objects, rng))))
    return maps


def scene():
    objects = tuple(
        {"id": f"o{i}", "cell": list(c), "category": "cup"} for i, c in enumerate([(4, 4), (1, 3), (3, 1)])
    )
    return corridor(width=6, height=5, obstacles=((2, 2),), objects=objects, robot=(0, 0, 0))


def test_histogram_update_equals_brute_force_bayes(config, rng) -> None:
    world = scene()
    prior = uniform_prior(~world.obstacles)
    belief = HistogramBelief(prior)
    maps = observation_sequence(world, config, rng)
    for loglik in maps:
        belief.update(Action.LOOK, loglik)
    brute = np.zeros(world.shape)
    for y, x in itertools.product(range(world.height), range(world.width)):
        brute[y, x] = prior[y, x] * np.prod([np.exp(m[y, x]) for m in maps])
    brute /= brute.sum()
    assert belief.probabilities() == pytest.approx(brute, rel=1e-9, abs=1e-15)
    assert belief.probabilities()[2, 2] == 0.0  # the obstacle never holds the target
    assert entropy(belief.probabilities()) < entropy(prior)
    cell, p = max_belief(belief.probabilities())
    assert p == pytest.approx(brute.max()) and cell == int(np.argmax(brute))


def test_histogram_sampling_follows_the_belief(rng) -> None:
    prior = np.array([[0.0, 1.0, 3.0]])
    draws = HistogramBelief(prior).sample(20000, rng)
    assert np.bincount(draws, minlength=3) / 20000 == pytest.approx([0.0, 0.25, 0.75], abs=0.015)


def test_observation_that_rules_out_everything_is_refused() -> None:
    belief = HistogramBelief(np.ones((1, 3)))
    with pytest.raises(ValueError, match="rules out every cell"):
        belief.update(Action.LOOK, np.full((1, 3), -np.inf))
    assert belief.probabilities() == pytest.approx(np.full((1, 3), 1 / 3))


def total_variation(p: np.ndarray, q: np.ndarray) -> float:
    return 0.5 * float(np.abs(p - q).sum())


def test_particles_approximate_the_histogram(config, rng) -> None:
    world = scene()
    prior = uniform_prior(~world.obstacles)
    exact = HistogramBelief(prior)
    particles = ParticleBelief(prior, BeliefConfig(n_particles=2000), np.random.default_rng(7))
    for loglik in observation_sequence(world, config, rng, n_looks=12):
        exact.update(Action.LOOK, loglik)
        particles.update(Action.LOOK, loglik)
        assert total_variation(particles.probabilities(), exact.probabilities()) < 0.1


def test_particles_do_not_collapse_away_from_the_target() -> None:
    """Evidence first rules a wrong cell in, then the true one: particles must follow."""
    prior = np.ones((1, 30))
    wrong = np.full((1, 30), -30.0)
    wrong[0, 5] = 0.0
    right = np.full((1, 30), -8.0)
    right[0, 20] = 0.0
    exact = HistogramBelief(prior)
    belief = ParticleBelief(prior, BeliefConfig(n_particles=500, reinvigorate=0.05), np.random.default_rng(3))
    for loglik in [wrong] + [right] * 12:
        exact.update(Action.LOOK, loglik)
        belief.update(Action.LOOK, loglik)
    assert exact.probabilities()[0, 20] > 0.99
    assert belief.probabilities()[0, 20] > 0.99
    assert belief.effective_sample_size() > 1.0
