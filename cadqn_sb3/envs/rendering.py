"""Small grid pictures for the games' ``ansi`` and ``rgb_array`` render modes (numpy only)."""

import numpy as np

#: One colour per robot (RGB), reused cyclically.
ROBOT_COLOURS = np.array(
    [(214, 39, 40), (31, 119, 180), (44, 160, 44), (255, 127, 14), (148, 103, 189)], dtype=np.uint8
)
BACKGROUND = np.array((245, 245, 245), dtype=np.uint8)
GRID_LINE = np.array((200, 200, 200), dtype=np.uint8)
BLOCKED = np.array((60, 60, 60), dtype=np.uint8)
BOARD = np.array((255, 255, 255), dtype=np.uint8)


class GridCanvas:
    """An RGB picture of a ``width`` x ``height`` grid whose top-left cell is ``origin``."""

    def __init__(self, width: int, height: int, origin: tuple[int, int] = (0, 0), cell: int = 32):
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

    def fill(self, x: int, y: int, colour: np.ndarray, inset: int = 1) -> None:
        """Fill cell (x, y), leaving ``inset`` pixels of border."""
        self.image[self._box(x, y, inset)] = colour

    def ring(self, x: int, y: int, colour: np.ndarray, inset: int = 4, width: int = 3) -> None:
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
