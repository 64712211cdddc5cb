"""Binned flow metrics of the core (and of Omega_bc).

docs/theory.md sections 8 and 11 (item 13), section 7 for the measured core rate.
A :class:`FlowFieldSampler` is a post-step operation (``period`` steps apart)
that accumulates, per bin of edge ``bin_size`` (default ``0.5 h``, the seed's
bins) tiling a region box:

* the particle count and the sum of velocities -> the binned mean velocity
  ``v_k`` [length/time];
* ``sum m |v_i - v_bar(r_i)|^2`` -> the temperature map
  ``kT_k = <m |v - v_bar|^2> / D`` [energy] (peculiar velocities relative to
  the imposed field at the particle, docs/theory.md section 7);
* ``sum m d_i`` (SPH mass density of the summation, docs/theory.md section 2) -> the
  density map and its fluctuation relative to the mean over bins.

Derived quantities:

* the relative L2 error of the binned field against the theory in the same
  bins (``v_bar`` at the bin centres, exact bin average for a linear flow):

  .. math:: E = \\frac{\\lVert v - \\bar v\\rVert_2}{\\lVert\\bar v\\rVert_2}
     = \\Big[\\frac{\\sum_k |v_k - \\bar v_k|^2}{\\sum_k|\\bar v_k|^2}\\Big]^{1/2}

  (sum over non-empty bins; not the seed's L1 "norm", singular at stagnation
  points, docs/theory.md section 11.13), with a jackknife error over sample
  blocks and an
  estimate of the part of ``E`` that is thermal noise;
* the measured core velocity gradient ``G`` from a count-weighted linear
  least-squares fit ``v_k = v_0 + G (x_k - x_ref)`` of the binned field (the
  "measured core rate" entering the rheology, docs/theory.md section 7).

Blocks of ``block_samples`` samples are kept for the error estimates.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import ConfigError
from .domain import REGION_BC, REGION_BUFFER, REGION_CORE, FlowDomain, classify_regions
from .fields import VelocityField, as_field

if TYPE_CHECKING:
    from ..operations import SimulationView


@njit(cache=True)
def accumulate_bins(
    pos, vel, vbar, mass, dens, rows, lo, inv_bin, nbin, dim, count, sum_v, sum_pec2,
    sum_rho,
):  # fmt: skip
    """Add one sample of the ``rows`` particles to the bin accumulators.

    Args:
        pos, vel: (N, 3) positions and velocities.
        vbar: (M, 3) target velocity at each row's position.
        mass, dens: (N,) masses and number densities d_i.
        rows: (M,) int64 rows to bin. lo: (3,) origin of the bins.
        inv_bin: (3,) inverse bin edges. nbin: (3,) int64 bins per axis (1 on
            z in 2D).
        count: (B,) int64, sum_v: (B, 3), sum_pec2: (B,), sum_rho: (B,)
            accumulators over the flattened bins (C order of (i, j, k)).
    """
    for k in range(rows.shape[0]):
        i = rows[k]
        b = 0
        inside = True
        for a in range(3):
            q = 0
            if a < dim:
                q = math.floor((pos[i, a] - lo[a]) * inv_bin[a])
                if q < 0 or q >= nbin[a]:
                    inside = False
            b = b * nbin[a] + q
        if not inside:
            continue
        count[b] += 1
        s = 0.0
        for a in range(dim):
            sum_v[b, a] += vel[i, a]
            u = vel[i, a] - vbar[k, a]
            s += u * u
        sum_pec2[b] += mass[i] * s
        sum_rho[b] += mass[i] * dens[i]


def fit_linear_field(
    centres: np.ndarray, v: np.ndarray, weights: np.ndarray, dim: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weighted least squares ``v_k = v_0 + G (x_k - x_ref)``.

    Args:
        centres: (K, 3) bin centres. v: (K, >=D) binned velocities.
        weights: (K,) weights (sample counts); bins with weight 0 are ignored.
        dim: 2 or 3.

    Returns:
        ``(G, v_0, x_ref)``: (D, D) gradient ``G_ab = dv_a/dx_b`` [1/time],
        (D,) velocity at ``x_ref`` and the (D,) weighted centroid ``x_ref``.
    """
    ok = weights > 0
    w = weights[ok].astype(np.float64)
    x = centres[ok, :dim]
    y = v[ok, :dim]
    x_ref = (w[:, None] * x).sum(axis=0) / w.sum()
    A = np.hstack([np.ones((x.shape[0], 1)), x - x_ref])
    sw = np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(A * sw, y * sw, rcond=None)
    return coef[1:].T.copy(), coef[0].copy(), x_ref


class FlowFieldSampler:
    """Post-step sampler of the binned velocity, temperature and density maps.

    Args:
        domain: the ``FlowDomain``.
        field: the target field ``v_bar`` (VelocityField, callable or (D, D)).
        bin_size: bin edge [length]; default ``0.5 h`` of the simulation's
            fluid. Rounded so that an integer number of bins tiles the region
            box per axis.
        period: steps between samples (>= 1).
        region: ``"core"`` (bins tile the core), ``"bc"`` (bins tile the outer
            box of Omega_bc, only Omega_bc particles binned; core bins stay
            empty) or ``"inner"`` (core and Omega_bc together).
        block_samples: samples per block of the error estimates.
        start_step: samples only at steps >= start_step (discard a transient).
    """

    category = "sampler"

    def __init__(
        self,
        domain: FlowDomain,
        field: object,
        bin_size: float | None = None,
        period: int = 1,
        region: str = "core",
        block_samples: int = 100,
        start_step: int = 0,
    ) -> None:
        if not (isinstance(period, int | np.integer) and period >= 1):
            raise ConfigError("period", period, "an integer number of steps >= 1")
        if region not in ("core", "bc", "inner"):
            raise ConfigError("region", region, "'core', 'bc' or 'inner'")
        if bin_size is not None and not bin_size > 0:
            raise ConfigError("bin_size", bin_size, "a length > 0")
        if not (isinstance(block_samples, int | np.integer) and block_samples >= 1):
            raise ConfigError("block_samples", block_samples, "an integer >= 1")
        self.domain = domain
        self.field: VelocityField = as_field(field, domain.dim)
        self.period = int(period)
        self.region = region
        self.block_samples = int(block_samples)
        self.start_step = int(start_step)
        self.bin_size = bin_size
        self.dim = domain.dim
        if region == "core":
            self.lo, self.hi = domain.core_lo.copy(), domain.core_hi.copy()
        else:
            self.lo, self.hi = domain.bc_lo.copy(), domain.bc_hi.copy()
        self._codes = {
            "core": (REGION_CORE,),
            "bc": (REGION_BC,),
            "inner": (REGION_CORE, REGION_BC),
        }[region]
        # bins per axis; set from bin_size now, or from the fluid's h on attach
        self.nbin: np.ndarray = np.zeros(0, dtype=np.int64)
        if bin_size is not None:
            self._set_bins(bin_size)

    # -- set-up ------------------------------------------------------------------
    def _set_bins(self, bin_size: float) -> None:
        dim = self.dim
        ext = self.hi[:dim] - self.lo[:dim]
        self.nbin = np.ones(3, dtype=np.int64)
        self.nbin[:dim] = np.maximum(1, np.rint(ext / bin_size)).astype(np.int64)
        self.bin_edge = np.ones(3)
        self.bin_edge[:dim] = ext / self.nbin[:dim]
        self.inv_bin = 1.0 / self.bin_edge
        nb = int(np.prod(self.nbin))
        idx = np.stack(
            np.meshgrid(*[np.arange(n) for n in self.nbin], indexing="ij"), axis=-1
        ).reshape(nb, 3)
        self.centres = self.lo[None, :] + (idx + 0.5) * self.bin_edge[None, :]
        if dim == 2:
            self.centres[:, 2] = 0.0
        self.bin_volume = float(np.prod(self.bin_edge[:dim]))
        self.reset()

    def reset(self) -> None:
        """Drop all samples."""
        nb = int(np.prod(self.nbin))
        self.n_samples = 0
        self.count = np.zeros(nb, dtype=np.int64)
        self.sum_v = np.zeros((nb, 3))
        self.sum_pec2 = np.zeros(nb)
        self.sum_rho = np.zeros(nb)
        self._blocks: list[tuple[np.ndarray, np.ndarray]] = []
        self._block_count = np.zeros(nb, dtype=np.int64)
        self._block_sum = np.zeros((nb, 3))
        self._block_n = 0

    def attach(self, sim: SimulationView) -> None:
        """Default bin size 0.5 h from the simulation's fluid."""
        if self.nbin.size == 0:
            self._set_bins(0.5 * sim.fluid.h)

    @property
    def grid_shape(self) -> tuple[int, ...]:
        """Bins per axis, (n_x, n_y[, n_z])."""
        return tuple(int(n) for n in self.nbin[: self.dim])

    # -- sampling ----------------------------------------------------------------
    def __call__(self, sim: SimulationView) -> None:
        """Sample the current state (post-step operation)."""
        st = sim.state
        if st.step < self.start_step:
            return
        if self.nbin.size == 0:
            self.attach(sim)
        self.sample(st.pos, st.vel, st.mass, st.d)

    def sample(
        self, pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, dens: np.ndarray
    ) -> None:
        """Add one sample from (N, 3) ``pos``, ``vel`` and (N,) ``mass``, ``dens``."""
        if self.nbin.size == 0:
            raise ConfigError("bin_size", None, "a bin size (or attach to a sim)")
        d = self.domain
        region = np.empty(pos.shape[0], dtype=np.int8)
        classify_regions(pos, d.core_lo, d.core_hi, d.bc_lo, d.bc_hi, d.dim, region)
        if len(self._codes) == 1:
            rows = np.flatnonzero(region == self._codes[0])
        else:
            rows = np.flatnonzero(region != REGION_BUFFER)
        vbar = self.field(pos[rows])
        c0 = self.count.copy()
        v0 = self.sum_v.copy()
        accumulate_bins(
            pos, vel, vbar, mass, dens, rows, self.lo, self.inv_bin, self.nbin,
            self.dim, self.count, self.sum_v, self.sum_pec2, self.sum_rho,
        )  # fmt: skip
        self._block_count += self.count - c0
        self._block_sum += self.sum_v - v0
        self._block_n += 1
        self.n_samples += 1
        if self._block_n == self.block_samples:
            self._blocks.append((self._block_count.copy(), self._block_sum.copy()))
            self._block_count[:] = 0
            self._block_sum[:] = 0.0
            self._block_n = 0

    # -- maps ----------------------------------------------------------------------
    def _grid(self, a: np.ndarray) -> np.ndarray:
        return a.reshape(*self.grid_shape, *a.shape[1:])

    def _mean_v(self, count: np.ndarray, sum_v: np.ndarray) -> np.ndarray:
        out = np.full((count.shape[0], self.dim), np.nan)
        ok = count > 0
        out[ok] = sum_v[ok, : self.dim] / count[ok, None]
        return out

    def mean_velocity(self, flat: bool = False) -> np.ndarray:
        """Binned mean velocity [length/time], (n_x, n_y[, n_z], D); NaN if empty."""
        v = self._mean_v(self.count, self.sum_v)
        return v if flat else self._grid(v)

    def target_velocity(self, flat: bool = False) -> np.ndarray:
        """``v_bar`` at the bin centres, same layout as :meth:`mean_velocity`."""
        v = self.field(self.centres)[:, : self.dim]
        return v if flat else self._grid(v)

    def _error(self, count: np.ndarray, sum_v: np.ndarray) -> float:
        vt = self.field(self.centres)
        return relative_l2_error(count, sum_v, vt, self.dim)

    def l2_error(self) -> float:
        """Relative L2 error ``||v - v_bar||_2 / ||v_bar||_2`` over non-empty bins."""
        return self._error(self.count, self.sum_v)

    def error_stats(self) -> dict[str, float]:
        """The L2 error with its statistical error and its thermal-noise part
        (:func:`l2_error_stats` over the completed blocks; the error itself
        from all samples): ``error``, ``stderr``, ``noise``, ``systematic``,
        ``n_samples``, ``n_blocks``."""
        nb, K = len(self._blocks), self.count.shape[0]
        counts = np.array([b[0] for b in self._blocks]).reshape(nb, K)
        sums = np.array([b[1] for b in self._blocks]).reshape(nb, K, 3)
        vt = self.field(self.centres)
        out = l2_error_stats(self.count, self.sum_v, counts, sums, vt, self.dim)
        out.pop("cumulative")
        out["n_samples"] = float(self.n_samples)
        return out

    def temperature_map(self, flat: bool = False) -> np.ndarray:
        """``kT_k = sum m|v - v_bar(r)|^2 / (D n_k)`` [energy]; NaN where empty."""
        out = np.full(self.count.shape[0], np.nan)
        ok = self.count > 0
        out[ok] = self.sum_pec2[ok] / (self.dim * self.count[ok])
        return out if flat else self._grid(out)

    def temperature(self) -> float:
        """Kinetic temperature of all binned samples (peculiar to v_bar) [energy]."""
        n = int(self.count.sum())
        return float(self.sum_pec2.sum() / (self.dim * n)) if n else math.nan

    def density_map(self, flat: bool = False, kind: str = "sph") -> np.ndarray:
        """Time-averaged density per bin.

        ``kind="sph"``: mean of ``rho_i = m d_i`` of the particles in the bin
        [mass/length^D]; ``kind="count"``: number density
        ``<n_k> / V_k`` [1/length^D]. NaN where empty.
        """
        out = np.full(self.count.shape[0], np.nan)
        ok = self.count > 0
        if kind == "sph":
            out[ok] = self.sum_rho[ok] / self.count[ok]
        elif kind == "count":
            out = self.count / (max(self.n_samples, 1) * self.bin_volume)
        else:
            raise ConfigError("kind", kind, "'sph' or 'count'")
        return out if flat else self._grid(out)

    def density_fluctuation(self, kind: str = "sph") -> dict[str, float]:
        """Relative density fluctuation ``rho_k / <rho> - 1`` over the bins.

        Returns ``max`` (largest |.|), ``rms`` and the mean density ``mean``.
        """
        rho = self.density_map(flat=True, kind=kind)
        ok = np.isfinite(rho)
        mean = float(rho[ok].mean())
        rel = rho[ok] / mean - 1.0
        return {
            "max": float(np.abs(rel).max()),
            "rms": float(np.sqrt(np.mean(rel**2))),
            "mean": mean,
        }

    def fit_gradient(self) -> dict[str, np.ndarray]:
        """Measured gradient of the binned field (count-weighted least squares).

        Returns a dict: ``L`` (D, D) [1/time], ``v0`` (D,) velocity at
        ``x_ref`` (D,), and ``stderr`` (D, D) of ``L`` (jackknife over the
        sample blocks; NaN with < 2 blocks).
        """
        v = self._mean_v(self.count, self.sum_v)
        G, v0, x_ref = fit_linear_field(self.centres, v, self.count, self.dim)
        nb = len(self._blocks)
        se = np.full((self.dim, self.dim), np.nan)
        if nb >= 2:
            counts = np.array([b[0] for b in self._blocks])
            sums = np.array([b[1] for b in self._blocks])
            tc, ts = counts.sum(axis=0), sums.sum(axis=0)
            G_jack = []
            for b in range(nb):
                c = tc - counts[b]
                vb = self._mean_v(c, ts - sums[b])
                G_jack.append(fit_linear_field(self.centres, vb, c, self.dim)[0])
            Gs = np.array(G_jack)
            se = np.sqrt((nb - 1) / nb * ((Gs - Gs.mean(axis=0)) ** 2).sum(axis=0))
        return {"L": G, "v0": v0, "x_ref": x_ref, "stderr": se}

    def summary(self) -> dict[str, object]:
        """All scalar metrics in one dict (for reports and JSON)."""
        es = self.error_stats()
        fit = self.fit_gradient()
        dens = self.density_fluctuation()
        return {
            "region": self.region,
            "bin_edge": self.bin_edge[: self.dim].tolist(),
            "grid": list(self.grid_shape),
            **{f"l2_{k}": v for k, v in es.items()},
            "kT": self.temperature(),
            "density_max_rel": dens["max"],
            "density_rms_rel": dens["rms"],
            "rho_mean": dens["mean"],
            "L_measured": fit["L"].tolist(),
            "L_stderr": fit["stderr"].tolist(),
        }


def relative_l2_error(
    weight: np.ndarray, total: np.ndarray, target: np.ndarray, dim: int
) -> float:
    """``E = ||v - v_bar||_2 / ||v_bar||_2`` of the binned mean ``v_k =
    total_k / weight_k`` (counts and velocity sums, or masses and momenta)
    against ``target`` (K, 3) at the bin centres, over the non-empty bins
    (docs/theory.md section 11, item 13); inf when ``v_bar`` vanishes there."""
    ok = weight > 0
    v = total[ok, :dim] / weight[ok, None]
    vt = target[ok, :dim]
    den = float(np.sum(vt * vt))
    if den == 0.0:
        return math.inf
    return math.sqrt(float(np.sum((v - vt) ** 2)) / den)


def l2_error_stats(
    weight: np.ndarray,
    total: np.ndarray,
    block_weight: np.ndarray,
    block_total: np.ndarray,
    target: np.ndarray,
    dim: int,
) -> dict:
    """The relative L2 error of a binned velocity field with its errors.

    ``weight`` (K,) and ``total`` (K, 3) are the accumulated bin weights and
    weighted velocity sums (all samples); ``block_weight`` (B, K) and
    ``block_total`` (B, K, 3) the same per block of consecutive samples.
    Returns ``error`` (:func:`relative_l2_error` of the totals), ``stderr``
    (jackknife over the blocks, NaN with < 2), ``noise`` (the error expected
    from the block-to-block scatter of the bin means alone,
    ``[sum_k var(v_k)]^{1/2} / ||v_bar||`` over the bins filled in every
    block), ``systematic`` (``sqrt(max(E^2 - noise^2, 0))``: the part of
    ``E`` that more samples would not remove), ``n_blocks`` and
    ``cumulative`` (E after the first 1, 2, ..., B blocks: the error against
    the number of samples, paper Figs. 3c and 8).
    """
    err = relative_l2_error(weight, total, target, dim)
    nb = int(block_weight.shape[0])
    out = {
        "error": err,
        "stderr": math.nan,
        "noise": math.nan,
        "systematic": math.nan,
        "n_blocks": float(nb),
        "cumulative": [],
    }
    if nb == 0:
        return out
    cw, ct = np.cumsum(block_weight, axis=0), np.cumsum(block_total, axis=0)
    out["cumulative"] = [
        relative_l2_error(cw[b], ct[b], target, dim) for b in range(nb)
    ]
    if nb < 2:
        return out
    tot_w, tot_t = cw[-1], ct[-1]
    rest_w, rest_t = tot_w[None] - block_weight, tot_t[None] - block_total
    jk = np.array(
        [relative_l2_error(rest_w[b], rest_t[b], target, dim) for b in range(nb)]
    )
    out["stderr"] = float(math.sqrt((nb - 1) / nb * np.sum((jk - jk.mean()) ** 2)))
    # variance of each bin's mean from the scatter of the block means
    ok = np.all(block_weight > 0, axis=0)
    bm = block_total[:, ok, :dim] / block_weight[:, ok, None]
    var = bm.var(axis=0, ddof=1) / nb
    vt = target[ok, :dim]
    den = float(np.sum(vt * vt))
    if den > 0:
        noise = math.sqrt(float(var.sum()) / den)
        out["noise"] = noise
        out["systematic"] = math.sqrt(max(err * err - noise * noise, 0.0))
    return out
