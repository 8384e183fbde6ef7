"""Batched matrix exponential: scaling and squaring with the [13/13] Pade approximant.

``scipy.linalg.expm`` loops over a batch in Python and is 20x slower on the Magnus steps
of ``grid``; this one exponentiates the whole batch (..., d, d) with numpy at once.
"""

from __future__ import annotations

import numpy as np

# Pade [13/13] coefficients and the 1-norm bound for unit-roundoff accuracy (Higham 2005).
_PADE13 = (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0,
)
_THETA13 = 5.371920351148152


def _expm(M: np.ndarray) -> np.ndarray:
    """Batched matrix exponential of M (..., d, d), vectorised over the batch.

    Scaling and squaring with the [13/13] Pade approximant (Higham 2005), with one common
    scaling for the whole batch (sized by the largest 1-norm; members much smaller than
    the largest are over-scaled, which costs a few ulps, not stability).
    """
    b = _PADE13
    norm = float(np.max(np.abs(M).sum(axis=-2)))
    squarings = max(0, int(np.ceil(np.log2(norm / _THETA13)))) if norm > 0.0 else 0
    X = M / 2.0**squarings
    eye = np.eye(M.shape[-1])
    X2 = X @ X
    X4 = X2 @ X2
    X6 = X4 @ X2
    U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2) + b[7] * X6 + b[5] * X4 + b[3] * X2
             + b[1] * eye)
    V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 + b[0] * eye
    E = np.linalg.solve(V - U, V + U)
    for _ in range(squarings):
        E = E @ E
    return E
