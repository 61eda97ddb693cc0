"""The POMDP tuple (S, A, T, R, gamma) of the paper's section 3.1, minus observations.

State s = (s_r, s_o): the robot pose and the hidden target cell; the obstacle map is known and the
target never moves, so T only changes the pose.

Actions: four deterministic motion primitives in the robot frame, LOOK and FIND.
- FORWARD / BACKWARD move one cell along / against the heading; a move into an obstacle or off the
  map leaves the pose unchanged (the step is still paid for).
- TURN_LEFT / TURN_RIGHT rotate by 90 degrees in place.
- LOOK takes a vision observation (the fan sensor) and changes nothing.
- FIND names one cell and ends the episode. It names the cell in the robot's current field of view
  that holds the most belief (`find_target`): the object the robot sees best, in its own
  judgement. It succeeds iff that cell is the true target cell, and fails when nothing is in view.

Poses are packed as integers, pose = (y * W + x) * 4 + heading, so that compiled planners index
transition tables directly.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from .config import RewardConfig
from .world import HEADING_VECTORS, Pose, World


class Action(IntEnum):
    FORWARD = 0
    BACKWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3
    LOOK = 4
    FIND = 5

    @property
    def is_move(self) -> bool:
        return self <= Action.TURN_RIGHT


N_ACTIONS = len(Action)
MOVES = (Action.FORWARD, Action.BACKWARD, Action.TURN_LEFT, Action.TURN_RIGHT)


def pack_pose(world: World, pose: Pose) -> int:
    return (pose.y * world.width + pose.x) * 4 + pose.heading


def unpack_pose(world: World, index: int) -> Pose:
    cell, heading = divmod(int(index), 4)
    return Pose(cell % world.width, cell // world.width, heading)


def transition(world: World, pose: Pose, action: Action) -> Pose:
    """T(s'|s, a) = 1 for the one pose the primitive leads to (section 3.1)."""
    if action == Action.TURN_LEFT:
        return Pose(pose.x, pose.y, (pose.heading + 1) % 4)
    if action == Action.TURN_RIGHT:
        return Pose(pose.x, pose.y, (pose.heading - 1) % 4)
    if action in (Action.FORWARD, Action.BACKWARD):
        dx, dy = HEADING_VECTORS[pose.heading]
        sign = 1 if action == Action.FORWARD else -1
        x, y = pose.x + sign * dx, pose.y + sign * dy
        return Pose(x, y, pose.heading) if world.is_free(x, y) else pose
    return pose


def transition_table(world: World) -> np.ndarray:
    """(n_poses, 4) next packed pose for each motion primitive, for compiled planners."""
    n_poses = world.n_cells * 4
    table = np.empty((n_poses, len(MOVES)), dtype=np.int64)
    for index in range(n_poses):
        pose = unpack_pose(world, index)
        for a in MOVES:
            table[index, a] = pack_pose(world, transition(world, pose, a))
    return table


def step_reward(reward: RewardConfig, action: Action, found: bool = False) -> float:
    """R(s, a): +find_correct / find_wrong for FIND, a small cost for moves and LOOK."""
    if action == Action.FIND:
        return reward.find_correct if found else reward.find_wrong
    return reward.look if action == Action.LOOK else reward.move
