"""Point mappings between two spaces (paper Sec. 4): thin-plate spline, affine, identity.

Glossary: ``S`` source control points (N, 3) in the local space, ``T`` their targets (N, 3) in the
remote space, ``P`` query points (M, 3), ``d`` the mapping's dimension (2 for the floor map F_P,
3 for an object map F_O). All three maps share ``map(P) -> (M, 3)``, ``jacobian(P) -> (M, 3, 3)``
(analytic, J[m, a, b] = d out_a / d p_b) and ``map_point(p (3,)) -> (3,)``.

A ``dim=2`` map uses only the (x, y) of its control points (heights zeroed, paper Sec. 4) and
keeps the query height: out_z = p_z, so its Jacobian has a unit (z, z) entry.

Fitting happens once, at construction; evaluation is one compiled pass over the N control
points per query point (``tps_map_into``, ``tps_jacobian_into``: numba, the same sums as the
numpy formulas in ``TPSMap``'s docstrings, without the (M, N, d) temporaries), nothing is rebuilt
per call.
"""

from __future__ import annotations

from typing import Literal, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from numba import njit

from adapter.errors import MappingError

Kernel = Literal["r2logr", "r"]
KERNELS: tuple[str, ...] = ("r2logr", "r")

# Relative tolerances of the degeneracy checks (fractions of the control points' extent).
DUPLICATE_TOL = 1e-9
FLAT_TOL = 1e-9


@runtime_checkable
class Mapping(Protocol):
    """What every environment mapping offers (TPS, affine, identity)."""

    dim: int

    def map(self, P: npt.ArrayLike) -> np.ndarray:
        """Map points (M, 3) -> (M, 3)."""
        ...

    def jacobian(self, P: npt.ArrayLike) -> np.ndarray:
        """Analytic Jacobians (M, 3, 3) at points (M, 3)."""
        ...

    def map_point(self, p: npt.ArrayLike) -> np.ndarray:
        """Map one point (3,) -> (3,), the per-frame fast path."""
        ...


def _label(name: str, kind: str, dim: int) -> str:
    return f"{kind} {dim}-D map" + (f" '{name}'" if name else "")


def _points(X: npt.ArrayLike, what: str, label: str) -> np.ndarray:
    A = np.asarray(X, dtype=float)
    if A.ndim != 2 or A.shape[1] not in (2, 3):
        raise MappingError(f"{label}: {what} control points have shape {A.shape}, expected (N, 3)")
    bad = np.flatnonzero(~np.isfinite(A).all(axis=1))
    if bad.size:
        raise MappingError(f"{label}: {what} control point {bad[0]} is not finite: {A[bad[0]]}")
    return A


def validate_control_points(
    source: npt.ArrayLike, target: npt.ArrayLike, dim: int, label: str
) -> tuple[np.ndarray, np.ndarray]:
    """Check and return (S, T) restricted to their first ``dim`` coordinates.

    Raises MappingError (one line) on NaN/inf, mismatched counts, fewer than dim + 1 points,
    duplicate source points, or sources that are collinear (dim 2) / coplanar (dim 3): the cases
    in which the TPS system (paper Eq. 1) or the affine fit is singular.
    """
    if dim not in (2, 3):
        raise MappingError(f"{label}: dim must be 2 or 3, got {dim}")
    S = _points(source, "source", label)
    T = _points(target, "target", label)
    if S.shape[1] < dim or T.shape[1] < dim:
        raise MappingError(f"{label}: control points have {S.shape[1]} coordinates, need {dim}")
    if len(S) != len(T):
        raise MappingError(f"{label}: {len(S)} source but {len(T)} target control points")
    S, T = np.ascontiguousarray(S[:, :dim]), np.ascontiguousarray(T[:, :dim])
    n = len(S)
    if n < dim + 1:
        raise MappingError(f"{label}: {n} control points, need at least {dim + 1}")
    extent = max(float(np.ptp(S, axis=0).max()), 1e-12)
    D = np.sqrt(((S[:, None, :] - S[None, :, :]) ** 2).sum(-1))
    D[np.diag_indices(n)] = np.inf
    i, j = np.unravel_index(int(np.argmin(D)), D.shape)
    if D[i, j] <= DUPLICATE_TOL * extent:
        i, j = min(i, j), max(i, j)
        raise MappingError(
            f"{label}: source control points {i} and {j} coincide at {np.round(S[i], 6).tolist()}"
        )
    sv = np.linalg.svd(S - S.mean(axis=0), compute_uv=False)
    if sv[-1] <= FLAT_TOL * sv[0]:
        shape = "collinear" if dim == 2 else "coplanar"
        raise MappingError(
            f"{label}: the {n} source control points are {shape} "
            f"(singular values {np.array2string(sv, precision=3)})"
        )
    return S, T


class TPSMap:
    """Thin-plate spline from source to target control points (paper Eq. 1-2, Bookstein 1989).

    f(p) = sum_i w_i phi(|p - s_i|) + a_0 + A^T p, with phi(r) = r^2 ln r (phi(0) = 0; the
    paper's kernel, in 2-D and 3-D) or phi(r) = r (``kernel="r"``, the 3-D biharmonic). The
    weights solve [Phi + alpha I, P; P^T, 0] [w; a] = [T; 0], P = [1, s_i^T]; alpha = 0 gives
    an interpolating spline (the paper's choice), alpha > 0 smooths.
    """

    def __init__(
        self,
        source: npt.ArrayLike,
        target: npt.ArrayLike,
        dim: int = 3,
        alpha: float = 0.0,
        kernel: Kernel = "r2logr",
        name: str = "",
    ) -> None:
        label = _label(name, "TPS", dim)
        if kernel not in KERNELS:
            raise MappingError(f"{label}: unknown kernel {kernel!r}, expected one of {KERNELS}")
        if not np.isfinite(alpha) or alpha < 0:
            raise MappingError(f"{label}: smoothing alpha must be >= 0, got {alpha}")
        S, T = validate_control_points(source, target, dim, label)
        n = len(S)
        self.dim, self.alpha, self.kernel, self.name = dim, float(alpha), kernel, name
        self.source, self.target = S, T
        A = np.zeros((n + dim + 1, n + dim + 1))
        A[:n, :n] = self._phi(((S[:, None, :] - S[None, :, :]) ** 2).sum(-1))
        A[:n, :n] += self.alpha * np.eye(n)
        A[:n, n] = A[n, :n] = 1.0
        A[:n, n + 1 :] = S
        A[n + 1 :, :n] = S.T
        rhs = np.zeros((n + dim + 1, dim))
        rhs[:n] = T
        self.condition: float = float(np.linalg.cond(A))
        try:
            W = np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError as e:
            raise MappingError(f"{label}: TPS system is singular ({e})") from None
        if not np.isfinite(W).all():
            raise MappingError(f"{label}: TPS system is singular (cond {self.condition:.3g})")
        self.weights = np.ascontiguousarray(W[:n])  # (N, d) kernel weights w_i
        self.offset = W[n].copy()  # (d,) a_0
        self.linear = np.ascontiguousarray(W[n + 1 :])  # (d, d): f_lin(p) = p @ linear

    @property
    def n_control(self) -> int:
        return len(self.source)

    def _phi(self, r2: np.ndarray) -> np.ndarray:
        """Kernel as a function of the squared distance."""
        if self.kernel == "r":
            return np.sqrt(r2)
        pos = r2 > 0.0
        return 0.5 * r2 * np.log(np.where(pos, r2, 1.0))

    def map(self, P: npt.ArrayLike) -> np.ndarray:
        """Mapped points (..., 3); a 2-D map keeps the query height."""
        P = np.asarray(P, dtype=float)
        flat = np.ascontiguousarray(P.reshape(-1, P.shape[-1]))
        out = np.empty(flat.shape)
        tps_map_into(flat, self.source, self.weights, self.linear, self.offset,
                      self.kernel == "r", out)
        return out.reshape(P.shape)

    def map_point(self, p: npt.ArrayLike) -> np.ndarray:
        """One point (3,) -> (3,): ``map`` without the batch axis."""
        return self.map(np.asarray(p, dtype=float).reshape(1, 3))[0]

    def jacobian(self, P: npt.ArrayLike) -> np.ndarray:
        """Analytic Jacobians (..., 3, 3): sum_i w_i (phi'(r_i)/r_i) (p - s_i)^T + A^T."""
        P = np.asarray(P, dtype=float)
        flat = np.ascontiguousarray(P.reshape(-1, P.shape[-1]))
        J = np.empty((flat.shape[0], 3, 3))
        tps_jacobian_into(flat, self.source, self.weights, self.linear, self.kernel == "r", J)
        return J.reshape(P.shape[:-1] + (3, 3))


@njit(cache=True, inline="always")
def _sq_dist(X, m, S, i):
    r2 = 0.0
    for b in range(S.shape[1]):
        t = X[m, b] - S[i, b]
        r2 += t * t
    return r2


@njit(cache=True)
def tps_map_into(X, S, W, A, a0, kernel_r, out):
    """out (M, 3) = sum_i w_i phi(|x - s_i|) + x A + a0 on the first d = S.shape[1] coordinates of
    X (M, 3); the others copied (a 2-D map keeps the height). phi(r) = r (``kernel_r``) or
    r^2 ln r (0 at r = 0), from the squared distance: 0.5 r2 ln r2."""
    d = S.shape[1]
    for m in range(X.shape[0]):
        for a in range(d):
            out[m, a] = 0.0
        for i in range(S.shape[0]):
            r2 = _sq_dist(X, m, S, i)
            if kernel_r:
                phi = np.sqrt(r2)
            else:
                phi = 0.5 * r2 * np.log(r2) if r2 > 0.0 else 0.0
            for a in range(d):
                out[m, a] += phi * W[i, a]
        for a in range(d):
            lin = 0.0
            for b in range(d):
                lin += X[m, b] * A[b, a]
            out[m, a] = out[m, a] + lin + a0[a]
        for a in range(d, X.shape[1]):
            out[m, a] = X[m, a]


@njit(cache=True)
def tps_jacobian_into(X, S, W, A, kernel_r, J):
    """J (M, 3, 3): d out_a / d x_b = sum_i w_ia (phi'(r_i)/r_i) (x - s_i)_b + A_ba on the first d
    coordinates, the identity on the others (phi'(r)/r = 1/r or ln r2 + 1, 0 at r = 0)."""
    d = S.shape[1]
    for m in range(X.shape[0]):
        for a in range(3):
            for b in range(3):
                J[m, a, b] = 0.0
        for i in range(S.shape[0]):
            r2 = _sq_dist(X, m, S, i)
            if r2 > 0.0:
                g = 1.0 / np.sqrt(r2) if kernel_r else np.log(r2) + 1.0
            else:
                g = 0.0
            for a in range(d):
                for b in range(d):
                    J[m, a, b] += W[i, a] * (g * (X[m, b] - S[i, b]))
        for a in range(d):
            for b in range(d):
                J[m, a, b] += A[b, a]
        for a in range(d, 3):
            J[m, a, a] = 1.0


class AffineMap:
    """Least-squares affine fit of the same control points: f(p) = A^T p + b.

    The Jo et al. 2015 baseline of the paper's Fig. 13 (one global affine warp of the space).
    ``residual`` is the RMS distance (m) between the mapped sources and their targets.
    """

    def __init__(
        self, source: npt.ArrayLike, target: npt.ArrayLike, dim: int = 3, name: str = ""
    ) -> None:
        label = _label(name, "affine", dim)
        S, T = validate_control_points(source, target, dim, label)
        self.dim, self.name = dim, name
        self.source, self.target = S, T
        X = np.hstack([np.ones((len(S), 1)), S])
        self.condition: float = float(np.linalg.cond(X))
        try:
            W, *_ = np.linalg.lstsq(X, T, rcond=None)
        except np.linalg.LinAlgError as e:
            raise MappingError(f"{label}: affine fit failed ({e})") from None
        self.offset = W[0].copy()
        self.linear = np.ascontiguousarray(W[1:])
        self.residual = float(np.sqrt(((X @ W - T) ** 2).sum(axis=1).mean()))

    @property
    def n_control(self) -> int:
        return len(self.source)

    def map(self, P: npt.ArrayLike) -> np.ndarray:
        P = np.asarray(P, dtype=float)
        d = self.dim
        out = np.empty(P.shape)
        out[..., :d] = P[..., :d] @ self.linear + self.offset
        if d == 2:
            out[..., 2] = P[..., 2]
        return out

    def map_point(self, p: npt.ArrayLike) -> np.ndarray:
        return self.map(p)

    def jacobian(self, P: npt.ArrayLike) -> np.ndarray:
        P = np.asarray(P, dtype=float)
        J = np.zeros(P.shape[:-1] + (3, 3))
        J[..., : self.dim, : self.dim] = self.linear.T
        if self.dim == 2:
            J[..., 2, 2] = 1.0
        return J


class IdentityMap:
    """The naive copy: the avatar goes exactly where the user is (no adaptation)."""

    condition: float = 1.0

    def __init__(self, dim: int = 3, name: str = "", n_control: int = 0) -> None:
        self.dim, self.name, self.n_control = dim, name, n_control

    def map(self, P: npt.ArrayLike) -> np.ndarray:
        return np.array(P, dtype=float)

    def map_point(self, p: npt.ArrayLike) -> np.ndarray:
        return np.array(p, dtype=float)

    def jacobian(self, P: npt.ArrayLike) -> np.ndarray:
        P = np.asarray(P, dtype=float)
        return np.broadcast_to(np.eye(3), P.shape[:-1] + (3, 3)).copy()
