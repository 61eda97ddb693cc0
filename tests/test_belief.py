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


def test_a_detection_where_no_particle_stands_draws_particles_to_it() -> None:
    """Augmented MCL: evidence first pulls every particle onto a wrong cell, then keeps saying the
    target is elsewhere; the filter reinvigorates from the observation and follows it."""
    prior = np.ones((1, 30))
    wrong = np.full((1, 30), -30.0)
    wrong[0, 5] = 0.0
    right = np.full((1, 30), -8.0)
    right[0, 20] = 0.0
    belief = ParticleBelief(prior, BeliefConfig(n_particles=500), np.random.default_rng(3))
    belief.update(Action.LOOK, wrong)
    assert set(belief.cells.tolist()) == {5}
    for _ in range(12):
        belief.update(Action.LOOK, right)
    assert belief.probabilities()[0, 20] > 0.99
    assert belief.deprivations == 0


def test_a_filter_whose_particles_are_all_ruled_out_says_so_and_restarts() -> None:
    """Deprivation: the evidence gives every particle likelihood 0. The filter counts it and
    restarts from that observation alone, forgetting what it knew: here, that cell 3 was likelier
    than cell 25."""
    prior = np.ones((1, 30))
    belief = ParticleBelief(prior, BeliefConfig(n_particles=200), np.random.default_rng(0))
    first = np.full((1, 30), -np.inf)
    first[0, :10] = 0.0
    first[0, 3] = 2.0
    belief.update(Action.LOOK, first)
    assert belief.cells.max() < 10
    second = np.full((1, 30), -np.inf)
    second[0, 20:] = 0.0
    belief.update(Action.LOOK, second)
    assert belief.deprivations == 1
    p = belief.probabilities()[0]
    assert p[:20].sum() == 0.0 and abs(p[20:].sum() - 1.0) < 1e-9
    with pytest.raises(ValueError, match="every cell"):
        belief.update(Action.LOOK, np.full((1, 30), -np.inf))


def test_a_particle_belief_holds_particles_and_nothing_per_cell_but_the_map() -> None:
    """No exact posterior inside: besides the particles, the only per-cell array is the free-cell
    mask of the known map; with 100 particles on a 20x20 grid the belief is visibly approximate."""
    world = corridor(width=20, height=20, objects=({"id": "t", "cell": [15, 15], "category": "cup"},))
    cfg = LegsConfig()
    prior = uniform_prior(~world.obstacles)
    exact = HistogramBelief(prior)
    belief = ParticleBelief(prior, BeliefConfig(n_particles=100), np.random.default_rng(1))
    per_cell = [k for k, v in vars(belief).items() if isinstance(v, np.ndarray) and v.size == world.n_cells]
    assert per_cell == ["_support"]
    for loglik in observation_sequence(world, cfg, np.random.default_rng(2)):
        exact.update(Action.LOOK, loglik)
        belief.update(Action.LOOK, loglik)
    assert np.count_nonzero(belief.probabilities()) <= 100
    assert total_variation(belief.probabilities(), exact.probabilities()) > 0.1
