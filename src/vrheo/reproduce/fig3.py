"""Paper Fig. 3a: velocity decay and the update period N_u.

For input eta 1, 3, 10, 20 at rho0 = 1 and eta 3 at rho0 = 0.9, the decay of
an imposed reverse-Poiseuille profile (``experiment.calibrate``) over
several seeds: the update period N_u (steps at dt = 1e-4) that keeps
``<|v|> > 0.95 |v_bar|`` and the decay's relaxation time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .core import Item, ItemResult, Row, base_config, mean_sem, with_keys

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
