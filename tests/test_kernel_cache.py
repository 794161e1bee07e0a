"""The kernels' on-disk cache: an index another version of the package wrote is a miss."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys

CALL = """
import sys
from freemesh.geom import compiled
assert compiled.quad_convex(0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0)
print(compiled.quad_convex._cache._cache_file._index_path)
"""


def _call(cache_dir) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    return subprocess.run(
        [sys.executable, "-c", CALL], env=env, capture_output=True, text=True, timeout=300
    )


def test_an_index_naming_a_type_that_moved_is_compiled_anew(tmp_path):
    first = _call(tmp_path)
    assert first.returncode == 0, first.stderr
    index = first.stdout.strip().splitlines()[-1]
    with open(index, "rb") as f:
        version = pickle.load(f)
    # numba's header (its version) as it is, then a body naming a class that does not exist:
    # what an index holds after a kernel's argument type moved to another module
    with open(index, "wb") as f:
        pickle.dump(version, f, protocol=-1)
        f.write(b"cfreemesh.geom.compiled\nNoSuchType\n.")
    again = _call(tmp_path)
    assert again.returncode == 0, again.stderr
    with open(index, "rb") as f:  # rewritten: a readable index again
        assert pickle.load(f) == version
        stamp, overloads = pickle.loads(f.read())
    assert overloads
