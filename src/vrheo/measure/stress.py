"""Irving-Kirkwood (Hardy) stress in bins and the global virial stress.

docs/theory.md section 7. For a bin ``Omega_a`` of volume ``V_a`` (constant
weight), with ``f_ij`` the pair force on ``i`` due to ``j`` and
``r_ij = r_i - r_j`` (minimum image):

.. math::
    \\sigma^a = -\\frac{1}{V_a}\\Big[
        \\sum_{i\\in\\Omega_a} m\\,\\tilde v_i\\otimes\\tilde v_i
        + \\sum_{i<j} \\ell^a_{ij}\\, f_{ij}\\otimes r_{ij}\\Big]

``tilde v_i = v_i - vbar(r_i)`` is the peculiar velocity relative to the
streaming (imposed) field, ``ell^a_ij in [0, 1]`` the fraction of the straight
segment ``r_i -> r_i - r_ij`` lying in ``Omega_a`` (clipped per axis; images
of the segment shifted by the periodic / Lees-Edwards box vectors are tested
for segments that leave the box). The first index of ``f (x) r`` is the force
component; the tensor is not symmetrised. Units: stress = force/length^(D-1).

The pair forces are evaluated by the same inline functions and with the same
arguments as the integrator (``compute_sdpd_forces``): ``physics.sdpd_pair``
(``pair_separation``, ``sdpd_pair``) with the per-particle ``1/d`` and
``1/sqrt(d)`` of the state, the step's ``sim.pair_params()`` (pair random
numbers of the current step) and velocities ``state.vel_pred``, so the stress
and the dynamics can never disagree.
Conventions:

* Each unordered pair is visited once, from the lower row ``i < j`` of the
  (symmetric) Verlet list; the force is evaluated from ``i``'s side, which is
  exactly the negative of ``j``'s side (antisymmetric minimum image, symmetric
  pair noise).
* Pairs of two frozen (wall) particles exert no force in the dynamics and are
  skipped; frozen particles have no kinetic term.
* The stress is split into parts ``PART_KINETIC``, ``PART_CONSERVATIVE``,
  ``PART_DISSIPATIVE``, ``PART_RANDOM``, ``PART_BONDED``; the total is their
  sum (the random part has zero mean and may be left out as variance
  reduction, docs/theory.md section 7).
* Parallel pattern, deterministic for any thread count: a single bin (the
  default, e.g. the core) uses ``one_bin_pair_virial_rows``, per-row sums in
  registers reduced serially; a bin grid uses ``bin_ik_stress``, rows split
  into a fixed number of chunks (``N_CHUNKS``, independent of the thread
  count), one bin buffer per chunk, buffers reduced serially in chunk order.
* The pair pass runs over the engine's half (j > i) Verlet list ``sim.nlist``.
* Modules: ``geometry.segments`` (segment clipping and deposition),
  ``measure.ik_kernels`` (the compiled kernels and the part indices), this
  module (bin grids, the Python drivers and the sampler; it re-exports the
  kernels' public names).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..geometry.segments import region_fraction, segment_fraction
from ..neighbors.verlet import minimum_image
from .ik_kernels import (
    N_CHUNKS,
    N_PARTS,
    PART_BONDED,
    PART_CONSERVATIVE,
    PART_DISSIPATIVE,
    PART_KINETIC,
    PART_NAMES,
    PART_RANDOM,
    bin_extra_pair_virial,
    bin_ik_stress,
    bin_kinetic,
    global_pair_virial,
    one_bin_pair_virial_rows,
)

__all__ = [
    "N_CHUNKS",
    "N_PARTS",
    "PART_BONDED",
    "PART_CONSERVATIVE",
    "PART_DISSIPATIVE",
    "PART_KINETIC",
    "PART_NAMES",
    "PART_RANDOM",
    "BinGrid",
    "BondedFn",
    "StreamingFn",
    "StressSampler",
    "bin_extra_pair_virial",
    "bin_ik_stress",
    "bin_kinetic",
    "global_pair_virial",
    "global_virial_stress",
    "ik_stress",
    "ik_stress_sums",
    "one_bin_pair_virial_rows",
    "peculiar_velocity",
    "region_fraction",
    "segment_fraction",
    "total_stress",
]


BondedFn = Callable[[object], tuple[np.ndarray, np.ndarray, np.ndarray]]
StreamingFn = Callable[[np.ndarray], np.ndarray]


class BinGrid:
    """A regular grid of bins over a rectangular region ``[lo, hi)``.

    Args:
        box_L: (3,) box lengths (``sim.L``). dim: 2 or 3.
        region: ``(lo, hi)`` corners (D or 3 values each), an object with
            ``lo`` and ``hi`` attributes, or ``None`` for the whole box. The
            region must lie inside the box ``[0, L)``.
        bins: bins per axis (an int for every axis, or D ints); default 1.

    Bin ``a`` has index ``(iz nb_y + iy) nb_x + ix``; ``centres`` (n_bins, 3).
    """

    def __init__(
        self,
        box_L: np.ndarray,
        dim: int,
        region: object = None,
        bins: int | Sequence[int] = 1,
    ) -> None:
        from ..errors import ConfigError

        self.dim = dim
        L = np.asarray(box_L, dtype=np.float64)
        lo = np.zeros(3)
        hi = L.copy()
        if region is not None:
            if hasattr(region, "lo") and hasattr(region, "hi"):
                rlo, rhi = region.lo, region.hi
            else:
                rlo, rhi = region
            rlo = np.asarray(rlo, dtype=np.float64)
            rhi = np.asarray(rhi, dtype=np.float64)
            lo[: rlo.shape[0]] = rlo[:3]
            hi[: rhi.shape[0]] = rhi[:3]
        if dim == 2:
            lo[2], hi[2] = 0.0, L[2]
        for k in range(dim):
            if not (0.0 <= lo[k] < hi[k] <= L[k] * (1 + 1e-12)):
                raise ConfigError(
                    "region",
                    (tuple(lo[:dim]), tuple(hi[:dim])),
                    f"lo < hi inside the box [0, {L[k]:g}) on axis {k}",
                )
        nb = np.ones(3, dtype=np.int64)
        if isinstance(bins, int | np.integer):
            nb[:dim] = int(bins)
        else:
            bins = list(bins)
            if len(bins) not in (dim, 3):
                raise ConfigError("bins", bins, f"{dim} integers")
            nb[:dim] = bins[:dim]
        if np.any(nb < 1):
            raise ConfigError("bins", tuple(nb[:dim]), "integers >= 1")
        self.lo = lo
        self.hi = hi
        self.nb = nb
        self.width = (hi - lo) / nb
        self.exact_box = bool(
            np.all(nb == 1)
            and np.all(lo[:dim] == 0.0)
            and np.all(np.abs(hi[:dim] - L[:dim]) <= 1e-12 * L[:dim])
        )
        self.n_bins = int(np.prod(nb))
        self.bin_volume = float(np.prod(self.width[:dim]))
        self.volume = float(np.prod((hi - lo)[:dim]))
        ix = (np.arange(self.n_bins) % nb[0]).astype(np.float64)
        iy = ((np.arange(self.n_bins) // nb[0]) % nb[1]).astype(np.float64)
        iz = (np.arange(self.n_bins) // (nb[0] * nb[1])).astype(np.float64)
        self.centres = np.stack(
            [
                lo[0] + (ix + 0.5) * self.width[0],
                lo[1] + (iy + 0.5) * self.width[1],
                lo[2] + (iz + 0.5) * self.width[2],
            ],
            axis=1,
        )
        if dim == 2:
            self.centres[:, 2] = 0.0


def peculiar_velocity(
    vel: np.ndarray, pos: np.ndarray, streaming: StreamingFn | None
) -> np.ndarray:
    """``v - vbar(r)`` with ``streaming`` a callable (N,3) -> (N,3), or ``v``."""
    if streaming is None:
        return vel
    vbar = np.asarray(streaming(pos), dtype=np.float64)
    return np.ascontiguousarray(vel - vbar)


def _same_grid(grid: BinGrid, sim) -> bool:
    """Whether the engine's fused virial of this step (``sim.pair_virial_mode``
    over ``sim.pair_virial_grid``) is by part over ``grid``."""
    mode = sim.pair_virial_mode
    if grid.exact_box:
        return mode == 1
    other = sim.pair_virial_grid
    if mode not in (3, 4) or other is None or other.n_bins != grid.n_bins:
        return False
    return bool(
        np.array_equal(other.lo, grid.lo)
        and np.array_equal(other.hi, grid.hi)
        and np.array_equal(other.nb, grid.nb)
    )


def _pair_virial_pass(
    sim, grid: BinGrid, force_clipping: bool, random: bool, out: np.ndarray
) -> None:
    """Add the pair virial per bin and part to ``out`` in a pass of its own."""
    st = sim.state
    start, nbrs = sim.nlist.start, sim.nlist.nbrs
    pp = sim.pair_params()
    if not random:
        pp = pp.without_noise()
    if grid.n_bins == 1 and not force_clipping:
        acc = np.zeros((st.n, 27))
        one_bin_pair_virial_rows(
            st.pos,
            st.vel_pred,
            st.d,
            st.P,
            st.inv_d,
            st.inv_sqrt_d,
            st.tag,
            st.frozen,
            start,
            nbrs,
            sim.L,
            st.dim,
            sim.le_offset,
            sim.le_dv,
            pp,
            grid.exact_box,
            grid.lo,
            grid.hi,
            acc,
        )
        out[0, 1:4] = acc.sum(axis=0).reshape(3, 3, 3)
    else:
        bin_ik_stress(
            st.pos,
            st.vel_pred,
            st.d,
            st.P,
            st.inv_d,
            st.inv_sqrt_d,
            st.tag,
            st.frozen,
            start,
            nbrs,
            sim.L,
            st.dim,
            sim.le_offset,
            sim.le_dv,
            pp,
            grid.lo,
            grid.width,
            grid.nb,
            grid.exact_box and not force_clipping,
            min(N_CHUNKS, max(st.n, 1)),
            out,
        )


def ik_stress_sums(
    sim,
    grid: BinGrid,
    streaming: StreamingFn | None = None,
    bonded=None,
    force_clipping: bool = False,
    random: bool = True,
    fused: bool = True,
) -> np.ndarray:
    """Sums ``sum m v~ v~`` and ``sum ell f (x) r`` per bin and part (not /V).

    Args:
        sim: a ``Simulation`` after at least one completed step (the pair
            forces are re-evaluated with ``state.vel_pred``, the velocities of
            the step's dissipative forces; before the first step the engine
            evaluates forces with ``state.vel`` instead). For the whole box as
            one bin, the virial the engine summed in this step's force pass
            (``sim.pair_virial``, when an operation asked for it) is used
            instead of a second pass.
        grid: the bins. streaming: the streaming field (callable) or None.
        bonded: optional callable ``bonded(sim) -> (i_rows, j_rows, f_ij)``
            of extra pair forces (e.g. FENE bonds) on ``i`` due to ``j``.
        force_clipping: use the general segment-clipping path even for the
            whole box as one bin (for tests).
        random: evaluate the random-force virial; False leaves that part
            exactly zero and skips the pair random numbers (cheaper; the
            random virial has zero mean, docs/theory.md section 7).
        fused: use the engine's fused virial of this step when there is one
            (whole box, one bin); False always makes a pass of its own.

    Returns:
        (n_bins, N_PARTS, 3, 3) sums [force length].
    """
    st = sim.state
    out = np.zeros((grid.n_bins, N_PARTS, 3, 3))
    fused = (
        fused
        and not force_clipping
        and getattr(sim, "pair_virial_step", -1) == st.step
        and _same_grid(grid, sim)
    )
    if fused and grid.n_bins > 1:
        # the integrator's force pass of this step summed the bins already
        out[:, 1:4] = sim.pair_virial_bins
        if not random:
            out[:, PART_RANDOM] = 0.0
    elif fused:
        out[0, 1:4] = sim.pair_virial.sum(axis=0).reshape(3, 3, 3)
        if not random:
            out[0, PART_RANDOM] = 0.0
    else:
        _pair_virial_pass(sim, grid, force_clipping, random, out)
    vpec = peculiar_velocity(st.vel, st.pos, streaming)
    bin_kinetic(
        st.pos, vpec, st.mass, st.frozen, grid.lo, grid.width, grid.nb, st.dim, out
    )
    if bonded is not None:
        bi, bj, bf = bonded(sim)
        bin_extra_pair_virial(
            st.pos,
            np.asarray(bi, dtype=np.int64),
            np.asarray(bj, dtype=np.int64),
            np.ascontiguousarray(bf, dtype=np.float64),
            sim.L,
            st.dim,
            sim.le_offset,
            grid.lo,
            grid.width,
            grid.nb,
            grid.exact_box,
            PART_BONDED,
            out,
        )
    return out


def ik_stress(
    sim,
    region: object = None,
    bins: int | Sequence[int] = 1,
    streaming: StreamingFn | None = None,
    bonded=None,
) -> np.ndarray:
    """Instantaneous IK stress per bin and part, ``sigma^a`` (n_bins, 5, 3, 3).

    ``sigma^a_part = -sums / V_a``; the total stress is ``.sum(axis=1)``.
    See ``BinGrid`` for ``region`` and ``bins``.
    """
    grid = BinGrid(sim.L, sim.state.dim, region, bins)
    return -ik_stress_sums(sim, grid, streaming, bonded) / grid.bin_volume


def global_virial_stress(
    sim, streaming: StreamingFn | None = None, bonded=None
) -> np.ndarray:
    """Global virial stress of the whole box by part, (N_PARTS, 3, 3).

    ``sigma = -(1/V)[sum_i m v~_i v~_i + sum_{i<j} f_ij (x) r_ij]`` with no
    segment clipping (an independent code path from ``bin_ik_stress``).
    """
    st, nl = sim.state, sim.nlist
    out = np.zeros((N_PARTS, 3, 3))
    global_pair_virial(
        st.pos,
        st.vel_pred,
        st.d,
        st.P,
        st.inv_d,
        st.inv_sqrt_d,
        st.tag,
        st.frozen,
        nl.start,
        nl.nbrs,
        sim.L,
        st.dim,
        sim.le_offset,
        sim.le_dv,
        sim.pair_params(),
        out,
    )
    dim = st.dim
    vpec = peculiar_velocity(st.vel, st.pos, streaming)[:, :dim]
    m = st.mass * (st.frozen == 0)
    out[PART_KINETIC, :dim, :dim] = np.einsum("i,ia,ib->ab", m, vpec, vpec)
    if bonded is not None:
        bi, bj, bf = bonded(sim)
        for i, j, f in zip(np.asarray(bi), np.asarray(bj), np.asarray(bf), strict=True):
            r = minimum_image(
                st.pos[i, 0],
                st.pos[i, 1],
                st.pos[i, 2],
                st.pos[j, 0],
                st.pos[j, 1],
                st.pos[j, 2],
                sim.L,
                dim,
                sim.le_offset,
            )[:3]
            out[PART_BONDED, :dim, :dim] += np.outer(f[:dim], np.asarray(r)[:dim])
    return -out / st.box.volume


class StressSampler:
    """Post-step operation: time-averaged IK stress in bins over a region.

    Args:
        region: ``(lo, hi)`` or an object with ``lo``/``hi`` (e.g. the core);
            ``None`` = whole box.
        bins: bins per axis (default one bin = the whole region).
        period: sample every ``period`` steps.
        streaming: callable (N,3) positions -> (N,3) imposed streaming
            velocity, subtracted in the kinetic part (None = 0).
        bonded: optional callable ``bonded(sim) -> (i_rows, j_rows, f_ij)``.
        start: first step sampled (samples with ``step < start`` are skipped).
        random_virial: evaluate the random-force part (default). False leaves
            it zero and skips the pair random numbers, ~1/4 cheaper; the
            random virial has zero mean, so leaving it out is an unbiased
            variance reduction (docs/theory.md section 7), the same as
            ``total_series(include_random=False)``.
        fused_virial: with one bin (the whole box, or a region such as the
            core), let the engine sum the pair virial inside the force pass of
            the sampled steps (default) instead of a second pass over the
            pairs; the same forces and segment fractions, summed in another
            order (round-off). Of several one-bin samplers on one step, the
            engine serves one (the whole box first); the others make their
            own pass.

    Attributes after a run:
        ``n_samples``; ``mean`` (n_bins, N_PARTS, 3, 3) time-averaged stress
        per bin and part; ``series`` (n_samples, N_PARTS, 3, 3) the
        whole-region stress of every sample (for statistics); ``steps``.
    """

    def __init__(
        self,
        region: object = None,
        bins: int | Sequence[int] = 1,
        period: int = 1,
        streaming: StreamingFn | None = None,
        bonded=None,
        start: int = 0,
        random_virial: bool = True,
        fused_virial: bool = True,
    ) -> None:
        from ..errors import ConfigError

        if not (isinstance(period, int | np.integer) and period >= 1):
            raise ConfigError("period", period, "an integer >= 1")
        self.random_virial = bool(random_virial)
        self.fused_virial = bool(fused_virial)
        self._fused = False
        self.pair_virial_grid: BinGrid | None = None
        self.region = region
        self.bins = bins
        self.period = int(period)
        self.streaming = streaming
        self.bonded = bonded
        self.start = int(start)
        self.grid: BinGrid | None = None
        self._sum: np.ndarray | None = None
        self._series: list[np.ndarray] = []
        self.steps: list[int] = []
        self.n_samples = 0

    def attach(self, sim) -> None:
        """Build the bin grid for the simulation's box."""
        self.grid = BinGrid(sim.L, sim.state.dim, self.region, self.bins)
        self._sum = np.zeros((self.grid.n_bins, N_PARTS, 3, 3))
        # the engine sums the virial in its force pass: the whole box, or with
        # segment fractions a region such as the core, or its bins
        self._fused = self.fused_virial
        self.pair_virial_grid = self.grid

    def wants_pair_virial(self, step: int) -> bool:
        """Whether the engine should sum the pair virial in the force pass of
        ``step`` (over ``pair_virial_grid``): on this sampler's steps; then
        no second pass over the pairs is needed."""
        return self._fused and step >= self.start and step % self.period == 0

    def __call__(self, sim) -> None:
        """Sample the stress of the current (completed) step."""
        if sim.state.step < self.start:
            return
        if self.grid is None:
            self.attach(sim)
        g = self.grid
        sums = ik_stress_sums(
            sim,
            g,
            self.streaming,
            self.bonded,
            random=self.random_virial,
            fused=self.fused_virial,
        )
        self._sum += -sums / g.bin_volume
        self._series.append(-sums.sum(axis=0) / g.volume)
        self.steps.append(sim.state.step)
        self.n_samples += 1

    def reset(self) -> None:
        """Forget all samples (e.g. after equilibration)."""
        if self._sum is not None:
            self._sum[:] = 0.0
        self._series = []
        self.steps = []
        self.n_samples = 0

    @property
    def mean(self) -> np.ndarray:
        """Time-averaged stress per bin and part, (n_bins, N_PARTS, 3, 3)."""
        if self.n_samples == 0:
            raise RuntimeError("StressSampler has no samples yet")
        return self._sum / self.n_samples

    @property
    def series(self) -> np.ndarray:
        """Whole-region stress per sample and part, (n_samples, N_PARTS, 3, 3)."""
        if self.n_samples == 0:
            return np.zeros((0, N_PARTS, 3, 3))
        return np.array(self._series)

    def total_series(self, include_random: bool = True) -> np.ndarray:
        """Whole-region total stress per sample, (n_samples, 3, 3)."""
        return total_stress(self.series, include_random)


def total_stress(parts: np.ndarray, include_random: bool = True) -> np.ndarray:
    """Sum of the parts (axis -3) of a stress array ``(..., N_PARTS, 3, 3)``.

    ``include_random=False`` leaves out the random virial (zero mean; an
    unbiased variance reduction, docs/theory.md section 7).
    """
    parts = np.asarray(parts)
    tot = parts.sum(axis=-3)
    if not include_random:
        tot = tot - parts[..., PART_RANDOM, :, :]
    return tot
