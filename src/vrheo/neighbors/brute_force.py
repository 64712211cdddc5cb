"""O(N^2) reference pair search: for tests and tiny systems only."""

from __future__ import annotations

import numpy as np


def brute_force_pairs(
    pos: np.ndarray, L: np.ndarray, dim: int, r_cut: float, le_offset: float = 0.0
) -> np.ndarray:
    """All (i, j), i < j, with minimum-image distance < r_cut, sorted."""
    n = pos.shape[0]
    out = []
    Ld = np.asarray(L)[:dim]
    for i in range(n - 1):
        d = pos[i, :dim] - pos[i + 1 :, :dim]
        if le_offset != 0.0:
            cross = np.rint(d[:, 1] / Ld[1])
            d[:, 1] -= cross * Ld[1]
            d[:, 0] -= cross * le_offset
        d -= Ld * np.rint(d / Ld)
        r2 = (d * d).sum(axis=1)
        for j in np.nonzero(r2 < r_cut * r_cut)[0]:
            out.append((i, i + 1 + j))
    p = np.array(out, dtype=np.int64).reshape(-1, 2)
    return p[np.lexsort((p[:, 1], p[:, 0]))] if len(p) else p
