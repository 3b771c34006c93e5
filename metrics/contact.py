"""Contact preservation: does the avatar touch the paired remote object when the user touches
the local one (precision, recall), and how far is it from the contact during contact (m).

Contacts are per frame and key joint (root, lhand, rhand, lfoot, rfoot), as object indices
(F, 5) int with -1 for "no furniture contact". A geometric contact is a key joint whose geoms
are within ``CONTACT_DIST_M`` (2 cm) of an object's surface (penetration included).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from metrics.defined import ratio

CONTACT_DIST_M = 0.02


def contacts_from_distance(dist: np.ndarray, thresh: float = CONTACT_DIST_M) -> np.ndarray:
    """(F, 5) index of the nearest object when its signed distance is < ``thresh``, else -1.

    ``dist`` (F, 5, n_objects) signed distances of key joints to each object (m).
    """
    d = np.asarray(dist, dtype=float)
    if d.shape[-1] == 0:
        return np.full(d.shape[:-1], -1, dtype=int)
    near = d.argmin(axis=-1)
    dmin = np.take_along_axis(d, near[..., None], axis=-1)[..., 0]
    return np.where(dmin < thresh, near, -1)


def contacts_from_labels(labels: Sequence[Sequence[str]] | np.ndarray,
                         object_names: Sequence[str]) -> np.ndarray:
    """(F, 5) object indices from per-frame label names ('' / 'floor' / unknown -> -1)."""
    lut = {n: i for i, n in enumerate(object_names)}
    arr = np.asarray(labels, dtype=object)
    return np.vectorize(lambda s: lut.get(str(s), -1), otypes=[int])(arr).reshape(arr.shape)


def contact_scores(reference: np.ndarray, test: np.ndarray) -> dict[str, float | None]:
    """Precision and recall of ``test`` contacts against ``reference`` (both (F, 5) indices).

    recall = |{(t,k): ref >= 0, test = ref}| / |{ref >= 0}|;
    precision = |{(t,k): test >= 0, test = ref}| / |{test >= 0}|; both in [0, 1], unitless.
    An empty denominator gives None (undefined, printed "n/a"), never a perfect score: recall
    with no reference contact, precision when ``test`` claims none. ``n_reference`` and
    ``n_test`` count the frame-joint pairs.
    """
    ref = np.asarray(reference)
    tst = np.asarray(test)
    hit = (ref >= 0) & (tst == ref)
    n_ref, n_tst = int((ref >= 0).sum()), int((tst >= 0).sum())
    return {"precision": ratio(float(hit.sum()), n_tst),
            "recall": ratio(float(hit.sum()), n_ref),
            "n_reference": float(n_ref), "n_test": float(n_tst)}


def contact_error(reference: np.ndarray, dist: np.ndarray | None = None,
                  pos: np.ndarray | None = None, targets: np.ndarray | None = None
                  ) -> float | None:
    """Mean error (m) over reference contacts (t, k) with object c = reference[t, k].

    With ``targets`` (F, 5, 3) and key-joint positions ``pos`` (F, 5, 3): mean |pos - target|
    (distance to the F_O contact target). Otherwise mean |dist[t, k, c]| from the signed
    distances (F, 5, n_objects) to the object surface. None (undefined) when there is no
    reference contact (or no finite target).
    """
    ref = np.asarray(reference)
    t, k = np.nonzero(ref >= 0)
    if t.size == 0:
        return None
    if targets is not None and pos is not None:
        err = np.linalg.norm(np.asarray(pos)[t, k] - np.asarray(targets)[t, k], axis=-1)
        err = err[np.isfinite(err)]
        return float(err.mean()) if err.size else None
    if dist is None:
        raise ValueError("contact_error needs dist, or pos and targets")
    return float(np.abs(np.asarray(dist)[t, k, ref[t, k]]).mean())
