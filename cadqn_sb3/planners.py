"""The planners a mission can be run with, by the name ``--planner`` and the studies use.

The command layer and the studies map a name to a factory here; the runtime itself
names no planner (the CA-DQN stack lives in the runtime, the baseline beside it).
"""

from collections.abc import Callable

from cadqn_sb3.runtime.planner import Planner
from cadqn_sb3.runtime.policies import PolicyPair


def _cadqn(policies: PolicyPair | None) -> Planner:
    from cadqn_sb3.runtime.cadqn_planner import CadqnPlanner

    if policies is None:
        raise ValueError("the cadqn planner needs its policies (a PolicyPair)")
    return CadqnPlanner(policies)


def _coalition(policies: PolicyPair | None) -> Planner:
    from cadqn_sb3.baselines.coalition import CoalitionPlanner

    return CoalitionPlanner()


#: Planner name -> factory taking the CA-DQN policies (unused by planners that have none).
PLANNER_FACTORIES: dict[str, Callable[[PolicyPair | None], Planner]] = {"cadqn": _cadqn, "coalition": _coalition}
#: Planners that run the CA-DQN policies (the others need none loaded).
USES_POLICIES = frozenset({"cadqn"})


def make_planner(name: str, policies: PolicyPair | None = None) -> Planner:
    """A new planner by name; ``ValueError`` naming the valid ones."""
    if name not in PLANNER_FACTORIES:
        raise ValueError(f"planner must be one of {tuple(PLANNER_FACTORIES)}, got {name!r}")
    return PLANNER_FACTORIES[name](policies)
