"""Support wrench polytopes of every part for a batch of twists (Section IV and beyond).

One question, interchangeable answers: "the corners of each part's support wrench polytope
for these twists", in the wrench cone's normalized coordinates (cone.py), shape
``(N, n, 3, K)``. Each part picks its model (``Part.support_model``):

* ``paper`` (:mod:`.paper`): Section IV's 8 corners over the disk of radius r;
* ``footprint`` (:mod:`.footprint`): a proven outer polytope (24 corners) of the exact set
  of support wrenches over the part's support area (its polygon, a ``support_area`` polygon
  or the disk), docs/derivations.md Section 4.

Parts with fewer corners repeat their first one (a repeated corner changes no hull), so
``labels``, ``control_set`` and ``uniqueness`` never learn which model answered.
"""

from __future__ import annotations

import numpy as np

from ..model import Assembly
from ..twist import as_twists
from .footprint import N_FOOTPRINT_CORNERS, footprint_corners, footprint_support_values
from .paper import (
    DISK_MARGIN,
    N_CORNERS,
    alpha_min,
    cm_support_corners,
    dipod_corners,
    inside_support_disk,
    support_corners,
    translation_support_wrenches,
)
from .paper import normalized_support_corners as paper_normalized_corners

__all__ = [
    "DISK_MARGIN", "N_CORNERS", "N_FOOTPRINT_CORNERS", "alpha_min", "cm_support_corners",
    "dipod_corners", "footprint_corners", "inside_support_disk", "n_corners",
    "normalized_support_corners", "paper_normalized_corners", "support_corners",
    "support_values",
    "translation_support_wrenches",
]


def n_corners(assembly: Assembly) -> int:
    """K, the corners per part of :func:`normalized_support_corners` for this assembly."""
    if all(p.support_model == "paper" for p in assembly.parts):
        return N_CORNERS
    return N_FOOTPRINT_CORNERS


def normalized_support_corners(assembly: Assembly, twists) -> np.ndarray:
    """Corners of every part's support wrench polytope in normalized units (the wrench
    cone's coordinates): per part ``(f_x / f_max, f_y / f_max, tau_cm / (f_max r))``,
    ``(N, n, 3, K)`` with K from :func:`n_corners`.

    With mass or support-friction intervals (``Assembly.force_scales``), each part's set is
    ``conv(s_lo W u s_hi W)`` = the union of ``s W`` over ``s in [s_lo, s_hi]``
    (docs/derivations.md Section 5): the corners scaled by both ends, 2K in all."""
    X = _corners(assembly, as_twists(twists))
    sc = assembly.force_scales
    if sc is None:
        return X
    return np.concatenate([X * sc[None, :, 0, None, None], X * sc[None, :, 1, None, None]],
                          axis=3)


def _corners(assembly: Assembly, t: np.ndarray) -> np.ndarray:
    K = n_corners(assembly)
    if K == N_CORNERS:
        return paper_normalized_corners(assembly, t)
    out = np.empty((len(t), assembly.n_parts, 3, K))
    paper_parts = [i for i, p in enumerate(assembly.parts) if p.support_model == "paper"]
    if paper_parts:
        pc = paper_normalized_corners(assembly, t)
        for i in paper_parts:
            out[:, i, :, :N_CORNERS] = pc[:, i]
            out[:, i, :, N_CORNERS:] = pc[:, i, :, :1]
    for i, p in enumerate(assembly.parts):
        if p.support_model == "footprint":
            out[:, i] = footprint_corners(assembly, i, t)
    return out


class SupportValues:
    """Direct upper bounds of the normalized support function of the parts whose model gives
    them (``footprint``), for fixed twists: ``values(i, U)`` -> (N, len(U)). ``parts``: the
    parts it answers for (the others' values come from their corners)."""

    def __init__(self, assembly: Assembly, twists: np.ndarray, parts: tuple[int, ...]):
        self.assembly = assembly
        self.twists = twists
        self.parts = parts

    def subset(self, index) -> SupportValues:
        """The same bounds for the twists ``twists[index]``."""
        return SupportValues(self.assembly, self.twists[index], self.parts)

    def __call__(self, i: int, U) -> np.ndarray:
        h = footprint_support_values(self.assembly, i, self.twists, U)
        sc = self.assembly.force_scales
        if sc is None:
            return h
        # support function of conv(s_lo W u s_hi W): max(s_lo h, s_hi h)
        return np.maximum(sc[i, 0] * h, sc[i, 1] * h)


def support_values(assembly: Assembly, twists) -> SupportValues | None:
    """The direct support-function bounds for these twists, or None when every part uses the
    paper's model (whose corners are its polytope)."""
    parts = tuple(i for i, p in enumerate(assembly.parts) if p.support_model == "footprint")
    return SupportValues(assembly, as_twists(twists), parts) if parts else None
