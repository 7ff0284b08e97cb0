"""The two formation stages against hand-worked cases: who is invited, in what order,
and when stage 2 shrinks the coalition."""

import numpy as np
import pytest

from cadqn_sb3.baselines.formation import Respondent, form_coalition, meets, stage_one, stage_two


def r(robot: int, arrival: float, *resources: int) -> Respondent:
    return Respondent(robot, arrival, np.array(resources))


def ids(members: list[Respondent]) -> list[int]:
    return [m.robot for m in members]


def test_stage_one_takes_the_earliest_arrivals_until_the_need_is_met():
    # need 2 visits; arrivals r1 2 s, r2 3 s, r3 4 s, r0 9 s -> r1 then r2 (r2 fixes the 3 s delay)
    respondents = [r(3, 4.0, 1), r(1, 2.0, 1), r(2, 3.0, 1), r(0, 9.0, 1)]
    assert ids(stage_one(np.array([2]), respondents)) == [1, 2]
    assert ids(form_coalition(np.array([2]), respondents)) == [1, 2]


def test_equal_arrivals_are_ordered_by_robot_id():
    respondents = [r(5, 1.0, 1), r(2, 1.0, 1), r(7, 0.5, 1)]
    assert ids(form_coalition(np.array([2]), respondents)) == [7, 2]


def test_an_srt_invites_the_single_earliest_robot():
    assert ids(form_coalition(np.array([1]), [r(0, 3.0, 1), r(1, 1.5, 1)])) == [1]


def test_stage_two_keeps_only_the_last_member_when_it_alone_meets_the_need():
    # need one unit of each of two types; A [1,0] at 1 s, B [1,0] at 2 s, C [1,1] at 3 s.
    # Stage 1 needs C (the first with type 1): A, B, C, delay 3 s. C alone meets the need.
    respondents = [r(0, 1.0, 1, 0), r(1, 2.0, 1, 0), r(2, 3.0, 1, 1)]
    need = np.array([1, 1])
    assert ids(stage_one(need, respondents)) == [0, 1, 2]
    assert ids(form_coalition(need, respondents)) == [2]


def test_stage_two_drops_the_later_of_two_interchangeable_members():
    # A [1,0] 1 s, B [1,0] 2 s, C [0,1] 3 s; stage 1: A, B, C. {C} fails; {A, C} and {B, C}
    # both meet it: the earlier A is kept, B goes.
    respondents = [r(0, 1.0, 1, 0), r(1, 2.0, 1, 0), r(2, 3.0, 0, 1)]
    assert ids(form_coalition(np.array([1, 1]), respondents)) == [0, 2]


def test_stage_two_drops_earlier_members_but_never_the_one_that_fixes_the_delay():
    first = [r(0, 1.0, 1), r(1, 2.0, 2)]  # stage 1 for a need of 2 or 3: r0 then r1
    assert ids(stage_one(np.array([2]), first)) == [0, 1]
    assert ids(stage_two(np.array([2]), first)) == [1]  # r1 alone brings 2
    assert ids(stage_two(np.array([3]), first)) == [0, 1]


def test_with_one_visit_per_robot_stage_two_removes_nobody():
    # the mission's case: every robot brings one visit of the target's type
    respondents = [r(i, float(t), 1) for i, t in enumerate([4, 1, 3, 2, 5])]
    need = np.array([3])
    assert ids(form_coalition(need, respondents)) == ids(stage_one(need, respondents)) == [1, 3, 2]


def test_too_few_respondents_form_a_partial_coalition_of_all():
    assert ids(form_coalition(np.array([3]), [r(4, 2.0, 1), r(1, 1.0, 1)])) == [1, 4]


def test_no_respondents_no_coalition():
    assert form_coalition(np.array([1]), []) == []


@pytest.mark.parametrize(("need", "expected"), [([1, 0], True), ([2, 1], True), ([2, 2], False), ([0, 0], True)])
def test_meets_compares_every_resource_type(need, expected):
    assert meets(np.array(need), [r(0, 1.0, 1, 1), r(1, 1.0, 1, 0)]) is expected
