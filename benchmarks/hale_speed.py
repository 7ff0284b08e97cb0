"""How fast the CA-DQN swarm moves: the HALE's mean speed while the swarm searches (no
live target any robot remembers inside the box) and while it is busy with targets, the
share of time spent searching, and how far the robots' centroid leads the HALE while
searching. Comparison setting (90 x 90 m, 15 targets, r_g 20 m, 30 x 30 m box, 300 s),
shipped policies, the runtime's defaults (safety layer on).

    PYTHONPATH=. python benchmarks/hale_speed.py --seeds 6 --robots 3 6 15
"""

import argparse
from dataclasses import replace

import numpy as np

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import Mission, MissionConfig
from cadqn_sb3.runtime.policies import load_policy_pair

BASE = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0)


def measure(cfg: MissionConfig, seeds: int, policies) -> dict:
    """The HALE's speeds (search, busy), the search share and the centroid's lead over ``seeds`` missions."""
    search, busy, lead = [], [], []
    for seed in range(seeds):
        planner = make_planner("cadqn", policies)
        state = {"searching": True}

        def decided(obs, commands, planner=planner, state=state):
            mem = planner.beliefs
            inside = np.all(np.abs(mem.position - obs.hale) <= cfg.swarm_radius, axis=2)
            state["searching"] = not bool((mem.known & (mem.need > 0) & inside).any())

        def stepped(mission, state=state):
            (search if state["searching"] else busy).append(float(np.hypot(*mission.hale.velocity)))
            if state["searching"]:
                lead.append(float(np.hypot(*(mission.robots.position.mean(axis=0) - mission.hale.position))))

        Mission(cfg, planner).run(seed, on_decision=decided, on_step=stepped)
    return {
        "search_share": len(search) / (len(search) + len(busy)),
        "search_speed": np.mean(search),
        "busy_speed": np.mean(busy),
        "lead": np.mean(lead),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=6, help="missions per swarm size (seeds 0..N-1)")
    p.add_argument("--robots", type=int, nargs="+", default=[3, 6, 15], help="swarm sizes")
    a = p.parse_args()
    policies = load_policy_pair()
    print("robots | search share | HALE speed searching, m/s | busy, m/s | centroid lead searching, m")
    for n in a.robots:
        m = measure(replace(BASE, n_robots=n), a.seeds, policies)
        print(f"{n} | {m['search_share']:.2f} | {m['search_speed']:.2f} | {m['busy_speed']:.2f} | {m['lead']:.2f}")


if __name__ == "__main__":
    main()
