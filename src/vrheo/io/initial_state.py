"""Start a run from a GSD frame instead of a lattice (``run.initial_state``).

The frame is HOOMD's or vrheo's own (``trajectory.gsd`` of a run folder, for
example its last frame): positions and, when present, velocities, in the
frame's particle order (vrheo writes tag order, so a restarted run keeps its
particle identities). HOOMD boxes are centred on the origin; vrheo's start
at 0, so positions are shifted by ``L/2`` and wrapped. The frame's box must
be the config's (``l + 2 l_bc + 2 l_0`` per axis) and its dimension the
config's; a frame whose velocities are all zero (or absent) gets thermal
velocities drawn as for a lattice.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .problems import Problem

if TYPE_CHECKING:
    from .schema import ExperimentConfig

KEY = "run.initial_state"


@dataclass
class Frame:
    """Positions in ``[0, L)``, velocities (None: draw thermal ones), box."""

    pos: np.ndarray
    vel: np.ndarray | None
    box: np.ndarray
    dim: int
    step: int


def read_frame(path: str | Path, index: int = -1) -> Frame:
    """Frame ``index`` of the GSD file ``path`` (raises on any problem)."""
    import gsd.hoomd

    with gsd.hoomd.open(str(path), "r") as traj:
        n = len(traj)
        if not -n <= index < n:
            raise IndexError(f"frame {index} of {n}")
        fr = traj[index]
    box = np.asarray(fr.configuration.box[:3], dtype=np.float64)
    dim = int(fr.configuration.dimensions)
    pos = np.asarray(fr.particles.position, dtype=np.float64) + 0.5 * box
    pos[:, :dim] %= box[:dim]
    if dim == 2:
        pos[:, 2] = 0.0
    vel = fr.particles.velocity
    v = None if vel is None else np.asarray(vel, dtype=np.float64)
    if v is not None and not np.any(v):
        v = None
    return Frame(pos, v, box, dim, int(fr.configuration.step))


def check_initial_state(cfg: ExperimentConfig) -> list[Problem]:
    """The frame exists, reads, and fits the config (box, dimension)."""
    r = cfg.run
    if r.initial_state is None:
        return []
    if cfg.fluid.chains is not None:
        why = "a fluid without [fluid.chains] (chains start on a lattice)"
        return [Problem(KEY, r.initial_state, why)]
    from ..extras import available, install_hint

    if not available("gsd"):
        why = f"needs gsd, which is not installed ({install_hint('gsd')})"
        return [Problem(KEY, r.initial_state, why)]
    try:
        fr = read_frame(r.initial_state, r.initial_frame)
    except IndexError as exc:
        return [
            Problem("run.initial_frame", r.initial_frame, f"an existing frame ({exc})")
        ]
    except Exception as exc:  # missing, not GSD, torn
        return [
            Problem(KEY, r.initial_state, f"a readable GSD file ({type(exc).__name__})")
        ]
    D = cfg.geometry.dim
    if fr.dim != D:
        return [Problem(KEY, r.initial_state, f"a {D}D frame (it is {fr.dim}D)")]
    want = np.asarray(cfg.box_lengths, dtype=np.float64)
    if not np.allclose(fr.box[:D], want[:D], rtol=1e-6):
        return [Problem(KEY, r.initial_state,
                        f"a frame of the config's box {want[:D].tolist()} (it is "
                        f"{fr.box[:D].tolist()})")]  # fmt: skip
    if fr.pos.shape[0] < 1 or not np.all(np.isfinite(fr.pos)):
        return [Problem(KEY, r.initial_state, "finite positions of >= 1 particle")]
    if fr.vel is not None and not np.all(np.isfinite(fr.vel)):
        return [Problem(KEY, r.initial_state, "finite velocities")]
    return []
