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
}

#: The platform the digests were set on (:func:`platform_fingerprint`).
PLATFORM = "e7c35e4313eda9af"
#: The digests the code gave when the lock was set (greedy double policies).
DIGESTS = {
    "3-safety-off": "7578dc78169195623c89e59f82701a3f211c90d5ad2193175ea84f338a742d86",
    "6-safety-on": "7f91a054a44b112fe674d620439e3ee973df38862459cb95a32d45c92df41dc9",
    "15-safety-off": "494796246246c52940ccd5b11108495a16eb33c06bdb912762f9fb5155ddfd86",
    "10-faults": "f10c60e70849329cb313963e7a27f956454b7cfcc063e3c41dad23a7519dfb0e",
    "6-right-of-way-all": "e46ecdf0bbb6bdb22f1a84e0c57c3e0c0d091e971dd96c9f6f255e160ada1ddc",
    "6-right-of-way-mutual": "a221123257e7ef396ff4d7c90a3d235ccf862db8f9e0f37f7b09201c474b5164",
    "6-coalition": "4a19bcbc4659d7d371327e799764c7f76604633517c46857da276916eb48ce7c",
    "6-spread": "11ef8fd0ced416046d5c2ed21317fa351a7fc6e1024e2bf3b55a54228029ac1c",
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
