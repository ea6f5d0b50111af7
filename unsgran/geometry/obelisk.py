"""The obstacle of the paper's problem IV: a truncated pyramid ("obelisk") on the plane.

Vollmöller (2004) section 4.2 gives the ground face x ∈ [0.465, 0.535] × y ∈ [-0.035,
0.035], the top face x ∈ [0.476, 0.523] × y ∈ [-0.023, 0.023] and the height 0.6. The text
also says "centre (0.2, 0)", but both faces are centred near (0.5, 0); we take the faces
as the geometry. Coordinates are in parameter space: s along the chute, y across [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Rect = tuple[float, float, float, float]  # s_min, s_max, y_min, y_max [m]


@dataclass(frozen=True)
class Frustum:
    """A truncated pyramid with rectangular ground and top faces and planar side faces.

    Attributes
    ----------
    ground : (s_min, s_max, y_min, y_max) of the ground face [m].
    top : (s_min, s_max, y_min, y_max) of the top face [m], strictly inside ``ground``.
    height : height of the top face above the ground face [m].
    """

    ground: Rect
    top: Rect
    height: float

    def __post_init__(self) -> None:
        g, t = self.ground, self.top
        inside = g[0] < t[0] < t[1] < g[1] and g[2] < t[2] < t[3] < g[3]
        if not inside or self.height <= 0.0:
            raise ValueError(f"top face {t} must lie strictly inside ground face {g}")

    @property
    def ground_perimeter(self) -> float:
        """Perimeter of the ground face [m]."""
        g = self.ground
        return 2.0 * ((g[1] - g[0]) + (g[3] - g[2]))

    def ground_corners(self) -> np.ndarray:
        """Ground-face corners (s, y), counter-clockwise from (s_min, y_min) [m]."""
        return _corners(self.ground)

    def top_corners(self) -> np.ndarray:
        """Top-face corners (s, y), counter-clockwise from (s_min, y_min) [m]."""
        return _corners(self.top)

    def height_above(self, s: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Height of the frustum's surface above the bed at (s, y) [m]; 0 outside.

        The frustum is convex, so its surface is the lowest of its face planes: each side
        face holds one ground edge (height 0) and the parallel top edge (full height).
        """
        g, t = self.ground, self.top
        s, y = np.asarray(s, float), np.asarray(y, float)
        rise = np.minimum.reduce(
            [
                (s - g[0]) / (t[0] - g[0]),
                (g[1] - s) / (g[1] - t[1]),
                (y - g[2]) / (t[2] - g[2]),
                (g[3] - y) / (g[3] - t[3]),
            ]
        )
        return self.height * np.clip(rise, 0.0, 1.0)


def _corners(r: Rect) -> np.ndarray:
    return np.array([[r[0], r[2]], [r[1], r[2]], [r[1], r[3]], [r[0], r[3]]])


#: The obelisk of problem IV.
PAPER_OBELISK = Frustum(ground=(0.465, 0.535, -0.035, 0.035), top=(0.476, 0.523, -0.023, 0.023), height=0.6)
