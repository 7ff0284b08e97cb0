"""``cadqn mission``: run one swarm mission with the exported policies and report it.

Prints a summary (completion time, success, collisions with the safety layer on or off,
safety interventions, box and area containment, state agreement, distance travelled,
per-target neutralisation times); ``--json`` writes the full summary, ``--trace`` the
0.1 s trace, ``--png`` the picture drawn from it, ``--gif`` an animation. The planner is
chosen by name (:mod:`cadqn_sb3.planners`). Every option is checked before
the mission runs, and every file is written to a temporary name and renamed, so a bad
value or a failure leaves nothing half-written.
"""

import argparse
import importlib.util
import json
from pathlib import Path

from cadqn_sb3.cli.args import CliError, int_in, policy_files, seed
from cadqn_sb3.cli.commands import SUMMARIES
from cadqn_sb3.files import check_outputs, write_text
from cadqn_sb3.planners import PLANNER_FACTORIES, USES_POLICIES, make_planner
from cadqn_sb3.portable.shipped import aliases
from cadqn_sb3.runtime.config import RIGHT_OF_WAY, SEARCH_RULES, MissionConfig
from cadqn_sb3.runtime.limits import MISSION_LIMITS
from cadqn_sb3.runtime.mission import run_mission
from cadqn_sb3.runtime.policies import load_policy_pair
from cadqn_sb3.runtime.result import MissionResult
from cadqn_sb3.runtime.world import LAYOUTS

_D = MissionConfig()
#: The pip name of each package a picture option needs.
PIP_NAMES = {"matplotlib": "matplotlib", "PIL": "pillow"}


def _fail_spec(text: str) -> tuple[int, float]:
    """argparse type for ``ROBOT@T``: robot index and time in seconds."""
    robot, sep, time = text.partition("@")
    try:
        if not sep:
            raise ValueError
        return int(robot), float(time)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROBOT@T (robot index @ time in s, e.g. 2@30), got {text!r}") from None


def _on_off(text: str) -> bool:
    """argparse type for ``on``/``off``."""
    if text not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"expected on or off, got {text!r}")
    return text == "on"


#: The mission options: (option, MissionConfig field, argparse keywords, help with unit).
#: "(default: ...)" is appended from MissionConfig unless the help gives it.
MISSION_OPTIONS = (
    ("--robots", "n_robots", {"type": int}, "robots in the swarm"),
    ("--targets", "n_targets", {"type": int}, "targets in the area"),
    ("--mrt-share", "mrt_share", {"type": float}, "fraction of targets that need several robots, 0..1"),
    ("--mrt-need", "mrt_need", {"type": int}, "visits by distinct robots an MRT needs, >= 2"),
    ("--area", "area", {"type": float, "nargs": 2, "metavar": ("W", "H")}, "search area width and height, m (default: 90 90)"),
    ("--layout", "layout", {"choices": LAYOUTS}, "target layout"),
    ("--clusters", "n_clusters", {"type": int}, "clusters for --layout clustered (default: random 1..5 per mission)"),
    ("--cluster-radius", "cluster_radius", {"type": float}, "cluster radius, m"),
    ("--r-global", "r_global", {"type": float}, "global (target) sensor radius, m"),
    ("--r-local", "r_local", {"type": float}, "local (neighbour) sensor radius, m"),
    (
        "--swarm-radius",
        "swarm_radius",
        {"type": float},
        "half side of the swarm box around the HALE, m (default: 15: a 30 x 30 m box)",
    ),
    ("--grid-size", "grid_size", {"type": int}, "context grid nodes per side, >= 2"),
    ("--time-limit", "time_limit", {"type": float}, "mission time limit, s"),
    ("--decision-period", "decision_period", {"type": float}, "decision clock period, s"),
    ("--safety-distance", "safety_distance", {"type": float}, "robots closer than this count as a collision, m"),
    (
        "--noise",
        "noise",
        {"type": float},
        "target position noise std at the edge of the sensor range, m; shrinks with distance",
    ),
    ("--miss-prob", "miss_prob", {"type": float}, "probability a target in range is missed by one sensor reading, 0..<1"),
    ("--search", "search", {"choices": SEARCH_RULES}, "search rule: coverage sweep, or the paper's spread-from-neighbours"),
    (
        "--search-speed",
        "search_speed",
        {"type": float},
        "pace at which the searching swarm advances along the coverage sweep, m/s",
    ),
    (
        "--planner",
        "planner",
        {"choices": tuple(PLANNER_FACTORIES)},
        "decision layer: cadqn (the CA-DQN policies, no messages) or coalition (the coalition-formation baseline; its robots "
        "broadcast messages)",
    ),
    (
        "--right-of-way",
        "right_of_way",
        {"choices": RIGHT_OF_WAY},
        "whom a CA-DQN robot gives way to: off-board neighbours only (board mates left to the conflict policy, the paper's "
        "mechanism); mutual: also board mates it does not picture on the same board; or all sensed neighbours (fewest close "
        "approaches; slower)",
    ),
    (
        "--handover",
        "handover",
        {"type": _on_off, "metavar": "on|off"},
        "a CA-DQN move onto a grid node starts only once the robot there has left it (how the grid plan is executed; it "
        "changes no decision); off, every move starts on the decision clock as the conflict game assumes (default: on)",
    ),
    (
        "--safety",
        "safety",
        {"type": _on_off, "metavar": "on|off"},
        "geometric safety layer, a deployment last resort the paper does not have; off, the collisions counted are the "
        "planner's own (default: on)",
    ),
    (
        "--comm-range",
        "comm_range",
        {"type": float},
        "broadcast range of the coalition planner's messages, m (default: unlimited)",
    ),
    ("--comm-loss", "comm_loss", {"type": float}, "probability a coalition broadcast is lost for one receiver, 0..<1"),
    (
        "--fail",
        "fail",
        {"type": _fail_spec, "action": "append", "metavar": "ROBOT@T"},
        "disable robot ROBOT (0-based) at time T s; repeatable (default: none)",
    ),
)
#: The documented upper bounds (runtime.limits) shown in --help.
BOUNDS = {
    "n_robots": f"at most {MISSION_LIMITS['n_robots']} (and as many as fit in the area)",
    "n_targets": f"at most {MISSION_LIMITS['n_targets']}",
    "area": f"each at most {MISSION_LIMITS['area']:g}",
    "grid_size": f"at most {MISSION_LIMITS['grid_size']}",
    "time_limit": f"at most {MISSION_LIMITS['steps'] * _D.dt:g} s ({MISSION_LIMITS['steps']} control steps of {_D.dt:g} s)",
}
#: MissionConfig field -> the option that sets it (to name the option in errors).
OPTIONS = {field: option for option, field, _, _ in MISSION_OPTIONS}


def _shown(value) -> str:
    """A default as ``--help`` prints it."""
    if isinstance(value, float):
        return f"{value:.3f}" if value != round(value, 3) else f"{value:g}"
    return str(value)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``cadqn mission``."""
    p = sub.add_parser(
        "mission",
        help=SUMMARIES["mission"],
        description=__doc__.splitlines()[0].split(": ", 1)[1],
    )
    for option, field, kwargs, text in MISSION_OPTIONS:
        default = getattr(_D, field)
        help_text = text if "(default:" in text else f"{text} (default: {_shown(default)})"
        if field in BOUNDS:
            help_text += f", {BOUNDS[field]}"
        kwargs = {"metavar": option[2:].upper().replace("-", "_"), **kwargs} if "choices" not in kwargs else kwargs
        p.add_argument(option, dest=field, default=[] if field == "fail" else default, help=help_text, **kwargs)
    p.add_argument("--seed", type=seed, default=0, help="mission seed: layout, starts, sensor noise; >= 0 (default: 0)")
    p.add_argument(
        "--conflict-policy",
        default=None,
        metavar="paper|extended|PATH",
        help="conflict policy: a shipped one (paper: 12-number input, extended: 12 numbers + mask, paper-dqn: the "
        "12-number DQN before its fine-tune) or an exported policy .json (default: extended)",
    )
    p.add_argument(
        "--free-policy",
        default=None,
        metavar="default|PATH",
        help="conflict-free policy: the shipped one or an exported policy .json (default: default)",
    )
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the mission summary as JSON (default: none)")
    p.add_argument("--png", type=Path, default=None, metavar="PATH", help="write the trajectory picture (default: none)")
    p.add_argument(
        "--gif",
        type=Path,
        default=None,
        metavar="PATH",
        help="write an animation of the mission; needs pillow (default: none)",
    )
    p.add_argument(
        "--trace",
        type=Path,
        default=None,
        metavar="PATH",
        help="write the trace (.npz: t, robots, headings, alive, hale, area, swarm_radius, targets, need every 0.1 s) "
        "(default: none)",
    )
    p.add_argument("--frames", type=int_in(1, 2000), default=200, help="most frames in the --gif, 1..2000 (default: 200)")
    p.set_defaults(handler=run)


def config_from_args(args: argparse.Namespace) -> MissionConfig:
    """The MissionConfig the options describe; ``CliError`` naming the option if invalid."""
    values = {field: getattr(args, field) for _, field, _, _ in MISSION_OPTIONS}
    values["area"], values["fail"] = tuple(values["area"]), tuple(values["fail"])
    try:
        return MissionConfig(**values)
    except ValueError as err:
        raise CliError(name_option(str(err))) from None


def name_option(message: str) -> str:
    """Put the option's name in place of the config field's at the head of ``message``."""
    field = message.split(" ", 1)[0].rstrip(":")
    if field in OPTIONS:
        return OPTIONS[field] + message[len(field) :]
    return message


def summary_lines(result: MissionResult) -> list[str]:
    """The human-readable summary of a mission."""
    s = result.summary()
    d = s["diagnostics"]
    done = f"{s['completion_time_s']:.1f} s" if result.success else f"not completed in {result.config.time_limit:g} s"
    times = ", ".join("-" if t is None else f"{t:.1f}" for t in s["neutralised_at_s"])
    return [
        f"mission: {result.config.n_robots} robots, {result.config.n_targets} targets ({result.config.n_mrt} MRT), seed "
        f"{result.seed}, planner {result.config.planner}",
        f"success: {result.success} ({done}); neutralised {s['targets_neutralised']}/{s['n_targets']}",
        f"collisions (pairs closer than {result.config.safety_distance:g} m, safety layer "
        f"{'on' if result.config.safety else 'off'}): {result.collisions}; closest approach {result.min_separation:.2f} m",
        f"safety interventions: {result.interventions} robot-steps, {100 * result.intervention_share:.1f} % "
        f"({result.deflections} turned, {result.slowdowns} slowed)",
        *(
            [
                f"handover holds: {result.handover_holds} robot-steps, {100 * result.handover_share:.1f} % (moves waiting for "
                "their node to be vacated)"
            ]
            if result.config.handover and result.config.planner in USES_POLICIES
            else []
        ),
        f"inside the swarm box: {s.get('box_violations', 0)} robot-steps over it by > 1 m; inside the area: "
        f"{s.get('area_violations', 0)} robot-steps outside",
        *(
            [
                f"state agreement on boards ({d['board_pairs']} pairs): nodes {_pct(d['state_agreement_nodes'])}, goal signs "
                f"{_pct(d['state_agreement_signs'])}, same board {_pct(d['state_agreement_boards'])}"
            ]
            if "board_pairs" in d
            else []
        ),
        f"distance travelled: {s['total_distance_m']:.0f} m in all ({', '.join(f'{d:.0f}' for d in result.distance)})",
        f"decisions: {result.decisions} ({d.get('conflict_decisions', 0)} in conflict scenarios); messages: {result.messages}",
        f"neutralisation times (s, by target): {times}",
    ]


def _pct(share: float | None) -> str:
    return "-" if share is None else f"{100 * share:.1f} %"


def run(args: argparse.Namespace) -> int:
    """Handler of ``cadqn mission``."""
    config = config_from_args(args)
    check_outputs(
        (("--json", args.json), ("--png", args.png), ("--gif", args.gif), ("--trace", args.trace)),
        policy_files("--conflict-policy", args.conflict_policy) + policy_files("--free-policy", args.free_policy),
        create_folders=False,
    )
    for option, path, package in (
        ("--png", args.png, "matplotlib"),
        ("--gif", args.gif, "matplotlib"),
        ("--gif", args.gif, "PIL"),
    ):
        if path is not None and importlib.util.find_spec(package) is None:
            raise CliError(f"{option} needs {package}, which is not installed (pip install {PIP_NAMES[package]})")
    if config.planner not in USES_POLICIES:
        for option, value in (("--conflict-policy", args.conflict_policy), ("--free-policy", args.free_policy)):
            if value is not None:
                raise CliError(
                    f"{option}: the {config.planner} planner uses no CA-DQN policy; drop {option} or use --planner cadqn"
                )
    conflict_policy, free_policy = args.conflict_policy or "extended", args.free_policy or "default"
    if conflict_policy not in aliases("conflict") and not Path(conflict_policy).exists():
        raise CliError(f"--conflict-policy: expected paper, extended or an existing policy path, got {conflict_policy!r}")
    policies = load_policy_pair(conflict_policy, free_policy) if config.planner in USES_POLICIES else None
    result = run_mission(config, make_planner(config.planner, policies), args.seed)
    print("\n".join(summary_lines(result)))
    if args.json is not None:
        write_text(args.json, json.dumps(result.summary(), indent=2) + "\n")
        print(f"wrote {args.json}")
    if args.trace is not None:
        from cadqn_sb3.runtime.trace import save_trace

        print(f"wrote {save_trace(result.trace, args.trace)}")
    if args.png is not None or args.gif is not None:
        from cadqn_sb3.runtime.pictures import save_gif, save_png

        title = f"{config.planner}: {config.n_robots} robots, seed {args.seed}"
        if args.png is not None:
            print(f"wrote {save_png(result.trace, args.png, title=title)}")
        if args.gif is not None:
            print(f"wrote {save_gif(result.trace, args.gif, title=title, max_frames=args.frames)}")
    return 0
