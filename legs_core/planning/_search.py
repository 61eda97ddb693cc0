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

import numpy as np
from numba import njit

N_ACTIONS = 6
LOOK = 4
FIND = 5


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
def _step(
    pose, target, action, det, next_pose, fan_start, fan_cells, fan_p, fan_q, probs, find_cell, rewards
):  # type: ignore[no-untyped-def]
    """One draw of G(s, a); rewards = (move, look, find_correct, find_wrong).

    LOOK detects the target with P_v and each other visible cell with `fan_q` (the chance that a
    look-alike seen there before shows up again); the observation is the detected cell of most
    root belief, or -1."""
    if action < LOOK:
        return next_pose[pose, action], det, -1, rewards[0], False
    if action == LOOK:
        obs = -1
        best = -1.0
        for k in range(fan_start[pose], fan_start[pose + 1]):
            c = fan_cells[k]
            chance = fan_p[k] if c == target else fan_q[k]
            if probs[c] > best and np.random.random() < chance:
                best = probs[c]
                obs = c
        if obs >= 0:
            return pose, obs, obs, rewards[1], False
        return pose, det, -1, rewards[1], False
    named = find_cell[pose]
    if det >= 0 and fan_probability(pose, det, fan_start, fan_cells, fan_p) >= 0.0:
        named = det
    if named == target:
        return pose, det, -1, rewards[2], True
    return pose, det, -1, rewards[3], True


@njit(cache=True)
def _rollout_action(pose, target, det, width, explore, next_pose, fan_start, fan_cells, fan_p):  # type: ignore[no-untyped-def]
    """The rollout policy: FIND once something was detected and is still in view (a known
    look-alike as readily as the target, so rollouts pay for ambiguity); otherwise, with
    probability `explore` a uniform move or LOOK, else LOOK when the simulated target is in the fan
    and head for it when it is not (turn toward the larger offset, then forward; a blocked forward
    turns instead)."""
    if det >= 0 and fan_probability(pose, det, fan_start, fan_cells, fan_p) >= 0.0:
        return FIND
    if np.random.random() < explore:
        return np.random.randint(LOOK + 1)
    if fan_probability(pose, target, fan_start, fan_cells, fan_p) > 0.0:
        return LOOK
    cell = pose // 4
    heading = pose % 4
    dx = target % width - cell % width
    dy = target // width - cell // width
    if abs(dx) >= abs(dy):
        want = 0 if dx > 0 else 2
    else:
        want = 1 if dy > 0 else 3
    turn = (want - heading) % 4
    if turn == 0 and next_pose[pose, 0] != pose:
        return 0  # FORWARD
    if turn == 1:
        return 2  # TURN_LEFT
    if turn == 3:
        return 3  # TURN_RIGHT
    return 2 + np.random.randint(2)


@njit(cache=True)
def _leaf_value(pose, target, width, reach, gamma, find_correct):  # type: ignore[no-untyped-def]
    """Optimistic value of a state the horizon cut off: the target found after walking the
    Manhattan distance less the sensor's reach, a turn, a LOOK and a FIND (obstacles ignored)."""
    cell = pose // 4
    dist = abs(target % width - cell % width) + abs(target // width - cell // width)
    steps = max(0, dist - reach) + 3
    return find_correct * gamma**steps


@njit(cache=True)
def _rollout(  # type: ignore[no-untyped-def]
    pose,
    target,
    det,
    steps,
    gamma,
    width,
    explore,
    reach,
    next_pose,
    fan_start,
    fan_cells,
    fan_p,
    fan_q,
    probs,
    find_cell,
    rewards,
):
    """Discounted return of the rollout policy for `steps` steps, plus the leaf value if the
    horizon, not a FIND, ended it (reach < 0 turns the leaf value off)."""
    total = 0.0
    discount = 1.0
    for _ in range(steps):
        action = _rollout_action(pose, target, det, width, explore, next_pose, fan_start, fan_cells, fan_p)
        pose, det, _obs, r, terminal = _step(
            pose,
            target,
            action,
            det,
            next_pose,
            fan_start,
            fan_cells,
            fan_p,
            fan_q,
            probs,
            find_cell,
            rewards,
        )
        total += discount * r
        discount *= gamma
        if terminal:
            return total
    if reach >= 0:
        total += discount * _leaf_value(pose, target, width, reach, gamma, rewards[2])
    return total


@njit(cache=True)
def new_node(meta, node_n, q_n, q_v, q_child, part_n):  # type: ignore[no-untyped-def]
    """Allocate a node; -1 when the arrays are full."""
    v = meta[0]
    if v >= node_n.size:
        return -1
    meta[0] += 1
    node_n[v] = 0
    part_n[v] = 0
    for a in range(N_ACTIONS):
        q_n[v, a] = 0
        q_v[v, a] = 0.0
        q_child[v, a] = -1
    return v


@njit(cache=True)
def child_of(v, action, obs, q_child, edge_obs, edge_node, edge_next):  # type: ignore[no-untyped-def]
    e = q_child[v, action]
    while e >= 0:
        if edge_obs[e] == obs:
            return edge_node[e]
        e = edge_next[e]
    return -1


@njit(cache=True)
def _select(v, c, node_n, q_n, q_v, n_actions):  # type: ignore[no-untyped-def]
    """UCB1 over the first `n_actions` actions; untried ones first, in random order."""
    untried = 0
    for a in range(n_actions):
        if q_n[v, a] == 0:
            untried += 1
    if untried > 0:
        pick = np.random.randint(untried)
        for a in range(n_actions):
            if q_n[v, a] == 0:
                if pick == 0:
                    return a
                pick -= 1
    log_n = np.log(node_n[v])
    best_a = 0
    best = -np.inf
    for a in range(n_actions):
        score = q_v[v, a] + c * np.sqrt(log_n / q_n[v, a])
        if score > best:
            best = score
            best_a = a
    return best_a


@njit(cache=True)
def _find_allowed(v, root, pose, det, probs, find_min, find_cell, fan_start, fan_cells, fan_p):  # type: ignore[no-untyped-def]
    """FIND is a preferred-actions prune (Silver and Veness' domain knowledge): tried at the root,
    after a detection still in view, or where the best cell in view holds `find_min` root belief.
    Everywhere else its expected reward is near find_wrong, and trying it once per new node would
    only drag every value estimate down."""
    if v == root:
        return True
    if det >= 0 and fan_probability(pose, det, fan_start, fan_cells, fan_p) >= 0.0:
        return True
    named = find_cell[pose]
    return named >= 0 and probs[named] >= find_min


@njit(cache=True)
def _keep_particle(v, target, part, part_n):  # type: ignore[no-untyped-def]
    """Reservoir-sample the states that pass through node v (POMCP's belief in the tree)."""
    k = part.shape[1]
    seen = part_n[v]
    if seen < k:
        part[v, seen] = target
    else:
        j = np.random.randint(seen + 1)
        if j < k:
            part[v, j] = target
    part_n[v] = seen + 1


@njit(cache=True)
def search(  # type: ignore[no-untyped-def]
    n_sims,
    root,
    root_pose,
    cdf,
    probs,
    pool,
    find_cell,
    find_min,
    next_pose,
    fan_start,
    fan_cells,
    fan_p,
    fan_q,
    rewards,
    gamma,
    c,
    max_depth,
    width,
    explore,
    reach,
    meta,
    node_n,
    q_n,
    q_v,
    q_child,
    edge_obs,
    edge_node,
    edge_next,
    part,
    part_n,
    keep_particles,
):
    """Run n_sims simulations from `root`; returns the deepest tree depth reached.

    Root states come from `pool` (particles) when it is non-empty, else from the belief's `cdf`.
    """
    path_v = np.empty(max_depth, dtype=np.int64)
    path_a = np.empty(max_depth, dtype=np.int64)
    path_r = np.empty(max_depth, dtype=np.float64)
    deepest = 0
    for _ in range(n_sims):
        if pool.size > 0:
            target = pool[np.random.randint(pool.size)]
        else:
            target = min(np.searchsorted(cdf, np.random.random() * cdf[-1], side="right"), cdf.size - 1)
        pose = root_pose
        det = -1
        v = root
        depth = 0
        terminal = False
        while depth < max_depth:
            if keep_particles:
                _keep_particle(v, target, part, part_n)
            allowed = _find_allowed(
                v, root, pose, det, probs, find_min, find_cell, fan_start, fan_cells, fan_p
            )
            a = _select(v, c, node_n, q_n, q_v, N_ACTIONS if allowed else FIND)
            pose2, det2, obs, r, terminal = _step(
                pose, target, a, det, next_pose, fan_start, fan_cells, fan_p, fan_q, probs, find_cell, rewards
            )
            path_v[depth] = v
            path_a[depth] = a
            path_r[depth] = r
            depth += 1
            if terminal:
                break
            child = child_of(v, a, obs, q_child, edge_obs, edge_node, edge_next)
            pose = pose2
            det = det2
            if child < 0:  # expand one node, then roll out from it
                child = new_node(meta, node_n, q_n, q_v, q_child, part_n)
                if child >= 0:
                    e = meta[1]
                    meta[1] += 1
                    edge_obs[e] = obs
                    edge_node[e] = child
                    edge_next[e] = q_child[v, a]
                    q_child[v, a] = e
                break
            v = child
        # the rollout from the new leaf; at the horizon it adds only the leaf value, if any
        tail = 0.0
        if not terminal:
            tail = _rollout(
                pose, target, det, max_depth - depth, gamma, width, explore, reach,
                next_pose, fan_start, fan_cells, fan_p, fan_q, probs, find_cell, rewards,
            )  # fmt: skip
        deepest = max(deepest, depth)
        value = tail
        for i in range(depth - 1, -1, -1):
            value = path_r[i] + gamma * value
            vi = path_v[i]
            ai = path_a[i]
            node_n[vi] += 1
            q_n[vi, ai] += 1
            q_v[vi, ai] += (value - q_v[vi, ai]) / q_n[vi, ai]
    return deepest
