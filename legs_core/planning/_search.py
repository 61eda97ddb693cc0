"""Compiled Monte Carlo tree search over the LEGS-POMDP generative model (numba).

The generative model G(s, a) -> (s', o, r) used inside the tree:
- moves follow the precomputed transition table and observe nothing;
- LOOK detects the target with P_v (Eq. 4) when its cell is in the fan; the observation is the
  detected cell, or -1 for nothing;
- FIND names the cell last detected, if it is still in view, else the cell in view with the most
  root belief (`find_cell`), and ends the simulation with the correct or wrong reward.
The rollout policy (`_rollout_action`) heads for the simulated target and looks once it is in
the fan, with a share of uniformly random actions; `explore = 1` gives the classic uniform rollout.

The tree lives in flat arrays: per node a visit count, per (node, action) visits, a mean value and
the head of a linked list of observation edges to child nodes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..domain import Action

N_ACTIONS = len(Action)
FORWARD = int(Action.FORWARD)
TURN_LEFT = int(Action.TURN_LEFT)
TURN_RIGHT = int(Action.TURN_RIGHT)
LOOK = int(Action.LOOK)
FIND = int(Action.FIND)
EAST, NORTH, WEST, SOUTH = 0, 1, 2, 3  # headings, counter-clockwise (domain.py)


class Model(NamedTuple):
    """The generative model's arrays: T as a table, the fan of Eq. 4 (CSR), R, gamma."""

    next_pose: np.ndarray  # (n_poses, 4) packed pose after each move
    fan_start: np.ndarray  # fan_start[pose]:fan_start[pose + 1] index fan_cells and fan_p
    fan_cells: np.ndarray
    fan_p: np.ndarray  # P_v of Eq. 4
    fan_q: np.ndarray  # chance of detecting a known look-alike at the fan entry
    rewards: np.ndarray  # (move, look, find_correct, find_wrong)
    gamma: float
    width: int


class Root(NamedTuple):
    """Where the search starts: the robot's pose and the belief it samples states from."""

    pose: int
    cdf: np.ndarray  # cumulative root belief over cells (PO-UCT's state sampler)
    probs: np.ndarray  # root belief per cell
    pool: np.ndarray  # root particles (POMCP's state sampler); empty: sample the cdf
    find_cell: np.ndarray  # per pose, the cell FIND names (most root belief in view)


class Params(NamedTuple):
    """The search's constants (PlannerConfig)."""

    c: float  # UCB1 exploration
    max_depth: int
    explore: float  # share of uniform actions in rollouts
    reach: int  # sensor reach in cells for the leaf value; < 0 turns it off
    find_min: float  # FIND is tried inside the tree only where it names this much root belief
    keep_particles: bool  # POMCP: keep the states that pass through each node


class Tree(NamedTuple):
    """The tree in flat arrays, per node and per (node, action), with observation edges."""

    meta: np.ndarray  # (nodes used, edges used)
    node_n: np.ndarray
    q_n: np.ndarray
    q_v: np.ndarray
    q_child: np.ndarray  # head of the (node, action) edge list, -1 for none
    edge_obs: np.ndarray
    edge_node: np.ndarray
    edge_next: np.ndarray
    part: np.ndarray  # (nodes, k) particle reservoirs (POMCP)
    part_n: np.ndarray  # states that passed through each node


@njit(cache=True)
def seed(value: int) -> None:
    np.random.seed(value)


@njit(cache=True)
def fan_probability(pose, cell, fan_start, fan_cells, fan_p):  # type: ignore[no-untyped-def]
    """P_v of `cell` seen from `pose`, or -1 when it is not in the fan."""
    for k in range(fan_start[pose], fan_start[pose + 1]):
        if fan_cells[k] == cell:
            return fan_p[k]
    return -1.0


@njit(cache=True)
def best_cell_in_view(probs, fan_start, fan_cells):  # type: ignore[no-untyped-def]
    """For every pose, the visible cell with the most belief (-1 when nothing is in view)."""
    n_poses = fan_start.size - 1
    out = np.full(n_poses, -1, dtype=np.int64)
    for pose in range(n_poses):
        best = -1.0
        for k in range(fan_start[pose], fan_start[pose + 1]):
            c = fan_cells[k]
            if probs[c] > best:
                best = probs[c]
                out[pose] = c
    return out


@njit(cache=True)
def _step(m, root, pose, target, action, det):  # type: ignore[no-untyped-def]
    """One draw of G(s, a) -> (pose', det', observation, reward, terminal).

    LOOK detects the target with P_v and each other visible cell with `fan_q` (the chance that a
    look-alike seen there before shows up again); the observation is the detected cell of most
    root belief, or -1."""
    if action < LOOK:
        return m.next_pose[pose, action], det, -1, m.rewards[0], False
    if action == LOOK:
        obs = -1
        best = -1.0
        for k in range(m.fan_start[pose], m.fan_start[pose + 1]):
            c = m.fan_cells[k]
            chance = m.fan_p[k] if c == target else m.fan_q[k]
            if root.probs[c] > best and np.random.random() < chance:
                best = root.probs[c]
                obs = c
        if obs >= 0:
            return pose, obs, obs, m.rewards[1], False
        return pose, det, -1, m.rewards[1], False
    named = root.find_cell[pose]
    if det >= 0 and fan_probability(pose, det, m.fan_start, m.fan_cells, m.fan_p) >= 0.0:
        named = det
    if named == target:
        return pose, det, -1, m.rewards[2], True
    return pose, det, -1, m.rewards[3], True


@njit(cache=True)
def _rollout_action(m, pose, target, det, explore):  # type: ignore[no-untyped-def]
    """The rollout policy: FIND once something was detected and is still in view (a known
    look-alike as readily as the target, so rollouts pay for ambiguity); otherwise, with
    probability `explore` a uniform move or LOOK, else LOOK when the simulated target is in the fan
    and head for it when it is not (turn toward the larger offset, then forward; a blocked forward
    turns instead)."""
    if det >= 0 and fan_probability(pose, det, m.fan_start, m.fan_cells, m.fan_p) >= 0.0:
        return FIND
    if np.random.random() < explore:
        return np.random.randint(LOOK + 1)
    if fan_probability(pose, target, m.fan_start, m.fan_cells, m.fan_p) > 0.0:
        return LOOK
    cell = pose // 4
    heading = pose % 4
    dx = target % m.width - cell % m.width
    dy = target // m.width - cell // m.width
    if abs(dx) >= abs(dy):
        want = EAST if dx > 0 else WEST
    else:
        want = NORTH if dy > 0 else SOUTH
    turn = (want - heading) % 4
    if turn == 0 and m.next_pose[pose, FORWARD] != pose:
        return FORWARD
    if turn == 1:
        return TURN_LEFT
    if turn == 3:
        return TURN_RIGHT
    return TURN_LEFT + np.random.randint(2)


@njit(cache=True)
def _leaf_value(pose, target, width, reach, gamma, find_correct):  # type: ignore[no-untyped-def]
    """Optimistic value of a state the horizon cut off: the target found after walking the
    Manhattan distance less the sensor's reach, a turn, a LOOK and a FIND (obstacles ignored)."""
    cell = pose // 4
    dist = abs(target % width - cell % width) + abs(target // width - cell // width)
    steps = max(0, dist - reach) + 3
    return find_correct * gamma**steps


@njit(cache=True)
def _rollout(m, root, prm, pose, target, det, steps):  # type: ignore[no-untyped-def]
    """Discounted return of the rollout policy for `steps` steps, plus the leaf value if the
    horizon, not a FIND, ended it (reach < 0 turns the leaf value off)."""
    total = 0.0
    discount = 1.0
    for _ in range(steps):
        action = _rollout_action(m, pose, target, det, prm.explore)
        pose, det, _obs, r, terminal = _step(m, root, pose, target, action, det)
        total += discount * r
        discount *= m.gamma
        if terminal:
            return total
    if prm.reach >= 0:
        total += discount * _leaf_value(pose, target, m.width, prm.reach, m.gamma, m.rewards[2])
    return total


@njit(cache=True)
def new_node(t):  # type: ignore[no-untyped-def]
    """Allocate a node; -1 when the arrays are full."""
    v = t.meta[0]
    if v >= t.node_n.size:
        return -1
    t.meta[0] += 1
    t.node_n[v] = 0
    t.part_n[v] = 0
    for a in range(N_ACTIONS):
        t.q_n[v, a] = 0
        t.q_v[v, a] = 0.0
        t.q_child[v, a] = -1
    return v


@njit(cache=True)
def child_of(t, v, action, obs):  # type: ignore[no-untyped-def]
    """The child of node v along (action, observation), -1 if the tree has none."""
    e = t.q_child[v, action]
    while e >= 0:
        if t.edge_obs[e] == obs:
            return t.edge_node[e]
        e = t.edge_next[e]
    return -1


@njit(cache=True)
def _select(t, v, c, n_actions):  # type: ignore[no-untyped-def]
    """UCB1 over the first `n_actions` actions; untried ones first, in random order."""
    untried = 0
    for a in range(n_actions):
        if t.q_n[v, a] == 0:
            untried += 1
    if untried > 0:
        pick = np.random.randint(untried)
        for a in range(n_actions):
            if t.q_n[v, a] == 0:
                if pick == 0:
                    return a
                pick -= 1
    log_n = np.log(t.node_n[v])
    best_a = 0
    best = -np.inf
    for a in range(n_actions):
        score = t.q_v[v, a] + c * np.sqrt(log_n / t.q_n[v, a])
        if score > best:
            best = score
            best_a = a
    return best_a


@njit(cache=True)
def _find_allowed(m, root, prm, v, root_node, pose, det):  # type: ignore[no-untyped-def]
    """FIND is a preferred-actions prune (Silver and Veness' domain knowledge): tried at the root,
    after a detection still in view, or where the best cell in view holds `find_min` root belief.
    Everywhere else its expected reward is near find_wrong, and trying it once per new node would
    only drag every value estimate down."""
    if v == root_node:
        return True
    if det >= 0 and fan_probability(pose, det, m.fan_start, m.fan_cells, m.fan_p) >= 0.0:
        return True
    named = root.find_cell[pose]
    return named >= 0 and root.probs[named] >= prm.find_min


@njit(cache=True)
def _keep_particle(t, v, target):  # type: ignore[no-untyped-def]
    """Reservoir-sample the states that pass through node v (POMCP's belief in the tree)."""
    k = t.part.shape[1]
    seen = t.part_n[v]
    if seen < k:
        t.part[v, seen] = target
    else:
        j = np.random.randint(seen + 1)
        if j < k:
            t.part[v, j] = target
    t.part_n[v] = seen + 1


@njit(cache=True)
def search(m, root, prm, t, root_node, n_sims):  # type: ignore[no-untyped-def]
    """Run n_sims simulations from `root_node`; returns the deepest tree depth reached.

    Root states come from `root.pool` (particles) when it is non-empty, else from `root.cdf`.
    """
    path_v = np.empty(prm.max_depth, dtype=np.int64)
    path_a = np.empty(prm.max_depth, dtype=np.int64)
    path_r = np.empty(prm.max_depth, dtype=np.float64)
    deepest = 0
    for _ in range(n_sims):
        if root.pool.size > 0:
            target = root.pool[np.random.randint(root.pool.size)]
        else:
            target = min(
                np.searchsorted(root.cdf, np.random.random() * root.cdf[-1], side="right"), root.cdf.size - 1
            )
        pose = root.pose
        det = -1
        v = root_node
        depth = 0
        terminal = False
        while depth < prm.max_depth:
            if prm.keep_particles:
                _keep_particle(t, v, target)
            allowed = _find_allowed(m, root, prm, v, root_node, pose, det)
            a = _select(t, v, prm.c, N_ACTIONS if allowed else FIND)
            pose2, det2, obs, r, terminal = _step(m, root, pose, target, a, det)
            path_v[depth] = v
            path_a[depth] = a
            path_r[depth] = r
            depth += 1
            if terminal:
                break
            child = child_of(t, v, a, obs)
            pose = pose2
            det = det2
            if child < 0:  # expand one node, then roll out from it
                child = new_node(t)
                if child >= 0:
                    e = t.meta[1]
                    t.meta[1] += 1
                    t.edge_obs[e] = obs
                    t.edge_node[e] = child
                    t.edge_next[e] = t.q_child[v, a]
                    t.q_child[v, a] = e
                break
            v = child
        # the rollout from the new leaf; at the horizon it adds only the leaf value, if any
        tail = 0.0
        if not terminal:
            tail = _rollout(m, root, prm, pose, target, det, prm.max_depth - depth)
        deepest = max(deepest, depth)
        value = tail
        for i in range(depth - 1, -1, -1):
            value = path_r[i] + m.gamma * value
            vi = path_v[i]
            ai = path_a[i]
            t.node_n[vi] += 1
            t.q_n[vi, ai] += 1
            t.q_v[vi, ai] += (value - t.q_v[vi, ai]) / t.q_n[vi, ai]
    return deepest


@njit(cache=True)
def consistent_states(m, root, states, action, obs, n_want, max_tries):  # type: ignore[no-untyped-def]
    """Up to n_want states drawn from `states` whose simulated (action) observation equals `obs`:
    POMCP's belief update by rejection sampling through the generative model (Silver and Veness
    2010, section 3.2). Fewer come back when the observation is unlikely under every state."""
    out = np.empty(n_want, dtype=np.int64)
    got = 0
    for _ in range(max_tries):
        if got == n_want:
            break
        s = states[np.random.randint(states.size)]
        if _step(m, root, root.pose, s, action, -1)[2] == obs:
            out[got] = s
            got += 1
    return out[:got]
