"""The conflict game's board: the paper's 2x2 context region and its joint-move graph.

The board is a 4-cycle, so robots cannot pass each other. A *configuration* is a tuple
of node indices (into :data:`~cadqn_sb3.core.CLOCKWISE`), one per robot, all distinct.
Everything here is derived from the core move table and collision rules, never retyped.
"""

from collections import deque
from functools import cache
from itertools import permutations, product

import numpy as np

from cadqn_sb3.core import CLOCKWISE, MOVES, N_ACTIONS, Action, has_collision

BOARD_SIZE = 2
N_NODES = len(CLOCKWISE)
MIN_ROBOTS, MAX_ROBOTS = 2, 4

Config = tuple[int, ...]


def node_index(xy: np.ndarray | tuple[int, int]) -> int:
    """Index of the board node at ``xy``, or -1 if ``xy`` is off the board."""
    x, y = int(xy[0]), int(xy[1])
    for k, (cx, cy) in enumerate(CLOCKWISE):
        if (cx, cy) == (x, y):
            return k
    return -1


#: ``NEXT_NODE[k, a]``: the node reached from node ``k`` by action ``a``, -1 if off the board.
NEXT_NODE = np.array([[node_index(CLOCKWISE[k] + MOVES[a]) for a in range(N_ACTIONS)] for k in range(N_NODES)])
NEXT_NODE.setflags(write=False)

#: ``NODE_MASK[k]``: the available actions on node ``k``.
NODE_MASK = NEXT_NODE >= 0
NODE_MASK.setflags(write=False)


def apply_joint_action(config: Config, actions: tuple[int, ...]) -> Config:
    """Configuration after every robot plays its action; a move off the board is a STAY."""
    return tuple(k if NEXT_NODE[k, a] < 0 else int(NEXT_NODE[k, a]) for k, a in zip(config, actions, strict=False))


def collides(config: Config, nxt: Config) -> bool:
    """Whether the step ``config -> nxt`` has a vertex or swap collision."""
    return has_collision(CLOCKWISE[list(config)], CLOCKWISE[list(nxt)])


@cache
def successors(config: Config) -> tuple[tuple[tuple[int, ...], Config], ...]:
    """Every collision-free joint action from ``config`` (moves on the board only, in
    lexicographic order of the joint action) with the configuration it leads to."""
    options = [np.flatnonzero(NODE_MASK[k]).tolist() for k in config]
    out = []
    for actions in product(*options):
        nxt = apply_joint_action(config, actions)
        if not collides(config, nxt):
            out.append((tuple(int(a) for a in actions), nxt))
    return tuple(out)


@cache
def configurations(n_robots: int) -> tuple[Config, ...]:
    """All placements of ``n_robots`` robots on distinct board nodes."""
    return tuple(permutations(range(N_NODES), n_robots))


@cache
def distances_from(config: Config) -> dict[Config, int]:
    """Fewest collision-free joint steps from ``config`` to each reachable configuration."""
    dist = {config: 0}
    queue = deque([config])
    while queue:
        c = queue.popleft()
        for _, nxt in successors(c):
            if nxt not in dist:
                dist[nxt] = dist[c] + 1
                queue.append(nxt)
    return dist


def steps_to_goal(config: Config, goals: Config) -> int | None:
    """Fewest joint steps that put every robot on its goal, or None if unreachable.

    Every collision-free joint step can be played backwards (reverse each move), so the
    move graph is undirected and one BFS from the goal serves every start
    (``tests/test_conflict_board.py`` checks this on every configuration).
    """
    return distances_from(tuple(goals)).get(tuple(config))


def optimal_joint_action(config: Config, goals: Config) -> tuple[int, ...]:
    """The first (lexicographic) joint action on a shortest path from ``config`` to ``goals``;
    all STAY when already there. Raises ``ValueError`` if ``goals`` is unreachable."""
    dist = distances_from(tuple(goals))
    here = dist.get(tuple(config))
    if here is None:
        raise ValueError(f"goal configuration {goals} is unreachable from {config}")
    if here == 0:
        return (int(Action.STAY),) * len(config)
    for actions, nxt in successors(tuple(config)):
        if dist.get(nxt) == here - 1:
            return actions
    raise AssertionError("BFS distances are inconsistent")  # unreachable by construction
