import numpy as np
import pytest

from legs_core.agent import SearchAgent
from legs_core.belief import HistogramBelief, ParticleBelief, uniform_prior
from legs_core.config import LegsConfig
from legs_core.domain import Action, pack_pose
from legs_core.observation import LookalikeMap, VisionObservation
from legs_core.planning import POMCP, POUCT, BeliefHeuristic, Greedy, PlanningModel
from legs_core.world import Pose
from tests.conftest import corridor

TREE_PLANNERS = [(POUCT, "histogram"), (POUCT, "particles"), (POMCP, "particles")]


def room(robot=(2, 2, 0)):
    return corridor(width=5, height=5, robot=robot)


def point_belief(world, cell: tuple[int, int], kind: str, config: LegsConfig):
    prior = np.zeros(world.shape)
    prior[cell[1], cell[0]] = 1.0
    if kind == "histogram":
        return HistogramBelief(prior)
    return ParticleBelief(prior, config.belief, np.random.default_rng(0))


@pytest.mark.parametrize(("planner_cls", "kind"), TREE_PLANNERS)
def test_tree_planners_find_a_known_target_in_view(planner_cls, kind, config) -> None:
    world = room()
    model = PlanningModel.build(world, config)
    belief = point_belief(world, (4, 2), kind, config)  # two cells ahead, in the fan
    planner = planner_cls(model)
    assert planner.plan(belief, pack_pose(world, world.robot)) == Action.FIND
    assert planner.stats.simulations == config.planner.num_sims
    assert sum(planner.stats.action_visits.values()) == config.planner.num_sims
    assert planner.stats.action_values["FIND"] == pytest.approx(config.reward.find_correct)


@pytest.mark.parametrize(("planner_cls", "kind"), TREE_PLANNERS)
def test_tree_planners_turn_toward_a_target_behind(planner_cls, kind, config) -> None:
    world = room()
    model = PlanningModel.build(world, config)
    belief = point_belief(world, (0, 2), kind, config)  # directly behind the robot
    planner = planner_cls(model)
    assert planner.plan(belief, pack_pose(world, world.robot)) in (Action.TURN_LEFT, Action.TURN_RIGHT)
    assert planner.stats.depth >= 3  # turn, turn, find at least
    assert planner.stats.action_values["FIND"] == pytest.approx(config.reward.find_wrong)


def test_heuristic_turns_toward_and_then_finds_a_target_behind(config) -> None:
    world = room()
    model = PlanningModel.build(world, config)
    belief = point_belief(world, (0, 2), "histogram", config)
    planner = BeliefHeuristic(model)
    pose = pack_pose(world, world.robot)
    actions = []
    for _ in range(4):
        action = planner.plan(belief, pose)
        actions.append(action)
        if action.is_move:
            pose = int(model.next_pose[pose, action])
        if action == Action.FIND:
            break
    assert actions[0] in (Action.TURN_LEFT, Action.TURN_RIGHT) and actions[1] == actions[0]
    assert actions[2] == Action.FIND
    assert model.find_target(belief.probabilities(), pose) == world.cell_index(0, 2)


def test_heuristic_looks_when_the_best_cell_is_in_view_but_uncertain(config) -> None:
    world = room()
    model = PlanningModel.build(world, config)
    prior = uniform_prior(~world.obstacles)
    prior[2, 4] *= 5  # the most likely cell, in view, but well under the find threshold
    assert BeliefHeuristic(model).plan(HistogramBelief(prior), pack_pose(world, world.robot)) == Action.LOOK


def test_greedy_finds_right_after_seeing_anything(config) -> None:
    world = room()
    model = PlanningModel.build(world, config)
    belief = HistogramBelief(uniform_prior(~world.obstacles))
    pose = pack_pose(world, world.robot)
    greedy = Greedy(model)
    assert greedy.plan(belief, pose) == Action.LOOK
    greedy.update(Action.LOOK, VisionObservation(pose, frozenset({world.cell_index(3, 2)})), belief)
    assert greedy.plan(belief, pose) == Action.FIND
    greedy.update(Action.LOOK, VisionObservation(pose, frozenset()), belief)
    assert greedy.plan(belief, pose) != Action.FIND  # nothing seen: keep searching


def test_pouct_reuses_its_subtree_and_honours_a_time_budget(config) -> None:
    world = corridor(width=8, height=8, robot=(0, 0, 0))
    cfg = config.replace(planner={"num_sims": 3000})
    model = PlanningModel.build(world, cfg)
    belief = HistogramBelief(uniform_prior(~world.obstacles))
    planner = POUCT(model)
    pose = pack_pose(world, Pose(0, 0, 0))
    planner.plan(belief, pose)
    planner.update(Action.LOOK, VisionObservation(pose, frozenset()), belief)
    reused = planner._tree.node_n[planner._root]
    assert reused > 0  # the child (LOOK, nothing seen) kept the visits of the last search
    timed = POUCT(model, cfg.planner.__class__(time_budget_s=0.05))
    timed.plan(belief, pose)
    assert 0.05 <= timed.stats.seconds < 1.0 and timed.stats.simulations > 256


def test_seeded_planning_is_reproducible(config) -> None:
    world = corridor(width=8, height=8, robot=(0, 0, 0))
    model = PlanningModel.build(world, config)
    belief = HistogramBelief(uniform_prior(~world.obstacles))
    pose = pack_pose(world, world.robot)
    runs = []
    for _ in range(2):
        planner = POUCT(model)
        planner.plan(belief, pose)
        runs.append(planner.stats.action_visits)
    assert runs[0] == runs[1]


@pytest.mark.parametrize(("planner_cls", "kind"), TREE_PLANNERS)
def test_tree_planners_name_a_best_guess_once_looking_is_exhausted(planner_cls, kind, config) -> None:
    """Three identical cups splitting the belief and every cell looked at: FIND at 1/3 is worth
    less to the search than wandering on, but looking cannot settle more, so the robot goes to
    the likeliest cup and names it."""
    cups = [(4, 2), (0, 0), (2, 4)]
    world = corridor(width=5, height=5, robot=(2, 2, 0))
    model = PlanningModel.build(world, config)
    prior = np.zeros(world.shape)
    for x, y in cups:
        prior[y, x] = 1 / 3
    rng = np.random.default_rng(0)
    belief = HistogramBelief(prior) if kind == "histogram" else ParticleBelief(prior, config.belief, rng)
    planner = planner_cls(model)
    lookalikes = LookalikeMap(world, config.vision)
    cup_cells = {world.cell_index(x, y) for x, y in cups}
    for pose in range(model.next_pose.shape[0]):  # a good look from everywhere, each cup seen
        seen = VisionObservation(pose, frozenset(cup_cells.intersection(model.sensor.fan(pose)[0].tolist())))
        model.sensor.loglik(seen, lookalikes)
        planner.update(Action.LOOK, seen, belief)
    pose = pack_pose(world, Pose(2, 1, 3))  # facing the wall, no cup in view
    for _ in range(12):
        action = planner.plan(belief, pose, lookalikes)
        if action == Action.FIND:
            break
        assert action.is_move
        pose = int(model.next_pose[pose, action])
        planner.update(action, None, belief)
    assert action == Action.FIND
    probs = belief.probabilities().ravel()
    assert probs[model.find_target(probs, pose)] == pytest.approx(probs.max())  # a likeliest cup


@pytest.mark.parametrize(("planner_cls", "kind"), TREE_PLANNERS)
def test_tree_planners_look_at_a_candidate_before_finding_past_it(planner_cls, kind, config) -> None:
    """0.9 belief on a cell ahead that has had its look, 0.1 on one behind that has not: the robot
    turns to look at the one behind before it names the one ahead."""
    world = room()
    model = PlanningModel.build(world, config)
    prior = np.zeros(world.shape)
    prior[2, 4], prior[2, 0] = 0.9, 0.1
    rng = np.random.default_rng(0)
    belief = HistogramBelief(prior) if kind == "histogram" else ParticleBelief(prior, config.belief, rng)
    planner = planner_cls(model)
    lookalikes = LookalikeMap(world, config.vision)
    pose = pack_pose(world, world.robot)
    ahead, behind, looked_behind = world.cell_index(4, 2), world.cell_index(0, 2), False
    first = VisionObservation(pose, frozenset({ahead}))
    model.sensor.loglik(first, lookalikes)
    planner.update(Action.LOOK, first, belief)
    for _ in range(12):
        action = planner.plan(belief, pose, lookalikes)
        if action == Action.FIND:
            break
        if action == Action.LOOK:
            in_view = model.sensor.fan(pose)[0]
            looked_behind |= behind in in_view
            seen = frozenset({ahead}) if ahead in in_view else frozenset()  # the object ahead
            model.sensor.loglik(VisionObservation(pose, seen), lookalikes)
            planner.update(action, VisionObservation(pose, seen), belief)
        else:
            pose = int(model.next_pose[pose, action])
            planner.update(action, None, belief)
    assert action == Action.FIND and looked_behind
    assert model.find_target(belief.probabilities(), pose) == ahead


@pytest.mark.parametrize(
    ("planner_name", "kind"), [("pouct", "histogram"), ("pouct", "particles"), ("pomcp", "particles")]
)
@pytest.mark.parametrize("real", [True, False])
def test_tree_planners_look_again_before_naming_a_single_detection(planner_name, kind, real, config) -> None:
    """The target is somewhere in the robot's view (say the person pointed there) and one LOOK
    reports it two cells ahead, which lifts that cell far above the rest; a false positive would
    do the same, so the robot looks again first. A real object is seen again and named; a false
    positive is not, and the robot does not name its cell."""
    world = room()
    model = PlanningModel.build(world, config)
    pose, ahead = pack_pose(world, world.robot), world.cell_index(4, 2)
    in_view = np.full(world.n_cells, -np.inf)
    in_view[model.sensor.fan(pose)[0]] = 0.0
    agent = SearchAgent(model, kind, planner_name, np.random.default_rng(0))
    agent.observe_human(gesture=in_view.reshape(world.shape))

    def look(detections: frozenset[int]) -> None:
        agent.update(Action.LOOK, agent.observe_look(pose, detections))

    assert agent.plan(pose) == Action.LOOK
    look(frozenset({ahead}))
    assert agent.belief.probabilities().ravel()[ahead] > 0.7
    assert agent.plan(pose) == Action.LOOK
    actions = []
    for _ in range(6):
        look(frozenset({ahead}) if real else frozenset())
        actions.append(agent.plan(pose))
        if actions[-1] == Action.FIND or actions[-1].is_move:
            break
    belief = agent.belief
    probs = belief.probabilities()
    if real:
        assert actions[-1] == Action.FIND and model.find_target(probs, pose) == ahead
    else:
        assert Action.FIND not in actions and probs.ravel()[ahead] < 0.2


@pytest.mark.parametrize(
    ("planner_name", "kind"), [("pouct", "histogram"), ("pouct", "particles"), ("pomcp", "particles")]
)
def test_tree_planners_walk_to_a_better_view_to_confirm_and_then_find(planner_name, kind, config) -> None:
    """The only detection of a likely cell came from the edge of the fan (P_v 0.29): the robot
    walks to a pose that sees the cell well (three moves, the cell out of view on the way), looks
    from there and only then names it, instead of turning back toward the FIND at every step."""
    world = corridor(width=5, height=5, obstacles=((0, 2),), robot=(2, 1, 1))
    model = PlanningModel.build(world, config)
    pose, cell = pack_pose(world, world.robot), world.cell_index(0, 4)
    cells, p = model.sensor.fan(pose)
    assert 0.2 < p[cells == cell][0] < 0.5
    prior = np.full(world.n_cells, 0.1 / (world.n_cells - 1))
    prior[cell] = 0.9
    agent = SearchAgent(model, kind, planner_name, np.random.default_rng(0))
    agent.observe_human(gesture=np.log(prior).reshape(world.shape))
    looks = []
    for step in range(12):
        action = Action.LOOK if step == 0 else agent.plan(pose)
        if action == Action.FIND:
            break
        observation = None
        if action == Action.LOOK:
            cells, p = model.sensor.fan(pose)
            seen = cell in cells
            looks.append(float(p[cells == cell][0]) if seen else 0.0)
            observation = agent.observe_look(pose, {cell} if seen else ())
        else:
            pose = int(model.next_pose[pose, action])
        agent.update(action, observation)
    assert action == Action.FIND and agent.find(pose) == cell
    assert len(looks) >= 2 and looks[-1] >= 0.5  # the confirming look was a good one
