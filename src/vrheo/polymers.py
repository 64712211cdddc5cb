"""FENE chains in an SDPD fluid: the bond force operation and system builders.

docs/theory.md section 9. Chains of ``N`` SDPD particles are linked by
FENE bonds (``U = -1/2 k lambda^2 ln[1 - (r/lambda)^2]``); bonded pairs keep
their SDPD pair forces (nothing is excluded). Defaults ``k = 25 kT/lambda^2``,
``lambda_max = 1.5 h``.

``FENEBonds`` is a force operation of the engine (``add_forces(sim)`` is called
right after the SDPD pair forces of every force evaluation) and provides the
per-bond forces for the Irving-Kirkwood stress
(``StressSampler(bonded=bonds.pair_forces)``).

``build_melt`` / ``build_solution`` return ``(State, FENEBonds)`` with chain
particles of ``typeid`` 1 and solvent of ``typeid`` 0, placed by
``vrheo.geometry.chains.place_chains`` (nearest-neighbour self-avoiding walks,
never over-stretched).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigError, SimulationUnstable
from .geometry.box import Box
from .geometry.chains import chain_bonds, place_chains
from .geometry.lattice import lattice_positions, maxwell_boltzmann
from .physics.bonds import BONDS_OK, add_fene_forces, fene_pair_forces
from .state import State

#: typeid of solvent and chain particles
TYPE_SOLVENT = 0
TYPE_CHAIN = 1


def default_fene_parameters(h: float, kT: float) -> tuple[float, float]:
    """``(k, lambda_max) = (25 kT/lambda^2, 1.5 h)`` (docs/theory.md section 9)."""
    lam = 1.5 * h
    return 25.0 * kT / lam**2, lam


def fene_parameters(
    h: float, kT: float, k: float | None = None, lambda_max: float | None = None
) -> tuple[float, float]:
    """``(k, lambda_max)`` with the defaults filled in: ``lambda_max = 1.5 h``,
    ``k = 25 kT / lambda_max^2`` (of the given or default ``lambda_max``)."""
    _, lam0 = default_fene_parameters(h, kT)
    lam = lam0 if lambda_max is None else float(lambda_max)
    kk = 25.0 * kT / lam**2 if k is None else float(k)
    return kk, lam


def chain_count(n_particles: int, N: int, phi_p: float) -> int:
    """Chains of ``N`` beads: a melt (``phi_p = 1``) has ``n // N``, a solution
    ``round(phi_p n / N)`` (the one place both the checks and the build use)."""
    return int(n_particles // N if phi_p == 1.0 else round(phi_p * n_particles / N))


class FENEBonds:
    """FENE bonds over a bond table in tag space (a ``ForceOperation``).

    Args:
        bonds_tags: (M,2) int64 bonded particle tags.
        k: spring constant [energy/length^2], > 0.
        lambda_max: maximum bond length [length], > 0.
        chain_of_bond: (M,) chain id of each bond (for error messages and
            statistics); default: all 0.
        chain_tags: optional (n_chains, N) tags of each chain in order (for
            ``vrheo.measure.chains``).

    Attributes:
        energy: total bond energy of the last force evaluation [energy].
    """

    def __init__(
        self,
        bonds_tags: np.ndarray,
        k: float,
        lambda_max: float,
        chain_of_bond: np.ndarray | None = None,
        chain_tags: np.ndarray | None = None,
    ) -> None:
        bonds = np.ascontiguousarray(np.asarray(bonds_tags, dtype=np.int64))
        if bonds.ndim != 2 or bonds.shape[1] != 2:
            raise ConfigError("bonds_tags", bonds.shape, "an (M, 2) array of tags")
        if bonds.size and np.any(bonds[:, 0] == bonds[:, 1]):
            raise ConfigError("bonds_tags", "self bond", "two different tags per bond")
        if not (math.isfinite(k) and k > 0):
            raise ConfigError("k", k, "a spring constant > 0")
        if not (math.isfinite(lambda_max) and lambda_max > 0):
            raise ConfigError("lambda_max", lambda_max, "a maximum bond length > 0")
        self.bonds = bonds
        self.k = float(k)
        self.lambda_max = float(lambda_max)
        self.lam2 = self.lambda_max**2
        if chain_of_bond is None:
            chain_of_bond = np.zeros(bonds.shape[0], dtype=np.int64)
        self.chain_of_bond = np.asarray(chain_of_bond, dtype=np.int64)
        if self.chain_of_bond.shape != (bonds.shape[0],):
            raise ConfigError(
                "chain_of_bond", self.chain_of_bond.shape, f"({bonds.shape[0]},)"
            )
        self.chain_tags = (
            None if chain_tags is None else np.asarray(chain_tags, dtype=np.int64)
        )
        self.energy = 0.0

    @property
    def n_bonds(self) -> int:
        """Number of bonds."""
        return self.bonds.shape[0]

    def attach(self, sim) -> None:
        """Check that every bonded tag exists in the simulation."""
        if self.bonds.size and (
            self.bonds.min() < 0 or self.bonds.max() >= sim.state.index_of_tag.shape[0]
        ):
            raise ConfigError(
                "bonds_tags",
                int(self.bonds.max()),
                f"tags in [0, {sim.state.index_of_tag.shape[0]})",
            )

    def _raise(self, sim, b: int) -> None:
        st = sim.state
        ta, tb = self.bonds[b]
        i, j = st.index_of_tag[ta], st.index_of_tag[tb]
        dr = st.box.minimum_image(st.pos[i] - st.pos[j])
        r = float(np.linalg.norm(dr[: st.dim]))
        raise SimulationUnstable(
            f"step {st.step}: FENE bond {b} (tags {ta}-{tb}) of chain "
            f"{int(self.chain_of_bond[b])} reached r = {r:.4g} >= lambda_max = "
            f"{self.lambda_max:g}; remedy: a smaller dt (now {sim.dt:g}), a larger "
            "lambda_max, or a smaller flow rate"
        )

    def add_forces(self, sim) -> None:
        """Add the FENE forces to ``sim.state.force`` (raises if over-stretched)."""
        st = sim.state
        status, energy = add_fene_forces(
            st.pos,
            st.index_of_tag,
            self.bonds,
            self.k,
            self.lam2,
            sim.L,
            st.dim,
            sim.le_offset,
            st.force,
        )
        if status != BONDS_OK:
            self._raise(sim, int(status))
        self.energy = float(energy)

    def pair_forces(self, sim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(i_rows, j_rows, f_ij)`` of every bond for the IK stress.

        The ``bonded`` hook of ``vrheo.measure.stress`` (``StressSampler``,
        ``ik_stress``, ``global_virial_stress``): ``f_ij`` (M,3) is the force
        on row ``i_rows`` due to row ``j_rows`` [force].
        """
        st = sim.state
        m = self.n_bonds
        i_rows = np.empty(m, dtype=np.int64)
        j_rows = np.empty(m, dtype=np.int64)
        f_ij = np.zeros((m, 3))
        status = fene_pair_forces(
            st.pos,
            st.index_of_tag,
            self.bonds,
            self.k,
            self.lam2,
            sim.L,
            st.dim,
            sim.le_offset,
            i_rows,
            j_rows,
            f_ij,
        )
        if status != BONDS_OK:
            self._raise(sim, int(status))
        return i_rows, j_rows, f_ij


def place_on_state(
    st: State,
    dx: float,
    N_chain: int,
    n_chains: int,
    seed: int,
    h: float = 0.8,
    kT: float = 1.0,
    k: float | None = None,
    lambda_max: float | None = None,
) -> FENEBonds:
    """Turn ``n_chains`` chains of a lattice ``State`` into FENE chains.

    The state must still hold its initial lattice (tags = rows, as built by
    ``State`` or ``FlowDomain.build``). The chains are placed by
    ``place_chains`` (nearest-neighbour self-avoiding walks from ``seed``),
    their beads get ``typeid`` ``TYPE_CHAIN`` (in place) and the returned
    ``FENEBonds`` links consecutive beads (defaults ``k = 25 kT/lambda^2``,
    ``lambda_max = 1.5 h``; ``lambda_max`` must exceed ``1.01 dx``).
    """
    kk, lam = fene_parameters(h, kT, k, lambda_max)
    if lam <= 1.01 * dx:
        raise ConfigError("lambda_max", lam, f"a maximum bond length > dx = {dx:g}")
    chains = place_chains(st.pos, st.box, N_chain, n_chains, seed)
    st.typeid[chains.ravel()] = TYPE_CHAIN
    tags = st.tag[chains]
    bonds, chain_of_bond = chain_bonds(tags)
    return FENEBonds(bonds, kk, lam, chain_of_bond, chain_tags=tags)


def _build(
    box: Box,
    dx: float,
    N_chain: int,
    n_chains: int | None,
    phi_p: float,
    seed: int,
    h: float,
    kT: float,
    rho0: float,
    k: float | None,
    lambda_max: float | None,
    lattice: str | None,
) -> tuple[State, FENEBonds]:
    pos = lattice_positions(box, dx, lattice)
    n = pos.shape[0]
    if n_chains is None:
        n_chains = round(phi_p * n / N_chain)
    m = rho0 * box.volume / n
    vel = maxwell_boltzmann(n, box.dim, kT, m, seed)
    typeid = np.full(n, TYPE_SOLVENT, dtype=np.int32)
    st = State(box, pos, vel, mass=m, typeid=typeid)
    # State tags are the initial rows
    bonds = place_on_state(st, dx, N_chain, n_chains, seed, h, kT, k, lambda_max)
    return st, bonds


def build_melt(
    box: Box,
    dx: float,
    N_chain: int,
    seed: int,
    h: float = 0.8,
    kT: float = 1.0,
    rho0: float = 1.0,
    k: float | None = None,
    lambda_max: float | None = None,
    lattice: str | None = None,
) -> tuple[State, FENEBonds]:
    """A melt: every lattice particle in a chain of ``N_chain`` beads.

    Args:
        box: periodic box. dx: lattice spacing [length] (``m = rho0 dx^D``).
        N_chain: beads per chain; must divide the number of lattice sites.
        seed: seed of the chain placement and of the Maxwell-Boltzmann
            velocities.
        h: kernel support (for the default ``lambda_max = 1.5 h``).
        kT, rho0: thermal energy and density of the fluid.
        k, lambda_max: FENE parameters (defaults ``25 kT/lambda^2``, ``1.5 h``).
        lattice: lattice kind (``lattice_positions``).

    Returns:
        ``(State, FENEBonds)``; chain beads have typeid 1.
    """
    n = lattice_positions(box, dx, lattice).shape[0]
    if n % N_chain:
        raise ConfigError(
            "N_chain",
            N_chain,
            f"a divisor of the {n} lattice sites (a melt has every particle in a "
            "chain); change N_chain or the box",
        )
    return _build(
        box, dx, N_chain, n // N_chain, 1.0, seed, h, kT, rho0, k, lambda_max, lattice
    )


def build_solution(
    box: Box,
    dx: float,
    N_chain: int,
    phi_p: float,
    seed: int,
    h: float = 0.8,
    kT: float = 1.0,
    rho0: float = 1.0,
    k: float | None = None,
    lambda_max: float | None = None,
    lattice: str | None = None,
) -> tuple[State, FENEBonds]:
    """A solution: a fraction ``phi_p`` of the particles in chains, rest solvent.

    The number of chains is ``round(phi_p n / N_chain)``; arguments as for
    ``build_melt``. Solvent particles have typeid 0, chain beads typeid 1.
    """
    if not (0.0 <= phi_p <= 1.0):
        raise ConfigError("phi_p", phi_p, "a polymer fraction in [0, 1]")
    return _build(
        box, dx, N_chain, None, phi_p, seed, h, kT, rho0, k, lambda_max, lattice
    )
