"""The missions the golden file locks, how one is recorded, and how a recording is compared.

A case is a short mission run with the tests' greedy double (so retraining the shipped
policies does not move the lock). Its recording is a flat dict of numpy arrays: the trace
(at every decision and the last sample) and every field of the result (visits split into their time, target and robot
columns; dicts flattened to ``name.key``; ``None`` as NaN), plus the order in which the
targets were neutralised. :func:`differences` compares two recordings: floats within
:data:`RTOL` / :data:`ATOL` (headings on the circle), everything else exactly.

``python scripts/update_golden.py`` rewrites :data:`GOLDEN` from the code as it is.
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import MissionConfig, MissionResult, run_mission
from cadqn_sb3.runtime.trace import TRACE_KEYS
from doubles import greedy_pair

#: The golden file, beside this module.
GOLDEN = Path(__file__).resolve().parent / "golden" / "missions.npz"
#: Float tolerances: wide enough for last-bit differences between numpy builds, libm and
#: CPUs (which a mission carries forward step by step), far below any change of behaviour.
RTOL = 1e-6
ATOL = 1e-6
#: The trace is kept every this many control steps (each 0.5 s decision at dt = 0.1 s)
#: and at its last sample: a change of behaviour carries on from where it starts.
TRACE_EVERY = 5
#: The trace's fields with one row per sample.
_PER_SAMPLE = ("t", "robots", "headings", "alive", "hale", "need")
#: Where the golden file keeps the case definitions it was made from.
CASES_KEY = "cases.json"

#: Every case: 8 targets in the default 90 x 90 m area, at most 40 s.
_SHORT = {"n_targets": 8, "time_limit": 40.0}
#: Case name -> (planner, mission options, seed): the safety layer on and off, the
#: coalition baseline, a robot failing with noisy, unreliable sensing; 3 and 6 robots.
CASES: dict[str, tuple[str, dict, int]] = {
    "cadqn-3-safety-off": ("cadqn", {**_SHORT, "n_robots": 3, "safety": False}, 1),
    "cadqn-6-safety-on": ("cadqn", {**_SHORT, "n_robots": 6, "safety": True}, 2),
    "cadqn-6-safety-off": ("cadqn", {**_SHORT, "n_robots": 6, "safety": False}, 2),
    "cadqn-6-faults": ("cadqn", {**_SHORT, "n_robots": 6, "noise": 3.0, "miss_prob": 0.3, "fail": ((2, 5.0),)}, 3),
    "coalition-6": ("coalition", {**_SHORT, "n_robots": 6}, 4),
}


def run_case(name: str) -> MissionResult:
    """Run case ``name`` to its end."""
    planner, options, seed = CASES[name]
    return run_mission(MissionConfig(planner=planner, **options), make_planner(planner, greedy_pair()), seed)


def record(result: MissionResult) -> dict[str, np.ndarray]:
    """Everything ``result`` holds but its config, as flat named arrays."""
    trace = result.trace
    kept = np.unique(np.r_[0 : trace.n_samples : TRACE_EVERY, trace.n_samples - 1])
    out = {f"trace.{key}": np.asarray(getattr(trace, key)) for key in TRACE_KEYS}
    out.update({f"trace.{key}": getattr(trace, key)[kept] for key in _PER_SAMPLE})
    for f in fields(result):
        if f.name not in ("trace", "config", "visits"):
            _flatten(f.name, getattr(result, f.name), out)
    visits = result.visits
    out["visits.time"] = np.array([t for t, _, _ in visits], dtype=np.float64)
    out["visits.target"] = np.array([j for _, j, _ in visits], dtype=np.int64)
    out["visits.robot"] = np.array([i for _, _, i in visits], dtype=np.int64)
    done = np.isfinite(result.neutralised_at)
    out["neutralisation_order"] = np.flatnonzero(done)[np.argsort(result.neutralised_at[done], kind="stable")]
    return out


def _flatten(name: str, value, out: dict[str, np.ndarray]) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _flatten(f"{name}.{key}", item, out)
    elif value is None:
        out[name] = np.array(np.nan)
    else:
        out[name] = np.asarray(value)


def cases_json() -> str:
    """The case definitions as the golden file stores them."""
    return json.dumps(CASES, sort_keys=True)


def differences(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> list[str]:
    """One line per array of ``got`` that is missing from, extra to, or differs from
    ``want`` (empty: the same mission)."""
    lines = [f"{key}: not recorded any more" for key in sorted(want.keys() - got.keys())]
    lines += [f"{key}: new" for key in sorted(got.keys() - want.keys())]
    for key in sorted(want.keys() & got.keys()):
        a, b = got[key], want[key]
        if a.shape != b.shape:
            lines.append(f"{key}: shape {a.shape}, golden {b.shape}")
        elif a.dtype.kind != b.dtype.kind:
            lines.append(f"{key}: dtype {a.dtype}, golden {b.dtype}")
        elif b.dtype.kind == "f":
            gap = np.abs((a - b + np.pi) % (2 * np.pi) - np.pi) if key.endswith("headings") else np.abs(a - b)
            bad = ~((gap <= ATOL + RTOL * np.abs(b)) | (np.isnan(a) & np.isnan(b)))
            if bad.any():
                lines.append(
                    f"{key}: {bad.sum()} of {bad.size} values off, the first at {_where(bad)}, max |diff| {np.nanmax(gap):.3g}"
                )
        elif not np.array_equal(a, b):
            bad = a != b
            lines.append(f"{key}: {bad.sum()} of {bad.size} values differ, the first at {_where(bad)}")
    return lines


def _where(bad: np.ndarray) -> tuple[int, ...] | str:
    return tuple(int(i) for i in np.argwhere(bad)[0]) if bad.ndim else "the value"


def load_golden(path: Path = GOLDEN) -> tuple[str, dict[str, dict[str, np.ndarray]]]:
    """``(case definitions, case name -> recording)`` read from ``path`` (no pickle)."""
    with np.load(path, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    cases = str(arrays.pop(CASES_KEY))
    recordings: dict[str, dict[str, np.ndarray]] = {}
    for key, value in arrays.items():
        case, _, name = key.partition("/")
        recordings.setdefault(case, {})[name] = value
    return cases, recordings


def save_golden(recordings: dict[str, dict[str, np.ndarray]], path: Path = GOLDEN) -> None:
    """Write ``recordings`` (case name -> recording) and :func:`cases_json` to ``path``."""
    arrays = {f"{case}/{name}": value for case, recording in recordings.items() for name, value in recording.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **{CASES_KEY: np.array(cases_json())}, **arrays)
