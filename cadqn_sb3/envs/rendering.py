"""Grid pictures for the games' ``ansi`` and ``rgb_array`` render modes (numpy only).

An ``rgb_array`` frame is the grid (64 pixels a cell) above a legend drawn with a small
built-in bitmap font, so a frame, a video or a strip of frames reads on its own.
"""

import numpy as np

#: One colour per robot (RGB), reused cyclically.
ROBOT_COLOURS = np.array([(214, 39, 40), (31, 119, 180), (44, 160, 44), (255, 127, 14), (148, 103, 189)], dtype=np.uint8)
BACKGROUND = np.array((245, 245, 245), dtype=np.uint8)
GRID_LINE = np.array((200, 200, 200), dtype=np.uint8)
BLOCKED = np.array((60, 60, 60), dtype=np.uint8)
BOARD = np.array((255, 255, 255), dtype=np.uint8)
INK = np.array((40, 40, 40), dtype=np.uint8)
ICON = np.array((120, 120, 120), dtype=np.uint8)
#: Pixels a grid cell takes in an ``rgb_array`` frame.
CELL = 64


class GridCanvas:
    """An RGB picture of a ``width`` x ``height`` grid whose top-left cell is ``origin``."""

    def __init__(self, width: int, height: int, origin: tuple[int, int] = (0, 0), cell: int = CELL):
        self.origin = origin
        self.cell = cell
        self.image = np.empty((height * cell, width * cell, 3), dtype=np.uint8)
        self.image[:] = BACKGROUND
        self.image[::cell, :] = GRID_LINE
        self.image[:, ::cell] = GRID_LINE

    def _box(self, x: int, y: int, inset: int) -> tuple[slice, slice]:
        px = (x - self.origin[0]) * self.cell
        py = (y - self.origin[1]) * self.cell
        return slice(py + inset, py + self.cell - inset), slice(px + inset, px + self.cell - inset)

    def fill(self, x: int, y: int, colour: np.ndarray, inset: int = 2) -> None:
        """Fill cell (x, y), leaving ``inset`` pixels of border."""
        self.image[self._box(x, y, inset)] = colour

    def ring(self, x: int, y: int, colour: np.ndarray, inset: int = 8, width: int = 5) -> None:
        """Draw a square outline inside cell (x, y) (a goal)."""
        rows, cols = self._box(x, y, inset)
        self.image[rows.start : rows.start + width, cols] = colour
        self.image[rows.stop - width : rows.stop, cols] = colour
        self.image[rows, cols.start : cols.start + width] = colour
        self.image[rows, cols.stop - width : cols.stop] = colour

    def dot(self, x: int, y: int, colour: np.ndarray, radius: float) -> None:
        """Draw a filled disc of ``radius`` pixels at the centre of cell (x, y)."""
        rows, cols = self._box(x, y, 0)
        yy, xx = np.mgrid[rows, cols]
        cy, cx = (rows.start + rows.stop - 1) / 2, (cols.start + cols.stop - 1) / 2
        inside = (yy - cy) ** 2 + (xx - cx) ** 2 <= radius**2
        self.image[yy[inside], xx[inside]] = colour


def ansi_grid(width: int, height: int, glyphs: dict[tuple[int, int], str], origin: tuple[int, int] = (0, 0)) -> str:
    """A text picture: one 2-character glyph a cell ('. ' where ``glyphs`` has none)."""
    rows = []
    for y in range(origin[1], origin[1] + height):
        rows.append(" ".join(glyphs.get((x, y), " .")[-2:].rjust(2) for x in range(origin[0], origin[0] + width)))
    return "\n".join(rows) + "\n"


# -- legend ----------------------------------------------------------------------------

#: A 5x7 bitmap font for the legends' words (upper case, digits), one string per row.
FONT = {
    " ": ["     "] * 7,
    "A": [" ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"],
    "B": ["#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### "],
    "D": ["#### ", "#   #", "#   #", "#   #", "#   #", "#   #", "#### "],
    "E": ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####"],
    "G": [" ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####"],
    "I": [" ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "],
    "K": ["#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #"],
    "L": ["#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####"],
    "M": ["#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #"],
    "N": ["#   #", "##  #", "# # #", "#  ##", "#   #", "#   #", "#   #"],
    "O": [" ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "],
    "R": ["#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #"],
    "S": [" ####", "#    ", "#    ", " ### ", "    #", "    #", "#### "],
    "T": ["#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "],
    "0": [" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "],
    "1": ["  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "],
    "2": [" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"],
    "3": ["#### ", "    #", "    #", " ### ", "    #", "    #", "#### "],
    "4": ["   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "],
}
_GLYPHS = {c: np.array([[ch == "#" for ch in row] for row in rows]) for c, rows in FONT.items()}
#: Text scale (font pixels per glyph pixel), character advance and legend row height.
SCALE = 2
ADVANCE = 6 * SCALE
ROW = 20
ICON_SIZE = 16

#: A legend entry: (icon, icon colour, label); icons "square" (filled), "ring", "dot",
#: "cell" (a filled cell with an outline, for board or masked nodes). A label may end in
#: ``{n}``: :func:`legend` then writes the robot numbers 0..n-1, each in its robot's colour.
LegendEntry = tuple[str, np.ndarray, str]


def draw_text(image: np.ndarray, x: int, y: int, text: str, colour: np.ndarray = INK) -> int:
    """Write ``text`` (characters of :data:`FONT`) with its top-left corner at pixel
    (x, y); return the x after it. ``ValueError`` names a character the font lacks."""
    for char in text:
        glyph = _GLYPHS.get(char.upper())
        if glyph is None:
            raise ValueError(f"the legend font has no {char!r}; it has {''.join(sorted(FONT))!r}")
        big = np.kron(glyph, np.ones((SCALE, SCALE), dtype=bool))
        h, w = big.shape
        image[y : y + h, x : x + w][big] = colour
        x += ADVANCE
    return x


def _icon(image: np.ndarray, x: int, y: int, kind: str, colour: np.ndarray) -> None:
    box = image[y : y + ICON_SIZE, x : x + ICON_SIZE]
    if kind == "square":
        box[3:-3, 3:-3] = colour
    elif kind == "ring":
        box[:3], box[-3:], box[:, :3], box[:, -3:] = colour, colour, colour, colour
    elif kind == "dot":
        yy, xx = np.mgrid[:ICON_SIZE, :ICON_SIZE]
        box[(yy - 7.5) ** 2 + (xx - 7.5) ** 2 <= 16] = colour
    elif kind == "cell":
        box[:, :] = GRID_LINE
        box[1:-1, 1:-1] = colour
    else:
        raise ValueError(f"icon must be one of 'square', 'ring', 'dot', 'cell', got {kind!r}")


def legend(entries: list[LegendEntry], width: int, robot_colours: np.ndarray = ROBOT_COLOURS) -> np.ndarray:
    """A band ``width`` pixels wide (wider if a label needs it) with one row per entry:
    its icon, then its label (``{n}`` at its end: the robot numbers 0..n-1, each in its
    robot's colour). Width and height are multiples of 16 (video encoders want that)
    when ``width`` is."""
    rows = []
    for kind, colour, label in entries:
        head, _, rest = label.partition("{")
        count = int(rest.split("}")[0]) if rest else 0
        rows.append((kind, colour, head, count))
    need = max(8 + ICON_SIZE + 8 + ADVANCE * (len(head) + 2 * count) for _, _, head, count in rows)
    height = -(-(ROW * len(rows) + 8) // 16) * 16
    band = np.empty((height, max(width, -(-need // 16) * 16), 3), dtype=np.uint8)
    band[:] = BACKGROUND
    band[0, :] = GRID_LINE
    for k, (kind, colour, head, count) in enumerate(rows):
        top = 6 + k * ROW
        _icon(band, 8, top, kind, colour)
        x = draw_text(band, 8 + ICON_SIZE + 8, top + 1, head)
        for i in range(count):
            x = draw_text(band, x, top + 1, f"{i} ", robot_colours[i % len(robot_colours)])
    return band


def with_legend(image: np.ndarray, entries: list[LegendEntry]) -> np.ndarray:
    """``image`` above :func:`legend` of ``entries`` (the narrower one padded on the right)."""
    band = legend(entries, image.shape[1])
    if band.shape[1] > image.shape[1]:
        padded = np.empty((image.shape[0], band.shape[1], 3), dtype=np.uint8)
        padded[:] = BACKGROUND
        padded[:, : image.shape[1]] = image
        image = padded
    return np.concatenate([image, band], axis=0)
