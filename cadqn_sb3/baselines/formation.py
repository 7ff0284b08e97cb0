"""Coalition formation, the two stages of Manathara, Sujit and Beard (2011).

A coordinator holds the respondents of its request -- each with the resources it can
bring and its arrival time at the target -- and picks the coalition:

1. **minimum delay**: sort the respondents by arrival time (ties by robot id) and add
   them until their summed resources meet the need; the last one added fixes the
   prosecution delay;
2. **minimum size**: among the subsets of those stage-1 members that contain the last
   one and still meet the need, keep the smallest (ties: the subset of the earliest
   arrivals, lexicographically). The paper's optimal variant builds a breadth-first tree
   over resources; at swarm sizes of at most 15 a brute force over subsets, smallest
   size first, finds the same optimum and is easier to check.

If all respondents together cannot meet the need, every respondent is invited (a
*partial* coalition): in sequential execution each visit makes progress, and the
target's remaining need is requested again once this coalition has done its part.

Pure functions on plain data, no mission state: the planner
(:mod:`cadqn_sb3.baselines.coalition`) calls them, the tests check them by hand.
"""

from dataclasses import dataclass
from itertools import combinations

import numpy as np


@dataclass(frozen=True)
class Respondent:
    """An answer to a request: ``robot`` id, its ``arrival`` time at the target (s) and the
    ``resources`` it brings, ``(n_types,)`` units (in a mission: one visit of the target's type)."""

    robot: int
    arrival: float
    resources: np.ndarray


def meets(need: np.ndarray, members: list[Respondent]) -> bool:
    """Whether the members' summed resources cover ``need`` in every resource type."""
    total = np.sum([m.resources for m in members], axis=0) if members else np.zeros_like(need)
    return bool(np.all(total >= need))


def stage_one(need: np.ndarray, respondents: list[Respondent]) -> list[Respondent]:
    """The earliest arrivals, in arrival order, until the need is met (all if it never is)."""
    ordered = sorted(respondents, key=lambda r: (r.arrival, r.robot))
    for k in range(1, len(ordered) + 1):
        if meets(need, ordered[:k]):
            return ordered[:k]
    return ordered


def stage_two(need: np.ndarray, first: list[Respondent]) -> list[Respondent]:
    """The smallest subset of the stage-1 members ``first`` (in arrival order) that keeps
    the last one and meets the need; ``first`` unchanged if it does not meet the need."""
    if not first or not meets(need, first):
        return first
    *earlier, last = first
    for size in range(len(first)):
        for subset in combinations(earlier, size):  # in arrival order: earliest first
            if meets(need, [*subset, last]):
                return [*subset, last]
    return first  # unreachable: the full set meets the need


def form_coalition(need: np.ndarray, respondents: list[Respondent]) -> list[Respondent]:
    """The invited members, in arrival order (stage 1 then stage 2)."""
    return stage_two(need, stage_one(need, respondents))
