"""Paper Fig. 11: FENE melts (N = 2 and 4) in simple shear through the
boundary condition, each point beside the same melt's Lees-Edwards value.

Three runs per melt and rate: the boundary condition with the centre-of-mass
chain reset (``flow.chain_imposition = "centre_of_mass"``, the default), the
boundary condition with the bead-by-bead reset (``"beads"``, the bias the
chain-aware reset removes), and Lees-Edwards in a 4 x 4 box (12 x 12 at
gamma_dot = 10; the reference).
Quantities: the shear viscosity eta = sigma_xy/gamma_dot, the chains' part
(the bond virial's sigma_xy/gamma_dot), N1, <theta> and <R^2> of the chains
whose centre is in the core (the whole box for Lees-Edwards). Agreement is
within 5 % or 2 combined standard errors.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .core import (
    Item,
    ItemResult,
    Row,
    against_reference,
    base_config,
    run_points,
    value,
    with_keys,
)

BC, LE = "melt_shear_bc.toml", "melt_shear_lees_edwards.toml"
CHAINS = (2, 4)
RATES = (0.3, 1.0, 3.0, 10.0)
#: run lengths [steps] where the default (24 000) leaves the stress unresolved
STEPS = {0.3: 60000}
#: both methods at rates where the paper's c = 80 takes the cell's shell to
#: Ma 0.5 (U = gamma_dot (l/2 + l_bc)): c = 160 (Ma 0.25), its dt, a longer
#: run. A smaller core (3h) at c = 80 was not a converged rheometer
#: (docs/paper.md, "Fig. 11")
FAST_FLUID = {
    10.0: {
        "fluid.c": 160.0,
        "run.dt": 4e-4,
        "run.steps": 30000,
        "measurement.equilibration": 5000,
    }
}
#: the Lees-Edwards box where the 4 x 4 one holds the stretched chains too
#: tightly: at gamma_dot = 10 the N = 4 melt reads 3.6 % (eta) to 6.2 % (its
#: chains' part) low in 4 x 4 against 12 x 12, and 8 x 8 is within 1.3 %
LE_BOX = {10.0: {"geometry.l": 12.0}}
METHODS = ("com", "beads", "le")
LABEL = {
    "com": "BC, centre-of-mass reset",
    "beads": "BC, bead reset",
    "le": "Lees-Edwards",
}
#: (results key, row label, paper's statement)
QUANTITIES = (
    ("eta_s", "eta", "eta/eta_0 flat, then shear thinning past Wi ~ 1"),
    ("eta_bonded", "chains' part of eta", "grows with N"),
    ("N1", "N1", "positive, growing as gamma_dot^2 then slower"),
    ("chain_theta_deg", "<theta> [deg]", "falls from 45 deg as chains align"),
    ("chain_R2", "<R^2>", "grows as chains stretch"),
)


def _point(n: int, rate: float, method: str, quick: bool) -> dict[str, Any]:
    keys: dict[str, Any] = {"fluid.chains.N": n, "flow.gamma_dot": rate}
    keys["run.steps"] = STEPS.get(rate, 24000)
    keys |= FAST_FLUID.get(rate, {})
    if method == "beads":
        keys["flow.chain_imposition"] = "beads"
    if method == "le":
        keys |= LE_BOX.get(rate, {})
    if quick:
        keys |= {"run.steps": 200, "measurement.equilibration": 50}
        if method != "le":
            keys["geometry.l"] = 3.2
    return with_keys(base_config(LE if method == "le" else BC), keys)


def _cases(quick: bool) -> tuple[tuple[int, ...], tuple[float, ...]]:
    return ((4,), (1.0, 3.0)) if quick else (CHAINS, RATES)


def run_fig11(quick: bool, out: Path, workers: int) -> ItemResult:
    """Every melt, rate and method; the table and the flow-curve panels."""
    chains, rates = _cases(quick)
    points = {
        f"N{n}_g{g:g}_{m}": _point(n, g, m, quick)
        for n in chains
        for g in rates
        for m in METHODS
    }
    res = run_points(points, out, workers)
    rows: list[Row] = []
    table: dict[str, Any] = {}
    for n in chains:
        for g in rates:
            r = {m: res[f"N{n}_g{g:g}_{m}"] for m in METHODS}
            for key, label, paper in QUANTITIES:
                v = {m: value(r[m], key) if key in r[m] else (math.nan, None)
                     for m in METHODS}  # fmt: skip
                table[f"N{n}_g{g:g}_{key}"] = v
                le, beads = v["le"], v["beads"]
                com = against_reference(v["com"], le)
                note = (
                    f"LE {le[0]:.4g} +- {le[1] or 0:.2g}: {com}; "
                    f"bead reset {beads[0]:.4g} +- {beads[1] or 0:.2g}: "
                    f"{against_reference(beads, le)}"
                )
                failed = [m for m in METHODS if "failed" in r[m]]
                if failed:
                    note += "; failed: " + ", ".join(
                        f"{m} ({r[m]['failed'].split(';')[0]})" for m in failed
                    )
                rows.append(
                    Row(f"N = {n}, gamma_dot = {g:g}: {label}", paper, *v["com"], note)
                )
    panels = [
        {
            "title": f"{label} (paper Fig. 11)",
            "xlabel": "gamma_dot",
            "ylabel": label,
            "xlog": True,
            "series": [
                {
                    "label": f"N = {n}, {LABEL[m]}",
                    "x": list(rates),
                    "y": [table[f"N{n}_g{g:g}_{key}"][m][0] for g in rates],
                    "yerr": [table[f"N{n}_g{g:g}_{key}"][m][1] for g in rates],
                    "style": {"com": "o-", "beads": "^:", "le": "s--"}[m],
                }
                for n in chains
                for m in METHODS
            ],
        }
        for key, label, _ in QUANTITIES
    ]
    return ItemResult(rows, panels, {"points": table})


FIG11 = Item("fig11", "Fig. 11", "FENE melts in simple shear", BC, run_fig11)
