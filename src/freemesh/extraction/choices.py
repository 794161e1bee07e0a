"""The search's choices recorded while meshing (expert iteration's data,
:mod:`freemesh.learn.expert`): one :class:`Choice` per cut, and the ones the finished (or
stuck) front still holds."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from freemesh.extraction.front import Front


@dataclass(frozen=True)
class Choice:
    """One cut chosen by the search: the element's index in the front, ``S_t`` at its
    reference vertex, the rule, and the rule's output point in the frame the policy's point is
    read in (eq. 13's, its unit pulled by the size field): what the policy would have had to
    propose for its own first proposal to be the one cut (expert iteration's target)."""

    element: int
    state: np.ndarray
    rule: int
    point: np.ndarray
    quality: float
    #: The element's node ids in the front (which cut it is, while the front changes).
    nodes: tuple[int, ...] = ()


def kept_choices(front: Front, recorded: list) -> list:
    """The recorded :class:`Choice` s whose quads ``front`` still holds, in its element order,
    ``element`` their index there: a quad cut again after its undo is its last record (its new
    nodes may take the ids of the old ones)."""
    last = {c.nodes: c for c in recorded}
    return [
        replace(last[tuple(q)], element=e)
        for e, q in enumerate(front.elements)
        if tuple(q) in last
    ]
