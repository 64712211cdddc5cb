"""Simple shear through the boundary condition, built in Python (no file).

The same experiment as examples/simple_shear.toml, from the schema's section
objects: the fluid, the geometry (core, shell, buffer), the flow, the run and
the measurement. It runs in this process and prints the results as a pandas
table (value, standard error, unit, effective samples). The same objects
also go to a run folder (`start_run`) with its checkpoints, results.json and
report.

    python examples/python_api_shear.py                # 12000 steps
    python examples/python_api_shear.py --steps 300    # a smoke run
"""

from __future__ import annotations

import argparse
import sys

from vrheo.experiment import Experiment
from vrheo.io.schema import (
    FlowConfig,
    FluidConfig,
    GeometryConfig,
    MeasurementConfig,
    RunConfig,
)


def build(steps: int) -> Experiment:
    """The paper fluid in simple shear at gamma_dot = 1 (3136 particles)."""
    return Experiment.from_parts(
        name="python_api_shear",
        fluid=FluidConfig(rho0=1.0, c=80.0, eta=3.0, kT=1.0, h_over_dx=4.0),
        geometry=GeometryConfig(dim=2, l=[4.8], l_bc=1.6, l_0=1.6, dx=0.2),
        flow=FlowConfig(preset="simple_shear", gamma_dot=1.0, N_u=10),
        run=RunConfig(steps=steps, seed=1),
        measurement=MeasurementConfig(
            equilibration=min(2000, steps // 4), sample_every=10, bins=6
        ),
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=12000)
    args = ap.parse_args(argv)
    exp = build(args.steps)
    exp.run_to()
    table = exp.results_table()  # a pandas DataFrame, one row per quantity
    rows = [r for r in ("eta_s", "eta_s_over_eta", "N1", "kT") if r in table.index]
    print(table.loc[rows, ["value", "error", "unit", "n_eff"]].to_string())
    return 0


if __name__ == "__main__":
    sys.exit(main())
