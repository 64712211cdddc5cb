"""Chain statistics: end-to-end vector, gyration, orientation, bond lengths.

docs/theory.md section 9. For a linear chain of beads ``1..N`` (tags in
chain order) the end-to-end vector is the sum of minimum-image bond vectors,
``R = sum_s (r_{s+1} - r_s)`` (so chains crossing periodic / Lees-Edwards faces
are handled), and the radius of gyration is that of the unwrapped beads,
``Rg^2 = (1/N) sum_s |r_s - r_cm|^2``. Per sample this module reports

* ``<R^2>`` (chain average) and its ratio to a reference (no-flow) value,
* ``<Rg^2>``,
* the orientation angle ``theta = arccos(|R . n| / R)`` in ``[0, pi/2]`` of each
  chain to a unit direction ``n`` (flow direction in shear, principal
  stretching direction in extension), averaged over chains (per-chain
  ``arccos``, not ``arccos`` of an average; isotropic reference ``pi/4`` in 2D,
  1 rad in 3D),
* the conformation tensor ``<R R>`` (3,3) and a bond-length histogram.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from ..errors import ConfigError
from ..neighbors.verlet import minimum_image
from .correlation import autocorrelation
from .statistics import MeanWithError, mean_with_error, ratio_of

#: isotropic reference of <theta> (2D: pi/4; 3D: <arccos|cos|> = 1 rad)
ISOTROPIC_THETA = {2: math.pi / 4.0, 3: 1.0}


@njit(cache=True)
def chain_conformations(pos, index_of_tag, chain_tags, L, dim, le_offset, R, rg2, com):
    """End-to-end vectors and squared gyration radii of equal-length chains.

    Args:
        pos: (N,3) positions [length]. index_of_tag: (N_tags,) rows of tags.
        chain_tags: (n_chains, N_chain) int64 tags in chain order.
        L, dim, le_offset: box (``minimum_image``).
        R: (n_chains,3) out, ``R = sum`` of minimum-image bond vectors
            ``r_{s+1} - r_s`` [length].
        rg2: (n_chains,) out, ``Rg^2`` of the unwrapped chain [length^2].
        com: (n_chains,3) out, centre of the unwrapped beads (first bead's
            image; not wrapped into the box) [length].
    """
    nc = chain_tags.shape[0]
    nb = chain_tags.shape[1]
    ux = np.empty(nb)
    uy = np.empty(nb)
    uz = np.empty(nb)
    for c in range(nc):
        ux[0] = 0.0
        uy[0] = 0.0
        uz[0] = 0.0
        for s in range(nb - 1):
            i = index_of_tag[chain_tags[c, s + 1]]
            j = index_of_tag[chain_tags[c, s]]
            dx, dy, dz, _ = minimum_image(
                pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2],
                L, dim, le_offset,
            )  # fmt: skip
            ux[s + 1] = ux[s] + dx
            uy[s + 1] = uy[s] + dy
            uz[s + 1] = uz[s] + dz
        R[c, 0] = ux[nb - 1]
        R[c, 1] = uy[nb - 1]
        R[c, 2] = uz[nb - 1]
        cx = ux.mean()
        cy = uy.mean()
        cz = uz.mean()
        i0 = index_of_tag[chain_tags[c, 0]]
        com[c, 0] = pos[i0, 0] + cx
        com[c, 1] = pos[i0, 1] + cy
        com[c, 2] = pos[i0, 2] + cz
        acc = 0.0
        for s in range(nb):
            acc += (ux[s] - cx) ** 2 + (uy[s] - cy) ** 2 + (uz[s] - cz) ** 2
        rg2[c] = acc / nb


@njit(cache=True)
def _orientation_angles(R, n, theta):
    """``theta[c] = arccos(|R_c . n| / (|R_c| |n|))``, pi/2 where ``R_c = 0``."""
    nn = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    for c in range(R.shape[0]):
        rx, ry, rz = R[c, 0], R[c, 1], R[c, 2]
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        cos = abs(rx * n[0] + ry * n[1] + rz * n[2]) / nn / r if r > 0.0 else 0.0
        theta[c] = math.acos(min(cos, 1.0))


def orientation_angles(R: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Per-chain ``theta = arccos(|R . n| / |R|)`` [rad] in ``[0, pi/2]``.

    Scalar loops with the C library's ``acos``, not NumPy: NumPy's
    ``arccos`` and BLAS products take CPU-specific SIMD paths (AVX-512 or
    not) that differ in the last bit, and the angles feed the recorded
    averages, which should be the same on any x86-64 machine.
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape[1] < 3:  # 2D vectors: z = 0
        R = np.hstack([R, np.zeros((R.shape[0], 3 - R.shape[1]))])
    R = np.ascontiguousarray(R)
    n3 = np.zeros(3)
    n = np.asarray(n, dtype=np.float64).ravel()
    n3[: n.size] = n
    theta = np.empty(R.shape[0])
    _orientation_angles(R, n3, theta)
    return theta


def chain_snapshot(
    sim, chain_tags: np.ndarray, with_centres: bool = False
) -> tuple[np.ndarray, ...]:
    """``(R (n_chains,3), Rg^2 (n_chains,))`` of the current configuration.

    With ``with_centres`` also the chain centres wrapped into the box (n_chains,3).
    """
    st = sim.state
    ct = np.ascontiguousarray(chain_tags, dtype=np.int64)
    R = np.zeros((ct.shape[0], 3))
    rg2 = np.zeros(ct.shape[0])
    com = np.zeros((ct.shape[0], 3))
    chain_conformations(
        st.pos, st.index_of_tag, ct, sim.L, st.dim, sim.le_offset, R, rg2, com
    )
    if with_centres:
        return R, rg2, st.box.wrap(com)
    return R, rg2


def bond_lengths(sim, chain_tags: np.ndarray) -> np.ndarray:
    """Lengths of all bonds ``(s, s+1)`` of the chains [length], flattened.

    Each bond is a two-bead chain for ``chain_conformations`` (minimum image,
    Lees-Edwards aware).
    """
    ct = np.asarray(chain_tags, dtype=np.int64)
    pairs = np.stack([ct[:, :-1].ravel(), ct[:, 1:].ravel()], axis=1)
    R, _ = chain_snapshot(sim, pairs)
    return np.linalg.norm(R, axis=1)


class ChainSampler:
    """Post-step operation accumulating chain statistics every ``period`` steps.

    Args:
        chain_tags: (n_chains, N_chain) tags in chain order (``FENEBonds.chain_tags``).
        period: sample every ``period`` steps; ``start``: first step sampled.
        direction: unit direction ``n`` of the orientation angle (default the
            flow direction x).
        r2_reference: ``<R^2>`` without flow, for ``R2_ratio`` (None: unknown).
        bond_edges: bin edges of the bond-length histogram [length]
            (default 60 bins on ``[0, lambda_max]``, or ``[0, 1]``).
        lambda_max: the FENE maximum bond length (default histogram range).
        region: optional ``(lo, hi)`` (3-vectors) or an object with ``lo`` /
            ``hi``: only chains whose centre lies in ``[lo, hi)`` (first D
            axes) enter a sample, e.g. the core of a boundary-driven flow;
            samples with no chain inside are skipped.
        histogram_start: the histograms accumulate only samples of steps
            ``> histogram_start`` (default: every sample), e.g. after an
            equilibration while the series keep every sample.
        theta_bins: number of bins of the orientation-angle histogram on
            ``[0, pi/2]``.

    Series per sample (lists): ``R2`` (chain-mean ``R^2``), ``Rg2``, ``theta``
    (chain-mean angle [rad]), ``RR`` (chain-mean ``R R``, (3,3)); ``bond_hist``
    accumulated counts on ``bond_edges``, ``theta_hist`` per-chain angles on
    ``theta_edges``.
    """

    category = "sampler"

    def __init__(
        self,
        chain_tags: np.ndarray,
        period: int = 10,
        direction: Sequence[float] = (1.0, 0.0, 0.0),
        r2_reference: float | MeanWithError | None = None,
        start: int = 0,
        bond_edges: np.ndarray | None = None,
        lambda_max: float | None = None,
        region: object = None,
        histogram_start: int | None = None,
        theta_bins: int = 30,
    ) -> None:
        ct = np.ascontiguousarray(chain_tags, dtype=np.int64)
        if ct.ndim != 2 or ct.shape[1] < 2:
            raise ConfigError("chain_tags", ct.shape, "(n_chains, N >= 2) tags")
        if not (isinstance(period, int | np.integer) and period >= 1):
            raise ConfigError("period", period, "an integer >= 1")
        n = np.asarray(direction, dtype=np.float64).ravel()
        if n.shape != (3,) or not np.linalg.norm(n) > 0:
            raise ConfigError("direction", direction, "a non-zero 3-vector")
        self.chain_tags = ct
        self.period = int(period)
        self.start = int(start)
        self.direction = n / np.linalg.norm(n)
        self.r2_reference = r2_reference
        if bond_edges is None:
            top = 1.0 if lambda_max is None else float(lambda_max)
            bond_edges = np.linspace(0.0, top, 61)
        self.bond_edges = np.asarray(bond_edges, dtype=np.float64)
        self.theta_edges = np.linspace(0.0, 0.5 * math.pi, int(theta_bins) + 1)
        self.histogram_start = None if histogram_start is None else int(histogram_start)
        if region is not None and hasattr(region, "lo"):
            region = (region.lo, region.hi)
        self.region = (
            None
            if region is None
            else tuple(np.asarray(b, dtype=np.float64).ravel() for b in region)
        )
        self.reset()

    def reset(self) -> None:
        """Forget all samples."""
        self.R2: list[float] = []
        self.Rg2: list[float] = []
        self.theta: list[float] = []
        self.RR: list[np.ndarray] = []
        self.steps: list[int] = []
        self.bond_hist = np.zeros(self.bond_edges.size - 1, dtype=np.int64)
        self.bond_outside = 0
        self.theta_hist = np.zeros(self.theta_edges.size - 1, dtype=np.int64)

    @property
    def n_samples(self) -> int:
        """Number of samples taken."""
        return len(self.steps)

    def __call__(self, sim) -> None:
        """Sample the current configuration."""
        if sim.state.step < self.start:
            return
        ct = self.chain_tags
        R, rg2, com = chain_snapshot(sim, ct, with_centres=True)
        if self.region is not None:
            d = sim.state.dim
            lo, hi = self.region
            inside = np.all((com[:, :d] >= lo[:d]) & (com[:, :d] < hi[:d]), axis=1)
            if not inside.any():
                return
            R, rg2, ct = R[inside], rg2[inside], ct[inside]
        theta = orientation_angles(R, self.direction)
        self.R2.append(float(np.mean(np.einsum("ca,ca->c", R, R))))
        self.Rg2.append(float(rg2.mean()))
        self.theta.append(float(theta.mean()))
        self.RR.append(np.einsum("ca,cb->ab", R, R) / R.shape[0])
        self.steps.append(sim.state.step)
        if self.histogram_start is not None and sim.state.step <= self.histogram_start:
            return
        b = bond_lengths(sim, ct)
        h, _ = np.histogram(b, self.bond_edges)
        self.bond_hist += h
        self.bond_outside += int(b.size - h.sum())
        self.theta_hist += np.histogram(theta, self.theta_edges)[0]

    # -- results -----------------------------------------------------------------
    def _mwe(self, series, equilibrate: bool) -> MeanWithError:
        if not series:
            raise RuntimeError("ChainSampler has no samples yet")
        return mean_with_error(np.asarray(series), equilibrate=equilibrate)

    def mean_R2(self, equilibrate: bool = False) -> MeanWithError:
        """``<R^2>`` with its standard error [length^2]."""
        return self._mwe(self.R2, equilibrate)

    def mean_Rg2(self, equilibrate: bool = False) -> MeanWithError:
        """``<Rg^2>`` with its standard error [length^2]."""
        return self._mwe(self.Rg2, equilibrate)

    def mean_theta(self, equilibrate: bool = False) -> MeanWithError:
        """Chain-averaged orientation angle ``<theta>`` [rad]."""
        return self._mwe(self.theta, equilibrate)

    def R2_ratio(self, equilibrate: bool = False) -> MeanWithError:
        """``<R^2> / <R^2>_ref`` (needs ``r2_reference``)."""
        if self.r2_reference is None:
            raise ConfigError("r2_reference", None, "the no-flow <R^2> (a number)")
        ref = self.r2_reference
        if not isinstance(ref, MeanWithError):
            ref = MeanWithError(float(ref), 0.0)
        return ratio_of(self.mean_R2(equilibrate), ref)

    def conformation_tensor(self) -> np.ndarray:
        """Time-averaged ``<R R>`` (3,3) [length^2]."""
        if not self.RR:
            raise RuntimeError("ChainSampler has no samples yet")
        return np.mean(np.array(self.RR), axis=0)

    def bond_length_distribution(self) -> tuple[np.ndarray, np.ndarray]:
        """``(centres, probability density)`` of the bond lengths."""
        e = self.bond_edges
        tot = self.bond_hist.sum() + self.bond_outside
        dens = self.bond_hist / max(tot, 1) / np.diff(e)
        return 0.5 * (e[1:] + e[:-1]), dens

    def theta_distribution(self) -> tuple[np.ndarray, np.ndarray]:
        """``(centres, probability density)`` of the per-chain angles [rad]."""
        e = self.theta_edges
        dens = self.theta_hist / max(self.theta_hist.sum(), 1) / np.diff(e)
        return 0.5 * (e[1:] + e[:-1]), dens

    # -- restart -----------------------------------------------------------------
    def state_dict(self, prefix: str = "chains/") -> dict[str, np.ndarray]:
        """The accumulated samples as arrays (for exact checkpoints)."""
        n = self.n_samples
        return {
            f"{prefix}steps": np.array(self.steps, dtype=np.int64),
            f"{prefix}R2": np.array(self.R2, dtype=np.float64),
            f"{prefix}Rg2": np.array(self.Rg2, dtype=np.float64),
            f"{prefix}theta": np.array(self.theta, dtype=np.float64),
            f"{prefix}RR": np.array(self.RR, dtype=np.float64).reshape(n, 3, 3),
            f"{prefix}bond_hist": self.bond_hist.copy(),
            f"{prefix}bond_outside": np.array(self.bond_outside, dtype=np.int64),
            f"{prefix}theta_hist": self.theta_hist.copy(),
        }

    def load_state_dict(self, d: dict[str, np.ndarray], prefix: str = "chains/"):
        """Restore :meth:`state_dict`."""
        self.steps = [int(x) for x in np.asarray(d[f"{prefix}steps"])]
        self.R2 = [float(x) for x in np.asarray(d[f"{prefix}R2"])]
        self.Rg2 = [float(x) for x in np.asarray(d[f"{prefix}Rg2"])]
        self.theta = [float(x) for x in np.asarray(d[f"{prefix}theta"])]
        self.RR = [np.array(x, dtype=np.float64) for x in np.asarray(d[f"{prefix}RR"])]
        self.bond_hist = np.array(d[f"{prefix}bond_hist"], dtype=np.int64)
        self.bond_outside = int(d[f"{prefix}bond_outside"])
        self.theta_hist = np.array(d[f"{prefix}theta_hist"], dtype=np.int64)


# -- relaxation ----------------------------------------------------------------
def end_to_end_autocorrelation(
    R_series: np.ndarray, max_lag: int | None = None
) -> np.ndarray:
    """Normalised end-to-end autocorrelation ``C(k) = <R(t).R(t+k)> / <R.R>``.

    ``R_series`` is ``(n_samples, n_chains, 3)`` (equally spaced samples of a
    fixed set of chains, e.g. :func:`chain_snapshot` every few steps); the
    average runs over chains and time origins (FFT, unbiased ``1/(n - k)``
    normalisation). Returns ``C`` for lags ``0 .. max_lag`` (default n/4).
    """
    R = np.asarray(R_series, dtype=np.float64)
    if R.ndim != 3 or R.shape[0] < 4:
        raise ConfigError("R_series", R.shape, "(n_samples >= 4, n_chains, 3)")
    n = R.shape[0]
    max_lag = n // 4 if max_lag is None else int(max_lag)
    if not 1 <= max_lag < n:
        raise ConfigError("max_lag", max_lag, f"1 <= max_lag < {n}")
    acf = autocorrelation(R, max_lag + 1).sum(axis=(1, 2))
    return acf / acf[0]


def relaxation_time(acf: np.ndarray, dt_sample: float, cutoff: float = 0.05) -> float:
    """Integral relaxation time ``tau = int_0 C(t) dt`` [time].

    Trapezoidal integral of the autocorrelation ``acf`` (lag spacing
    ``dt_sample``) up to its first drop below ``cutoff`` (noise beyond it
    would only add variance), plus the exponential tail ``cutoff * tau_tail``
    estimated from the local decay rate there. For ``acf = exp(-t/tau)`` this
    returns ``tau``. The Weissenberg number of a flow is ``Wi = rate * tau``.
    """
    c = np.asarray(acf, dtype=np.float64)
    below = np.nonzero(c < cutoff)[0]
    if below.size == 0 or below[0] < 2:
        raise ValueError(
            "the autocorrelation does not decay below the cutoff within the "
            "lags given: sample longer or at a coarser interval"
        )
    k = int(below[0])
    tau = float(np.sum(0.5 * (c[1:k] + c[: k - 1])) * dt_sample)
    # remaining area of an exponential tail from the last point above cutoff
    c1, c0 = c[k - 1], c[k - 2]
    if 0 < c1 < c0:
        tau += c1 * dt_sample / math.log(c0 / c1)
    return tau
