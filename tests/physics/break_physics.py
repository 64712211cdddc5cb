"""A pytest plugin that breaks the physics on purpose, to show the checks can fail.

Not loaded by default. Run, for example::

    VRHEO_BREAK=eta python -m pytest -p tests.physics.break_physics \
        -m "validation and not slow" tests/physics

``VRHEO_BREAK`` selects the fault, applied to the SDPD pair force of every
simulation (``Simulation.pair_params``, the one record the force pass and the
stress sampler read):

* ``eta``: the dissipative coefficients a, b and the noise amplitudes are
  those of a fluid with eta 10 % above the input (a consistent fluid, only the
  wrong viscosity: fluctuation-dissipation still holds);
* ``noise``: the random-force amplitudes miss their factor sqrt(2) (the noise
  variance is half of 2 kT (a + b) / dt), so the fluid runs at about kT/2;
* ``flow``: the boundary condition imposes a linear field 10 % weaker than
  its target (``VelocityImposition``), and Lees-Edwards shears at 0.9 of its
  nominal rate, while samplers and tests expect the nominal flow;
* ``bonds``: each chain keeps only its first bond (chain topology lost
  beyond a dimer: an N = 4 "chain" is a dimer and two free beads).

The results of these runs are recorded in docs/validation.md ("Broken on
purpose").
"""

from __future__ import annotations

import math
import os

import pytest

FAULT = os.environ.get("VRHEO_BREAK", "")


def _break_pair_params() -> None:
    from vrheo.simulation.simulation import Simulation

    original = Simulation.pair_params

    def pair_params(self):  # type: ignore[no-untyped-def]
        pp = original(self)
        if FAULT == "eta":
            s = 1.1
            return pp._replace(
                a=pp.a * s,
                b=pp.b * s,
                c_par=pp.c_par * s,
                sig_par=pp.sig_par * math.sqrt(s),
                sig_perp=pp.sig_perp * math.sqrt(s),
            )
        if FAULT == "noise":
            r = 1.0 / math.sqrt(2.0)
            return pp._replace(sig_par=pp.sig_par * r, sig_perp=pp.sig_perp * r)
        return pp

    Simulation.pair_params = pair_params  # type: ignore[method-assign]


def _break_flows() -> None:
    from vrheo.flow import imposition
    from vrheo.flow.fields import LinearFlow
    from vrheo.simulation import lees_edwards

    vi_init = imposition.VelocityImposition.__init__

    def weak_imposition(self, field, domain, *args, **kwargs):  # type: ignore[no-untyped-def]
        if isinstance(field, LinearFlow):
            field = LinearFlow(
                0.9 * field.gradient, x_c=field.x_c, v_c=field.v_c, dim=field.dim
            )
        vi_init(self, field, domain, *args, **kwargs)

    imposition.VelocityImposition.__init__ = weak_imposition  # type: ignore[method-assign]
    le_init = lees_edwards.LeesEdwardsSimulation.__init__

    def weak_shear(self, state, fluid, gamma_dot, *args, **kwargs):  # type: ignore[no-untyped-def]
        le_init(self, state, fluid, 0.9 * gamma_dot, *args, **kwargs)

    lees_edwards.LeesEdwardsSimulation.__init__ = weak_shear  # type: ignore[method-assign]


def _break_bonds() -> None:
    import numpy as np

    from vrheo import polymers

    init = polymers.FENEBonds.__init__

    def first_bond_only(self, bonds_tags, k, lambda_max, chain_of_bond=None,
                        chain_tags=None):  # type: ignore[no-untyped-def]  # fmt: skip
        bonds = np.asarray(bonds_tags)
        if chain_of_bond is not None and len(bonds):
            cob = np.asarray(chain_of_bond)
            keep = np.r_[True, cob[1:] != cob[:-1]]
            bonds, chain_of_bond = bonds[keep], cob[keep]
        init(self, bonds, k, lambda_max, chain_of_bond, chain_tags)

    polymers.FENEBonds.__init__ = first_bond_only  # type: ignore[method-assign]


def pytest_configure(config: pytest.Config) -> None:
    if FAULT in ("eta", "noise"):
        _break_pair_params()
    elif FAULT == "flow":
        _break_flows()
    elif FAULT == "bonds":
        _break_bonds()
    elif FAULT:
        raise pytest.UsageError(
            f"VRHEO_BREAK = {FAULT!r}: use 'eta', 'noise', 'flow', 'bonds'"
        )
