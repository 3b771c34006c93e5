"""Reference numpy evaluations of what the adapter computes in compiled kernels (for tests)."""

from __future__ import annotations

import numpy as np

from adapter.mapping.tps import TPSMap


class NumpyTPS:
    """The TPS map evaluated by the numpy formulas (the reference of the compiled kernels)."""

    def __init__(self, m: TPSMap) -> None:
        self.m, self.dim = m, m.dim

    def _r2(self, P):
        D = np.asarray(P, float)[..., None, : self.dim] - self.m.source
        return D, np.einsum("...nd,...nd->...n", D, D)

    def map(self, P):
        P = np.asarray(P, float)
        D, r2 = self._r2(P)
        phi = np.sqrt(r2) if self.m.kernel == "r" else 0.5 * r2 * np.log(np.where(r2 > 0, r2, 1))
        out = P.copy()
        out[..., : self.dim] = phi @ self.m.weights + P[..., : self.dim] @ self.m.linear \
            + self.m.offset
        return out

    def jacobian(self, P):
        P = np.asarray(P, float)
        D, r2 = self._r2(P)
        safe = np.where(r2 > 0, r2, 1.0)
        g = 1 / np.sqrt(safe) if self.m.kernel == "r" else np.log(safe) + 1
        g = np.where(r2 > 0, g, 0.0)[..., None] * D
        J = np.tile(np.eye(3), P.shape[:-1] + (1, 1))
        d = self.dim
        J[..., :d, :d] = np.einsum("...nb,na->...ab", g, self.m.weights) + self.m.linear.T
        return J
