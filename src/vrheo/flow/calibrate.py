"""Calibration of the boundary-condition scheme (seed sec. V.A), numbers only.

Two experiments choose the imposition period ``N_u`` and the width ``l_bc``:

1. **Velocity decay** (:func:`velocity_decay`): a flow ``v_bar`` (seed: a
   reverse Poiseuille profile, :func:`reverse_poiseuille`, with ``|v|_0``
   above the thermal speed) is imposed at ``t_0`` on every mobile particle,
   ``v_i = v_bar(r_i) + delta v_i`` (Maxwell-Boltzmann ``delta v``), then left to
   relax freely. The remaining amplitude is measured as the projection

   .. math:: A(t) = \\frac{\\sum_i \\mathbf v_i(t)\\cdot\\bar{\\mathbf v}(\\mathbf r_i)}
                         {\\sum_i |\\bar{\\mathbf v}(\\mathbf r_i)|^2},
             \\quad \\mathbf r_i = \\mathbf r_i(t)

   which equals the seed's ``<|v|>/|v|_0`` (docs/theory.md section 11.13) for a profile
   that decays in shape, without the thermal bias of ``<|v|>`` (the thermal
   part averages out, noise ~ ``sqrt(kT/m) / (|v_bar|_rms sqrt(N))``).
   :meth:`DecayResult.update_period` returns the largest ``N_u`` (steps) for
   which ``A >= 0.95`` throughout: resetting at least that often keeps the
   imposed velocity within 5 %.
2. **Imposition quality in Omega_bc** (:func:`bc_velocity_check`): from a
   ``FlowFieldSampler(region="bc")`` of a run with the imposition on, the
   criterion ``<|v|> > 0.95 |v_bar|`` in Omega_bc, evaluated as the
   count-weighted projection ratio ``sum_k n_k v_k . v_bar_k / sum_k n_k
   |v_bar_k|^2`` over the bins (and per bin, for the bins where ``|v_bar|``
   is at least ``min_speed_fraction`` of its maximum, away from stagnation
   points). :func:`choose_l_bc` returns the smallest width that passes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError
from ..rng import STREAM_VELOCITY_RESET, particle_gaussians
from .fields import CallableField, VelocityField, as_field

if TYPE_CHECKING:
    from ..operations import SimulationView
    from .metrics import FlowFieldSampler


def reverse_poiseuille(v_max: float, L_y: float, dim: int = 2) -> CallableField:
    """Reverse Poiseuille profile ``v_x(y)`` of period ``L_y``
    (docs/theory.md section 10).

    ``v_x = 4 v_max s (1 - s)`` with ``s = y/(L_y/2)`` on ``[0, L_y/2)`` and the
    opposite profile on ``[L_y/2, L_y)``; maximum ``v_max`` [length/time].
    Divergence-free (``v_x`` depends on ``y`` only) and periodic.
    """
    if not (math.isfinite(v_max) and math.isfinite(L_y) and L_y > 0):
        raise ConfigError("reverse_poiseuille", (v_max, L_y), "finite v_max, L_y > 0")
    half = 0.5 * L_y

    def profile(x: np.ndarray) -> np.ndarray:
        y = np.mod(x[:, 1], L_y)
        upper = y >= half
        s = np.where(upper, y - half, y) / half
        v = np.zeros((x.shape[0], 3))
        v[:, 0] = np.where(upper, -1.0, 1.0) * 4.0 * v_max * s * (1.0 - s)
        return v

    return CallableField(profile, dim)


@dataclass(frozen=True)
class DecayResult:
    """Amplitude ``A`` of a released flow versus time.

    Attributes:
        steps: (n,) steps since the release (0 first).
        times: (n,) times since the release.
        ratio: (n,) ``A(t) ~ <|v|>/|v|_0`` (1 at release).
    """

    steps: np.ndarray
    times: np.ndarray
    ratio: np.ndarray

    def update_period(self, threshold: float = 0.95) -> int:
        """Largest N_u (steps) with ``ratio >= threshold`` at all steps <= N_u."""
        below = np.flatnonzero(self.ratio < threshold)
        if below.size == 0:
            return int(self.steps[-1])
        k = int(below[0])
        return int(self.steps[k - 1]) if k > 0 else 0

    def relaxation_time(self) -> float:
        """Time of a fitted exponential ``A = exp(-t/tau)`` (A > 0.2 points)."""
        ok = (self.ratio > 0.2) & (self.times > 0)
        if ok.sum() < 2:
            return math.nan
        slope = np.polyfit(self.times[ok], np.log(self.ratio[ok]), 1)[0]
        return -1.0 / slope if slope < 0 else math.inf


def _projection(field: VelocityField, pos, vel, rows, dim) -> float:
    vb = field(pos[rows])[:, :dim]
    den = float(np.sum(vb * vb))
    return float(np.sum(vel[rows, :dim] * vb)) / den if den > 0 else math.nan


def velocity_decay(
    sim: SimulationView,
    field: object,
    n_steps: int,
    sample_every: int = 1,
    kT: float | None = None,
    seed: int | None = None,
) -> DecayResult:
    """Impose ``field`` on all mobile particles, release, record ``A(t)``.

    Args:
        sim: a ``vrheo.Simulation`` (its post-step operations, e.g. an
            imposition, stay active: pass a bare one for a free decay).
        field: ``v_bar`` (VelocityField, callable or (D, D) gradient).
        n_steps: steps to follow after the release.
        sample_every: steps between records.
        kT: temperature of the peculiar velocities at release (default the
            fluid's). seed: seed of that draw (default the simulation's).
    """
    st = sim.state
    dim = st.dim
    fld = as_field(field, dim)
    kT = sim.fluid.kT if kT is None else float(kT)
    seed = sim.seed if seed is None else int(seed)
    if not (isinstance(sample_every, int | np.integer) and sample_every >= 1):
        raise ConfigError("sample_every", sample_every, "an integer >= 1")
    rows = np.flatnonzero(st.frozen == 0)
    xi = particle_gaussians(seed, STREAM_VELOCITY_RESET, st.step, st.tag[rows], dim)
    st.vel[rows, :dim] = (
        fld(st.pos[rows])[:, :dim] + xi * np.sqrt(kT / st.mass[rows])[:, None]
    )
    sim.invalidate_forces()
    steps, ratio = [0], [_projection(fld, st.pos, st.vel, rows, dim)]
    done = 0
    while done < n_steps:
        k = min(sample_every, n_steps - done)
        sim.run(k)
        done += k
        rows = np.flatnonzero(st.frozen == 0)  # rows may have been re-sorted
        steps.append(done)
        ratio.append(_projection(fld, st.pos, st.vel, rows, dim))
    steps_a = np.asarray(steps, dtype=np.int64)
    r = np.asarray(ratio) / ratio[0]
    return DecayResult(steps_a, steps_a * sim.dt, r)


def bc_velocity_check(
    sampler: FlowFieldSampler, threshold: float = 0.95, min_speed_fraction: float = 0.25
) -> dict[str, float]:
    """The criterion ``<|v|> > threshold |v_bar|`` on a sampler's bins.

    Args:
        sampler: a ``FlowFieldSampler`` (typically ``region="bc"``) with samples.
        threshold: the seed's 0.95.
        min_speed_fraction: per-bin ratios only where ``|v_bar|`` exceeds this
            fraction of its maximum over the bins.

    Returns:
        dict with ``ratio`` (count-weighted projection over all non-empty
        bins), ``min_bin_ratio``, ``fraction_ok`` (bins with ratio >=
        threshold), ``passed`` (1.0 if ``ratio >= threshold`` else 0.0).
    """
    v = sampler.mean_velocity(flat=True)
    vt = sampler.target_velocity(flat=True)
    n = sampler.count
    ok = n > 0
    num = float(np.sum(n[ok, None] * v[ok] * vt[ok]))
    den = float(np.sum(n[ok, None] * vt[ok] * vt[ok]))
    ratio = num / den if den > 0 else math.nan
    speed = np.linalg.norm(vt, axis=1)
    fast = ok & (speed >= min_speed_fraction * speed[ok].max())
    per_bin = np.sum(v[fast] * vt[fast], axis=1) / speed[fast] ** 2
    return {
        "ratio": ratio,
        "min_bin_ratio": float(per_bin.min()) if per_bin.size else math.nan,
        "fraction_ok": float(np.mean(per_bin >= threshold)) if per_bin.size else 0.0,
        "passed": float(ratio >= threshold),
    }


def choose_l_bc(checks: dict[float, dict[str, float]]) -> float | None:
    """Smallest ``l_bc`` whose :func:`bc_velocity_check` passed (None if none)."""
    passing = [l_bc for l_bc, c in checks.items() if c.get("passed", 0.0) >= 1.0]
    return min(passing) if passing else None


def choose_update_period(
    results: dict[float, DecayResult] | DecayResult, threshold: float = 0.95
) -> int:
    """N_u that satisfies every decay result (the minimum of their periods)."""
    if isinstance(results, DecayResult):
        return results.update_period(threshold)
    return min(r.update_period(threshold) for r in results.values())
