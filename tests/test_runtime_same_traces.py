"""Regression lock on whole missions: every number a mission produces -- its trace, its
result, and (CA-DQN) every robot's plan at every decision -- hashed and compared with
the digest the code gave when the lock was set. A change that moves any of them, by a
bit, fails here; a speed-up must not.

The policies are the tests' greedy double, so retraining the shipped policies does not
move the lock. Floating-point results may differ in the last bit across numpy builds
and CPU instruction sets (e.g. SIMD sin/cos), so the digests hold for the platform they
were set on (``PLATFORM``) and the test skips elsewhere. Re-print the digests (only
after a change that is *meant* to change results, or to set them on another platform)::

    PYTHONPATH=. python tests/test_runtime_same_traces.py
"""

import hashlib
import platform
import sys
from dataclasses import fields

import numpy as np
import pytest

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import MissionConfig
from cadqn_sb3.runtime.mission import Mission
from cadqn_sb3.runtime.trace import TRACE_KEYS
from test_runtime_doubles import greedy_pair

#: name -> (mission options, seed).
CASES: dict[str, tuple[dict, int]] = {
    "3-safety-off": (dict(n_robots=3, safety=False, time_limit=120.0), 1),
    "6-safety-on": (dict(n_robots=6, safety=True, time_limit=100.0), 2),
    "15-safety-off": (dict(n_robots=15, safety=False, time_limit=80.0), 3),
    "10-faults": (dict(n_robots=10, noise=3.0, miss_prob=0.3, fail=((2, 30.0),), time_limit=80.0), 4),
    "6-right-of-way-all": (dict(n_robots=6, right_of_way="all", time_limit=100.0), 5),
    "6-right-of-way-mutual": (dict(n_robots=6, right_of_way="mutual", time_limit=100.0), 6),
    "6-coalition": (dict(n_robots=6, planner="coalition", time_limit=100.0), 7),
    "6-spread": (dict(n_robots=6, search="spread", safety=False, time_limit=60.0), 8),
    "6-handover-off": (dict(n_robots=6, handover=False, safety=False, time_limit=60.0), 9),
}

#: The platform the digests were set on (:func:`platform_fingerprint`).
PLATFORM = "e7c35e4313eda9af"
#: The digests the code gave when the lock was set (greedy double policies).
DIGESTS = {
    "3-safety-off": "d6c66ccd3bc977dbab37e4cc72744db1a887c899d3b533b0f7f04ea3257c1b08",
    "6-safety-on": "abbdc3f68de34260bf87448e3e0ec122db0f835e215882419ef64f99f59deb83",
    "15-safety-off": "d5700aac9c7cddf3f07328445b6f84ded729b00ad0f1843034a7f913b5e7b698",
    "10-faults": "490b25b7af80744dc17e345b38668969be29df43f033df838f1be7503ee2385b",
    "6-right-of-way-all": "40e38767af28dd137253280e674ae59949ebd3abaa3d3e1a0dd728440d8fcac6",
    "6-right-of-way-mutual": "644997cf87a3ea3f034679afdc498ebcc96d5a77bc39475f2ade245b4e4787bf",
    "6-coalition": "b6d97b2b9cc1337bec88b031d7e4c098504ba020a03a0dfe772aa539acede05e",
    "6-spread": "2b894389b6853224ba4012614f8d8f1640575087ce82f17276a440c1066dac0c",
    "6-handover-off": "80c06b1fa5e67694a31e3a5cbddfa896ef534f7dbc7c2177e8e2ce29d8a5258c",
}


def _feed(h, value) -> None:
    """Hash ``value`` with its types (so an int that becomes a numpy int shows too)."""
    if isinstance(value, np.ndarray):
        h.update(f"nd{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        h.update(b"{")
        for k, v in value.items():
            _feed(h, k)
            _feed(h, v)
        h.update(b"}")
    elif isinstance(value, (list, tuple, set, frozenset)):
        items = sorted(value) if isinstance(value, (set, frozenset)) else value
        h.update(f"{type(value).__name__}[".encode())
        for v in items:
            _feed(h, v)
        h.update(b"]")
    else:
        h.update(f"{type(value).__name__}:{value!r};".encode())


def mission_digest(name: str, policies) -> str:
    """The sha256 of everything case ``name`` produces."""
    options, seed = CASES[name]
    cfg = MissionConfig(**options)
    planner = make_planner(cfg.planner, policies)
    mission = Mission(cfg, planner)
    mission.reset(seed)
    h = hashlib.sha256()
    while not mission.done:
        if mission.decision_due:
            mission.command(planner.decide(mission.observe()))
            if hasattr(planner, "last_plans"):
                _feed(h, planner.last_plans)
                _feed(h, planner.last_lattice.positions)
        mission.advance()
    result = mission.result()
    for key in TRACE_KEYS:
        _feed(h, getattr(result.trace, key))
    for f in fields(result):
        if f.name not in ("trace", "config"):
            _feed(h, getattr(result, f.name))
    return h.hexdigest()


def platform_fingerprint() -> str:
    """numpy's version, the machine and the CPU features numpy dispatches on."""
    from numpy._core._multiarray_umath import __cpu_features__

    features = ",".join(sorted(k for k, v in __cpu_features__.items() if v))
    return hashlib.sha256(f"{np.__version__}|{platform.machine()}|{features}".encode()).hexdigest()[:16]


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_mission_gives_the_locked_numbers(name):
    if platform_fingerprint() != PLATFORM:
        pytest.skip(f"digests set on platform {PLATFORM}; this is {platform_fingerprint()} (re-print them here to lock)")
    assert mission_digest(name, greedy_pair()) == DIGESTS[name]


if __name__ == "__main__":
    print(f'PLATFORM = "{platform_fingerprint()}"')
    pair = greedy_pair()
    for case in CASES:
        print(f'    "{case}": "{mission_digest(case, pair)}",', file=sys.stdout, flush=True)
