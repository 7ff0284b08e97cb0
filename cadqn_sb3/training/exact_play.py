"""Exact greedy self-play of a deterministic policy on every instance of the conflict game.

The conflict game is small: for ``n`` robots, every *state* is a target tuple (which fixes
the goals) and a placement of the robots, and a deterministic policy that every robot
runs on its own observation makes each state lead to exactly one next state, a collision
or the solution. :class:`ExactGames` enumerates every state once, with each robot's
network input and corner, and then scores any policy on the *exact* instance
distribution of :func:`~cadqn_sb3.envs.conflict_instances.sample_instance` (every
instance with its probability) in a few milliseconds: the expected collision-free and
solved rates and the gap to the exact optimum that ``cadqn evaluate`` estimates from
random instances.

A policy is given as one action per *decision*: a distinct pair (network input, corner).
In ``paper`` mode one input occurs at several corners, and a network picks the masked
argmax of one Q-vector there; :func:`decisions_of` reads that choice off Q-values.
"""

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from itertools import permutations, product

import numpy as np

from cadqn_sb3.core import CLOCKWISE, CONFLICT_STATE_SIZE, collide
from cadqn_sb3.core.observation import check_obs_mode, network_input
from cadqn_sb3.envs.conflict_board import (
    MAX_ROBOTS,
    MIN_ROBOTS,
    NEXT_NODE,
    NODE_MASK,
    configurations,
    distances_from,
    steps_to_goal,
)
from cadqn_sb3.envs.conflict_game import (
    COLLISION_REWARD,
    DEFAULT_MAX_STEPS,
    STEP_REWARD,
    SUCCESS_REWARD,
)
from cadqn_sb3.envs.conflict_instances import goal_choices, goal_node, targets_for_goal

ROBOT_COUNTS = tuple(range(MIN_ROBOTS, MAX_ROBOTS + 1))
#: How a game ends (:meth:`CountTable.successor`, :meth:`ExactGames.trajectories`).
COLLIDED, SOLVED, TRUNCATED = -1, -2, -3
_ALL_TARGETS = tuple(t for g in range(len(CLOCKWISE)) for t in targets_for_goal(g))


def states_of(nodes: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """``(m, n, 12)``: every robot's 12-number state for ``m`` placements at once.

    :param nodes: ``(m, n)`` distinct board node indices (clockwise order).
    :param targets: ``(m, n, 2)`` target coordinates.

    The vectorised twin of :func:`cadqn_sb3.core.conflict_states` for collision-free
    placements (a test checks them equal on every state).
    """
    m, n = nodes.shape
    signs = np.sign(targets - CLOCKWISE[nodes]).astype(np.float32)
    table = np.zeros((m, len(CLOCKWISE), 3), dtype=np.float32)
    rows = np.arange(m)[:, None]
    table[rows, nodes, :2] = signs
    # robot i reads the table clockwise from its own node, with its own flag set
    order = (nodes[:, :, None] + np.arange(len(CLOCKWISE))) % len(CLOCKWISE)
    out = table[rows[:, :, None], order]
    out[:, :, 0, 2] = 1.0
    return out.reshape(m, n, CONFLICT_STATE_SIZE)


@dataclass
class CountTable:
    """Every state of the game with one robot count that a game can be in before a step:
    a target tuple and a placement from which its goals are reachable, not the goals.

    :param n_robots: the count.
    :param configs: ``(C, n)`` placements (``configurations(n)``).
    :param targets: ``(T, n, 2)`` every target tuple with distinct goals.
    :param goal_config: ``(T,)`` placement index of each target tuple's goals.
    :param state_tuple: ``(S,)`` target tuple of each state; ``state_placement``: its placement.
    :param state_index: ``(T * C,)`` state of target tuple ``t`` and placement ``c`` at
        ``t * C + c``, -1 where there is none.
    :param decision: ``(S, n)`` decision index of each robot at each state.
    :param starts: ``(P,)`` states an instance can start from; ``weight``: their
        probabilities under the instance distribution; ``optimal``: their best returns.
    """

    n_robots: int
    configs: np.ndarray
    targets: np.ndarray
    goal_config: np.ndarray
    state_tuple: np.ndarray
    state_placement: np.ndarray
    state_index: np.ndarray
    decision: np.ndarray
    starts: np.ndarray
    weight: np.ndarray
    optimal: np.ndarray

    def successor(self, states: np.ndarray, joint: np.ndarray) -> np.ndarray:
        """The state after each of ``states`` when its robots play ``joint`` (``(m, n)``; a
        move off the board is a STAY), or :data:`COLLIDED` / :data:`SOLVED`."""
        tuples = self.state_tuple[states]
        before = self.configs[self.state_placement[states]]
        moved = NEXT_NODE[before, joint]
        after = np.where(moved < 0, before, moved)
        placement = _placement_index(after, self.n_robots)
        solved = placement == self.goal_config[tuples]
        state = self.state_index[tuples * len(self.configs) + np.maximum(placement, 0)]
        return np.where(collide(before, after), COLLIDED, np.where(solved, SOLVED, state))


def _placement_index(nodes: np.ndarray, n: int) -> np.ndarray:
    """Index in ``configurations(n)`` of each row of ``nodes`` (-1 if two robots share a node)."""
    return _placement_lookup(n)[nodes @ (len(CLOCKWISE) ** np.arange(n))]


@cache
def _placement_lookup(n: int) -> np.ndarray:
    """Base-4 code of a placement -> its index in ``configurations(n)`` (-1: not a placement)."""
    lookup = np.full(len(CLOCKWISE) ** n, -1)
    for k, c in enumerate(configurations(n)):
        lookup[np.dot(c, len(CLOCKWISE) ** np.arange(n))] = k
    lookup.setflags(write=False)
    return lookup


@dataclass
class ExactScore:
    """Exact expected results of one robot count (the quantities of ``cadqn evaluate``)."""

    n_robots: int
    collision_free: float
    solved: float
    mean_return: float
    mean_optimal_return: float
    mean_gap: float


class ExactGames:
    """Every state of the conflict game with 2, 3 and 4 robots, for exact scoring.

    :param obs_mode: what the network reads, ``"paper"`` or ``"extended"``.
    :param counts: the robot counts to enumerate.
    :param max_steps: the step limit (the registered env's 20).

    :attr inputs: ``(U, d)`` distinct network inputs; :attr:`decision_input` and
        :attr:`decision_corner` give each decision's input row and corner.
    """

    def __init__(self, obs_mode: str = "paper", counts: tuple[int, ...] = ROBOT_COUNTS, max_steps: int = DEFAULT_MAX_STEPS):
        self.obs_mode = check_obs_mode(obs_mode)
        self.max_steps = max_steps
        raw = []  # per count: (states (S, n, d+1) with corner last, CountTable pieces)
        for n in counts:
            raw.append(_enumerate(n, obs_mode))
        keys = np.concatenate([r[0].reshape(-1, r[0].shape[-1]) for r in raw])
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        self.decision_corner = uniq[:, -1].astype(np.int64)
        inputs, self.decision_input = np.unique(uniq[:, :-1], axis=0, return_inverse=True)
        self.inputs = inputs.astype(np.float32)
        self.decision_input = self.decision_input.reshape(-1)
        self.tables: dict[int, CountTable] = {}
        offset = 0
        for n, (states, pieces) in zip(counts, raw, strict=True):
            size = states.shape[0] * n
            self.tables[n] = CountTable(n_robots=n, decision=inverse[offset : offset + size].reshape(-1, n), **pieces)
            offset += size

    @property
    def n_decisions(self) -> int:
        return len(self.decision_corner)

    def trajectories(
        self, actions: np.ndarray, n: int, starts: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Play ``starts`` (positions in ``tables[n].starts``; default all) with every robot
        on ``actions`` (one per decision); see :func:`walk` for what is returned."""
        table = self.tables[n]
        first = table.starts if starts is None else table.starts[starts]
        return walk(first, lambda states, _: table.successor(states, actions[table.decision[states]]), self.max_steps)

    def score(self, actions: np.ndarray, n: int) -> ExactScore:
        """The exact expected results of count ``n`` under ``actions``."""
        table = self.tables[n]
        _, outcome, steps = self.trajectories(actions, n)
        returns = episode_returns(outcome, steps)
        w = table.weight
        return ExactScore(
            n_robots=n,
            collision_free=float(w @ (outcome != COLLIDED)),
            solved=float(w @ (outcome == SOLVED)),
            mean_return=float(w @ returns),
            mean_optimal_return=float(w @ table.optimal),
            mean_gap=float(w @ (table.optimal - returns)),
        )


Step = Callable[[np.ndarray, np.ndarray], np.ndarray]


def walk(first: np.ndarray, step: Step, max_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Play games from states ``first`` until they end or ``max_steps`` steps have passed.

    :param step: ``step(states, rows)``: the successor (a state, :data:`COLLIDED` or
        :data:`SOLVED`) of the live games ``rows``, now at ``states``.

    Returns ``(visited, outcome, steps)``: ``(P, max_steps)`` the state before each step
    (-1 once the game is over), each game's :data:`COLLIDED` / :data:`SOLVED` /
    :data:`TRUNCATED`, and the number of steps played.
    """
    cur = np.array(first, dtype=np.int64)
    visited = np.full((len(cur), max_steps), -1)
    steps = np.zeros(len(cur), dtype=np.int64)
    for t in range(max_steps):
        live = np.flatnonzero(cur >= 0)
        if not len(live):
            break
        visited[live, t] = cur[live]
        steps[live] += 1
        cur[live] = step(cur[live], live)
    return visited, np.where(cur >= 0, TRUNCATED, cur), steps


def episode_returns(outcome: np.ndarray, steps: np.ndarray, collision_reward: float = COLLISION_REWARD) -> np.ndarray:
    """The undiscounted return of games that ended with ``outcome`` after ``steps`` steps."""
    last = np.where(outcome == COLLIDED, collision_reward, np.where(outcome == SOLVED, SUCCESS_REWARD, STEP_REWARD))
    return STEP_REWARD * (steps - 1) + last


def _enumerate(n: int, obs_mode: str) -> tuple[np.ndarray, dict]:
    """Every state of count ``n``: its decision keys ``(S, n, d + 1)`` (input, corner) and
    the :class:`CountTable` fields other than ``decision``."""
    configs = np.array(configurations(n), dtype=np.int64)
    target_tuples = [t for t in product(_ALL_TARGETS, repeat=n) if len({goal_node(x) for x in t}) == n]
    targets = np.array(target_tuples, dtype=np.int64)  # (T, n, 2)
    index = {c: k for k, c in enumerate(configurations(n))}
    goal_config = np.array([index[tuple(goal_node(x) for x in t)] for t in target_tuples])
    # the placements a game with goals g can be in before a step: every one g is reachable from, but g
    before = {
        g: [index[c] for c in sorted(distances_from(configurations(n)[g])) if c != configurations(n)[g]]
        for g in set(goal_config.tolist())
    }
    state_tuple = np.concatenate([np.full(len(before[g]), t) for t, g in enumerate(goal_config)])
    state_placement = np.concatenate([before[g] for g in goal_config]).astype(np.int64)
    state_index = np.full(len(targets) * len(configs), -1)
    state_index[state_tuple * len(configs) + state_placement] = np.arange(len(state_tuple))
    nodes = configs[state_placement]
    states = states_of(nodes, targets[state_tuple])
    keys = np.concatenate([network_input(states, NODE_MASK[nodes], obs_mode), nodes[:, :, None].astype(np.float32)], axis=-1)
    # every such state is a start: P(start) * P(goals | start) * P(targets | goals)
    start = [configurations(n)[c] for c in state_placement]
    goals = [configurations(n)[goal_config[t]] for t in state_tuple]
    weight = np.array([1.0 / (len(configs) * len(goal_choices(c)) * len(CLOCKWISE) ** n) for c in start])
    optimal = np.array([SUCCESS_REWARD + STEP_REWARD * (steps_to_goal(c, g) - 1) for c, g in zip(start, goals, strict=True)])
    pieces = {
        "configs": configs,
        "targets": targets,
        "goal_config": goal_config,
        "state_tuple": state_tuple,
        "state_placement": state_placement,
        "state_index": state_index,
        "starts": np.arange(len(state_tuple)),
        "weight": weight,
        "optimal": optimal,
    }
    return keys, pieces


def decisions_of(games: ExactGames, q_values: np.ndarray) -> np.ndarray:
    """The masked argmax of ``q_values`` (``(U, 5)``, one row per input) at every decision."""
    q = q_values[games.decision_input]
    return np.where(NODE_MASK[games.decision_corner], q, -np.inf).argmax(axis=1)


def behaviours(games: ExactGames) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per input row: its decisions and every distinct action tuple a preference order
    over the 5 actions can give them (``(decisions, (B, len(decisions)) actions)``)."""
    orders = np.array(list(permutations(range(5))))
    rank = np.argsort(orders, axis=1)  # rank[o, a]: position of action a in order o
    by_input = np.argsort(games.decision_input, kind="stable")
    bounds = np.searchsorted(games.decision_input[by_input], np.arange(len(games.inputs) + 1))
    out = []
    for u in range(len(games.inputs)):
        dec = by_input[bounds[u] : bounds[u + 1]]
        masks = NODE_MASK[games.decision_corner[dec]]  # (k, 5)
        choice = np.where(masks[None], rank[:, None, :], 99).argmin(axis=2)  # (120, k)
        out.append((dec, np.unique(choice, axis=0)))
    return out
