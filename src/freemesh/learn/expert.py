"""Expert iteration: the search's choices as samples, so that the policy learns to propose what
the search keeps.

The mesher with ``choose: best`` weighs the policy's proposal against the other candidates
(connections, rings of points round the prediction) and cuts the best by its score. A policy
trained on the cuts the search made proposes them itself the next time: its own proposal is
then what the search keeps, and the search, started from a better guess, looks further. Round
after round (:mod:`freemesh.learn.evolve`, ``teacher: search``) the policy moves towards the
search's choices, and the search towards the score's optimum.

A sample is one kept cut (:class:`freemesh.extraction.choices.Choice`): ``S_t`` at its reference
vertex (eq. 13's frame), the rule, and the rule's output corner in the frame the mesher read
the policy's point in (its unit pulled by the size field), the columns of
:mod:`freemesh.learn.experience`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from freemesh.extraction.state import STATE_COLUMNS
from freemesh.learn.experience import COLUMNS


def choice_samples(
    choices: list, source: str, rules: tuple[int, ...] = (0, 1, 2, 3)
) -> pd.DataFrame:
    """One sample per kept choice whose rule is in ``rules``; ``element`` is the cut's index in
    the mesh's history (the held-out split keeps each cut on one side)."""
    kept = [c for c in choices if c.rule in rules]
    if not kept:
        return pd.DataFrame(columns=COLUMNS)
    frame = pd.DataFrame(np.stack([c.state for c in kept]), columns=STATE_COLUMNS)
    frame["type"] = np.array([c.rule for c in kept], dtype=np.int64)
    points = np.stack([c.point for c in kept])
    frame["x"], frame["y"] = points[:, 0], points[:, 1]
    frame["source"] = source
    frame["element"] = np.array([c.element for c in kept], dtype=np.int64)
    frame["quality"] = np.array([c.quality for c in kept])
    frame["removed"] = 0
    return frame
