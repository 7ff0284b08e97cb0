"""The paper's studies at the paper's sizes, by name.

Where the paper leaves a setting open we choose, and ``docs/results.md`` says so: the
200 x 200 m studies run with a 1200 s time limit (the paper gives none; 3 robots need
several minutes to sweep that area) and the runtime's 30 x 30 m swarm box (the only box
the paper names); the 90 x 90 m Monte Carlo studies with a 600 s limit; targets are one
third MRTs (need 2) except in the MRT-share study; the sensing-radius study uses the
MRT study's setting (90 x 90 m, 6 robots), as the supplement presents them together.
"""

from dataclasses import replace

from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.studies.config_sweep import ConfigSweep
from cadqn_sb3.studies.conflict_study import ConflictStudy
from cadqn_sb3.studies.mission_study import MissionStudy
from cadqn_sb3.studies.study import Study

SWARM_SIZES = tuple(range(3, 16))
LARGE = MissionConfig(area=(200.0, 200.0), n_targets=15, time_limit=1200.0)
SMALL = MissionConfig(area=(90.0, 90.0), n_targets=15, n_robots=6, grid_size=5, time_limit=600.0)
COMPARISON = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0)

_STUDIES: list[Study] = [
    MissionStudy(
        "time_vs_robots",
        "Mission time vs swarm size",
        "200x200 m, 15 targets, 3-15 robots, 100 runs: time falls with robots, flattens past 6",
        LARGE,
        {"n_robots": SWARM_SIZES},
        100,
        "robots in the swarm",
    ),
    MissionStudy(
        "uniform_vs_clustered",
        "Uniform vs clustered targets",
        "as time_vs_robots, 1-5 clusters of radius 10 m, 100 runs: clustered faster",
        LARGE,
        {"n_robots": SWARM_SIZES, "layout": ("uniform", "clustered")},
        100,
        "robots in the swarm",
    ),
    MissionStudy(
        "mrt_share",
        "Mission time vs MRT share",
        "90x90 m, 15 targets, 6 robots, 5x5 grid, 0-100 % MRT, 50 runs: time rises with the MRT share",
        SMALL,
        {"mrt_share": (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)},
        50,
        "MRTs among the targets, %",
        x_scale=100.0,
    ),
    MissionStudy(
        "sensing_radius",
        "Mission time vs global sensing radius",
        "r_g 15-25 m: time falls, little past 20 m",
        SMALL,
        {"r_global": (15.0, 17.5, 20.0, 22.5, 25.0)},
        50,
        "global sensing radius r_g, m",
    ),
    MissionStudy(
        "cadqn_vs_coalition",
        "CA-DQN (no messages) vs coalition formation (messages)",
        "90x90 m, 15 targets, r_g 20 m, 30x30 m swarm box, 300 s, 100 runs: CA-DQN always faster, 100 % complete; coalition "
        "success rises with robots",
        COMPARISON,
        {"n_robots": SWARM_SIZES, "planner": ("cadqn", "coalition")},
        100,
        "robots",
    ),
    MissionStudy(
        "safety_off",
        "CA-DQN alone (safety layer off) vs with the layer",
        "not in the paper: the comparison setting, 50 runs, 3/6/10/15 robots; collisions and interventions show what the "
        "decision layer does without its net",
        COMPARISON,
        {"n_robots": (3, 6, 10, 15), "safety": (False, True)},
        50,
        "robots",
    ),
    MissionStudy(
        "coalition_comm",
        "Coalition formation with unlimited vs limited broadcasts",
        "not in the paper: the comparison setting, 50 runs, 3/6/10/15 robots; a 30 m broadcast range beside the default "
        "(unlimited range); both lossless",
        replace(COMPARISON, planner="coalition"),
        {"n_robots": (3, 6, 10, 15), "comm_range": (None, 30.0)},
        50,
        "robots",
    ),
    ConflictStudy(),
    ConfigSweep(),
]
#: The paper's studies (and two beside them) by name, as ``cadqn study NAME`` takes them.
STUDIES: dict[str, Study] = {s.name: s for s in _STUDIES}
