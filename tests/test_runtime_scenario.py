"""The Scenario-Identifier (paper Algorithm 1) on the paper's Fig. ROI scenario and
hand-made cases."""

from cadqn_sb3.runtime.scenario import board_toward, identify, region3


def on_grid(size: int = 5):
    return lambda node: 0 <= node[0] < size and 0 <= node[1] < size


def test_paper_fig_roi_r2_is_conflict_free_with_t1_and_r1_masked():
    """R2 is assigned T2; T1 lies in its 3x3 region toward T2; R1 (heading for T1) lies in
    the 3x3 region toward T1 but not in R2's 2x2 region toward it: conflict-free, with the
    nodes of T1 and R1 masked (paper Sec. II-C)."""
    r2, t2, t1, r1 = (2, 2), (4, 0), (3, 1), (4, 2)
    verdict = identify(r2, t2, [t1], [r1], on_grid())
    assert not verdict.conflict
    assert verdict.blocked == {t1, r1}


def test_a_robot_in_the_2x2_region_toward_it_is_a_conflict():
    verdict = identify((2, 2), (4, 0), [], [(3, 1)], on_grid())
    assert verdict.conflict and verdict.origin == (2, 1)


def test_a_robot_near_another_target_makes_the_conflict_through_that_target():
    # T1 at (2, 1) is in the goal region; R1 at (1, 1) is in T1's region and adjacent
    verdict = identify((2, 2), (2, 0), [(2, 1)], [(1, 1)], on_grid())
    assert verdict.conflict and verdict.origin == (1, 1)


def test_nothing_around_is_conflict_free_with_nothing_masked():
    verdict = identify((2, 2), (0, 4), [], [], on_grid())
    assert not verdict.conflict and verdict.blocked == set()


def test_objects_outside_the_goal_region_are_ignored():
    verdict = identify((2, 2), (4, 2), [(0, 0)], [(0, 2)], on_grid())  # both behind the robot
    assert not verdict.conflict and verdict.blocked == set()


def test_a_robot_two_nodes_ahead_is_masked_not_a_conflict():
    verdict = identify((0, 2), (4, 2), [], [(2, 2)], on_grid())
    assert not verdict.conflict and verdict.blocked == {(2, 2)}


def test_region3_steps_toward_the_node_and_centres_where_level():
    assert region3((2, 2), (4, 0)) == (range(2, 5), range(0, 3))
    assert region3((2, 2), (2, 4)) == (range(1, 4), range(2, 5))
    assert region3((2, 2), (0, 2)) == (range(0, 3), range(1, 4))


def test_board_picks_the_side_toward_the_goal_and_stays_on_the_grid():
    exists = on_grid()
    assert board_toward((2, 2), (3, 2), (4, 0), exists) == (2, 1)  # goal is up
    assert board_toward((2, 2), (3, 2), (4, 4), exists) == (2, 2)  # goal is down
    assert board_toward((2, 0), (3, 0), (4, 0), exists) == (2, 0)  # level goal: the side on the grid
    assert board_toward((0, 0), (0, 0), (0, 0), lambda n: n == (0, 0)) is None
