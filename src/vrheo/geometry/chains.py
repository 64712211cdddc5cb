"""Chain placement on a lattice: self-avoiding walks through nearest neighbours.

docs/theory.md section 9. Chains must never start over-stretched: every
bond is placed between two nearest lattice neighbours, so the initial bond
length is the lattice spacing ``~dx`` (for the paper fluid ``dx = 0.2`` while
``lambda_max = 1.5 h = 6 dx``).

Algorithm (reproducible from ``seed``, minimum-image aware):

1. Nearest-neighbour graph of the lattice: ``j`` is a neighbour of ``i`` when
   the minimum-image distance is within 1 % of the nearest-neighbour spacing
   (periodic ``scipy.spatial.cKDTree``). Periodic images are neighbours, so
   chains may cross the box faces.
2. Each chain is a self-avoiding walk on that graph over sites not yet used:
   it starts at a random free site and steps to a random free neighbour,
   preferring neighbours with the fewest free neighbours (Warnsdorff's rule:
   it keeps the free region connected, so that melts can be filled).
   A walk that gets stuck before ``N`` sites is undone and restarted from
   another site.
3. Melts (every site in a chain): if random walks leave sites that cannot be
   completed after ``max_attempts`` whole tries, the fallback is a
   boustrophedon (snake) Hamiltonian path through the lattice rows, cut into
   pieces of ``N`` consecutive sites and therefore still nearest-neighbour
   bonded; its conformations are straight and must be equilibrated.

Pure NumPy/SciPy set-up code (runs once, not a kernel).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import ConfigError
from .box import Box


def lattice_neighbors(pos: np.ndarray, box: Box, tol: float = 0.01) -> list[np.ndarray]:
    """Nearest-neighbour lists of lattice sites (minimum image).

    Args:
        pos: (n,3) lattice positions inside the box. box: the periodic box.
        tol: relative tolerance on the nearest-neighbour distance.

    Returns:
        list of int64 arrays, ``nbrs[i]`` = sites at the nearest distance of i.
    """
    dim = box.dim
    x = np.ascontiguousarray(pos[:, :dim])
    L = np.asarray(box.lengths, dtype=np.float64)
    x = np.mod(x, L)
    x[x >= L] = 0.0
    tree = cKDTree(x, boxsize=L)
    d, _ = tree.query(x, k=2)
    a = float(d[:, 1].min())
    pairs = tree.query_pairs(a * (1.0 + tol), output_type="ndarray")
    nbrs: list[list[int]] = [[] for _ in range(x.shape[0])]
    for i, j in pairs:
        nbrs[i].append(int(j))
        nbrs[j].append(int(i))
    return [np.array(sorted(v), dtype=np.int64) for v in nbrs]


def _walk(start, N, nbrs, free, rng):
    """One Warnsdorff self-avoiding walk of N sites from ``start`` or None."""
    path = [start]
    free[start] = False
    cur = start
    for _ in range(N - 1):
        cand = [j for j in nbrs[cur] if free[j]]
        if not cand:
            for s in path:
                free[s] = True
            return None
        deg = np.array([sum(1 for q in nbrs[j] if free[q]) for j in cand])
        best = np.flatnonzero(deg == deg.min())
        cur = cand[int(best[rng.integers(best.size)])]
        free[cur] = False
        path.append(cur)
    return path


def random_walk_chains(
    nbrs: list[np.ndarray],
    n_chains: int,
    N: int,
    seed: int,
    max_tries_per_chain: int = 200,
) -> np.ndarray | None:
    """Place ``n_chains`` disjoint self-avoiding walks of ``N`` sites.

    Returns:
        (n_chains, N) int64 site indices (along each chain), or None when a
        chain could not be placed in ``max_tries_per_chain`` starts.
    """
    rng = np.random.default_rng(seed)
    n = len(nbrs)
    free = np.ones(n, dtype=bool)
    # free_degree[i]: free neighbours of site i, kept up to date as chains are
    # placed, so that a melt's start costs O(n) array work, not O(n) Python
    free_degree = np.array([v.size for v in nbrs], dtype=np.int64)
    chains = np.empty((n_chains, N), dtype=np.int64)
    for c in range(n_chains):
        placed = None
        for _ in range(max_tries_per_chain):
            idx = np.flatnonzero(free)
            if idx.size < N:
                return None
            if n_chains * N == n:
                # melt: start from the most constrained free sites (keeps the
                # free region connected, Warnsdorff)
                deg = free_degree[idx]
                idx = idx[deg == deg.min()]
            placed = _walk(int(idx[rng.integers(idx.size)]), N, nbrs, free, rng)
            if placed is not None:
                break
        if placed is None:
            return None
        chains[c] = placed
        for s in placed:  # a failed walk frees its sites again: no update
            free_degree[nbrs[s]] -= 1
    return chains


def snake_order(pos: np.ndarray, box: Box) -> np.ndarray:
    """A boustrophedon ordering of square/cubic lattice sites (row by row).

    Consecutive sites are nearest neighbours (rows alternate in direction,
    planes alternate in row order). Requires a simple square/cubic lattice.
    """
    dim = box.dim
    x = pos[:, :dim]
    spacing = np.array(
        [np.min(np.diff(np.unique(np.round(x[:, a], 10)))) for a in range(dim)]
    )
    ijk = np.rint((x - x.min(axis=0)) / spacing).astype(np.int64)
    counts = ijk.max(axis=0) + 1
    if np.prod(counts) != x.shape[0]:
        raise ConfigError("lattice", "not simple", "a square/cubic lattice")
    if dim == 2:
        i, j = ijk[:, 0], ijk[:, 1]
        ii = np.where(j % 2 == 0, i, counts[0] - 1 - i)
        key = j * counts[0] + ii
    else:
        i, j, kk = ijk[:, 0], ijk[:, 1], ijk[:, 2]
        jj = np.where(kk % 2 == 0, j, counts[1] - 1 - j)
        row = kk * counts[1] + jj
        ii = np.where(row % 2 == 0, i, counts[0] - 1 - i)
        key = row * counts[0] + ii
    return np.argsort(key, kind="stable")


def place_chains(
    pos: np.ndarray,
    box: Box,
    N: int,
    n_chains: int,
    seed: int,
    max_attempts: int = 20,
) -> np.ndarray:
    """Choose ``n_chains`` chains of ``N`` lattice sites bonded to neighbours.

    Args:
        pos: (n,3) lattice positions (from ``lattice_positions``).
        box: the periodic box. N: beads per chain (>= 2).
        n_chains: number of chains, ``n_chains N <= n``.
        seed: integer seed (the placement is a pure function of it).
        max_attempts: whole random tries before the melt snake fallback.

    Returns:
        (n_chains, N) int64 row indices into ``pos``, in chain order; bond
        ``(chains[c, s], chains[c, s+1])``.
    """
    n = pos.shape[0]
    if not (isinstance(N, int | np.integer) and N >= 2):
        raise ConfigError("N_chain", N, "an integer >= 2 beads per chain")
    if n_chains * N > n or n_chains < 0:
        raise ConfigError(
            "n_chains", n_chains, f"0 <= n_chains * N <= {n} lattice sites (N = {N})"
        )
    if n_chains == 0:
        return np.zeros((0, N), dtype=np.int64)
    nbrs = lattice_neighbors(pos, box)
    ss = np.random.SeedSequence(int(seed))
    for child in ss.spawn(max_attempts):
        sub = int(child.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
        chains = random_walk_chains(nbrs, n_chains, N, sub)
        if chains is not None:
            return chains
    if n_chains * N != n:
        raise ConfigError(
            "phi_p",
            n_chains * N / n,
            "a polymer fraction for which the random walks fit (lower it)",
        )
    order = snake_order(pos, box)
    return order.reshape(n_chains, N)


def chain_bonds(chains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bond table ``(M,2)`` and chain id of each bond ``(M,)`` of linear chains."""
    n_chains, N = chains.shape
    a = chains[:, :-1].reshape(-1)
    b = chains[:, 1:].reshape(-1)
    bonds = np.stack([a, b], axis=1).astype(np.int64)
    chain_of_bond = np.repeat(np.arange(n_chains, dtype=np.int64), N - 1)
    return bonds, chain_of_bond
