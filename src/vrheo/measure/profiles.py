"""Slab profiles across a region: stress, velocity, density, temperature.

A ``SlabProfile`` cuts a rectangular region into ``n_bins`` slabs along one
axis and accumulates, every ``period`` steps (post-step operation):

* number density ``n_k = <N_k> / V_k`` and mass density ``rho_k``;
* the mass-weighted mean velocity ``<sum m v> / <sum m>`` per slab;
* the peculiar temperature ``kT_k = <sum m |v - vbar(r)|^2> / (D <N_k>)``
  relative to the streaming field ``vbar`` (the imposed field; with no
  streaming field, relative to the slab's time-mean velocity, which keeps
  the intra-slab gradient: physics.md 7);
* the IK stress of each slab and part (``stress.bin_ik_stress`` with the
  slabs as bins, so the slab stresses average exactly to the region stress);
* the Trouton ratio per slab (the seed paper's Fig. 7b) from the stress:
  ``trouton_profile``.

The per-sample slab-mean velocity series is kept (``velocity_series``) for
fits with error bars (reverse Poiseuille).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .stress import (
    N_PARTS,
    BinGrid,
    StreamingFn,
    ik_stress_sums,
    peculiar_velocity,
    total_stress,
)


class SlabProfile:
    """Post-step operation: slab profiles along ``axis`` over a region.

    Args:
        region: ``(lo, hi)``, an object with ``lo``/``hi``, or None (box).
        axis: 0, 1 or 2, the axis across which the slabs are cut.
        n_bins: number of slabs.
        period: sample every ``period`` steps.
        streaming: callable (N,3) -> (N,3) streaming velocity or None.
        stress: also accumulate the slab stresses (costs one pair pass).
        bonded: optional ``bonded(sim) -> (i_rows, j_rows, f_ij)`` for the stress.
        start: first step sampled.
    """

    def __init__(
        self,
        region: object = None,
        axis: int = 1,
        n_bins: int = 20,
        period: int = 10,
        streaming: StreamingFn | None = None,
        stress: bool = True,
        bonded=None,
        start: int = 0,
    ) -> None:
        if axis not in (0, 1, 2):
            raise ConfigError("axis", axis, "0, 1 or 2")
        if not (isinstance(n_bins, int | np.integer) and n_bins >= 1):
            raise ConfigError("n_bins", n_bins, "an integer >= 1")
        if not (isinstance(period, int | np.integer) and period >= 1):
            raise ConfigError("period", period, "an integer >= 1")
        self.region = region
        self.axis = int(axis)
        self.n_bins = int(n_bins)
        self.period = int(period)
        self.streaming = streaming
        self.with_stress = bool(stress)
        self.bonded = bonded
        self.start = int(start)
        self.grid: BinGrid | None = None
        self.n_samples = 0

    def attach(self, sim) -> None:
        """Build the slab grid and the accumulators."""
        dim = sim.state.dim
        if self.axis >= dim:
            raise ConfigError("axis", self.axis, f"an axis < {dim}")
        bins = [1, 1, 1][:dim]
        bins[self.axis] = self.n_bins
        self.grid = BinGrid(sim.L, dim, self.region, bins)
        self.dim = dim
        k = self.n_bins
        self._count = np.zeros(k)
        self._mass = np.zeros(k)
        self._mom = np.zeros((k, 3))
        self._mv2 = np.zeros(k)
        self._stress = np.zeros((k, N_PARTS, 3, 3))
        self._vel_series: list[np.ndarray] = []
        self.n_samples = 0

    def _slab_index(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = self.grid
        inside = np.ones(pos.shape[0], dtype=bool)
        for k in range(self.dim):
            inside &= (pos[:, k] >= g.lo[k]) & (pos[:, k] < g.hi[k])
        t = (pos[:, self.axis] - g.lo[self.axis]) / g.width[self.axis]
        idx = np.clip(np.floor(t).astype(np.int64), 0, self.n_bins - 1)
        return inside, idx

    def __call__(self, sim) -> None:
        """Sample the current (completed) step."""
        st = sim.state
        if st.step < self.start:
            return
        if self.grid is None:
            self.attach(sim)
        inside, idx = self._slab_index(st.pos)
        inside &= st.frozen == 0
        k = idx[inside]
        m = st.mass[inside]
        v = st.vel[inside]
        nb = self.n_bins
        cnt = np.bincount(k, minlength=nb).astype(np.float64)
        ms = np.bincount(k, weights=m, minlength=nb)
        mom = np.stack(
            [np.bincount(k, weights=m * v[:, c], minlength=nb) for c in range(3)], 1
        )
        self._count += cnt
        self._mass += ms
        self._mom += mom
        with np.errstate(invalid="ignore", divide="ignore"):
            self._vel_series.append(np.where(ms[:, None] > 0, mom / ms[:, None], 0.0))
        if self.streaming is not None:
            vp = peculiar_velocity(st.vel, st.pos, self.streaming)[inside]
            self._mv2 += np.bincount(
                k, weights=m * (vp[:, : self.dim] ** 2).sum(axis=1), minlength=nb
            )
        else:
            # raw second moment; the slab mean is removed in `temperature`
            self._mv2 += np.bincount(
                k, weights=m * (v[:, : self.dim] ** 2).sum(axis=1), minlength=nb
            )
        if self.with_stress:
            sums = ik_stress_sums(sim, self.grid, self.streaming, self.bonded)
            self._stress += -sums / self.grid.bin_volume
        self.n_samples += 1

    def _check(self) -> None:
        if self.n_samples == 0:
            raise RuntimeError("SlabProfile has no samples yet")

    @property
    def centres(self) -> np.ndarray:
        """(n_bins,) slab centres along the axis [length]."""
        return self.grid.centres[:, self.axis]

    @property
    def edges(self) -> np.ndarray:
        """(n_bins + 1,) slab edges along the axis [length]."""
        a = self.axis
        return self.grid.lo[a] + self.grid.width[a] * np.arange(self.n_bins + 1)

    @property
    def number_density(self) -> np.ndarray:
        """(n_bins,) time-mean number density [1/length^D]."""
        self._check()
        return self._count / self.n_samples / self.grid.bin_volume

    @property
    def mass_density(self) -> np.ndarray:
        """(n_bins,) time-mean mass density [mass/length^D]."""
        self._check()
        return self._mass / self.n_samples / self.grid.bin_volume

    @property
    def velocity(self) -> np.ndarray:
        """(n_bins, 3) mass-weighted time-mean velocity [length/time]."""
        self._check()
        with np.errstate(invalid="ignore", divide="ignore"):
            return self._mom / self._mass[:, None]

    @property
    def velocity_series(self) -> np.ndarray:
        """(n_samples, n_bins, 3) instantaneous slab-mean velocities."""
        return np.array(self._vel_series)

    @property
    def temperature(self) -> np.ndarray:
        """(n_bins,) peculiar kT per slab [energy] (see module doc)."""
        self._check()
        with np.errstate(invalid="ignore", divide="ignore"):
            mv2 = self._mv2.copy()
            if self.streaming is None:
                v = self.velocity[:, : self.dim]
                mv2 -= self._mass * (v * v).sum(axis=1)
            return mv2 / (self.dim * self._count)

    @property
    def stress_parts(self) -> np.ndarray:
        """(n_bins, N_PARTS, 3, 3) time-mean IK stress per slab and part."""
        self._check()
        if not self.with_stress:
            raise RuntimeError("SlabProfile was built with stress=False")
        return self._stress / self.n_samples

    def stress(self, include_random: bool = True) -> np.ndarray:
        """(n_bins, 3, 3) time-mean total stress per slab."""
        return total_stress(self.stress_parts, include_random)


def trouton_profile(
    stress_bins: np.ndarray, eps_dot: float, eta_s: float, method: str = "difference"
) -> np.ndarray:
    """Trouton ratio per bin, ``(sigma_xx - sigma_yy) / (eps_dot eta_s)``.

    Args:
        stress_bins: (n_bins, 3, 3) time-mean stress per bin.
        eps_dot: extension rate (planar: Newtonian Trouton 4); for
            ``method="principal"`` pass ``lambda_E``.
        eta_s: shear viscosity of the fluid (e.g. measured in shear).
        method: ``"difference"`` or ``"principal"`` (``sigma_1 - sigma_2``).
    """
    s = np.asarray(stress_bins, dtype=np.float64)
    if method == "difference":
        a = s[:, 0, 0] - s[:, 1, 1]
    elif method == "principal":
        sxy = 0.5 * (s[:, 0, 1] + s[:, 1, 0])
        a = 2.0 * np.sqrt((0.5 * (s[:, 0, 0] - s[:, 1, 1])) ** 2 + sxy**2)
    else:
        raise ConfigError("method", method, "'difference' or 'principal'")
    return a / (eps_dot * eta_s)
