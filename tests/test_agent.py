"""The SearchAgent contract: every planner with every belief plans, updates and finishes an
episode through the agent's verbs; the verbs keep the evidence and the belief consistent."""

import numpy as np
import pytest

from legs_core.agent import SearchAgent
from legs_core.belief import BELIEFS
from legs_core.config import LegsConfig
from legs_core.domain import Action, pack_pose
from legs_core.planning import PLANNERS, PlanningModel
from legs_core.sim.episode import run_episode
from tests.conftest import corridor

SMALL = LegsConfig().replace(planner={"num_sims": 200})


def small_world():
    objects = (
        {"id": "t", "cell": [4, 2], "category": "cup"},
        {"id": "b", "cell": [1, 3], "category": "book"},
    )
    world = corridor(width=5, height=4, obstacles=((2, 1),), objects=objects, robot=(0, 0, 0))
    return world.with_target("t")


@pytest.mark.parametrize("belief", BELIEFS)
@pytest.mark.parametrize("planner", sorted(PLANNERS))
def test_every_planner_with_every_belief_finishes_an_episode(planner, belief) -> None:
    world = small_world()
    model = PlanningModel.build(world.static_view(), SMALL)
    if planner == "pomcp" and belief != "particles":
        with pytest.raises(ValueError, match="particles"):
            SearchAgent(model, belief, planner)
        return
    agent = SearchAgent(model, belief, planner, np.random.default_rng(0))
    result = run_episode(agent, world, np.random.default_rng(1), max_steps=60)
    assert 1 <= result.steps <= 60 and len(result.trace) == result.steps + 1
    assert result.trace[-1].action == "FIND" or result.steps == 60
    p = agent.snapshot().probabilities
    assert p.sum() == pytest.approx(1.0) and (p[world.obstacles] == 0).all()


def test_the_agent_keeps_each_modality_and_reweights_from_the_evidence() -> None:
    world = small_world()
    model = PlanningModel.build(world.static_view(), SMALL)
    agent = SearchAgent(model, "histogram", "pouct", np.random.default_rng(0))
    gesture = np.zeros(world.shape)
    gesture[2, 4] = 2.0
    agent.observe_human(gesture=gesture)
    pose = pack_pose(world, world.robot)
    agent.observe_look(pose, {world.cell_index(4, 2)}, kappa={world.cell_index(4, 2): 0.9})
    state = agent.snapshot()
    assert set(state.evidence) == {"gesture", "vision", "language"}
    assert state.max_cell == world.cell_index(4, 2)
    with pytest.raises(ValueError):
        state.probabilities[0, 0] = 1.0  # a snapshot is read-only
    muted = model.config.replace(fusion={"w_g": 0.0, "w_l": 0.0})
    agent.reconfigure(PlanningModel.build(model.world, muted, sensor=model.sensor))
    vision_only = SearchAgent(PlanningModel.build(model.world, muted, sensor=model.sensor), planner=None)
    vision_only.observe_look(pose, {world.cell_index(4, 2)})
    assert agent.snapshot().probabilities == pytest.approx(vision_only.snapshot().probabilities)
    assert agent.plan(pose) in Action


def test_kappa_reaches_the_belief_once_per_detected_cell() -> None:
    """The same object seen twice with the same kappa adds the words' evidence once."""
    world = small_world()
    model = PlanningModel.build(world.static_view(), SMALL)
    agent = SearchAgent(model, planner=None)
    pose, cell = pack_pose(world, world.robot), world.cell_index(4, 2)
    agent.observe_look(pose, {cell}, kappa={cell: 0.9})
    once = agent.evidence["language"].copy()
    agent.observe_look(pose, {cell}, kappa={cell: 0.9})
    assert agent.evidence["language"] == pytest.approx(once)
    lang = model.config.language
    expected = np.log(lang.eps_minus + (lang.eps_plus - lang.eps_minus) * 0.9) - np.log(
        lang.eps_minus + (lang.eps_plus - lang.eps_minus) * lang.unseen_kappa
    )
    assert once.flat[cell] == pytest.approx(expected) and np.count_nonzero(once) == 1


def test_a_new_instruction_replaces_the_last_and_an_added_one_stacks() -> None:
    world = small_world()
    model = PlanningModel.build(world.static_view(), SMALL)
    words = np.zeros(world.shape)
    words[2, 4] = 1.0
    stacked, replaced = SearchAgent(model, planner=None), SearchAgent(model, planner=None)
    for _ in range(5):
        stacked.observe_human(language=words)
        replaced.replace_human(language=words)
    once = SearchAgent(model, planner=None)
    once.observe_human(language=words)
    assert replaced.snapshot().probabilities == pytest.approx(once.snapshot().probabilities)
    assert stacked.snapshot().max_belief > replaced.snapshot().max_belief


def test_new_words_rescore_the_objects_already_seen() -> None:
    """Replacing the instruction replaces its kappa at the cells detected so far, as if the new
    words had been there when they were seen."""
    world = small_world()
    model = PlanningModel.build(world.static_view(), SMALL)
    pose, cell = pack_pose(world, world.robot), world.cell_index(4, 2)
    agent = SearchAgent(model, planner=None)
    agent.observe_look(pose, {cell}, kappa={cell: 0.9})
    agent.replace_human(language=np.zeros(world.shape), kappa={cell: 0.1})
    fresh = SearchAgent(model, planner=None)
    fresh.observe_look(pose, {cell}, kappa={cell: 0.1})
    assert agent.evidence["language"] == pytest.approx(fresh.evidence["language"])
    assert agent.snapshot().probabilities == pytest.approx(fresh.snapshot().probabilities)
