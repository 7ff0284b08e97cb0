"""The CA-DQN decision stack as a mission planner, run for every robot on the decision
clock, each from its own sensing and memory only (no messages).

For each operational robot:

1. **grid** (:mod:`~cadqn_sb3.runtime.context_grid`): the lattice centred on the HALE
   plus the robot's lead (:class:`~cadqn_sb3.runtime.search.SwarmLead`, from the heading
   it wants: toward the live target it makes for, held still once that target is inside
   the box, else along the route), the same for every robot that wants the same
   heading (all sense the HALE alike). **Which node each robot holds**
   is one deterministic rule applied to the robot and the neighbours it senses (exact
   positions): nearest (robot, node) pairs first, ties by id. Robots sit on nodes at
   every decision (they arrive by the tick, see :mod:`~cadqn_sb3.runtime.mission`), so
   two robots that sense each other give each other the nodes each gives itself. Robots'
   nodes stay on the lattice; the sensed targets inside the swarm box then pull their
   nearest free nodes onto themselves (the paper's ``d_x``/``d_y``).
2. **allocation**: eq. 5-6 over itself, the neighbours it does not presume failed and the
   live targets it remembers inside the box, excluding what it knows was visited by whom
   (:mod:`~cadqn_sb3.runtime.memory`).
3. **goal node**: the node of its target; else the search rule's node
   (:func:`~cadqn_sb3.runtime.search.formation_node`: a free node nearer the grid's
   centre, or with ``spread`` first one further from its neighbours). The grid, carried
   by the lead, moves the swarm.
4. **Scenario-Identifier** (Algorithm 1) -> conflict (the 12-number state on the 2x2
   board) or conflict-free (the 2-number state, masked nodes). On a board, goal nodes
   two robots would share are made distinct (:func:`~cadqn_sb3.core.distinct_targets`),
   as in every instance of the conflict game.
5. **right of way**: a move may not end within ``CLEARANCE`` (safety
   distance + ``CLEARANCE_MARGIN``) of a sensed neighbour or of its node, nor of any node
   that a neighbour of higher priority could step to. Priority is the id order rotated
   by one every tick (all robots count the ticks alike), so no robot is held back for
   long. Two robots that could step onto one node are at most two spacings apart, which
   the default spacing keeps inside the local sensor's range, so the lower-priority one
   sees the other and gives way: no two robots ever choose one node.
   With ``right_of_way="off-board"`` (the default) the robot's board mates are left out
   of this rule: on a conflict board the conflict policy alone resolves the moves (the
   paper's mechanism; a robot may then step into a node a mate leaves in the same step).
   With ``"mutual"`` it leaves to the policy only the mates it pictures on the same
   board (their SI verdict, rebuilt from what it senses), and gives way to the others.
   With ``"all"`` it gives way to board mates too.
6. **policies**: all conflict states in one ``act`` call, all conflict-free states in
   another, each with the mask of its game (what it was trained on: the board's moves;
   the grid's moves less the masked nodes); a move the right of way forbids becomes
   STAY (it only holds a robot back, it never changes what a policy reads). The chosen
   node is the robot's goal for the next tick (a lattice node as an offset from the
   HALE, so it moves with the swarm; a target node in the world). With
   ``config.handover`` a move onto a lattice node is flagged ``wait_clear``: it starts
   only once the robot there has left the node (:mod:`~cadqn_sb3.runtime.handover`).

A neighbour the robot presumes failed (it has watched it stand still for
``FAIL_DETECT_TIME``, :mod:`~cadqn_sb3.runtime.sensors`) is an obstacle: it holds its node,
but it is no robot to Algorithm 1 and never a board mate, so the right of way keeps every
move off its node (a policy waiting for a failed mate to move would wait for ever).

What a robot believes about a neighbour's goal (the conflict state and the right of way
need it): the target its own allocation gave that neighbour, else the same search step
it takes itself (the swarm searches together).
"""

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise

import numpy as np

from cadqn_sb3.core import (
    CONFLICT_STATE_SIZE,
    FREE_STATE_SIZE,
    N_ACTIONS,
    conflict_free_state,
    conflict_state_of,
    distinct_goals,
    move_mask,
)
from cadqn_sb3.runtime.allocation import allocate
from cadqn_sb3.runtime.config import CLEARANCE_MARGIN, LEAD_ROOM
from cadqn_sb3.runtime.context_grid import (
    Lattice,
    assign_by_distance,
    build_lattice,
    deformed_positions,
)
from cadqn_sb3.runtime.hale import HALE_GAIN
from cadqn_sb3.runtime.memory import Beliefs
from cadqn_sb3.runtime.planner import Commands, Observation, PlannerSetup
from cadqn_sb3.runtime.policies import PolicyPair
from cadqn_sb3.runtime.robot_plan import RobotPlan
from cadqn_sb3.runtime.scenario import Node, Scenario, identify
from cadqn_sb3.runtime.search import SPREAD_NODES, Intentions, SwarmLead, Sweep, formation_node, unit
from cadqn_sb3.runtime.sensors import pairwise_distances, pairwise_hypot

#: The HALE passes a point of the swarm's route when it comes this close, m (or a third
#: of the box's half side, if that is more).
ROUTE_PASS_RADIUS = 5.0
#: How far ahead of the HALE's progress along the route the point it heads for lies, m.
ROUTE_LOOKAHEAD = 20.0
#: Share of the decision period in which a robot makes its move (it is on its node,
#: ready, when the next decision comes).
MOVE_SHARE = 0.8
#: What a robot takes for its mates' goals (:class:`CadqnPlanner`'s ``mate_goals``).
MATE_GOALS = ("inferred", "oracle")
_STAY = 4
#: The move mask at each node of a 2x2 conflict board (offsets from its origin), made
#: once (each plan gets a copy); and each as a list with the moves it allows.
_BOARD_MASKS = {(x, y): move_mask((x, y), 2, 2) for x in (0, 1) for y in (0, 1)}
_BOARD_MOVES = {corner: (mask.tolist(), mask.nonzero()[0].tolist()) for corner, mask in _BOARD_MASKS.items()}
#: A robot on its goal, with every robot of its board on theirs, stays: the mask
#: allows STAY alone (the policy still reads its state and picks the masked maximum).
_HOLD_MASK = np.arange(N_ACTIONS) == _STAY
_HOLD_MASK.flags.writeable = False
_HOLD = (_HOLD_MASK, _HOLD_MASK.tolist(), [_STAY])


class CadqnPlanner:
    """The CA-DQN stack (see the module doc) behind the planner interface.

    After each decision ``last_plans`` holds every robot's plan of that tick (a
    :class:`~cadqn_sb3.runtime.robot_plan.RobotPlan`: its own and goal cells, SI verdict,
    board, state, the mask its policy reads and ``allowed``, what the right of way leaves
    of it), for inspection.

    :param policies: the conflict and conflict-free policies (None: a planner that
        only plans, for an environment whose agents choose the moves).
    :param mate_goals: what a robot's conflict state and right of way take for its
        mates' goals: ``"inferred"`` (default: what it can know, the module doc's last
        paragraph) or ``"oracle"``, a diagnostic no robot could run: each mate's own
        goal of this decision (every robot is planned twice), to measure what agreeing
        on the mates' goals is worth (``benchmarks/goal_oracle.py``).
    """

    name = "cadqn"
    keeps_swarm_box = True

    def __init__(self, policies: PolicyPair | None, mate_goals: str = "inferred"):
        if mate_goals not in MATE_GOALS:
            raise ValueError(f"mate_goals must be one of {MATE_GOALS}, got {mate_goals!r}")
        self.policies = policies
        self.mate_goals = mate_goals
        self.decisions = 0
        self.messages = 0

    def reset(self, setup: PlannerSetup) -> None:
        cfg = self.cfg = setup.config
        n, m = cfg.n_robots, len(setup.kinds)
        self.kinds = setup.kinds
        self.capacity = setup.capacity
        self.beliefs = Beliefs.empty(setup.starts, m)
        self.route = Sweep(setup.sweep, max(ROUTE_PASS_RADIUS, cfg.swarm_radius / 3), ROUTE_LOOKAHEAD)
        limit = max(cfg.swarm_radius - cfg.grid_half_extent, LEAD_ROOM) + cfg.spacing
        self.leads = [SwarmLead(cfg.search_speed, HALE_GAIN, limit) for _ in range(n)]
        self.intentions = Intentions(n, m, cfg.search_speed)
        self.clearance = cfg.safety_distance + CLEARANCE_MARGIN
        # the search rule's grid centre and spread (:func:`formation_node`)
        self._formation = ((cfg.grid_size - 1) / 2, SPREAD_NODES if cfg.search == "spread" else 0.0)
        self.decisions = 0
        self.conflict_decisions = 0
        self._agreement = np.zeros(4, dtype=np.int64)  # pairs, same node, same signs, same board

    def diagnostics(self) -> dict:
        """Decisions in conflict scenarios and the state agreement over board pairs:
        the share of (robot, board mate) pairs in which the node the robot gives its
        mate is the node the mate gives itself, in which the signs of the goal it
        gives the mate are the mate's own, and in which the mate is on the same board."""
        pairs, nodes, signs, boards = (int(v) for v in self._agreement)
        share = (lambda v: round(v / pairs, 6)) if pairs else (lambda v: None)
        return {
            "conflict_decisions": self.conflict_decisions,
            "board_pairs": pairs,
            "state_agreement_nodes": share(nodes),
            "state_agreement_signs": share(signs),
            "state_agreement_boards": share(boards),
        }

    # -- one decision ----------------------------------------------------------------

    def decide(self, obs: Observation) -> Commands:
        """Plan every robot, let the policies act, turn the moves into commands."""
        plans = self.plan(obs)
        return self.commands(obs, plans, self.act(plans))

    def plan(self, obs: Observation) -> dict[int, RobotPlan | None]:
        """Every operational robot's plan of this decision (steps 1-5 of the module
        doc): own and goal cells, SI verdict, board, state, mask, each action's
        destination; None for a robot left without a node. Also kept in ``last_plans``."""
        cfg = self.cfg
        tick = round(float(obs.time / cfg.decision_period))
        # each robot's priority this tick (0 first): ids in order, rotating by one each
        # tick, so no robot is held back for long (every robot counts the ticks alike)
        self._ranks = [(r - tick) % cfg.n_robots for r in range(cfg.n_robots)]
        failed, live, inside = self._remember(obs)
        alive = obs.alive.nonzero()[0].tolist()
        views = self._views(obs, live, inside, alive)
        self.last_lattice = (
            views[alive[0]][0].lattice
            if alive
            else build_lattice(obs.hale, cfg.grid_size, cfg.spacing, cfg.swarm_radius, cfg.area)
        )
        self._own_goals: dict[int, np.ndarray] = {}
        if self.mate_goals == "oracle":  # a first pass for every robot's own goal
            self._own_goals = _goal_points(self._plan_all(obs, views, failed), views)
        plans = self._plan_all(obs, views, failed)
        self._measure_agreement(plans)
        self.last_plans = plans
        self.decisions += len(plans)
        self.conflict_decisions += sum(p is not None and p.conflict for p in plans.values())
        return plans

    def _remember(self, obs: Observation) -> tuple[list[list[bool]], np.ndarray, np.ndarray]:
        """Take this decision's sensing into every robot's memory; ``(failed, live,
        inside)``: whom each robot presumes failed (``[k][r]``), which targets each
        remembers live and which it remembers inside the swarm box (``(N, M)``)."""
        cfg, mem = self.cfg, self.beliefs
        mem.record_visits(obs.visits)
        mem.remember(obs.time, obs.robots, obs.near, obs.readings, obs.need, obs.alive, cfg.capture_radius)
        failed = mem.presumed_failed(obs.time).tolist()
        near_hale = np.abs(mem.position - obs.hale) <= cfg.swarm_radius
        return failed, mem.known & (mem.need > 0), near_hale[..., 0] & near_hale[..., 1]

    def _views(
        self, obs: Observation, live: np.ndarray, inside: np.ndarray, alive: list[int]
    ) -> dict[int, tuple["_Sight", "_Box"]]:
        """Each robot's lead (from its heading: toward the live target it makes for, zero
        once that target is inside the box, else along the route), and for
        each distinct lead the lattice, the sight and the box targets the robots with
        that lead plan on; the sight and box targets of each robot of ``alive``."""
        cfg, mem = self.cfg, self.beliefs
        route = unit(self.route.goal(obs.hale, obs.time) - obs.hale)
        made_for = self.intentions.update(obs.time, obs.hale, live & obs.alive[:, None], mem.position).tolist()
        of_robot = {}
        for k in alive:
            j = made_for[k]
            heading = route if j < 0 else np.zeros(2) if inside[k, j] else unit(mem.position[k, j] - obs.hale)
            of_robot[k] = tuple(self.leads[k].update(obs.hale_velocity, heading).tolist())
        views = {}
        for lead in dict.fromkeys(of_robot.values()):
            lattice = build_lattice(obs.hale, cfg.grid_size, cfg.spacing, cfg.swarm_radius, cfg.area, np.array(lead))
            if not len(lattice.positions):  # the lead took every node out of the box or the area
                lattice = build_lattice(obs.hale, cfg.grid_size, cfg.spacing, cfg.swarm_radius, cfg.area)
            sight = _Sight.of(obs, lattice, cfg.r_local)
            views[lead] = (sight, _Box.of(obs, mem, sight, live & inside, self.capacity, self.kinds))
        return {k: views[lead] for k, lead in of_robot.items()}

    def _plan_all(
        self, obs: Observation, views: dict[int, tuple["_Sight", "_Box"]], failed: list[list[bool]]
    ) -> dict[int, RobotPlan | None]:
        """The plan of each robot of ``views`` (its sight and box targets)."""
        return {k: self._plan(obs, k, sight, failed[k], box) for k, (sight, box) in views.items()}

    def act(self, plans: dict[int, RobotPlan | None]) -> dict[int, int]:
        """Each planned robot's move from its policy (step 6): all conflict states in one
        ``act`` call, all conflict-free states in another; ``ValueError`` if a policy
        picks a masked move."""
        if self.policies is None:
            raise RuntimeError("this CadqnPlanner has no policies: it plans only (give it a PolicyPair to act)")
        return act_on_states(self.policies, *plan_arrays(plans))

    def commands(self, obs: Observation, plans: dict[int, RobotPlan | None], actions: dict[int, int]) -> Commands:
        """The commands for the robots' moves: the node each move leads to (a lattice
        node as an offset from the HALE, a target node in the world). A robot without a
        plan or a move holds its place in the swarm; a masked move, or one the right of
        way forbids (``allowed``), is a STAY."""
        n = self.cfg.n_robots
        offsets = obs.robots - obs.hale
        relative = np.ones(n, dtype=bool)
        for k, a in actions.items():
            plan = plans.get(k)
            if plan is None:
                continue
            point, on_target = plan.destinations[a if plan.allowed[a] else _STAY]
            offsets[k] = point if on_target else point - obs.hale
            relative[k] = not on_target
        arrive = np.full(n, obs.time + MOVE_SHARE * self.cfg.decision_period)
        # a move onto a grid node waits for the node to be vacated (target points do not:
        # a robot that has visited a target may stay on it, and would hold the next visitor)
        wait = None
        if self.cfg.handover:
            wait = np.zeros(n, dtype=bool)
            wait[list(actions)] = True
            wait &= relative
        return Commands(offsets, relative, arrive, wait)

    def _plan(self, obs: Observation, k: int, sight: "_Sight", failed: list[bool], box: "_Box") -> RobotPlan | None:
        """Robot ``k``'s plan (steps 1-5 of the module doc); None if no node is left for
        it. ``failed``: the neighbours it presumes failed; ``box``: the live targets each
        robot remembers in the box."""
        nodes = sight.robot_nodes([k] + sight.neighbours[k])
        if k not in nodes:
            return None
        grid = _Grid.of(sight, box, nodes, len(obs.robots))
        choice = self._allocate(obs.time, k, sight.neighbours[k], failed, box)
        picture = _Picture(grid, choice, failed, sight.local, self._own_goals, *self._formation)
        goal, verdict = picture.goal(k), picture.verdict(k)
        board = picture.board_mates(verdict)
        mate_goals = [picture.goal(r) for r in board]
        state, mask, available, moves = _encoding(grid, verdict, goal, board, mate_goals, self.cfg.grid_size)
        destinations, ends = _destinations(grid, moves)
        yield_to = _yield_to(self.cfg.right_of_way, picture, verdict, board)
        return RobotPlan(
            conflict=verdict.conflict,
            origin=verdict.origin,
            state=state,
            mask=mask,
            allowed=self._right_of_way(grid, yield_to, sight, ends, available),
            destinations=destinations,
            own=grid.own,
            goal=goal,
            board={r: (grid.cells[r], g) for r, g in zip(board, mate_goals, strict=False)},
            neighbours=grid.neighbour_cells,
            targets=[(grid.cell[g], n) for g, n in zip(grid.target_node, grid.need, strict=False) if g >= 0],
        )

    def _allocate(self, time: float, k: int, neighbours: list[int], failed: list[bool], box: "_Box") -> dict[int, int]:
        """Robot ``k``'s allocation (step 2): eq. 5-6 over itself, the ``neighbours`` it does
        not presume ``failed`` and the live targets it remembers in the box, less what its
        memory excludes; the target it gives each robot (noted in its memory)."""
        mine, targets = box.span[k], box.ids[k]
        if not targets:
            return {}
        mates = [k] + [r for r in neighbours if not failed[r]]
        forbidden = box.excluded[mine][:, mates].T
        forbidden[0] = box.barred[mine]
        assigned = allocate(box.robot_dist[mates, mine], box.need[mine], forbidden)
        choice = {r: targets[a] for r, a in zip(mates, assigned.tolist(), strict=False) if a >= 0}
        self.beliefs.note_allocation(k, choice, time)
        return choice

    def _right_of_way(
        self,
        grid: "_Grid",
        yield_to: list[int],
        sight: "_Sight",
        ends: dict[int, list[float]],
        available: list[bool],
    ) -> np.ndarray:
        """Per action (5): whether the move is ``available`` (the mask) and the right-of-way
        rule, toward the neighbours in ``yield_to``, allows it (see the module doc). Only
        the moves in ``ends`` (the mask's, less STAY, with the point each ends at in the
        robot's deformed grid) are checked: STAY is always allowed."""
        allowed = list(available)
        if yield_to:
            rank, step_list, robots, nodes_at = (
                self._ranks,
                sight.lattice.shape.step_list,
                sight.robots,
                sight.lattice.position_list,
            )
            mine, nodes, points = rank[grid.robot], grid.nodes, grid.points
            # higher priority: keep clear of every node it can step to
            reach = {g for r in yield_to if rank[r] < mine for g in step_list[nodes[r]][:_STAY] if g >= 0}
            # the reachable nodes first: they are what most often holds a move back
            avoid = [points[g] for g in reach] + [robots[r] for r in yield_to] + [nodes_at[nodes[r]] for r in yield_to]
            min_square = self.clearance**2
            for a, end in ends.items():
                allowed[a] = _clear_of(end, avoid, min_square)
        return np.array(allowed)

    def _measure_agreement(self, plans: dict[int, RobotPlan | None]) -> None:
        """Add this tick's board pairs to the state-agreement counts."""
        pairs = nodes = signs = boards = 0
        own_signs = {k: goal_signs(p.goal, p.own) for k, p in plans.items() if p is not None}  # each mate's, once
        for k, plan, m, mate in board_pairs(plans):
            cell_m, goal_m = plan.board[m]
            pairs += 1
            nodes += cell_m == mate.own
            signs += goal_signs(goal_m, cell_m) == own_signs[m]
            boards += bool(mate.conflict and mate.origin == plan.origin and k in mate.board)
        self._agreement += (pairs, nodes, signs, boards)


@dataclass(frozen=True)
class _Sight:
    """What every robot's plan of one decision shares, computed once for all robots:
    the lattice, the robots' positions (``robots[r]``, lists), each robot's distances to
    the nodes (``(N, G)``), the neighbours each senses (``neighbours[r]``, ids in order),
    whom each robot's local sensor covers (``local[r][q]``), each robot's nearest node
    (``nearest[r]``), whether no two robots are nearest one node (``distinct``) and the
    lattice's node positions as a list of rows (``node_rows``: views, made once)."""

    lattice: Lattice
    robots: list[list[float]]
    robot_dist: np.ndarray
    neighbours: list[list[int]]
    local: list[list[bool]]
    nearest: list[int]
    distinct: bool
    node_rows: list[np.ndarray]

    @classmethod
    def of(cls, obs: Observation, lattice: Lattice, r_local: float) -> "_Sight":
        dist = pairwise_distances(obs.robots, lattice.positions)
        nearest = dist.argmin(axis=1).tolist()
        who, seen = obs.near.nonzero()
        seen = seen.tolist()
        return cls(
            lattice,
            obs.robots.tolist(),
            dist,
            [seen[s] for s in _row_spans(who, len(obs.robots))],
            (pairwise_hypot(obs.robots, obs.robots).T <= r_local).tolist(),  # [r][q]: |p_q - p_r|
            nearest,
            len(set(nearest)) == len(nearest),
            list(lattice.positions),
        )

    def robot_nodes(self, team: list[int]) -> dict[int, int]:
        """The node of each robot of ``team`` (the planning robot, then the neighbours it
        senses) in the planning robot's grid, by :func:`assign_by_distance`; a robot left
        without one is left out. If no two of the team are nearest one node, that rule
        gives each its nearest node."""
        if self.distinct:  # (most decisions: every robot is on a node of its own)
            return {r: self.nearest[r] for r in team}
        nearest = [self.nearest[r] for r in team]
        if len(set(nearest)) == len(team):
            return dict(zip(team, nearest, strict=False))
        node = assign_by_distance(self.robot_dist[team], np.array(team)).tolist()
        return {r: g for r, g in zip(team, node, strict=False) if g >= 0}


@dataclass(frozen=True)
class _Box:
    """The live targets each robot remembers inside the swarm box at one decision, and
    what its allocation reads of them, computed once for all robots: the (robot,
    target) pairs by robot, robot ``k``'s at ``span[k]`` (a slice), with the targets' ids
    (``targets``; robot ``k``'s as a list, ``ids[k]``), remembered positions (``xy``),
    distances to the lattice's nodes (``node_dist``, as
    :func:`~cadqn_sb3.runtime.context_grid.assign_nodes` takes them) and remembered need
    (``need``); every robot's distance to each (``robot_dist``, ``(N, K)``), the (target,
    robot) pairs the holder leaves out of its allocation
    (``excluded``, ``(K, N)``: :meth:`~cadqn_sb3.runtime.memory.Beliefs.excluded`) and
    whether it may not take the target itself (``barred``: visited, out of its resource
    or given up)."""

    span: list[slice]
    targets: np.ndarray
    ids: list[list[int]]
    xy: np.ndarray
    node_dist: np.ndarray
    need: np.ndarray
    robot_dist: np.ndarray
    excluded: np.ndarray
    barred: np.ndarray

    @classmethod
    def of(
        cls, obs: Observation, mem: Beliefs, sight: "_Sight", in_box: np.ndarray, capacity: np.ndarray, kinds: np.ndarray
    ) -> "_Box":
        """From ``in_box`` ``(N, M)``: whether each robot remembers each target live and
        inside the box. (Each robot's allocation changes only its own memory, after it
        has read it, so reading every robot's at once reads what each would.)"""
        holder, targets = in_box.nonzero()
        span, ids = _row_spans(holder, len(obs.robots)), targets.tolist()
        xy = mem.position[holder, targets]
        barred = (
            mem.visited[holder, targets]
            | (capacity[holder, kinds[targets]] <= 0)
            | (mem.gave_up_until[holder, targets] > obs.time)
        )
        return cls(
            span,
            targets,
            [ids[s] for s in span],
            xy,
            pairwise_distances(xy, sight.lattice.positions),
            mem.need[holder, targets],
            pairwise_hypot(obs.robots, xy),
            mem.excluded((holder, targets), obs.time),
            barred,
        )


@dataclass(frozen=True)
class _Grid:
    """One robot's grid of one decision (step 1): the nodes of the robot (``robot``) and
    of the neighbours it senses (``nodes``, ``cells``: the robot first), and the live
    targets it remembers in the box (``targets``, with their remembered positions ``xy``
    and ``need``) pulling their nearest free nodes onto themselves (``target_node``, -1:
    none left; ``on_target``: the nodes pulled), which deforms the node positions
    (``positions``, as rows; ``points``, as lists)."""

    lattice: Lattice
    robot: int
    nodes: dict[int, int]
    cells: dict[int, Node]
    neighbours: list[int]
    neighbour_cells: list[Node]
    targets: list[int]
    xy: np.ndarray
    need: list[float]
    target_node: list[int]
    node_of_target: dict[int, int]
    on_target: set[int]
    positions: np.ndarray | list[np.ndarray]
    points: list[list[float]]

    @classmethod
    def of(cls, sight: "_Sight", box: "_Box", nodes: dict[int, int], n_robots: int) -> "_Grid":
        """The grid of the first robot of ``nodes`` (the team's nodes, by robot)."""
        lattice, k = sight.lattice, next(iter(nodes))
        mine, targets = box.span[k], box.ids[k]
        if targets:
            target_node, positions, points = _target_nodes(
                lattice, nodes.values(), box.xy[mine], box.node_dist[mine], n_robots + box.targets[mine]
            )
        else:  # the lattice as it is
            target_node, positions, points = [], sight.node_rows, lattice.position_list
        cell = lattice.shape.cell_list
        cells = {r: cell[g] for r, g in nodes.items()}
        return cls(
            lattice=lattice,
            robot=k,
            nodes=nodes,
            cells=cells,
            neighbours=list(nodes)[1:],
            neighbour_cells=list(cells.values())[1:],
            targets=targets,
            xy=box.xy[mine],
            need=box.need[mine].tolist(),
            target_node=target_node,
            node_of_target=dict(zip(targets, target_node, strict=False)),
            on_target={g for g in target_node if g >= 0},
            positions=positions,
            points=points,
        )

    @property
    def cell(self) -> list[Node]:
        """The cell of each node, by node number."""
        return self.lattice.shape.cell_list

    @property
    def own(self) -> Node:
        """The robot's own cell."""
        return self.cells[self.robot]

    def exists(self, node: Node) -> bool:
        """Whether the lattice has a node at cell ``node``."""
        return node in self.lattice.shape.numbers

    def nearest_cell(self, point: np.ndarray) -> Node:
        """The cell of the (undeformed) node nearest the world ``point``."""
        return self.cell[int(np.argmin(np.hypot(*(self.lattice.positions - point).T)))]

    def target_cell(self, j: int) -> Node:
        """The cell of the node target ``j`` pulled onto itself, else of its nearest node."""
        g = self.node_of_target[j]
        return self.cell[g] if g >= 0 else self.nearest_cell(self.xy[self.targets.index(j)])


class _Picture:
    """What one robot pictures of itself and the robots it senses at one decision, on
    its grid: each robot's goal (step 3 and the module doc's last paragraph) and SI
    verdict (step 4), each worked out when first asked for.

    :param choice: the target its allocation gave each robot.
    :param failed: whom it presumes failed (``failed[r]``).
    :param local: whom each robot's local sensor covers (``local[r][q]``).
    :param own_goals: with the "oracle" diagnostic, each mate's own goal (world points).
    :param centre: the grid's centre cell coordinate, for the search rule.
    :param spread: how many nodes apart the search rule first moves robots.
    """

    def __init__(
        self,
        grid: _Grid,
        choice: dict[int, int],
        failed: list[bool],
        local: list[list[bool]],
        own_goals: dict[int, np.ndarray],
        centre: float,
        spread: float,
    ):
        self.grid, self.choice, self.failed, self.local = grid, choice, failed, local
        self.own_goals, self.centre, self.spread = own_goals, centre, spread
        self._goals: dict[int, Node] = {}

    def goal(self, r: int) -> Node:
        """Robot ``r``'s goal cell: with the oracle, a mate's own goal in this grid; the
        node of the target the allocation gave it; else the search rule's node (the grid
        carries a searching robot; it keeps its place in the formation)."""
        if r not in self._goals:
            grid = self.grid
            if r != grid.robot and r in self.own_goals:
                self._goals[r] = grid.nearest_cell(self.own_goals[r])
            elif r in self.choice:
                self._goals[r] = grid.target_cell(self.choice[r])
            else:
                others = [c for q, c in grid.cells.items() if q != r]
                self._goals[r] = formation_node(grid.cells[r], others, grid.exists, self.centre, self.spread)
        return self._goals[r]

    def verdict(self, r: int) -> Scenario:
        """Robot ``r``'s SI verdict as this robot pictures it: ``r``'s goal, the other
        targets' nodes, and as ``r``'s neighbours the robots this one senses that lie
        within ``r``'s local range and that it does not presume failed."""
        grid, target, local, failed = self.grid, self.choice.get(r), self.local[r], self.failed
        cell, node_of = grid.cell, grid.node_of_target
        others = [cell[node_of[j]] for j in grid.targets if j != target and node_of[j] >= 0]
        seen = [grid.cells[q] for q in sorted(grid.cells) if q != r and local[q] and not failed[q]]
        return identify(grid.cells[r], self.goal(r), others, seen, grid.exists)

    def board_mates(self, verdict: Scenario) -> list[int]:
        """The neighbours on this robot's conflict board (none when conflict-free), less
        those it presumes failed."""
        if not verdict.conflict:
            return []
        (ox, oy), cells = verdict.origin, self.grid.cells
        return [
            r
            for r in self.grid.neighbours
            if not self.failed[r] and ox <= cells[r][0] <= ox + 1 and oy <= cells[r][1] <= oy + 1
        ]


def _encoding(
    grid: _Grid, verdict: Scenario, goal: Node, board: list[int], mate_goals: list[Node], size: int
) -> tuple[np.ndarray, np.ndarray, list[bool], list[int]]:
    """What the robot's policy reads (step 4): ``(state, mask, available, moves)``, the
    mask also as a list and the moves it allows. On a conflict board, the 12-number state
    of the robot and its ``board`` mates heading for ``mate_goals`` and the board's moves;
    else the 2-number state and the grid's moves less the masked nodes and the neighbours'.
    On its goal, with every mate on theirs, the game is over: STAY alone."""
    own = grid.own
    if verdict.conflict:
        mate_cells = [grid.cells[r] for r in board]
        state = _board_state((own, *mate_cells), (goal, *mate_goals), verdict.origin, (grid.robot, *board)).copy()
        if goal == own and all(g == c for c, g in zip(mate_cells, mate_goals, strict=False)):
            return (state, *_HOLD)
        corner = own[0] - verdict.origin[0], own[1] - verdict.origin[1]
        return (state, _BOARD_MASKS[corner].copy(), *_BOARD_MOVES[corner])
    state = conflict_free_state(own, goal)
    if goal == own:
        return (state, *_HOLD)
    mask = move_mask(own, size, size, verdict.blocked | set(grid.neighbour_cells) | grid.lattice.missing)
    available = mask.tolist()
    return state, mask, available, [a for a, free in enumerate(available) if free]


def _destinations(grid: _Grid, moves: list[int]) -> tuple[list[tuple[np.ndarray, bool]], dict[int, list[float]]]:
    """Where each action leads, ``(point, on_target)`` (the robot's node for a move not
    in ``moves``), and the point each of ``moves`` but STAY ends at (for the right of
    way)."""
    node = grid.nodes[grid.robot]
    steps = grid.lattice.shape.step_list[node]
    destinations = [(grid.positions[node], False)] * N_ACTIONS
    ends = {}
    for a in moves:
        g = steps[a]
        if g >= 0:
            destinations[a] = (grid.positions[g], g in grid.on_target)
        if a != _STAY:
            ends[a] = grid.points[g if g >= 0 else node]
    return destinations, ends


def _yield_to(right_of_way: str, picture: _Picture, verdict: Scenario, board: list[int]) -> list[int]:
    """The neighbours the robot gives way to (step 5): all of them, less the ``board``
    mates it leaves to the policy (none with ``"all"``; with ``"mutual"`` only those it
    pictures on the same board)."""
    neighbours = picture.grid.neighbours
    if right_of_way == "all" or not board:
        return neighbours
    if right_of_way == "mutual":
        board = [r for r in board if (v := picture.verdict(r)).conflict and v.origin == verdict.origin]
    return [r for r in neighbours if r not in board] if board else neighbours


def _goal_points(plans: dict[int, RobotPlan | None], views: dict[int, tuple["_Sight", "_Box"]]) -> dict[int, np.ndarray]:
    """The world position of each planned robot's goal node in its own lattice."""
    out = {}
    for k, plan in plans.items():
        if plan is not None:
            lattice = views[k][0].lattice
            out[k] = lattice.positions[lattice.shape.numbers[plan.goal]]
    return out


def _row_spans(rows: np.ndarray, n: int) -> list[slice]:
    """For the row indices of a ``nonzero()`` of ``n`` rows (sorted), each row's slice of them."""
    return [slice(a, b) for a, b in pairwise(rows.searchsorted(np.arange(n + 1)).tolist())]


def _target_nodes(
    lattice: Lattice, held: Iterable[int], target_xy: np.ndarray, node_dist: np.ndarray, ids: np.ndarray
) -> tuple[list[int], np.ndarray, list[list[float]]]:
    """The node each target pulls onto itself (-1: none left; ``held``: the robots'
    nodes; ``node_dist``: the targets' distances to the nodes) and the node positions
    after that deformation (:func:`~cadqn_sb3.runtime.context_grid.assign_nodes`,
    :func:`deformed_positions`), as an array and as lists."""
    taken = np.zeros(len(lattice.positions), dtype=bool)
    taken[list(held)] = True
    node_of = assign_by_distance(node_dist, ids, taken)
    positions = deformed_positions(lattice, target_xy, node_of)
    return node_of.tolist(), positions, positions.tolist()


@lru_cache(maxsize=4096)
def _board_state(cells: tuple, goals: tuple, origin: tuple[int, int], ids: tuple) -> np.ndarray:
    """The conflict state of the first of the robots ``ids`` at ``cells`` on the board at
    ``origin``, heading for ``goals`` made distinct (:func:`~cadqn_sb3.core.distinct_goals`),
    remembered: boards recur from decision to decision (shared: a plan takes a copy)."""
    distinct = distinct_goals(cells, goals, origin, ids)
    ox, oy = origin
    return _state_on_board(
        tuple([(x - ox, y - oy) for x, y in cells]), tuple([goal_signs(t, p) for p, t in zip(cells, distinct, strict=False)])
    )


@lru_cache(maxsize=4096)
def _state_on_board(offsets: tuple, signs: tuple) -> np.ndarray:
    """The conflict state of the first of the robots at ``offsets`` from the board's
    origin whose goals lie in the directions ``signs``, remembered: the state depends on
    nothing else, and these few numbers recur far more often than whole boards."""
    return conflict_state_of(0, offsets, signs)


def _clear_of(point: list[float], avoid: list[list[float]], min_square: float) -> bool:
    """Whether no point of ``avoid`` lies closer to ``point`` than ``sqrt(min_square)``
    (the squared gaps, ``gx * gx + gy * gy``, compared with ``min_square``)."""
    px, py = point
    for x, y in avoid:
        gx, gy = px - x, py - y
        if gx * gx + gy * gy < min_square:
            return False
    return True


def board_pairs(plans: dict[int, RobotPlan | None]) -> Iterator[tuple[int, RobotPlan, int, RobotPlan]]:
    """Every (robot, board mate) pair of one decision's ``plans`` in which both made a
    plan: ``(k, k's plan, mate, the mate's plan)``, the robot's conflict board holding the
    mate (``plan.board[mate]``: the mate's cell and goal as the robot pictures them)."""
    for k, plan in plans.items():
        if plan is None or not plan.conflict:
            continue
        for m in plan.board:
            mate = plans.get(m)
            if mate is not None:
                yield k, plan, m, mate


def goal_signs(goal: tuple[int, int], node: tuple[int, int]) -> tuple[int, int]:
    """The signs of ``goal - node`` (what the conflict state reads of a goal)."""
    (gx, gy), (x, y) = goal, node
    return (gx > x) - (gx < x), (gy > y) - (gy < y)


def plan_arrays(plans: dict[int, RobotPlan | None]) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray]:
    """The planned robots' ids, conflict flags, states (zero-padded to the conflict
    state's size) and masks, in id order."""
    ks = [k for k in sorted(plans) if plans[k] is not None]
    conflict = np.array([plans[k].conflict for k in ks], dtype=bool)
    states = np.zeros((len(ks), CONFLICT_STATE_SIZE), dtype=np.float32)
    for row, k in enumerate(ks):
        state = plans[k].state
        states[row, : len(state)] = state
    masks = np.array([plans[k].mask for k in ks], dtype=bool).reshape(len(ks), N_ACTIONS)
    return ks, conflict, states, masks


def act_on_states(
    policies: PolicyPair, robots: list[int], conflict: np.ndarray, states: np.ndarray, masks: np.ndarray
) -> dict[int, int]:
    """The CA-DQN policies' moves for ``robots``: the conflict policy on the rows flagged
    ``conflict`` (12 numbers), the conflict-free policy on the others (the first 2), each
    in one batched call; ``ValueError`` if a policy picks a masked move."""
    actions: dict[int, int] = {}
    for flag, policy, size in (
        (True, policies.conflict, CONFLICT_STATE_SIZE),
        (False, policies.conflict_free, FREE_STATE_SIZE),
    ):
        rows = (conflict == flag).nonzero()[0]
        if not rows.size:
            continue
        chosen = np.asarray(policy.act(states[rows, :size], masks[rows]), dtype=np.int64)
        allowed = masks[rows, chosen]
        if not allowed.all():
            raise ValueError(
                f"the {'conflict' if flag else 'conflict-free'} policy chose a masked action {chosen[allowed.argmin()]}"
            )
        actions.update(zip([robots[row] for row in rows.tolist()], chosen.tolist(), strict=False))
    return actions
