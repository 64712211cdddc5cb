"""Slab profiles across a region: stress, velocity, density, temperature.

A ``SlabProfile`` cuts a rectangular region into ``n_bins`` slabs along one
axis and accumulates, every ``period`` steps (post-step operation):

* number density ``n_k = <N_k> / V_k`` and mass density ``rho_k``;
* the mass-weighted mean velocity ``<sum m v> / <sum m>`` per slab;
* the peculiar temperature ``kT_k = <sum m |v - vbar(r)|^2> / (D <N_k>)``
  relative to the streaming field ``vbar`` (the imposed field; with no
  streaming field, relative to the slab's time-mean velocity, which keeps
  the intra-slab gradient: docs/theory.md section 7);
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
from ..flow.metrics import l2_error_stats
from .stress import (
    N_PARTS,
    BinGrid,
    StreamingFn,
    ik_stress_sums,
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
        keep_series: keep the per-sample slab-mean velocities
            (``velocity_series``; not part of :meth:`state_dict`).
        blocks: also accumulate the sums in ``blocks`` consecutive blocks of
            ``block_samples`` samples each (the last block takes the rest), for
            the per-slab standard errors of :meth:`block_errors`; 0: none.
        block_samples: samples per block.
    """

    category = "sampler"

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
        keep_series: bool = True,
        blocks: int = 0,
        block_samples: int = 1,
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
        self.keep_series = bool(keep_series)
        if not (isinstance(blocks, int | np.integer) and blocks >= 0):
            raise ConfigError("blocks", blocks, "an integer >= 0")
        self.blocks = int(blocks)
        self.block_samples = max(1, int(block_samples))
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
        B = self.blocks
        self._b_n = np.zeros(B)
        self._b_count = np.zeros((B, k))
        self._b_mass = np.zeros((B, k))
        self._b_mom = np.zeros((B, k, 3))
        self._b_mv2 = np.zeros((B, k))
        self._b_stress = np.zeros((B, k, N_PARTS, 3, 3))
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
        sums = None
        if self.with_stress:
            sums = ik_stress_sums(sim, self.grid, self.streaming, self.bonded)
        self.accumulate(st, sums)

    def accumulate(
        self, st, sums: np.ndarray | None = None, vbar: np.ndarray | None = None
    ) -> None:
        """Add one sample of the state ``st``.

        ``sums`` are this step's IK sums on this profile's grid
        (``ik_stress_sums``, (n_bins, N_PARTS, 3, 3)), computed by the caller
        when it needs them for something else too (the experiment recorder
        sums them into the region stress); None: no stress this sample.
        ``vbar``: the streaming field at ``st.pos`` when the caller has it
        already (else it is evaluated here).
        """
        assert self.grid is not None, "attach the profile first"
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
        if self.keep_series:
            with np.errstate(invalid="ignore", divide="ignore"):
                mean_v = np.where(ms[:, None] > 0, mom / ms[:, None], 0.0)
            self._vel_series.append(mean_v)
        D = self.dim
        if self.streaming is not None:
            if vbar is None:
                vbar = np.asarray(self.streaming(st.pos), dtype=np.float64)
            vp = (st.vel - vbar)[inside]
        else:  # raw second moment; the slab mean is removed in `temperature`
            vp = v
        mv2 = np.bincount(k, weights=(m[:, None] * vp[:, :D] ** 2).sum(axis=1),
                          minlength=nb)  # fmt: skip
        self._mv2 += mv2
        stress = None if sums is None else -sums / self.grid.bin_volume
        if stress is not None:
            self._stress += stress
        if self.blocks:
            b = min(self.n_samples // self.block_samples, self.blocks - 1)
            self._b_n[b] += 1
            self._b_count[b] += cnt
            self._b_mass[b] += ms
            self._b_mom[b] += mom
            self._b_mv2[b] += mv2
            if stress is not None:
                self._b_stress[b] += stress
        self.n_samples += 1

    _ARRAYS = ("_count", "_mass", "_mom", "_mv2", "_stress")
    _BLOCK_ARRAYS = ("_b_n", "_b_count", "_b_mass", "_b_mom", "_b_mv2", "_b_stress")

    def state_dict(self) -> dict[str, np.ndarray]:
        """The accumulators (for checkpoints): ``count``, ``mass``, ``mom``,
        ``mv2``, ``stress``, ``n_samples`` and, with blocks, ``b_*``."""
        d = {k[1:]: getattr(self, k) for k in self._ARRAYS}
        d["n_samples"] = np.array(self.n_samples, dtype=np.int64)
        if self.blocks:
            d.update({k[1:]: getattr(self, k) for k in self._BLOCK_ARRAYS})
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict` (after :meth:`attach`)."""
        for k in self._ARRAYS:
            setattr(self, k, np.array(d[k[1:]], dtype=np.float64))
        self.n_samples = int(d["n_samples"])
        if self.blocks:
            for k in self._BLOCK_ARRAYS:
                setattr(self, k, np.array(d[k[1:]], dtype=np.float64))

    def block_errors(self, include_random: bool = False) -> dict[str, np.ndarray]:
        """Per-slab standard errors from the block estimates (the standard
        deviation of the non-empty blocks' values over the square root of
        their number; nan with fewer than two): ``number_density``,
        ``mass_density``, ``velocity``, ``kT`` and ``stress_total``."""
        est = self.block_estimates(include_random)
        nb = est["velocity"].shape[0]
        if nb < 2:
            return {k: np.full(v.shape[1:], np.nan) for k, v in est.items()}
        return {k: v.std(axis=0, ddof=1) / np.sqrt(nb) for k, v in est.items()}

    def block_estimates(self, include_random: bool = False) -> dict[str, np.ndarray]:
        """The profiles of each non-empty block, ``(n_blocks, n_bins, ...)``:
        ``number_density``, ``mass_density``, ``velocity``, ``kT`` and
        ``stress_total`` (consecutive blocks of the samples: nearly
        independent estimates when a block outlasts the correlation time)."""
        ok = self._b_n > 0
        V = self.grid.bin_volume
        n = self._b_n[ok]
        with np.errstate(invalid="ignore", divide="ignore"):
            mass = self._b_mass[ok]
            vel = self._b_mom[ok] / mass[..., None]
            mv2 = self._b_mv2[ok].copy()
            if self.streaming is None:
                v = vel[..., : self.dim]
                mv2 -= mass * (v * v).sum(axis=-1)
            est = {
                "number_density": self._b_count[ok] / n[:, None] / V,
                "mass_density": mass / n[:, None] / V,
                "velocity": vel,
                "kT": mv2 / (self.dim * self._b_count[ok]),
                "stress_total": total_stress(
                    self._b_stress[ok] / n[:, None, None, None, None], include_random
                ),
            }
        return est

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


class VelocityMap:
    """Mass-weighted velocity map of a box region on bins of edge ~``bin_size``.

    Accumulates, per bin, the particle count, the mass and the momentum of
    the mobile particles inside ``[lo, hi)``; the time-mean velocity of a bin
    is ``sum m v / sum m``. The experiment recorder fits the core's velocity
    gradient to it and measures the relative L2 error against the target
    field (docs/theory.md section 11, item 13). Bins tile the region:
    ``shape = max(1, rint((hi - lo) / bin_size))`` per axis, C order.

    With ``blocks > 0`` it also keeps the masses and momenta of ``blocks``
    consecutive blocks of ``block_samples`` samples (the last block takes
    any samples beyond), from which the L2 error gets its jackknife error,
    its thermal-noise part and its value against the number of samples
    (:meth:`l2_error_stats`).
    """

    def __init__(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        dim: int,
        bin_size: float,
        blocks: int = 0,
        block_samples: int = 1,
    ):
        self.dim = int(dim)
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        ext = self.hi[:dim] - self.lo[:dim]
        self.shape = np.maximum(1, np.rint(ext / bin_size)).astype(np.int64)
        n = int(np.prod(self.shape))
        self.count = np.zeros(n)
        self.mass = np.zeros(n)
        self.mom = np.zeros((n, 3))
        self.blocks = int(blocks)
        self.block_samples = max(1, int(block_samples))
        self.n_samples = 0
        self.b_mass = np.zeros((self.blocks, n))
        self.b_mom = np.zeros((self.blocks, n, 3))

    def accumulate(
        self, pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, rows: np.ndarray
    ) -> None:
        """Add the particles selected by the boolean mask ``rows``."""
        D = self.dim
        rel = (pos[rows, :D] - self.lo[:D]) / (self.hi[:D] - self.lo[:D])
        ijk = np.clip((rel * self.shape).astype(np.int64), 0, self.shape - 1)
        flat = np.ravel_multi_index(tuple(ijk.T), tuple(self.shape))
        n = self.count.size
        m = mass[rows]
        v = vel[rows]
        self.count += np.bincount(flat, minlength=n)
        bm = np.bincount(flat, weights=m, minlength=n)
        self.mass += bm
        b = min(self.n_samples // self.block_samples, self.blocks - 1)
        if b >= 0:
            self.b_mass[b] += bm
        for c in range(3):
            mv = np.bincount(flat, weights=m * v[:, c], minlength=n)
            self.mom[:, c] += mv
            if b >= 0:
                self.b_mom[b, :, c] += mv
        self.n_samples += 1

    def centres(self) -> np.ndarray:
        """(K, 3) bin centres (C order of ``shape``)."""
        D = self.dim
        edges = [
            np.linspace(self.lo[a], self.hi[a], self.shape[a] + 1) for a in range(D)
        ]
        mids = [0.5 * (e[1:] + e[:-1]) for e in edges]
        grids = np.meshgrid(*mids, indexing="ij")
        out = np.zeros((int(np.prod(self.shape)), 3))
        for a in range(D):
            out[:, a] = grids[a].ravel()
        return out

    def velocity(self) -> np.ndarray:
        """(K, 3) time-mean velocity per bin (NaN where empty)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.mom / self.mass[:, None]

    def l2_error_stats(self, target: np.ndarray) -> dict:
        """The relative L2 error against ``target`` (K, 3) at the bin centres
        with its jackknife error, noise and systematic parts and its value
        after each block (``vrheo.flow.metrics.l2_error_stats``), plus
        ``block_samples`` (the samples in each of the cumulative points)."""
        nb = min(self.blocks, -(-self.n_samples // self.block_samples))
        out = l2_error_stats(
            self.mass, self.mom, self.b_mass[:nb], self.b_mom[:nb], target, self.dim
        )
        out["cumulative_samples"] = [
            min((b + 1) * self.block_samples, self.n_samples) for b in range(nb)
        ]
        if nb:  # the last block takes any samples beyond
            out["cumulative_samples"][-1] = self.n_samples
        return out
