"""Regression lock on whole missions: every number a mission produces -- its trace, its
result, and (CA-DQN) every robot's plan at every decision -- hashed and compared with
the digest the code gave when the lock was set. A change that moves any of them, by a
bit, fails here; a speed-up must not.

Re-print the digests (only after a change that is *meant* to change results)::

    PYTHONPATH=. python tests/test_runtime_same_traces.py
"""

import hashlib
import sys
from dataclasses import fields

import numpy as np
import pytest

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import MissionConfig
from cadqn_sb3.runtime.mission import Mission
from cadqn_sb3.runtime.policies import load_policy_pair
from cadqn_sb3.runtime.trace import TRACE_KEYS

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
}

#: The digests the code gave when the lock was set.
DIGESTS = {
    "3-safety-off": "6c9a426083c013c1611aa96259961fec5981ab7000f9d953ba437497bc41d453",
    "6-safety-on": "1f960df4e82e2d42f9fbf131df94e432d733633b65ee15a45d6d03b80dcdd488",
    "15-safety-off": "9ce95626a0ce6b98222869be9eeaec3ba10eb1938458bd6bea6d8e250a694a0e",
    "10-faults": "223cf69108ef416e089f3cd34179116a0a14732a1348140b4a584549283fb8d7",
    "6-right-of-way-all": "8a80e4784d8fed39d2c09d2b3dd1bd23d514f7d7fc1173860339dbb244e1e097",
    "6-right-of-way-mutual": "4cae34497e5fc58bd3177b9b1abf95570b67808009f1de1f3e6ad052ef203502",
    "6-coalition": "107935612403b34ec456b0e24cd971d98c64d0df24045eca18c5601bd762a061",
    "6-spread": "742350fbaf7e362e67875054dda155dc06bcadbda4f898d28f736dddddce0e0c",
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


@pytest.fixture(scope="module")
def policies():
    return load_policy_pair()


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_mission_gives_the_locked_numbers(name, policies):
    assert mission_digest(name, policies) == DIGESTS[name]


if __name__ == "__main__":
    pair = load_policy_pair()
    for case in CASES:
        print(f'    "{case}": "{mission_digest(case, pair)}",', file=sys.stdout, flush=True)
