"""``CADQN-Mission-v0``: one robot of the swarm mission presented to a single-agent learner."""

from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cadqn_sb3.core import N_ACTIONS
from cadqn_sb3.envs.conflict_game import check_options
from cadqn_sb3.envs.swarm_mission import CadqnMoves, SwarmMission
from cadqn_sb3.runtime.config import MissionConfig

#: A teammate policy maps a batch of teammates' observations ``(k, d)`` to ``(k,)`` moves.
MissionTeammates = Callable[[np.ndarray], np.ndarray]


class MissionEnv(gym.Env):
    """
    ## Description

    One robot of :class:`~cadqn_sb3.envs.swarm_mission.SwarmMission` (the swarm mission,
    one agent per robot) presented to a single-agent learner; its teammates act at the
    same time with the *teammate policy*, by default the shipped CA-DQN policies
    (:class:`~cadqn_sb3.envs.swarm_mission.CadqnMoves`) -- the pattern of
    ``CADQN-Conflict-v0``. Which robot is presented is drawn uniformly each episode
    among the operational ones, unless ``robot`` fixes it.

    ## Action Space

    ``Discrete(5)``: the CA-DQN grid moves; ``action_masks()`` gives the available ones
    (for MaskablePPO); a masked move is a STAY.

    ## Observation Space

    The presented robot's ``SwarmMission`` observation, ``Box(-1, 1, (5 G^2 + 20,))``
    (fields in :func:`~cadqn_sb3.envs.observation_fields`).

    ## Reward

    The presented robot's ``SwarmMission`` reward (``shared_reward=True``: the team's).

    ## Episode End

    Terminates when every target is neutralised or the presented robot fails; truncated
    at the mission's ``time_limit``.

    ## Arguments

    ``robot``: the presented robot's index, or None (drawn each episode).
    ``teammates``: a :data:`MissionTeammates` callable (None: the shipped CA-DQN
    policies; ``set_teammate_policy`` changes it). ``shared_reward``, ``render_mode``
    (``"rgb_array"``, ``"human"``), ``config`` and every :class:`~cadqn_sb3.runtime.MissionConfig` field as
    a keyword, as for ``SwarmMission``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 2}

    def __init__(
        self,
        robot: int | None = None,
        teammates: MissionTeammates | None = None,
        *,
        shared_reward: bool = False,
        render_mode: str | None = None,
        config: MissionConfig | None = None,
        **options,
    ):
        self.swarm = SwarmMission(config, shared_reward=shared_reward, render_mode=render_mode, **options)
        n = self.swarm.config.n_robots
        if robot is not None and (isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or not 0 <= robot < n):
            raise ValueError(f"robot must be an integer in 0..{n - 1} (the robot presented) or None, got {robot!r}")
        if teammates is not None and not callable(teammates):
            raise ValueError(f"teammates must be a callable (observations (k, d) -> (k,) moves) or None, got {teammates!r}")
        self.fixed_robot = robot
        self.render_mode = render_mode
        self.observation_space = self.swarm.observation_space("robot_0")
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.teammate_policy = teammates if teammates is not None else _shipped_cadqn(self.swarm.config.grid_size)
        self.agent = "robot_0"
        self._obs: dict[str, np.ndarray] = {}
        self._infos: dict[str, dict] = {}

    def set_teammate_policy(self, policy: MissionTeammates) -> None:
        """Drive the teammates with ``policy`` from the next step on."""
        self.teammate_policy = policy

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        check_options(options, ())
        mission_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        self._obs, self._infos = self.swarm.reset(seed=mission_seed)
        agents = self.swarm.agents
        if not agents:
            raise RuntimeError("no robot is operational at the start of this mission (see the fail option)")
        if self.fixed_robot is not None:
            self.agent = self.swarm.possible_agents[self.fixed_robot]
            if self.agent not in agents:
                raise RuntimeError(f"robot {self.fixed_robot} fails at the start of this mission: present another")
        else:
            self.agent = agents[int(self.np_random.integers(len(agents)))]
        self._last = self._obs[self.agent]
        return self._last, self._info(self._infos[self.agent])

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in Discrete(5) (0..4), got {action!r}")
        if self.agent not in self.swarm.agents:
            raise RuntimeError("the episode is over (mission ended or the presented robot failed): call reset()")
        mates = [a for a in self.swarm.agents if a != self.agent]
        actions = {self.agent: int(action)}
        if mates:
            moves = np.asarray(self.teammate_policy(np.stack([self._obs[a] for a in mates]))).reshape(len(mates))
            actions |= {a: int(m) for a, m in zip(mates, moves, strict=True)}
        self._obs, rewards, terms, truncs, self._infos = self.swarm.step(actions)
        me = self.agent
        self._last = self._obs[me]
        info = self._info(self._infos[me])
        if terms[me] or truncs[me]:
            info["is_success"] = self.swarm.mission.completion is not None
        return self._last, rewards[me], bool(terms[me]), bool(truncs[me]), info

    def _info(self, info: dict) -> dict:
        return info | {"robot": self.swarm.robot_of[self.agent]}

    def action_masks(self) -> np.ndarray:
        """Boolean ``(5,)`` mask of the presented robot's available moves."""
        info = self._infos.get(self.agent)
        if info is None:
            return np.ones(N_ACTIONS, dtype=bool)
        return info["action_mask"].astype(bool)

    def render(self):
        return self.swarm.render()

    def close(self) -> None:
        self.swarm.close()


def _shipped_cadqn(grid_size: int) -> CadqnMoves:
    """The shipped CA-DQN policies (those ``cadqn mission`` uses by default)."""
    from cadqn_sb3.runtime.policies import load_policy_pair

    return CadqnMoves(load_policy_pair(), grid_size)
