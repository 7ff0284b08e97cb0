"""The per-robot CA-DQN decision stack, run for every robot at once on the decision clock.

For each operational robot, from its own sensing and memory only:

1. **grid**: the lattice centred on the HALE (the same for all robots, built once a
   tick); the robot takes its nearest node, then its sensed neighbours and the sensed
   targets inside the swarm box deform the grid onto themselves
   (:mod:`~cadqn_sb3.runtime.context_grid`);
2. **allocation**: eq. 5-6 over itself, the neighbours it does not presume failed and the
   live targets inside the swarm box (a target beyond the box is left to the search,
   which brings the swarm to it -- the paper's robot "chooses not to approach" such a
   target), excluding what it knows was already visited by whom;
3. **goal node**: the node of its target, or the search rule's node
   (:mod:`~cadqn_sb3.runtime.search`);
4. **Scenario-Identifier** (Algorithm 1) -> conflict (the 12-number state on the 2x2
   board, mask = moves on the board) or conflict-free (the 2-number state, mask = grid
   moves avoiding masked nodes, neighbours' nodes and nodes not generated);
5. **policies**: all conflict states in one ``act`` call, all conflict-free states in
   another;
6. **waypoint**: the chosen node's world position on the robot's deformed grid.

What a robot believes about a neighbour's goal (the conflict state needs it): the target
its own allocation gave that neighbour, else a step in its own search direction (the
swarm searches together), not clipped to the grid.
"""

from dataclasses import dataclass

import numpy as np

from cadqn_sb3.core import MOVES, N_ACTIONS, conflict_free_state, conflict_state, move_mask
from cadqn_sb3.runtime.allocation import allocate
from cadqn_sb3.runtime.context_grid import Lattice, assign_nodes, build_lattice, deformed_positions
from cadqn_sb3.runtime.policies import PolicyPair
from cadqn_sb3.runtime.scenario import identify
from cadqn_sb3.runtime.search import Sweep, spread_node, step_toward
from cadqn_sb3.runtime.sensors import StillnessTracker, TargetReadings, pairwise_distances
from cadqn_sb3.runtime.world import Visit

#: How long a robot steers toward a remembered target outside the swarm box before it
#: gives up, and how long it then follows the sweep before it pursues again, s.
PURSUIT_TIME = 20.0
DEFER_TIME = 30.0
#: How long a robot leaves a target to a neighbour that does not take it, and how long
#: (plus its id, in s) it tries a target of its own before it leaves it alone, s.
YIELD_TIME = 5.0
GIVE_UP_TIME = 10.0
#: Allowance for target position noise when judging that a robot is at a target, m.
NOISE_ALLOWANCE = 0.5


@dataclass(frozen=True)
class GridSettings:
    """Geometry of the decision stack (m): grid ``size`` and ``spacing``, the swarm box
    half-side ``swarm_radius``, the ``area`` (W, H), the ``search`` rule and the search
    ``drift`` (how far the swarm advances in one decision period while searching, m)."""

    size: int
    spacing: float
    swarm_radius: float
    area: tuple[float, float]
    search: str
    drift: float
    pursuit_range: float


@dataclass
class RobotMemory:
    """What each robot remembers (arrays over robots ``N`` and targets ``M``).

    ``known``/``position``/``need``: the targets it has sensed, where and how much need
    it last read; ``visited``: targets it visited itself; ``seen_visit[k, j, m]``: robot
    ``k`` inferred that robot ``m`` has visited target ``j`` or will not (see
    :meth:`DecisionStack.remember`); ``gave_up_until``: until when it leaves a target it
    could not reach alone; ``waiting[k]``: since when each (target, robot) pair has stood
    in ``k``'s allocation; ``pursuing``/``pursue_start``: the target outside
    the box it is steering the swarm to, since when; ``deferred_until``: when it will
    pursue targets again after giving up a pursuit (s).
    """

    known: np.ndarray
    position: np.ndarray
    need: np.ndarray
    visited: np.ndarray
    seen_visit: np.ndarray
    gave_up_until: np.ndarray
    waiting: list[dict[tuple[int, int], float]]
    pursuing: np.ndarray
    pursue_start: np.ndarray
    deferred_until: np.ndarray

    @classmethod
    def empty(cls, n: int, m: int) -> "RobotMemory":
        return cls(
            np.zeros((n, m), bool),
            np.zeros((n, m, 2)),
            np.zeros((n, m), np.int64),
            np.zeros((n, m), bool),
            np.zeros((n, m, n), bool),
            np.zeros((n, m)),
            [{} for _ in range(n)],
            np.full(n, -1),
            np.zeros(n),
            np.zeros(n),
        )


@dataclass
class _Plan:
    conflict: bool
    state: np.ndarray
    mask: np.ndarray
    candidates: np.ndarray  # (5, 2) waypoint of each action


class DecisionStack:
    """Decides the next waypoint of every robot (see module doc); keeps each robot's
    private memory between decisions.

    :param kinds: ``(M,)`` resource type of each target (read by the sensor).
    :param capacity: ``(N, n_types)`` each robot's resources (its own; it knows them).
    """

    def __init__(
        self,
        settings: GridSettings,
        policies: PolicyPair,
        kinds: np.ndarray,
        capacity: np.ndarray,
        sweep: Sweep,
        stillness: StillnessTracker,
    ):
        self.settings = settings
        self.policies = policies
        self.kinds = kinds
        self.capacity = capacity
        self.sweep = sweep  # every robot's sweep memory is the same (they sense one HALE): kept once
        self.stillness = stillness
        n, m = capacity.shape[0], len(kinds)
        self.memory = RobotMemory.empty(n, m)
        self.conflict_decisions = 0
        self.decisions = 0

    # -- memory ----------------------------------------------------------------------

    def remember(
        self, time: float, robots: np.ndarray, near: np.ndarray, readings: TargetReadings, need: np.ndarray, active: np.ndarray, capture_radius: float
    ) -> None:
        """Update every active robot's memory with this tick's readings (``need`` is what
        the sensor reads of a target it sees).

        Who visited what, inferred from sensing alone: a neighbour seen within
        ``capture_radius`` (plus the sensor noise allowance) of a live target has visited
        it -- the world counts a visit the moment an eligible robot gets that close, so
        it either just did or cannot; and when a target's need drops, the sensed robot
        nearest it is the visitor.
        """
        mem = self.memory
        seen = readings.seen & active[:, None]
        dropped = seen & mem.known & (need[None, :] < mem.need) & ~mem.visited
        for k, j in zip(*np.nonzero(dropped)):
            watchers = np.flatnonzero(near[k])
            if watchers.size:
                d = np.hypot(*(robots[watchers] - readings.position[k, j]).T)
                mem.seen_visit[k, j, watchers[np.argmin(d)]] = True
        live_seen = seen & (need[None, :] > 0)
        ks, js = np.nonzero(live_seen)
        if ks.size:
            gap = np.hypot(*(readings.position[ks, js][:, None, :] - robots[None, :, :]).transpose(2, 0, 1))
            at = (gap <= capture_radius + NOISE_ALLOWANCE) & near[ks]
            hit, m = np.nonzero(at)
            mem.seen_visit[ks[hit], js[hit], m] = True
        mem.known |= seen
        mem.position[seen] = readings.position[seen]
        mem.need[seen] = np.broadcast_to(need, seen.shape)[seen]
        self.stillness.update(time, robots, near)

    def record_visits(self, visits: list[Visit]) -> None:
        """A robot knows its own visits."""
        for v in visits:
            self.memory.visited[v.robot, v.target] = True

    # -- deciding --------------------------------------------------------------------

    def decide(self, time: float, hale: np.ndarray, robots: np.ndarray, active: np.ndarray, near: np.ndarray, readings: TargetReadings) -> np.ndarray:
        """``(N, 2)`` next waypoints (inactive robots keep their position)."""
        s = self.settings
        lattice = build_lattice(hale, s.size, s.spacing, s.swarm_radius, s.area)
        missing = {(int(x), int(y)) for y, x in zip(*np.nonzero(lattice.index < 0))}
        failed = self.stillness.presumed_failed(time)
        inside = np.all(np.abs(readings.position - hale) <= s.swarm_radius, axis=2)
        in_box = inside & readings.seen & (self.memory.need > 0)
        goals = self._search_goals(time, hale, active, in_box)
        waypoints = robots.copy()
        own_nodes = np.argmin(pairwise_distances(robots, lattice.positions), axis=1)  # each robot's nearest node
        plans = {}
        for k in np.flatnonzero(active):
            plans[k] = self._plan(time, k, int(own_nodes[k]), lattice, missing, robots, near[k], near[k] & ~failed[k], np.flatnonzero(in_box[k]), readings.position[k], goals[k])
        for conflict, policy in ((True, self.policies.conflict), (False, self.policies.conflict_free)):
            ks = [k for k, p in plans.items() if p.conflict == conflict]
            if not ks:
                continue
            states = np.stack([plans[k].state for k in ks]).astype(np.float32)
            masks = np.stack([plans[k].mask for k in ks])
            actions = np.asarray(policy.act(states, masks), dtype=np.int64)
            for k, a in zip(ks, actions):
                if not plans[k].mask[a]:
                    raise ValueError(f"the {'conflict' if conflict else 'conflict-free'} policy chose a masked action {a}")
                waypoints[k] = plans[k].candidates[a]
            if conflict:
                self.conflict_decisions += len(ks)
        self.decisions += len(plans)
        return waypoints

    def _yield(self, k: int, choice: dict[int, int], time: float) -> None:
        """Robot ``k`` leaves a target to a neighbour its allocation chose; if that
        neighbour has not taken it within ``YIELD_TIME``, ``k`` presumes it will not (it
        may have visited it unseen) and stops counting on it. A target ``k`` has given
        itself for ``GIVE_UP_TIME + k`` s without reaching it, it leaves alone for
        ``DEFER_TIME``: two robots whose noisy estimates each make themselves the nearer
        can hold each other off a target (the safety guard), and a failed robot standing
        on a target makes it unreachable; staggering the patience by id breaks the tie."""
        mem = self.memory
        started = mem.waiting[k]
        now = {}
        for r, j in choice.items():
            now[(j, r)] = started.get((j, r), time)
            if r != k and time - now[(j, r)] >= YIELD_TIME:
                mem.seen_visit[k, j, r] = True
            elif r == k and time - now[(j, r)] >= GIVE_UP_TIME + k:
                mem.gave_up_until[k, j] = time + DEFER_TIME
        mem.waiting[k] = now

    def _search_goals(self, time: float, hale: np.ndarray, active: np.ndarray, in_box: np.ndarray) -> np.ndarray:
        """``(N, 2)`` search goal of each robot: the remembered live target outside the
        swarm box nearest the HALE (if within the pursuit range of it; further ones are
        left to the sweep), else the sweep goal. A target the robot visited
        itself counts too: the swarm must bring it in for a teammate. A pursuit that has
        not brought the target into the box within ``PURSUIT_TIME`` makes the robot follow
        the sweep for ``DEFER_TIME``: teammates that never sensed the target follow the
        sweep, robots pursuing different targets pull apart, and such a tug of war holds
        the swarm still; the sweep comes back to the target."""
        mem = self.memory
        goals = np.repeat(self.sweep.goal(hale, time)[None, :], len(active), axis=0)
        overdue = (mem.pursuing >= 0) & (time - mem.pursue_start >= PURSUIT_TIME)
        mem.deferred_until[overdue] = time + DEFER_TIME
        near_hale = np.hypot(*(mem.position - hale).transpose(2, 0, 1)) <= self.settings.pursuit_range
        pending = mem.known & (mem.need > 0) & ~in_box & near_hale & (mem.deferred_until <= time)[:, None] & active[:, None]
        chosen = np.full(len(active), -1)
        for k in np.flatnonzero(pending.any(axis=1)):
            js = np.flatnonzero(pending[k])
            chosen[k] = js[np.argmin(np.hypot(*(mem.position[k, js] - hale).T))]
            goals[k] = mem.position[k, chosen[k]]
        fresh = chosen != mem.pursuing
        mem.pursue_start[fresh] = time
        mem.pursuing = chosen
        return goals

    def _plan(
        self,
        time: float,
        k: int,
        own_node: int,
        lattice: Lattice,
        missing: set[tuple[int, int]],
        robots: np.ndarray,
        near: np.ndarray,
        partners: np.ndarray,
        targets: np.ndarray,
        target_xy: np.ndarray,
        goal_xy: np.ndarray,
    ) -> _Plan:
        """One robot's grid, allocation, goal node, SI verdict, state and mask."""
        s, mem, cell = self.settings, self.memory, lattice.cells
        own_pos = robots[k]
        taken = np.zeros(len(cell), dtype=bool)
        taken[own_node] = True
        neigh = np.flatnonzero(near)
        objects = np.concatenate([robots[neigh], target_xy[targets]])
        node_of = assign_nodes(lattice, objects, np.concatenate([neigh, len(robots) + targets]), taken)
        positions = deformed_positions(lattice, objects, node_of)
        xy = lambda g: (int(cell[g, 0]), int(cell[g, 1]))  # noqa: E731
        own = xy(own_node)
        placed = node_of[: len(neigh)] >= 0
        nb_ids = neigh[placed].tolist()
        nb_cells = [xy(g) for g in node_of[: len(neigh)][placed]]
        target_node = dict(zip(targets.tolist(), node_of[len(neigh):].tolist()))

        # allocation over itself, the neighbours it does not presume failed, the targets in the box
        choice: dict[int, int] = {}
        if targets.size:
            team = np.concatenate([[k], np.flatnonzero(partners)])
            cost = np.hypot(*(robots[team][:, None, :] - target_xy[targets][None, :, :]).transpose(2, 0, 1))
            forbidden = mem.seen_visit[k][np.ix_(targets, team)].T
            forbidden[0] = mem.visited[k, targets] | (self.capacity[k, self.kinds[targets]] <= 0) | (mem.gave_up_until[k, targets] > time)
            assigned = allocate(cost, mem.need[k, targets], forbidden)
            choice = {int(r): int(targets[a]) for r, a in zip(team, assigned) if a >= 0}
            self._yield(k, choice, time)

        def node_for_target(j: int) -> tuple[int, int]:
            g = target_node[j]
            return xy(g if g >= 0 else int(np.argmin(np.hypot(*(lattice.positions - target_xy[j]).T))))

        def goal_of(r: int, r_cell: tuple[int, int]) -> tuple[int, int]:
            if r in choice:
                return node_for_target(choice[r])
            if s.search == "spread" and r == k:
                return spread_node(cell, np.array(nb_cells).reshape(-1, 2), r_cell)
            # a neighbour's search step is left unclipped, so one holding the front edge
            # still reads as a robot in the conflict state, not as an empty node
            return step_toward(r_cell, lattice.centre, goal_xy, s.size if r == k else None)

        goal = goal_of(k, own)
        others = [xy(target_node[j]) for j in targets.tolist() if j != choice.get(k) and target_node[j] >= 0]
        verdict = identify(own, goal, others, nb_cells, lambda node: lattice.node(*node) >= 0)

        if verdict.conflict:
            ox, oy = verdict.origin
            board = [(r, c) for r, c in zip(nb_ids, nb_cells) if ox <= c[0] <= ox + 1 and oy <= c[1] <= oy + 1]
            pos = np.array([own] + [c for _, c in board])
            tgt = np.array([goal] + [goal_of(r, c) for r, c in board])
            state = conflict_state(0, pos, tgt, (ox, oy))
            mask = move_mask((own[0] - ox, own[1] - oy), 2, 2)
        else:
            state = conflict_free_state(own, goal)
            mask = move_mask(own, s.size, s.size, verdict.blocked | set(nb_cells) | missing)
        candidates = np.repeat(own_pos[None, :], N_ACTIONS, axis=0)
        for a in np.flatnonzero(mask):
            g = lattice.node(own[0] + int(MOVES[a, 0]), own[1] + int(MOVES[a, 1]))
            if g >= 0:
                candidates[a] = positions[g]
        if k not in choice and s.search == "coverage":
            # searching, the grid moves on with the swarm: aim where the node will be
            heading = goal_xy - lattice.centre
            norm = float(np.hypot(*heading))
            if norm > 1e-9:
                candidates = np.clip(candidates + heading * (s.drift / norm), 0.0, s.area)
        return _Plan(verdict.conflict, state, mask, candidates)
