"""``CADQN-Conflict-v0``: the single-agent Gymnasium view of the conflict game that SB3 trains on."""

from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cadqn_sb3.core import CONFLICT_STATE_SIZE, N_ACTIONS
from cadqn_sb3.core.observation import check_obs_mode, network_input, network_input_size
from cadqn_sb3.envs.conflict_board import NODE_MASK, optimal_joint_action
from cadqn_sb3.envs.conflict_game import ConflictGame, check_instance, check_n_robots, check_options, why_not_running
from cadqn_sb3.envs.conflict_instances import sample_instance

#: A teammate policy maps a batch of observations (the same Dict this env returns, with
#: a leading batch axis) to one action per row.
TeammatePolicy = Callable[[dict[str, np.ndarray]], np.ndarray]


def masked_observation(state: np.ndarray, mask: np.ndarray, obs_mode: str) -> dict[str, np.ndarray]:
    """The Dict observation: ``state`` (what the Q-network reads) and ``action_mask``."""
    mask = np.asarray(mask, dtype=np.int8)
    return {"state": network_input(state, mask, obs_mode), "action_mask": mask}


class ConflictEnv(gym.Env):
    """
    ## Description

    One robot of the CA-DQN conflict game (:class:`~cadqn_sb3.envs.conflict_game.ConflictGame`),
    presented to a single-agent learner. Its teammates act at the same time with the
    *teammate policy*: by default they follow a shortest collision-free joint plan from
    the exact solver (re-planned every step, assuming the presented robot plays its part);
    during self-play training, :class:`~cadqn_sb3.training.SelfPlayCallback` sets it to the
    Q-network being trained. Which robot is presented is drawn uniformly each episode.

    ## Action Space

    ``Discrete(5)``: 0 LEFT, 1 UP, 2 RIGHT, 3 DOWN, 4 STAY. A move off the board is
    unavailable (``action_masks()``); if played it is a no-op STAY, as MiniGrid treats
    walking into a wall.

    ## Observation Space

    ``Dict(state=Box(-1, 1, (d,), float32), action_mask=MultiBinary(5))``. In ``paper``
    mode ``state`` is the paper's 12 numbers (d = 12); in ``extended`` mode the 5 mask bits
    follow them (d = 17), which tells the robot which corner it is on. ``action_mask``
    is for masking only; a CA-DQN network never reads it as input.

    ## Starting State

    A random solvable instance (:func:`~cadqn_sb3.envs.conflict_instances.sample_instance`);
    ``reset(options={"instance": ..., "robot": i})`` fixes the instance and presented robot.

    ## Reward

    The game's shared reward: -0.1 a step, +0.9 on the step that puts every robot on
    its goal, -1 on a collision (vertex or swap).

    ## Episode End

    Terminates on success or collision; truncated at 20 steps by the registration.

    ## Arguments

    ``n_robots``: 2, 3, 4, or a list of them to draw from each episode (default 2).
    ``obs_mode``: ``"paper"`` (default) or ``"extended"``. ``render_mode``: ``"ansi"`` or
    ``"rgb_array"``.

    ## Version History

    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi", "rgb_array"], "render_fps": 2}

    def __init__(self, n_robots: int | Sequence[int] = 2, obs_mode: str = "paper", render_mode: str | None = None):
        if np.isscalar(n_robots):
            counts = (n_robots,)
        elif isinstance(n_robots, (list, tuple, np.ndarray)) and len(n_robots) > 0:
            counts = tuple(n_robots)
        else:
            raise ValueError(f"n_robots must be an integer in 2..4 or a non-empty list of them, got {n_robots!r}")
        self.robot_counts = tuple(sorted({check_n_robots(n) for n in counts}))
        self.obs_mode = check_obs_mode(obs_mode)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            # the game also has "human" (PettingZoo's render test); this view keeps Gymnasium's pair
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.games = {n: ConflictGame(n, max_steps=None, render_mode=render_mode) for n in self.robot_counts}
        self.observation_space = spaces.Dict(
            {
                "state": spaces.Box(-1.0, 1.0, (network_input_size(CONFLICT_STATE_SIZE, obs_mode),), np.float32),
                "action_mask": spaces.MultiBinary(N_ACTIONS),
            }
        )
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.teammate_policy: TeammatePolicy | None = None
        self._next_teammate_actions: np.ndarray | None = None
        self.game = self.games[self.robot_counts[0]]
        self.robot = 0

    def set_teammate_policy(self, policy: TeammatePolicy | None) -> None:
        """Drive the teammates with ``policy`` from the next step on (None: the solver's plan)."""
        self.teammate_policy = policy

    def teammate_observations(self) -> dict[str, np.ndarray]:
        """The teammates' observations now (one row per teammate, robot order without the
        presented robot): what the teammate policy reads for the next step."""
        others = [i for i in range(self.game.n_robots) if i != self.robot]
        masks = NODE_MASK[[self.game.config[i] for i in others]]
        return {"state": network_input(self.game.states()[others], masks, self.obs_mode), "action_mask": masks.astype(np.int8)}

    def set_next_teammate_actions(self, actions: np.ndarray) -> None:
        """The teammates' actions for the next step only, in place of the teammate policy
        (how :class:`~cadqn_sb3.training.SelfPlayVecEnv` plays one forward pass for all envs)."""
        self._next_teammate_actions = np.asarray(actions).reshape(self.game.n_robots - 1)

    def _observe(self, i: int) -> dict[str, np.ndarray]:
        return masked_observation(self.game.observe(i), NODE_MASK[self.game.config[i]], self.obs_mode)

    def _get_obs(self) -> dict[str, np.ndarray]:
        return self._observe(self.robot)

    def _get_info(self, collision: bool = False, solved: bool = False) -> dict:
        return {"n_robots": self.game.n_robots, "robot": self.robot, "collision": collision, "is_success": solved}

    def action_masks(self) -> np.ndarray:
        """Boolean ``(5,)`` mask of the presented robot's available actions."""
        return NODE_MASK[self.game.config[self.robot]].copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = check_options(options, ("instance", "robot"))
        self._next_teammate_actions = None
        instance = options.get("instance")
        if instance is not None:
            check_instance(instance)
        n = instance.n_robots if instance is not None else self.robot_counts[self.np_random.integers(len(self.robot_counts))]
        if n not in self.games:
            raise ValueError(f"instance has {n} robots; this env was made with n_robots={list(self.robot_counts)}")
        self.game = self.games[n]
        if instance is None:
            self.game.begin(sample_instance(self.np_random, n))
        else:
            self.game.reset(options={"instance": instance})
        robot = options.get("robot")
        if robot is not None and (isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or not 0 <= robot < n):
            raise ValueError(f"options['robot'] must be an integer in 0..{n - 1} (the robot presented) or None, got {robot!r}")
        self.robot = int(self.np_random.integers(n)) if robot is None else int(robot)
        return self._get_obs(), self._get_info()

    def _teammate_actions(self) -> np.ndarray:
        if self._next_teammate_actions is not None:
            actions, self._next_teammate_actions = self._next_teammate_actions, None
            return actions
        if self.teammate_policy is None:
            plan = optimal_joint_action(self.game.config, self.game.instance.goals)
            return np.array([plan[i] for i in range(self.game.n_robots) if i != self.robot])
        return np.asarray(self.teammate_policy(self.teammate_observations())).reshape(self.game.n_robots - 1)

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in Discrete(5) (0..4), got {action!r}")
        if not self.game.agents:  # the teammates' plan needs a live game
            raise RuntimeError(why_not_running(self.game.instance))
        joint = list(self._teammate_actions())
        joint.insert(self.robot, int(action))
        reward, collision, solved = self.game.advance(tuple(int(a) for a in joint))
        return self._get_obs(), reward, collision or solved, False, self._get_info(collision, solved)

    def render(self):
        return self.game.render()

    def render_ansi(self) -> str:
        """Text picture of the game (see :meth:`ConflictGame.render_ansi`)."""
        return self.game.render_ansi()

    def render_rgb(self) -> np.ndarray:
        """RGB picture of the game (see :meth:`ConflictGame.render_rgb`)."""
        return self.game.render_rgb()
