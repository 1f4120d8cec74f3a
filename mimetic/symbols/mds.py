"""Classical (Torgerson) multidimensional scaling: distances -> Euclidean coordinates.

Given distances ``d_ij``, the doubly centred Gram matrix ``B = -1/2 J d^2 J`` (``J = I - 11^T/N``)
is eigendecomposed; the coordinates are ``V_k sqrt(lambda_k)`` for the ``k`` largest
eigenvalues. A pseudo-distance that is not exactly Euclidean gives negative eigenvalues: they
are reported in the full spectrum (so a user sees how non-Euclidean the space is) and never used
for coordinates (a non-positive eigenvalue among the first ``k`` gives a zero coordinate axis).
Faithfulness is reported as Kruskal's stress-1,
``sqrt(sum_{i<j} (d_ij - dhat_ij)^2 / sum_{i<j} d_ij^2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from mimetic.errors import DataFormatError

__all__ = ["MDSResult", "classical_mds", "kruskal_stress", "pairwise_distances"]


@dataclass(frozen=True)
class MDSResult:
    """Output of :func:`classical_mds`.

    Attributes:
        coords: ``(N, k)`` coordinates (same units as the distances).
        eigenvalues: ``(N,)`` full spectrum of the centred Gram matrix, descending (may be < 0).
        stress: Kruskal stress-1 of ``coords`` against the input distances (0 = exact).
    """

    coords: np.ndarray
    eigenvalues: np.ndarray
    stress: float


def pairwise_distances(X: np.ndarray) -> np.ndarray:
    """Euclidean distance matrix ``(N, N)`` of points ``X (N, k)`` (units of ``X``)."""
    X = np.asarray(X, dtype=np.float64)
    return cdist(X, X)


def kruskal_stress(dist: np.ndarray, coords: np.ndarray) -> float:
    """Kruskal stress-1 of ``coords (N, k)`` against ``dist (N, N)`` (0 if all d are 0)."""
    dhat = pairwise_distances(coords)
    iu = np.triu_indices(dist.shape[0], 1)
    den = float((dist[iu] ** 2).sum())
    if den == 0.0:
        return 0.0
    return float(np.sqrt(((dist[iu] - dhat[iu]) ** 2).sum() / den))


def classical_mds(distance: np.ndarray, n_dims: int = 3) -> MDSResult:
    """Classical MDS of a distance matrix.

    Args:
        distance: ``(N, N)`` symmetric, non-negative, zero diagonal (e.g. ``sqrt`` of the
            KL pseudo-distance). Slight asymmetry is averaged out.
        n_dims: number of output dimensions ``k >= 1`` (may exceed ``N``: extra axes are 0).

    Returns:
        :class:`MDSResult`. Each axis' sign is fixed so that its largest-magnitude coordinate
        is positive (deterministic output).

    Raises:
        DataFormatError: not square, non-finite, negative entries, or bad ``n_dims``.
    """
    d = np.asarray(distance, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1] or d.shape[0] == 0:
        raise DataFormatError(f"expected a square (N, N) matrix, got {d.shape}",
                              field="distance")
    if not np.isfinite(d).all():
        raise DataFormatError("contains NaN or inf", field="distance")
    if (d < 0).any():
        raise DataFormatError("contains negative distances", field="distance")
    if not isinstance(n_dims, (int, np.integer)) or n_dims < 1:
        raise DataFormatError(f"must be an int >= 1, got {n_dims!r}", field="n_dims")
    d = 0.5 * (d + d.T)
    np.fill_diagonal(d, 0.0)
    N = d.shape[0]
    d2 = d * d
    J = np.eye(N) - 1.0 / N
    B = -0.5 * J @ d2 @ J
    B = 0.5 * (B + B.T)
    w, V = np.linalg.eigh(B)
    order = np.argsort(w)[::-1]
    w = w[order]
    V = V[:, order]
    k = int(n_dims)
    coords = np.zeros((N, k))
    m = min(k, N)
    scale = np.sqrt(np.maximum(w[:m], 0.0))
    coords[:, :m] = V[:, :m] * scale
    for a in range(m):
        col = coords[:, a]
        i = int(np.argmax(np.abs(col)))
        if col[i] < 0:
            coords[:, a] = -col
    return MDSResult(coords=coords, eigenvalues=w, stress=kruskal_stress(d, coords))
