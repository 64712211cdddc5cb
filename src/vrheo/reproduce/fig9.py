"""Paper Fig. 9: mixed flows at several ratios of shear and extension.

Each flow ``L = [[eps, gamma_x], [gamma_y, -eps]]`` runs through the
boundary condition; the item reports the core velocity error
``||v - v_bar|| / ||v_bar||`` (the paper: of order 1e-2) with its
systematic part (the thermal noise of the bin means removed), the largest
deviation of the fitted core gradient from the imposed one, and
``(sigma_1 - sigma_2) / (4 lambda_E eta)`` against the fluid's own
viscosity (1.041 eta_in, docs/validation.md).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .core import (
    Item,
    ItemResult,
    Row,
    base_config,
    l2_curve,
    l2_rows,
    run_points,
    series_of,
    value,
    with_keys,
)

BASE = "fig9_mixed_flow.toml"
#: (eps_dot, gamma_x, gamma_y) of the flows
FLOWS = ((0.5, 0.5, 0.2), (0.5, 1.0, 0.0), (0.25, 1.0, 0.5), (1.0, 0.5, -0.5))


def _label(f: tuple[float, float, float]) -> str:
    return f"eps {f[0]:g}, gamma_x {f[1]:g}, gamma_y {f[2]:g}"


def _gradient_error(res: dict[str, Any], f: tuple[float, float, float]) -> float:
    """max |L_measured - L| over the reported components (zero imposed
    components are not reported), over max |L|."""
    L = {"xx": f[0], "xy": f[1], "yx": f[2], "yy": -f[0]}
    dev = [
        abs(value(res, f"L_{k}_measured")[0] - v)
        for k, v in L.items()
        if f"L_{k}_measured" in res
    ]
    return max(dev) / max(abs(v) for v in L.values())


def run_fig9(quick: bool, out: Path, workers: int) -> ItemResult:
    """The flows' core error, gradient and principal-stress ratio."""
    base = base_config(BASE)
    if quick:
        quick_keys = {"run.steps": 200, "measurement.equilibration": 50}
        base = with_keys(base, {**quick_keys, "geometry.l": 3.2, "geometry.l_0": 1.6})
    points = {
        f"flow{k}": with_keys(
            base,
            {
                "flow.epsilon_dot": f[0],
                "flow.gamma_dot_x": f[1],
                "flow.gamma_dot_y": f[2],
            },
        )
        for k, f in enumerate(FLOWS)
    }
    res = run_points(points, out, workers)
    rows, l2, ratio, data = [], [], [], {}
    for k, f in enumerate(FLOWS):
        r = res[f"flow{k}"]
        if "failed" in r:
            rows.append(Row(f"{_label(f)}: run", "runs", math.nan, None, r["failed"]))
            continue
        err = value(r, "velocity_l2_error")[0]
        grad = _gradient_error(r, f)
        eta, e = value(r, "eta_principal_over_eta")
        z = (eta - 1.041) / math.hypot(e or 0.0, 0.010)
        data[_label(f)] = {"l2": err, "gradient_error": grad, "eta": [eta, e]}
        l2.append(err)
        ratio.append((eta, e))
        rows += l2_rows(_label(f), r, l2_curve(out, f"flow{k}"))
        rows += [
            Row(
                f"{_label(f)}: core gradient, max deviation / max |L|",
                "consistent with the imposed field",
                grad,
                None,
                "agrees" if grad < 0.05 else "above 5 %",
            ),
            Row(
                f"{_label(f)}: (sigma_1 - sigma_2)/(4 lambda_E eta_in)",
                "Newtonian: 1 (here the fluid's own 1.041 +- 0.010)",
                eta,
                e,
                f"z = {z:+.1f} against 1.041",
            ),
        ]
    x = list(range(1, len(ratio) + 1))
    panels = [
        {
            "title": "principal-stress ratio (paper Fig. 9 flows)",
            "xlabel": "flow",
            "ylabel": "(s1 - s2)/(4 lambda_E eta_in)",
            "series": [series_of("boundary condition", x, ratio, "o")],
            "hlines": [[1.041, "fluid's own viscosity"], [1.0, "input"]],
        },
        {
            "title": "core velocity L2 error",
            "xlabel": "flow",
            "ylabel": "L2 error",
            "series": [{"label": "boundary condition", "x": x, "y": l2, "style": "o"}],
            "hlines": [[0.01, "paper ~1e-2"]],
        },
    ]
    return ItemResult(rows, panels, data)


ITEM = Item("fig9", "Fig. 9", "mixed flows", BASE, run_fig9)
