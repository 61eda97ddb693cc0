"""Issue 14: one task for every table, nothing from ground truth the robot could not observe, a
simulated human calibrated to the paper's Tables 1 and 2 and preregistered in a committed file."""

import numpy as np
import pytest
import yaml

from legs_core.agent import SearchAgent
from legs_core.config import LegsConfig
from legs_core.domain import Action, pack_pose
from legs_core.experiments.benches import PREREGISTERED, bench_config
from legs_core.experiments.runner import streams
from legs_core.observation.gesture import angle_between
from legs_core.planning import PlanningModel
from legs_core.sim.episode import detector_cells, run_episode
from legs_core.sim.human import UTTERANCE_TYPES, instruct, place_of
from legs_core.sim.scenarios import ENVIRONMENTS, SOLVER_ENVIRONMENT, generate

QUICK = LegsConfig().replace(planner={"num_sims": 300})


def actions_until_first_detection(world, instruction, seed: int) -> list[Action]:
    """The robot's actions in `world` up to and including its first LOOK that detects an object."""
    model = PlanningModel.build(world.static_view(), QUICK)
    draws = streams(seed)
    agent = SearchAgent(model, "histogram", "pouct", draws.agent)
    agent.observe_human(**instruction.likelihoods(model.world, QUICK))
    sought, confusers = detector_cells(world, world.object(world.target).category)
    objects = {world.cell_index(*o.cell) for o in world.objects}
    pose, actions = pack_pose(world, world.robot), []
    for _ in range(150):
        action = agent.plan(pose)
        actions.append(action)
        observation = None
        if action.is_move:
            pose = int(model.next_pose[pose, action])
        elif action == Action.LOOK:
            seen = model.sensor.sample(pose, sought, draws.sensor, confusers).detections
            observation = agent.observe_look(pose, seen, instruction.kappa_at(world, seen))
            if seen & objects:
                break
        else:
            break
        agent.update(action, observation)
    return actions


@pytest.mark.parametrize("condition", ["none", "multimodal"])
def test_swapping_the_hidden_target_changes_nothing_before_the_first_detection(condition) -> None:
    """The human's input is drawn for one target; then the hidden target is swapped for another
    object of its kind. Until a LOOK detects an object the robot must act identically: nothing it
    uses may depend on which object is meant or where the objects stand."""
    compared = 0
    for seed in range(6):
        world = generate(ENVIRONMENTS["large-ambiguous"], np.random.default_rng(seed))
        instruction = instruct(world, condition, np.random.default_rng(seed), QUICK)
        other = next(o.id for o in world.lookalikes("target") if o.id != "target")
        swapped = world.with_target(other)
        first = actions_until_first_detection(world, instruction, seed)
        again = actions_until_first_detection(swapped, instruction, seed)
        n = min(len(first), len(again))
        assert first[: n - 1] == again[: n - 1]  # the last is the LOOK whose detections differ
        compared += n
    assert compared > 20


def test_an_agent_that_knows_the_objects_is_refused() -> None:
    world = generate(SOLVER_ENVIRONMENT, np.random.default_rng(0))
    agent = SearchAgent(PlanningModel.build(world, QUICK), "histogram", "heuristic")
    with pytest.raises(ValueError, match="static_view"):
        run_episode(agent, world, np.random.default_rng(0))


def test_the_detector_fires_on_the_task_category_and_confuses_others_rarely() -> None:
    world = generate(SOLVER_ENVIRONMENT, np.random.default_rng(4))
    model = PlanningModel.build(world.static_view(), QUICK)
    sought, confusers = detector_cells(world, world.object("target").category)
    assert list(sought) == [world.target_cell] and len(confusers) == len(world.objects) - 1
    rng = np.random.default_rng(1)
    hits = {c: 0 for c in [*sought, *confusers]}
    poses = [p for p in range(model.next_pose.shape[0]) if world.target_cell in model.sensor.fan(p)[0]]
    for pose in poses:
        for _ in range(20):
            for c in model.sensor.sample(pose, sought, rng, confusers).detections & hits.keys():
                hits[c] += 1
    assert hits[world.target_cell] > 5 * max(hits[c] for c in confusers)


def test_the_preregistered_file_is_what_the_code_runs() -> None:
    """The committed file is the authority; the config's defaults must agree with it."""
    data = yaml.safe_load(PREREGISTERED.read_text())
    config = bench_config(None)
    for group, values in data.items():
        for name, value in values.items():
            got = getattr(getattr(config, group), name)
            default = getattr(getattr(LegsConfig(), group), name)
            assert tuple(got) == tuple(value) if isinstance(value, list) else got == value
            assert tuple(default) == tuple(value) if isinstance(value, list) else default == value


def test_the_simulated_pointing_matches_table_1() -> None:
    """The cone's axis misses the object pointed at by 14.4 deg on average, with about 0.89 of
    the errors under 25 deg (Table 1's cone row: 14.4, Coverage@25 0.890)."""
    errors = []
    for seed in range(16):
        world = generate(ENVIRONMENTS["large"], np.random.default_rng(seed))
        for k in range(50):
            ins = instruct(world, "gesture", np.random.default_rng([seed, k]), QUICK)
            target = world.object("target")
            point = np.array([target.cell[0] + 0.5, target.cell[1] + 0.5, target.height]) * world.cell_size
            point[2] = target.height
            errors.append(np.degrees(angle_between(point - ins.cone.apex, ins.cone.axis)))
    errors = np.array(errors)
    assert 13.6 < errors.mean() < 15.2
    assert 0.86 < (errors < 25).mean() < 0.94


def test_the_simulated_grounder_is_right_as_often_as_table_2_says() -> None:
    """Per utterance type, the share of instructions the grounder gets right (kappa_match on the
    target, the place words on the target's landmark) is Table 2's Set-of-Marks accuracy, within
    sampling error."""
    cfg = QUICK.human
    world = generate(ENVIRONMENTS["medium"], np.random.default_rng(3))
    target = world.object("target")
    truth = place_of(world, target, cfg.near_cells)
    assert truth is not None, "the test scene must offer a place phrase"
    right: dict[str, list[bool]] = {t: [] for t in UTTERANCE_TYPES}
    for seed in range(3000):
        ins = instruct(world, "language", np.random.default_rng(seed), QUICK)
        ok = ins.kappa["target"] == cfg.kappa_match and (
            ins.utterance_type in ("none", "attribute") or ins.place == truth
        )
        right[ins.utterance_type].append(ok)
    for kind, outcomes in right.items():
        assert len(outcomes) > 500
        assert abs(np.mean(outcomes) - getattr(cfg, f"accuracy_{kind}")) < 0.04, kind
