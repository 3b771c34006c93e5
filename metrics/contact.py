"""Contact preservation: does the avatar touch the paired remote object when the user touches
the local one (precision, recall), and how far is it from the contact during contact (m).

Contacts are per frame and key joint (root, lhand, rhand, lfoot, rfoot), as object indices
(F, 5) int with -1 for "no furniture contact". A geometric contact is a key joint whose geoms
are within ``CONTACT_DIST_M`` (2 cm) of an object's surface (penetration included).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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


def contact_scores(reference: np.ndarray, test: np.ndarray) -> dict[str, float]:
    """Precision and recall of ``test`` contacts against ``reference`` (both (F, 5) indices).

    recall = |{(t,k): ref >= 0, test = ref}| / |{ref >= 0}|;
    precision = |{(t,k): test >= 0, test = ref}| / |{test >= 0}|.
    An empty denominator gives 1.0 (nothing to miss / nothing claimed wrongly); ``n_reference``
    and ``n_test`` (frame-joint pairs) tell whether the score is vacuous.
    """
    ref = np.asarray(reference)
    tst = np.asarray(test)
    hit = (ref >= 0) & (tst == ref)
    n_ref, n_tst = int((ref >= 0).sum()), int((tst >= 0).sum())
    return {"precision": float(hit.sum() / n_tst) if n_tst else 1.0,
            "recall": float(hit.sum() / n_ref) if n_ref else 1.0,
            "n_reference": float(n_ref), "n_test": float(n_tst)}


def contact_error(reference: np.ndarray, dist: np.ndarray | None = None,
                  pos: np.ndarray | None = None, targets: np.ndarray | None = None) -> float:
    """Mean error (m) over reference contacts (t, k) with object c = reference[t, k].

    With ``targets`` (F, 5, 3) and key-joint positions ``pos`` (F, 5, 3): mean |pos - target|
    (distance to the F_O contact target). Otherwise mean |dist[t, k, c]| from the signed
    distances (F, 5, n_objects) to the object surface. 0.0 when there is no reference contact.
    """
    ref = np.asarray(reference)
    t, k = np.nonzero(ref >= 0)
    if t.size == 0:
        return 0.0
    if targets is not None and pos is not None:
        err = np.linalg.norm(np.asarray(pos)[t, k] - np.asarray(targets)[t, k], axis=-1)
        err = err[np.isfinite(err)]
        return float(err.mean()) if err.size else 0.0
    if dist is None:
        raise ValueError("contact_error needs dist, or pos and targets")
    return float(np.abs(np.asarray(dist)[t, k, ref[t, k]]).mean())
