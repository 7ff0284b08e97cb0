"""Policy improvement on the true return: best response per network input, scored exactly.

A greedy policy on the conflict game is, per distinct network input, one preference order
over the actions (its masked argmax at every corner where the input occurs). Starting
from a policy (e.g. a DQN's greedy one), :class:`BestResponseSearch` visits the inputs in
a seeded random order and gives each the order whose *exact* expected return — every
robot playing the policy on every instance, via :class:`~cadqn_sb3.training.exact_play.ExactGames`
— is highest, keeping the others fixed; a sweep repeats until no input changes.
Unlike a TD target, which averages ``Q(o, a)`` over the corners an aliased input stands
for, this scores the one choice the input must make at all of them together.
"""

from collections.abc import Callable

import numpy as np

from cadqn_sb3.envs.conflict_game import COLLISION_REWARD
from cadqn_sb3.training.exact_play import ExactGames, behaviours, episode_returns, walk

Progress = Callable[[int], None]


class BestResponseSearch:
    """Coordinate ascent over the inputs' preference orders on the exact mean return.

    :param games: the enumerated game.
    :param actions: ``(D,)`` the starting policy, one action per decision.
    :param collision_reward: the reward a collision is scored with (the game's −1; a
        harsher value trades solved games for collision-free ones).

    The objective is the mean over robot counts of the expected return.
    """

    def __init__(self, games: ExactGames, actions: np.ndarray, collision_reward: float = COLLISION_REWARD):
        self.games = games
        self.actions = np.array(actions, dtype=np.int64)
        self.collision_reward = collision_reward
        self.options = behaviours(games)
        self.counts = tuple(games.tables)
        self.sweeps = 0
        # per count: the states where each input occurs (static), as a CSR over inputs
        self._input_states = {
            n: _csr(games.decision_input[t.decision].reshape(len(t.decision), -1), len(games.inputs))
            for n, t in games.tables.items()
        }
        n_starts = {n: len(t.starts) for n, t in games.tables.items()}
        self._returns = {n: np.zeros(p) for n, p in n_starts.items()}
        self._visited = {n: np.full((p, games.max_steps), -1) for n, p in n_starts.items()}
        # per count: which starts pass each state, as of the last re-index, and the starts
        # re-played since (their entries there may be stale; a superset is harmless)
        self._visits: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._dirty = {n: np.zeros(p, dtype=bool) for n, p in n_starts.items()}
        # per count: every state's successor under the current policy
        self._next = {n: t.successor(np.arange(len(t.decision)), self.actions[t.decision]) for n, t in games.tables.items()}
        self._slot = {n: np.full(len(t.decision), -1) for n, t in games.tables.items()}
        for n in self.counts:
            self._replay(n, np.arange(n_starts[n]))

    def objective(self) -> float:
        """Mean over robot counts of the expected (collision-reward-scored) return."""
        return float(np.mean([self.games.tables[n].weight @ self._returns[n] for n in self.counts]))

    def _replay(self, n: int, starts: np.ndarray) -> None:
        """Re-play ``starts`` of count ``n`` under the current policy (re-indexing the visits
        once an eighth of the starts is stale)."""
        nxt = self._next[n]
        first = self.games.tables[n].starts[starts]
        visited, outcome, steps = walk(first, lambda states, _: nxt[states], self.games.max_steps)
        self._returns[n][starts] = episode_returns(outcome, steps, self.collision_reward)
        self._visited[n][starts] = visited
        self._dirty[n][starts] = True
        if n not in self._visits or self._dirty[n].sum() * 8 > len(self._dirty[n]):
            table = self._visited[n]
            rows = np.broadcast_to(np.arange(len(table))[:, None], table.shape)
            self._visits[n] = _csr_pairs(table.ravel(), rows.ravel(), len(self.games.tables[n].decision))
            self._dirty[n][:] = False

    def _where(self, n: int, u: int) -> np.ndarray:
        """The states of count ``n`` where input ``u`` occurs."""
        ptr, states = self._input_states[n]
        return states[ptr[u] : ptr[u + 1]]

    def _affected(self, n: int, where: np.ndarray) -> np.ndarray:
        """Starts of count ``n`` whose game may pass one of the states ``where`` (all that
        do, and perhaps a few re-played ones that no longer do)."""
        if not len(where):
            return where
        vptr, starts = self._visits[n]
        dirty = np.flatnonzero(self._dirty[n])
        hit = np.zeros(len(self.games.tables[n].decision) + 1, dtype=bool)  # the last slot: -1, not a state
        hit[where] = True
        now = dirty[hit[self._visited[n][dirty]].any(axis=1)]
        return np.unique(np.concatenate([starts[_ranges(vptr, where)], now]))

    def improve(self, u: int) -> bool:
        """Give input ``u`` its best preference order; whether the policy changed."""
        decisions, choices = self.options[u]
        if len(choices) < 2:
            return False
        candidates = np.repeat(self.actions[None], len(choices), axis=0)
        candidates[:, decisions] = choices
        gain = np.zeros(len(choices))
        played = {}  # count -> (states where u occurs, their successors per choice, starts)
        for n in self.counts:
            where = self._where(n, u)
            starts = self._affected(n, where)
            if not len(starts):
                continue
            table = self.games.tables[n]
            joint = candidates[:, table.decision[where]].reshape(-1, n)
            succ = table.successor(np.tile(where, len(choices)), joint).reshape(len(choices), len(where))
            played[n] = (where, succ, starts)
            returns = self._play_choices(n, where, succ, starts)
            gain += (returns - self._returns[n][starts]) @ table.weight[starts] / len(self.counts)
        best = int(np.argmax(gain)) if played else 0
        if not played or gain[best] <= 1e-12:
            return False
        self.actions[decisions] = choices[best]
        for n, (where, succ, starts) in played.items():
            self._next[n][where] = succ[best]
            self._replay(n, starts)
        return True

    def _play_choices(self, n: int, where: np.ndarray, succ: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """``(B, len(starts))``: the returns of ``starts`` when the states ``where`` lead to
        ``succ[b]`` instead, for every choice ``b``, and every other state as now."""
        slot, nxt = self._slot[n], self._next[n]
        slot[where] = np.arange(len(where))
        choice = np.repeat(np.arange(len(succ)), len(starts))

        def step(states: np.ndarray, rows: np.ndarray) -> np.ndarray:
            out, k = nxt[states], slot[states]
            hit = k >= 0
            out[hit] = succ[choice[rows[hit]], k[hit]]
            return out

        first = np.tile(self.games.tables[n].starts[starts], len(succ))
        _, outcome, steps = walk(first, step, self.games.max_steps)
        slot[where] = -1
        return episode_returns(outcome, steps, self.collision_reward).reshape(len(succ), len(starts))

    def sweep(self, rng: np.random.Generator, progress: Progress | None = None) -> int:
        """Improve every input once, in a random order from ``rng``; how many changed."""
        self.sweeps += 1
        changed = 0
        for u in rng.permutation(len(self.options)):
            changed += self.improve(int(u))
            if progress is not None:
                progress(1)
        return changed


def _csr(values: np.ndarray, n_keys: int) -> tuple[np.ndarray, np.ndarray]:
    """For ``values`` ``(S, k)`` of keys: per key, the rows it occurs in (CSR, rows unique)."""
    rows = np.broadcast_to(np.arange(len(values))[:, None], values.shape).ravel()
    keys = values.ravel()
    pairs = np.unique(np.stack([keys, rows], axis=1), axis=0)
    return _csr_pairs(pairs[:, 0], pairs[:, 1], n_keys)


def _csr_pairs(keys: np.ndarray, items: np.ndarray, n_keys: int) -> tuple[np.ndarray, np.ndarray]:
    """``(ptr, items sorted by key)`` for the pairs with ``keys >= 0``."""
    keep = keys >= 0
    keys, items = keys[keep], items[keep]
    order = np.argsort(keys, kind="stable")
    ptr = np.zeros(n_keys + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=n_keys), out=ptr[1:])
    return ptr, items[order]


def _ranges(ptr: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Positions ``ptr[k] .. ptr[k+1]-1`` of every key in ``keys``, concatenated."""
    lo, hi = ptr[keys], ptr[keys + 1]
    lengths = hi - lo
    total = int(lengths.sum())
    if not total:
        return np.zeros(0, dtype=np.int64)
    offsets = np.repeat(lo - np.cumsum(lengths) + lengths, lengths)
    return offsets + np.arange(total)
