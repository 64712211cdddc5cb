"""The channel start-up through micro cells, end to end, with its analysis.

:func:`run_channel_hmm` relaxes one cell at rest, gives every face of a
:class:`~vrheo.coupling.channel.ChannelFlow` a warm copy of it, runs the
start-up with the cells (in a :class:`~vrheo.coupling.pool.CellPool` or one
after the other) as the stress source, and :func:`analyse_channel` compares
the result with the analytic solution for a viscosity ``eta``:

* the steady profile: the node velocities averaged over ``t >= t_steady``,
  each with its standard error (``mean_with_error`` over the macro steps);
  the centre-line ratio ``u_c / u_c^Poiseuille``;
* the start-up: the centre-line velocity against the series at every
  macro step, as the largest deviation over ``t < t_steady`` in units of the
  steady centre-line velocity.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..measure.statistics import mean_with_error
from .cell import MicroCell
from .channel import (
    ChannelFlow,
    HMMStress,
    poiseuille_profile,
    poiseuille_startup,
    shear_gradient,
)
from .pool import CellPool
from .table import NewtonianTable


@dataclass
class ChannelSpec:
    """The macro problem and the micro calls of a channel study."""

    H: float = 10.0  # channel width [length]
    n_faces: int = 8  # material points (one cell each)
    g: float = 2.5  # body force per mass [length/time^2]
    dt: float = 0.2  # macro step [time]
    t_end: float = 36.0  # [time]
    t_steady: float = 20.0  # start of the steady average [time]
    duration: float = 0.25  # micro time per macro step [time]
    discard: float = 0.02  # left out of each call's average [time]
    ramp: bool = False  # ramp the gradient across each call
    relax: float = 0.5  # rest before the warm copies [time]
    seed: int = 1
    table_tolerance: float | None = None  # a NewtonianTable with this tolerance
    table_entries: int = 16
    # fill the table up front: calls at these shear rates (else it learns
    # from the run's own calls)
    calibrate_rates: tuple[float, ...] = ()
    calibrate_duration: float = 1.0
    calibrate_calls: int = 4


def run_channel_hmm(
    template: MicroCell,
    spec: ChannelSpec,
    pool_folder: str | Path | None = None,
    client: Any = None,
    n_workers: int | None = None,
) -> dict[str, Any]:
    """Run the study; returns the history, the spec and the costs.

    Args:
        template: a cell at rest (relaxed here for ``spec.relax``).
        spec: the macro problem and the calls.
        pool_folder: run the cells in a :class:`CellPool` there (else one
            after the other in this process).
        client, n_workers: passed to the pool.
    """
    t0 = time.perf_counter()
    template.advance(np.zeros((template.dim, template.dim)), spec.relax)
    rho = float(template.cfg.fluid.rho0)
    ch = ChannelFlow(spec.H, spec.n_faces, rho, spec.g, spec.dt)
    table = (
        NewtonianTable(spec.table_tolerance, min_entries=spec.table_entries)
        if spec.table_tolerance is not None
        else None
    )
    if table is not None and spec.calibrate_rates:
        table.calibrate(
            template.warm_copy(spec.seed + 10_000),
            [shear_gradient(r, template.dim) for r in spec.calibrate_rates],
            spec.calibrate_duration, spec.calibrate_calls, spec.discard,
        )  # fmt: skip
    pool = None
    if pool_folder is not None:
        pool = CellPool(pool_folder, client=client, n_workers=n_workers)
        names = [f"face{j:03d}" for j in range(spec.n_faces)]
        pool.add_warm(names, template, spec.seed)
        cells: Any = pool
    else:
        cells = [template.warm_copy(spec.seed + j) for j in range(spec.n_faces)]
    source = HMMStress(cells, spec.duration, spec.discard, spec.ramp, table)
    cpu = [0.0]

    def count(_ch: ChannelFlow, s: Any) -> None:
        cpu[0] += sum(r.wall_s for r in s.responses if r.source == "cell")

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            hist = ch.run(source, spec.t_end, on_step=count)
    finally:
        if pool is not None:
            pool.close()
    calib = 0 if table is None else len(table.entries) - int(hist["simulated"].sum())
    return {
        "spec": asdict(spec),
        "calibration_calls": calib,
        "history": hist,
        "nodes": ch.nodes,
        "faces": ch.faces,
        "rho": rho,
        "cell_particles": int(template.exp.sim.state.n),
        "cell_dt": template.dt,
        "micro_calls": int(hist["simulated"].sum()),
        "table": None
        if table is None
        else {
            "eta": table.viscosity(),
            "status": table.status()[1],
            "answered": table.answered,
        },
        "cell_seconds": cpu[0],
        "wall_seconds": time.perf_counter() - t0,
    }


def analyse_channel(run: dict[str, Any], eta: float) -> dict[str, Any]:
    """Steady profile and start-up against the analytic solution for ``eta``
    (module docstring)."""
    spec, hist = run["spec"], run["history"]
    nodes, rho = run["nodes"], run["rho"]
    nu = eta / rho
    H, g = spec["H"], spec["g"]
    t = hist["time"]
    steady = t >= spec["t_steady"] - 1e-9
    mid = len(nodes) // 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        stats = [
            mean_with_error(hist["u"][steady, j], equilibrate=False)
            for j in range(1, len(nodes) - 1)
        ]
    u_mean = np.r_[0.0, [s.mean for s in stats], 0.0]
    u_err = np.r_[0.0, [s.sem for s in stats], 0.0]
    exact = poiseuille_profile(nodes, H, g, nu)
    centre = stats[mid - 1]
    u_c = float(exact[mid])
    startup = np.array(
        [poiseuille_startup(nodes, tk, H, g, nu)[mid] for tk in t[~steady]]
    )
    dev = (hist["u"][~steady, mid] - startup) / u_c if startup.size else np.zeros(0)
    return {
        "eta": eta,
        "u_steady": u_mean,
        "u_steady_error": u_err,
        "u_poiseuille": exact,
        "centre_ratio": centre.mean / u_c,
        "centre_ratio_error": centre.sem / u_c,
        "centre_n_eff": centre.n_eff,
        "profile_max_deviation": float(
            np.max(np.abs(u_mean[1:-1] - exact[1:-1])) / u_c
        ),
        "startup_max_deviation": float(np.max(np.abs(dev))) if dev.size else math.nan,
        "startup_rms_deviation": float(np.sqrt(np.mean(dev**2)))
        if dev.size
        else math.nan,
    }


def run_channel_direct(
    sections: dict[str, Any],
    H: float,
    g: float,
    t_end: float,
    width: float = 4.8,
    bins_per_half: int = 20,
    sample_every: int = 20,
    record_every: float = 0.2,
) -> dict[str, Any]:
    """The same start-up as a direct particle simulation: a reverse
    Poiseuille box (periodic, ``+g`` on ``0 <= y < H``, ``-g`` on ``H <= y <
    2H``) of width ``width`` along x.

    By the flow's symmetry (``y -> -y`` with ``u -> -u``) the velocity
    vanishes on the planes ``y = 0`` and ``y = H`` at all times, so each half
    is the walled channel of width ``H`` without walls (and without wall
    slip). ``sections`` are the experiment's tables (fluid with its chains,
    geometry ``dx``, run seed and dt); the box is ``width x 2H``.

    Returns the macro-time history of the half-channel profile
    ``u(y) = [u(y) - u(y + H)] / 2`` (slab means averaged over
    ``record_every``), the slab centres and the cost.
    """
    from ..experiment import Experiment
    from ..flow.poiseuille import ReversePoiseuilleForce
    from ..measure.profiles import SlabProfile

    geo = {**sections.get("geometry", {}), "l": [width, 2 * H]}
    geo.pop("l_bc", None)
    geo.pop("l_0", None)
    run = {**sections.get("run", {}), "steps": 1}
    meas = {"sample_every": 10**9, "equilibration": 0, "bins": 1}
    exp = Experiment.from_parts(
        fluid=sections["fluid"], geometry=geo, flow={"preset": "none"},
        run=run, measurement=meas,
    )  # fmt: skip
    sim = exp.sim
    sim.add(ReversePoiseuilleForce(g))
    prof = SlabProfile(None, 1, 2 * bins_per_half, sample_every, stress=False)
    sim.add(prof)
    per_record = max(1, round(record_every / (sample_every * sim.dt)))
    block = per_record * sample_every  # steps per record
    n_steps = block * max(1, round(t_end / (block * sim.dt)))
    t0 = time.perf_counter()
    sim.run(n_steps)
    wall = time.perf_counter() - t0
    vs = prof.velocity_series[:, :, 0]  # (samples, bins)
    k = bins_per_half
    half = 0.5 * (vs[:, :k] - vs[:, k:])
    n_rec = half.shape[0] // per_record
    rec = half[: n_rec * per_record].reshape(n_rec, per_record, k).mean(axis=1)
    dt_rec = per_record * sample_every * sim.dt
    centres = (np.arange(k) + 0.5) * H / k
    return {
        "time": (np.arange(n_rec) + 0.5) * dt_rec,
        "u": rec,
        "centres": centres,
        "particles": int(sim.state.n),
        "steps": int(n_steps),
        "dt": float(sim.dt),
        "cpu_seconds": wall,
    }


def bin_average_parabola(centres: np.ndarray, H: float) -> np.ndarray:
    """The slab means of ``4 xi (1 - xi)`` (1 at the centre line) on slabs
    of equal width centred at ``centres``: the factor that turns a slab
    mean of a parabolic profile into its value at the slab centre."""
    w = H / centres.size
    a, b = (centres - w / 2) / H, (centres + w / 2) / H

    def prim(x):
        return 4 * (x**2 / 2 - x**3 / 3)

    return (prim(b) - prim(a)) / (b - a)
