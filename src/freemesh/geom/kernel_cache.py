"""Telling a user that the compiled kernels (:mod:`freemesh.geom.compiled`) are being compiled:
the first mesh after an install or an update compiles them for a minute or two, which should
not pass in silence.

Whether they are compiled is read from a marker file beside numba's cache, named after the
kernels' stamp and written once a meshing under that stamp has finished (a kernel that only a
rare path calls may still compile later, in a second or so). Nothing here compiles anything.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path

#: What the note says a cold compile takes (measured on 2 cores: 122 s alone with the compiled
#: step loop; before it, 74 s alone and 121 s with other work beside it).
USUAL_COMPILE = "about one to two minutes"


def _marker() -> Path | None:
    """The marker of the current stamp, in the folder numba caches the kernels in (None when
    numba caches nothing, e.g. with ``NUMBA_DISABLE_JIT``)."""
    from freemesh.geom import compiled

    cache = getattr(compiled.quad_quality, "_cache", None)
    folder = getattr(cache, "_cache_path", None)
    return None if folder is None else Path(folder) / f"freemesh-{compiled._STAMP[:16]}.ready"


def compiled_already() -> bool:
    """Whether a meshing has finished with the kernels of this version (nothing to compile)."""
    marker = _marker()
    return marker is None or marker.exists()


@contextlib.contextmanager
def compile_announced(stream=None) -> Iterator[None]:
    """Around a meshing: one line on ``stream`` (standard error) first when the kernels will
    compile, and the marker written once it has finished."""
    if compiled_already():
        yield
        return
    print(
        "note: compiling FreeMesh's meshing kernels for this machine, once after an install "
        f"or an update ({USUAL_COMPILE}); later runs start in about a second",
        file=stream or sys.stderr,
        flush=True,
    )
    yield
    marker = _marker()
    with contextlib.suppress(OSError):  # a read-only cache: the note shows again, no harm
        marker.touch()
