"""Input limits: numbers of a sane size, boxes that fit in memory, and the
optional packages that requested outputs need (checked before anything is
written; docs/keys.md lists the keys)."""

from __future__ import annotations

from typing import Any

from .problems import Problem
from .schema import ExperimentConfig

#: the largest magnitude of any number in an experiment file (reduced units,
#: where the paper's fluid has every parameter within 1e-4..1e4): larger
#: values overflow the derived quantities (dt, pressures, box volumes)
MAX_MAGNITUDE = 1e12
#: the most particles of a box (int32 particle indices of the neighbour lists)
MAX_PARTICLES = 2**31 - 1


def check_magnitudes(data: Any, key: str = "") -> list[Problem]:
    """Every float of ``data`` (a config's ``model_dump``) finite and of
    magnitude at most :data:`MAX_MAGNITUDE`; one problem per bad key."""
    if isinstance(data, dict):
        return [
            q
            for k, v in data.items()
            for q in check_magnitudes(v, f"{key}.{k}" if key else str(k))
        ]
    if isinstance(data, list | tuple):
        return [
            q for i, v in enumerate(data) for q in check_magnitudes(v, f"{key}[{i}]")
        ]
    if isinstance(data, float) and not abs(data) <= MAX_MAGNITUDE:
        allowed = f"a finite number of magnitude <= {MAX_MAGNITUDE:.0e} (reduced units)"
        return [Problem(key, data, allowed)]
    return []


def check_optional_packages(cfg: ExperimentConfig) -> list[Problem]:
    """The optional packages that the requested outputs need (vrheo.extras).

    ``output.profiles`` and ``output.report`` are on by default: without
    h5py or matplotlib they are skipped with a note, unless the file sets them
    explicitly."""
    from ..extras import available, install_hint

    out = cfg.output
    need: list[tuple[str, Any, str]] = []
    if out.trajectory_every > 0:
        need.append(("output.trajectory_every", out.trajectory_every, "gsd"))
    if cfg.units is not None:
        need.append(("units", "...", "pint"))
    for name, module in (("profiles", "h5py"), ("report", "matplotlib")):
        if getattr(out, name) and name in out.model_fields_set:
            need.append((f"output.{name}", True, module))
    return [
        Problem(k, v, f"needs {m}, which is not installed ({install_hint(m)})")
        for k, v, m in need
        if not available(m)
    ]
