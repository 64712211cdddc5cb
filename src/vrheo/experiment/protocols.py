"""The time-dependent protocol of an experiment and its Green-Kubo sampler.

Built by :class:`vrheo.experiment.Experiment` from ``[protocol]`` and
``[measurement] green_kubo`` (docs/theory.md section 12): the amplitude
``a(t)`` of the target, the homogeneous drive, the creep controller and the
recorder's two extra columns (``rate``: the main rate ``r_0 a(t)`` now;
``strain``: ``r_0 int_0^t a``). A steady experiment gets none of these, so its
run is unchanged.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..flow.protocol import Amplitude, Controlled, CreepController, HomogeneousDrive
from ..io.derived import creep_response_time

if TYPE_CHECKING:
    from .core import Experiment

#: the recorder's columns of a time-dependent protocol
PROTOCOL_COLUMNS = ("rate", "strain")


class ProtocolOps:
    """The operations of a protocol, kept for checkpoints and results."""

    def __init__(self, amplitude: Amplitude | None) -> None:
        self.amplitude = amplitude
        self.drive: HomogeneousDrive | None = None
        self.controller: CreepController | None = None

    def values(self, exp: Experiment) -> list[float]:
        """``[rate, strain]`` of the protocol at the current time."""
        a = self.amplitude
        assert a is not None
        r0 = _reference_rate(exp)
        t = exp.sim.state.time
        return [r0 * a(t), r0 * a.integral(t)]

    def state_dict(self) -> dict[str, np.ndarray]:
        """Drive and controller state."""
        out: dict[str, np.ndarray] = {}
        for op in (self.drive, self.controller):
            if op is not None:
                out.update(op.state_dict())
        return out

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        for op in (self.drive, self.controller):
            if op is not None:
                op.load_state_dict(d)


def _reference_rate(exp: Experiment) -> float:
    """``r_0``: the flow table's main rate (1 for mixed flows and user fields:
    the strain column is then ``int a dt``)."""
    r0 = exp.cfg.main_rate()
    return 1.0 if r0 is None else float(r0)


def add_protocol_ops(exp: Experiment, ops: ProtocolOps) -> None:
    """Add the drive and the creep controller (updaters, before the shell
    imposition that the caller adds next)."""
    cfg, amp = exp.cfg, ops.amplitude
    if amp is None:
        return
    if cfg.protocol.drive == "homogeneous":
        if exp.domain is None:  # Lees-Edwards: the whole periodic box
            base = exp.sim.unit_profile()
            ops.drive = HomogeneousDrive(base, amp)
        else:
            # core and shell: the outer box of the shell (not the buffer)
            domain = exp.domain
            field = exp.field.base
            ops.drive = HomogeneousDrive(field, amp, (domain.bc_lo, domain.bc_hi))
        exp.sim.add(ops.drive)
    if cfg.protocol.kind == "creep":
        assert isinstance(amp, Controlled) and cfg.protocol.stress is not None
        col = exp.recorder.columns.index("sigma_xy")
        rec = exp.recorder

        def latest_stress() -> float:
            return rec.rows[-1][col] if rec.rows else math.nan

        ops.controller = CreepController(
            amp,
            latest_stress,
            cfg.protocol.stress,
            creep_response_time(cfg),
            cfg.measurement.sample_every,
        )
        exp.sim.add(ops.controller)


def green_kubo_sampler(exp: Experiment) -> Any:
    """The ``GreenKuboSampler`` of ``[measurement] green_kubo`` (None if off)."""
    m = exp.cfg.measurement
    if not m.green_kubo:
        return None
    from ..measure.green_kubo import GreenKuboSampler

    n_prod = exp.derived.n_steps - m.equilibration
    block = n_prod // m.green_kubo_blocks
    dt = exp.derived.dt
    fl = exp.cfg.fluid
    lag_time = (
        m.green_kubo_max_lag
        if m.green_kubo_max_lag is not None
        else exp.cfg.h**2 * fl.rho0 / fl.eta
    )
    max_lag = min(max(16, round(lag_time / dt)), max(16, block))
    bonded = None if exp.bonds is None else exp.bonds.pair_forces
    return GreenKuboSampler(
        n_prod, m.equilibration, max_lag, m.green_kubo_blocks, bonded=bonded
    )
