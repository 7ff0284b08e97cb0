"""The CA-DQN planner's right of way: the policies read the masks of the games they
were trained on, and the right of way only holds a robot back (STAY), never changes
what a policy reads."""

from dataclasses import replace

import numpy as np

from cadqn_sb3.core import Action, move_mask
from cadqn_sb3.runtime import CadqnPlanner, Mission, MissionConfig, PolicyPair
from doubles import GreedyPolicy

CFG = MissionConfig(n_robots=10, n_targets=6, area=(60.0, 60.0), time_limit=30.0, safety=False)


class Reckless(GreedyPolicy):
    """Always the first move its mask allows (STAY last), remembering the masks and
    actions of its last call: it often picks what the right of way forbids."""

    def act(self, states, masks):
        self.masks, self.actions = np.array(masks), np.argmax(masks, axis=1)
        return self.actions


def test_the_policies_read_the_games_masks_and_the_right_of_way_only_holds_back():
    for way in ("off-board", "mutual", "all"):
        pair = PolicyPair(Reckless("conflict"), Reckless("conflict_free"))
        planner = CadqnPlanner(pair)
        counts = {"held": 0, "boards": 0}

        def check(obs, commands, planner=planner, pair=pair, counts=counts):
            for conflict, policy in ((True, pair.conflict), (False, pair.conflict_free)):
                ks = [k for k, p in planner.last_plans.items() if p is not None and p.conflict == conflict]
                for row, k in enumerate(ks):
                    plan, a = planner.last_plans[k], int(policy.actions[row])
                    assert np.array_equal(policy.masks[row], plan.mask)
                    assert not (plan.allowed & ~plan.mask).any()
                    if conflict:
                        corner = (plan.own[0] - plan.origin[0], plan.own[1] - plan.origin[1])
                        at_rest = plan.goal == plan.own and all(c == g for c, g in plan.board.values())
                        board_moves = move_mask(corner, 2, 2)
                        assert np.array_equal(plan.mask, np.arange(5) == int(Action.STAY) if at_rest else board_moves)
                        counts["boards"] += 1
                    done = a if plan.allowed[a] else int(Action.STAY)
                    counts["held"] += done != a
                    point, on_target = plan.destinations[done]
                    expected = point if on_target else point - obs.hale
                    assert np.allclose(commands.goal[k], expected) and commands.relative[k] == (not on_target)

        Mission(replace(CFG, right_of_way=way), planner).run(seed=3, on_decision=check)
        assert counts["boards"] > 0 and counts["held"] > 0


def test_a_neighbour_presumed_failed_is_an_obstacle_never_a_board_mate():
    """After a robot fails, no robot that presumes it failed keeps it on a conflict
    board (it would wait for it to move), and no move it is allowed ends near it."""
    planner = CadqnPlanner(PolicyPair(Reckless("conflict"), Reckless("conflict_free")))
    checked = []

    def check(obs, commands):
        presumed = planner.beliefs.presumed_failed(obs.time)
        for k, plan in planner.last_plans.items():
            if plan is None or not presumed[k, 0] or not obs.near[k, 0]:
                continue
            checked.append(k)
            assert 0 not in plan.board
            for a in np.flatnonzero(plan.allowed[: int(Action.STAY)]):
                point, _ = plan.destinations[a]
                assert np.hypot(*(point - obs.robots[0])) >= planner.clearance

    Mission(replace(CFG, fail=((0, 10.0),), time_limit=40.0), planner).run(seed=0, on_decision=check)
    assert checked
