"""The LEGS-POMDP as pomdp_py models, for pomdp_py's POUCT (Silver and Veness, 2010).

It is the generative model our compiled search simulates (`planning._search`, documented in
docs/architecture.md), written once more on pomdp_py's classes so that the two tree searches can
be compared on one problem:

- a state is (pose, target, det, seen): the packed robot pose, the target cell, the cell last
  detected (-1 for none; FIND names it while it is in view) and the cell this very step's LOOK
  detected (-1 otherwise). `det` is the memory `_search._step` carries; `seen` is there because
  pomdp_py's O(o | s', a) sees only s'. After FIND the state is `TERMINAL`, absorbing with
  reward 0 (pomdp_py's POUCT has no terminal states);
- T moves the pose by `domain.transition_table`; a LOOK detects the target with P_v of Eq. 4
  when its cell is in the fan and each other visible cell with the chance that a look-alike seen
  there shows up again (`FanSensor.known_lookalike_q`); the tree observation is the detected
  cell of most root belief, or -1;
- O reveals `seen` after a LOOK and nothing after any other action;
- R is `domain.step_reward`: a step cost, +-find reward when FIND names the target or not;
- the action set is `domain.Action`; below the root, FIND is offered only where our search
  offers it (`_search._find_allowed`, a preferred-actions prune).

The planner runs on a `BlackboxModel` (one Python call per step) over precomputed Python tables,
the fastest way pomdp_py offers; the explicit T, O and R are the same model, for tests and
readers. Per step the root belief, the cell FIND names from each pose and the look-alike chances
are set from the real belief (`LegsDomain.set_root`).
"""

from __future__ import annotations

import dataclasses
import random
import time
from bisect import bisect_right
from collections.abc import Sequence
from itertools import pairwise, permutations
from typing import Any

import numpy as np
import pomdp_py

from ..belief import Belief, uniform_prior
from ..config import PlannerConfig
from ..domain import Action, pack_pose
from ..observation import LookalikeMap, VisionObservation
from ..planning import PLANNERS, PlanningModel
from ..planning.pouct import TreeSearchPlanner

FIND, LOOK = int(Action.FIND), int(Action.LOOK)


class LegsAction(pomdp_py.Action):
    """One of `domain.Action`; a singleton per action, hashed by identity."""

    __hash__ = object.__hash__
    __eq__ = object.__eq__

    def __init__(self, action: Action) -> None:
        self.index = int(action)
        self.name = action.name

    def __repr__(self) -> str:
        return f"LegsAction({self.name})"


class LegsObservation(pomdp_py.Observation):
    """The tree observation: the detected cell, or -1; a singleton per cell, hashed by identity."""

    __hash__ = object.__hash__
    __eq__ = object.__eq__

    def __init__(self, cell: int) -> None:
        self.cell = cell

    def __repr__(self) -> str:
        return f"LegsObservation({self.cell})"


class LegsState(pomdp_py.State):
    """(pose, target, det, seen); see the module docstring."""

    __slots__ = ("det", "pose", "seen", "target")

    def __init__(self, pose: int, target: int, det: int = -1, seen: int = -1) -> None:
        self.pose = pose
        self.target = target
        self.det = det
        self.seen = seen

    def key(self) -> tuple[int, int, int, int]:
        return (self.pose, self.target, self.det, self.seen)

    def __hash__(self) -> int:
        return hash(self.key())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, LegsState) and self.key() == other.key()

    def __repr__(self) -> str:
        return f"LegsState{self.key()}"


ACTIONS = tuple(LegsAction(a) for a in Action)
NO_FIND = ACTIONS[:FIND]
# every order of each action set: a new node's untried actions in random order at O(1)
ORDERS = {ACTIONS: tuple(permutations(ACTIONS)), NO_FIND: tuple(permutations(NO_FIND))}
TERMINAL = LegsState(-1, -1)
NOTHING = LegsObservation(-1)


class LegsDomain:
    """The tables every model below reads: T's next poses, the fan of Eq. 4 per pose, rewards,
    and what the current root belief sets (root pose, belief, FIND's cell, look-alike chances)."""

    def __init__(self, model: PlanningModel, cfg: PlannerConfig) -> None:
        s = model.sensor
        self.width = model.world.width
        self.next_pose = [tuple(row) for row in model.next_pose.tolist()]
        starts = s.start.tolist()
        cells, p = s.cells.tolist(), s.p.tolist()
        self.fan = [dict(zip(cells[a:b], p[a:b], strict=True)) for a, b in pairwise(starts)]
        self.fan_order = [tuple(cells[a:b]) for a, b in pairwise(starts)]
        self.r_move, self.r_look, self.r_correct, self.r_wrong = model.rewards.tolist()
        self.find_min = cfg.find_min_belief
        self.explore = cfg.rollout_explore
        self.observations = [LegsObservation(c) for c in range(model.world.n_cells)] + [NOTHING]
        self._model = model
        self.set_root(np.full(model.world.n_cells, 1.0 / model.world.n_cells), 0, None)

    def set_root(self, probs: np.ndarray, pose: int, lookalikes: LookalikeMap | None) -> None:
        """Take the step's root belief `probs`, the robot's pose and the look-alikes seen so far."""
        self.probs = probs.ravel().tolist()
        self.cdf = np.cumsum(probs.ravel()).tolist()
        find_cell = self._model.best_cells_in_view(probs)
        self.find_cell = find_cell.tolist()
        self.find_ok = ((find_cell >= 0) & (probs.ravel()[find_cell] >= self.find_min)).tolist()
        self.root_pose = pose
        self.lookalike_q = self._lookalike_chances(lookalikes)

    def _lookalike_chances(self, lookalikes: LookalikeMap | None) -> dict[int, dict[int, float]]:
        """pose -> {visible cell: chance a known look-alike there is detected}, poses with any."""
        q = self._model.sensor.known_lookalike_q(lookalikes)
        out: dict[int, dict[int, float]] = {}
        start, cells = self._model.sensor.start, self._model.sensor.cells
        for k in np.flatnonzero(q).tolist():
            pose = int(np.searchsorted(start, k, side="right")) - 1
            out.setdefault(pose, {})[int(cells[k])] = float(q[k])
        return out

    def look(self, pose: int, target: int, uniform: Any) -> int:
        """One LOOK's tree observation (`_search._step`): each visible cell fires with its chance
        (P_v for the target, the look-alike chance elsewhere), the fired cell of most root belief
        is reported (the first in fan order on ties), -1 when none fired."""
        extra = self.lookalike_q.get(pose)
        if extra is None:
            p = self.fan[pose].get(target)
            return target if p is not None and uniform() < p else -1
        fan, probs, obs, best = self.fan[pose], self.probs, -1, -1.0
        for c in self.fan_order[pose]:
            chance = fan[c] if c == target else extra.get(c, 0.0)
            if chance > 0.0 and probs[c] > best and uniform() < chance:
                best, obs = probs[c], c
        return obs

    def look_distribution(self, pose: int, target: int) -> dict[int, float]:
        """P(tree observation = c | pose, target) of `look`, exactly, for every c with mass."""
        extra = self.lookalike_q.get(pose, {})
        fan = self.fan[pose]
        chances = [(c, fan[c] if c == target else extra.get(c, 0.0)) for c in self.fan_order[pose]]
        # the report is the fired cell that comes first in order of (belief desc, fan order)
        ranked = sorted((c for c in chances if c[1] > 0.0), key=lambda c: -self.probs[c[0]])
        out, none_fired = {}, 1.0
        for c, chance in ranked:
            out[c] = none_fired * chance
            none_fired *= 1.0 - chance
        out[-1] = none_fired
        return out

    def named(self, pose: int, det: int) -> int:
        """The cell FIND names: the last detection while in view, else the best cell in view."""
        return det if det >= 0 and det in self.fan[pose] else self.find_cell[pose]

    def find_offered(self, state: LegsState, at_root: bool) -> bool:
        """`_search._find_allowed`: at the root, after a detection still in view, or where the
        cell FIND would name holds `find_min_belief` of the root belief."""
        return at_root or (state.det >= 0 and state.det in self.fan[state.pose]) or self.find_ok[state.pose]

    def actions(self, state: LegsState, at_root: bool) -> tuple[LegsAction, ...]:
        if state is TERMINAL:
            return ACTIONS[LOOK : LOOK + 1]  # one action: nothing below a FIND matters
        return ACTIONS if self.find_offered(state, at_root) else NO_FIND

    def reward(self, state: LegsState, action: int) -> float:
        """R(s, a) of `domain.step_reward`."""
        if state is TERMINAL:
            return 0.0
        if action == FIND:
            return self.r_correct if self.named(state.pose, state.det) == state.target else self.r_wrong
        return self.r_look if action == LOOK else self.r_move


class LegsBlackbox(pomdp_py.BlackboxModel):
    """G(s, a) -> (s', o, r, 1) in one call: what POUCT samples at every step."""

    def __init__(self, domain: LegsDomain, rng: random.Random) -> None:
        self.d = domain
        self.uniform = rng.random

    def sample(self, state: LegsState, action: LegsAction) -> tuple[LegsState, LegsObservation, float, int]:
        d, a = self.d, action.index
        if state is TERMINAL:
            return TERMINAL, NOTHING, 0.0, 1
        if a < LOOK:
            pose = d.next_pose[state.pose][a]
            if pose == state.pose and state.seen < 0:
                return state, NOTHING, d.r_move, 1
            return LegsState(pose, state.target, state.det), NOTHING, d.r_move, 1
        if a == LOOK:
            obs = d.look(state.pose, state.target, self.uniform)
            if obs >= 0:
                return LegsState(state.pose, state.target, obs, obs), d.observations[obs], d.r_look, 1
            if state.seen < 0:
                return state, NOTHING, d.r_look, 1
            return LegsState(state.pose, state.target, state.det), NOTHING, d.r_look, 1
        return TERMINAL, NOTHING, d.reward(state, FIND), 1


class LegsTransitionModel(pomdp_py.TransitionModel):
    """T(s' | s, a): moves by the transition table, a LOOK's detection by Eq. 4, FIND ends."""

    def __init__(self, domain: LegsDomain, rng: random.Random) -> None:
        self.d = domain
        self.uniform = rng.random

    def probability(self, next_state: LegsState, state: LegsState, action: LegsAction) -> float:
        if state is TERMINAL or action.index == FIND:
            return float(next_state is TERMINAL)
        if action.index < LOOK:
            pose = self.d.next_pose[state.pose][action.index]
            return float(next_state == LegsState(pose, state.target, state.det))
        if (next_state.pose, next_state.target) != (state.pose, state.target):
            return 0.0
        dist = self.d.look_distribution(state.pose, state.target)
        if next_state.seen < 0:
            return dist[-1] if next_state.det == state.det else 0.0
        return dist.get(next_state.seen, 0.0) if next_state.det == next_state.seen else 0.0

    def sample(self, state: LegsState, action: LegsAction) -> LegsState:
        if state is TERMINAL or action.index == FIND:
            return TERMINAL
        if action.index < LOOK:
            return LegsState(self.d.next_pose[state.pose][action.index], state.target, state.det)
        obs = self.d.look(state.pose, state.target, self.uniform)
        det = obs if obs >= 0 else state.det
        return LegsState(state.pose, state.target, det, obs)


class LegsObservationModel(pomdp_py.ObservationModel):
    """O(o | s', a): a LOOK reveals the cell it detected (or -1); other actions observe -1."""

    def __init__(self, domain: LegsDomain) -> None:
        self.d = domain

    def probability(self, observation: LegsObservation, next_state: LegsState, action: LegsAction) -> float:
        return float(observation is self.sample(next_state, action))

    def sample(self, next_state: LegsState, action: LegsAction) -> LegsObservation:
        if action.index == LOOK and next_state is not TERMINAL and next_state.seen >= 0:
            return self.d.observations[next_state.seen]
        return NOTHING


class LegsRewardModel(pomdp_py.RewardModel):
    """R(s, a, s') = `domain.step_reward`, 0 once terminal."""

    def __init__(self, domain: LegsDomain) -> None:
        self.d = domain

    def sample(self, state: LegsState, action: LegsAction, next_state: LegsState) -> float:
        return self.d.reward(state, action.index)


class LegsPolicyModel(pomdp_py.RolloutPolicy):
    """The action set of the tree and our goal-directed rollout (`_search._rollout_action`)."""

    def __init__(self, domain: LegsDomain, rng: random.Random) -> None:
        self.d = domain
        self.uniform = rng.random
        self.deepest = 0  # the deepest node expanded: the search's depth statistic

    def get_all_actions(
        self, state: LegsState | None = None, history: tuple | None = None
    ) -> Sequence[LegsAction]:
        """The actions of a new node, in random order, so that pomdp_py's UCB1 (first untried
        action in order) tries them in random order as `_search._select` does."""
        assert state is not None, "the LEGS action set depends on the state"
        depth = len(history) if history else 0
        if depth > self.deepest and state is not TERMINAL:
            self.deepest = depth
        actions = self.d.actions(state, depth == 0)
        orders = ORDERS.get(actions)
        return actions if orders is None else orders[int(self.uniform() * len(orders))]

    def rollout(self, state: LegsState, history: tuple | None = None) -> LegsAction:
        """FIND once a detection is in view; else with probability `rollout_explore` a uniform
        move or LOOK; else LOOK when the target is in the fan, or head for it."""
        d = self.d
        if state is TERMINAL:
            return ACTIONS[LOOK]
        pose, target, fan = state.pose, state.target, d.fan[state.pose]
        if state.det >= 0 and state.det in fan:
            return ACTIONS[FIND]
        if self.uniform() < d.explore:
            return ACTIONS[int(self.uniform() * (LOOK + 1))]
        if fan.get(target, 0.0) > 0.0:
            return ACTIONS[LOOK]
        cell, heading, w = pose >> 2, pose & 3, d.width
        dx, dy = target % w - cell % w, target // w - cell // w
        want = (0 if dx > 0 else 2) if abs(dx) >= abs(dy) else (1 if dy > 0 else 3)
        turn = (want - heading) % 4
        if turn == 0 and d.next_pose[pose][0] != pose:
            return ACTIONS[Action.FORWARD]
        if turn == 1:
            return ACTIONS[Action.TURN_LEFT]
        if turn == 3:
            return ACTIONS[Action.TURN_RIGHT]
        return ACTIONS[Action.TURN_LEFT + int(self.uniform() * 2)]


class UniformRollout(pomdp_py.RandomRollout):
    """pomdp_py's own uniform rollout over the node's action set."""

    def __init__(self, domain: LegsDomain) -> None:
        self.d = domain

    def get_all_actions(
        self, state: LegsState | None = None, history: tuple | None = None
    ) -> Sequence[LegsAction]:
        assert state is not None, "the LEGS action set depends on the state"
        return self.d.actions(state, not history)


class RootBelief(pomdp_py.GenerativeDistribution):
    """The real belief at the root, sampled as `_search.search` samples it: target from the
    cumulative belief, the robot at its pose, nothing detected yet."""

    def __init__(self, domain: LegsDomain, rng: random.Random) -> None:
        self.d = domain
        self.uniform = rng.random

    def random(self) -> LegsState:
        cdf = self.d.cdf
        target = min(bisect_right(cdf, self.uniform() * cdf[-1]), len(cdf) - 1)
        return LegsState(self.d.root_pose, target)

    def mpe(self) -> LegsState:
        return LegsState(self.d.root_pose, int(np.argmax(self.d.probs)))


def make_agent(
    model: PlanningModel, cfg: PlannerConfig, rollout: str = "goal", seed: int = 0
) -> pomdp_py.Agent:
    """A pomdp_py Agent on `model`: the black-box G, the root belief and a rollout policy
    ("goal": ours, "uniform": pomdp_py's RandomRollout). The domain is `agent.domain`."""
    if rollout not in ROLLOUTS:
        raise ValueError(f"unknown rollout {rollout!r}; expected one of {ROLLOUTS}")
    rng = random.Random(seed)
    domain = LegsDomain(model, cfg)
    policy = LegsPolicyModel(domain, rng)
    agent = pomdp_py.Agent(RootBelief(domain, rng), policy, blackbox_model=LegsBlackbox(domain, rng))
    agent.add_attr("domain", domain)
    agent.add_attr("tree", None)
    agent.add_attr("rollout", policy if rollout == "goal" else UniformRollout(domain))
    random.seed(seed)  # pomdp_py's RandomRollout draws from the global generator
    return agent


ROLLOUTS = ("goal", "uniform")


def make_pouct(agent: pomdp_py.Agent, cfg: PlannerConfig, gamma: float) -> pomdp_py.POUCT:
    """pomdp_py's POUCT with our depth, discount, UCB1 constant and budget (`num_sims`, or
    `time_budget_s` through its own `planning_time`); visits and values start at 0 as ours do."""
    timed = cfg.time_budget_s > 0
    return pomdp_py.POUCT(
        max_depth=cfg.max_depth,
        discount_factor=gamma,
        num_sims=-1 if timed else cfg.num_sims,
        planning_time=cfg.time_budget_s if timed else -1.0,
        exploration_const=cfg.exploration,
        num_visits_init=0,
        value_init=0,
        rollout_policy=agent.rollout,
    )


class PomdpPyPOUCT(TreeSearchPlanner):
    """Our PO-UCT planner with pomdp_py's POUCT doing the tree search.

    Everything around the search is ours (`TreeSearchPlanner`: the decision rules over the root's
    action values, the belief heuristic, the statistics), so that two planners that differ only
    in whose tree search fills the root's values run side by side. pomdp_py's tree is reused
    across steps through `POUCT.update`, as ours is; our own tree holds only a root that mirrors
    pomdp_py's root statistics."""

    rollout = "goal"  # one of ROLLOUTS

    def __init__(self, model: PlanningModel, cfg: PlannerConfig | None = None) -> None:
        super().__init__(model, cfg)
        self.agent = make_agent(model, self.cfg, self.rollout, self.cfg.seed)
        self._pouct = make_pouct(self.agent, self.cfg, model.config.reward.gamma)

    def plan(self, belief: Belief, pose: int, lookalikes: LookalikeMap | None = None) -> Action:
        if self._root < 0:
            self._root = self._new_node()
        self.agent.domain.set_root(belief.probabilities(), pose, lookalikes)
        self.agent.policy_model.deepest = 0
        self._pouct.plan(self.agent)
        self._mirror_root()
        pouct = self._pouct
        self._record(pouct.last_num_sims, self.agent.policy_model.deepest, pouct.last_planning_time)
        return self._best_action(belief, pose, lookalikes)

    def _mirror_root(self) -> None:
        """pomdp_py's root visits and action values into our root's row."""
        t, r, tree = self._tree, self._root, self.agent.tree
        t.node_n[r] = tree.num_visits
        for action in ACTIONS:
            q = tree[action]
            t.q_n[r, action.index] = 0 if q is None else q.num_visits
            t.q_v[r, action.index] = 0.0 if q is None else q.value

    def reset(self) -> None:
        super().reset()
        self.agent.tree = None

    def update(self, action: Action, observation: VisionObservation | None, belief: Belief) -> None:
        """Prune pomdp_py's tree to the child of (action, tree observation), or drop it."""
        self._guide.update(action, observation, belief)
        if action == Action.FIND or self.agent.tree is None:
            self.reset()
            return
        obs = self.agent.domain.observations[self.tree_observation(observation, belief)]
        self._pouct.update(self.agent, ACTIONS[action], obs)
        if self.agent.tree is not None:  # the new root offers every action, as ours does
            self._pouct._expand_vnode(self.agent.tree, (), self.agent.sample_belief())


class UniformPomdpPyPOUCT(PomdpPyPOUCT):
    """`PomdpPyPOUCT` with pomdp_py's uniform rollout."""

    rollout = "uniform"


def register_planners() -> None:
    """Make the pomdp_py planners known to `planning.make_planner` (and so to `SearchAgent`
    and the bench runner, in this process) as "pomdp_py" (our rollout) and "pomdp_py_uniform"."""
    PLANNERS["pomdp_py"] = PomdpPyPOUCT
    PLANNERS["pomdp_py_uniform"] = UniformPomdpPyPOUCT


def sims_per_second(model: PlanningModel, sims: int, depth: int) -> float:
    """pomdp_py's POUCT on the LEGS domain: simulations per second of one plan of `sims`
    simulations at `depth` from a uniform belief at the robot's pose (`legs bench speed`)."""
    cfg = dataclasses.replace(model.config.planner, num_sims=sims, max_depth=depth, time_budget_s=0.0)
    agent = make_agent(model, cfg)
    world = model.world
    agent.domain.set_root(uniform_prior(~world.obstacles), pack_pose(world, world.robot), None)
    pouct = make_pouct(agent, cfg, model.config.reward.gamma)
    start = time.perf_counter()
    pouct.plan(agent)
    return sims / (time.perf_counter() - start)
