"""Experiment files: the pydantic v2 schema, loading, checks and warnings.

An experiment file (TOML, read with :mod:`tomllib`; YAML accepted through
PyYAML) has the sections ``fluid``, ``geometry``, ``flow``, ``run``,
``measurement`` and ``output`` (and, in a sweep file, ``sweep``). Every key is
documented by its ``Field(description=...)``; unknown keys are refused
(``extra="forbid"``) and types are strict (``"3"`` is not a number).

Problems are collected, never raised one at a time: :func:`load_experiment`
raises :class:`ConfigProblems` holding one :class:`Problem` per bad key (key
path, value, what is allowed), which the CLI prints one per line before
exiting with code 2. Physically dubious but legal settings (Mach > 0.1,
``l_bc < 2h``, ``l_0 < 3.75h`` in extension, ``dt`` near the stability
limit) are returned by :func:`physics_warnings` with the reason
(physics.md sections 3, 6, 8).

Geometry (physics.md section 8): per axis the box is
``L_tot = l + 2 l_bc + 2 l_0``; the core ``[l_0 + l_bc, l_0 + l_bc + l]``.
The kernel support is ``h = h_over_dx * dx`` unless ``fluid.h`` is given.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from ..integrate.timestep import time_step_limits

FLOW_PRESETS = (
    "none",
    "simple_shear",
    "planar_extension",
    "uniaxial_extension",
    "mixed",
)
EXTENSIONAL_PRESETS = ("planar_extension", "uniaxial_extension")

_STRICT = ConfigDict(extra="forbid", strict=True, validate_default=True)


# -- the schema ------------------------------------------
def _float_list(v: Any) -> Any:
    """A number -> [number]; ints in a list -> floats (the schema is strict)."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        return [float(v)]
    if isinstance(v, list):
        return [
            float(x) if isinstance(x, int) and not isinstance(x, bool) else x for x in v
        ]
    return v


class ChainsConfig(BaseModel):
    """FENE chains in the fluid (``[fluid.chains]``; physics.md 9, vrheo.polymers).

    Species: chain beads carry the type ``chain`` (typeid 1), the other
    particles the type ``solvent`` (typeid 0); both are the same SDPD
    particles (same mass, same pair forces: only the label and the bonds
    differ). Each chain is a self-avoiding walk of ``N`` nearest lattice
    neighbours (``vrheo.geometry.chains.place_chains``, from ``run.seed``),
    consecutive beads linked by FENE bonds
    ``U = -1/2 k lambda_max^2 ln[1 - (r/lambda_max)^2]``.
    """

    model_config = _STRICT

    N: int = Field(ge=2, description="beads per chain (>= 2)")
    phi_p: float = Field(
        1.0,
        gt=0,
        le=1,
        description="fraction of the particles in chains, 0 < phi_p <= 1 "
        "(1: a melt, N must divide the particle count; else a solution of "
        "round(phi_p n / N) chains in solvent)",
    )
    k: float | None = Field(
        None,
        gt=0,
        description="FENE spring constant [energy/length^2]; default "
        "25 kT/lambda_max^2 (vrheo.polymers.default_fene_parameters)",
    )
    lambda_max: float | None = Field(
        None,
        gt=0,
        description="FENE maximum bond length [length], > dx (the initial bond "
        "length); default 1.5 h",
    )
    direction: list[float] = Field(
        [1.0, 0.0, 0.0],
        description="direction n of the orientation angle theta = "
        "arccos(|R.n|/|R|) of the end-to-end vectors R (default x: the flow "
        "direction of simple shear, the stretching direction of extension)",
    )
    R2_reference: float | None = Field(
        None,
        gt=0,
        description="<R^2> of the chains without flow [length^2], for the "
        "reported stretch <R^2>/<R^2>_0 (omit: only <R^2> is reported)",
    )

    @field_validator("direction", mode="before")
    @classmethod
    def _scalar_list(cls, v: Any) -> Any:
        return _float_list(v)


class FluidConfig(BaseModel):
    """SDPD fluid parameters (``vrheo.SDPDFluid``, physics.md sections 3-5)."""

    model_config = _STRICT

    rho0: float = Field(1.0, gt=0, description="reference mass density [mass/length^D]")
    c: float = Field(80.0, gt=0, description="artificial sound speed [length/time]")
    eta: float = Field(
        3.0, gt=0, description="shear viscosity [mass length^(2-D)/time], > 0"
    )
    kT: float = Field(1.0, ge=0, description="thermal energy [energy]; 0: no noise")
    pb: float = Field(0.0, ge=0, description="background pressure of the Tait EOS")
    zeta: float | None = Field(
        None,
        ge=0,
        description="bulk viscosity (standard convention); omit for the "
        "recommended zeta = (D+2)/D eta, i.e. a = 0, b = 2(D+2) eta",
    )
    noise: Literal["uniform", "gaussian"] = Field(
        "uniform", description="distribution of the pair random numbers"
    )
    h: float | None = Field(
        None, gt=0, description="kernel support [length]; overrides h_over_dx"
    )
    h_over_dx: float = Field(
        4.0, gt=0, description="kernel support in units of dx (used when h is unset)"
    )
    chains: ChainsConfig | None = Field(
        None,
        description="[fluid.chains]: FENE chains (melt or solution); omit for a "
        "simple fluid",
    )


class WallConfig(BaseModel):
    """A wall of frozen particles (physics.md 8; vrheo.flow.walls).

    The particles inside the region are frozen after ``equilibrate_steps`` of
    free fluid (the wall keeps the fluid's random structure), move with
    ``velocity`` and reflect fluid particles that enter (bounce-back).
    """

    model_config = _STRICT

    kind: Literal["slab", "half_space", "box"] = Field(
        description="region: 'slab' (lo <= x_axis < hi), 'half_space' "
        "(x_axis < position, or >= with side = 'above'), 'box' (lo <= x < hi)"
    )
    axis: Literal["x", "y", "z"] = Field(
        "y", description="normal axis of a slab or half-space"
    )
    lo: list[float] | None = Field(
        None, description="slab: [lo]; box: lower corner, one value per axis [length]"
    )
    hi: list[float] | None = Field(
        None, description="slab: [hi]; box: upper corner, one value per axis [length]"
    )
    position: float | None = Field(None, description="half-space face [length]")
    side: Literal["below", "above"] = Field(
        "below", description="which side of the face the half-space fills"
    )
    velocity: list[float] = Field(
        [0.0, 0.0, 0.0], description="wall velocity [length/time] (0: rigid wall)"
    )

    @field_validator("lo", "hi", "velocity", mode="before")
    @classmethod
    def _scalar_list(cls, v: Any) -> Any:
        return _float_list(v)

    @model_validator(mode="after")
    def _complete(self) -> WallConfig:
        if self.kind == "slab" and (
            self.lo is None
            or self.hi is None
            or len(self.lo) != 1
            or len(self.hi) != 1
            or not self.hi[0] > self.lo[0]
        ):
            raise ValueError("a slab needs lo = [a] and hi = [b] with b > a")
        if self.kind == "half_space" and self.position is None:
            raise ValueError("a half_space needs position")
        if self.kind == "box" and (
            self.lo is None
            or self.hi is None
            or len(self.lo) != len(self.hi)
            or any(b <= a for a, b in zip(self.lo, self.hi, strict=True))
        ):
            raise ValueError("a box needs lo and hi of the same length with hi > lo")
        return self


class GeometryConfig(BaseModel):
    """Domain: core l, boundary-condition shell l_bc, buffer l_0 (physics.md 8)."""

    model_config = _STRICT

    dim: Literal[2, 3] = Field(2, description="spatial dimension, 2 or 3")
    l: list[float] = Field(
        description="core edge length [length], a number or one per axis"
    )
    l_bc: float = Field(
        0.0, ge=0, description="width of the boundary-condition shell [length]"
    )
    l_0: float = Field(0.0, ge=0, description="width of the buffer [length]")
    dx: float = Field(0.2, gt=0, description="lattice spacing [length]; m = rho0 dx^D")
    lattice: Literal["square", "hexagonal", "cubic", "fcc"] | None = Field(
        None, description="initial lattice (default square in 2D, cubic in 3D)"
    )
    walls: list[WallConfig] = Field(
        [], description="walls of frozen particles ([[geometry.walls]] tables)"
    )
    wall_equilibration: int = Field(
        1000, ge=0, description="steps of free fluid before the walls are frozen"
    )

    @field_validator("l", mode="before")
    @classmethod
    def _scalar_to_list(cls, v: Any) -> Any:
        return _float_list(v)


class FlowConfig(BaseModel):
    """Imposed flow: a preset with its rates, a gradient tensor L, or a field file.

    Target field (physics.md section 8): ``v_bar(x) = v_c + L (x - x_c)``;
    2D ``L = [[eps, g_x], [g_y, -eps]]``, 3D with ``q`` on the diagonal.
    """

    model_config = _STRICT

    preset: Literal[
        "none", "simple_shear", "planar_extension", "uniaxial_extension", "mixed"
    ] = Field("none", description="flow family member, or none (equilibrium)")
    gamma_dot: float = Field(0.0, description="shear rate of simple_shear [1/time]")
    epsilon_dot: float = Field(0.0, description="extension rate [1/time]")
    gamma_dot_x: float = Field(0.0, description="L_xy of a mixed flow [1/time]")
    gamma_dot_y: float = Field(0.0, description="L_yx of a mixed flow [1/time]")
    q: float = Field(1.0, description="3D shape parameter: 1 planar, 0 uniaxial")
    L: list[list[float]] | None = Field(
        None, description="explicit velocity-gradient tensor, D x D [1/time]"
    )
    center: list[float] | None = Field(
        None, description="stagnation point x_c [length]; default the box centre"
    )
    v_c: list[float] | None = Field(
        None, description="velocity at x_c [length/time]; default 0"
    )
    field_file: str | None = Field(
        None,
        description="user velocity field on a regular grid whose first and last "
        "nodes are the corners of the outer box of Omega_bc, [l_0, l_0 + l + "
        "2 l_bc] per axis (multilinear interpolation): .npy, or .npz with an "
        "array 'velocity', of shape (n_1, ..., n_D, D), n_k >= 2; set "
        "preset = 'none'",
    )
    nodal_velocities: list[list[float]] | None = Field(
        None,
        description="2^D corner velocities (D numbers each), bilinear/trilinear "
        "interpolation (physics.md 8); corners in the order (x_1,y_1), (x_1,y_2), "
        "(x_2,y_1), (x_2,y_2) in 2D, z fastest in 3D (x_1 < x_2 the two nodes); "
        "set preset = 'none'",
    )
    nodes: Literal["outer", "core"] = Field(
        "outer",
        description="node convention of nodal_velocities: outer corners of "
        "Omega_bc, or core corners (then extrapolated over Omega_bc)",
    )
    method: Literal["boundary", "lees_edwards"] = Field(
        "boundary",
        description="boundary: velocity imposition in the shell (the virtual "
        "rheometer); lees_edwards: sliding periodic images (simple shear only)",
    )
    N_u: int = Field(10, ge=1, description="imposition period [steps]")
    keep_peculiar: bool = Field(
        False,
        description="keep the particles' peculiar velocity at imposition instead "
        "of drawing a Maxwell-Boltzmann one",
    )
    buffer_kT: float | None = Field(
        None, ge=0, description="thermostat temperature of the buffer (None: free)"
    )

    @model_validator(mode="after")
    def _L_means_mixed(self) -> FlowConfig:
        # an explicit gradient tensor is a member of the mixed family
        if self.L is not None and self.preset == "none":
            self.preset = "mixed"
        return self


class RunConfig(BaseModel):
    """Length, time step, seed and parallelism of the run."""

    model_config = _STRICT

    steps: int | None = Field(None, ge=1, description="number of steps")
    time: float | None = Field(
        None, gt=0, description="simulated time (instead of steps) [time]"
    )
    dt: float | Literal["auto"] = Field(
        "auto", description="time step [time], or auto = the practical limit"
    )
    seed: int = Field(0, ge=0, lt=2**63, description="random seed")
    threads: int | None = Field(
        None, ge=1, description="Numba threads (default: all allowed)"
    )
    checkpoint_every: int = Field(
        0, ge=0, description="checkpoint period [steps]; 0: none"
    )
    force_dt: bool = Field(False, description="accept a dt above the stability limit")

    @field_validator("dt", mode="before")
    @classmethod
    def _check_dt(cls, v: Any) -> Any:
        if v == "auto":
            return v
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ValueError("expected a number > 0 or 'auto'")
        if not (v > 0 and math.isfinite(v)):
            raise ValueError("expected a number > 0 or 'auto'")
        return float(v)


class MeasurementConfig(BaseModel):
    """What is sampled, how often, after how long."""

    model_config = _STRICT

    equilibration: int = Field(
        0, ge=0, description="steps discarded before averaging [steps]"
    )
    sample_every: int = Field(10, ge=1, description="sampling period [steps]")
    bins: int = Field(20, ge=1, description="number of slabs of the profiles (along y)")
    core_margin: float = Field(
        0.0,
        ge=0,
        description="distance kept from the shell [length]: boundary-condition "
        "flows measure the stress, profiles and chain statistics in the core "
        "shrunk by core_margin on every side (chains: a few chain sizes, since "
        "conformations near the shell follow the imposed velocities affinely)",
    )
    random_stress: bool = Field(
        False,
        description="include the random-force virial in the reported stress "
        "(zero mean, variance ~ 1/dt: omitted by default as an unbiased "
        "variance reduction, physics.md 7; the profiles keep every part)",
    )
    tracer_radius: float | None = Field(
        None,
        gt=0,
        description="radius of a tracer droplet [length]: the particles within "
        "it at t = 0 get type 1 (same physics) and the shape of the region is "
        "followed (gyration tensor, deformation (a-b)/(a+b), paper Fig. 7a)",
    )
    tracer_center: list[float] | None = Field(
        None, description="centre of the tracer droplet; default the box centre"
    )
    profile_axis: Literal["x", "y", "z"] = Field(
        "y", description="axis across which the profiles are binned"
    )


class OutputConfig(BaseModel):
    """What the run folder receives."""

    model_config = _STRICT

    time_series: bool = Field(True, description="write time_series.csv")
    profiles: bool = Field(True, description="write profiles.h5 (HDF5)")
    trajectory_every: int = Field(
        0, ge=0, description="GSD trajectory frame period [steps]; 0: none"
    )
    report: bool = Field(True, description="write report.html at the end")
    keep_checkpoints: int = Field(
        2, ge=1, description="number of most recent checkpoints kept"
    )


class UnitsConfig(BaseModel):
    """Physical scales of the reduced units (converted with pint).

    Every reported quantity is also given in SI-derived units: the reduced
    length, mass and energy (or time) units fix
    ``time = length sqrt(mass/energy)``, stress = energy/length^D,
    viscosity = mass length^(2-D)/time, etc.
    """

    model_config = _STRICT

    length: str = Field(description="the reduced length unit, e.g. '1 um'")
    mass: str = Field(description="the reduced mass unit, e.g. '1e-15 kg'")
    energy: str | None = Field(
        None, description="the reduced energy unit, e.g. '4.11e-21 J' (kT at 298 K)"
    )
    time: str | None = Field(
        None, description="the reduced time unit (instead of energy), e.g. '1 ms'"
    )


class ExperimentConfig(BaseModel):
    """A whole experiment file."""

    model_config = _STRICT

    name: str = Field("experiment", description="name of the experiment")
    description: str = Field("", description="free text")
    fluid: FluidConfig = Field(default_factory=FluidConfig, description="[fluid]")
    geometry: GeometryConfig = Field(description="[geometry]")
    flow: FlowConfig = Field(default_factory=FlowConfig, description="[flow]")
    run: RunConfig = Field(default_factory=RunConfig, description="[run]")
    measurement: MeasurementConfig = Field(
        default_factory=MeasurementConfig, description="[measurement]"
    )
    output: OutputConfig = Field(default_factory=OutputConfig, description="[output]")
    units: UnitsConfig | None = Field(
        None, description="[units]: physical scales; omit for reduced units only"
    )

    # -- derived geometry (no engine objects) ----------------------------------
    @property
    def h(self) -> float:
        """Kernel support [length]."""
        f = self.fluid
        return float(f.h) if f.h is not None else f.h_over_dx * self.geometry.dx

    @property
    def boundary_flow(self) -> bool:
        """The flow is imposed through the boundary-condition shell (a core
        exists): a preset, field file or nodal velocities, not Lees-Edwards."""
        f = self.flow
        imposed = (
            f.preset != "none"
            or f.field_file is not None
            or f.nodal_velocities is not None
        )
        return imposed and f.method != "lees_edwards"

    @property
    def core_lengths(self) -> np.ndarray:
        """Core edge per axis, (D,)."""
        g = self.geometry
        v = np.asarray(g.l, dtype=np.float64)
        return np.full(g.dim, v[0]) if v.size == 1 else v

    @property
    def box_lengths(self) -> np.ndarray:
        """Box edge per axis, l + 2 l_bc + 2 l_0, (D,)."""
        g = self.geometry
        return self.core_lengths + 2.0 * g.l_bc + 2.0 * g.l_0

    @property
    def mass(self) -> float:
        """Particle mass rho0 dx^D."""
        return self.fluid.rho0 * self.geometry.dx**self.geometry.dim

    def gradient_tensor(self) -> np.ndarray:
        """The imposed velocity gradient L (D x D) of physics.md section 8."""
        f, D = self.flow, self.geometry.dim
        if f.L is not None:
            return np.asarray(f.L, dtype=np.float64)
        L = np.zeros((D, D))
        if f.preset == "simple_shear":
            L[0, 1] = f.gamma_dot
        elif f.preset in ("planar_extension", "uniaxial_extension", "mixed"):
            q = 1.0 if (D == 2 or f.preset == "planar_extension") else f.q
            if f.preset == "uniaxial_extension":
                q = 0.0
            L[0, 0] = f.epsilon_dot
            L[1, 1] = -f.epsilon_dot if D == 2 else -0.5 * f.epsilon_dot * (1 + q)
            if D == 3:
                L[2, 2] = -0.5 * f.epsilon_dot * (1 - q)
            if f.preset == "mixed":
                L[0, 1] = f.gamma_dot_x
                L[1, 0] = f.gamma_dot_y
        return L

    def flow_center(self) -> np.ndarray:
        """Stagnation point x_c, (D,)."""
        if self.flow.center is not None:
            return np.asarray(self.flow.center, dtype=np.float64)
        return 0.5 * self.box_lengths

    def n_steps(self, dt: float) -> int:
        """Steps of the run (from ``run.steps`` or ``run.time / dt``)."""
        if self.run.steps is not None:
            return int(self.run.steps)
        return max(1, round(float(self.run.time) / dt))

    def max_flow_speed(self) -> float:
        """Largest |v_bar - v_c| over the imposed region (core + shell) corners
        (for a field file: the largest nodal speed)."""
        if self.flow.nodal_velocities is not None:
            v = np.asarray(self.flow.nodal_velocities, dtype=np.float64)
            grow = 1.0
            if self.flow.nodes == "core":  # extrapolated over the shell
                grow = 1.0 + 2.0 * self.geometry.l_bc / float(self.core_lengths.min())
            return float(np.sqrt((v**2).sum(axis=-1)).max()) * grow
        if self.flow.field_file is not None:
            try:
                v = load_field_file(self.flow.field_file, self.geometry.dim)
            except ConfigProblems:
                return 0.0
            return float(np.sqrt((v**2).sum(axis=-1)).max())
        L = self.gradient_tensor()
        if not np.any(L):
            return 0.0
        D = self.geometry.dim
        half = 0.5 * (self.core_lengths + 2 * self.geometry.l_bc)
        mid = 0.5 * self.box_lengths
        xc = self.flow_center()
        best = 0.0
        for corner in np.ndindex(*(2,) * D):
            x = mid + half * (2 * np.asarray(corner) - 1)
            best = max(best, float(np.linalg.norm(L @ (x - xc))))
        return best

    def resolved_dict(self) -> dict[str, Any]:
        """Plain dict of every key with its value (None dropped, for TOML)."""
        return _drop_none(self.model_dump(mode="json"))


# -- problems ------------------------------------------
@dataclass(frozen=True)
class Problem:
    """One bad key: its dotted path, the value found and what is allowed."""

    key: str
    value: Any
    allowed: str

    def __str__(self) -> str:
        if self.value is _MISSING:
            return f"{self.key}: missing; {self.allowed}"
        return f"{self.key} = {_short(self.value)}: {self.allowed}"


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()


class ConfigProblems(Exception):
    """An experiment file has problems (one line each when printed)."""

    def __init__(self, problems: list[Problem], source: str = "") -> None:
        self.problems = problems
        self.source = source
        super().__init__("\n".join(str(p) for p in problems))

    def lines(self) -> list[str]:
        """One line per problem, prefixed with the file name."""
        pre = f"{self.source}: " if self.source else ""
        return [f"{pre}{p}" for p in self.problems]


def _short(v: Any) -> str:
    s = json.dumps(v) if isinstance(v, str | int | float | bool | list) else repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _loc_to_key(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _model_at(loc: tuple) -> type[BaseModel] | None:
    import typing

    model: type[BaseModel] = ExperimentConfig
    for part in loc[:-1]:
        fld = model.model_fields.get(str(part))
        ann = getattr(fld, "annotation", None) if fld else None
        if not isinstance(ann, type):  # an optional table: ``Model | None``
            ann = next((a for a in typing.get_args(ann) if isinstance(a, type)), None)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
        else:
            return None
    return model


def problems_from_validation(err: ValidationError) -> list[Problem]:
    """Turn pydantic errors into one Problem per key path."""
    out: dict[str, Problem] = {}
    for e in err.errors(include_url=False):
        loc = tuple(e["loc"])
        # union members add their type to the location: keep the field path
        while (
            loc
            and isinstance(loc[-1], str)
            and ("[" in loc[-1] or loc[-1] in ("float", "int", "str", "list", "none"))
        ):
            loc = loc[:-1]
        key = _loc_to_key(loc)
        if key in out:
            continue
        kind = e["type"]
        if kind == "extra_forbidden":
            model = _model_at(loc)
            allowed = sorted(model.model_fields) if model else []
            out[key] = Problem(
                key, e.get("input"), "unknown key; allowed here: " + ", ".join(allowed)
            )
        elif kind == "missing":
            out[key] = Problem(key, _MISSING, "required")
        else:
            msg = e["msg"].removeprefix("Value error, ")
            out[key] = Problem(key, e.get("input"), msg)
    return list(out.values())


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
            import yaml

            data = yaml.safe_load(text.decode())
        elif p.suffix == ".json":
            data = json.loads(text.decode())
        else:
            data = tomllib.loads(text.decode())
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
    problems = check_experiment(cfg)
    if problems:
        raise ConfigProblems(problems)
    return cfg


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


# -- cross-field checks -----------------------------------------------------------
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
    """Cross-field checks of a schema-valid config (empty list: all good)."""
    out: list[Problem] = []
    g, fl, flow, run = cfg.geometry, cfg.fluid, cfg.flow, cfg.run
    D = g.dim
    h = cfg.h
    if len(g.l) not in (1, D):
        out.append(Problem("geometry.l", g.l, f"one number or {D} numbers (dim = {D})"))
        return out
    for k, lk in enumerate(g.l):
        if not (lk > 0 and math.isfinite(lk)):
            out.append(Problem(f"geometry.l[{k}]", lk, "a core length > 0"))
    if out:
        return out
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
    # the flow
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
    if fl.chains is not None:
        out.extend(check_chains(cfg))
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
    if cfg.units is not None:
        out.extend(check_units(cfg.units))
    # the run
    if (run.steps is None) == (run.time is None):
        out.append(
            Problem("run.steps", run.steps, "exactly one of run.steps and run.time")
        )
    if not out and isinstance(run.dt, float):
        lim = time_step_limits(
            h, fl.c, fl.eta, fl.rho0, fl.kT, cfg.mass, cfg.max_flow_speed()
        )
        if run.dt > lim.stability and not run.force_dt:
            out.append(
                Problem(
                    "run.dt",
                    run.dt,
                    f"dt <= {lim.stability:.3g}, the stability limit "
                    "min(0.25 h/(c+v_max), 0.04 rho0 h^2/eta) (or run.force_dt)",
                )
            )
    out = list({str(q): q for q in out}.values())  # one line per problem
    if not out:
        dt = resolve_dt(cfg)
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


def lattice_count(cfg: ExperimentConfig) -> int:
    """Number of particles of the initial lattice of the whole box."""
    from ..geometry.box import Box
    from ..geometry.lattice import lattice_positions

    box = Box(tuple(cfg.box_lengths))
    return int(lattice_positions(box, cfg.geometry.dx, cfg.geometry.lattice).shape[0])


def chain_counts(cfg: ExperimentConfig, n_particles: int) -> dict[str, Any] | None:
    """Chains, beads, solvent particles and bonds of ``[fluid.chains]``.

    A melt (``phi_p = 1``) has ``n / N`` chains; a solution
    ``round(phi_p n / N)`` (as ``vrheo.polymers.build_solution``). FENE
    parameters resolved to their defaults (``k = 25 kT/lambda_max^2``,
    ``lambda_max = 1.5 h``). None without chains.
    """
    ch = cfg.fluid.chains
    if ch is None:
        return None
    n_chains = (
        n_particles // ch.N if ch.phi_p == 1.0 else round(ch.phi_p * n_particles / ch.N)
    )
    lam = ch.lambda_max if ch.lambda_max is not None else 1.5 * cfg.h
    k = ch.k if ch.k is not None else 25.0 * cfg.fluid.kT / lam**2
    beads = n_chains * ch.N
    return {
        "N": ch.N,
        "phi_p": ch.phi_p,
        "n_chains": int(n_chains),
        "n_chain_beads": int(beads),
        "n_solvent": int(n_particles - beads),
        "n_bonds": int(n_chains * (ch.N - 1)),
        "k": float(k),
        "lambda_max": float(lam),
    }


def check_chains(cfg: ExperimentConfig) -> list[Problem]:
    """Cross-field checks of ``[fluid.chains]`` (physics.md 9)."""
    ch = cfg.fluid.chains
    g, D = cfg.geometry, cfg.geometry.dim
    out: list[Problem] = []
    pre = "fluid.chains"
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
    if g.walls:
        out.append(
            Problem(
                "geometry.walls",
                "...",
                "no walls with fluid.chains: the walls are frozen from the "
                "fluid and would pin chain beads (remove one of the two)",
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
    if out:
        return out
    n = lattice_count(cfg)
    counts = chain_counts(cfg, n)
    if ch.phi_p == 1.0 and n % ch.N:
        out.append(
            Problem(
                f"{pre}.N",
                ch.N,
                f"a divisor of the {n} particles for a melt (phi_p = 1: every "
                "particle in a chain); change N, the box or phi_p",
            )
        )
    elif counts["n_chains"] < 1:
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

    ureg = pint.UnitRegistry()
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


def resolve_dt(cfg: ExperimentConfig) -> float:
    """The time step: ``run.dt``, or the practical limit of physics.md 6."""
    if isinstance(cfg.run.dt, float):
        return cfg.run.dt
    fl = cfg.fluid
    lim = time_step_limits(
        cfg.h, fl.c, fl.eta, fl.rho0, fl.kT, cfg.mass, cfg.max_flow_speed()
    )
    return lim.recommended


def physics_warnings(cfg: ExperimentConfig) -> list[str]:
    """Legal but dubious settings, each with the reason (physics.md 3, 6, 8)."""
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
    lim = time_step_limits(h, fl.c, fl.eta, fl.rho0, fl.kT, cfg.mass, U)
    dt = resolve_dt(cfg)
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


# -- sweeps ------------------------------------------
@dataclass(frozen=True)
class SweepMember:
    """One experiment of a sweep: its name, overrides and validated config."""

    name: str
    overrides: dict[str, Any]
    replica: int
    config: ExperimentConfig


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _set_path(d: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    cur = d
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
        if not isinstance(cur, dict):
            raise KeyError(key)
    cur[parts[-1]] = value


def _member_name(overrides: dict[str, Any], replica: int) -> str:
    parts = [
        f"{k.split('.')[-1]}={v:g}"
        if isinstance(v, float)
        else f"{k.split('.')[-1]}={v}"
        for k, v in overrides.items()
    ]
    parts.append(f"r{replica}")
    return "_".join(parts).replace("/", "-")


def load_sweep(path: str | Path) -> tuple[dict[str, Any], list[SweepMember]]:
    """Load a sweep file: an experiment plus a ``[sweep]`` section.

    ``[sweep]`` holds ``mode`` ("grid": every combination, default; "zip":
    the lists element by element), ``replicas`` (independent seeds
    ``run.seed + r``) and dotted keys with lists of values, e.g.
    ``"flow.gamma_dot" = [0.5, 1, 2, 4]`` (or a nested table). Returns the
    sweep spec and the validated members; every problem of every member is
    collected into one ConfigProblems.
    """
    import itertools

    p = Path(path)
    data = read_mapping(p)
    spec = data.pop("sweep", None)
    if not isinstance(spec, dict):
        raise ConfigProblems([Problem("sweep", spec, "a [sweep] table")], str(p))
    spec = dict(spec)
    mode = spec.pop("mode", "grid")
    replicas = spec.pop("replicas", 1)
    problems: list[Problem] = []
    if mode not in ("grid", "zip"):
        problems.append(Problem("sweep.mode", mode, "'grid' or 'zip'"))
    if isinstance(replicas, bool) or not isinstance(replicas, int) or replicas < 1:
        problems.append(Problem("sweep.replicas", replicas, "an integer >= 1"))
    axes = _flatten(spec)
    for k, v in axes.items():
        if not isinstance(v, list) or not v:
            problems.append(Problem(f"sweep.{k}", v, "a non-empty list of values"))
    if (
        mode == "zip"
        and len({len(v) for v in axes.values() if isinstance(v, list)}) > 1
    ):
        problems.append(Problem("sweep", sorted(axes), "lists of equal length (zip)"))
    if problems:
        raise ConfigProblems(problems, str(p))
    keys = list(axes)
    combos = (
        list(itertools.product(*axes.values()))
        if mode == "grid"
        else list(zip(*axes.values(), strict=True))
    )
    if not keys:
        combos = [()]
    members: list[SweepMember] = []
    seen: set[str] = set()
    for combo in combos:
        overrides = dict(zip(keys, combo, strict=True))
        for r in range(replicas):
            d = copy.deepcopy(data)
            try:
                for k, v in overrides.items():
                    _set_path(d, k, v)
                seed = d.setdefault("run", {}).get("seed", 0)
                if isinstance(seed, int):
                    d["run"]["seed"] = seed + r
                cfg = validate_experiment(d, p.parent)
            except KeyError as exc:
                problems.append(Problem(f"sweep.{exc.args[0]}", "...", "a key path"))
                continue
            except ConfigProblems as exc:
                tag = ", ".join(f"{k}={v}" for k, v in overrides.items())
                for prob in exc.problems:
                    problems.append(
                        Problem(prob.key, prob.value, f"{prob.allowed} (member {tag})")
                    )
                continue
            name = _member_name(overrides, r)
            if name in seen:
                name = f"{name}_{len(members)}"
            seen.add(name)
            members.append(SweepMember(name, overrides, r, cfg))
    if problems:
        # one line per distinct problem
        uniq = list({str(q): q for q in problems}.values())
        raise ConfigProblems(uniq, str(p))
    return {"mode": mode, "replicas": replicas, "axes": axes}, members


# -- writing ------------------------------------------
def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d


def dumps_toml(cfg: ExperimentConfig) -> str:
    """The resolved config as TOML text (tomli-w), or JSON if it is absent."""
    data = cfg.resolved_dict()
    try:
        import tomli_w
    except ImportError:  # pragma: no cover - tomli-w is a dependency
        return json.dumps(data, indent=2)
    return tomli_w.dumps(data)
