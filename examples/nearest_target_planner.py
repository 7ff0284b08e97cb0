"""A custom mission planner in 40 lines: every robot flies to the nearest live target its
own sensor reads and has not visited yet, else along the search sweep every robot knows.

No messages and no learning: a baseline that shows the :class:`~cadqn_sb3.runtime.Planner`
interface. Run it beside CA-DQN on the same mission::

    python examples/nearest_target_planner.py --robots 6 --seed 1
"""

import argparse

import numpy as np

from cadqn_sb3.runtime import CadqnPlanner, Commands, MissionConfig, Observation, PlannerSetup, run_mission
from cadqn_sb3.runtime.policies import load_policy_pair


class NearestTargetPlanner:
    """Each robot: the nearest live, unvisited target it reads, else its next sweep point."""

    name = "nearest-target"  # what the mission's result records as its planner
    keeps_swarm_box = False  # robots fly free, not in a box around the HALE

    def __init__(self, speed: float = 8.0, reach: float = 5.0) -> None:
        """:param speed: cruise speed, m/s. :param reach: a sweep point is passed within this distance, m."""
        self.speed, self.reach = speed, reach
        self.decisions = self.messages = 0

    def reset(self, setup: PlannerSetup) -> None:
        n_robots, n_targets = len(setup.starts), len(setup.kinds)
        self.sweep = setup.sweep
        self.progress = np.zeros(n_robots, dtype=int)  # each robot's next sweep point
        self.visited = np.zeros((n_robots, n_targets), dtype=bool)
        self.decisions = 0

    def decide(self, obs: Observation) -> Commands:
        for visit in obs.visits:
            self.visited[visit.robot, visit.target] = True
        goal = np.empty_like(obs.robots)
        for robot, position in enumerate(obs.robots):
            wanted = obs.readings.seen[robot] & (obs.need > 0) & ~self.visited[robot]
            if wanted.any():  # the nearest target it reads
                goal[robot] = obs.readings.position[robot][wanted][np.argmin(obs.readings.distance[robot][wanted])]
                continue
            k = self.progress[robot]
            while k < len(self.sweep) - 1 and np.hypot(*(self.sweep[k] - position)) < self.reach:
                k += 1
            self.progress[robot] = k
            goal[robot] = self.sweep[k]
        self.decisions += int(obs.alive.sum())
        distance = np.hypot(*(goal - obs.robots).T)
        arrive = obs.time + np.maximum(distance / self.speed, 0.1)
        return Commands(goal=goal, relative=np.zeros(len(goal), dtype=bool), arrive=arrive)

    def diagnostics(self) -> dict:
        return {"targets_visited": int(self.visited.sum())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=6)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    config = MissionConfig(n_robots=args.robots)
    for name, planner in [("nearest target", NearestTargetPlanner()), ("CA-DQN", CadqnPlanner(load_policy_pair()))]:
        summary = run_mission(config, planner, seed=args.seed).summary()
        print(
            f"{name:>14}: complete {summary['success']}, time {summary['simulated_time_s']:.1f} s, "
            f"close pairs {summary['collisions']}"
        )


if __name__ == "__main__":
    main()
