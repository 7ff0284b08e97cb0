"""Stand-ins the tests share: a greedy policy in place of the exported DQN policies (not a
shipped default), the command line that runs ``cadqn study`` with it in a fresh process, and a
look into a study's store.

The study doubles are top-level functions so that spawned study workers can unpickle them.
"""

import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np

from cadqn_sb3.core import CLOCKWISE, CONFLICT_STATE_SIZE, FREE_STATE_SIZE, MOVES, Action
from cadqn_sb3.runtime import PolicyPair


class GreedyPolicy:
    """A masked argmax over a fixed preference, as a trained policy's Q-values rank moves:
    a move toward the target along x, then along y, then a sidestep (a move across the
    target direction, to go around), then STAY, then a move away. Never a masked move, and
    in the conflict game never into a node the state shows a robot on.

    Both games put ``[sign(xT - x), sign(yT - y)]`` first in the state (the conflict
    state starts with the robot's own node); on the 2x2 board the mask tells the corner."""

    obs_mode = "paper"

    def __init__(self, game: str):
        self.game = game
        self.state_size = CONFLICT_STATE_SIZE if game == "conflict" else FREE_STATE_SIZE

    def act(self, states: np.ndarray, masks: np.ndarray) -> np.ndarray:
        masks = masks & ~self._occupied(states, masks) if self.game == "conflict" else masks
        toward = np.einsum("ad,kd->ka", MOVES[:4].astype(float), states[:, :2])  # (k, 4) > 0: progress
        score = np.zeros((len(states), 5))
        score[:, :4] = np.where(toward > 0, 3.0, np.where(toward == 0, 1.0, -1.0))
        score[:, [Action.LEFT, Action.RIGHT]] += 0.5  # x before y
        sidestep = (toward == 0) & (np.abs(states[:, :2]).sum(axis=1, keepdims=True) > 0)
        score[:, :4] = np.where(toward == 0, np.where(sidestep, 1.0, -2.0), score[:, :4])
        score[:, Action.STAY] = 0.0
        return np.where(masks, score, -np.inf).argmax(axis=1)

    @staticmethod
    def _occupied(states: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """``(k, 5)`` moves into a board node whose slot in the state is non-empty (the
        corner read from the mask; a mission's mask may also forbid on-board moves, and
        then any corner whose on-board moves include the allowed ones)."""
        out = np.zeros(masks.shape, dtype=bool)
        for row, (state, mask) in enumerate(zip(states, masks, strict=True)):
            on_board = [
                [0 <= xy[0] + MOVES[a, 0] <= 1 and 0 <= xy[1] + MOVES[a, 1] <= 1 for a in range(4)] for xy in CLOCKWISE
            ]
            exact = [c for c in range(4) if list(mask[:4]) == on_board[c]]
            within = [c for c in range(4) if all(on_board[c][a] or not mask[a] for a in range(4))]
            corner = (exact or within)[0]
            for a in np.flatnonzero(mask[:4]):
                dest = CLOCKWISE[corner] + MOVES[a]
                slot = (int(np.flatnonzero((CLOCKWISE == dest).all(axis=1))[0]) - corner) % 4
                out[row, a] = bool(np.any(state[3 * slot : 3 * slot + 3]))
        return out


def greedy_pair() -> PolicyPair:
    """The double for both games."""
    return PolicyPair(GreedyPolicy("conflict"), GreedyPolicy("conflict_free"))


TESTS = Path(__file__).resolve().parent
WITH_DOUBLE = """
import sys
sys.path.insert(0, {tests!r})
import doubles
import cadqn_sb3.cli.study as study_cli
study_cli.mission_policies = doubles.double_pair
study_cli.conflict_policies = doubles.double_conflict
from cadqn_sb3 import cli
sys.exit(cli.main(sys.argv[1:]))
"""


def double_pair(conflict: str, free: str) -> PolicyPair:
    """The greedy double in place of ``load_policy_pair(conflict, free)``."""
    return greedy_pair()


def double_conflict(specs: tuple[str, ...]) -> dict[str, GreedyPolicy]:
    """The greedy conflict double under every requested name."""
    return {spec: GreedyPolicy("conflict") for spec in specs}


def study_command(*args: str, double: bool = True) -> list[str]:
    """The argv of ``cadqn study ARGS`` in a fresh interpreter (with the doubles, or real)."""
    if double:
        return [sys.executable, "-c", WITH_DOUBLE.format(tests=str(TESTS)), "study", *args]
    return [sys.executable, "-m", "cadqn_sb3.cli", "study", *args]


def cadqn_study(*args: str, double: bool = True, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``cadqn study ARGS`` to the end."""
    return subprocess.run(study_command(*args, double=double), capture_output=True, text=True, timeout=timeout)


def stored_rows(folder: Path, study: str = "time_vs_robots") -> int:
    """Rows in the store of ``study`` in ``folder``, read-only (0 while there is none)."""
    try:
        with sqlite3.connect(f"file:{folder / (study + '.db')}?mode=ro", uri=True, timeout=5) as db:
            return db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet, or its tables not yet
        return 0
