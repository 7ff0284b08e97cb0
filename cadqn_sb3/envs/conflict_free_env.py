"""``CADQN-ConflictFree-v0``: one robot, a target and masked nodes on the context grid."""

from collections import deque
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cadqn_sb3.core import FREE_STATE_SIZE, MOVES, N_ACTIONS, conflict_free_state, move_mask
from cadqn_sb3.envs.conflict_game import check_options
from cadqn_sb3.envs.rendering import BLOCKED, ROBOT_COLOURS, GridCanvas, ansi_grid, with_legend

STEP_REWARD = -0.1
TARGET_REWARD = 1.0


def shortest_path_length(
    start: tuple[int, int], target: tuple[int, int], width: int, height: int, blocked: frozenset = frozenset()
) -> int | None:
    """Fewest moves from ``start`` to ``target`` on the grid avoiding ``blocked`` (BFS), or None."""
    dist = {tuple(start): 0}
    queue = deque([tuple(start)])
    while queue:
        node = queue.popleft()
        if node == tuple(target):
            return dist[node]
        mask = move_mask(node, width, height, blocked)
        for a in np.flatnonzero(mask[:-1]):
            nxt = (node[0] + int(MOVES[a, 0]), node[1] + int(MOVES[a, 1]))
            if nxt not in dist:
                dist[nxt] = dist[node] + 1
                queue.append(nxt)
    return None


#: Largest grid side: the paper's grid is 5x5; 50 keeps a reset's node list (2,500
#: nodes) and an rgb_array frame (about 2,000 px a side) small.
MAX_GRID_SIZE = 50


def check_grid_size(grid_size: int | tuple[int, int]) -> tuple[int, int]:
    """``(width, height)`` from an int or a pair; ``ValueError`` unless both are in
    2..:data:`MAX_GRID_SIZE`."""
    if np.isscalar(grid_size):
        w, h = grid_size, grid_size
    elif isinstance(grid_size, (tuple, list)) and len(grid_size) == 2:
        w, h = grid_size
    else:
        raise ValueError(f"grid_size must be an integer >= 2 or a pair of them (width, height), got {grid_size!r}")
    if not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (w, h)) or w < 2 or h < 2:
        raise ValueError(f"grid_size must be an integer >= 2 or a pair of them (width, height), got {grid_size!r}")
    if w > MAX_GRID_SIZE or h > MAX_GRID_SIZE:
        raise ValueError(f"grid_size must be at most {MAX_GRID_SIZE} a side (the paper's grid is 5), got {grid_size!r}")
    return int(w), int(h)


def _node(value: object, what: str) -> tuple[int, int]:
    """``value`` as an ``(x, y)`` node; ``ValueError`` unless it is two integers."""
    if (
        isinstance(value, (str, bytes))
        or not hasattr(value, "__len__")
        or len(value) != 2
        or not all(isinstance(c, (int, np.integer)) and not isinstance(c, bool) for c in value)
    ):
        raise ValueError(f"options {what} must be an (x, y) pair of integers, got {value!r}")
    return int(value[0]), int(value[1])


class ConflictFreeEnv(gym.Env):
    """
    ## Description

    The CA-DQN conflict-free scenario (paper Sec. II-D): one robot on the context grid
    (default 5x5) walks to its target node, avoiding masked nodes (other robots' nodes
    and targets it must not step on, as the Scenario-Identifier masks them).

    ## Action Space

    ``Discrete(5)``: 0 LEFT, 1 UP, 2 RIGHT, 3 DOWN, 4 STAY. Moves off the grid or into a
    masked node are unavailable (``action_masks()``); if played they are a no-op STAY.

    ## Observation Space

    ``Dict(state=Box(-1, 1, (2,), float32), action_mask=MultiBinary(5))`` with
    ``state = [sign(xT-x), sign(yT-y)]``, the paper's 2 numbers.

    ## Starting State

    Start, target and ``n_masked`` masked nodes drawn uniformly among distinct nodes,
    redrawn until the target is reachable.

    ## Reward

    -0.1 a step; +1 on the step that reaches the target.

    ## Episode End

    Terminates on reaching the target; truncated at 40 steps by the registration.

    ## Arguments

    ``grid_size`` (int or (width, height), each 2..50; default 5), ``n_masked`` (default
    0, at most width*height - 2), ``render_mode`` (``"ansi"``, ``"rgb_array"``).

    ## Version History

    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(self, grid_size: int | tuple[int, int] = 5, n_masked: int = 0, render_mode: str | None = None):
        self.width, self.height = check_grid_size(grid_size)
        free = self.width * self.height - 2
        if isinstance(n_masked, bool) or not isinstance(n_masked, (int, np.integer)) or not 0 <= n_masked <= free:
            raise ValueError(
                f"n_masked must be an integer in 0..{free} for a {self.width}x{self.height} grid, got {n_masked!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.n_masked = int(n_masked)
        self.render_mode = render_mode
        self.observation_space = spaces.Dict(
            {
                "state": spaces.Box(-1.0, 1.0, (FREE_STATE_SIZE,), np.float32),
                "action_mask": spaces.MultiBinary(N_ACTIONS),
            }
        )
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.position = (0, 0)
        self.target = (1, 1)
        self.blocked: frozenset[tuple[int, int]] = frozenset()
        #: Why step() must wait for reset(): before the first reset, after reaching the target.
        self._needs_reset: str | None = "step() called before reset(): call reset() first"

    def action_masks(self) -> np.ndarray:
        """Boolean ``(5,)`` mask: moves on the grid into unmasked nodes, and STAY."""
        return move_mask(self.position, self.width, self.height, self.blocked)

    def _get_obs(self) -> dict[str, np.ndarray]:
        return {
            "state": conflict_free_state(self.position, self.target),
            "action_mask": self.action_masks().astype(np.int8),
        }

    def _get_info(self) -> dict:
        return {"is_success": self.position == self.target}

    def shortest_path(self) -> int | None:
        """Shortest path length from the current position to the target."""
        return shortest_path_length(self.position, self.target, self.width, self.height, self.blocked)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = check_options(options, ("start", "target", "blocked"))
        if "start" in options or "target" in options:
            self._set_instance(options)
        else:
            cells = [(x, y) for y in range(self.height) for x in range(self.width)]
            while True:
                pick = self.np_random.choice(len(cells), size=2 + self.n_masked, replace=False)
                self.position, self.target = cells[pick[0]], cells[pick[1]]
                self.blocked = frozenset(cells[k] for k in pick[2:])
                if self.shortest_path() is not None:
                    break
        self._needs_reset = None
        return self._get_obs(), self._get_info()

    def _set_instance(self, options: dict) -> None:
        for key in ("start", "target"):
            if key not in options:
                raise ValueError(f"reset options need both 'start' and 'target'; '{key}' is missing")
        start, target = _node(options["start"], "start"), _node(options["target"], "target")
        blocked = options.get("blocked", ())
        if isinstance(blocked, (str, bytes)) or not hasattr(blocked, "__iter__"):
            raise ValueError(f"options blocked must be a list of (x, y) nodes, got {blocked!r}")
        blocked = frozenset(_node(b, "blocked") for b in blocked)
        for key, node in (("start", start), ("target", target)):
            if not (0 <= node[0] < self.width and 0 <= node[1] < self.height) or node in blocked:
                raise ValueError(f"options {key} {node} must be a free node of the {self.width}x{self.height} grid")
        if start == target or shortest_path_length(start, target, self.width, self.height, blocked) is None:
            raise ValueError(f"options give no solvable instance: start {start}, target {target}, blocked {sorted(blocked)}")
        self.position, self.target, self.blocked = start, target, blocked

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in Discrete(5) (0..4), got {action!r}")
        if self._needs_reset:
            raise RuntimeError(self._needs_reset)
        if self.action_masks()[int(action)]:
            self.position = (self.position[0] + int(MOVES[action, 0]), self.position[1] + int(MOVES[action, 1]))
        reached = self.position == self.target
        reward = TARGET_REWARD if reached else STEP_REWARD
        if reached:
            self._needs_reset = "the episode is over (the robot reached its target): call reset() before step()"
        return self._get_obs(), reward, reached, False, self._get_info()

    def render(self):
        if self.render_mode == "ansi":
            return self.render_ansi()
        if self.render_mode == "rgb_array":
            return self.render_rgb()
        return None

    def render_ansi(self) -> str:
        """Text picture: ``R`` robot, ``T`` target, ``##`` masked node."""
        glyphs = {b: "##" for b in self.blocked}
        glyphs[self.target] = " T"
        glyphs[self.position] = " R"
        return ansi_grid(self.width, self.height, glyphs)

    def render_rgb(self) -> np.ndarray:
        """RGB picture of the grid (64 pixels a cell) above its legend: masked nodes dark,
        the target an outline, the robot a square (320 x 384 pixels on the 5x5 grid)."""
        canvas = GridCanvas(self.width, self.height)
        for x, y in self.blocked:
            canvas.fill(x, y, BLOCKED)
        canvas.ring(*self.target, ROBOT_COLOURS[0])
        canvas.fill(*self.position, ROBOT_COLOURS[0], inset=16)
        return with_legend(
            canvas.image,
            [("square", ROBOT_COLOURS[0], "ROBOT"), ("ring", ROBOT_COLOURS[0], "TARGET"), ("cell", BLOCKED, "MASKED NODE")],
        )
