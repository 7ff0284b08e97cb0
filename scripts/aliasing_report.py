"""How much the paper's 12-number observation aliases conflict-game states.

Enumerates every unsolved state of the conflict game (2, 3, 4 robots; every start,
every reachable goal configuration, every target tuple), takes each robot's 12 numbers,
and asks per distinct observation: at how many corners does it occur, and is there one
preference order over the 5 actions whose masked argmax is an optimal move (part of a
shortest joint plan) at every state the observation stands for? An observation without
such an order forces a suboptimal or colliding move somewhere, whatever a network learns.

    .venv/bin/python scripts/aliasing_report.py
"""

from collections import defaultdict
from itertools import permutations, product

from cadqn_sb3.core import CLOCKWISE, conflict_states
from cadqn_sb3.envs.conflict_board import NODE_MASK, configurations, distances_from, successors
from cadqn_sb3.envs.conflict_instances import goal_choices, targets_for_goal

ORDERS = list(permutations(range(5)))


def occurrences(n: int):
    """Yield (observation, corner, optimal actions) for every robot of every unsolved state."""
    for start in configurations(n):
        for goals in goal_choices(start):
            dist = distances_from(goals)
            d = dist[start]
            best = defaultdict(set)
            for actions, nxt in successors(start):
                if dist.get(nxt) == d - 1:
                    for i, a in enumerate(actions):
                        best[i].add(a)
            for targets in product(*(targets_for_goal(g) for g in goals)):
                states = conflict_states(CLOCKWISE[list(start)], targets)
                for i in range(n):
                    yield tuple(states[i].tolist()), start[i], frozenset(best[i])


def has_consistent_order(cases) -> bool:
    """Whether one action order picks an optimal available action in every (corner, optimal) case."""
    for order in ORDERS:
        rank = {a: k for k, a in enumerate(order)}
        if all(min((a for a in range(5) if NODE_MASK[c][a]), key=rank.get) in opt for c, opt in cases):
            return True
    return False


def main() -> None:
    print(f"{'robots':>6} {'observations':>12} {'at >1 corner':>12} {'no consistent order':>20}")
    for n in (2, 3, 4):
        cases = defaultdict(set)
        for obs, corner, opt in occurrences(n):
            cases[obs].add((corner, opt))
        multi = sum(len({c for c, _ in v}) > 1 for v in cases.values())
        bad = sum(not has_consistent_order(v) for v in cases.values())
        print(f"{n:>6} {len(cases):>12} {multi / len(cases):>12.1%} {bad / len(cases):>20.1%}")


if __name__ == "__main__":
    main()
