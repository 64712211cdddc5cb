"""``[body_force]``: channel flows driven by a body force, in experiment files.

Two kinds (docs/theory.md section 10), both in a box without a shell or
buffer (the box is the channel) and without an imposed flow:

* ``uniform``: ``+g e_x`` on every fluid particle between walls of frozen
  particles (``geometry.walls``, slabs or half-spaces across y): walled
  Poiseuille flow, ``v_x(y) = rho g (y - y_lo)(y_hi - y) / (2 eta)``;
* ``reverse_poiseuille``: ``+g e_x`` on the lower half of the periodic box and
  ``-g e_x`` on the upper half, no walls (Backer et al. 2005).

The viscosity is fitted to the measured velocity profile across y
(``vrheo.measure.rheology``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field

from .problems import Problem

if TYPE_CHECKING:
    from .schema import ExperimentConfig


class BodyForceConfig(BaseModel):
    """A body force along x driving a channel flow across y."""

    model_config = ConfigDict(extra="forbid", strict=True, validate_default=True)

    kind: Literal["uniform", "reverse_poiseuille"] = Field(
        description="'uniform': +g on every fluid particle, between walls "
        "(walled Poiseuille); 'reverse_poiseuille': +g on the lower half of "
        "the periodic box, -g on the upper half (no walls)"
    )
    g: float = Field(gt=0, description="body acceleration along x [length/time^2]")


def channel_gap(cfg: ExperimentConfig) -> tuple[float, float] | None:
    """``(y_lo, y_hi)``: the one interval of y free of walls (slabs and
    half-spaces across y), or None when the walls leave no single gap."""
    L_y = float(cfg.box_lengths[1])
    if not cfg.geometry.walls:
        return None
    taken: list[tuple[float, float]] = []
    for w in cfg.geometry.walls:
        if w.kind == "box" or w.axis != "y":
            return None
        if w.kind == "slab":
            assert w.lo is not None and w.hi is not None
            taken.append((w.lo[0], w.hi[0]))
        elif w.side == "below":
            assert w.position is not None
            taken.append((0.0, w.position))
        else:
            assert w.position is not None
            taken.append((w.position, L_y))
    free, y = [], 0.0
    for a, b in sorted(taken):
        if a > y:
            free.append((y, a))
        y = max(y, b)
    if y < L_y:
        free.append((y, L_y))
    if len(free) == 2 and free[0][0] == 0.0 and free[1][1] == L_y:
        return None  # the gap wraps around the period: put the walls inside
    return free[0] if len(free) == 1 else None


def couette_speed(cfg: ExperimentConfig) -> float | None:
    """The relative x speed of the walls of a walled channel without a body
    force or an imposed flow (Couette flow), or None when that is not the
    set-up."""
    f = cfg.flow
    if cfg.body_force is not None or f.preset != "none" or f.field_file is not None:
        return None
    if f.nodal_velocities is not None or channel_gap(cfg) is None:
        return None
    vx = [w.velocity[0] for w in cfg.geometry.walls]
    dv = max(vx) - min(vx)
    return dv if dv > 0 else None


def channel_width(cfg: ExperimentConfig) -> float:
    """The width across y over which the profile develops: the wall gap
    (``uniform``) or half the period (``reverse_poiseuille``)."""
    bf = cfg.body_force
    L_y = float(cfg.box_lengths[1])
    if bf is None or bf.kind == "reverse_poiseuille":
        return 0.5 * L_y
    gap = channel_gap(cfg)
    return gap[1] - gap[0] if gap is not None else L_y


def body_force_speed(cfg: ExperimentConfig) -> float:
    """The steady centre-line speed ``rho g H^2 / (8 eta)`` with the channel
    width ``H`` (input eta: the time step and the Mach number use it)."""
    bf = cfg.body_force
    if bf is None:
        return 0.0
    H = channel_width(cfg)
    return cfg.fluid.rho0 * bf.g * H * H / (8.0 * cfg.fluid.eta)


def check_body_force(cfg: ExperimentConfig) -> list[Problem]:
    """The set-up of ``[body_force]``: no imposed flow, the box is the
    channel, profiles across y, walls bounding one gap for ``uniform`` and
    none for ``reverse_poiseuille``."""
    bf = cfg.body_force
    if bf is None:
        return []
    f, g, m = cfg.flow, cfg.geometry, cfg.measurement
    bad: list[tuple[str, object, str]] = []
    if f.preset != "none" or f.field_file is not None or f.nodal_velocities:
        bad.append(("body_force.kind", bf.kind, "a box without an imposed flow "
                    "(flow.preset = 'none', no field)"))  # fmt: skip
    for key in ("l_bc", "l_0"):
        if getattr(g, key) != 0.0:
            why = "0 with [body_force] (the box is the channel)"
            bad.append((f"geometry.{key}", getattr(g, key), why))
    if m.profile_axis != "y":
        why = "'y' with [body_force] (the profile across the channel)"
        bad.append(("measurement.profile_axis", m.profile_axis, why))
    if cfg.protocol.kind != "steady":
        bad.append(("protocol.kind", cfg.protocol.kind, "'steady' with [body_force]"))
    if bf.kind == "uniform" and channel_gap(cfg) is None:
        why = ("walls across y (slabs or half-spaces) that leave one channel "
               "inside the box, for body_force.kind = 'uniform'")  # fmt: skip
        bad.append(("geometry.walls", len(g.walls), why))
    if bf.kind == "reverse_poiseuille" and g.walls:
        why = "none for body_force.kind = 'reverse_poiseuille'"
        bad.append(("geometry.walls", len(g.walls), why))
    return [Problem(k, v, why) for k, v, why in bad]
