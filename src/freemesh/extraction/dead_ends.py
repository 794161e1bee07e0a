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

A vertex is named by its node (a node a cut line visits twice is dead or alive at both
visits: the later cut that revives one is as near the other). Two kinds are kept apart: dead
under the first pass's quality floor, and dead even to the full search, which tries more
candidates with no floor. Both are kept as a flag per node id, which
:meth:`freemesh.extraction.front.Front.lowest_vertices` takes as its ``skip``, so passing over
them costs nothing per step however many there are.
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
        #: Per node id: dead to the first pass (``floor``) / to the full search too (``full``).
        self.floor = np.zeros(256, dtype=bool)
        self.full = np.zeros(256, dtype=bool)
        # One row per dead node: node id, x, y, reach.
        self._nodes = np.empty(0, dtype=np.int64)
        self._where = np.empty((0, 3))

    def __len__(self) -> int:
        return len(self._nodes)

    def skip(self, full: bool) -> np.ndarray | None:
        """The flags a pass should pass over (None when nothing is dead)."""
        if not len(self._nodes):
            return None
        return self.full if full else self.floor

    def mark(self, front: Front, v: Vertex, full: bool, unit: float, point: np.ndarray) -> None:
        """Remember ``v`` as dead; ``unit`` and ``point`` are the local unit and the policy's
        local point of its candidates."""
        lp = front.loops[v[0]]
        n, i = len(lp), v[1]
        node = int(lp.ids[i])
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
        if node >= len(self.floor):
            size = max(2 * len(self.floor), node + 1)
            self.floor = np.concatenate([self.floor, np.zeros(size - len(self.floor), bool)])
            self.full = np.concatenate([self.full, np.zeros(size - len(self.full), bool)])
        self.floor[node] = True
        self.full[node] |= full
        self._nodes = np.append(self._nodes, node)
        row = [[float(p0[0]), float(p0[1]), REACH_MARGIN * reach]]
        self._where = np.concatenate([self._where, row])

    def touch(self, quad: np.ndarray) -> None:
        """A cut made ``quad``: every vertex it may have changed is alive again."""
        if not len(self._nodes):
            return
        lo, hi = quad.min(axis=0), quad.max(axis=0)
        x, y, r = self._where[:, 0], self._where[:, 1], self._where[:, 2]
        dx = np.maximum(np.maximum(lo[0] - x, x - hi[0]), 0.0)
        dy = np.maximum(np.maximum(lo[1] - y, y - hi[1]), 0.0)
        near = dx * dx + dy * dy <= r * r
        if near.any():
            gone = self._nodes[near]
            self.floor[gone] = False
            self.full[gone] = False
            keep = ~np.isin(self._nodes, gone)
            self._nodes, self._where = self._nodes[keep], self._where[keep]

    def clear(self) -> None:
        self.floor[:] = False
        self.full[:] = False
        self._nodes = self._nodes[:0]
        self._where = self._where[:0]
