"""Plotting a mesh to a PNG file, elements coloured by quality.

Quads are filled by their element quality (paper eq. 14,
:func:`freemesh.geom.quality.element_quality`, range [0, 1]); triangles, which that measure
does not cover, are drawn hatched in light grey. In a mesh of several regions the interfaces
between them are drawn in thick red lines. Axes are y-up with equal aspect. The figure
is rendered by matplotlib's Agg canvas directly, without pyplot, so no display is needed and no
global figure state is touched (safe in threads).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure

from freemesh.geom.mesh import Mesh
from freemesh.geom.quality import element_quality
from freemesh.io.files import atomic_write

COLORBAR_LABEL = "element quality (eq. 14)"
_TRIANGLE_COLOUR = "0.82"
#: Above this many triangles the hatching is dropped: it would be an unreadable grey blur and
#: rendering each hatch pattern costs far more than a plain fill.
_MAX_HATCHED_TRIANGLES = 500


def plot_mesh(mesh: Mesh, path: str | Path, title: str | None = None) -> None:
    """Draw ``mesh`` into the PNG file ``path`` (written atomically).

    The default title names the method and domain from ``mesh.meta`` and counts the elements.
    One ``PolyCollection`` per element kind keeps a 10,000-element mesh to about a second.
    """
    p = Path(path)
    fig = _figure(mesh, title if title is not None else default_title(mesh))
    atomic_write(p, lambda tmp: fig.savefig(tmp, format="png", dpi=150))


def default_title(mesh: Mesh) -> str:
    """``"<method> on <domain>: Q quads, T triangles"`` from whatever of ``meta`` is present."""
    method = mesh.meta.get("method")
    domain = mesh.meta.get("domain")
    head = " on ".join(str(s) for s in (method, domain) if s)
    counts = f"{len(mesh.quads)} quads, {len(mesh.triangles)} triangles"
    return f"{head}: {counts}" if head else counts


def interface_edges(mesh: Mesh) -> np.ndarray:
    """Edges ``(E, 2)`` whose two quads are in different regions."""
    q = mesh.quads
    sides = np.stack([q.reshape(-1), np.roll(q, -1, axis=1).reshape(-1)], axis=1)
    key = np.sort(sides, axis=1)
    region = np.repeat(mesh.quad_region, 4)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, region = key[order], region[order]
    same = (key[1:] == key[:-1]).all(axis=1) & (region[1:] != region[:-1])
    return key[:-1][same]


def _figure(mesh: Mesh, title: str) -> Figure:
    nodes = mesh.nodes
    if len(nodes):
        lo, hi = nodes.min(axis=0), nodes.max(axis=0)
        span = np.maximum(hi - lo, 1e-300)
    else:
        lo, hi, span = np.zeros(2), np.ones(2), np.ones(2)
    # Size the canvas to the domain's aspect ratio (plus room for the colour bar), within limits.
    aspect = float(np.clip(span[1] / span[0], 0.2, 5.0))
    width = 8.0
    fig = Figure(figsize=(width, float(np.clip(width * aspect * 0.85 + 0.8, 3.0, 12.0))))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()

    n = max(mesh.n_elements, 1)
    # Thinner edges for denser meshes, so that the colours still show.
    lw = float(np.clip(6.0 / np.sqrt(n), 0.1, 0.8))

    quads = mesh.quad_points()
    coll = PolyCollection(
        quads,
        array=element_quality(quads) if len(quads) else np.zeros(0),
        cmap="viridis",
        edgecolors="black",
        linewidths=lw,
    )
    coll.set_clim(0.0, 1.0)
    ax.add_collection(coll)
    if len(mesh.triangles):
        hatched = len(mesh.triangles) <= _MAX_HATCHED_TRIANGLES
        ax.add_collection(
            PolyCollection(
                mesh.triangle_points(),
                facecolors=_TRIANGLE_COLOUR,
                edgecolors="black",
                linewidths=lw,
                hatch="///" if hatched else None,
            )
        )
    if mesh.quad_region is not None:
        ax.add_collection(
            LineCollection(nodes[interface_edges(mesh)], colors="red", linewidths=4 * lw + 0.5)
        )

    margin = 0.02 * span
    ax.set_xlim(lo[0] - margin[0], hi[0] + margin[0])
    ax.set_ylim(lo[1] - margin[1], hi[1] + margin[1])
    ax.set_aspect("equal")
    ax.set_title(title)
    cbar = fig.colorbar(coll, ax=ax, shrink=0.8)
    cbar.set_label(COLORBAR_LABEL)
    fig.tight_layout()
    return fig
