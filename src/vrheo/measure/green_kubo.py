"""Equilibrium linear viscoelasticity: the Green-Kubo relaxation modulus.

docs/theory.md section 12. With ``P`` the traceless symmetric part of the
whole-box stress (all parts: kinetic, conservative, dissipative and random),

.. math::
    G(t) = \\frac{V}{C_D\\,k_BT}\\sum_{ab}\\langle P_{ab}(t)\\,P_{ab}(0)\\rangle,
    \\qquad C_2 = 4,\\ C_3 = 10,

(the average over every shear component of an isotropic fluid),
``eta_0 = int_0^inf G(t) dt`` and ``G*(omega) = i omega int_0^inf G(t)
e^{-i omega t} dt``, i.e. ``G' = omega int G sin``, ``G'' = omega int G cos``.

The instantaneous part. SDPD's dissipative and random stresses are
correlated over one step only: the random stress has a variance ~ 1/dt and
gives ``G(0)`` a spike whose weight ``G(0) dt/2`` is finite. Sampled every
step and integrated by the trapezoidal rule, the sum
``dt [C_0/2 + sum_{k>=1} C_k]`` equals the Einstein-Helfand form
``V/(2 kT T) <(int_0^T P dt)^2>`` of the momentum transferred, whatever
``dt``: the spike is counted exactly once. Sampling every ``m > 1`` steps
would weight it ``m`` times, so the correlator is fed every step.

The causal estimator. The random stress ``R`` of a step is linear in random
numbers drawn for that step alone, after every earlier sample, so
``<R(t) X(0)> = 0`` exactly for ``t > 0``. The sampler correlates ``P`` and
``R`` together, and the modulus at lags of one step or more is
``<(P - R)(t) P(0)>``: the same expectation as the plain autocorrelation,
without the products of the later random stress with the past, which are
most of the plain estimate's noise.

The multiple-tau correlator (Ramirez, Sukumaran, Vorselaars and Likhtman,
J. Chem. Phys. 133, 154103 (2010)): level 0 holds the last ``p`` samples and
correlates lags ``0 .. p-1``; every ``m`` samples of level ``k`` are averaged
into one sample of level ``k+1``, whose lags ``p/m .. p-1`` are in units of
``m^(k+1)`` steps. Cost O(levels p) per step and O(levels p) memory, for lags up
to ``(p-1) m^(levels-1)`` steps. The run is split in blocks with a correlator
each, so that ``eta_0`` and ``G(t)`` carry a standard error from the
block-to-block scatter.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..neighbors.verlet import minimum_image
from .ik_kernels import N_PARTS, PART_RANDOM
from .stress import BinGrid, ik_stress_sums

#: correlator shape: p entries per level, averaging factor m
P_ENTRIES = 16
M_AVERAGE = 2


@njit(cache=True)
def correlator_add(w, shift, head, count, corr, ncorr, acc, nacc, p, m):
    """Feed one sample ``w`` (series, channels) to a multiple-tau correlator.

    Arrays (levels first): ``shift`` (L, p, q, c) circular registers, ``head``
    (L,) index of the newest entry, ``count`` (L,) entries held, ``corr``
    (L, p, q, q, c) sums of products ``w_u(now) w_v(now - lag)`` (``u`` the
    later sample's series, ``v`` the earlier one's, channel by channel),
    ``ncorr`` (L, p) their counts, ``acc`` (L, q, c) and ``nacc`` (L,) the
    running block sums feeding the next level.
    """
    n_levels = shift.shape[0]
    q = w.shape[0]
    c = w.shape[1]
    x = w.copy()
    for k in range(n_levels):
        h = (head[k] + 1) % p
        head[k] = h
        for u in range(q):
            for a in range(c):
                shift[k, h, u, a] = x[u, a]
        if count[k] < p:
            count[k] += 1
        j0 = 0 if k == 0 else p // m
        for j in range(j0, count[k]):
            s = (h - j) % p
            for u in range(q):
                for v in range(q):
                    for a in range(c):
                        corr[k, j, u, v, a] += x[u, a] * shift[k, s, v, a]
            ncorr[k, j] += 1
        for u in range(q):
            for a in range(c):
                acc[k, u, a] += x[u, a]
        nacc[k] += 1
        if nacc[k] < m:
            return
        for u in range(q):
            for a in range(c):
                x[u, a] = acc[k, u, a] / m
                acc[k, u, a] = 0.0
        nacc[k] = 0


@njit(cache=True)
def random_stress_from_virial(pair_virial, volume, out):
    """The random part ``-(sum_pairs f^R (x) r)/V`` (3, 3) of the whole-box
    stress from the engine's fused virial of this step: by part (n_blocks,
    27; the random block is the third of nine) or the total and its random
    part (n_blocks, 18; the second)."""
    for a in range(3):
        for b in range(3):
            out[a, b] = 0.0
    o = 18 if pair_virial.shape[1] == 27 else 9
    for r in range(pair_virial.shape[0]):
        for k in range(9):
            out[k // 3, k % 3] += pair_virial[r, o + k]
    for a in range(3):
        for b in range(3):
            out[a, b] = -out[a, b] / volume


@njit(cache=True)
def box_stress_from_virial(pair_virial, vel, mass, frozen, dim, volume, out):
    """Whole-box total stress ``-(sum_i m v v + sum_pairs f (x) r)/V`` (3, 3)
    from the engine's fused virial of this step, one row per block of the
    neighbour list, (n_blocks, 27) by part (conservative, dissipative,
    random) or (n_blocks, 18) the total (its first nine columns; its random
    part follows); the same numbers as ``ik_stress_sums`` over the box as
    one bin, summed in one pass without Python overhead."""
    for a in range(3):
        for b in range(3):
            out[a, b] = 0.0
    parts = 3 if pair_virial.shape[1] == 27 else 1
    for r in range(pair_virial.shape[0]):
        for k in range(9):
            for p in range(parts):
                out[k // 3, k % 3] += pair_virial[r, 9 * p + k]
    # the kinetic sums in scalars: accumulating into ``out`` (which the
    # compiler must assume may alias ``vel``) costs a store per term
    kxx = kxy = kxz = kyy = kyz = kzz = 0.0
    for i in range(vel.shape[0]):
        if frozen[i] == 0:
            m = mass[i]
            vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
            kxx += m * vx * vx
            kxy += m * vx * vy
            kyy += m * vy * vy
            if dim == 3:
                kxz += m * vx * vz
                kyz += m * vy * vz
                kzz += m * vz * vz
    kin = ((kxx, kxy, kxz), (kxy, kyy, kyz), (kxz, kyz, kzz))
    for a in range(dim):
        for b in range(dim):
            out[a, b] += kin[a][b]
    for a in range(3):
        for b in range(3):
            out[a, b] = -out[a, b] / volume


@njit(cache=True)
def add_bond_virial(pos, i_rows, j_rows, f_ij, L, dim, le_offset, volume, out):
    """Add the bonds' ``-(1/V) sum_k f_k (x) r_ij`` to the box stress ``out``
    (3, 3): ``f_ij`` (M, 3) the force on row ``i_rows`` due to ``j_rows``,
    ``r_ij = x_i - x_j`` by the minimum image (the bonded part of
    ``ik_stress_sums`` over the box as one bin, without its Python overhead)."""
    for k in range(i_rows.shape[0]):
        i = i_rows[k]
        j = j_rows[k]
        rx, ry, rz, _ = minimum_image(
            pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2],
            L, dim, le_offset,
        )  # fmt: skip
        r = (rx, ry, rz)
        for a in range(dim):
            for b in range(dim):
                out[a, b] -= f_ij[k, a] * r[b] / volume


class MultipleTauCorrelator:
    """Online auto- and cross-correlation of ``series`` series of ``channels``
    channels each at log-spaced lags.

    Every product ``w_u(t + lag) w_v(t)`` of series ``u`` (the later sample)
    and ``v`` (the earlier one) is kept, channel by channel; with one series
    (the default) that is the autocorrelation of each channel.

    Args:
        channels: channels per series.
        levels: number of levels; the longest lag is ``(p-1) m^(levels-1)``
            samples.
        p, m: entries per level and averaging factor (defaults 16, 2).
        series: number of series fed together (each sample is (series,
            channels)).
    """

    def __init__(
        self,
        channels: int,
        levels: int,
        p: int = P_ENTRIES,
        m: int = M_AVERAGE,
        series: int = 1,
    ) -> None:
        if p % m:
            raise ValueError("p must be a multiple of m")
        self.channels, self.levels, self.p, self.m = channels, levels, p, m
        self.series = q = int(series)
        self.shift = np.zeros((levels, p, q, channels))
        self.head = np.full(levels, -1, dtype=np.int64)
        self.count = np.zeros(levels, dtype=np.int64)
        self.corr = np.zeros((levels, p, q, q, channels))
        self.ncorr = np.zeros((levels, p), dtype=np.int64)
        self.acc = np.zeros((levels, q, channels))
        self.nacc = np.zeros(levels, dtype=np.int64)

    def add(self, w: np.ndarray) -> None:
        """Feed one sample: (channels,) with one series, else (series, channels)."""
        x = np.ascontiguousarray(w, dtype=np.float64).reshape(
            self.series, self.channels
        )
        correlator_add(
            x, self.shift, self.head, self.count, self.corr, self.ncorr, self.acc,
            self.nacc, self.p, self.m,
        )  # fmt: skip

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lags, C)``: lags in samples (K,), and the mean products at each
        lag with at least one pair: (K, channels) with one series, else
        (K, series, series, channels), ``C[k, u, v]`` the mean of ``w_u(t +
        lag_k) w_v(t)``."""
        lags, vals = [], []
        for k in range(self.levels):
            j0 = 0 if k == 0 else self.p // self.m
            for j in range(j0, self.p):
                if self.ncorr[k, j] > 0:
                    lags.append(j * self.m**k)
                    vals.append(self.corr[k, j] / self.ncorr[k, j])
        q, c = self.series, self.channels
        shape = (c,) if q == 1 else (q, q, c)
        if not lags:
            return np.zeros(0), np.zeros((0, *shape))
        return np.array(lags, dtype=np.float64), np.array(vals).reshape(-1, *shape)

    _ARRAYS = ("shift", "head", "count", "corr", "ncorr", "acc", "nacc")

    def state_dict(self, prefix: str) -> dict[str, np.ndarray]:
        """Arrays for an exact restart."""
        return {f"{prefix}/{a}": getattr(self, a).copy() for a in self._ARRAYS}

    def load_state_dict(self, d: dict[str, np.ndarray], prefix: str) -> None:
        """Restore :meth:`state_dict`; a checkpoint whose correlator has
        another shape (another version's layout, or another configuration)
        is refused with a ``ValueError`` that names the array."""
        for a in self._ARRAYS:
            ref = getattr(self, a)
            arr = np.asarray(d[f"{prefix}/{a}"], dtype=ref.dtype)
            if arr.shape != ref.shape:
                raise ValueError(
                    f"checkpoint array {prefix}/{a} has shape {arr.shape}, this "
                    f"correlator needs {ref.shape} (a checkpoint of another "
                    "vrheo version or configuration: restart the run)"
                )
            setattr(self, a, arr.copy())


def levels_for(max_lag_steps: float, p: int = P_ENTRIES, m: int = M_AVERAGE) -> int:
    """Fewest levels whose longest lag ``(p-1) m^(L-1)`` reaches ``max_lag_steps``."""
    n = 1
    while (p - 1) * m ** (n - 1) < max_lag_steps:
        n += 1
    return n


def shear_channels(sigma: np.ndarray, dim: int) -> np.ndarray:
    """The independent components of the traceless symmetric part of a
    (3, 3) stress, weighted so that the sum of their squares is
    ``sum_ab P_ab^2``: diagonals ``P_aa``, off-diagonals ``sqrt(2) P_ab``."""
    out = np.empty(dim * (dim + 1) // 2)
    shear_channels_into(np.ascontiguousarray(sigma, dtype=np.float64), dim, out)
    return out


@njit(cache=True)
def shear_channels_into(sigma, dim, out):
    """:func:`shear_channels` into ``out`` (dim (dim + 1) / 2,), compiled:
    the Green-Kubo sampler calls it every step."""
    tr = 0.0
    for a in range(dim):
        tr += sigma[a, a]
    tr /= dim
    for a in range(dim):
        out[a] = sigma[a, a] - tr
    r2 = math.sqrt(2.0)
    k = dim
    for a in range(dim):
        for b in range(a + 1, dim):
            out[k] = r2 * 0.5 * (sigma[a, b] + sigma[b, a])
            k += 1


#: C_D of G(t) = V/(C_D kT) sum_ab <P_ab P_ab>
SHEAR_NORMALISATION = {2: 4.0, 3: 10.0}


#: the Green-Kubo estimators of :meth:`GreenKuboSampler.modulus_blocks` (the
#: last, the part the causal one leaves out, is a check)
ESTIMATORS = ("causal", "plain", "dropped")


class GreenKuboSampler:
    """Post-step sampler: the whole-box stress every step into correlators.

    Two series are correlated: the total traceless stress ``P`` and its
    random part ``R`` (docs/theory.md section 12), so that the modulus can
    leave out the later sample's random stress (the ``causal`` estimator of
    :meth:`modulus_blocks`), and the part left out can be checked to vanish.

    Args:
        n_steps: steps of the production run (after ``start``), split into
            ``blocks`` blocks of ``n_steps // blocks`` steps, one correlator each.
        start: first step fed (after the equilibration).
        max_lag: longest lag wanted [steps] (sets the number of levels).
        blocks: number of blocks (>= 2 for an error bar).
        bonded: optional bonded-pair callable (chains), as for the stress.

    Attributes: ``correlators`` (one per block), ``volume``, ``dim``.
    """

    category = "sampler"
    period = 1

    def __init__(
        self, n_steps: int, start: int, max_lag: int, blocks: int = 8, bonded=None
    ) -> None:
        self.start = int(start)
        self.blocks = int(blocks)
        self.block_steps = max(1, int(n_steps) // self.blocks)
        self.max_lag = int(max_lag)
        self.levels = levels_for(max_lag)
        self.bonded = bonded
        self.correlators: list[MultipleTauCorrelator] = []
        self.grid: BinGrid | None = None
        self.dim = 0
        self.volume = 0.0
        self._sigma = np.zeros((3, 3))
        self._random = np.zeros((3, 3))
        self._channels = np.zeros((2, 0))

    def attach(self, sim) -> None:
        """The whole box as one bin; one correlator per block."""
        st = sim.state
        self.dim = st.dim
        self.grid = BinGrid(sim.L, st.dim, None, 1)
        self.volume = float(self.grid.volume)
        nch = st.dim * (st.dim + 1) // 2
        self._channels = np.zeros((2, nch))
        self.correlators = [
            MultipleTauCorrelator(nch, self.levels, series=2)
            for _ in range(self.blocks)
        ]

    #: the total and its random part are enough (the engine's mode 2, cheaper
    #: than the three parts)
    pair_virial_parts = False

    def wants_pair_virial(self, step: int) -> bool:
        """Every production step: the engine sums the virial in its force pass."""
        return step > self.start

    def __call__(self, sim) -> None:
        st = sim.state
        if st.step <= self.start:
            return
        b = (st.step - self.start - 1) // self.block_steps
        if b >= self.blocks:
            return
        if self.grid is None:
            self.attach(sim)
        assert self.grid is not None
        sigma, rnd = self._sigma, self._random
        if sim.pair_virial_step == st.step and sim.pair_virial_whole_box:
            # the engine summed this step's virial in its force pass
            box_stress_from_virial(
                sim.pair_virial, st.vel, st.mass, st.frozen, st.dim, self.volume,
                sigma,
            )  # fmt: skip
            random_stress_from_virial(sim.pair_virial, self.volume, rnd)
            if self.bonded is not None:
                bi, bj, bf = self.bonded(sim)
                add_bond_virial(
                    st.pos, bi, bj, bf, sim.L, st.dim, sim.le_offset, self.volume,
                    sigma,
                )  # fmt: skip
        else:
            sums = ik_stress_sums(sim, self.grid, None, self.bonded)[0]
            sigma[...] = -sums.sum(axis=0) / self.volume  # all parts, random too
            rnd[...] = -sums[PART_RANDOM] / self.volume
        shear_channels_into(sigma, self.dim, self._channels[0])
        shear_channels_into(rnd, self.dim, self._channels[1])
        self.correlators[b].add(self._channels)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Every block's correlator (exact restart)."""
        out: dict[str, np.ndarray] = {}
        for k, c in enumerate(self.correlators):
            out.update(c.state_dict(f"green_kubo/{k}"))
        return out

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        for k, c in enumerate(self.correlators):
            c.load_state_dict(d, f"green_kubo/{k}")

    def modulus_blocks(
        self,
        kT: float,
        dt: float,
        by_channel: bool = False,
        estimator: str = "causal",
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(t, G)``: lag times up to ``max_lag`` [time] (K,) and ``G(t)`` per
        complete block (B, K); with ``by_channel`` each channel's share of it
        (B, K, channels), in the order of :func:`shear_channels` (their sum
        over the last axis is ``G``).

        ``estimator`` (docs/theory.md section 12):

        - ``"causal"`` (default): ``G(0) = V/(C_D kT) <P P>`` and, at lags of
          one step or more, ``G(t) = V/(C_D kT) <(P - R)(t) P(0)>``. The
          random stress ``R`` of a step is drawn after every earlier sample
          and has zero mean given them, so ``<R(t) P(0)> = 0`` exactly for
          ``t > 0``: leaving it out changes no expectation and removes its
          products with the past, which are most of the noise of the plain
          estimate (about 3x smaller errors for the paper fluid).
        - ``"plain"``: ``V/(C_D kT) <P(t) P(0)>`` at every lag, the usual
          autocorrelation of the total stress.
        - ``"dropped"``: ``V/(C_D kT) <R(t) P(0)>`` at lags ``t > 0`` (zero at
          ``t = 0``), the part the causal estimator leaves out: zero within
          its error, a check of the premise.
        """
        if estimator not in ESTIMATORS:
            allowed = ", ".join(repr(e) for e in ESTIMATORS)
            raise ValueError(f"estimator = {estimator!r}: allowed {allowed}")
        norm = self.volume / (SHEAR_NORMALISATION[self.dim] * kT)
        rows, t = [], np.zeros(0)
        for c in self.correlators:
            lags, C = c.result()  # (K, 2, 2, channels): later, earlier
            if c.ncorr[0, 0] < self.block_steps:  # a block not (yet) complete
                continue
            keep = lags <= self.max_lag
            lags, C = lags[keep], C[keep]
            t = lags * dt
            g = C[:, 0, 0].copy()  # <P(t) P(0)>
            dropped = C[:, 1, 0].copy()  # <R(t) P(0)>
            dropped[lags == 0] = 0.0
            if estimator == "causal":
                g -= dropped
            elif estimator == "dropped":
                g = dropped
            rows.append(norm * (g if by_channel else g.sum(axis=1)))
        shape = (len(rows), t.size) + ((self._channels.shape[1],) if by_channel else ())
        return t, np.array(rows).reshape(shape)


def viscosity_integral(t: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Running ``eta(t) = int_0^t G dt'`` on the lag grid (trapezoidal; the
    first interval carries ``G(0) dt/2``, the instantaneous part), (..., K)."""
    dtl = np.diff(t)
    inc = 0.5 * (G[..., 1:] + G[..., :-1]) * dtl
    return np.concatenate([np.zeros((*G.shape[:-1], 1)), np.cumsum(inc, axis=-1)], -1)


def complex_modulus(
    t: np.ndarray, G: np.ndarray, omega: np.ndarray, t_cut: float
) -> tuple[np.ndarray, np.ndarray]:
    """``G'(omega) = omega int_0^t_cut G sin(omega t)``, ``G''(omega) = omega
    int_0^t_cut G cos(omega t)``, (..., W) each.

    The integrals are exact for ``G`` linear between the lags (Filon's
    idea): on the multiple-tau grid the spacing at long lags exceeds the
    period of high frequencies, where a trapezoidal rule on
    ``G(t) sin(omega t)`` would alias. On ``[t0, t1]`` with slope ``s``,

    ``int G cos(w t) = [G sin(w t)/w + s cos(w t)/w^2]_t0^t1`` and
    ``int G sin(w t) = [-G cos(w t)/w + s sin(w t)/w^2]_t0^t1``.

    Where ``omega (t1 - t0) < 1e-3`` the interval uses the trapezoidal rule
    instead (its error there is below 1e-7 relative, and the closed form
    would lose digits to cancellation). As ``omega -> 0``, ``G''/omega`` is
    the trapezoidal ``int G dt`` of ``viscosity_integral``.
    """
    keep = t <= t_cut
    tt, GG = t[keep], G[..., keep]
    w = np.asarray(omega, dtype=np.float64)[:, None]  # (W, 1)
    t0, t1 = tt[:-1], tt[1:]
    dtl = t1 - t0
    G0, G1 = GG[..., None, :-1], GG[..., None, 1:]  # (..., 1, K-1)
    s = (G1 - G0) / dtl
    c0, c1 = np.cos(w * t0), np.cos(w * t1)
    s0, s1 = np.sin(w * t0), np.sin(w * t1)
    cos_int = (G1 * s1 - G0 * s0) / w + s * (c1 - c0) / w**2
    sin_int = (G0 * c0 - G1 * c1) / w + s * (s1 - s0) / w**2
    small = w * dtl < 1e-3
    cos_int = np.where(small, 0.5 * (G0 * c0 + G1 * c1) * dtl, cos_int)
    sin_int = np.where(small, 0.5 * (G0 * s0 + G1 * s1) * dtl, sin_int)
    return w[:, 0] * sin_int.sum(axis=-1), w[:, 0] * cos_int.sum(axis=-1)


__all__ = [
    "ESTIMATORS",
    "N_PARTS",
    "GreenKuboSampler",
    "MultipleTauCorrelator",
    "complex_modulus",
    "levels_for",
    "random_stress_from_virial",
    "shear_channels",
    "shear_channels_into",
    "viscosity_integral",
]
