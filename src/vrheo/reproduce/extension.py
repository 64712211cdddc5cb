"""Paper Fig. 7 (a droplet in planar extension) and planar extension with the
stagnation point outside the core (paper Fig. 2b), through the boundary
condition.

* ``fig7``: the deformation ``D = (a - b)/(a + b)`` of a tracer droplet
  (the particles within one h of the stagnation point) against the Hencky
  strain ``eps_dot t``, beside the affine prediction ``tanh(eps_dot t)`` of a
  material circle, and beside the same with the particles' self-diffusion
  (fitted to the droplet's growth) at the core's measured rate, over several
  seeds; and the Trouton ratio across the core, slab by slab along x,
  from ``sigma_xx - sigma_yy`` and from the principal stresses.
* ``stagnation``: the Trouton ratio with the stagnation point at the core's
  centre and at the outer corner of the shell, where the whole core moves.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .core import (
    Item,
    ItemResult,
    Row,
    base_config,
    mean_sem,
    point_series,
    run_points,
    seed_mean,
    value,
    with_keys,
)
from .fig4 import core_rate_ratio

DROPLET, PLANAR = "droplet_bc.toml", "planar_bc.toml"
#: the fluid's own viscosity over the input eta (docs/validation.md)
OWN_ETA = (1.041, 0.010)
STRAINS = (0.25, 0.5, 0.75, 0.9)


def _seeds(quick: bool) -> tuple[int, ...]:
    return (1,) if quick else (1, 2, 3, 4)


def _deformation_at(ts: dict[str, np.ndarray], eps: float, strain: float) -> float:
    """The droplet's D at the sample nearest Hencky strain ``strain``."""
    if "tracer_D" not in ts:
        return math.nan
    i = int(np.argmin(np.abs(eps * ts["time"] - strain)))
    return float(ts["tracer_D"][i])


def diffusion_fit(ts: dict[str, np.ndarray], rate: float) -> float:
    """The droplet particles' self-diffusion coefficient ``D_s`` from the
    growth of its gyration tensor ``G = diag(a^2, b^2) / 4`` (``a = 2
    sqrt(g_1)``; principal axes along x, y) under planar extension at
    ``rate`` plus independent diffusion: ``d tr G/dt = 2 rate (G_xx - G_yy)
    + 4 D_s`` (2D), a least-squares slope through the origin."""
    t = ts["time"] - ts["time"][0]
    gx, gy = ts["tracer_a"] ** 2 / 4, ts["tracer_b"] ** 2 / 4
    d = gx - gy
    drift = np.concatenate(([0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(t))))
    y = (gx + gy) - (gx[0] + gy[0]) - 2 * rate * drift
    return float(np.sum(y * t) / (4 * np.sum(t * t)))


def _initial_g(series: dict, seeds: list) -> float:
    """``G_0`` per axis of the droplet at its first sample, mean over seeds."""
    if not seeds:
        return math.nan
    g = [
        (series[s]["tracer_a"][0] ** 2 + series[s]["tracer_b"][0] ** 2) / 8
        for s in seeds
    ]
    return float(np.mean(g))


def affine_diffusive_D(t: np.ndarray, rate: float, g0: float, ds: float) -> np.ndarray:
    """``D = (a - b)/(a + b)`` of a disc (``G_0 = R^2/4`` per axis) under
    planar extension at ``rate`` with self-diffusion ``ds``:
    ``G_xx = (G_0 + ds/rate) e^{2 rate t} - ds/rate``,
    ``G_yy = (G_0 - ds/rate) e^{-2 rate t} + ds/rate`` (``ds = 0``: tanh)."""
    k = ds / rate
    a = np.sqrt((g0 + k) * np.exp(2 * rate * t) - k)
    b = np.sqrt(np.maximum((g0 - k) * np.exp(-2 * rate * t) + k, 0.0))
    return (a - b) / (a + b)


def _trouton_profile(out: Path, point: str, eps: float, eta: float) -> dict | None:
    """The Trouton ratio per slab along x, two ways (None without h5py or
    the file)."""
    from ..extras import available
    from ..io.outputs import PROFILES_NAME, read_profiles
    from ..measure.profiles import trouton_profile

    path = out / "points" / point / PROFILES_NAME
    if not (available("h5py") and path.exists()):
        return None
    prof, _ = read_profiles(path)
    s = prof["stress_total"]
    return {
        "x": prof["bin_centres"].tolist(),
        "difference": trouton_profile(s, eps, eta).tolist(),
        "principal": trouton_profile(s, eps, eta, "principal").tolist(),
    }


def run_fig7(quick: bool, out: Path, workers: int) -> ItemResult:
    """The droplet's deformation against strain and the Trouton profile."""
    base = base_config(DROPLET)
    eps, eta = float(base["flow"]["epsilon_dot"]), float(base["fluid"]["eta"])
    if quick:
        base = with_keys(base, {"run.steps": 300, "measurement.equilibration": 100})
    seeds = _seeds(quick)
    res = run_points(
        {f"seed{s}": with_keys(base, {"run.seed": s}) for s in seeds}, out, workers
    )
    series = {s: point_series(out, f"seed{s}") for s in seeds}
    lxx = mean_sem([value(res[f"seed{s}"], "L_xx_measured")[0] for s in seeds])
    t_end = max((float(ts["time"][-1]) for ts in series.values() if ts), default=0.0)
    strains = [x for x in STRAINS if x <= eps * t_end + 1e-9] or [eps * t_end]
    rate = lxx[0]
    ok = [s for s in seeds if "tracer_a" in series[s]]
    ds = mean_sem([diffusion_fit(series[s], rate) for s in ok])
    g0 = _initial_g(series, ok)
    rows = [
        Row(
            "droplet self-diffusion D_s fitted to its size growth",
            "(not stated)",
            ds[0],
            ds[1],
            "d tr G/dt = 2 L_xx (G_xx - G_yy) + 4 D_s",
        )
    ]
    for x in strains:
        m, e = mean_sem([_deformation_at(series[s], eps, x) for s in seeds])
        model = float(affine_diffusive_D(np.array([x / eps]), rate, g0, ds[0])[0])
        z = f"z = {(m - model) / e:+.1f}" if e else "one seed"
        rows.append(
            Row(
                f"a: droplet D at Hencky strain {x:g}",
                f"affine tanh(strain) = {math.tanh(x):.3f}",
                m,
                e,
                f"affine + diffusion at the core rate: {model:.3f} ({z})",
            )
        )
    got = [_trouton_profile(out, f"seed{s}", eps, eta) for s in seeds]
    prof = [p for p in got if p is not None]
    panels: list[dict[str, Any]] = [_deformation_panel(series, eps, rate, g0, ds[0])]
    if prof:
        for method in ("difference", "principal"):
            per_seed = np.array([p[method] for p in prof])
            m, e = mean_sem(per_seed.mean(axis=1))
            zt = (m - 4 * OWN_ETA[0]) / math.hypot(e or 0.0, 4 * OWN_ETA[1])
            rows.append(
                Row(
                    f"b: Trouton ratio across the core ({method}), mean of the slabs",
                    "4 across the domain",
                    m,
                    e,
                    f"slabs {per_seed.mean(axis=0).min():.2f} to "
                    f"{per_seed.mean(axis=0).max():.2f}; "
                    f"z = {zt:+.1f} against 4 x 1.041",
                )
            )
        panels.append(_profile_panel(prof))
    rows.append(
        Row(
            "core rate L_xx / eps_dot",
            "1 (imposed)",
            lxx[0] / eps,
            None if lxx[1] is None else lxx[1] / eps,
            "the shell's imposition",
        )
    )
    return ItemResult(rows, panels, {"L_xx": lxx, "strains": strains})


def _deformation_panel(
    series: dict, eps: float, lxx: float, g0: float, ds: float
) -> dict[str, Any]:
    out = []
    for s, ts in series.items():
        if "tracer_D" in ts:
            out.append(
                {
                    "label": f"seed {s}",
                    "x": (eps * ts["time"]).tolist(),
                    "y": ts["tracer_D"].tolist(),
                    "style": "-",
                }
            )
    x = np.linspace(0.0, max((max(s["x"]) for s in out), default=1.0), 50)
    out.append(
        {
            "label": "affine tanh(eps t)",
            "x": x.tolist(),
            "y": np.tanh(x).tolist(),
            "style": "k--",
        }
    )
    out.append(
        {
            "label": "affine + diffusion, core rate",
            "x": x.tolist(),
            "y": affine_diffusive_D(x / eps, lxx, g0, ds).tolist(),
            "style": "k:",
        }
    )
    return {
        "title": "a: droplet deformation (paper Fig. 7a)",
        "xlabel": "Hencky strain eps_dot t",
        "ylabel": "D = (a-b)/(a+b)",
        "series": out,
    }


def _profile_panel(prof: list[dict]) -> dict[str, Any]:
    series = []
    for method, style in (("difference", "o-"), ("principal", "s--")):
        per = np.array([p[method] for p in prof])
        err = per.std(axis=0, ddof=1) / math.sqrt(len(per)) if len(per) > 1 else None
        series.append(
            {
                "label": method,
                "x": prof[0]["x"],
                "y": per.mean(axis=0).tolist(),
                "yerr": None if err is None else err.tolist(),
                "style": style,
            }
        )
    return {
        "title": "b: Trouton ratio across the core (paper Fig. 7b)",
        "xlabel": "x",
        "ylabel": "Trouton ratio",
        "series": series,
        "hlines": [[4.0, "4"]],
    }


def _z4(v: tuple[float, float]) -> float:
    return (v[0] - 4 * OWN_ETA[0]) / math.hypot(v[1], 4 * OWN_ETA[1])


def _stagnation_points(quick: bool) -> tuple[dict, tuple[int, ...], dict]:
    """The stagnation point's places, the seeds and the experiment points."""
    base = base_config(PLANAR)
    if quick:
        base = with_keys(
            base,
            {
                "run.steps": 200,
                "measurement.equilibration": 50,
                "geometry.l": 3.2,
                "geometry.l_0": 1.6,
            },
        )
    l0 = float(base["geometry"]["l_0"])
    places = {"centre": None, "corner": [l0, l0]}
    seeds = (1,) if quick else (1, 2)
    pts = {}
    for name, c in places.items():
        for s in seeds:
            keys: dict[str, Any] = {"run.seed": s}
            if c is not None:
                keys["flow.center"] = c
            pts[f"{name}_s{s}"] = with_keys(base, keys)
    return places, seeds, pts


def _stagnation_panel(places: list[str], vals: dict, core: dict) -> dict[str, Any]:
    """The Trouton ratio of each place, against the imposed and the core rate."""
    panel = {
        "title": "Trouton ratio and the stagnation point",
        "xlabel": "case",
        "ylabel": "eta_E / eta_in",
        "hlines": [[4 * OWN_ETA[0], "4 x 1.041"]],
        "series": [
            {
                "label": "boundary condition",
                "x": [0, 1],
                "y": [vals[k][0] for k in places],
                "yerr": [vals[k][1] for k in places],
                "style": "o",
            },
            {
                "label": "against the core's rate",
                "x": [0, 1],
                "y": [core[k][0] for k in places],
                "yerr": [core[k][1] for k in places],
                "style": "s",
            },
        ],
    }
    return panel


def run_stagnation(quick: bool, out: Path, workers: int) -> ItemResult:
    """Trouton ratio with the stagnation point in and outside the core."""
    places, seeds, pts = _stagnation_points(quick)
    res = run_points(pts, out, workers)
    rows: list[Row] = []
    vals: dict[str, tuple[float, float]] = {}
    core: dict[str, tuple[float, float]] = {}
    for name in places:
        runs = [res[f"{name}_s{s}"] for s in seeds]
        vals[name] = seed_mean([value(r, "trouton_input") for r in runs])
        k = [core_rate_ratio(r) for r in runs]
        core[name] = seed_mean(
            [
                (t / q, (e or math.nan) / q)
                for (t, e), q in zip(
                    (value(r, "trouton_input") for r in runs), k, strict=True
                )
            ]
        )
        where = (
            "at the core's centre"
            if name == "centre"
            else ("at the shell's outer corner (the whole core moves)")
        )
        rows += [
            Row(
                f"eta_E/eta_in, stagnation point {where}",
                "4 (same rheology wherever the stagnation point is)",
                *vals[name],
                f"z = {_z4(vals[name]):+.1f} against 4 x 1.041 (imposed rate)",
            ),
            Row(
                f"eta_E/eta_in against the core's rate, stagnation point {where}",
                "4",
                *core[name],
                f"z = {_z4(core[name]):+.1f} against 4 x 1.041",
            ),
            Row(
                f"core rate (L_xx - L_yy)/(2 eps_dot), stagnation point {where}",
                "1",
                *mean_sem(k),
                "the shell's imposition",
            ),
        ]
    for label, v in (("imposed", vals), ("core", core)):
        d = v["corner"][0] - v["centre"][0]
        de = math.hypot(v["corner"][1], v["centre"][1])
        rows.append(
            Row(
                f"Trouton ratio ({label} rate), corner minus centre",
                "0",
                d,
                de,
                f"z = {d / de:+.1f}" if de > 0 else "",
            )
        )
    panel = _stagnation_panel(list(places), vals, core)
    return ItemResult(rows, [panel], {"trouton": vals, "core_rate": core})


FIG7 = Item("fig7", "Fig. 7", "a droplet in planar extension", DROPLET, run_fig7)
STAGNATION = Item(
    "stagnation",
    "Fig. 2b",
    "planar extension with the stagnation point outside the core",
    PLANAR,
    run_stagnation,
)
