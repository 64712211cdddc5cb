"""Row gathers for re-sorting the particle arrays (a Numba kernel module).

``take_rows(src, order)`` returns ``out`` with ``out[k] = src[order[k]]``
for 1D and 2D arrays, gathered in parallel over rows. It gives the same
arrays as NumPy's ``src[order]`` (a copy of each element, no arithmetic),
and refuses an index outside the rows as NumPy does; NumPy's fancy index
runs on one thread, and at a list rebuild the state's eleven arrays are
gathered so, which is serial time in every rebuild.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def _take_1d(src, order, out):
    for k in prange(order.shape[0]):
        out[k] = src[order[k]]


@njit(parallel=True, cache=True)
def _take_2d(src, order, out):
    m = src.shape[1]
    for k in prange(order.shape[0]):
        i = order[k]
        for a in range(m):
            out[k, a] = src[i, a]


def take_rows(src: np.ndarray, order: np.ndarray) -> np.ndarray:
    """A new C-contiguous array with rows ``src[order]`` (1D or 2D ``src``)."""
    n = src.shape[0]
    if order.size and (order.min() < 0 or order.max() >= n):
        # the kernels do not check bounds: refuse here, as NumPy would
        raise IndexError(f"take_rows: an index of order is outside [0, {n})")
    out = np.empty((order.shape[0], *src.shape[1:]), dtype=src.dtype)
    if src.ndim == 1:
        _take_1d(src, order, out)
    elif src.ndim == 2:
        _take_2d(np.ascontiguousarray(src), order, out)
    else:
        out[:] = src[order]
    return out
