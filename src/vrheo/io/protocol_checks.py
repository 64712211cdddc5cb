"""Cross-field checks of ``[protocol]`` (docs/theory.md section 12).

Each key belongs to one protocol kind; a key set for another kind is refused
rather than silently ignored, and every kind names what it needs from the
flow table (a flow to modulate; a main rate for strains; simple shear for
creep).
"""

from __future__ import annotations

from .problems import Problem
from .schema import ExperimentConfig

#: the keys each kind may set (besides kind, drive, curve_points)
KIND_KEYS = {
    "steady": (),
    "startup": ("t_start",),
    "cessation": ("t_stop",),
    "step": ("strain", "pulse", "t_start"),
    "oscillatory": ("omega", "strain_amplitude", "cycles", "skip_cycles"),
    "creep": ("stress", "response_time"),
}
_OPTIONAL = ("t_start", "t_stop", "strain", "pulse", "omega", "strain_amplitude",
             "cycles", "stress", "response_time")  # fmt: skip


def check_protocol(cfg: ExperimentConfig) -> list[Problem]:
    """Problems of ``[protocol]`` against its kind and the flow table."""
    p, flow = cfg.protocol, cfg.flow
    kind = p.kind
    out: list[Problem] = []
    allowed = KIND_KEYS[kind]
    for key in _OPTIONAL:
        v = getattr(p, key)
        if v is not None and key not in allowed:
            out.append(
                Problem(
                    f"protocol.{key}",
                    v,
                    f"no value for kind = '{kind}' (it belongs to {_owner(key)})",
                )
            )
    if p.skip_cycles != 1 and kind != "oscillatory":
        out.append(
            Problem("protocol.skip_cycles", p.skip_cycles, "kind = 'oscillatory'")
        )
    if kind == "steady" and p.drive == "boundary":
        return out
    user = flow.field_file is not None or flow.nodal_velocities is not None
    if flow.preset == "none" and not user:
        out.append(
            Problem(
                "protocol.kind" if kind != "steady" else "protocol.drive",
                kind if kind != "steady" else p.drive,
                "a flow to modulate: set flow.preset (or a user field)",
            )
        )
        return out
    needs_rate = (kind == "step") or (
        kind == "oscillatory" and p.strain_amplitude is not None
    )
    if needs_rate and cfg.main_rate() is None:
        out.append(
            Problem(
                "protocol.kind",
                kind,
                "a strain needs a simple_shear or extension preset (the main "
                "rate defines it)",
            )
        )
    out += _required(cfg)
    return out


def _owner(key: str) -> str:
    kinds = [k for k, keys in KIND_KEYS.items() if key in keys]
    return "kind = " + " or ".join(f"'{k}'" for k in kinds)


def _required(cfg: ExperimentConfig) -> list[Problem]:
    """The keys a kind cannot do without."""
    p, run = cfg.protocol, cfg.run
    out: list[Problem] = []
    if p.kind == "step":
        if p.strain is None or p.strain == 0:
            out.append(Problem("protocol.strain", p.strain, "a strain != 0 for a step"))
        if p.pulse is None:
            out.append(Problem("protocol.pulse", None, "a pulse duration > 0"))
    if p.kind == "oscillatory":
        if p.omega is None:
            out.append(Problem("protocol.omega", None, "an angular frequency > 0"))
        if p.cycles is not None and (run.steps is not None or run.time is not None):
            out.append(
                Problem(
                    "protocol.cycles",
                    p.cycles,
                    "either protocol.cycles or run.steps / run.time, not both",
                )
            )
        if p.cycles is not None and p.skip_cycles >= p.cycles:
            out.append(
                Problem(
                    "protocol.skip_cycles",
                    p.skip_cycles,
                    f"fewer cycles than the run's {p.cycles:g}",
                )
            )
    if p.kind == "creep":
        if cfg.flow.preset != "simple_shear":
            out.append(
                Problem("flow.preset", cfg.flow.preset, "simple_shear for creep")
            )
        if p.stress is None or p.stress == 0:
            out.append(
                Problem("protocol.stress", p.stress, "a target shear stress != 0")
            )
        elif cfg.flow.gamma_dot * p.stress < 0:
            out.append(
                Problem(
                    "flow.gamma_dot",
                    cfg.flow.gamma_dot,
                    "a first-guess rate of the sign of protocol.stress",
                )
            )
    return out


def cycles_set_length(cfg: ExperimentConfig) -> bool:
    """The oscillatory protocol's ``cycles`` gives the run length."""
    p = cfg.protocol
    return p.kind == "oscillatory" and p.cycles is not None
