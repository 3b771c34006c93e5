"""Seat semantics from geom boxes: which geom is the seat and which part of its top is free.

Glossary: ``boxes`` (G, 2, 3) the lo/hi corners of each geom's bounding box in the object's own
frame (metres); ``lift`` the object frame's height above the floor (m).
"""

from __future__ import annotations

import numpy as np

SEAT_TOP_RANGE_M = (0.25, 0.65)  # a seat's top above the floor
SEAT_COVER_MIN_M = 0.05  # a block covering more of the seat than this is cut out of it
TIE = 0.01  # areas within 1 % count as equal


def seat_geom_index(boxes: np.ndarray, lift: float) -> int | None:
    """The geom with the largest horizontal area whose top is SEAT_TOP_RANGE_M above the
    floor; on a tie (within 1 %) the higher one (a cushion block on a base block of the same
    size). None if no geom qualifies."""
    best, key = None, (0.0, 0.0)
    for i, (lo, hi) in enumerate(boxes):
        a = float(np.prod(hi[:2] - lo[:2]))
        if not SEAT_TOP_RANGE_M[0] <= hi[2] + lift <= SEAT_TOP_RANGE_M[1] or a <= 1e-9:
            continue
        if best is None or a > key[0] * (1 + TIE) or (a >= key[0] * (1 - TIE)
                                                      and hi[2] > key[1] + 1e-6):
            best, key = i, (max(a, key[0]), float(hi[2]))
    return best


def free_seat_area(boxes: np.ndarray, seat: int) -> np.ndarray:
    """(2, 2) xy bounds (lo, hi) of the free part of geom ``seat``'s top face: minus every
    block that rises above it (the back and arms of a sofa built from solid blocks), each cut
    from the side it covers when it covers more than SEAT_COVER_MIN_M (the cut that keeps the
    larger rectangle)."""
    lo, hi = boxes[seat, 0, :2].copy(), boxes[seat, 1, :2].copy()
    top = boxes[seat, 1, 2]
    for j, (blo, bhi) in enumerate(boxes):
        if j == seat or bhi[2] < top + 0.02 or blo[2] > top + 0.5:
            continue
        olo, ohi = np.maximum(lo, blo[:2]), np.minimum(hi, bhi[:2])
        if np.any(ohi - olo <= 1e-9):
            continue
        cuts = []
        for ax in (0, 1):
            if ohi[ax] - olo[ax] < SEAT_COVER_MIN_M:
                continue
            for side in (0, 1):
                nlo, nhi = lo.copy(), hi.copy()
                if side == 0:
                    nlo[ax] = ohi[ax]
                else:
                    nhi[ax] = olo[ax]
                if np.all(nhi - nlo > 0.1):
                    cuts.append((float(np.prod(nhi - nlo)), nlo, nhi))
        if cuts:
            _, lo, hi = max(cuts, key=lambda c: c[0])
    return np.stack([lo, hi])
