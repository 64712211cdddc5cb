"""Paper Fig. 3a: velocity decay and the update period N_u.

For input eta 1, 3, 10, 20 at rho0 = 1 and eta 3 at rho0 = 0.9, the decay of
an imposed reverse-Poiseuille profile (``experiment.calibrate``) over
several seeds: the update period N_u (steps at dt = 1e-4) that keeps
``<|v|> > 0.95 |v_bar|`` and the decay's relaxation time.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .core import (
    PAPER_L2,
    Item,
    ItemResult,
    Row,
    base_config,
    l2_curve,
    l2_rows,
    mean_sem,
    run_points,
    series_of,
    value,
    with_keys,
)

BASE = "fig3a_velocity_decay.toml"
#: (eta, rho0) of the paper's curves
CASES = ((1.0, 1.0), (3.0, 1.0), (10.0, 1.0), (20.0, 1.0), (3.0, 0.9))


def _decay(data: dict, steps: int) -> dict:
    from ..experiment.calibrate import calibrate
    from ..io.config import validate_experiment

    return calibrate(validate_experiment(data), decay_steps=steps)["decay"]


def _nu_row(label: str, eta: float, nu: list[float], window: int) -> Row:
    need = 20 if eta == 20 else 10
    if eta == 20:
        paper = ">= 20 steps (updates needed every 20 steps)"
    else:
        paper = ">= 10 steps (10 dt enough for every viscosity)"
    m, e = mean_sem(nu)
    note = "agrees" if m >= need else f"shorter than the paper's {need}"
    if min(nu) >= window:
        note += f" (N_u >= the {window}-step window: a lower bound)"
    return Row(f"N_u, {label} [steps]", paper, m, e, note)


def run_fig3a(quick: bool, out: Path, workers: int) -> ItemResult:
    """The decay curves, N_u and relaxation times (mean +- sem over seeds)."""
    base = base_config(BASE)
    seeds = (1,) if quick else (1, 2, 3, 4)
    steps = 60 if quick else 300
    if quick:
        base = with_keys(base, {"geometry.l": 3.2})
    rows, series, data = [], [], {}
    for eta, rho0 in CASES:
        keys = {"fluid.eta": eta, "fluid.rho0": rho0}
        runs = [_decay(with_keys(base, {**keys, "run.seed": s}), steps) for s in seeds]
        label = f"eta = {eta:g}, rho0 = {rho0:g}"
        nu = [float(r["N_u"]) for r in runs]
        tau = [float(r["relaxation_time"]) for r in runs]
        data[label] = {"N_u": nu, "tau": tau}
        style = "--" if rho0 != 1.0 else "-"
        ratio = np.mean([r["ratio"] for r in runs], axis=0).tolist()
        series.append(
            {"label": label, "x": runs[0]["steps"], "y": ratio, "style": style}
        )
        rows.append(_nu_row(label, eta, nu, steps))
    t1 = np.array(data["eta = 3, rho0 = 1"]["tau"])
    t09 = np.array(data["eta = 3, rho0 = 0.9"]["tau"])
    m, e = mean_sem(t09 / t1)
    rows.append(
        Row(
            "relaxation time, rho0 = 0.9 over rho0 = 1 (eta 3)",
            "< 1 (potential contributions raise the apparent viscosity)",
            m,
            e,
            "agrees" if m < 1 else "no faster decay at rho0 = 0.9",
        )
    )
    panel = {
        "title": "velocity decay (paper Fig. 3a)",
        "xlabel": "steps (dt = 1e-4)",
        "ylabel": "<v . v_bar> / <|v_bar|^2>",
        "series": series,
        "hlines": [[0.95, "0.95"]],
    }
    return ItemResult(rows, [panel], data)


ITEM = Item("fig3a", "Fig. 3a", "velocity decay and update period N_u", BASE, run_fig3a)


# -- Figs. 3b, 3c and 8: the update period in planar extension, the core error
PLANAR, SHEAR = "planar_bc.toml", "shear_bc.toml"
N_US = (1, 5, 10, 20, 50)
#: the two update periods whose error curves are plotted (paper Fig. 3c)
CURVES = (1, 10, 50)


def _bc_points(quick: bool) -> dict[str, dict]:
    """Planar extension at eta 3, rho0 0.9 for each N_u (Fig. 3b-c) and the
    paper's shear and extension at N_u = 10, rho0 = 1 (Fig. 8)."""
    run = (
        {"run.steps": 200, "measurement.equilibration": 50}
        if quick
        else {"run.steps": 32000, "measurement.equilibration": 2000}
    )
    small = {"geometry.l": 3.2, "geometry.l_0": 1.6} if quick else {}
    planar, shear = base_config(PLANAR), base_config(SHEAR)
    pts = {
        f"planar_rho0.9_nu{n}": with_keys(
            planar, {**run, **small, "fluid.rho0": 0.9, "flow.N_u": n}
        )
        for n in N_US
    }
    pts["planar_rho1_nu10"] = with_keys(planar, {**run, **small})
    pts["shear_rho1_nu10"] = with_keys(shear, {**run, **small})
    return pts


def run_fig3bc(quick: bool, out: Path, workers: int) -> ItemResult:
    """eta_E/(4 eta_in) and the core rate against N_u; the core L2 error
    against the number of samples (Figs. 3b, 3c, 8)."""
    res = run_points(_bc_points(quick), out, workers)
    eps = float(base_config(PLANAR)["flow"]["epsilon_dot"])

    rows, eta, rate = [], [], []
    for n in N_US:
        r = res[f"planar_rho0.9_nu{n}"]
        t = value(r, "trouton_input")
        v = (t[0] / 4, None if t[1] is None else t[1] / 4)
        eta.append(v)
        lxx = value(r, "L_xx_measured")[0] if "L_xx_measured" in r else math.nan
        rate.append(lxx / eps)
        rows.append(
            Row(
                f"b: eta_E/(4 eta_in), rho0 = 0.9, N_u = {n}",
                "~1.1 (potential part at rho0 = 0.9), falling for rare updates",
                v[0],
                v[1],
                f"core rate L_xx/eps_dot = {lxx / eps:.3f}",
            )
        )
    curves = []
    for name, label in (
        *((f"planar_rho0.9_nu{n}", f"extension, rho0 0.9, N_u {n}") for n in CURVES),
        ("planar_rho1_nu10", "extension, rho0 1, N_u 10 (Fig. 8b)"),
        ("shear_rho1_nu10", "shear, rho0 1, N_u 10 (Fig. 8a)"),
    ):
        c = l2_curve(out, name)
        rows += l2_rows(label, res[name], c)
        if c:
            curves.append(
                {
                    "label": label,
                    "x": c["n_samples"],
                    "y": c["velocity_l2_error"],
                    "style": "o-",
                }
            )
    nus = list(N_US)
    panels = [
        {
            "title": "b: eta_E/(4 eta_in) against N_u (rho0 0.9)",
            "xlabel": "N_u",
            "ylabel": "eta_E / (4 eta_in)",
            "xlog": True,
            "hlines": [[1.0, "input"]],
            "series": [
                series_of("BC", nus, eta, "o-"),
                {"label": "core L_xx / eps_dot", "x": nus, "y": rate, "style": "s--"},
            ],
        },
        {
            "title": "c / 8: core L2 error against samples",
            "xlabel": "samples",
            "ylabel": "||v - v_bar|| / ||v_bar||",
            "xlog": True,
            "ylog": True,
            "series": curves,
            "hlines": [[PAPER_L2, "paper ~1e-2"]],
        },
    ]
    return ItemResult(rows, panels, {"eta": eta, "rate": rate})


ITEM_BC = Item(
    "fig3bc",
    "Figs. 3b, 3c, 8",
    "update period in extension; core velocity error against samples",
    PLANAR,
    run_fig3bc,
)
