"""The context-aware grid (paper Sec. II-B, "Context awareness scheme").

Each robot lays a ``size x size`` lattice of spacing ``d`` centred on the HALE. Grid
coordinates are the core's: ``(x, y) = (column, row)``, top-left node the origin, y
downwards; the world frame has y upwards, so row 0 is the lattice's top (largest world
y). Nodes beyond the swarm boundary (the square ``|p - HALE|_inf <= swarm_radius``) or
outside the search area are *not generated*.

The grid then deforms so that every sensed object sits on a node of its own: the
nearest free node to each object moves onto it, pairs taken in order of distance,
ties by object id (lower id first), then by node index. An object outside the allowed
region (swarm box and area) pulls its node only to the region's edge, so no node ever
leaves the boundaries. With more objects than nodes the furthest ones get none.

The paper stores the deformation as the gaps ``d_x`` (between neighbouring nodes of a
row, along x) and ``d_y`` (between neighbouring nodes of a column, along y, measured
downwards as positive); :func:`deformation_matrices` gives them for any grid.
"""

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from cadqn_sb3.core import MOVES
from cadqn_sb3.runtime.sensors import pairwise_distances

EPS = 1e-9


@dataclass(frozen=True)
class GridShape:
    """Which nodes of a ``size x size`` lattice are generated, and the tables that follow
    from that alone; one object per shape, shared by every lattice of it
    (:func:`grid_shape`), so the tables are computed once (a swarm clear of the area's
    edges keeps one shape all mission). Shared, so read-only: the arrays are locked, and
    the tables (lists, dicts) must not be modified either.

    :param index: ``(size, size)`` map ``[y, x] -> node number``, -1 where not generated.
    :param cells: ``(G, 2)`` grid coordinates ``(x, y)`` of those nodes, by node number.
    """

    index: np.ndarray
    cells: np.ndarray

    @cached_property
    def missing(self) -> frozenset[tuple[int, int]]:
        """Grid coordinates ``(x, y)`` of the nodes not generated."""
        return frozenset((int(x), int(y)) for y, x in zip(*np.nonzero(self.index < 0), strict=False))

    @cached_property
    def cell_list(self) -> list[tuple[int, int]]:
        """``cells`` as tuples of ints, by node number."""
        return [(x, y) for x, y in self.cells.tolist()]

    @cached_property
    def numbers(self) -> dict[tuple[int, int], int]:
        """Node number by grid coordinates ``(x, y)``, for the generated nodes."""
        return {c: g for g, c in enumerate(self.cell_list)}

    @cached_property
    def steps(self) -> np.ndarray:
        """``(G, 5)`` the node each action (:data:`~cadqn_sb3.core.MOVES`) leads to from
        each node, -1 where it is off the grid or not generated."""
        padded = np.pad(self.index, 1, constant_values=-1)
        x, y = self.cells[:, 0] + 1, self.cells[:, 1] + 1
        return padded[y[:, None] + MOVES[None, :, 1], x[:, None] + MOVES[None, :, 0]]

    @cached_property
    def step_list(self) -> list[list[int]]:
        """``steps`` as lists of ints."""
        return self.steps.tolist()


@lru_cache(maxsize=256)
def grid_shape(generated: bytes, size: int) -> GridShape:
    """The shape whose generated nodes are ``generated`` (the ``(size, size)`` bool
    array's bytes, indexed ``[y, x]``), made once and then reused."""
    ys, xs = np.nonzero(np.frombuffer(generated, dtype=bool).reshape(size, size))
    index = np.full((size, size), -1, dtype=np.int64)
    index[ys, xs] = np.arange(len(ys))
    cells = np.stack([xs, ys], axis=1)
    index.flags.writeable = cells.flags.writeable = False
    return GridShape(index, cells)


@dataclass(frozen=True)
class Lattice:
    """The undeformed, clipped grid of one decision instant (shared by all robots, as
    they all sense the same HALE).

    :param positions: ``(G, 2)`` world positions of the generated nodes.
    :param shape: which nodes are generated (``index``, ``cells``) and its tables.
    :param lo: lower corner of the allowed region (swarm box within the area).
    :param hi: upper corner of the allowed region.
    :param centre: the lattice centre (the HALE, shifted by the swarm's lead).
    """

    positions: np.ndarray
    shape: GridShape
    lo: np.ndarray
    hi: np.ndarray
    spacing: float
    centre: np.ndarray

    @property
    def size(self) -> int:
        return self.shape.index.shape[0]

    @property
    def index(self) -> np.ndarray:
        """``(size, size)`` map ``[y, x] -> node number``, -1 where not generated."""
        return self.shape.index

    @property
    def cells(self) -> np.ndarray:
        """``(G, 2)`` grid coordinates ``(x, y)`` of the generated nodes."""
        return self.shape.cells

    @property
    def missing(self) -> frozenset[tuple[int, int]]:
        """Grid coordinates ``(x, y)`` of the nodes not generated."""
        return self.shape.missing

    @cached_property
    def position_list(self) -> list[list[float]]:
        """``positions`` as lists of floats (computed once)."""
        return self.positions.tolist()

    def node(self, x: int, y: int) -> int:
        """Node number at grid coordinates ``(x, y)``, -1 if off the grid or not generated."""
        return self.shape.numbers.get((x, y), -1)


@lru_cache(maxsize=16)
def lattice_offsets(size: int, spacing: float) -> np.ndarray:
    """``(size, size, 2)`` world offsets of the nodes from the centre, indexed ``[y, x]``
    (made once per size and spacing; read-only)."""
    k = (np.arange(size) - (size - 1) / 2) * spacing
    ox, oy = np.meshgrid(k, -k)  # row 0 on top: world y decreases with the row
    offsets = np.stack([ox, oy], axis=2)
    offsets.flags.writeable = False
    return offsets


def build_lattice(
    hale: np.ndarray,
    size: int,
    spacing: float,
    swarm_radius: float,
    area: tuple[float, float],
    lead: np.ndarray | None = None,
    room: float = 0.0,
) -> Lattice:
    """The lattice centred on ``hale``, keeping only nodes inside both boundaries (the
    swarm box around the HALE, and the area). With ``lead`` (m; its length at most
    ``room``), the nodes kept are those within ``swarm_radius - room`` of the HALE, and
    they lie shifted by ``lead`` (so they stay inside the box, and the area)."""
    hale = np.asarray(hale, dtype=float)
    offsets = lattice_offsets(size, spacing)
    centre = hale if lead is None else hale + lead
    pos = centre + offsets
    inner = np.abs(offsets) <= swarm_radius - room + EPS
    lo = np.maximum(hale - swarm_radius, 0.0)
    hi = np.minimum(hale + swarm_radius, np.asarray(area, dtype=float))
    within = inner & (pos >= lo - EPS) & (pos <= hi + EPS)
    keep = within[..., 0] & within[..., 1]
    return Lattice(pos[keep], grid_shape(keep.tobytes(), size), lo, hi, float(spacing), centre)


def assign_nodes(lattice: Lattice, objects: np.ndarray, ids: np.ndarray, taken: np.ndarray | None = None) -> np.ndarray:
    """Node number for each object (``-1`` if none is left), all distinct (see module doc).

    :param objects: ``(K, 2)`` world positions.
    :param ids: ``(K,)`` object ids, the tie-break priority (lower first).
    :param taken: ``(G,)`` bool nodes already given away (e.g. to the robot itself).
    """
    return assign_by_distance(pairwise_distances(objects, lattice.positions), ids, taken)


def assign_by_distance(dist: np.ndarray, ids: np.ndarray, taken: np.ndarray | None = None) -> np.ndarray:
    """:func:`assign_nodes` from the ``(K, G)`` object-node distances (not modified)."""
    k, g = dist.shape
    free = g if taken is None else g - int(np.count_nonzero(taken))
    if k == 0 or free == 0:
        return np.full(k, -1, dtype=np.int64)
    if free < g:
        dist = np.where(taken, np.inf, dist)
    nearest = dist.argmin(axis=1)
    if k <= free and len(set(nearest.tolist())) == k:
        return nearest
    # the greedy pass over (object, node) pairs by distance, then id, then node: an object
    # loses at most k - 1 nodes to others, so its k nearest nodes are all it can get
    width = min(k, g)
    near = dist.argsort(axis=1, kind="stable")[:, :width]
    rows = np.arange(k).repeat(width)
    cols = near.ravel()
    order = np.lexsort((cols, np.asarray(ids)[rows], dist[rows, cols]))
    node_of = [-1] * k
    used = [False] * g if taken is None else taken.tolist()
    left = min(k, free)
    cols = cols.tolist()
    for flat in order.tolist():  # the pair's object is flat // width (the rows above)
        r, c = flat // width, cols[flat]
        if node_of[r] < 0 and not used[c]:
            node_of[r] = c
            used[c] = True
            left -= 1
            if left == 0:
                break
    return np.array(node_of, dtype=np.int64)


def deformed_positions(lattice: Lattice, objects: np.ndarray, node_of: np.ndarray) -> np.ndarray:
    """``(G, 2)`` node positions after moving each assigned node onto its object
    (clipped to the allowed region)."""
    pos = lattice.positions.copy()
    has = node_of >= 0
    if np.count_nonzero(has) == len(has):  # (most often: every object has a node)
        pos[node_of] = objects.clip(lattice.lo, lattice.hi)
    else:
        pos[node_of[has]] = objects[has].clip(lattice.lo, lattice.hi)
    return pos


def deformation_matrices(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's ``d_x`` ``(rows, cols-1)`` and ``d_y`` ``(rows-1, cols)`` for a full grid
    of world positions ``grid[y, x]`` (row 0 on top; ``d_y`` positive downwards)."""
    d_x = grid[:, 1:, 0] - grid[:, :-1, 0]
    d_y = grid[:-1, :, 1] - grid[1:, :, 1]
    return d_x, d_y


def full_grid(lattice: Lattice, positions: np.ndarray) -> np.ndarray:
    """``(size, size, 2)`` positions indexed ``[y, x]``; NaN at nodes not generated."""
    out = np.full(lattice.index.shape + (2,), np.nan)
    out[lattice.cells[:, 1], lattice.cells[:, 0]] = positions
    return out
