"""The private buffers of the pair passes, summed in a fixed order.

A box without stripes gives each block of the coloured list
(``neighbors.blocks``) its own buffer; the buffers are summed in block order,
so every sum is the same on any number of threads.
"""

from __future__ import annotations

from numba import njit, prange


@njit(parallel=True, cache=True)
def add_chunks(scatter, out):
    """``out[q] += sum_b scatter[b, q]``, the chunks in order (``scatter``
    (chunks, M), ``out`` (M,)): the private buffers of a pair pass."""
    for q in prange(out.shape[0]):
        s = 0.0
        for b in range(scatter.shape[0]):
            s += scatter[b, q]
        out[q] += s


@njit(parallel=True, cache=True)
def finish_forces(scatter_f, force, frozen):
    """The end of a force pass: the private buffers ``scatter_f`` (chunks, N,
    3; empty for a striped box) added to ``force`` in chunk order, and the
    force on every frozen (wall) particle set to zero."""
    n = force.shape[0]
    if scatter_f.shape[0] > 0:
        add_chunks(scatter_f.reshape(scatter_f.shape[0], 3 * n), force.reshape(3 * n))
    for i in prange(n):
        if frozen[i] != 0:
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
