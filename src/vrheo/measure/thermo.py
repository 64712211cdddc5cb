"""Global thermodynamic observables (serial NumPy reductions: deterministic)."""

from __future__ import annotations

import numpy as np


def kinetic_temperature(
    vel: np.ndarray,
    mass: np.ndarray,
    dim: int,
    mask: np.ndarray | None = None,
    streaming: np.ndarray | None = None,
) -> float:
    """kT_kin = sum m |v - v_stream|^2 / (D N) over the masked particles [energy].

    ``streaming`` is the velocity field subtracted (imposed flow), default 0.
    No degree of freedom is removed for the conserved momentum.
    """
    v = vel[:, :dim] if streaming is None else vel[:, :dim] - streaming[:, :dim]
    m = mass
    if mask is not None:
        v = v[mask]
        m = m[mask]
    if v.shape[0] == 0:
        return float("nan")
    return float((m[:, None] * v * v).sum() / (dim * v.shape[0]))


def total_momentum(vel: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """sum_i m_i v_i, (3,)."""
    return (mass[:, None] * vel).sum(axis=0)


def angular_momentum(pos: np.ndarray, vel: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """sum_i m_i r_i x v_i, (3,); meaningful for an isolated (unwrapped) cluster."""
    return (mass[:, None] * np.cross(pos, vel)).sum(axis=0)
