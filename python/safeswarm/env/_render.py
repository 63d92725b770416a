"""``render_mode="rgb_array"``: the map drawn with numpy alone, looking down
the z axis: goals as grey squares, obstacles as black discs, agents as blue
discs (red while in collision) of radius r/2, so that two discs touch
exactly when the pair is at d = r."""

from __future__ import annotations

import numpy as np

#: Side of the square image [pixels], default 480.
SIZE = 480
#: Free space around what the map shows [m], default 1.
MARGIN_M = 1.0

WHITE = np.array([255, 255, 255], dtype=np.uint8)
GREY = np.array([170, 170, 170], dtype=np.uint8)
BLACK = np.array([30, 30, 30], dtype=np.uint8)
BLUE = np.array([40, 90, 200], dtype=np.uint8)
RED = np.array([220, 40, 40], dtype=np.uint8)


class Canvas:
    """A fixed square view [x0, x0 + side] × [y0, y0 + side] of the plane."""

    def __init__(self, points: np.ndarray) -> None:
        lo = points[:, :2].min(axis=0) - MARGIN_M
        hi = points[:, :2].max(axis=0) + MARGIN_M
        self.side = float(max(hi - lo))
        self.origin = lo
        self.scale = SIZE / self.side

    def pixels(self, xy: np.ndarray) -> np.ndarray:
        """Pixel (column, row) of each point, row 0 at the top."""
        c = (xy[:, :2] - self.origin) * self.scale
        return np.stack([c[:, 0], SIZE - 1 - c[:, 1]], axis=1)

    def draw(self, p: np.ndarray, goals: np.ndarray, obstacles: np.ndarray, hit: np.ndarray, r: float) -> np.ndarray:
        img = np.empty((SIZE, SIZE, 3), dtype=np.uint8)
        img[...] = WHITE
        rad = max(1.0, 0.5 * r * self.scale)
        for cx, cy in self.pixels(goals):
            square(img, cx, cy, 0.5 * rad, GREY)
        for cx, cy in self.pixels(obstacles):
            disc(img, cx, cy, rad, BLACK)
        for (cx, cy), h in zip(self.pixels(p), hit):
            disc(img, cx, cy, rad, RED if h else BLUE)
        return img


def window(c: float, half: float) -> tuple[int, int]:
    return max(0, int(np.floor(c - half))), min(SIZE, int(np.ceil(c + half)) + 1)


def disc(img: np.ndarray, cx: float, cy: float, rad: float, color: np.ndarray) -> None:
    (x0, x1), (y0, y1) = window(cx, rad), window(cy, rad)
    if x0 >= x1 or y0 >= y1:
        return
    ys, xs = np.ogrid[y0:y1, x0:x1]
    inside = (xs - cx) ** 2 + (ys - cy) ** 2 <= rad * rad
    img[y0:y1, x0:x1][inside] = color


def square(img: np.ndarray, cx: float, cy: float, half: float, color: np.ndarray) -> None:
    (x0, x1), (y0, y1) = window(cx, half), window(cy, half)
    img[y0:y1, x0:x1] = color
