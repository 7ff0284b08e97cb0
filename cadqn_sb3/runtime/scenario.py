"""The Scenario-Identifier (paper Algorithm 1), on one robot's context grid.

Grid coordinates ``(x, y)`` as in :mod:`cadqn_sb3.core` (y downwards). Regions:

* **3x3 toward a node** ``t``: on each axis the three coordinates starting at the
  robot's own and stepping toward ``t`` (centred on the robot where ``t`` is level).
* **2x2 toward a robot** ``n``: on each axis the robot's own coordinate and the next
  one toward ``n``; where ``n`` is level, the side toward the robot's goal, else the
  side that lies on the grid (every node of the board must exist).

Procedure (Algorithm 1): the 3x3 region toward the assigned goal; each other target in
it gets its own 3x3 region, and a robot there is checked for conflict; otherwise the
target is masked. Then the robots in the goal region are checked. *Conflict with a
robot*: the 2x2 region toward the nearest such robot (Chebyshev, then id); a robot in it
makes the scenario a conflict on that 2x2 board; otherwise the robot is masked.
Targets met in the goal region are masked in every case (the paper's worked example
masks ``T1`` although a robot is near it).
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

Node = tuple[int, int]


@dataclass
class Scenario:
    """The SI's verdict: ``conflict`` with the 2x2 board's top-left ``origin``, or
    conflict-free with the ``blocked`` (masked) nodes."""

    conflict: bool
    origin: Node | None = None
    blocked: set[Node] = field(default_factory=set)


def _span(own: int, toward: int, width: int) -> range:
    """``width`` coordinates from ``own`` on, stepping toward ``toward``; the three
    around ``own`` where it is level."""
    if toward > own:
        return range(own, own + width)
    if toward < own:
        return range(own - width + 1, own + 1)
    return range(own - 1, own + 2)


def region3(own: Node, toward: Node) -> tuple[range, range]:
    """The 3x3 region from ``own`` toward ``toward`` as (x range, y range)."""
    return _span(own[0], toward[0], 3), _span(own[1], toward[1], 3)


def _inside(node: Node, region: tuple[range, range]) -> bool:
    return node[0] in region[0] and node[1] in region[1]


def board_toward(own: Node, robot: Node, goal: Node, exists: Callable[[Node], bool]) -> Node | None:
    """Top-left node of the 2x2 board toward ``robot`` (see module doc), or None if no
    such board lies on the grid."""
    choices = []
    for axis in (0, 1):  # on each axis the lower of its own coordinate and the next one toward ...
        o = own[axis]
        if robot[axis] != o:  # ... the robot
            choices.append((o if robot[axis] > o else o - 1,))
        else:  # ... its goal (the higher one where level too), then the other side
            choices.append((o, o - 1) if goal[axis] >= o else (o - 1, o))
    for ox in choices[0]:
        for oy in choices[1]:
            if exists((ox, oy)) and exists((ox, oy + 1)) and exists((ox + 1, oy)) and exists((ox + 1, oy + 1)):
                return ox, oy
    return None


def identify(
    own: Node,
    goal: Node,
    other_targets: Sequence[Node],
    robots: Sequence[Node],
    exists: Callable[[Node], bool],
) -> Scenario:
    """Classify the robot at ``own`` heading for ``goal`` (see module doc).

    :param other_targets: nodes of the live targets other than the assigned one.
    :param robots: nodes of the sensed neighbours, in id order.
    :param exists: whether a grid node was generated.
    """
    blocked: set[Node] = set()
    goal_region = region3(own, goal)
    for t in other_targets:
        if _inside(t, goal_region):
            blocked.add(t)
            origin = _conflict_board(own, goal, robots, _within(robots, region3(own, t)), exists, blocked)
            if origin is not None:
                return Scenario(True, origin, blocked)
    origin = _conflict_board(own, goal, robots, _within(robots, goal_region), exists, blocked)
    return Scenario(origin is not None, origin, blocked)


def _conflict_board(
    own: Node, goal: Node, robots: Sequence[Node], candidates: list[int], exists: Callable[[Node], bool], blocked: set[Node]
) -> Node | None:
    """*Conflict with a robot* (see module doc) for the ``candidates`` (indices into
    ``robots``): the board's origin, or None, the candidates then added to ``blocked``."""
    if not candidates:
        return None
    x0, y0 = own
    nearest = (
        candidates[0]
        if len(candidates) == 1
        else min([(max(abs(robots[i][0] - x0), abs(robots[i][1] - y0)), i) for i in candidates])[1]
    )
    origin = board_toward(own, robots[nearest], goal, exists)
    if origin is not None:
        ox, oy = origin
        for x, y in robots:
            if ox <= x <= ox + 1 and oy <= y <= oy + 1:
                return origin
    blocked.update(robots[i] for i in candidates)
    return None


def _within(nodes: Sequence[Node], region: tuple[range, range]) -> list[int]:
    """The indices of ``nodes`` inside ``region``."""
    xs, ys = region
    return [i for i, (x, y) in enumerate(nodes) if x in xs and y in ys]
