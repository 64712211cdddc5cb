"""The experiment-file schema: pydantic v2 models of every section and key.

Every key is documented by its ``Field(description=...)``; unknown keys are
refused (``extra="forbid"``) and types are strict (``"3"`` is not a number).
The cross-field checks are in :mod:`vrheo.io.config`, the numbers a config
implies (particle counts, time step, Re, Ma, Pe) in :mod:`vrheo.io.derived`.

Geometry (docs/theory.md section 8): per axis the box is
``L_tot = l + 2 l_bc + 2 l_0``; the core ``[l_0 + l_bc, l_0 + l_bc + l]``.
The kernel support is ``h = h_over_dx * dx`` unless ``fluid.h`` is given.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    field_validator,
    model_validator,
)

from ..flow.domain import box_lengths
from ..flow.fields import max_linear_speed, max_nodal_speed, preset_gradient
from .body_force import BodyForceConfig, body_force_speed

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
    """FENE chains in the fluid (``[fluid.chains]``; docs/theory.md section 9,
    vrheo.polymers).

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
    """SDPD fluid parameters (``vrheo.SDPDFluid``, docs/theory.md sections 3-5)."""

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
    """A wall of frozen particles (docs/theory.md section 8; vrheo.flow.walls).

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
    """Domain: core l, boundary-condition shell l_bc, buffer l_0
    (docs/theory.md section 8)."""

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

    Target field (docs/theory.md section 8): ``v_bar(x) = v_c + L (x - x_c)``;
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
        "interpolation (docs/theory.md section 8); corners in the order "
        "(x_1,y_1), (x_1,y_2), "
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
    chain_imposition: Literal["centre_of_mass", "beads"] = Field(
        "centre_of_mass",
        description="how the shell resets chains: centre_of_mass (a chain whose "
        "centre is in the shell gets the target velocity at its centre, its "
        "beads' motion about the centre kept) or beads (every bead reset like "
        "a single particle, which deforms the chains affinely)",
    )

    @model_validator(mode="after")
    def _L_means_mixed(self) -> FlowConfig:
        # an explicit gradient tensor is a member of the mixed family
        if self.L is not None and self.preset == "none":
            self.preset = "mixed"
        return self


#: largest |a| the creep controller may reach (rate up to 4x the first guess)
CREEP_BOUND = 4.0
PROTOCOLS = ("steady", "startup", "cessation", "step", "oscillatory", "creep")


class ProtocolConfig(BaseModel):
    """Time dependence of the imposed flow (docs/theory.md section 12).

    The target of ``[flow]`` is multiplied by an amplitude ``a(t)``: the flow
    table's rates are the rates at full amplitude (``a = 1``).
    """

    model_config = _STRICT

    kind: Literal["steady", "startup", "cessation", "step", "oscillatory", "creep"] = (
        Field(
            "steady",
            description="steady (a = 1); startup (from rest, a = 1 for t > 0); "
            "cessation (steady, a = 0 after t_stop); step (a strain pulse); "
            "oscillatory (a = s cos(omega t)); creep (a set by a controller that "
            "holds the shear stress at protocol.stress)",
        )
    )
    drive: Literal["boundary", "homogeneous"] = Field(
        "boundary",
        description="boundary: the target reaches the core by momentum "
        "diffusion from the shell (or the Lees-Edwards images); homogeneous: "
        "every step also adds the change of the target to every particle of "
        "the core and shell (the whole box for Lees-Edwards)",
    )
    t_start: float | None = Field(
        None,
        ge=0,
        description="startup, step: rest before the flow starts [time] (e.g. "
        "for chains to relax); default 0",
    )
    t_stop: float | None = Field(
        None, gt=0, description="cessation: time the flow stops [time]; default "
        "half the run",
    )  # fmt: skip
    strain: float | None = Field(
        None, description="step: the strain of the pulse (main-rate units x time)"
    )
    pulse: float | None = Field(
        None, gt=0, description="step: duration of the pulse [time] (required)"
    )
    omega: float | None = Field(
        None, gt=0, description="oscillatory: angular frequency [1/time]"
    )
    strain_amplitude: float | None = Field(
        None,
        gt=0,
        description="oscillatory: strain amplitude gamma_0 (rescales the flow's "
        "rate to gamma_0 omega); default the flow's rate / omega",
    )
    cycles: float | None = Field(
        None,
        gt=0,
        description="oscillatory: run length in cycles (instead of run.steps "
        "or run.time)",
    )
    skip_cycles: int = Field(
        1, ge=0, description="oscillatory: whole cycles left out as the transient"
    )
    stress: float | None = Field(
        None,
        description="creep: target shear stress sigma_xy [stress]; the flow's "
        "gamma_dot is the first guess of the rate",
    )
    response_time: float | None = Field(
        None,
        gt=0,
        description="creep: controller time tau_c [time] (filter tau_c/4; "
        "settles in ~3 tau_c); default l^2/(pi^2 nu), l the core edge "
        "(box edge y for Lees-Edwards); keep it above the fluid's relaxation "
        "time",
    )
    curve_points: int = Field(
        40, ge=2, description="time bins of the transient curves (eta+, G(t), J(t))"
    )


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
    initial_state: str | None = Field(
        None,
        description="start from this GSD frame (HOOMD's, or a vrheo run's "
        "trajectory.gsd) instead of a lattice: its positions and velocities "
        "(thermal ones when it has none); its box must be the config's; not "
        "with [fluid.chains]",
    )
    initial_frame: int = Field(
        -1, description="frame of initial_state (negative: from the end; -1 the last)"
    )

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
    green_kubo: bool = Field(
        False,
        description="feed the whole-box stress of every production step to "
        "multiple-tau correlators: G(t), eta_0 and G*(omega) by Green-Kubo "
        "(docs/theory.md section 12; meant for an equilibrium run, preset none)",
    )
    green_kubo_max_lag: float | None = Field(
        None,
        gt=0,
        description="longest lag of the Green-Kubo correlators [time], the "
        "upper limit of the eta_0 integral; default one kernel diffusion time "
        "h^2 rho0/eta (set a few relaxation times of the fluid: the error "
        "grows with it)",
    )
    green_kubo_blocks: int = Field(
        8, ge=2, description="blocks of the Green-Kubo error bars (one correlator each)"
    )
    random_stress: bool = Field(
        False,
        description="include the random-force virial in the reported stress "
        "(zero mean, variance ~ 1/dt: omitted by default as an unbiased "
        "variance reduction, docs/theory.md section 7; the profiles keep every part)",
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
    protocol: ProtocolConfig = Field(
        default_factory=ProtocolConfig, description="[protocol]"
    )
    run: RunConfig = Field(default_factory=RunConfig, description="[run]")
    measurement: MeasurementConfig = Field(
        default_factory=MeasurementConfig, description="[measurement]"
    )
    output: OutputConfig = Field(default_factory=OutputConfig, description="[output]")
    units: UnitsConfig | None = Field(
        None, description="[units]: physical scales; omit for reduced units only"
    )
    body_force: BodyForceConfig | None = Field(
        None, description="[body_force]: a channel flow driven by a body force"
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
        return box_lengths(self.core_lengths, g.l_bc, g.l_0)

    @property
    def mass(self) -> float:
        """Particle mass rho0 dx^D."""
        return self.fluid.rho0 * self.geometry.dx**self.geometry.dim

    def gradient_tensor(self) -> np.ndarray:
        """The imposed velocity gradient L (D x D), docs/theory.md section 8
        (``vrheo.flow.fields.preset_gradient``)."""
        f = self.flow
        return preset_gradient(
            f.preset, self.geometry.dim, f.gamma_dot, f.epsilon_dot, f.q,
            f.gamma_dot_x, f.gamma_dot_y, f.L,
        )  # fmt: skip

    def flow_center(self) -> np.ndarray:
        """Stagnation point x_c, (D,)."""
        if self.flow.center is not None:
            return np.asarray(self.flow.center, dtype=np.float64)
        return 0.5 * self.box_lengths

    def n_steps(self, dt: float) -> int:
        """Steps of the run (from ``run.steps``, ``run.time / dt`` or the
        oscillatory protocol's ``cycles``)."""
        if self.run.steps is not None:
            return int(self.run.steps)
        p = self.protocol
        if self.run.time is None and p.cycles is not None and p.omega is not None:
            return max(1, round(p.cycles * 2.0 * math.pi / p.omega / dt))
        assert self.run.time is not None  # the checks require steps or time
        return max(1, round(float(self.run.time) / dt))

    def main_rate(self) -> float | None:
        """The flow table's main rate ``r_0`` (strain per time at ``a = 1``):
        ``gamma_dot`` of simple shear, ``epsilon_dot`` of the extensions;
        None for mixed flows and user fields."""
        f = self.flow
        if f.field_file is not None or f.nodal_velocities is not None:
            return None
        if f.preset == "simple_shear":
            return float(f.gamma_dot)
        if f.preset in EXTENSIONAL_PRESETS:
            return float(f.epsilon_dot)
        return None

    def amplitude_scale(self) -> float:
        """The protocol's amplitude at its peak relative to the flow table:
        ``gamma_0/(r_0 tau_p)`` (step), ``gamma_0 omega / r_0`` (oscillatory
        with ``strain_amplitude``), ``CREEP_BOUND`` (creep), else 1."""
        p, r0 = self.protocol, self.main_rate()
        if p.kind == "step" and p.strain is not None and p.pulse and r0:
            return p.strain / (r0 * p.pulse)
        if p.kind == "oscillatory" and p.strain_amplitude and p.omega and r0:
            return p.strain_amplitude * p.omega / abs(r0)
        if p.kind == "creep":
            return CREEP_BOUND
        return 1.0

    def max_flow_speed(self) -> float:
        """Largest |v_bar - v_c| over the imposed region (core + shell) corners
        (for a field file: the largest nodal speed), at the protocol's peak
        amplitude."""
        return self._steady_flow_speed() * abs(self.amplitude_scale())

    def _steady_flow_speed(self) -> float:
        f, g = self.flow, self.geometry
        if self.body_force is not None:
            return body_force_speed(self)
        if f.nodal_velocities is not None:
            grow = 1.0
            if f.nodes == "core":  # extrapolated over the shell
                grow = 1.0 + 2.0 * g.l_bc / float(self.core_lengths.min())
            return max_nodal_speed(np.asarray(f.nodal_velocities), grow)
        if f.field_file is not None:
            from .config import ConfigProblems, load_field_file

            try:
                return max_nodal_speed(load_field_file(f.field_file, g.dim))
            except ConfigProblems:
                return 0.0
        inner = self.core_lengths + 2 * g.l_bc
        return max_linear_speed(
            self.gradient_tensor(), self.box_lengths, inner, self.flow_center()
        )

    def resolved_dict(self) -> dict[str, Any]:
        """Plain dict of every key with its value (None dropped, for TOML)."""
        return drop_none(self.model_dump(mode="json"))


def drop_none(d: Any) -> Any:
    """``d`` without None values, recursively (TOML has no null)."""
    if isinstance(d, dict):
        return {k: drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [drop_none(v) for v in d]
    return d
