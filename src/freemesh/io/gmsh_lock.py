"""The one lock round every use of Gmsh in the process (a process-wide singleton): the baselines
(:mod:`freemesh.assess.baselines`) hold it from ``gmsh.initialize`` to ``gmsh.finalize``. The
CAD reader (:mod:`freemesh.io.cad`) runs its Gmsh in a child process, so it needs none."""

from __future__ import annotations

import threading

GMSH_LOCK = threading.Lock()
