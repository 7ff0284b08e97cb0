"""The swarm mission as a PettingZoo ``ParallelEnv``: one agent per robot, the CA-DQN
action set, what each robot's own sensors give as its observation.

The environment is the runtime's own steppable mission (:class:`~cadqn_sb3.runtime.mission.Mission`)
with the CA-DQN stack planning every robot (:class:`~cadqn_sb3.runtime.cadqn_planner.CadqnPlanner`:
context-aware grid, allocation, Scenario-Identifier, states and masks) and the agents
choosing the moves in place of the CA-DQN policies. There is no second simulator:
:func:`cadqn_actions` plays the CA-DQN policies through this env and reproduces
``cadqn mission`` for the same seed exactly.
"""

from dataclasses import fields, replace
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from cadqn_sb3.core import CONFLICT_STATE_SIZE, FREE_STATE_SIZE, N_ACTIONS, Action
from cadqn_sb3.envs.conflict_game import check_options
from cadqn_sb3.runtime.cadqn_planner import CadqnPlanner, act_on_states
from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.mission import Mission
from cadqn_sb3.runtime.policies import PolicyPair
from cadqn_sb3.runtime.robot_plan import RobotPlan

#: Reward for each visit a robot makes (a target neutralised, or one step of an MRT).
VISIT_REWARD = 1.0
#: Reward for each approach closer than the safety distance a robot takes part in.
CLOSE_APPROACH_REWARD = -1.0
#: Reward per simulated second (every robot, every decision period).
TIME_REWARD_PER_S = -0.01
#: The local grid's channels, in order (each ``grid_size x grid_size``, row = grid y).
GRID_CHANNELS = ("own", "neighbours", "targets", "goal", "outside")


def observation_fields(grid_size: int) -> dict[str, slice]:
    """Where each field lies in the observation vector (see :class:`SwarmMission`)."""
    sizes = {f"grid_{c}": grid_size * grid_size for c in GRID_CHANNELS}
    sizes |= {"conflict": 1, "conflict_state": CONFLICT_STATE_SIZE, "free_state": FREE_STATE_SIZE, "action_mask": N_ACTIONS}
    out, start = {}, 0
    for name, size in sizes.items():
        out[name] = slice(start, start + size)
        start += size
    return out


def mission_config(config: MissionConfig | None, options: dict) -> MissionConfig:
    """``config`` (default: :class:`~cadqn_sb3.runtime.MissionConfig`'s defaults) with ``options`` replacing
    its fields; ``ValueError`` naming an option that is not a mission option."""
    names = {f.name for f in fields(MissionConfig)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise ValueError(f"unknown mission option(s) {unknown}; valid: {sorted(names)}")
    if config is not None and not isinstance(config, MissionConfig):
        raise ValueError(f"config must be a MissionConfig or None, got {type(config).__name__}")
    cfg = replace(config if config is not None else MissionConfig(), **options)
    if cfg.planner != "cadqn":
        raise ValueError(f"planner must be 'cadqn' (the agents act on the CA-DQN grid), got {cfg.planner!r}")
    return cfg


class SwarmMission(ParallelEnv):
    """
    ## Description

    One swarm mission (N robots, M SRT/MRT targets, the HALE, no communication),
    one agent per robot (``robot_0`` ... ``robot_{N-1}``). Every ``decision_period`` s
    each operational robot's CA-DQN stack builds its context-aware grid and its
    conflict or conflict-free state from its own sensing; its agent picks one of the
    five grid moves; the move's node becomes the robot's waypoint, which the robot's PI
    controller tracks (as in ``cadqn mission``, a move onto a lattice node starting only
    once the robot there has left it, unless ``handover=False``) until the next
    decision. A robot that fails leaves ``agents``.

    ## Action Space

    ``Discrete(5)`` per agent: 0 LEFT, 1 UP, 2 RIGHT, 3 DOWN, 4 STAY, on the robot's own
    grid. ``infos[agent]["action_mask"]`` (int8) is the mask a CA-DQN policy reads: moves
    that stay on the board (conflict) or on the grid and off masked nodes
    (conflict-free). A masked move, if played, is a STAY (as in the conflict game); so is
    a move the robot's right-of-way rule forbids this decision (``infos[agent]["allowed"]``,
    as in ``cadqn mission``); an action outside ``Discrete(5)`` is a ``ValueError``.

    ## Observation Space

    ``Box(-1, 1, (5 G^2 + 20,), float32)`` per agent, G = ``grid_size``
    (:func:`observation_fields` gives the slices), all from the robot's own sensors:

    * ``grid_own``, ``grid_neighbours``, ``grid_targets``, ``grid_goal``, ``grid_outside``:
      G x G channels of the robot's grid, row-major by grid (y, x) -- its own node (1);
      the nodes of the neighbours it senses (1); the nodes of the live targets it knows
      in the swarm box, valued remaining need / ``mrt_need``; its goal node (its
      allocated target's node or the search step) (1); nodes not generated because they
      lie beyond the swarm box or the area (1).
    * ``conflict``: 1 if the Scenario-Identifier says conflict, else 0.
    * ``conflict_state``: the paper's 12 numbers on the 2x2 board (zeros if conflict-free).
    * ``free_state``: the conflict-free state ``[sign(xT-x), sign(yT-y)]`` (zeros if conflict).
    * ``action_mask``: the mask above as 0/1.

    A robot left without a node, or failed, observes zeros with only STAY available.

    ## Rewards

    Per robot and decision period: ``VISIT_REWARD`` (+1) for each visit it makes (a
    target neutralised or one step of an MRT), ``CLOSE_APPROACH_REWARD`` (-1) for each
    approach closer than ``safety_distance`` it takes part in, ``TIME_REWARD_PER_S``
    (-0.01) per simulated second. ``shared_reward=True`` gives every agent the team's
    reward instead: all visits, each close pair once, the time once.

    ## Episode End

    Every agent terminates when every target is neutralised; every agent is truncated at
    ``time_limit``; a failed robot's agent terminates on the period it fails in. Once no
    agent is left, ``step({})`` returns empty dicts (anything else asks for ``reset()``),
    so SuperSuit's ``black_death_v3`` (zero observations for failed robots, needed for
    ``pettingzoo_env_to_vec_env_v1`` when robots fail) ends the episode one step later
    where its own end test misses the end (SuperSuit 3.11 ends an episode only when every
    agent is both terminated and truncated).

    ## Arguments

    ``config``: a :class:`~cadqn_sb3.runtime.MissionConfig`; every field of it can also be given as a
    keyword (``SwarmMission(n_robots=3, safety=False)``) and is checked like
    ``cadqn mission``'s options. ``shared_reward``: the team reward. ``render_mode``:
    ``"rgb_array"`` (the mission picture, as ``cadqn mission --png`` draws it) or
    ``"human"`` (the same in a matplotlib window).
    ``reset(seed=s)`` lays out the mission ``cadqn mission --seed s`` flies.

    ## Version History

    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "cadqn_swarm_mission_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 2,
        "is_parallelizable": True,
    }

    def __init__(
        self, config: MissionConfig | None = None, *, shared_reward: bool = False, render_mode: str | None = None, **options
    ):
        self.config = cfg = mission_config(config, options)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if not isinstance(shared_reward, (bool, np.bool_)):
            raise ValueError(f"shared_reward must be True or False, got {shared_reward!r}")
        self.render_mode = render_mode
        self.shared_reward = bool(shared_reward)
        self.possible_agents = [f"robot_{i}" for i in range(cfg.n_robots)]
        #: agent name -> robot index
        self.robot_of = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self.fields = observation_fields(cfg.grid_size)
        size = self.fields["action_mask"].stop
        self.observation_spaces = {a: spaces.Box(-1.0, 1.0, (size,), np.float32) for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents}
        self.planner = CadqnPlanner(None)
        self.mission = Mission(cfg, self.planner)
        self._seeds = np.random.default_rng()
        self._reset_done = False
        self._window = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    # -- episode -------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None):
        check_options(options, ())
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
            mission_seed = int(seed)
        else:
            mission_seed = int(self._seeds.integers(2**31))
        self.mission.reset(mission_seed)
        self._reset_done = True
        self.agents = [self.possible_agents[i] for i in np.flatnonzero(self.mission.robots.alive)]
        self._decide()
        if self.render_mode == "human":
            self.render()
        return self._observations(self.agents), self._infos(self.agents)

    def step(self, actions: dict[str, int]):
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            if not actions:  # no agent, no action: nothing happens (PettingZoo's aec_to_parallel does the same)
                return {}, {}, {}, {}, {}
            raise RuntimeError(
                "the mission is over (every target neutralised, the time limit reached, or no robot left): call reset()"
            )
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions missing for agents {missing}")
        moves = {}
        for agent in self.agents:
            act = actions[agent]
            if not self.action_spaces[agent].contains(act):
                raise ValueError(f"action for {agent} must be in Discrete(5) (0..4), got {act!r}")
            moves[self.robot_of[agent]] = int(act)
        m = self.mission
        m.command(self.planner.commands(self._obs, self._plans, moves))
        visits, onsets, pairs, start = len(m.targets.visits), m.close_onsets.copy(), m.collisions, m.time
        m.advance()
        while not m.done and not m.decision_due:
            m.advance()
        rewards = self._rewards(m.targets.visits[visits:], m.close_onsets - onsets, m.collisions - pairs, m.time - start)
        if not m.done:
            self._decide()
        agents, success, alive = self.agents, m.completion is not None, m.robots.alive
        index = self.robot_of
        terminations = {a: success or not alive[index[a]] for a in agents}
        truncations = {a: m.done and not success for a in agents}
        observations, infos = self._observations(agents), self._infos(agents)
        self.agents = [] if m.done else [a for a in agents if alive[index[a]]]
        if self.render_mode == "human":
            self.render()
        return observations, {a: float(rewards[index[a]]) for a in agents}, terminations, truncations, infos

    def _decide(self) -> None:
        """Sense and plan for the next decision."""
        self._obs = self.mission.observe()
        self._plans = self.planner.plan(self._obs)

    def _rewards(self, visits: list, onsets: np.ndarray, pairs: int, seconds: float) -> np.ndarray:
        """``(N,)`` this period's reward of each robot (or the team's, shared)."""
        made = np.bincount([v.robot for v in visits], minlength=self.config.n_robots)
        own = VISIT_REWARD * made + CLOSE_APPROACH_REWARD * onsets + TIME_REWARD_PER_S * seconds
        if self.shared_reward:
            team = VISIT_REWARD * len(visits) + CLOSE_APPROACH_REWARD * pairs + TIME_REWARD_PER_S * seconds
            own = np.full(self.config.n_robots, team)
        return own.astype(float)

    # -- what the agents see -------------------------------------------------------

    def _observations(self, agents: list[str]) -> dict[str, np.ndarray]:
        return {a: self.observe_robot(self.robot_of[a]) for a in agents}

    def _infos(self, agents: list[str]) -> dict[str, dict]:
        out = {}
        for a in agents:
            k = self.robot_of[a]
            plan = self._plans.get(k) if not self.mission.done else None
            out[a] = {
                "action_mask": self._mask(plan).astype(np.int8),
                "allowed": self._mask(plan, allowed=True).astype(np.int8),
                "conflict": bool(plan is not None and plan.conflict),
                "time": self.mission.time,
            }
        return out

    @staticmethod
    def _mask(plan: RobotPlan | None, allowed: bool = False) -> np.ndarray:
        """The plan's ``mask`` (what the policy reads) or, if ``allowed``, what the right
        of way leaves of it; only STAY without a plan."""
        if plan is None:
            mask = np.zeros(N_ACTIONS, dtype=bool)
            mask[Action.STAY] = True
            return mask
        return np.asarray(plan.allowed if allowed else plan.mask, dtype=bool)

    def observe_robot(self, k: int) -> np.ndarray:
        """Robot ``k``'s observation of the current decision (see the class doc)."""
        f, g = self.fields, self.config.grid_size
        vec = np.zeros(f["action_mask"].stop, dtype=np.float32)
        plan = self._plans.get(k) if not self.mission.done else None
        vec[f["action_mask"]] = self._mask(plan)
        if plan is None:
            return vec
        grids = {c: vec[f[f"grid_{c}"]].reshape(g, g) for c in GRID_CHANNELS}  # views into vec
        grids["own"][plan.own[1], plan.own[0]] = 1.0
        for x, y in plan.neighbours:
            grids["neighbours"][y, x] = 1.0
        for (x, y), need in plan.targets:
            grids["targets"][y, x] = max(grids["targets"][y, x], min(need / self.config.mrt_need, 1.0))
        gx, gy = plan.goal
        if 0 <= gx < g and 0 <= gy < g:
            grids["goal"][gy, gx] = 1.0
        for x, y in self.planner.last_lattice.missing:
            grids["outside"][y, x] = 1.0
        state = np.asarray(plan.state, dtype=np.float32)
        if plan.conflict:
            vec[f["conflict"]] = 1.0
            vec[f["conflict_state"]] = state
        else:
            vec[f["free_state"]] = state
        return vec

    # -- pictures ------------------------------------------------------------------

    def render(self):
        if self.render_mode is None or not self._reset_done:
            return None
        from cadqn_sb3.runtime.pictures import render_rgb

        frame = render_rgb(self.mission.recorder.trace())
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def _show(self, frame: np.ndarray) -> None:
        """Show ``frame`` in a matplotlib window (drawn but not shown on a headless backend)."""
        import matplotlib
        import matplotlib.pyplot as plt

        if self._window is None:
            fig = plt.figure("CA-DQN swarm mission")
            ax = fig.add_axes((0, 0, 1, 1))
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
        fig, image = self._window
        image.set_data(frame)
        fig.canvas.draw_idle()
        if matplotlib.get_backend().lower() != "agg":
            plt.pause(1.0 / self.metadata["render_fps"])

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None


class CadqnMoves:
    """The CA-DQN policies as an agent policy over :class:`SwarmMission` observations:
    ``moves(observations (k, d))`` -> ``(k,)`` moves, from the observations alone (the
    conflict policy on the 12 numbers where ``conflict`` is set, the conflict-free policy
    on the 2 numbers elsewhere, under the mask; a robot without a node holds). Each
    policy acts on its rows in one batched call, as in ``cadqn mission``.

    :param policies: the conflict and conflict-free policies.
    :param grid_size: the missions' grid size (fixes where the fields lie).
    """

    def __init__(self, policies: PolicyPair, grid_size: int):
        self.policies = policies
        self.fields = observation_fields(grid_size)

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        f, obs = self.fields, np.asarray(observations, dtype=np.float32).reshape(-1, self.fields["action_mask"].stop)
        moves = np.full(len(obs), int(Action.STAY), dtype=np.int64)
        planned = np.flatnonzero(obs[:, f["grid_own"]].any(axis=1))
        obs = obs[planned]
        conflict = obs[:, f["conflict"]][:, 0] > 0.5
        states = np.where(conflict[:, None], obs[:, f["conflict_state"]], 0.0).astype(np.float32)
        states[~conflict, :FREE_STATE_SIZE] = obs[~conflict, f["free_state"]]
        chosen = act_on_states(self.policies, planned.tolist(), conflict, states, obs[:, f["action_mask"]] > 0.5)
        for row, move in chosen.items():
            moves[row] = move
        return moves


def cadqn_actions(policies: PolicyPair, observations: dict[str, np.ndarray], grid_size: int) -> dict[str, int]:
    """:class:`CadqnMoves` playing every agent of a :class:`SwarmMission`: the decision
    stack of ``cadqn mission``, so the mission it drives is that command's, seed for seed."""
    agents = list(observations)
    if not agents:
        return {}
    moves = CadqnMoves(policies, grid_size)(np.stack([observations[a] for a in agents]))
    return {a: int(m) for a, m in zip(agents, moves, strict=True)}
