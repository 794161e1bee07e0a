"""The one lock round every use of Gmsh in the process (a process-wide singleton): the CAD
reader (:mod:`freemesh.io.cad`) and the baselines (:mod:`freemesh.assess.baselines`) hold it
from ``gmsh.initialize`` to ``gmsh.finalize``."""

from __future__ import annotations

import threading

GMSH_LOCK = threading.Lock()
