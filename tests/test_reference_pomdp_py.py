"""The LEGS-POMDP written on pomdp_py (legs_core.reference) against our own domain and planner."""

from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np
import pytest

from legs_core import reference
from legs_core.belief import HistogramBelief, uniform_prior
from legs_core.config import LegsConfig
from legs_core.domain import MOVES, Action, pack_pose, step_reward, transition_table
from legs_core.observation import LookalikeMap
from legs_core.planning import POUCT, PlanningModel
from legs_core.reference import ReferenceMissing, load_pomdp_py_legs
from legs_core.world import Pose
from tests.conftest import corridor

pytest.importorskip("pomdp_py")

from legs_core.reference import pomdp_py_legs as ref  # after the skip: it imports pomdp_py


@pytest.fixture
def model(config: LegsConfig) -> PlanningModel:
    """A 5x4 room with one obstacle: blocked moves, walls and occluded cells all occur."""
    return PlanningModel.build(corridor(5, 4, obstacles=((2, 1),)), config)


def _domain(model: PlanningModel, probs: np.ndarray | None = None) -> ref.LegsDomain:
    domain = ref.LegsDomain(model, model.config.planner)
    if probs is not None:
        domain.set_root(probs, 0, None)
    return domain


def test_transition_matches_the_transition_table_for_every_pose_and_move(model: PlanningModel) -> None:
    rng = random.Random(0)
    domain = _domain(model)
    T, G = ref.LegsTransitionModel(domain, rng), ref.LegsBlackbox(domain, rng)
    table = transition_table(model.world)
    for pose in range(model.world.n_cells * 4):
        s = ref.LegsState(pose, 3)
        for a in MOVES:
            want = ref.LegsState(int(table[pose, a]), 3)
            assert T.sample(s, ref.ACTIONS[a]) == want
            assert T.probability(want, s, ref.ACTIONS[a]) == 1.0
            assert G.sample(s, ref.ACTIONS[a])[0] == want
        assert T.sample(s, ref.ACTIONS[Action.FIND]) is ref.TERMINAL


def test_look_detects_the_target_with_eq4_in_every_cell_of_every_fan(model: PlanningModel) -> None:
    """Without look-alikes, a LOOK reports the target with P_v (Eq. 4) when it is in the fan."""
    domain = _domain(model)
    sensor = model.sensor
    for pose in range(model.world.n_cells * 4):
        cells, p = sensor.fan(pose)
        p_of = dict(zip(cells.tolist(), p.tolist(), strict=True))
        for target in range(model.world.n_cells):
            dist = domain.look_distribution(pose, target)
            if target in p_of:
                assert dist == pytest.approx({target: p_of[target], -1: 1 - p_of[target]})
            else:
                assert dist == {-1: 1.0}


def test_look_with_a_known_lookalike_reports_the_detection_of_most_belief(model: PlanningModel) -> None:
    """A look-alike seen before fires with `known_lookalike_q`; of two detections the tree
    observation is the cell of more root belief; the sampler draws that distribution."""
    world, sensor = model.world, model.sensor
    pose = pack_pose(world, Pose(0, 0, 0))
    cells, p = sensor.fan(pose)
    k_l = int(np.argmax(p))
    lookalike, target = int(cells[k_l]), int(cells[k_l - 1])
    seen = LookalikeMap(world, model.config.vision)
    for _ in range(3):
        fan_cells, fan_p = sensor.fan(pose)
        seen.observe(fan_cells, fan_p, fan_cells == lookalike)
    probs = np.full(world.n_cells, 0.01)
    probs[lookalike] = 0.5
    domain = _domain(model)
    domain.set_root(probs / probs.sum(), pose, seen)
    q = sensor.known_lookalike_q(seen)[sensor.start[pose] : sensor.start[pose + 1]]
    q_l, p_t = float(q[k_l]), float(p[k_l - 1])
    assert q_l > 0.5
    want = {lookalike: q_l, target: (1 - q_l) * p_t, -1: (1 - q_l) * (1 - p_t)}
    assert domain.look_distribution(pose, target) == pytest.approx(want)
    rng = random.Random(1)
    draws = [domain.look(pose, target, rng.random) for _ in range(20_000)]
    for cell, chance in want.items():
        assert draws.count(cell) / len(draws) == pytest.approx(
            chance, abs=4 * np.sqrt(chance / len(draws)) + 1e-3
        )


def test_observation_reveals_the_look_and_nothing_else(model: PlanningModel) -> None:
    model_o = ref.LegsObservationModel(_domain(model))
    s = ref.LegsState(4, 7, det=7, seen=7)
    assert model_o.sample(s, ref.ACTIONS[Action.LOOK]).cell == 7
    assert (
        model_o.probability(model_o.sample(s, ref.ACTIONS[Action.LOOK]), s, ref.ACTIONS[Action.LOOK]) == 1.0
    )
    for a in (*MOVES, Action.FIND):
        assert model_o.sample(s, ref.ACTIONS[a]) is ref.NOTHING


def test_reward_matches_step_reward_for_every_pose_and_target(model: PlanningModel) -> None:
    """FIND is rewarded as `domain.step_reward` with the cell `find_target` names; a FIND after a
    detection still in view names the detected cell, as `_search._step` does."""
    world, reward = model.world, model.config.reward
    probs = np.random.default_rng(0).dirichlet(np.ones(world.n_cells))
    domain = _domain(model, probs)
    R = ref.LegsRewardModel(domain)
    for pose in range(world.n_cells * 4):
        named = model.find_target(probs, pose)
        for target in range(world.n_cells):
            s = ref.LegsState(pose, target)
            assert R.sample(s, ref.ACTIONS[Action.FIND], ref.TERMINAL) == step_reward(
                reward, Action.FIND, named == target
            )
            for a in (*MOVES, Action.LOOK):
                assert R.sample(s, ref.ACTIONS[a], s) == step_reward(reward, a)
    pose = pack_pose(world, Pose(0, 0, 0))
    detected = int(model.sensor.fan(pose)[0][-1])
    s = ref.LegsState(pose, detected, det=detected)
    assert R.sample(s, ref.ACTIONS[Action.FIND], ref.TERMINAL) == reward.find_correct
    assert R.sample(ref.TERMINAL, ref.ACTIONS[Action.LOOK], ref.TERMINAL) == 0.0


def test_find_is_pruned_below_the_root_where_our_search_prunes_it(model: PlanningModel) -> None:
    world = model.world
    probs = np.full(world.n_cells, 1.0 / world.n_cells)
    domain = _domain(model, probs)
    s = ref.LegsState(pack_pose(world, Pose(0, 0, 0)), 3)
    assert ref.ACTIONS[Action.FIND] in domain.actions(s, at_root=True)
    assert ref.ACTIONS[Action.FIND] not in domain.actions(s, at_root=False)
    seen = int(model.sensor.fan(s.pose)[0][0])
    assert ref.ACTIONS[Action.FIND] in domain.actions(ref.LegsState(s.pose, 3, det=seen), at_root=False)


def _room_planners(config: LegsConfig, target: tuple[int, int]) -> tuple[PlanningModel, HistogramBelief]:
    world = corridor(7, 7, robot=(3, 3, 0))
    model = PlanningModel.build(world, config.replace(planner={"num_sims": 3000}))
    prior = uniform_prior(~world.obstacles)
    prior[target[1], target[0]] = 1e4  # nearly all belief on one cell
    return model, HistogramBelief(prior / prior.sum())


@pytest.mark.parametrize(
    ("target", "best"),
    [((5, 3), Action.FIND), ((3, 5), Action.TURN_LEFT), ((3, 1), Action.TURN_RIGHT)],
    ids=["in-view", "left", "right"],
)
def test_both_tree_searches_choose_the_clear_action(
    config: LegsConfig, target: tuple[int, int], best: Action
) -> None:
    """Belief concentrated on a cell in view: FIND. On the robot's left or right: turn that way."""
    model, belief = _room_planners(config, target)
    pose = pack_pose(model.world, model.world.robot)
    for planner in (POUCT(model), ref.PomdpPyPOUCT(model)):
        planner.plan(belief, pose)
        values = planner.stats.action_values
        assert max(values, key=values.__getitem__) == best.name, type(planner).__name__


def test_pomdp_py_tree_is_reused_and_its_new_root_offers_find(config: LegsConfig) -> None:
    model, belief = _room_planners(config, (3, 5))
    planner = ref.PomdpPyPOUCT(model)
    pose = pack_pose(model.world, model.world.robot)
    assert planner.plan(belief, pose) == Action.TURN_LEFT
    child = planner.agent.tree[ref.ACTIONS[Action.TURN_LEFT]][ref.NOTHING]
    visits = child.num_visits
    planner.update(Action.TURN_LEFT, None, belief)
    assert planner.agent.tree.num_visits == visits > 0
    assert ref.ACTIONS[Action.FIND] in planner.agent.tree.children
    assert planner.plan(belief, int(model.next_pose[pose, Action.TURN_LEFT])) in (Action.LOOK, Action.FIND)


def test_missing_pomdp_py_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pomdp_py", None)
    monkeypatch.delitem(sys.modules, "legs_core.reference.pomdp_py_legs")
    monkeypatch.delattr(reference, "pomdp_py_legs")
    with pytest.raises(ReferenceMissing, match=r"\[bench\]"):
        load_pomdp_py_legs()


def test_solvers_reference_runs_every_row_on_one_table3_scene(tmp_path: Path) -> None:
    from legs_core.experiments import benches

    config = LegsConfig().replace(planner={"num_sims": 60})
    run = benches.Run(1, 0, 1, "local", None, tmp_path, config, None)
    text, rows = benches.solvers_reference(run, step_time_s=0.002)
    assert [(r["solver"], r["budget"]) for r in rows] == [
        ("pouct", "60 sims"),
        ("pomdp_py", "60 sims"),
        ("pomdp_py_uniform", "60 sims"),
        ("pouct", "0.002 s"),
        ("pomdp_py", "0.002 s"),
    ]
    assert len({r["seed"] for r in rows}) == 1  # one scene, Table 3's first
    assert all(0 < r["steps"] <= 200 for r in rows)
    assert "each success within the other's 95% interval" in text
