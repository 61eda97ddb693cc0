"""Each likelihood against its equation on hand-computed cases (paper Eq. 1, 4, 5, 6)."""

import math

import numpy as np
import pytest

from legs_core.config import FusionConfig, GestureConfig, LanguageConfig, VisionConfig
from legs_core.domain import pack_pose
from legs_core.observation import (
    FanSensor,
    LookalikeMap,
    VisionObservation,
    cell_points,
    fuse,
    gesture_cone,
    gesture_loglik,
    kappa_map,
    language_loglik,
)
from legs_core.world import Pose, World
from tests.conftest import corridor

VISION = VisionConfig(
    fov_deg=90,
    max_range=4.0,
    r0=2.0,
    sigma_theta_deg=30,
    sigma_r=1.5,
    p_max=0.9,
    false_positive=0.02,
    expected_lookalikes=1.0,
)


def eq4(theta_deg: float, r: float, cfg: VisionConfig = VISION) -> float:
    return (
        cfg.p_max
        * math.exp(-(math.radians(theta_deg) ** 2) / (2 * math.radians(cfg.sigma_theta_deg) ** 2))
        * math.exp(-((r - cfg.r0) ** 2) / (2 * cfg.sigma_r**2))
    )


def test_fan_probabilities_follow_eq4_along_the_axis() -> None:
    world = corridor(width=7)
    sensor = FanSensor(world, VISION)
    cells, p = sensor.fan(pack_pose(world, Pose(0, 0, 0)))
    assert cells.tolist() == [1, 2, 3, 4]  # range 4 m; cells 5 and 6 are out of range
    assert p == pytest.approx([eq4(0, r) for r in (1, 2, 3, 4)])
    # facing west from the left edge, nothing is in view
    assert sensor.fan(pack_pose(world, Pose(0, 0, 2)))[0].size == 0


def test_fan_field_of_view_and_angle() -> None:
    world = corridor(width=5, height=5)
    sensor = FanSensor(world, VISION)
    cells, p = sensor.fan(pack_pose(world, Pose(2, 2, 0)))
    by_cell = dict(zip(cells.tolist(), p.tolist(), strict=True))
    diagonal = world.cell_index(3, 3)  # 45 degrees off the axis: on the fan's edge
    assert by_cell[diagonal] == pytest.approx(eq4(45, math.sqrt(2)))
    assert world.cell_index(2, 4) not in by_cell  # 90 degrees off: outside a 90-degree fan
    assert world.cell_index(4, 3) in by_cell  # atan(1/2) = 26.6 degrees
    assert by_cell[world.cell_index(4, 3)] == pytest.approx(eq4(math.degrees(math.atan2(1, 2)), math.sqrt(5)))


def test_obstacles_occlude_the_cells_behind_them() -> None:
    world = corridor(width=6, obstacles=((2, 0),))
    cells, _ = FanSensor(world, VISION).fan(pack_pose(world, Pose(0, 0, 0)))
    assert cells.tolist() == [1]


def test_vision_loglik_is_the_detection_likelihood_ratio() -> None:
    world = corridor(width=7)
    sensor = FanSensor(world, VISION)
    pose = pack_pose(world, Pose(0, 0, 0))
    loglik = sensor.loglik(VisionObservation(pose, frozenset({2}))).ravel()
    rho, fp = 1.0 / world.n_cells, VISION.false_positive
    for cell, r in zip((1, 2, 3, 4), (1, 2, 3, 4), strict=True):
        p = eq4(0, r)
        q = rho * p + (1 - rho) * fp
        expected = math.log(p / q) if cell == 2 else math.log((1 - p) / (1 - q))
        assert loglik[cell] == pytest.approx(expected)
    assert loglik[0] == 0 and loglik[5] == 0 and loglik[6] == 0  # outside the fan: no evidence


def test_a_lookalike_map_adds_up_its_looks_into_one_likelihood() -> None:
    """The LOOKs' logliks, each with the density it learned, sum to V(t) = log BF(t) -
    log(1 + rho (BF(t) - 1)) at the final rho, BF(t) multiplying each LOOK's p / fp or
    (1 - p) / (1 - fp)."""
    world = corridor(width=7)
    sensor = FanSensor(world, VISION)
    seen = LookalikeMap(world, VISION)
    pose = pack_pose(world, Pose(0, 0, 0))
    looks = [{2}, {2, 4}, set()]
    total = sum(sensor.loglik(VisionObservation(pose, frozenset(d)), seen).ravel() for d in looks)
    fp, rho = VISION.false_positive, seen.density
    for cell, r in zip((1, 2, 3, 4), (1, 2, 3, 4), strict=True):
        p = eq4(0, r)
        bf = math.prod(p / fp if cell in d else (1 - p) / (1 - fp) for d in looks)
        assert total[cell] == pytest.approx(math.log(bf) - math.log(1 + rho * (bf - 1)))
    assert total[[0, 5, 6]] == pytest.approx(0, abs=1e-12)  # never in view


def test_the_lookalike_density_rises_with_a_second_object_seen_and_falls_with_one() -> None:
    world = corridor(width=7)
    sensor = FanSensor(world, VISION)
    pose = pack_pose(world, Pose(0, 0, 0))
    prior = LookalikeMap(world, VISION).density
    assert prior == pytest.approx(VISION.expected_lookalikes / 7)
    densities = {}
    for detections in ({2}, {2, 3}):
        seen = LookalikeMap(world, VISION)
        for _ in range(3):
            sensor.loglik(VisionObservation(pose, frozenset(detections)), seen)
        assert (seen.occupancy[list(detections)] > 0.9).all()
        densities[len(detections)] = seen.density
    # one object and a swept room: the target alone; two: at least one look-alike, so rho rises
    assert densities[1] < prior < densities[2]


def test_vision_samples_detect_objects_at_the_eq4_rate(rng) -> None:
    world = corridor(width=7)
    sensor = FanSensor(world, VISION)
    pose = pack_pose(world, Pose(0, 0, 0))
    hits = np.mean([3 in sensor.sample(pose, np.array([3]), rng).detections for _ in range(4000)])
    false = np.mean([1 in sensor.sample(pose, np.array([3]), rng).detections for _ in range(4000)])
    assert hits == pytest.approx(eq4(0, 3), abs=0.03)
    assert false == pytest.approx(VISION.false_positive, abs=0.01)


def test_gesture_loglik_follows_eq6() -> None:
    world = World.from_dict(
        {
            "size": [5, 1],
            "robot": {"x": 0, "y": 0},
            "landmarks": [{"name": "table", "cells": [[3, 0]], "height": 0.5}],
        }
    )
    cfg = GestureConfig(sigma_min_deg=10.0)
    wrist = np.array([0.5, 0.5, 1.5])
    axis = np.array([1.0, 0.0, -0.5])
    cone = gesture_cone(wrist, {"eye": axis, "shoulder": axis, "elbow": axis}, cfg)
    assert cone.spread == pytest.approx(0.0, abs=1e-7)
    assert cone.sigma == pytest.approx(math.radians(10.0))  # no spread: the floor sigma_min
    loglik = gesture_loglik(cone, cell_points(world), world.shape).ravel()
    for x in range(5):
        height = 0.5 if x == 3 else 0.0  # the ray is evaluated at the object's top, or the floor
        ray = np.array([x + 0.5, 0.5, height]) - wrist
        theta = math.acos(np.dot(ray, axis) / np.linalg.norm(ray) / np.linalg.norm(axis))
        assert loglik[x] == pytest.approx(-(theta**2) / (2 * cone.sigma**2))


def test_cone_axis_is_the_mean_and_opening_grows_with_spread() -> None:
    cfg = GestureConfig(sigma_min_deg=1.0)
    wrist = np.zeros(3)

    def cone_for(angle_deg: float):
        a = math.radians(angle_deg)
        return gesture_cone(
            wrist,
            {
                "eye": np.array([math.cos(a), math.sin(a), 0.0]),
                "shoulder": np.array([1.0, 0.0, 0.0]),
                "elbow": np.array([math.cos(a), -math.sin(a), 0.0]),
                "nose": np.array([0.0, 1.0, 0.0]),  # not one of the paper's cone vectors: ignored
            },
            cfg,
        )

    narrow, wide = cone_for(5), cone_for(20)
    assert narrow.axis == pytest.approx([1, 0, 0])
    assert wide.axis == pytest.approx([1, 0, 0])
    assert narrow.spread == pytest.approx(math.radians(5) * 2 / 3)
    assert wide.sigma > narrow.sigma
    with pytest.raises(ValueError, match="no pointing vectors"):
        gesture_cone(wrist, {"knee": np.ones(3)}, cfg)


def test_language_loglik_follows_eq5() -> None:
    cfg = LanguageConfig(eps_minus=0.1, eps_plus=0.9, background_kappa=0.5)
    kappa = kappa_map((1, 4), {0: 0.0, 1: 1.0, 2: 0.25}, cfg)
    assert kappa.ravel().tolist() == [0.0, 1.0, 0.25, 0.5]
    assert np.exp(language_loglik(kappa, cfg)).ravel() == pytest.approx([0.1, 0.9, 0.3, 0.5])
    with pytest.raises(ValueError, match=r"must lie in \[0, 1\]"):
        kappa_map((1, 2), {0: 1.5}, cfg)
    with pytest.raises(ValueError, match="eps_minus < eps_plus"):
        language_loglik(kappa, LanguageConfig(eps_minus=0.9, eps_plus=0.1))


def test_fusion_is_the_weighted_sum_and_a_zero_weight_drops_a_modality(rng) -> None:
    v, g, lang = (rng.normal(size=(3, 4)) for _ in range(3))
    assert fuse(FusionConfig(2.0, 0.5, 1.5), v, g, lang) == pytest.approx(2 * v + 0.5 * g + 1.5 * lang)
    assert fuse(FusionConfig(1.0, 0.0, 1.0), v, g, lang) == pytest.approx(
        fuse(FusionConfig(1, 1, 1), v, None, lang)
    )
    assert fuse(FusionConfig(0.0, 1.0, 1.0), v, g, lang) == pytest.approx(
        fuse(FusionConfig(), gesture=g, language=lang)
    )
    with pytest.raises(ValueError, match="at least one modality"):
        fuse(FusionConfig())
