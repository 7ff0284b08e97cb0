"""One robot's plan of one decision, as the CA-DQN planner
(:class:`~cadqn_sb3.runtime.cadqn_planner.CadqnPlanner`) makes it from the robot's own
sensing and memory: what its policy reads, what the right of way leaves of it, where
each move leads, and the robot's picture of its grid (cells ``(x, y)`` of its context
grid, as in :mod:`cadqn_sb3.core`)."""

from dataclasses import dataclass

import numpy as np

from cadqn_sb3.runtime.scenario import Node


@dataclass(frozen=True, eq=False)
class RobotPlan:
    """One robot's plan of one decision (compared by identity: its arrays have no
    single truth value)."""

    # The SI verdict: a conflict on the 2x2 board whose top-left cell is ``origin``
    # (None when conflict-free).
    conflict: bool
    origin: Node | None
    # What the policy reads: the state (12 numbers on a board, else 2) and the mask of
    # the game's moves, ``(5,)``; ``allowed`` is what the right of way leaves of the
    # mask (a move it forbids becomes STAY).
    state: np.ndarray
    mask: np.ndarray
    allowed: np.ndarray
    # Where each action leads: ``(point, on_target)``, the world position of the node it
    # ends at and whether a target pulled that node onto itself.
    destinations: list[tuple[np.ndarray, bool]]
    # The robot's picture: its own and goal cells, its board mates' cells and goals as it
    # pictures them (``board[mate] = (cell, goal)``), the cells of the neighbours it
    # senses, and the nodes of the live targets it remembers in the box with their need.
    own: Node
    goal: Node
    board: dict[int, tuple[Node, Node]]
    neighbours: list[Node]
    targets: list[tuple[Node, float]]
