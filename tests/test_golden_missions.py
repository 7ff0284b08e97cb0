"""Regression lock on whole missions: a handful of short missions (the safety layer on and
off, the coalition baseline, a failing robot; 3 and 6 robots) recorded in
``tests/golden/missions.npz`` and compared with what the code gives now -- every trace
sample and every result field; floats within 1e-6 (relative and absolute, which absorbs
last-bit differences between machines), counts, flags, visits and the neutralisation
order exactly. It runs on every machine.

After a change that is *meant* to change mission behaviour, regenerate the file with one
command, review the differences it prints, and commit the file with the change::

    python scripts/update_golden.py
"""

import pytest

from golden_missions import CASES, GOLDEN, cases_json, differences, load_golden, record, run_case

REGENERATE = "if the change is meant to change missions: python scripts/update_golden.py"


@pytest.fixture(scope="module")
def golden():
    cases, recordings = load_golden(GOLDEN)
    assert cases == cases_json(), (
        f"the cases in tests/golden_missions.py are not the ones {GOLDEN.name} was made from; {REGENERATE}"
    )
    assert sorted(recordings) == sorted(CASES)
    return recordings


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_mission_gives_the_golden_trace_and_result(name, golden):
    changed = differences(record(run_case(name)), golden[name])
    assert not changed, f"{name} differs from {GOLDEN.name}:\n  " + "\n  ".join(changed) + f"\n{REGENERATE}"
