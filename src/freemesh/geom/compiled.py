"""Compiled (numba) code of the package: a cached-kernel decorator whose cache follows every
compiled module, and the geometry of one quad for scalars.

numba stamps a function's on-disk cache with the function's own file alone, so a function that
calls (or inlines) one from another file would keep running the old code after an edit there.
:func:`kernel` stamps the caches of all the functions it makes with the files of
:data:`KERNEL_FILES` together: an edit to any of them recompiles them all once (about half a
minute, the cold start), and a process that finds the cache fresh loads it (a fraction of a
second, most of it numba's own start-up on its first call). Every compiled function of the
package is a :func:`kernel` (a test checks that the files that define one are listed).
"""

from __future__ import annotations

import contextlib
import hashlib
import pickle
from pathlib import Path

import numba as nb
import numpy as np
from numba.core import caching
from numba.core.registry import CPUDispatcher

#: The files (relative to the package) whose compiled functions call each other: one stamp.
KERNEL_FILES = (
    "geom/compiled.py",
    "geom/planar.py",
    "geom/quality.py",
    "geom/sizefield.py",
    "extraction/fan.py",
    "extraction/kernels.py",
    "extraction/validity_kernels.py",
    "extraction/candidate_kernels.py",
    "extraction/step_kernels.py",
    "extraction/step_state.py",
    "extraction/cleanup_kernels.py",
    "extraction/cleanup_search.py",
    "extraction/smoothing.py",
    "extraction/worst_quads.py",
)

DEG = 180.0 / np.pi


def kernels_stamp() -> str:
    """The sha256 of the kernel files together."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parents[1]
    for name in KERNEL_FILES:
        digest.update((package / name).read_bytes())
    return digest.hexdigest()


_STAMP = kernels_stamp()


def _stamped_cache():
    """numba's function cache with its locators' source stamp replaced by :data:`_STAMP`."""

    class Stamped:
        def get_source_stamp(self):
            return _STAMP

    bases = (
        caching.UserProvidedCacheLocator,  # NUMBA_CACHE_DIR
        caching.InTreeCacheLocator,  # __pycache__ beside the file
        caching.UserWideCacheLocator,  # the user's cache, when that is read-only
    )
    locators = [type(f"Stamped{b.__name__}", (Stamped, b), {}) for b in bases]
    impl = type("StampedImpl", (caching.CompileResultCacheImpl,), {"_locator_classes": locators})

    class StampedCache(caching.FunctionCache):
        _impl_class = impl

        def load_overload(self, sig, target_context):
            # numba unpickles a cache index before it compares its stamp, so an index written
            # by another version of the package, whose types have since moved or been renamed,
            # raises instead of missing: it is stale whatever it says, and removed (the
            # function is compiled anew and the index rewritten).
            try:
                return super().load_overload(sig, target_context)
            except (AttributeError, ImportError, EOFError, TypeError, pickle.UnpicklingError):
                with contextlib.suppress(OSError):
                    Path(self._cache_file._index_path).unlink()
                return None

    return StampedCache


_CACHE = _stamped_cache()


def kernel(fn=None, **options):
    """``numba.njit`` (with ``options``) and an on-disk cache stamped by :data:`_STAMP`."""

    def wrap(f):
        dispatcher = nb.njit(**options)(f)
        if isinstance(dispatcher, CPUDispatcher):  # not under NUMBA_DISABLE_JIT
            dispatcher._cache = _CACHE(f)  # what Dispatcher.enable_caching does
        return dispatcher

    return wrap(fn) if fn is not None else wrap


# The geometry of one quad, for scalars: the formulas of freemesh.geom.planar.convex_mask and
# freemesh.geom.quality.element_quality (planar.quad_convex and quality.quad_quality take a
# (4, 2) array and call these).


@kernel
def quad_convex(x0, y0, x1, y1, x2, y2, x3, y3, min_sine):
    """Every corner turns left with sine above ``min_sine`` (:func:`convex_mask`)."""
    ex = (x1 - x0, x2 - x1, x3 - x2, x0 - x3)
    ey = (y1 - y0, y2 - y1, y3 - y2, y0 - y3)
    for j in range(4):
        px, py = ex[(j + 3) % 4], ey[(j + 3) % 4]
        qx, qy = ex[j], ey[j]
        cross = px * qy - py * qx
        norms = np.sqrt(px * px + py * py) * np.sqrt(qx * qx + qy * qy)
        if not cross > min_sine * norms:
            return False
    return True


@kernel
def quad_quality(x0, y0, x1, y1, x2, y2, x3, y3):
    """``eta_e`` of eq. 14 (:func:`element_quality`) of one counter-clockwise quad."""
    xs = (x0, x1, x2, x3)
    ys = (y0, y1, y2, y3)
    area = 0.0
    for j in range(4):
        area += xs[j] * ys[(j + 1) % 4] - xs[(j + 1) % 4] * ys[j]
    area *= 0.5
    if not area > 0.0:
        return 0.0
    root = np.sqrt(area)
    qe = 1.0
    qa = 1.0
    for j in range(4):
        nx, ny = xs[(j + 1) % 4] - xs[j], ys[(j + 1) % 4] - ys[j]
        px, py = xs[(j + 3) % 4] - xs[j], ys[(j + 3) % 4] - ys[j]
        length = np.sqrt(nx * nx + ny * ny)
        hi = max(length, root)
        qe *= min(length, root) / hi if hi > 0.0 else 0.0
        ang = np.arctan2(nx * py - ny * px, nx * px + ny * py)
        if ang < 0.0:
            ang += 2.0 * np.pi
        qa *= max(1.0 - abs(ang * DEG - 90.0) / 90.0, 0.0)
    return np.sqrt(qe**0.25 * qa**0.25)
