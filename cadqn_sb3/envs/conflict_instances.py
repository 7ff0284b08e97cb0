"""Random, always-solvable instances of the conflict game.

An instance is ``n`` robots on distinct nodes of the 2x2 board, each with a *target*
somewhere in the 4x4 neighbourhood ``{-1, 0, 1, 2}^2`` around the board (one ring
outside it). A robot's *goal node* is the board node nearest its target. On a box of
grid nodes the nearest node is the coordinate-wise clip of the target onto the box, and
it is unique, so the tie rule (lowest clockwise index first) never has to act.

Sampling distribution (documented in ``docs/decisions.md``):

1. start: a uniformly random placement of the robots on distinct board nodes;
2. goals: uniform over the goal configurations *reachable* from that start by
   collision-free joint moves, excluding the start itself (at least one robot off its
   goal). With 2 robots every placement is reachable; with 3 or 4 only those that keep
   the robots' cyclic order;
3. targets: each robot's target uniform over the 4 neighbourhood nodes whose nearest
   board node is its goal (one of them is the goal node itself).
"""

from dataclasses import dataclass
from functools import cache

import numpy as np

from cadqn_sb3.core import CLOCKWISE
from cadqn_sb3.envs.conflict_board import (
    BOARD_SIZE,
    MAX_ROBOTS,
    MIN_ROBOTS,
    Config,
    configurations,
    distances_from,
    node_index,
    steps_to_goal,
)

#: Coordinates a target may take on each axis: the board plus one ring around it.
TARGET_COORDS = tuple(range(-1, BOARD_SIZE + 1))


@dataclass(frozen=True)
class ConflictInstance:
    """One conflict game: where the robots start and where their targets are.

    :param start: board node index of each robot.
    :param targets: ``(n, 2)`` target coordinates, each in ``TARGET_COORDS``.
    """

    start: Config
    targets: tuple[tuple[int, int], ...]

    @property
    def n_robots(self) -> int:
        return len(self.start)

    @property
    def goals(self) -> Config:
        """Board node index of each robot's goal (the node nearest its target)."""
        return tuple(goal_node(t) for t in self.targets)

    def validate(self) -> None:
        """Raise ``ValueError`` unless this is a legal, solvable, unsolved instance."""
        n = self.n_robots
        if not MIN_ROBOTS <= n <= MAX_ROBOTS:
            raise ValueError(f"n_robots must be in {MIN_ROBOTS}..{MAX_ROBOTS}, got {n}")
        if len(self.targets) != n:
            raise ValueError(f"need one target per robot, got {len(self.targets)} for {n} robots")
        if len(set(self.start)) != n or not all(0 <= k < len(CLOCKWISE) for k in self.start):
            raise ValueError(f"start nodes must be distinct board nodes 0..3, got {self.start}")
        if any(not (tx in TARGET_COORDS and ty in TARGET_COORDS) for tx, ty in self.targets):
            raise ValueError(f"targets must lie in {TARGET_COORDS}^2, got {self.targets}")
        if len(set(self.goals)) != n:
            raise ValueError(f"goal nodes must be distinct, got {self.goals} from targets {self.targets}")
        if tuple(self.start) == self.goals:
            raise ValueError(f"instance is already solved: start {self.start} == goals {self.goals}")
        if steps_to_goal(self.start, self.goals) is None:
            raise ValueError(f"goals {self.goals} are unreachable from {self.start}")


def goal_node(target: tuple[int, int] | np.ndarray) -> int:
    """Board node nearest ``target`` (the coordinate-wise clip onto the board)."""
    return node_index(np.clip(np.asarray(target), 0, BOARD_SIZE - 1))


@cache
def targets_for_goal(goal: int) -> tuple[tuple[int, int], ...]:
    """The neighbourhood nodes whose nearest board node is ``goal``."""
    return tuple((x, y) for y in TARGET_COORDS for x in TARGET_COORDS if goal_node((x, y)) == goal)


@cache
def goal_choices(start: Config) -> tuple[Config, ...]:
    """Goal configurations the generator may pick for ``start``: reachable, not ``start``."""
    return tuple(sorted(c for c in distances_from(start) if c != start))


def sample_instance(rng: np.random.Generator, n_robots: int) -> ConflictInstance:
    """Draw an instance from the documented distribution using ``rng`` only."""
    if not MIN_ROBOTS <= n_robots <= MAX_ROBOTS:
        raise ValueError(f"n_robots must be in {MIN_ROBOTS}..{MAX_ROBOTS}, got {n_robots}")
    starts = configurations(n_robots)
    start = starts[rng.integers(len(starts))]
    choices = goal_choices(start)
    goals = choices[rng.integers(len(choices))]
    targets = []
    for g in goals:
        options = targets_for_goal(g)
        targets.append(options[rng.integers(len(options))])
    return ConflictInstance(start=start, targets=tuple(targets))


def optimal_return(instance: ConflictInstance, step_penalty: float = 0.1, success_bonus: float = 1.0) -> float:
    """The best undiscounted return of ``instance``: solved in the fewest joint steps k,
    ``(success_bonus - step_penalty) - step_penalty * (k - 1)``, i.e. ``1 - 0.1 k``."""
    k = steps_to_goal(instance.start, instance.goals)
    if k is None:
        raise ValueError(f"instance {instance} is unsolvable")
    return success_bonus - step_penalty * k
