"""Fly whole missions of a :class:`~cadqn_sb3.envs.swarm_mission.SwarmMission` with any
agent policy and summarise them, so a learnt policy and CA-DQN are scored alike."""

from collections.abc import Callable, Iterable

import numpy as np

from cadqn_sb3.envs.swarm_mission import SwarmMission

#: A joint policy: the observations of the agents still acting -> their actions.
JointPolicy = Callable[[dict[str, np.ndarray]], dict[str, int]]


def fly(env: SwarmMission, policy: JointPolicy, seed: int) -> dict:
    """One mission of ``env`` with mission seed ``seed``, every agent acting by ``policy``;
    its completion, time, close approaches, closest approach and team return."""
    observations, _ = env.reset(seed=seed)
    team_return = 0.0
    while env.agents:
        observations, rewards, _, _, _ = env.step(policy(observations))
        team_return += sum(rewards.values())
    m = env.mission
    return {
        "seed": seed,
        "success": m.completion is not None,
        "time_s": m.completion if m.completion is not None else m.time,
        "close_pairs": m.collisions,
        "min_separation_m": m.min_separation,
        "neutralised": int(np.count_nonzero(m.targets.need == 0)),
        "return": team_return,
    }


def summarise(rows: Iterable[dict]) -> dict:
    """Share complete, mean time (complete missions), mean close pairs and targets
    neutralised, over ``rows`` (None where there is nothing to average)."""
    rows = list(rows)
    mean = lambda values: float(np.mean(values)) if len(values) else None  # noqa: E731
    return {
        "missions": len(rows),
        "complete": mean([r["success"] for r in rows]),
        "mean_time_s": mean([r["time_s"] for r in rows if r["success"]]),
        "mean_close_pairs": mean([r["close_pairs"] for r in rows]),
        "mean_neutralised": mean([r["neutralised"] for r in rows]),
    }
