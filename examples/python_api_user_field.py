"""A user-defined velocity field imposed through the engine's own objects.

Below the experiment layer: a box split into core, shell and buffer
(`FlowDomain`), the SDPD fluid, a target field given as a Python function
(a cellular flow, divergence-free: v = U (sin kx cos ky, -cos kx sin ky) about
the box centre, with one cell across the shell's outer box), its imposition
in the shell every N_u = 10 steps (`VelocityImposition`), and an
Irving-Kirkwood stress sampler over the core that subtracts the field from
the kinetic part (`StressSampler`). The core's stress components, with their
standard errors, are printed as a pandas table.

    python examples/python_api_user_field.py               # 4000 steps
    python examples/python_api_user_field.py --steps 300   # a smoke run
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings

import numpy as np
import pandas as pd

import vrheo as vr
from vrheo.flow.fields import CallableField
from vrheo.measure.statistics import mean_with_error


def cellular_flow(domain: vr.FlowDomain, U: float) -> CallableField:
    """``U (sin kx cos ky, -cos kx sin ky)`` about the box centre, one cell
    (half a wavelength) across the shell's outer box."""
    centre = 0.5 * np.asarray(domain.box.lengths)
    k = math.pi / float(domain.bc_hi[0] - domain.bc_lo[0])

    def v(x: np.ndarray) -> np.ndarray:
        X, Y = (x[:, 0] - centre[0]) * k, (x[:, 1] - centre[1]) * k
        return np.stack([U * np.sin(X) * np.cos(Y), -U * np.cos(X) * np.sin(Y)], 1)

    return CallableField(v, dim=2)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=4000)
    args = ap.parse_args(argv)
    domain = vr.FlowDomain(l=4.8, l_bc=1.6, l_0=1.6, dx=0.2, dim=2)
    fluid = vr.SDPDFluid(dim=2, h=0.8, rho0=1.0, eta=3.0, c=80.0, kT=1.0)
    field = cellular_flow(domain, U=2.0)
    state = domain.build(fluid, seed=1, field=field, flow_init="inner")
    sim = vr.Simulation(state, fluid, dt=None, seed=1, v_flow=2.0)  # automatic dt
    sim.add(vr.VelocityImposition(field, domain, period=10))
    start = min(1000, args.steps // 4)
    stress = vr.StressSampler(
        (domain.core_lo, domain.core_hi), period=10, streaming=field, start=start,
        random_virial=False,
    )  # fmt: skip
    sim.add(stress)
    sim.run(args.steps)
    series = stress.total_series(include_random=False)  # (samples, 3, 3)
    rows = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # short smoke runs
        for a, b in ((0, 0), (1, 1), (0, 1)):
            m = mean_with_error(series[:, a, b])
            rows[f"sigma_{'xy'[a]}{'xy'[b]}"] = {
                "value": m.mean, "error": m.sem, "n_eff": m.n_eff,
            }  # fmt: skip
    print(f"{state.n} particles, dt = {sim.dt:.3g}, {stress.n_samples} samples")
    print(pd.DataFrame.from_dict(rows, orient="index").to_string())
    return 0


if __name__ == "__main__":
    sys.exit(main())
