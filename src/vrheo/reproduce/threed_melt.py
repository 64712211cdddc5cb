"""A 3D melt flow-curve point through the boundary condition: the FENE
tetramer melt of paper Fig. 11 (N = 4, lambda_max = 1.5 h) in 3D simple
shear, beside the same melt's 3D Lees-Edwards value.

The boundary-condition run uses the validated 3D set-up of the 3D item (core
4h, shell 2h, buffer h: an 8^3 box of 64 000 beads; gamma_dot = 2, shell
velocities reset every step, the centre-of-mass chain reset). The reference
is the mean of two Lees-Edwards seeds in a 3.2^3 box (4096 beads). The
quantities are those of the Fig. 11 item; agreement is within 5 % or 2
combined standard errors.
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
    seed_mean,
    value,
    with_keys,
)
from .fig11 import QUANTITIES
from .threed import QUICK_BC_BOX, QUICK_RUN

BC, LE = "melt_shear_bc_3d.toml", "melt_shear_lees_edwards_3d.toml"
#: seeds of the Lees-Edwards reference (its mean)
LE_SEEDS = (1, 2)
#: the paper's 2D statements that read otherwise in 3D: <theta>, the angle
#: of the end-to-end vector to the flow axis, is 1 rad = 57.3 deg on average
#: for isotropic chains in 3D (45 deg in 2D)
PAPER_3D = {"chain_theta_deg": "57.3 deg at rest in 3D, falling as chains align"}


def _points(quick: bool) -> dict[str, dict[str, Any]]:
    """The boundary-condition run and the Lees-Edwards seeds."""
    points = {"bc": base_config(BC)}
    for seed in LE_SEEDS:
        points[f"le_s{seed}"] = with_keys(base_config(LE), {"run.seed": seed})
    if quick:  # the 3D item's quick box (8000 beads) and run
        for name in points:
            box = QUICK_BC_BOX if name == "bc" else {}
            points[name] = with_keys(points[name], QUICK_RUN | box)
    return points


def _le_mean(res: dict[str, Any], key: str) -> tuple[float, float]:
    """The reference: the mean over the Lees-Edwards seeds."""
    return seed_mean([value(res[f"le_s{s}"], key) for s in LE_SEEDS])


def run_3d_melt(quick: bool, out: Path, workers: int) -> ItemResult:
    """The 3D melt point: each Fig. 11 quantity, BC against Lees-Edwards."""
    res = run_points(_points(quick), out, workers)
    rate = float(base_config(BC)["flow"]["gamma_dot"])
    rows: list[Row] = []
    data: dict[str, Any] = {"gamma_dot": rate}
    for key, label, paper in (*QUANTITIES, ("N2", "N2", "small, negative")):
        paper = PAPER_3D.get(key, paper)
        bc = value(res["bc"], key) if key in res["bc"] else (math.nan, None)
        le = _le_mean(res, key)
        data[key] = {"bc": bc, "le": le}
        note = f"Lees-Edwards {le[0]:.4g} +- {le[1] or 0:.2g} "
        note += f"({len(LE_SEEDS)} seeds): {against_reference(bc, le)}"
        rows.append(Row(f"3D melt, gamma_dot = {rate:g}: {label}", paper, *bc, note))
    keys = [q[0] for q in QUANTITIES]
    ratios = [ratio_with_error(data[k]["bc"], data[k]["le"]) for k in keys]
    panels = [
        {
            "title": "3D FENE melt (N = 4), boundary condition over Lees-Edwards",
            "xlabel": "quantity (1 eta, 2 chains' eta, 3 N1, 4 <theta>, 5 <R^2>)",
            "ylabel": "BC / Lees-Edwards",
            "series": [
                {
                    "label": f"gamma_dot = {rate:g}",
                    "x": list(range(1, len(keys) + 1)),
                    "y": [r[0] for r in ratios],
                    "yerr": [r[1] for r in ratios],
                    "style": "o",
                }
            ],
            "hlines": [[1.0, "agreement"]],
        }
    ]
    return ItemResult(rows, panels, data)


ITEM = Item(
    "3dmelt", "Fig. 11 (3D)", "a 3D FENE melt in shear, BC against Lees-Edwards", BC,
    run_3d_melt,
)  # fmt: skip
