"""Paper Fig. 12: dilute FENE solutions (phi_p = 0.1, lambda_max = 1.5 h) in
simple shear at gamma_dot = 1, N = 2 to 32 beads per chain, through the
boundary condition, each point beside the same solution's Lees-Edwards value.

Three runs per chain length: the boundary condition (the centre-of-mass
chain reset of the shell, chains counted when their centre is in the
measured region, 1 h inside the core's edges), Lees-Edwards (the reference),
and the same box at rest (``<R^2>_0``). Chains of N <= 8 run in a core of
10 h and a 6.4 x 6.4 Lees-Edwards box; N = 16 and 32, whose chains are as
long as the shell and half the small core, in a core of 20 h and a 12.8 x
12.8 box, N = 32 in a 25.6 x 25.6 Lees-Edwards box (``CELL``). Quantities:
<theta> (the chains' mean orientation to x), <R^2> and <R^2>/<R^2>_0 (the
stretch over the rest value), and eta. Agreement is within 5 % or 2
combined standard errors; the regime change is where <R^2>/<R^2>_0 leaves 1
and <theta> leaves 45 deg by more than 3 errors.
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
    ratio_with_error,
    run_points,
    value,
    with_keys,
)

BC, LE = "solution_shear_bc.toml", "solution_shear_lees_edwards.toml"
CHAINS = (2, 4, 8, 16, 32)
#: run lengths and equilibration [steps]: longer chains relax more slowly
#: (Rouse time ~ N^2; 8 time units left N = 16 short of its rest size)
STEPS = {
    2: (24000, 8000),
    4: (24000, 8000),
    8: (48000, 12000),
    16: (96000, 24000),
    32: (240000, 48000),
}
#: (steps, equilibration) where one method differs: the N = 32 Lees-Edwards
#: box of 25.6 (4x the particles, 51 chains) runs half the steps, twice the
#: CPU time of the 12.8 box; its 36 measured time units give <R^2> to 4 % and
#: eta to 2 %
STEPS_BY_METHOD = {(32, "le"): (120000, 48000)}
#: (BC core length l, Lees-Edwards box side, box side at rest) by chain
#: length: the files' cell for N <= 8; twice the core and the box for the long
#: chains (R ~ 3.5 at N = 16 in shear against a shell of 1.6 and a 6.4 box
#: that read its eta 7 % low); at N = 32 (R ~ 10 in shear) a Lees-Edwards box
#: of 25.6, since the 12.8 box read <R^2> 41 % and eta 15 % below it
CELL = {
    2: (8.0, 6.4, 6.4),
    4: (8.0, 6.4, 6.4),
    8: (8.0, 6.4, 6.4),
    16: (16.0, 12.8, 12.8),
    32: (16.0, 25.6, 12.8),
}
METHODS = ("bc", "le", "rest")
LABEL = {"bc": "BC", "le": "Lees-Edwards", "rest": "at rest"}
#: (results key, row label, paper's statement)
QUANTITIES = (
    ("chain_theta_deg", "<theta> [deg]", "45 deg for short chains, falling for N >~ 8"),
    ("chain_R2", "<R^2>", "grows with N, faster than at rest for N >~ 8"),
    ("eta_s", "eta", "rises above the solvent's with N"),
)


def _point(n: int, method: str, quick: bool) -> dict[str, Any]:
    steps, eq = STEPS_BY_METHOD.get((n, method), STEPS[n])
    keys: dict[str, Any] = {"fluid.chains.N": n, "run.steps": steps}
    keys["measurement.equilibration"] = eq
    keys["geometry.l"] = CELL[n][METHODS.index(method)]
    if method == "rest":
        keys["flow"] = {"preset": "none"}
    if quick:
        keys |= {"run.steps": 200, "measurement.equilibration": 50, "geometry.l": 4.0}
        if method == "bc":
            keys["measurement.core_margin"] = 0.0
    return with_keys(base_config(BC if method == "bc" else LE), keys)


def _departs(x: tuple[float, float | None], ref: float) -> bool:
    return math.isfinite(x[0]) and abs(x[0] - ref) > 3.0 * (x[1] or 0.0)


def run_fig12(quick: bool, out: Path, workers: int) -> ItemResult:
    """Every chain length and method; the table and the Fig. 12 panels."""
    chains = (4, 8) if quick else CHAINS
    points = {f"N{n}_{m}": _point(n, m, quick) for n in chains for m in METHODS}
    res = run_points(points, out, workers)
    rows: list[Row] = []
    table: dict[str, Any] = {}
    for n in chains:
        r = {m: res[f"N{n}_{m}"] for m in METHODS}
        v = {m: {k: value(r[m], k) if k in r[m] else (math.nan, None)
                 for k, _, _ in QUANTITIES} for m in METHODS}  # fmt: skip
        for m in ("bc", "le"):
            v[m]["R2_over_R2_0"] = ratio_with_error(
                v[m]["chain_R2"], v["rest"]["chain_R2"]
            )
        table[f"N{n}"] = v
        failed = [m for m in METHODS if "failed" in r[m]]
        for key, label, paper in (
            *QUANTITIES,
            ("R2_over_R2_0", "<R^2>/<R^2>_0", "1 for short chains, > 1 for N >~ 8"),
        ):
            le = v["le"][key]
            bc = against_reference(v["bc"][key], le)
            note = f"LE {le[0]:.4g} +- {le[1] or 0:.2g}: {bc}"
            if key == "chain_theta_deg":
                rest = v["rest"][key]
                note += f"; at rest {rest[0]:.4g} +- {rest[1] or 0:.2g}"
                note += (
                    "; BC departs from 45 deg" if _departs(v["bc"][key], 45.0) else ""
                )
            if key == "R2_over_R2_0" and _departs(v["bc"][key], 1.0):
                note += "; BC departs from 1 (stretched)"
            if failed:
                note += "; failed: " + ", ".join(failed)
            rows.append(Row(f"N = {n}: {label}", paper, *v["bc"][key], note))
    panels = [
        {
            "title": f"{label} at gamma_dot = 1 (paper Fig. 12)",
            "xlabel": "N",
            "ylabel": label,
            "xlog": True,
            "series": [
                {
                    "label": LABEL[m],
                    "x": list(chains),
                    "y": [table[f"N{n}"][m][key][0] for n in chains],
                    "yerr": [table[f"N{n}"][m][key][1] for n in chains],
                    "style": {"bc": "o-", "le": "s--", "rest": "^:"}[m],
                }
                for m in methods
            ],
        }
        for key, label, methods in (
            ("chain_theta_deg", "<theta> [deg]", METHODS),
            ("R2_over_R2_0", "<R^2>/<R^2>_0", ("bc", "le")),
        )
    ]
    return ItemResult(rows, panels, {"points": table})


FIG12 = Item("fig12", "Fig. 12", "FENE solutions phi_p = 0.1 in shear", BC, run_fig12)
