"""Front vertices where no quad was acceptable, remembered until the front changes near them.

On a large domain a few vertices (a narrow gap between fronts, a corner two fronts have left
sharp) have no acceptable candidate for hundreds of steps; they have the least angles, so the
search tried them first at every step and spent most of its validity checks there (measured on
D8 refined x4: 14 vertices took 86 % of 1.0 M checks). Whether a vertex has an acceptable
candidate depends only on its own loop within the candidates' reach: the policy's state (fan
points within 3 ``|P_0 P_r1|``), the quads it proposes (its point and the rings round it,
connections within two local sizes) and the front they are checked against. So a vertex found
dead stays dead until a cut lands within that reach, or until anything else reshapes the front
(undo, closures, absorbs, quadrangulation: :meth:`DeadEnds.clear`).

A vertex is named by its node and its two neighbours' (a node a cut line visits twice is two
vertices). Two kinds are kept apart: dead under the first pass's quality floor, and dead even
to the full search, which tries more candidates with no floor.
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.extraction.front import Front, Vertex

#: Margin on the candidates' reach: the validity tests look a clearance beyond the quad.
REACH_MARGIN = 1.25


class DeadEnds:
    """The dead vertices of one meshing pass, with the centre and radius of their reach."""

    def __init__(self) -> None:
        self._dead: dict[tuple[bool, int, int, int], tuple[float, float, float]] = {}

    @staticmethod
    def _key(front: Front, v: Vertex, full: bool) -> tuple[bool, int, int, int]:
        lp = front.loops[v[0]]
        n, i = len(lp), v[1]
        return (full, int(lp.ids[(i - 1) % n]), int(lp.ids[i]), int(lp.ids[(i + 1) % n]))

    def __len__(self) -> int:
        return len(self._dead)

    def is_dead(self, front: Front, v: Vertex, full: bool) -> bool:
        """Whether ``v`` was found dead to this pass (a vertex dead to the full search is dead
        to the first pass too)."""
        if not self._dead:
            return False
        return self._key(front, v, True) in self._dead or (
            not full and self._key(front, v, False) in self._dead
        )

    def mark(self, front: Front, v: Vertex, full: bool, unit: float, point: np.ndarray) -> None:
        """Remember ``v`` as dead; ``unit`` and ``point`` are the local unit and the policy's
        local point of its candidates."""
        lp = front.loops[v[0]]
        n, i = len(lp), v[1]
        p0 = lp.pts[i]
        edges = [
            math.dist(lp.pts[(i + a) % n], lp.pts[(i + a + 1) % n]) for a in (-2, -1, 0, 1)
        ]
        reach = max(
            3.0 * edges[2],
            edges[0] + edges[1],
            edges[2] + edges[3],
            unit * (math.hypot(point[0], point[1]) + 0.6),
            2.0 * unit,
        )
        self._dead[self._key(front, v, full)] = (float(p0[0]), float(p0[1]), REACH_MARGIN * reach)

    def touch(self, quad: np.ndarray) -> None:
        """A cut made ``quad``: every vertex it may have changed is alive again."""
        if not self._dead:
            return
        lo_x, lo_y = float(quad[:, 0].min()), float(quad[:, 1].min())
        hi_x, hi_y = float(quad[:, 0].max()), float(quad[:, 1].max())
        for key, (x, y, r) in list(self._dead.items()):
            dx = max(lo_x - x, 0.0, x - hi_x)
            dy = max(lo_y - y, 0.0, y - hi_y)
            if dx * dx + dy * dy <= r * r:
                del self._dead[key]

    def clear(self) -> None:
        self._dead.clear()
