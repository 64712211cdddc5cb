"""Experiment files: loading, the cross-field input checks and warnings.

An experiment file (TOML, read with :mod:`tomllib`; YAML accepted through
PyYAML) has the sections ``fluid``, ``geometry``, ``flow``, ``run``,
``measurement`` and ``output`` (and, in a sweep file, ``sweep``), validated
by the schema of :mod:`vrheo.io.schema`.

Problems are collected, never raised one at a time: :func:`load_experiment`
raises :class:`ConfigProblems` holding one :class:`Problem` per bad key (key
path, value, what is allowed), which the CLI prints one per line before
exiting with code 2. Physically dubious but legal settings (Mach > 0.1,
``l_bc < 2h``, ``l_0 < 3.75h`` in extension, ``dt`` near the stability
limit) are returned by :func:`physics_warnings` with the reason
(docs/theory.md sections 3, 6, 8).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ..polymers import chain_count
from .body_force import check_body_force
from .derived import chain_counts, lattice_count, time_step, time_step_limits_of
from .initial_state import check_initial_state
from .limits import MAX_PARTICLES, check_magnitudes, check_optional_packages
from .problems import ConfigProblems, Problem, problems_from_validation
from .protocol_checks import check_protocol, cycles_set_length
from .schema import (
    EXTENSIONAL_PRESETS,
    FLOW_PRESETS,
    ChainsConfig,
    ExperimentConfig,
    FlowConfig,
    FluidConfig,
    GeometryConfig,
    MeasurementConfig,
    OutputConfig,
    RunConfig,
    UnitsConfig,
    WallConfig,
)

__all__ = [
    "EXTENSIONAL_PRESETS",
    "FLOW_PRESETS",
    "ChainsConfig",
    "ConfigProblems",
    "ExperimentConfig",
    "FlowConfig",
    "FluidConfig",
    "GeometryConfig",
    "MeasurementConfig",
    "OutputConfig",
    "Problem",
    "RunConfig",
    "UnitsConfig",
    "WallConfig",
    "chain_counts",
    "check_experiment",
    "lattice_count",
    "load_experiment",
    "load_field_file",
    "physics_warnings",
    "read_mapping",
    "resolve_dt",
    "validate_experiment",
]


def resolve_dt(cfg: ExperimentConfig) -> float:
    """The time step of the run (``vrheo.io.derived.time_step``)."""
    return time_step(cfg)


# -- loading ------------------------------------------
def read_mapping(path: str | Path) -> dict[str, Any]:
    """Read a TOML (or YAML/JSON) file into a dict; ConfigProblems if unreadable."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except OSError as exc:
        raise ConfigProblems(
            [Problem("file", str(p), f"a readable file ({exc.strerror})")]
        ) from None
    try:
        if p.suffix in (".yaml", ".yml"):
            from ..extras import MissingPackage, require

            try:
                yaml = require("yaml", "a YAML experiment file")
            except MissingPackage as exc:
                raise ConfigProblems(
                    [Problem("file", str(p), str(exc))], str(p)
                ) from None
            data = yaml.safe_load(text.decode())
        elif p.suffix == ".json":
            data = json.loads(text.decode())
        else:
            data = tomllib.loads(text.decode())
    except ConfigProblems:
        raise
    except Exception as exc:  # any parser error: one line naming it
        raise ConfigProblems(
            [Problem("file", str(p), f"valid {p.suffix or 'TOML'} syntax ({exc})")],
            str(p),
        ) from None
    if not isinstance(data, dict):
        raise ConfigProblems([Problem("file", str(p), "a mapping of sections")], str(p))
    return data


def validate_experiment(
    data: dict[str, Any], base_dir: str | Path = "."
) -> ExperimentConfig:
    """Validate a mapping: schema, then cross-field physics checks.

    Raises ConfigProblems with every problem found. ``flow.field_file`` is
    resolved relative to ``base_dir`` (the experiment file's folder).
    """
    try:
        cfg = ExperimentConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigProblems(problems_from_validation(exc)) from None
    if cfg.flow.field_file is not None:
        ff = Path(cfg.flow.field_file)
        if not ff.is_absolute():
            ff = (Path(base_dir) / ff).resolve()
        cfg.flow.field_file = str(ff)
    if cfg.run.initial_state is not None:
        ini = Path(cfg.run.initial_state)
        if not ini.is_absolute():
            cfg.run.initial_state = str((Path(base_dir) / ini).resolve())
    problems = check_experiment(cfg)
    if problems:
        raise ConfigProblems(problems)
    return cfg


def override_steps(data: dict[str, Any], steps: int) -> dict[str, Any]:
    """A config dict (``model_dump``) run for ``steps`` steps instead of its
    own length (``--steps``, sweeps): ``run.time`` and an oscillatory
    protocol's ``cycles`` are dropped, and an equilibration as long as the run
    becomes half of it."""
    data["run"]["steps"], data["run"]["time"] = int(steps), None
    if data.get("protocol", {}).get("cycles") is not None:
        data["protocol"]["cycles"] = None
    if data["measurement"]["equilibration"] >= steps:
        data["measurement"]["equilibration"] = int(steps) // 2
    return data


def load_experiment(path: str | Path) -> ExperimentConfig:
    """Load and validate an experiment file (TOML/YAML/JSON).

    A ``[sweep]`` section is refused here (use ``load_sweep``).
    """
    p = Path(path)
    data = read_mapping(p)
    if "sweep" in data:
        raise ConfigProblems(
            [Problem("sweep", "...", "a sweep file: run it with `vrheo sweep`")],
            str(p),
        )
    try:
        return validate_experiment(data, p.parent)
    except ConfigProblems as exc:
        exc.source = str(p)
        raise


def load_field_file(path: str | Path, dim: int) -> np.ndarray:
    """The velocity grid of ``flow.field_file``: (n_1, ..., n_D, D) float64.

    Raises ConfigProblems (key ``flow.field_file``) if unreadable or of the
    wrong shape.
    """
    key = "flow.field_file"
    try:
        if str(path).endswith(".npz"):
            with np.load(path) as z:
                if "velocity" not in z.files:
                    raise ConfigProblems(
                        [Problem(key, str(path), "an .npz with an array 'velocity'")]
                    )
                arr = np.asarray(z["velocity"], dtype=np.float64)
        else:
            arr = np.asarray(np.load(path, allow_pickle=False), dtype=np.float64)
    except ConfigProblems:
        raise
    except Exception as exc:
        raise ConfigProblems(
            [Problem(key, str(path), f"a readable .npy/.npz velocity grid ({exc})")]
        ) from None
    want = f"(n_1, ..., n_{dim}, {dim}) with every n_k >= 2"
    if arr.ndim != dim + 1 or arr.shape[-1] != dim or min(arr.shape[:-1]) < 2:
        raise ConfigProblems(
            [
                Problem(
                    key, str(path), f"a velocity grid of shape {want}; got {arr.shape}"
                )
            ]
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigProblems([Problem(key, str(path), "finite velocities only")])
    return arr


def check_experiment(cfg: ExperimentConfig) -> list[Problem]:
    """Cross-field checks of a schema-valid config (empty list: all good).

    Values too large for reduced units are refused first, so that no derived
    quantity overflows; floating-point warnings of the derived quantities of
    a bad config are silenced (the problems name the keys instead)."""
    out = check_magnitudes(cfg.model_dump()) + _check_core(cfg)
    if out:
        return out
    with np.errstate(all="ignore"):
        return _check_sized(cfg)


def _check_sized(cfg: ExperimentConfig) -> list[Problem]:
    """:func:`check_experiment` once every number is of a sane size."""
    out: list[Problem] = []
    out += _check_box(cfg)
    out += _check_flow_rates(cfg)
    out += _check_flow_sources(cfg)
    if cfg.fluid.chains is not None:
        out.extend(check_chains(cfg))
    out += _check_measurement(cfg)
    out += check_protocol(cfg)
    out += check_body_force(cfg)
    if cfg.units is not None:
        out.extend(check_units(cfg.units))
    out += _check_run(cfg, out)
    out += check_initial_state(cfg)
    out += check_optional_packages(cfg)
    out = list({str(q): q for q in out}.values())  # one line per problem
    return out + _check_length(cfg, out)


def _check_core(cfg: ExperimentConfig) -> list[Problem]:
    """Core edges: one number or one per axis, each > 0."""
    out: list[Problem] = []
    g = cfg.geometry
    D = g.dim
    if len(g.l) not in (1, D):
        out.append(Problem("geometry.l", g.l, f"one number or {D} numbers (dim = {D})"))
        return out
    for k, lk in enumerate(g.l):
        if not (lk > 0 and math.isfinite(lk)):
            out.append(Problem(f"geometry.l[{k}]", lk, "a core length > 0"))
    return out


def _check_box(cfg: ExperimentConfig) -> list[Problem]:
    """Spacing below the kernel support, lattice kind, box edges above 2h."""
    out: list[Problem] = []
    g, fl = cfg.geometry, cfg.fluid
    D = g.dim
    h = cfg.h
    if not g.dx < h:
        key = "geometry.dx" if fl.h is not None else "fluid.h_over_dx"
        val = g.dx if fl.h is not None else fl.h_over_dx
        out.append(
            Problem(
                key,
                val,
                f"dx must be < the kernel support h (dx = {g.dx:g}, h = {h:g})",
            )
        )
    if g.lattice is not None:
        ok = ("square", "hexagonal") if D == 2 else ("cubic", "fcc")
        if g.lattice not in ok:
            out.append(Problem("geometry.lattice", g.lattice, f"one of {ok} in {D}D"))
    Lbox = cfg.box_lengths
    for k, Lk in enumerate(Lbox):
        if Lk <= 2.0 * h:
            key = "geometry.l" if len(g.l) == 1 else f"geometry.l[{k}]"
            out.append(
                Problem(
                    key,
                    g.l[0] if len(g.l) == 1 else g.l[k],
                    f"the box edge l + 2 l_bc + 2 l_0 = {Lk:g} is smaller than one "
                    f"kernel cell: it must exceed 2h = {2 * h:g}",
                )
            )
        elif Lk < g.dx:
            out.append(Problem("geometry.dx", g.dx, f"dx below the box edge {Lk:g}"))
    n_est = math.prod(Lk / g.dx for Lk in Lbox)  # before any lattice is built
    if not out and not n_est <= MAX_PARTICLES:
        out.append(
            Problem(
                "geometry.l",
                g.l[0] if len(g.l) == 1 else g.l,
                f"a box of at most {MAX_PARTICLES:.1e} particles at dx = {g.dx:g} "
                f"(this one holds ~{n_est:.2g})",
            )
        )
    return out


def _check_flow_rates(cfg: ExperimentConfig) -> list[Problem]:
    """Preset against dimension, ``flow.L``, centre and rates."""
    out: list[Problem] = []
    flow = cfg.flow
    D = cfg.geometry.dim
    if flow.preset == "uniaxial_extension" and D != 3:
        out.append(
            Problem("flow.preset", flow.preset, "uniaxial_extension needs dim = 3")
        )
    if flow.L is not None:
        Lm = flow.L
        if len(Lm) != D or any(len(r) != D for r in Lm):
            out.append(Problem("flow.L", Lm, f"a {D} x {D} velocity-gradient tensor"))
        elif flow.preset != "mixed":
            out.append(
                Problem(
                    "flow.preset",
                    flow.preset,
                    "flow.L needs preset = 'mixed' (or no preset)",
                )
            )
    for key in ("center", "v_c"):
        v = getattr(flow, key)
        if v is not None and len(v) != D:
            out.append(Problem(f"flow.{key}", v, f"{D} numbers (dim = {D})"))
    rates = [flow.gamma_dot, flow.epsilon_dot, flow.gamma_dot_x, flow.gamma_dot_y]
    for name, v in zip(
        ("gamma_dot", "epsilon_dot", "gamma_dot_x", "gamma_dot_y"), rates, strict=True
    ):
        if not math.isfinite(v):
            out.append(Problem(f"flow.{name}", v, "a finite rate"))
    if flow.preset == "simple_shear" and flow.gamma_dot == 0:
        out.append(Problem("flow.gamma_dot", 0.0, "a shear rate != 0 for simple_shear"))
    if flow.preset in EXTENSIONAL_PRESETS and flow.epsilon_dot == 0:
        out.append(
            Problem(
                "flow.epsilon_dot", 0.0, f"an extension rate != 0 for {flow.preset}"
            )
        )
    return out


def _check_flow_sources(cfg: ExperimentConfig) -> list[Problem]:
    """Method, shell width, nodal velocities and field file."""
    out: list[Problem] = []
    g, flow = cfg.geometry, cfg.flow
    D = g.dim
    if flow.method == "lees_edwards":
        if flow.preset != "simple_shear":
            out.append(
                Problem("flow.method", flow.method, "lees_edwards needs simple_shear")
            )
    elif (flow.preset != "none" or flow.field_file is not None) and g.l_bc <= 0:
        out.append(
            Problem("geometry.l_bc", g.l_bc, "a shell width > 0 to impose the flow")
        )
    if flow.nodal_velocities is not None:
        nv = flow.nodal_velocities
        if len(nv) != 2**D or any(len(v) != D for v in nv):
            out.append(
                Problem(
                    "flow.nodal_velocities",
                    nv,
                    f"{2**D} corner velocities of {D} numbers each",
                )
            )
        elif flow.preset != "none" or flow.field_file is not None:
            out.append(
                Problem(
                    "flow.nodal_velocities",
                    "...",
                    "nodal velocities replace the preset and the field "
                    "file: set preset = 'none', no field_file",
                )
            )
        elif not all(math.isfinite(x) for v in nv for x in v):
            out.append(Problem("flow.nodal_velocities", nv, "finite velocities"))
        elif g.l_bc <= 0:
            out.append(
                Problem("geometry.l_bc", g.l_bc, "a shell width > 0 to impose the flow")
            )
    if flow.field_file is not None:
        if flow.preset != "none" or flow.L is not None:
            out.append(
                Problem(
                    "flow.field_file",
                    flow.field_file,
                    "a field file replaces the preset: set preset = 'none'",
                )
            )
        else:
            try:
                load_field_file(flow.field_file, D)
            except ConfigProblems as exc:
                out.extend(exc.problems)
    return out


def _check_measurement(cfg: ExperimentConfig) -> list[Problem]:
    """Tracer, core margin and profile axis."""
    out: list[Problem] = []
    D = cfg.geometry.dim
    ms = cfg.measurement
    if ms.tracer_center is not None and len(ms.tracer_center) != D:
        out.append(
            Problem(
                "measurement.tracer_center",
                ms.tracer_center,
                f"{D} numbers (dim = {D})",
            )
        )
    if ms.tracer_radius is not None and 2 * ms.tracer_radius >= float(
        np.min(cfg.box_lengths)
    ):
        out.append(
            Problem(
                "measurement.tracer_radius",
                ms.tracer_radius,
                "a radius below half the box edge",
            )
        )
    if ms.core_margin > 0:
        if not cfg.boundary_flow:
            out.append(
                Problem(
                    "measurement.core_margin",
                    ms.core_margin,
                    "0 without a boundary-condition flow (it shrinks the core)",
                )
            )
        elif 2 * ms.core_margin >= float(np.min(cfg.core_lengths)):
            out.append(
                Problem(
                    "measurement.core_margin",
                    ms.core_margin,
                    f"a margin < half the core edge, "
                    f"{0.5 * float(np.min(cfg.core_lengths)):g}",
                )
            )
    if cfg.measurement.profile_axis == "z" and D == 2:
        out.append(Problem("measurement.profile_axis", "z", "x or y in 2D"))
    return out


def _check_run(cfg: ExperimentConfig, found: list[Problem]) -> list[Problem]:
    """Run length and, on an otherwise valid config, ``run.dt`` against the
    stability limit."""
    out: list[Problem] = []
    run = cfg.run
    if cycles_set_length(cfg):
        pass  # the checks of [protocol] refuse cycles next to steps / time
    elif (run.steps is None) == (run.time is None):
        out.append(
            Problem("run.steps", run.steps, "exactly one of run.steps and run.time")
        )
    if not (found or out) and isinstance(run.dt, float):
        lim = time_step_limits_of(cfg)
        if run.dt > lim.stability and not run.force_dt:
            out.append(
                Problem(
                    "run.dt",
                    run.dt,
                    f"dt <= {lim.stability:.3g}, the stability limit "
                    "min(0.25 h/(c+v_max), 0.04 rho0 h^2/eta) (or run.force_dt)",
                )
            )
    return out


def _check_length(cfg: ExperimentConfig, found: list[Problem]) -> list[Problem]:
    """Equilibration shorter than the run (checked on a valid config only)."""
    out: list[Problem] = []
    if not found:
        dt = time_step(cfg)
        n = cfg.n_steps(dt)
        if cfg.measurement.equilibration >= n:
            out.append(
                Problem(
                    "measurement.equilibration",
                    cfg.measurement.equilibration,
                    f"fewer steps than the run ({n})",
                )
            )
    return out


def _chain_exclusions(cfg: ExperimentConfig) -> list[Problem]:
    """Keys that cannot go with ``[fluid.chains]``."""
    out: list[Problem] = []
    if cfg.geometry.walls:
        out.append(
            Problem(
                "geometry.walls",
                "...",
                "no walls with fluid.chains: the walls are frozen from the "
                "fluid and would pin chain beads (remove one of the two)",
            )
        )
    fl = cfg.flow
    com = fl.chain_imposition == "centre_of_mass"
    if fl.method == "boundary" and fl.keep_peculiar and com:
        out.append(
            Problem(
                "flow.chain_imposition",
                cfg.flow.chain_imposition,
                "'beads' when flow.keep_peculiar = true (the centre-of-mass reset "
                "draws the chains' centre velocities), or keep_peculiar = false",
            )
        )
    if cfg.measurement.tracer_radius is not None:
        out.append(
            Problem(
                "measurement.tracer_radius",
                cfg.measurement.tracer_radius,
                "no tracer droplet with fluid.chains: both label particles by "
                "type (remove one of the two)",
            )
        )
    return out


def check_chains(cfg: ExperimentConfig) -> list[Problem]:
    """Cross-field checks of ``[fluid.chains]`` (docs/theory.md section 9)."""
    ch = cfg.fluid.chains
    if ch is None:
        return []
    g, D = cfg.geometry, cfg.geometry.dim
    out, pre = _chain_exclusions(cfg), "fluid.chains"
    if ch.lambda_max is not None and not ch.lambda_max > 1.01 * g.dx:
        out.append(
            Problem(
                f"{pre}.lambda_max",
                ch.lambda_max,
                f"a maximum bond length > 1.01 dx = {1.01 * g.dx:g} (chains start "
                f"with bonds of length dx = {g.dx:g}); default 1.5 h",
            )
        )
    if ch.k is None and cfg.fluid.kT == 0:
        out.append(
            Problem(
                f"{pre}.k",
                None,
                "an explicit spring constant > 0 when fluid.kT = 0 (the default "
                "25 kT/lambda_max^2 would be 0)",
            )
        )
    d = ch.direction
    if len(d) not in (D, 3) or not any(x != 0 for x in d[:D]):
        out.append(
            Problem(
                f"{pre}.direction",
                d,
                f"a non-zero direction of {D} (or 3) numbers in the {D}D plane",
            )
        )
    elif not all(math.isfinite(x) for x in d) or (len(d) == 3 and D == 2 and d[2]):
        out.append(Problem(f"{pre}.direction", d, f"finite numbers, in {D}D"))
    if out:
        return out
    n = lattice_count(cfg)
    n_chains = chain_count(n, ch.N, ch.phi_p)
    if ch.phi_p == 1.0 and n % ch.N:
        out.append(
            Problem(
                f"{pre}.N",
                ch.N,
                f"a divisor of the {n} particles for a melt (phi_p = 1: every "
                "particle in a chain); change N, the box or phi_p",
            )
        )
    elif n_chains < 1:
        out.append(
            Problem(
                f"{pre}.phi_p",
                ch.phi_p,
                f"a fraction that gives at least one chain of N = {ch.N} among "
                f"{n} particles (phi_p >= {ch.N / n:.3g})",
            )
        )
    return out


_UNIT_DIMENSIONS = {
    "length": "[length]",
    "mass": "[mass]",
    "energy": "[mass] * [length] ** 2 / [time] ** 2",
    "time": "[time]",
}


def check_units(units: UnitsConfig) -> list[Problem]:
    """Each scale parses (pint) and has its dimension; one of energy/time."""
    import pint

    ureg: Any = pint.UnitRegistry()
    out: list[Problem] = []
    for key, dims in _UNIT_DIMENSIONS.items():
        text = getattr(units, key)
        if text is None:
            continue
        try:
            q = ureg.Quantity(text)
        except Exception:
            out.append(
                Problem(f"units.{key}", text, "a quantity pint can read, e.g. '1 um'")
            )
            continue
        if not q.check(dims) or not q.magnitude > 0:
            out.append(Problem(f"units.{key}", text, f"a positive {key} ({dims})"))
    if (units.energy is None) == (units.time is None):
        out.append(
            Problem(
                "units.energy",
                units.energy,
                "exactly one of units.energy and units.time",
            )
        )
    return out


def physics_warnings(cfg: ExperimentConfig) -> list[str]:
    """Legal but dubious settings, each with the reason (docs/theory.md
    sections 3, 6, 8)."""
    out: list[str] = []
    fl, g, flow = cfg.fluid, cfg.geometry, cfg.flow
    h = cfg.h
    U = cfg.max_flow_speed()
    if U / fl.c > 0.1:
        out.append(
            f"Mach number U/c = {U / fl.c:.3g} > 0.1 (U = {U:.3g}, c = {fl.c:g}): "
            "density variations ~ Ma^2 make the fluid visibly compressible; raise "
            "fluid.c or lower the rates"
        )
    v_th = float(np.sqrt(fl.kT / cfg.mass))
    if v_th / fl.c > 0.3:
        out.append(
            f"thermal speed sqrt(kT/m) = {v_th:.3g} is {v_th / fl.c:.2g} of c = "
            f"{fl.c:g}: thermal density fluctuations ~ kT/(m c^2) = "
            f"{(v_th / fl.c) ** 2:.2g} make the fluid compressible; raise fluid.c"
        )
    imposes = flow.preset != "none" and flow.method == "boundary"
    if (
        fl.chains is not None
        and cfg.boundary_flow
        and cfg.measurement.core_margin < 2 * h
    ):
        out.append(
            f"measurement.core_margin = {cfg.measurement.core_margin:g} < 2h = "
            f"{2 * h:g} with chains in a boundary-condition flow: chains near the "
            "shell are deformed affinely by the imposed velocities and bias the "
            "core's stress (N = 4 melt, planar extension: eta_E 8-31 % high in "
            "a 4h core, docs/validation.md); use a larger core and "
            "core_margin >= 2h"
        )
    if imposes and g.l_bc < 2 * h:
        out.append(
            f"geometry.l_bc = {g.l_bc:g} < 2h = {2 * h:g}: a particle in the core "
            "then sees the unconstrained buffer through the shell and the imposed "
            "gradient is not reached (the paper uses l_bc = 2h)"
        )
    if (
        imposes
        and flow.preset in (*EXTENSIONAL_PRESETS, "mixed")
        and (flow.epsilon_dot != 0 or flow.L is not None)
        and g.l_0 < 3.75 * h
    ):
        out.append(
            f"geometry.l_0 = {g.l_0:g} < 3.75h = {3.75 * h:g} in extension: the "
            "buffer is too thin to absorb the mismatch between the extensional "
            "field and periodicity (the paper uses l_0 = 3.75h)"
        )
    L = cfg.gradient_tensor()
    if abs(np.trace(L)) > 1e-9 * max(1.0, float(np.abs(L).max())):
        out.append(
            f"the velocity gradient has trace {np.trace(L):.3g} != 0: the target "
            "field is not divergence-free, so the density cannot stay uniform"
        )
    lim = time_step_limits_of(cfg)
    dt = time_step(cfg)
    if dt > 0.5 * lim.stability:
        out.append(
            f"run.dt = {dt:g} is {dt / lim.stability:.0%} of the stability limit "
            f"{lim.stability:.3g} (recommended <= {lim.recommended:.3g}): the "
            "explicit integrator may blow up or bias the temperature"
        )
    elif dt > lim.recommended:
        out.append(
            f"run.dt = {dt:g} is above the recommended step {lim.recommended:.3g} "
            "(0.1 h/(c+v_max), 0.02 rho0 h^2/eta): expect a temperature bias"
        )
    return out
