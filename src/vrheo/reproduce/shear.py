"""Paper Figs. 5 and 6: the shear viscosity through the boundary condition
against the input viscosity, the background pressure and the shear rate,
each point beside the same fluid's Lees-Edwards value.

A point's value is ``eta_s / eta_in`` averaged over its seeds (standard
error from the runs' own errors, combined); the Lees-Edwards reference is
the same fluid in an 8 x 8 periodic box.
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
    ratio_with_error,
    run_points,
    seed_mean,
    stress_pdf,
    value,
    with_keys,
)

BC, LE = "shear_bc.toml", "shear_lees_edwards.toml"


def _quick(data: dict[str, Any], lees_edwards: bool) -> dict[str, Any]:
    """A tiny version of a point (pipeline check)."""
    keys: dict[str, Any] = {"run.steps": 200, "measurement.equilibration": 50}
    keys["geometry.l"] = 4.0 if lees_edwards else 3.2
    return with_keys(data, keys)


def shear_points(
    cases: dict[str, dict[str, Any]], seeds: int, quick: bool, out: Path, workers: int
) -> dict[str, dict[str, Any]]:
    """``{case: {"bc": (v, e), "le": (v, e)}, "failed": {point: reason}}``:
    eta_s/eta_in of every case (a dict of dotted keys) through the boundary
    condition and Lees-Edwards (NaN where a point failed),
    the mean over ``seeds`` seeds."""
    points = {}
    for name, keys in cases.items():
        for method, file in (("bc", BC), ("le", LE)):
            for s in range(1, seeds + 1):
                data = with_keys(base_config(file), {**keys, "run.seed": s})
                if quick:
                    data = _quick(data, method == "le")
                points[f"{name}_{method}_s{s}"] = data
    res = run_points(points, out, workers)
    failed = {n: r["failed"] for n, r in res.items() if "failed" in r}
    table: dict[str, dict[str, Any]] = {"failed": failed}
    for name in cases:
        table[name] = {}
        for method in ("bc", "le"):
            vals = [
                value(res[f"{name}_{method}_s{s}"], "eta_s_over_eta")
                for s in range(1, seeds + 1)
            ]
            table[name][method] = seed_mean(vals)
    return table


def _equilibration(quick: bool) -> int:
    """The step after which a BC point's samples count (its equilibration)."""
    data = _quick(base_config(BC), False) if quick else base_config(BC)
    return int(data["measurement"]["equilibration"])


def pdf_panel(
    out: Path, title: str, curves: list[tuple[str, str, float]], quick: bool
) -> dict[str, Any]:
    """A panel of core-stress PDFs (paper Figs. 5 and 6): for each ``(label,
    case, eta_in gamma_dot)`` the density of ``sigma_xy / (eta_in gamma_dot)``
    over the seed-1 BC point's samples after its equilibration."""
    start = _equilibration(quick)
    series = []
    for label, case, scale in curves:
        s = stress_pdf(out, f"{case}_bc_s1", "sigma_xy", scale, start)
        if s is not None:
            series.append({**s, "label": label})
    return {
        "title": title,
        "xlabel": "sigma_xy / (eta_in gamma_dot)",
        "ylabel": "PDF",
        "series": series,
        "vlines": [[1.0, "input"]],
    }


def _agreement(r: tuple[float, float], failed: dict[str, str], case: str) -> str:
    """BC/LE with its z-score, or the reason the case's points failed."""
    why = [f"{n}: {m.split(';')[0]}" for n, m in failed.items() if n.startswith(case)]
    if why:
        return "failed: " + "; ".join(why)
    z = (r[0] - 1.0) / r[1] if r[1] > 0 else math.inf
    return f"BC/LE = {r[0]:.3f} +- {r[1]:.3f} (z = {z:+.1f})"


def run_fig5(quick: bool, out: Path, workers: int) -> ItemResult:
    """eta/eta_in against the input eta (1, 3, 10, 20) and pb (0, 100, 400)."""
    etas, pbs = (1.0, 3.0, 10.0, 20.0), (100.0, 400.0)
    cases = {f"eta{e:g}": {"fluid.eta": e} for e in etas}
    cases |= {f"pb{p:g}": {"fluid.pb": p} for p in pbs}
    t = shear_points(cases, 1, quick, out, workers)
    rows = []
    for e in etas:
        bc, le = t[f"eta{e:g}"]["bc"], t[f"eta{e:g}"]["le"]
        paper = "above 1, converging to 1 as eta_in grows (lower Re)"
        rows.append(
            Row(
                f"eta/eta_in, eta_in = {e:g}",
                paper,
                bc[0],
                bc[1],
                _agreement(ratio_with_error(bc, le), t["failed"], f"eta{e:g}_"),
            )
        )
    for p in (0.0, *pbs):
        key = "eta3" if p == 0 else f"pb{p:g}"
        bc, le = t[key]["bc"], t[key]["le"]
        paper = "potential contributions raise eta (paper: via rho0)"
        rows.append(
            Row(
                f"eta/eta_in, eta_in = 3, pb = {p:g}",
                paper,
                bc[0],
                bc[1],
                _agreement(ratio_with_error(bc, le), t["failed"], f"{key}_"),
            )
        )
    series = []
    for method, style in (("bc", "o-"), ("le", "s--")):
        series.append(
            {
                "label": "boundary condition" if method == "bc" else "Lees-Edwards",
                "x": list(etas),
                "y": [t[f"eta{e:g}"][method][0] for e in etas],
                "yerr": [t[f"eta{e:g}"][method][1] for e in etas],
                "style": style,
            }
        )
    pb_x = [0.0, *pbs]
    pb_keys = ["eta3"] + [f"pb{p:g}" for p in pbs]
    pb_series: list[dict[str, Any]] = [
        {
            "label": "boundary condition" if m == "bc" else "Lees-Edwards",
            "x": pb_x,
            "y": [t[k][m][0] for k in pb_keys],
            "yerr": [t[k][m][1] for k in pb_keys],
            "style": st,
        }
        for m, st in (("bc", "o-"), ("le", "s--"))
    ]
    panels: list[dict[str, Any]] = [
        {
            "title": "eta/eta_in against eta_in (paper Fig. 5)",
            "xlabel": "eta_in",
            "ylabel": "eta_s / eta_in",
            "xlog": True,
            "series": series,
            "hlines": [[1.0, "input"]],
        },
        {
            "title": "eta/eta_in against pb (eta_in = 3)",
            "xlabel": "pb",
            "ylabel": "eta_s / eta_in",
            "series": pb_series,
            "hlines": [[1.0, "input"]],
        },
        pdf_panel(
            out,
            "core stress PDFs, BC (gamma_dot = 1)",
            [(f"eta_in = {e:g}", f"eta{e:g}", e) for e in etas],
            quick,
        ),
    ]
    return ItemResult(rows, panels, {"points": t})


def run_fig6(quick: bool, out: Path, workers: int) -> ItemResult:
    """The flow curve eta(gamma_dot), 0.1 to 10, at eta_in = 3 and 10."""
    rates, etas = (0.1, 0.3, 1.0, 3.0, 10.0), (3.0, 10.0)
    cases = {
        f"eta{e:g}_g{g:g}": {"fluid.eta": e, "flow.gamma_dot": g}
        for e in etas
        for g in rates
    }
    t = shear_points(cases, 1, quick, out, workers)
    rows, series = [], []
    for e in etas:
        for g in rates:
            bc, le = t[f"eta{e:g}_g{g:g}"]["bc"], t[f"eta{e:g}_g{g:g}"]["le"]
            paper = "within 1-5 % of 1, closer at higher rates and viscosities"
            rows.append(
                Row(
                    f"eta/eta_in, eta_in = {e:g}, gamma_dot = {g:g}",
                    paper,
                    bc[0],
                    bc[1],
                    _agreement(
                        ratio_with_error(bc, le), t["failed"], f"eta{e:g}_g{g:g}_"
                    ),
                )
            )
        for m, st in (("bc", "o-"), ("le", "s--")):
            keys = [f"eta{e:g}_g{g:g}" for g in rates]
            series.append(
                {
                    "label": f"{'BC' if m == 'bc' else 'LE'}, eta_in = {e:g}",
                    "x": list(rates),
                    "y": [t[k][m][0] for k in keys],
                    "yerr": [t[k][m][1] for k in keys],
                    "style": st,
                }
            )
    panels = [
        {
            "title": "flow curve (paper Fig. 6)",
            "xlabel": "gamma_dot",
            "ylabel": "eta_s / eta_in",
            "xlog": True,
            "series": series,
            "hlines": [[1.0, "input"]],
        },
        pdf_panel(
            out,
            "core stress PDFs, BC, eta_in = 3",
            [(f"gamma_dot = {g:g}", f"eta3_g{g:g}", 3.0 * g) for g in rates],
            quick,
        ),
    ]
    return ItemResult(rows, panels, {"points": t})


FIG5 = Item("fig5", "Fig. 5", "eta against the input eta and pb", BC, run_fig5)
FIG6 = Item("fig6", "Fig. 6", "the boundary-condition flow curve", BC, run_fig6)
