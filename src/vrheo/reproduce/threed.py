"""3D through the boundary condition: simple shear (eta_s, N1, N2), planar
extension (Trouton ratio 4) and uniaxial extension (Trouton ratio 3) of the
paper's Newtonian fluid, each against the same fluid's 3D Lees-Edwards shear
viscosity.

The boundary-condition runs share the validated 3D set-up (core 4h, shell
2h, buffer h: an 8^3 box of 64 000 particles; rate 2, Ma 0.1; shell
velocities reset every step). The reference is the 3D fluid's own eta_s,
not the input eta: in 3D the light particles (m = 0.008) add a kinetic part
of ~0.14 eta (docs/validation.md, "3D uniaxial extension through the
boundary conditions"). A Trouton ratio is eta_E / eta_s(LE) with the imposed
rate; agreement is within 5 % or 2 combined standard errors.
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

BC, LE = "bc_3d.toml", "shear_lees_edwards_3d.toml"
#: (point, preset, results key, Newtonian value of key / eta_s, eps_dot,
#: steps). Planar extension at eps_dot = 2 (corner speeds 11, Ma 0.14) lost
#: a particle's density below 0.5 within 89 steps; at 1 it runs, 3000 steps
#: for its halved signal. The run lengths split the ~2 hours of the four
#: points evenly over two workers.
#: seeds of the Lees-Edwards reference (its mean)
LE_SEEDS = (1, 2, 3)
EXTENSIONS = (
    ("planar", "planar_extension", "eta_E", 4.0, 1.0, 3000),
    ("uniaxial", "uniaxial_extension", "eta_U", 3.0, 2.0, 2200),
)


#: the quick variants of the 3D items: the CI set-up of the 3D imposition
#: (8000 particles) and 40 steps
QUICK_BC_BOX = {"geometry.l": 1.6, "geometry.l_bc": 0.8, "geometry.l_0": 0.4}
QUICK_RUN = {"run.steps": 40, "measurement.equilibration": 10}


def _points(quick: bool) -> dict[str, dict[str, Any]]:
    """The runs: BC shear, planar, uniaxial, and the LE reference's seeds."""
    points = {"shear_bc": base_config(BC)}
    for name, preset, _, _, rate, steps in EXTENSIONS:
        flow = {"preset": preset, "epsilon_dot": rate, "N_u": 1}
        keys = {
            "flow": flow,
            "run.steps": steps,
            "measurement.profile_axis": "x",
        }
        points[f"{name}_bc"] = with_keys(base_config(BC), keys)
    for seed in LE_SEEDS:
        points[_le_name(seed)] = with_keys(base_config(LE), {"run.seed": seed})
    if quick:
        for name in points:
            box = {} if name.startswith("shear_le") else QUICK_BC_BOX
            points[name] = with_keys(points[name], QUICK_RUN | box)
    return points


def _le_name(seed: int) -> str:
    return "shear_le" if seed == 1 else f"shear_le_s{seed}"


def _le_mean(res: dict[str, Any], key: str) -> tuple[float, float]:
    """The Lees-Edwards reference: the mean over its seeds, its error from
    the runs' own errors."""
    return seed_mean([value(res[_le_name(s)], key) for s in LE_SEEDS])


def _core_rate(r: dict[str, Any], name: str) -> float:
    """The extension rate of the core's fitted gradient: (L_xx - L_yy)/2 in
    planar extension, L_xx in uniaxial (NaN for a failed point)."""
    if "failed" in r:
        return math.nan
    lxx = float(r["L_xx_measured"]["value"])
    if name == "planar":
        return 0.5 * (lxx - float(r["L_yy_measured"]["value"]))
    return lxx


def _zero(x: tuple[float, float | None]) -> str:
    """A quantity that vanishes for a Newtonian fluid: its z against 0."""
    if not math.isfinite(x[0]):
        return "not compared (a point failed)"
    z = x[0] / x[1] if x[1] else math.inf
    verdict = "zero within 2 sigma" if abs(z) <= 2 else "not zero"
    return f"z = {z:+.1f} against 0: {verdict}"


def run_3d(quick: bool, out: Path, workers: int) -> ItemResult:
    """The four 3D runs; eta_s, N1, N2 and the two Trouton ratios."""
    res = run_points(_points(quick), out, workers)
    eta_le = _le_mean(res, "eta_s")
    eta_bc = value(res["shear_bc"], "eta_s")
    rows = [
        Row(
            "3D shear: eta_s",
            "the fluid's own eta_s (Lees-Edwards)",
            *eta_bc,
            f"Lees-Edwards {eta_le[0]:.4g} +- {eta_le[1] or 0:.2g} "
            f"({len(LE_SEEDS)} seeds): " + against_reference(eta_bc, eta_le),
        )
    ]
    data: dict[str, Any] = {"eta_s": {"bc": eta_bc, "le": eta_le}}
    data["eta_s_le_seeds"] = [value(res[_le_name(s)], "eta_s") for s in LE_SEEDS]
    for key in ("N1", "N2"):
        bc, le = value(res["shear_bc"], key), _le_mean(res, key)
        data[key] = {"bc": bc, "le": le}
        note = f"{_zero(bc)}; Lees-Edwards {le[0]:.3g} +- {le[1] or 0:.2g}"
        note += f" ({_zero(le)})"
        rows.append(Row(f"3D shear: {key}", "0 (Newtonian)", *bc, note))
    ratios = [ratio_with_error(eta_bc, eta_le)]
    for name, _, key, newtonian, rate, _ in EXTENSIONS:
        r = res[f"{name}_bc"]
        tr = ratio_with_error(value(r, key), eta_le)
        data[f"trouton_{name}"] = tr
        ratios.append((tr[0] / newtonian, tr[1] / newtonian))
        rows.append(
            Row(
                f"3D {name} extension: Trouton ratio {key} / eta_s(LE)",
                f"{newtonian:g} (Newtonian)",
                *tr,
                against_reference(tr, (newtonian, 0.0)),
            )
        )
        # the same with the rate the core measured (its fitted gradient)
        core = _core_rate(r, name)
        tm = (tr[0] * rate / core, tr[1] * rate / core)
        data[f"trouton_{name}_measured_rate"] = tm
        rows.append(
            Row(
                f"3D {name} extension: the same with the core's measured rate",
                f"{newtonian:g} (Newtonian)",
                *tm,
                f"core rate {core:.4g} for {rate:g} imposed: "
                + against_reference(tm, (newtonian, 0.0)),
            )
        )
    panels = [
        {
            "title": "3D, boundary condition over the Newtonian value",
            "xlabel": "flow (1 shear, 2 planar, 3 uniaxial)",
            "ylabel": "eta_s / eta_s(LE), Trouton / 4, Trouton / 3",
            "series": [
                {
                    "label": "boundary condition",
                    "x": [1, 2, 3],
                    "y": [r[0] for r in ratios],
                    "yerr": [r[1] for r in ratios],
                    "style": "o",
                }
            ],
            "hlines": [[1.0, "Newtonian"]],
        }
    ]
    return ItemResult(rows, panels, data)


ITEM = Item("3d", "3D", "shear, planar and uniaxial extension in 3D", BC, run_3d)
