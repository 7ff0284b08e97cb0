"""The conflict game as a multi-agent (PettingZoo ``ParallelEnv``) core."""

from functools import lru_cache
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from cadqn_sb3.core import CLOCKWISE, CONFLICT_STATE_SIZE, N_ACTIONS, conflict_states, has_collision
from cadqn_sb3.envs.conflict_board import MAX_ROBOTS, MIN_ROBOTS, NEXT_NODE, NODE_MASK
from cadqn_sb3.envs.conflict_instances import TARGET_COORDS, ConflictInstance, sample_instance
from cadqn_sb3.envs.rendering import BOARD, ICON, ROBOT_COLOURS, GridCanvas, ansi_grid, with_legend

STEP_REWARD = -0.1
SUCCESS_REWARD = 1.0 + STEP_REWARD  # +0.9: the best return of a game
COLLISION_REWARD = -1.0
DEFAULT_MAX_STEPS = 20


def check_options(options: object, valid: tuple[str, ...]) -> dict:
    """``options`` as a dict (``{}`` for None); ``ValueError`` unless it is a dict. Keys
    other than ``valid`` are ignored, as the PettingZoo and Gymnasium API tests require."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict (keys {list(valid)}) or None, got {type(options).__name__}")
    return options


def check_instance(instance: object) -> ConflictInstance:
    """``instance`` if it is a :class:`ConflictInstance`, else ``ValueError``."""
    if not isinstance(instance, ConflictInstance):
        raise ValueError(
            f"options['instance'] must be a ConflictInstance (see sample_instance), got {type(instance).__name__} "
            f"{instance!r:.60}"
        )
    return instance


def check_n_robots(n_robots: int) -> int:
    """Return ``n_robots`` as an int, or raise ``ValueError`` naming the valid range."""
    if isinstance(n_robots, bool) or not isinstance(n_robots, (int, np.integer)) or not MIN_ROBOTS <= n_robots <= MAX_ROBOTS:
        raise ValueError(f"n_robots must be an integer in {MIN_ROBOTS}..{MAX_ROBOTS}, got {n_robots!r}")
    return int(n_robots)


class ConflictGame(ParallelEnv):
    """
    ## Description

    The CA-DQN conflict scenario (paper Sec. II-D): 2 to 4 robots on the paper's 2x2
    context region must each reach their *goal node*, the board node nearest their target
    (targets may lie one ring outside the board), moving simultaneously without
    colliding. The board is a 4-cycle, so robots cannot pass each other; only solvable
    instances are drawn (see :mod:`cadqn_sb3.envs.conflict_instances`).

    ## Action Space

    ``Discrete(5)`` per agent: 0 LEFT, 1 UP, 2 RIGHT, 3 DOWN, 4 STAY. A move that would
    leave the board is not available (``infos[agent]["action_mask"]``) and, if played,
    is a STAY.

    ## Observation Space

    ``Box(-1, 1, (12,), float32)`` per agent: the 4 board nodes read clockwise from the
    agent's own node, 3 numbers each — own node ``[sign(xT-x), sign(yT-y), 1]``, a node
    with another robot ``[sign(xTn-xn), sign(yTn-yn), 0]``, an empty node ``[0, 0, 0]``.

    ## Starting State

    A random instance (``reset(options={"instance": ConflictInstance(...)})`` sets one).

    ## Reward

    Shared by all agents: -0.1 a step; +0.9 on the step on which every robot stands on its
    goal; -1 on a step with a collision (two robots on one node, or two robots swapping
    nodes; following a robot into the node it leaves is allowed). A collision takes
    precedence. The best return is 0.9.

    ## Episode End

    Terminates on success or collision; truncates after ``max_steps`` steps.

    ## Arguments

    ``n_robots`` (2-4), ``max_steps`` (default 20), ``render_mode``: ``"human"`` (prints the
    text picture on every reset and step; ``render()`` prints it and returns None),
    ``"ansi"`` (``render()`` returns it) or ``"rgb_array"`` (a picture with a legend).

    ## Version History

    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "cadqn_conflict_v0",
        "render_modes": ["human", "ansi", "rgb_array"],
        "render_fps": 2,
    }

    def __init__(self, n_robots: int = 2, max_steps: int | None = DEFAULT_MAX_STEPS, render_mode: str | None = None):
        self.n_robots = check_n_robots(n_robots)
        if max_steps is not None and (
            isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1
        ):
            raise ValueError(f"max_steps must be a positive integer or None, got {max_steps!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.possible_agents = [f"robot_{i}" for i in range(self.n_robots)]
        self.agents: list[str] = []
        self._observation_space = spaces.Box(-1.0, 1.0, (CONFLICT_STATE_SIZE,), np.float32)
        self._action_space = spaces.Discrete(N_ACTIONS)
        self._observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self._action_spaces = {a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents}
        self._rng = np.random.default_rng()
        self.instance: ConflictInstance | None = None
        self.config: tuple[int, ...] = ()
        self.steps = 0
        self._goals: tuple[int, ...] = ()
        self._target_key: tuple[tuple[int, int], ...] = ()
        self._states: np.ndarray | None = None  # every robot's 12 numbers, for this config

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    # -- state ---------------------------------------------------------------------

    @property
    def positions(self) -> np.ndarray:
        """``(n, 2)`` board coordinates of the robots."""
        return CLOCKWISE[list(self.config)]

    @property
    def targets(self) -> np.ndarray:
        """``(n, 2)`` target coordinates of the robots."""
        return self._targets

    def states(self) -> np.ndarray:
        """``(n, 12)``: every robot's 12-number state (read-only; computed once per
        configuration and targets, in this process)."""
        if self._states is None:
            self._states = board_states(self.config, self._target_key)
        return self._states

    def observe(self, i: int) -> np.ndarray:
        """The 12-number state of robot ``i`` (a fresh array)."""
        return self.states()[i].copy()

    def action_mask(self, i: int) -> np.ndarray:
        """Available actions of robot ``i`` as bools (moves that stay on the board; STAY).

        ``infos[agent]["action_mask"]`` carries the same as int8, the dtype Gymnasium's
        ``Discrete.sample(mask=...)`` takes."""
        return NODE_MASK[self.config[i]].copy()

    def _get_obs(self) -> dict[str, np.ndarray]:
        states = self.states()
        return {a: states[i].copy() for i, a in enumerate(self.agents)}

    def _get_infos(self, collision: bool = False, solved: bool = False) -> dict[str, dict[str, Any]]:
        return {
            a: {"action_mask": self.action_mask(i).astype(np.int8), "collision": collision, "solved": solved}
            for i, a in enumerate(self.agents)
        }

    # -- dynamics ------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None):
        options = check_options(options, ("instance",))
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be an integer >= 0 or None, got {seed!r}")
            self._rng = np.random.default_rng(seed)
            for i, a in enumerate(self.possible_agents):
                self._action_spaces[a].seed(seed + i)
        instance = options.get("instance")
        if instance is None:
            instance = sample_instance(self._rng, self.n_robots)
        else:
            check_instance(instance)
            instance.validate()
            if instance.n_robots != self.n_robots:
                raise ValueError(f"instance has {instance.n_robots} robots, this game has n_robots={self.n_robots}")
        self.begin(instance)
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._get_infos()

    def begin(self, instance: ConflictInstance) -> None:
        """Start a game on ``instance`` (trusted: drawn by the generator or validated)."""
        self.instance = instance
        self._targets = np.array(instance.targets, dtype=np.int64)
        self._target_key = tuple((int(x), int(y)) for x, y in instance.targets)
        self.config = tuple(instance.start)
        self._goals = instance.goals
        self._states = None
        self.steps = 0
        self.agents = list(self.possible_agents)

    def advance(self, joint: tuple[int, ...]) -> tuple[float, bool, bool]:
        """Play one joint action (trusted ints 0..4); return (reward, collision, solved).

        Raises ``RuntimeError`` once the game has ended (until the next ``begin``/``reset``).
        """
        if not self.agents:
            raise RuntimeError(why_not_running(self.instance))
        before = self.config
        self.config = tuple(k if NEXT_NODE[k, a] < 0 else int(NEXT_NODE[k, a]) for k, a in zip(before, joint, strict=False))
        self._states = None
        self.steps += 1
        collision = has_collision(before, self.config)
        solved = not collision and self.config == self._goals
        reward = COLLISION_REWARD if collision else SUCCESS_REWARD if solved else STEP_REWARD
        if collision or solved:
            self.agents = []
        return reward, collision, solved

    def step(self, actions: dict[str, int]):
        if not self.agents:
            raise RuntimeError(why_not_running(self.instance))
        agents = list(self.agents)
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions missing for agents {missing}")
        joint = []
        for a in self.agents:
            act = actions[a]
            if not self._action_spaces[a].contains(act):
                raise ValueError(f"action for {a} must be in Discrete(5) (0..4), got {act!r}")
            joint.append(int(act))
        reward, collision, solved = self.advance(tuple(joint))
        terminated = collision or solved
        truncated = not terminated and self.max_steps is not None and self.steps >= self.max_steps
        self.agents = agents
        obs, infos = self._get_obs(), self._get_infos(collision, solved)
        rewards = {a: reward for a in agents}
        terms = {a: terminated for a in agents}
        truncs = {a: truncated for a in agents}
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    # -- pictures ------------------------------------------------------------------

    def render(self):
        if self.render_mode is None or self.instance is None:
            return None
        if self.render_mode == "human":
            print(self.render_ansi())
            return None
        return self.render_ansi() if self.render_mode == "ansi" else self.render_rgb()

    def render_ansi(self) -> str:
        """Text picture of the 4x4 neighbourhood: ``Ri`` robot i, ``ti`` its target,
        ``gi`` its goal node (when empty), ``.`` other nodes; ``+`` marks the board."""
        lo, span = TARGET_COORDS[0], len(TARGET_COORDS)
        glyphs = {(x, y): " +" for x, y in CLOCKWISE}
        for i, g in enumerate(self.instance.goals):
            glyphs[tuple(CLOCKWISE[g])] = f"g{i}"
        for i, t in enumerate(self.instance.targets):
            glyphs[tuple(t)] = f"t{i}"
        for i, p in enumerate(self.positions):
            glyphs[tuple(int(c) for c in p)] = f"R{i}"
        return ansi_grid(span, span, glyphs, origin=(lo, lo))

    def render_rgb(self) -> np.ndarray:
        """RGB picture of the 4x4 neighbourhood (64 pixels a cell) above its legend: white
        board cells, robots as filled squares, goals as outlines, targets as dots, each in
        its robot's colour (256 x 352 pixels, width x height)."""
        lo, span = TARGET_COORDS[0], len(TARGET_COORDS)
        canvas = GridCanvas(span, span, origin=(lo, lo))
        for x, y in CLOCKWISE:
            canvas.fill(x, y, BOARD)
        for i in range(self.n_robots):
            colour = ROBOT_COLOURS[i % len(ROBOT_COLOURS)]
            gx, gy = CLOCKWISE[self.instance.goals[i]]
            canvas.ring(gx, gy, colour)
            px, py = self.positions[i]
            canvas.fill(px, py, colour, inset=16)
            tx, ty = self.instance.targets[i]
            canvas.dot(tx, ty, colour, radius=8)
        return with_legend(
            canvas.image,
            [
                ("square", ICON, f"ROBOT {{{self.n_robots}}}"),
                ("ring", ICON, "ITS GOAL NODE"),
                ("dot", ICON, "ITS TARGET"),
                ("cell", BOARD, "BOARD"),
            ],
        )

    def close(self) -> None:
        pass


@lru_cache(maxsize=1 << 16)
def board_states(config: tuple[int, ...], targets: tuple[tuple[int, int], ...]) -> np.ndarray:
    """Every robot's 12-number state, read-only ``(n, 12)``, for robots on board nodes
    ``config`` with ``targets``: the env steps meet few distinct boards, so this is cached."""
    states = conflict_states(CLOCKWISE[list(config)], np.array(targets, dtype=np.int64))
    states.setflags(write=False)
    return states


def why_not_running(instance: ConflictInstance | None) -> str:
    """Why ``step()`` cannot play now."""
    if instance is None:
        return "step() called before reset(): call reset() first"
    return "the episode is over (collision, success or the step limit): call reset() before step()"
