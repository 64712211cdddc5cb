"""Initial particle configurations and velocities.

Every lattice is scaled to the number density ``1/dx^D`` (each particle owns a
volume ``dx^D``, as in the seed paper where ``m = rho0 dx^D``) and made
commensurate with the box by choosing an integer number of unit cells per axis.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .box import Box

LATTICES = {2: ("square", "hexagonal"), 3: ("cubic", "fcc")}


def lattice_positions(box: Box, dx: float, kind: str | None = None) -> np.ndarray:
    """Fill ``box`` with a lattice at number density ~``1/dx^D``.

    Args:
        box: the periodic box.
        dx: particle spacing [length], > 0.
        kind: ``square``/``hexagonal`` (2D), ``cubic``/``fcc`` (3D); default
            square (2D) or cubic (3D).

    Returns:
        (N, 3) float64 positions inside the box (z = 0 in 2D).
    """
    dim = box.dim
    if kind is None:
        kind = LATTICES[dim][0]
    if kind not in LATTICES[dim]:
        raise ConfigError("lattice", kind, f"one of {LATTICES[dim]} in {dim}D")
    if not dx > 0:
        raise ConfigError("dx", dx, "a spacing > 0")
    L = np.asarray(box.lengths)
    if kind in ("square", "cubic"):
        basis = np.zeros((1, dim))
        cell = np.full(dim, dx)
    elif kind == "hexagonal":
        # rectangular cell of 2 particles, area 2 dx^2
        a = dx * np.sqrt(2.0 / np.sqrt(3.0))
        cell = np.array([a, a * np.sqrt(3.0)])
        basis = np.array([[0.0, 0.0], [0.5, 0.5]])
    else:  # fcc, cubic cell of 4 particles, volume 4 dx^3
        a = dx * 4.0 ** (1.0 / 3.0)
        cell = np.full(3, a)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    counts = np.maximum(1, np.rint(L / cell).astype(np.int64))
    spacing = L / counts
    grids = np.meshgrid(*[np.arange(n) for n in counts], indexing="ij")
    origins = np.stack([g.ravel() for g in grids], axis=1).astype(np.float64)
    pts = (origins[:, None, :] + basis[None, :, :] + 0.25 / counts.max()) * spacing
    pts = pts.reshape(-1, dim)
    out = np.zeros((pts.shape[0], 3))
    out[:, :dim] = pts
    return box.wrap(out)


def maxwell_boltzmann(
    n: int, dim: int, kT: float, mass: np.ndarray | float, seed: int
) -> np.ndarray:
    """Maxwell-Boltzmann velocities with exactly zero total momentum.

    Args:
        n: number of particles.
        dim: 2 or 3.
        kT: thermal energy [energy], >= 0.
        mass: particle mass(es) [mass].
        seed: integer seed of a NumPy ``default_rng``.

    Returns:
        (n, 3) float64 velocities (z = 0 in 2D).
    """
    rng = np.random.default_rng(seed)
    m = np.broadcast_to(np.asarray(mass, dtype=np.float64), (n,))
    v = np.zeros((n, 3))
    v[:, :dim] = rng.standard_normal((n, dim)) * np.sqrt(kT / m)[:, None]
    if n > 1:
        p = (m[:, None] * v).sum(axis=0)
        v -= p / m.sum()
    return v


def jitter(pos: np.ndarray, box: Box, amplitude: float, seed: int) -> np.ndarray:
    """Positions displaced uniformly by up to ``amplitude`` per axis, re-wrapped."""
    rng = np.random.default_rng(seed)
    out = pos.copy()
    out[:, : box.dim] += rng.uniform(-amplitude, amplitude, (pos.shape[0], box.dim))
    return box.wrap(out)
